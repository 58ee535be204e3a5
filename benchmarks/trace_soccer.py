"""Where a soccer scene's slow robots lose their time: T/T* split by mechanism, per robot.

Runs a soccer scenario (``soccer-movers``, ``soccer-22``) in process exactly as
``benchmarks/soccer_seeds.py`` does (world seed = ``--seeds``; the scenario's own planners;
``--set KEY=VALUE`` adds planner overrides, a JSON value), logs every planner step, and splits
each navigated robot's time T into the time of the straight line at the cruise speed v_c (the
planner's ``motion.max_speed_mps``) and the seconds lost on the way.  With ĝ the unit vector
from the robot's true position to its goal, a step of dt loses dt·(1 − v·ĝ/v_c); v·ĝ is
telescoped along the step's chain of velocities, so the lost seconds add up exactly:

- ``start``: before the robot is 0.3 m from its start, the whole step (waiting, accelerating);
- ``goal``: within ``--goal-zone-m`` (0.6 m) of its goal, the whole step (braking, giving way,
  circling the goal);
- elsewhere, per link of the chain (each the step's loss dt·(a − b)·ĝ/v_c):
  ``speed`` the planner's own speed (v_c − |w|, w the translation law's velocity: obstacles'
  repulsion, the stopping cap), ``route`` its direction off the goal as far as the route's
  look-ahead point turns it (|w|·(1 − cos α), α between the target and the goal), ``forces``
  the rest of w's direction off the goal (|w| − w·ĝ − route), ``lag`` the peer stage's velocity
  lag (w − w_lag), ``peer`` / ``mover`` / ``both`` the velocity layer (w_lag − v_layer, by what
  was in the layer's range: peers, tracked movers or both), ``sat`` the wheels' common-scale
  saturation (v_layer − v_cmd), ``ramp`` the body's response (v_cmd − v_true).

The forces' share is split by what the step's nearest reading within d₀ ends on (``f:wall``,
``f:mover``, ``f:peer`` by the true bodies, ``f:other``, ``f:none``).  The per-robot row also
gives L/L*, the mean speed v̄ = L/T, the route's replans by reason, the steps whose half-planes
admit nothing (``infeas``) and the keep-right yields; ``--timeline SEED:ROBOT[,...]`` prints a
robot's lost seconds per second of its run, ``--counterfactual`` what the layer's answer would
gain per step given the wish unlagged (``cf:unlagged``, not part of the sum).

    .venv/bin/python benchmarks/trace_soccer.py soccer-movers --seeds 0,3,4 [--above 1.8]
"""

from __future__ import annotations

import argparse
import math
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory

import pfoa.peer_stage as ps
from pfoa import make_planner
from pfoa.forces import CommandBuilder
from pfoa.planner import Planner
from pfoa.stopping import TranslationLaw
from sim.runner import run_inproc
from sim.scenarios import load_scenario

KEYS = ("start", "goal", "speed", "route", "forces", "lag", "peer", "mover", "both", "sat", "ramp")
# the forces' share by what the nearest ray (within d₀) ends on
HITS = ("f:wall", "f:mover", "f:peer", "f:other", "f:none")
# (--counterfactual) what the layer's output would gain, step by step, given the wish unlagged
CF = ("cf:unlagged",)


class StepLog:
    """The planner steps of one run, per robot: one dict per step."""

    def __init__(self) -> None:
        self.rows: dict[str, list[dict[str, Any]]] = {}
        self.robot_of: dict[int, str] = {}  # id(planner) → robot id
        self.cur: dict[str, Any] | None = None  # the step being logged
        self.counterfactual = False  # also ask the layer with the wish unlagged (``raw``)


def _install(log: StepLog) -> tuple[Any, ...]:
    layer = ps.orca_velocity  # type: ignore[attr-defined]
    orig = (Planner.step, TranslationLaw.velocity, layer, CommandBuilder.build)
    step0, trans0, orca0, build0 = orig

    def step(self: Planner, *a: Any, **k: Any) -> Any:
        row: dict[str, Any] = {}
        log.cur = row
        cmd = step0(self, *a, **k)
        log.cur = None
        ctx = self._ctx
        s = self._s
        row.update(t=ctx.t_s, x=ctx.x_m, y=ctx.y_m, target=ctx.target, cmd=(cmd.vx, cmd.vy))
        row["held"] = self._held
        # the planner's own (``--set`` may change them): v_c, eq. 8's d₀, the robot's radius
        p = self.params
        row.update(vc=p.motion.max_speed_mps, d0=p.forces.d0_m, radius=p.robot.radius_m)
        rng = np.asarray(ctx.ranges_m, dtype=float)
        j = int(np.argmin(rng)) if rng.size else 0
        row["ray"] = (float(rng[j]), ctx.ray_x[j], ctx.ray_y[j]) if rng.size else (math.inf, 0, 0)
        if s.peers is not None:
            gaps = [
                math.hypot(qx - ctx.x_m, qy - ctx.y_m) - qr - s.peers.radius_m
                for qx, qy, _, _, qr in s.peers.discs
            ]
            row["peer_gap"] = min(gaps, default=math.inf)
        if s.route is not None:
            row["plans"] = s.route.plan_count
            row["reason"] = s.route.last_reason
            row["route_left"] = s.route._length_m - s.route.progress_m
        rid = log.robot_of.get(id(self))
        if rid is not None:
            log.rows.setdefault(rid, []).append(row)
        return cmd

    def trans(self: TranslationLaw, *a: Any, **k: Any) -> Any:
        v = trans0(self, *a, **k)
        if log.cur is not None:
            log.cur["wish"] = v
        return v

    def orca(*a: Any, **k: Any) -> Any:
        vx, vy, ok, sides = orca0(*a, **k)
        if log.cur is not None:
            x, y, rad = a[0], a[1], a[4]
            params, peers = a[8], a[7]
            movers = a[13] if len(a) > 13 else k.get("movers", ())
            reach = params.range_m
            n_peer = sum(
                1
                for qx, qy, _, _, qr in peers
                if math.hypot(qx - x, qy - y) - (rad + qr + params.margin_m) <= reach
            )
            n_mover = sum(
                1
                for qx, qy, _, _, qr in movers
                if math.hypot(qx - x, qy - y) - (rad + qr + params.margin_m) <= reach
            )
            known = a[11] or [0] * len(sides)
            yields = sum(1 for was, s in zip(known, sides, strict=True) if was == -1 and s == 1)
            w = log.cur.get("wish")
            if w is not None and log.counterfactual:  # the same layer given the wish unlagged
                b = list(a)
                b[5], b[6] = w
                raw = orca0(*b, **k)
                log.cur["raw"] = (raw[0], raw[1])
            log.cur.update(
                lagged=(a[5], a[6]),
                layer=(vx, vy),
                ok=ok,
                n_peer=n_peer,
                n_mover=n_mover,
                yields=yields,
            )
        return vx, vy, ok, sides

    def build(self: CommandBuilder, vx: float, vy: float, *a: Any, **k: Any) -> Any:
        if log.cur is not None:
            log.cur["presat"] = (vx, vy)
        return build0(self, vx, vy, *a, **k)

    Planner.step = step  # type: ignore[method-assign]
    TranslationLaw.velocity = trans  # type: ignore[method-assign]
    ps.orca_velocity = orca  # type: ignore[attr-defined]
    CommandBuilder.build = build  # type: ignore[method-assign]
    return orig


def _restore(orig: tuple[Any, ...]) -> None:
    step0, trans0, orca0, build0 = orig
    Planner.step = step0  # type: ignore[method-assign]
    TranslationLaw.velocity = trans0  # type: ignore[method-assign]
    ps.orca_velocity = orca0  # type: ignore[attr-defined]
    CommandBuilder.build = build0  # type: ignore[method-assign]


def run_logged(
    scenario: str,
    seed: int,
    overrides: dict[str, Any],
    robot_of: dict[int, str],
    install: Callable[[], Any],
    restore: Callable[[Any], None],
) -> tuple[Any, Any]:
    """The scenario and its in-process run (as ``benchmarks/soccer_seeds.py``), each planner made
    with ``overrides`` and its robot id kept in ``robot_of`` (by ``id(planner)``), between
    ``install()`` and ``restore(what install returned)``: the hooks that log the steps."""
    sc = load_scenario(scenario)

    def factory(name: str, spec: Any, scen: Any, wm: Any) -> Any:
        pl = make_planner(
            name, robot=scen.robot, world_map=wm, paper_mode=scen.paper_mode, **overrides
        )
        robot_of[id(pl)] = spec.id
        return pl

    orig = install()
    try:
        res = run_inproc(sc, seed=seed, planner_factory=factory)
    finally:
        restore(orig)
    return sc, res


def trace(
    scenario: str,
    seed: int,
    overrides: dict[str, Any],
    goal_zone_m: float,
    counterfactual: bool = False,
) -> list[dict[str, Any]]:
    """One run's per-robot rows (see the module's docstring)."""
    log = StepLog()
    log.counterfactual = counterfactual
    sc, res = run_logged(scenario, seed, overrides, log.robot_of, lambda: _install(log), _restore)
    tr = res.trajectory
    assert tr is not None
    specs = {r.id: r for r in sc.navigated}
    out = []
    for r in res.navigated:
        if r.id not in log.rows or r.time_s is None or r.t_star_s is None:
            continue
        i = tr.robot_ids.index(r.id)
        nav = [rid in specs for rid in tr.robot_ids]
        box = (sc.field.x_min_m, sc.field.y_min_m, sc.field.x_max_m, sc.field.y_max_m)
        out.append(_split(r, specs[r.id], log.rows[r.id], tr, i, goal_zone_m, seed, nav, box))
    return out


def _split(
    r: Any,
    spec: Any,
    rows: list[dict[str, Any]],
    tr: Any,
    i: int,
    zone_m: float,
    seed: int,
    navigated: Sequence[bool],
    tr_field: tuple[float, float, float, float],
) -> dict[str, Any]:
    """A robot's lost seconds by mechanism (the module's docstring)."""
    vc = rows[0]["vc"]  # MotionParams.max_speed_mps (the navigator's cruise speed)
    gx, gy = spec.goal[:2]
    sx, sy = spec.start[:2]
    t_end = r.time_s
    ts = tr.t_s
    lost = dict.fromkeys(KEYS + HITS + CF, 0.0)
    field = tr_field
    per_s: dict[int, dict[str, float]] = {}  # second → lost s by mechanism (the timeline)
    left = False
    reasons: Counter[str] = Counter()
    last_plans = 0
    infeas = yields = 0
    prev_t = 0.0
    for row in rows:
        t = row["t"]
        if t > t_end + 1e-9:
            break
        dt = t - prev_t
        prev_t = t
        k = min(int(np.searchsorted(ts, t)), len(ts) - 1)
        x, y, _, tvx, tvy, _ = tr.state[k, i]
        ex, ey = gx - x, gy - y
        d = math.hypot(ex, ey)
        ux, uy = (ex / d, ey / d) if d > 1e-9 else (0.0, 0.0)
        sec = per_s.setdefault(int(t), {"d": d, "v": 0.0, "n": 0, "peers": 0, "movers": 0})
        sec.setdefault("rl", row.get("route_left", math.nan))
        sec["pgap"] = min(sec.get("pgap", math.inf), row.get("peer_gap", math.inf))
        if row.get("plans", 0) > last_plans:
            reasons[row.get("reason", "?")] += row["plans"] - last_plans
            sec["re"] = sec.get("re", "") + row.get("reason", "?")[:2] + " "
            last_plans = row["plans"]
        if not row.get("ok", True):
            infeas += 1
        yields += row.get("yields", 0)
        if not left and math.hypot(x - sx, y - sy) > 0.3:
            left = True
        along = tvx * ux + tvy * uy
        sec["v"] += math.hypot(tvx, tvy)
        sec["n"] += 1
        sec["peers"] = max(sec["peers"], row.get("n_peer", 0))
        sec["movers"] = max(sec["movers"], row.get("n_mover", 0))
        before = dict(lost)
        _step_loss(lost, row, (x, y), (ux, uy), along, dt, vc, not left, d < zone_m)
        hit = _hit_class(row, (x, y), tr.state[k], i, navigated, field)
        lost[hit] += lost["forces"] - before["forces"]
        for key in KEYS + HITS + CF:
            sec[key] = sec.get(key, 0.0) + lost[key] - before[key]
    line = math.hypot(gx - sx, gy - sy)
    return {
        "seed": seed,
        "id": r.id,
        "T/T*": r.t_over_tstar,
        "T s": t_end,
        "L/L*": r.l_over_lstar,
        "v mean": r.path_length_m / t_end,
        "line s": line / vc,
        **lost,
        "replans": dict(reasons),
        "infeas": infeas,
        "yields": yields,
        "per_s": per_s,
    }


def _hit_class(
    row: dict[str, Any],
    xy: tuple[float, float],
    state: Any,
    i: int,
    navigated: Sequence[bool],
    field: tuple[float, float, float, float],
) -> str:
    """What the step's nearest ray ends on: a wall, a mover, a peer (true bodies), other
    (none of those: a reading's noise), or no ray within d₀."""
    r, ux, uy = row["ray"]
    if not r < row["d0"]:
        return "f:none"
    rad = row["radius"]
    hx, hy = xy[0] + (rad + r) * ux, xy[1] + (rad + r) * uy
    x0, y0, x1, y1 = field
    if min(hx - x0, x1 - hx, hy - y0, y1 - hy) < 0.1:
        return "f:wall"
    best, who = math.inf, -1
    for j in range(state.shape[0]):
        if j != i:
            dj = math.hypot(state[j, 0] - hx, state[j, 1] - hy) - rad
            if dj < best:
                best, who = dj, j
    if best < 0.1:
        return "f:peer" if navigated[who] else "f:mover"
    return "f:other"


def _step_loss(
    lost: dict[str, float],
    row: dict[str, Any],
    xy: tuple[float, float],
    u: tuple[float, float],
    along: float,
    dt: float,
    vc: float,
    starting: bool,
    at_goal: bool,
) -> None:
    """One step's lost seconds into ``lost`` (the module's docstring)."""
    ux, uy = u
    x, y = xy
    if starting or at_goal:
        lost["start" if starting else "goal"] += dt * (1.0 - along / vc)
        return
    w = row.get("wish", row["cmd"])
    lag = row.get("lagged", w)
    lay = row.get("layer", lag)
    pre = row.get("presat", lay)
    cmd = row["cmd"]

    def dot(v: tuple[float, float]) -> float:
        return v[0] * ux + v[1] * uy

    wn = math.hypot(*w)
    tx, ty = row["target"][0] - x, row["target"][1] - y
    tn = math.hypot(tx, ty)
    cos_a = (tx * ux + ty * uy) / tn if tn > 1e-9 else 1.0
    route = wn * (1.0 - cos_a)
    lost["speed"] += dt * (vc - wn) / vc
    lost["route"] += dt * route / vc
    lost["forces"] += dt * (wn - dot(w) - route) / vc
    lost["lag"] += dt * (dot(w) - dot(lag)) / vc
    who = (
        "both"
        if row.get("n_peer", 0) and row.get("n_mover", 0)
        else ("mover" if row.get("n_mover", 0) else "peer")
    )
    lost[who] += dt * (dot(lag) - dot(lay)) / vc
    lost["sat"] += dt * (dot(pre) - dot(cmd)) / vc
    lost["ramp"] += dt * (dot(cmd) - along) / vc
    if "raw" in row:
        lost["cf:unlagged"] += dt * (dot(row["raw"]) - dot(lay)) / vc


def _timeline(r: dict[str, Any]) -> None:
    """A robot's lost seconds per second of its run."""
    print(f"\n#### seed {r['seed']} {r['id']}: T/T* {r['T/T*']:.2f}\n")
    head = ["t s", "goal m", "route left m", "speed m/s", "peers", "movers", "peer gap m"]
    print("| " + " | ".join(head + list(KEYS + HITS + CF)) + " | replans |")
    print("|---" * (len(head) + len(KEYS) + len(HITS) + len(CF) + 1) + "|")
    for t, sec in sorted(r["per_s"].items()):
        cells = [
            str(t),
            f"{sec['d']:.2f}",
            f"{sec['rl']:.2f}",
            f"{sec['v'] / max(sec['n'], 1):.2f}",
        ]
        cells += [str(sec["peers"]), str(sec["movers"]), f"{sec['pgap']:.2f}"]
        cells += [f"{sec.get(k, 0.0):.2f}" for k in KEYS + HITS + CF]
        cells += [sec.get("re", "")]
        print("| " + " | ".join(cells) + " |")
    print()


def _seeds(text: str) -> list[int]:
    if "-" in text and "," not in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--seeds", default="0-9", help="e.g. 0-9 or 0,3,4")
    ap.add_argument("--above", type=float, default=0.0, help="rows only above this T/T*")
    ap.add_argument("--goal-zone-m", type=float, default=0.6)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--counterfactual", action="store_true", help="the cf:unlagged column")
    ap.add_argument("--timeline", default="", help="SEED:ROBOT[,...]: lost seconds per second")
    a = ap.parse_args(argv)
    ov = parse_overrides(a.set)
    head = ["seed", "robot", "T/T*", "L/L*", "v̄ m/s", "line s", *KEYS, *HITS, *CF]
    head += ["replans", "infeas", "yld"]
    print("| " + " | ".join(head) + " |")
    print("|---" * len(head) + "|")
    allrows = []
    for seed in _seeds(a.seeds):
        rows = trace(a.scenario, seed, ov, a.goal_zone_m, a.counterfactual)
        allrows += rows
        for r in rows:
            if f"{seed}:{r['id']}" in a.timeline.split(","):
                _timeline(r)
        for r in sorted(rows, key=lambda r: -r["T/T*"]):
            if r["T/T*"] <= a.above:
                continue
            cells = [str(r["seed"]), r["id"], f"{r['T/T*']:.2f}", f"{r['L/L*']:.2f}"]
            cells += [f"{r['v mean']:.2f}", f"{r['line s']:.1f}"]
            cells += [f"{r[k]:.1f}" for k in KEYS + HITS + CF]
            cells += [" ".join(f"{k}:{v}" for k, v in sorted(r["replans"].items()))]
            cells += [str(r["infeas"]), str(r["yields"])]
            print("| " + " | ".join(cells) + " |", flush=True)
    n = len(allrows)
    print(
        f"\nall {n} runs: mean T/T* {np.mean([r['T/T*'] for r in allrows]):.3f}; mean lost s: "
        + ", ".join(f"{k} {np.mean([r[k] for r in allrows]):.2f}" for k in KEYS + HITS + CF)
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
