"""Localization service for real robots: raw ``gps`` + ``imu`` (and ``cmd/wheels``) in, Kalman
``pose`` out.

The simulator publishes ``pose`` itself; a real robot publishes only its raw fixes, and this
service runs the same Kalman filter (:class:`estimation.PoseFilter`, filterpy) for it.  It
predicts to each IMU sample's time, fuses the yaw, fuses GPS fixes when they come, and publishes
``pose`` after every IMU sample (the pose is what triggers navigation).

The predict step's control input is the robot's commanded velocity: the service subscribes to
the robot's ``cmd/wheels`` and keeps the last command, saturated as the drive saturates it,
ramps a model of the wheels toward it (:class:`estimation.DriveRamp`, the acceleration limit of
``LocalizeConfig.robot``) and gives the filter the forward kinematics of the modelled wheel
speeds.  A command is used while it is at most ``command_max_age_s`` older (by its ``time_s``,
the robot's clock) than the step it predicts to; after that the robot's watchdog stops the
wheels, so the model ramps them toward zero, but the filter predicts with constant velocity (as
before the first command): whether the robot really stopped is not known.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
from contextlib import ExitStack
from dataclasses import dataclass
from typing import Any

import numpy as np
import zenoh

from estimation import DriveRamp, PoseFilter, PoseFilterParams
from pfoa.kinematics import KiwiDrive
from pfoa.robot import RobotParams
from schemas import keys
from services.lifecycle import StopFlag
from services.transport import (
    DropCounter,
    ZenohEndpoints,
    declare_decoded_subscriber,
    declare_msgpack_publisher,
    open_session,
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
    robot: RobotParams = dataclasses.field(default_factory=RobotParams)  # its kinematics
    filter: PoseFilterParams = dataclasses.field(default_factory=PoseFilterParams)
    command_max_age_s: float = 0.25  # an older wheel command is not used (the robot's watchdog)
    # clock rules (docs/robots.md): a sample stamped more than max_ahead_s after the latest one
    # is rejected and counted (one bad stamp must not throw the filter forward); after
    # ahead_run_to_reset such samples in a row the clock really jumped, and the filter restarts
    # from them.  A sample more than max_back_s before the latest means the robot's clock
    # restarted (a reboot): the filter restarts too.
    max_ahead_s: float = 1.0
    ahead_run_to_reset: int = 20
    max_back_s: float = 1.0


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
        self._filter = PoseFilter(cfg.filter)
        self._kiwi = KiwiDrive(cfg.robot)
        self._drive = DriveRamp(1, self._kiwi.forward_matrix, cfg.robot.max_wheel_accel_radps2)
        self._have_fix = False
        self._last_time_s: float | None = None
        self._cmd_wheels: np.ndarray | None = None
        self._cmd_time_s = 0.0
        self._published = 0
        self._commands = 0
        self._fixes = 0
        self._ahead_run = 0  # samples in a row rejected as stamped ahead
        self.clock_resets = 0
        self._resources = self._declare(session)

    def _declare(self, session: zenoh.Session) -> ExitStack:
        """Declare the pose publisher, the subscriptions, the state queryable and the
        liveliness token, all or nothing: when one declaration raises, those already made are
        undone (newest first) and the error propagates.  Returns what undoes them all, newest
        first, each even when another's undeclare raises."""
        field_name, robot_id = self.field, self.robot_id
        with ExitStack() as made:
            self._pose_pub = declare_msgpack_publisher(
                session, keys.robot_key(field_name, robot_id, "pose")
            )
            made.callback(self._pose_pub.undeclare)
            name = f"localize {robot_id}"
            for kind, handler in (
                ("gps", self._on_gps), ("imu", self._on_imu), ("wheels", self._on_wheels),
            ):  # fmt: skip
                key = keys.robot_key(field_name, robot_id, kind)
                sub = declare_decoded_subscriber(session, key, kind, handler, self.drops, name=name)
                made.callback(sub.undeclare)
            state_q = session.declare_queryable(
                keys.robot_key(field_name, robot_id, "robot_state"), self._on_state
            )
            made.callback(state_q.undeclare)
            token = session.liveliness().declare_token(
                keys.alive_key(field_name, "localize", robot_id)
            )
            made.callback(token.undeclare)
            return made.pop_all()

    def _on_gps(self, key: str, msg: dict[str, Any]) -> None:
        sigma = max(float(msg["sigma_m"]), self.cfg.gps_sigma_floor_m)
        with self._lock:
            if not self._admit("gps", float(msg["time_s"])):
                return
            self._advance(float(msg["time_s"]))
            self._filter.update_gps(float(msg["x_m"]), float(msg["y_m"]), sigma)
            self._have_fix = True
            self._fixes += 1

    def _on_wheels(self, key: str, msg: dict[str, Any]) -> None:
        wheels = self._kiwi.saturate([float(w) for w in msg["wheel_speeds_radps"]])
        with self._lock:
            self._cmd_wheels = wheels
            self._cmd_time_s = float(msg["time_s"])
            self._commands += 1

    def _admit(self, kind: str, t: float) -> bool:
        """Apply the clock rules to a sample stamped ``t`` (lock held): False to reject it."""
        last = self._last_time_s
        if last is None:
            return True
        if t > last + self.cfg.max_ahead_s:
            self._ahead_run += 1
            if self._ahead_run < self.cfg.ahead_run_to_reset:
                self.drops.add(f"{kind}: stamped ahead")
                return False
            self._restart(f"clock jumped {t - last:.3g} s ahead")
            return True
        self._ahead_run = 0
        if t < last - self.cfg.max_back_s:
            self._restart(f"clock went back {last - t:.3g} s")
        return True

    def _restart(self, why: str) -> None:
        """Start the filter afresh: the next GPS fix sets the position again."""
        log.warning("localize %s: %s: filter re-initialised", self.robot_id, why)
        self._filter = PoseFilter(self.cfg.filter)
        self._drive = DriveRamp(1, self._kiwi.forward_matrix, self.cfg.robot.max_wheel_accel_radps2)
        self._cmd_wheels = None
        self._have_fix = False
        self._last_time_s = None
        self._ahead_run = 0
        self.clock_resets += 1

    def _advance(self, t: float) -> None:
        if self._last_time_s is not None and t > self._last_time_s:
            dt = t - self._last_time_s
            cmd: tuple[float, float, float] | None = None
            if self._cmd_wheels is None:
                pass
            elif t - self._cmd_time_s > self.cfg.command_max_age_s:  # stale: the watchdog
                self._drive.advance(np.zeros(3), dt)
            else:
                u = self._drive.advance(self._cmd_wheels, dt)[0]
                cmd = (float(u[0]), float(u[1]), float(u[2]))
            self._filter.predict(dt, cmd)
            self._last_time_s = t
        elif self._last_time_s is None:
            self._last_time_s = t

    def _on_imu(self, key: str, msg: dict[str, Any]) -> None:
        with self._lock:
            t = float(msg["time_s"])
            if not self._admit("imu", t):
                return
            if not self._have_fix:
                self.drops.add("imu: no gps fix yet")
                return
            self._advance(t)
            sigma = msg.get("sigma_rad")
            self._filter.update_imu(
                float(msg["yaw_rad"]),
                float(msg["yaw_rate_radps"]),
                yaw_sigma_rad=float(sigma) if sigma is not None else None,
            )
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
                "fixes_received": self._fixes,
                "commands_received": self._commands,
                "clock_resets": self.clock_resets,
                "dropped": self.drops.snapshot(),
            }
        try:
            reply_msg(
                query, "state", state, keys.robot_key(self.field, self.robot_id, "robot_state")
            )
        except Exception:
            log.exception("localize %s: state reply failed", self.robot_id)

    def close(self) -> None:
        """Undo every declaration, newest first (a second call does nothing)."""
        self._resources.close()


def main(config: LocalizeConfig, stop: StopFlag | None = None) -> int:
    if not config.robots:
        raise ValueError("localize needs at least one robot id")
    for rid in config.robots:
        keys.robot_key(config.field, rid, "ir")  # validates the id
    stop = stop or StopFlag()
    with open_session(config.zenoh, "localize") as session, ExitStack() as undo:
        # every localizer built is closed at the stop, or when a later one cannot be built:
        # newest first, each even when another's close raises
        for rid in config.robots:
            undo.callback(RobotLocalizer(session, config.field, rid, config).close)
        print(f"localize ready: {', '.join(config.robots)}", flush=True)
        while not stop.wait(0.5):
            pass
    return 0
