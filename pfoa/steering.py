"""Minimum-histogram steering: free sectors, the valley nearest the goal, local-minimum detection.

* A sector is **free** when the smoothed histogram h' (eq. 12) is ≤ ``valley_threshold`` over
  ±``half_width`` sectors around it (the robot needs room, not a single empty 5° sector).
* The **valley** is the free sector with the least cost
  ``|Δ(goal)| + continuity·|Δ(previous valley)|`` (angles in sectors): nearest the goal
  direction, with a pull toward the previously chosen direction so left/right ties do not
  flip-flop.  When nothing is free the minimum of h' is taken (the "minimum histogram").
* With a ``margin`` (VFH's wide/narrow valley rule) the chosen direction keeps at least that
  many sectors from both edges of its **opening** (the run of sectors with h' ≤ threshold
  holding it), as near the goal direction as that allows; an opening too narrow for the margin
  is steered through its centre.
* A **stall** (local minimum) is no progress of at least ``progress_m`` toward the goal over
  ``window_s``.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = [
    "StallDetector",
    "ValleyFinder",
    "choose_valley",
    "circular_distance",
    "free_sectors",
    "is_clear",
    "keep_margin",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def free_sectors(h_smooth: FloatArray, threshold: float, half_width: int) -> BoolArray:
    """Sectors whose ±half_width neighbourhood (circular) is all ≤ threshold."""
    occupied = h_smooth > threshold
    if half_width <= 0:
        return ~occupied
    n = occupied.shape[0]
    hw = min(half_width, (n - 1) // 2)
    padded = np.concatenate((occupied[-hw:], occupied, occupied[:hw])).astype(np.int8)
    c = np.cumsum(padded, dtype=np.int32)
    c = np.concatenate((np.zeros(1, dtype=np.int32), c))
    window = c[2 * hw + 1 :] - c[: -(2 * hw + 1)]  # occupied count over each window
    out: BoolArray = window == 0
    return out


def is_clear(h_smooth: FloatArray, sector: int, threshold: float, half_width: int) -> bool:
    """Whether the ±half_width sectors around ``sector`` are all ≤ threshold."""
    n = h_smooth.shape[0]
    idx = np.arange(sector - half_width, sector + half_width + 1) % n
    return bool((h_smooth[idx] <= threshold).all())


def circular_distance(a: npt.ArrayLike, b: float, n: int) -> FloatArray:
    """Sector distance on a ring of n sectors (0..n/2)."""
    d = np.abs(np.asarray(a, dtype=np.float64) - b) % n
    out: FloatArray = np.minimum(d, n - d)
    return out


def choose_valley(
    h_smooth: FloatArray,
    goal_sector: float,
    threshold: float,
    half_width: int,
    side: int = 0,
    margin: int = 0,
) -> tuple[int, int, bool]:
    """The valley sector nearest the goal direction: (sector, side, whether it is free).

    ``side`` = 0: the free sector at the least circular distance from the goal (ties go
    counter-clockwise), and the side it lies on is returned (+1 counter-clockwise, −1
    clockwise).  ``side`` = ±1: the first free sector met when scanning from the goal direction
    in that sense — the committed side keeps a trap escape from flip-flopping between left and
    right.  When nothing is free: the minimum of h' (the "minimum histogram"), side unchanged.
    ``margin`` > ``half_width``: the free sector found is then moved to keep ``margin`` sectors
    from both edges of its opening (:func:`keep_margin`).  Sectors are in the histogram's (body)
    frame.
    """
    n = h_smooth.shape[0]
    free = free_sectors(h_smooth, threshold, half_width)
    sectors = np.arange(n, dtype=np.float64)
    if not np.count_nonzero(free):
        cost = circular_distance(sectors, goal_sector, n)
        return int(np.argmin(h_smooth + 1e-9 * cost)), side, False
    if side == 0:
        ccw = (sectors - goal_sector) % n  # 0..n: counter-clockwise offset from the goal
        cw = (goal_sector - sectors) % n
        cost = np.minimum(ccw, cw + 1e-6)  # equal distance: counter-clockwise wins
        k = int(np.argmin(np.where(free, cost, math.inf)))
        side = 1 if ccw[k] <= cw[k] + 1e-6 else -1
    else:
        offset = ((sectors - goal_sector) * side) % n
        k = int(np.argmin(np.where(free, offset, math.inf)))
    if margin > half_width:
        k = keep_margin(h_smooth > threshold, k, round(goal_sector), margin)
    return k, side, True


def keep_margin(occupied: BoolArray, sector: int, goal_sector: int, margin: int) -> int:
    """VFH's valley rule inside the opening (run of unoccupied sectors) holding ``sector``.

    ``sector`` (the scan's free sector) is moved the least that keeps it at least ``margin``
    sectors from both edges of its opening, toward the goal direction taken the short way round
    from ``sector``: the clamp of that goal copy to [first + margin, last − margin].  An opening
    narrower than 2·margin + 1 sectors: its centre.  An all-free ring (no edges) leaves
    ``sector`` as it is.  Measuring the goal from ``sector`` keeps the side the scan committed
    to: in an opening wider than half the ring, a scan that went the long way round stays on
    that side (the goal's copy inside the opening would pull it back toward the goal, which
    measured worse; paper-notes V11).
    """
    n = int(occupied.shape[0])
    if not np.count_nonzero(occupied):
        return sector
    occ: list[bool] = occupied.tolist()
    # unoccupied sectors clockwise of ``sector`` within the opening: the first occupied one in
    # sector − 1, sector − 2, … (one list scan in C) ...
    c = sector % n
    lo = (occ[:c][::-1] + occ[c:][::-1]).index(True)
    # ... and counter-clockwise: sector + 1, sector + 2, …
    hi = (occ[c + 1 :] + occ[: c + 1]).index(True)
    a, b = sector - lo, sector + hi  # the opening, unwrapped around ``sector``
    if b - a < 2 * margin:
        return ((a + b) // 2) % n
    goal = sector + round(math.remainder(goal_sector - sector, n))  # unwrapped near ``sector``
    return min(max(goal, a + margin), b - margin) % n


class ValleyFinder:
    """:func:`free_sectors`, :func:`is_clear` and :func:`choose_valley` with precomputed tables.

    The planner's fast path (same results as the functions, pinned by the tests): the scan
    orders from every goal sector, counter-clockwise and clockwise, are precomputed n × n tables.
    """

    __slots__ = (
        "_ccw",
        "_clear_win",
        "_cw",
        "_kernel",
        "_pad",
        "clear_half_width",
        "half_width",
        "n",
    )

    def __init__(self, n_sectors: int, half_width: int, clear_half_width: int) -> None:
        n = int(n_sectors)
        self.n = n
        self.half_width = min(int(half_width), (n - 1) // 2)
        self.clear_half_width = min(int(clear_half_width), (n - 1) // 2)
        self._kernel: FloatArray = np.ones(2 * self.half_width + 1)
        self._pad: npt.NDArray[np.intp] = np.arange(-self.half_width, n + self.half_width) % n
        j = np.arange(n, dtype=np.intp)
        self._ccw: npt.NDArray[np.intp] = (j[:, None] + j[None, :]) % n  # row g: g, g+1, …
        self._cw: npt.NDArray[np.intp] = (j[:, None] - j[None, :]) % n  # row g: g, g−1, …
        w = np.arange(-self.clear_half_width, self.clear_half_width + 1, dtype=np.intp)
        self._clear_win: npt.NDArray[np.intp] = (j[:, None] + w[None, :]) % n

    def free(self, h_smooth: FloatArray, threshold: float) -> BoolArray:
        """:func:`free_sectors` with ``half_width``."""
        hw = self.half_width
        if hw <= 0:
            out0: BoolArray = h_smooth <= threshold
            return out0
        occ = (h_smooth > threshold).astype(np.float64).take(self._pad)  # circular padding
        out: BoolArray = np.correlate(occ, self._kernel, "valid") < 0.5  # occupied count 0
        return out

    def is_clear(self, h_smooth: FloatArray, sector: int, threshold: float) -> bool:
        """:func:`is_clear` with ``clear_half_width``."""
        return bool(h_smooth.take(self._clear_win[sector % self.n]).max() <= threshold)

    def choose(
        self,
        h_smooth: FloatArray,
        goal_sector: int,
        threshold: float,
        side: int = 0,
        margin: int = 0,
    ) -> tuple[int, int, bool]:
        """:func:`choose_valley` for an integer goal sector."""
        free = self.free(h_smooth, threshold)
        g = goal_sector % self.n
        if not np.count_nonzero(free):
            cost = circular_distance(np.arange(self.n), g, self.n)
            return int(np.argmin(h_smooth + 1e-9 * cost)), side, False
        ccw_order, cw_order = self._ccw[g], self._cw[g]
        j_ccw = int(free.take(ccw_order).argmax())  # first free scanning counter-clockwise
        j_cw = int(free.take(cw_order).argmax())
        if side == 0:
            side = 1 if j_ccw <= j_cw else -1
        k = int(ccw_order[j_ccw]) if side > 0 else int(cw_order[j_cw])
        if margin > self.half_width:
            k = keep_margin(h_smooth > threshold, k, g, margin)
        return k, side, True


class StallDetector:
    """No progress toward the goal of ≥ ``progress_m`` over ``window_s`` → stalled."""

    __slots__ = ("_best", "_t_best", "progress_m", "window_s")

    def __init__(self, window_s: float, progress_m: float) -> None:
        self.window_s = float(window_s)
        self.progress_m = float(progress_m)
        self._best = math.inf
        self._t_best = 0.0

    def reset(self, t: float = 0.0, distance: float = math.inf) -> None:
        self._best = distance
        self._t_best = t

    def update(self, t: float, distance: float) -> bool:
        """Record the distance to the goal at time t; True when stalled."""
        if distance < self._best - self.progress_m or not math.isfinite(self._best):
            self._best = distance
            self._t_best = t
        return t - self._t_best > self.window_s
