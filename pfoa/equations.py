"""The paper's equations (1)–(15), one small named function each.

Zidan, Alvina, Sucipto, "Potential Field Obstacle Avoidance Powered by Grid Certainty Map and
Minimum Histogram" (2026), section 2.  Every function cites its equation; where the paper is
ambiguous the resolution is stated beside the code and argued in ``docs/paper-notes.md``.

Frames: the paper's (x, z) plane is our (x, y); yaw is counter-clockwise from +x;
angles are radians (the paper's eq. 6 takes degrees).

These are the reference forms, scalar and easy to check by hand.  The planner's hot path uses
vectorised versions of the same formulas (:mod:`pfoa.planner`), and the tests pin both to the
same values.
"""

from __future__ import annotations

import math
from typing import TypeVar, cast

import numpy as np
import numpy.typing as npt

__all__ = [
    "eq1_dx",
    "eq2_dy",
    "eq3_target_bearing",
    "eq4_heading_error",
    "eq5_angular_velocity",
    "eq6_alignment",
    "eq7_attractive_force",
    "eq8_magnitude",
    "eq8_repulsive_force",
    "eq9_cv_self",
    "eq10_delta_cv",
    "eq11_sector_sums",
    "eq12_smooth",
    "eq13_cv_risk",
    "eq14_weighted_repulsion",
    "eq15_total_force",
    "gaussian_weights",
    "repulsion_weight",
    "wrap_angle",
]

FloatArray = npt.NDArray[np.float64]
F = TypeVar("F", float, FloatArray)


def wrap_angle(a: float) -> float:
    """Wrap an angle to (−π, π]: a − 2πn for the nearest integer n (exact), −π taken as π.

    The one copy: the planners, the simulator and the services all use this.
    """
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


def eq1_dx(x_target: float, x_robot: float) -> float:
    """Eq. 1: dx = x_target − x_robot."""
    return x_target - x_robot


def eq2_dy(y_target: float, y_robot: float) -> float:
    """Eq. 2: dz = z_target − z_robot (the paper's z is our y)."""
    return y_target - y_robot


def eq3_target_bearing(dx: float, dy: float) -> float:
    """Eq. 3: θ_target = atan2(dz, dx), radians, counter-clockwise from +x."""
    return math.atan2(dy, dx)


def eq4_heading_error(theta_target: float, theta_robot: float) -> float:
    """Eq. 4: e_θ = θ_target − θ_robot, wrapped to (−π, π] (the paper leaves wrapping implicit)."""
    return wrap_angle(theta_target - theta_robot)


def eq5_angular_velocity(e_theta: float, k_omega: float) -> float:
    """Eq. 5: ω = k_ω · (−e_θ), written for a clockwise-positive yaw.

    The paper's minus sign only stabilises the heading loop when yaw grows clockwise (its
    (x, z) plane seen from above, as in a left-handed y-up engine).  With our counter-clockwise
    yaw, e_θ_cw = −e_θ, so the same law reads ω = k_ω · e_θ: a positive error (target to the
    left) turns the robot left.  Pinned by ``test_eq5_sign_turns_toward_target``.
    """
    e_theta_cw = -e_theta  # the paper's error in its clockwise-yaw convention
    return k_omega * (-e_theta_cw)


def eq6_alignment(e_theta: float) -> float:
    """Eq. 6: Alignment = cos(e_θ·π/180) with e_θ in degrees; here e_θ is already in radians."""
    return math.cos(e_theta)


def eq7_attractive_force(dx: float, dy: float, k_att: float) -> tuple[float, float]:
    """Eq. 7: F_att = k_att · [dx, dz]ᵀ."""
    return k_att * dx, k_att * dy


def eq8_magnitude(d_m: F, k_rep: float, d0_m: float) -> F:
    """Eq. 8's magnitude for a reading d (metres; a float or an array, elementwise):
    k_rep · (1/d − 1/d₀) · (1/d²).  The callers keep d ≥ d_min and d < d₀ (P2)."""
    return k_rep * (1.0 / d_m - 1.0 / d0_m) / (d_m * d_m)


def eq8_repulsive_force(
    ranges_m: npt.ArrayLike,
    directions: npt.ArrayLike,
    k_rep: float,
    d0_m: float,
) -> tuple[float, float]:
    """Eq. 8: F_rep = Σᵢ k_rep · (1/dᵢ − 1/d₀) · (1/dᵢ²) · r̂ᵢ over the sensors with dᵢ < d₀.

    ``directions`` (n, 2) are the unit vectors of the sensor rays in the field frame, i.e. from
    the robot *toward* each obstacle.  The paper's text says r̂ᵢ points from the obstacle to the
    robot, but eq. 15 then subtracts F_rep, which would pull the robot into obstacles; we take
    r̂ᵢ along the ray (toward the obstacle) so that F_total = F_att − F_rep (eq. 15, literal)
    pushes the robot away.  Pinned by ``test_repulsion_pushes_away``.  Readings at or beyond d₀
    (and ``inf``) contribute nothing.
    """
    d = np.asarray(ranges_m, dtype=np.float64)
    u = np.asarray(directions, dtype=np.float64).reshape(-1, 2)
    with np.errstate(divide="ignore"):
        mag = np.where(d < d0_m, eq8_magnitude(d, k_rep, d0_m), 0.0)
    f = mag @ u
    return float(f[0]), float(f[1])


def eq9_cv_self(e_theta: float, f_att_norm: float, f_rep_norm: float, epsilon: float) -> float:
    """Eq. 9: CV_self = cos(e_θ) · ‖F_att‖ / (‖F_att‖ + ‖F_rep‖ + ε).

    ‖F_rep‖ is the *unweighted* eq. 8 repulsion (eq. 14 is applied after, from CV_risk).
    """
    return math.cos(e_theta) * f_att_norm / (f_att_norm + f_rep_norm + epsilon)


def eq10_delta_cv(d_m: npt.ArrayLike, d_min_m: float, d_max_m: float, cv_max: float) -> FloatArray:
    """Eq. 10: ΔCVᵢ = (d_max − dᵢ) / (d_max − d_min) · CV_max, for each finite reading.

    Readings are clipped to [d_min, d_max] first, so ΔCV ∈ [0, CV_max]; ``inf`` (nothing within
    d_max) gives 0.
    """
    d = np.clip(np.asarray(d_m, dtype=np.float64), d_min_m, d_max_m)
    out: FloatArray = (d_max_m - d) / (d_max_m - d_min_m) * cv_max
    return out


def eq11_sector_sums(
    cell_cv: npt.ArrayLike, cell_sector: npt.ArrayLike, n_sectors: int
) -> FloatArray:
    """Eq. 11: h_j = Σ_{i ∈ S_j} CVᵢ — the certainty of the cells that fall in sector j."""
    sums = np.bincount(
        np.asarray(cell_sector, dtype=np.intp),
        weights=np.asarray(cell_cv, dtype=np.float64),
        minlength=n_sectors,
    )
    return cast(FloatArray, sums[:n_sectors])


def gaussian_weights(m: int, sigma_sectors: float) -> FloatArray:
    """The ωⱼ of eq. 12: exp(−j²/2σ²) for j = −M..M, normalised to sum to 1 (keeps mass)."""
    j = np.arange(-m, m + 1, dtype=np.float64)
    w = np.exp(-0.5 * (j / sigma_sectors) ** 2)
    out: FloatArray = w / w.sum()
    return out


def eq12_smooth(h: npt.ArrayLike, weights: npt.ArrayLike) -> FloatArray:
    """Eq. 12: h'_k = Σ_{j=−M}^{M} h_{k+j} · ωⱼ, with circular indices (sector n ≡ sector 0).

    Circular boundaries and weights that sum to 1 make Σ h' = Σ h.
    """
    hh = np.asarray(h, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    m = (w.shape[0] - 1) // 2
    if m == 0:
        out0: FloatArray = hh * w[0]
        return out0
    padded = np.concatenate((hh[-m:], hh, hh[:m]))
    # np.convolve flips its kernel; the Gaussian is symmetric, so this is eq. 12 as written
    out: FloatArray = np.convolve(padded, w[::-1], mode="valid")
    return out


def eq13_cv_risk(cv_self: float) -> float:
    """Eq. 13: CV_risk = 1 − CV_self.

    The paper's next sentence calls a *high CV_self* risky; by eq. 13 it is the opposite — a high
    CV_self (aligned, little repulsion) is safe and CV_risk is the risk.
    """
    return 1.0 - cv_self


def repulsion_weight(cv_risk: float, boost_max: float, onset: float = 0.0) -> float:
    """The "CV" of eq. 14: 1 + boost_max · clip((CV_risk − onset) / (1 − onset), 0, 1).

    Section 3: "when CV_risk > 0.8, F_rep increases by up to 70 %".  Multiplying by CV_self or by
    CV_risk itself would shrink the repulsion when the robot is safe *and* when it is at risk
    (CV ≤ 1); this weight grows the repulsion with the risk, by up to ``boost_max`` (0.7).
    ``onset`` is the CV_risk above which it grows: the sentence's 0.8 (docs/paper-notes.md P5:
    no boost below the threshold, +70 % at CV_risk = 1); ``onset`` = 0 grows it from CV_risk = 0.
    """
    if not 0.0 <= onset < 1.0:
        raise ValueError(f"repulsion_weight: onset must be within [0, 1), got {onset!r}")
    return 1.0 + boost_max * min(1.0, max(0.0, (cv_risk - onset) / (1.0 - onset)))


def eq14_weighted_repulsion(
    f_rep: tuple[float, float], cv_risk: float, boost_max: float, onset: float = 0.0
) -> tuple[float, float]:
    """Eq. 14: F'_rep = CV × F_rep, with CV = :func:`repulsion_weight` (CV_risk, 0.7, 0.8)."""
    w = repulsion_weight(cv_risk, boost_max, onset)
    return w * f_rep[0], w * f_rep[1]


def eq15_total_force(f_att: tuple[float, float], f_rep: tuple[float, float]) -> tuple[float, float]:
    """Eq. 15: F_total = F_att − F_rep (F_rep along the rays toward the obstacles, see eq. 8)."""
    return f_att[0] - f_rep[0], f_att[1] - f_rep[1]
