"""Where the navigator's path excess on the generated layouts goes (docs/results.md §9.29).

Each layout's episode is run as the bench runs it (``sim.layouts.generate_layout_and_graph``,
``EarlyEnd``, ``run_inproc(..., planner="pfoa")``) and, unless told otherwise, again with the
route stage's memory seeded with the true obstacles (every cell whose centre lies within half a
cell's diagonal of an obstacle's surface, never forgotten): an *oracle* route that never has to
turn round; the local layer is unchanged.  One JSON line per run:

* ``oracle``; ``success``, ``T_Tstar``, ``L_Lstar``, ``L_star``, ``clear`` (m), ``contacts``;
* ``L``: the path's length up to the arrival (m); ``L_sm0.25`` … ``L_sm1.0``: the same after a
  moving average of the positions over that many seconds (weaving);
* oracle runs only: ``R0``, the oracle's first route (its corners, m), ``R0_taut``, that route
  pulled taut (greedy line of sight keeping R + 0.04 m from the true obstacles), ``dev_mean``,
  the body's mean distance from the route it follows (m).

``--set KEY=VALUE`` (repeatable; VALUE as JSON) overrides a navigator parameter (dotted key), e.g.
``--set forces.k_rep=0.02``.

    PYTHONPATH=. .venv/bin/python benchmarks/route_decomp.py --layouts 6 [--noise] \
        [--only-oracle | --no-oracle] [--set KEY=VALUE] > D.jsonl
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory

from pfoa.geometry import StaticMap, point_clearance
from pfoa.params import PFOAParams, with_overrides
from pfoa.planner import Planner
from pfoa.route import RouteLayer, RouteParams
from sim.bench.generalize import EarlyEnd
from sim.layouts import FAMILIES, generate_layout_and_graph
from sim.metrics import polyline_length_m
from sim.runner import run_inproc


class _Logged(RouteLayer):
    def __init__(
        self, params: RouteParams, robot_radius_m: float, world: StaticMap | None, log: dict
    ) -> None:
        self.world = world
        self.log = log
        super().__init__(params, robot_radius_m=robot_radius_m)

    def reset(self) -> None:
        super().reset()
        self._seeded = False
        self._seen_routes = 0

    def _seed(self, grid: Any) -> None:
        mem = self._memory(grid)
        cs = grid.cell_size_m
        w = self.world
        assert w is not None
        cen, rad = w.circles[:, 0:2], w.circles[:, 2]  # the box: every segment and disc
        xs = np.concatenate([w.segments[:, 0], w.segments[:, 2], cen[:, 0] - rad, cen[:, 0] + rad])
        ys = np.concatenate([w.segments[:, 1], w.segments[:, 3], cen[:, 1] - rad, cen[:, 1] + rad])
        i0, i1 = math.floor(xs.min() / cs) - 2, math.floor(xs.max() / cs) + 3
        j0, j1 = math.floor(ys.min() / cs) - 2, math.floor(ys.max() / cs) + 3
        mem.cover(i0, j0, i1, j1)
        half = 0.5 * cs * math.sqrt(2.0)
        for i in range(i0, i1):
            for j in range(j0, j1):
                c = ((i + 0.5) * cs, (j + 0.5) * cs)
                if point_clearance(c, w) < half and not mem.occ[i - mem.oi, j - mem.oj]:
                    mem.occ[i - mem.oi, j - mem.oj] = True
                    mem.stamp(i, j, +1)
        self._seeded = True

    def target(self, grid: Any, pose: Any, goal: Any, time_s: float) -> tuple[float, float]:
        if self.world is not None and not self._seeded and grid.center_cell is not None:
            self._seed(grid)
        if self.world is not None:
            self._forget_s = math.inf  # the oracle never forgets
        q = super().target(grid, pose, goal, time_s)
        if self.route_count != self._seen_routes:
            self._seen_routes = self.route_count
            assert self.route is not None
            self.log["routes"].append((time_s, self.route.tolist()))
        self.log["steps"].append((time_s, float(pose[0]), float(pose[1]), q[0], q[1]))
        return q


def _clear_seg(a: np.ndarray, b: np.ndarray, world: StaticMap, need: float) -> bool:
    n = max(2, math.ceil(float(np.hypot(*(b - a))) / 0.04) + 1)
    return all(point_clearance(a + t * (b - a), world) >= need for t in np.linspace(0.0, 1.0, n))


def taut(points: np.ndarray, world: StaticMap, need: float) -> float:
    """The route pulled taut (greedy line of sight at clearance ``need``); its length (m)."""
    dense = []
    for a, b in itertools.pairwise(points):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / 0.1))
        dense.extend(a + (b - a) * t for t in np.arange(n) / n)
    dense.append(points[-1])
    pts = np.asarray(dense)
    k, length = 0, 0.0
    while k < len(pts) - 1:
        j = k + 1
        for m in range(len(pts) - 1, k + 1, -1):
            if _clear_seg(pts[k], pts[m], world, need):
                j = m
                break
        length += float(np.hypot(*(pts[j] - pts[k])))
        k = j
    return length


def smoothed_length(xy: np.ndarray, n: int) -> float:
    """The length (m) of the path ``xy`` (T, 2) after a moving average over ``n`` samples,
    its first and last points kept."""
    ker = np.ones(n) / n
    sm = np.stack([np.convolve(xy[:, 0], ker, "valid"), np.convolve(xy[:, 1], ker, "valid")], 1)
    sm = np.vstack([xy[:1], sm, xy[-1:]])
    return polyline_length_m(sm)


def run(family: str, k: int, noise: bool, oracle: bool, overrides: dict[str, Any]) -> dict:
    sc, graph = generate_layout_and_graph(family, k, seed=0, noise=noise)
    log: dict[str, list] = {"routes": [], "steps": []}
    world_holder: dict[str, StaticMap] = {}

    def factory(name: str, spec: Any, scenario: Any, world_map: StaticMap) -> Planner:
        p = with_overrides(PFOAParams.navigator(), {"robot": scenario.robot, **overrides})
        pl = Planner(p, world_map=None)
        world_holder["w"] = world_map
        pl._s.route = _Logged(
            p.route, p.robot.radius_m, world_map if oracle else None, log
        )  # the planner's route stage, logged
        return pl

    res = run_inproc(
        sc, seed=k, planner="pfoa", graph=graph, stop=EarlyEnd(sc), planner_factory=factory
    )
    r = res.navigated[0]
    out: dict[str, Any] = {
        "family": family,
        "layout": k,
        "oracle": oracle,
        "success": bool(r.reached),
        "T_Tstar": r.t_over_tstar,
        "L_Lstar": r.l_over_lstar,
        "L_star": r.l_star_m,
        "clear": min(c for c in (r.min_clearance_m, r.min_wall_clearance_m) if c is not None),
        "contacts": r.collisions,
        "routes": len(log["routes"]),
    }
    traj = res.trajectory
    assert traj is not None
    xy = traj.state[:, 0, 0:2]
    end = xy.shape[0] if r.arrival_tick is None else int(r.arrival_tick) + 1
    xy = xy[:end]
    out["L"] = polyline_length_m(xy)
    dt = float(np.median(np.diff(traj.t_s))) if traj.t_s.size > 1 else 0.05
    for win_s in (0.25, 0.5, 1.0):
        n = max(1, round(win_s / dt))
        if xy.shape[0] > n:
            out[f"L_sm{win_s}"] = smoothed_length(xy, n)
    if oracle and log["routes"]:
        w = world_holder["w"]
        r0 = np.asarray(log["routes"][0][1])
        out["R0"] = polyline_length_m(r0)
        out["R0_taut"] = taut(r0, w, sc.robot.radius_m + 0.05 - 0.01)
        # the body's distance from the route it follows (the route adopted last before each tick)
        devs = []
        ri = 0
        routes = log["routes"]
        for t, x, y, _, _ in log["steps"][::5]:
            while ri + 1 < len(routes) and routes[ri + 1][0] <= t:
                ri += 1
            pts = np.asarray(routes[ri][1])
            a, e = pts[:-1], np.diff(pts, axis=0)
            ee = np.maximum((e * e).sum(axis=1), 1e-12)
            u = np.clip(((x - a[:, 0]) * e[:, 0] + (y - a[:, 1]) * e[:, 1]) / ee, 0, 1)
            devs.append(
                float(np.min(np.hypot(a[:, 0] + u * e[:, 0] - x, a[:, 1] + u * e[:, 1] - y)))
            )
        out["dev_mean"] = float(np.mean(devs)) if devs else None
    return out


def _count(text: str) -> int:
    n = int(text)
    if n < 0:
        raise argparse.ArgumentTypeError(f"wants a count >= 0, got {text}")
    return n


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layouts", type=_count, default=6)
    ap.add_argument("--first", type=_count, default=0)
    ap.add_argument("--families", nargs="*", choices=FAMILIES, default=list(FAMILIES))
    ap.add_argument("--noise", action="store_true")
    only = ap.add_mutually_exclusive_group()
    only.add_argument("--no-oracle", action="store_true")
    only.add_argument("--only-oracle", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="JSON value")
    a = ap.parse_args(argv)
    ov = parse_overrides(a.set)
    try:
        with_overrides(PFOAParams.navigator(), ov)  # a bad name or value fails before the runs
    except (ValueError, TypeError) as exc:
        raise SystemExit(f"--set: {exc}") from None
    modes = [True] if a.only_oracle else [False] if a.no_oracle else [False, True]
    for fam in a.families:
        for k in range(a.first, a.first + a.layouts):
            for oracle in modes:
                print(json.dumps(run(fam, k, a.noise, oracle, ov)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
