"""Clock rules: localize against future stamps and clocks that restart; nav's measured step.

In-process services on one Zenoh session of their own (no router: a session delivers its own
puts to its own subscribers).  The localizer is fed through its handlers, one thread, so the
order of GPS and IMU samples is the test's (Zenoh does not order samples across keys).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
import zenoh

import schemas
from pfoa import make_planner
from schemas import keys
from services.localize import LocalizeConfig, RobotLocalizer
from services.nav import NavInstance, step_dt_s
from services.transport import ZenohEndpoints, make_config
from tests.services.helpers import wait_until

FIELD = "field0"
RID = "b1"


@pytest.fixture
def session() -> Iterator[zenoh.Session]:
    conf = make_config(ZenohEndpoints(mode="peer", listen=("tcp/127.0.0.1:0",)))
    with zenoh.open(conf) as s:
        yield s


class _Poses:
    def __init__(self, session: zenoh.Session) -> None:
        self.cond = threading.Condition()
        self.poses: list[dict[str, Any]] = []
        self.sub = session.declare_subscriber(keys.robot_key(FIELD, RID, "pose"), self.on_pose)

    def on_pose(self, s: zenoh.Sample) -> None:
        with self.cond:
            self.poses.append(schemas.decode("pose", s.payload.to_bytes()))

    def wait(self, n: int) -> dict[str, Any]:
        assert wait_until(lambda: len(self.poses) >= n, 10.0), len(self.poses)
        with self.cond:
            return self.poses[n - 1]


def _feed(loc: RobotLocalizer, kind: str, msg: dict[str, Any]) -> None:
    """Deliver ``msg`` to the localizer's handler as its subscription would (decoded)."""
    handler = loc._on_gps if kind == "gps" else loc._on_imu
    handler(keys.robot_key(FIELD, RID, kind), schemas.decode(kind, schemas.encode(kind, msg)))


def _wire(kind: str, msg: dict[str, Any]) -> dict[str, Any]:
    """``msg`` as a subscriber gets it: encoded, then decoded."""
    return schemas.decode(kind, schemas.encode(kind, msg))


def _imu(loc: RobotLocalizer, tick: int, t: float) -> None:
    _feed(loc, "imu", {"tick": tick, "time_s": t, "yaw_rad": 0.0, "yaw_rate_radps": 0.0})


def _robot(loc: RobotLocalizer, t0: float, n: int, xy: tuple[float, float] = (1.0, 2.0)) -> None:
    """``n`` ticks of a robot standing at ``xy`` from time ``t0`` (20 Hz GPS and IMU)."""
    for i in range(n):
        t = t0 + i * 0.05
        _feed(loc, "gps", {"tick": i, "time_s": t, "x_m": xy[0], "y_m": xy[1], "sigma_m": 0.02})
        _imu(loc, i, t)


def _sigma_m(pose: dict[str, Any]) -> float:
    return math.sqrt(max(pose["cov"][0], pose["cov"][4]))


def test_a_future_stamped_sample_is_rejected_and_counted(session: zenoh.Session) -> None:
    loc = RobotLocalizer(session, FIELD, RID, LocalizeConfig(robots=(RID,)))
    poses = _Poses(session)
    try:
        _robot(loc, 10.0, 20)
        poses.wait(20)
        # one schema-valid IMU sample stamped 1000 s ahead
        _imu(loc, 20, 1010.0)
        _robot(loc, 11.0, 20)
        last = poses.wait(39)
        assert math.hypot(last["x_m"] - 1.0, last["y_m"] - 2.0) < 0.1, last
        assert all(p["time_s"] < 100.0 for p in poses.poses), "the future sample was used"
        assert loc.drops.snapshot().get("imu: stamped ahead") == 1
        # uncorrected (no GPS any more): the reported position σ widens with the time
        sigma_fixed = _sigma_m(last)
        for i in range(40):
            _imu(loc, i, 12.0 + i * 0.05)
        widened = poses.wait(79)
        assert _sigma_m(widened) > 10 * sigma_fixed, (_sigma_m(widened), sigma_fixed)
        assert _sigma_m(widened) > 0.25  # two seconds of 1 m/s² white acceleration: 0.4 m
    finally:
        poses.sub.undeclare()
        loc.close()


def test_a_clock_that_restarts_reinitialises_the_filter(session: zenoh.Session) -> None:
    """A reboot: the robot's clock goes from 500 s back to 0; the filter starts afresh rather
    than ignoring every sample until the clock is past 500 s again."""
    loc = RobotLocalizer(session, FIELD, RID, LocalizeConfig(robots=(RID,)))
    poses = _Poses(session)
    try:
        _robot(loc, 500.0, 10)
        poses.wait(10)
        _robot(loc, 0.0, 20, xy=(4.0, -1.0))  # after the reboot the robot is somewhere else
        last = poses.wait(30)
        assert last["time_s"] < 2.0
        assert math.hypot(last["x_m"] - 4.0, last["y_m"] + 1.0) < 0.1, last
        assert loc.clock_resets == 1
    finally:
        poses.sub.undeclare()
        loc.close()


def test_a_clock_jump_ahead_that_persists_is_followed() -> None:
    """20 samples in a row far ahead: the clock really jumped; the filter restarts from them."""
    cfg = LocalizeConfig(robots=(RID,), ahead_run_to_reset=5)
    conf = make_config(ZenohEndpoints(mode="peer", listen=("tcp/127.0.0.1:0",)))
    with zenoh.open(conf) as session:
        loc = RobotLocalizer(session, FIELD, RID, cfg)
        poses = _Poses(session)
        try:
            _robot(loc, 0.0, 5)
            poses.wait(5)
            _robot(loc, 100.0, 10)
            assert wait_until(lambda: poses.poses[-1]["time_s"] >= 100.0, 5.0)
            assert loc.clock_resets == 1
            # the first four (two GPS, two IMU) were rejected; the fifth restarted the filter
            assert loc.drops.snapshot() == {"gps: stamped ahead": 2, "imu: stamped ahead": 2}
        finally:
            poses.sub.undeclare()
            loc.close()


# ----------------------------------------------------------------------------- nav's step


def test_step_dt_is_the_measured_time_clamped_and_the_tick_period_on_the_grid() -> None:
    rng = (0.001, 0.25)
    assert step_dt_s(None, None, 5.0, 100, 0.05, rng) == 0.05  # first pose
    assert step_dt_s(1.0, 20, 1.01, 21, 0.05, rng) == pytest.approx(0.01)  # 100 Hz poses
    assert step_dt_s(1.0, 20, 3.0, 21, 0.05, rng) == 0.25  # a long gap, clamped
    assert step_dt_s(1.0, 20, 1.0, 21, 0.05, rng) == 0.001  # a repeated stamp, clamped
    # on the tick grid: exactly n · dt, whatever the rounding of the stamps
    t_prev, t = 0.1 + 0.2, 0.35000000000000003
    assert step_dt_s(t_prev, 6, t, 7, 0.05, rng) == 0.05
    assert step_dt_s(0.3, 6, 0.4, 8, 0.05, rng) == 0.1


class _Recording:
    """A planner that records the dt it is stepped with."""

    def __init__(self) -> None:
        self.inner = make_planner("pfoa")
        self.dts: list[float] = []

    @property
    def robot(self) -> Any:
        return self.inner.robot

    def step(self, ranges: Any, pose: Any, goal: Any, dt: float) -> Any:
        self.dts.append(dt)
        return self.inner.step(ranges, pose, goal, dt)

    def reset(self) -> None:
        self.inner.reset()


def test_nav_steps_the_planner_with_the_time_between_poses(session: zenoh.Session) -> None:
    planner = _Recording()
    nav = NavInstance(session, FIELD, RID, planner, "pfoa", goal=(3.0, 0.0))  # type: ignore[arg-type]
    try:
        n_ir = planner.robot.n_ir
        for i in range(30):  # 100 Hz poses, through the handlers (one thread, in order)
            t = 2.0 + i * 0.01
            ir = {"tick": i, "time_s": t, "ranges_m": [2.0] * n_ir}
            pose = {"tick": i, "time_s": t, "x_m": 0.0, "y_m": 0.0, "yaw_rad": 0.0,
                    "vx_mps": 0.0, "vy_mps": 0.0,
                    "cov": [1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4]}  # fmt: skip
            nav._on_ir(keys.robot_key(FIELD, RID, "ir"), _wire("ir", ir))
            nav._on_pose(keys.robot_key(FIELD, RID, "pose"), _wire("pose", pose))
        assert wait_until(lambda: len(planner.dts) >= 30, 10.0), planner.dts
        assert planner.dts[0] == 0.05  # no previous pose: the tick period
        assert planner.dts[1:] == pytest.approx([0.01] * 29)
    finally:
        nav.close()
    time.sleep(0.05)
