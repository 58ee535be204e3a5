"""The planner's position: the given pose blended with dead reckoning (paper-notes P11)."""

from __future__ import annotations

import math

import pytest

from pfoa import PFOAParams, Planner
from pfoa.kinematics import KiwiDrive
from pfoa.odometry import BlendedPosition, DriveModel, GivenPosition, PositionBlend
from pfoa.params import MotionParams
from pfoa.robot import RobotParams

DT = 0.05


def test_blend_follows_the_motion_when_the_measurement_lags() -> None:
    """A robot moving at 0.6 m/s whose measured position lags 0.15 m behind: the blend's error
    shrinks with the time constant (the high frequencies come from the command)."""
    f = PositionBlend(tau_s=1.0, max_offset_m=1.0)
    x_true = 0.0
    f.update(x_true - 0.15, 0.0, (0.0, 0.0), DT)
    for _ in range(100):  # 5 s
        x_true += 0.6 * DT
        bx, _ = f.update(x_true - 0.15, 0.0, (0.6, 0.0), DT)
    # the blend converges to the measurement (the low frequencies), only slowly: after 5 τ ...
    assert bx == pytest.approx(x_true - 0.15, abs=0.01)
    # ... while a jump of the measurement (GPS noise) moves it by dt/τ of the jump only
    before = bx
    bx, _ = f.update(x_true + 0.6 * DT + 0.1, 0.0, (0.6, 0.0), DT)
    assert bx - before == pytest.approx(0.6 * DT + 0.15 * DT / 1.0 + 0.1 * DT / 1.0, abs=1e-9)


def test_blend_rejects_measurement_noise() -> None:
    """A robot at rest, measured with ±0.05 m alternating noise: once settled (after 5 τ), the
    blend stays within ≈ dt/(2τ) of that noise."""
    f = PositionBlend(tau_s=1.0, max_offset_m=0.15)
    worst = 0.0
    for k in range(300):
        z = 0.05 if k % 2 else -0.05
        bx, _ = f.update(z, 0.0, (0.0, 0.0), DT)
        if k >= 100:
            worst = max(worst, abs(bx))
    assert worst < 0.05 * DT  # the measurement itself is 0.05 off every step


def test_blend_stays_within_max_offset_of_the_measurement() -> None:
    """A blocked robot (commanded 0.6 m/s, measured at rest): never more than max_offset off."""
    f = PositionBlend(tau_s=1.0, max_offset_m=0.15)
    for _ in range(200):
        bx, by = f.update(1.0, 2.0, (0.6, 0.0), DT)
        assert math.hypot(bx - 1.0, by - 2.0) <= 0.15 + 1e-12
    assert bx == pytest.approx(1.15)


def test_drive_model_ramps_like_the_wheels() -> None:
    """From rest, a 0.6 m/s sideways command: the wheels reach it after peak/accel, the mean
    velocity over the first tick is half the reached one (a linear ramp)."""
    robot = RobotParams()
    drive = KiwiDrive(robot)
    m = DriveModel(drive)
    w0, w1, w2 = (float(w) for w in drive.inverse(0.0, 0.6, 0.0))
    wheels = (w0, w1, w2)
    peak = max(abs(w) for w in wheels)
    t_ramp = peak / robot.max_wheel_accel_radps2
    assert t_ramp > 2 * DT  # a reversal takes several ticks
    vx, vy = m.advance(wheels, 0.0, DT)
    assert vx == pytest.approx(0.0, abs=1e-12)
    assert vy == pytest.approx(0.5 * 0.6 * DT / t_ramp)
    t = DT
    while t < t_ramp + DT:
        vx, vy = m.advance(wheels, 0.0, DT)
        t += DT
    assert vy == pytest.approx(0.6)
    vx, vy = m.advance(wheels, math.pi / 2, DT)
    assert (vx, vy) == pytest.approx((-0.6, 0.0))  # body → field frame


def test_paper_mode_takes_the_pose_as_given() -> None:
    assert PFOAParams.paper_mode().motion.pose_blend_tau_s == 0.0
    assert PFOAParams().motion.pose_blend_tau_s == 0.0  # off by default too (paper-notes P11)
    pl = Planner(PFOAParams.paper_mode())
    pl.step([math.inf] * 9, (0.0, 0.0, 0.0), (5.0, 0.0), DT)
    pl.step([math.inf] * 9, (0.0, 0.0, 0.0), (5.0, 0.0), DT)
    assert isinstance(pl._s.position, GivenPosition)
    on = Planner(
        PFOAParams(motion=MotionParams(pose_blend_tau_s=1.0))
    )  # switched on: the planner keeps its own
    on.step([math.inf] * 9, (0.0, 0.0, 0.0), (5.0, 0.0), DT)
    on.step([math.inf] * 9, (0.0, 0.0, 0.0), (5.0, 0.0), DT)
    assert isinstance(on._s.position, BlendedPosition)
