"""Three-wheel (kiwi) omnidirectional drive kinematics.

Wheel i at body angle θᵢ, centre distance L, wheel radius r, driving tangentially:

    φ̇ᵢ = (−sin θᵢ · vₓ + cos θᵢ · v_y + L · ω) / r        (body frame)

Saturation scales all three wheel speeds by one common factor φ̇_max / max|φ̇ᵢ| (when that is
< 1), which keeps both the direction of travel and the ratio v/ω.  The translation-first
alternative (:func:`translation_first_limits`) keeps the translation whole whenever it alone
fits and takes the excess out of ω instead.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from pfoa.robot import RobotParams

__all__ = ["KiwiDrive", "body_to_field", "field_to_body", "translation_first_limits"]

FloatArray = npt.NDArray[np.float64]


def field_to_body(vx: float, vy: float, yaw_rad: float) -> tuple[float, float]:
    """Rotate a field-frame vector into the body frame: v_b = R(−yaw) · v_f."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return c * vx + s * vy, -s * vx + c * vy


def body_to_field(vx: float, vy: float, yaw_rad: float) -> tuple[float, float]:
    """Rotate a body-frame vector into the field frame: v_f = R(yaw) · v_b."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return c * vx - s * vy, s * vx + c * vy


def translation_first_limits(
    trans_radps: tuple[float, float, float],
    turn_radps_per_radps: tuple[float, float, float],
    omega_radps: float,
    limit_radps: float,
) -> tuple[float, float]:
    """Translation-first saturation: (scale of the translation, ω') for φ̇ᵢ = aᵢ + cᵢ·ω.

    ``trans_radps`` are the translation's wheel speeds aᵢ, ``turn_radps_per_radps`` the wheels'
    rate per unit ω, cᵢ = L/r.  When max|aᵢ + cᵢ·ω| ≤ φ̇_max nothing changes: (1, ω).  Else,
    if the translation alone fits (max|aᵢ| ≤ φ̇_max), ω is cut to the largest |ω'| ≤ |ω| of the
    same sign that fits — per wheel, with u = |ω'| and dᵢ = sign(ω)·cᵢ:

        |aᵢ + dᵢ·u| ≤ φ̇_max  ⇔  u ≤ (φ̇_max − sign(dᵢ)·aᵢ) / |dᵢ|   (for u ≥ 0, |aᵢ| ≤ φ̇_max)

    so u = min(|ω|, minᵢ (φ̇_max − sign(dᵢ)·aᵢ)/|dᵢ|): (1, sign(ω)·u).  Otherwise ω' = 0 and
    the translation is scaled by φ̇_max / max|aᵢ|: (that, 0).
    """
    a0, a1, a2 = trans_radps
    c0, c1, c2 = turn_radps_per_radps
    if (
        max(abs(a0 + c0 * omega_radps), abs(a1 + c1 * omega_radps), abs(a2 + c2 * omega_radps))
        <= limit_radps
    ):
        return 1.0, omega_radps
    peak = max(abs(a0), abs(a1), abs(a2))
    if peak > limit_radps:
        return limit_radps / peak, 0.0
    sign = 1.0 if omega_radps > 0.0 else -1.0
    u = abs(omega_radps)
    for a, c in ((a0, c0), (a1, c1), (a2, c2)):
        d = sign * c
        if d > 0.0:
            u = min(u, (limit_radps - a) / d)
        elif d < 0.0:
            u = min(u, (limit_radps + a) / -d)
    return 1.0, sign * max(u, 0.0)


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

    def saturate_translation_first(
        self, vx_mps: float, vy_mps: float, omega_radps: float
    ) -> FloatArray:
        """Body velocity → wheel speeds within φ̇_max, translation first
        (:func:`translation_first_limits`)."""
        trans = self.inverse(vx_mps, vy_mps, 0.0)
        turn = self._inverse[:, 2]
        scale, omega = translation_first_limits(
            (float(trans[0]), float(trans[1]), float(trans[2])),
            (float(turn[0]), float(turn[1]), float(turn[2])),
            omega_radps,
            self.robot.max_wheel_speed_radps,
        )
        return self.inverse(vx_mps * scale, vy_mps * scale, omega)

    def wheels_for_field_velocity(
        self, vx_mps: float, vy_mps: float, omega_radps: float, yaw_rad: float
    ) -> FloatArray:
        """Field-frame command → saturated wheel speeds for a robot at ``yaw_rad``."""
        bx, by = field_to_body(vx_mps, vy_mps, yaw_rad)
        return self.saturate(self.inverse(bx, by, omega_radps))
