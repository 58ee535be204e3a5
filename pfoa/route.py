"""The route layer: a route on the robot's own certainty grid, and a look-ahead point on it.

PFOA's equations stay the local layer that keeps clearance; this layer only says where the
attraction (eq. 7) pulls: toward a point ``lookahead_m`` ahead on a route to the goal instead of
straight at the goal.  Everything comes from the robot's own certainty grid (eq. 10) — never from
a map of the scene:

* **memory**: the grid is a rolling window around the robot that forgets (ray clearing, time
  decay); the layer keeps, in field cells, which cells it has seen occupied (CV ≥
  ``occupied_cv``).  A cell the window shows occupied is remembered; a remembered cell is
  forgotten only when the window shows it free within ``forget_radius_m`` of the robot (a mover
  that went away).  Cells never seen count as free.
* **inflation**: a cell is blocked when an occupied cell's centre lies closer than the robot's
  radius + ``margin_m`` to its centre (kept incrementally: a count per cell, raised and lowered
  by a disc as cells become occupied and free).  Near the start and the goal only the radius
  counts, so a robot close to a wall can still leave; when the margin closes every way, the
  route is planned once more with the radius alone.
* **route**: the shared 8-connected A* (:class:`pfoa.search.GridAStar`) on the blocked map of the
  start/goal box + ``padding_m``, spread over steps (at most ``expansions_per_step`` node
  expansions per :meth:`RouteLayer.target`); the old route is followed meanwhile.
* **replanning**: when a cell ahead on the route becomes blocked (new hits), when progress along
  the route stalls (less than ``stall_progress_m`` in ``stall_window_s``; the route just ahead
  is then avoided for ``stall_block_s``), when the robot strays more than ``deviation_m`` from
  it, when the goal moves, and every ``replan_period_s``.
* **look-ahead point**: the point ``lookahead_m`` ahead of the robot's (monotone) progress along
  the route, brought closer (to ¾, ½, ¼ of it) while the straight line to it crosses a blocked
  cell; the goal itself when there is no route.
"""

from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pfoa.fields import ParamGroup, param
from pfoa.grid import CertaintyGrid
from pfoa.search import GridAStar, Polyline

__all__ = ["RouteLayer", "RouteParams"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]
CountArray = npt.NDArray[np.int32]


@dataclass(frozen=True, slots=True)
class RouteParams(ParamGroup):
    """Parameters of :class:`RouteLayer` (units in the names)."""

    # the planner's route stage is present (the navigator; not the paper's)
    enabled: bool = param(False, "switch")
    # the heading control (eqs. 3-6) turns the body toward the look-ahead point (ray 0 looks
    # along the route, into an opening it turns through); False: toward the goal
    head_to_target: bool = param(True, "switch")
    # the repulsion (eq. 14's F'_rep) loses its part that pushes back along the direction to
    # the look-ahead point (the sides of an opening still push; its mouth no longer holds)
    pass_through: bool = param(True, "switch")
    # blocked: closer than robot radius + this to an occupied cell centre
    margin_m: float = param(0.05, "non_negative")
    occupied_cv: float = param(0.1, "positive")  # a cell at or above this certainty is occupied
    # the attraction's target: this far ahead along the route
    lookahead_m: float = param(0.8, "positive")
    padding_m: float = param(2.0, "non_negative")  # planning area: the start/goal box + this
    # replan at least this often (0: only on the triggers)
    replan_period_s: float = param(2.0, "non_negative")
    # stalled: less than stall_progress_m along the route ...
    stall_window_s: float = param(3.0, "positive")
    stall_progress_m: float = param(0.2, "non_negative")  # ... within stall_window_s
    # after a stall, the route ahead is avoided this wide ...
    stall_block_radius_m: float = param(0.3, "non_negative")
    # ... around the point this far ahead of the robot ...
    stall_block_ahead_m: float = param(0.5, "non_negative")
    # ... for this long (0 radius: no avoidance, only a replan)
    stall_block_s: float = param(15.0, "non_negative")
    # the route's price on closeness: a step costs its length × (1 + w·P/(1 + P)), P = Σ over
    # occupied cells of (1 − d/(inflation + reach))⁺ — routes keep off walls, through the middle
    # of openings (0 weight: shortest routes, hugging the inflation)
    proximity_weight: float = param(2.0, "non_negative")
    proximity_reach_m: float = param(0.5, "non_negative")
    deviation_m: float = param(0.6, "positive")  # replan when farther than this from the route
    # A* node expansions per call (the search spreads over calls)
    expansions_per_step: int = param(60, "positive_count")
    # a search expanding more gives up (no route: aim at the goal)
    max_expansions: int = param(40_000, "positive_count")
    # weighted A*: the route is at most this × the shortest
    heuristic_weight: float = param(1.5, "at_least_one")
    # a remembered cell the window shows free this near is forgotten
    forget_radius_m: float = param(1.2, "positive")
    # ... checked this often (new hits are remembered every step)
    forget_period_s: float = param(0.25, "non_negative")
    # the field-cell memory grows by this beyond what it must hold
    memory_margin_cells: int = param(32, "positive_count")


def _disc(radius_cells: float, half: int) -> CountArray:
    """(2·half+1)² kernel: 1 where a cell centre is closer than ``radius_cells`` to the middle."""
    d = np.arange(-half, half + 1)
    k: CountArray = (np.hypot(d[:, None], d[None, :]) < radius_cells).astype(np.int32)
    return k


def _corners(pts: FloatArray) -> FloatArray:
    """The polyline's end points and the points where its direction changes (same path, fewer
    segments for the per-step projection)."""
    if pts.shape[0] <= 2:
        return pts
    d = np.diff(pts, axis=0)
    turn = np.abs(d[1:, 0] * d[:-1, 1] - d[1:, 1] * d[:-1, 0]) > 1e-12
    turn |= (d[1:] * d[:-1]).sum(axis=1) <= 0.0
    keep = np.concatenate([[True], turn, [True]])
    out: FloatArray = pts[keep]
    return out


class _Memory:
    """Field cells seen occupied, and per cell how many of them block it (two inflations).

    Arrays are indexed by field cell (i, j) − ``origin``; they grow when asked to hold more.
    """

    __slots__ = (
        "asked",
        "body",
        "infl",
        "infl_offsets",
        "k_body",
        "k_infl",
        "k_infl_core",
        "k_prox",
        "margin",
        "occ",
        "oi",
        "oj",
        "pending",
        "prox",
        "r",
        "win_asked",
    )

    def __init__(
        self, inflation_cells: float, body_cells: float, prox_cells: float, margin: int
    ) -> None:
        self.r = max(math.ceil(inflation_cells), math.ceil(body_cells), math.ceil(prox_cells), 1)
        self.k_infl = _disc(inflation_cells, self.r)
        self.k_body = _disc(body_cells, self.r)
        # the offsets (di, dj) of the cells an occupied cell blocks (its inflation disc)
        self.infl_offsets: list[tuple[int, int]] = [
            (int(a) - self.r, int(b) - self.r) for a, b in np.argwhere(self.k_infl > 0)
        ]
        # the inflation kernel's non-zero core, (2·ri + 1)² round the middle: a stamp adds it
        # alone (the zeros round it change no count)
        ri = max((max(abs(a), abs(b)) for a, b in self.infl_offsets), default=0)
        self.k_infl_core: CountArray = self.k_infl[
            self.r - ri : self.r + ri + 1, self.r - ri : self.r + ri + 1
        ].copy()
        d = np.arange(-self.r, self.r + 1)
        dist = np.hypot(d[:, None], d[None, :])
        # proximity: Σ over occupied cells of (1 − d/reach)⁺ (0 when reach is 0)
        self.k_prox: FloatArray = (
            np.maximum(1.0 - dist / prox_cells, 0.0) if prox_cells > 0.0 else np.zeros_like(dist)
        )
        self.margin = margin
        self.oi = self.oj = 0
        self.occ: BoolArray = np.zeros((0, 0), dtype=bool)  # seen occupied (memory)
        self.infl: CountArray = np.zeros((0, 0), dtype=np.int32)  # occupied within inflation
        self.body: CountArray = np.zeros((0, 0), dtype=np.int32)  # occupied within the radius
        self.prox: FloatArray = np.zeros((0, 0))  # proximity to occupied cells (weighted)
        # stamps (i, j, sign) not yet in body and prox: only a search reads those (flush)
        self.pending: list[tuple[int, int, int]] = []
        # what the layer has asked to hold (each already held: asking again inside is a no-op):
        # the start/goal box's bounds (min x, min y, max x, max y, m), the window centres' cells
        self.asked = (math.inf, math.inf, -math.inf, -math.inf)
        self.win_asked = (0, 0, -1, -1, 0)  # (min i, min j, max i, max j, window cells)

    def cover(self, i0: int, j0: int, i1: int, j1: int) -> None:
        """Make the arrays hold field cells [i0, i1) × [j0, j1) (and a kernel radius around)."""
        r = self.r
        i0, j0, i1, j1 = i0 - r, j0 - r, i1 + r, j1 + r
        nx, ny = self.occ.shape
        if nx and self.oi <= i0 and self.oj <= j0 and i1 <= self.oi + nx and j1 <= self.oj + ny:
            return
        m = self.margin
        if nx:
            i0, j0 = min(i0, self.oi), min(j0, self.oj)
            i1, j1 = max(i1, self.oi + nx), max(j1, self.oj + ny)
        ni, nj = i0 - m, j0 - m
        shape = (i1 - i0 + 2 * m, j1 - j0 + 2 * m)
        a, b = self.oi - ni, self.oj - nj
        for name in ("occ", "infl", "body", "prox"):
            old = getattr(self, name)
            new = np.zeros(shape, dtype=old.dtype)
            new[a : a + nx, b : b + ny] = old
            setattr(self, name, new)
        self.oi, self.oj = ni, nj

    def stamp(self, i: int, j: int, sign: int) -> None:
        """Add (sign +1) or remove (−1) occupied cell (i, j)'s disc in the counts: in ``infl``
        now, in ``body`` and ``prox`` at the next :meth:`flush` (in the same order, so the float
        sums in ``prox`` come out the same)."""
        k = self.k_infl_core
        r = k.shape[0] // 2
        a, b = i - self.oi, j - self.oj
        win = (slice(a - r, a + r + 1), slice(b - r, b + r + 1))
        if sign > 0:
            self.infl[win] += k
        else:
            self.infl[win] -= k
        self.pending.append((i, j, sign))

    def flush(self) -> None:
        """Bring ``body`` and ``prox`` up to date with every stamp so far (before reading them)."""
        r = self.r
        for i, j, sign in self.pending:
            a, b = i - self.oi, j - self.oj
            win = (slice(a - r, a + r + 1), slice(b - r, b + r + 1))
            if sign > 0:
                self.body[win] += self.k_body
                self.prox[win] += self.k_prox
            else:
                self.body[win] -= self.k_body
                self.prox[win] -= self.k_prox
        self.pending.clear()


class RouteLayer:
    """A route on the robot's own certainty grid; :meth:`target` gives the look-ahead point.

    ``robot_radius_m``: the robot's radius (the inflation is it + ``margin_m``).  The layer reads
    only the :class:`~pfoa.grid.CertaintyGrid` it is given, with the pose and the goal.
    """

    def __init__(self, params: RouteParams | None = None, *, robot_radius_m: float = 0.2) -> None:
        self.params = p = params if params is not None else RouteParams()
        if not (math.isfinite(robot_radius_m) and robot_radius_m > 0.0):
            raise ValueError(f"robot_radius_m must be finite and > 0, got {robot_radius_m!r}")
        self.robot_radius_m = float(robot_radius_m)
        self.inflation_m = self.robot_radius_m + p.margin_m
        self._cell_m: float | None = None
        self._disc_cache: BoolArray | None = None
        self.reset()

    # --- state -----------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the memory, the route, the search and the progress."""
        self._mem: _Memory | None = None
        self._goal: tuple[float, float] | None = None
        self._line: Polyline | None = None
        self._route_idx: tuple[IntArray, IntArray] = (
            np.zeros(0, dtype=np.intp),
            np.zeros(0, dtype=np.intp),
        )
        self._route_counts: CountArray = np.zeros(0, dtype=np.int32)
        self._route_arc: FloatArray = np.zeros(0)
        self._route_origin = (0, 0)
        self._corners: list[tuple[float, float]] = []  # the route's corners, as plain floats
        self._corner_arc: list[float] = []  # arc length at each corner
        self._length_m = 0.0  # the route's length (its last corner's arc length)
        self._segs: list[tuple[float, float, float, float, float, float]] = []
        self._full_check = True  # the next blocked-route check looks at the whole route
        # route cell (field i, j) → its index along the route, and each index's arc length
        self._route_at: dict[tuple[int, int], int] = {}
        self._route_arc_list: list[float] = []
        self._new_cells: list[tuple[int, int]] = []  # cells that became occupied this call
        self._forget_s = -math.inf  # when the forgetting was last checked
        self._s = 0.0  # progress along the route (m), monotone
        # (route left, time): the last time what remains of the route (whichever route) shrank
        # by stall_progress_m; kept across replans, reset with the goal
        self._best = (math.inf, -math.inf)
        self._search: GridAStar | None = None
        self._search_box: tuple[int, int] = (0, 0)  # field cell of the search array's [0, 0]
        self._search_counts: CountArray = np.zeros((0, 0), dtype=np.int32)
        self._search_relaxed = False  # the search uses the radius alone (the margin closed all)
        self._search_goal = (0.0, 0.0)
        self._pending = False  # a replan is wanted (started at the next call)
        self._last_plan_s = -math.inf
        self._marks: list[tuple[float, IntArray, IntArray]] = []  # (expiry, i, j) avoided cells
        self.plan_count = 0  # searches started since reset
        self.route_count = 0  # routes adopted since reset
        self.fail_count = 0  # searches that found no route since reset
        self.last_reason = ""  # why the latest search was started

    @property
    def route(self) -> FloatArray | None:
        """The route being followed, (N, 2) field points from its start to the goal (its corners),
        or None."""
        return None if self._line is None else self._line.points

    @property
    def route_cells(self) -> FloatArray | None:
        """The centres of the route's grid cells, (N, 2) field points, or None."""
        if self._line is None or self._cell_m is None:
            return None
        ii, jj = self._route_idx
        i0, j0 = self._route_origin
        out: FloatArray = (np.stack([ii + i0, jj + j0], axis=1) + 0.5) * self._cell_m
        return out

    @property
    def searching(self) -> bool:
        return self._search is not None

    @property
    def progress_m(self) -> float:
        return self._s

    # --- the step --------------------------------------------------------------------
    def target(
        self,
        grid: CertaintyGrid,
        pose: tuple[float, float, float] | tuple[float, float],
        goal: tuple[float, float],
        time_s: float,
    ) -> tuple[float, float]:
        """Update from ``grid``, replan if needed, and return the look-ahead point (x, y)."""
        p = self.params
        x, y = float(pose[0]), float(pose[1])
        gx, gy = float(goal[0]), float(goal[1])
        if grid.center_cell is None:
            return gx, gy
        mem = self._memory(grid)
        self._ensure_box(mem, grid.cell_size_m, x, y, gx, gy)
        self._sync(mem, grid, time_s)
        if self._goal is None or math.hypot(gx - self._goal[0], gy - self._goal[1]) > 1e-3:
            self._goal = (gx, gy)
            self._best = (math.inf, time_s)
            self._drop_route()
            self._marks.clear()
            self._request("goal", time_s)
        if self._marks:
            self._marks = [m for m in self._marks if m[0] > time_s]
        if self._line is not None:
            s, dev = self._project(x, y, self._s, 2.0 * p.lookahead_m + p.deviation_m)
            self._s = s
            left = self._length_m - s  # what remains of the route: the progress measure
            if left <= self._best[0] - p.stall_progress_m:
                self._best = (left, time_s)
            if self._blocked(mem):
                self._request("blocked", time_s)
            elif dev > p.deviation_m:
                self._request("deviation", time_s)
            elif time_s - self._best[1] > p.stall_window_s and self._search is None:
                self._mark_stall(mem, time_s)
                self._best = (self._length_m - self._s, time_s)
                self._request("stall", time_s)
            elif p.replan_period_s > 0.0 and time_s - self._last_plan_s >= p.replan_period_s:
                self._request("period", time_s)
        elif self._search is None and time_s - self._last_plan_s >= max(p.replan_period_s, 0.5):
            self._request("retry", time_s)
        # a search is set up in one call and advanced in the next ones (two costs, two steps)
        if self._pending and self._search is None:
            self._start_search(mem, grid.cell_size_m, x, y, gx, gy, time_s)
        elif self._search is not None:
            self._advance(mem, grid.cell_size_m, x, y, time_s)
        if self._line is None:
            return gx, gy
        return self._lookahead(mem, grid.cell_size_m, x, y)

    # --- memory ----------------------------------------------------------------------
    def _memory(self, grid: CertaintyGrid) -> _Memory:
        cs = grid.cell_size_m
        if self._mem is None or self._cell_m != cs:
            self._cell_m = cs
            p = self.params
            self._mem = _Memory(
                self.inflation_m / cs,
                self.robot_radius_m / cs,
                (self.inflation_m + p.proximity_reach_m) / cs,
                p.memory_margin_cells,
            )
        return self._mem

    def _ensure_box(
        self, mem: _Memory, cs: float, x: float, y: float, gx: float, gy: float
    ) -> None:
        lx, ly, hx, hy = min(x, gx), min(y, gy), max(x, gx), max(y, gy)
        a = mem.asked
        if a[0] <= lx and a[1] <= ly and hx <= a[2] and hy <= a[3]:
            return  # inside boxes asked for before (floor is monotone): held already
        mem.asked = (min(a[0], lx), min(a[1], ly), max(a[2], hx), max(a[3], hy))
        pad = self.params.padding_m + self.params.lookahead_m
        i0 = math.floor((lx - pad) / cs)
        j0 = math.floor((ly - pad) / cs)
        i1 = math.floor((hx + pad) / cs) + 1
        j1 = math.floor((hy + pad) / cs) + 1
        mem.cover(i0, j0, i1, j1)

    def _sync(self, mem: _Memory, grid: CertaintyGrid, time_s: float) -> None:
        """The window's occupied cells into the memory.

        A cell the window shows occupied is remembered: a cell becomes occupied only where a ray
        hits, so only the cells hit since the last call (:meth:`CertaintyGrid.take_hits`) are
        looked at.  A remembered cell is forgotten only when the window shows it free within
        ``forget_radius_m`` of the robot, where the rays see it (a mover that went away), looked
        at every ``forget_period_s``; farther away the memory keeps it, whatever the window's
        forgetting (time decay, grazing rays) did to it.
        """
        assert grid.center_cell is not None
        w = grid.window_cells
        h = w // 2
        ci, cj = grid.center_cell
        a0, b0, a1, b1, wa = mem.win_asked
        if not (wa == w and a0 <= ci <= a1 and b0 <= cj <= b1):
            mem.cover(ci - h, cj - h, ci - h + w, cj - h + w)
            if wa == w:
                mem.win_asked = (min(a0, ci), min(b0, cj), max(a1, ci), max(b1, cj), w)
            else:
                mem.win_asked = (ci, cj, ci, cj, w)
        a, b = ci - h - mem.oi, cj - h - mem.oj
        thr = self.params.occupied_cv
        occ = mem.occ
        cv = grid.cv
        i0, j0 = ci - h, cj - h  # the window's origin cell
        new = self._new_cells
        new.clear()
        for fi, fj in grid.take_hits():
            wi, wj = fi - i0, fj - j0
            if 0 <= wi < w and 0 <= wj < w and cv.item(wi, wj) >= thr:
                i, j = fi - mem.oi, fj - mem.oj
                if not occ.item(i, j):
                    occ[i, j] = True
                    mem.stamp(fi, fj, +1)
                    new.append((fi, fj))
        if time_s - self._forget_s < self.params.forget_period_s:
            return
        self._forget_s = time_s
        cs = grid.cell_size_m
        n = min(math.ceil(self.params.forget_radius_m / cs), h - 1)
        near = occ[a + h - n : a + h + n + 1, b + h - n : b + h + n + 1]
        if not np.count_nonzero(near):
            return  # nothing remembered near: nothing to forget
        gone = near & (grid.cv[h - n : h + n + 1, h - n : h + n + 1] < thr)
        gone &= self._forget_disc(n, cs)
        flat = np.flatnonzero(gone)
        if flat.size == 0:
            return
        ii, jj = np.divmod(flat, 2 * n + 1)
        for i, j in zip((ii + a + h - n).tolist(), (jj + b + h - n).tolist(), strict=True):
            occ[i, j] = False
            mem.stamp(i + mem.oi, j + mem.oj, -1)

    def _forget_disc(self, n: int, cs: float) -> BoolArray:
        if self._disc_cache is None or self._disc_cache.shape[0] != 2 * n + 1:
            d = np.arange(-n, n + 1)
            self._disc_cache = np.hypot(d[:, None], d[None, :]) * cs <= self.params.forget_radius_m
        return self._disc_cache

    # --- triggers --------------------------------------------------------------------
    def _request(self, reason: str, time_s: float) -> None:
        if not self._pending and self._search is None:
            self.last_reason = reason
        self._pending = True
        self._last_plan_s = time_s

    def _blocked(self, mem: _Memory) -> bool:
        """A route cell ahead is blocked by more occupied cells than when it was planned.

        Checked in full on the first call after a route is adopted (cells seen while it was
        searched for), then only round the cells that became occupied since the last call.
        """
        ii, jj = self._route_idx
        if ii.size == 0 or not (self._full_check or self._new_cells):
            return False
        k0 = max(0, min(bisect.bisect_right(self._route_arc_list, self._s) - 1, ii.size - 1))
        if self._full_check:
            self._full_check = False
            di, dj = self._route_origin[0] - mem.oi, self._route_origin[1] - mem.oj
            now = mem.infl[ii[k0:] + di, jj[k0:] + dj]
            return bool(np.count_nonzero(now > self._route_counts[k0:]))
        at = self._route_at
        for ci, cj in self._new_cells:
            for di, dj in mem.infl_offsets:
                k = at.get((ci + di, cj + dj))
                if k is not None and k >= k0:
                    return True
        return False

    def _mark_stall(self, mem: _Memory, time_s: float) -> None:
        """Avoid the route just ahead of a stall for ``stall_block_s`` (field cells)."""
        p = self.params
        if p.stall_block_radius_m <= 0.0 or p.stall_block_s <= 0.0 or self._line is None:
            return
        assert self._cell_m is not None
        cs = self._cell_m
        qx, qy = self._line.point_at(self._s + p.stall_block_ahead_m)
        ci, cj = math.floor(qx / cs), math.floor(qy / cs)
        rad = p.stall_block_radius_m / cs
        n = math.ceil(rad)
        d = np.arange(-n, n + 1)
        di, dj = np.meshgrid(d, d, indexing="ij")
        keep = np.hypot(di, dj) <= rad
        self._marks.append((time_s + p.stall_block_s, ci + di[keep], cj + dj[keep]))

    # --- search ----------------------------------------------------------------------
    def _drop_route(self) -> None:
        self._line = None
        self._route_idx = (np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp))
        self._route_counts = np.zeros(0, dtype=np.int32)
        self._search = None
        self._s = 0.0

    def _free_map(
        self, mem: _Memory, cs: float, x: float, y: float, gx: float, gy: float, relaxed: bool
    ) -> tuple[
        BoolArray, FloatArray | None, CountArray, tuple[int, int], tuple[int, int], tuple[int, int]
    ]:
        """The search's free map over the start/goal box + padding, its counts, and the cells
        of its corner, the start and the goal (array indices)."""
        i0, j0, i1, j1 = self._box(mem, cs, x, y, gx, gy)
        mem.flush()
        box = (slice(i0 - mem.oi, i1 - mem.oi), slice(j0 - mem.oj, j1 - mem.oj))
        counts = mem.infl[box].copy()
        body = mem.body[box]
        prox = mem.prox[box]
        w = self.params.proximity_weight
        cost: FloatArray | None = None
        if w > 0.0:
            pos = np.maximum(prox, 0.0)
            cost = w * pos / (1.0 + pos)
        free: BoolArray = (body == 0) if relaxed else (counts == 0)
        for _, mi, mj in self._marks:
            ok = (mi >= i0) & (mi < i1) & (mj >= j0) & (mj < j1)
            free[mi[ok] - i0, mj[ok] - j0] = False
        start = (math.floor(x / cs) - i0, math.floor(y / cs) - j0)
        goal = (math.floor(gx / cs) - i0, math.floor(gy / cs) - j0)
        # near the start and the goal only the radius counts (a robot close to a wall can leave)
        esc = self.inflation_m / cs + 1.0
        n = math.ceil(esc)
        for ci, cj in (start, goal):
            a0, b0 = max(ci - n, 0), max(cj - n, 0)
            a1, b1 = min(ci + n + 1, free.shape[0]), min(cj + n + 1, free.shape[1])
            if a0 >= a1 or b0 >= b1:
                continue
            da = np.arange(a0, a1)[:, None] - ci
            db = np.arange(b0, b1)[None, :] - cj
            near = np.hypot(da, db) <= esc
            free[a0:a1, b0:b1] |= near & (body[a0:a1, b0:b1] == 0)
        if 0 <= start[0] < free.shape[0] and 0 <= start[1] < free.shape[1]:
            free[start] = True
        return free, cost, counts, (i0, j0), start, goal

    def _box(
        self, mem: _Memory, cs: float, x: float, y: float, gx: float, gy: float
    ) -> tuple[int, int, int, int]:
        """Field cells [i0, i1) × [j0, j1) searched: the start/goal box and every cell seen
        occupied, + ``padding_m`` (so a route can always go round what was seen), within the
        memory."""
        pad = self.params.padding_m
        i0 = math.floor((min(x, gx) - pad) / cs)
        j0 = math.floor((min(y, gy) - pad) / cs)
        i1 = math.floor((max(x, gx) + pad) / cs) + 1
        j1 = math.floor((max(y, gy) + pad) / cs) + 1
        rows = np.flatnonzero(mem.occ.any(axis=1))
        if rows.size:
            cols = np.flatnonzero(mem.occ.any(axis=0))
            n = math.ceil(pad / cs)
            i0, i1 = min(i0, int(rows[0]) + mem.oi - n), max(i1, int(rows[-1]) + mem.oi + n + 1)
            j0, j1 = min(j0, int(cols[0]) + mem.oj - n), max(j1, int(cols[-1]) + mem.oj + n + 1)
        nx, ny = mem.occ.shape
        i0, j0 = max(i0, mem.oi), max(j0, mem.oj)
        return i0, j0, min(i1, mem.oi + nx), min(j1, mem.oj + ny)

    def _start_search(
        self, mem: _Memory, cs: float, x: float, y: float, gx: float, gy: float, time_s: float
    ) -> None:
        self._pending = False
        self._last_plan_s = time_s
        self._begin(mem, cs, x, y, gx, gy, relaxed=False)

    def _begin(
        self, mem: _Memory, cs: float, x: float, y: float, gx: float, gy: float, *, relaxed: bool
    ) -> None:
        p = self.params
        free, cost, counts, corner, start, goal = self._free_map(mem, cs, x, y, gx, gy, relaxed)
        self._search = GridAStar(
            free, start, goal, p.max_expansions, heuristic_weight=p.heuristic_weight, cost=cost
        )
        self._search_box = corner
        self._search_counts = counts
        self._search_relaxed = relaxed
        self._search_goal = (gx, gy)
        self.plan_count += 1

    def _advance(self, mem: _Memory, cs: float, x: float, y: float, time_s: float) -> None:
        search = self._search
        assert search is not None
        if not search.advance(self.params.expansions_per_step):
            return
        self._search = None
        res = search.result
        if res is None:
            self.fail_count += 1
            if not self._search_relaxed:  # the margin closes every way: the radius alone
                gx, gy = self._search_goal
                self._begin(mem, cs, x, y, gx, gy, relaxed=True)
            elif self._marks:  # the avoided cells close every way: forget them
                self._marks.clear()
                self._pending = True
            else:
                self._drop_route()
            return
        cells = np.asarray(res.cells, dtype=np.intp).reshape(-1, 2)
        i0, j0 = self._search_box
        pts = (cells + np.array([i0, j0]) + 0.5) * cs
        pts[-1] = self._search_goal
        self._line = Polyline(_corners(pts))
        self._corners = [(float(u), float(v)) for u, v in self._line.points.tolist()]
        self._corner_arc = self._line.cum.tolist()
        self._length_m = self._corner_arc[-1]
        # per segment k (corner k to k + 1): its start, direction, squared length and length
        self._segs = []
        for (ax, ay), (bx, by) in itertools.pairwise(self._corners):
            ex, ey = bx - ax, by - ay
            ee = max(ex * ex + ey * ey, 1e-18)
            self._segs.append((ax, ay, ex, ey, ee, math.sqrt(ee)))
        self._route_idx = (cells[:, 0].copy(), cells[:, 1].copy())
        fi, fj = (cells[:, 0] + i0).tolist(), (cells[:, 1] + j0).tolist()
        self._route_at = {(u, v): k for k, (u, v) in enumerate(zip(fi, fj, strict=True))}
        self._full_check = True
        self._route_counts = self._search_counts[cells[:, 0], cells[:, 1]].copy()
        self._route_arc = Polyline(pts).cum  # arc length at each route cell
        self._route_arc_list = self._route_arc.tolist()
        self._route_origin = (i0, j0)
        self._s, _ = self._project(x, y, 0.0, 2.0 * self.params.lookahead_m + 1.0)
        if not math.isfinite(self._best[0]):
            self._best = (self._line.length_m - self._s, time_s)
        self.route_count += 1

    # --- look-ahead ------------------------------------------------------------------
    def _project(self, x: float, y: float, from_s: float, window_m: float) -> tuple[float, float]:
        """:meth:`Polyline.project` on the route's corners in plain floats (a few segments: a
        Python loop costs less than numpy's per-call overhead)."""
        pts, cum = self._corners, self._corner_arc
        if len(pts) < 2:
            return from_s, math.hypot(pts[0][0] - x, pts[0][1] - y)
        lo = max(0, min(bisect.bisect_right(cum, from_s) - 1, len(pts) - 2))
        hi = max(lo + 1, min(bisect.bisect_right(cum, from_s + window_m), len(pts) - 1))
        best_d, best_s = math.inf, from_s
        segs = self._segs
        for k in range(lo, hi):
            ax, ay, ex, ey, ee, le = segs[k]
            u = min(max(((x - ax) * ex + (y - ay) * ey) / ee, 0.0), 1.0)
            d = math.hypot(ax + u * ex - x, ay + u * ey - y)
            if d < best_d:
                best_d, best_s = d, cum[k] + u * le
        return max(from_s, best_s), best_d

    def _point_at(self, s: float) -> tuple[float, float]:
        """:meth:`Polyline.point_at` on the corners in plain floats."""
        pts, cum = self._corners, self._corner_arc
        if s >= cum[-1]:
            return pts[-1]
        i = max(0, bisect.bisect_right(cum, s) - 1)
        seg = cum[i + 1] - cum[i]
        t = (s - cum[i]) / seg if seg > 0.0 else 0.0
        (ax, ay), (bx, by) = pts[i], pts[i + 1]
        return ax + t * (bx - ax), ay + t * (by - ay)

    def _lookahead(self, mem: _Memory, cs: float, x: float, y: float) -> tuple[float, float]:
        """The point lookahead_m ahead on the route, closer while the line to it is blocked."""
        la = self.params.lookahead_m
        skip = self.inflation_m  # the robot's own surroundings may be blocked (near a wall)
        oi, oj = mem.oi, mem.oj
        # a memoryview reads one cell in a third of numpy's time (same values, same indexing)
        box = mem.infl
        infl = box.data
        floor, step = math.floor, 0.5 * cs
        q = (x, y)
        for frac in (1.0, 0.75, 0.5, 0.25):
            q = self._point_at(self._s + frac * la)
            dx, dy = q[0] - x, q[1] - y
            dist = math.hypot(dx, dy)
            if dist <= skip:
                return q
            n = math.ceil((dist - skip) / step)
            ux, uy = dx / dist, dy / dist
            # the samples' cells lie between the first's and the last's (each coordinate is
            # monotone in t, rounding included): nothing there, nothing on the line
            t = skip + (n - 1) * step
            ia, ja = floor((x + skip * ux) / cs) - oi, floor((y + skip * uy) / cs) - oj
            ib, jb = floor((x + t * ux) / cs) - oi, floor((y + t * uy) / cs) - oj
            i0, j0 = min(ia, ib), min(ja, jb)
            # (np.count_nonzero: ndarray.any's answer at a third of its cost on small slices)
            if (
                i0 >= 0
                and j0 >= 0
                and not np.count_nonzero(box[i0 : max(ia, ib) + 1, j0 : max(ja, jb) + 1])
            ):
                return q
            for k in range(n):
                t = skip + k * step
                if infl[floor((x + t * ux) / cs) - oi, floor((y + t * uy) / cs) - oj]:
                    break
            else:
                return q
        return q
