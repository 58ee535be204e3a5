"""Three-wheel (kiwi) omnidirectional drive kinematics.

Wheel i at body angle θᵢ, centre distance L, wheel radius r, driving tangentially:

    φ̇ᵢ = (−sin θᵢ · vₓ + cos θᵢ · v_y + L · ω) / r        (body frame)

Saturation scales all three wheel speeds by one common factor φ̇_max / max|φ̇ᵢ| (when that is
< 1), which keeps both the direction of travel and the ratio v/ω.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from pfoa.robot import RobotParams

__all__ = ["KiwiDrive", "body_to_field", "field_to_body"]

FloatArray = npt.NDArray[np.float64]


def field_to_body(vx: float, vy: float, yaw_rad: float) -> tuple[float, float]:
    """Rotate a field-frame vector into the body frame: v_b = R(−yaw) · v_f."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return c * vx + s * vy, -s * vx + c * vy


def body_to_field(vx: float, vy: float, yaw_rad: float) -> tuple[float, float]:
    """Rotate a body-frame vector into the field frame: v_f = R(yaw) · v_b."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return c * vx - s * vy, s * vx + c * vy


class KiwiDrive:
    """Inverse and forward kinematics of a kiwi drive, with common-scale saturation."""

    __slots__ = ("_forward", "_inverse", "robot")

    def __init__(self, robot: RobotParams) -> None:
        self.robot = robot
        r, L = robot.wheel_radius_m, robot.wheel_base_m
        # rows: wheel i; columns: (vx, vy, ω) in the body frame
        self._inverse: FloatArray = (
            np.array([[-math.sin(t), math.cos(t), L] for t in robot.wheel_angles_rad]) / r
        )
        self._forward: FloatArray = np.linalg.inv(self._inverse).astype(np.float64)

    def inverse(self, vx_mps: float, vy_mps: float, omega_radps: float) -> FloatArray:
        """Body velocity (vₓ, v_y, ω) → wheel speeds φ̇ (rad/s), unsaturated."""
        out: FloatArray = self._inverse @ np.array([vx_mps, vy_mps, omega_radps])
        return out

    @property
    def forward_matrix(self) -> FloatArray:
        """A copy of the 3×3 forward kinematics: body (vₓ, v_y, ω) = M · φ̇."""
        out: FloatArray = self._forward.copy()
        return out

    def forward(self, wheel_speeds_radps: npt.ArrayLike) -> tuple[float, float, float]:
        """Wheel speeds φ̇ (rad/s) → body velocity (vₓ, v_y, ω)."""
        phi = np.asarray(wheel_speeds_radps, dtype=np.float64).reshape(3)
        v = self._forward @ phi
        return float(v[0]), float(v[1]), float(v[2])

    def saturate(self, wheel_speeds_radps: npt.ArrayLike) -> FloatArray:
        """Scale all wheels by one factor so that max|φ̇ᵢ| ≤ φ̇_max (direction and v/ω kept)."""
        phi = np.asarray(wheel_speeds_radps, dtype=np.float64).reshape(3)
        peak = float(np.max(np.abs(phi)))
        limit = self.robot.max_wheel_speed_radps
        if peak > limit:
            phi = phi * (limit / peak)
        return phi

    def wheels_for_field_velocity(
        self, vx_mps: float, vy_mps: float, omega_radps: float, yaw_rad: float
    ) -> FloatArray:
        """Field-frame command → saturated wheel speeds for a robot at ``yaw_rad``."""
        bx, by = field_to_body(vx_mps, vy_mps, yaw_rad)
        return self.saturate(self.inverse(bx, by, omega_radps))
