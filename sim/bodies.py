"""Robot and obstacle bodies of the pymunk world.

Field walls and static obstacles are shapes on the space's static body; robots are dynamic discs.

Top-down traction: each robot has a kinematic *drive body* whose velocity is the
velocity its wheels ask for.  A ``PivotJoint`` and a ``GearJoint`` (both ``max_bias = 0``) tie the
robot to it, so the joints only correct *velocity* error, with a force limited to the traction
μ·m·g (and a torque μ·m·g·L).  The robot thus tracks its wheels on free ground, while a collision
that needs more than the traction force pushes it (the wheels slip).

Geometry conventions:

* a wall sits *outside* the field rectangle: its inner surface is the field boundary;
* a scenario segment is a capsule of radius ``segment_thickness_m / 2`` around its centre line;
* a polygon is a ``Poly`` when convex, otherwise its boundary as zero-radius segments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pymunk

from pfoa.geometry import StaticMap
from pfoa.robot import RobotParams
from sim.scenario import FieldSpec, ObstacleSpec

__all__ = [
    "CT_OBSTACLE",
    "CT_ROBOT",
    "CT_WALL",
    "BodyParams",
    "RayGeometry",
    "RobotBody",
    "StaticWorld",
    "build_static",
    "make_robot",
    "polygon_is_convex",
]

FloatArray = npt.NDArray[np.float64]

CT_ROBOT = 1
CT_WALL = 2
CT_OBSTACLE = 3


@dataclass(frozen=True, slots=True)
class BodyParams:
    """Physical constants of the simulated robots (not part of ``RobotParams``: real robots
    do not need them)."""

    mass_kg: float = 2.5
    traction_mu: float = 0.8  # wheel–floor friction coefficient (traction force μ·m·g)
    gravity_mps2: float = 9.81
    robot_elasticity: float = 0.2
    robot_friction: float = 0.2  # shape–shape (surface) friction
    static_elasticity: float = 0.2
    static_friction: float = 0.3
    collision_slop_m: float = 0.001
    solver_iterations: int = 10
    contact_debounce_s: float = 0.05  # re-touching sooner continues one contact (sim.contacts)

    def __post_init__(self) -> None:
        for name in ("mass_kg", "traction_mu", "gravity_mps2"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"BodyParams.{name} must be finite and > 0, got {value!r}")

    @property
    def traction_force_n(self) -> float:
        return self.traction_mu * self.mass_kg * self.gravity_mps2


@dataclass(frozen=True)
class RayGeometry:
    """The static scene as primitives for the vectorised ray caster (``sim.sensors``).

    ``segments`` (S, 4) zero-radius line segments (capsule sides and polygon edges);
    ``circles`` (C, 3) x, y, r (circle obstacles and capsule end caps);
    ``capsules`` (P, 5) x1, y1, x2, y2, r (for the "ray starts inside" test).
    """

    segments: FloatArray
    circles: FloatArray
    capsules: FloatArray


@dataclass
class StaticWorld:
    """What ``build_static`` made: shapes with their contact labels, the map and ray primitives."""

    labels: dict[pymunk.Shape, str]
    static_map: StaticMap
    rays: RayGeometry


@dataclass
class RobotBody:
    """A robot disc, its kinematic drive body and the two traction joints."""

    index: int
    robot_id: str
    body: pymunk.Body
    shape: pymunk.Circle
    drive: pymunk.Body
    pivot: pymunk.PivotJoint
    gear: pymunk.GearJoint

    @property
    def parts(self) -> tuple[pymunk.Body | pymunk.Shape | pymunk.Constraint, ...]:
        return (self.body, self.shape, self.drive, self.pivot, self.gear)


def polygon_is_convex(points: tuple[tuple[float, float], ...]) -> bool:
    """True when the (closed) vertex list turns the same way at every vertex."""
    n = len(points)
    if n < 3:
        return False
    sign = 0.0
    for i in range(n):
        ax, ay = points[i]
        bx, by = points[(i + 1) % n]
        cx, cy = points[(i + 2) % n]
        cross = (bx - ax) * (cy - by) - (by - ay) * (cx - bx)
        if abs(cross) < 1e-12:
            continue
        if sign == 0.0:
            sign = cross
        elif sign * cross < 0.0:
            return False
    return sign != 0.0


def _wall_capsules(field: FieldSpec) -> list[tuple[float, float, float, float, float]]:
    t = field.wall_thickness_m
    h = t / 2.0
    x0, y0, x1, y1 = field.x_min_m, field.y_min_m, field.x_max_m, field.y_max_m
    return [
        (x0 - t, y0 - h, x1 + t, y0 - h, h),
        (x1 + h, y0 - t, x1 + h, y1 + t, h),
        (x1 + t, y1 + h, x0 - t, y1 + h, h),
        (x0 - h, y1 + t, x0 - h, y0 - t, h),
    ]


def _capsule_primitives(
    caps: list[tuple[float, float, float, float, float]],
) -> tuple[list[tuple[float, ...]], list[tuple[float, ...]]]:
    segs: list[tuple[float, ...]] = []
    circles: list[tuple[float, ...]] = []
    for x1, y1, x2, y2, r in caps:
        dx, dy = x2 - x1, y2 - y1
        length = math.hypot(dx, dy)
        if r <= 0.0:
            segs.append((x1, y1, x2, y2))
            continue
        if length > 0.0:
            nx, ny = -dy / length * r, dx / length * r
            segs.append((x1 + nx, y1 + ny, x2 + nx, y2 + ny))
            segs.append((x1 - nx, y1 - ny, x2 - nx, y2 - ny))
        circles.append((x1, y1, r))
        if length > 0.0:
            circles.append((x2, y2, r))
    return segs, circles


def build_static(
    space: pymunk.Space, field: FieldSpec, obstacles: ObstacleSpec, params: BodyParams
) -> StaticWorld:
    """Add walls and static obstacles to ``space``; labels are "wall" and "obstacle:<n>"
    (n counts segments, then circles, then polygons, in scenario order)."""
    body = space.static_body
    labels: dict[pymunk.Shape, str] = {}
    capsules: list[tuple[float, float, float, float, float]] = []
    ray_circles: list[tuple[float, ...]] = []
    ray_segments: list[tuple[float, ...]] = []

    def add(shape: pymunk.Shape, label: str, ctype: int) -> None:
        shape.elasticity = params.static_elasticity
        shape.friction = params.static_friction
        shape.collision_type = ctype
        space.add(shape)
        labels[shape] = label

    map_segments: list[tuple[float, float, float, float]] = []
    if field.walls:
        for cap in _wall_capsules(field):
            add(pymunk.Segment(body, cap[0:2], cap[2:4], cap[4]), "wall", CT_WALL)
            capsules.append(cap)
        map_segments += [
            tuple(s)  # type: ignore[misc]
            for s in StaticMap.box(field.x_min_m, field.y_min_m, field.x_max_m, field.y_max_m)
        ]
    n = 0
    r_seg = obstacles.segment_thickness_m / 2.0
    for x1, y1, x2, y2 in obstacles.segments:
        add(pymunk.Segment(body, (x1, y1), (x2, y2), r_seg), f"obstacle:{n}", CT_OBSTACLE)
        capsules.append((x1, y1, x2, y2, r_seg))
        map_segments.append((x1, y1, x2, y2))
        n += 1
    for x, y, r in obstacles.circles:
        add(pymunk.Circle(body, r, (x, y)), f"obstacle:{n}", CT_OBSTACLE)
        ray_circles.append((x, y, r))
        n += 1
    for poly in obstacles.polygons:
        pts = tuple((float(p[0]), float(p[1])) for p in poly)
        label = f"obstacle:{n}"
        if polygon_is_convex(pts):
            add(pymunk.Poly(body, pts, radius=0.0), label, CT_OBSTACLE)
        else:
            for a, b in zip(pts, pts[1:] + pts[:1], strict=True):
                add(pymunk.Segment(body, a, b, 0.0), label, CT_OBSTACLE)
        for a, b in zip(pts, pts[1:] + pts[:1], strict=True):
            ray_segments.append((a[0], a[1], b[0], b[1]))
        n += 1
    cap_segs, cap_circles = _capsule_primitives(capsules)
    rays = RayGeometry(
        segments=np.asarray(cap_segs + ray_segments, dtype=np.float64).reshape(-1, 4),
        circles=np.asarray(cap_circles + ray_circles, dtype=np.float64).reshape(-1, 3),
        capsules=np.asarray([c for c in capsules if c[4] > 0.0], dtype=np.float64).reshape(-1, 5),
    )
    static_map = StaticMap.build(
        segments=map_segments, circles=obstacles.circles, polygons=obstacles.polygons
    )
    return StaticWorld(labels=labels, static_map=static_map, rays=rays)


def make_robot(
    space: pymunk.Space | None,
    index: int,
    robot_id: str,
    start: tuple[float, float, float],
    robot: RobotParams,
    params: BodyParams,
) -> RobotBody:
    """A dynamic disc at ``start`` (x, y, yaw) with its drive body and traction joints, added
    to ``space`` unless it is None (then the caller adds them, see ``RobotBody.parts``)."""
    moment = pymunk.moment_for_circle(params.mass_kg, 0.0, robot.radius_m)
    body = pymunk.Body(params.mass_kg, moment)
    body.position = (float(start[0]), float(start[1]))
    body.angle = float(start[2])
    shape = pymunk.Circle(body, robot.radius_m)
    shape.elasticity = params.robot_elasticity
    shape.friction = params.robot_friction
    shape.collision_type = CT_ROBOT
    shape.filter = pymunk.ShapeFilter(group=index + 1)
    drive = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    drive.position = body.position
    drive.angle = body.angle
    pivot = pymunk.PivotJoint(drive, body, (0.0, 0.0), (0.0, 0.0))
    pivot.max_bias = 0.0
    pivot.max_force = params.traction_force_n
    gear = pymunk.GearJoint(drive, body, 0.0, 1.0)
    gear.max_bias = 0.0
    gear.max_force = params.traction_force_n * robot.wheel_base_m
    rb = RobotBody(index, robot_id, body, shape, drive, pivot, gear)
    if space is not None:
        space.add(*rb.parts)
    return rb
