"""The rooms' dead ends, per failing run (docs/results.md §9.46): when the robot enters the
dead-end room, when it adopts the way back, and the earliest the room could be known closed at
all.

A ``rooms`` layout is a cross of walls (a vertical one at x_m, a horizontal one at y_m) with
gaps; the runs this reads are the ones whose start room (bottom left) leads on only through the
top left, the navigator having taken the gap into the bottom-right room, whose upper wall runs
unbroken from the junction to the arena's east wall.  For each run, traced
(``benchmarks/trace_generalize.py``, the bench's own episode, its record equal to the bench's):

* ``enter_s``: the first step the true x is beyond x_m + 0.2 m (inside the dead-end room);
* ``back_s``: the first route adopted after that which goes back west of x_m − 0.5 m (the way
  back), the robot's position and speed then, and the route's length;
* ``seen_s``: the first step at which both points that close the room's last 0.5 m — (6.5, y_m)
  on its upper wall and (7.0, y_m − 0.5) on the arena wall — lie within the IR's 2 m of the
  robot on the path it drove (an ideal all-round sensor; nothing closer can tell a 0.5 m gap at
  the corner from a wall), and ``seen_best_s``, the same from the entry point driving straight at
  0.6 m/s to the nearest such point;
* ``bound_s``: ``seen_best_s`` + the shortest way (the bench's visibility graph, L*'s) from that
  point to the goal at 0.6 m/s, with no time to turn: the earliest any navigator that entered the
  room when this one did could arrive; against ``limit_s``, the layout's limit.

    PYTHONPATH=. .venv/bin/python benchmarks/rooms_dead_end.py [--runs 7,30,34,37] [--noise]
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory
from trace_generalize import trace

from sim.layouts import generate_layout_and_graph

RANGE_M = 2.0  # the IR's d_max
SPEED_MPS = 0.6  # the navigator's top speed
WIDTH_M = 7.0  # the generated layouts' arena


def sees_the_corner(x: Any, y: Any, ym: float) -> Any:
    """Whether an all-round sensor of ``RANGE_M`` at (x, y) reaches both points that close the
    dead-end room's last 0.5 m: (6.5, ym) on its upper wall and (7.0, ym − 0.5) on the arena
    wall (arrays or floats)."""
    return (np.hypot(x - (WIDTH_M - 0.5), y - ym) <= RANGE_M) & (
        np.hypot(x - WIDTH_M, y - (ym - 0.5)) <= RANGE_M
    )


def dead_end(k: int, noise: bool, overrides: dict[str, Any]) -> dict[str, Any]:
    sc, graph = generate_layout_and_graph("rooms", k, seed=0, noise=noise)
    segs = sc.obstacles.segments
    xm = segs[0][0]
    ym = next(s[1] for s in segs if s[1] == s[3] and s[2] == WIDTH_M)
    tr = trace("rooms", k, noise, overrides)
    assert tr.true_t is not None and tr.true_state is not None
    t, xy, v = tr.true_t, tr.true_state[:, :2], tr.true_state[:, 3:5]
    out: dict[str, Any] = {"layout": k, "noise": noise, "success": tr.record["success"]}
    out["limit_s"] = tr.record["time_limit_s"]
    inside = np.flatnonzero(xy[:, 0] > xm + 0.2)
    if inside.size == 0:
        return out  # never entered the bottom-right room
    ie = int(inside[0])
    out["enter_s"] = float(t[ie])
    back = next(
        (r for r in tr.routes if r["t"] > t[ie] and min(p[0] for p in r["points"]) < xm - 0.5),
        None,
    )
    if back is not None:
        ib = min(int(np.searchsorted(t, back["t"])), len(t) - 1)
        out["back_s"] = back["t"]
        out["back_at"] = [round(float(xy[ib, 0]), 2), round(float(xy[ib, 1]), 2)]
        out["back_speed_mps"] = round(float(np.hypot(*v[ib])), 2)
        out["back_length_m"] = round(back["length_m"], 2)
    seen = np.flatnonzero(sees_the_corner(xy[:, 0], xy[:, 1], ym))
    if seen.size:
        out["seen_s"] = float(t[seen[0]])
    gx, gy = np.meshgrid(
        np.arange(xm + 0.3, WIDTH_M - 0.25, 0.02), np.arange(0.25, ym - 0.25, 0.02)
    )
    ok = sees_the_corner(gx, gy, ym)
    d = np.where(ok, np.hypot(gx - xy[ie, 0], gy - xy[ie, 1]), math.inf)
    j = np.unravel_index(int(np.argmin(d)), d.shape)
    p = (float(gx[j]), float(gy[j]))
    out["seen_best_s"] = round(float(t[ie] + d[j] / SPEED_MPS), 2)
    out["seen_best_at"] = [round(p[0], 2), round(p[1], 2)]
    length, _ = graph.shortest_path(p, tr.goal)
    out["bound_s"] = round(out["seen_best_s"] + length / SPEED_MPS, 2)
    return out


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", default="7,30,34,37", help="rooms layouts, comma-separated")
    ap.add_argument("--noise", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="JSON value")
    a = ap.parse_args(argv)
    ov = parse_overrides(a.set)
    for k in (int(x) for x in a.runs.split(",")):
        print(json.dumps(dead_end(k, a.noise, ov)), flush=True)


if __name__ == "__main__":
    main()
