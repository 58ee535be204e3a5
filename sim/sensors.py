"""Sensor models: IR range rays (vectorised over all robots), GPS fixes, IMU yaw.

IR: sensor i of a robot sits on the robot's edge at body angle i·40° and measures
along that bearing.  The rays are cast with numpy against the same primitives pymunk collides
(capsule walls and segments, circles, polygon edges, every other robot's disc), all rays of all
robots in one batch; ``tests/sim/test_sensors.py`` checks them against pymunk's
``segment_query_first``.  A ray that starts inside something reads 0 (then the d_min floor).

Noise (``IrNoise``, off when disabled or in paper mode): each reading is the minimum over
``cone_rays`` rays spread over ±``cone_half_angle_rad``; Gaussian noise σ = σ₀ + k·d²; a reading
beyond d_max is ``inf``; closer than d_min reads d_min; a dropout (probability ``dropout_prob``)
reads ``inf``.  Updates come at ``rate_hz``: a tick is "fresh" when a sample time n / rate falls
in it, and the sample is taken from the state at the end of that tick (the readings are then
held until the next fresh tick); without noise, every tick is fresh.  Each robot draws its noise
from its own generator, a fixed number of draws per sample, so its noise does not depend on the
scene or on the other robots.

GPS: a fix at ``rate_hz`` (same freshness rule), Gaussian per axis with ``sigma_m``; exact with a
reported σ of 1 mm when disabled or in paper mode.  IMU: yaw (wrapped) and yaw rate every tick
with Gaussian noise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pfoa.equations import wrap_angle
from pfoa.robot import RobotParams
from sim.bodies import RayGeometry
from sim.scenario import GpsNoise, ImuNoise, IrNoise

__all__ = [
    "GpsFix",
    "GpsModel",
    "ImuModel",
    "ImuReading",
    "IrModel",
    "RayCaster",
    "rate_sample_index",
    "wrap_angle",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

# the capsules' bounding boxes are grown by this much more than their radius (RayCaster)
_BOX_MARGIN_M = 1e-6


def rate_sample_index(time_s: float, rate_hz: float) -> int:
    """Index of the latest sample of a ``rate_hz`` sensor at ``time_s`` (sample n at n / rate)."""
    return math.floor(time_s * rate_hz + 1e-9)


@dataclass(frozen=True, slots=True)
class GpsFix:
    x_m: float
    y_m: float
    sigma_m: float


@dataclass(frozen=True, slots=True)
class ImuReading:
    yaw_rad: float
    yaw_rate_radps: float


class RayCaster:
    """First hit of many rays against the static scene and the robot discs, in one numpy batch.

    The cost is numpy's per-call overhead on small arrays, so :meth:`cast` does each step once
    and skips what cannot change its answer (see there); ``tests/sim/test_sensors.py`` pins it,
    to the bit, to the plain form that computes every part.
    """

    __slots__ = (
        "_cap_a",
        "_cap_box",
        "_cap_e",
        "_cap_ee",
        "_cap_r2",
        "_circ",
        "_circ_cc",
        "_seg_a",
        "_seg_a_rot",
        "_seg_axe",
        "_seg_e",
        "_seg_e_perp",
    )

    def __init__(self, geometry: RayGeometry) -> None:
        segs = geometry.segments
        self._seg_a: FloatArray = segs[:, 0:2].copy()
        self._seg_e: FloatArray = segs[:, 2:4] - segs[:, 0:2]
        e = self._seg_e
        a = self._seg_a
        self._seg_e_perp: FloatArray = np.stack([e[:, 1], -e[:, 0]], axis=1)
        self._seg_axe: FloatArray = a[:, 0] * e[:, 1] - a[:, 1] * e[:, 0]  # a×e
        self._seg_a_rot: FloatArray = np.stack([-a[:, 1], a[:, 0]], axis=1)  # d@this.T = a×d
        self._circ: FloatArray = geometry.circles.copy()
        c, r = self._circ[:, 0:2], self._circ[:, 2]
        self._circ_cc: FloatArray = np.einsum("ij,ij->i", c, c) - r * r  # |c|² − r², static
        caps = geometry.capsules
        self._cap_a: FloatArray = caps[:, 0:2].copy()
        self._cap_e: FloatArray = caps[:, 2:4] - caps[:, 0:2]
        ee = np.einsum("ij,ij->i", self._cap_e, self._cap_e)
        self._cap_ee: FloatArray = np.where(ee > 0.0, ee, 1.0)
        self._cap_r2: FloatArray = caps[:, 4] ** 2
        # each capsule's bounding box grown by its radius and _BOX_MARGIN_M: (xmin, ymin,
        # xmax, ymax) rows as Python floats, for the "ray starts inside" pre-check
        grow = caps[:, 4] + _BOX_MARGIN_M
        lo = np.minimum(caps[:, 0:2], caps[:, 2:4]) - grow[:, None]
        hi = np.maximum(caps[:, 0:2], caps[:, 2:4]) + grow[:, None]
        self._cap_box: list[tuple[float, float, float, float]] = [
            (x0, y0, x1, y1) for (x0, y0), (x1, y1) in zip(lo.tolist(), hi.tolist(), strict=True)
        ]

    @staticmethod
    def _circles(
        o: FloatArray, d: FloatArray, od: FloatArray, oo: FloatArray, c: FloatArray, cc0: FloatArray
    ) -> FloatArray:
        """(K, M) distance along each ray to each circle (0 when starting inside, inf on miss).

        With p = o − c: b = p·d = o·d − c·d and |p|² − r² = |o|² − 2 o·c + |c|² − r², both as
        matrix products (the rays' ``od`` = o·d and ``oo`` = |o|² are passed in, and the
        circles' ``cc0`` = |c|² − r²).
        """
        b = od[:, None] - d @ c.T
        cc = (oo[:, None] + cc0[None, :]) - 2.0 * (o @ c.T)
        disc = b * b - cc
        # from outside (cc > 0) a hit needs disc ≥ 0 and b ≤ 0 (moving towards the centre)
        hit = (disc >= 0.0) & (b <= 0.0)
        out: FloatArray = np.where(hit, -b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
        inside = cc < 0.0
        if inside.any():
            out[inside] = 0.0
        return out

    def _may_start_inside_capsule(self, o: FloatArray) -> bool:
        """Whether some origin lies in some capsule's grown bounding box (else none lies in a
        capsule: a point inside a capsule is within its radius of the capsule's segment, so
        inside the box; the margin covers the rounding of the exact test)."""
        if not self._cap_box:
            return False
        (x_lo, y_lo), (x_hi, y_hi) = o.min(axis=0).tolist(), o.max(axis=0).tolist()
        return any(
            x_lo <= bx1 and x_hi >= bx0 and y_lo <= by1 and y_hi >= by0
            for bx0, by0, bx1, by1 in self._cap_box
        )

    def cast(
        self,
        origins: FloatArray,
        directions: FloatArray,
        max_range_m: float,
        robot_xy: FloatArray | None = None,
        robot_radius_m: float = 0.0,
        owner: IntArray | None = None,
    ) -> FloatArray:
        """Distance along each ray (K,) to its first hit, ``inf`` beyond ``max_range_m``.

        ``origins``, ``directions`` (K, 2), unit directions; ``robot_xy`` (N, 2) robot centres,
        ``owner`` (K,) the index of the robot casting each ray (its own disc is skipped).

        Each part's hits are the same numpy operations on the same arrays as ever; what is
        skipped cannot change the minimum: the first part's minimum is taken as it is (the
        minimum with ``inf``), the capsule test only where an origin is in a capsule's grown
        bounding box, and the robot discs when the only robot is every ray's owner.
        """
        k = origins.shape[0]
        o, d = origins, directions
        best: FloatArray | None = None
        if self._seg_a.shape[0]:
            # ray o + t·d, segment a + u·e: t = (a − o)×e / (d×e), u = (a − o)×d / (d×e)
            e_perp = self._seg_e_perp  # rows (e_y, −e_x): v×e = v @ e_perp.T
            denom = d @ e_perp.T
            t_num = self._seg_axe[None, :] - o @ e_perp.T
            o_x_d = o[:, 0] * d[:, 1] - o[:, 1] * d[:, 0]
            u_num = d @ self._seg_a_rot.T - o_x_d[:, None]  # a×d − o×d
            ok = np.abs(denom) > 1e-12
            # (where not ok, any finite inverse: those entries are no hit)
            inv = 1.0 / np.where(ok, denom, 1.0)
            t = t_num * inv
            u = u_num * inv
            hit = ok & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
            best = np.where(hit, t, np.inf).min(axis=1)
        circ = self._circ
        lone = robot_xy is not None and robot_xy.shape[0] == 1 and owner is not None
        robots = robot_xy is not None and robot_xy.shape[0] > 0 and not lone
        if circ.shape[0] or robots:
            od = np.einsum("ij,ij->i", o, d)
            oo = np.einsum("ij,ij->i", o, o)
        if circ.shape[0]:
            m = self._circles(o, d, od, oo, circ[:, 0:2], self._circ_cc).min(axis=1)
            best = m if best is None else np.minimum(best, m)
        if best is None:
            best = np.full(k, np.inf)
        if self._cap_a.shape[0] and self._may_start_inside_capsule(o):
            # a ray starting inside a capsule (robot pressed into a wall) reads 0
            po = o[:, None, :] - self._cap_a[None, :, :]
            u = np.clip(np.einsum("kmj,mj->km", po, self._cap_e) / self._cap_ee, 0.0, 1.0)
            q = po - u[..., None] * self._cap_e[None, :, :]
            inside = (q[..., 0] ** 2 + q[..., 1] ** 2 < self._cap_r2[None, :]).any(axis=1)
            best = np.where(inside, 0.0, best)
        if robots:
            assert robot_xy is not None
            r = np.full(robot_xy.shape[0], robot_radius_m)
            cc0 = np.einsum("ij,ij->i", robot_xy, robot_xy) - r * r
            t = self._circles(o, d, od, oo, robot_xy, cc0)
            if owner is not None:
                t[np.arange(k), owner] = np.inf
            best = np.minimum(best, t.min(axis=1))
        out: FloatArray = np.where(best <= max_range_m, best, np.inf)
        return out


class IrModel:
    """Builds the IR rays of every robot and turns true ranges into readings."""

    __slots__ = ("_cone", "_n_ir", "_noisy", "_owner", "_sensor_angles", "noise", "robot")

    def __init__(self, robot: RobotParams, noise: IrNoise, noisy: bool) -> None:
        self.robot = robot
        self.noise = noise
        self._noisy = noisy
        self._n_ir = robot.n_ir
        self._sensor_angles: FloatArray = np.asarray(robot.ir_angles_rad, dtype=np.float64)
        self._owner: dict[int, IntArray] = {}  # number of robots -> each ray's owner (read-only)
        if noisy and noise.cone_rays > 1:
            self._cone: FloatArray = np.linspace(
                -noise.cone_half_angle_rad, noise.cone_half_angle_rad, noise.cone_rays
            )
        else:
            self._cone = np.zeros(1)

    @property
    def noisy(self) -> bool:
        return self._noisy

    def fresh(self, time_s: float, prev_time_s: float | None) -> bool:
        """Whether a new IR sample falls in (prev_time_s, time_s] (always at reset)."""
        if prev_time_s is None or not self._noisy:
            return True
        rate = self.noise.rate_hz
        return rate_sample_index(time_s, rate) > rate_sample_index(prev_time_s, rate)

    def rays(self, xy: FloatArray, yaw: FloatArray) -> tuple[FloatArray, FloatArray, IntArray]:
        """Origins, directions (N·n_ir·cone, 2) and owner index of every robot's IR rays."""
        n = xy.shape[0]
        bearing = yaw[:, None] + self._sensor_angles[None, :]  # (N, 9)
        cos_b, sin_b = np.cos(bearing), np.sin(bearing)
        ox = xy[:, 0:1] + self.robot.radius_m * cos_b
        oy = xy[:, 1:2] + self.robot.radius_m * sin_b
        c = self._cone.shape[0]
        owner = self._owner.get(n)
        if owner is None:
            owner = np.repeat(np.arange(n), self._n_ir * c)
            owner.setflags(write=False)
            self._owner[n] = owner
        if c == 1 and not (bearing == 0.0).any():
            # one ray per sensor along its bearing (bearing + 0.0 is the bearing itself unless
            # it is −0.0, hence the check): its direction is (cos, sin) of the bearing
            origins = np.stack([ox, oy], axis=-1)
            dirs = np.stack([cos_b, sin_b], axis=-1)
            return origins.reshape(-1, 2), dirs.reshape(-1, 2), owner
        ang = bearing[:, :, None] + self._cone[None, None, :]  # (N, 9, c)
        origins = np.empty((n, self._n_ir, c, 2))
        origins[..., 0] = ox[:, :, None]
        origins[..., 1] = oy[:, :, None]
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        return origins.reshape(-1, 2), dirs.reshape(-1, 2), owner

    def true_ranges(self, hits: FloatArray, n_robots: int) -> FloatArray:
        """(N, 9): cone minimum of the cast distances."""
        c = self._cone.shape[0]
        if c == 1:  # the minimum of one value is that value
            return hits.reshape(n_robots, self._n_ir)
        out: FloatArray = hits.reshape(n_robots, self._n_ir, c).min(axis=2)
        return out

    def readings(
        self, true_m: FloatArray, rngs: Sequence[np.random.Generator] | None
    ) -> FloatArray:
        """(N, 9) readings from (N, 9) true ranges; ``rngs[i]`` draws robot i's noise.

        Each robot draws 9 normals then 9 uniforms per sample, whatever its ranges, so its
        stream does not depend on the scene.
        """
        d_min, d_max = self.robot.ir_min_range_m, self.robot.ir_max_range_m
        d = true_m
        if self._noisy and rngs is not None:
            nz = self.noise
            n = true_m.shape[0]
            gauss = np.empty((n, self._n_ir))
            unif = np.empty((n, self._n_ir))
            for i, rng in enumerate(rngs):
                gauss[i] = rng.standard_normal(self._n_ir)
                unif[i] = rng.random(self._n_ir)
            finite = np.isfinite(d)
            dd = np.where(finite, d, 0.0)
            d = np.where(finite, dd + (nz.sigma0_m + nz.sigma_k_per_m * dd * dd) * gauss, np.inf)
            d = np.where(unif < nz.dropout_prob, np.inf, d)
        d = np.where(d > d_max, np.inf, d)
        out: FloatArray = np.where(d < d_min, d_min, d)
        return out

    def reading(self, true_m: FloatArray, rng: np.random.Generator | None) -> FloatArray:
        """One robot's readings (see ``readings``)."""
        out: FloatArray = self.readings(
            true_m.reshape(1, -1), None if rng is None else [rng]
        ).reshape(-1)
        return out


class GpsModel:
    """Position fixes at ``rate_hz`` with Gaussian σ (exact with σ = 1 mm when disabled)."""

    __slots__ = ("_enabled", "noise")

    def __init__(self, noise: GpsNoise, enabled: bool) -> None:
        self.noise = noise
        self._enabled = enabled and noise.enabled

    def fresh(self, time_s: float, prev_time_s: float | None) -> bool:
        if prev_time_s is None:
            return True
        rate = self.noise.rate_hz
        return rate_sample_index(time_s, rate) > rate_sample_index(prev_time_s, rate)

    @property
    def sigma_m(self) -> float:
        """σ reported with each fix (1 mm when the noise is off)."""
        return self.noise.sigma_m if self._enabled else 1e-3

    def fixes(self, xy: FloatArray, rngs: Sequence[np.random.Generator]) -> FloatArray:
        """(N, 2) fixes for (N, 2) true positions; each robot draws 2 normals per fix."""
        if not self._enabled:
            return xy.copy()
        noise = np.array([rng.standard_normal(2) for rng in rngs]).reshape(-1, 2)
        out: FloatArray = xy + self.noise.sigma_m * noise
        return out

    def fix(self, x_m: float, y_m: float, rng: np.random.Generator) -> GpsFix:
        if not self._enabled:
            return GpsFix(x_m, y_m, 1e-3)
        s = self.noise.sigma_m
        nx, ny = rng.standard_normal(2)
        return GpsFix(x_m + s * float(nx), y_m + s * float(ny), s)


class ImuModel:
    """Yaw (wrapped) and yaw rate with Gaussian noise, every control tick."""

    __slots__ = ("_enabled", "noise")

    def __init__(self, noise: ImuNoise, enabled: bool) -> None:
        self.noise = noise
        self._enabled = enabled and noise.enabled

    @property
    def yaw_sigma_rad(self) -> float:
        return self.noise.yaw_sigma_rad if self._enabled else 1e-3

    @property
    def yaw_rate_sigma_radps(self) -> float:
        return self.noise.yaw_rate_sigma_radps if self._enabled else 1e-3

    def readings(
        self, yaw_rad: FloatArray, omega_radps: FloatArray, rngs: Sequence[np.random.Generator]
    ) -> tuple[FloatArray, FloatArray]:
        """(yaw wrapped to [−π, π), yaw rate) arrays; each robot draws 2 normals per reading."""
        if self._enabled:
            noise = np.array([rng.standard_normal(2) for rng in rngs]).reshape(-1, 2)
            yaw_rad = yaw_rad + self.noise.yaw_sigma_rad * noise[:, 0]
            omega_radps = omega_radps + self.noise.yaw_rate_sigma_radps * noise[:, 1]
        yaw: FloatArray = np.remainder(yaw_rad + np.pi, 2.0 * np.pi) - np.pi
        return yaw, np.asarray(omega_radps, dtype=np.float64).copy()

    def reading(self, yaw_rad: float, omega_radps: float, rng: np.random.Generator) -> ImuReading:
        if not self._enabled:
            return ImuReading(wrap_angle(yaw_rad), omega_radps)
        n0, n1 = rng.standard_normal(2)
        return ImuReading(
            wrap_angle(yaw_rad + self.noise.yaw_sigma_rad * float(n0)),
            omega_radps + self.noise.yaw_rate_sigma_radps * float(n1),
        )
