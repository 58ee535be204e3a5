"""Pose filter: a constant-velocity Kalman filter (filterpy ``KalmanFilter``) over GPS and IMU.

State ``[x, y, yaw, vx, vy, omega]`` (field frame, SI).  Process noise: piecewise-constant white
acceleration (σ_a linear, σ_α angular) per axis.  Measurements: GPS (x, y) with its σ, IMU (yaw,
yaw rate); the yaw innovation is wrapped to (−π, π] and the yaw state kept there.

Used by the simulator for every robot and stand-alone by the "localize" service for real robots::

    f = PoseFilter()
    f.predict(dt_s)            # before each measurement batch
    f.update_gps(x, y, sigma)  # when a fix arrives
    f.update_imu(yaw, yaw_rate)
    est = f.estimate()         # PoseEstimate(x_m, y_m, yaw_rad, vx_mps, vy_mps, cov 3×3)

The first GPS fix initialises the position, the first IMU reading the yaw (velocities start at
zero); ``predict`` before that only ages the covariance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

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


def _cv_matrices(dt: float, p: PoseFilterParams) -> tuple[FloatArray, FloatArray]:
    """Constant-velocity F and piecewise-white-acceleration Q for step ``dt``."""
    F = np.eye(6)
    F[_IX, _IVX] = F[_IY, _IVY] = F[_IYAW, _IW] = dt
    qa = p.accel_sigma_mps2**2
    qw = p.ang_accel_sigma_radps2**2
    block = np.array([[dt**4 / 4.0, dt**3 / 2.0], [dt**3 / 2.0, dt**2]])
    Q = np.zeros((6, 6))
    for (i, j), q in (((_IX, _IVX), qa), ((_IY, _IVY), qa), ((_IYAW, _IW), qw)):
        Q[np.ix_([i, j], [i, j])] = q * block
    return F, Q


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

    def predict(self, dt_s: float) -> None:
        self._bank.predict(dt_s)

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

    __slots__ = ("_F_cache", "_has_pos", "_has_yaw", "_kf", "n", "params")

    def __init__(self, n: int, params: PoseFilterParams | None = None) -> None:
        self.params = params or PoseFilterParams()
        self.n = n
        self._kf = KalmanFilter(dim_x=6, dim_z=2)
        self._F_cache: dict[float, tuple[FloatArray, FloatArray]] = {}
        self._has_pos = False
        self._has_yaw = False
        self.reset()

    def reset(self) -> None:
        self._kf.x = np.zeros((6, self.n))
        self._kf.P = _initial_cov(self.params)
        self._has_pos = False
        self._has_yaw = False

    @property
    def initialized(self) -> bool:
        return self._has_pos and self._has_yaw

    def predict(self, dt_s: float) -> None:
        _check_dt(dt_s)
        if dt_s == 0.0:
            return
        cached = self._F_cache.get(dt_s)
        if cached is None:
            cached = _cv_matrices(dt_s, self.params)
            if len(self._F_cache) < 16:
                self._F_cache[dt_s] = cached
        F, Q = cached
        self._kf.predict(F=F, Q=Q)
        self._wrap_yaw()

    def _wrap_yaw(self) -> None:
        yaw = self._kf.x[_IYAW]
        self._kf.x[_IYAW] = np.remainder(yaw + np.pi, 2.0 * np.pi) - np.pi

    def _yaw_z(self, yaw_rad: FloatArray) -> FloatArray:
        x_yaw = self._kf.x[_IYAW]
        out: FloatArray = x_yaw + (np.remainder(yaw_rad - x_yaw + np.pi, 2.0 * np.pi) - np.pi)
        return out

    def update_gps(self, x_m: FloatArray, y_m: FloatArray, sigma_m: float) -> None:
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
