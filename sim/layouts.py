"""Procedurally generated layouts in families, for the generalization benchmark.

A layout is a :class:`sim.scenario.Scenario` (one navigated robot, a start and a goal in a walled
arena), so the same episode machinery runs it as any built-in.  Everything is decided by an
explicit seeded :class:`numpy.random.Generator`: ``generate_layout(family, index, seed=s)`` is
the same layout on every call and every machine; the layout does not depend on the method or on
the noise setting (only the sensors differ).

Families (:data:`FAMILIES`):

- ``disc-forest`` / ``box-forest`` — discs (radius 0.15–0.35 m) or rotated boxes (sides
  0.3–0.9 m) scattered between start and goal, every surface-to-surface gap (and the gap to the
  arena walls) at least ``min_gap_m`` = 0.9 m;
- ``wall-doors`` — one or two walls across the arena, each with one or two doors of 0.9–1.4 m
  free width placed anywhere along it (flush against the arena wall included);
- ``rooms`` — four rooms (a cross of walls); start in one corner room, goal in the opposite one,
  joined by 0.9–1.4 m gaps on one route (the other wall halves open only by chance);
- ``corridor`` — a closed corridor of 1.2–1.8 m free width with 2–4 bends of 45–90°;
- ``slalom`` — wall stubs from alternate sides of the arena, each leaving a 0.9–1.4 m opening;
- ``trap`` — a U trap (wide, shallow) or a cul-de-sac (narrow, deep) open toward the start, on
  the way to the goal;
- ``passage`` — a barrier of two boxes across the arena with one 0.9–1.3 m passage between them,
  0.3–1.2 m deep, anywhere along it;
- ``mixture`` — two different features of the families above, one in each half of the arena.

Every layout is checked before use (:func:`check_layout`): the start and the goal keep at least
``clearance_m`` = 0.25 m from every obstacle and arena wall, and a path exists with that
clearance — the shortest path through the visibility graph of the obstacles grown by robot
radius + clearance (:class:`sim.metrics.VisibilityGraph`, the same graph as L*), then checked
exactly, point by point, along its length.  A layout that fails is drawn again (the next attempt
of the same (seed, family, index) stream), so every layout returned is solvable.

The time limit of a layout is ``time_limit_factor · T* + time_limit_extra_s``, T* = L*/v_max
from :func:`sim.recorder.scenario_graph` — the same L* as every other benchmark reports.
"""

from __future__ import annotations

import dataclasses as dc
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sim import metrics as m
from sim.scenario import (
    FieldSpec,
    GpsNoise,
    ImuNoise,
    IrNoise,
    ObstacleSpec,
    RobotSpec,
    Scenario,
    SensorSpec,
)

__all__ = [
    "FAMILIES",
    "LayoutCheck",
    "LayoutParams",
    "check_layout",
    "generate_family",
    "generate_layout",
    "generate_layout_and_graph",
    "generate_layouts",
    "layout_family",
    "with_noise",
]

FloatArray = npt.NDArray[np.float64]
Point = tuple[float, float]
Region = tuple[float, float, float, float]  # x0, y0, x1, y1
Circle = tuple[float, float, float]
Poly = tuple[Point, ...]
Segment = tuple[float, float, float, float]

FAMILIES: tuple[str, ...] = (
    "disc-forest",
    "box-forest",
    "wall-doors",
    "rooms",
    "corridor",
    "slalom",
    "trap",
    "passage",
    "mixture",
)
# features that fit in half an arena (the mixture draws two of them)
_MIXABLE: tuple[str, ...] = ("disc-forest", "box-forest", "wall-doors", "slalom", "trap", "passage")
_MAX_ATTEMPTS = 200


@dataclass(frozen=True)
class LayoutParams:
    """The arena, the clearance check and the time limit of generated layouts."""

    arena_width_m: float = 7.0
    arena_height_m: float = 4.5
    clearance_m: float = 0.25  # every layout solvable with this robot-surface clearance
    check_tolerance_m: float = 0.005  # the check's allowance for polygon round ends
    min_gap_m: float = 0.9  # forests: surface-to-surface gap between obstacles
    door_width_m: tuple[float, float] = (0.9, 1.4)  # doors, room gaps, slalom openings
    corridor_width_m: tuple[float, float] = (1.2, 1.8)
    passage_width_m: tuple[float, float] = (0.9, 1.3)
    end_margin_m: float = 0.7  # start / goal this far from the arena's end walls
    wall_thickness_m: float = 0.05
    time_limit_factor: float = 2.0  # time limit = factor · T* + extra
    time_limit_extra_s: float = 8.0

    @property
    def field(self) -> FieldSpec:
        return FieldSpec(
            x_min_m=0.0,
            y_min_m=0.0,
            x_max_m=self.arena_width_m,
            y_max_m=self.arena_height_m,
            walls=True,
            wall_thickness_m=self.wall_thickness_m,
        )


@dataclass(frozen=True)
class LayoutCheck:
    """The solvability check of one layout."""

    solvable: bool
    endpoint_clearance_m: float  # robot surface at start / goal to the nearest obstacle or wall
    path_clearance_m: float  # along the clearance path (nan when there is none)
    path_length_m: float  # of the shortest path keeping ``clearance_m`` (inf when none)
    reason: str = ""


# ------------------------------------------------------------------------------ sensors

_QUIET = SensorSpec(
    ir=IrNoise(enabled=False),
    gps=GpsNoise(enabled=False),
    imu=ImuNoise(enabled=False),
    use_kalman_pose=False,
)
_NOISY = SensorSpec(
    ir=IrNoise(enabled=True),
    gps=GpsNoise(enabled=True),
    imu=ImuNoise(enabled=True),
    use_kalman_pose=True,
)


def with_noise(scenario: Scenario, noise: bool) -> Scenario:
    """The same layout with sensor noise and the Kalman pose on (``noise``) or all off."""
    return dc.replace(scenario, sensors=_NOISY if noise else _QUIET, paper_mode=False)


# ------------------------------------------------------------------------------ geometry


class _Parts:
    """Obstacles being collected for one layout."""

    def __init__(self) -> None:
        self.segments: list[Segment] = []
        self.circles: list[Circle] = []
        self.polygons: list[Poly] = []

    def spec(self, thickness_m: float) -> ObstacleSpec:
        return ObstacleSpec(
            segments=tuple(self.segments),
            circles=tuple(self.circles),
            polygons=tuple(self.polygons),
            segment_thickness_m=thickness_m,
        )


def _u(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return float(rng.uniform(lo_hi[0], lo_hi[1]))


def _box(cx: float, cy: float, w: float, h: float, angle: float = 0.0) -> Poly:
    c, s = math.cos(angle), math.sin(angle)
    pts = ((-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2))
    return tuple((cx + c * x - s * y, cy + s * x + c * y) for x, y in pts)


def _rect(x0: float, y0: float, x1: float, y1: float) -> Poly:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def _shape_spec(shape: Circle | Poly) -> ObstacleSpec:
    if isinstance(shape[0], tuple):
        return ObstacleSpec(polygons=(shape,))
    return ObstacleSpec(circles=(shape,))


def _shape_points(shape: Circle | Poly) -> tuple[FloatArray, float]:
    """(points, radius): a disc is its centre and radius, a polygon its vertices and 0."""
    if isinstance(shape[0], tuple):
        return np.asarray(shape, dtype=np.float64), 0.0
    cx, cy, r = shape
    return np.asarray([[cx, cy]], dtype=np.float64), float(r)


def _shape_gap(a: Circle | Poly, b: Circle | Poly) -> float:
    """Surface-to-surface distance of two discs / convex polygons (< 0 when they overlap)."""
    pa, ra = _shape_points(a)
    pb, rb = _shape_points(b)
    d_ab = float(np.min(m.obstacle_clearance_m(pa, _shape_spec(b)))) - ra
    d_ba = float(np.min(m.obstacle_clearance_m(pb, _shape_spec(a)))) - rb
    return min(d_ab, d_ba)


def _wall_gap(shape: Circle | Poly, fld: FieldSpec) -> float:
    pts, r = _shape_points(shape)
    return float(np.min(m.wall_clearance_m(pts, fld))) - r


def _point_gap(shape: Circle | Poly, p: Point) -> float:
    """Distance from the point ``p`` to the shape's surface."""
    return float(m.obstacle_clearance_m(np.asarray([p]), _shape_spec(shape))[0])


def _dense(points: FloatArray, step_m: float) -> FloatArray:
    """The polyline ``points`` resampled at most ``step_m`` apart (its vertices kept)."""
    out = [points[:1]]
    for a, b in itertools.pairwise(points):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / step_m))
        u = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + u * (b - a))
    return np.vstack(out)


# ------------------------------------------------------------------------------ features


@dataclass(frozen=True)
class _Ctx:
    """What a feature generator needs: parameters, the arena, start and goal."""

    p: LayoutParams
    fld: FieldSpec
    start: Point
    goal: Point

    @property
    def keep_m(self) -> float:
        """Obstacle surfaces stay this far from the start and the goal."""
        return 0.2 + self.p.clearance_m + 0.35


def _forest(
    rng: np.random.Generator, ctx: _Ctx, region: Region, parts: _Parts, *, boxes: bool
) -> None:
    """Discs or boxes with every gap (to each other and to the arena walls) ≥ min_gap_m."""
    x0, y0, x1, y1 = region
    area = (x1 - x0) * (y1 - y0)
    target = max(2, round(area * rng.uniform(0.45, 0.7)))
    placed: list[Circle | Poly] = []
    for _ in range(40 * target):
        if len(placed) >= target:
            break
        cx, cy = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
        shape: Circle | Poly
        if boxes:
            w, h = float(rng.uniform(0.3, 0.9)), float(rng.uniform(0.3, 0.9))
            shape = _box(cx, cy, w, h, float(rng.uniform(0.0, math.pi)))
        else:
            shape = (cx, cy, float(rng.uniform(0.15, 0.35)))
        if _wall_gap(shape, ctx.fld) < ctx.p.min_gap_m:
            continue
        if min(_point_gap(shape, ctx.start), _point_gap(shape, ctx.goal)) < ctx.keep_m:
            continue
        if any(_shape_gap(shape, o) < ctx.p.min_gap_m for o in placed):
            continue
        placed.append(shape)
    for s in placed:
        if boxes:
            parts.polygons.append(s)  # type: ignore[arg-type]
        else:
            parts.circles.append(s)  # type: ignore[arg-type]


def _openings(
    rng: np.random.Generator, lo: float, hi: float, widths: Sequence[float], t: float
) -> list[tuple[float, float]] | None:
    """Non-overlapping openings of the given free widths on [lo, hi] (0.4 m of wall between)."""
    spans: list[tuple[float, float]] = []
    for w in widths:
        for _ in range(50):
            c = float(rng.uniform(lo + w / 2, hi - w / 2))
            a, b = c - w / 2, c + w / 2
            if all(b + 0.4 + t <= s or a - 0.4 - t >= e for s, e in spans):
                spans.append((a, b))
                break
        else:
            return None
    return sorted(spans)


def _wall_with_openings(
    lo: float, hi: float, spans: Sequence[tuple[float, float]], t: float
) -> list[tuple[float, float]]:
    """The wall pieces along [lo, hi] around the openings (free width = span, end caps t/2)."""
    pieces: list[tuple[float, float]] = []
    cur = lo
    for a, b in spans:
        if a - t / 2 > cur + 1e-9:
            pieces.append((cur, a - t / 2))
        cur = b + t / 2
    if hi > cur + 1e-9:
        pieces.append((cur, hi))
    return pieces


def _doors(rng: np.random.Generator, ctx: _Ctx, region: Region, parts: _Parts) -> bool:
    """One or two walls across the arena (x in the region), each with one or two doors."""
    x0, _, x1, _ = region
    fy0, fy1 = ctx.fld.y_min_m, ctx.fld.y_max_m
    t = ctx.p.wall_thickness_m
    n_walls = 2 if x1 - x0 >= 2.6 and rng.random() < 0.4 else 1
    if n_walls == 1:
        xs = [float(rng.uniform(x0 + 0.3, x1 - 0.3))]
    else:
        xa = float(rng.uniform(x0 + 0.2, x1 - 2.0))
        xs = [xa, float(rng.uniform(xa + 1.6, x1 - 0.2))]
    for xw in xs:
        widths = [_u(rng, ctx.p.door_width_m) for _ in range(1 + int(rng.random() < 0.4))]
        spans = _openings(rng, fy0, fy1, widths, t)
        if spans is None:
            return False
        for a, b in _wall_with_openings(fy0, fy1, spans, t):
            parts.segments.append((xw, a, xw, b))
    return True


def _slalom(rng: np.random.Generator, ctx: _Ctx, region: Region, parts: _Parts) -> bool:
    """Wall stubs from alternate sides, each leaving an opening of door width at the other."""
    x0, _, x1, _ = region
    fy0, fy1 = ctx.fld.y_min_m, ctx.fld.y_max_m
    t = ctx.p.wall_thickness_m
    spacing = float(rng.uniform(1.1, 1.7))
    n = max(2, min(4, int((x1 - x0) // spacing) + 1))
    spacing = min(spacing, (x1 - x0) / (n - 1))
    first = float(rng.uniform(x0, x1 - (n - 1) * spacing))
    up = bool(rng.random() < 0.5)  # the first stub rises from the bottom wall
    for k in range(n):
        xk = first + k * spacing
        gap = _u(rng, ctx.p.door_width_m)
        if up:
            parts.segments.append((xk, fy0, xk, fy1 - gap - t / 2))
        else:
            parts.segments.append((xk, fy0 + gap + t / 2, xk, fy1))
        up = not up
    return True


def _trap(rng: np.random.Generator, ctx: _Ctx, region: Region, parts: _Parts) -> bool:
    """A U trap (wide, shallow) or a cul-de-sac (narrow, deep), open toward the start (−x)."""
    x0, _, x1, _ = region
    fy0, fy1 = ctx.fld.y_min_m, ctx.fld.y_max_m
    t = ctx.p.wall_thickness_m
    if rng.random() < 0.5:  # U trap
        width, depth = float(rng.uniform(1.0, 2.4)), float(rng.uniform(0.8, 1.8))
    else:  # cul-de-sac
        width, depth = _u(rng, ctx.p.door_width_m), float(rng.uniform(1.5, 2.6))
    depth = min(depth, x1 - x0 - 0.2)
    xb = float(rng.uniform(x0 + depth, x1))  # the closed end
    # centred near the start–goal line where it crosses the trap
    u = (xb - ctx.start[0]) / max(ctx.goal[0] - ctx.start[0], 1e-9)
    yc = ctx.start[1] + u * (ctx.goal[1] - ctx.start[1]) + float(rng.uniform(-0.3, 0.3))
    half = width / 2 + t / 2
    lo_ok, hi_ok = fy0 + ctx.p.min_gap_m + half, fy1 - ctx.p.min_gap_m - half
    if lo_ok > hi_ok:
        return False
    yc = min(max(yc, lo_ok), hi_ok)
    ya, yb = yc - half, yc + half
    xo = xb - depth  # the open end
    parts.segments += [(xo, ya, xb, ya), (xb, ya, xb, yb), (xb, yb, xo, yb)]
    return True


def _passage(rng: np.random.Generator, ctx: _Ctx, region: Region, parts: _Parts) -> bool:
    """Two boxes across the arena with one passage between them (free width, 0.3–1.2 m deep)."""
    x0, _, x1, _ = region
    fy0, fy1 = ctx.fld.y_min_m, ctx.fld.y_max_m
    depth = float(rng.uniform(0.3, 1.2))
    depth = min(depth, x1 - x0 - 0.1)
    g = _u(rng, ctx.p.passage_width_m)
    yg = float(rng.uniform(fy0 + 0.4 + g / 2, fy1 - 0.4 - g / 2))
    xc = float(rng.uniform(x0 + depth / 2 + 0.3, x1 - depth / 2 - 0.3))
    dx = float(rng.uniform(-0.25, 0.25))  # the two boxes a little out of line
    parts.polygons.append(_rect(xc - depth / 2, fy0, xc + depth / 2, yg - g / 2))
    parts.polygons.append(_rect(xc - depth / 2 + dx, yg + g / 2, xc + depth / 2 + dx, fy1))
    return True


def _feature(name: str, rng: np.random.Generator, ctx: _Ctx, region: Region, parts: _Parts) -> bool:
    if name in ("disc-forest", "box-forest"):
        _forest(rng, ctx, region, parts, boxes=name == "box-forest")
        return True
    table: dict[str, Callable[[np.random.Generator, _Ctx, Region, _Parts], bool]] = {
        "wall-doors": _doors,
        "slalom": _slalom,
        "trap": _trap,
        "passage": _passage,
    }
    return table[name](rng, ctx, region, parts)


# ------------------------------------------------------------------- whole-arena families


def _rooms(rng: np.random.Generator, p: LayoutParams, parts: _Parts) -> tuple[Point, Point] | None:
    """A cross of walls: four rooms; start bottom-left, goal top-right, one open route."""
    W, H, t = p.arena_width_m, p.arena_height_m, p.wall_thickness_m
    xm, ym = float(rng.uniform(0.4 * W, 0.6 * W)), float(rng.uniform(0.4 * H, 0.6 * H))
    via_right = bool(rng.random() < 0.5)  # BL → BR → TR, else BL → TL → TR
    # wall halves: (is vertical, fixed coordinate, lo, hi, on the route)
    halves = (
        (True, xm, 0.0, ym, via_right),  # BL | BR
        (True, xm, ym, H, not via_right),  # TL | TR
        (False, ym, 0.0, xm, not via_right),  # BL | TL
        (False, ym, xm, W, via_right),  # BR | TR
    )
    for vertical, c, lo, hi, route in halves:
        n_open = 1 if route or rng.random() < 0.3 else 0
        widths = [_u(rng, p.door_width_m) for _ in range(n_open)]
        end = W if not vertical else H
        inner_lo = lo + (t / 2 if lo > 0.0 else 0.0)  # the crossing wall's surface
        inner_hi = hi - (t / 2 if hi < end else 0.0)
        spans = _openings(rng, inner_lo, inner_hi, widths, t) if widths else []
        if spans is None:
            return None
        for a, b in _wall_with_openings(lo, hi, spans, t):
            parts.segments.append((c, a, c, b) if vertical else (a, c, b, c))
    m_ = p.end_margin_m
    start = (float(rng.uniform(m_, xm - m_)), float(rng.uniform(m_, ym - m_)))
    goal = (float(rng.uniform(xm + m_, W - m_)), float(rng.uniform(ym + m_, H - m_)))
    return start, goal


def _corridor(
    rng: np.random.Generator, p: LayoutParams, parts: _Parts
) -> tuple[Point, Point] | None:
    """A closed corridor of free width w with 2–4 bends of 45–90°, x never decreasing."""
    W, H, t = p.arena_width_m, p.arena_height_m, p.wall_thickness_m
    w = _u(rng, p.corridor_width_m)
    n_bends = int(rng.integers(2, 5))
    heading = 0.0
    pts = [np.zeros(2)]
    for k in range(n_bends + 1):
        length = float(rng.uniform(w + 0.3, w + 1.6))
        pts.append(pts[-1] + length * np.array([math.cos(heading), math.sin(heading)]))
        if k < n_bends:
            turn = float(rng.uniform(math.radians(45), math.radians(90)))
            sign = -1.0 if heading > 0 or (heading == 0 and rng.random() < 0.5) else 1.0
            heading = float(np.clip(heading + sign * turn, -math.pi / 2, math.pi / 2))
    centre = np.asarray(pts)
    half = w / 2 + t / 2
    left, right = _offset(centre, half), _offset(centre, -half)
    walls = np.vstack([left, right])
    lo, hi = walls.min(axis=0), walls.max(axis=0)
    slack = np.array([W, H]) - 0.2 - (hi - lo)
    if np.any(slack < 0.0):
        return None
    shift = 0.1 - lo + rng.uniform(0.0, 1.0, 2) * slack  # anywhere it fits
    centre, left, right = centre + shift, left + shift, right + shift
    legs = [(*centre[i], *centre[i + 1]) for i in range(len(centre) - 1)]
    for i in range(len(legs)):  # non-adjacent legs must not come close to each other
        for j in range(i + 2, len(legs)):
            d = m.obstacle_clearance_m(
                _dense(np.asarray([legs[i][:2], legs[i][2:]]), 0.05),
                ObstacleSpec(segments=(legs[j],), segment_thickness_m=0.0),
            )
            if float(d.min()) < 2 * half + 0.3:
                return None
    for side in (left, right):
        parts.segments += [(*side[i], *side[i + 1]) for i in range(len(side) - 1)]
    parts.segments.append((*left[0], *right[0]))
    parts.segments.append((*left[-1], *right[-1]))
    return _along(centre, 0.6), _along(centre[::-1], 0.6)


def _offset(line: FloatArray, d: float) -> FloatArray:
    """The polyline shifted ``d`` to its left, corners mitred."""
    e = np.diff(line, axis=0)
    e /= np.hypot(e[:, 0], e[:, 1])[:, None]
    n = np.stack([-e[:, 1], e[:, 0]], axis=1)  # left normals per leg
    out = [line[0] + d * n[0]]
    for k in range(1, len(line) - 1):
        a, b = n[k - 1], n[k]
        out.append(line[k] + d * (a + b) / (1.0 + float(a @ b)))
    out.append(line[-1] + d * n[-1])
    return np.asarray(out)


def _along(line: FloatArray, s: float) -> Point:
    """The point ``s`` metres along the polyline from its first vertex."""
    a, b = line[0], line[1]
    u = s / float(np.hypot(*(b - a)))
    q = a + u * (b - a)
    return float(q[0]), float(q[1])


# ------------------------------------------------------------------------------ the check


def check_layout(
    scenario: Scenario, clearance_m: float = 0.25, tol_m: float = 0.005
) -> LayoutCheck:
    """Is the first navigated robot's goal reachable keeping ``clearance_m`` (robot surface to
    every obstacle and arena wall)?

    The start and the goal must have the clearance; the shortest path through the visibility
    graph of the obstacles grown by radius + clearance − ``tol_m`` (its round ends are polygons,
    so the graph may overstate the obstacles by < ``tol_m``) must exist, and, sampled every
    0.02 m, keep at least clearance − ``tol_m``.
    """
    spec = scenario.navigated[0]
    assert spec.goal is not None
    r = scenario.robot.radius_m
    ends = np.asarray([spec.start[:2], spec.goal], dtype=np.float64)

    def clear(pts: FloatArray) -> float:
        ob = m.obstacle_clearance_m(pts, scenario.obstacles)
        wl = m.wall_clearance_m(pts, scenario.field)
        return float(np.min(np.minimum(ob, wl))) - r

    c_ends = clear(ends)
    if c_ends < clearance_m:
        return LayoutCheck(False, c_ends, math.nan, math.inf, "start or goal too close")
    graph = m.VisibilityGraph.build(scenario.obstacles, scenario.field, r + clearance_m - tol_m)
    length, pts = graph.shortest_path(spec.start[:2], spec.goal)
    if not math.isfinite(length):
        return LayoutCheck(False, c_ends, math.nan, math.inf, "no path with the clearance")
    c_path = clear(_dense(pts, 0.02))
    ok = c_path >= clearance_m - tol_m - 1e-9
    return LayoutCheck(ok, c_ends, c_path, length, "" if ok else "path clearance short")


# ------------------------------------------------------------------------------ the API


def layout_family(scenario: Scenario) -> str:
    """The family of a generated layout (from its name, ``FAMILY-NNN``)."""
    fam = scenario.name.rsplit("-", 1)[0]
    if fam not in FAMILIES:
        raise ValueError(f"{scenario.name!r} is not a generated layout")
    return fam


def _draw(
    family: str, rng: np.random.Generator, p: LayoutParams
) -> tuple[_Parts, Point, Point, str] | None:
    """One attempt at a layout of ``family``: (obstacles, start, goal, description)."""
    W, H = p.arena_width_m, p.arena_height_m
    parts = _Parts()
    if family == "rooms":
        sg = _rooms(rng, p, parts)
        return None if sg is None else (parts, sg[0], sg[1], "four rooms joined by gaps")
    if family == "corridor":
        sg = _corridor(rng, p, parts)
        return None if sg is None else (parts, sg[0], sg[1], "a corridor with bends")
    e = p.end_margin_m
    s = (e, float(rng.uniform(1.0, H - 1.0)))
    g = (W - e, float(rng.uniform(1.0, H - 1.0)))
    ctx = _Ctx(p, p.field, s, g)
    lo, hi = e + 0.7, W - e - 0.7
    if family == "mixture":
        a, b = (str(x) for x in rng.choice(_MIXABLE, size=2, replace=False))
        mid = (lo + hi) / 2
        ok = _feature(a, rng, ctx, (lo, 0.0, mid - 0.2, H), parts)
        ok = ok and _feature(b, rng, ctx, (mid + 0.2, 0.0, hi, H), parts)
        return (parts, s, g, f"{a} then {b}") if ok else None
    ok = _feature(family, rng, ctx, (lo, 0.0, hi, H), parts)
    return (parts, s, g, family.replace("-", " ")) if ok else None


def generate_layout(
    family: str,
    index: int,
    *,
    seed: int = 0,
    noise: bool = False,
    params: LayoutParams | None = None,
) -> Scenario:
    """Layout ``index`` of ``family`` from stream ``seed``: the same Scenario on every call.

    Attempts are drawn from ``numpy.random.default_rng([seed, family number, index, attempt])``
    until one passes :func:`check_layout`.
    """
    return generate_layout_and_graph(family, index, seed=seed, noise=noise, params=params)[0]


def generate_layout_and_graph(
    family: str,
    index: int,
    *,
    seed: int = 0,
    noise: bool = False,
    params: LayoutParams | None = None,
) -> tuple[Scenario, m.VisibilityGraph]:
    """:func:`generate_layout` and the layout's :func:`sim.recorder.scenario_graph` (for L*)."""
    from sim.recorder import scenario_graph

    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r}; families: {', '.join(FAMILIES)}")
    p = params or LayoutParams()
    fam_id = FAMILIES.index(family)
    for attempt in range(_MAX_ATTEMPTS):
        rng = np.random.default_rng([int(seed), fam_id, int(index), attempt])
        drawn = _draw(family, rng, p)
        if drawn is None:
            continue
        parts, s, g, desc = drawn
        yaw = math.atan2(g[1] - s[1], g[0] - s[0])
        sc = Scenario(
            name=f"{family}-{index:03d}",
            description=f"generated ({desc}), seed {seed}, attempt {attempt}",
            field=p.field,
            obstacles=parts.spec(p.wall_thickness_m),
            robots=(RobotSpec(id="r1", start=(s[0], s[1], yaw), goal=g, planner="pfoa"),),
            arrival_tolerance_m=0.15,
        )
        if not check_layout(sc, p.clearance_m, p.check_tolerance_m).solvable:
            continue
        graph = scenario_graph(sc)
        l_star, _ = graph.shortest_path(s, g)
        t_star = l_star / m.max_speed_mps(sc.robot)
        duration = p.time_limit_factor * t_star + p.time_limit_extra_s
        return with_noise(dc.replace(sc, duration_s=round(duration, 1)), noise), graph
    raise RuntimeError(f"{family} {index} (seed {seed}): no solvable layout in {_MAX_ATTEMPTS}")


def generate_family(
    family: str,
    n: int,
    *,
    seed: int = 0,
    noise: bool = False,
    params: LayoutParams | None = None,
) -> tuple[Scenario, ...]:
    """Layouts 0..n−1 of ``family``."""
    return tuple(
        generate_layout(family, i, seed=seed, noise=noise, params=params) for i in range(n)
    )


def generate_layouts(
    n_per_family: int,
    families: Sequence[str] = FAMILIES,
    *,
    seed: int = 0,
    noise: bool = False,
    params: LayoutParams | None = None,
) -> tuple[Scenario, ...]:
    """``n_per_family`` layouts of every family, family by family."""
    return tuple(
        sc
        for fam in families
        for sc in generate_family(fam, n_per_family, seed=seed, noise=noise, params=params)
    )
