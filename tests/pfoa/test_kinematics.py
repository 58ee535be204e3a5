"""Kiwi-drive kinematics (pfoa.kinematics): inverse/forward round trip and saturation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa.command import Diagnostics
from pfoa.forces import CommandBuilder
from pfoa.kinematics import KiwiDrive, body_to_field, field_to_body
from pfoa.robot import RobotParams

DRIVE = KiwiDrive(RobotParams())
speeds = st.floats(-3.0, 3.0, allow_nan=False)
omegas = st.floats(-10.0, 10.0, allow_nan=False)
angles = st.floats(-10.0, 10.0, allow_nan=False)


def test_pure_rotation_drives_all_wheels_equally() -> None:
    phi = DRIVE.inverse(0.0, 0.0, 1.0)
    assert phi == pytest.approx([0.17 / 0.05] * 3)


def test_forward_motion_by_hand() -> None:
    # wheels at 60°, 180°, 300°: φ̇ᵢ = −sin θᵢ · vₓ / r
    phi = DRIVE.inverse(0.5, 0.0, 0.0)
    s = math.sin(math.radians(60.0))
    assert phi == pytest.approx([-s * 10.0, 0.0, s * 10.0], abs=1e-12)


def test_sideways_motion_by_hand() -> None:
    phi = DRIVE.inverse(0.0, 0.5, 0.0)
    assert phi == pytest.approx([0.5 * 10.0, -10.0, 0.5 * 10.0])


@given(speeds, speeds, omegas)
def test_inverse_forward_round_trip(vx: float, vy: float, w: float) -> None:
    back = DRIVE.forward(DRIVE.inverse(vx, vy, w))
    assert back == pytest.approx((vx, vy, w), abs=1e-9)


@given(st.lists(st.floats(-50.0, 50.0, allow_nan=False), min_size=3, max_size=3))
def test_forward_inverse_round_trip(phi: list[float]) -> None:
    assert DRIVE.inverse(*DRIVE.forward(phi)) == pytest.approx(phi, abs=1e-9)


@given(speeds, speeds, omegas)
def test_saturation_keeps_direction_and_v_over_omega(vx: float, vy: float, w: float) -> None:
    phi = DRIVE.inverse(vx, vy, w)
    sat = DRIVE.saturate(phi)
    assert float(np.max(np.abs(sat))) <= DRIVE.robot.max_wheel_speed_radps + 1e-9
    bvx, bvy, bw = DRIVE.forward(sat)
    peak = float(np.max(np.abs(phi)))
    scale = min(1.0, DRIVE.robot.max_wheel_speed_radps / peak) if peak > 0 else 1.0
    # one common scale: every component shrinks by the same factor
    assert (bvx, bvy, bw) == pytest.approx((vx * scale, vy * scale, w * scale), abs=1e-9)
    if math.hypot(vx, vy) > 1e-6 and math.hypot(bvx, bvy) > 1e-9:
        # the direction of travel is kept: parallel and pointing the same way
        n0, n1 = math.hypot(vx, vy), math.hypot(bvx, bvy)
        assert (vx * bvy - vy * bvx) / (n0 * n1) == pytest.approx(0.0, abs=1e-6)
        assert (vx * bvx + vy * bvy) / (n0 * n1) == pytest.approx(1.0, abs=1e-6)
    if abs(w) > 1e-6 and abs(bw) > 1e-12:
        assert math.hypot(bvx, bvy) / abs(bw) == pytest.approx(math.hypot(vx, vy) / abs(w))


def test_saturation_leaves_feasible_commands_alone() -> None:
    phi = DRIVE.inverse(0.1, 0.1, 0.2)
    assert DRIVE.saturate(phi) == pytest.approx(phi)


@given(speeds, speeds, angles)
def test_frame_rotations_are_inverse(vx: float, vy: float, yaw: float) -> None:
    bx, by = field_to_body(vx, vy, yaw)
    assert body_to_field(bx, by, yaw) == pytest.approx((vx, vy), abs=1e-9)
    assert math.hypot(bx, by) == pytest.approx(math.hypot(vx, vy), abs=1e-9)


def test_field_to_body_by_hand() -> None:
    # robot facing +y: a field +y velocity is body-forward
    assert field_to_body(0.0, 1.0, math.pi / 2) == pytest.approx((1.0, 0.0), abs=1e-12)
    assert body_to_field(1.0, 0.0, math.pi / 2) == pytest.approx((0.0, 1.0), abs=1e-12)


def test_max_translation_speed_is_at_least_the_rim_speed() -> None:
    robot = RobotParams()
    assert robot.max_rim_speed_mps == pytest.approx(0.6)
    assert robot.max_translation_speed_mps >= 0.6 - 1e-9


@settings(max_examples=60)
@given(speeds, speeds, omegas, angles)
def test_command_builder_matches_kiwi_drive(vx: float, vy: float, w: float, yaw: float) -> None:
    """The planner's fast path gives KiwiDrive's saturated wheels and the realised velocity."""
    cmd = CommandBuilder(DRIVE).build(vx, vy, w, yaw, Diagnostics())
    ref = DRIVE.wheels_for_field_velocity(vx, vy, w, yaw)
    assert cmd.wheel_speeds == pytest.approx(tuple(ref), abs=1e-9)
    bvx, bvy, bw = DRIVE.forward(cmd.wheel_speeds)
    fvx, fvy = body_to_field(bvx, bvy, yaw)
    assert (cmd.vx, cmd.vy, cmd.omega) == pytest.approx((fvx, fvy, bw), abs=1e-9)
