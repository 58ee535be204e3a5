"""A minimal real-robot peer for pfoa-soccer (see docs/robots.md).

It publishes what a robot's firmware would — 9 IR ranges, raw GPS fixes and IMU yaw — and drives
its wheels from ``cmd/wheels``, with the 0.25 s watchdog a robot must have.  The "hardware" here is
pfoa's kinematic sandbox so that the example runs anywhere; on a robot, replace ``Hardware`` with
your drivers and keep the rest.

    python deploy/examples/minimal_robot.py --connect tcp/127.0.0.1:7447 --robot r1 \
        --start 1,1,0 --goal 8,7 --duration 60 --until-arrived

It needs the ``localize`` service (raw gps + imu → pose) and a ``nav`` service for the robot:

    pfoa-soccer localize --connect tcp/127.0.0.1:7447 --robots r1
    pfoa-soccer nav --connect tcp/127.0.0.1:7447 --robot r1 --goal 8,7 --scenario-timeout 0

(``--scenario-timeout 0``: with no simulator on the field there is no scenario to wait for.)
"""

from __future__ import annotations

import argparse
import json
import math
import threading
import time

import msgpack
import numpy as np
import zenoh

from pfoa.geometry import StaticMap
from pfoa.robot import RobotParams
from pfoa.sandbox import KinematicWorld

WATCHDOG_S = 0.25  # stop the wheels when the latest command is older than this


class Hardware:
    """Stand-in for the robot's drivers: wheel speeds in, IR ranges and GPS/IMU out."""

    def __init__(self, start: tuple[float, float, float], rng: np.random.Generator) -> None:
        walls = StaticMap.build(segments=StaticMap.box(-0.3, -0.3, 12.3, 9.3))
        self.world = KinematicWorld(walls, RobotParams(), start)
        self.rng = rng
        self.wheels = (0.0, 0.0, 0.0)

    def ir_ranges(self) -> list[float]:
        return [float(v) for v in self.world.ranges()]

    def gps(self) -> tuple[float, float, float]:
        x, y, _ = self.world.pose
        sigma = 0.05
        return x + self.rng.normal(0, sigma), y + self.rng.normal(0, sigma), sigma

    def imu(self) -> tuple[float, float]:
        return self.world.pose[2] + self.rng.normal(0, 0.01), 0.0

    def drive(self, dt: float) -> None:
        self.world.step(self.wheels, dt)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--connect", default="tcp/127.0.0.1:7447")
    ap.add_argument(
        "--config", default=None, help="Zenoh JSON5 config (e.g. the secure robot-ID.json5)"
    )
    ap.add_argument("--field", default="field0")
    ap.add_argument("--robot", default="r1")
    ap.add_argument("--start", default="1,1,0", help="x,y,yaw of the stand-in hardware")
    ap.add_argument("--goal", default=None, help="x,y: publish this goal for the robot at start")
    ap.add_argument("--duration", type=float, default=60.0, help="run at most this long (s)")
    ap.add_argument(
        "--until-arrived",
        action="store_true",
        help="end earlier, once the nav service says the robot reached its goal (nav/status)",
    )
    ap.add_argument("--rate", type=float, default=20.0, help="sensor rate (Hz)")
    ap.add_argument("--log", default=None, help="CSV trace: monotonic time, x, y, command age")
    args = ap.parse_args()

    if args.config:  # e.g. deploy/secure's robot-ID.json5: TLS, credentials, endpoints
        conf = zenoh.Config.from_file(args.config)
    else:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
        conf.insert_json5("scouting/multicast/enabled", "false")

    start = tuple(float(v) for v in args.start.split(","))
    hw = Hardware((start[0], start[1], start[2]), np.random.default_rng(1))
    base = f"soccer/{args.field}/robot/{args.robot}"
    lock = threading.Lock()
    last_cmd = [0.0]  # monotonic time of the latest command
    arrived = threading.Event()  # the nav said "reached" (--until-arrived)
    enc = zenoh.Encoding("application/msgpack")

    def on_wheels(sample: zenoh.Sample) -> None:
        try:
            msg = msgpack.unpackb(sample.payload.to_bytes())
            w = [float(v) for v in msg["wheel_speeds_radps"]]
            if len(w) != 3 or not all(math.isfinite(v) for v in w):
                return
        except Exception:  # a robot ignores what it cannot read
            return
        with lock:
            hw.wheels = (w[0], w[1], w[2])
            last_cmd[0] = time.monotonic()

    def on_nav_status(sample: zenoh.Sample) -> None:
        try:
            reached = msgpack.unpackb(sample.payload.to_bytes())["reached"] is True
        except Exception:
            return
        if reached:
            arrived.set()

    with zenoh.open(conf) as session:
        session.declare_subscriber(f"{base}/cmd/wheels", on_wheels)
        if args.until_arrived:
            session.declare_subscriber(f"{base}/nav/status", on_nav_status)
        token = session.liveliness().declare_token(f"soccer/{args.field}/alive/robot/{args.robot}")

        def put(key: str, msg: dict[str, object]) -> None:
            session.put(f"{base}/{key}", msgpack.packb({"v": 1, **msg}), encoding=enc)

        if args.goal:
            gx, gy = (float(v) for v in args.goal.split(","))
            time.sleep(1.0)  # let nav subscribe first
            put("goal", {"x_m": gx, "y_m": gy})
        dt = 1.0 / args.rate
        t0 = time.monotonic()
        tick = 0
        trace = open(args.log, "w") if args.log else None  # noqa: SIM115 - closed below
        while time.monotonic() - t0 < args.duration and not arrived.is_set():
            now = time.monotonic()
            with lock:
                if now - last_cmd[0] > WATCHDOG_S:
                    hw.wheels = (0.0, 0.0, 0.0)  # watchdog: no fresh command, no motion
                hw.drive(dt)
            t = now - t0
            gx_, gy_, sigma = hw.gps()
            yaw, rate = hw.imu()
            put("ir", {"tick": tick, "time_s": t, "ranges_m": hw.ir_ranges()})
            put("gps", {"tick": tick, "time_s": t, "x_m": gx_, "y_m": gy_, "sigma_m": sigma})
            put("imu", {"tick": tick, "time_s": t, "yaw_rad": yaw, "yaw_rate_radps": rate})
            if trace is not None:
                x, y, _ = hw.world.pose
                trace.write(f"{now:.4f},{x:.4f},{y:.4f},{now - last_cmd[0]:.4f}\n")
                trace.flush()
            if tick % int(args.rate) == 0:
                x, y, _ = hw.world.pose
                print(f"t={t:5.1f}s pose=({x:.2f}, {y:.2f})", flush=True)
            tick += 1
            time.sleep(max(0.0, t0 + tick * dt - time.monotonic()))
        token.undeclare()
        if trace is not None:
            trace.close()
    x, y, _ = hw.world.pose
    end = "arrived" if arrived.is_set() else "time up"
    print(f"final pose=({x:.3f}, {y:.3f}) after {time.monotonic() - t0:.1f} s ({end})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
