"""The moving-obstacle tracker's error: its handed-on discs against the true movers.

Runs dynamic-bench episodes in this process as ``pfoa-soccer bench dynamic`` does
(:func:`sim.bench.dynamic.dynamic_scenario`, world seed = episode, the default fleet) with an
observer of every body's true state.  Each planner's :class:`pfoa.movers.MoverTracker` is
shadowed by one tracker per variant (``--variant NAME:field=value,...``: the planner's
``MoverParams`` with those fields replaced), fed the same readings in the same steps;
the planner itself drives with its own tracker (``--drive field=value,...``: with those fields
replaced), so every variant is judged on the same inputs.
After each step, every disc a tracker hands on (:meth:`~pfoa.movers.MoverTracker.discs`) is
compared with the nearest true mover within ``--match-m`` of it: the centre's distance and the
velocity's error; "near" rows are those whose mover is within 0.30 m (surface gap) of the
tracking robot's pose.  Printed per variant: disc-steps, centre error and velocity error,
median and p90, all and near, and the false disc-steps (handed on with no true mover within
``--match-m``: a wall's false track, or a track far off its mover).  ``--layouts 0-3`` runs
the generated layouts of every family instead (static obstacles only, ``--noise`` on or
off, as ``bench generalize`` runs them): there every handed-on disc is a false one.

    .venv/bin/python benchmarks/tracker_error.py --episodes 0-5 --drive velocity_filter=false \
        --variant slope:velocity_filter=false --variant filter: --variant centres:rim_update=false
    .venv/bin/python benchmarks/tracker_error.py --layouts 0-3 --variant main: \
        --variant b5:birth_speed_sigma_mps=0.5
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from typing import Any

import numpy as np

import pfoa.movers as mv
from sim.bench.dynamic import dynamic_scenario
from sim.loop import Frame, Observer, PlannerSource, TickLoop
from sim.runner import make_planners
from sim.world import World

NEAR_GAP_M = 0.30
BODY_M = 0.40  # a robot's radius plus a mover's (both 0.20 m)


def _value(text: str) -> Any:
    if text in ("true", "false"):
        return text == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def parse_variant(spec: str) -> tuple[str, dict[str, Any]]:
    """``NAME:field=value,field=value`` (``NAME:`` alone: the planner's own parameters)."""
    name, _, rest = spec.partition(":")
    fields = {}
    for item in filter(None, rest.split(",")):
        k, _, v = item.partition("=")
        fields[k] = _value(v)
    return name, fields


class Shadows:
    """Per planner tracker: one shadow per variant, fed what the planner's tracker is fed, and
    the rows of every handed-on disc against the truth."""

    def __init__(self, variants: list[tuple[str, dict[str, Any]]], match_m: float) -> None:
        self.init = mv.MoverTracker.__init__  # (before :func:`install` wraps it)
        # per planner tracker: its parameters before ``--drive`` (the shadows' before their
        # variant's fields)
        self.base: dict[int, mv.MoverParams] = {}
        self.variants = variants
        self.match_m = match_m
        self.truth: dict[str, Any] = {}
        self.trackers: dict[int, list[mv.MoverTracker]] = {}
        self.pose: dict[int, tuple[float, float]] = {}
        self.seen: dict[int, float] = {}
        self.rows: dict[str, list[tuple[float, float, float]]] = {n: [] for n, _ in variants}
        self.cost: dict[str, float] = {n: 0.0 for n, _ in variants}
        self.diag: dict[str, list[tuple[float, ...]]] = {n: [] for n, _ in variants}
        # per variant: (robot, mover) steps within NEAR_GAP_M, of them with a disc within match_m
        self.cover: dict[str, list[int]] = {n: [0, 0] for n, _ in variants}
        # per variant: handed-on discs with no true mover within match_m (a wall's false track)
        self.false: dict[str, int] = {n: 0 for n, _ in variants}

    def shadows(self, tr: mv.MoverTracker) -> list[mv.MoverTracker]:
        got = self.trackers.get(id(tr))
        if got is None:
            got = []
            for _, f in self.variants:
                sh = object.__new__(mv.MoverTracker)
                self.init(sh, dataclasses.replace(self.base[id(tr)], **f), tr.robot_radius_m,
                          tr.max_range_m, tr.min_range_m)  # fmt: skip
                got.append(sh)
            self.trackers[id(tr)] = got
        return got

    def log(self, key: int, t_s: float) -> None:
        if self.seen.get(key) == t_s:
            return
        self.seen[key] = t_s
        px, py = self.pose[key]
        movers = [s for k, s in self.truth.items() if k.startswith("m")]
        others = [s for k, s in self.truth.items() if not k.startswith("m")]
        if not movers:
            for (name, _), sh in zip(self.variants, self.trackers[key], strict=True):
                self.false[name] += len(sh.discs(t_s))
            return
        close = [s for s in movers if math.hypot(s.x_m - px, s.y_m - py) - BODY_M < NEAR_GAP_M]
        for (name, _), sh in zip(self.variants, self.trackers[key], strict=True):
            got = sh.discs(t_s)
            for s in close:
                self.cover[name][0] += 1
                self.cover[name][1] += any(
                    math.hypot(s.x_m - g[0], s.y_m - g[1]) <= self.match_m for g in got
                )
            for x, y, vx, vy, _r in got:
                d, s = min(((math.hypot(s.x_m - x, s.y_m - y), s) for s in movers), key=_first)
                if d > self.match_m:
                    self.false[name] += 1
                    continue
                gap = math.hypot(s.x_m - px, s.y_m - py) - BODY_M
                ev = math.hypot(vx - s.vx_mps, vy - s.vy_mps)
                peer = min(math.hypot(q.x_m - x, q.y_m - y) for q in others)
                self.rows[name].append((d, ev, gap))
                self.diag[name].append(
                    (d, ev, gap, math.hypot(s.vx_mps, s.vy_mps), math.hypot(vx, vy), peer)
                )


def _first(a: tuple[float, Any]) -> float:
    return a[0]


def install(box: Shadows, drive: dict[str, Any]) -> None:
    """Wrap :class:`MoverTracker`'s ``update``/``reset``/``discs`` (the planner's trackers feed
    their shadows and log at each hand-on) and its constructor (the planners' own trackers
    with ``drive``'s fields replaced; the shadows are built from the unwrapped one)."""
    update, reset, discs = mv.MoverTracker.update, mv.MoverTracker.reset, mv.MoverTracker.discs
    init = mv.MoverTracker.__init__
    own: set[int] = set()

    def w_init(self: mv.MoverTracker, params: mv.MoverParams, *a: Any, **kw: Any) -> None:
        box.base[id(self)] = params
        init(self, dataclasses.replace(params, **drive), *a, **kw)

    def w_update(self: mv.MoverTracker, t_s: float, ranges_m: Any, x_m: float, y_m: float,
                 u: Any, skip: Any = None) -> None:  # fmt: skip
        update(self, t_s, ranges_m, x_m, y_m, u, skip)
        if id(self) in own:
            return
        shadows = box.shadows(self)
        own.update(id(s) for s in shadows)
        box.pose[id(self)] = (x_m, y_m)
        for (name, _), sh in zip(box.variants, shadows, strict=True):
            c = time.perf_counter()
            update(sh, t_s, ranges_m.copy(), x_m, y_m, u.copy(), skip)
            box.cost[name] += time.perf_counter() - c

    def w_reset(self: mv.MoverTracker) -> None:
        reset(self)
        for sh in box.trackers.get(id(self), []):
            reset(sh)

    def w_discs(self: mv.MoverTracker, t_s: float) -> Any:
        out = discs(self, t_s)
        if id(self) in box.trackers:
            box.log(id(self), t_s)
        return out

    mv.MoverTracker.__init__ = w_init  # type: ignore[method-assign]
    mv.MoverTracker.update = w_update  # type: ignore[method-assign]
    mv.MoverTracker.reset = w_reset  # type: ignore[method-assign]
    mv.MoverTracker.discs = w_discs  # type: ignore[method-assign]


class Truth(Observer):
    def __init__(self, box: Shadows) -> None:
        self.box = box

    def on_frame(self, frame: Frame) -> None:
        self.box.truth = dict(frame.truth)


def run_episode(k_movers: int, episode: int, box: Shadows) -> None:
    sc = dynamic_scenario(k_movers, episode, method="pfoa")
    world = World(sc, seed=episode)
    obs = world.reset(seed=episode)
    src = PlannerSource(sc, make_planners(sc, world, None, None))
    box.trackers, box.pose, box.seen = {}, {}, {}
    TickLoop(world, obs, src, [Truth(box)]).run()


def run_layout(family: str, index: int, noise: bool) -> None:
    """One generated layout (static obstacles only), as ``bench generalize`` runs it: every
    disc handed on is a false one."""
    from sim.bench.generalize import EarlyEnd
    from sim.layouts import generate_layout_and_graph
    from sim.runner import run_inproc

    sc, graph = generate_layout_and_graph(family, index, seed=0, noise=noise)
    run_inproc(sc, seed=index, planner="pfoa", graph=graph, stop=EarlyEnd(sc))


def _episodes(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def summary(rows: list[tuple[float, float, float]]) -> dict[str, Any]:
    a = np.asarray(rows, dtype=float).reshape(-1, 3)
    near = a[a[:, 2] < NEAR_GAP_M]

    def q(v: np.ndarray[Any, Any]) -> list[float]:
        if v.size == 0:
            return [math.nan, math.nan]
        return [round(float(np.median(v)), 3), round(float(np.quantile(v, 0.9)), 3)]

    return {
        "disc_steps": int(a.shape[0]),
        "pos_m": q(a[:, 0]),
        "vel_mps": q(a[:, 1]),
        "near_disc_steps": int(near.shape[0]),
        "near_pos_m": q(near[:, 0]),
        "near_vel_mps": q(near[:, 1]),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", default="0-4", help="e.g. 0-4 or 0,3,7-9")
    ap.add_argument("--movers", type=int, default=10)
    ap.add_argument("--variant", action="append", default=None, help="NAME:field=value,...")
    ap.add_argument("--match-m", type=float, default=0.5)
    ap.add_argument(
        "--drive", default="", help="field=value,...: the planners' own trackers (default: as is)"
    )
    ap.add_argument("--dump", default=None, help="the rows per variant (.npy of a dict)")
    ap.add_argument(
        "--layouts", default="", help="e.g. 0-3: generated layouts of every family instead"
    )
    ap.add_argument("--noise", action="store_true", help="with --layouts: noise on")
    args = ap.parse_args()
    variants = [parse_variant(v) for v in (args.variant or ["main:"])]
    box = Shadows(variants, args.match_m)
    install(box, dict(parse_variant("drive:" + args.drive)[1]))
    if args.layouts:
        from sim.layouts import FAMILIES

        box.truth = {}
        for fam in FAMILIES:
            for i in _episodes(args.layouts):
                box.trackers, box.pose, box.seen = {}, {}, {}
                run_layout(fam, i, args.noise)
            print(f"# {fam} done", file=sys.stderr, flush=True)
    for e in _episodes(args.episodes) if not args.layouts else []:
        run_episode(args.movers, e, box)
        print(f"# episode {e} done", file=sys.stderr, flush=True)
    print("| variant | disc-steps | centre m, median (p90) | velocity m/s, median (p90) | "
          "near: disc-steps | near: centre m | near: velocity m/s | near movers with a disc | "
          "false disc-steps | shadow s |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, _ in variants:
        s = summary(box.rows[name])
        print(
            f"| {name} | {s['disc_steps']} | {s['pos_m'][0]} ({s['pos_m'][1]}) | "
            f"{s['vel_mps'][0]} ({s['vel_mps'][1]}) | {s['near_disc_steps']} | "
            f"{s['near_pos_m'][0]} ({s['near_pos_m'][1]}) | "
            f"{s['near_vel_mps'][0]} ({s['near_vel_mps'][1]}) | "
            f"{box.cover[name][1]}/{box.cover[name][0]} | {box.false[name]} | "
            f"{box.cost[name]:.2f} |"
        )
        print(json.dumps({"variant": name, **s, "false": box.false[name]}), file=sys.stderr)
    if args.dump:
        np.save(args.dump, {n: np.asarray(v) for n, v in box.diag.items()}, allow_pickle=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
