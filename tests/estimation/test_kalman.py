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


def test_filter_bank_equals_separate_filters() -> None:
    n = 5
    rng = np.random.default_rng(9)
    bank = PoseFilterBank(n)
    singles = [PoseFilter() for _ in range(n)]
    for k in range(60):
        if k:
            bank.predict(0.05)
            for f in singles:
                f.predict(0.05)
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
