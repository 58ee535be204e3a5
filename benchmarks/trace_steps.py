"""Every planner step of a soccer run, per robot, with the velocity layer's inputs per peer.

Runs a scenario in process as ``benchmarks/soccer_seeds.py`` does (world seed ``--seed``;
``--set KEY=VALUE`` planner overrides) and logs, per navigated robot and planner step: the
time, the pose estimate, the goal distance, whether it is held on its goal, the translation
law's velocity (the wish), the peer stage's lagged preference, the preference after the
keep-right rule's shaping (lane and turn), the layer's answer and whether its half-planes were
all met, the command, the route's target and replans — and per peer in the layer's range its id,
its gap (surface to surface, on the disc the layer was given), the side committed before the
step and after it.  The true states come from the run's trajectory.

``--dump FILE`` writes the whole log (a pickle: ``{"seed", "scenario", "rows": {robot: [step,
...]}, "truth": {"t", "ids", "state"}, "results": {robot: (T/T*, T s)}}``) for offline reading;
``SCENARIO`` ``circle-N`` is the swap bench's circle of N (``sim.bench.swap.circle_scenario``,
episode = ``--seed``, every planner with ``peers.enabled`` as the bench's fleet on).
``--robot ID`` prints that robot's steps every ``--every`` steps (its peers in range with
their sides: ``b3:+1`` right, ``-1`` left, ``0`` none, ``b3:-1>+1`` a change in the step).

    .venv/bin/python benchmarks/trace_steps.py soccer-22 --seed 5 --robot y10 --every 5
"""

from __future__ import annotations

import argparse
import math
import pickle
from collections.abc import Sequence
from typing import Any

import numpy as np
from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory
from trace_soccer import StepLog, run_logged

import pfoa.orca as orca_mod
import pfoa.peer_stage as ps
from pfoa import make_planner
from pfoa.planner import Planner
from pfoa.stopping import TranslationLaw
from sim.bench.swap import circle_scenario
from sim.runner import run_inproc


def install(log: StepLog) -> tuple[Any, ...]:
    """Hook the planner's step, the translation law, the peer stage's layer and the shaping."""
    orig = (
        Planner.step,
        TranslationLaw.velocity,
        ps.PeerStage.velocity,
        ps.orca_velocity,  # type: ignore[attr-defined]
        orca_mod._shape_preference,
    )
    step0, trans0, vel0, orca0, shape0 = orig

    def step(self: Planner, *a: Any, **k: Any) -> Any:
        row: dict[str, Any] = {}
        log.cur = row
        try:
            cmd = step0(self, *a, **k)
        finally:
            log.cur = None
        ctx = self._ctx
        s = self._s
        row.update(t=ctx.t_s, x=ctx.x_m, y=ctx.y_m, gd=ctx.goal_dist_m, target=ctx.target)
        row.update(cmd=(cmd.vx, cmd.vy), held=self._held)
        if s.route is not None:
            row.update(plans=s.route.plan_count, reason=s.route.last_reason)
        rid = log.robot_of.get(id(self))
        if rid is not None:
            log.rows.setdefault(rid, []).append(row)
        return cmd

    def trans(self: TranslationLaw, *a: Any, **k: Any) -> Any:
        v = trans0(self, *a, **k)
        if log.cur is not None:
            log.cur["wish"] = v
        return v

    def velocity(self: ps.PeerStage, ctx: Any, pref_vx: float, pref_vy: float, *a: Any) -> Any:
        if log.cur is not None:
            log.cur["ids"] = [p.id for p in self._peers]
            log.cur["before"] = dict(self._sides)
            log.cur["pref_in"] = (pref_vx, pref_vy)
            log.cur["vprev"] = ctx.v_prev
        out = vel0(self, ctx, pref_vx, pref_vy, *a)
        if log.cur is not None:
            log.cur["after"] = dict(self._sides)
        return out

    def orca(*a: Any, **k: Any) -> Any:
        vx, vy, ok, sides = orca0(*a, **k)
        if log.cur is not None:
            x, y, rad, peers, params = a[0], a[1], a[4], a[7], a[8]
            gaps = [
                math.hypot(qx - x, qy - y) - (rad + qr + params.margin_m)
                for qx, qy, _, _, qr in peers
            ]
            log.cur.update(lagged=(a[5], a[6]), layer=(vx, vy), ok=ok, sides=sides)
            log.cur.update(gaps=gaps, discs=list(peers), n_obst=len(a[12]) if len(a) > 12 else 0)
        return vx, vy, ok, sides

    def shape(*a: Any, **k: Any) -> Any:
        out = shape0(*a, **k)
        if log.cur is not None:
            log.cur["shaped"] = out
        return out

    Planner.step = step  # type: ignore[method-assign]
    TranslationLaw.velocity = trans  # type: ignore[method-assign]
    ps.PeerStage.velocity = velocity  # type: ignore[method-assign]
    ps.orca_velocity = orca  # type: ignore[attr-defined]
    orca_mod._shape_preference = shape
    return orig


def restore(orig: tuple[Any, ...]) -> None:
    step0, trans0, vel0, orca0, shape0 = orig
    Planner.step = step0  # type: ignore[method-assign]
    TranslationLaw.velocity = trans0  # type: ignore[method-assign]
    ps.PeerStage.velocity = vel0  # type: ignore[method-assign]
    ps.orca_velocity = orca0  # type: ignore[attr-defined]
    orca_mod._shape_preference = shape0


def swap_size(scenario: str) -> int | None:
    """N of a ``circle-N`` scenario name (the swap bench's circle), else None."""
    head, _, n = scenario.partition("-")
    return int(n) if head == "circle" and n.isdigit() else None


def _run_swap(n: int, seed: int, overrides: dict[str, Any], log: StepLog) -> Any:
    """The swap bench's circle of ``n``, episode ``seed``, fleet on, logged."""
    sc = circle_scenario(n)

    def factory(name: str, spec: Any, scen: Any, wm: Any) -> Any:
        kw = {"peers.enabled": True, **overrides}
        pl = make_planner(name, robot=scen.robot, world_map=wm, paper_mode=scen.paper_mode, **kw)
        log.robot_of[id(pl)] = spec.id
        return pl

    orig = install(log)
    try:
        return run_inproc(sc, seed=seed, planner_factory=factory)
    finally:
        restore(orig)


def run(scenario: str, seed: int, overrides: dict[str, Any]) -> dict[str, Any]:
    """One logged run (the pickle's dict of the module's docstring)."""
    log = StepLog()
    n = swap_size(scenario)
    if n is not None:
        res = _run_swap(n, seed, overrides, log)
    else:
        _, res = run_logged(scenario, seed, overrides, log.robot_of, lambda: install(log), restore)
    tr = res.trajectory
    assert tr is not None
    return {
        "seed": seed,
        "scenario": scenario,
        "rows": log.rows,
        "truth": {"t": np.asarray(tr.t_s), "ids": list(tr.robot_ids), "state": tr.state},
        "results": {r.id: (r.t_over_tstar, r.time_s) for r in res.navigated},
    }


def _v(v: Any) -> str:
    return "-" if v is None else f"({v[0]:+.2f},{v[1]:+.2f})"


def step_line(row: dict[str, Any]) -> str:
    """One step as a line: t, goal distance, held, wish → lagged → shaped → answer, peers."""
    peers = []
    ids, gaps = row.get("ids", []), row.get("gaps", [])
    sides = row.get("sides", ())
    before = row.get("before", {})
    for k, pid in enumerate(ids):
        if k < len(gaps) and gaps[k] <= 1.0:
            was, now = before.get(pid, 0), sides[k] if k < len(sides) else 0
            side = f"{was:+d}" if was == now else f"{was:+d}>{now:+d}"
            peers.append(f"{pid}:{gaps[k]:.2f}:{side}")
    shaped = row.get("shaped")
    return (
        f"{row['t']:6.2f} gd {row['gd']:5.2f} {'H' if row['held'] else ' '} "
        f"w {_v(row.get('wish'))} lag {_v(row.get('lagged'))} "
        f"sh {_v(shaped)} out {_v(row.get('layer'))} {'' if row.get('ok', True) else 'INF '}"
        f"cmd {_v(row['cmd'])} | " + " ".join(peers)
    )


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--dump", default="", help="write the whole log here (pickle)")
    ap.add_argument("--robot", action="append", default=[], help="print this robot's steps")
    ap.add_argument("--every", type=int, default=1, help="every n-th step")
    a = ap.parse_args(argv)
    out = run(a.scenario, a.seed, parse_overrides(a.set))
    if a.dump:
        with open(a.dump, "wb") as f:
            pickle.dump(out, f)
    for rid, (ratio, t) in sorted(out["results"].items(), key=lambda kv: -(kv[1][0] or 0)):
        print(f"{rid}: T/T* {ratio}, T {t} s")
    for rid in a.robot:
        print(f"\n## {rid}")
        for row in out["rows"].get(rid, [])[:: a.every]:
            print(step_line(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
