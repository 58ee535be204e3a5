"""How long the navigator's route searches take in the generalization bench's episodes.

    PYTHONPATH=. .venv/bin/python benchmarks/search_latency.py rooms trap mixture [--layouts 50]
        [--noise] [--set KEY=VALUE]

Runs the bench's episodes (``sim.layouts.generate_layout_and_graph(family, k, seed=0)``,
``EarlyEnd``, ``run_inproc(..., planner="pfoa")``, as ``pfoa-soccer bench generalize`` does) and
counts, per family, the route searches the navigator's route stage runs: how many a run, the
time from a search's start (the step that sets it up) to the step it ends in, at 0.05 s a step
(median, p90, max), its expansions, the time a run spends with a search under way, and how many
found no route (each relaxed restart counts as a search of its own).
"""

from __future__ import annotations

import argparse
import statistics
from typing import Any

import numpy as np
from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory

from pfoa import PlannerProtocol, make_planner, route
from sim.bench.generalize import EarlyEnd
from sim.layouts import FAMILIES, generate_layout_and_graph
from sim.runner import run_inproc

STEP_S = 0.05


Search = tuple[int, int, bool]  # steps it was advanced in, expansions, found a route


def episode_searches(
    family: str, k: int, noise: bool = False, overrides: dict[str, Any] | None = None
) -> tuple[list[Search], int]:
    """The bench's episode ``family`` ``k``: every route search that ended, in order, and the
    number of searches the route layer started (``RouteLayer.plan_count``)."""
    done: list[Search] = []
    steps = [0]
    layers: list[route.RouteLayer] = []
    begin, advance = route.RouteLayer._begin, route.RouteLayer._advance

    def spy_begin(self: route.RouteLayer, *a: Any, **kw: Any) -> None:
        begin(self, *a, **kw)
        if self not in layers:
            layers.append(self)
        steps[0] = 0

    def spy_advance(self: route.RouteLayer, *a: Any, **kw: Any) -> None:
        s = self._search
        n = steps[0] + 1
        steps[0] = n
        advance(self, *a, **kw)  # a failed search restarted relaxed: spy_begin resets steps
        if self._search is not s and s is not None:  # over
            done.append((n, s.expansions, s.result is not None))
            if self._search is None:
                steps[0] = 0

    def factory(name: str, spec: Any, scenario: Any, world_map: Any) -> PlannerProtocol:
        return make_planner(
            name,
            robot=scenario.robot,
            world_map=world_map,
            paper_mode=scenario.paper_mode,
            **(overrides or {}),
        )  # the runner's default factory, with the overrides

    route.RouteLayer._begin = spy_begin  # type: ignore[method-assign]
    route.RouteLayer._advance = spy_advance  # type: ignore[method-assign]
    try:
        sc, graph = generate_layout_and_graph(family, k, seed=0, noise=noise)
        run_inproc(
            sc, seed=k, planner="pfoa", graph=graph, stop=EarlyEnd(sc), planner_factory=factory
        )
    finally:
        route.RouteLayer._begin = begin  # type: ignore[method-assign]
        route.RouteLayer._advance = advance  # type: ignore[method-assign]
    return done, sum(layer.plan_count for layer in layers)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("families", nargs="+", choices=FAMILIES)
    ap.add_argument("--layouts", type=int, default=50)
    ap.add_argument("--noise", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    overrides = parse_overrides(args.set)
    for fam in args.families:
        per_run: list[tuple[int, float]] = []  # per run: searches, s with a search under way
        searches: list[Search] = []
        for k in range(args.layouts):
            done, _ = episode_searches(fam, k, args.noise, overrides)
            per_run.append((len(done), sum(n + 1 for n, _, _ in done) * STEP_S))
            searches += done
        t = np.array([n + 1 for n, _, _ in searches]) * STEP_S  # + the set-up step
        ex = np.array([e for _, e, _ in searches])
        print(
            f"{fam} noise={'on' if args.noise else 'off'}: {len(searches)} searches in "
            f"{args.layouts} runs ({statistics.median(n for n, _ in per_run):.1f} a run); "
            f"start to route s: median {np.median(t):.2f}, p90 {np.percentile(t, 90):.2f}, "
            f"max {t.max():.2f}; expansions median {np.median(ex):.0f}, "
            f"p90 {np.percentile(ex, 90):.0f}, max {ex.max()}; s searching a run: median "
            f"{statistics.median(s for _, s in per_run):.2f}, "
            f"max {max(s for _, s in per_run):.2f}; "
            f"{sum(1 for *_, ok in searches if not ok)} found no route"
        )


if __name__ == "__main__":
    main()
