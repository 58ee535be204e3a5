"""Heading control (eqs. 1-6) with rate saturation.

The omnidirectional robot translates along F_total whatever its heading; the heading loop turns
the body toward the target (eqs. 3, 4) with ω = k_ω·e_θ (eq. 5 in our counter-clockwise yaw,
see :func:`pfoa.equations.eq5_angular_velocity`), saturated at ±ω_max.  Because the IR rays are
fixed to the body, turning changes what the robot senses.
"""

from __future__ import annotations

from typing import NamedTuple

from pfoa.equations import (
    eq1_dx,
    eq2_dy,
    eq3_target_bearing,
    eq4_heading_error,
    eq5_angular_velocity,
    eq6_alignment,
)

__all__ = ["HeadingController", "HeadingState", "ir_sweep"]


class HeadingState(NamedTuple):
    """One heading step's quantities (a named tuple: built every step, cheaply)."""

    dx: float  # eq. 1
    dy: float  # eq. 2
    theta_target_rad: float  # eq. 3
    e_theta_rad: float  # eq. 4
    omega_radps: float  # eq. 5, saturated
    alignment: float  # eq. 6


class HeadingController:
    """ω = sat(k_ω · e_θ, ±ω_max): turns the body toward the goal."""

    __slots__ = ("k_omega", "max_omega_radps")

    def __init__(self, k_omega: float, max_omega_radps: float) -> None:
        self.k_omega = float(k_omega)
        self.max_omega_radps = float(max_omega_radps)

    def saturate(self, omega: float) -> float:
        lim = self.max_omega_radps
        return -lim if omega < -lim else (lim if omega > lim else omega)

    def update(
        self,
        pose: tuple[float, float, float],
        goal: tuple[float, float],
        offset_rad: float = 0.0,
        offset_rate_radps: float = 0.0,
    ) -> HeadingState:
        """One heading step; ``offset_rad`` shifts the target off the goal bearing.

        θ_target = atan2(dy, dx) + s                          (eq. 3, plus the sweep offset s)
        e_θ      = wrap(θ_target − θ)                          (eq. 4)
        ω        = sat(k_ω·e_θ + ṡ, ±ω_max)                    (eq. 5 in our ccw yaw, plus ṡ)

        The offset s is the IR sweep (:func:`ir_sweep`); its rate ṡ is fed forward, so the body
        follows the moving target instead of lagging it by eq. 5's time constant 1/k_ω.
        """
        dx = eq1_dx(goal[0], pose[0])
        dy = eq2_dy(goal[1], pose[1])
        theta_t = eq3_target_bearing(dx, dy) + offset_rad
        e = eq4_heading_error(theta_t, pose[2])
        omega = self.saturate(eq5_angular_velocity(e, self.k_omega) + offset_rate_radps)
        return HeadingState(dx, dy, theta_t, e, omega, eq6_alignment(e))


def ir_sweep(t_s: float, amplitude_rad: float, period_s: float) -> tuple[float, float]:
    """The IR sweep's heading offset and its rate at time ``t_s``: a triangle wave.

    The offset runs 0 → +A → 0 → −A → 0 over one period, at the constant rate ±4A/P, so every
    bearing between two rays (A = half the ray spacing) is looked at twice per period.
    Not in the paper (docs/paper-notes.md H5).  ``amplitude_rad = 0``: no sweep.
    """
    if amplitude_rad <= 0.0:
        return 0.0, 0.0
    phase = (t_s / period_s) % 1.0
    rate = 4.0 * amplitude_rad / period_s
    if phase < 0.25:
        return rate * phase * period_s, rate
    if phase < 0.75:
        return amplitude_rad - rate * (phase - 0.25) * period_s, -rate
    return -amplitude_rad + rate * (phase - 0.75) * period_s, rate
