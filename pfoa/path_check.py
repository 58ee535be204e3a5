"""Whether a certain cell lies on the straight path to the goal (a VALLEY trigger).

The path is the band of half-width R + ``path_clearance_m`` around the line from the robot
toward the goal, from the robot to min(``block_lookahead_m``, distance to the goal) + R ahead: a
cell there (CV ≥ ``occupied_cv``) is an obstacle the robot would drive into, or brake in front
of, if it kept heading for the goal.  Reads the grid's cells (the histogram's, within reach).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from pfoa.grid import CertaintyGrid
from pfoa.histogram import PolarHistogram
from pfoa.params import PFOAParams

__all__ = ["NoPathCheck", "PathCheck", "make_path_check"]

FloatArray = npt.NDArray[np.float64]


class PathCheck:
    """The straight-path test over the histogram's cells within the lookahead.

    Only the cells that can lie in the band for the goal's direction are looked at: for each of
    ``n_bins`` directions a precomputed superset (the band widened by what a direction within
    the bin and a robot anywhere in its cell can add), whose certain cells are then tested
    exactly.
    """

    __slots__ = (
        "_bin_w",
        "_cand",
        "_cand_dx",
        "_cand_dy",
        "_cell_m",
        "_clearance_m",
        "_grid",
        "_hist",
        "_lookahead_m",
        "_occupied_cv",
        "_radius_m",
    )

    def __init__(
        self, p: PFOAParams, grid: CertaintyGrid, hist: PolarHistogram, n_bins: int = 180
    ) -> None:
        cs = p.grid.cell_size_m
        self._grid, self._hist = grid, hist
        self._cell_m, self._occupied_cv = cs, p.grid.occupied_cv
        self._lookahead_m = p.steering.block_lookahead_m
        self._clearance_m = p.steering.path_clearance_m
        self._radius_m = p.robot.radius_m
        self._bin_w = 2.0 * math.pi / n_bins
        ahead = np.flatnonzero(hist.dist_m <= self._lookahead_m + p.robot.radius_m + cs)
        ahead = ahead.astype(np.intp)
        di, dj = hist.offsets
        flat = grid.flat_offsets(di, dj)  # each histogram cell's storage index
        # offsets from the robot's cell centre
        ox: FloatArray = (di[ahead] * cs).astype(np.float64)
        oy: FloatArray = (dj[ahead] * cs).astype(np.float64)
        self._cand: list[npt.NDArray[np.intp]] = []
        self._cand_dx: list[list[float]] = []
        self._cand_dy: list[list[float]] = []
        reach = self._lookahead_m + self._radius_m
        band = self._radius_m + self._clearance_m
        half = math.sqrt(0.5) * cs  # the robot anywhere in its cell
        # the band test moves by at most |r|·|Δĝ| + |Δr| (a bin's direction error ≤ its width,
        # taken whole, and a 1 mm margin for rounding)
        slack = (np.hypot(ox, oy) + half) * self._bin_w + half + 1e-3
        ang = np.arange(n_bins)[:, None] * self._bin_w  # (bins, cells)
        gx, gy = np.cos(ang), np.sin(ang)
        proj, perp = ox * gx + oy * gy, np.abs(ox * gy - oy * gx)
        keep = (proj > -slack) & (proj <= reach + slack) & (perp < band + slack)
        for row in keep:
            k = row.nonzero()[0]
            self._cand.append(flat[ahead[k]])  # storage indices
            self._cand_dx.append(ox[k].tolist())
            self._cand_dy.append(oy[k].tolist())

    def blocked(self, x: float, y: float, dx: float, dy: float, dist: float) -> bool:
        """Whether a certain cell lies within the band toward (dx, dy) at distance ``dist``.

        With r the cell centre − robot and ĝ = (dx, dy)/dist: a cell with
        0 < r·ĝ ≤ min(lookahead, dist) + R and |r × ĝ| < R + clearance.
        """
        if dist < 1e-9:
            return False
        b = math.floor(math.atan2(dy, dx) / self._bin_w + 0.5) % len(self._cand)
        vals = self._grid.cv_flat.take(self._cand[b])
        occ = (vals >= self._occupied_cv).nonzero()[0].tolist()
        if not occ:
            return False
        center = self._grid.center_cell
        assert center is not None
        cs = self._cell_m
        off_x, off_y = (center[0] + 0.5) * cs - x, (center[1] + 0.5) * cs - y
        gx, gy = dx / dist, dy / dist
        reach = min(self._lookahead_m, dist) + self._radius_m
        band = self._radius_m + self._clearance_m
        cdx, cdy = self._cand_dx[b], self._cand_dy[b]
        for k in occ:  # the few certain candidates, in Python floats
            rx, ry = cdx[k] + off_x, cdy[k] + off_y
            proj = rx * gx + ry * gy
            if 0.0 < proj <= reach and abs(rx * gy - ry * gx) < band:
                return True
        return False


class NoPathCheck:
    """``block_lookahead_m`` = 0: the path is never blocked."""

    __slots__ = ()

    def blocked(self, x: float, y: float, dx: float, dy: float, dist: float) -> bool:
        return False


def make_path_check(
    p: PFOAParams, grid: CertaintyGrid, hist: PolarHistogram
) -> PathCheck | NoPathCheck:
    if p.steering.block_lookahead_m > 0.0:
        return PathCheck(p, grid, hist)
    return NoPathCheck()
