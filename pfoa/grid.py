"""The certainty grid (section 2): 0.1 m cells, ΔCV per IR hit (eq. 10), forgetting.

A *rolling* window of W × W cells that follows the robot: storage cell (a, b) holds world cell
(i₀ + a, j₀ + b) with the window origin (i₀, j₀) = (cᵢ − W/2, cⱼ − W/2) and (cᵢ, cⱼ) the
robot's cell.  When the robot crosses a cell boundary the contents are shifted by the same
number of cells (two slice copies) and the rows/columns that enter the window are zeroed.  The
grid is therefore bounded (W² floats, 64 × 64 by default) and works on any field size — the
10 × 10 m arenas, a 12 × 9 m soccer field or a corridor — without knowing it in advance; and
the cells at a given offset from the robot always sit at the same storage index, so the polar
histogram gathers them with one precomputed index.

Forgetting (both switchable off for the paper-faithful mode):

* **ray clearing**: cells a ray passes through before its hit (or along its whole length when it
  saw nothing within d_max) are multiplied by ``clear_factor``;
* **time decay**: every cell is multiplied by exp(−dt/τ) each step.

Cell certainty accumulates ΔCV (eq. 10) and is capped at CV_max.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = ["CertaintyGrid"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
ComplexArray = npt.NDArray[np.complex128]

# a cleared cell, for both layers of the store: certainty 0, never hit
_CLEARED: FloatArray = np.array([0.0, -np.inf]).reshape(2, 1, 1)


def _spans(delta: int, n: int) -> tuple[slice, slice, slice]:
    """Source, destination and entering slices of a shift by −delta cells along one axis
    (|delta| < n; content moves toward index 0 for delta > 0)."""
    if delta >= 0:
        return slice(delta, None), slice(0, n - delta), slice(n - delta, None)
    return slice(0, n + delta), slice(-delta, None), slice(0, -delta)


def _shift_into(src: FloatArray, dst: FloatArray, di: int, dj: int, factor: float) -> None:
    """``dst`` = the (2, W, W) ``src`` shifted by (−di, −dj) cells, its certainty × ``factor``
    (the time decay, 1: none); the cells that enter are cleared (certainty 0, never hit)."""
    n = src.shape[1]
    if abs(di) >= n or abs(dj) >= n:
        dst[:] = _CLEARED
        return
    si, ti, ni = _spans(di, n)
    sj, tj, nj = _spans(dj, n)
    if factor == 1.0:
        dst[:, ti, tj] = src[:, si, sj]
    else:
        np.multiply(src[0, si, sj], factor, out=dst[0, ti, tj])
        dst[1, ti, tj] = src[1, si, sj]
    if di:
        dst[:, ni] = _CLEARED
    if dj:
        dst[:, :, nj] = _CLEARED


class CertaintyGrid:
    """A rolling certainty grid of ``window_cells`` × ``window_cells`` cells around the robot."""

    __slots__ = (
        "_center",
        "_half",
        "_hits",
        "_inv_cell",
        "_origin_m",
        "_spare",
        "_store",
        "_w",
        "cell_size_m",
        "cv",
        "cv_flat",
        "cv_max",
        "stamp",
        "stamp_flat",
    )

    def __init__(self, cell_size_m: float, window_cells: int, cv_max: float) -> None:
        if cell_size_m <= 0.0 or window_cells < 2:
            raise ValueError("CertaintyGrid needs cell_size_m > 0 and window_cells >= 2")
        self.cell_size_m = float(cell_size_m)
        self.cv_max = float(cv_max)
        self._w = int(window_cells)
        self._half = self._w // 2
        # one block, so one slice copy shifts both: [0] certainty, [1] time of the last hit;
        # a shift copies it into the spare block, which then becomes the grid (no overlap)
        self._store: FloatArray = np.zeros((2, self._w, self._w))
        self._store[1] = -np.inf  # never hit
        self._spare: FloatArray = self._store.copy()
        self.cv: FloatArray = self._store[0]
        self.stamp: FloatArray = self._store[1]
        # the same storage as flat vectors
        self.cv_flat: FloatArray = self.cv.reshape(-1)
        self.stamp_flat: FloatArray = self.stamp.reshape(-1)
        self._inv_cell = 1.0 / self.cell_size_m
        self._center: tuple[int, int] | None = None
        self._origin_m = 0j  # field position of the window's lower-left corner, x + iy
        # storage flat indices of the cells hit (ΔCV > 0) since take_hits, one list per update,
        # with the window's origin cell then
        self._hits: list[tuple[list[int], int, int]] = []

    # --- window ----------------------------------------------------------------------
    @property
    def window_cells(self) -> int:
        return self._w

    @property
    def center_cell(self) -> tuple[int, int] | None:
        """World cell index of the window centre (the robot's cell), None before the first use."""
        return self._center

    @property
    def center_index(self) -> tuple[int, int]:
        """Storage index of the window centre cell (constant: W/2, W/2)."""
        return self._half, self._half

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """World cell index (i, j) of a field-frame point."""
        return math.floor(x / self.cell_size_m), math.floor(y / self.cell_size_m)

    def reset(self) -> None:
        self.cv.fill(0.0)
        self.stamp.fill(-np.inf)
        self._center = None
        self._hits.clear()

    def recenter(self, x: float, y: float, decay: float = 1.0) -> tuple[int, int]:
        """Move the window centre to the cell of (x, y), shifting the contents with it; then
        multiply every cell by ``decay`` (the time decay; 1: none)."""
        cs = self.cell_size_m
        ci, cj = math.floor(x / cs), math.floor(y / cs)  # cell_of
        old = self._center
        if old == (ci, cj):
            if decay != 1.0:
                self.cv *= decay
            return ci, cj
        self._center = (ci, cj)
        h = self._half
        self._origin_m = complex((ci - h) * cs, (cj - h) * cs)
        if old is None:
            self.cv.fill(0.0)
            self.stamp.fill(-np.inf)
            return ci, cj
        _shift_into(self._store, self._spare, ci - old[0], cj - old[1], decay)
        self._store, self._spare = self._spare, self._store
        self.cv, self.stamp = self._store[0], self._store[1]
        self.cv_flat, self.stamp_flat = self.cv.reshape(-1), self.stamp.reshape(-1)
        return ci, cj

    def flat_offsets(self, di: IntArray, dj: IntArray) -> IntArray:
        """Storage flat indices of the cells at offsets (di, dj) from the centre (|d| ≤ W/2 − 1).

        Constant for a grid: the window moves with the robot.
        """
        h, w = self._half, self._w
        if (np.abs(di) >= h).any() or (np.abs(dj) >= h).any():
            raise ValueError("CertaintyGrid.flat_offsets: offsets beyond the window")
        flat: IntArray = (di + h) * w + (dj + h)
        return flat

    # --- updates ---------------------------------------------------------------------
    def _flat_of_points(self, pts: ComplexArray) -> IntArray:
        """Storage flat indices of the cells holding field points ``x + iy`` (inside the window)."""
        q = (pts - self._origin_m) * (1.0 / self.cell_size_m)
        ij = q.view(np.float64).astype(np.intp)  # all ≥ 0 inside the window: truncation = floor
        flat: IntArray = ij[0::2] * self._w + ij[1::2]
        return flat

    def _inside(self, pts: ComplexArray) -> npt.NDArray[np.bool_]:
        assert self._center is not None
        q = (pts - self._origin_m) * (1.0 / self.cell_size_m)
        w = self._w
        re, im = q.real, q.imag
        out: npt.NDArray[np.bool_] = (re >= 0.0) & (re < w) & (im >= 0.0) & (im < w)
        return out

    def add_points(
        self,
        pts: ComplexArray,
        delta_cv: FloatArray,
        *,
        checked: bool = False,
        t: float | None = None,
    ) -> None:
        """Eq. 10's ΔCV added at the cells of the field points ``x + iy``, capped at CV_max.

        ``checked``: the caller guarantees every point lies inside the window (the planner
        does, by the window size), which skips the bounds test.  ``t``: stamp the cells.
        """
        if pts.size == 0:
            return
        pts = np.ascontiguousarray(pts, dtype=np.complex128)
        if not checked:
            keep = self._inside(pts)
            pts, delta_cv = pts[keep], delta_cv[keep]
        flat = self._flat_of_points(pts)
        self._keep_hits(flat[delta_cv > 0.0].tolist())
        cells = self.cv_flat
        np.add.at(cells, flat, delta_cv)
        cells[flat] = np.minimum(cells[flat], self.cv_max)
        if t is not None:
            self.stamp.reshape(-1)[flat] = t

    def scale_points(self, pts: ComplexArray, factor: float, *, checked: bool = False) -> None:
        """Multiply the cells holding the field points ``x + iy`` by ``factor`` (each cell once)."""
        if pts.size == 0:
            return
        pts = np.ascontiguousarray(pts, dtype=np.complex128)
        if not checked:
            pts = pts[self._inside(pts)]
        flat = self._flat_of_points(pts)
        cells = self.cv.reshape(-1)
        cells[flat] = cells[flat] * factor  # duplicates: assigned once, so each cell once

    def scale_cells(self, i: IntArray, j: IntArray, factor: float) -> None:
        """Multiply the world cells (i, j) by ``factor`` (each cell once); cells outside the
        window are left out: the same as :meth:`scale_points` at the cells' centres."""
        if self._center is None or i.size == 0:
            return
        h, w = self._half, self._w
        a, b = i - (self._center[0] - h), j - (self._center[1] - h)
        inside = (a >= 0) & (a < w) & (b >= 0) & (b < w)
        flat = a[inside] * w + b[inside]
        cells = self.cv_flat
        cells[flat] = cells[flat] * factor  # duplicates: assigned once, so each cell once

    def _keep_hits(self, flat: list[int]) -> None:
        if flat and self._center is not None:
            self._hits.append((flat, self._center[0] - self._half, self._center[1] - self._half))

    def take_hits(self) -> list[tuple[int, int]]:
        """The field cells (i, j) hit with ΔCV > 0 since the last call (each update's hits, in
        order; a cell may repeat), and forget them.  A reader that keeps its own memory of
        occupied cells (the route layer) looks at these instead of the whole window."""
        out: list[tuple[int, int]] = []
        w = self._w
        for flat, i0, j0 in self._hits:
            for f in flat:
                i, j = divmod(f, w)
                out.append((i + i0, j + j0))
        self._hits.clear()
        return out

    @property
    def origin_m(self) -> complex:
        """Field position of the window's lower-left corner, x + iy (moves with the robot)."""
        return self._origin_m

    def update_cells(
        self,
        clear_q: ComplexArray,
        factor: float,
        hit_q: ComplexArray,
        delta_cv: FloatArray,
        *,
        distinct_hits: bool = False,
        t: float | None = None,
    ) -> None:
        """One step's ray clearing then hits (``scale_points`` then ``add_points``), with the
        points already in window cell units: q = (p − origin) / cell, every q in [0, W)².

        :meth:`scale_flat` then :meth:`add_flat` on the cells holding the points.
        """
        w = self._w
        if clear_q.shape[0]:
            ij = np.ascontiguousarray(clear_q).view(np.float64).astype(np.intp)
            self.scale_flat(ij[0::2] * w + ij[1::2], factor)
        if hit_q.shape[0]:
            ij = np.ascontiguousarray(hit_q).view(np.float64).astype(np.intp)
            fh = ij[0::2] * w + ij[1::2]
            self.add_flat(fh.tolist(), delta_cv.tolist(), distinct=distinct_hits, t=t)

    def scale_flat(self, flat: IntArray, factor: float) -> None:
        """Multiply the cells at storage flat indices ``flat`` by ``factor`` (each cell once,
        duplicates or not)."""
        cells = self.cv_flat
        cells[flat] *= factor  # duplicates: each cell scaled once

    def add_flat(
        self, flat: list[int], delta_cv: list[float], *, distinct: bool, t: float | None
    ) -> None:
        """Eq. 10's ΔCV added at the cells at storage flat indices ``flat``, capped at CV_max.

        ``distinct``: the caller guarantees the cells are distinct (the planner checks that its
        rays' hits are always more than a cell diagonal apart): then a plain loop over the few
        cells, else ``np.add.at``.  ``t``: stamp the hit cells (those with ΔCV > 0) with this
        time.  The hit cells with ΔCV > 0 are kept for :meth:`take_hits`.
        """
        cells, cap, stamps = self.cv_flat, self.cv_max, self.stamp_flat
        if distinct:
            # a cell with ΔCV = 0 keeps its value (it is ≤ CV_max): only the hit cells change
            hit = []
            for f, dv in zip(flat, delta_cv, strict=True):
                if dv > 0.0:
                    hit.append(f)
                    cells[f] = min(cells.item(f) + dv, cap)
                    if t is not None:
                        stamps[f] = t
            self._keep_hits(hit)
            return
        hit = [f for f, dv in zip(flat, delta_cv, strict=True) if dv > 0.0]
        if hit:
            fh = np.array(flat, dtype=np.intp)
            np.add.at(cells, fh, np.array(delta_cv, dtype=np.float64))
            cells[fh] = np.minimum(cells[fh], cap)
        self._keep_hits(hit)
        if t is not None:
            for f in hit:
                stamps[f] = t

    def add_hits(
        self, hx: FloatArray, hy: FloatArray, delta_cv: FloatArray, t: float | None = None
    ) -> None:
        """:meth:`add_points` with separate x and y arrays."""
        self.add_points(hx + 1j * hy, np.asarray(delta_cv, dtype=np.float64), t=t)

    def clear_along(self, px: FloatArray, py: FloatArray, factor: float) -> None:
        """:meth:`scale_points` with separate x and y arrays."""
        self.scale_points(px + 1j * py, factor)

    def decay(self, factor: float) -> None:
        """Time decay: every cell × ``factor``."""
        self.cv *= factor

    # --- reads -----------------------------------------------------------------------
    def value_at(self, x: float, y: float) -> float:
        """Certainty of the cell holding (x, y); 0 outside the window."""
        if self._center is None:
            return 0.0
        pt = np.array([complex(x, y)])
        if not bool(self._inside(pt)[0]):
            return 0.0
        return float(self.cv.reshape(-1)[self._flat_of_points(pt)[0]])

    def values_around(self, di: IntArray, dj: IntArray) -> FloatArray:
        """Certainty of the cells at offsets (di, dj) from the window centre."""
        out: FloatArray = self.cv.reshape(-1).take(self.flat_offsets(di, dj))
        return out

    def total(self) -> float:
        return float(self.cv.sum())
