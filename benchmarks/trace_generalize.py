"""One episode of the generalization bench, traced tick by tick (docs/results.md §9.35).

The episode is the bench's own (``sim.layouts.generate_layout_and_graph(family, k, seed=0,
noise=…)``, ``EarlyEnd``, ``run_inproc(sc, seed=k, planner="pfoa", graph=graph, stop=…)``, the
record by ``sim.bench.generalize.episode_record``), with a planner that records, per step, the
pose it was handed, the rays, the look-ahead point, the route stage's state (routes adopted,
why each search started, searching or not, the progress along the route), the forces and the
command.  The true state comes from the run's trajectory; the nearest obstacle point (its
distance from the body's surface, its bearing in the body frame and the angle to the nearest
ray) from the scene's static map.

Prints the episode's record, every route adopted (time, reason, length, corners), every contact
begin, and a table of the steps (every ``--every`` s, every step in ``--from``/``--to`` and every
step that adopts a route): time; true x, y, yaw and speed; ``clear``, the distance from the body
to the nearest obstacle's centre line (a wall's face is its half thickness nearer), its body
bearing and that bearing's angle to the nearest ray; the nearest ray reading; the look-ahead
point; |F_att|, |F_rep|; ``mem``, the distance from that nearest obstacle point to the nearest
cell the route stage's memory holds (large: that part of the obstacle is not in the memory);
the routes adopted so far, whether a search runs, the progress along the route and why the
latest search started (``ADOPT#n``, ``search(reason)`` where it happens).  ``--json`` writes the
full log (steps with the rays, routes with the memory's cells) instead of the step table.

    PYTHONPATH=. .venv/bin/python benchmarks/trace_generalize.py trap 24 [--noise] \
        [--every 0.25] [--from 1.5 --to 2.5] [--set KEY=VALUE] [--json D.json]
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory

from pfoa.geometry import StaticMap
from pfoa.params import PFOAParams, with_overrides
from pfoa.planner import Planner
from sim.bench.generalize import EarlyEnd, GeneralizeTask, episode_record
from sim.layouts import FAMILIES, generate_layout_and_graph
from sim.runner import run_inproc


@dataclass
class Trace:
    """What :func:`trace` returns: the episode's record, the scene's map and the logs."""

    record: dict[str, Any]
    world: StaticMap
    radius_m: float
    goal: tuple[float, float]
    steps: list[dict[str, Any]] = field(default_factory=list)
    routes: list[dict[str, Any]] = field(default_factory=list)  # one per route adopted
    contacts: list[float] = field(default_factory=list)  # contact begin times (s)
    true_t: np.ndarray | None = None  # the trajectory's times and states (x, y, yaw, vx, vy, ω)
    true_state: np.ndarray | None = None


class TracedPlanner(Planner):
    """The navigator, logging each step into ``log`` (a :class:`Trace`)."""

    def __init__(self, params: PFOAParams, log: Trace) -> None:
        super().__init__(params)
        self.log = log
        self._routes_seen = 0
        self._plans_seen = 0

    def step(self, ranges_m: Any, pose: Any, goal: Any, dt: float, **kw: Any) -> Any:
        cmd = super().step(ranges_m, pose, goal, dt, **kw)
        ctx, rt, d = self._ctx, self.route, cmd.diagnostics
        row: dict[str, Any] = {
            "t": ctx.t_s,
            "pose": (float(pose[0]), float(pose[1]), float(pose[2])),
            "ranges": [float(r) for r in np.asarray(ranges_m, dtype=float)],
            "target": (float(ctx.target[0]), float(ctx.target[1])),
            "f_att": float(d.f_att) if d is not None else math.nan,
            "f_rep": float(d.f_rep) if d is not None else math.nan,
            "f_total": float(d.f_total) if d is not None else math.nan,
            "mode": str(d.mode.name) if d is not None else "",
            "cmd": (float(cmd.vx), float(cmd.vy), float(cmd.omega)),
        }
        if rt is not None:
            row["mem_gap"] = _memory_gap(rt, self.log.world, row["pose"])
            row.update(
                route_count=rt.route_count,
                plan_count=rt.plan_count,
                searching=rt.searching,
                progress=rt.progress_m,
                reason=rt.last_reason,
            )
            if rt.plan_count != self._plans_seen:
                self._plans_seen = rt.plan_count
                row["search_started"] = rt.last_reason
            if rt.route_count != self._routes_seen and rt.route is not None:
                self._routes_seen = rt.route_count
                pts = rt.route
                seg = np.diff(pts, axis=0)
                mem = rt._mem
                occ = []
                if mem is not None and rt._cell_m is not None:
                    ii, jj = np.nonzero(mem.occ)
                    occ = (
                        ((np.stack([ii + mem.oi, jj + mem.oj], 1) + 0.5) * rt._cell_m)
                        .round(3)
                        .tolist()
                    )
                self.log.routes.append(
                    {
                        "t": ctx.t_s,
                        "reason": rt.last_reason,
                        "length_m": float(np.hypot(seg[:, 0], seg[:, 1]).sum()),
                        "points": pts.round(3).tolist(),
                        "occupied": occ,
                    }
                )
                row["adopted"] = rt.route_count
        self.log.steps.append(row)
        return cmd


def _memory_gap(rt: Any, world: StaticMap, pose: tuple[float, float, float]) -> float:
    """The distance (m) from the scene's point nearest the robot to the nearest cell the route
    stage's memory holds occupied (inf: none held)."""
    mem, cs = rt._mem, rt._cell_m
    if mem is None or cs is None:
        return math.inf
    ii, jj = np.nonzero(mem.occ)
    if ii.size == 0:
        return math.inf
    px, py, _ = nearest_obstacle(world, pose[0], pose[1])
    cx, cy = (ii + mem.oi + 0.5) * cs, (jj + mem.oj + 0.5) * cs
    return float(np.hypot(cx - px, cy - py).min())


def nearest_obstacle(world: StaticMap, x: float, y: float) -> tuple[float, float, float]:
    """The nearest point (px, py) of ``world`` to (x, y) and its distance (m)."""
    best = (math.inf, x, y)
    for x1, y1, x2, y2 in world.segments.tolist():
        ex, ey = x2 - x1, y2 - y1
        ee = ex * ex + ey * ey
        u = 0.0 if ee <= 0.0 else min(max(((x - x1) * ex + (y - y1) * ey) / ee, 0.0), 1.0)
        px, py = x1 + u * ex, y1 + u * ey
        best = min(best, (math.hypot(px - x, py - y), px, py))
    for cx, cy, r in world.circles.tolist():
        dc = math.hypot(x - cx, y - cy)
        if dc > 0.0:
            px, py = cx + (x - cx) * r / dc, cy + (y - cy) * r / dc
            best = min(best, (abs(dc - r), px, py))
    return best[1], best[2], best[0]


def trace(
    family: str, k: int, noise: bool = False, overrides: dict[str, Any] | None = None
) -> Trace:
    """The bench's episode ``family`` ``k`` with every planner step logged."""
    sc, graph = generate_layout_and_graph(family, k, seed=0, noise=noise)
    holder: dict[str, Trace] = {}

    def factory(name: str, spec: Any, scenario: Any, world_map: StaticMap) -> Planner:
        p = with_overrides(PFOAParams.navigator(), {"robot": scenario.robot, **(overrides or {})})
        log = Trace({}, world_map, scenario.robot.radius_m, tuple(spec.goal))  # type: ignore[arg-type]
        holder["log"] = log
        return TracedPlanner(p, log)

    stop = EarlyEnd(sc)
    res = run_inproc(sc, seed=k, planner="pfoa", graph=graph, stop=stop, planner_factory=factory)
    log = holder["log"]
    task = GeneralizeTask(family, k, ("pfoa",), seed=0, noise=noise)
    log.record = episode_record(res, task, "pfoa")
    log.record["ended_early"] = stop.reason
    log.contacts = [
        float(ev["time_s"])
        for ev in res.events
        if ev.get("type") == "contact" and ev.get("kind") == "begin"
    ]
    if res.trajectory is not None:
        log.true_t = res.trajectory.t_s
        log.true_state = res.trajectory.state[:, 0, :]
    return log


def _true_at(log: Trace, t: float) -> np.ndarray | None:
    if log.true_t is None or log.true_state is None:
        return None
    i = int(np.clip(np.searchsorted(log.true_t, t - 1e-9), 0, log.true_t.size - 1))
    out: np.ndarray = log.true_state[i]
    return out


def step_table(log: Trace, every_s: float, t0: float, t1: float) -> list[str]:
    """The steps as text lines: every ``every_s`` s, and every step within [t0, t1]."""
    rays = None
    out = [
        "   t     x      y    yaw°  v m/s  clear  brg°  ray°  min ray  tgt x  tgt y  "
        "|Fatt| |Frep| mem m route srch  s m   reason"
    ]
    last = -math.inf
    for row in log.steps:
        t = row["t"]
        if not (t0 <= t <= t1) and t - last < every_s - 1e-9 and "adopted" not in row:
            continue
        last = t
        st = _true_at(log, t)
        x, y, yaw = row["pose"] if st is None else (float(st[0]), float(st[1]), float(st[2]))
        v = 0.0 if st is None else math.hypot(float(st[3]), float(st[4]))
        px, py, dist = nearest_obstacle(log.world, x, y)
        brg = math.degrees(math.atan2(py - y, px - x) - yaw) % 360.0
        if rays is None:
            n = len(row["ranges"])
            rays = [360.0 * i / n for i in range(n)]
        off = min(min(abs(brg - a), 360.0 - abs(brg - a)) for a in rays)
        rmin = min(row["ranges"])
        tx, ty = row["target"]
        mark = f" ADOPT#{row['adopted']}" if "adopted" in row else ""
        if "search_started" in row:
            mark += f" search({row['search_started']})"
        out.append(
            f"{t:6.2f} {x:6.3f} {y:6.3f} {math.degrees(yaw) % 360:5.0f} {v:5.2f}"
            f" {dist - log.radius_m:6.3f} {brg:5.0f} {off:5.0f} {rmin:7.3f}"
            f" {tx:6.2f} {ty:6.2f} {row['f_att']:6.2f} {row['f_rep']:6.2f}"
            f" {row.get('mem_gap', math.inf):5.2f}"
            f" {row.get('route_count', 0):5d} {int(row.get('searching', False)):4d}"
            f" {row.get('progress', 0.0):5.2f} {row.get('reason', '')}{mark}"
        )
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("family", choices=FAMILIES)
    ap.add_argument("layout", type=int)
    ap.add_argument("--noise", action="store_true")
    ap.add_argument("--every", type=float, default=0.5, help="the step table's period (s)")
    ap.add_argument("--from", dest="t0", type=float, default=math.inf)
    ap.add_argument("--to", dest="t1", type=float, default=-math.inf)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="JSON value")
    ap.add_argument("--json", default="", help="write the full log here")
    ap.add_argument("--no-routes", action="store_true", help="no route lines")
    a = ap.parse_args(argv)
    log = trace(a.family, a.layout, a.noise, parse_overrides(a.set))
    rec = {k: log.record[k] for k in ("success", "time_s", "time_limit_s", "t_over_tstar")}
    rec.update({k: log.record[k] for k in ("l_over_lstar", "contacts", "min_clearance_m")})
    rec["ended_early"] = log.record["ended_early"]
    print(json.dumps(rec))
    print("goal", log.goal, "contacts begin at", log.contacts)
    if not a.no_routes:
        for r in log.routes:
            pts = " ".join(f"({u:.2f},{v:.2f})" for u, v in r["points"])
            print(f"route t {r['t']:.2f} {r['reason']:9s} {r['length_m']:.2f} m: {pts}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"record": log.record, "steps": log.steps, "routes": log.routes}, fh)
    else:
        print("\n".join(step_table(log, a.every, a.t0, a.t1)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
