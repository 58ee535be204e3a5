"""Per-robot timeline of a circle swap with fleet awareness on: where each robot's time goes.

Runs ``circle_scenario(N)`` (the swap bench's episode e = world seed e) in process with every
planner built as the bench builds it (``peers.enabled``; ``--set KEY=VALUE``, a JSON value, adds
planner overrides), logs each call of the peer stage's velocity layer, and prints per robot:

- ``T/Tl``: arrival time over the straight-line time (the bench's T/T_line);
- ``wait s``: time before the robot is 0.3 m from its start;
- ``crowd s``: time within ``--crowd-m`` (0.8 m) of the circle's centre;
- ``path/line``: the true path length over |goal − start|; ``v mean``: path over arrival time;
- ``goal s``: time within 0.6 m of its goal before it arrives (the goal zone);
- ``infeas %``: steps whose half-planes admit no velocity (the LP's 3-D fallback);
- ``side %``: steps with a committed side against some peer; ``yield``: steps on which a left
  side became keep right (the yield); ``slow %``: steps at under half the preferred speed;
- ``peers``: mean number of peers in the layer's range.

    .venv/bin/python benchmarks/trace_swap.py --n 12 --episodes 0,1,2
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np
from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory

import pfoa.orca as orca_mod
import pfoa.peer_stage as ps
from pfoa import make_planner
from sim.bench.swap import circle_scenario
from sim.metrics import max_speed_mps
from sim.runner import run_inproc


def _episodes(text: str) -> list[int]:
    try:
        out = [int(s) for s in text.split(",")]
    except ValueError:
        raise ValueError(f"--episodes wants comma-separated integers, not {text!r}") from None
    if any(e < 0 for e in out):
        raise ValueError(f"--episodes wants seeds >= 0, not {text!r}")
    return out


def trace(
    n: int, episode: int, overrides: dict[str, Any], crowd_m: float, profile: bool = False
) -> list[dict[str, Any]]:
    log: dict[int, list[tuple[float, ...]]] = {}
    robot_of: dict[int, str] = {}  # a peer stage's id → its robot's
    cur: dict[str, Any] = {}
    orig_v, orig_o = ps.PeerStage.velocity, ps.orca_velocity

    def velocity(self: ps.PeerStage, ctx: Any, pvx: float, pvy: float, f: Any = (0.0, 0.0)) -> Any:
        cur["stage"], cur["ctx"] = id(self), ctx
        cur["known"] = dict(self._sides)
        cur["row"] = None
        cur["shaped"] = (pvx, pvy)
        out = orig_v(self, ctx, pvx, pvy, f)
        row = cur["row"]
        if row is None:
            row = (ctx.t_s, ctx.x_m, ctx.y_m, pvx, pvy, out[0], out[1], 1.0, 0, 0, 0)
        log.setdefault(id(self), []).append((*row, pvx, pvy, *ctx.v_prev, *cur["shaped"]))
        return out

    def orca(*a: Any, **k: Any) -> Any:
        vx, vy, ok, sides = orig_o(*a, **k)
        ctx, params, peers = cur["ctx"], a[8], a[7]
        near = []
        for (qx, qy, qvx, qvy, qr), sd in zip(peers, sides, strict=True):
            px, py, c = qx - a[0], qy - a[1], a[4] + qr + params.margin_m
            if math.hypot(px, py) - c <= params.range_m:
                near.append((px, py, a[2] - qvx, a[3] - qvy, c, sd))
        lane = orca_mod._lane_kept(params, a[12] if len(a) > 12 else k.get("obstacles", ()))
        cur["shaped"] = orca_mod._shape_preference(a[2], a[3], a[5], a[6], near, params, lane)
        rng = sum(
            1
            for qx, qy, _, _, qr in peers
            if math.hypot(qx - a[0], qy - a[1]) - (a[4] + qr + params.margin_m) <= params.range_m
        )
        known = a[11] or [0] * len(sides)
        yields = sum(1 for was, s in zip(known, sides, strict=True) if was == -1 and s == 1)
        cur["row"] = (
            ctx.t_s,
            ctx.x_m,
            ctx.y_m,
            a[5],
            a[6],
            vx,
            vy,
            float(ok),
            int(any(sides)),
            yields,
            rng,
        )
        return vx, vy, ok, sides

    ps.PeerStage.velocity = velocity  # type: ignore[method-assign]
    ps.orca_velocity = orca  # type: ignore[assignment]
    try:
        sc = circle_scenario(n)

        def factory(name: str, spec: Any, scen: Any, wm: Any) -> Any:
            kw = {"peers.enabled": True, **overrides}
            pl = make_planner(
                name, robot=scen.robot, world_map=wm, paper_mode=scen.paper_mode, **kw
            )
            stage = getattr(getattr(pl, "_s", None), "peers", None)
            if stage is None:
                raise ValueError(f"{name!r}: no peer stage to trace (a pfoa planner, peers on)")
            robot_of[id(stage)] = spec.id
            return pl

        res = run_inproc(sc, seed=episode, planner_factory=factory)
    finally:
        ps.PeerStage.velocity = orig_v  # type: ignore[method-assign]
        ps.orca_velocity = orig_o  # type: ignore[assignment]
    tr = res.trajectory
    assert tr is not None
    specs = {r.id: r for r in sc.navigated}
    # each robot's layer calls (none: an empty log of the row's width)
    by_robot = {rid: np.zeros((0, 17)) for rid in specs}
    for sid, rows in log.items():
        by_robot[robot_of[sid]] = np.array(rows)
    vmax = max_speed_mps(sc.robot)  # the bench's v_max (sim.bench.swap.swap_record)
    out = []
    for i, rid in enumerate(tr.robot_ids):
        if rid not in specs:
            continue
        spec = specs[rid]
        r = next(x for x in res.navigated if x.id == rid)
        line = math.hypot(spec.goal[0] - spec.start[0], spec.goal[1] - spec.start[1])
        t_end = r.time_s if r.reached else res.end_time_s
        m = tr.t_s <= t_end
        xy = tr.state[m, i, :2]
        t = tr.t_s[m]
        path = float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
        d0 = np.hypot(xy[:, 0] - spec.start[0], xy[:, 1] - spec.start[1])
        left = t[np.argmax(d0 > 0.3)] if np.any(d0 > 0.3) else t_end
        dt = float(np.median(np.diff(t)))
        rc = np.hypot(xy[:, 0], xy[:, 1])
        dg = np.hypot(xy[:, 0] - spec.goal[0], xy[:, 1] - spec.goal[1])
        L = by_robot[rid]
        L = L[L[:, 0] <= t_end]
        pref = np.hypot(L[:, 3], L[:, 4])
        got = np.hypot(L[:, 5], L[:, 6])
        slow = (got < 0.5 * pref) & (pref > 0.05)
        out.append(
            {
                "id": rid,
                "T/Tl": t_end / (line / vmax),
                "arr": r.reached,
                "wait s": float(left),
                "crowd s": float(np.sum(rc < crowd_m) * dt),
                "goal s": float(np.sum(dg < 0.6) * dt),
                "path/line": path / line,
                "v mean": path / t_end,
                "infeas %": 100.0 * float(np.mean(L[:, 7] < 0.5)) if len(L) else 0.0,
                "side %": 100.0 * float(np.mean(L[:, 8])) if len(L) else 0.0,
                "yield": int(np.sum(L[:, 9])),
                "slow %": 100.0 * float(np.mean(slow)) if len(L) else 0.0,
                "peers": float(np.mean(L[:, 10])) if len(L) else 0.0,
                "clear m": r.min_robot_clearance_m,
            }
        )
    if profile:
        _profile(by_robot)
    return out


def _profile(by_robot: dict[str, Any]) -> None:
    """Per second, over the robots still moving: the planner's preferred speed, after the
    stage's lag, and the layer's output."""
    print(
        "| t s | robots | planner's pref m/s | after lag | after turn | layer out | last command | "
        "infeasible % | side % |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    t_end = max((float(L[-1, 0]) for L in by_robot.values() if len(L)), default=-1.0)
    for t0 in range(0, math.floor(t_end) + 1):
        rows = [L[(L[:, 0] >= t0) & (L[:, 0] < t0 + 1)] for L in by_robot.values()]
        rows = [r for r in rows if len(r)]
        if not rows:
            continue
        a = np.concatenate(rows)
        print(
            f"| {t0}–{t0 + 1} | {len(rows)} | "
            + " | ".join(
                f"{np.mean(np.hypot(a[:, i], a[:, i + 1])):.2f}" for i in (11, 3, 15, 5, 13)
            )
            + f" | {100 * np.mean(a[:, 7] < 0.5):.1f} | {100 * np.mean(a[:, 8]):.0f} |"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=12)
    ap.add_argument("--episodes", default="0,1,2")
    ap.add_argument("--crowd-m", type=float, default=0.8)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="planner override (a JSON value; dotted keys)",
    )
    a = ap.parse_args()
    ov = parse_overrides(a.set)
    try:
        episodes = _episodes(a.episodes)
    except ValueError as exc:
        ap.error(str(exc))
    if a.n < 2:
        ap.error("--n wants at least 2 robots")
    keys = [
        "T/Tl",
        "wait s",
        "crowd s",
        "goal s",
        "path/line",
        "v mean",
        "infeas %",
        "side %",
        "yield",
        "slow %",
        "peers",
        "clear m",
    ]
    allr = []
    for e in episodes:
        rows = trace(a.n, e, ov, a.crowd_m, a.profile)
        allr += rows
        print(
            f"\n### episode {e}: mean T/T_line {np.mean([r['T/Tl'] for r in rows]):.2f}, "
            f"worst {max(r['T/Tl'] for r in rows):.2f}\n"
        )
        print("| robot | " + " | ".join(keys) + " |")
        print("|---" * (len(keys) + 1) + "|")
        for r in sorted(rows, key=lambda r: -r["T/Tl"]):
            vals = [f"{r[k]:.0f}" if k == "yield" else f"{r[k]:.2f}" for k in keys]
            print(f"| {r['id']}{'' if r['arr'] else ' (not arrived)'} | " + " | ".join(vals) + " |")
    print("\nall: " + ", ".join(f"{k} {np.mean([r[k] for r in allr]):.2f}" for k in keys))


if __name__ == "__main__":
    main()
