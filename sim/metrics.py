"""Run metrics (docs/outputs.md), computed from true state.

Pure functions on numpy arrays, so that hand-made trajectories can be checked and the in-process
runner and the Zenoh sim service produce the same numbers:

- path length ∫|v|dt (trapezoid over the sampled true speeds), mean speed = length / time;
- sharp turns: the direction of travel (taken only while speed > 0.05 m/s) turning by more than
  45° within 0.5 s; one unbroken stretch of such turning is one event;
- angle over length: Σ|Δψ| / L in rad/m;
- time stuck: the time during which the robot is less than 0.10 m from where it was 2 s before
  (net progress under 0.05 m/s: parked, dithering or jittering in place);
- clearance: robot surface to obstacle surface (static obstacles; field walls and other robots
  reported separately);
- crash fouls from contact events (docs/referee.md);
- L*: shortest path through a visibility graph over the obstacles inflated by robot radius +
  0.05 m (a segment also by half its thickness), each round end replaced by a circumscribed
  polygon (so L* is never short of the true value by more than the polygon's 0.5 % excess
  over its arcs); T* = L* / v_max.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from pfoa.robot import RobotParams
from sim.scenario import FieldSpec, ObstacleSpec

__all__ = [
    "CRASH_REL_SPEED_MPS",
    "CRASH_SAME_SPEED_MPS",
    "INFLATION_MARGIN_M",
    "SHARP_TURN_ANGLE_RAD",
    "SHARP_TURN_MIN_SPEED_MPS",
    "SHARP_TURN_WINDOW_S",
    "STUCK_MIN_PROGRESS_M",
    "STUCK_WINDOW_S",
    "VisibilityGraph",
    "angle_over_length",
    "crash_fouls",
    "max_speed_mps",
    "obstacle_clearance_m",
    "path_length_m",
    "polyline_length_m",
    "robot_clearance_m",
    "sharp_turns",
    "stuck_time_s",
    "total_turn_rad",
    "velocities_from_positions",
    "wall_clearance_m",
]

FloatArray = npt.NDArray[np.float64]

SHARP_TURN_ANGLE_RAD = math.radians(45.0)
SHARP_TURN_WINDOW_S = 0.5
SHARP_TURN_MIN_SPEED_MPS = 0.05
INFLATION_MARGIN_M = 0.05
STUCK_WINDOW_S = 2.0
STUCK_MIN_PROGRESS_M = 0.10
CRASH_REL_SPEED_MPS = 1.5
CRASH_SAME_SPEED_MPS = 0.3
_ARC_SIDES = 32  # sides of the polygon that stands in for a full circle in the visibility graph
_EPS = 1e-9


# --------------------------------------------------------------------------------------------
# motion


def velocities_from_positions(t_s: npt.ArrayLike, xy: npt.ArrayLike) -> FloatArray:
    """(T, 2) velocities from (T,) times and (T, 2) positions (central differences)."""
    t = np.asarray(t_s, dtype=np.float64)
    p = np.asarray(xy, dtype=np.float64)
    if t.shape[0] < 2:
        return np.zeros_like(p)
    return np.stack([np.gradient(p[:, 0], t), np.gradient(p[:, 1], t)], axis=1)


def path_length_m(t_s: npt.ArrayLike, vxy: npt.ArrayLike) -> float:
    """∫|v|dt by the trapezoid rule over sampled velocities (T, 2)."""
    t = np.asarray(t_s, dtype=np.float64)
    v = np.asarray(vxy, dtype=np.float64)
    if t.shape[0] < 2:
        return 0.0
    speed = np.hypot(v[:, 0], v[:, 1])
    return float(np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t)))


def polyline_length_m(xy: npt.ArrayLike) -> float:
    p = np.asarray(xy, dtype=np.float64)
    if p.shape[0] < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T)))


def _headings(
    t_s: npt.ArrayLike, vxy: npt.ArrayLike, min_speed_mps: float
) -> tuple[FloatArray, FloatArray]:
    """Times and unwrapped direction of travel of the samples moving faster than the threshold."""
    t = np.asarray(t_s, dtype=np.float64)
    v = np.asarray(vxy, dtype=np.float64)
    moving = np.hypot(v[:, 0], v[:, 1]) > min_speed_mps
    psi = np.arctan2(v[moving, 1], v[moving, 0])
    if psi.size > 1:
        step = np.diff(psi)
        step = (step + math.pi) % (2.0 * math.pi) - math.pi  # wrapped to [-π, π)
        psi = np.concatenate([[psi[0]], psi[0] + np.cumsum(step)])
    return t[moving], psi


def sharp_turns(
    t_s: npt.ArrayLike,
    vxy: npt.ArrayLike,
    *,
    angle_rad: float = SHARP_TURN_ANGLE_RAD,
    window_s: float = SHARP_TURN_WINDOW_S,
    min_speed_mps: float = SHARP_TURN_MIN_SPEED_MPS,
) -> int:
    """Events of the direction of travel turning by more than ``angle_rad`` within ``window_s``.

    Only samples moving faster than ``min_speed_mps`` count.  A sample is *turning* when the
    direction changed by more than ``angle_rad`` between some sample of the preceding
    ``window_s`` and it; one event is one unbroken run of turning samples (so a single 90°
    corner is one sharp turn, however finely it is sampled).
    """
    t, psi = _headings(t_s, vxy, min_speed_mps)
    n = t.shape[0]
    turning = np.zeros(n, dtype=bool)
    lag = 1
    while lag < n:  # compare every sample with the one ``lag`` moving samples before it
        within = t[lag:] - t[:-lag] <= window_s + 1e-12
        if not within.any():
            break  # times increase: a longer lag is never within the window either
        turning[lag:] |= within & (np.abs(psi[lag:] - psi[:-lag]) > angle_rad)
        lag += 1
    return int(np.count_nonzero(turning[1:] & ~turning[:-1])) if n > 1 else 0


def stuck_time_s(
    t_s: npt.ArrayLike,
    xy: npt.ArrayLike,
    *,
    window_s: float = STUCK_WINDOW_S,
    min_progress_m: float = STUCK_MIN_PROGRESS_M,
) -> float:
    """Seconds during which the robot is within ``min_progress_m`` of where it was ``window_s``
    earlier (net speed under min_progress / window: parked, dithering or jittering in place).

    Sample k (t ≥ t₀ + window) is stuck when |p(t_k) − p(t_k − window)| < ``min_progress_m``
    (the earlier position linearly interpolated); each stuck sample counts for its interval to
    the next sample.  The first ``window_s`` of the run never counts.
    """
    t = np.asarray(t_s, dtype=np.float64)
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if t.shape[0] < 2:
        return 0.0
    later = t >= t[0] + window_s - 1e-9
    back = t[later] - window_s
    px = np.interp(back, t, p[:, 0])
    py = np.interp(back, t, p[:, 1])
    stuck = np.zeros(t.shape[0], dtype=bool)
    stuck[later] = np.hypot(p[later, 0] - px, p[later, 1] - py) < min_progress_m
    dt = np.diff(t)
    return float(np.sum(dt[stuck[:-1]]))


def total_turn_rad(
    t_s: npt.ArrayLike, vxy: npt.ArrayLike, *, min_speed_mps: float = SHARP_TURN_MIN_SPEED_MPS
) -> float:
    """Σ|Δψ| of the direction of travel over the moving samples."""
    _, psi = _headings(t_s, vxy, min_speed_mps)
    return float(np.sum(np.abs(np.diff(psi)))) if psi.size > 1 else 0.0


def angle_over_length(
    t_s: npt.ArrayLike,
    vxy: npt.ArrayLike,
    length_m: float | None = None,
    *,
    min_speed_mps: float = SHARP_TURN_MIN_SPEED_MPS,
) -> float:
    """Σ|Δψ| / L in rad/m (``nan`` for a path of zero length)."""
    L = path_length_m(t_s, vxy) if length_m is None else length_m
    if not L > 0.0:
        return math.nan
    return total_turn_rad(t_s, vxy, min_speed_mps=min_speed_mps) / L


def max_speed_mps(robot: RobotParams) -> float:
    """Top translation speed (ω = 0) in the robot's best direction under the wheel-speed limit."""
    alphas = np.radians(np.arange(0.0, 360.0, 0.25))
    th = np.asarray(robot.wheel_angles_rad)[:, None]
    worst = np.max(np.abs(np.sin(th - alphas[None, :])), axis=0)
    return float(robot.max_rim_speed_mps / np.min(worst))


# --------------------------------------------------------------------------------------------
# clearance


def _segment_distance(points: FloatArray, segs: FloatArray) -> FloatArray:
    """(T, N) distance from each point to each segment (x1, y1, x2, y2)."""
    a = segs[None, :, 0:2]
    e = segs[None, :, 2:4] - a
    ee = np.sum(e * e, axis=2)
    ap = points[:, None, :] - a
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.clip(np.sum(ap * e, axis=2) / ee, 0.0, 1.0)
    u = np.where(ee > 0.0, u, 0.0)
    d = ap - e * u[..., None]
    out: FloatArray = np.hypot(d[..., 0], d[..., 1])
    return out


def _inside_polygon(points: FloatArray, poly: FloatArray) -> npt.NDArray[np.bool_]:
    """Even-odd rule, (T,) booleans."""
    x, y = points[:, 0:1], points[:, 1:2]
    x1, y1 = poly[None, :, 0], poly[None, :, 1]
    x2, y2 = np.roll(poly[:, 0], -1)[None, :], np.roll(poly[:, 1], -1)[None, :]
    crosses = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xin = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    hit = crosses & (x < xin)
    out: npt.NDArray[np.bool_] = (np.sum(hit, axis=1) % 2) == 1
    return out


def obstacle_clearance_m(points: npt.ArrayLike, obstacles: ObstacleSpec) -> FloatArray:
    """(T,) distance from each point to the nearest static obstacle's surface (< 0 inside).

    A segment's surface is half its thickness from its line; polygons are solid.
    ``inf`` when there are no obstacles.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    best = np.full(p.shape[0], np.inf)
    if obstacles.segments:
        segs = np.asarray(obstacles.segments, dtype=np.float64)
        d = _segment_distance(p, segs) - 0.5 * obstacles.segment_thickness_m
        best = np.minimum(best, d.min(axis=1))
    if obstacles.circles:
        c = np.asarray(obstacles.circles, dtype=np.float64)
        d = np.hypot(p[:, None, 0] - c[None, :, 0], p[:, None, 1] - c[None, :, 1]) - c[None, :, 2]
        best = np.minimum(best, d.min(axis=1))
    for poly in obstacles.polygons:
        v = np.asarray(poly, dtype=np.float64)
        edges = np.concatenate([v, np.roll(v, -1, axis=0)], axis=1)
        d = _segment_distance(p, edges).min(axis=1)
        d = np.where(_inside_polygon(p, v), -d, d)
        best = np.minimum(best, d)
    return best


def wall_clearance_m(points: npt.ArrayLike, fld: FieldSpec) -> FloatArray:
    """(T,) distance from each point to the field boundary (< 0 outside the field)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    out: FloatArray = np.min(
        np.stack(
            [
                p[:, 0] - fld.x_min_m,
                fld.x_max_m - p[:, 0],
                p[:, 1] - fld.y_min_m,
                fld.y_max_m - p[:, 1],
            ],
            axis=1,
        ),
        axis=1,
    )
    return out


def robot_clearance_m(xy: npt.ArrayLike, radius_m: float) -> FloatArray:
    """(T, N) surface-to-surface distance from each robot to its nearest other robot.

    ``xy`` is (T, N, 2); ``inf`` for a robot alone.
    """
    p = np.asarray(xy, dtype=np.float64)
    n = p.shape[1]
    if n < 2:
        return np.full(p.shape[:2], np.inf)
    d = np.hypot(p[:, :, None, 0] - p[:, None, :, 0], p[:, :, None, 1] - p[:, None, :, 1])
    d[:, np.arange(n), np.arange(n)] = np.inf
    out: FloatArray = d.min(axis=2) - 2.0 * radius_m
    return out


# --------------------------------------------------------------------------------------------
# contacts


def _get(ev: Any, key: str) -> Any:
    return ev[key] if isinstance(ev, Mapping) else getattr(ev, key)


def crash_fouls(events: Iterable[Any], robot_ids: Iterable[str]) -> dict[str, int]:
    """Crash fouls per robot from contact ``begin`` events (RoboCup SSL crashing, docs/referee.md).

    Robot–robot only: closing speed > 1.5 m/s is a foul for the faster robot, or for both when
    their speeds differ by less than 0.3 m/s.
    """
    ids = set(robot_ids)
    out = dict.fromkeys(ids, 0)
    for ev in events:
        if _get(ev, "kind") != "begin":
            continue
        a, b = _get(ev, "a"), _get(ev, "b")
        if a not in ids or b not in ids:
            continue
        if float(_get(ev, "rel_speed_mps")) <= CRASH_REL_SPEED_MPS:
            continue
        sa = float(np.hypot(*_get(ev, "va_mps")))
        sb = float(np.hypot(*_get(ev, "vb_mps")))
        if abs(sa - sb) < CRASH_SAME_SPEED_MPS:
            out[a] += 1
            out[b] += 1
        else:
            out[a if sa > sb else b] += 1
    return out


# --------------------------------------------------------------------------------------------
# shortest path: visibility graph


def _circle_polygon(cx: float, cy: float, r: float, sides: int = _ARC_SIDES) -> FloatArray:
    """A regular polygon circumscribed about the circle (it contains the disc)."""
    R = r / math.cos(math.pi / sides)
    ang = (np.arange(sides) + 0.5) * (2.0 * math.pi / sides)
    return np.stack([cx + R * np.cos(ang), cy + R * np.sin(ang)], axis=1)


def _convex_hull(points: FloatArray) -> FloatArray:
    """Counter-clockwise hull (Andrew's monotone chain), collinear points dropped."""
    pts = sorted({(float(x), float(y)) for x, y in points})
    if len(pts) <= 2:
        return np.asarray(pts)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-12:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-12:
            upper.pop()
        upper.append(p)
    return np.asarray(lower[:-1] + upper[:-1])


def _inflated_polygons(obstacles: ObstacleSpec, inflate_m: float) -> list[FloatArray]:
    """Convex polygons (CCW) whose union contains every obstacle grown by ``inflate_m``."""
    out: list[FloatArray] = []
    seg_r = inflate_m + 0.5 * obstacles.segment_thickness_m
    for x1, y1, x2, y2 in obstacles.segments:
        pts = np.vstack([_circle_polygon(x1, y1, seg_r), _circle_polygon(x2, y2, seg_r)])
        out.append(_convex_hull(pts))
    for cx, cy, r in obstacles.circles:
        out.append(_circle_polygon(cx, cy, r + inflate_m))
    for poly in obstacles.polygons:
        v = np.asarray(poly, dtype=np.float64)
        if _is_convex(v):
            # the grown convex polygon is the hull of its grown vertices (the same region as
            # the union of its grown edges and itself, in one polygon instead of n + 1)
            out.append(_convex_hull(np.vstack([_circle_polygon(x, y, inflate_m) for x, y in v])))
            continue
        for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
            pts = np.vstack(
                [_circle_polygon(a[0], a[1], inflate_m), _circle_polygon(b[0], b[1], inflate_m)]
            )
            out.append(_convex_hull(pts))
    return out


def _is_convex(v: FloatArray) -> bool:
    e = np.roll(v, -1, axis=0) - v
    cr = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    return bool(np.all(cr >= -1e-12) or np.all(cr <= 1e-12))


@dataclass(frozen=True, eq=False)
class _HalfPlanes:
    """All polygons as padded half-plane sets: inside ⇔ n·x < c for every k."""

    n: FloatArray  # (P, K, 2) outward normals (zero rows: padding)
    c: FloatArray  # (P, K)
    lo: FloatArray  # (P, 2) bounding box corners
    hi: FloatArray  # (P, 2)

    @staticmethod
    def of(polys: Sequence[FloatArray]) -> _HalfPlanes:
        k = max((p.shape[0] for p in polys), default=1)
        n = np.zeros((len(polys), k, 2))
        c = np.ones((len(polys), k))
        lo = np.zeros((len(polys), 2))
        hi = np.zeros((len(polys), 2))
        for i, v in enumerate(polys):
            e = np.roll(v, -1, axis=0) - v
            nn = np.stack([e[:, 1], -e[:, 0]], axis=1)
            nn /= np.hypot(nn[:, 0], nn[:, 1])[:, None]
            n[i, : v.shape[0]] = nn
            c[i, : v.shape[0]] = np.sum(nn * v, axis=1)
            lo[i], hi[i] = v.min(axis=0), v.max(axis=0)
        return _HalfPlanes(n, c, lo, hi)

    def inside(self, pts: FloatArray, shrink: float = 1e-7) -> npt.NDArray[np.bool_]:
        """(M, P): point strictly inside polygon (by more than ``shrink``)."""
        if self.n.shape[0] == 0:
            return np.zeros((pts.shape[0], 0), dtype=bool)
        s = np.einsum("pkj,mj->mpk", self.n, pts)
        out: npt.NDArray[np.bool_] = np.all(s < self.c[None] - shrink, axis=2)
        return out

    def blocked(
        self, p: FloatArray, qs: FloatArray, ignore: npt.NDArray[np.bool_] | None = None
    ) -> npt.NDArray[np.bool_]:
        """(M,): segment p→q_m passes through the interior of some polygon (Cyrus–Beck)."""
        out = np.zeros(qs.shape[0], dtype=bool)
        if self.n.shape[0] == 0 or qs.shape[0] == 0:
            return out
        # only the polygons whose bounding box meets the segment's
        slo = np.minimum(p[None, :], qs)
        shi = np.maximum(p[None, :], qs)
        cand = np.all(slo[:, None, :] <= self.hi[None], axis=2) & np.all(
            shi[:, None, :] >= self.lo[None], axis=2
        )
        if ignore is not None:
            cand &= ~ignore[None, :]
        mi, pi = np.nonzero(cand)
        if mi.size == 0:
            return out
        n, c = self.n[pi], self.c[pi]  # (Q, K, 2), (Q, K)
        d = qs[mi] - p[None, :]  # (Q, 2)
        num = c - np.einsum("qkj,j->qk", n, p) - 1e-7
        den = np.einsum("qkj,qj->qk", n, d)
        par = np.abs(den) < 1e-15
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = num / den
        lower = np.max(np.where(den < 0.0, ratio, -np.inf), axis=1, initial=0.0)
        upper = np.min(np.where(den > 0.0, ratio, np.inf), axis=1, initial=1.0)
        outside = np.any(par & (num <= 0.0), axis=1)
        length = np.hypot(d[:, 0], d[:, 1])
        hit = (~outside) & ((upper - lower) * length > 1e-7)
        out[mi[hit]] = True
        return out


@dataclass(frozen=True, eq=False)
class VisibilityGraph:
    """Obstacles grown by ``inflate_m``; the free space is also kept ``inflate_m`` inside the
    field's boundary when the field has walls.  Build once, then query :meth:`shortest_path`.
    """

    planes: _HalfPlanes
    nodes: FloatArray  # (V, 2) usable polygon vertices
    adjacency: FloatArray  # (V, V) edge lengths, inf where blocked
    bounds: tuple[float, float, float, float] | None  # x_min, y_min, x_max, y_max of the free box
    inflate_m: float = 0.0
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    @staticmethod
    def build(obstacles: ObstacleSpec, fld: FieldSpec | None, inflate_m: float) -> VisibilityGraph:
        polys = _inflated_polygons(obstacles, inflate_m)
        planes = _HalfPlanes.of(polys)
        bounds = None
        if fld is not None and fld.walls:
            bounds = (
                fld.x_min_m + inflate_m,
                fld.y_min_m + inflate_m,
                fld.x_max_m - inflate_m,
                fld.y_max_m - inflate_m,
            )
        verts = np.vstack(polys) if polys else np.zeros((0, 2))
        keep = ~np.any(planes.inside(verts), axis=1) if verts.shape[0] else np.zeros(0, bool)
        if bounds is not None and verts.shape[0]:
            keep &= _in_box(verts, bounds)
        nodes = verts[keep]
        v = nodes.shape[0]
        adj = np.full((v, v), np.inf)
        for i in range(v):
            js = np.arange(i + 1, v)
            if js.size == 0:
                continue
            free = ~planes.blocked(nodes[i], nodes[js])
            lengths = np.hypot(*(nodes[js] - nodes[i]).T)
            adj[i, js[free]] = lengths[free]
            adj[js[free], i] = lengths[free]
        return VisibilityGraph(planes, nodes, adj, bounds, inflate_m)

    def shortest_path(
        self, start: Sequence[float], goal: Sequence[float]
    ) -> tuple[float, FloatArray]:
        """(L*, waypoints (W, 2) from start to goal); (inf, empty) when no path exists.

        A start or goal inside a grown obstacle (a robot may stand closer than the margin) ignores
        that obstacle for its own edges.
        """
        s = np.asarray(start[:2], dtype=np.float64)
        g = np.asarray(goal[:2], dtype=np.float64)
        ends = np.stack([s, g])
        inside = self.planes.inside(ends)
        v = self.nodes.shape[0]
        n = v + 2
        adj = np.full((n, n), np.inf)
        adj[:v, :v] = self.adjacency
        for k, p in enumerate(ends):
            free = ~self.planes.blocked(p, self.nodes, ignore=inside[k])
            lengths = np.hypot(*(self.nodes - p).T)
            adj[v + k, :v] = np.where(free, lengths, np.inf)
            adj[:v, v + k] = adj[v + k, :v]
        both = inside[0] | inside[1]
        if not self.planes.blocked(s, g[None], ignore=both)[0]:
            adj[v, v + 1] = adj[v + 1, v] = float(np.hypot(*(g - s)))
        dist, prev = _dijkstra(adj, v)
        if not math.isfinite(dist[v + 1]):
            return math.inf, np.zeros((0, 2))
        pts = np.vstack([self.nodes, ends])
        path = [v + 1]
        while path[-1] != v:
            path.append(prev[path[-1]])
        return float(dist[v + 1]), pts[path[::-1]]


def _in_box(pts: FloatArray, b: tuple[float, float, float, float]) -> npt.NDArray[np.bool_]:
    out: npt.NDArray[np.bool_] = (
        (pts[:, 0] >= b[0] - _EPS)
        & (pts[:, 0] <= b[2] + _EPS)
        & (pts[:, 1] >= b[1] - _EPS)
        & (pts[:, 1] <= b[3] + _EPS)
    )
    return out


def _dijkstra(adj: FloatArray, source: int) -> tuple[FloatArray, list[int]]:
    n = adj.shape[0]
    dist = np.full(n, np.inf)
    prev = [-1] * n
    dist[source] = 0.0
    heap = [(0.0, source)]
    done = np.zeros(n, dtype=bool)
    while heap:
        d, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        row = adj[u]
        nbr = np.nonzero(np.isfinite(row) & ~done)[0]
        for w in nbr:
            nd = d + row[w]
            if nd < dist[w]:
                dist[w] = nd
                prev[w] = u
                heapq.heappush(heap, (float(nd), int(w)))
    return dist, prev
