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
    rate per unit ω, cᵢ = L/r.  ω' is the largest |ω'| ≤ |ω| of ω's sign with the translation
    whole that the wheels allow — per wheel, with u = |ω'| ≥ 0, dᵢ = sign(ω)·cᵢ, sᵢ = sign(dᵢ):

        |aᵢ + dᵢ·u| ≤ φ̇_max  ⇔  (−φ̇_max − sᵢ·aᵢ)/|dᵢ| ≤ u ≤ (φ̇_max − sᵢ·aᵢ)/|dᵢ|

    so u = min(|ω|, minᵢ upperᵢ) if that is ≥ max(0, maxᵢ lowerᵢ): (1, sign(ω)·u) — unchanged
    when the command fits.  If no such u exists (only when the translation alone exceeds the
    wheels), ω' = 0 and the translation is scaled by φ̇_max / maxᵢ|aᵢ|: (that, 0).
    """
    sign = 1.0 if omega_radps > 0.0 else -1.0
    lo, hi = 0.0, abs(omega_radps)
    for a, c in zip(trans_radps, turn_radps_per_radps, strict=True):
        d = sign * c
        if d == 0.0:
            if abs(a) > limit_radps:
                lo = math.inf
            continue
        sa = a if d > 0.0 else -a
        lo = max(lo, (-limit_radps - sa) / abs(d))
        hi = min(hi, (limit_radps - sa) / abs(d))
    if lo <= hi:
        return 1.0, sign * hi
    peak = max(abs(a) for a in trans_radps)
    return limit_radps / peak, 0.0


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
