"""Pose filter: a Kalman filter (filterpy ``KalmanFilter``) over GPS and IMU, driven by the
commanded velocity.

State ``x = [x, y, yaw, vx, vy, omega]`` (field frame, SI).  Measurements: GPS (x, y) with its σ,
IMU (yaw, yaw rate); the yaw innovation is wrapped to (−π, π] and the yaw state kept there.

**Predict step with the command as control input.**  The drive follows its wheel command with
a lag: the wheels ramp toward it at a bounded acceleration (modelled by
:class:`estimation.DriveRamp`, whose forward kinematics give the commanded body velocity over the
step), and what that model leaves out — traction, a drive that differs from it — is a short
residual lag.  So the velocity states are pulled toward the commanded velocity
``u = [u_x, u_y, u_ω]`` — the body velocity the caller gives, rotated into the field frame with
the yaw at mid-step, ``ψ_m = yaw + ω·dt/2`` — as a first-order lag of time constant τ
(``command_lag_s``)::

    v̇ = (u − v)/τ + w,        ṗ = v                    (p = x, y, yaw;  v = vx, vy, ω)

held constant over the step (zero-order hold), with a = e^(−dt/τ) and b = τ(1 − a)::

    x⁻ = F x + B u,   P⁻ = F P Fᵀ + Q

        ⎡ I   b·I ⎤        ⎡ (dt − b)·I ⎤
    F = ⎢         ⎥,   B = ⎢            ⎥          (I: 3×3, one row per axis)
        ⎣ 0   a·I ⎦        ⎣ (1 − a)·I  ⎦

i.e. p⁻ = p + b·v + (dt − b)·u and v⁻ = a·v + (1 − a)·u, the exact solution of the lag over dt.
Q is piecewise-constant white acceleration per axis, G = [dt²/2, dt]ᵀ, Q = σ² G Gᵀ, with the
σ's of the commanded model (``cmd_accel_sigma_mps2``, ``cmd_ang_accel_sigma_radps2``): what the
model does not explain — wheel slip, pushes and contacts, a ramp that differs from the model.
τ → ∞ gives a = 1, b = dt, B = 0: the constant-velocity model.

**Without a command** (``predict(dt)``: none received yet, or the last one too old to trust),
and through a GPS dropout once the last fix is older than ``command_max_fix_age_s``, the
filter predicts with the constant-velocity model and the white-acceleration σ's
``accel_sigma_mps2``, ``ang_accel_sigma_radps2``::

    F = ⎡ I  dt·I ⎤,   B u = 0
        ⎣ 0    I  ⎦

The dropout rule: the commanded model's small process noise says what the drive does between
fixes, not how far dead reckoning drifts over many seconds (slip, a blocked robot, a drive unlike
its model), so without fixes its position σ would barely grow and the safety layer's
pose-uncertain stop would never come.  The constant-velocity model's σ grows as before.

Used by the simulator for every robot and stand-alone by the "localize" service for real robots::

    f = PoseFilter()
    f.predict(dt_s, cmd)       # before each measurement batch; cmd = body (vx, vy, ω) or None
    f.update_gps(x, y, sigma)  # when a fix arrives
    f.update_imu(yaw, yaw_rate)
    est = f.estimate()         # PoseEstimate(x_m, y_m, yaw_rad, vx_mps, vy_mps, cov 3×3)

The first GPS fix initialises the position, the first IMU reading the yaw (velocities start at
zero); ``predict`` before that only ages the covariance.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt
from filterpy.kalman import KalmanFilter

__all__ = ["PoseEstimate", "PoseFilter", "PoseFilterBank", "PoseFilterParams"]

FloatArray = npt.NDArray[np.float64]

_IX, _IY, _IYAW, _IVX, _IVY, _IW = range(6)


def _check_dt(dt_s: float) -> None:
    if not (math.isfinite(dt_s) and dt_s >= 0.0):
        raise ValueError(f"dt_s must be finite and >= 0, got {dt_s!r}")


@dataclass(frozen=True, slots=True)
class PoseFilterParams:
    accel_sigma_mps2: float = 1.0  # white acceleration noise (linear)
    ang_accel_sigma_radps2: float = 6.0  # white acceleration noise (angular)
    init_speed_sigma_mps: float = 0.5
    init_omega_sigma_radps: float = 1.0
    default_yaw_sigma_rad: float = 0.01
    default_yaw_rate_sigma_radps: float = 0.01
    # the commanded-velocity model (predict with a command): the velocity's residual lag
    # behind the commanded (ramped) velocity, and the white acceleration it does not explain
    command_lag_s: float = 0.02
    cmd_accel_sigma_mps2: float = 1.0
    cmd_ang_accel_sigma_radps2: float = 6.0
    use_command: bool = True  # False: every predict is constant-velocity (commands ignored)
    # the command is used only while the last GPS fix is at most this old (module docstring)
    command_max_fix_age_s: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.command_lag_s) and self.command_lag_s > 0.0):
            raise ValueError(f"command_lag_s must be finite and > 0, got {self.command_lag_s!r}")

    def replace(self, **changes: Any) -> PoseFilterParams:
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class PoseEstimate:
    """A pose with field-frame velocity and the 3×3 covariance over (x, y, yaw)."""

    x_m: float
    y_m: float
    yaw_rad: float
    vx_mps: float
    vy_mps: float
    cov: FloatArray = field(default_factory=lambda: np.zeros((3, 3)))

    def cov_list(self) -> list[float]:
        """Row-major 9 floats, as in the ``pose`` message."""
        return [float(v) for v in np.asarray(self.cov).reshape(9)]


def _white_accel_q(dt: float, sigma_a: float, sigma_alpha: float) -> FloatArray:
    """Piecewise-constant white acceleration per axis: Q = σ² G Gᵀ, G = [dt²/2, dt]ᵀ."""
    block = np.array([[dt**4 / 4.0, dt**3 / 2.0], [dt**3 / 2.0, dt**2]])
    Q = np.zeros((6, 6))
    pairs = ((_IX, _IVX), (_IY, _IVY), (_IYAW, _IW))
    for (i, j), s in zip(pairs, (sigma_a, sigma_a, sigma_alpha), strict=True):
        Q[np.ix_([i, j], [i, j])] = s**2 * block
    return Q


def _cv_matrices(dt: float, p: PoseFilterParams) -> tuple[FloatArray, FloatArray]:
    """Constant-velocity F (p⁻ = p + dt·v, v⁻ = v) and its Q for step ``dt``."""
    F = np.eye(6)
    F[_IX, _IVX] = F[_IY, _IVY] = F[_IYAW, _IW] = dt
    return F, _white_accel_q(dt, p.accel_sigma_mps2, p.ang_accel_sigma_radps2)


def _cmd_matrices(dt: float, p: PoseFilterParams) -> tuple[FloatArray, FloatArray, FloatArray]:
    """F, B and Q of the commanded-velocity model for step ``dt`` (module docstring)::

    a = e^(−dt/τ),  b = τ(1 − a);   p⁻ = p + b·v + (dt − b)·u,   v⁻ = a·v + (1 − a)·u
    """
    a = math.exp(-dt / p.command_lag_s)
    b = p.command_lag_s * (1.0 - a)
    F = np.eye(6)
    B = np.zeros((6, 3))
    for k, (i, j) in enumerate(((_IX, _IVX), (_IY, _IVY), (_IYAW, _IW))):
        F[i, j] = b
        F[j, j] = a
        B[i, k] = dt - b
        B[j, k] = 1.0 - a
    return F, B, _white_accel_q(dt, p.cmd_accel_sigma_mps2, p.cmd_ang_accel_sigma_radps2)


def _initial_cov(p: PoseFilterParams) -> FloatArray:
    return np.diag(
        [1e6, 1e6, 1e2, p.init_speed_sigma_mps**2, p.init_speed_sigma_mps**2,
         p.init_omega_sigma_radps**2]
    )  # fmt: skip


_H_GPS: FloatArray = np.array([[1.0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0]])
_H_IMU: FloatArray = np.array([[0, 0, 1.0, 0, 0, 0], [0, 0, 0, 0, 0, 1.0]])
_H_BOTH: FloatArray = np.vstack([_H_GPS, _H_IMU])
for _h in (_H_GPS, _H_IMU, _H_BOTH):
    _h.setflags(write=False)  # module-level constants stay constant
del _h


_M = TypeVar("_M")


def _cached(cache: dict[float, _M], dt_s: float, make: Callable[[], _M]) -> _M:
    """The model matrices for step ``dt_s``, made once (a few distinct steps are kept)."""
    got = cache.get(dt_s)
    if got is None:
        got = make()
        if len(cache) < 16:
            cache[dt_s] = got
    return got


class PoseFilter:
    """One robot's constant-velocity Kalman filter (filterpy's ``KalmanFilter``): a
    :class:`PoseFilterBank` of one, with scalar measurements and default IMU σ's."""

    __slots__ = ("_bank",)

    def __init__(self, params: PoseFilterParams | None = None) -> None:
        self._bank = PoseFilterBank(1, params)

    @property
    def params(self) -> PoseFilterParams:
        return self._bank.params

    def reset(self) -> None:
        self._bank.reset()

    @property
    def initialized(self) -> bool:
        return self._bank.initialized

    def predict(self, dt_s: float, cmd_body: tuple[float, float, float] | None = None) -> None:
        """Advance ``dt_s``; ``cmd_body``: the commanded body velocity (vx, vy, ω) over the step
        (the forward kinematics of the wheel speeds last sent), or None (constant velocity)."""
        u = None if cmd_body is None else np.asarray(cmd_body, dtype=np.float64).reshape(1, 3)
        self._bank.predict(dt_s, u)

    def _imu_sigmas(
        self, yaw_sigma_rad: float | None, rate_sigma: float | None
    ) -> tuple[float, float]:
        p = self.params
        return (
            p.default_yaw_sigma_rad if yaw_sigma_rad is None else yaw_sigma_rad,
            p.default_yaw_rate_sigma_radps if rate_sigma is None else rate_sigma,
        )

    def update_gps(self, x_m: float, y_m: float, sigma_m: float) -> None:
        """Fuse a GPS fix (σ per axis, m); the first fix sets the position."""
        self._bank.update_gps(np.array([x_m]), np.array([y_m]), sigma_m)

    def update_imu(
        self,
        yaw_rad: float,
        yaw_rate_radps: float,
        yaw_sigma_rad: float | None = None,
        yaw_rate_sigma_radps: float | None = None,
    ) -> None:
        """Fuse IMU yaw and yaw rate; the first reading sets the yaw."""
        sy, sw = self._imu_sigmas(yaw_sigma_rad, yaw_rate_sigma_radps)
        self._bank.update_imu(np.array([yaw_rad]), np.array([yaw_rate_radps]), sy, sw)

    def update_gps_imu(
        self,
        x_m: float,
        y_m: float,
        sigma_m: float,
        yaw_rad: float,
        yaw_rate_radps: float,
        yaw_sigma_rad: float | None = None,
        yaw_rate_sigma_radps: float | None = None,
    ) -> None:
        """Both at once (one filter update; same result as the two in sequence)."""
        sy, sw = self._imu_sigmas(yaw_sigma_rad, yaw_rate_sigma_radps)
        self._bank.update_gps_imu(
            np.array([x_m]), np.array([y_m]), sigma_m, np.array([yaw_rad]),
            np.array([yaw_rate_radps]), sy, sw,
        )  # fmt: skip

    def estimate(self) -> PoseEstimate:
        return self._bank.estimate(0)

    @property
    def state(self) -> FloatArray:
        """A copy of the full state [x, y, yaw, vx, vy, omega]."""
        out: FloatArray = self._bank.states[0]
        return out


class PoseFilterBank:
    """N robots' ``PoseFilter`` in one filterpy ``KalmanFilter`` with a (6, N) state.

    When every robot gets the same measurement schedule with the same σ (as in the simulator:
    all start at reset, GPS at one rate, IMU every tick), the covariance and gain are the same
    for all robots; only the states differ.  filterpy's ``predict`` / ``update`` (with ``H``
    given) work column-wise on a (6, N) ``x``, so one call filters every robot, with results
    equal to N separate ``PoseFilter`` s (tested).  ``estimate(i)`` is robot i's pose.
    """

    __slots__ = (
        "_cmd_cache", "_cv_cache", "_has_pos", "_has_yaw", "_kf", "_since_fix_s", "n", "params",
    )  # fmt: skip

    def __init__(self, n: int, params: PoseFilterParams | None = None) -> None:
        self.params = params or PoseFilterParams()
        self.n = n
        self._kf = KalmanFilter(dim_x=6, dim_z=2)
        self._cv_cache: dict[float, tuple[FloatArray, FloatArray]] = {}
        self._cmd_cache: dict[float, tuple[FloatArray, FloatArray, FloatArray]] = {}
        self._has_pos = False
        self._has_yaw = False
        self._since_fix_s = 0.0
        self.reset()

    def reset(self) -> None:
        self._kf.x = np.zeros((6, self.n))
        self._kf.P = _initial_cov(self.params)
        self._has_pos = False
        self._has_yaw = False
        self._since_fix_s = 0.0

    @property
    def initialized(self) -> bool:
        return self._has_pos and self._has_yaw

    def predict(self, dt_s: float, cmd_body: FloatArray | None = None) -> None:
        """Advance every robot by ``dt_s``.  ``cmd_body`` (N, 3): each robot's commanded body
        velocity (vx, vy, ω) over the step — the control input u, rotated here into the field
        frame at the mid-step yaw; None, before the first GPS fix and IMU reading, or with
        ``params.use_command`` False: the constant-velocity model (module docstring)."""
        _check_dt(dt_s)
        if dt_s == 0.0:
            return
        self._since_fix_s += dt_s
        stale = self._since_fix_s > self.params.command_max_fix_age_s  # a GPS dropout
        if cmd_body is None or not self.params.use_command or not self.initialized or stale:
            F, Q = _cached(self._cv_cache, dt_s, lambda: _cv_matrices(dt_s, self.params))
            self._kf.predict(F=F, Q=Q)
        else:
            F, B, Q = _cached(self._cmd_cache, dt_s, lambda: _cmd_matrices(dt_s, self.params))
            self._kf.predict(u=self._field_command(cmd_body, dt_s), B=B, F=F, Q=Q)
        self._wrap_yaw()

    def _field_command(self, cmd_body: FloatArray, dt_s: float) -> FloatArray:
        """(3, N) u: body (vx, vy) rotated by ψ_m = yaw + ω·dt/2 into the field frame, and ω."""
        c = np.asarray(cmd_body, dtype=np.float64)
        if c.shape != (self.n, 3) or not np.isfinite(c).all():
            raise ValueError(f"cmd_body must be {self.n}×3 finite floats, got shape {c.shape}")
        x = self._kf.x
        psi = x[_IYAW] + 0.5 * dt_s * x[_IW]
        cos, sin = np.cos(psi), np.sin(psi)
        return np.vstack([cos * c[:, 0] - sin * c[:, 1], sin * c[:, 0] + cos * c[:, 1], c[:, 2]])

    def _wrap_yaw(self) -> None:
        yaw = self._kf.x[_IYAW]
        self._kf.x[_IYAW] = np.remainder(yaw + np.pi, 2.0 * np.pi) - np.pi

    def _yaw_z(self, yaw_rad: FloatArray) -> FloatArray:
        x_yaw = self._kf.x[_IYAW]
        out: FloatArray = x_yaw + (np.remainder(yaw_rad - x_yaw + np.pi, 2.0 * np.pi) - np.pi)
        return out

    def update_gps(self, x_m: FloatArray, y_m: FloatArray, sigma_m: float) -> None:
        self._since_fix_s = 0.0
        if not self._has_pos:
            self._kf.x[_IX], self._kf.x[_IY] = x_m, y_m
            self._kf.P[_IX, _IX] = self._kf.P[_IY, _IY] = sigma_m**2
            self._has_pos = True
            return
        r = sigma_m**2
        z = np.vstack([x_m, y_m])
        self._kf.update(z, R=np.diag([r, r]), H=_H_GPS)

    def update_imu(
        self, yaw_rad: FloatArray, yaw_rate_radps: FloatArray, yaw_sigma_rad: float,
        yaw_rate_sigma_radps: float,
    ) -> None:  # fmt: skip
        if not self._has_yaw:
            self._kf.x[_IYAW] = yaw_rad
            self._wrap_yaw()
            self._kf.x[_IW] = yaw_rate_radps
            self._kf.P[_IYAW, _IYAW] = yaw_sigma_rad**2
            self._kf.P[_IW, _IW] = yaw_rate_sigma_radps**2
            self._has_yaw = True
            return
        z = np.vstack([self._yaw_z(yaw_rad), yaw_rate_radps])
        R = np.diag([yaw_sigma_rad**2, yaw_rate_sigma_radps**2])
        self._kf.update(z, R=R, H=_H_IMU)
        self._wrap_yaw()

    def update_gps_imu(
        self, x_m: FloatArray, y_m: FloatArray, sigma_m: float, yaw_rad: FloatArray,
        yaw_rate_radps: FloatArray, yaw_sigma_rad: float, yaw_rate_sigma_radps: float,
    ) -> None:  # fmt: skip
        if not self.initialized:
            self.update_gps(x_m, y_m, sigma_m)
            self.update_imu(yaw_rad, yaw_rate_radps, yaw_sigma_rad, yaw_rate_sigma_radps)
            return
        self._since_fix_s = 0.0
        r = sigma_m**2
        z = np.vstack([x_m, y_m, self._yaw_z(yaw_rad), yaw_rate_radps])
        R = np.diag([r, r, yaw_sigma_rad**2, yaw_rate_sigma_radps**2])
        self._kf.update(z, R=R, H=_H_BOTH)
        self._wrap_yaw()

    @property
    def states(self) -> FloatArray:
        """(N, 6) copy: x, y, yaw, vx, vy, omega per robot."""
        out: FloatArray = self._kf.x.T.copy()
        return out

    @property
    def cov(self) -> FloatArray:
        """The shared 3×3 covariance over (x, y, yaw)."""
        out: FloatArray = self._kf.P[0:3, 0:3].copy()
        return out

    def estimates(self) -> list[PoseEstimate]:
        cov = self.cov
        return [
            PoseEstimate(x, y, yaw, vx, vy, cov.copy())
            for x, y, yaw, vx, vy, _ in self._kf.x.T.tolist()
        ]

    def estimate(self, i: int) -> PoseEstimate:
        x, y, yaw, vx, vy, _ = self._kf.x[:, i].tolist()
        return PoseEstimate(x, y, yaw, vx, vy, self.cov)
