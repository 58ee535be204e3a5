"""The heading loop's IR sweep (paper-notes H5): hand-computed triangle values, feed-forward."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from pfoa.heading import HeadingController, ir_sweep
from pfoa.params import MotionParams, PFOAParams


def test_ir_sweep_triangle_by_hand() -> None:
    a, period = math.radians(20.0), 4.0
    rate = 4.0 * a / period  # 0.349 rad/s
    assert ir_sweep(0.0, a, period) == pytest.approx((0.0, rate))
    assert ir_sweep(0.5, a, period) == pytest.approx((a / 2.0, rate))  # a quarter of the way up
    assert ir_sweep(1.0, a, period)[0] == pytest.approx(a)  # the top, turning back
    assert ir_sweep(2.0, a, period) == pytest.approx((0.0, -rate))  # back through zero
    assert ir_sweep(3.0, a, period) == pytest.approx((-a, rate))  # the bottom
    assert ir_sweep(4.5, a, period) == pytest.approx((a / 2.0, rate))  # periodic


def test_ir_sweep_off_is_zero() -> None:
    assert ir_sweep(1.23, 0.0, 4.0) == (0.0, 0.0)


@given(st.floats(0.0, 1e4), st.floats(0.01, 1.0), st.floats(0.5, 20.0))
def test_ir_sweep_bounded_and_rate_consistent(t: float, a: float, period: float) -> None:
    off, rate = ir_sweep(t, a, period)
    assert abs(off) <= a * (1.0 + 1e-9)
    assert abs(rate) == pytest.approx(4.0 * a / period)
    # the offset moves by rate·dt over a short step that stays on one slope of the triangle
    dt = period / 1000.0
    phase = (t / period) % 1.0
    if all(abs(phase - k) > 2e-3 for k in (0.0, 0.25, 0.75, 1.0)):
        assert ir_sweep(t + dt, a, period)[0] - off == pytest.approx(rate * dt, abs=1e-9)


def test_heading_feeds_the_sweep_rate_forward() -> None:
    ctl = HeadingController(k_omega=0.8, max_omega_radps=1.5)
    # robot at the origin facing +x, goal straight ahead: eq. 4's error is the offset itself
    hs = ctl.update((0.0, 0.0, 0.0), (1.0, 0.0), offset_rad=0.2, offset_rate_radps=0.35)
    assert hs.theta_target_rad == pytest.approx(0.2)
    assert hs.e_theta_rad == pytest.approx(0.2)
    assert hs.omega_radps == pytest.approx(0.8 * 0.2 + 0.35)  # eq. 5 plus the feed-forward
    # saturation still holds
    hs = ctl.update((0.0, 0.0, 0.0), (1.0, 0.0), offset_rad=1.5, offset_rate_radps=1.0)
    assert hs.omega_radps == pytest.approx(1.5)


def test_body_follows_the_sweep_in_closed_loop() -> None:
    """Integrated yaw tracks the swept target within a few degrees once the transient is over."""
    ctl = HeadingController(k_omega=0.8, max_omega_radps=1.5)
    a, period, dt = math.radians(20.0), 4.0, 0.05
    yaw, worst = 0.0, 0.0
    for k in range(400):  # 20 s
        t = k * dt
        off, rate = ir_sweep(t, a, period)
        hs = ctl.update((0.0, 0.0, yaw), (5.0, 0.0), off, rate)
        if t > 5.0:
            worst = max(worst, abs(hs.e_theta_rad))
        yaw += hs.omega_radps * dt
    assert worst < math.radians(3.0)


def test_sweep_params_validate() -> None:
    assert PFOAParams().motion.ir_sweep_amplitude_deg == 0.0  # off by default (paper-notes H5)
    with pytest.raises(ValueError, match="ir_sweep_amplitude_deg"):
        PFOAParams(motion=MotionParams(ir_sweep_amplitude_deg=-1.0))
    with pytest.raises(ValueError, match="ir_sweep_period_s"):
        PFOAParams(motion=MotionParams(ir_sweep_period_s=0.0))
