"""pfoa.peer_stage: the grid mask, the grid forgetting and the velocity layer of a step's peers."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa.context import StepContext
from pfoa.grid import CertaintyGrid
from pfoa.orca import orca_velocity
from pfoa.peer_stage import PeerStage
from pfoa.peers import Peer, PeerParams, body_cells, explained_points, usable

P = PeerParams()


def test_begin_keeps_the_usable_peers() -> None:
    stage = PeerStage(P, 0.2, 1.0)
    fresh = Peer(1.0, 0.0, 0.0, 0.0, 0.2, 0.1, "b2")
    stale = Peer(2.0, 0.0, 0.0, 0.0, 0.2, 0.9, "b3")
    assert stage.begin([fresh, stale]) == (fresh,)
    assert stage.peers == (fresh,)
    assert stage.begin([]) == ()


def test_explained_rays_by_hand() -> None:
    """Robot at (0, 0), radius 0.2 m; ray 0 along +x reads 0.5 m: the hit is at (0.7, 0).  A
    peer at (0.9, 0), r = 0.2 m: 0.2 m ≤ r + margin = 0.3 m → explained.  Ray 1 along +y reads
    0.5 m → (0, 0.7), 1.14 m from the peer → not; ray 2 reads inf → never."""
    stage = PeerStage(P, 0.2, 1.0)
    ranges = np.array([0.5, 0.5, math.inf])
    ux, uy = np.array([1.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])
    assert stage.explained_rays(ranges, 0.0, 0.0, ux, uy) is None  # no peers yet
    stage.begin([Peer(0.9, 0.0, 0.0, 0.0, 0.2, 0.0)])
    got = stage.explained_rays(ranges, 0.0, 0.0, ux, uy)
    assert got is not None and got.tolist() == [True, False, False]
    # a pose 0.5 s old of a peer at (0.5, 0) moving +x at 0.4 m/s: it is at (0.7, 0) now
    stage.begin([Peer(0.5, 0.0, 0.4, 0.0, 0.2, 0.5)])
    assert stage.explained_rays(ranges, 0.0, 0.0, ux, uy).tolist() == [True, False, False]  # type: ignore[union-attr]


def test_forget_empties_the_cells_under_a_peer_only() -> None:
    grid = CertaintyGrid(0.1, 64, 3.0)
    grid.recenter(0.0, 0.0)
    pts = np.array([1.05 + 0.05j, 1.25 + 0.05j, 2.05 + 0.05j])
    grid.add_points(pts, np.array([2.0, 2.0, 2.0]))
    stage = PeerStage(P, 0.2, 1.0)
    stage.forget(grid)  # no peers: nothing
    assert grid.value_at(1.05, 0.05) == 2.0
    stage.begin([Peer(1.0, 0.0, 0.0, 0.0, 0.2, 0.0)])
    stage.forget(grid)
    assert grid.value_at(1.05, 0.05) == 0.0 and grid.value_at(1.25, 0.05) == 0.0  # 0.25 ≤ 0.3
    assert grid.value_at(2.05, 0.05) == 2.0
    fresh = CertaintyGrid(0.1, 64, 3.0)
    stage.forget(fresh)  # never centred: nothing to forget, no error
    assert fresh.total() == 0.0


def _ctx(x: float = 0.0, y: float = 0.0) -> StepContext:
    ctx = StepContext()
    ctx.x_m, ctx.y_m, ctx.dt_s, ctx.v_prev = x, y, 0.05, (0.0, 0.0)
    return ctx


def test_velocity_is_the_orca_layer_and_keeps_its_sides() -> None:
    """No peer: the preferred velocity itself.  A peer face to face: the velocity of
    pfoa.orca.orca_velocity, and the side chosen (keep right) is remembered by the peer's id
    until reset."""
    stage = PeerStage(P, 0.2, 0.6)
    assert stage.velocity(_ctx(), 0.5, 0.1) == (0.5, 0.1)
    peer = Peer(1.0, 0.0, 0.0, 0.0, 0.2, 0.0, "b2")
    stage.begin([peer])
    got = stage.velocity(_ctx(), 0.6, 0.0)
    want = orca_velocity(
        0.0, 0.0, 0.0, 0.0, 0.2, 0.6, 0.0, [(1.0, 0.0, 0.0, 0.0, 0.2)], P.orca, 0.6, 0.05
    )
    assert got == pytest.approx(want[:2])
    assert got[1] < -0.3  # stepped to its right
    assert stage.sides == {"b2": 1}
    stage.reset()
    assert stage.sides == {}


def test_grid_obstacles_bound_the_velocity() -> None:
    """An occupied cell at (0.45, −0.35) (centre), 0.57 m from the robot: its gap is
    0.57 − 0.2 − 0.05 = 0.32 m, bearing atan2(−0.35, 0.45); with a peer ahead the layer does
    not close that gap faster than (gap − margin)/τ_obs."""
    grid = CertaintyGrid(0.1, 64, 1.0)
    grid.recenter(0.0, 0.0)
    grid.add_points(np.array([0.45 - 0.35j]), np.array([1.0]))
    stage = PeerStage(P, 0.2, 0.6, grid, 0.1)
    obs = stage.obstacles(0.0, 0.0)
    d = math.hypot(0.45, 0.35)
    assert obs == [pytest.approx((0.45 / d, -0.35 / d, d - 0.25))]
    stage.begin([Peer(1.0, 0.0, 0.0, 0.0, 0.2, 0.0, "b2")])
    vx, vy = stage.velocity(_ctx(), 0.6, 0.0)  # keep right would head for the cell
    o = P.orca
    assert (
        vx * 0.45 / d - vy * 0.35 / d
        <= (d - 0.25 - o.obstacle_margin_m) / o.obstacle_horizon_s + 1e-9
    )


def _discs(
    reach_m: float, r_min_m: float, r_max_m: float, max_size: int
) -> st.SearchStrategy[list[tuple[float, float, float]]]:
    """1 to ``max_size`` peer discs (x, y, r): x and y within ± ``reach_m``."""
    xy = st.floats(-reach_m, reach_m)
    return st.lists(st.tuples(xy, xy, st.floats(r_min_m, r_max_m)), min_size=1, max_size=max_size)


@settings(max_examples=50, deadline=None)
@given(_discs(2.5, 0.1, 0.3, 6))
def test_forget_empties_exactly_the_body_cells(raw: list[tuple[float, float, float]]) -> None:
    """forget (all peers at once) empties the union of pfoa.peers.body_cells and nothing else."""
    grid = CertaintyGrid(0.1, 64, 3.0)
    grid.recenter(0.0, 0.0)
    ii, jj = np.meshgrid(np.arange(-30, 30), np.arange(-30, 30), indexing="ij")
    pts = (ii.ravel() + 0.5) * 0.1 + 1j * ((jj.ravel() + 0.5) * 0.1)
    grid.add_points(pts, np.ones(pts.size))
    peers = [Peer(x, y, 0.0, 0.0, r, 0.0) for x, y, r in raw]
    cells = list(zip(ii.ravel().tolist(), jj.ravel().tolist(), strict=True))
    before = {c: grid.value_at((c[0] + 0.5) * 0.1, (c[1] + 0.5) * 0.1) for c in cells}
    stage = PeerStage(P, 0.2, 0.6)
    stage.begin(peers)
    stage.forget(grid)
    want = set()
    for p in peers:
        bi, bj = body_cells(p, 0.1, P.mask_margin_m)
        want |= set(zip(bi.tolist(), bj.tolist(), strict=True))

    def touching(c: tuple[int, int]) -> bool:  # the square meets a disc at its rim only
        for p in peers:
            nx = min(max(p.x_m, c[0] * 0.1), (c[0] + 1) * 0.1)
            ny = min(max(p.y_m, c[1] * 0.1), (c[1] + 1) * 0.1)
            if abs(math.hypot(nx - p.x_m, ny - p.y_m) - p.radius_m - P.mask_margin_m) < 1e-9:
                return True
        return False

    for c in cells:
        v = grid.value_at((c[0] + 0.5) * 0.1, (c[1] + 0.5) * 0.1)
        if not touching(c):
            assert v == (0.0 if c in want else before[c]), c


# ------------------------------------------------------------------------------ the cheap paths
# (the stage's vectorised forms and the grid look-up spared when no peer is in range: the results
# must be those of the plain definitions over every peer)

_far = st.tuples(
    st.floats(-6.0, 6.0), st.floats(-6.0, 6.0), st.floats(-0.6, 0.6), st.floats(-0.6, 0.6)
)


def _forget_every_peer(stage: PeerStage, grid: CertaintyGrid) -> None:
    """PeerStage.forget as it was before the peers with no candidate cell in the window were
    left out first: every masked peer in one array, the window cut by setting the outside parts
    to infinity."""
    masked = stage._masked
    if grid.center_cell is None or not masked:
        return
    cs, w = grid.cell_size_m, grid.window_cells
    ci, cj = grid.center_cell
    disc = np.array(masked)
    c = disc[:, 0:2, None]
    k = math.ceil(float(disc[:, 2].max()) / cs) + 1
    ij = np.floor(c / cs).astype(np.intp) + np.arange(-k, k + 1)
    a2 = (np.minimum(np.maximum(c, ij * cs), (ij + 1) * cs) - c) ** 2
    ab = ij - np.array([[ci - w // 2], [cj - w // 2]])
    a2[(ab < 0) | (ab >= w)] = np.inf
    keep = a2[:, 0, :, None] + a2[:, 1, None, :] <= disc[:, 3, None, None]
    p, a, b = np.nonzero(keep)
    grid.scale_flat(ab[p, 0, a] * w + ab[p, 1, b], 0.0)


@settings(max_examples=60, deadline=None)
@given(_discs(7.0, 0.05, 0.45, 21), st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)))
def test_forget_equals_the_every_peer_form(
    raw: list[tuple[float, float, float]], centre: tuple[float, float]
) -> None:
    """Peers of mixed radii inside, across and beyond the 6.4 m window (some within a few
    cells of its edges, whose candidate rows reach into it): forget leaves the grid bit for bit
    as the form over every peer at once; with every peer far outside it changes nothing."""
    grids = []
    for _ in range(2):
        g = CertaintyGrid(0.1, 64, 3.0)
        g.recenter(*centre)
        ii, jj = np.meshgrid(np.arange(-45, 45), np.arange(-45, 45), indexing="ij")
        pts = (ii.ravel() + 0.5) * 0.1 + 1j * ((jj.ravel() + 0.5) * 0.1)
        g.add_points(pts + complex(*centre), np.linspace(0.1, 2.0, pts.size))
        grids.append(g)
    stage = PeerStage(P, 0.2, 0.6)
    stage.begin([Peer(x, y, 0.0, 0.0, r, 0.0, f"p{k}") for k, (x, y, r) in enumerate(raw)])
    stage.forget(grids[0])
    _forget_every_peer(stage, grids[1])
    assert np.array_equal(grids[0].cv, grids[1].cv)
    before = grids[0].cv.copy()
    stage.begin([Peer(centre[0] + 3.2 + 0.7, centre[1], 0.0, 0.0, 0.3, 0.0, "far")])
    stage.forget(grids[0])  # 0.4 m beyond the window's edge (its last row ends at 3.2 m)
    assert np.array_equal(grids[0].cv, before)


def test_forget_by_hand_at_the_rim_and_the_signed_zero() -> None:
    """A peer at (0.05, 0.05), radius 0.2 + margin 0.1: the cells whose square comes within
    0.3 m are emptied (row 3: 0.25² = 0.0625 ≤ 0.09; row 3, column 2: 0.0625 + 0.15² = 0.085),
    not those beyond (row 4: 0.35²; row 3, column 3: 0.0625 + 0.0625); a −0 under the peer
    stays −0 and a NaN stays NaN (× 0), and a grid holding nothing but 0 is left as it was."""
    grid = CertaintyGrid(0.1, 64, 3.0)
    grid.recenter(0.0, 0.0)  # world cell (i, j) at storage row i + 32, column j + 32
    cv = grid.cv
    for i, j in [(3, 0), (4, 0), (3, 2), (3, 3), (-3, 0)]:
        cv[i + 32, j + 32] = 1.5
    cv[32, 33], cv[33, 32] = -0.0, np.nan
    stage = PeerStage(P, 0.2, 1.0)
    stage.begin([Peer(0.05, 0.05, 0.0, 0.0, 0.2, 0.0)])
    stage.forget(grid)
    got = {(i, j): cv[i + 32, j + 32] for i, j in [(3, 0), (4, 0), (3, 2), (3, 3), (-3, 0)]}
    assert got == {(3, 0): 0.0, (4, 0): 1.5, (3, 2): 0.0, (3, 3): 1.5, (-3, 0): 0.0}
    assert math.copysign(1.0, cv[32, 33]) == -1.0 and math.isnan(cv[33, 32])
    assert np.count_nonzero(cv) == 3  # the two beyond the rim and the NaN
    empty = CertaintyGrid(0.1, 64, 3.0)
    empty.recenter(0.0, 0.0)
    empty.cv[5, 7] = -0.0
    stage.forget(empty)
    assert empty.cv.tobytes() == np.where(np.arange(64 * 64) == 5 * 64 + 7, -0.0, 0.0).tobytes()


@settings(max_examples=80, deadline=None)
@given(
    _discs(7.0, 0.05, 0.45, 21),
    st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)),
    st.integers(0, 2**32 - 1),
    st.sampled_from([0.001, 0.01, 0.05, 0.3, 1.0]),
)
def test_forget_over_the_held_cells_equals_the_every_cell_form(
    raw: list[tuple[float, float, float]], centre: tuple[float, float], seed: int, held: float
) -> None:
    """forget tests only the cells that are not 0 (the others keep their bits when emptied):
    over grids holding a few cells to every one (values positive, negative, ±0, NaN, ∞), peers
    of mixed radii inside, across and beyond the window, the grid is bit for bit that of the
    vectorised form over every candidate cell of every peer."""
    rng = np.random.default_rng(seed)
    values = np.array([0.7, 2.5, 1e-300, -0.4, -0.0, 0.0, np.nan, np.inf])
    grids = []
    for _ in range(2):
        g = CertaintyGrid(0.1, 64, 3.0)
        g.recenter(*centre)
        grids.append(g)
    cv = np.where(rng.random((64, 64)) < held, rng.choice(values, (64, 64)), 0.0)
    for g in grids:
        g.cv[...] = cv
    stage = PeerStage(P, 0.2, 0.6)
    stage.begin([Peer(x, y, 0.0, 0.0, r, 0.0, f"p{k}") for k, (x, y, r) in enumerate(raw)])
    with np.errstate(invalid="ignore"):  # ∞ × 0
        stage.forget(grids[0])
        _forget_every_peer(stage, grids[1])
    assert grids[0].cv.tobytes() == grids[1].cv.tobytes()


@settings(max_examples=60, deadline=None)
@given(
    st.lists(_far, min_size=1, max_size=12),
    st.lists(st.floats(0.05, 2.5) | st.just(math.inf), min_size=9, max_size=9),
    st.floats(-math.pi, math.pi),
)
def test_explained_rays_equal_explained_points_over_every_peer(
    raw: list[tuple[float, float, float, float]], ranges: list[float], yaw: float
) -> None:
    """Near and far peers: the mask is that of pfoa.peers.explained_points at the hits."""
    stage = PeerStage(P, 0.2, 0.6)
    peers = [Peer(x, y, vx, vy, 0.2, 0.0) for x, y, vx, vy in raw]
    stage.begin(peers)
    r = np.array(ranges)
    ang = yaw + np.linspace(-1.5, 1.5, 9)
    ux, uy = np.cos(ang), np.sin(ang)
    got = stage.explained_rays(r, 0.3, -0.2, ux, uy)
    reach = 0.2 + np.where(np.isfinite(r), r, 0.0)
    want = explained_points(0.3 + reach * ux, -0.2 + reach * uy, peers, P) & np.isfinite(r)
    assert got is not None and got.tolist() == want.tolist()


def test_explained_rays_with_only_far_peers_is_all_false() -> None:
    """A peer 4 m away cannot hold the end of a 2 m reading: nothing is explained (an all-False
    mask, not None: there are peers)."""
    stage = PeerStage(P, 0.2, 0.6)
    stage.begin([Peer(4.0, 0.0, 0.0, 0.0, 0.2, 0.0)])
    r = np.array([2.0, 1.0, math.inf])
    got = stage.explained_rays(r, 0.0, 0.0, np.array([1.0, 0.0, -1.0]), np.zeros(3))
    assert got is not None and got.tolist() == [False, False, False]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)), min_size=1, max_size=8))
def test_forget_equals_scale_points_at_the_body_cells(raw: list[tuple[float, float]]) -> None:
    """Peers in and beyond the 6.4 m window: forget leaves the grid exactly as scale_points
    (which drops what lies outside the window) at the centres of the cells whose square meets a
    peer's disc, by the plain definition: the nearest point of every candidate cell's square
    (np.clip) within radius + margin of the peer."""
    ii, jj = np.meshgrid(np.arange(-32, 32), np.arange(-32, 32), indexing="ij")
    pts = (ii.ravel() + 0.5) * 0.1 + 1j * ((jj.ravel() + 0.5) * 0.1)
    grids = []
    for _ in range(2):
        g = CertaintyGrid(0.1, 64, 3.0)
        g.recenter(0.04, -0.03)
        g.add_points(pts, np.linspace(0.1, 2.0, pts.size))
        grids.append(g)
    peers = [Peer(x, y, 0.0, 0.0, 0.2, 0.0) for x, y in raw]
    stage = PeerStage(P, 0.2, 0.6)
    stage.begin(peers)
    stage.forget(grids[0])
    r, d = 0.2 + P.mask_margin_m, np.arange(-4, 5)
    for p in peers:
        ci, cj = np.floor(np.array([p.x_m, p.y_m]) / 0.1).astype(np.intp)
        bi, bj = np.meshgrid(ci + d, cj + d, indexing="ij")
        nx = np.clip(p.x_m, bi * 0.1, (bi + 1) * 0.1)
        ny = np.clip(p.y_m, bj * 0.1, (bj + 1) * 0.1)
        keep = (nx - p.x_m) ** 2 + (ny - p.y_m) ** 2 <= r * r
        bi, bj = bi[keep], bj[keep]
        grids[1].scale_points((bi + 0.5) * 0.1 + 1j * ((bj + 0.5) * 0.1), 0.0)
    assert np.array_equal(grids[0].cv, grids[1].cv)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(_far, min_size=1, max_size=12),
    st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6)),
    st.tuples(st.floats(-0.4, 0.4), st.floats(-0.4, 0.4)),
)
def test_velocity_equals_orca_velocity_over_every_peer(
    raw: list[tuple[float, float, float, float]],
    pref: tuple[float, float],
    v_prev: tuple[float, float],
) -> None:
    """Peers in and beyond range_m: the velocity and the sides are those of orca_velocity over
    all of them with the grid's obstacles, over a few steps (sides carried)."""
    grid = CertaintyGrid(0.1, 64, 1.0)
    grid.recenter(0.0, 0.0)
    grid.add_points(np.array([0.45 - 0.35j, -0.5 + 0.2j]), np.array([1.0, 1.0]))
    stage = PeerStage(P, 0.2, 0.6, grid, 0.1)
    peers = [Peer(x, y, vx, vy, 0.2, 0.0, f"p{k}") for k, (x, y, vx, vy) in enumerate(raw)]
    discs = [(p.x_m, p.y_m, p.vx_mps, p.vy_mps, p.radius_m) for p in peers]
    ctx = _ctx()
    ctx.v_prev = v_prev
    sides: list[int] = [0] * len(peers)
    for _ in range(3):
        stage.begin(peers)
        got = stage.velocity(ctx, *pref)
        want = orca_velocity(
            0.0, 0.0, *v_prev, 0.2, *pref, discs, P.orca, 0.6, 0.05, sides,
            stage.obstacles(0.0, 0.0),
        )  # fmt: skip
        sides = list(want[3])
        assert got == want[:2]
        assert stage.sides == {p.id: k for p, k in zip(peers, sides, strict=True) if k}


def test_velocity_with_only_far_peers_is_the_capped_preference() -> None:
    """A peer 5 m away (beyond range_m = 3 m from the surfaces; the grid is not looked at):
    the preferred velocity, capped at max_speed_mps, and no side."""
    stage = PeerStage(P, 0.2, 0.6)
    stage.begin([Peer(5.0, 0.0, -0.5, 0.0, 0.2, 0.0, "b2")])
    assert stage.velocity(_ctx(), 0.8, 0.6) == pytest.approx((0.48, 0.36))
    assert stage.sides == {}


def test_the_stage_lag_acts_only_with_a_peer_near() -> None:
    """Robot at the origin, standing, wants (0.5, 0); a standing peer straight to its left.
    At (0, 1.2) its surface is 1.2 − 0.4 − 0.1 = 0.7 m ≤ 1 m away: the preferred velocity is
    lagged, v = (1 − e^{−0.05/0.3})·0.5 = 0.07676 m/s along x (the peer's half-plane admits it:
    the robot moves across it, not at it).  At (0, 2.0), 1.5 m: unchanged, (0.5, 0)."""
    ctx = StepContext()
    ctx.dt_s, ctx.t_s = 0.05, 0.05
    for y, want in ((1.2, 0.5 * (1.0 - math.exp(-0.05 / 0.3))), (2.0, 0.5)):
        stage = PeerStage(P, 0.2, 0.6, smoothing_s=0.3)
        stage.begin([Peer(0.0, y, 0.0, 0.0, 0.2, 0.0, "b2")])
        vx, vy = stage.velocity(ctx, 0.5, 0.0)
        assert vx == pytest.approx(want, abs=1e-12)
        assert vy == pytest.approx(0.0, abs=1e-12)


def test_begin_without_peers_forgets_the_last_steps_and_stays_empty() -> None:
    """No peers after some: none are kept (nor their discs); no peers again: still none."""
    stage = PeerStage(PeerParams(), 0.2, 0.5)
    stage.begin([Peer(1.0, 0.0, 0.0, 0.0, 0.2, 0.1, "b2")])
    assert len(stage.peers) == 1
    for _ in range(2):
        assert stage.begin(()) == () and stage.peers == ()
        assert stage._discs == () and stage._masked == ()
        assert stage.explained_rays(np.full(9, 0.5), 0.0, 0.0, np.ones(9), np.zeros(9)) is None


def _plain_obstacles(
    stage: PeerStage, grid: CertaintyGrid, x_m: float, y_m: float, bins: int = 16
) -> list[tuple[float, float, float]]:
    """:meth:`PeerStage.obstacles` as first written: per bin, ``argmin`` over the bin's cells."""
    vals = grid.values_around(stage._di, stage._dj)
    occ = vals >= stage._occupied_cv
    if not occ.any():
        return []
    cs = grid.cell_size_m
    assert grid.center_cell is not None
    ci, cj = grid.center_cell
    dx = (ci + stage._di[occ] + 0.5) * cs - x_m
    dy = (cj + stage._dj[occ] + 0.5) * cs - y_m
    dist = np.hypot(dx, dy)
    gap = dist - stage.radius_m - 0.5 * cs
    near = gap < stage.params.orca.obstacle_reach_m
    if not near.any():
        return []
    dx, dy, dist, gap = dx[near], dy[near], dist[near], gap[near]
    b = np.floor((np.arctan2(dy, dx) + math.pi) / (2.0 * math.pi) * bins).astype(np.intp)
    b = np.minimum(b, bins - 1)
    out = []
    for k in np.unique(b).tolist():
        idx = np.flatnonzero(b == k)
        m = idx[int(np.argmin(gap[idx]))]
        d = max(float(dist[m]), 1e-9)
        out.append((float(dx[m]) / d, float(dy[m]) / d, float(gap[m])))
    return out


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(0, 60),
    x=st.floats(-0.3, 0.3),
    y=st.floats(-0.3, 0.3),
)
def test_grid_obstacles_equal_the_plain_loop(seed: int, n: int, x: float, y: float) -> None:
    """The one-sort form of :meth:`PeerStage.obstacles` against the per-bin loop, to the bit,
    on random occupied cells round the robot (ties of gap within a bin included: the grid's
    cells are symmetric about the robot at the origin)."""
    rng = np.random.default_rng(seed)
    grid = CertaintyGrid(0.1, 64, 1.0)
    grid.recenter(0.0, 0.0)
    pts = rng.uniform(-0.8, 0.8, n) + 1j * rng.uniform(-0.8, 0.8, n)
    grid.add_points(np.r_[pts, pts.conj(), -pts], rng.uniform(0.0, 1.0, 3 * n))
    stage = PeerStage(P, 0.2, 0.6, grid, 0.1)
    assert stage.obstacles(x, y) == _plain_obstacles(stage, grid, x, y)


def test_moving_within_by_hand() -> None:
    """Robot at (0, 0), r = 0.2; a peer at (1.5, 0), r = 0.2: surface gap 1.1 m — within 1.5 m,
    not within 1.0 m; no peers: nothing."""
    stage = PeerStage(P, 0.2, 1.0)
    assert not stage.moving_within(0.0, 0.0, 0.0, 1.5)
    stage.begin([Peer(1.5, 0.0, 0.0, 0.0, 0.2, 0.0)])
    assert stage.moving_within(0.0, 0.0, 0.0, 1.5)
    assert not stage.moving_within(0.0, 0.0, 0.0, 1.0)


def test_a_parked_peer_stays_in_the_grid_until_it_moves() -> None:
    """``parked_s`` 1 s, ``parked_speed_mps`` 0.05 (the defaults): ray 0 reads 0.5 m, its hit
    (0.7, 0) on a peer at (0.9, 0).  Standing (speed 0.03 m/s) since t = 0: its hits are
    explained at t = 0 and 0.95 s, not from t = 1.0 s on (parked: an obstacle for the grid),
    and its cells are no longer forgotten; once it moves (0.2 m/s) it is a peer for the grid
    again at once, and standing anew needs the full second again.  A peer without an id is
    never parked; the velocity layer keeps every peer's disc throughout."""
    stage = PeerStage(PeerParams(parked_s=1.0, parked_speed_mps=0.05), 0.2, 0.6)
    ranges = np.array([0.5])
    ux, uy = np.array([1.0]), np.array([0.0])
    standing = Peer(0.9, 0.0, 0.03, 0.0, 0.2, 0.0, "b2")
    moving = Peer(0.9, 0.0, 0.2, 0.0, 0.2, 0.0, "b2")

    def explained(peer: Peer, t: float) -> bool:
        stage.begin([peer], t)
        got = stage.explained_rays(ranges, 0.0, 0.0, ux, uy)
        return got is not None and bool(got[0])

    assert [explained(standing, t) for t in (0.0, 0.5, 0.95, 1.0, 3.0)] == [
        True, True, True, False, False,
    ]  # fmt: skip
    grid = CertaintyGrid(0.1, 64, 3.0)
    grid.recenter(0.0, 0.0)
    grid.add_points(np.array([0.75 + 0.05j]), np.array([2.0]))
    stage.forget(grid)
    assert grid.value_at(0.75, 0.05) == 2.0  # parked: its cells stay
    assert stage.velocity(_ctx(), 0.6, 0.0) != (0.6, 0.0)  # its disc still counts
    assert explained(moving, 3.05)
    stage.forget(grid)
    assert grid.value_at(0.75, 0.05) == 0.0
    assert [explained(standing, t) for t in (3.1, 4.05, 4.15)] == [True, True, False]
    anonymous = Peer(0.9, 0.0, 0.0, 0.0, 0.2, 0.0)
    assert all(explained(anonymous, t) for t in (5.0, 7.0, 9.0))
    off = PeerStage(PeerParams(parked_s=0.0), 0.2, 0.6)  # parked_s 0: never
    off.begin([standing], 0.0)
    off.begin([standing], 50.0)
    got = off.explained_rays(ranges, 0.0, 0.0, ux, uy)
    assert got is not None and bool(got[0])


def test_fit_disc_by_hand() -> None:
    """A peer's disc at (1, 0), r = 0.2 m.  One hit at (0.77, 0): e = 0.2 − 0.23 = −0.03 m,
    n̂ = (1, 0); δ = e·n̂/(1 + λ), λ = 10⁻³: the centre to 1 − 0.03/1.001.  Hits at (0.78, 0)
    and (1, −0.21): n̂ = (1, 0), (0, 1), e = −0.02, −0.01: δ = (−0.02, −0.01)/1.001.  A hit
    0.10 m from the rim (beyond the gate of 0.05 m) moves nothing; a reading at the sensor's
    minimum range inside the disc (e = +0.02 m: "this near or nearer") pushes nothing away."""
    from pfoa.peer_stage import fit_disc

    disc = (1.0, 0.0, 0.3, 0.0, 0.2)
    got = fit_disc(disc, [(0.77, 0.0, False)], 0.05)
    assert got[0] == pytest.approx(1.0 - 0.03 / 1.001, abs=1e-12)
    assert got[1:] == pytest.approx((0.0, 0.3, 0.0, 0.2), abs=1e-12)
    got = fit_disc(disc, [(0.78, 0.0, False), (1.0, -0.21, False)], 0.05)
    assert got[:2] == pytest.approx((1.0 - 0.02 / 1.001, -0.01 / 1.001), abs=1e-12)
    assert fit_disc(disc, [(0.70, 0.0, False)], 0.05) == disc
    assert fit_disc(disc, [(0.82, 0.0, True)], 0.05) == disc
    assert fit_disc(disc, [(0.82, 0.0, False)], 0.05)[0] == pytest.approx(1.0 + 0.02 / 1.001)


def test_fit_disc_step_on_a_short_arc_is_capped_at_the_gate() -> None:
    """Two hits 0.1 rad apart on the rim of the disc at (0, 0), r = 0.2 m: one 0.04 m inside
    (e = +0.04, at bearing 0: the hit (0.16, 0)), one on the rim (e = 0, at bearing 0.1 rad).
    Their normals differ by 0.1 rad, so Σ n̂n̂ᵀ + λI has a small eigenvalue (≈ 0.005) across
    them, and the uncapped Gauss–Newton step is ≈ 0.4 m long — ten times the largest residual.
    The step keeps its direction and is cut to the gate's 0.05 m."""
    from pfoa.peer_stage import fit_disc

    disc = (0.0, 0.0, 0.0, 0.0, 0.2)
    hits = [(0.16, 0.0, False), (0.2 * math.cos(0.1), 0.2 * math.sin(0.1), False)]
    normals = np.array([[-1.0, 0.0], [-math.cos(0.1), -math.sin(0.1)]])
    e = np.array([0.04, 0.0])
    uncapped = np.linalg.solve(normals.T @ normals + 1e-3 * np.eye(2), normals.T @ e)
    assert np.hypot(*uncapped) > 0.3
    got = fit_disc(disc, hits, 0.05)
    step = np.array(got[:2])
    assert np.hypot(*step) == pytest.approx(0.05, abs=1e-12)
    assert step / 0.05 == pytest.approx(uncapped / np.hypot(*uncapped), abs=1e-12)


def test_fix_moves_a_near_peer_onto_the_rays_hit() -> None:
    """Robot (radius 0.2 m) at (0, 0); the published peer at (0.8, 0), r = 0.2 m (a gap of
    0.40 m); ray 0 along +x reads 0.37 m: the hit at (0.57, 0) is 0.23 m from the peer's centre
    (e = −0.03 m): the layer's disc moves to x = 0.8 − 0.03/1.001 — the rays say the gap is
    0.37 m.  The same geometry 0.2 m farther out (a reading of 0.57 m, beyond
    ``ir_fix_range_m`` = 0.5 m), or the fix switched off, leaves the disc where the pose puts
    it."""
    ux, uy = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    stage = PeerStage(P, 0.2, 1.0)
    stage.begin([Peer(0.8, 0.0, 0.0, 0.0, 0.2, 0.0, "b2")])
    stage.fix(np.array([0.37, math.inf]), 0.0, 0.0, ux, uy)
    assert stage.discs[0][0] == pytest.approx(0.8 - 0.03 / 1.001, abs=1e-12)
    assert stage.discs[0][1] == pytest.approx(0.0, abs=1e-12)
    stage.begin([Peer(1.0, 0.0, 0.0, 0.0, 0.2, 0.0, "b2")])
    stage.fix(np.array([0.57, math.inf]), 0.0, 0.0, ux, uy)
    assert stage.discs[0][:2] == (1.0, 0.0)
    off = PeerStage(PeerParams(ir_fix_range_m=0.0), 0.2, 1.0)
    off.begin([Peer(0.8, 0.0, 0.0, 0.0, 0.2, 0.0, "b2")])
    off.fix(np.array([0.37, math.inf]), 0.0, 0.0, ux, uy)
    assert off.discs[0][:2] == (0.8, 0.0)


def test_fit_disc_a_clamped_hit_inside_the_disc_holds_nothing() -> None:
    """A reading at the sensor's minimum whose hit lies inside the disc says only "the surface
    is this near or nearer": the disc already is, so the hit is left out — it neither pushes
    the disc away nor holds back another hit's pull.  Disc at (1, 0), r = 0.2 m; a hit at
    (0.77, 0) (e = −0.03 m, n̂ = (1, 0)) alone moves the centre by −0.03/1.001 along x; a
    clamped hit at (0.83, 0.05), 0.177 m from the centre (inside), changes nothing of that,
    and one deep inside (at the centre's 0.05 m, past the gate of a rim hit) neither."""
    from pfoa.peer_stage import fit_disc

    disc = (1.0, 0.0, 0.0, 0.0, 0.2)
    alone = fit_disc(disc, [(0.77, 0.0, False)], 0.05)
    assert alone[0] == pytest.approx(1.0 - 0.03 / 1.001, abs=1e-12)
    for inside in ((0.83, 0.05, True), (0.95, 0.0, True)):
        assert fit_disc(disc, [(0.77, 0.0, False), inside], 0.05) == alone
        assert fit_disc(disc, [inside], 0.05) == disc


def test_fix_gives_a_hit_to_the_peer_whose_rim_is_nearest() -> None:
    """Robot (r = 0.2 m) at (0, 0), a ray along +x reading 0.40 m: the hit at (0.6, 0).  Two
    peers (r = 0.2 m, 0.008 m apart) at 0.21 m from the hit (bearing 65°: e = −0.01 m) and at
    0.24 m (bearing −65°: e = −0.04 m), both within the gate of 0.05 m.  A ray hits one
    surface: the hit is the first peer's (the rim nearest it), which moves onto it; the other
    disc stays where its pose puts it."""
    a = math.radians(65.0)
    upper = (0.6 + 0.21 * math.cos(a), 0.21 * math.sin(a))
    lower = (0.6 + 0.24 * math.cos(a), -0.24 * math.sin(a))
    assert math.hypot(upper[0] - lower[0], upper[1] - lower[1]) > 0.4  # apart
    stage = PeerStage(P, 0.2, 1.0)
    stage.begin([Peer(*upper, 0.0, 0.0, 0.2, 0.0, "up"), Peer(*lower, 0.0, 0.0, 0.2, 0.0, "lo")])
    stage.fix(np.array([0.40]), 0.0, 0.0, np.array([1.0]), np.array([0.0]))
    assert stage.discs[1][:2] == lower
    got = stage.discs[0]
    assert math.hypot(got[0] - 0.6, got[1]) == pytest.approx(0.2, abs=1e-4)


def test_fix_a_reading_at_the_minimum_range_never_pushes_a_peer_away() -> None:
    """Robot (r = 0.2 m) at (0, 0), the published peer at (0.46, 0), r = 0.2 m; ray 0 reads
    the sensor's minimum, 0.10 m ("this near or nearer"): the hit (0.30, 0) lies 0.04 m inside
    the disc, which stays.  The same reading with a sensor whose minimum is 0.05 m (so a true
    0.10 m) pushes the disc out by 0.04/1.001 m."""
    ux, uy = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    peer = Peer(0.46, 0.0, 0.0, 0.0, 0.2, 0.0, "b2")
    for d_min, want in ((0.10, 0.46), (0.05, 0.46 + 0.04 / 1.001)):
        stage = PeerStage(P, 0.2, 1.0, ir_min_range_m=d_min)
        stage.begin([peer])
        stage.fix(np.array([0.10, math.inf]), 0.0, 0.0, ux, uy)
        assert stage.discs[0][0] == pytest.approx(want, abs=1e-12)


def test_fit_disc_degenerate_hits_leave_the_disc() -> None:
    """No hit, a hit at the centre (no direction: left out even with a gate past the radius),
    and a stage with no peer or with only readings of no hit (inf) or beyond reach."""
    from pfoa.peer_stage import fit_disc

    disc = (1.0, 0.0, 0.0, 0.0, 0.2)
    assert fit_disc(disc, [], 0.05) == disc
    assert fit_disc(disc, [(1.0, 0.0, False), (1.0, 0.0, True)], 0.5) == disc
    ux, uy = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    empty = PeerStage(P, 0.2, 1.0)
    empty.begin([])
    empty.fix(np.array([0.3, 0.3]), 0.0, 0.0, ux, uy)
    assert empty.discs == ()
    stage = PeerStage(P, 0.2, 1.0)
    stage.begin([Peer(0.8, 0.0, 0.0, 0.0, 0.2, 0.0, "b2")])
    stage.fix(np.array([math.inf, 1.9]), 0.0, 0.0, ux, uy)
    assert stage.discs[0][:2] == (0.8, 0.0)


def _begin_as_before(stage: PeerStage, peers: list[Peer], t_s: float) -> None:
    """PeerStage.begin as it was before its one pass: pfoa.peers.usable per peer, then the
    standing times over the kept peers, then the mask's discs less the parked peers'."""
    if not peers and not stage._peers:
        return
    params = stage.params
    kept = [p for p in peers if usable(p, params)]
    discs = [
        (p.x_m + p.vx_mps * p.age_s, p.y_m + p.vy_mps * p.age_s, p.vx_mps, p.vy_mps, p.radius_m)
        for p in kept
    ]
    stage._peers, stage._discs = tuple(kept), tuple(discs)
    parked: set[str] = set()
    if params.parked_s > 0.0:
        now = {}
        for p in kept:
            if p.id and math.hypot(p.vx_mps, p.vy_mps) < params.parked_speed_mps:
                now[p.id] = stage._still.get(p.id, t_s)
        stage._still = now
        parked = {k for k, since in now.items() if t_s - since >= params.parked_s}
    m = params.mask_margin_m
    stage._masked = tuple(
        (d[0], d[1], d[4] + m, (d[4] + m) * (d[4] + m))
        for p, d in zip(kept, discs, strict=True)
        if p.id not in parked
    )


_num = st.sampled_from([0.0, 0.02, -0.04, 0.3, 1.7, math.inf, -math.inf, math.nan])
_peer = st.builds(
    Peer,
    st.floats(-5.0, 5.0) | _num,
    st.floats(-5.0, 5.0) | _num,
    st.floats(-0.1, 0.1) | _num,
    st.floats(-0.1, 0.1) | _num,
    st.floats(0.1, 0.3) | _num,
    st.sampled_from([0.0, 0.2, 0.5, 0.500001, -0.1, 0.7, math.nan, math.inf]),
    st.sampled_from(["", "a", "b", "c"]),
)


@settings(max_examples=80, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0.0, 0.8), st.lists(_peer, max_size=8)), max_size=12),
    st.sampled_from([0.0, 0.3, 1.0]),
)
def test_begin_equals_its_form_before(
    steps: list[tuple[float, list[Peer]]], parked_s: float
) -> None:
    """Over sequences of steps (peers with non-finite numbers, ages about max_age_s, speeds
    about parked_speed_mps, ids repeated or none, parking on and off): the kept peers, their
    discs, the mask's discs and the standing times are those of begin as it was before."""
    params = PeerParams(parked_s=parked_s)
    stages = (PeerStage(params, 0.2, 0.6), PeerStage(params, 0.2, 0.6))
    t = 0.0
    for dt, peers in steps:
        t += dt
        assert stages[0].begin(peers, t) == stages[0].peers
        _begin_as_before(stages[1], peers, t)
        a, b = stages
        assert (a._peers, a._discs, a._masked, a._still) == (
            b._peers,
            b._discs,
            b._masked,
            b._still,
        )


@settings(max_examples=80, deadline=None)
@given(
    st.lists(_far, max_size=8),
    st.lists(_far, max_size=4),
    st.floats(0.0, 1.5),
)
def test_moving_within_equals_any_over_the_peers_and_movers(
    raw: list[tuple[float, float, float, float]],
    movers: list[tuple[float, float, float, float]],
    reach: float,
) -> None:
    """Peers and moving obstacles near and far: moving_within is the plain any() over both of
    the surface-to-surface test."""
    stage = PeerStage(P, 0.2, 0.6)
    stage.begin([Peer(x, y, vx, vy, 0.2, 0.0) for x, y, vx, vy in raw], 1.0)
    moving = tuple((x, y, vx, vy, 0.15) for x, y, vx, vy in movers)
    stage._moving_now = (1.0, moving)  # what the tracker would hand on at t = 1 s
    want = any(
        math.hypot(qx - 0.3, qy + 0.1) - (0.2 + qr) <= reach
        for qx, qy, _, _, qr in (*stage.discs, *moving)
    )
    assert stage.moving_within(0.3, -0.1, 1.0, reach) is want


def test_explained_rays_and_fix_take_lists_as_arrays() -> None:
    """The readings and ray directions handed over as lists of floats (as the planner does,
    converted once) give what the arrays give: the same explained rays and the same discs."""
    rng = np.random.default_rng(7)
    for _ in range(50):
        n = 9
        ranges = rng.uniform(0.1, 1.2, n)
        ranges[rng.random(n) < 0.2] = math.inf
        ang = rng.uniform(-math.pi, math.pi, n)
        ux, uy = np.cos(ang), np.sin(ang)
        peers = [
            Peer(float(a), float(b), 0.1, 0.0, 0.2, 0.0, f"b{k}")
            for k, (a, b) in enumerate(rng.uniform(-1.0, 1.0, (3, 2)))
        ]
        stages = (PeerStage(P, 0.2, 1.0), PeerStage(P, 0.2, 1.0))
        got = []
        for stage, conv in zip(stages, (lambda a: a, lambda a: a.tolist()), strict=True):
            stage.begin(peers)
            e = stage.explained_rays(conv(ranges), 0.1, -0.1, conv(ux), conv(uy))
            stage.fix(conv(ranges), 0.1, -0.1, conv(ux), conv(uy))
            got.append((None if e is None else e.tolist(), stage.discs))
        assert got[0] == got[1]


def _step_none_and_all_false(
    a: tuple[Any, Any, Any],
    b: tuple[Any, Any, Any],
    ranges: np.ndarray,
    x: float,
    y: float,
    u: np.ndarray,
    t: float,
) -> list[Any]:
    """One step of two (planner, grid mapper, tracker) triples on the same readings, ``a``
    given None and ``b`` an all-False mask; their grids' cells and stamps and their tracks'
    discs must be the same bits.  Returns ``a``'s discs."""
    (pa, ma, ta), (pb, mb, tb) = a, b
    none = np.zeros(len(ranges), dtype=np.bool_)
    ma.update(ranges, x, y, u, 0.05, t, None)
    mb.update(ranges, x, y, u, 0.05, t, none)
    ta.update(t, ranges, x, y, u, None)
    tb.update(t, ranges, x, y, u, none)
    assert pa.grid.cv.tobytes() == pb.grid.cv.tobytes()
    assert pa.grid.stamp.tobytes() == pb.grid.stamp.tobytes()
    got, want = ta.discs(t), tb.discs(t)
    assert got == want
    return list(got)


def test_no_ray_on_a_peer_is_as_no_peer_for_the_grid_and_the_tracker() -> None:
    """The planner hands the grid update and the tracker None when no ray ends on a peer (an
    all-False mask): over random steps (readings near and far, none and beyond d_max) the grid's
    cells and stamps and the tracker's discs are those the all-False mask gives, bit for bit."""
    from pfoa import PFOAParams, Planner
    from pfoa.mapping import GridMapper
    from pfoa.movers import MoverTracker

    rng = np.random.default_rng(3)
    params = PFOAParams()
    pa, pb = Planner(params), Planner(params)
    ma, mb = GridMapper(params, pa.grid), GridMapper(params, pb.grid)
    ta, tb = (MoverTracker(params.peers.movers, 0.2, 2.0, 0.1) for _ in range(2))
    body = np.exp(1j * np.linspace(0.0, 2.0 * math.pi, 9, endpoint=False))
    x, y, t = 1.0, 2.0, 0.0
    for _ in range(120):
        t += 0.05
        x, y = x + rng.normal(0.0, 0.03), y + rng.normal(0.0, 0.03)
        u = body * complex(math.cos(t), math.sin(t))
        ranges = rng.uniform(0.1, 2.6, 9)
        ranges[rng.random(9) < 0.2] = math.inf
        _step_none_and_all_false((pa, ma, ta), (pb, mb, tb), ranges, x, y, u, t)


def _disc_readings(
    x: float, y: float, u: np.ndarray, cx: float, cy: float, r: float, far: float
) -> np.ndarray:
    """Distance from the rim (robot radius 0.2 m) along each ray (complex ``u``) to a disc of
    radius ``r`` at (cx, cy); inf when missed or beyond ``far``."""
    out = np.full(u.shape, math.inf)
    for k, uk in enumerate(u.tolist()):
        ox, oy = x + 0.2 * uk.real, y + 0.2 * uk.imag
        dx, dy = cx - ox, cy - oy
        s = dx * uk.real + dy * uk.imag
        d2 = dx * dx + dy * dy - s * s
        if s > 0.0 and d2 <= r * r and 0.0 <= s - math.sqrt(r * r - d2) <= far:
            out[k] = s - math.sqrt(r * r - d2)
    return out


@pytest.mark.parametrize("floor_bound", [True, False])
def test_no_ray_on_a_peer_is_as_no_peer_with_a_mover_tracked(floor_bound: bool) -> None:
    """The None the planner hands the grid and the tracker when no ray ends on a peer, with a
    moving obstacle tracked: a disc of 0.2 m crossing 0.9 m ahead at 0.4 m/s of a robot that
    creeps on, its readings now and then at the sensor's minimum range, a dropout (inf) and a
    −inf among them, a −inf also on the rays it crosses (a NaN is refused before the step):
    the tracker's discs (non-empty on most steps: the mover is tracked) and the grid's cells
    and stamps are those the all-False mask gives, to the bit."""
    import dataclasses

    from pfoa import PFOAParams, Planner
    from pfoa.mapping import GridMapper
    from pfoa.movers import MoverTracker

    params = PFOAParams()
    mp = dataclasses.replace(params.peers.movers, floor_bound=floor_bound)
    pa, pb = Planner(params), Planner(params)
    ma, mb = GridMapper(params, pa.grid), GridMapper(params, pb.grid)
    ta, tb = (MoverTracker(mp, 0.2, 2.0, 0.1) for _ in range(2))
    body = np.exp(1j * np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False))
    rng = np.random.default_rng(11)
    tracked = 0
    for k in range(80):
        t = 0.05 * (k + 1)
        x, y = 0.01 * k, 0.0
        ranges = _disc_readings(x, y, body, 1.1 + x, -1.2 + 0.4 * t, 0.2, 2.0)
        odd = rng.integers(0, 24, 3)
        ranges[odd[0]] = 0.1 if rng.random() < 0.5 else ranges[odd[0]]  # the minimum range
        ranges[odd[1]] = [-math.inf, math.inf][k % 2]  # (NaN: refused before the step)
        if k % 3 == 0:  # a −inf on a ray the mover crosses
            ranges[(0, 1, 21, 22, 23)[k % 5]] = -math.inf
        got = _step_none_and_all_false((pa, ma, ta), (pb, mb, tb), ranges, x, y, body, t)
        tracked += bool(got)
    assert tracked > 20
