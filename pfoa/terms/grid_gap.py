"""Eq. 8 for the certain grid cells that fall between the IR rays (paper-notes P9, P10).

The rays are 40° apart: a wall's tip between two of them is invisible to eq. 8.  The nearest
certain cells (CV ≥ ``occupied_cv``, hit within ``max_age_s``) within ``reach_m`` of the
robot's surface add eq. 8 terms when the ray nearest each cell's bearing reads farther than it:
the ray passes beside the cell, so eq. 8 misses it.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from pfoa.context import StepContext
from pfoa.equations import eq8_magnitude
from pfoa.grid import CertaintyGrid
from pfoa.histogram import PolarHistogram
from pfoa.params import PFOAParams
from pfoa.sums import array_sum

__all__ = ["GridGapRepulsion"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


class GridGapRepulsion:
    """The gap-filling term as a soft nearest cell.

    The certain cells within ``blend_m`` of the nearest one (surface distance d) share the term:
    weights w = 1 − (d − d_near)/blend, normalised; each cell brings its eq. 8 term
    k_rep·(1/d − 1/d₀)/d² along its direction (d ≥ d_min, 0 beyond d₀), or none when the ray
    nearest its bearing sees it (eq. 8 has it already):
    F_grid = Σᵢ wᵢ·k_rep·(1/dᵢ − 1/d₀)/dᵢ²·r̂ᵢ / Σᵢ wᵢ;
    when a ray sees a nearest cell itself there is no term at all.  Two corners of a gap's
    mouth at (almost) the same distance push about equally, so their sideways parts cancel,
    and a cell gains or loses its share gradually as the robot moves.

    Reads the grid's cells near the robot (the histogram's cells within reach).
    """

    __slots__ = (
        "_blend_m",
        "_cell_m",
        "_d0_m",
        "_d_min_m",
        "_grid",
        "_hist",
        "_k_rep",
        "_max_age_s",
        "_n_ir",
        "_near",
        "_near_dx",
        "_near_dx_list",
        "_near_dy",
        "_near_dy_list",
        "_near_flat",
        "_near_flat_list",
        "_occupied_cv",
        "_radius_m",
        "_reach_m",
        "_spacing_rad",
        "near_m",
    )

    def __init__(self, p: PFOAParams, grid: CertaintyGrid, hist: PolarHistogram) -> None:
        f, cs = p.forces, p.grid.cell_size_m
        self._grid, self._hist = grid, hist
        self._k_rep, self._d0_m, self._d_min_m = f.k_rep, f.d0_m, p.d_min_m
        self._reach_m, self._blend_m, self._max_age_s = (
            f.grid_rep_reach_m,
            f.grid_rep_blend_m,
            f.grid_rep_max_age_s,
        )
        self._occupied_cv, self._cell_m = p.grid.occupied_cv, cs
        self._radius_m = p.robot.radius_m
        self._spacing_rad, self._n_ir = p.robot.ir_spacing_rad, p.robot.n_ir
        # the histogram's cells near the robot, nearest first (by cell-centre distance)
        near = np.flatnonzero(hist.dist_m <= p.robot.radius_m + f.grid_rep_reach_m + 0.5 * cs)
        near = near[np.argsort(hist.dist_m[near], kind="stable")]
        di, dj = hist.offsets
        self._near: npt.NDArray[np.intp] = near.astype(np.intp)
        self._near_flat = grid.flat_offsets(di[near], dj[near])
        self._near_dx: FloatArray = (di[near] * cs).astype(np.float64)
        self._near_dy: FloatArray = (dj[near] * cs).astype(np.float64)
        # the same as Python lists, for the step's few certain cells
        self._near_flat_list: list[int] = self._near_flat.tolist()
        self._near_dx_list: list[float] = self._near_dx.tolist()
        self._near_dy_list: list[float] = self._near_dy.tolist()
        # the last step's nearest certain cell from the robot's surface (inf: none within reach)
        self.near_m = math.inf

    def reset(self) -> None:
        """No memory (the grid is the planner's)."""

    def _occupied(self, t_s: float) -> BoolArray | None:
        """Which near cells are certain (and, with an age limit, hit within it); None: none."""
        idx = self._occupied_idx(t_s)
        if idx is None:
            return None
        occ: BoolArray = np.zeros(self._near_flat.shape[0], dtype=np.bool_)
        occ[idx] = True
        return occ

    def _occupied_idx(self, t_s: float) -> list[int] | None:
        """:meth:`_occupied` as the indices of its true cells, ascending (the step's form: the
        age test on the few certain cells only, in Python floats: the same comparisons as
        numpy's); None: none."""
        idx = (self._grid.cv_flat.take(self._near_flat) >= self._occupied_cv).nonzero()[0]
        if not idx.shape[0]:
            return None
        out: list[int] = idx.tolist()
        if self._max_age_s < math.inf:  # only cells hit recently: no ghosts of movers
            thr, stamp, flat = (
                t_s - self._max_age_s,
                self._grid.stamp_flat.item,
                self._near_flat_list,
            )
            out = [k for k in out if stamp(flat[k]) >= thr]
            if not out:
                return None
        return out

    def force(self, ctx: StepContext) -> tuple[float, float]:
        return self.at(ctx.x_m, ctx.y_m, ctx.yaw_rad, ctx.ranges_m, ctx.t_s)

    def at(
        self, x: float, y: float, yaw: float, ranges: FloatArray, t_s: float
    ) -> tuple[float, float]:
        """The term for a robot at (x, y, yaw) reading ``ranges`` at time ``t_s``, from the
        grid as it is."""
        self.near_m = math.inf
        idx = self._occupied_idx(t_s)
        if idx is None:
            return 0.0, 0.0
        return self._blend_idx(x, y, yaw, ranges, idx)

    def blend(
        self, x: float, y: float, yaw: float, ranges: FloatArray, occ: BoolArray
    ) -> tuple[float, float]:
        """The soft-nearest-cell term for the occupied near cells ``occ``."""
        return self._blend_idx(x, y, yaw, ranges, occ.nonzero()[0].tolist())

    def _blend_idx(
        self, x: float, y: float, yaw: float, ranges: FloatArray, idx: list[int]
    ) -> tuple[float, float]:
        """:meth:`blend` for the near cells ``idx`` (ascending).

        In Python floats (a few cells: cheaper than numpy's per-call overhead), the same
        operations: the offsets' sums; the distances as ``abs`` of a complex number, which is
        the C library's ``hypot`` as ``np.hypot`` (``math.hypot`` is not: it differs in the last
        bit now and then); the bearings by ``math.atan2``, the C library's ``atan2`` as
        ``np.arctan2`` (both pinned by ``tests/pfoa/test_sums.py``).
        """
        center = self._grid.center_cell
        assert center is not None
        cs, r0 = self._cell_m, self._radius_m
        ox, oy = (center[0] + 0.5) * cs - x, (center[1] + 0.5) * cs - y
        ndx, ndy = self._near_dx_list, self._near_dy_list
        cx = [ndx[k] + ox for k in idx]
        cy = [ndy[k] + oy for k in idx]
        dist_all = [abs(complex(a, b)) for a, b in zip(cx, cy, strict=True)]  # np.hypot
        d_all = [v - r0 for v in dist_all]  # from the robot's surface
        d_near = min(d_all)
        self.near_m = d_near
        if d_near >= self._reach_m:
            return 0.0, 0.0
        lim = d_near + self._blend_m
        sel = [
            k for k, (d, r) in enumerate(zip(d_all, dist_all, strict=True)) if d < lim and r > 1e-9
        ]
        if not sel:
            return 0.0, 0.0
        cxs, cys = [cx[k] for k in sel], [cy[k] for k in sel]
        atan2 = math.atan2
        bearing = [atan2(b, a) for a, b in zip(cxs, cys, strict=True)]  # np.arctan2
        dist, d = [dist_all[k] for k in sel], [d_all[k] for k in sel]
        return self._terms(yaw, ranges.tolist(), cxs, cys, dist, d, bearing, d_near)

    def _terms(
        self,
        yaw: float,
        ranges: list[float],
        cx: list[float],
        cy: list[float],
        dist: list[float],
        d: list[float],
        bearing: list[float],
        d_near: float,
    ) -> tuple[float, float]:
        """Σᵢ wᵢ·k_rep·(1/dᵢ − 1/d₀)/dᵢ²·r̂ᵢ / Σᵢ wᵢ (eq. 8 per cell) over the blended cells,
        wᵢ = 1 − (dᵢ − d_near)/blend; none when a ray sees a nearest cell."""
        cs, sp, n_ir, two_pi = self._cell_m, self._spacing_rad, self._n_ir, 2.0 * math.pi
        # the ray nearest each cell's bearing; unseen: it reads beyond the cell
        unseen = [
            ranges[round(((b - yaw) % two_pi) / sp) % n_ir] > dk + cs
            for b, dk in zip(bearing, d, strict=True)
        ]
        tie = d_near + 1e-9
        if not all(u for u, dk in zip(unseen, d, strict=True) if dk <= tie):
            # a ray sees a nearest obstacle: eq. 8 has it (as P9); every cell tied for nearest
            # is asked, so a scene and its mirror image get mirrored terms
            return 0.0, 0.0
        blend, d0, d_min, k_rep = self._blend_m, self._d0_m, self._d_min_m, self._k_rep
        w = [1.0 - (dk - d_near) / blend for dk in d]
        mag = []
        for u, dk in zip(unseen, d, strict=True):
            dc = max(dk, d_min)
            mag.append(eq8_magnitude(dc, k_rep, d0) if u and dc < d0 else 0.0)  # eq. 8
        # the sums as numpy's of the same arrays (pfoa.sums: in Python floats for a few cells)
        w_sum = array_sum(w)
        scale = [wk * mk / (rk * w_sum) for wk, mk, rk in zip(w, mag, dist, strict=True)]
        fx = array_sum([sk * ck for sk, ck in zip(scale, cx, strict=True)])
        fy = array_sum([sk * ck for sk, ck in zip(scale, cy, strict=True)])
        return fx, fy
