"""The grid update (``GridMapper.update``: recentre, time decay, ray clearing, eq. 10) alone,
this tree's against another checkout's, on the same recorded inputs in one process, alternately.

    .venv/bin/python benchmarks/bench_mapper.py --inproc DIR [--rounds N]

The inputs are each PFOA planner's own calls on ``bench_planner.py``'s scenes; each tree's
mapper replays them on its own planner's grid (the grid evolves as in the step).  Printed: the
median over the rounds of each tree's thread-CPU median per call (µs) and of the per-round
ratio (range).  The two trees' mappers are called in turn on each input (which goes first
alternates call by call), so a change in the machine's load touches both alike.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_planner as bp

KINDS: dict[str, str | None] = {
    "pfoa (the navigator)": "navigator",
    "pfoa-paper": None,
    "pfoa-paper (paper mode)": "paper_mode",
}


def _make(mod: Any, kind: str | None) -> Any:
    return mod.Planner(getattr(mod.PFOAParams, kind)() if kind else mod.PFOAParams())


def _calls(kind: str | None, scene: str) -> list[tuple[Any, ...]]:
    """The mapper's calls (arguments copied) over a replay of the scene's recorded steps."""
    pl = _make(sys.modules["pfoa"], kind)
    inputs = bp.record(pl, scene)
    pl.reset()
    calls: list[tuple[Any, ...]] = []
    mapper = pl._s.mapper
    inner = mapper.update

    class _Rec:
        def __getattr__(self, name: str) -> object:
            return getattr(mapper, name)

        def update(self, *a: Any) -> None:
            calls.append(tuple(v.copy() if isinstance(v, np.ndarray) else v for v in a))
            inner(*a)

    pl._s.mapper = _Rec()
    for ranges, pose, goal in inputs:
        pl.step(ranges, pose, goal, 0.05)
    return calls


def _replay(
    mods: tuple[Any, Any], kind: str | None, calls: list[tuple[Any, ...]]
) -> tuple[float, float]:
    """Each tree's median thread CPU time per call (µs), the two trees' mappers called in turn
    on each input (which first alternates call by call), each on its own planner's grid."""
    ups = [_make(mod, kind)._s.mapper.update for mod in mods]
    out: tuple[list[int], list[int]] = ([], [])
    clock = time.thread_time_ns
    gc.collect()
    gc.disable()
    try:
        for k, a in enumerate(calls):
            for i in (0, 1) if k % 2 == 0 else (1, 0):
                t0 = clock()
                ups[i](*a)
                out[i].append(clock() - t0)
    finally:
        gc.enable()
    return float(np.median(out[0])) / 1000.0, float(np.median(out[1])) / 1000.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--inproc", type=Path, required=True, help="the other checkout")
    ap.add_argument("--rounds", type=int, default=6)
    args = ap.parse_args()
    here, other = sys.modules["pfoa"], bp._other_pfoa(args.inproc)
    calls = {(n, s): _calls(k, s) for n, k in KINDS.items() for s in bp.SCENES}
    res: dict[tuple[str, str], list[tuple[float, float]]] = {}
    loads = []
    for _ in range(args.rounds):
        loads.append(os.getloadavg()[0])
        for (name, scene), c in calls.items():
            res.setdefault((name, scene), []).append(_replay((here, other), KINDS[name], c))
    print(
        f"# grid update alone, {args.rounds} rounds in one process against {args.inproc} "
        f"(load average {min(loads):.2f}–{max(loads):.2f})"
    )
    print(
        f"{'planner':<26} {'scene':<11} {'this µs':>8} {'other µs':>9} {'this / other (range)':>22}"
    )
    for (name, scene), runs in res.items():
        ratio = [a / b for a, b in runs]
        print(
            f"{name:<26} {scene:<11} {np.median([a for a, _ in runs]):>8.1f} "
            f"{np.median([b for _, b in runs]):>9.1f} "
            f"{np.median(ratio):>7.3f} ({min(ratio):.2f}–{max(ratio):.2f})"
        )


if __name__ == "__main__":
    main()
