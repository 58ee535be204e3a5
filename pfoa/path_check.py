"""Whether a certain cell lies on the straight path to the goal (a VALLEY trigger).

The path is the band of half-width R + ``path_clearance_m`` around the line from the robot
toward the goal, from the robot to min(``block_lookahead_m``, distance to the goal) + R ahead: a
cell there (CV ≥ ``occupied_cv``) is an obstacle the robot would drive into, or brake in front
of, if it kept heading for the goal.  Reads the cell values the histogram gathered this step.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pfoa.grid import CertaintyGrid
from pfoa.histogram import PolarHistogram
from pfoa.params import PFOAParams

__all__ = ["NoPathCheck", "PathCheck", "make_path_check"]

FloatArray = npt.NDArray[np.float64]


class PathCheck:
    """The straight-path test over the histogram's cells within the lookahead."""

    __slots__ = (
        "_ahead",
        "_ahead_dx",
        "_ahead_dy",
        "_cell_m",
        "_clearance_m",
        "_grid",
        "_hist",
        "_lookahead_m",
        "_occupied_cv",
        "_radius_m",
    )

    def __init__(self, p: PFOAParams, grid: CertaintyGrid, hist: PolarHistogram) -> None:
        cs = p.grid.cell_size_m
        self._grid, self._hist = grid, hist
        self._cell_m, self._occupied_cv = cs, p.grid.occupied_cv
        self._lookahead_m = p.steering.block_lookahead_m
        self._clearance_m = p.steering.path_clearance_m
        self._radius_m = p.robot.radius_m
        ahead = np.flatnonzero(hist.dist_m <= self._lookahead_m + p.robot.radius_m + cs)
        di, dj = hist.offsets
        self._ahead: npt.NDArray[np.intp] = ahead.astype(np.intp)
        self._ahead_dx: FloatArray = (di[ahead] * cs).astype(np.float64)
        self._ahead_dy: FloatArray = (dj[ahead] * cs).astype(np.float64)

    def blocked(self, x: float, y: float, dx: float, dy: float, dist: float) -> bool:
        """Whether a certain cell lies within the band toward (dx, dy) at distance ``dist``."""
        if dist < 1e-9:
            return False
        center = self._grid.center_cell
        assert center is not None
        cs = self._cell_m
        occ = self._hist.last_values.take(self._ahead) >= self._occupied_cv
        if not np.count_nonzero(occ):
            return False
        rx = self._ahead_dx[occ] + ((center[0] + 0.5) * cs - x)
        ry = self._ahead_dy[occ] + ((center[1] + 0.5) * cs - y)
        gx, gy = dx / dist, dy / dist
        proj = rx * gx + ry * gy
        perp = np.abs(rx * gy - ry * gx)
        reach = min(self._lookahead_m, dist) + self._radius_m
        hit = (proj > 0.0) & (proj <= reach) & (perp < self._radius_m + self._clearance_m)
        return bool(np.count_nonzero(hit))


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
