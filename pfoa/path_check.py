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
        "_ahead_dxy",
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
        # the cells' offsets from the robot's cell centre, (x row, y row)
        self._ahead_dxy: FloatArray = np.stack((di[ahead] * cs, dj[ahead] * cs)).astype(np.float64)

    def blocked(self, x: float, y: float, dx: float, dy: float, dist: float) -> bool:
        """Whether a certain cell lies within the band toward (dx, dy) at distance ``dist``.

        With r the cell centre − robot and ĝ = (dx, dy)/dist: a cell with
        0 < r·ĝ ≤ min(lookahead, dist) + R and |r × ĝ| < R + clearance.
        """
        if dist < 1e-9:
            return False
        center = self._grid.center_cell
        assert center is not None
        cs = self._cell_m
        occ = (self._hist.last_values.take(self._ahead) >= self._occupied_cv).nonzero()[0]
        if not occ.shape[0]:
            return False
        off = np.array((((center[0] + 0.5) * cs - x,), ((center[1] + 0.5) * cs - y,)))
        r = self._ahead_dxy.take(occ, axis=1) + off  # (x row, y row)
        gx, gy = dx / dist, dy / dist
        # rows: rx·gx, ry·gy, rx·gy, ry·gx
        prod = r.take((0, 1, 0, 1), axis=0) * np.array(((gx,), (gy,), (gy,), (gx,)))
        proj = (prod[0] + prod[1]).tolist()
        perp = (prod[2] - prod[3]).tolist()
        reach = min(self._lookahead_m, dist) + self._radius_m
        band = self._radius_m + self._clearance_m
        # the few occupied cells in Python floats: cheaper than numpy's per-call overhead
        for a, b in zip(proj, perp, strict=True):  # noqa: SIM110 — a loop: cheaper than any()
            if 0.0 < a <= reach and -band < b < band:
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
