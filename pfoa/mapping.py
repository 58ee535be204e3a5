"""The certainty grid's update per step: recentre, time decay, ray clearing, eq. 10 at each hit.

Which forgetting runs (time decay, ray clearing; both off in paper mode) is decided when the
mapper is built.
"""

from __future__ import annotations

import math
from bisect import bisect_left

import numpy as np
import numpy.typing as npt

from pfoa.grid import CertaintyGrid
from pfoa.params import PFOAParams

__all__ = ["GridMapper"]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]
IntArray = npt.NDArray[np.intp]


class GridMapper:
    """Eq. 10 at every hit, after time decay and ray clearing (when enabled)."""

    __slots__ = (
        "_cell_m",
        "_clear_factor",
        "_d_cap_m",
        "_d_max_m",
        "_d_min_m",
        "_dcv_scale",
        "_decay_tau_s",
        "_flat_wc",
        "_grid",
        "_inv_cell",
        "_n_cap",
        "_prefix",
        "_radius_m",
        "_ray_r",
        "_ray_r_upto",
        "_ray_t_list",
        "clearing",
        "decaying",
        "distinct_hits",
    )

    def __init__(self, p: PFOAParams, grid: CertaintyGrid) -> None:
        cs = p.grid.cell_size_m
        self._grid = grid
        self._cell_m = cs
        self._inv_cell = 1.0 / cs
        self._d_min_m, self._d_max_m = p.d_min_m, p.d_max_m
        # inf (nothing within d_max) reads one cell beyond d_max: such a ray is cleared all along
        # and its "hit" adds ΔCV = 0
        self._d_cap_m = p.d_max_m + cs
        self._radius_m = p.robot.radius_m
        self._clear_factor = p.grid.clear_factor
        self._decay_tau_s = p.grid.decay_tau_s
        self.clearing = p.grid.ray_clearing
        self.decaying = p.grid.time_decay
        # sample distances along a ray from its sensor, half a cell apart, and from the centre
        # (as complex numbers r + 0i: numpy multiplies a real array by a complex one by making
        # it complex first, so the products are the same and the cast is done here, once)
        ray_t: FloatArray = np.arange(0.5 * cs, p.d_max_m, 0.5 * cs)
        self._ray_r: ComplexArray = (p.robot.radius_m + ray_t).astype(np.complex128)[None, :]
        self._ray_t_list: list[float] = ray_t.tolist()
        # row n: the first n samples of a ray (a ray whose hit is beyond n samples clears them)
        k = ray_t.shape[0]
        self._n_cap = bisect_left(self._ray_t_list, self._d_cap_m - cs)  # a reading beyond d_cap
        self._prefix = np.arange(k)[None, :] < np.arange(k + 1)[:, None]
        # row n ≥ 1: the sample distances t₀ … t_{n−1}, then t_{n−1} repeated to the row's end
        # (a repeat samples a cell already cleared, and the clearing scales each cell once, so
        # it changes nothing: a gather instead of the prefix's boolean mask); row 0 unused
        upto = np.minimum(np.arange(k)[None, :], np.maximum(np.arange(k + 1)[:, None] - 1, 0))
        self._ray_r_upto: ComplexArray = self._ray_r[0][upto]
        self._dcv_scale = p.grid.cv_max / (p.d_max_m - p.d_min_m)  # eq. 10
        self._flat_wc = complex(grid.window_cells, -1.0)
        # two rays' hits are ≥ 2·(R + d_min)·sin(spacing/2) apart (adjacent rays, both at d_min);
        # beyond a cell diagonal they never share a cell
        r_min = p.robot.radius_m + p.d_min_m
        gap = min(p.robot.ir_spacing_rad, math.pi) if p.robot.n_ir > 1 else math.pi
        self.distinct_hits = 2.0 * r_min * math.sin(gap / 2.0) > math.sqrt(2.0) * cs * 1.001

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
        grid.recenter(x, y, math.exp(-dt / self._decay_tau_s) if self.decaying else 1.0)
        zq = (complex(x, y) - grid.origin_m) * self._inv_cell  # robot centre, window cell units
        uc = u * self._inv_cell  # ray directions in cell units
        n, flat, dcv = self._hits(ranges.tolist(), zq, uc.view(np.float64).tolist())
        if explained is not None:
            dcv = [0.0 if e else v for v, e in zip(dcv, explained.tolist(), strict=True)]
        if self.clearing:
            grid.scale_flat(self._cleared(n, zq, uc), self._clear_factor)
        grid.add_flat(flat, dcv, distinct=self.distinct_hits, t=t)

    def _hits(
        self, ranges: list[float], zq: complex, uq: list[float]
    ) -> tuple[list[int], list[int], list[float]]:
        """Each ray's count of clearing samples (those t < d − cell), its hit cell (storage
        flat index) and eq. 10's ΔCV, with d its clipped reading:

            d = min(max(r, d_min), d_max + cell);  q = z + (R + d)·û   (window cell units)
            ΔCV = max(d_max − d, 0) · CV_max / (d_max − d_min)        (eq. 10)

        In Python floats: for nine rays cheaper than numpy's per-call overhead.
        """
        d_min, d_cap, d_max, r0 = self._d_min_m, self._d_cap_m, self._d_max_m, self._radius_m
        scale, w, zx, zy = self._dcv_scale, self._grid.window_cells, zq.real, zq.imag
        cs, ts = self._cell_m, self._ray_t_list
        ns: list[int] = []
        flat: list[int] = []
        dcv: list[float] = []
        n_cap = self._n_cap
        for r, ux, uy in zip(ranges, uq[0::2], uq[1::2], strict=True):
            if r >= d_max:  # ΔCV = 0: the cell is left as it is (any index in the window does)
                ns.append(n_cap if r > d_cap else bisect_left(ts, r - cs))
                flat.append(0)
                dcv.append(0.0)
                continue
            d = d_min if r < d_min else r
            ns.append(bisect_left(ts, d - cs))
            flat.append(int(zx + (r0 + d) * ux) * w + int(zy + (r0 + d) * uy))
            dcv.append((d_max - d) * scale)  # eq. 10
        return ns, flat, dcv

    def _cleared(self, n: list[int], zq: complex, uc: ComplexArray) -> IntArray:
        """Storage flat indices of the cells sampled along each ray, half a cell apart, up to
        one cell before its hit (its first ``n`` samples, t < d − cell; a cell may appear more
        than once; which repeats is not part of the result: the clearing scales each cell once).

        ``uc``: the rays' directions in window cell units, as complex numbers.
        """
        if 0 in n:  # a ray with no sample: the prefix's mask
            mask = self._prefix.take(n, axis=0)  # (rays, samples)
            pts = (zq + self._ray_r * uc.reshape(-1, 1))[mask]
        else:  # each ray's first n samples, its last one repeated (the same cells)
            pts = zq + self._ray_r_upto.take(n, axis=0) * uc[:, None]
        # all ≥ 0 inside the window: truncation = floor; then i·W + j as the real part of
        # (i + ij)·(W − i), exact in floats (small integers), cast once
        q = np.trunc(pts.view(np.float64)).view(np.complex128)
        q *= self._flat_wc
        flat: IntArray = q.real.astype(np.intp).reshape(-1)
        return flat
