"""The moving-obstacle tracker alone, this tree's against another's, in one process.

Run:  .venv/bin/python benchmarks/bench_tracker.py --other /work/main [--rounds 5]

Records what the navigator's peer stage hands its tracker (``MoverTracker.update``: the time,
the IR ranges, the pose, the ray directions, the rays a peer explains) and asks of it
(``discs``) on ``bench_planner.py``'s two closed-loop scenes, then replays the recording on
fresh trackers of this tree's ``pfoa.movers`` and of the other tree's (its ``movers.py`` loaded
as a module of its own beside this tree's ``pfoa``: only the tracker is the other's), step by
step in turn (which goes first alternates), the garbage collector off, each step's update and
discs timed in this thread's CPU time.  Prints per scene and round the median µs a step of
both and their ratio, then the median over the rounds, and whether every disc the two returned
is the same bit for bit.  ``--count`` also prints how many filter feeds, axis and rim updates
a step the recording makes.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import importlib.util
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_planner as bp

from pfoa import movers
from pfoa.params import PFOAParams
from pfoa.planner import Planner


def _recording(scene: str) -> tuple[Any, list[tuple[Any, ...]]]:
    planner = Planner(PFOAParams.navigator())
    steps: list[tuple[Any, ...]] = []
    stage = planner._s.peers
    assert stage is not None and stage._movers is not None
    tracker = stage._movers
    update = tracker.update

    def rec_update(t_s: float, r: Any, x: float, y: float, u: Any, skip: Any = None) -> None:
        s = None if skip is None else np.array(skip)
        steps.append((t_s, np.array(r), x, y, np.array(u), s))
        update(t_s, r, x, y, u, skip)

    tracker.update = rec_update  # type: ignore[method-assign]
    bp.record(planner, scene)
    return tracker, steps


def _load(tree: Path) -> Any:
    spec = importlib.util.spec_from_file_location("other_movers", tree / "pfoa" / "movers.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # (dataclasses look their module up)
    spec.loader.exec_module(mod)
    return mod


def _make(mod: Any, like: Any) -> Any:
    p = like.params
    params = mod.MoverParams(**{f.name: getattr(p, f.name) for f in dataclasses.fields(p)})
    return mod.MoverTracker(params, like.robot_radius_m, like.max_range_m, like.min_range_m)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--other", type=Path, required=True, help="the other checkout")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--count", action="store_true", help="the filter's calls a step")
    args = ap.parse_args()
    other = _load(args.other.resolve())
    clock = time.thread_time_ns
    for scene in bp.SCENES:
        like, steps = _recording(scene)
        if args.count:
            calls = {"feed": 0, "_correct": 0, "_rim": 0}
            own = {name: getattr(movers._FilterTrack, name) for name in calls}
            for name, f in own.items():

                def counted(*a: Any, _f: Any = f, _n: str = name, _c: Any = calls) -> Any:
                    _c[_n] += 1
                    return _f(*a)

                setattr(movers._FilterTrack, name, counted)
            tr = _make(movers, like)
            for st in steps:
                tr.update(*st)
            for name, f in own.items():
                setattr(movers._FilterTrack, name, f)  # back to the class's own
            per = ", ".join(f"{k} {v / len(steps):.2f}" for k, v in calls.items())
            print(f"{scene}: {len(steps)} steps; a step: {per}")
        ratios, this_us, other_us, same = [], [], [], True
        for rnd in range(args.rounds):
            trs = [_make(movers, like), _make(other, like)]
            ns: list[list[int]] = [[], []]
            gc.collect()
            gc.disable()
            try:
                for k, st in enumerate(steps):
                    out = []
                    for i in (0, 1) if (k + rnd) % 2 == 0 else (1, 0):
                        t0 = clock()
                        trs[i].update(*st)
                        d = trs[i].discs(st[0])
                        ns[i].append(clock() - t0)
                        out.append(d)
                    same = same and out[0] == out[1]
            finally:
                gc.enable()
            a, b = statistics.median(ns[0]) / 1e3, statistics.median(ns[1]) / 1e3
            this_us.append(a)
            other_us.append(b)
            ratios.append(a / b)
            print(f"{scene} round {rnd}: this {a:.1f} µs, other {b:.1f} µs, {a / b:.3f}")
        print(
            f"{scene}: median this {statistics.median(this_us):.1f} µs, other "
            f"{statistics.median(other_us):.1f} µs, this / other {statistics.median(ratios):.3f} "
            f"({min(ratios):.3f}–{max(ratios):.3f}); discs bit for bit: {same}"
        )


if __name__ == "__main__":
    main()
