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

from pfoa.grid import CertaintyGrid
from pfoa.stopping import stopping_speed

__all__ = ["LaneCap"]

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
        "_n",
        "_occ",
        "_offs",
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
        cs = g.cell_size_m
        h, n = g.window_cells // 2, self._n
        sl = (slice(h - n, h + n + 1), slice(h - n, h + n + 1))
        held = g.cv[sl] >= self._occ
        if not held.any():
            return math.inf
        tx, ty = vx / speed, vy / speed
        o = g.origin_m
        px = self._offs * cs + (o.real + (h - n + 0.5) * cs - x)  # cell centres − robot, x
        py = self._offs * cs + (o.imag + (h - n + 0.5) * cs - y)
        s = px[:, None] * tx + py[None, :] * ty
        lat = py[None, :] * tx - px[:, None] * ty
        w = self._half_w
        lane = (s > 0.0) & (np.abs(lat) < w) & (s < goal_dist_m + w)
        # the lane widened by a cell each side: a held cell there may continue into the lane
        wide = (s > -cs) & (np.abs(lat) < w + cs)
        seeds = held & lane & (s <= self._reach)
        if not seeds.any():
            return math.inf
        # only a wall's end seeds: its held neighbours (5 × 5) to one side (their mean offset
        # at least half a cell from it); inside a wall they balance
        si, sj = np.nonzero(seeds)
        hp = np.pad(held, 2)
        win = hp[si[:, None, None] + _DI, sj[:, None, None] + _DJ]  # (seeds, 5, 5)
        cnt = win.sum(axis=(1, 2)) - 1  # the seed itself is held
        mx = (win * _OI).sum(axis=(1, 2))
        my = (win * _OJ).sum(axis=(1, 2))
        end = (mx * mx + my * my >= 0.25 * cnt * cnt) & (cnt >= _END_MIN_CELLS)
        if not end.any():
            return math.inf
        seeds = np.zeros_like(seeds)
        seeds[si[end], sj[end]] = True
        bound = float(s[seeds].min()) - self._extend - w
        if bound > 0.0 and stopping_speed(bound, self._accel, dt) >= speed:
            return math.inf  # no continuation can come close enough to bind
        unknown = wide & (g.seen[sl] == -math.inf) & ~held
        # the held cells' unseen continuation: flooded through unknown cells of the wide lane
        reach = seeds.copy()
        for _ in range(self._steps):
            grow = reach.copy()
            grow[1:] |= reach[:-1]
            grow[:-1] |= reach[1:]
            grow[:, 1:] |= reach[:, :-1]
            grow[:, :-1] |= reach[:, 1:]
            grow &= unknown | seeds
            if np.array_equal(grow, reach):
                break
            reach = grow
        hit = reach & lane
        if not hit.any():
            return math.inf
        ls = lat[hit]
        delta = float((s[hit] - np.sqrt(w * w - ls * ls)).min())
        return max(self._floor, stopping_speed(max(delta, 0.0), self._accel, dt))
