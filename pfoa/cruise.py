"""The cruise: the drive's real top speed in the direction of travel, where it is clear.

Every planner caps its speed at ``motion.max_speed_mps`` (0.6 m/s: the kiwi drive's speed in
its worst direction, the rim speed).  In the direction β (body frame) with the turn ω the
wheels allow more: wheel i at θᵢ turns at (v·sin(β − θᵢ) + L·ω)/r (:mod:`pfoa.kinematics`,
the inverse kinematics with v along β), so |φ̇ᵢ| ≤ φ̇_max for every wheel is

    v ≤ v_cap(β, ω) = minᵢ (v_rim − L·ω·sign sᵢ)/|sᵢ|,   sᵢ = sin(β − θᵢ),  v_rim = φ̇_max·r

(the wheels with sᵢ = 0 bound nothing of v).  Straight ahead (β = 0, wheels at 60°, 180°,
300°): v_rim/cos 30° = 0.693 m/s at ω = 0; across (β = 90°) v_rim = 0.6 m/s; each rad/s of ω
takes L·|ω|/cos 30° = 0.196 m/s straight ahead.

The cruise raises the translation law's top speed from ``max_speed`` to v_cap(β, ω) — never
below ``max_speed``, so where the wheels cannot give more (a worst direction, a hard turn) the
command is the one without the cruise and the drive's common-scale saturation does what it did
— and only where it is clear: with the nearest thing sensed (an IR reading not on a peer, or a
certain grid cell of the gap-filling term; peers and movers: the velocity layer, below) at d
from the robot's surface,

    v_top = v_max + (max(v_max, v_cap) − v_max)·clip((d − d_clear)/(d_full − d_clear), 0, 1)

(v_max = ``max_speed``).  ``max_speed`` stays the limit in the worst direction: on a robot whose
wheels are faster (a raised ``max_wheel_speed_radps``) v_rim is taken as ``max_speed`` (equal
within 10⁻⁹: the default 12 rad/s × 0.05 m is 0.6000000000000001 m/s), so the cruise gives at
most ``max_speed``/cos 30° = 0.693 m/s there too, never the faster drive's own top speed.

The goal's braking, the stopping cap's and the final approach's limits are speeds of their own
and stay as they are.  The velocity layer (:class:`pfoa.peer_stage.PeerStage`, ORCA) keeps
``max_speed`` as its limit, so with any peer or tracked mover known the command is within
``max_speed`` as without the cruise (the layer's reciprocity assumes every robot within it;
raising it measured closer passes in soccer-movers, docs/results.md §9.51).
Not in the paper (docs/paper-notes.md P17).
"""

from __future__ import annotations

import math

from pfoa.robot import RobotParams

__all__ = ["CruiseLaw", "wheel_speed_cap"]


def wheel_speed_cap(
    beta_rad: float,
    omega_radps: float,
    wheel_angles_rad: tuple[float, ...],
    rim_mps: float,
    wheel_base_m: float,
) -> float:
    """The fastest translation along body direction β with the turn ω that keeps every wheel
    within the rim speed: minᵢ (v_rim − L·ω·sign sᵢ)/|sᵢ|, sᵢ = sin(β − θᵢ) (0 when the turn
    alone exceeds a wheel, and for a β or ω that is not a number: it allows nothing)."""
    lw = wheel_base_m * omega_radps
    cap = math.inf
    for th in wheel_angles_rad:
        si = math.sin(beta_rad - th)
        if abs(si) < 1e-12:
            continue
        c = (rim_mps - lw * math.copysign(1.0, si)) / abs(si)
        if c < cap:
            cap = c
    # a NaN c never lowers the cap: all of them NaN leaves it at inf, which no wheel allows
    return max(0.0, cap) if cap < math.inf else 0.0


class CruiseLaw:
    """The translation law's top speed per step (module docstring)."""

    __slots__ = ("_angles", "_base", "_clear", "_full", "_rim", "_vmax")

    def __init__(
        self, robot: RobotParams, max_speed_mps: float, clear_m: float, full_m: float
    ) -> None:
        self._angles = tuple(robot.wheel_angles_rad)
        rim = robot.max_rim_speed_mps
        if rim > max_speed_mps and not math.isclose(rim, max_speed_mps, rel_tol=1e-9):
            rim = max_speed_mps  # wheels faster than the limit: the limit is the rim speed
        self._rim, self._base = rim, robot.wheel_base_m
        self._vmax, self._clear, self._full = max_speed_mps, clear_m, full_m

    def gate(self, near_m: float) -> float:
        """The share of the extra speed allowed with the nearest thing ``near_m`` away."""
        if not near_m > self._clear:  # NaN: nothing allowed
            return 0.0
        if near_m >= self._full:
            return 1.0
        return (near_m - self._clear) / (self._full - self._clear)

    def top_speed(
        self, fx: float, fy: float, yaw_rad: float, omega_radps: float, near_m: float
    ) -> float:
        """The top speed for travel along the field-frame direction (fx, fy) at body yaw
        ``yaw_rad`` with the turn ω, the nearest thing ``near_m`` from the surface."""
        a = self.gate(near_m)
        if a <= 0.0 or (fx == 0.0 and fy == 0.0):
            return self._vmax
        beta = math.atan2(fy, fx) - yaw_rad
        cap = wheel_speed_cap(beta, omega_radps, self._angles, self._rim, self._base)
        if cap <= self._vmax:
            return self._vmax
        return self._vmax + a * (cap - self._vmax)
