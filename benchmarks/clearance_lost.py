"""Where a generalization run's lost clearance goes (docs/results.md §9.43): the run traced
(``benchmarks/trace_generalize.py``, the bench's own episode) and, at the step of its minimum
clearance (true state, robot surface to the nearest obstacle or arena wall):

* ``mem_gap`` / ``mem_gap_before``: the distance from the scene's point nearest the robot to the
  nearest cell the route stage's memory holds, at the minimum and 0.3 s before it (large: that
  part of the obstacle had not been seen — no route or margin can keep off it);
* ``route_clear``: the true clearance of the route in force within 0.6 m of the robot (what the
  route itself keeps there); ``route_offset``: the robot's distance from that route;
* ``look_clear``: the true clearance of the straight line from the robot to its look-ahead point;
* ``speed`` (m/s) and ``frep`` (|F_rep|) at the minimum.

Input: JSON lines with ``family``, ``layout``, ``noise`` (e.g. ``clearance_ceiling.py --out``'s,
which also carry ``ceiling_m``); one JSON line out per run.  ``--set KEY=VALUE`` overrides a
navigator parameter.

    PYTHONPATH=. .venv/bin/python benchmarks/clearance_lost.py < RUNS.jsonl > LOST.jsonl
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import trace_generalize as tg  # benchmarks/ is the script's directory
from bench_start_offsets import parse_overrides

from sim import metrics as m
from sim.layouts import generate_layout
from sim.scenario import Scenario

FloatArray = npt.NDArray[np.float64]


def _clear(sc: Scenario, pts: FloatArray) -> FloatArray:
    out: FloatArray = (
        np.minimum(m.obstacle_clearance_m(pts, sc.obstacles), m.wall_clearance_m(pts, sc.field))
        - sc.robot.radius_m
    )
    return out


def _dense(a: FloatArray, b: FloatArray, step_m: float = 0.01) -> FloatArray:
    n = max(2, int(float(np.hypot(*(b - a))) / step_m) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    out: FloatArray = a[None] * (1.0 - t) + b[None] * t
    return out


def route_clearance_near(sc: Scenario, route: FloatArray, q: FloatArray, reach_m: float) -> float:
    """The route's least true clearance within ``reach_m`` of q (inf: no part that near)."""
    best = math.inf
    for a, b in itertools.pairwise(route):
        p = _dense(a, b)
        near = np.hypot(p[:, 0] - q[0], p[:, 1] - q[1]) <= reach_m
        if near.any():
            best = min(best, float(_clear(sc, p[near]).min()))
    return best


def offset(route: FloatArray, q: FloatArray) -> float:
    """Distance from q to the polyline ``route``."""
    best = math.inf
    for a, b in itertools.pairwise(route):
        e = b - a
        u = min(max(float((q - a) @ e) / max(float(e @ e), 1e-12), 0.0), 1.0)
        best = min(best, float(np.hypot(*(q - a - u * e))))
    return best


def lost(family: str, k: int, noise: bool, overrides: dict[str, Any] | None = None) -> dict:
    log = tg.trace(family, k, noise, overrides)
    sc = generate_layout(family, k)
    assert log.true_state is not None and log.true_t is not None
    st, tt = log.true_state, log.true_t
    c = _clear(sc, st[:, :2])
    i = int(np.argmin(c))
    tmin, q = float(tt[i]), st[i, :2]
    steps = log.steps
    si = min(range(len(steps)), key=lambda j: abs(steps[j]["t"] - tmin))
    s, sb = steps[si], steps[max(si - 6, 0)]  # the step of the minimum and 0.3 s before it
    routes = [r for r in log.routes if r["t"] <= s["t"] + 1e-9]
    route = np.asarray(routes[-1]["points"]) if routes else None
    return {
        "family": family,
        "layout": k,
        "noise": noise,
        "run": round(float(c[i]), 3),
        "t": round(tmin, 2),
        "at": [round(float(q[0]), 2), round(float(q[1]), 2)],
        "speed": round(float(np.hypot(st[i, 3], st[i, 4])), 2),
        "mem_gap": round(s.get("mem_gap", math.inf), 2),
        "mem_gap_before": round(sb.get("mem_gap", math.inf), 2),
        "route_clear": None if route is None else round(route_clearance_near(sc, route, q, 0.6), 3),
        "route_offset": None if route is None else round(offset(route, q), 3),
        "look_clear": round(float(_clear(sc, _dense(q, np.asarray(s["target"]))).min()), 3),
        "frep": round(s["f_rep"], 2),
    }


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="JSON value")
    a = ap.parse_args(argv)
    ov = parse_overrides(a.set)
    for line in sys.stdin:
        r = json.loads(line)
        out = lost(r["family"], int(r["layout"]), bool(r["noise"]), ov)
        if "ceiling_m" in r:
            out["ceiling"] = r["ceiling_m"]
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
