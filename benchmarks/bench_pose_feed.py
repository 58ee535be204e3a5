"""What a nav process pays for its peer table: 22 robots' poses at 50 Hz into one process.

    .venv/bin/python benchmarks/bench_pose_feed.py [--seconds 10] [--rounds 1]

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
TICK_S = 0.02


def _publish(endpoint: str, seconds: float) -> int:
    """Every robot's pose each tick, for ``seconds`` (wall clock, ticks on a 50 Hz grid)."""
    conf = make_config(ZenohEndpoints(mode="peer", connect=(endpoint,)))
    with zenoh.open(conf) as s:
        pubs = {r: declare_msgpack_publisher(s, keys.robot_key(FIELD, r, "pose")) for r in ROBOTS}
        time.sleep(1.0)
        t0, k = time.monotonic(), 0
        while time.monotonic() - t0 < seconds:
            k += 1
            for i, r in enumerate(ROBOTS):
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
        for p in pubs.values():
            p.undeclare()
    return 0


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
    poses_s = len(ROBOTS) / TICK_S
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
    ap.add_argument("--variant", choices=VARIANTS, default="noop", help="internal")
    args = ap.parse_args()
    if args.role == "pub":
        return _publish(args.endpoint, args.seconds)
    if args.role == "recv":
        return _receive(args.endpoint, args.variant, args.seconds)
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    log_dir = Path(f"/tmp/bench-pose-feed-{port}")
    router = ServiceProcess("router", ["router", "--listen", endpoint], log_dir).start()
    rows = []
    try:
        if not wait_port("127.0.0.1", port, 30, router.alive):
            raise RuntimeError("router did not start")
        for _ in range(args.rounds):
            for variant in VARIANTS:
                pub = _child("pub", endpoint, args.seconds + 6.0)
                recv = _child("recv", endpoint, args.seconds, variant)
                out, _ = recv.communicate(timeout=args.seconds + 60)
                pub.wait(timeout=args.seconds + 60)
                rows.append(json.loads(out.strip().splitlines()[-1]))
    finally:
        router.stop()
    print(f"{'receiver':<10}{'CPU s / s':>11}{'µs / pose':>11}")
    for r in rows:
        print(f"{r['variant']:<10}{r['cpu_s_per_s']:>11.3f}{r['us_per_pose']:>11.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
