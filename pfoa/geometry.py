"""Plain 2-D geometry on numpy: a static obstacle map, ray casting and clearance.

Used by the kinematic sandbox, by planners that are handed a known map (hybrid A*), and by the
metrics.  Obstacles are line segments (the paper's "red lines") and circles; a polygon is its
boundary segments.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import numpy.typing as npt

from pfoa.robot import RobotParams

__all__ = ["StaticMap", "cast_rays", "has_arrived", "point_clearance", "ray_directions"]

FloatArray = npt.NDArray[np.float64]


def _as_segments(rows: Iterable[Sequence[float]]) -> FloatArray:
    arr = np.asarray(list(rows), dtype=np.float64)
    return arr.reshape(-1, 4)


def _as_circles(rows: Iterable[Sequence[float]]) -> FloatArray:
    arr = np.asarray(list(rows), dtype=np.float64)
    return arr.reshape(-1, 3)


@dataclass(frozen=True)
class StaticMap:
    """Static obstacles: ``segments`` (N, 4) as x1, y1, x2, y2 and ``circles`` (M, 3) as x, y, r.

    All in metres, field frame.  Segments are of zero thickness (a wall's thickness is the
    simulator's business; ray casting and clearance treat it as a line).
    """

    segments: FloatArray = field(default_factory=lambda: np.zeros((0, 4)))
    circles: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))

    @staticmethod
    def build(
        segments: Iterable[Sequence[float]] = (),
        circles: Iterable[Sequence[float]] = (),
        polygons: Iterable[Sequence[Sequence[float]]] = (),
    ) -> StaticMap:
        segs = [tuple(s) for s in segments]
        for poly in polygons:
            pts = [tuple(p) for p in poly]
            for a, b in zip(pts, pts[1:] + pts[:1], strict=True):
                segs.append((a[0], a[1], b[0], b[1]))
        return StaticMap(_as_segments(segs), _as_circles(circles))

    @staticmethod
    def box(x_min: float, y_min: float, x_max: float, y_max: float) -> list[tuple[float, ...]]:
        """The four walls of an axis-aligned rectangle, as segments."""
        return [
            (x_min, y_min, x_max, y_min),
            (x_max, y_min, x_max, y_max),
            (x_max, y_max, x_min, y_max),
            (x_min, y_max, x_min, y_min),
        ]

    def merged(self, other: StaticMap) -> StaticMap:
        return StaticMap(
            np.vstack([self.segments, other.segments]), np.vstack([self.circles, other.circles])
        )


@lru_cache(maxsize=64)
def _body_rays(robot: RobotParams) -> tuple[FloatArray, FloatArray]:
    ang = np.asarray(robot.ir_angles_rad, dtype=np.float64)
    return np.cos(ang), np.sin(ang)


def ray_directions(robot: RobotParams, yaw_rad: float) -> FloatArray:
    """(n_ir, 2) field-frame unit vectors of the IR rays of a robot at ``yaw_rad``.

    The body-frame directions (cos aᵢ, sin aᵢ), aᵢ = i·40° (section 2), rotated by the yaw:
    u = (c·cos aᵢ − s·sin aᵢ, s·cos aᵢ + c·sin aᵢ) with c, s = cos yaw, sin yaw.  The one copy;
    :class:`pfoa.Planner` forms the same products as a complex rotation.
    """
    ir_cos, ir_sin = _body_rays(robot)
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.stack((c * ir_cos - s * ir_sin, s * ir_cos + c * ir_sin), axis=1)


def has_arrived(x_m: float, y_m: float, goal: Sequence[float] | None, tolerance_m: float) -> bool:
    """The arrival test: the robot's centre within ``tolerance_m`` of the goal (None: never)."""
    if goal is None:
        return False
    return math.hypot(x_m - goal[0], y_m - goal[1]) <= tolerance_m


def cast_rays(
    origins: FloatArray, directions: FloatArray, max_range: float, world: StaticMap
) -> FloatArray:
    """Distance along each ray to the first obstacle, ``inf`` when none within ``max_range``.

    ``origins`` and ``directions`` are (K, 2); directions are unit vectors.
    """
    k = origins.shape[0]
    best = np.full(k, np.inf)
    segs = world.segments
    if segs.shape[0]:
        # ray o + t·d, segment a + u·(b − a); solve with 2-D cross products
        a = segs[:, 0:2][None, :, :]
        e = (segs[:, 2:4] - segs[:, 0:2])[None, :, :]
        o = origins[:, None, :]
        d = directions[:, None, :]
        denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
        ao = a - o
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (ao[..., 0] * e[..., 1] - ao[..., 1] * e[..., 0]) / denom
            u = (ao[..., 0] * d[..., 1] - ao[..., 1] * d[..., 0]) / denom
        hit = (np.abs(denom) > 1e-12) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
        t = np.where(hit, t, np.inf)
        best = np.minimum(best, t.min(axis=1))
    circ = world.circles
    if circ.shape[0]:
        c = circ[None, :, 0:2]
        r = circ[None, :, 2]
        oc = origins[:, None, :] - c
        b = np.einsum("kij,kij->ki", oc, np.broadcast_to(directions[:, None, :], oc.shape))
        cc = np.einsum("kij,kij->ki", oc, oc) - r * r
        disc = b * b - cc
        with np.errstate(invalid="ignore"):
            sq = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
        t1 = -b - sq
        t2 = -b + sq
        t = np.where(t1 >= 0.0, t1, np.where(t2 >= 0.0, 0.0, np.inf))  # inside → 0
        t = np.where(np.isnan(t), np.inf, t)
        best = np.minimum(best, t.min(axis=1))
    return np.where(best <= max_range, best, np.inf)


def point_clearance(point: Sequence[float], world: StaticMap) -> float:
    """Distance from a point to the nearest obstacle surface (negative inside a circle)."""
    p = np.asarray(point, dtype=np.float64)
    best = math.inf
    segs = world.segments
    if segs.shape[0]:
        a = segs[:, 0:2]
        e = segs[:, 2:4] - a
        ee = np.einsum("ij,ij->i", e, e)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.clip(np.einsum("ij,ij->i", p - a, e) / ee, 0.0, 1.0)
        u = np.where(ee > 0.0, u, 0.0)
        q = a + e * u[:, None]
        best = min(best, float(np.min(np.hypot(*(q - p).T))))
    circ = world.circles
    if circ.shape[0]:
        best = min(best, float(np.min(np.hypot(*(circ[:, 0:2] - p).T) - circ[:, 2])))
    return best
