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
"""

from __future__ import annotations

import argparse
import cProfile
import hashlib
import os
import pstats
import struct
import time
from collections.abc import Sequence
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="soccer-22")
    ap.add_argument("--duration", type=float, default=4.0, help="simulated seconds recorded")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--robots", type=int, default=0, help="replay only the first N robots")
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    _, calls, made = record(args.scenario, args.duration)
    ids = sorted(calls)[: args.robots or None]
    steps = sum(len(calls[r]) for r in ids)
    peers = sum(len(c[4] or ()) for r in ids for c in calls[r]) / max(steps, 1)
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
