"""What a nav process pays for its peer table: 22 robots' poses at 50 Hz into one process.

    .venv/bin/python benchmarks/bench_pose_feed.py [--seconds 10] [--rounds 1] [--clock]

Every nav process of a match receives every robot's ``pose`` (1100 a second on a 22-robot
field at 50 Hz) for its :class:`services.peers.PeerFeed`, whatever its own robot count: this is
the fixed part of its CPU.  A router, a publisher process putting the poses (validated
msgpack, as the simulator does) and, one after the other, receiver processes that each
subscribe ``soccer/field0/robot/*/pose`` and do one of:

- ``noop``: a callback that only counts (what a zenoh-python subscription costs by itself);
- ``unpack``: ``msgpack.unpackb`` of each payload;
- ``decode``: the services' decoded subscription (``schemas.decode``: unpack + validation);
- ``feed``: a :class:`~services.peers.PeerFeed` expecting the 22 robots (decode + table +
  readiness), no planner.

With ``--clock``, the field's ``clock`` at 50 Hz instead, into a process hosting eleven robots:

- ``clock-subs``: eleven decoded clock subscriptions, one per robot (each handler takes a lock
  and sets two fields, as a nav instance's does);
- ``clock-feed``: one :class:`~services.clock_feed.ClockFeed` handing each message to the same
  eleven handlers (what a nav process does).

Printed per receiver: its CPU seconds per second of traffic (``getrusage`` over ``--seconds``
after a 3 s warm-up) and µs per pose.  Run on a loaded machine, alternate trees rather than
compare with numbers from another time.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import msgpack
import zenoh

from schemas import keys
from services.procs import ServiceProcess, free_port, wait_port
from services.transport import (
    DropCounter,
    ZenohEndpoints,
    declare_decoded_subscriber,
    declare_msgpack_publisher,
    make_config,
    put_msg,
)

FIELD = "field0"
ROBOTS = tuple(f"b{i}" for i in range(1, 12)) + tuple(f"y{i}" for i in range(1, 12))
VARIANTS = ("noop", "unpack", "decode", "feed")
CLOCK_VARIANTS = ("clock-subs", "clock-feed")
HOSTED = 11  # robots of a nav process with --clock
TICK_S = 0.02


def _publish(endpoint: str, seconds: float, clock: bool) -> int:
    """Every robot's pose (or the clock) each tick, for ``seconds`` (wall clock, ticks on a
    50 Hz grid)."""
    conf = make_config(ZenohEndpoints(mode="peer", connect=(endpoint,)))
    with zenoh.open(conf) as s:
        pubs = {r: declare_msgpack_publisher(s, keys.robot_key(FIELD, r, "pose")) for r in ROBOTS}
        clock_pub = declare_msgpack_publisher(s, keys.field_key(FIELD, "clock"))
        time.sleep(1.0)
        t0, k = time.monotonic(), 0
        while time.monotonic() - t0 < seconds:
            k += 1
            if clock:
                tick = {"tick": k, "time_s": k * TICK_S, "dt_s": TICK_S, "mode": "lockstep"}
                put_msg(clock_pub, "clock", tick)
            for i, r in enumerate(ROBOTS if not clock else ()):
                msg = {
                    "tick": k,
                    "time_s": k * TICK_S,
                    "x_m": 0.1 * i,
                    "y_m": 0.001 * k,
                    "yaw_rad": 0.1,
                    "vx_mps": 0.05,
                    "vy_mps": 0.0,
                    "cov": [1e-4] * 9,
                }
                put_msg(pubs[r], "pose", msg)
            time.sleep(max(0.0, t0 + k * TICK_S - time.monotonic()))
        for p in (*pubs.values(), clock_pub):
            p.undeclare()
    return 0


class _Hosted:
    """What a nav instance does with a clock message: its lock, two fields."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.dt_s, self.lockstep, self.count = 0.0, False, 0

    def on_clock(self, key: str, msg: dict[str, Any]) -> None:
        with self.lock:
            self.dt_s = float(msg["dt_s"])
            self.lockstep = msg["mode"] == "lockstep"
            self.count += 1


def _clock_receivers(s: zenoh.Session, variant: str) -> list[Any]:
    """The ``--clock`` receivers of ``variant``; their closers."""
    from services.clock_feed import ClockFeed

    hosted = [_Hosted() for _ in range(HOSTED)]
    key = keys.field_key(FIELD, "clock")
    if variant == "clock-subs":
        subs = [
            declare_decoded_subscriber(s, key, "clock", h.on_clock, DropCounter()) for h in hosted
        ]
        return [sub.undeclare for sub in subs]
    feed = ClockFeed(s, FIELD)
    for i, h in enumerate(hosted):
        feed.add(f"r{i}", h.on_clock, DropCounter())
    return [feed.close]


def _receive(endpoint: str, variant: str, seconds: float) -> int:
    """Subscribe as ``variant``; print one JSON line with the CPU it took over ``seconds``."""
    from services.peers import PeerFeed

    conf = make_config(ZenohEndpoints(mode="peer", connect=(endpoint,)))
    count = [0]
    pattern = keys.robot_pattern(FIELD, "pose")

    def noop(sample: zenoh.Sample) -> None:
        count[0] += 1

    def unpack(sample: zenoh.Sample) -> None:
        msgpack.unpackb(sample.payload.to_bytes())
        count[0] += 1

    def counted(key: str, msg: dict[str, Any]) -> None:
        count[0] += 1

    with zenoh.open(conf) as s:
        closers: list[Any] = []
        if variant == "noop":
            closers.append(s.declare_subscriber(pattern, noop).undeclare)
        elif variant == "unpack":
            closers.append(s.declare_subscriber(pattern, unpack).undeclare)
        elif variant in CLOCK_VARIANTS:
            closers += _clock_receivers(s, variant)
        elif variant == "decode":
            sub = declare_decoded_subscriber(s, pattern, "pose", counted, DropCounter())
            closers.append(sub.undeclare)
        else:
            feed = PeerFeed(s, FIELD, radius_m=0.09, expected=ROBOTS)
            feed.add_listener(lambda: None)
            closers.append(feed.close)
        time.sleep(3.0)
        r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.monotonic()
        time.sleep(seconds)
        r1, t1 = resource.getrusage(resource.RUSAGE_SELF), time.monotonic()
        for close in closers:
            close()
    cpu = (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)
    poses_s = (1 if variant in CLOCK_VARIANTS else len(ROBOTS)) / TICK_S
    print(json.dumps({"variant": variant, "cpu_s_per_s": cpu / (t1 - t0),
                      "us_per_pose": cpu / (t1 - t0) / poses_s * 1e6}), flush=True)  # fmt: skip
    return 0


def _child(role: str, endpoint: str, seconds: float, variant: str = "") -> subprocess.Popen[str]:
    cmd = [sys.executable, __file__, "--role", role, "--endpoint", endpoint,
           "--seconds", str(seconds), "--variant", variant or "noop"]  # fmt: skip
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="measured seconds per receiver")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--role", choices=("main", "pub", "recv"), default="main", help="internal")
    ap.add_argument("--endpoint", default="", help="internal")
    ap.add_argument("--clock", action="store_true", help="the clock into 11 robots instead")
    ap.add_argument("--variant", choices=VARIANTS + CLOCK_VARIANTS, default="noop", help="internal")
    args = ap.parse_args()
    if args.role == "pub":
        return _publish(args.endpoint, args.seconds, args.variant in CLOCK_VARIANTS)
    if args.role == "recv":
        return _receive(args.endpoint, args.variant, args.seconds)
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    log_dir = Path(tempfile.mkdtemp(prefix="bench-pose-feed-"))
    router = ServiceProcess("router", ["router", "--listen", endpoint], log_dir).start()
    rows = []
    children: list[subprocess.Popen[str]] = []
    try:
        if not wait_port("127.0.0.1", port, 30, router.alive):
            raise RuntimeError("router did not start")
        for _ in range(args.rounds):
            for variant in CLOCK_VARIANTS if args.clock else VARIANTS:
                pub = _child("pub", endpoint, args.seconds + 6.0, variant)
                recv = _child("recv", endpoint, args.seconds, variant)
                children = [pub, recv]
                out, _ = recv.communicate(timeout=args.seconds + 60)
                pub.wait(timeout=args.seconds + 60)
                rows.append(json.loads(out.strip().splitlines()[-1]))
    finally:
        for child in children:  # a round that failed or timed out leaves none running
            if child.poll() is None:
                child.kill()
                child.wait()
        router.stop()
    unit = "µs / clock" if args.clock else "µs / pose"
    print(f"{'receiver':<12}{'CPU s / s':>11}{unit:>12}")
    for r in rows:
        print(f"{r['variant']:<12}{r['cpu_s_per_s']:>11.3f}{r['us_per_pose']:>12.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
