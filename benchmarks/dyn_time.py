"""Where a dynamic-bench run's time goes: its excess over the line at top speed, per mechanism.

Re-runs dynamic-bench episodes in this process exactly as ``pfoa-soccer bench dynamic`` does
(:func:`sim.bench.dynamic.dynamic_scenario`, world seed = episode), checks each re-run against
the recorded episode, and splits every navigated robot's time to its arrival, tick by tick
(true states; V = the robot's top speed):

    dt = dp/V + (ds − dp)/V + (dt − ds/V)        ds: distance driven, dp: goal distance gained

— the line at top speed, the **detour** (driving not toward the goal) and the **slowness**
(driving below V).  For a PFOA planner the slowness is split by the stage that took the speed
away in that step — the translation law (eq. 15's v = g·‖F_total‖ with the stopping cap and
the goal braking: ``law``, on the final approach within ``--approach-m`` of the goal
``approach``), the velocity lag and the goal-turn cap (``lag``), the reciprocal velocity layer
(``layer``), and the drive not yet at the command (``drive``); the detour likewise, by the
goal-ward part each stage's direction loses — ds·(cos θ_before − cos θ_after), θ a direction's
angle off the goal's: the route's look-ahead point (``route``, from the goal's own direction),
the attraction's direction (``steer``: turned at most ``steering.steer_rate_radps`` toward the
look-ahead point), the translation law's velocity (``forces``: the repulsion's and damping's
part of the driving force), the layer's answer (``layer``) and the motion (``drive``).  Each is
also split by what was near (a mover driving at the robot — its own velocity's part toward
it above 0.1 m/s, ``chasing mover`` —, else the nearest body within ``--near-m`` of the robot's
surface: a mover, a peer, the field's wall, nothing).  ``chased_s``: time with a mover within
``--near-m`` driving at the robot (its own velocity toward it) faster than 0.1 m/s;
``chased_excess``: its time over the line then; ``chased_ahead_s``: of it, the robot driving
within 45° of the mover's own direction (fleeing ahead of it).  ``fleeing_s``: time near a
mover with the translation law's velocity more than 90° off the look-ahead point
(``fleeing_forces``: the rays' eq. 8, the grid term's and the weighted repulsion's sizes, and
eq. 14's weight, then).  The route's replans are counted by reason, with the length of each
route adopted over the straight distance left.

    .venv/bin/python benchmarks/dyn_time.py --episodes-jsonl DIR/episodes.jsonl \\
        --runs 27:y2 7:y1 [--method pfoa] [--movers 10] [--json OUT.json]

``--runs EPISODE:ROBOT ...`` (or ``--worst N``: the N slowest arrived runs of the method;
``--all``: every run).  ``--set KEY=VALUE ...``: planner overrides (the re-run's own metrics
are then reported).  A summary goes to stderr: each part's mean seconds per run (in brackets,
its share near a chasing mover) over the arrived runs, the ``--tail`` slowest and the rest
(``--from-json FILE``: the summary of an earlier ``--json`` file alone).

``--pair A B``: method A against method B in the episodes.jsonl alone (no re-run): their T/T*
quantiles, the difference of the means by rank band, the ``--worst`` (10) largest excesses of
A over B in the same episode and robot.

    .venv/bin/python benchmarks/dyn_time.py --episodes-jsonl DIR/episodes.jsonl --pair pfoa apf
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory

from sim.bench.dynamic import dynamic_scenario
from sim.bench.episode import episode_metrics
from sim.loop import Frame, Observer, PlannerSource, RecorderObserver, TickCommands, TickLoop
from sim.recorder import Recorder
from sim.runner import make_planners

FIELD_HALF_M = (6.0, 4.5)  # the dynamic bench's field walls (sim.bench.dynamic)
BODY_R_M = 0.2  # every robot and mover's radius on the dynamic bench


class Tape(Observer):
    """Per tick: every body's true state; per navigated robot the step's stage speeds."""

    def __init__(self, ids: list[str]) -> None:
        self.ids = ids
        self.t: list[float] = []
        self.state: list[list[tuple[float, float, float, float]]] = []
        self.steps: dict[str, list[dict[str, Any]]] = {}
        self.cur: dict[str, dict[str, Any]] = {}  # robot → this tick's step record
        self.events: dict[str, list[tuple[float, str, Any]]] = {}

    def on_commands(
        self, frame: Frame, commands: TickCommands, arrived: Mapping[str, float]
    ) -> None:
        self.t.append(frame.time_s)
        tr = frame.truth
        self.state.append([(tr[i].x_m, tr[i].y_m, tr[i].vx_mps, tr[i].vy_mps) for i in self.ids])
        for rid, row in self.cur.items():
            d = commands.diagnostics.get(rid)
            row["mode"] = str(getattr(d, "mode", "")) if d is not None else "off"
            self.steps.setdefault(rid, []).append({"row": len(self.t) - 1, **row})
        self.cur = {}


def install(tape: Tape, planners: Mapping[str, Any]) -> list[tuple[Any, str, Any]]:
    """Hook the translation law, the velocity layer and the route of each PFOA planner."""
    from pfoa.peer_stage import PeerStage
    from pfoa.route import RouteLayer
    from pfoa.stopping import TranslationLaw

    owner: dict[int, str] = {}
    for rid, p in planners.items():
        s = getattr(p, "_s", None)
        if s is None:
            continue
        for part in (s.translation, s.peers, s.route, s.steer, *s.repulsions, s.weighting):
            if part is not None:
                owner[id(part)] = rid
        owner[id(p)] = rid
    saved: list[tuple[Any, str, Any]] = []

    def hook(cls: Any, name: str, make: Any) -> None:
        orig = getattr(cls, name)
        saved.append((cls, name, orig))
        setattr(cls, name, make(orig))

    def row(obj: Any) -> dict[str, Any] | None:
        rid = owner.get(id(obj))
        return None if rid is None else tape.cur.setdefault(rid, {})

    def law(orig: Any) -> Any:
        def velocity(self: Any, ctx: Any, fx: float, fy: float, *a: Any, **k: Any) -> Any:
            v = orig(self, ctx, fx, fy, *a, **k)
            r = row(self)
            if r is not None:
                r["law"] = math.hypot(*v)
                r["law_v"] = v
                r["goal_m"] = ctx.goal_dist_m
                r["pose"] = (ctx.x_m, ctx.y_m)
                r["target"] = tuple(ctx.target)
            return v

        return velocity

    def layer(orig: Any) -> Any:
        def velocity(self: Any, ctx: Any, pvx: float, pvy: float, *a: Any, **k: Any) -> Any:
            v = orig(self, ctx, pvx, pvy, *a, **k)
            r = row(self)
            if r is not None and "law" in r:
                r["pre"] = math.hypot(pvx, pvy)
                r["out"] = math.hypot(*v)
                r["out_v"] = v
            return v

        return velocity

    def request(orig: Any) -> Any:
        def _request(self: Any, reason: str, time_s: float) -> None:
            rid = owner.get(id(self))
            if rid is not None and not self._pending and self._search is None:
                tape.events.setdefault(rid, []).append((time_s, reason, None))
            orig(self, reason, time_s)

        return _request

    def advance(orig: Any) -> Any:
        def _advance(self: Any, mem: Any, cs: float, x: float, y: float, time_s: float) -> None:
            before = self._line
            orig(self, mem, cs, x, y, time_s)
            rid = owner.get(id(self))
            if rid is not None and self._line is not None and self._line is not before:
                gx, gy = self._search_goal
                tape.events.setdefault(rid, []).append(
                    (time_s, "route", (self._length_m, math.hypot(gx - x, gy - y)))
                )

        return _advance

    def steer(orig: Any) -> Any:
        def direction(self: Any, sector: Any, yaw: float, fax: float, fay: float, dt: float) -> Any:
            ang = orig(self, sector, yaw, fax, fay, dt)
            r = row(self)
            if r is not None:
                r["att_v"] = (fax, fay) if ang is None else (math.cos(ang), math.sin(ang))
            return ang

        return direction

    for cls in {type(p._s.steer) for p in planners.values() if getattr(p, "_s", None)}:
        hook(cls, "direction", steer)

    def term(key: str) -> Any:
        def make(orig: Any) -> Any:
            def force(self: Any, ctx: Any) -> Any:
                f = orig(self, ctx)
                r = row(self)
                if r is not None:
                    r[key] = f
                    if key == "f_rep_w":
                        r["w"] = ctx.rep_weight
                return f

            return force

        return make

    from pfoa.terms.grid_gap import GridGapRepulsion
    from pfoa.terms.ray_repulsion import RayRepulsion
    from pfoa.terms.risk_weighting import RiskWeighting

    for cls, key in ((RayRepulsion, "f_ray"), (GridGapRepulsion, "f_grid")):
        hook(cls, "force", term(key))
    hook(RiskWeighting, "force", term("f_rep_w"))
    hook(TranslationLaw, "velocity", law)
    hook(PeerStage, "velocity", layer)
    hook(RouteLayer, "_request", request)
    hook(RouteLayer, "_advance", advance)
    return saved


def run(
    method: str, k_movers: int, episode: int, overrides: Mapping[str, Any] | None = None
) -> tuple[dict[str, Any], Tape, Any]:
    """One episode as the bench runs it (each planner made with ``overrides``), taped."""
    from pfoa import make_planner
    from sim.world import World

    sc = dynamic_scenario(k_movers, episode, method=method)
    world = World(sc, seed=episode)
    obs = world.reset(seed=episode)

    def factory(name: str, spec: Any, scen: Any, wm: Any) -> Any:
        return make_planner(
            name, robot=scen.robot, world_map=wm, paper_mode=scen.paper_mode, **(overrides or {})
        )

    source = PlannerSource(sc, make_planners(sc, world, None, factory if overrides else None))
    recorder = Recorder(sc, seed=episode, planner=None)
    tape = Tape(list(sc.robot_ids))
    saved = install(tape, source.planners)
    try:
        TickLoop(world, obs, source, [RecorderObserver(recorder), tape]).run()
    finally:
        for cls, name, orig in reversed(saved):
            setattr(cls, name, orig)
    return episode_metrics(recorder.finish()), tape, sc


def near_kind(tape: Tape, r: int, i: int, nav_ids: set[str], near_m: float) -> str:
    """The nearest body within ``near_m`` of robot i's surface at row r: mover, peer, wall."""
    x, y = tape.state[r][i][:2]
    best, kind = near_m, "open"
    wall = min(FIELD_HALF_M[0] - abs(x), FIELD_HALF_M[1] - abs(y)) - BODY_R_M
    if wall < best:
        best, kind = wall, "wall"
    for j, oid in enumerate(tape.ids):
        if j == i:
            continue
        ox, oy = tape.state[r][j][:2]
        g = math.hypot(ox - x, oy - y) - 2 * BODY_R_M
        if g < best:
            best, kind = g, ("peer" if oid in nav_ids else "mover")
    return kind


def chaser(tape: Tape, r: int, i: int, near_m: float, closing_mps: float) -> tuple[float, float]:
    """A mover within ``near_m`` of robot i's surface at row r driving at it (its velocity's
    part toward the robot) faster than ``closing_mps``: (that speed, cos of the robot's velocity
    off the mover's); else (0, nan)."""
    x, y, vx, vy = tape.state[r][i]
    best: tuple[float, float] = (0.0, math.nan)
    for j, oid in enumerate(tape.ids):
        if j == i or not oid.startswith("m"):
            continue
        ox, oy, ovx, ovy = tape.state[r][j]
        d = math.hypot(ox - x, oy - y)
        if d - 2 * BODY_R_M >= near_m or d < 1e-9:
            continue
        closing = (ovx * (x - ox) + ovy * (y - oy)) / d  # the mover's own speed at the robot
        if closing > closing_mps and closing > best[0]:
            best = (closing, _cos(vx, vy, ovx, ovy, math.nan))
    return best


def account(
    tape: Tape,
    rid: str,
    goal: tuple[float, float],
    t_end: float,
    v_top: float,
    nav_ids: set[str],
    near_m: float,
    approach_m: float,
) -> dict[str, Any]:
    """The run's time to its arrival split as in the module's docstring (seconds)."""
    i = tape.ids.index(rid)
    steps = {s["row"]: s for s in tape.steps.get(rid, [])}
    out: dict[str, float] = {}
    by_near: dict[str, dict[str, float]] = {}

    def add(key: str, v: float, near: str) -> None:
        out[key] = out.get(key, 0.0) + v
        b = by_near.setdefault(near, {})
        b[key] = b.get(key, 0.0) + v

    driven = 0.0
    flee: list[dict[str, Any]] = []
    for r in range(1, len(tape.t)):
        if tape.t[r - 1] >= t_end - 1e-9:
            break
        dt = tape.t[r] - tape.t[r - 1]
        x0, y0 = tape.state[r - 1][i][:2]
        x1, y1 = tape.state[r][i][:2]
        ds = math.hypot(x1 - x0, y1 - y0)
        driven += ds
        dp = math.hypot(goal[0] - x0, goal[1] - y0) - math.hypot(goal[0] - x1, goal[1] - y1)
        near = near_kind(tape, r - 1, i, nav_ids, near_m)
        closing, along = chaser(tape, r - 1, i, near_m, 0.1)
        if closing > 0.0:
            near = "chasing mover"  # a mover drives at the robot
        add("line", dp / v_top, near)
        if closing > 0.0:  # the time over the line then, and how it flees
            add("chased_s", dt, near)
            add("chased_excess", dt - dp / v_top, near)
            if along == along and along > 0.7:
                add("chased_ahead_s", dt, near)
        st = steps.get(r - 1)
        detour = (ds - dp) / v_top
        if st is not None and "target" in st:
            # the goal-ward part lost at each stage: ds·(cos of the stage before − cos after)
            px, py = st["pose"]
            gx, gy = goal[0] - px, goal[1] - py
            c_target = _cos(st["target"][0] - px, st["target"][1] - py, gx, gy)
            c_att = _cos(*st.get("att_v", st["law_v"]), gx, gy, c_target)
            c_law = _cos(*st["law_v"], gx, gy, c_att)
            c_out = _cos(*st.get("out_v", st["law_v"]), gx, gy, c_law)
            add("detour_route", ds * (1.0 - c_target) / v_top, near)
            add("detour_steer", ds * (c_target - c_att) / v_top, near)
            add("detour_forces", ds * (c_att - c_law) / v_top, near)
            add("detour_layer", ds * (c_law - c_out) / v_top, near)
            add("detour_drive", detour - ds * (1.0 - c_out) / v_top, near)
        else:
            add("detour", detour, near)
        v_true = ds / dt
        if st is not None and "law" in st:
            law = min(st["law"], v_top)
            pre = st.get("pre", law)
            lay = st.get("out", pre)
            parts = {
                "slow_approach" if st["goal_m"] < approach_m else "slow_law": v_top - law,
                "slow_lag": law - pre,
                "slow_layer": pre - lay,
                "slow_drive": lay - v_true,
            }
        elif st is not None:  # held at the goal (ARRIVED) before the recorded arrival
            parts = {"slow_held": v_top - v_true}
        else:
            parts = {"slow": v_top - v_true}
        for k, v in parts.items():
            add(k, v * dt / v_top, near)
        add("stopped_s", dt if v_true < 0.05 else 0.0, near)
        if st is not None and "target" in st and near in ("mover", "chasing mover"):
            px, py = st["pose"]
            back = _cos(*st["law_v"], st["target"][0] - px, st["target"][1] - py, 1.0) < 0.0
            if back:  # the translation law drives away from the look-ahead point
                flee.append(st)
                add("fleeing_s", dt, near)
    ev = tape.events.get(rid, [])
    reasons: dict[str, int] = {}
    for t, reason, _ in ev:
        if t < t_end and reason != "route":
            reasons[reason] = reasons.get(reason, 0) + 1
    routes = [(round(t, 2), round(a[0], 2), round(a[1], 2)) for t, k, a in ev if k == "route"]
    forces: dict[str, float] = {}
    for st in flee:  # the forces' sizes while fleeing (means)
        for k in ("f_ray", "f_grid", "f_rep_w"):
            if k in st:
                forces[k] = forces.get(k, 0.0) + math.hypot(*st[k]) / len(flee)
        forces["w"] = forces.get("w", 0.0) + st.get("w", 1.0) / len(flee)
    return {
        "fleeing_forces": {k: round(v, 3) for k, v in forces.items()},
        "seconds": {k: round(v, 2) for k, v in sorted(out.items())},
        "by_near": {
            n: {k: round(v, 2) for k, v in sorted(d.items())} for n, d in sorted(by_near.items())
        },
        "driven_m": round(driven, 2),
        "replans": reasons,
        "routes": [r for r in routes if r[0] < t_end],
    }


def _cos(ax: float, ay: float, bx: float, by: float, none: float = 1.0) -> float:
    """cos of the angle between a and b (``none`` when a is zero)."""
    na, nb = math.hypot(ax, ay), math.hypot(bx, by)
    return (ax * bx + ay * by) / (na * nb) if na > 1e-9 and nb > 1e-9 else none


def parse_runs(spec: list[str]) -> list[tuple[int, str]]:
    out = []
    for s in spec:
        e, r = s.split(":")
        out.append((int(e), r))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes-jsonl", default=None)
    ap.add_argument("--method", default="pfoa")
    ap.add_argument("--movers", type=int, default=10)
    ap.add_argument("--runs", nargs="*", default=None, help="EPISODE:ROBOT ...")
    ap.add_argument("--worst", type=int, default=None, help="the N slowest arrived runs")
    ap.add_argument("--all", action="store_true", help="every run of the method")
    ap.add_argument("--near-m", type=float, default=0.5, help="surface gap that counts as near")
    ap.add_argument("--approach-m", type=float, default=0.8, help="the final approach's radius")
    ap.add_argument("--top-speed", type=float, default=0.6, help="V, m/s")
    ap.add_argument("--set", nargs="*", default=[], help="planner overrides KEY=VALUE")
    ap.add_argument("--tail", type=int, default=20, help="the summary's slowest N runs")
    ap.add_argument("--from-json", default=None, help="summarize a --json file, no re-run")
    ap.add_argument("--pair", nargs=2, default=None, metavar=("A", "B"), help="compare methods")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    if args.pair:
        recs = [json.loads(line) for line in Path(args.episodes_jsonl).read_text().splitlines()]
        print(pair_methods(recs, args.movers, *args.pair, args.worst or 10))
        return 0
    if args.from_json:
        print(summary(json.loads(Path(args.from_json).read_text()), args.tail))
        return 0
    overrides = parse_overrides(args.set)
    recs = [json.loads(line) for line in Path(args.episodes_jsonl).read_text().splitlines()]
    recs = [r for r in recs if r["method"] == args.method and r["k_movers"] == args.movers]
    by_ep = {r["episode"]: r for r in recs}
    if args.all:
        want = [(r["episode"], b["id"]) for r in recs for b in r["robots"]]
    elif args.runs:
        want = parse_runs(args.runs)
    else:
        runs = [
            (b["t_over_tstar"], r["episode"], b["id"])
            for r in recs
            for b in r["robots"]
            if b["reached"]
        ]
        runs.sort(reverse=True)
        want = [(e, rid) for _, e, rid in runs[: args.worst or 5]]
    out: list[dict[str, Any]] = []
    for e in sorted({e for e, _ in want}):
        rec = by_ep[e]
        metrics, tape, sc = run(args.method, args.movers, e, overrides)
        same = metrics["robots"] == rec["robots"]
        if not same and not overrides:
            print(f"episode {e}: NOT reproduced", file=sys.stderr)
        nav_ids = {r.id for r in sc.navigated}
        goals = {r.id: r.goal for r in sc.navigated if r.goal is not None}
        for rid in [r for ee, r in want if ee == e]:
            b = next(x for x in metrics["robots"] if x["id"] == rid)
            t_end = b["time_s"] if b["reached"] else metrics["end_time_s"]
            acc = account(
                tape, rid, goals[rid], t_end, args.top_speed, nav_ids, args.near_m, args.approach_m
            )
            row = {
                "episode": e,
                "robot": rid,
                "reproduced": same,
                "time_s": round(t_end, 2),
                "t_over_tstar": round(b["t_over_tstar"], 3) if b["reached"] else None,
                "collisions": b["collisions"],
                **acc,
            }
            out.append(row)
            print(json.dumps(row))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    print(summary(out, args.tail), file=sys.stderr)
    return 0


def pair_methods(recs: list[dict[str, Any]], k_movers: int, a: str, b: str, show: int) -> str:
    """Method a against b in the same episodes.jsonl at K = ``k_movers`` (no re-run): the mean
    and quantiles of each one's T/T* over the arrived runs, the difference of the means split
    by rank band (the i-th slowest run of a against the i-th of b), and the runs (episode,
    robot) with the largest excess of a over b in the same episode and robot."""
    runs: dict[tuple[str, int, str], float] = {}
    for r in recs:
        if r["k_movers"] == k_movers and r["method"] in (a, b):
            for x in r["robots"]:
                if x["reached"]:
                    runs[(r["method"], r["episode"], x["id"])] = x["t_over_tstar"]
    va = sorted(v for (m, _, _), v in runs.items() if m == a)
    vb = sorted(v for (m, _, _), v in runs.items() if m == b)
    if not va or not vb:
        return f"no arrived runs of {a} and {b} at K = {k_movers}"
    n = min(len(va), len(vb))

    def q(v: list[float], f: float) -> float:
        return v[min(len(v) - 1, int(f * len(v)))]

    out = [f"K = {k_movers}: {a} {len(va)} runs, mean {sum(va) / len(va):.3f}; "
           f"{b} {len(vb)} runs, mean {sum(vb) / len(vb):.3f}"]  # fmt: skip
    fs = (0.1, 0.25, 0.5, 0.75, 0.9, 0.95)
    out.append("quantiles " + ", ".join(f"{f:.2f}: {q(va, f):.3f} / {q(vb, f):.3f}" for f in fs))
    # rank bands over the n slowest-aligned ranks (the fastest of the longer list dropped)
    ra, rb = va[len(va) - n :], vb[len(vb) - n :]
    bands = [(0.0, 0.5), (0.5, 0.75), (0.75, 0.9), (0.9, 0.95), (0.95, 1.0)]
    parts = []
    for lo, hi in bands:
        i0, i1 = round(lo * n), round(hi * n)
        d = sum(ra[i] - rb[i] for i in range(i0, i1)) / n
        parts.append(f"{lo:.0%}–{hi:.0%}: {d:+.3f}")
    out.append("difference of the means by rank band: " + ", ".join(parts))
    paired = [
        (v - runs[(b, e, rid)], e, rid, v, runs[(b, e, rid)])
        for (m, e, rid), v in runs.items()
        if m == a and (b, e, rid) in runs
    ]
    paired.sort(reverse=True)
    diffs = [p[0] for p in paired]
    out.append(
        f"paired (same episode and robot): {len(paired)}, mean {a} − {b} "
        f"{sum(diffs) / len(diffs):+.3f}; without the {show} largest "
        f"{sum(diffs[show:]) / max(1, len(diffs) - show):+.3f}; {a} slower in "
        f"{sum(d > 0 for d in diffs)}"
    )
    for d, e, rid, x, y in paired[:show]:
        out.append(f"  episode {e} {rid}: {x:.3f} against {y:.3f} ({d:+.3f})")
    return "\n".join(out)


def summary(rows: list[dict[str, Any]], tail: int) -> str:
    """Mean seconds per run of each part (and of each part near a chasing mover), over the
    arrived runs, their ``tail`` slowest (by T/T*) and the rest: a markdown table."""
    arrived = sorted(
        (r for r in rows if r["t_over_tstar"] is not None), key=lambda r: -r["t_over_tstar"]
    )
    if not arrived:
        return "no arrived run"
    groups = [("arrived", arrived), (f"slowest {tail}", arrived[:tail]), ("rest", arrived[tail:])]
    groups = [(n, g) for n, g in groups if g]
    keys = sorted({k for r in arrived for k in r["seconds"]})
    head = "| part (s per run) | " + " | ".join(f"{n} ({len(g)})" for n, g in groups) + " |"
    lines = [head, "|---|" + "---|" * len(groups)]

    def mean(g: list[dict[str, Any]], f: Any) -> float:
        return sum(f(r) for r in g) / len(g)

    lines.append("| T | " + " | ".join(f"{mean(g, lambda r: r['time_s']):.2f}" for _, g in groups))
    for k in keys:
        cells = []
        for _, g in groups:
            m = mean(g, lambda r, k=k: r["seconds"].get(k, 0.0))
            c = mean(g, lambda r, k=k: r["by_near"].get("chasing mover", {}).get(k, 0.0))
            cells.append(f"{m:.2f} ({c:.2f})")
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    lines.append(
        "| T/T* | " + " | ".join(f"{mean(g, lambda r: r['t_over_tstar']):.3f}" for _, g in groups)
    )
    return "\n".join(line if line.endswith("|") else line + " |" for line in lines)


if __name__ == "__main__":
    sys.exit(main())
