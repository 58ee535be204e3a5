"""The search stages of the multistage hybrid A* baseline (the paper's eq. 17).

eq. 17:  f(n) = g(n) + h(n)

* :class:`ClearanceGrid` — the configuration-space map: the distance from each cell centre to the
  nearest obstacle surface, from a known :class:`~pfoa.geometry.StaticMap` (exact at the cell
  centres) or from an occupancy grid (occupied cells as discs of half a cell).
* :func:`~pfoa.search.grid_astar` — stage 1 (shared with the navigator's route layer, in
  :mod:`pfoa.search`): 8-connected A* on a coarse, optimistic occupancy grid; its path gives the
  corridor for stage 2.
* :func:`hybrid_astar_search` — stage 2: hybrid A* over continuous states (x, y, ψ) whose
  duplicates are detected on discrete keys (cell, heading bin).  ψ is the direction of travel of
  the omnidirectional robot; every primitive turns by a whole number of heading bins and then
  runs straight for one cell (projected step), so every state's heading is a bin centre.

Both searches are bounded by an expansion limit; neither can hang.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pfoa.geometry import StaticMap
from pfoa.search import NEIGHBOURS, GridPath, grid_astar

__all__ = [
    "NEIGHBOURS",
    "ClearanceGrid",
    "GridPath",
    "PlannedPath",
    "SearchSettings",
    "coarse_graph",
    "grid_astar",
    "hybrid_astar_search",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def _segment_distance(px: FloatArray, py: FloatArray, seg: FloatArray) -> FloatArray:
    """Distance from points (px, py) to the segment (x1, y1, x2, y2)."""
    ax, ay, bx, by = (float(v) for v in seg)
    ex, ey = bx - ax, by - ay
    ee = ex * ex + ey * ey
    if ee <= 0.0:
        out: FloatArray = np.hypot(px - ax, py - ay)
        return out
    u = np.clip(((px - ax) * ex + (py - ay) * ey) / ee, 0.0, 1.0)
    out = np.hypot(px - ax - u * ex, py - ay - u * ey)
    return out


class ClearanceGrid:
    """Clearance (m) from each cell centre to the nearest obstacle surface.

    Cell (i, j) has its centre at ``origin + (i, j)·cell_m``.  A point is looked up in its
    nearest cell; ``slack_m`` is what such a lookup may overestimate the true clearance by (half
    a cell diagonal for an exact map; 0 for an occupancy grid, whose discs are already an
    approximation).  Outside the grid counts as an obstacle.
    """

    __slots__ = ("cell_m", "clearance", "ox", "oy", "slack_m")

    def __init__(
        self, origin_xy: tuple[float, float], cell_m: float, clearance: FloatArray, slack_m: float
    ) -> None:
        if not (cell_m > 0.0 and math.isfinite(cell_m)):
            raise ValueError(f"cell_m must be finite and > 0, got {cell_m!r}")
        if clearance.ndim != 2 or min(clearance.shape) < 1:
            raise ValueError("clearance must be a non-empty 2-D array")
        self.ox, self.oy = float(origin_xy[0]), float(origin_xy[1])
        self.cell_m = float(cell_m)
        self.clearance: FloatArray = np.asarray(clearance, dtype=np.float64).copy()
        self.slack_m = float(slack_m)

    # --- construction ----------------------------------------------------------------
    @staticmethod
    def empty(
        bounds: tuple[float, float, float, float], cell_m: float, slack_m: float = 0.0
    ) -> ClearanceGrid:
        """A grid over ``bounds`` = (x_min, y_min, x_max, y_max) with no obstacle in it."""
        x0, y0, x1, y1 = bounds
        nx = max(1, math.ceil((x1 - x0) / cell_m) + 1)
        ny = max(1, math.ceil((y1 - y0) / cell_m) + 1)
        return ClearanceGrid((x0, y0), cell_m, np.full((nx, ny), np.inf), slack_m)

    @staticmethod
    def from_map(
        world: StaticMap, bounds: tuple[float, float, float, float], cell_m: float
    ) -> ClearanceGrid:
        """Exact clearance at the cell centres of ``bounds`` from a known map."""
        grid = ClearanceGrid.empty(bounds, cell_m, slack_m=cell_m * math.sqrt(0.5))
        grid.add_segments(world.segments, radius=np.inf)
        if world.circles.shape[0]:
            px, py = grid.centres()
            for cx, cy, r in world.circles:
                d = np.hypot(px - cx, py - cy) - r
                np.minimum(grid.clearance, d, out=grid.clearance)
        return grid

    @staticmethod
    def from_occupancy(
        occupied: BoolArray, origin_xy: tuple[float, float], cell_m: float
    ) -> ClearanceGrid:
        """Occupied cells are discs of radius ``cell_m/2`` at their centres (slack 0)."""
        occ = np.asarray(occupied, dtype=bool)
        grid = ClearanceGrid(origin_xy, cell_m, np.full(occ.shape, np.inf), 0.0)
        ii, jj = np.nonzero(occ)
        pts = np.stack([grid.ox + ii * cell_m, grid.oy + jj * cell_m], axis=1)
        grid.add_points(pts, radius=np.inf, point_radius=cell_m / 2.0)
        return grid

    def copy(self) -> ClearanceGrid:
        return ClearanceGrid((self.ox, self.oy), self.cell_m, self.clearance, self.slack_m)

    # --- geometry --------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return int(self.clearance.shape[0]), int(self.clearance.shape[1])

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        nx, ny = self.shape
        return self.ox, self.oy, self.ox + (nx - 1) * self.cell_m, self.oy + (ny - 1) * self.cell_m

    def centres(self) -> tuple[FloatArray, FloatArray]:
        nx, ny = self.shape
        px = self.ox + np.arange(nx)[:, None] * self.cell_m + np.zeros((1, ny))
        py = self.oy + np.arange(ny)[None, :] * self.cell_m + np.zeros((nx, 1))
        return px, py

    def index(self, x: float, y: float) -> tuple[int, int]:
        return (
            math.floor((x - self.ox) / self.cell_m + 0.5),
            math.floor((y - self.oy) / self.cell_m + 0.5),
        )

    def lookup(self, x: float, y: float) -> float:
        """Clearance of the nearest cell centre; −inf outside the grid."""
        i, j = self.index(x, y)
        nx, ny = self.shape
        if 0 <= i < nx and 0 <= j < ny:
            return float(self.clearance[i, j])
        return -math.inf

    # --- updates ---------------------------------------------------------------------
    def _patch(
        self, x0: float, y0: float, x1: float, y1: float, radius: float
    ) -> tuple[slice, slice]:
        nx, ny = self.shape
        if not math.isfinite(radius):
            return slice(0, nx), slice(0, ny)
        i0, j0 = self.index(min(x0, x1) - radius, min(y0, y1) - radius)
        i1, j1 = self.index(max(x0, x1) + radius, max(y0, y1) + radius)
        return slice(max(i0, 0), min(i1 + 1, nx)), slice(max(j0, 0), min(j1 + 1, ny))

    def add_segments(self, segments: Iterable[Iterable[float]], radius: float) -> None:
        """Lower the clearance for segment obstacles, within ``radius`` of each (inf: all)."""
        for seg in segments:
            s = np.asarray(list(seg), dtype=np.float64)
            si, sj = self._patch(s[0], s[1], s[2], s[3], radius)
            if si.start >= si.stop or sj.start >= sj.stop:
                continue
            px = self.ox + np.arange(si.start, si.stop)[:, None] * self.cell_m
            py = self.oy + np.arange(sj.start, sj.stop)[None, :] * self.cell_m
            px, py = np.broadcast_arrays(px, py)
            d = _segment_distance(px, py, s)
            np.minimum(self.clearance[si, sj], d, out=self.clearance[si, sj])

    def add_points(self, points: FloatArray, radius: float, point_radius: float = 0.0) -> None:
        """Lower the clearance for point obstacles (discs of ``point_radius``)."""
        for q in np.asarray(points, dtype=np.float64).reshape(-1, 2):
            si, sj = self._patch(q[0], q[1], q[0], q[1], radius)
            if si.start >= si.stop or sj.start >= sj.stop:
                continue
            px = self.ox + np.arange(si.start, si.stop)[:, None] * self.cell_m
            py = self.oy + np.arange(sj.start, sj.stop)[None, :] * self.cell_m
            d = np.hypot(px - q[0], py - q[1]) - point_radius
            np.minimum(self.clearance[si, sj], d, out=self.clearance[si, sj])


@dataclass(frozen=True, slots=True)
class SearchSettings:
    """What the two search stages need (built from :class:`HybridAStarParams`)."""

    inflation_m: float  # robot radius + safety margin: the configuration-space inflation
    robot_radius_m: float = 0.2
    heading_bins: int = 16
    max_turn_bins: int = 2  # a primitive turns by at most this many bins
    step_m: float = 0.15  # fine search cell; a primitive advances one cell (projected)
    turn_cost_per_rad: float = 0.3  # g: metres of cost per radian turned
    sharp_turn_rad: float = math.radians(45.0)  # a primitive turning more is a sharp manoeuvre
    sharp_turn_penalty_m: float = 0.5  # g: manoeuvre penalty per sharp turn
    proximity_cost_per_m: float = 1.0  # g: up to this much per metre close to obstacles ...
    preferred_clearance_m: float = 0.30  # ... robot surface closer than this to an obstacle
    goal_shot_m: float = 0.225  # a straight connection to the exact goal from this close
    max_expansions: int = 60_000
    coarse_cell_m: float = 0.4
    coarse_max_expansions: int = 40_000
    corridor_cells: int = 1  # the coarse path dilated by this many coarse cells


@dataclass(frozen=True, slots=True)
class PlannedPath:
    """Stage-2 result.

    ``states`` (N, 3): x, y, ψ of every search state from the start to the last state; each ψ
    is a heading-bin centre.  ``points`` (M, 2): the polyline to follow (the states' positions,
    then the goal when the last state is not on it — the final straight connection).
    """

    states: FloatArray
    points: FloatArray
    cost: float  # g at the goal (eq. 17), metres of cost
    length_m: float
    turn_rad: float  # total |Δψ| over the path
    expansions: int
    coarse_expansions: int
    used_corridor: bool


def coarse_graph(
    grid: ClearanceGrid,
    block: int,
    threshold_m: float,
    keep: tuple[tuple[int, int], ...] = (),
) -> tuple[BoolArray, BoolArray, tuple[tuple[int, int], ...]]:
    """Stage 1's graph: coarse cells of ``block`` × ``block`` grid cells.

    Each coarse cell is represented by one grid cell (its middle one, or the fine cell of a
    ``keep`` point such as the start or goal); it is free when that cell's clearance is at least
    ``threshold_m`` and a move to a neighbour is allowed when the clearance along the straight
    line between the two representatives stays at least ``threshold_m`` (so a thin wall between
    two free coarse cells cuts the move).  Returns (free, edges, the coarse cells of ``keep``).
    """
    nx, ny = grid.shape
    b = max(1, int(block))
    cx, cy = math.ceil(nx / b), math.ceil(ny / b)
    ri = np.minimum(np.arange(cx) * b + b // 2, nx - 1)
    rj = np.minimum(np.arange(cy) * b + b // 2, ny - 1)
    rep_i = np.repeat(ri[:, None], cy, axis=1)
    rep_j = np.repeat(rj[None, :], cx, axis=0)
    kept = []
    for fi, fj in keep:
        ci, cj = min(max(fi, 0), nx - 1) // b, min(max(fj, 0), ny - 1) // b
        rep_i[ci, cj], rep_j[ci, cj] = min(max(fi, 0), nx - 1), min(max(fj, 0), ny - 1)
        kept.append((ci, cj))
    clr = grid.clearance
    free: BoolArray = clr[rep_i, rep_j] >= threshold_m
    for ci, cj in kept:
        free[ci, cj] = True
    edges = np.zeros((cx, cy, len(NEIGHBOURS)), dtype=bool)
    ci_all, cj_all = np.meshgrid(np.arange(cx), np.arange(cy), indexing="ij")
    for d, (di, dj, _) in enumerate(NEIGHBOURS):
        ni, nj = ci_all + di, cj_all + dj
        inside = (ni >= 0) & (ni < cx) & (nj >= 0) & (nj < cy)
        ni_c, nj_c = np.clip(ni, 0, cx - 1), np.clip(nj, 0, cy - 1)
        ai, aj = rep_i, rep_j
        bi, bj = rep_i[ni_c, nj_c], rep_j[ni_c, nj_c]
        steps = int(max(np.max(np.abs(bi - ai)), np.max(np.abs(bj - aj)), 1))
        ok = inside.copy()
        for t in range(steps + 1):
            si = np.rint(ai + (bi - ai) * t / steps).astype(np.intp)
            sj = np.rint(aj + (bj - aj) * t / steps).astype(np.intp)
            c = clr[np.clip(si, 0, nx - 1), np.clip(sj, 0, ny - 1)]
            ok &= c >= threshold_m
        edges[:, :, d] = ok
    return free, edges, tuple(kept)


class _Primitives:
    """Per heading bin: the displacement of one projected step and its sample offsets."""

    def __init__(self, s: SearchSettings, sample_m: float) -> None:
        n = s.heading_bins
        self.bin_rad = 2.0 * math.pi / n
        self.heading = [k * self.bin_rad for k in range(n)]
        self.disp: list[tuple[float, float, float]] = []  # dx, dy, length
        self.samples: list[list[tuple[float, float]]] = []
        for k in range(n):
            c, si = math.cos(self.heading[k]), math.sin(self.heading[k])
            c = 0.0 if abs(c) < 1e-12 else c
            si = 0.0 if abs(si) < 1e-12 else si
            length = s.step_m / max(abs(c), abs(si))  # leaves its cell along the major axis
            dx, dy = length * c, length * si
            self.disp.append((dx, dy, length))
            m = max(1, math.ceil(length / sample_m))
            self.samples.append([(dx * t / m, dy * t / m) for t in range(1, m + 1)])


# Over 80 lines on purpose: the expansion loop keeps its tables and constants in locals of one
# frame — it runs once per expanded state, and a helper call per expansion is the search's cost.
def hybrid_astar_search(
    grid: ClearanceGrid,
    start: tuple[float, float],
    goal: tuple[float, float],
    settings: SearchSettings,
    corridor: tuple[set[tuple[int, int]], float, float, float] | None = None,
    coarse_expansions: int = 0,
) -> PlannedPath | None:
    """Stage 2: hybrid A* from ``start`` to ``goal`` (eq. 17).

    eq. 17:  f(n) = g(n) + h(n),
      g(n) = Σ (primitive length + turn_cost·|Δψ| + sharp-turn penalty + proximity penalty),
      h(n) = ‖n − goal‖ (Euclidean; admissible, as every primitive costs at least its length).

    States are continuous; a state whose key (step cell, heading bin) is already closed is
    dropped.  The start may take any heading (the omnidirectional robot needs no turn to set
    off).  A state within ``goal_shot_m`` of the goal with a free straight line to it is
    connected to the exact goal (cost as a primitive).  ``corridor`` = (coarse cells, coarse
    cell size, origin x, origin y): states outside those cells are dropped.  Returns ``None``
    when no path exists within ``max_expansions``.
    """
    s = settings
    required = s.inflation_m + grid.slack_m
    sample_m = min(grid.cell_m, s.step_m) / 2.0
    prims = _Primitives(s, sample_m)
    flat = grid.clearance.ravel().tolist()
    nx, ny = grid.shape
    ox, oy, inv = grid.ox, grid.oy, 1.0 / grid.cell_m
    sx, sy = start
    gx, gy = goal
    # start and goal may sit closer to a wall than required: near them, accept any sample at
    # least as clear as they are (the robot can always leave the way it came)
    c_start, c_goal = grid.lookup(sx, sy), grid.lookup(gx, gy)
    escape = required + s.step_m
    if c_goal < s.robot_radius_m - grid.slack_m:
        return None

    def clear_at(x: float, y: float) -> float:
        i = math.floor((x - ox) * inv + 0.5)
        j = math.floor((y - oy) * inv + 0.5)
        if 0 <= i < nx and 0 <= j < ny:
            return float(flat[i * ny + j])
        return -math.inf

    def need_at(x: float, y: float) -> float:
        need = required
        if c_start < need and math.hypot(x - sx, y - sy) < escape:
            need = min(need, c_start - 1e-9)
        if c_goal < need and math.hypot(x - gx, y - gy) < escape:
            need = min(need, c_goal - 1e-9)
        return need

    w_prox = s.proximity_cost_per_m
    pref = s.preferred_clearance_m
    r0 = s.robot_radius_m

    def segment_cost(x: float, y: float, pts: list[tuple[float, float]], length: float) -> float:
        """Proximity penalty along the samples, or −1 when a sample collides."""
        pen = 0.0
        for ddx, ddy in pts:
            qx, qy = x + ddx, y + ddy
            c = clear_at(qx, qy)
            if c < need_at(qx, qy):
                return -1.0
            if w_prox > 0.0:
                surf = c - r0
                if surf < pref:
                    pen += 1.0 - max(surf, 0.0) / pref
        return w_prox * pen * length / len(pts)

    def turn_cost(dpsi: float) -> float:
        a = abs(dpsi)
        return s.turn_cost_per_rad * a + (
            s.sharp_turn_penalty_m if a > s.sharp_turn_rad + 1e-9 else 0.0
        )

    def h(x: float, y: float) -> float:  # eq. 17's h(n)
        return math.hypot(gx - x, gy - y)

    step_inv = 1.0 / s.step_m

    def key(x: float, y: float, k: int) -> tuple[int, int, int]:
        return math.floor((x - sx) * step_inv + 0.5), math.floor((y - sy) * step_inv + 0.5), k

    if corridor is not None:
        cells, ccell, cox, coy = corridor

        def in_corridor(x: float, y: float) -> bool:
            return (
                math.floor((x - cox) / ccell + 0.5),
                math.floor((y - coy) / ccell + 0.5),
            ) in cells

    # node store: x, y, heading bin, g, parent
    xs: list[float] = []
    ys: list[float] = []
    ks: list[int] = []
    gs: list[float] = []
    par: list[int] = []
    heap: list[tuple[float, int, int, bool]] = []  # f, tie, node, is-goal-connection
    counter = 0
    n = s.heading_bins
    for k in range(n):
        xs.append(sx)
        ys.append(sy)
        ks.append(k)
        gs.append(0.0)
        par.append(-1)
        heap.append((h(sx, sy), counter, k, False))
        counter += 1
    heapq.heapify(heap)
    closed: set[tuple[int, int, int]] = set()
    best_g: dict[tuple[int, int, int], float] = {}
    expansions = 0
    bin_rad = prims.bin_rad
    while heap:
        f, _, idx, is_goal = heapq.heappop(heap)
        if is_goal:
            return _build_path(
                xs,
                ys,
                ks,
                par,
                idx,
                goal,
                f,
                bin_rad,
                expansions,
                coarse_expansions,
                corridor is not None,
            )
        x, y, k, g = xs[idx], ys[idx], ks[idx], gs[idx]
        kk = key(x, y, k)
        if kk in closed:
            continue
        closed.add(kk)
        expansions += 1
        if expansions > s.max_expansions:
            return None
        # connection to the exact goal
        dg = h(x, y)
        if dg <= s.goal_shot_m:
            if dg < 1e-9:
                heapq.heappush(heap, (g, counter, idx, True))
                counter += 1
            else:
                psi = math.atan2(gy - y, gx - x)
                m = max(1, math.ceil(dg / sample_m))
                pts = [((gx - x) * t / m, (gy - y) * t / m) for t in range(1, m + 1)]
                pc = segment_cost(x, y, pts, dg)
                if pc >= 0.0:
                    dpsi = math.atan2(
                        math.sin(psi - prims.heading[k]), math.cos(psi - prims.heading[k])
                    )
                    total = g + dg + turn_cost(dpsi) + pc
                    heapq.heappush(heap, (total, counter, idx, True))
                    counter += 1
        for dk in range(-s.max_turn_bins, s.max_turn_bins + 1):
            k2 = (k + dk) % n
            dx, dy, length = prims.disp[k2]
            x2, y2 = x + dx, y + dy
            k2key = key(x2, y2, k2)
            if k2key in closed:
                continue
            if corridor is not None and not in_corridor(x2, y2):
                continue
            pc = segment_cost(x, y, prims.samples[k2], length)
            if pc < 0.0:
                continue
            g2 = g + length + turn_cost(dk * bin_rad) + pc  # eq. 17's g: monotone increasing
            if g2 >= best_g.get(k2key, math.inf):
                continue
            best_g[k2key] = g2
            xs.append(x2)
            ys.append(y2)
            ks.append(k2)
            gs.append(g2)
            par.append(idx)
            heapq.heappush(heap, (g2 + h(x2, y2), counter, len(xs) - 1, False))  # f = g + h
            counter += 1
    return None


def _build_path(
    xs: list[float],
    ys: list[float],
    ks: list[int],
    par: list[int],
    idx: int,
    goal: tuple[float, float],
    cost: float,
    bin_rad: float,
    expansions: int,
    coarse_expansions: int,
    used_corridor: bool,
) -> PlannedPath:
    chain = [idx]
    while par[chain[-1]] >= 0:
        chain.append(par[chain[-1]])
    chain.reverse()
    states = np.array([[xs[i], ys[i], ks[i] * bin_rad] for i in chain], dtype=np.float64)
    states[:, 2] = np.arctan2(np.sin(states[:, 2]), np.cos(states[:, 2]))
    pts = states[:, :2]
    if math.hypot(pts[-1, 0] - goal[0], pts[-1, 1] - goal[1]) > 1e-9:
        pts = np.vstack([pts, np.array(goal, dtype=np.float64)[None, :]])
    seg = np.diff(pts, axis=0)
    length = float(np.sum(np.hypot(seg[:, 0], seg[:, 1]))) if seg.shape[0] else 0.0
    if seg.shape[0] >= 2:
        ang = np.arctan2(seg[:, 1], seg[:, 0])
        d = np.diff(ang)
        turn = float(np.sum(np.abs(np.arctan2(np.sin(d), np.cos(d)))))
    else:
        turn = 0.0
    return PlannedPath(
        states=states,
        points=pts,
        cost=float(cost),
        length_m=length,
        turn_rad=turn,
        expansions=expansions,
        coarse_expansions=coarse_expansions,
        used_corridor=used_corridor,
    )
