"""The force field and the command shared by PFOA and the plain potential field (eqs. 7, 8, 15).

Vectorised forms of :mod:`pfoa.equations` for the hot path (pinned to them by the tests), plus
the two documented additions (attraction saturation, goal fade) and the translation law:
travel along the driving force at ``max_speed · min(1, ‖F‖ / (k_att · slowdown_radius))`` —
with no obstacle ‖F_att‖ = k_att·ρ, so the robot slows linearly inside the slowdown radius, and
it slows too where attraction and repulsion balance (instead of dithering at full speed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from pfoa.command import Command, Diagnostics
from pfoa.equations import eq8_magnitude
from pfoa.kinematics import KiwiDrive, field_to_body

__all__ = [
    "CommandBuilder",
    "NoLag",
    "VelocityLag",
    "attraction",
    "goal_fade",
    "repulsion",
    "smooth_velocity",
    "travel_velocity",
    "velocity_lag",
]

FloatArray = npt.NDArray[np.float64]


def attraction(
    dx: float, dy: float, k_att: float, saturation_m: float | None
) -> tuple[float, float, float]:
    """Eq. 7, F_att = k_att·[dx, dy], with ‖F_att‖ capped at k_att·saturation_m: (fx, fy, norm)."""
    fx, fy = k_att * dx, k_att * dy
    norm = math.hypot(fx, fy)
    if saturation_m is not None:
        cap = k_att * saturation_m
        if norm > cap:
            s = cap / norm
            fx, fy, norm = fx * s, fy * s, cap
    return fx, fy, norm


def repulsion(
    ranges_m: FloatArray,
    ux: Sequence[float],
    uy: Sequence[float],
    k_rep: float,
    d0_m: float,
    d_min_m: float,
) -> tuple[float, float]:
    """Eq. 8 along the rays (toward the obstacles; eq. 15 subtracts it), readings ≥ d_min.

    ``ux``, ``uy``: the rays' field-frame unit vectors as Python floats.  A plain-Python loop:
    for 9 rays it is several times cheaper than numpy's per-call overhead.
    """
    fx = fy = 0.0
    for d, cx, cy in zip(ranges_m.tolist(), ux, uy, strict=True):
        if d < d0_m:
            m = eq8_magnitude(max(d, d_min_m), k_rep, d0_m)
            fx += m * cx
            fy += m * cy
    return fx, fy


def goal_fade(distance_m: float, fade_m: float) -> float:
    """Repulsion weight min(1, (ρ/fade)²) near the goal (1 when fade_m = 0)."""
    if fade_m <= 0.0 or distance_m >= fade_m:
        return 1.0
    r = distance_m / fade_m
    return r * r


def travel_velocity(
    fx: float, fy: float, max_speed_mps: float, full_speed_force: float
) -> tuple[float, float]:
    """Velocity along (fx, fy) at max_speed·min(1, ‖F‖/full_speed_force)."""
    norm = math.hypot(fx, fy)
    if norm < 1e-12:
        return 0.0, 0.0
    speed = max_speed_mps * min(1.0, norm / full_speed_force)
    return fx / norm * speed, fy / norm * speed


class CommandBuilder:
    """Field velocity + ω → saturated kiwi wheel speeds, in plain Python floats (fast path).

    The 3 × 3 inverse-kinematics matrix is read once from :meth:`KiwiDrive.inverse` (so the
    two cannot disagree); saturation is KiwiDrive's common scale, and vx, vy, ω are reported
    after that scale, i.e. what the wheels will actually do.
    """

    __slots__ = ("_rows", "limit")

    def __init__(self, drive: KiwiDrive) -> None:
        cols = [
            drive.inverse(*e).tolist() for e in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        ]
        self._rows = tuple((cols[0][i], cols[1][i], cols[2][i]) for i in range(3))
        self.limit = drive.robot.max_wheel_speed_radps

    def build(
        self, vx: float, vy: float, omega: float, yaw_rad: float, diagnostics: Diagnostics
    ) -> Command:
        bx, by = field_to_body(vx, vy, yaw_rad)
        (a0, b0, c0), (a1, b1, c1), (a2, b2, c2) = self._rows
        w0 = a0 * bx + b0 * by + c0 * omega
        w1 = a1 * bx + b1 * by + c1 * omega
        w2 = a2 * bx + b2 * by + c2 * omega
        peak = max(abs(w0), abs(w1), abs(w2))
        if peak > self.limit:
            s = self.limit / peak
            w0, w1, w2 = w0 * s, w1 * s, w2 * s
            vx, vy, omega = vx * s, vy * s, omega * s
        return Command(vx, vy, omega, (w0, w1, w2), diagnostics)


def smooth_velocity(
    v_cmd: tuple[float, float],
    v_prev: tuple[float, float],
    f_rep: tuple[float, float],
    dt: float,
    tau_s: float,
) -> tuple[float, float]:
    """First-order lag of the commanded velocity, except toward the obstacles.

    v = v_prev + (1 − e^{−dt/τ})·(v_cmd − v_prev); then, along n̂ = F_rep/‖F_rep‖ (which points
    toward the obstacles, eq. 8), v may not exceed v_cmd: backing off an obstacle is immediate,
    only the rest is smoothed.
    """
    a = 1.0 - math.exp(-dt / tau_s)
    vx = v_prev[0] + a * (v_cmd[0] - v_prev[0])
    vy = v_prev[1] + a * (v_cmd[1] - v_prev[1])
    fn = math.hypot(f_rep[0], f_rep[1])
    if fn > 1e-12:
        nx, ny = f_rep[0] / fn, f_rep[1] / fn
        excess = (vx - v_cmd[0]) * nx + (vy - v_cmd[1]) * ny
        if excess > 0.0:
            vx, vy = vx - excess * nx, vy - excess * ny
    return vx, vy


class VelocityLag:
    """:func:`smooth_velocity` with time constant ``tau_s`` (> 0)."""

    __slots__ = ("tau_s",)

    def __init__(self, tau_s: float) -> None:
        self.tau_s = tau_s

    def apply(
        self,
        v_cmd: tuple[float, float],
        v_prev: tuple[float, float],
        f_rep: tuple[float, float],
        dt: float,
    ) -> tuple[float, float]:
        return smooth_velocity(v_cmd, v_prev, f_rep, dt, self.tau_s)


class NoLag:
    """``velocity_smoothing_s`` = 0: the command as it is."""

    __slots__ = ()

    def apply(
        self,
        v_cmd: tuple[float, float],
        v_prev: tuple[float, float],
        f_rep: tuple[float, float],
        dt: float,
    ) -> tuple[float, float]:
        return v_cmd


def velocity_lag(tau_s: float) -> VelocityLag | NoLag:
    """The velocity lag for a time constant (0: none)."""
    return VelocityLag(tau_s) if tau_s > 0.0 else NoLag()
