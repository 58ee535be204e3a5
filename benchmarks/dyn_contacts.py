"""Diagnose the dynamic bench's losses: every contact and every non-arrival, tick by tick.

Re-runs dynamic-bench episodes in this process exactly as ``pfoa-soccer bench dynamic`` does
(:func:`sim.bench.dynamic.dynamic_scenario`, world seed = episode, the default fleet), with an
observer that keeps every robot's true state per tick, the contact events, and — for a PFOA
planner — what the planner knew after each step (its peers' discs and the moving IR obstacles'
discs handed to the velocity layer, its mode and its commanded velocity).  It checks that each
re-run gives the recorded episode's per-robot metrics, then prints one row per contact begin of
a navigated robot and one per robot run that did not arrive.

    .venv/bin/python benchmarks/dyn_contacts.py --episodes-jsonl DIR/episodes.jsonl \
        [--method pfoa] [--movers 10] [--json OUT.json]

Only the episodes with a contact or a non-arrival in ``episodes.jsonl`` are re-run.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sim.bench.dynamic import dynamic_scenario
from sim.bench.episode import episode_metrics
from sim.loop import Frame, Observer, PlannerSource, RecorderObserver, TickCommands, TickLoop
from sim.recorder import Recorder
from sim.runner import make_planners

BACK_S = 0.5  # how far before a contact the bodies' motion is read


class Tape(Observer):
    """Per tick: every robot's true state, the contact events, each planner's knowledge."""

    def __init__(self, ids: list[str], source: PlannerSource) -> None:
        self.ids = ids
        self.source = source
        self.t: list[float] = []
        self.state: list[list[list[float]]] = []
        self.contacts: list[dict[str, Any]] = []
        self.know: list[dict[str, Any]] = []
        self.arrived: dict[str, float] = {}
        self.stage_of: dict[int, str] = {
            id(st): rid
            for rid, p in source.planners.items()
            if (st := getattr(getattr(p, "_s", None), "peers", None)) is not None
        }
        self.orca: dict[str, tuple[Any, ...]] = {}  # robot id → this tick's layer call

    def on_commands(
        self, frame: Frame, commands: TickCommands, arrived: Mapping[str, float]
    ) -> None:
        self.t.append(frame.time_s)
        tr = frame.truth
        self.state.append(
            [[tr[i].x_m, tr[i].y_m, tr[i].yaw_rad, tr[i].vx_mps, tr[i].vy_mps] for i in self.ids]
        )
        for c in frame.contacts:
            self.contacts.append({**c, "row": len(self.t) - 1})
        self.arrived = dict(arrived)
        k: dict[str, Any] = {}
        for rid, p in self.source.planners.items():
            d = commands.diagnostics.get(rid)
            s = getattr(p, "_s", None)
            st = getattr(s, "peers", None) if s is not None else None
            entry: dict[str, Any] = {"mode": str(getattr(d, "mode", "")) if d else "off"}
            ctx = getattr(p, "_ctx", None)
            if ctx is not None and d is not None:
                entry["v_cmd"] = tuple(ctx.v_prev)
                entry["pose"] = (ctx.x_m, ctx.y_m)
                entry["target"] = tuple(ctx.target) if ctx.target is not None else None
            if st is not None and d is not None:
                entry["peers"] = [(q.id, *disc) for q, disc in zip(st.peers, st.discs, strict=True)]
                entry["movers"] = list(st._moving(p._t))
            if rid in self.orca:
                entry["orca"] = self.orca[rid]
            k[rid] = entry
        self.know.append(k)
        self.orca = {}


def _taping_layer(tape_box: list[Tape]) -> Any:
    """``pfoa.peer_stage``'s velocity layer, recording each call (ok, pref, out, hard gaps)."""
    import pfoa.peer_stage as ps

    inner = ps.orca_velocity
    stage_velocity = ps.PeerStage.velocity

    def layer(*a: Any, **kw: Any) -> Any:
        out = inner(*a, **kw)
        layer.last = (a, out)  # type: ignore[attr-defined]
        return out

    def velocity(self: Any, ctx: Any, pvx: float, pvy: float, f_rep: Any = (0.0, 0.0)) -> Any:
        layer.last = None  # type: ignore[attr-defined]
        vx, vy = stage_velocity(self, ctx, pvx, pvy, f_rep)
        tape = tape_box[0] if tape_box else None
        last = getattr(layer, "last", None)
        if tape is not None and last is not None and id(self) in tape.stage_of:
            a, out = last
            obstacles = a[12] if len(a) > 12 else ()
            reach = a[8].obstacle_reach_m
            hard = [(ux, uy, g) for ux, uy, g in obstacles if g < reach]
            tape.orca[tape.stage_of[id(self)]] = (bool(out[2]), (pvx, pvy), (vx, vy), hard)
        return vx, vy

    return ps, inner, stage_velocity, layer, velocity


def run(method: str, k_movers: int, episode: int) -> tuple[dict[str, Any], Tape]:
    """One episode as the bench runs it (``run_episode(sc, None, episode)``), taped."""
    from sim.world import World

    sc = dynamic_scenario(k_movers, episode, method=method)
    world = World(sc, seed=episode)
    obs = world.reset(seed=episode)
    source = PlannerSource(sc, make_planners(sc, world, None, None))
    recorder = Recorder(sc, seed=episode, planner=None)
    tape = Tape(list(sc.robot_ids), source)
    box = [tape]
    ps, inner, stage_velocity, layer, velocity = _taping_layer(box)
    ps.orca_velocity, ps.PeerStage.velocity = layer, velocity
    try:
        TickLoop(world, obs, source, [RecorderObserver(recorder), tape]).run()
    finally:
        ps.orca_velocity, ps.PeerStage.velocity = inner, stage_velocity
    return episode_metrics(recorder.finish()), tape


def _row_at(tape: Tape, row: int, back_s: float) -> int:
    dt = tape.t[1] - tape.t[0] if len(tape.t) > 1 else 0.05
    return max(0, row - round(back_s / dt))


def _speed_heading(s: list[float]) -> tuple[float, float]:
    return math.hypot(s[3], s[4]), math.degrees(math.atan2(s[4], s[3]))


def contact_row(
    tape: Tape,
    c: dict[str, Any],
    nav: str,
    other: str,
    nav_ids: set[str],
    goal: tuple[float, float],
) -> dict[str, Any]:
    """Who drove into whom, what each did 0.5 s before, what the planner knew."""
    ia, ib = tape.ids.index(nav), tape.ids.index(other)
    r = c["row"]
    rb = _row_at(tape, r, BACK_S)
    # the step that made the contact: the state read just before it (the row before the event)
    r0 = max(0, r - 1)
    a, b = tape.state[r0][ia], tape.state[r0][ib]
    nx, ny = b[0] - a[0], b[1] - a[1]
    dist = math.hypot(nx, ny)
    nx, ny = nx / dist, ny / dist
    a_close = a[3] * nx + a[4] * ny  # the robot's speed toward the other
    b_close = -(b[3] * nx + b[4] * ny)  # the other's speed toward the robot
    ab, bb = tape.state[rb][ia], tape.state[rb][ib]
    sa, ha = _speed_heading(ab)
    sb, _hb = _speed_heading(bb)
    # bearing of the other, seen from the robot, relative to the robot's motion 0.5 s before
    bearing = math.degrees(math.atan2(bb[1] - ab[1], bb[0] - ab[0]))
    rel_bear = ((bearing - ha + 180.0) % 360.0) - 180.0 if sa > 0.05 else float("nan")
    arrived_t = tape.arrived.get(nav)
    parked = arrived_t is not None and arrived_t <= tape.t[r]
    k_now = tape.know[r0].get(nav, {})
    k_back = tape.know[rb].get(nav, {})
    row: dict[str, Any] = {
        "t_s": round(tape.t[r], 2),
        "nav": nav,
        "other": other,
        "other_kind": "peer" if other in nav_ids else "mover",
        "rel_speed": round(c["rel_speed_mps"], 3),
        "nav_closing": round(a_close, 3),
        "other_closing": round(b_close, 3),
        "nav_speed_back": round(sa, 3),
        "other_speed_back": round(sb, 3),
        "nav_speed_now": round(math.hypot(a[3], a[4]), 3),
        "other_speed_now": round(math.hypot(b[3], b[4]), 3),
        "other_bearing_rel_deg": round(rel_bear, 0),
        "parked": parked,
        "goal_dist": round(math.hypot(a[0] - goal[0], a[1] - goal[1]), 3),
        "mode_back": k_back.get("mode"),
        "mode_now": k_now.get("mode"),
        "v_cmd_now": [round(v, 3) for v in k_now.get("v_cmd", (math.nan, math.nan))],
    }
    # pinned: a wall or a third body within 0.3 m (surface) on the far side from the other
    row["pinned_by"] = _pinned(tape, r0, ia, ib, nx, ny)
    # the layer over the last 0.5 s: how often it could meet every constraint, the speeds
    oks, prefs, outs = [], [], []
    for rr in range(rb, r0 + 1):
        o = tape.know[rr].get(nav, {}).get("orca")
        if o is not None:
            oks.append(o[0])
            prefs.append(math.hypot(*o[1]))
            outs.append(math.hypot(*o[2]))
    row["layer_calls"] = len(oks)
    row["layer_infeasible"] = sum(1 for k in oks if not k)
    row["pref_speed_mean"] = round(sum(prefs) / len(prefs), 3) if prefs else None
    row["out_speed_mean"] = round(sum(outs) / len(outs), 3) if outs else None
    row["tracked_for_s"], row["gap_when_tracked"] = _tracked_for(tape, r0, nav, ia, ib, other)
    for tag, rr, kk in (("back", rb, k_back), ("now", r0, k_now)):
        truth = tape.state[rr][ib]
        if row["other_kind"] == "peer":
            got = [d for d in kk.get("peers", []) if d[0] == other]
            if got:
                _, x, y, vx, vy, _r = got[0]
                row[f"known_{tag}"] = "peer"
                row[f"pos_err_{tag}"] = round(math.hypot(x - truth[0], y - truth[1]), 3)
                row[f"vel_err_{tag}"] = round(math.hypot(vx - truth[3], vy - truth[4]), 3)
            else:
                row[f"known_{tag}"] = "no peer"
        else:
            discs = kk.get("movers", [])
            if discs:
                best = min(discs, key=lambda d: math.hypot(d[0] - truth[0], d[1] - truth[1]))
                e = math.hypot(best[0] - truth[0], best[1] - truth[1])
                row[f"pos_err_{tag}"] = round(e, 3)
                row[f"vel_err_{tag}"] = round(math.hypot(best[2] - truth[3], best[3] - truth[4]), 3)
                row[f"known_{tag}"] = "disc" if e < 0.3 else "disc far"
            else:
                row[f"known_{tag}"] = "no disc"
    return row


def _pinned(tape: Tape, r0: int, ia: int, ib: int, nx: float, ny: float) -> str:
    """What is within 0.3 m of the robot's surface behind it (away from the other): a wall,
    a third body (its id), or nothing."""
    a = tape.state[r0][ia]
    dx, dy = -nx, -ny
    hits = []
    for lim, comp, pos in ((6.0, dx, a[0]), (4.5, dy, a[1])):
        if comp > 0.3:
            hits.append((lim - pos) / comp)
        elif comp < -0.3:
            hits.append((-lim - pos) / comp)
    if hits and min(hits) - 0.20 < 0.3:
        return "wall"
    for j, s in enumerate(tape.state[r0]):
        if j in (ia, ib):
            continue
        px, py = s[0] - a[0], s[1] - a[1]
        d = math.hypot(px, py)
        if d - 0.40 < 0.3 and (px * dx + py * dy) > 0.5 * d:
            return tape.ids[j]
    return ""


def _tracked_for(
    tape: Tape, r0: int, nav: str, ia: int, ib: int, other: str
) -> tuple[float | None, float | None]:
    """How long before the contact the planner had the other continuously (a disc within
    0.3 m of its true centre, or its peer entry), and the surface gap when that began."""
    dt = tape.t[1] - tape.t[0]
    first = None
    for rr in range(r0, -1, -1):
        kk = tape.know[rr].get(nav, {})
        tr = tape.state[rr][ib]
        if other.startswith("m"):
            ok = any(math.hypot(d[0] - tr[0], d[1] - tr[1]) < 0.3 for d in kk.get("movers", []))
        else:
            ok = any(d[0] == other for d in kk.get("peers", []))
        if not ok:
            break
        first = rr
    if first is None:
        return 0.0, None
    a, b = tape.state[first][ia], tape.state[first][ib]
    return round((r0 - first + 1) * dt, 2), round(math.hypot(a[0] - b[0], a[1] - b[1]) - 0.40, 3)


def loss_rows(
    tape: Tape, metrics: dict[str, Any], nav_ids: set[str], goals: dict[str, tuple[float, float]]
) -> list[dict[str, Any]]:
    rows = []
    for c in tape.contacts:
        if c["kind"] != "begin":
            continue
        for nav, other in ((c["a"], c["b"]), (c["b"], c["a"])):
            if nav in nav_ids and (other in tape.ids):
                if nav_ids >= {nav, other} and nav > other:
                    continue  # a peer pair once, under the first id
                rows.append(contact_row(tape, c, nav, other, nav_ids, goals[nav]))
    return rows


def _goalward(v: tuple[float, float], ps: tuple[float, float], goal: tuple[float, float]) -> float:
    """The part of ``v`` toward the goal from ``ps``."""
    dx, dy = goal[0] - ps[0], goal[1] - ps[1]
    return (v[0] * dx + v[1] * dy) / max(math.hypot(dx, dy), 1e-9)


def stall_row(tape: Tape, nav: str, goal: tuple[float, float]) -> dict[str, Any]:
    """Where a non-arrived run's time went: distance to goal every 5 s, time at rest, modes."""
    i = tape.ids.index(nav)
    st = np.asarray(tape.state)[:, i]
    d = np.hypot(st[:, 0] - goal[0], st[:, 1] - goal[1])
    sp = np.hypot(st[:, 3], st[:, 4])
    modes = [k.get(nav, {}).get("mode", "") for k in tape.know]
    counts: dict[str, int] = {}
    for mo in modes:
        counts[mo] = counts.get(mo, 0) + 1
    dt = tape.t[1] - tape.t[0]
    n = len(tape.t)
    near_mover = near_peer = 0
    for rr in range(n):
        for j, oid in enumerate(tape.ids):
            if oid == nav:
                continue
            s2 = tape.state[rr][j]
            if math.hypot(s2[0] - st[rr, 0], s2[1] - st[rr, 1]) < 0.8:
                if oid.startswith("m"):
                    near_mover += 1
                else:
                    near_peer += 1
                break
    # the goal-ward speed; the layer's calls (changed: |out − pref| > 0.1 m/s)
    gx, gy = goal[0] - st[:, 0], goal[1] - st[:, 1]
    gn = np.maximum(np.hypot(gx, gy), 1e-9)
    toward = (st[:, 3] * gx + st[:, 4] * gy) / gn
    layer = [k.get(nav, {}).get("orca") for k in tape.know]
    changed = sum(
        1 for o in layer if o is not None and math.hypot(o[1][0] - o[2][0], o[1][1] - o[2][1]) > 0.1
    )
    infeasible = sum(1 for o in layer if o is not None and not o[0])
    # per step: the route's look-ahead point more than 90° off the goal's direction (a
    # detour); the forces' preferred velocity going back, or the layer's answer alone; the
    # commanded velocity going back
    detour = pref_back = layer_back = back_cmd = 0
    for k in tape.know:
        e = k.get(nav, {})
        ps = e.get("pose")
        if ps is None:
            continue
        tg, o, v = e.get("target"), e.get("orca"), e.get("v_cmd")
        if tg is not None:
            detour += _goalward((tg[0] - ps[0], tg[1] - ps[1]), ps, goal) < 0.0
        if o is not None:
            pb = _goalward(o[1], ps, goal) < -0.05
            pref_back += pb
            layer_back += _goalward(o[2], ps, goal) < -0.05 and not pb
        if v is not None:
            back_cmd += _goalward(v, ps, goal) < -0.05
    return {
        "nav": nav,
        "progress_s": round(float(np.sum(toward > 0.2) * dt), 2),
        "retreat_s": round(float(np.sum(toward < -0.05) * dt), 2),
        "slow_s": round(float(np.sum(sp < 0.1) * dt), 2),
        "layer_changed_s": round(changed * dt, 2),
        "layer_infeasible_s": round(infeasible * dt, 2),
        "route_detour_s": round(detour * dt, 2),
        "commanded_back_s": round(back_cmd * dt, 2),
        "forces_back_s": round(pref_back * dt, 2),
        "layer_back_s": round(layer_back * dt, 2),
        "dist_every_5s": [round(float(d[k]), 2) for k in range(0, n, round(5.0 / dt))],
        "final_dist": round(float(d[-1]), 3),
        "at_rest_s": round(float(np.sum(sp < 0.05) * dt), 2),
        "modes_s": {k: round(v * dt, 2) for k, v in counts.items()},
        "near_other_0.8m_s": {"mover": round(near_mover * dt, 2), "peer": round(near_peer * dt, 2)},
        "final_xy": [round(float(st[-1, 0]), 2), round(float(st[-1, 1]), 2)],
        "goal": [round(goal[0], 2), round(goal[1], 2)],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes-jsonl", required=True)
    ap.add_argument("--method", default="pfoa")
    ap.add_argument("--movers", type=int, default=10)
    ap.add_argument("--json", default=None)
    ap.add_argument("--only", type=int, nargs="*", default=None, help="these episodes only")
    args = ap.parse_args()
    recs = [json.loads(line) for line in Path(args.episodes_jsonl).read_text().splitlines()]
    recs = [r for r in recs if r["method"] == args.method and r["k_movers"] == args.movers]
    out: list[dict[str, Any]] = []
    bad = 0
    for rec in sorted(recs, key=lambda r: r["episode"]):
        e = rec["episode"]
        lossy = any(b["collisions"] or not b["reached"] for b in rec["robots"])
        if args.only is not None and e not in args.only:
            continue
        if args.only is None and not lossy:
            continue
        metrics, tape = run(args.method, args.movers, e)
        same = metrics["robots"] == rec["robots"]
        if not same:
            bad += 1
            print(f"episode {e}: NOT reproduced", file=sys.stderr)
        sc = dynamic_scenario(args.movers, e, method=args.method)
        nav_ids = {r.id for r in sc.navigated}
        goals = {r.id: r.goal for r in sc.navigated if r.goal is not None}
        for row in loss_rows(tape, metrics, nav_ids, goals):
            out.append({"episode": e, "type": "contact", "reproduced": same, **row})
            print(json.dumps(out[-1]))
        for b in metrics["robots"]:
            if not b["reached"]:
                out.append(
                    {
                        "episode": e,
                        "type": "not_arrived",
                        "reproduced": same,
                        **stall_row(tape, b["id"], goals[b["id"]]),
                    }
                )
                print(json.dumps(out[-1]))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    print(f"# {len(out)} rows; episodes not reproduced: {bad}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
