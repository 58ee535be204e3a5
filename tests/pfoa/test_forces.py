"""The hot-path force law (pfoa.forces) and the documented additions to the paper's forces."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa import PFOAParams, Planner, RobotParams
from pfoa.equations import eq7_attractive_force, eq8_magnitude, eq8_repulsive_force
from pfoa.forces import (
    attraction,
    goal_fade,
    repulsion,
    smooth_velocity,
    travel_velocity,
)
from pfoa.geometry import ray_directions
from pfoa.params import ForceParams, GridParams, MotionParams, with_overrides
from pfoa.terms.grid_gap import GridGapRepulsion

INF = math.inf
reading = st.one_of(st.floats(0.0, 3.0, allow_nan=False), st.just(INF))


@settings(max_examples=80)
@given(st.lists(reading, min_size=9, max_size=9), st.floats(-4.0, 4.0, allow_nan=False))
def test_fast_repulsion_is_eq8(ranges: list[float], yaw: float) -> None:
    ux, uy = ray_directions(RobotParams(), yaw).T
    clipped = np.maximum(np.asarray(ranges), 0.1)
    ref = eq8_repulsive_force(clipped, np.stack([ux, uy], axis=1), 0.08, 1.5)
    assert repulsion(np.asarray(ranges), ux.tolist(), uy.tolist(), 0.08, 1.5, 0.1) == pytest.approx(
        ref, rel=1e-9
    )


def test_ray_directions_rotate_with_the_body() -> None:
    ang = np.arange(9) * math.radians(40.0)
    ux, uy = ray_directions(RobotParams(), math.pi / 2).T
    assert (ux[0], uy[0]) == pytest.approx((0.0, 1.0), abs=1e-12)  # sensor 0 looks along +y
    assert (ux[1], uy[1]) == pytest.approx((-math.sin(ang[1]), math.cos(ang[1])))


def test_attraction_saturates_but_keeps_direction() -> None:
    fx, fy, n = attraction(9.5, 9.8, 1.0, 1.0)
    assert n == pytest.approx(1.0)
    assert math.atan2(fy, fx) == pytest.approx(math.atan2(9.8, 9.5))
    assert attraction(0.3, 0.4, 1.0, 1.0) == pytest.approx((0.3, 0.4, 0.5))  # linear inside
    # None: the literal eq. 7
    assert attraction(9.5, 9.8, 1.0, None)[:2] == pytest.approx(eq7_attractive_force(9.5, 9.8, 1))


def test_goal_fade() -> None:
    assert goal_fade(2.0, 0.8) == 1.0
    assert goal_fade(0.4, 0.8) == pytest.approx(0.25)
    assert goal_fade(0.0, 0.8) == 0.0
    assert goal_fade(0.1, 0.0) == 1.0  # off


def test_travel_velocity() -> None:
    assert travel_velocity(3.0, 4.0, 0.6, 0.5) == pytest.approx((0.36, 0.48))  # full speed
    assert travel_velocity(0.25, 0.0, 0.6, 0.5) == pytest.approx((0.3, 0.0))  # half force
    assert travel_velocity(0.0, 0.0, 0.6, 0.5) == (0.0, 0.0)


def test_speed_slows_linearly_near_the_goal() -> None:
    pl = Planner(PFOAParams(motion=MotionParams(velocity_smoothing_s=0.0)))
    cmd = pl.step([INF] * 9, (0.0, 0.0, 0.0), (0.25, 0.0), 0.05)
    assert cmd.speed_mps == pytest.approx(0.6 * 0.25 / 0.5)


def test_velocity_smoothing_is_a_first_order_lag() -> None:
    pl = Planner(PFOAParams(motion=MotionParams(velocity_smoothing_s=0.3)))
    a = 1.0 - math.exp(-0.05 / 0.3)
    v = 0.0
    for _ in range(30):
        cmd = pl.step([INF] * 9, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05)
        v = v + a * (0.6 - v)
        assert cmd.vx == pytest.approx(v)
    assert cmd.vx == pytest.approx(0.6, abs=0.01)  # settles at the commanded speed


def test_damp_is_a_viscous_term_on_the_previous_velocity() -> None:
    """Section 3's damp: F_total −= damp·v_prev (tiny at 0.03; visible at 0.5)."""
    goal = (0.3, 0.0)
    # the robot stays put whatever the command: the pose is taken as given
    plain = Planner(
        PFOAParams(
            forces=ForceParams(damp_ns_per_m=0.0),
            motion=MotionParams(velocity_smoothing_s=0.0),
        )
    )
    damped = Planner(
        PFOAParams(
            forces=ForceParams(damp_ns_per_m=0.5),
            motion=MotionParams(velocity_smoothing_s=0.0),
        )
    )
    for pl in (plain, damped):
        pl.step([INF] * 9, (0.0, 0.0, 0.0), goal, 0.05)
    a = plain.step([INF] * 9, (0.0, 0.0, 0.0), goal, 0.05)
    b = damped.step([INF] * 9, (0.0, 0.0, 0.0), goal, 0.05)
    v_prev = 0.6 * 0.3 / 0.5
    assert a.diagnostics.f_total == pytest.approx(0.3)
    assert b.diagnostics.f_total == pytest.approx(0.3 - 0.5 * v_prev)


def _with_cells(params: PFOAParams, cells: list[tuple[float, float]]) -> Planner:
    """A planner at (0.05, 0.05) facing +x whose grid holds certain cells (bearing°, surface m)."""
    pl = Planner(params)
    pl.step([INF] * 9, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05)  # set up the window
    for bearing_deg, surface_m in cells:
        b, r = math.radians(bearing_deg), 0.2 + surface_m
        pl.grid.add_hits(
            np.array([0.05 + r * math.cos(b)]),
            np.array([0.05 + r * math.sin(b)]),
            np.array([1.0]),
            t=pl.time_s,
        )
    return pl


def _grid_term(pl: Planner) -> GridGapRepulsion:
    term = pl.repulsion_terms[1]
    assert isinstance(term, GridGapRepulsion)
    return term


def test_grid_fills_the_gaps_between_rays() -> None:
    """A certain cell 20° off every ray, 0.3 m from the surface: the rays miss it, it repels."""
    params = PFOAParams(grid=GridParams(time_decay=False, ray_clearing=False))
    cmd = _with_cells(params, [(20.0, 0.3)]).step([INF] * 9, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
    assert cmd.diagnostics.f_rep > 0.1
    assert cmd.vy < 0.0  # pushed away from the cell (which is to the left)
    off = PFOAParams(
        grid=GridParams(time_decay=False, ray_clearing=False),
        forces=ForceParams(grid_repulsion=False),
    )
    cmd = _with_cells(off, [(20.0, 0.3)]).step([INF] * 9, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
    assert cmd.diagnostics.f_rep == 0.0


def test_grid_repulsion_blends_two_equidistant_corners() -> None:
    """A gap's two corners, 60° either side of the heading (20° off the rays), equally near:
    the blended term pushes straight back, where one nearest cell pushed the robot sideways
    toward the other corner (paper-notes P10)."""
    corners = [(60.0, 0.4), (-60.0, 0.4)]
    # a pose stub that ignores the command: the planner takes it as given
    kw = {
        "grid.time_decay": False,
        "grid.ray_clearing": False,
        "motion.velocity_smoothing_s": 0.0,
    }
    blend = _with_cells(with_overrides(PFOAParams(), kw), corners)
    cmd = blend.step([INF] * 9, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
    assert cmd.diagnostics.f_rep > 0.3
    assert abs(cmd.vy) < 1e-9


def test_grid_repulsion_blend_pushes_away_from_the_nearer_corner() -> None:
    """The nearer corner (by less than the blend distance) weighs more and pushes harder; the
    farther one, last step's nearest, is not held on to (no hysteresis memory).  The corners'
    cells are 0.30 m and 0.38 m from the surface (after snapping to cells), and damping is off,
    so the sideways command is the grid term's alone; the pose stub ignores the command, and the
    planner takes it as given."""
    kw = {
        "grid.time_decay": False,
        "grid.ray_clearing": False,
        "motion.velocity_smoothing_s": 0.0,
        "forces.damp_ns_per_m": 0.0,
    }
    for params, sign in ((with_overrides(PFOAParams(), kw), -1.0),):
        pl = _with_cells(params, [(-60.0, 0.4)])  # the right-hand corner first ...
        pl.step([INF] * 9, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
        b, r = math.radians(60.0), 0.2 + 0.3  # ... then a left one 0.08 m nearer appears
        pl.grid.add_hits(
            np.array([0.05 + r * math.cos(b)]),
            np.array([0.05 + r * math.sin(b)]),
            np.array([1.0]),
            t=pl.time_s,
        )
        cmd = pl.step([INF] * 9, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
        # blended: away from the nearer (left) corner; hysteresis: held on the right one,
        # pushed toward the nearer corner
        assert sign * cmd.vy > 0.01


def test_grid_repulsion_blend_weights_by_hand() -> None:
    """P10's term for two corners whose cells sit at (0.30, 0.40) and (0.30, −0.50) m from the
    robot (surface distances 0.300 and 0.383 m, within the 0.1 m blend): weights 1 and
    1 − 0.083/0.1, each cell's eq. 8 term k_rep·(1/d − 1/d₀)/d² along its direction, normalised
    by the weights' sum.  Uniform weights would give another vector."""
    kw = {
        "grid.time_decay": False,
        "grid.ray_clearing": False,
        "motion.velocity_smoothing_s": 0.0,
        "forces.damp_ns_per_m": 0.0,
    }
    pl = _with_cells(with_overrides(PFOAParams(), kw), [(60.0, 0.3), (-60.0, 0.4)])
    pl.step([INF] * 9, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
    gx, gy = _grid_term(pl).at(0.05, 0.05, 0.0, np.full(9, INF), pl.time_s)
    cells = [(0.3, 0.4), (0.3, -0.5)]
    dist = [math.hypot(cx, cy) for cx, cy in cells]
    d = [r - 0.2 for r in dist]
    w = [1.0 - (di - d[0]) / 0.1 for di in d]
    mag = [0.08 * (1.0 / di - 1.0 / 1.5) / di**2 for di in d]  # eq. 8, k_rep 0.08, d0 1.5 m
    ex = sum(wi * mi * c[0] / r for wi, mi, c, r in zip(w, mag, cells, dist, strict=True))
    ey = sum(wi * mi * c[1] / r for wi, mi, c, r in zip(w, mag, cells, dist, strict=True))
    assert (gx, gy) == pytest.approx((ex / sum(w), ey / sum(w)))
    assert gy > 0.0  # toward the nearer corner: F_total = F_att − F_rep pushes away from it
    uniform_y = sum(mi * c[1] / r for mi, c, r in zip(mag, cells, dist, strict=True)) / 2.0
    assert gy != pytest.approx(uniform_y, rel=0.05)


def test_grid_repulsion_blend_is_mirror_symmetric_when_a_ray_sees_one_of_two_tied_corners() -> None:
    """Two corners equally near at ±60° and a ray that reads one of them: the mirror image of
    the scene (the other ray reading the other corner) must give the mirrored term — here none,
    since a ray sees a nearest obstacle and eq. 8 has it."""
    kw = {
        "grid.time_decay": False,
        "grid.ray_clearing": False,
        "motion.velocity_smoothing_s": 0.0,
        "forces.damp_ns_per_m": 0.0,
    }
    corners = [(60.0, 0.4), (-60.0, 0.4)]
    terms = []
    for seen_ray in (1, 8):  # ray 1 at +40° reads the left corner, ray 8 at −40° the right one
        pl = _with_cells(with_overrides(PFOAParams(), kw), corners)
        pl.step([INF] * 9, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
        ranges = np.full(9, INF)
        ranges[seen_ray] = 0.35  # nearer than the corner's cell: that ray sees it
        terms.append(_grid_term(pl).at(0.05, 0.05, 0.0, ranges, pl.time_s))
    (lx, ly), (rx, ry) = terms
    assert (lx, ly) == pytest.approx((rx, -ry), abs=1e-12)


def test_grid_repulsion_blend_leaves_a_seen_nearest_cell_to_eq8() -> None:
    """The nearest cell straight ahead, read by ray 0, and an unseen one 20° off and 0.05 m
    farther: a ray sees the nearest obstacle, so only eq. 8 acts (no grid term, as P9)."""
    kw = {"grid.time_decay": False, "grid.ray_clearing": False}
    ranges = [0.3] + [INF] * 8
    cells = [(0.0, 0.3), (20.0, 0.35)]
    a = _with_cells(with_overrides(PFOAParams(), kw), cells).step(
        ranges, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05
    )
    off = with_overrides(PFOAParams(), {**kw, "forces.grid_repulsion": False})
    b = _with_cells(off, cells).step(ranges, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
    assert a.diagnostics.f_rep == pytest.approx(b.diagnostics.f_rep)
    assert a.diagnostics.f_rep > 0.0


def test_grid_repulsion_leaves_what_a_ray_sees_to_eq8() -> None:
    """The cell straight ahead, and ray 0 reads it: only eq. 8's term, no double counting."""
    ranges = [0.3] + [INF] * 8
    with_grid = PFOAParams(grid=GridParams(time_decay=False, ray_clearing=False))
    without = PFOAParams(
        grid=GridParams(time_decay=False, ray_clearing=False),
        forces=ForceParams(grid_repulsion=False),
    )
    a = _with_cells(with_grid, [(0.0, 0.3)]).step(ranges, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
    b = _with_cells(without, [(0.0, 0.3)]).step(ranges, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
    assert a.diagnostics.f_rep == pytest.approx(b.diagnostics.f_rep)
    assert a.diagnostics.f_rep > 0.0


def test_smoothing_never_delays_backing_off() -> None:
    """Toward the obstacles the lagged velocity may not exceed the command (eq. 8's n̂)."""
    # moving at 0.6 m/s toward +x, the command now says back off at −0.3; obstacle ahead (+x)
    vx, vy = smooth_velocity((-0.3, 0.0), (0.6, 0.0), (5.0, 0.0), 0.05, 0.3)
    assert vx == pytest.approx(-0.3)
    # no obstacle: the plain lag
    a = 1.0 - math.exp(-0.05 / 0.3)
    assert smooth_velocity((-0.3, 0.0), (0.6, 0.0), (0.0, 0.0), 0.05, 0.3) == pytest.approx(
        (0.6 + a * (-0.9), 0.0)
    )
    # sideways components are still smoothed
    vx, vy = smooth_velocity((0.0, 0.6), (0.6, 0.0), (5.0, 0.0), 0.05, 0.3)
    assert vx == pytest.approx(0.0) and vy == pytest.approx(a * 0.6)


def test_grid_repulsion_ignores_cells_not_hit_lately() -> None:
    """A cell last hit longer than grid_rep_max_age_s ago (a mover's ghost) does not repel."""
    params = PFOAParams(
        grid=GridParams(time_decay=False, ray_clearing=False),
        forces=ForceParams(grid_rep_max_age_s=0.5),
    )
    pl = _with_cells(params, [(20.0, 0.3)])
    fresh = pl.step([INF] * 9, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
    assert fresh.diagnostics.f_rep > 0.1
    for _ in range(10):  # 0.5 s later, never seen again
        old = pl.step([INF] * 9, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
    assert old.diagnostics.f_rep == 0.0
    paper = _with_cells(PFOAParams.paper_mode(), [(20.0, 0.3)])
    for _ in range(10):
        aged = paper.step([INF] * 9, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
    assert aged.diagnostics.f_rep > 0.1  # paper mode: any age


def _blend_in_numpy(
    term: GridGapRepulsion, x: float, y: float, yaw: float, ranges: np.ndarray, occ: np.ndarray
) -> tuple[float, float]:
    """The soft-nearest-cell term written out in numpy over the occupied near cells."""
    center = term._grid.center_cell
    assert center is not None
    cs = term._cell_m
    idx = occ.nonzero()[0]
    cx = term._near_dx[idx] + ((center[0] + 0.5) * cs - x)
    cy = term._near_dy[idx] + ((center[1] + 0.5) * cs - y)
    dist = np.hypot(cx, cy)
    d = dist - term._radius_m
    d_near = float(d.min())
    if d_near >= term._reach_m:
        return 0.0, 0.0
    sel = ((d < d_near + term._blend_m) & (dist > 1e-9)).nonzero()[0]
    if sel.size == 0:
        return 0.0, 0.0
    cx, cy, dist, d = cx[sel], cy[sel], dist[sel], d[sel]
    w = 1.0 - (d - d_near) / term._blend_m
    rel = (np.arctan2(cy, cx) - yaw) % (2.0 * math.pi)
    ray = np.rint(rel / term._spacing_rad).astype(np.intp) % term._n_ir
    unseen = ranges.take(ray) > d + cs
    nearest = unseen[d <= d_near + 1e-9]
    if np.count_nonzero(nearest) != nearest.shape[0]:
        return 0.0, 0.0
    d0 = term._d0_m
    dc = np.maximum(d, term._d_min_m)
    mag = np.where(unseen & (dc < d0), eq8_magnitude(dc, term._k_rep, d0), 0.0)
    scale = w * mag / (dist * float(w.sum()))
    return float((scale * cx).sum()), float((scale * cy).sum())


@settings(max_examples=150, deadline=None)
@given(
    st.floats(0.0, 0.0999),
    st.floats(0.0, 0.0999),
    st.floats(-math.pi, math.pi),
    st.integers(0, 2**32 - 1),
)
def test_grid_term_equals_the_term_written_out_in_numpy(
    fx: float, fy: float, yaw: float, seed: int
) -> None:
    """The gap-filling term (numpy for the cells, Python floats for the few blended ones) gives
    the very bits of the same formula over numpy arrays."""
    params = PFOAParams(grid=GridParams(time_decay=False, ray_clearing=False))
    pl = Planner(params)
    x, y = 3.0 + fx, 4.0 + fy
    pl.step([INF] * 9, (x, y, yaw), (9.0, 9.0), 0.05)
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12))
    a, r = rng.uniform(-math.pi, math.pi, n), rng.uniform(0.2, 0.9, n)
    pl.grid.add_hits(x + r * np.cos(a), y + r * np.sin(a), np.full(n, 0.5), t=0.05)
    pl._s.histogram.gather(pl.grid)
    ranges = rng.choice([0.2, 0.5, 1.0, INF], 9)
    term = _grid_term(pl)
    occ = term._occupied(0.05)
    if occ is None or not occ.any():
        return
    got = term.blend(x, y, yaw, ranges, occ)
    assert got == _blend_in_numpy(term, x, y, yaw, ranges, occ)


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 3.0))
def test_grid_term_occupied_cells_by_index_are_the_masked_definition(seed: int, t: float) -> None:
    """The step's index form of the certain near cells is the boolean definition: CV ≥
    occupied_cv and, with an age limit, hit within it."""
    pl = Planner(PFOAParams.navigator())
    pl.step([INF] * 9, (3.05, 4.05, 0.0), (9.0, 9.0), 0.05)
    term, g = _grid_term(pl), pl.grid
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 40))
    a, r = rng.uniform(-math.pi, math.pi, n), rng.uniform(0.0, 1.2, n)
    g.add_hits(3.05 + r * np.cos(a), 4.05 + r * np.sin(a), rng.uniform(0.0, 0.3, n))
    flat = term._near_flat
    g.stamp_flat[flat] = rng.uniform(-1.0, 3.0, flat.shape[0])
    want = g.cv_flat.take(flat) >= pl.params.grid.occupied_cv
    if term._max_age_s < math.inf:
        want &= g.stamp_flat.take(flat) >= t - term._max_age_s
    got = term._occupied_idx(t)
    assert np.array_equal(want.nonzero()[0], got if got is not None else np.zeros(0, np.intp))
    occ = term._occupied(t)
    assert (occ is None) == (got is None) and (occ is None or np.array_equal(occ, want))


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)), min_size=1, max_size=300))
def test_row_sums_of_a_two_row_array_are_each_rows_own_sum(rows: list[tuple[float, float]]) -> None:
    """The gap term sums its x and y parts in one call: each row's sum along the last axis has
    the bits of that row summed alone (numpy's pairwise summation per row)."""
    a = np.array(rows).T.copy()
    fx, fy = a.sum(axis=1).tolist()
    assert fx == float(a[0].copy().sum()) and fy == float(a[1].copy().sum())
