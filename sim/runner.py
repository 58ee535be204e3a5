"""The in-process runner: the tick loop (:mod:`sim.loop`) with each robot's planner called
directly and a recorder watching.

The Zenoh simulator service in lockstep runs the same loop, so both write the same
``results.json``.

``write_results`` writes ``DIR/results.json`` and ``DIR/trajectory.npz``; ``load_results`` reads
them back; ``format_table`` is the per-robot table the command line prints.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from estimation import PoseFilterParams
from pfoa.geometry import StaticMap
from pfoa.interface import PlannerProtocol
from pfoa.registry import make_planner
from sim.loop import (
    Observer,
    PlannerSource,
    ProgressObserver,
    RecorderObserver,
    StopRule,
    TickLoop,
    n_ticks,
)
from sim.metrics import VisibilityGraph
from sim.recorder import Recorder, RobotResult, RunResult, Trajectory
from sim.scenario import RobotSpec, Scenario

if TYPE_CHECKING:
    from sim.world import World

__all__ = [
    "PlannerFactory",
    "default_planner_factory",
    "format_table",
    "load_results",
    "make_planners",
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
    filter_params: PoseFilterParams | None = None,
    stop: StopRule | None = None,
) -> RunResult:
    """Run ``scenario`` in this process; ``planner`` overrides every navigated robot's planner.

    ``graph``: the scenario's :func:`sim.recorder.scenario_graph`, when the caller has it (L*
    for several runs of one layout without rebuilding it). ``filter_params``: the simulator's pose
    filter (default ``PoseFilterParams()``).  ``stop``: an observer that may end the run before
    its time limit (:meth:`StopRule.should_stop`, asked before every tick).
    """
    from sim.world import World

    world = World(scenario, seed=seed, filter_params=filter_params)
    obs = world.reset(seed=seed)
    source = PlannerSource(scenario, make_planners(scenario, world, planner, planner_factory))
    recorder = Recorder(scenario, seed=seed, planner=planner, graph=graph)
    observers: list[Observer] = [RecorderObserver(recorder)]
    if progress:
        observers.append(ProgressObserver(n_ticks(scenario), scenario.name))
    if stop is not None:
        observers.append(stop)
    should_stop = None if stop is None else stop.should_stop
    TickLoop(world, obs, source, observers, should_stop=should_stop).run()
    return recorder.finish()


def make_planners(
    scenario: Scenario,
    world: World,
    planner: str | None = None,
    planner_factory: PlannerFactory | None = None,
) -> dict[str, PlannerProtocol]:
    """A fresh planner per navigated robot: ``planner`` (or the robot's own) from the factory."""
    factory = planner_factory or default_planner_factory
    return {
        r.id: factory(planner or str(r.planner), r, scenario, world.static_map)
        for r in scenario.navigated
    }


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
