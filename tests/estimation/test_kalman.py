"""PoseFilter: better than raw GPS on a moving robot, yaw wrap, filterpy consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest

from estimation import PoseFilter, PoseFilterBank, PoseFilterParams
from sim.scenario import FieldSpec, RobotSpec, Scenario, SensorSpec
from sim.world import World


def _run(seed: int, motion: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    sc = Scenario(
        name="t",
        field=FieldSpec(0.0, 0.0, 6.0, 4.0),
        robots=(RobotSpec("a", (3.0, 1.5, 0.0)),),
        sensors=SensorSpec(),  # GPS σ 0.05 m at 10 Hz, IMU on, Kalman pose
    )
    w = World(sc, seed=seed)
    circle = tuple(w.kiwi.inverse(0.4, 0.0, 0.4))  # a 1 m circle at 0.4 m/s
    # stop-go: 1 s forward at 0.6 m/s, 1 s still, 1 s back, 1 s still (wheel-limited steps)
    legs = [tuple(w.kiwi.inverse(v, 0.0, 0.0)) for v in (0.6, 0.0, -0.6, 0.0)]
    est, true, gps, gps_true = [], [], [], []
    for k in range(600):
        cmd = circle if motion == "circle" else legs[(k // 20) % 4]
        obs = w.step({"a": cmd})["a"]
        t = w.truth()["a"]
        if k < 40:
            continue
        est.append((obs.pose.x_m, obs.pose.y_m, obs.pose.yaw_rad, obs.pose.vx_mps, obs.pose.vy_mps))
        true.append((t.x_m, t.y_m, t.yaw_rad, t.vx_mps, t.vy_mps))
        if obs.gps is not None:
            gps.append((obs.gps.x_m, obs.gps.y_m))
            gps_true.append((t.x_m, t.y_m))
    return np.asarray(est), np.asarray(true), np.asarray(gps), np.asarray(gps_true)


@pytest.mark.parametrize("seed", [0, 1])
def test_kalman_beats_raw_gps_on_a_moving_robot(seed: int) -> None:
    est, true, gps, gps_true = _run(seed, "circle")
    kf_err = np.hypot(*(est[:, 0:2] - true[:, 0:2]).T)
    gps_err = np.hypot(*(gps - gps_true).T)
    kf_rms = math.sqrt(np.mean(kf_err**2))
    gps_rms = math.sqrt(np.mean(gps_err**2))
    assert gps_rms == pytest.approx(0.05 * math.sqrt(2), rel=0.15)  # the raw fixes are noisy
    assert kf_rms < 0.7 * gps_rms  # on every tick, also between fixes
    # velocity and yaw are estimated too (the robot moves at 0.4 m/s)
    v_err = np.hypot(*(est[:, 3:5] - true[:, 3:5]).T)
    assert math.sqrt(np.mean(v_err**2)) < 0.15
    yaw_err = np.abs(np.remainder(est[:, 2] - true[:, 2] + math.pi, 2 * math.pi) - math.pi)
    assert yaw_err.max() < 0.05


@pytest.mark.parametrize("seed", [0, 1])
def test_kalman_beats_raw_gps_through_stops_and_reversals(seed: int) -> None:
    est, true, gps, gps_true = _run(seed, "stop-go")
    kf_rms = math.sqrt(np.mean(np.sum((est[:, 0:2] - true[:, 0:2]) ** 2, axis=1)))
    gps_rms = math.sqrt(np.mean(np.sum((gps - gps_true) ** 2, axis=1)))
    assert kf_rms < 0.95 * gps_rms


def test_constant_velocity_track_and_covariance() -> None:
    rng = np.random.default_rng(5)
    f = PoseFilter(PoseFilterParams(accel_sigma_mps2=0.2))  # a smooth target: trust the model
    assert not f.initialized
    dt, vx, vy = 0.1, 0.3, -0.2
    for k in range(200):
        if k:
            f.predict(dt)
        x, y = 1.0 + vx * k * dt, 2.0 + vy * k * dt
        f.update_gps(x + 0.05 * rng.standard_normal(), y + 0.05 * rng.standard_normal(), 0.05)
        f.update_imu(0.5 + 0.01 * rng.standard_normal(), 0.01 * rng.standard_normal())
    assert f.initialized
    e = f.estimate()
    assert e.vx_mps == pytest.approx(vx, abs=0.05)
    assert e.vy_mps == pytest.approx(vy, abs=0.05)
    assert e.x_m == pytest.approx(1.0 + vx * 199 * dt, abs=0.05)
    assert e.yaw_rad == pytest.approx(0.5, abs=0.02)
    cov = np.asarray(e.cov)
    assert cov.shape == (3, 3)
    np.testing.assert_allclose(cov, cov.T, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(cov) > 0.0)
    assert cov[0, 0] < 0.05**2  # better than one fix
    assert len(e.cov_list()) == 9


def test_yaw_wraps_across_pi() -> None:
    f = PoseFilter()
    f.update_gps(0.0, 0.0, 0.05)
    yaw, rate, dt = 3.0, 1.0, 0.05
    for _ in range(100):  # turns through ±π several... once at least
        f.predict(dt)
        yaw = math.remainder(yaw + rate * dt, 2 * math.pi)
        f.update_imu(yaw, rate, 0.01, 0.01)
        e = f.estimate()
        assert -math.pi <= e.yaw_rad <= math.pi
        assert abs(math.remainder(e.yaw_rad - yaw, 2 * math.pi)) < 0.02


def test_combined_update_equals_two_updates() -> None:
    a, b = PoseFilter(), PoseFilter()
    rng = np.random.default_rng(1)
    for k in range(30):
        if k:
            a.predict(0.05)
            b.predict(0.05)
        z = rng.normal(size=4) * 0.1 + np.array([1.0, 2.0, 0.3, 0.1])
        a.update_gps(z[0], z[1], 0.05)
        a.update_imu(z[2], z[3], 0.01, 0.02)
        b.update_gps_imu(z[0], z[1], 0.05, z[2], z[3], 0.01, 0.02)
    np.testing.assert_allclose(a.state, b.state, atol=1e-9)
    np.testing.assert_allclose(a.estimate().cov, b.estimate().cov, atol=1e-12)


def test_predict_rejects_bad_dt() -> None:
    f = PoseFilter()
    with pytest.raises(ValueError, match="dt_s"):
        f.predict(-0.1)
    with pytest.raises(ValueError, match="dt_s"):
        f.predict(math.nan)


@pytest.mark.parametrize("commands", [False, True])
def test_filter_bank_equals_separate_filters(commands: bool) -> None:
    """With and without commands (each robot its own) as control input."""
    n = 5
    rng = np.random.default_rng(9)
    bank = PoseFilterBank(n)
    singles = [PoseFilter() for _ in range(n)]
    for k in range(60):
        cmd = rng.normal(size=(n, 3)) * 0.3 if commands else None
        if k:
            bank.predict(0.05, cmd)
            for i, f in enumerate(singles):
                f.predict(0.05, None if cmd is None else tuple(cmd[i]))
        yaw = rng.uniform(-math.pi, math.pi, n)
        rate = rng.normal(size=n)
        if k % 2 == 0:
            x, y = rng.normal(size=n), rng.normal(size=n)
            bank.update_gps_imu(x, y, 0.05, yaw, rate, 0.01, 0.02)
            for i, f in enumerate(singles):
                f.update_gps_imu(x[i], y[i], 0.05, yaw[i], rate[i], 0.01, 0.02)
        else:
            bank.update_imu(yaw, rate, 0.01, 0.02)
            for i, f in enumerate(singles):
                f.update_imu(yaw[i], rate[i], 0.01, 0.02)
        if k == 3:
            bank.update_gps(x, y, 0.05)  # a GPS-only update too
            for i, f in enumerate(singles):
                f.update_gps(x[i], y[i], 0.05)
    for i, f in enumerate(singles):
        d = bank.states[i] - f.state
        d[2] = math.remainder(d[2], 2 * math.pi)
        np.testing.assert_allclose(d, 0.0, atol=1e-9)
        np.testing.assert_allclose(bank.estimate(i).cov, f.estimate().cov, atol=1e-12)
    assert len(bank.estimates()) == n


# --------------------------------------------------------------------------- control input


def _at(x: float, y: float, yaw: float, params: PoseFilterParams) -> PoseFilter:
    """A filter at rest at (x, y, yaw): position σ 0.1 m, yaw σ 0.01, ω σ 0.02."""
    f = PoseFilter(params)
    f.update_gps(x, y, 0.1)
    f.update_imu(yaw, 0.0, 0.01, 0.02)
    return f


def test_predict_with_a_command_by_hand() -> None:
    """x⁻ = F x + B u, P⁻ = F P Fᵀ + Q with τ = 0.1/ln 2 s and dt = 0.1 s, so a = e^(−dt/τ) = ½
    and b = τ(1 − a) = 0.05/ln 2: facing +y (yaw π/2), a body command of 0.6 m/s forward is
    u = (0, 0.6) in the field frame; the velocity goes halfway to it, v⁻ = a·0 + ½·0.6 = 0.3,
    and y⁻ = 2 + b·0 + (dt − b)·0.6."""
    tau, dt = 0.1 / math.log(2.0), 0.1
    p = PoseFilterParams(command_lag_s=tau, cmd_accel_sigma_mps2=0.5)
    f = _at(1.0, 2.0, math.pi / 2, p)
    f.predict(dt, (0.6, 0.0, 0.0))
    b = 0.05 / math.log(2.0)
    x, y, yaw, vx, vy, w = f.state
    assert vy == pytest.approx(0.3, abs=1e-12)
    assert vx == pytest.approx(0.0, abs=1e-12)
    assert y == pytest.approx(2.0 + (dt - b) * 0.6, abs=1e-12)  # 2.0167...
    assert y == pytest.approx(2.016719, abs=1e-6)
    assert x == pytest.approx(1.0, abs=1e-12)
    assert (yaw, w) == pytest.approx((math.pi / 2, 0.0), abs=1e-12)
    cov = f.estimate().cov
    # P⁻_xx = P_xx + b²·P_vxvx + σ²·dt⁴/4 (0.5 m/s initial speed σ)
    assert cov[0, 0] == pytest.approx(0.1**2 + b**2 * 0.5**2 + 0.5**2 * dt**4 / 4, abs=1e-15)
    # the velocity's variance shrinks by a² (the command pulls it) and gains σ²·dt²
    f2 = _at(1.0, 2.0, math.pi / 2, p)
    f2.predict(dt, (0.6, 0.0, 0.0))
    kf = f2._bank._kf
    assert kf.P[4, 4] == pytest.approx(0.25 * 0.5**2 + 0.5**2 * dt**2, abs=1e-15)
    assert kf.P[1, 4] == pytest.approx(b * 0.5 * 0.5**2 + 0.5**2 * dt**3 / 2, abs=1e-15)


def test_the_command_is_rotated_at_the_mid_step_yaw() -> None:
    """While turning at ω, the body command is rotated by ψ + ω·dt/2."""
    p = PoseFilterParams(command_lag_s=1e-6)  # a ≈ 0: the velocity becomes the command
    f = PoseFilter(p)
    f.update_gps(0.0, 0.0, 0.1)
    f.update_imu(0.3, 1.0, 0.01, 0.02)
    f.predict(0.2, (0.5, 0.0, 1.0))
    _, _, yaw, vx, vy, w = f.state
    psi = 0.3 + 0.5 * 0.2 * 1.0
    assert (vx, vy) == pytest.approx((0.5 * math.cos(psi), 0.5 * math.sin(psi)), abs=1e-9)
    assert w == pytest.approx(1.0, abs=1e-9)
    assert yaw == pytest.approx(0.3 + 0.2 * 1.0, abs=1e-6)


def test_no_command_and_switched_off_are_constant_velocity() -> None:
    """``predict(dt)`` and ``use_command=False`` give the constant-velocity model, bit for bit;
    before the filter is initialised the command is not used either."""
    rng = np.random.default_rng(3)
    fs = [PoseFilter(), PoseFilter(), PoseFilter(PoseFilterParams(use_command=False))]
    for k in range(40):
        if k:
            fs[0].predict(0.05)
            fs[1].predict(0.05, (0.3, -0.2, 0.5))
            fs[2].predict(0.05, (0.3, -0.2, 0.5))
        z = rng.normal(size=4) * 0.05 + np.array([1.0, 2.0, 0.3, 0.1])
        for f in fs:
            f.update_gps_imu(z[0], z[1], 0.05, z[2], z[3], 0.01, 0.02)
    np.testing.assert_array_equal(fs[2].state, fs[0].state)
    assert not np.array_equal(fs[1].state, fs[0].state)
    g = PoseFilter()
    g.predict(0.1, (0.6, 0.0, 0.0))  # not initialised: ages the covariance only
    np.testing.assert_array_equal(g.state, np.zeros(6))


def test_a_long_lag_tends_to_constant_velocity() -> None:
    """τ → ∞: a → 1, b → dt, B → 0 — the command no longer matters."""
    f = _at(0.0, 0.0, 0.0, PoseFilterParams(command_lag_s=1e9))
    g = _at(0.0, 0.0, 0.0, PoseFilterParams())
    for h in (f, g):
        h.update_gps(0.1, 0.0, 0.1)  # some velocity in the state
    f.predict(0.1, (0.6, 0.3, 1.0))
    g.predict(0.1)
    np.testing.assert_allclose(f.state, g.state, atol=1e-8)


def test_bad_commands_and_params_are_rejected() -> None:
    bank = PoseFilterBank(3)
    bank.update_gps_imu(np.zeros(3), np.zeros(3), 0.05, np.zeros(3), np.zeros(3), 0.01, 0.02)
    with pytest.raises(ValueError, match="cmd_body"):
        bank.predict(0.05, np.zeros((4, 3)))
    with pytest.raises(ValueError, match="cmd_body"):
        bank.predict(0.05, np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="command_lag_s"):
        PoseFilterParams(command_lag_s=0.0)


def _reversal_error(seed: int, params: PoseFilterParams) -> tuple[float, float]:
    """A robot shuttling sideways at 0.5 m/s, reversing every second: the position error (mean,
    max) of the simulator's Kalman pose over the 0.5 s after each reversal."""
    sc = Scenario(
        name="t",
        field=FieldSpec(0.0, 0.0, 6.0, 4.0),
        robots=(RobotSpec("a", (3.0, 2.0, 0.0)),),
        sensors=SensorSpec(),  # GPS σ 0.05 m at 10 Hz, IMU on, Kalman pose
    )
    w = World(sc, seed=seed, filter_params=params)
    legs = [tuple(w.kiwi.inverse(0.0, v, 0.0)) for v in (0.5, -0.5)]
    errs = []
    for k in range(240):
        obs = w.step({"a": legs[(k // 20) % 2]})["a"]
        t = w.truth()["a"]
        if k >= 40 and (k + 1) % 20 < 10:  # the first 0.5 s of each leg, after the first two
            errs.append(math.hypot(obs.pose.x_m - t.x_m, obs.pose.y_m - t.y_m))
    return float(np.mean(errs)), float(np.max(errs))


@pytest.mark.parametrize("seed", [0, 1])
def test_the_command_shortens_the_lag_after_a_sideways_reversal(seed: int) -> None:
    with_cmd = _reversal_error(seed, PoseFilterParams())
    without = _reversal_error(seed, PoseFilterParams(use_command=False))
    assert without[0] > 0.06  # the constant-velocity pose trails each reversal
    assert with_cmd[0] < 0.5 * without[0]
    assert with_cmd[1] < without[1]


def test_a_gps_dropout_falls_back_to_constant_velocity() -> None:
    """Past ``command_max_fix_age_s`` without a fix the filter predicts as without commands, so
    its position σ passes the safety layer's 0.5 m within seconds; a fix brings the command back."""
    p = PoseFilterParams(command_max_fix_age_s=1.0)
    f = _at(0.0, 0.0, 0.0, p)
    for k in range(1, 41):  # 2 s at 0.5 m/s with 10 Hz fixes
        f.predict(0.05, (0.5, 0.0, 0.0))
        f.update_imu(0.0, 0.0)
        if k % 2 == 0:
            f.update_gps(0.025 * k, 0.0, 0.05)
    sigma = []
    for _ in range(100):  # then 5 s without
        f.predict(0.05, (0.5, 0.0, 0.0))
        f.update_imu(0.0, 0.0)
        sigma.append(math.sqrt(f.estimate().cov[0, 0]))
    assert sigma[19] < 0.1  # the first second: dead reckoning on the command
    assert sigma[-1] > 0.5  # then constant velocity: σ grows
    g = PoseFilter(PoseFilterParams(use_command=False))  # the same, never with commands
    g._bank._kf.x = f._bank._kf.x.copy()
    g._bank._kf.P = f._bank._kf.P.copy()
    g._bank._has_pos = g._bank._has_yaw = True
    f.predict(0.05, (0.5, 0.0, 0.0))
    g.predict(0.05)
    np.testing.assert_array_equal(f.state, g.state)
    f.update_gps(2.5, 0.0, 0.05)
    f.predict(0.05, (0.5, 0.0, 0.0))
    g.update_gps(2.5, 0.0, 0.05)
    g.predict(0.05)
    assert not np.array_equal(f.state, g.state)  # a fix: the command is used again
