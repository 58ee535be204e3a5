"""The certainty grid's update per step: recentre, time decay, ray clearing, eq. 10 at each hit.

Which forgetting runs (time decay, ray clearing; both off in paper mode) is decided when the
mapper is built.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from pfoa.grid import CertaintyGrid
from pfoa.params import PFOAParams

__all__ = ["GridMapper"]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]


class GridMapper:
    """Eq. 10 at every hit, after time decay and ray clearing (when enabled)."""

    __slots__ = (
        "_cell_m",
        "_clear_factor",
        "_d_max_m",
        "_d_min_m",
        "_dcv_scale",
        "_decay_tau_s",
        "_grid",
        "_no_points",
        "_radius_m",
        "_ray_r",
        "_ray_t",
        "clearing",
        "decaying",
        "distinct_hits",
    )

    def __init__(self, p: PFOAParams, grid: CertaintyGrid) -> None:
        cs = p.grid.cell_size_m
        self._grid = grid
        self._cell_m = cs
        self._d_min_m, self._d_max_m = p.d_min_m, p.d_max_m
        self._radius_m = p.robot.radius_m
        self._clear_factor = p.grid.clear_factor
        self._decay_tau_s = p.grid.decay_tau_s
        self.clearing = p.grid.ray_clearing
        self.decaying = p.grid.time_decay
        # sample distances along a ray from its sensor, half a cell apart, and from the centre
        self._ray_t: FloatArray = np.arange(0.5 * cs, p.d_max_m, 0.5 * cs)
        self._ray_r: FloatArray = (p.robot.radius_m + self._ray_t)[None, :]
        self._dcv_scale = p.grid.cv_max / (p.d_max_m - p.d_min_m)  # eq. 10
        # two rays' hits are ≥ 2·(R + d_min)·sin(spacing/2) apart (adjacent rays, both at d_min);
        # beyond a cell diagonal they never share a cell
        r_min = p.robot.radius_m + p.d_min_m
        gap = min(p.robot.ir_spacing_rad, math.pi) if p.robot.n_ir > 1 else math.pi
        self.distinct_hits = 2.0 * r_min * math.sin(gap / 2.0) > math.sqrt(2.0) * cs * 1.001
        self._no_points: ComplexArray = np.zeros(0, dtype=np.complex128)

    def update(
        self,
        ranges: FloatArray,
        x: float,
        y: float,
        u: ComplexArray,
        dt: float,
        t: float,
        explained: npt.NDArray[np.bool_] | None = None,
    ) -> None:
        """One step's grid update for a robot at (x, y) whose rays point along ``u``.

        ``u``: field-frame ray directions as complex numbers.  Every point touched lies within
        R + d_max of the robot, inside the window by construction (params check it).
        ``explained``: rays whose hit is a peer's body (:mod:`pfoa.peer_stage`): they clear the
        cells before the hit as usual but add no ΔCV.
        """
        grid = self._grid
        grid.recenter(x, y)
        if self.decaying:
            grid.decay(math.exp(-dt / self._decay_tau_s))
        cs = self._cell_m
        inv = 1.0 / cs
        zq = (complex(x, y) - grid.origin_m) * inv  # robot centre in window cell units
        uq = u * inv
        # readings clipped to [d_min, d_max]; inf (nothing within d_max) → one cell beyond d_max:
        # such a ray is cleared all along and its "hit" adds ΔCV = 0
        d = np.minimum(np.maximum(ranges, self._d_min_m), self._d_max_m + cs)
        hits = zq + (self._radius_m + d) * uq
        dcv = np.maximum(self._d_max_m - d, 0.0) * self._dcv_scale  # eq. 10
        if explained is not None:
            dcv[explained] = 0.0
        if self.clearing:
            # clear up to one cell before each hit
            mask = self._ray_t < (d - cs)[:, None]
            pts = (zq + self._ray_r * uq[:, None])[mask]
        else:
            pts = self._no_points
        grid.update_cells(pts, self._clear_factor, hits, dcv, distinct_hits=self.distinct_hits, t=t)
