"""Hand-computed values for each paper equation (1)-(15) and paper-notes' resolutions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pfoa import equations as eq

# --- eqs. 1-4: target vector, bearing, heading error ------------------------------------


def test_eq1_eq2_target_vector() -> None:
    assert eq.eq1_dx(9.5, 2.0) == pytest.approx(7.5)
    assert eq.eq2_dy(9.8, 10.3) == pytest.approx(-0.5)


@pytest.mark.parametrize(
    ("dx", "dy", "expected_deg"),
    [
        (1.0, 0.0, 0.0),
        (1.0, 1.0, 45.0),
        (-1.0, 1.0, 135.0),
        (-1.0, -1.0, -135.0),
        (0.0, -2.0, -90.0),
    ],
)
def test_eq3_bearing_all_quadrants(dx: float, dy: float, expected_deg: float) -> None:
    """Table 1's four quadrants: atan2(dz, dx), counter-clockwise from +x."""
    assert math.degrees(eq.eq3_target_bearing(dx, dy)) == pytest.approx(expected_deg)


def test_eq4_heading_error_wraps() -> None:
    assert eq.eq4_heading_error(math.radians(10), math.radians(350)) == pytest.approx(
        math.radians(20)
    )
    assert eq.eq4_heading_error(math.radians(-170), math.radians(170)) == pytest.approx(
        math.radians(20)
    )
    assert eq.eq4_heading_error(math.pi, 0.0) == pytest.approx(math.pi)
    assert eq.eq4_heading_error(0.3, 0.3) == 0.0


# --- eq. 5: the sign against a counter-clockwise yaw --------------------------------------


def test_eq5_sign_turns_toward_target() -> None:
    """Target to the left (e_θ > 0 with counter-clockwise yaw) → ω > 0 (turn left)."""
    assert eq.eq5_angular_velocity(0.5, 0.8) == pytest.approx(0.4)
    assert eq.eq5_angular_velocity(-1.0, 0.8) == pytest.approx(-0.8)


def test_eq5_heading_loop_converges() -> None:
    """Integrating θ̇ = ω(e_θ) drives the error to zero (the literal −e_θ would diverge)."""
    theta, target = 0.0, 2.0
    for _ in range(400):
        e = eq.eq4_heading_error(target, theta)
        theta += eq.eq5_angular_velocity(e, 0.8) * 0.05
    assert abs(eq.eq4_heading_error(target, theta)) < 1e-3


# --- eq. 6: degrees in the paper, radians here --------------------------------------------


def test_eq6_alignment_in_radians() -> None:
    assert eq.eq6_alignment(math.pi / 3) == pytest.approx(0.5)
    # the paper's form with e in degrees gives the same number for 60°
    assert math.cos(60.0 * math.pi / 180.0) == pytest.approx(eq.eq6_alignment(math.radians(60)))
    assert eq.eq6_alignment(math.pi) == pytest.approx(-1.0)


# --- eqs. 7, 8, 15: forces ------------------------------------------------------------------


def test_eq7_attractive_force() -> None:
    assert eq.eq7_attractive_force(9.5, 9.8, 1.0) == pytest.approx((9.5, 9.8))
    assert eq.eq7_attractive_force(-2.0, 0.5, 0.5) == pytest.approx((-1.0, 0.25))


def test_eq8_single_reading_by_hand() -> None:
    # k_rep·(1/d − 1/d0)/d² = 0.08·(2 − 1/1.5)/0.25 = 0.426667 along the ray (+x)
    f = eq.eq8_repulsive_force([0.5], [[1.0, 0.0]], 0.08, 1.5)
    assert f == pytest.approx((0.08 * (2.0 - 1.0 / 1.5) / 0.25, 0.0))
    assert f[0] == pytest.approx(0.4266667, rel=1e-6)


def test_eq8_ignores_readings_beyond_d0() -> None:
    f = eq.eq8_repulsive_force([1.5, 1.8, math.inf], [[1, 0], [0, 1], [-1, 0]], 0.08, 1.5)
    assert f == (0.0, 0.0)


def test_eq8_sums_over_sensors() -> None:
    f = eq.eq8_repulsive_force([1.0, 1.0], [[1.0, 0.0], [0.0, 1.0]], 0.08, 1.5)
    one = 0.08 * (1.0 - 1.0 / 1.5)
    assert f == pytest.approx((one, one))


def test_repulsion_pushes_away() -> None:
    """Eq. 8's r̂ along the ray + eq. 15's minus: an obstacle ahead pushes the robot back."""
    f_rep = eq.eq8_repulsive_force([0.3], [[1.0, 0.0]], 0.08, 1.5)  # obstacle straight ahead
    f_total = eq.eq15_total_force((0.0, 0.0), f_rep)
    assert f_total[0] < 0.0
    assert f_total[1] == pytest.approx(0.0)


def test_eq15_total_force() -> None:
    assert eq.eq15_total_force((1.0, 2.0), (0.25, -0.5)) == pytest.approx((0.75, 2.5))


# --- eqs. 9, 13, 14: certainty values -------------------------------------------------------


def test_eq9_cv_self_by_hand() -> None:
    assert eq.eq9_cv_self(0.0, 1.0, 1.0, 0.01) == pytest.approx(1.0 / 2.01)
    assert eq.eq9_cv_self(math.pi / 3, 2.0, 0.0, 0.01) == pytest.approx(0.5 * 2.0 / 2.01)
    assert eq.eq9_cv_self(0.0, 0.0, 0.0, 0.01) == 0.0  # ε: no division by zero


def test_eq13_high_cv_self_is_safe() -> None:
    """§10: the text calls high CV_self risky; by eq. 13 high CV_self means low CV_risk."""
    aligned_free = eq.eq9_cv_self(0.0, 1.0, 0.0, 0.01)
    blocked = eq.eq9_cv_self(0.0, 1.0, 5.0, 0.01)
    assert eq.eq13_cv_risk(aligned_free) < 0.05
    assert eq.eq13_cv_risk(blocked) > 0.8
    assert eq.eq13_cv_risk(0.25) == pytest.approx(0.75)


def test_eq14_grows_repulsion_by_up_to_70_percent() -> None:
    """Section 3: when CV_risk > 0.8, F_rep grows by up to 70 %.

    With onset 0 (the function's default): the earlier reading, growing from CV_risk = 0; the
    planner's reading (onset 0.8) is pinned by the next test.
    """
    assert eq.repulsion_weight(0.0, 0.7) == pytest.approx(1.0)
    assert eq.repulsion_weight(0.8, 0.7) == pytest.approx(1.56)
    assert eq.repulsion_weight(1.0, 0.7) == pytest.approx(1.7)
    assert eq.repulsion_weight(1.9, 0.7) == pytest.approx(1.7)  # CV_self < 0 → clipped
    assert eq.repulsion_weight(-0.2, 0.7) == pytest.approx(1.0)
    assert eq.eq14_weighted_repulsion((1.0, -2.0), 1.0, 0.7) == pytest.approx((1.7, -3.4))
    for risk in np.linspace(0.8, 1.0, 5):  # onset 0: the weight is 1 + 0.7·CV_risk by hand
        assert eq.repulsion_weight(float(risk), 0.7) == pytest.approx(1.0 + 0.7 * float(risk))


def test_eq14_boost_starts_at_the_cv_risk_threshold() -> None:
    """Paper-notes P5: "when CV_risk > 0.8, F_rep increases by up to 70 %" — no boost at or
    below 0.8, a linear ramp to +70 % at CV_risk = 1."""
    w = eq.repulsion_weight
    assert w(0.0, 0.7, 0.8) == 1.0
    assert w(0.5, 0.7, 0.8) == 1.0
    assert w(0.8, 0.7, 0.8) == pytest.approx(1.0)
    assert w(0.9, 0.7, 0.8) == pytest.approx(1.35)
    assert w(1.0, 0.7, 0.8) == pytest.approx(1.7)
    assert w(1.9, 0.7, 0.8) == pytest.approx(1.7)  # CV_self < 0 → clipped
    assert eq.eq14_weighted_repulsion((1.0, -2.0), 0.9, 0.7, 0.8) == pytest.approx((1.35, -2.7))
    with pytest.raises(ValueError, match="onset"):
        w(0.9, 0.7, 1.0)


# --- eq. 10: ΔCV ------------------------------------------------------------------------------


def test_eq10_delta_cv_by_hand() -> None:
    out = eq.eq10_delta_cv([0.1, 1.05, 2.0, 0.05, 3.0, math.inf], 0.1, 2.0, 1.0)
    assert out == pytest.approx([1.0, 0.5, 0.0, 1.0, 0.0, 0.0])


# --- eqs. 11, 12: histogram ------------------------------------------------------------------


def test_eq11_sector_sums() -> None:
    h = eq.eq11_sector_sums([0.5, 0.25, 1.0, 0.1], [0, 0, 3, 71], 72)
    assert h.shape == (72,)
    assert h[0] == pytest.approx(0.75)
    assert h[3] == pytest.approx(1.0)
    assert h[71] == pytest.approx(0.1)
    assert h.sum() == pytest.approx(1.85)


def test_gaussian_weights_m2_by_hand() -> None:
    w = eq.gaussian_weights(2, 1.0)
    total = 1.0 + 2.0 * math.exp(-0.5) + 2.0 * math.exp(-2.0)
    assert w == pytest.approx(
        [
            math.exp(-2) / total,
            math.exp(-0.5) / total,
            1 / total,
            math.exp(-0.5) / total,
            math.exp(-2) / total,
        ]
    )
    assert w.sum() == pytest.approx(1.0)
    assert w[2] == pytest.approx(0.402620, abs=1e-6)


def test_eq12_impulse_wraps_around() -> None:
    h = np.zeros(72)
    h[0] = 1.0
    w = eq.gaussian_weights(2, 1.0)
    s = eq.eq12_smooth(h, w)
    assert s[0] == pytest.approx(w[2])
    assert s[1] == pytest.approx(w[1]) and s[71] == pytest.approx(w[3])
    assert s[2] == pytest.approx(w[0]) and s[70] == pytest.approx(w[4])
    assert s[3:70].sum() == 0.0
    assert s.sum() == pytest.approx(1.0)


def test_eq12_matches_the_literal_sum() -> None:
    rng = np.random.default_rng(7)
    h = rng.random(72)
    w = eq.gaussian_weights(2, 1.0)
    literal = np.array([sum(h[(k + j) % 72] * w[j + 2] for j in range(-2, 3)) for k in range(72)])
    assert eq.eq12_smooth(h, w) == pytest.approx(literal)


def test_wrap_angle() -> None:
    assert eq.wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert eq.wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert eq.wrap_angle(-0.5) == pytest.approx(-0.5)
