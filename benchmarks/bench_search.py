"""CPU cost of the navigator's route searches (`pfoa.search.GridAStar`) against another tree's.

Run:  .venv/bin/python benchmarks/bench_search.py --inproc DIR [--rounds N] [--budget N]

Records every search the navigator starts in closed loop on the scenes of
``benchmarks/bench_planner.py`` (multi-wall and U trap: its free map, proximity cost, start and
goal, as the route layer hands them to the search), then runs each recorded search on this
tree's ``GridAStar`` and on DIR's (loaded as a second package, as ``bench_planner.py --inproc``
does), search by search in turn (which goes first alternates), spread over ``advance`` calls of
``--budget`` expansions (the navigator's ``route.expansions_per_step``, 60).  Prints per tree the
thread CPU time of the set-up (µs a search) and of the expansions (µs an expansion, the median
over the rounds of each round's total over expansions), with their ratio this / other, and
checks that both trees' searches return the same cells, cost and expansions.
"""

from __future__ import annotations

import argparse
import gc
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_planner import SCENES, _other_pfoa, record

from pfoa import PFOAParams, Planner
from pfoa import search as this_search

Search = tuple[np.ndarray, tuple[int, int], tuple[int, int], int, float, np.ndarray | None]


def recorded_searches() -> list[Search]:
    """Every GridAStar the navigator builds on the scenes, with its arguments."""
    out: list[Search] = []
    orig = this_search.GridAStar.__init__

    def spy(
        self: Any, free: Any, start: Any, goal: Any, max_expansions: int, *a: Any, **k: Any
    ) -> None:
        w = float(k.get("heuristic_weight", 1.0))
        cost = k.get("cost")
        out.append(
            (free.copy(), start, goal, max_expansions, w, None if cost is None else cost.copy())
        )
        orig(self, free, start, goal, max_expansions, *a, **k)

    this_search.GridAStar.__init__ = spy  # type: ignore[method-assign]
    try:
        for scene in SCENES:
            record(Planner(PFOAParams.navigator()), scene)
    finally:
        this_search.GridAStar.__init__ = orig  # type: ignore[method-assign]
    return out


def run(cls: Any, s: Search, budget: int) -> tuple[int, int, int, Any]:
    free, start, goal, limit, w, cost = s
    t0 = time.thread_time_ns()
    a = cls(free, start, goal, limit, heuristic_weight=w, cost=cost)
    t1 = time.thread_time_ns()
    while not a.advance(budget):
        pass
    t2 = time.thread_time_ns()
    r = a.result
    return t1 - t0, t2 - t1, a.expansions, None if r is None else (r.cells, r.cost_m, r.expansions)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--inproc", type=Path, required=True, metavar="DIR", help="the other tree")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--budget", type=int, default=60, help="expansions per advance call")
    args = ap.parse_args()
    other = _other_pfoa(args.inproc.resolve())
    import importlib

    other_cls = importlib.import_module(other.__name__ + ".search").GridAStar
    trees = {"this": this_search.GridAStar, "other": other_cls}
    searches = recorded_searches()
    setup: dict[str, list[float]] = {k: [] for k in trees}
    per_exp: dict[str, list[float]] = {k: [] for k in trees}
    gc.collect()
    gc.disable()
    try:
        for rnd in range(args.rounds):
            tot = {k: [0, 0, 0] for k in trees}
            for n, s in enumerate(searches):
                order = ["this", "other"] if (n + rnd) % 2 == 0 else ["other", "this"]
                res = {}
                for k in order:
                    ts, ta, ex, r = run(trees[k], s, args.budget)
                    tot[k][0] += ts
                    tot[k][1] += ta
                    tot[k][2] += ex
                    res[k] = r
                if res["this"] != res["other"]:
                    raise SystemExit(f"search {n}: the trees' results differ")
            for k, (ts, ta, ex) in tot.items():
                setup[k].append(ts / len(searches) / 1e3)
                per_exp[k].append(ta / max(ex, 1) / 1e3)
    finally:
        gc.enable()
    n_exp = sum(run(trees["this"], s, args.budget)[2] for s in searches)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"# {len(searches)} recorded searches ({n_exp} expansions), {args.rounds} rounds, "
        f"budget {args.budget}, against {args.inproc} (load average {load:.2f}); same results"
    )
    print("tree    set-up µs/search   µs/expansion")
    for k in trees:
        print(f"{k:<7} {statistics.median(setup[k]):>16.1f} {statistics.median(per_exp[k]):>14.2f}")
    rs = [a / b for a, b in zip(setup["this"], setup["other"], strict=True)]
    re_ = [a / b for a, b in zip(per_exp["this"], per_exp["other"], strict=True)]
    print(
        f"this / other: set-up {statistics.median(rs):.3f} ({min(rs):.3f}–{max(rs):.3f}), "
        f"expansion {statistics.median(re_):.3f} ({min(re_):.3f}–{max(re_):.3f})"
    )


if __name__ == "__main__":
    main()
