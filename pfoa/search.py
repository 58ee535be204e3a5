"""Grid search and path following shared by the navigator's route layer and the baselines.

* :class:`GridAStar` — 8-connected A* on a boolean free map (eq. 17, f = g + h), resumable: it
  can be advanced by a bounded number of expansions at a time, so a caller with a per-step time
  budget spreads one search over several steps.  :func:`grid_astar` runs it to the end.
* :class:`Polyline` — a path to follow: monotone closest-point progress along it and the point
  a given arc length along it (pure pursuit's carrot, the route layer's look-ahead point).

Every search is bounded by an expansion limit; none can hang.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["NEIGHBOURS", "GridAStar", "GridPath", "Polyline", "grid_astar"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

NEIGHBOURS = tuple(
    (di, dj, math.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj
)


@dataclass(frozen=True, slots=True)
class GridPath:
    """A grid search's result: cells from start to goal and the path cost (m)."""

    cells: tuple[tuple[int, int], ...]
    cost_m: float
    expansions: int


class GridAStar:
    """8-connected A* on ``free`` (eq. 17, f = g + h, h = w·Euclidean distance), resumable.

    Without ``edges``, a diagonal move needs one of its two orthogonal neighbours free (no
    squeezing between two blocked corners).  ``edges`` (nx, ny, 8), when given, says which moves
    are allowed instead, in the order of :data:`NEIGHBOURS`.  ``heuristic_weight`` w ≥ 1 inflates
    h (weighted A*: at most w times the shortest cost, far fewer expansions); 1 is plain A*.
    ``cost`` (nx, ny) ≥ 0, when given, makes a move into cell n cost its length × (1 + cost[n])
    (h stays admissible), e.g. a price on cells near obstacles.

    :meth:`advance` expands at most a given number of nodes and says whether the search is over;
    :attr:`result` is then the path, or ``None`` when the goal is unreachable or more than
    ``max_expansions`` nodes were expanded in total.

    Cells are kept as flat indices k = (i + 1)·(ny + 2) + j + 1 into a map one cell larger on
    every side (the border is never free, so no move needs a bounds check): free and "free and
    not yet expanded" a byte per cell, g and the parents in lists, the cost read in place.  k
    orders cells as (i, j) does, so the heap's entries (f, g, k) pop in the order (f, g, (i, j))
    would: the same expansions and paths as a search on (i, j) tuples.
    """

    __slots__ = (
        "_avail",
        "_cl",
        "_diag",
        "_el",
        "_fl",
        "_g_best",
        "_heap",
        "_moves",
        "_ortho",
        "_parent",
        "cell_m",
        "done",
        "expansions",
        "goal",
        "max_expansions",
        "result",
        "shape",
        "weight",
    )

    def __init__(
        self,
        free: BoolArray,
        start: tuple[int, int],
        goal: tuple[int, int],
        max_expansions: int,
        cell_m: float = 1.0,
        edges: BoolArray | None = None,
        heuristic_weight: float = 1.0,
        cost: FloatArray | None = None,
    ) -> None:
        if not heuristic_weight >= 1.0:
            raise ValueError(f"heuristic_weight must be >= 1, got {heuristic_weight!r}")
        nx, ny = free.shape
        self.shape = (int(nx), int(ny))
        self.goal = goal
        self.cell_m = float(cell_m)
        self.max_expansions = int(max_expansions)
        self.weight = float(heuristic_weight)
        self.expansions = 0
        self.result: GridPath | None = None
        self.done = False
        self._fl = b""
        self._avail = bytearray()  # free and not yet expanded
        self._el: list[list[bool] | None] | None = None
        self._cl: list[float] | memoryview | None = None
        self._g_best: list[float] = []
        self._parent: list[int] = []
        self._heap: list[tuple[float, float, int]] = []
        inside = all(0 <= q[0] < nx and 0 <= q[1] < ny for q in (start, goal))
        if not (inside and free[start] and free[goal]):
            self.done = True
            self._moves: tuple[tuple[int, int, float, int, int, int, int], ...] = ()
            self._ortho: list[tuple[int, float, int, int]] = []
            self._diag: list[tuple[int, float, int, int, int, int]] = []
            return
        w = int(ny) + 2
        n = (int(nx) + 2) * w
        pad = np.zeros((int(nx) + 2, w), dtype=bool)
        pad[1:-1, 1:-1] = free
        self._fl = pad.tobytes()  # 1 free, 0 blocked (a byte per cell)
        self._avail = bytearray(self._fl)
        if edges is not None:
            el: list[list[bool] | None] = [None] * n
            for i, row in enumerate(np.asarray(edges, dtype=bool).tolist()):
                el[(i + 1) * w + 1 : (i + 1) * w + 1 + ny] = row
            self._el = el
        if cost is not None:
            # read in place (a memoryview: no list of floats to build at the start)
            cl = np.ones((int(nx) + 2, w))
            cl[1:-1, 1:-1] = 1.0 + np.asarray(cost, dtype=np.float64)
            self._cl = cl.ravel().data
        elif edges is None:
            self._cl = [1.0] * n  # c·1.0 == c: the same g as without a cost
        self._g_best = [math.inf] * n
        self._parent = [-1] * n
        k0 = (start[0] + 1) * w + start[1] + 1
        self._g_best[k0] = 0.0
        self._heap = [(self._h(*start), 0.0, k0)]
        # per move: its flat offset, its index in NEIGHBOURS, its length, (diagonals) the flat
        # offsets of the two orthogonal neighbours it passes between (0: an orthogonal move),
        # and (di, dj)
        self._moves = tuple(
            (di * w + dj, d, c, di * w if dj else 0, dj if di else 0, di, dj)
            for d, (di, dj, c) in enumerate(NEIGHBOURS)
        )
        self._ortho = [(off, c, di, dj) for off, _, c, sa, _, di, dj in self._moves if not sa]
        self._diag = [(off, c, sa, sb, di, dj) for off, _, c, sa, sb, di, dj in self._moves if sa]

    def _h(self, i: int, j: int) -> float:  # eq. 17's h(n): admissible, consistent for w = 1
        return self.weight * math.hypot(i - self.goal[0], j - self.goal[1])

    def advance(self, budget: int) -> bool:
        """Expand at most ``budget`` nodes; True once the search is over (see :attr:`result`)."""
        if self.done:
            return True
        w = self.shape[1] + 2
        fl, avail, el, cl, heap = self._fl, self._avail, self._el, self._cl, self._heap
        g_best, parent, moves = self._g_best, self._parent, self._moves
        gi, gj = self.goal
        goal = (gi + 1) * w + gj + 1
        weight, hypot, push, pop = self.weight, math.hypot, heapq.heappush, heapq.heappop
        ortho, diag = self._ortho, self._diag
        expansions, limit = self.expansions, self.max_expansions
        used = 0
        while heap:
            if used >= budget:
                self.expansions = expansions
                return False
            _, g, node = pop(heap)
            if not avail[node]:
                continue  # expanded already (a stale entry)
            if node == goal:
                cells = [node]
                while parent[cells[-1]] >= 0:
                    cells.append(parent[cells[-1]])
                path = tuple((k // w - 1, k % w - 1) for k in reversed(cells))
                self.result = GridPath(path, g * self.cell_m, expansions)
                break
            avail[node] = False
            expansions += 1
            used += 1
            if expansions > limit:
                break
            ui, uj = divmod(node, w)
            hi, hj = ui - 1 - gi, uj - 1 - gj  # (i − goal i, j − goal j)
            # the relax step (g, parent, push) is written out in each of the three loops on
            # purpose: a helper call per neighbour would be most of the search's cost
            if el is None:
                assert cl is not None
                for off, c, di, dj in ortho:  # the orthogonal moves, then the diagonal ones
                    m = node + off
                    if avail[m]:
                        ng = g + c * cl[m]  # eq. 17's g(n): path length
                        if ng < g_best[m]:
                            g_best[m] = ng
                            parent[m] = node
                            # eq. 17: f = g + h, h = w·|(a, b) − goal|
                            push(heap, (ng + weight * hypot(hi + di, hj + dj), ng, m))
                for off, c, sa, sb, di, dj in diag:
                    m = node + off
                    if avail[m] and (fl[node + sa] or fl[node + sb]):
                        ng = g + c * cl[m]
                        if ng < g_best[m]:
                            g_best[m] = ng
                            parent[m] = node
                            push(heap, (ng + weight * hypot(hi + di, hj + dj), ng, m))
                continue
            allowed = el[node]
            assert allowed is not None
            for off, d, c, _, _, di, dj in moves:
                m = node + off
                if avail[m] and allowed[d]:
                    ng = g + (c if cl is None else c * cl[m])
                    if ng < g_best[m]:
                        g_best[m] = ng
                        parent[m] = node
                        push(heap, (ng + weight * hypot(hi + di, hj + dj), ng, m))
        self.expansions = expansions
        self.done = True
        self._heap, self._avail, self._fl, self._g_best, self._parent = [], bytearray(), b"", [], []
        self._el = self._cl = None
        return True


def grid_astar(
    free: BoolArray,
    start: tuple[int, int],
    goal: tuple[int, int],
    max_expansions: int,
    cell_m: float = 1.0,
    edges: BoolArray | None = None,
) -> GridPath | None:
    """:class:`GridAStar` run to the end: the path, or ``None`` (unreachable, or more than
    ``max_expansions`` expansions)."""
    search = GridAStar(free, start, goal, max_expansions, cell_m, edges)
    search.advance(max_expansions + 1)
    return search.result


class Polyline:
    """A path to follow: ``points`` (N, 2), N ≥ 1, with its cumulative arc length."""

    __slots__ = ("cum", "points")

    def __init__(self, points: FloatArray) -> None:
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if pts.shape[0] < 1:
            raise ValueError("Polyline needs at least one point")
        self.points: FloatArray = pts
        seg = np.diff(pts, axis=0)
        self.cum: FloatArray = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])

    @property
    def length_m(self) -> float:
        return float(self.cum[-1])

    def project(self, x: float, y: float, from_s: float, window_m: float) -> tuple[float, float]:
        """(arc length, distance) of the point of the path nearest (x, y), searched from arc
        length ``from_s`` to ``from_s + window_m`` (monotone progress: never behind ``from_s``)."""
        pts, cum = self.points, self.cum
        if pts.shape[0] < 2:
            return from_s, math.hypot(pts[0, 0] - x, pts[0, 1] - y)
        lo = int(np.searchsorted(cum, from_s, side="right")) - 1
        hi = int(np.searchsorted(cum, from_s + window_m, side="right"))
        lo = max(0, min(lo, pts.shape[0] - 2))
        hi = max(lo + 1, min(hi, pts.shape[0] - 1))
        a = pts[lo:hi]
        e = pts[lo + 1 : hi + 1] - a
        ee = np.maximum(np.einsum("ij,ij->i", e, e), 1e-18)
        u = np.clip(((x - a[:, 0]) * e[:, 0] + (y - a[:, 1]) * e[:, 1]) / ee, 0.0, 1.0)
        qx, qy = a[:, 0] + u * e[:, 0], a[:, 1] + u * e[:, 1]
        d = np.hypot(qx - x, qy - y)
        k = int(np.argmin(d))
        s = float(cum[lo + k] + u[k] * math.sqrt(ee[k]))
        return max(from_s, s), float(d[k])

    def point_at(self, s: float) -> tuple[float, float]:
        """The point at arc length ``s`` (clamped to the path's ends)."""
        pts, cum = self.points, self.cum
        if s >= cum[-1]:
            return float(pts[-1, 0]), float(pts[-1, 1])
        i = max(0, int(np.searchsorted(cum, s, side="right")) - 1)
        seg = cum[i + 1] - cum[i]
        t = (s - cum[i]) / seg if seg > 0.0 else 0.0
        q = pts[i] + t * (pts[i + 1] - pts[i])
        return float(q[0]), float(q[1])
