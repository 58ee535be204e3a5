"""The translation law with a stopping cap: no faster toward the field's zero than the wheels
can stop in.

The explicit law is v = g·F_total (eq. 15) saturated at ``max_speed`` (g = max_speed /
(k_att·slowdown_radius): :func:`pfoa.forces.travel_velocity`).  Between two walls 0.9–1.1 m
apart eq. 8's 1/d³ makes F stiff across the way — a few centimetres off the middle |F_lat| is
several times |F_att| — so the lateral command is full speed until the robot crosses the
middle, then full speed back; the wheels need ≈ 0.2 s to reverse, the robot overshoots, and the
velocity, along F at full speed, stays mostly sideways: a limit cycle of the wheels'
acceleration.

The stopping cap keeps the command among the velocities the robot can still stop from before
the point where the force vanishes (a dynamic window's admissible velocities, along the field's
stiff directions).  With K = −∂F_total/∂p the field's stiffness, eᵢ its eigenvectors and κᵢ > 0
its eigenvalues, Fᵢ = F·eᵢ and Δᵢ = |Fᵢ|/κᵢ the Newton distance to the force's zero along eᵢ:

    v = the explicit law's velocity;  vᵢ = v·eᵢ  →  sign(vᵢ)·min(|vᵢ|, cᵢ),
    cᵢ = a·(√(dt² + 2Δᵢ/a) − dt)                                        (cᵢ·dt + cᵢ²/2a = Δᵢ)

— one tick at cᵢ, then braking at the drive's acceleration a, ends at the zero.  The cap only
takes speed away (never faster than the explicit law along any eᵢ); where it does not bind it is
the explicit law; across a corridor it caps the lateral part near the middle, so the speed goes
along the way.  K is eq. 8's stiffness along each ray, each reading modelled as a surface facing
the ray (moving δ changes dᵢ by −ûᵢ·δ, ûᵢ fixed):

    K = w · Σᵢ |∂mᵢ/∂d| · ûᵢ ûᵢᵀ,   |∂m/∂d| = k_rep·(3/d − 2/d₀)/d³   (d_min ≤ d < d₀, eq. 8)

with w the weight F_rep carries into eq. 15 (the goal fade and eq. 14's CV); the grid's
gap-filling term and the attraction add none.  a = the wheels' acceleration at the rim (the
body's in its worst direction).  Not in the paper (docs/paper-notes.md P14).

The goal braking (:func:`goal_braking`, P15) is the same idea at the goal: instead of P8's speed
in proportion to the distance over the last ``slowdown_radius``, full speed at what survives of
the attraction and no faster than the speed from which a braking at ``goal_decel`` stops at the
stop distance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from pfoa.context import StepContext
from pfoa.forces import travel_velocity

__all__ = [
    "TranslationLaw",
    "goal_braking",
    "goal_turn_speed",
    "ray_stiffness",
    "stopping_speed",
    "stopping_velocity",
]


def ray_stiffness(
    ranges_m: Sequence[float],
    ux: Sequence[float],
    uy: Sequence[float],
    k_rep: float,
    d0_m: float,
    d_min_m: float,
) -> tuple[float, float, float]:
    """Σᵢ |∂m/∂d|(dᵢ)·ûᵢûᵢᵀ over the readings dᵢ < d₀ (clamped at d_min as in eq. 8): the
    symmetric 2×2 stiffness (kxx, kxy, kyy) of eq. 8 along its rays (force per metre)."""
    kxx = kxy = kyy = 0.0
    for d, cx, cy in zip(ranges_m, ux, uy, strict=True):
        if d < d0_m:
            dc = d if d > d_min_m else d_min_m
            s = k_rep * (3.0 / dc - 2.0 / d0_m) / (dc * dc * dc)
            kxx += s * cx * cx
            kxy += s * cx * cy
            kyy += s * cy * cy
    return kxx, kxy, kyy


def stopping_speed(delta_m: float, accel_mps2: float, dt_s: float) -> float:
    """The speed c with c·dt + c²/(2a) = Δ: one tick at c, then braking at a, covers Δ."""
    return accel_mps2 * (math.sqrt(dt_s * dt_s + 2.0 * delta_m / accel_mps2) - dt_s)


def stopping_velocity(
    fx: float,
    fy: float,
    k: tuple[float, float, float],
    max_speed_mps: float,
    full_speed_force: float,
    accel_mps2: float,
    dt_s: float,
) -> tuple[float, float]:
    """The explicit law's velocity with its part along each stiff direction of K capped by the
    stopping speed to the force's zero there (module docstring)."""
    vx, vy = travel_velocity(fx, fy, max_speed_mps, full_speed_force)
    kxx, kxy, kyy = k
    if kxx <= 0.0 and kyy <= 0.0:
        return vx, vy
    # eigenvectors of the symmetric K: e₁ at angle φ, e₂ ⊥ e₁
    half_tr, diff = 0.5 * (kxx + kyy), 0.5 * (kxx - kyy)
    root = math.hypot(diff, kxy)
    phi = 0.5 * math.atan2(2.0 * kxy, kxx - kyy)
    c, s = math.cos(phi), math.sin(phi)
    out_x = out_y = 0.0
    for kappa, ex, ey in ((half_tr + root, c, s), (half_tr - root, -s, c)):
        v = vx * ex + vy * ey
        if kappa > 1e-9:
            cap = stopping_speed(abs(fx * ex + fy * ey) / kappa, accel_mps2, dt_s)
            if abs(v) > cap:
                v = math.copysign(cap, v)
        out_x += v * ex
        out_y += v * ey
    return out_x, out_y


def goal_braking(
    full_speed_force: float,
    f_att_norm: float,
    goal_dist_m: float,
    stop_distance_m: float,
    decel_mps2: float,
    dt_s: float,
) -> tuple[float, float]:
    """The goal's part of the speed law (P15): (the force that gives full speed, the speed
    limit) = (min(F_full, ‖F_att‖), c) with c·dt + c²/2a = max(0, ρ − stop distance).

    P8's law reaches full speed at ‖F‖ = k_att·slowdown_radius, so inside the slowdown radius
    (where eq. 7's ‖F_att‖ = k_att·ρ falls below that) the robot slows in proportion to ρ even
    with nothing about: from 0.5 m to the arrival tolerance's 0.15 m it takes ln(0.5/0.15)/1.2 s
    ≈ 1.0 s instead of 0.58 s.  Here full speed is what survives of the attraction (the
    repulsion still brakes by the ratio ‖F‖/‖F_att‖, as it does farther out), and the goal's own
    limit is the speed from which a braking at a stops at the stop distance."""
    full = min(full_speed_force, f_att_norm) if f_att_norm > 0.0 else full_speed_force
    return full, stopping_speed(max(0.0, goal_dist_m - stop_distance_m), decel_mps2, dt_s)


def goal_turn_speed(
    steer_rad: float, goal_dx_m: float, goal_dy_m: float, rate_radps: float
) -> float:
    """The fastest speed from which a direction turning at most ``rate_radps`` still reaches the
    goal (dx, dy) away: the circle tangent to the direction at the robot that passes through the
    goal has radius ρ/(2·sin θ) (ρ the goal distance, θ the direction's angle off the goal), and
    a turn at ω of speed v has radius v/ω — so v ≤ ω·ρ/(2·sin θ); past θ = 90° the tightest
    circle, sin θ = 1.  Faster, the direction cannot catch the bearing, which swings round as the
    robot passes: it circles the goal."""
    rho = math.hypot(goal_dx_m, goal_dy_m)
    if rho <= 0.0:
        return math.inf
    c = (math.cos(steer_rad) * goal_dx_m + math.sin(steer_rad) * goal_dy_m) / rho
    s = math.sqrt(max(0.0, 1.0 - c * c)) if c > 0.0 else 1.0
    return math.inf if s <= 0.0 else rate_radps * rho / (2.0 * s)


class TranslationLaw:
    """The velocity from the driving force: the explicit law (:func:`pfoa.forces.travel_velocity`,
    the paper's method), with the stopping cap over the IR rays' eq. 8 stiffness when
    ``capped``, and braking for the goal by its stopping distance (:func:`goal_braking`) when
    ``goal`` = (stop distance, deceleration) is given."""

    __slots__ = ("_accel", "_capped", "_d0_m", "_d_min_m", "_full", "_goal", "_k_rep", "_vmax")

    def __init__(
        self,
        k_rep: float,
        d0_m: float,
        d_min_m: float,
        max_speed_mps: float,
        full_speed_force: float,
        accel_mps2: float,
        *,
        capped: bool,
        goal: tuple[float, float] | None = None,
    ) -> None:
        self._k_rep, self._d0_m, self._d_min_m = k_rep, d0_m, d_min_m
        self._vmax, self._full = max_speed_mps, full_speed_force
        self._accel, self._capped = accel_mps2, capped
        self._goal = goal

    @property
    def capped(self) -> bool:
        """Whether the stopping cap is on (False: the explicit law alone)."""
        return self._capped

    def velocity(
        self,
        ctx: StepContext,
        fx: float,
        fy: float,
        weight: float,
        along: tuple[float, float] | None,
        still: bool = True,
        top_mps: float | None = None,
    ) -> tuple[float, float]:
        """The command for the driving force (fx, fy).  ``weight``: what eq. 15 multiplies
        F_rep by; ``along``: a unit vector t̂ whose part of F_rep was removed (the pass-through),
        whose part of K goes too (K ← P·K·P, P = I − t̂t̂ᵀ); None: K whole.  ``still``: False
        when something moving is near — the force's zero then moves with it, and the explicit
        law's velocity is returned as it is (a capped back-off from a mover that closes in
        would be caught).  ``top_mps``: this step's top speed in place of ``max_speed``
        (:mod:`pfoa.cruise`; the goal's limit stays its own)."""
        full, limit = self._full, math.inf
        if self._goal is not None:
            full, limit = goal_braking(
                full, ctx.f_att_norm, ctx.goal_dist_m, self._goal[0], self._goal[1], ctx.dt_s
            )
        vmax = self._vmax if top_mps is None else top_mps
        vx, vy = self._velocity(ctx, fx, fy, full, weight, along, still, vmax)
        speed = math.hypot(vx, vy)
        if speed > limit:
            vx, vy = vx * limit / speed, vy * limit / speed
        return vx, vy

    def _velocity(
        self,
        ctx: StepContext,
        fx: float,
        fy: float,
        full: float,
        weight: float,
        along: tuple[float, float] | None,
        still: bool,
        vmax: float,
    ) -> tuple[float, float]:
        if not (self._capped and still):
            return travel_velocity(fx, fy, vmax, full)
        kxx, kxy, kyy = ray_stiffness(
            ctx.ranges_m.tolist(), ctx.ray_x, ctx.ray_y, self._k_rep, self._d0_m, self._d_min_m
        )
        if along is not None:  # P·K·P: only the stiffness across t̂ stays
            tx, ty = along
            knn = kxx * ty * ty - 2.0 * kxy * tx * ty + kyy * tx * tx  # n̂ = (−ty, tx)
            kxx, kxy, kyy = knn * ty * ty, -knn * tx * ty, knn * tx * tx
        k = (weight * kxx, weight * kxy, weight * kyy)
        return stopping_velocity(fx, fy, k, vmax, full, self._accel, ctx.dt_s)
