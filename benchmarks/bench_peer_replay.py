"""The planner step of a real match frame by frame: a ``soccer-22`` run's inputs replayed.

Run:  .venv/bin/python benchmarks/bench_peer_replay.py [--duration 4] [--rounds 3] [--robots 22]

Records what every navigated robot's planner is handed in the first ``--duration`` simulated
seconds of ``soccer-22`` seed 0 in process (IR ranges, pose, goal, dt and the ``peers``, 21 of
them in an 11-a-side match), then replays each robot's inputs on a fresh planner of the same
kind, ``--rounds`` times, timing the steps in this thread's CPU time (``time.thread_time``; the
best round is printed).  Prints µs per step, the mean number of peers, and a SHA-256 of every
command the replay returned (velocity, turn rate, wheel speeds, bit for bit): two trees whose
planners give the same digest plan this stretch of the match identically.  ``--profile``: a
cProfile of one round instead (the top functions by internal time).

In one process:  ``--inproc DIR [--rounds N] [--interleave]`` loads DIR's ``pfoa`` as a second
package (a renamed copy, as ``bench_planner.py --inproc`` does) and replays the same recording
on both trees' planners (each made as this tree's factory makes it, from the same scenario's
robot and map turned into the other tree's classes; the peers likewise, before the timing):
round by round, the order flipped each round, or with ``--interleave`` step by step in turn
(each recorded step to both trees' planners of that robot, which goes first alternating),
the garbage collector off while timing.  Prints each round's µs a step of both trees and their
ratio, the median over the rounds of each tree's µs and of the ratio (range), and both trees'
digests: the same digest, the same commands bit for bit.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import gc
import hashlib
import importlib
import os
import pstats
import statistics
import struct
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from pfoa.geometry import StaticMap
from pfoa.interface import PlannerProtocol
from pfoa.peers import Peer
from sim.loop import StopRule
from sim.runner import default_planner_factory, run_inproc
from sim.scenario import RobotSpec, Scenario
from sim.scenarios import load_scenario

Call = tuple[list[float], tuple[float, ...], tuple[float, ...], float, tuple[Peer, ...] | None]


class _Recording:
    """A planner that writes down every step's inputs and forwards them."""

    def __init__(self, inner: PlannerProtocol, calls: list[Call]) -> None:
        self._inner, self._calls = inner, calls
        self.peer_params = getattr(inner, "peer_params", None)

    def step(self, ranges: Any, pose: Any, goal: Any, dt: float, **kw: Any) -> Any:
        peers = kw.get("peers")
        self._calls.append(
            (list(ranges), tuple(pose), tuple(goal), dt, None if peers is None else tuple(peers))
        )
        return self._inner.step(ranges, pose, goal, dt, **kw)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


class _Ticks(StopRule):
    def __init__(self, n: int) -> None:
        self.n = n

    def on_frame(self, frame: Any) -> None:
        self.n -= 1

    def should_stop(self) -> bool:
        return self.n < 0


def record(name: str, duration_s: float) -> tuple[Scenario, dict[str, list[Call]], dict[str, Any]]:
    """Every navigated robot's step inputs over the first ``duration_s`` of ``name``."""
    scenario = load_scenario(name)
    calls: dict[str, list[Call]] = {}
    made: dict[str, Any] = {}

    def factory(pname: str, spec: RobotSpec, sc: Scenario, wm: StaticMap) -> Any:
        calls[spec.id] = []
        made[spec.id] = (pname, spec, sc, wm)
        return _Recording(default_planner_factory(pname, spec, sc, wm), calls[spec.id])

    run_inproc(
        scenario,
        seed=0,
        planner_factory=factory,
        stop=_Ticks(round(duration_s / scenario.control_dt_s)),
    )
    return scenario, calls, made


def _pack(cmd: Any) -> bytes:
    return struct.pack("<6d", cmd.vx, cmd.vy, cmd.omega, *cmd.wheel_speeds)


def replay(
    calls: dict[str, list[Call]], made: dict[str, Any], ids: Sequence[str]
) -> tuple[float, str]:
    """Replay each robot's inputs on a fresh planner: (CPU s of the steps, digest)."""
    h = hashlib.sha256()
    total = 0.0
    for rid in ids:
        planner = default_planner_factory(*made[rid])
        step = planner.step
        for ranges, pose, goal, dt, peers in calls[rid]:
            t = time.thread_time()
            cmd = (
                step(ranges, pose, goal, dt)
                if peers is None
                else step(ranges, pose, goal, dt, peers=peers)
            )
            total += time.thread_time() - t
            h.update(_pack(cmd))
    return total, h.hexdigest()


def as_other(obj: Any, mod: Any) -> Any:
    """``obj`` with each of this tree's ``pfoa`` dataclasses in it (tuples and lists gone
    through) made again as the same-named class of ``mod``, another tree's ``pfoa``."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        home = type(obj).__module__
        if home == "pfoa" or home.startswith("pfoa."):
            cls = getattr(importlib.import_module(mod.__name__ + home[4:]), type(obj).__name__)
            return cls(
                **{
                    f.name: as_other(getattr(obj, f.name), mod)
                    for f in dataclasses.fields(obj)
                    if f.init
                }
            )
        return obj
    if isinstance(obj, tuple):
        return tuple(as_other(x, mod) for x in obj)
    if isinstance(obj, list):
        return [as_other(x, mod) for x in obj]
    return obj


def other_factory(mod: Any) -> Callable[..., Any]:
    """:func:`sim.runner.default_planner_factory` with ``mod``'s (another tree's ``pfoa``)
    planners."""

    def make(name: str, spec: RobotSpec, scenario: Scenario, world_map: StaticMap) -> Any:
        return mod.registry.make_planner(
            name,
            robot=as_other(scenario.robot, mod),
            world_map=as_other(world_map, mod),
            paper_mode=scenario.paper_mode,
        )

    return make


def replay_pair(
    calls: tuple[dict[str, list[Call]], dict[str, list[Call]]],
    made: dict[str, Any],
    ids: Sequence[str],
    factories: tuple[Callable[..., Any], Callable[..., Any]],
    interleave: bool,
    flip: bool,
) -> tuple[tuple[float, str], tuple[float, str]]:
    """Both trees' planners on the same recorded inputs (``calls``: each tree's copy, its own
    peers): (CPU s of the steps, digest) of each.  ``interleave``: step by step in turn (which
    goes first alternating, starting with the second when ``flip``); else this tree's whole
    replay then the other's (the other first when ``flip``)."""
    hs = (hashlib.sha256(), hashlib.sha256())
    total = [0.0, 0.0]
    clock = time.thread_time
    gc.collect()
    gc.disable()
    try:
        if interleave:
            for rid in ids:
                steps = tuple(f(*made[rid]).step for f in factories)
                for k, pair in enumerate(zip(calls[0][rid], calls[1][rid], strict=True)):
                    for i in (1, 0) if (k % 2 == 1) != flip else (0, 1):
                        ranges, pose, goal, dt, peers = pair[i]
                        t = clock()
                        cmd = (
                            steps[i](ranges, pose, goal, dt)
                            if peers is None
                            else steps[i](ranges, pose, goal, dt, peers=peers)
                        )
                        total[i] += clock() - t
                        hs[i].update(_pack(cmd))
        else:
            for i in (1, 0) if flip else (0, 1):
                for rid in ids:
                    step = factories[i](*made[rid]).step
                    for ranges, pose, goal, dt, peers in calls[i][rid]:
                        t = clock()
                        cmd = (
                            step(ranges, pose, goal, dt)
                            if peers is None
                            else step(ranges, pose, goal, dt, peers=peers)
                        )
                        total[i] += clock() - t
                        hs[i].update(_pack(cmd))
    finally:
        gc.enable()
    return (total[0], hs[0].hexdigest()), (total[1], hs[1].hexdigest())


def inproc(
    tree: Path,
    calls: dict[str, list[Call]],
    made: dict[str, Any],
    ids: Sequence[str],
    rounds: int,
    interleave: bool,
) -> None:
    """This tree's and ``tree``'s planners on the same recording in one process (see the
    module docstring)."""
    from bench_planner import _other_pfoa  # benchmarks/ is the script's directory

    other = _other_pfoa(tree)
    theirs = {rid: [(*c[:4], as_other(c[4], other)) for c in cs] for rid, cs in calls.items()}
    steps = sum(len(calls[r]) for r in ids)
    factories = (default_planner_factory, other_factory(other))
    this_us, other_us, ratios, loads = [], [], [], []
    digests = ("", "")
    for r in range(rounds):
        loads.append(os.getloadavg()[0])
        (a, da), (b, db) = replay_pair(
            (calls, theirs), made, ids, factories, interleave, flip=r % 2 == 1
        )
        digests = (da, db)
        this_us.append(a / steps * 1e6)
        other_us.append(b / steps * 1e6)
        ratios.append(a / b)
        print(
            f"# round {r + 1}: this {this_us[-1]:.1f} µs, other {other_us[-1]:.1f} µs a step, "
            f"this / other {ratios[-1]:.3f}",
            flush=True,
        )
    how = ", step by step in turn" if interleave else ""
    print(
        f"{rounds} rounds in one process{how} against {tree} (load average "
        f"{min(loads):.2f}–{max(loads):.2f}); {len(ids)} robots, {steps} steps; "
        f"this {statistics.median(this_us):.1f} µs, other {statistics.median(other_us):.1f} µs "
        f"a step (medians), this / other {statistics.median(ratios):.3f} "
        f"({min(ratios):.3f}–{max(ratios):.3f}); sha256 this {digests[0][:16]}, other "
        f"{digests[1][:16]} ({'the same' if digests[0] == digests[1] else 'DIFFERENT'})"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="soccer-22")
    ap.add_argument("--duration", type=float, default=4.0, help="simulated seconds recorded")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--robots", type=int, default=0, help="replay only the first N robots")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument(
        "--inproc", type=Path, help="another checkout's planners replayed beside this tree's"
    )
    ap.add_argument("--interleave", action="store_true", help="with --inproc: step by step in turn")
    args = ap.parse_args()
    _, calls, made = record(args.scenario, args.duration)
    ids = sorted(calls)[: args.robots or None]
    steps = sum(len(calls[r]) for r in ids)
    peers = sum(len(c[4] or ()) for r in ids for c in calls[r]) / max(steps, 1)
    if args.inproc is not None:
        inproc(args.inproc.resolve(), calls, made, ids, args.rounds, args.interleave)
        return 0
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        replay(calls, made, ids)
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(30)
        return 0
    best, digest = float("inf"), ""
    for _ in range(args.rounds):
        cpu, digest = replay(calls, made, ids)
        best = min(best, cpu)
    print(
        f"load average {os.getloadavg()[0]:.2f}; {len(ids)} robots, {steps} steps, "
        f"{peers:.1f} peers a step; best of {args.rounds}: {best / steps * 1e6:.1f} µs a step; "
        f"sha256 {digest[:16]}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
