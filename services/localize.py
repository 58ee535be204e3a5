"""Localization service for real robots: raw ``gps`` + ``imu`` in, Kalman ``pose`` out.

The simulator publishes ``pose`` itself; a real robot publishes only its raw fixes, and this
service runs the same constant-velocity Kalman filter (:class:`estimation.PoseFilter`, filterpy)
for it.  It predicts to each IMU sample's time, fuses the yaw, fuses GPS fixes when they come,
and publishes ``pose`` after every IMU sample (the pose is what triggers navigation).
"""

from __future__ import annotations

import dataclasses
import logging
import threading
from dataclasses import dataclass
from typing import Any

import zenoh

from estimation import PoseFilter
from schemas import keys
from services.lifecycle import StopFlag
from services.transport import (
    DropCounter,
    ZenohEndpoints,
    declare_decoded_subscriber,
    declare_msgpack_publisher,
    make_config,
    put_msg,
    reply_msg,
)

__all__ = ["LocalizeConfig", "RobotLocalizer", "main"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LocalizeConfig:
    robots: tuple[str, ...]
    field: str = "field0"
    zenoh: ZenohEndpoints = dataclasses.field(default_factory=ZenohEndpoints)
    gps_sigma_floor_m: float = 0.01  # a fix claiming less is clamped to this


class RobotLocalizer:
    """One robot's filter between its ``gps``/``imu`` subscriptions and its ``pose`` publisher."""

    def __init__(
        self, session: zenoh.Session, field_name: str, robot_id: str, cfg: LocalizeConfig
    ) -> None:
        self.robot_id = robot_id
        self.field = field_name
        self.cfg = cfg
        self.drops = DropCounter()
        self._lock = threading.Lock()
        self._filter = PoseFilter()
        self._have_fix = False
        self._last_time_s: float | None = None
        self._published = 0
        self._pose_pub = declare_msgpack_publisher(
            session, keys.robot_key(field_name, robot_id, "pose")
        )
        name = f"localize {robot_id}"
        self._subs = [
            declare_decoded_subscriber(
                session, keys.robot_key(field_name, robot_id, kind), kind, handler, self.drops,
                name=name,
            )
            for kind, handler in (("gps", self._on_gps), ("imu", self._on_imu))
        ]  # fmt: skip
        self._q = session.declare_queryable(
            keys.robot_key(field_name, robot_id, "robot_state"), self._on_state
        )
        self._token = session.liveliness().declare_token(
            keys.alive_key(field_name, "localize", robot_id)
        )

    def _on_gps(self, key: str, msg: dict[str, Any]) -> None:
        sigma = max(float(msg["sigma_m"]), self.cfg.gps_sigma_floor_m)
        with self._lock:
            self._advance(float(msg["time_s"]))
            self._filter.update_gps(float(msg["x_m"]), float(msg["y_m"]), sigma)
            self._have_fix = True

    def _advance(self, t: float) -> None:
        if self._last_time_s is not None and t > self._last_time_s:
            self._filter.predict(t - self._last_time_s)
            self._last_time_s = t
        elif self._last_time_s is None:
            self._last_time_s = t

    def _on_imu(self, key: str, msg: dict[str, Any]) -> None:
        with self._lock:
            if not self._have_fix:
                self.drops.add("imu: no gps fix yet")
                return
            t = float(msg["time_s"])
            self._advance(t)
            self._filter.update_imu(float(msg["yaw_rad"]), float(msg["yaw_rate_radps"]))
            est = self._filter.estimate()
            self._published += 1
            put_msg(
                self._pose_pub,
                "pose",
                {
                    "tick": int(msg["tick"]),
                    "time_s": t,
                    "x_m": est.x_m,
                    "y_m": est.y_m,
                    "yaw_rad": est.yaw_rad,
                    "vx_mps": est.vx_mps,
                    "vy_mps": est.vy_mps,
                    "cov": [float(v) for v in est.cov.reshape(-1)],
                },
            )

    def _on_state(self, query: zenoh.Query) -> None:
        with self._lock:
            state = {
                "source": "localize",
                "robot": self.robot_id,
                "poses_published": self._published,
                "dropped": self.drops.snapshot(),
            }
        reply_msg(query, "state", state, keys.robot_key(self.field, self.robot_id, "robot_state"))

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()
        self._q.undeclare()
        self._token.undeclare()
        self._pose_pub.undeclare()


def main(config: LocalizeConfig, stop: StopFlag | None = None) -> int:
    if not config.robots:
        raise ValueError("localize needs at least one robot id")
    for rid in config.robots:
        keys.robot_key(config.field, rid, "ir")  # validates the id
    stop = stop or StopFlag()
    with zenoh.open(make_config(config.zenoh)) as session:
        locs = [RobotLocalizer(session, config.field, rid, config) for rid in config.robots]
        print(f"localize ready: {', '.join(config.robots)}", flush=True)
        try:
            while not stop.wait(0.5):
                pass
        finally:
            for loc in locs:
                loc.close()
    return 0
