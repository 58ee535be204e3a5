"""The in-process runner: step the world with each robot's planner called directly.

Per control tick k (the same order as the Zenoh sim service in lockstep, so both write the same
``results.json``): read truth and tick k's contacts, mark arrivals, ask every navigated robot that
has not arrived for a command from its tick-k observation (an arrived robot gets zero wheel
speeds), record the tick, stop when every navigated robot has arrived, else step the world.
The run lasts at most ``scenario.duration_s``.

``write_results`` writes ``DIR/results.json`` and ``DIR/trajectory.npz``; ``load_results`` reads
them back; ``format_table`` is the per-robot table the command line prints.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pfoa.geometry import StaticMap
from pfoa.interface import PlannerProtocol
from pfoa.registry import make_planner
from sim.metrics import VisibilityGraph
from sim.recorder import Recorder, RobotResult, RunResult, Trajectory, has_arrived
from sim.scenario import RobotSpec, Scenario

__all__ = [
    "PlannerFactory",
    "default_planner_factory",
    "format_table",
    "load_results",
    "run_inproc",
    "write_results",
]

RESULTS_FILE = "results.json"
TRAJECTORY_FILE = "trajectory.npz"

PlannerFactory = Callable[[str, RobotSpec, Scenario, StaticMap], PlannerProtocol]
"""(planner name, robot, scenario, the world's static map) → a fresh planner."""


def default_planner_factory(
    name: str, spec: RobotSpec, scenario: Scenario, world_map: StaticMap
) -> PlannerProtocol:
    return make_planner(
        name, robot=scenario.robot, world_map=world_map, paper_mode=scenario.paper_mode
    )


def run_inproc(
    scenario: Scenario,
    *,
    seed: int = 0,
    planner: str | None = None,
    progress: bool = False,
    planner_factory: PlannerFactory | None = None,
    graph: VisibilityGraph | None = None,
) -> RunResult:
    """Run ``scenario`` in this process; ``planner`` overrides every navigated robot's planner.

    ``graph``: the scenario's :func:`sim.recorder.scenario_graph`, when the caller has it (L*
    for several runs of one layout without rebuilding it).
    """
    from sim.world import World

    factory = planner_factory or default_planner_factory
    world = World(scenario, seed=seed)
    obs = world.reset(seed=seed)
    navigated = scenario.navigated
    planners = {
        r.id: factory(planner or str(r.planner), r, scenario, world.static_map) for r in navigated
    }
    recorder = Recorder(scenario, seed=seed, planner=planner, graph=graph)
    dt = scenario.control_dt_s
    n_ticks = round(scenario.duration_s / dt)
    tol = scenario.arrival_tolerance_m
    arrived: set[str] = set()
    zero = (0.0, 0.0, 0.0)
    bar = _progress_bar(progress, n_ticks, scenario.name)
    try:
        for _ in range(n_ticks):
            tick, t = world.tick, world.time_s
            truth = world.truth()
            contacts = [c.to_dict() for c in world.drain_contacts()]
            for r in navigated:
                if r.id not in arrived:
                    tr = truth[r.id]
                    if has_arrived(tr.x_m, tr.y_m, r.goal, tol):
                        arrived.add(r.id)
            wheels: dict[str, tuple[float, float, float]] = {}
            cvs: dict[str, float] = {}
            for r in navigated:
                if r.id in arrived:
                    wheels[r.id] = zero
                    continue
                o = obs[r.id]
                pose = (o.pose.x_m, o.pose.y_m, o.pose.yaw_rad)
                assert r.goal is not None  # navigated
                try:
                    cmd = planners[r.id].step(o.ir_ranges_m.tolist(), pose, r.goal, dt)
                except Exception as exc:
                    raise RuntimeError(
                        f"{scenario.name}: planner of robot {r.id!r} failed at tick {tick}: {exc}"
                    ) from exc
                w0, w1, w2 = (float(v) for v in cmd.wheel_speeds)
                wheels[r.id] = (w0, w1, w2)
                cv = float(cmd.diagnostics.cv_self)
                if math.isfinite(cv):
                    cvs[r.id] = cv
            recorder.record(tick, t, truth, contacts, cvs, wheels)
            if bar is not None:
                bar.update(1)
            if navigated and len(arrived) == len(navigated):
                break
            obs = world.step(wheels)
    finally:
        if bar is not None:
            bar.close()
    return recorder.finish()


def _progress_bar(enabled: bool, total: int, name: str) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm  # type: ignore[import-untyped]

    # shown only once a run has lasted a couple of seconds
    return tqdm(total=total, desc=name, unit="tick", file=sys.stderr, delay=2.0, leave=False)


# ------------------------------------------------------------------------------------------
# files


def write_results(result: RunResult, out_dir: str | Path) -> Path:
    """Write ``out_dir/results.json`` (and ``trajectory.npz`` when there is a trajectory)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / RESULTS_FILE
    text = json.dumps(result.to_dict(), indent=2, allow_nan=False)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(text + "\n", encoding="utf-8")
    tmp.replace(path)
    if result.trajectory is not None:
        np.savez_compressed(out / TRAJECTORY_FILE, **result.trajectory.arrays())  # type: ignore[arg-type]
    return path


def load_results(out_dir: str | Path) -> RunResult:
    """Read back what :func:`write_results` wrote (the trajectory too when present)."""
    out = Path(out_dir)
    data = json.loads((out / RESULTS_FILE).read_text(encoding="utf-8"))
    traj = None
    npz = out / TRAJECTORY_FILE
    if npz.is_file():
        with np.load(npz, allow_pickle=False) as arrays:
            traj = Trajectory.from_arrays({k: arrays[k] for k in arrays.files})
    return RunResult.from_dict(data, traj)


# ------------------------------------------------------------------------------------------
# table


def _fmt(v: Any, spec: str = ".2f") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return format(v, spec)
    return str(v)


def format_table(result: RunResult) -> str:
    """A per-robot table (navigated robots first, then scripted movers)."""
    cols: tuple[tuple[str, Callable[[RobotResult], str]], ...] = (
        ("robot", lambda r: r.id),
        ("planner", lambda r: r.planner or "mover"),
        ("reached", lambda r: _fmt(r.reached)),
        ("time s", lambda r: _fmt(r.time_s)),
        ("path m", lambda r: _fmt(r.path_length_m)),
        ("speed m/s", lambda r: _fmt(r.mean_speed_mps)),
        ("sharp", lambda r: _fmt(r.sharp_turns)),
        ("clear m", lambda r: _fmt(r.min_clearance_m)),
        ("robot m", lambda r: _fmt(r.min_robot_clearance_m)),
        ("coll", lambda r: _fmt(r.collisions)),
        ("fouls", lambda r: _fmt(r.crash_fouls)),
        ("CV", lambda r: _fmt(r.mean_cv, ".3f")),
        ("T/T*", lambda r: _fmt(r.t_over_tstar)),
        ("L/L*", lambda r: _fmt(r.l_over_lstar)),
    )
    ordered: list[RobotResult] = [r for r in result.robots if r.navigated]
    ordered += [r for r in result.robots if not r.navigated]
    rows = [[h for h, _ in cols]] + [[f(r) for _, f in cols] for r in ordered]
    widths = [max(len(row[c]) for row in rows) for c in range(len(cols))]
    lines = []
    nav = result.navigated
    lines.append(
        f"{result.scenario}  seed {result.seed}  planner {result.planner or '-'}  "
        f"{sum(1 for r in nav if r.reached)}/{len(nav)} arrived  "
        f"t = {result.end_time_s:.2f} s of {result.duration_s:.0f} s"
    )
    for k, row in enumerate(rows):
        cells = [row[0].ljust(widths[0]), row[1].ljust(widths[1])]
        cells += [cell.rjust(w) for cell, w in zip(row[2:], widths[2:], strict=True)]
        lines.append("  ".join(cells))
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)
