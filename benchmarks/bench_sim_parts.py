"""Where a generalization-bench episode's CPU goes: per-part process-time timers.

Run: ``.venv/bin/python benchmarks/bench_sim_parts.py [--noise] [--layouts N]`` — layouts
0..N-1 of every family, every default method, as ``bench generalize`` runs them; each part (the
world step, its sensors, the ray cast, the Kalman filter, the planners, the recorder, the
layouts) is wrapped by a timer, which adds its own overhead.  Prints seconds and shares.
"""

from __future__ import annotations

import argparse
import collections
import os
import time
from collections.abc import Callable
from typing import Any

import estimation.kalman as kalman
import sim.bench.generalize as gen
import sim.loop as loop
import sim.recorder as recorder
import sim.runner as runner
import sim.sensors as sensors
import sim.world as world
from sim.layouts import FAMILIES

TOTALS: dict[str, float] = collections.defaultdict(float)


def _wrap(owner: Any, name: str, key: str) -> None:
    f: Callable[..., Any] = getattr(owner, name)

    def timed(*a: Any, **k: Any) -> Any:
        t0 = time.process_time()
        try:
            return f(*a, **k)
        finally:
            TOTALS[key] += time.process_time() - t0

    setattr(owner, name, timed)


PARTS = (
    (world.World, "step", "world.step (all)"),
    (world.World, "_observe", "  world._observe (sensors)"),
    (sensors.RayCaster, "cast", "    ir cast"),
    (sensors.IrModel, "rays", "    ir rays"),
    (sensors.IrModel, "readings", "    ir readings"),
    (kalman.PoseFilterBank, "predict", "    kf predict"),
    (kalman.PoseFilterBank, "update_imu", "    kf update_imu"),
    (kalman.PoseFilterBank, "update_gps_imu", "    kf update_gps_imu"),
    (kalman.PoseFilterBank, "estimates", "    kf estimates"),
    (world.World, "__init__", "world init"),
    (world.World, "truth", "world.truth"),
    (loop.PlannerSource, "commands", "planner source"),
    (loop.RecorderObserver, "on_commands", "recorder.record"),
    (recorder.Recorder, "finish", "recorder.finish"),
    (gen, "generate_layout_and_graph", "layout gen+check"),
    (runner, "make_planners", "make_planners"),
    (gen.EarlyEnd, "on_frame", "early end"),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--noise", action="store_true")
    ap.add_argument("--layouts", type=int, default=1)
    args = ap.parse_args()
    for owner, name, key in PARTS:
        _wrap(owner, name, key)
    methods = gen.default_methods()
    tasks = [
        gen.GeneralizeTask(f, i, methods, noise=args.noise)
        for i in range(args.layouts)
        for f in FAMILIES
    ]
    c0 = time.process_time()
    for t in tasks:
        gen.run_generalize_task(t)
    total = time.process_time() - c0
    print(
        f"noise {'on' if args.noise else 'off'}, layouts 0..{args.layouts - 1} of every family, "
        f"{len(methods)} methods: {total:.2f} CPU s (load {os.getloadavg()[0]:.1f})"
    )
    for _, _, key in PARTS:
        v = TOTALS[key]
        print(f"{key:30s} {v:8.2f} s {100 * v / total:5.1f} %")


if __name__ == "__main__":
    main()
