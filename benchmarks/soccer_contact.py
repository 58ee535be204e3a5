"""A soccer scene's robot contacts, one by one: who drove into whom and what each planner knew.

Runs a soccer scenario in process exactly as ``benchmarks/soccer_seeds.py`` does (world seed
``--seeds``, the scenario's own planners), logs every planner step of the navigated robots (the
pose it used, whether it held at its goal, its peers' discs before and after the rays' fix, the
discs of peers and movers handed to the velocity layer and whether the layer's half-planes
admitted a velocity) and prints, per contact that involves a navigated robot:

- the pair, the time, each body's speed along the line of centres (toward the other positive)
  over the last ``--window-s`` (0.5 s) from the true trajectory;
- with ``--below-m M`` and no contact in a seed, the same for its closest pass below M;
- with ``--inside-m M``, over all the seeds: the planner steps with a scripted mover's true
  surface nearer than M, and how near the layer's nearest mover disc put it;
- per navigated robot of the pair, the last steps: the true gap, the gap by the disc handed to
  the layer (peer or mover, the nearest to the other body's true centre), the disc's centre
  error, the fix's correction, the layer's feasibility, held, the command's speed toward the
  other.

    .venv/bin/python benchmarks/soccer_contact.py soccer-movers --seeds 14 [--set KEY=VALUE]
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory
from trace_soccer import _seeds, run_logged

import pfoa.peer_stage as ps
from pfoa.peer_stage import PeerStage
from pfoa.planner import Planner
from sim.scenarios import load_scenario


class _Log:
    def __init__(self) -> None:
        self.rows: dict[str, list[dict[str, Any]]] = {}
        self.robot_of: dict[int, str] = {}
        self.cur: dict[str, Any] | None = None


def _install(log: _Log) -> tuple[Any, ...]:
    orig = (Planner.step, PeerStage.fix, ps.orca_velocity)  # type: ignore[attr-defined]
    step0, fix0, orca0 = orig

    def step(self: Planner, *a: Any, **k: Any) -> Any:
        row: dict[str, Any] = {}
        log.cur = row
        cmd = step0(self, *a, **k)
        log.cur = None
        row.update(t=self._ctx.t_s, x=self._ctx.x_m, y=self._ctx.y_m, cmd=(cmd.vx, cmd.vy))
        row["held"] = self._held
        rid = log.robot_of.get(id(self))
        if rid is not None:
            log.rows.setdefault(rid, []).append(row)
        return cmd

    def fix(self: PeerStage, *a: Any, **k: Any) -> None:
        before = self.discs
        fix0(self, *a, **k)
        if log.cur is not None:
            log.cur["fix"] = (before, self.discs)

    def orca(*a: Any, **k: Any) -> Any:
        out = orca0(*a, **k)
        if log.cur is not None:
            movers = a[13] if len(a) > 13 else k.get("movers", ())
            log.cur.update(peers=tuple(a[7]), movers=tuple(movers), ok=out[2], pref=(a[5], a[6]))
            log.cur.update(args=a, layer=(out[0], out[1]))
        return out

    Planner.step = step  # type: ignore[method-assign]
    PeerStage.fix = fix  # type: ignore[method-assign]
    ps.orca_velocity = orca  # type: ignore[attr-defined]
    return orig


def _restore(orig: tuple[Any, ...]) -> None:
    Planner.step, PeerStage.fix, ps.orca_velocity = orig  # type: ignore[method-assign,attr-defined]


def run(scenario: str, seed: int, overrides: dict[str, Any] | None = None) -> tuple[Any, Any, _Log]:
    """One logged run (``overrides``: planner parameters, dotted keys, as ``make_planner``)."""
    log = _Log()
    sc, res = run_logged(
        scenario, seed, overrides or {}, log.robot_of, lambda: _install(log), _restore
    )
    return sc, res, log


def _along(tr: Any, i: int, j: int, k: int) -> tuple[float, float]:
    """Each body's speed toward the other along the line of centres at record k."""
    pi, pj = tr.state[k, i, :2], tr.state[k, j, :2]
    u = (pj - pi) / max(float(np.linalg.norm(pj - pi)), 1e-9)
    return float(tr.state[k, i, 3:5] @ u), float(-tr.state[k, j, 3:5] @ u)


def report(sc: Any, res: Any, log: _Log, window_s: float, below_m: float = -math.inf) -> None:
    """Each contact involving a navigated robot; with none, the seed's closest pass of a
    navigated robot when it is nearer than ``below_m``."""
    tr = res.trajectory
    rad = sc.robot.radius_m
    nav = {r.id for r in sc.navigated}
    seen: set[tuple[str, str, int]] = set()
    for ev in res.events:
        if ev.get("type") != "contact" or ev.get("kind") != "begin":
            continue
        a, b = ev.get("a"), ev.get("b")
        if a not in tr.robot_ids or b not in tr.robot_ids or not ({a, b} & nav):
            continue
        i, j = tr.robot_ids.index(a), tr.robot_ids.index(b)
        # the closest approach within 0.3 s of the event's begin
        gap = np.hypot(*(tr.state[:, i, :2] - tr.state[:, j, :2]).T) - 2 * rad
        t_ev = float(ev["time_s"])
        lo, hi = np.searchsorted(tr.t_s, [t_ev - 0.3, t_ev + 0.3])
        k = int(lo + np.argmin(gap[lo : max(hi, lo + 1)]))
        if (a, b, round(t_ev)) in seen:
            continue
        seen.add((a, b, round(t_ev)))
        _pass(tr, log, nav, (i, j), gap, k, f"contact (begins t {t_ev:.2f} s)", window_s, rad)
    if seen:
        return
    best = (math.inf, 0, 0, 0)  # the closest pass: gap, record, i, j
    for a in nav:
        i = tr.robot_ids.index(a)
        for j in range(len(tr.robot_ids)):
            if j != i:
                gap = np.hypot(*(tr.state[:, i, :2] - tr.state[:, j, :2]).T) - 2 * rad
                k = int(np.argmin(gap))
                best = min(best, (float(gap[k]), k, i, j))
    if best[0] < below_m:
        _, k, i, j = best
        gap = np.hypot(*(tr.state[:, i, :2] - tr.state[:, j, :2]).T) - 2 * rad
        _pass(tr, log, nav, (i, j), gap, k, "closest pass (no contact)", window_s, rad)


def inside_margin(sc: Any, res: Any, log: _Log, margin_m: float) -> list[tuple[float, float]]:
    """Every planner step of a navigated robot with a scripted mover's true surface nearer than
    ``margin_m``: (true gap, the gap by the nearest mover disc handed to the layer; nan for
    none), from the step's own pose estimate as the layer has it."""
    tr = res.trajectory
    rad = sc.robot.radius_m
    movers = [j for j, rid in enumerate(tr.robot_ids) if rid not in {r.id for r in sc.navigated}]
    out = []
    for rid, rows in log.rows.items():
        i = tr.robot_ids.index(rid)
        for row in rows:
            k = min(int(np.searchsorted(tr.t_s, row["t"] - 1e-9)), len(tr.t_s) - 1)
            me = tr.state[k, i, :2]
            for j in movers:
                ot = tr.state[k, j, :2]
                true_gap = float(np.linalg.norm(ot - me)) - 2 * rad
                if true_gap >= margin_m:
                    continue
                discs = row.get("movers", ())
                lgap = math.nan
                if discs:
                    d = min(discs, key=lambda d: math.hypot(d[0] - ot[0], d[1] - ot[1]))
                    lgap = math.hypot(d[0] - row["x"], d[1] - row["y"]) - rad - d[4]
                out.append((true_gap, lgap))
    return out


def _pass(
    tr: Any,
    log: _Log,
    nav: set[str],
    pair: tuple[int, int],
    gap: Any,
    k: int,
    label: str,
    window_s: float,
    rad: float,
) -> None:
    """One close pass: the bodies' speeds along the line of centres, each planner's view."""
    i, j = pair
    a, b = tr.robot_ids[i], tr.robot_ids[j]
    t = float(tr.t_s[k])
    kind = "navigated pair" if {a, b} <= nav else "navigated robot and scripted mover"
    print(f"\n### {label} {a}–{b} ({kind}): closest {gap[k]:.4f} m at {t:.2f} s")
    print("\n| t s | gap m | " + f"{a} toward m/s | {b} toward m/s | nearest third body |")
    print("|---|---|---|---|---|")
    for kk in range(int(np.searchsorted(tr.t_s, t - window_s)), k + 1, 2):
        va, vb = _along(tr, i, j, kk)
        g3, m3, n3 = min(
            (float(np.linalg.norm(tr.state[kk, m, :2] - tr.state[kk, n, :2])) - 2 * rad, m, n)
            for n in (i, j)
            for m in range(len(tr.robot_ids))
            if m not in (i, j)
        )
        toward = _along(tr, n3, m3, kk)[1]
        near = f"{tr.robot_ids[m3]} ({g3:.3f}; {toward:+.2f} m/s toward {tr.robot_ids[n3]})"
        print(f"| {tr.t_s[kk]:.2f} | {gap[kk]:.4f} | {va:.3f} | {vb:.3f} | {near} |")
    for me, oi in ((a, j), (b, i)):
        if me in nav:
            movers = [m for m, rid in enumerate(tr.robot_ids) if rid not in nav]
            view = (tr.robot_ids.index(me), oi)
            _robot_view(log.rows[me], tr, view, t, window_s, rad, movers)


def _robot_view(
    rows: list[dict[str, Any]],
    tr: Any,
    ij: tuple[int, int],
    t: float,
    window_s: float,
    rad: float,
    movers: Sequence[int],
) -> None:
    """What robot i's planner handed the layer about body j in the window before t
    (``movers``: the scripted movers' indices)."""
    i, j = ij
    print(f"\n{tr.robot_ids[i]}'s planner about {tr.robot_ids[j]}:\n")
    head = "| t s | true gap m | layer's gap m | disc kind | disc centre err m | fix moved m "
    head += "| LP ok | held | est pose err m | cmd toward m/s | layer's v "
    print(head + "| v, true movers | v, true movers, no grid |")
    print("|---" * 13 + "|")
    for row in rows:
        if not t - window_s - 1e-9 <= row["t"] <= t + 0.05:
            continue
        k = min(int(np.searchsorted(tr.t_s, row["t"] - 1e-9)), len(tr.t_s) - 1)
        me, ot = tr.state[k, i, :2], tr.state[k, j, :2]
        true_gap = float(np.linalg.norm(ot - me)) - 2 * rad
        cand = [("peer", d) for d in row.get("peers", ())]
        cand += [("mover", d) for d in row.get("movers", ())]
        u = (ot - me) / max(float(np.linalg.norm(ot - me)), 1e-9)
        toward = float(np.dot(row["cmd"], u))
        est_err = math.hypot(row["x"] - me[0], row["y"] - me[1])
        if cand:
            kind, d = min(cand, key=lambda c: math.hypot(c[1][0] - ot[0], c[1][1] - ot[1]))
            lgap = math.hypot(d[0] - row["x"], d[1] - row["y"]) - rad - d[4]
            err = math.hypot(d[0] - ot[0], d[1] - ot[1])
            moved = "-"
            if kind == "peer" and "fix" in row:
                b0, b1 = row["fix"]
                m = [math.hypot(p[0] - q[0], p[1] - q[1]) for p, q in zip(b0, b1, strict=True)]
                moved = f"{max(m, default=0.0):.3f}"
            cells = f"{lgap:.3f} | {kind} | {err:.3f} | {moved}"
        else:
            cells = "- | none | - | -"
        ok = row.get("ok", "-")
        print(
            f"| {row['t']:.2f} | {true_gap:.3f} | {cells} | {ok} | {row['held']} "
            f"| {est_err:.3f} | {toward:.3f} | {_resolve(row, tr, k, movers)} |"
        )


def _resolve(row: dict[str, Any], tr: Any, k: int, movers: Sequence[int]) -> str:
    """The step's layer as run, then re-solved with the scripted movers' true discs (their
    true centres and velocities, the tracker's radius) in place of the tracked ones, with and
    without the grid's hard half-planes: "(vx, vy) ok|INF" each (one step, not closed loop)."""
    if "args" not in row:
        return "- | - | -"
    a = list(row["args"])
    r = a[13][0][4] if a[13] else 0.2  # the tracker's disc radius (MoverParams.radius_m)
    a[13] = tuple((*tr.state[k, j, 0:2], *tr.state[k, j, 3:5], r) for j in movers)
    true = ps.orca_velocity(*a)  # type: ignore[attr-defined]
    a[12] = []
    bare = ps.orca_velocity(*a)  # type: ignore[attr-defined]
    lx, ly = row["layer"]
    cells = [f"({lx:+.2f}, {ly:+.2f})"]
    cells += [f"({v[0]:+.2f}, {v[1]:+.2f}) {'ok' if v[2] else 'INF'}" for v in (true, bare)]
    return " | ".join(cells)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--seeds", default="14", help="e.g. 14, 10,14 or 0-9")
    ap.add_argument("--window-s", type=float, default=0.5)
    ap.add_argument(
        "--below-m", type=float, default=-math.inf, help="no contact: the closest pass below this"
    )
    ap.add_argument(
        "--inside-m",
        type=float,
        default=0.0,
        help="also summarise the steps with a mover's true surface nearer than this",
    )
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    overrides = parse_overrides(a.set)
    steps: list[tuple[float, float]] = []
    for seed in _seeds(a.seeds):
        print(f"\n## {a.scenario} seed {seed}")
        sc, res, log = run(a.scenario, seed, overrides)
        nav = res.navigated
        gaps = [r.min_robot_clearance_m for r in nav if r.min_robot_clearance_m is not None]
        print(
            f"\n{sum(1 for r in nav if r.reached)}/{len(nav)} arrived, "
            f"{sum(r.robot_contacts for r in nav)} robot contacts, "
            f"min robot clearance {min(gaps, default=math.nan):.3f} m"
        )
        report(sc, res, log, a.window_s, a.below_m)
        if a.inside_m > 0.0:
            steps += inside_margin(sc, res, log, a.inside_m)
    if a.inside_m > 0.0:
        _summary(steps, a.inside_m, load_scenario(a.scenario).robot.ir_min_range_m)
    return 0


def _summary(steps: list[tuple[float, float]], inside_m: float, d_min_m: float) -> None:
    """The steps inside ``inside_m`` of a mover: how near the layer's disc put it."""
    n = len(steps)
    seen = [(t, g) for t, g in steps if not math.isnan(g)]
    floor = sum(1 for _, g in seen if abs(g - d_min_m) <= 1e-3)
    under = sum(1 for _, g in seen if g < inside_m - 1e-3)
    print(f"\n## steps with a scripted mover's true surface nearer than {inside_m} m: {n}")
    if not seen:
        return
    tg = np.array([t for t, _ in seen])
    lg = np.array([g for _, g in seen])
    print(
        f"with a mover disc handed to the layer {len(seen)}; true gap median {np.median(tg):.3f} m"
        f" (min {tg.min():.3f}); the layer's gap median {np.median(lg):.3f} m"
        f" (min {lg.min():.3f}); at the IR floor d_min = {d_min_m} m (±1 mm) {floor},"
        f" nearer than {inside_m} m {under}"
    )


if __name__ == "__main__":
    raise SystemExit(main())
