"""The lane's unseen-wall cap: no faster than the robot can stop before what is not known free
in the lane its body sweeps (an addition of the navigator; docs/paper-notes.md P17).

The nine IR rays are 40° apart: a thin wall lying along the robot's travel, 0.05–0.25 m off its
centre line, is crossed by the ±40° rays only 0.2 m ahead, and the 0° ray misses it — so the
robot can drive at full speed along a wall it has seen farther on (the held cells of the grid)
toward the wall's near end, which no ray has hit, and touch it (docs/results.md §9.46,
mechanism 2).  The grid's certainty alone cannot tell "a ray passed here" from "never observed"
(both 0); the mapper records, per cell, when a ray last passed it (``CertaintyGrid.seen``).

The cap: with t̂ the command's direction, s the distance along t̂ and l across it from the robot's
centre, and w = R + margin the lane's half width, a cell centre (s, l) with |l| < w, s > 0 (and
short of the goal: the robot stops there) is reached by the body after

    Δ = s − √(w² − l²)

and the speed is capped at c with c·dt + c²/2a = Δ (:func:`pfoa.stopping.stopping_speed`, the
wheels' acceleration a at the rim, as P14), never below ``floor`` (so that the robot creeps on
and its rays reach the cells), and only taken away (a command already slower is left as it
is): it composes with any top speed.  The cells that are not known free are a held wall's
unseen continuation: from each *end* of a held wall inside the lane (a held cell — CV ≥ the
occupied certainty — with at least two held neighbours in the 5 × 5 cells round it, all to one
side: the mean of their offsets at least half a cell from it), the cells that no ray has
passed, reached from it through such cells (4-connected, inside the lane widened by a cell)
in at most ``extend`` / cell steps — where the wall may go on, toward the robot, unseen.  No
end in the lane, or none that close: no cap.  The arm of a U seen only at its far end (the
back wall's corner) is such a continuation.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from pfoa.grid import CertaintyGrid
from pfoa.stopping import stopping_speed

__all__ = ["LaneCap"]

_PRE_DEG = 5.0  # the cheap look for held cells near the lane: per this much of direction
_END_MIN_CELLS = 2  # a wall's end has at least this many held cells round it (a lone hit: none)

# the wall-end test's 5 × 5 cells round a cell: their index in the grid padded by 2 (first
# index, second) and their offsets from the middle
_DI = np.repeat(np.arange(5), 5).reshape(5, 5)
_DJ = _DI.T.copy()
_OI = _DI - 2
_OJ = _DJ - 2


class LaneCap:
    """The speed cap of the module docstring, on ``grid`` (read, never written)."""

    __slots__ = (
        "_accel",
        "_extend",
        "_floor",
        "_grid",
        "_half_w",
        "_hp",
        "_n",
        "_occ",
        "_offs",
        "_pre",
        "_reach",
        "_steps",
    )

    def __init__(
        self,
        grid: CertaintyGrid,
        radius_m: float,
        margin_m: float,
        extend_m: float,
        floor_mps: float,
        accel_mps2: float,
        occupied_cv: float,
    ) -> None:
        self._grid = grid
        self._half_w = radius_m + margin_m
        self._extend = extend_m
        self._floor = floor_mps
        self._accel = accel_mps2
        self._occ = occupied_cv
        # an end farther than this ahead binds no speed: its continuation stops ≥ reach − extend
        # ahead, more than the body and a stop from any speed the cap lets through
        self._reach = extend_m + self._half_w + 0.5
        half = grid.window_cells // 2
        self._n = min(math.ceil(self._reach / grid.cell_size_m) + 1, half - 1)
        self._offs = np.arange(2 * self._n + 1, dtype=np.float64)
        # per 5° of travel direction, the cells (storage flat indices) that may hold a held cell
        # of the lane: the lane widened by what the direction's rounding (2.5° over the reach)
        # and the robot's place in its cell (half a cell diagonal) can move a cell centre
        d = np.arange(-self._n, self._n + 1)
        di, dj = np.meshgrid(d, d, indexing="ij")
        cx, cy = di.ravel() * grid.cell_size_m, dj.ravel() * grid.cell_size_m
        slack = self._reach * math.sin(math.radians(_PRE_DEG / 2.0)) + 0.75 * grid.cell_size_m
        flat = grid.flat_offsets(di.ravel(), dj.ravel())
        self._pre: list[npt.NDArray[np.intp]] = []
        for k in range(round(360.0 / _PRE_DEG)):
            a = math.radians(k * _PRE_DEG)
            ps = cx * math.cos(a) + cy * math.sin(a)
            pl = np.abs(cy * math.cos(a) - cx * math.sin(a))
            keep = (ps > -slack) & (ps <= self._reach + slack) & (pl < self._half_w + slack)
            self._pre.append(flat[keep])
        # the block's held cells padded by 2 (the wall-end test's 5 × 5 cells), kept
        self._hp = np.zeros((2 * self._n + 5, 2 * self._n + 5), dtype=np.bool_)
        self._steps = max(1, round(extend_m / grid.cell_size_m))

    def limit(
        self, x: float, y: float, vx: float, vy: float, dt: float, goal_dist_m: float = math.inf
    ) -> float:
        """The speed cap for the command (vx, vy) at (x, y) (inf: none); the lane ends where
        the body stands at the goal, ``goal_dist_m`` ahead (the robot stops there)."""
        speed = math.hypot(vx, vy)
        if speed <= self._floor:
            return math.inf
        g = self._grid
        tx, ty = vx / speed, vy / speed
        k = round(math.degrees(math.atan2(ty, tx)) / _PRE_DEG) % len(self._pre)
        if not (g.cv_flat.take(self._pre[k]) >= self._occ).any():
            return math.inf  # no held cell in or near the lane (a superset of the candidates)
        cs = g.cell_size_m
        h, n = g.window_cells // 2, self._n
        sl = (slice(h - n, h + n + 1), slice(h - n, h + n + 1))
        held = g.cv[sl] >= self._occ
        ai, bj = np.nonzero(held)
        o = g.origin_m
        px = self._offs * cs + (o.real + (h - n + 0.5) * cs - x)  # cell centres − robot, x
        py = self._offs * cs + (o.imag + (h - n + 0.5) * cs - y)
        w = self._half_w
        # the held cells in the lane, short of the goal and within reach: the candidate ends
        hx, hy = px[ai], py[bj]
        hs = hx * tx + hy * ty
        hl = np.abs(hy * tx - hx * ty)
        cand = (hs > 0.0) & (hl < w) & (hs < goal_dist_m + w) & (hs <= self._reach)
        if not cand.any():
            return math.inf
        # only a wall's end seeds: its held neighbours (5 × 5) to one side (their mean offset
        # at least half a cell from it); inside a wall they balance
        si, sj = ai[cand], bj[cand]
        hp = self._hp
        hp[2:-2, 2:-2] = held
        win = hp[si[:, None, None] + _DI, sj[:, None, None] + _DJ]  # (candidates, 5, 5)
        cnt = win.sum(axis=(1, 2)) - 1  # the candidate itself is held
        mx = (win * _OI).sum(axis=(1, 2))
        my = (win * _OJ).sum(axis=(1, 2))
        end = (mx * mx + my * my >= 0.25 * cnt * cnt) & (cnt >= _END_MIN_CELLS)
        if not end.any():
            return math.inf
        bound = float(hs[cand][end].min()) - self._extend - w
        if bound > 0.0 and stopping_speed(bound, self._accel, dt) >= speed:
            return math.inf  # no continuation can come close enough to bind
        s = px[:, None] * tx + py[None, :] * ty
        lat = py[None, :] * tx - px[:, None] * ty
        lane = (s > 0.0) & (np.abs(lat) < w) & (s < goal_dist_m + w)
        # the lane widened by a cell each side: a held cell there may continue into the lane
        wide = (s > -cs) & (np.abs(lat) < w + cs)
        seeds = np.zeros(held.shape, dtype=np.bool_)
        seeds[si[end], sj[end]] = True
        # the flood runs inside the wide lane's bounding box (no cell outside it can be reached)
        rows, cols = np.flatnonzero(wide.any(axis=1)), np.flatnonzero(wide.any(axis=0))
        r0, r1, c0, c1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
        bb = (slice(r0, r1), slice(c0, c1))
        seeds, s, lat, lane = seeds[bb], s[bb], lat[bb], lane[bb]
        allowed = (wide[bb] & (g.seen[sl][bb] == -math.inf) & ~held[bb]) | seeds
        # the held ends' unseen continuation: flooded through the unknown cells of the wide
        # lane, a 4-connected step at a time
        pad = np.zeros((r1 - r0 + 2, c1 - c0 + 2), dtype=np.bool_)
        inner = pad[1:-1, 1:-1]
        inner[:] = seeds
        count = np.count_nonzero(seeds)
        for _ in range(self._steps):  # each step only adds cells: the same count, the same set
            grow = inner | pad[:-2, 1:-1] | pad[2:, 1:-1] | pad[1:-1, :-2] | pad[1:-1, 2:]
            grow &= allowed
            grown = np.count_nonzero(grow)
            if grown == count:
                break
            inner[:] = grow
            count = grown
        hit = inner & lane
        if not hit.any():
            return math.inf
        ls = lat[hit]
        delta = float((s[hit] - np.sqrt(w * w - ls * ls)).min())
        return max(self._floor, stopping_speed(max(delta, 0.0), self._accel, dt))
