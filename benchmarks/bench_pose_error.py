"""The Kalman pose's position error and the noisy runs' zigzag, with and without the command as
the filter's control input.

Run: ``.venv/bin/python benchmarks/bench_pose_error.py [--scenarios NAME ...] [--seeds N]
[--filters cmd cv] [--set K=V ...] [--kf K=V ...] [--jobs N] [--json PATH]``

Every scenario runs with sensor noise and the Kalman pose on (a paper scene is switched to its
noisy variant, as ``bench paper --noise`` does), once per seed and filter variant:

- ``cmd``: the filter predicts with the commanded velocity (``PoseFilterParams()``, the default);
- ``cv``: constant velocity, commands ignored (``PoseFilterParams(use_command=False)``).

Per run and navigated robot: the position error of the pose the planner was given against the
true position, on every tick it planned (rms and max), arrival, T/T*, sharp turns and min
clearance.  ``--set`` overrides a planner parameter (a JSON value) of every navigated robot, e.g.
``--set motion.velocity_smoothing_s=0.2``; ``--kf`` overrides a
``PoseFilterParams`` field of both variants, e.g. ``--kf command_lag_s=0.1``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory

from estimation import PoseFilterParams
from pfoa.command import Command
from pfoa.interface import PlannerProtocol
from pfoa.registry import make_planner
from pfoa.robot import RobotParams
from sim.bench.paper import paper_scenario
from sim.runner import run_inproc

FILTERS: dict[str, PoseFilterParams] = {
    "cmd": PoseFilterParams(),
    "cv": PoseFilterParams(use_command=False),
}
DEFAULT_SCENARIOS = ("kb-corridor", "soccer-movers")


class _PoseLog:
    """A planner that remembers every pose it was given (tick k = its k-th call)."""

    def __init__(self, inner: PlannerProtocol) -> None:
        self.inner = inner
        self.poses: list[tuple[float, float]] = []

    @property
    def robot(self) -> RobotParams:
        return self.inner.robot

    def step(
        self, ranges_m: Sequence[float], pose: Sequence[float], goal: Sequence[float], dt: float
    ) -> Command:
        self.poses.append((float(pose[0]), float(pose[1])))
        return self.inner.step(ranges_m, pose, goal, dt)

    def reset(self) -> None:
        self.inner.reset()


def run_one(
    task: tuple[str, int, str, dict[str, Any], dict[str, Any]],
) -> list[dict[str, Any]]:
    name, seed, variant, overrides, kf = task
    sc = paper_scenario(name, noise=True)
    logs: dict[str, _PoseLog] = {}

    def factory(n: str, spec: Any, s: Any, world_map: Any) -> PlannerProtocol:
        p = make_planner(
            n, robot=s.robot, world_map=world_map, paper_mode=s.paper_mode, **overrides
        )
        logs[spec.id] = _PoseLog(p)
        return logs[spec.id]

    res = run_inproc(
        sc, seed=seed, planner_factory=factory, filter_params=FILTERS[variant].replace(**kf)
    )
    traj = res.trajectory
    assert traj is not None
    rows = []
    for r in res.navigated:
        i = traj.robot_ids.index(r.id)
        est = np.asarray(logs[r.id].poses)
        true = traj.state[: len(est), i, 0:2]
        err = np.hypot(*(est - true).T)
        rows.append(
            {
                "scenario": name,
                "seed": seed,
                "filter": variant,
                "robot": r.id,
                "err_rms_m": float(np.sqrt(np.mean(err**2))),
                "err_max_m": float(err.max()),
                "reached": bool(r.reached),
                "t_over_tstar": r.t_over_tstar,
                "sharp_turns": r.sharp_turns,
                "min_clearance_m": r.min_clearance_m,
                "collisions": r.collisions,
                "time_s": r.time_s,
            }
        )
    return rows


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for key in dict.fromkeys((r["scenario"], r["filter"]) for r in rows):
        rr = [r for r in rows if (r["scenario"], r["filter"]) == key]
        tt = [r["t_over_tstar"] for r in rr if r["reached"] and r["t_over_tstar"] is not None]
        arrive = [r["time_s"] for r in rr if r["reached"] and r["time_s"] is not None]
        out.append(
            {
                "scenario": key[0],
                "filter": key[1],
                "robot_runs": len(rr),
                "reached": sum(r["reached"] for r in rr),
                "with_contact": sum(r["collisions"] > 0 for r in rr),
                # rms over robot-runs of each one's rms: every run weighs the same
                "err_rms_m": math.sqrt(statistics.fmean(r["err_rms_m"] ** 2 for r in rr)),
                "err_max_m": max(r["err_max_m"] for r in rr),
                "t_over_tstar_mean": statistics.fmean(tt) if tt else math.nan,
                "t_over_tstar_max": max(tt) if tt else math.nan,
                "sharp_turns_mean": statistics.fmean(r["sharp_turns"] for r in rr),
                "min_clearance_min_m": min(
                    (r["min_clearance_m"] for r in rr if r["min_clearance_m"] is not None),
                    default=math.nan,
                ),
                "arrival_s_mean": statistics.fmean(arrive) if arrive else math.nan,
                # per seed, the last robot's arrival (None when one did not arrive)
                "last_arrival_s": [
                    None
                    if not all(r["reached"] for r in rr if r["seed"] == s)
                    else max(r["time_s"] for r in rr if r["seed"] == s)
                    for s in sorted({r["seed"] for r in rr})
                ],
            }
        )
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--scenarios", nargs="+", default=list(DEFAULT_SCENARIOS))
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1 (default 3)")
    ap.add_argument("--filters", nargs="+", choices=sorted(FILTERS), default=["cv", "cmd"])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--kf", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--jobs", type=int, default=2, choices=(1, 2))
    ap.add_argument("--json", type=Path, help="also write the runs and the summary here")
    args = ap.parse_args(argv)
    overrides = parse_overrides(args.set)
    kf = parse_overrides(args.kf)
    PoseFilterParams().replace(**kf)  # a bad field or value fails here too
    make_planner("pfoa", **overrides)  # a bad name or value fails here, before the runs
    tasks = [
        (n, s, f, overrides, kf)
        for n in args.scenarios
        for f in args.filters
        for s in range(args.seeds)
    ]
    with ProcessPoolExecutor(args.jobs) as ex:
        rows = [row for rr in ex.map(run_one, tasks) for row in rr]
    summary = summarise(rows)
    print(
        f"# noise on, seeds 0..{args.seeds - 1}, "
        f"planner {json.dumps(overrides)}, filter {json.dumps(kf)}"
    )
    print(
        f"{'scenario':15s} {'filter':6s} {'err rms':>7s} {'max':>5s} {'reached':>7s} "
        f"{'contact':>7s} {'T/T* mean':>9s} {'max':>5s} {'sharp':>5s} {'clear min':>9s}"
    )
    for s in summary:
        print(
            f"{s['scenario']:15s} {s['filter']:6s} {s['err_rms_m']:>7.3f} {s['err_max_m']:>5.3f} "
            f"{s['reached']:>3d}/{s['robot_runs']:<3d} {s['with_contact']:>7d} "
            f"{s['t_over_tstar_mean']:>9.2f} {s['t_over_tstar_max']:>5.2f} "
            f"{s['sharp_turns_mean']:>5.1f} {s['min_clearance_min_m']:>9.3f}"
        )
    if args.json:
        doc = {"overrides": overrides, "filter": kf, "runs": rows, "summary": summary}
        args.json.write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
