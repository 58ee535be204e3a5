"""The polar histogram of the certainty grid around the robot (eqs. 11, 12).

Sector k of the histogram covers *body* bearings [k·w − w/2, k·w + w/2) (w = 5° by default):
sector 0 is straight ahead, and turning the robot by m·w shifts the histogram by −m sectors
(the histogram rotates with the robot, as the IR rays do).  The cells that enter it are those
whose centres lie within ``reach_m`` of the robot's cell centre (default R + d_max), precomputed
once as cell offsets with their field-frame bearing; a step costs one gather, one modulo and one
``np.bincount`` (eq. 11), then the circular Gaussian smoothing (eq. 12).
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import numpy.typing as npt

from pfoa.equations import gaussian_weights
from pfoa.grid import CertaintyGrid

__all__ = ["PolarHistogram", "StepHistogram", "sector_of"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]


def sector_of(bearing_rad: float, n_sectors: int) -> int:
    """Histogram sector holding a body bearing (sector k centred on k·360°/n)."""
    w = 2.0 * math.pi / n_sectors
    return math.floor(bearing_rad / w + 0.5) % n_sectors


class PolarHistogram:
    """Precomputed cell offsets → sectors, eq. 11 sums and eq. 12 smoothing.

    Eq. 11 is evaluated on *fine* bins (``fine_per_sector`` per sector, 1° for 5° sectors) in
    the field frame — each cell offset's fine bin is precomputed, so a step is one gather and
    one ``np.bincount`` — and then regrouped into body-frame sectors with the yaw rounded to a
    fine bin (≤ 0.5° of rounding).  Turning the robot by whole sectors shifts the histogram by
    exactly as many sectors.
    """

    __slots__ = (
        "_cache_flat",
        "_cache_key",
        "_di",
        "_dj",
        "_fine_bin",
        "_fine_w",
        "_pad",
        "_rot",
        "dist_m",
        "fine_per_sector",
        "last_values",
        "min_radius_m",
        "n_sectors",
        "reach_m",
        "weights",
    )

    def __init__(
        self,
        cell_size_m: float,
        reach_m: float,
        n_sectors: int,
        smoothing_m: int,
        sigma_sectors: float,
        min_radius_m: float = 0.0,
        fine_per_sector: int = 5,
    ) -> None:
        if fine_per_sector < 1 or fine_per_sector % 2 == 0:
            raise ValueError("PolarHistogram.fine_per_sector must be a positive odd number")
        self.n_sectors = int(n_sectors)
        self.reach_m = float(reach_m)
        self.min_radius_m = float(min_radius_m)
        self.fine_per_sector = int(fine_per_sector)
        k = math.ceil(reach_m / cell_size_m)
        di, dj = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1), indexing="ij")
        dist = np.hypot(di, dj) * cell_size_m
        keep = (dist <= reach_m) & (dist >= min_radius_m) & ((di != 0) | (dj != 0))
        self._di: IntArray = di[keep].astype(np.intp)
        self._dj: IntArray = dj[keep].astype(np.intp)
        self.dist_m: FloatArray = dist[keep].astype(np.float64)
        n_fine = self.n_sectors * self.fine_per_sector
        self._fine_w = 2.0 * math.pi / n_fine
        ang = np.arctan2(self._dj, self._di)  # field-frame bearing of each cell offset
        # fine bin b is centred on b·fine_w
        self._fine_bin: IntArray = (np.floor(ang / self._fine_w + 0.5).astype(np.intp)) % n_fine
        self.weights: FloatArray = gaussian_weights(smoothing_m, sigma_sectors)
        # per-step tables: the circular padding of eq. 12 (sector indices −M … n−1+M), and for
        # each field fine bin where the body frame starts, the fine bins of every body sector
        self._pad: IntArray = np.arange(-smoothing_m, self.n_sectors + smoothing_m) % self.n_sectors
        f = self.fine_per_sector
        body = np.arange(n_fine).reshape(self.n_sectors, f)
        self._rot: IntArray = (np.arange(n_fine)[:, None, None] + body[None, :, :]) % n_fine
        self._cache_key: int | None = None
        self._cache_flat: IntArray = np.zeros(0, dtype=np.intp)
        self.last_values: FloatArray = np.zeros(self._di.shape[0])

    @property
    def n_cells(self) -> int:
        return int(self._di.shape[0])

    @property
    def offsets(self) -> tuple[IntArray, IntArray]:
        """Cell offsets (di, dj) from the robot's cell that enter the histogram."""
        return self._di, self._dj

    def storage_flat(self, grid: CertaintyGrid) -> IntArray:
        """Storage flat indices of the histogram's cells in ``grid`` (in cell order)."""
        key = grid.window_cells  # the offsets' storage indices depend on the window size only
        if key != self._cache_key:
            self._cache_flat = grid.flat_offsets(self._di, self._dj)
            self._cache_key = key
        return self._cache_flat

    def gather(self, grid: CertaintyGrid) -> FloatArray:
        """Certainty of the histogram's cells around the grid's centre (also ``last_values``)."""
        cv: FloatArray = grid.cv_flat.take(self.storage_flat(grid))
        self.last_values = cv
        return cv

    def raw(self, grid: CertaintyGrid, yaw_rad: float) -> FloatArray:
        """Eq. 11: h_j = Σ_{cells in sector j} CV, sectors in the body frame of a robot at yaw."""
        return self._raw(self.gather(grid), yaw_rad)

    def _raw(self, cv: FloatArray, yaw_rad: float) -> FloatArray:
        """Eq. 11 from the histogram's cell values ``cv`` (in cell order)."""
        n_fine = self.n_sectors * self.fine_per_sector
        fine = np.bincount(self._fine_bin, weights=cv, minlength=n_fine)
        # body fine bin β is field fine bin β + shift; sector k = body bins k·f − f//2 … + f//2
        start = (math.floor(yaw_rad / self._fine_w + 0.5) - self.fine_per_sector // 2) % n_fine
        # the fine bins from ``start`` on, as (sector, fine bin) rows: one gather
        return cast(FloatArray, fine.take(self._rot[start]).sum(axis=1))

    def smooth(self, h: FloatArray) -> FloatArray:
        """Eq. 12 with circular boundaries (keeps the histogram's mass).

        :func:`pfoa.equations.eq12_smooth` with the padding gathered by one precomputed index
        and the symmetric kernel correlated (the same products and sums; pinned by the tests).
        """
        out: FloatArray = np.correlate(h.take(self._pad), self.weights, "valid")
        return out

    def compute(self, grid: CertaintyGrid, yaw_rad: float) -> FloatArray:
        """The smoothed polar histogram h' (eqs. 11, 12)."""
        return self.smooth(self.raw(grid, yaw_rad))

    def for_step(self, grid: CertaintyGrid, yaw_rad: float) -> StepHistogram:
        """:meth:`compute` for the grid as it is now, evaluated when first asked for."""
        return StepHistogram(self, grid.cv_flat, self.storage_flat(grid), yaw_rad)


class StepHistogram:
    """One step's h' (eqs. 11, 12), computed on first call, the same bits as
    :meth:`PolarHistogram.compute` on the grid of that step.

    A step whose steering never looks at the histogram (FORCE, or no VALLEY at all) skips it.
    ``detach()`` copies the grid's cells (one block copy) if h' is still to come, so that a
    later call, after the grid has moved on, still sees this step's cells.
    """

    __slots__ = ("__weakref__", "_cells", "_flat", "_hist", "_value", "_yaw")

    def __init__(
        self, hist: PolarHistogram, cells: FloatArray, flat: IntArray, yaw_rad: float
    ) -> None:
        self._hist, self._flat, self._yaw = hist, flat, yaw_rad
        self._cells: FloatArray | None = cells
        self._value: FloatArray | None = None

    def __call__(self) -> FloatArray:
        if self._value is None:
            assert self._cells is not None
            h = self._hist
            self._value = h.smooth(h._raw(self._cells.take(self._flat), self._yaw))
            self._cells = None  # not needed any more
        return self._value

    def detach(self) -> StepHistogram:
        """Keep this step's cells (a copy) unless h' is already computed; returns self."""
        if self._cells is not None:
            self._cells = self._cells.copy()
        return self
