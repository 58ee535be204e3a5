"""Cost of fleet awareness per planner step against the number of peers, in µs.

Run:  .venv/bin/python benchmarks/bench_peer_stage.py [--peers 0,1,5,10,21] [--n 300]

One ``pfoa`` planner (fleet awareness on, its default) stands at the centre of a 12 × 9 m field
heading for a goal 5 m away and reads nine fixed IR ranges; N peers (radius 0.09 m, a pose
0.02 s old, speeds up to 0.4 m/s per axis) are scattered over the field with a seeded
generator, none within 0.5 m of the robot — 21 peers is a robot's view in an 11-a-side match.
Per N: the whole ``step`` with those peers, and the peer stage's parts on the same inputs
(``begin``: the usable peers; ``explained_rays``: the IR hits on peers; ``forget``: the grid
cells under them; ``velocity``: the reciprocal velocity layer), each the best of five rounds of
``--n`` calls in this thread's CPU time (``time.thread_time``: less sensitive than wall time to
other load on the machine), and the step's ratio to the step without peers in the same
run (the figure to compare across loaded machines); and the step without peers against the same
planner without the moving-obstacle tracker (``peers.movers.enabled`` off).  Prints the load
average.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from collections.abc import Callable

import numpy as np

from pfoa import Planner, make_planner
from pfoa.peers import Peer


def _peers(n: int, rng: np.random.Generator) -> tuple[Peer, ...]:
    out: list[Peer] = []
    while len(out) < n:
        x, y = float(rng.uniform(-6.0, 6.0)), float(rng.uniform(-4.5, 4.5))
        if math.hypot(x, y) > 0.5:
            vx, vy = (float(v) for v in rng.uniform(-0.4, 0.4, 2))
            out.append(Peer(x, y, vx, vy, 0.09, 0.02, f"p{len(out)}"))
    return tuple(out)


def _best_us(f: Callable[[], object], n: int) -> float:
    rounds = []
    for _ in range(5):
        t = time.thread_time()
        for _ in range(n):
            f()
        rounds.append((time.thread_time() - t) / n)
    return min(rounds) * 1e6


_POSE, _GOAL, _DT = (0.0, 0.0, 0.3), (5.0, 1.0), 0.02
_U = np.exp(1j * np.linspace(-1.5, 1.5, 9))  # the rays' directions at that pose (near enough)


def _row(
    planner: Planner, peers: tuple[Peer, ...], ranges: np.ndarray, n: int
) -> tuple[float, list[float]]:
    """The step with these peers, and the peer stage's four parts on the same inputs, in µs."""
    step = _best_us(lambda: planner.step(ranges, _POSE, _GOAL, _DT, peers=peers), n)
    stage = planner._s.peers  # the planner's own stage (benchmark only)
    assert stage is not None, "fleet awareness is off"
    stage.begin(peers)
    ctx, grid = planner._ctx, planner._s.grid  # the last step's context and grid
    parts = [
        _best_us(lambda: stage.begin(peers), n),
        _best_us(lambda: stage.explained_rays(ranges, 0.0, 0.0, _U.real, _U.imag), n),
        _best_us(lambda: stage.forget(grid), n),
        _best_us(lambda: stage.velocity(ctx, 0.5, 0.1), n),
    ]
    return step, parts


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--peers", default="0,1,5,10,21", help="peer counts, comma-separated")
    ap.add_argument("--n", type=int, default=300, help="calls per round")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    planner = make_planner("pfoa")
    assert isinstance(planner, Planner)
    ranges = np.array([0.5, np.inf, 1.2, np.inf, 0.8, np.inf, np.inf, 1.9, np.inf])
    for _ in range(20):  # a grid with something in it
        planner.step(ranges, _POSE, _GOAL, _DT)
    base = _best_us(lambda: planner.step(ranges, _POSE, _GOAL, _DT), args.n)
    # the same step without the moving-obstacle tracker (pfoa.movers)
    plain = make_planner("pfoa", **{"peers.movers.enabled": False})
    for _ in range(20):
        plain.step(ranges, _POSE, _GOAL, _DT)
    no_trk = _best_us(lambda: plain.step(ranges, _POSE, _GOAL, _DT), args.n)
    print(
        f"load average {os.getloadavg()[0]:.2f}; step without peers {base:.1f} µs "
        f"(without the mover tracker {no_trk:.1f} µs, ratio {base / no_trk:.2f})"
    )
    print(f"{'peers':>5}{'begin':>9}{'explained':>11}{'forget':>9}{'velocity':>10}"
          f"{'step':>9}{'step/none':>11}")  # fmt: skip
    for n in (int(v) for v in args.peers.split(",")):
        step, parts = _row(planner, _peers(n, rng), ranges, args.n)
        print(f"{n:>5}{parts[0]:>9.1f}{parts[1]:>11.1f}{parts[2]:>9.1f}{parts[3]:>10.1f}"
              f"{step:>9.1f}{step / base:>11.2f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
