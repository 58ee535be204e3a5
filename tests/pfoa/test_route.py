"""The route layer: a route on the robot's own certainty grid and the look-ahead point on it."""

from __future__ import annotations

import bisect
import functools
import heapq
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa.grid import CertaintyGrid
from pfoa.route import RouteLayer, RouteParams, _Memory
from pfoa.search import NEIGHBOURS, GridAStar, Polyline, grid_astar

CELL = 0.1


def make_grid(x: float = 0.0, y: float = 0.0) -> CertaintyGrid:
    grid = CertaintyGrid(CELL, 64, 1.0)
    grid.recenter(x, y)
    return grid


def wall(grid: CertaintyGrid, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """Certain cells (CV 1) along a segment; returns their centres (N, 2)."""
    n = max(2, math.ceil(math.hypot(x1 - x0, y1 - y0) / (0.5 * CELL)) + 1)
    t = np.linspace(0.0, 1.0, n)
    pts = (x0 + t * (x1 - x0)) + 1j * (y0 + t * (y1 - y0))
    grid.add_points(pts, np.ones(n))
    cells = {(math.floor(p.real / CELL), math.floor(p.imag / CELL)) for p in pts}
    return (np.array(sorted(cells), dtype=np.float64) + 0.5) * CELL


def settle(
    layer: RouteLayer,
    grid: CertaintyGrid,
    pose: tuple[float, float],
    goal: tuple[float, float],
    t0: float = 0.0,
    steps: int = 200,
) -> tuple[tuple[float, float], float]:
    """Call target until no search is running; returns the last target and time."""
    t = t0
    q = layer.target(grid, pose, goal, t)
    for _ in range(steps):
        if not layer.searching:
            break
        t += 0.05
        q = layer.target(grid, pose, goal, t)
    assert not layer.searching
    return q, t


def distance_to_polyline(pts: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Distance from each point of q (M, 2) to the polyline pts (N, 2)."""
    a, b = pts[:-1], pts[1:]
    e = b - a
    ee = np.maximum((e * e).sum(axis=1), 1e-18)
    rel = q[:, None, :] - a[None, :, :]
    u = np.clip((rel * e[None]).sum(axis=2) / ee[None], 0.0, 1.0)
    d = np.hypot(rel[..., 0] - u * e[None, :, 0], rel[..., 1] - u * e[None, :, 1])
    out: np.ndarray = d.min(axis=1)
    return out


def test_unknown_is_free_route_is_straight() -> None:
    layer = RouteLayer(RouteParams(replan_period_s=0.0), robot_radius_m=0.2)
    grid = make_grid()
    q, _ = settle(layer, grid, (0.0, 0.0), (2.5, 1.0))
    route = layer.route
    assert route is not None and layer.route_count == 1
    # no detour: an 8-connected shortest path (25 cells across, 10 up: 15 straight + 10
    # diagonal moves) inside the start/goal box
    assert Polyline(route).length_m <= (15 + 10 * math.sqrt(2.0)) * CELL + CELL
    assert route[:, 0].min() >= 0.0 and route[:, 0].max() <= 2.5 + 1e-9
    assert route[:, 1].min() >= 0.0 and route[:, 1].max() <= 1.0 + CELL
    assert math.hypot(*q) == pytest.approx(layer.params.lookahead_m, abs=CELL)


def test_no_grid_yet_aims_at_the_goal() -> None:
    layer = RouteLayer()
    assert layer.target(CertaintyGrid(CELL, 64, 1.0), (0.0, 0.0), (3.0, 1.0), 0.0) == (3.0, 1.0)


def test_search_is_spread_over_calls() -> None:
    layer = RouteLayer(RouteParams(expansions_per_step=2), robot_radius_m=0.2)
    grid = make_grid()
    q = layer.target(grid, (0.0, 0.0), (2.5, 0.0), 0.0)
    assert layer.searching and layer.route is None
    assert q == (2.5, 0.0)  # no route yet: the goal itself
    _, _ = settle(layer, grid, (0.0, 0.0), (2.5, 0.0), 0.05)
    assert layer.route is not None


def test_a_new_wall_forces_a_replan_round_it() -> None:
    p = RouteParams(replan_period_s=0.0)
    layer = RouteLayer(p, robot_radius_m=0.2)
    grid = make_grid()
    _, t = settle(layer, grid, (0.0, 0.0), (2.5, 0.0))
    assert layer.plan_count == 1
    cells = wall(grid, 1.2, -1.0, 1.2, 1.0)  # across the straight route
    layer.target(grid, (0.0, 0.0), (2.5, 0.0), t + 0.05)
    assert layer.last_reason == "blocked" and layer.plan_count == 2
    settle(layer, grid, (0.0, 0.0), (2.5, 0.0), t + 0.1)
    route = layer.route_cells
    assert route is not None and layer.route_count == 2
    # the new route goes round the wall, keeping the inflation from every wall cell
    inner = route[1:-1]
    d = np.hypot(inner[:, None, 0] - cells[None, :, 0], inner[:, None, 1] - cells[None, :, 1])
    assert d.min() >= layer.inflation_m - 1e-9
    assert np.abs(route[:, 1]).max() > 1.0 + layer.inflation_m - CELL


def test_a_wall_beside_the_route_does_not_force_a_replan() -> None:
    layer = RouteLayer(RouteParams(replan_period_s=0.0), robot_radius_m=0.2)
    grid = make_grid()
    _, t = settle(layer, grid, (0.0, 0.0), (2.5, 0.0))
    wall(grid, 0.5, 1.0, 2.0, 1.0)  # 1 m to the side: farther than the inflation
    layer.target(grid, (0.0, 0.0), (2.5, 0.0), t + 0.05)
    assert layer.plan_count == 1 and not layer.searching


def test_a_stall_forces_a_replan() -> None:
    p = RouteParams(replan_period_s=0.0, stall_window_s=1.0, stall_progress_m=0.1)
    layer = RouteLayer(p, robot_radius_m=0.2)
    grid = make_grid()
    _, t = settle(layer, grid, (0.0, 0.0), (2.5, 0.0))
    n = layer.plan_count
    # the robot does not move: after the stall window the route is planned again
    for k in range(1, 19):
        layer.target(grid, (0.0, 0.0), (2.5, 0.0), t + 0.05 * k)
    assert layer.plan_count == n
    for k in range(19, 25):
        layer.target(grid, (0.0, 0.0), (2.5, 0.0), t + 0.05 * k)
    assert layer.plan_count == n + 1 and layer.last_reason == "stall"


def test_progress_prevents_a_stall_replan() -> None:
    p = RouteParams(replan_period_s=0.0, stall_window_s=1.0, stall_progress_m=0.1)
    layer = RouteLayer(p, robot_radius_m=0.2)
    grid = make_grid()
    _, t = settle(layer, grid, (0.0, 0.0), (2.5, 0.0))
    for k in range(1, 40):
        x = 0.03 * k  # 0.6 m/s
        grid.recenter(x, 0.0)
        layer.target(grid, (x, 0.0), (2.5, 0.0), t + 0.05 * k)
    assert layer.plan_count == 1


def test_lookahead_point_lies_on_the_route() -> None:
    layer = RouteLayer(RouteParams(replan_period_s=0.0), robot_radius_m=0.2)
    grid = make_grid()
    wall(grid, 1.2, -1.0, 1.2, 0.6)  # the route bends round its upper end
    _, t = settle(layer, grid, (0.0, 0.0), (2.5, 0.0))
    route = layer.route
    assert route is not None
    for k, pose in enumerate([(0.0, 0.0), (0.3, 0.3), (0.6, 0.6), (1.0, 1.0), (1.5, 0.8)]):
        grid.recenter(*pose)
        q = np.array(layer.target(grid, pose, (2.5, 0.0), t + 0.05 * (k + 1)))
        assert layer.route is route or np.array_equal(layer.route, route)
        assert distance_to_polyline(route, q[None, :])[0] < 1e-9
        # ahead of the robot's progress by at most the look-ahead
        s = Polyline(route).project(float(q[0]), float(q[1]), layer.progress_m, 10.0)[0]
        assert layer.progress_m - 1e-9 <= s <= layer.progress_m + layer.params.lookahead_m + 1e-9


def test_route_through_a_door_keeps_the_inflation_margin() -> None:
    layer = RouteLayer(RouteParams(margin_m=0.1), robot_radius_m=0.2)
    grid = make_grid()
    # a wall at x = 1.2 with a 1.0 m door at y ∈ [1.0, 2.0], the goal straight across below it
    cells = np.vstack([wall(grid, 1.2, -3.0, 1.2, 1.0), wall(grid, 1.2, 2.0, 1.2, 3.0)])
    settle(layer, grid, (0.0, 0.0), (2.5, 0.0))
    route = layer.route_cells
    assert route is not None
    inner = route[1:-1]
    d = np.hypot(inner[:, None, 0] - cells[None, :, 0], inner[:, None, 1] - cells[None, :, 1])
    assert d.min() >= layer.inflation_m - 1e-9
    crossing = route[np.argmin(np.abs(route[:, 0] - 1.25))]
    assert 1.0 + layer.inflation_m - CELL <= crossing[1] <= 2.0 - layer.inflation_m + CELL


def test_margin_closing_every_way_falls_back_to_the_radius() -> None:
    layer = RouteLayer(RouteParams(margin_m=0.35), robot_radius_m=0.2)
    grid = make_grid()
    # a closed room whose one way out is a 1.0 m door (its cells 1.0 m apart): closed with
    # 0.55 m of inflation, open with the 0.2 m radius alone
    cells = np.vstack(
        [
            wall(grid, 1.2, -1.5, 1.2, -0.5),
            wall(grid, 1.2, 0.5, 1.2, 1.5),
            wall(grid, -1.5, 1.5, 1.2, 1.5),
            wall(grid, -1.5, -1.5, 1.2, -1.5),
            wall(grid, -1.5, -1.5, -1.5, 1.5),
        ]
    )
    settle(layer, grid, (0.0, 0.0), (2.5, 0.0))
    route = layer.route_cells
    assert route is not None
    inner = route[1:-1]
    d = np.hypot(inner[:, None, 0] - cells[None, :, 0], inner[:, None, 1] - cells[None, :, 1])
    assert layer.robot_radius_m <= d.min() < layer.inflation_m


def test_reset_forgets_everything() -> None:
    layer = RouteLayer()
    grid = make_grid()
    wall(grid, 1.2, -1.0, 1.2, 1.0)
    settle(layer, grid, (0.0, 0.0), (2.5, 0.0))
    layer.reset()
    assert layer.route is None and layer.plan_count == 0 and not layer.searching


@pytest.mark.parametrize(
    "bad",
    [
        {"lookahead_m": 0.0},
        {"margin_m": -0.1},
        {"heuristic_weight": 0.9},
        {"expansions_per_step": 0},
        {"stall_window_s": math.nan},
    ],
)
def test_params_are_checked(bad: dict[str, float]) -> None:
    with pytest.raises(ValueError, match="RouteParams"):
        RouteParams(**bad)  # type: ignore[arg-type]


# --- the shared search -------------------------------------------------------------------
def test_grid_astar_resumed_in_pieces_equals_one_run() -> None:
    free = np.ones((30, 20), dtype=bool)
    free[10, 0:15] = False
    free[20, 5:20] = False
    whole = grid_astar(free, (0, 0), (29, 19), 10_000)
    search = GridAStar(free, (0, 0), (29, 19), 10_000)
    calls = 1
    while not search.advance(7):
        calls += 1
    assert whole is not None and search.result is not None
    assert search.result.cells == whole.cells and search.result.cost_m == whole.cost_m
    assert calls > 1


def test_grid_astar_cost_steers_the_path() -> None:
    free = np.ones((9, 9), dtype=bool)
    cost = np.zeros((9, 9))
    cost[:, 4] = 5.0  # the straight row is dear
    cost[4, 4] = 0.0
    direct = grid_astar(free, (0, 4), (8, 4), 1000)
    assert direct is not None and all(c[1] == 4 for c in direct.cells)
    search = GridAStar(free, (0, 4), (8, 4), 1000, cost=cost)
    search.advance(1001)
    assert search.result is not None
    assert any(c[1] != 4 for c in search.result.cells)
    # hand check: entering each cell costs its step length × (1 + cost of the cell)
    total = 0.0
    for (a, b), (c, d) in zip(search.result.cells, search.result.cells[1:], strict=False):
        total += math.hypot(c - a, d - b) * (1.0 + cost[c, d])
    assert search.result.cost_m == pytest.approx(total)


def test_grid_astar_weight_must_be_at_least_one() -> None:
    with pytest.raises(ValueError, match="heuristic_weight"):
        GridAStar(np.ones((3, 3), dtype=bool), (0, 0), (2, 2), 10, heuristic_weight=0.5)


class _AStarAsItWas:
    """The search as it was on (i, j) tuples, sets and dicts: the reference for the flat one."""

    def __init__(
        self,
        free: np.ndarray,
        start: tuple[int, int],
        goal: tuple[int, int],
        max_expansions: int,
        edges: np.ndarray | None,
        weight: float,
        cost: np.ndarray | None,
    ) -> None:
        self.shape, self.goal, self.limit, self.weight = free.shape, goal, max_expansions, weight
        self.expansions, self.done = 0, False
        self.result: tuple[tuple[tuple[int, int], ...], float, int] | None = None
        self.g_best, self.parent = {start: 0.0}, {}  # type: dict[tuple[int, int], float], dict
        self.closed: set[tuple[int, int]] = set()
        self.heap = [(self.h(*start), 0.0, start)]
        self.fl, self.el = free.tolist(), edges.tolist() if edges is not None else None
        self.cl = (1.0 + cost).tolist() if cost is not None else None
        ok = all(0 <= q[0] < free.shape[0] and 0 <= q[1] < free.shape[1] for q in (start, goal))
        self.done = not (ok and free[start] and free[goal])

    def h(self, i: int, j: int) -> float:
        return self.weight * math.hypot(i - self.goal[0], j - self.goal[1])

    def advance(self, budget: int) -> bool:
        if self.done:
            return True
        (nx, ny), fl, el, cl = self.shape, self.fl, self.el, self.cl
        used = 0
        while self.heap:
            if used >= budget:
                return False
            _, g, node = heapq.heappop(self.heap)
            if node in self.closed:
                continue
            if node == self.goal:
                cells = [node]
                while cells[-1] in self.parent:
                    cells.append(self.parent[cells[-1]])
                self.result = (tuple(reversed(cells)), g, self.expansions)
                break
            self.closed.add(node)
            self.expansions += 1
            used += 1
            if self.expansions > self.limit:
                break
            i, j = node
            for d, (di, dj, c) in enumerate(NEIGHBOURS):
                a, b = i + di, j + dj
                if not (0 <= a < nx and 0 <= b < ny) or not fl[a][b] or (a, b) in self.closed:
                    continue
                if el is not None:
                    if not el[i][j][d]:
                        continue
                elif di and dj and not (fl[a][j] or fl[i][b]):
                    continue
                ng = g + (c if cl is None else c * cl[a][b])
                if ng < self.g_best.get((a, b), math.inf):
                    self.g_best[(a, b)] = ng
                    self.parent[(a, b)] = node
                    heapq.heappush(self.heap, (ng + self.h(a, b), ng, (a, b)))
        self.done = True
        return True


@settings(max_examples=120, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(1, 40),
    st.integers(1, 40),
    st.floats(0.0, 0.5),
    st.sampled_from(["none", "cost", "edges", "both"]),
    st.sampled_from([1.0, 1.5, 3.0]),
    st.integers(1, 80),
    st.integers(5, 2000),
)
def test_grid_astar_on_flat_cells_equals_the_search_as_it_was(
    seed: int,
    nx: int,
    ny: int,
    blocked: float,
    kind: str,
    weight: float,
    budget: int,
    limit: int,
) -> None:
    """The same answer of every advance, the same expansions, cells and cost (bit for bit) as
    the search on (i, j) tuples, with and without a cost or edges (or both), out-of-map
    starts and goals included."""
    rng = np.random.default_rng(seed)
    free = rng.random((nx, ny)) >= blocked
    start = (int(rng.integers(-1, nx + 1)), int(rng.integers(-1, ny + 1)))
    goal = (int(rng.integers(-1, nx + 1)), int(rng.integers(-1, ny + 1)))
    cost = rng.random((nx, ny)) * 3.0 if kind in ("cost", "both") else None
    edges = rng.random((nx, ny, 8)) < 0.8 if kind in ("edges", "both") else None
    new = GridAStar(free, start, goal, limit, 0.1, edges, weight, cost)
    old = _AStarAsItWas(free, start, goal, limit, edges, weight, cost)
    while True:
        over = new.advance(budget)
        assert over == old.advance(budget)
        assert new.expansions == old.expansions
        if over:
            break
    if old.result is None:
        assert new.result is None
    else:
        assert new.result is not None
        cells, g, expansions = old.result
        assert new.result.cells == cells
        assert new.result.cost_m == g * 0.1
        assert new.result.expansions == expansions


def test_periodic_replans_do_not_hide_a_stall() -> None:
    p = RouteParams(replan_period_s=0.5, stall_window_s=1.0, stall_progress_m=0.1)
    layer = RouteLayer(p, robot_radius_m=0.2)
    grid = make_grid()
    _, t = settle(layer, grid, (0.0, 0.0), (2.5, 0.0))
    reasons = set()
    for k in range(1, 40):
        layer.target(grid, (0.0, 0.0), (2.5, 0.0), t + 0.05 * k)
        reasons.add(layer.last_reason)
    assert {"period", "stall"} <= reasons


# --- the per-step work's restatements, pinned to the code they replaced -------------------------


def _stamped_now(mem: _Memory, i: int, j: int, sign: int) -> None:
    """The stamp as it was: every count and the proximity at once."""
    r = mem.r
    a, b = i - mem.oi, j - mem.oj
    win = (slice(a - r, a + r + 1), slice(b - r, b + r + 1))
    for arr, k in ((mem.infl, mem.k_infl), (mem.body, mem.k_body), (mem.prox, mem.k_prox)):
        arr[win] += sign * k


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(-30, 30), st.integers(-30, 30), st.sampled_from([1, -1])),
        min_size=1,
        max_size=25,
    ),
    st.integers(0, 24),
)
def test_deferred_body_and_prox_stamps_equal_immediate_ones(
    stamps: list[tuple[int, int, int]], grow_at: int
) -> None:
    """body and prox brought up to date at flush (in order) are bit for bit the immediate sums,
    across a growth of the arrays in between; infl is up to date at every stamp."""
    new, old = (_Memory(2.5, 2.0, 7.5, 4) for _ in range(2))
    for mem in (new, old):
        mem.cover(-10, -10, 10, 10)
    for k, (i, j, sign) in enumerate(stamps):
        if k == grow_at:
            for mem in (new, old):
                mem.cover(i - 5, j - 5, i + 5, j + 5)
        for mem in (new, old):
            mem.cover(i, j, i + 1, j + 1)
        new.stamp(i, j, sign)
        _stamped_now(old, i, j, sign)
        assert np.array_equal(new.infl, old.infl)
    new.flush()
    assert new.pending == []
    assert (new.oi, new.oj) == (old.oi, old.oj)
    assert np.array_equal(new.body, old.body)
    assert np.array_equal(new.prox, old.prox)  # exact: the same additions in the same order


@functools.cache
def _bent_route() -> tuple[RouteLayer, CertaintyGrid, float]:
    layer = RouteLayer(RouteParams(replan_period_s=0.0), robot_radius_m=0.2)
    grid = make_grid()
    wall(grid, 1.2, -1.0, 1.2, 0.6)
    wall(grid, 2.0, 0.2, 2.0, 1.6)
    _, t = settle(layer, grid, (0.0, 0.0), (3.0, 0.0))
    assert layer.route is not None and layer.route.shape[0] >= 4
    return layer, grid, t


def _project_as_it_was(
    layer: RouteLayer, x: float, y: float, from_s: float, window_m: float
) -> tuple[float, float]:
    pts, cum = layer._corners, layer._corner_arc
    lo = max(0, min(bisect.bisect_right(cum, from_s) - 1, len(pts) - 2))
    hi = max(lo + 1, min(bisect.bisect_right(cum, from_s + window_m), len(pts) - 1))
    best_d, best_s = math.inf, from_s
    for k in range(lo, hi):
        (ax, ay), (bx, by) = pts[k], pts[k + 1]
        ex, ey = bx - ax, by - ay
        ee = max(ex * ex + ey * ey, 1e-18)
        u = min(max(((x - ax) * ex + (y - ay) * ey) / ee, 0.0), 1.0)
        d = math.hypot(ax + u * ex - x, ay + u * ey - y)
        if d < best_d:
            best_d, best_s = d, cum[k] + u * math.sqrt(ee)
    return max(from_s, best_s), best_d


def _lookahead_as_it_was(layer: RouteLayer, x: float, y: float) -> tuple[float, float]:
    mem = layer._mem
    assert mem is not None
    cs = CELL
    la = layer.params.lookahead_m
    skip = layer.inflation_m
    q = layer._point_at(layer._s + la)
    for frac in (1.0, 0.75, 0.5, 0.25):
        q = layer._point_at(layer._s + frac * la)
        dx, dy = q[0] - x, q[1] - y
        dist = math.hypot(dx, dy)
        if dist <= skip:
            return q
        step = 0.5 * cs
        n = math.ceil((dist - skip) / step)
        ux, uy = dx / dist, dy / dist
        for k in range(n):
            t = skip + k * step
            if mem.infl[
                math.floor((x + t * ux) / cs) - mem.oi, math.floor((y + t * uy) / cs) - mem.oj
            ]:
                break
        else:
            return q
    return q


_coord = st.floats(-0.5, 3.2, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(_coord, _coord, st.floats(0.0, 5.0), st.floats(0.0, 3.0))
def test_projection_on_per_route_segments_equals_the_old_loop(
    x: float, y: float, from_s: float, window_m: float
) -> None:
    layer, _, _ = _bent_route()
    assert layer._project(x, y, from_s, window_m) == _project_as_it_was(
        layer, x, y, from_s, window_m
    )
    assert layer._length_m == Polyline(layer.route).length_m  # type: ignore[arg-type]


@settings(max_examples=150, deadline=None)
@given(_coord, _coord, st.floats(0.0, 5.0))
def test_lookahead_through_a_memoryview_equals_numpy_indexing(x: float, y: float, s: float) -> None:
    layer, _, _ = _bent_route()
    mem = layer._mem
    assert mem is not None
    kept = layer._s
    try:
        layer._s = s
        assert layer._lookahead(mem, CELL, x, y) == _lookahead_as_it_was(layer, x, y)
    finally:
        layer._s = kept


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(*(st.floats(-6.0, 6.0, allow_nan=False) for _ in range(4)), st.integers(-9, 9)),
        min_size=1,
        max_size=30,
    )
)
def test_skipping_covers_asked_for_before_leaves_the_memory_as_it_was(
    asks: list[tuple[float, float, float, float, int]],
) -> None:
    """The start/goal box and the window are only asked for when not inside what was asked
    before: the memory's origin and size are those of asking every time."""
    layer = RouteLayer()
    skipped, every = _Memory(2.5, 2.0, 7.5, 4), _Memory(2.5, 2.0, 7.5, 4)
    pad = layer.params.padding_m + layer.params.lookahead_m
    grid = CertaintyGrid(CELL, 16, 1.0)
    for x, y, gx, gy, di in asks:
        layer._ensure_box(skipped, CELL, x, y, gx, gy)
        every.cover(
            math.floor((min(x, gx) - pad) / CELL),
            math.floor((min(y, gy) - pad) / CELL),
            math.floor((max(x, gx) + pad) / CELL) + 1,
            math.floor((max(y, gy) + pad) / CELL) + 1,
        )
        grid.recenter(x + di * CELL, y - di * CELL)
        layer._sync(skipped, grid, 0.0)
        assert grid.center_cell is not None
        ci, cj = grid.center_cell
        every.cover(ci - 8, cj - 8, ci + 8, cj + 8)
        assert (skipped.oi, skipped.oj, skipped.occ.shape) == (every.oi, every.oj, every.occ.shape)


@settings(max_examples=200, deadline=None)
@given(_coord, _coord, st.floats(0.0, 5.0), st.integers(0, 10**6), st.integers(1, 4))
def test_lookahead_box_test_equals_the_sample_loop_with_cells_anywhere(
    x: float, y: float, s: float, seed: int, cells: int
) -> None:
    """The look-ahead's early return (nothing in the box of the line's first and last sample
    cells) against the sample loop, with a few blocked cells put anywhere near the robot (on
    the box's edges too)."""
    layer, _, _ = _bent_route()
    mem = layer._mem
    assert mem is not None
    kept, kept_s = mem.infl, layer._s
    rng = np.random.default_rng(seed)
    infl = np.zeros_like(kept)
    ci, cj = math.floor(x / CELL) - mem.oi, math.floor(y / CELL) - mem.oj
    for _ in range(cells):
        infl[ci + rng.integers(-10, 11), cj + rng.integers(-10, 11)] = 1
    try:
        mem.infl, layer._s = infl, s
        assert layer._lookahead(mem, CELL, x, y) == _lookahead_as_it_was(layer, x, y)
    finally:
        mem.infl, layer._s = kept, kept_s
