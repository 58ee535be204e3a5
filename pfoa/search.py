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
    """

    __slots__ = (
        "_cl",
        "_closed",
        "_el",
        "_fl",
        "_g_best",
        "_heap",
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
        self._g_best = {start: 0.0}
        self._parent: dict[tuple[int, int], tuple[int, int]] = {}
        self._closed: set[tuple[int, int]] = set()
        self._heap = [(self._h(*start), 0.0, start)]
        inside = all(0 <= q[0] < nx and 0 <= q[1] < ny for q in (start, goal))
        if not (inside and free[start] and free[goal]):
            self.done = True
            self._fl: list[list[bool]] = []
            self._el: list[list[list[bool]]] | None = None
            self._cl: list[list[float]] | None = None
            return
        self._fl = free.tolist()
        self._el = edges.tolist() if edges is not None else None
        self._cl = (1.0 + np.asarray(cost, dtype=np.float64)).tolist() if cost is not None else None

    def _h(self, i: int, j: int) -> float:  # eq. 17's h(n): admissible, consistent for w = 1
        return self.weight * math.hypot(i - self.goal[0], j - self.goal[1])

    def advance(self, budget: int) -> bool:
        """Expand at most ``budget`` nodes; True once the search is over (see :attr:`result`)."""
        if self.done:
            return True
        nx, ny = self.shape
        fl, el, cl, heap, closed = self._fl, self._el, self._cl, self._heap, self._closed
        g_best, parent, goal, h = self._g_best, self._parent, self.goal, self._h
        used = 0
        while heap:
            if used >= budget:
                return False
            _, g, node = heapq.heappop(heap)
            if node in closed:
                continue
            if node == goal:
                cells = [node]
                while cells[-1] in parent:
                    cells.append(parent[cells[-1]])
                self.result = GridPath(tuple(reversed(cells)), g * self.cell_m, self.expansions)
                break
            closed.add(node)
            self.expansions += 1
            used += 1
            if self.expansions > self.max_expansions:
                break
            i, j = node
            for d, (di, dj, c) in enumerate(NEIGHBOURS):
                a, b = i + di, j + dj
                if not (0 <= a < nx and 0 <= b < ny) or not fl[a][b] or (a, b) in closed:
                    continue
                if el is not None:
                    if not el[i][j][d]:
                        continue
                elif di and dj and not (fl[a][j] or fl[i][b]):
                    continue
                ng = g + (c if cl is None else c * cl[a][b])  # eq. 17's g(n): path length
                if ng < g_best.get((a, b), math.inf):
                    g_best[(a, b)] = ng
                    parent[(a, b)] = node
                    heapq.heappush(heap, (ng + h(a, b), ng, (a, b)))  # eq. 17: f = g + h
        self.done = True
        self._heap, self._closed, self._g_best, self._parent = [], set(), {}, {}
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
