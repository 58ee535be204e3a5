"""The drive model behind the pose filter's control input: what the wheels do with a command.

A kiwi drive's wheels do not take a new speed at once: they ramp toward the command along a
straight line in wheel space, the fastest-changing wheel at the drive's acceleration limit
``a_max`` (``RobotParams.max_wheel_accel_radps2``; common scale, so the direction of travel and
v/ω are kept).  Over a step of ``dt`` from modelled speeds ŵ toward the command c::

    Δ = c − ŵ,  m = max|Δᵢ|,  r = a_max·dt
    m > r  (still ramping):  ŵ⁺ = ŵ + (r/m)·Δ,   mean over the step  ŵ + (r/2m)·Δ
    m ≤ r  (reaches c):      ŵ⁺ = c,             mean over the step  ŵ + (1 − m/2r)·Δ

and the control input is the forward kinematics of that mean, u_body = J·ŵ_mean (J: wheel
speeds → body (vx, vy, ω)).  A full sideways reversal at 0.6 m/s takes ≈ 0.35 s this way.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = ["DriveRamp"]

FloatArray = npt.NDArray[np.float64]


class DriveRamp:
    """N drives' modelled wheel speeds (rad/s), ramped toward their commands."""

    __slots__ = ("_fwd_T", "_w", "max_wheel_accel_radps2")

    def __init__(self, n: int, forward: npt.ArrayLike, max_wheel_accel_radps2: float) -> None:
        """``forward``: the 3×3 forward kinematics (body velocity = forward @ wheel speeds)."""
        fwd = np.asarray(forward, dtype=np.float64)
        if fwd.shape != (3, 3):
            raise ValueError(f"forward must be 3×3, got shape {fwd.shape}")
        a = float(max_wheel_accel_radps2)
        if not (math.isfinite(a) and a > 0.0):
            raise ValueError(f"max_wheel_accel_radps2 must be finite and > 0, got {a!r}")
        self._fwd_T: FloatArray = fwd.T.copy()
        self.max_wheel_accel_radps2 = a
        self._w: FloatArray = np.zeros((n, 3))

    def reset(self) -> None:
        self._w[:] = 0.0

    @property
    def wheels(self) -> FloatArray:
        """(N, 3) copy of the modelled wheel speeds."""
        return self._w.copy()

    def advance(self, cmd_wheels: npt.ArrayLike, dt_s: float) -> FloatArray:
        """Ramp toward ``cmd_wheels`` (N, 3) for ``dt_s``: the (N, 3) mean body velocity."""
        c = np.asarray(cmd_wheels, dtype=np.float64).reshape(self._w.shape)
        diff = c - self._w
        peak = np.abs(diff).max(axis=1, keepdims=True)
        reach = self.max_wheel_accel_radps2 * dt_s
        safe = np.where(peak > 0.0, peak, 1.0)
        ramping = peak > reach
        end = np.where(ramping, reach / safe, 1.0)
        mean = np.where(ramping, 0.5 * reach / safe, 1.0 - 0.5 * peak / reach)
        w_mean = self._w + mean * diff
        self._w += end * diff
        out: FloatArray = w_mean @ self._fwd_T
        return out
