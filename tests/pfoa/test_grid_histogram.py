"""Certainty grid (eq. 10, forgetting, rolling window) and polar histogram (eqs. 11, 12)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa import PFOAParams, Planner, RobotParams
from pfoa.equations import eq10_delta_cv, eq12_smooth, gaussian_weights
from pfoa.grid import CertaintyGrid
from pfoa.histogram import PolarHistogram, sector_of
from pfoa.mapping import GridMapper
from pfoa.params import ForceParams, GridParams

INF = math.inf


def _grid() -> CertaintyGrid:
    g = CertaintyGrid(0.1, 64, 1.0)
    g.recenter(5.0, 5.0)
    return g


def _hist() -> PolarHistogram:
    return PolarHistogram(0.1, 2.2, 72, 2, 1.0, min_radius_m=0.1)


# --- grid -------------------------------------------------------------------------------


def test_hit_adds_delta_cv_at_its_cell_and_caps() -> None:
    g = _grid()
    g.add_hits(np.array([6.05]), np.array([5.25]), np.array([0.6]))
    assert g.value_at(6.01, 5.29) == pytest.approx(0.6)
    assert g.value_at(6.11, 5.25) == 0.0
    g.add_hits(np.array([6.05]), np.array([5.25]), np.array([0.6]))
    assert g.value_at(6.05, 5.25) == pytest.approx(1.0)  # capped at CV_max
    assert g.total() == pytest.approx(1.0)


def test_hits_outside_the_window_are_ignored() -> None:
    g = _grid()
    g.add_hits(np.array([5.0 + 4.0]), np.array([5.0]), np.array([0.5]))
    assert g.total() == 0.0


def test_clearing_scales_each_cell_once() -> None:
    g = _grid()
    g.add_hits(np.array([5.55]), np.array([5.05]), np.array([0.8]))
    # three points inside the same cell: the cell is scaled once
    g.clear_along(np.array([5.51, 5.55, 5.59]), np.array([5.01, 5.05, 5.09]), 0.5)
    assert g.value_at(5.55, 5.05) == pytest.approx(0.4)


def test_rolling_window_keeps_world_cells_and_drops_far_ones() -> None:
    g = _grid()
    g.add_hits(np.array([6.05]), np.array([5.05]), np.array([0.7]))
    g.recenter(5.9, 5.3)  # small move: the cell is still there at the same world position
    assert g.value_at(6.05, 5.05) == pytest.approx(0.7)
    assert g.total() == pytest.approx(0.7)
    g.recenter(5.0 - 2.9, 5.0)  # the hit is now 3.95 m away, out of the ±3.2 m window
    assert g.value_at(6.05, 5.05) == 0.0
    assert g.total() == 0.0
    g.add_hits(np.array([2.0]), np.array([5.0]), np.array([0.3]))
    g.recenter(50.0, -40.0)  # a jump larger than the window forgets everything
    assert g.total() == 0.0


def test_window_crossing_zeroes_only_entering_cells() -> None:
    g = CertaintyGrid(0.1, 64, 1.0)
    g.recenter(0.0, 0.0)
    rng = np.random.default_rng(3)
    xs = rng.uniform(-3.0, 3.0, 200)
    ys = rng.uniform(-3.0, 3.0, 200)
    g.add_hits(xs, ys, np.full(200, 0.01))
    before = [(x, y, g.value_at(x, y)) for x, y in zip(xs, ys, strict=True)]
    g.recenter(1.0, -0.7)
    for x, y, v in before:
        inside = -2.2 <= x < 4.2 and -3.9 <= y < 2.5  # new window: cells [c − 32, c + 32)
        assert g.value_at(x, y) == pytest.approx(v if inside else 0.0)


# --- the planner's grid update: eq. 10, clearing, decay, paper mode -----------------------


def _ranges(front: float) -> list[float]:
    return [front] + [INF] * 8


def test_planner_records_eq10_at_the_hit() -> None:
    pl = Planner(
        PFOAParams(
            grid=GridParams(time_decay=False, ray_clearing=False),
            forces=ForceParams(grid_repulsion=False),
        )
    )
    pl.step(_ranges(1.05), (0.0, 0.0, 0.0), (5.0, 0.0), 0.05)
    hit_x = 0.2 + 1.05  # sensor on the body edge, range measured from it
    assert pl.grid.value_at(hit_x, 0.0) == pytest.approx(
        float(eq10_delta_cv([1.05], 0.1, 2.0, 1.0)[0])
    )
    assert pl.grid.total() == pytest.approx(0.5)


def test_ray_clearing_removes_a_ghost() -> None:
    """An obstacle that moved away: rays that now pass through its cell clear it."""
    pl = Planner(PFOAParams(grid=GridParams(time_decay=False)))
    pose = (0.0, 0.0, 0.0)
    for _ in range(5):
        pl.step(_ranges(1.0), pose, (5.0, 3.0), 0.05)
    assert pl.grid.value_at(1.2, 0.0) > 0.9
    for _ in range(10):
        pl.step(_ranges(INF), pose, (5.0, 3.0), 0.05)
    assert pl.grid.value_at(1.2, 0.0) < 0.01


def test_ray_clearing_keeps_the_hit_cell() -> None:
    pl = Planner(PFOAParams(grid=GridParams(time_decay=False)))
    for _ in range(20):
        pl.step(_ranges(1.0), (0.0, 0.0, 0.0), (5.0, 3.0), 0.05)
    assert pl.grid.value_at(1.2, 0.0) == pytest.approx(1.0)


def test_time_decay_rate() -> None:
    pl = Planner(PFOAParams(grid=GridParams(ray_clearing=False, decay_tau_s=2.0)))
    pl.step(_ranges(1.05), (0.0, 0.0, 0.0), (5.0, 3.0), 0.05)
    v0 = pl.grid.value_at(1.25, 0.0)
    for _ in range(40):  # 2 s of nothing seen
        pl.step(_ranges(INF), (0.0, 0.0, 0.0), (5.0, 3.0), 0.05)
    assert pl.grid.value_at(1.25, 0.0) == pytest.approx(v0 * math.exp(-1.0), rel=1e-9)


def test_paper_mode_never_forgets() -> None:
    params = PFOAParams.paper_mode()
    assert not params.grid.ray_clearing and not params.grid.time_decay and not params.forgetting
    pl = Planner(params)
    pl.step(_ranges(1.05), (0.0, 0.0, 0.0), (5.0, 3.0), 0.05)
    for _ in range(100):
        pl.step(_ranges(INF), (0.0, 0.0, 0.0), (5.0, 3.0), 0.05)
    assert pl.grid.value_at(1.25, 0.0) == pytest.approx(0.5)


def test_grid_is_bounded_on_a_soccer_field() -> None:
    """A 12 × 9 m field crossed corner to corner: the grid never grows, memory stays local."""
    pl = Planner()
    shape = pl.grid.cv.shape
    for k in range(300):
        f = k / 299
        pl.step([0.8] * 9, (-6.0 + 12.0 * f, -4.5 + 9.0 * f, 0.0), (6.0, 4.5), 0.05)
    assert pl.grid.cv.shape == shape == (64, 64)
    assert pl.grid.value_at(-6.0, -4.5) == 0.0  # left the window long ago


# --- histogram ------------------------------------------------------------------------------


@pytest.mark.parametrize("bearing_deg", [0.0, 37.0, 90.0, 181.0, 268.0, 359.0])
@pytest.mark.parametrize("yaw_deg", [0.0, 30.0, -115.0])
def test_a_cell_lands_in_its_body_sector(bearing_deg: float, yaw_deg: float) -> None:
    g = _grid()
    b = math.radians(bearing_deg)
    cx, cy = 5.05 + 1.5 * math.cos(b), 5.05 + 1.5 * math.sin(b)  # from the robot cell centre
    g.add_hits(np.array([cx]), np.array([cy]), np.array([1.0]))
    h = _hist().raw(g, math.radians(yaw_deg))
    exact = math.degrees(
        math.atan2(
            math.floor(cy / 0.1) * 0.1 + 0.05 - 5.05, math.floor(cx / 0.1) * 0.1 + 0.05 - 5.05
        )
    )
    expected = sector_of(math.radians(exact - yaw_deg), 72)
    assert h.sum() == pytest.approx(1.0)
    assert int(np.argmax(h)) in {expected, (expected - 1) % 72, (expected + 1) % 72}
    # within the rounding of 1° fine bins, the expected sector itself
    centre = (exact - yaw_deg) % 360.0
    if min(abs(centre - (5 * expected)) % 360, 360 - abs(centre - 5 * expected) % 360) < 1.5:
        assert int(np.argmax(h)) == expected


def test_sector_of_centres_sector_zero_ahead() -> None:
    assert sector_of(0.0, 72) == 0
    assert sector_of(math.radians(2.4), 72) == 0
    assert sector_of(math.radians(2.6), 72) == 1
    assert sector_of(math.radians(-2.6), 72) == 71
    assert sector_of(math.radians(180.0), 72) == 36


def test_histogram_mass_is_the_grid_mass_in_reach() -> None:
    g = _grid()
    rng = np.random.default_rng(11)
    pts = rng.uniform(3.2, 6.8, size=(300, 2))
    g.add_hits(pts[:, 0], pts[:, 1], rng.uniform(0.0, 1.0, 300))
    hist = _hist()
    di, dj = hist.offsets
    in_reach = g.values_around(di, dj).sum()
    raw = hist.raw(g, 0.7)
    assert raw.sum() == pytest.approx(in_reach)
    assert hist.smooth(raw).sum() == pytest.approx(in_reach)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 5.0, allow_nan=False), min_size=72, max_size=72))
def test_smoothing_keeps_histogram_mass(values: list[float]) -> None:
    """Eq. 12 with circular boundaries and normalised weights: Σ h' = Σ h."""
    h = np.asarray(values)
    s = eq12_smooth(h, gaussian_weights(2, 1.0))
    assert s.sum() == pytest.approx(h.sum(), rel=1e-9, abs=1e-9)
    assert (s >= 0.0).all()


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.integers(-80, 80),
    st.floats(-math.pi, math.pi, allow_nan=False),
)
def test_histogram_rotates_with_the_robot(seed: int, m: int, yaw0: float) -> None:
    """Turning the robot by m sectors shifts its (body-frame) histogram by −m sectors."""
    g = _grid()
    rng = np.random.default_rng(seed)
    pts = rng.uniform(3.0, 7.0, size=(80, 2))
    g.add_hits(pts[:, 0], pts[:, 1], rng.uniform(0.0, 1.0, 80))
    hist = _hist()
    yaw0 = round(yaw0 / math.radians(1.0)) * math.radians(1.0)  # on a fine bin: exact shift
    base = hist.raw(g, yaw0)
    turned = hist.raw(g, yaw0 + m * math.radians(5.0))
    assert turned == pytest.approx(np.roll(base, -m), abs=1e-12)
    smooth_base, smooth_turned = hist.smooth(base), hist.smooth(turned)
    assert smooth_turned == pytest.approx(np.roll(smooth_base, -m), abs=1e-12)


def test_planner_histogram_sees_a_wall_ahead() -> None:
    pl = Planner()
    cmd = None
    for _ in range(3):
        cmd = pl.step([1.0] * 2 + [INF] * 6 + [1.0], (0.0, 0.0, 0.0), (5.0, 0.0), 0.05)
    assert cmd is not None and cmd.diagnostics.histogram is not None
    h = cmd.diagnostics.histogram
    assert h.shape == (72,)
    ahead = h[[70, 71, 0, 1, 2]].sum()
    behind = h[[34, 35, 36, 37, 38]].sum()
    assert ahead > 0.5 and behind == 0.0


def test_update_cells_is_clearing_then_hits() -> None:
    """The planner's one-call update (window cell units) equals clearing, then the hits."""
    rng = np.random.default_rng(5)
    a, b = _grid(), _grid()
    xs, ys = rng.uniform(3, 7, 50), rng.uniform(3, 7, 50)
    for g in (a, b):
        g.add_hits(xs, ys, np.full(50, 0.5))
    clear = rng.uniform(3, 7, 40) + 1j * rng.uniform(3, 7, 40)
    hits = np.array([5.55 + 5.55j, 5.55 + 5.55j, 4.05 + 6.25j])  # a duplicate hit
    dcv = np.array([0.3, 0.4, 0.2])
    inv = 1.0 / a.cell_size_m
    a.update_cells((clear - a.origin_m) * inv, 0.5, (hits - a.origin_m) * inv, dcv)
    b.scale_points(clear, 0.5)
    b.add_points(hits, dcv)
    assert a.cv == pytest.approx(b.cv)
    assert a.value_at(5.55, 5.55) == pytest.approx(min(1.0, b.value_at(5.55, 5.55)))


def test_planner_knows_when_its_hits_are_distinct() -> None:
    assert GridMapper(
        PFOAParams(), Planner().grid
    ).distinct_hits  # R + d_min = 0.3 m, 40° apart: 0.205 m > 0.141 m
    small = PFOAParams(robot=RobotParams(radius_m=0.05))
    assert not GridMapper(
        small, Planner(small).grid
    ).distinct_hits  # 0.15 m, 40° apart: 0.10 m — may share a cell


def test_hit_stamps_move_with_the_window() -> None:
    g = _grid()
    g.add_hits(np.array([6.05]), np.array([5.25]), np.array([0.6]), t=2.5)
    g.recenter(5.43, 4.71)  # a few cells in both axes

    def stamp_at(x: float, y: float) -> float:
        i, j = g.cell_of(x, y)
        ci, cj = g.center_cell or (0, 0)
        a, b = g.center_index
        return float(g.stamp[a + i - ci, b + j - cj])

    assert stamp_at(6.05, 5.25) == 2.5
    assert g.value_at(6.05, 5.25) == pytest.approx(0.6)
    assert stamp_at(6.15, 5.25) == -math.inf
    assert np.isneginf(g.stamp).sum() == 64 * 64 - 1


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(0.0, 20.0), min_size=72, max_size=72),
    st.integers(0, 4),
    st.floats(0.5, 3.0),
)
def test_histogram_smoothing_is_eq12_bit_for_bit(h: list[float], m: int, sigma: float) -> None:
    """The fast path (precomputed padding, correlation) gives eq. 12's values exactly."""
    hist = PolarHistogram(0.1, 3.0, 72, m, sigma)
    arr = np.asarray(h)
    assert np.array_equal(hist.smooth(arr), eq12_smooth(arr, gaussian_weights(m, sigma)))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-math.pi, math.pi), st.booleans())
def test_step_histogram_is_compute_bit_for_bit_even_after_the_grid_moves_on(
    seed: int, yaw: float, early: bool
) -> None:
    """The lazily computed h' of a step equals ``compute`` on that step's grid, to the bit,
    whether it is asked for before or after the grid changes (``detach`` keeps the cells)."""
    g, hist = _grid(), _hist()
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 60))
    g.add_hits(5.0 + rng.uniform(-2.5, 2.5, n), 5.0 + rng.uniform(-2.5, 2.5, n), rng.random(n))
    want = hist.compute(g, yaw)
    lazy = hist.for_step(g, yaw)
    if early:
        assert np.array_equal(lazy(), want)
    lazy.detach()
    g.recenter(5.0 + rng.uniform(-0.5, 0.5), 5.0 + rng.uniform(-0.5, 0.5), decay=0.9)
    g.add_hits(np.array([5.3]), np.array([5.2]), np.array([0.7]))
    assert np.array_equal(lazy(), want)
    assert lazy() is lazy()  # computed once


def test_planner_diagnostics_histogram_is_the_steps_even_when_read_later() -> None:
    """A command's histogram, read after the planner has stepped on, is the one its step saw."""
    pl = Planner()
    ranges = [0.3, 0.5, INF, INF, 0.2, INF, 0.6, INF, 0.4]
    cmds, wants = [], []
    for k in range(5):
        cmd = pl.step(ranges, (1.0 + 0.07 * k, 1.0, 0.1 * k), (8.0, 8.0), 0.05)
        cmds.append(cmd)
        wants.append(pl._s.histogram.compute(pl.grid, 0.1 * k))
    pl.reset()  # the last command's histogram too keeps its step's cells
    for cmd, want in zip(cmds, wants, strict=True):
        assert cmd.diagnostics.histogram is not None
        assert np.array_equal(cmd.diagnostics.histogram, want)


def _update_written_out(
    p: PFOAParams,
    g: CertaintyGrid,
    ranges: np.ndarray,
    x: float,
    y: float,
    u: np.ndarray,
    t: float,
    explained: np.ndarray | None,
) -> None:
    """One step's grid update as numpy arrays, from its definition: clip each reading to
    [d_min, d_max + cell], clear (× clear_factor, each cell once) the samples t_k = k·cell/2 <
    d − cell along each ray at z + (R + t_k)·û, then eq. 10's ΔCV at z + (R + d)·û, capped."""
    cs, r0, w = p.grid.cell_size_m, p.robot.radius_m, g.window_cells
    g.recenter(x, y, math.exp(-0.05 / p.grid.decay_tau_s) if p.grid.time_decay else 1.0)
    zq = (complex(x, y) - g.origin_m) / cs * 1.0
    zq = (complex(x, y) - g.origin_m) * (1.0 / cs)
    uc = u * (1.0 / cs)
    d = np.clip(ranges, p.d_min_m, p.d_max_m + cs)
    if p.grid.ray_clearing:
        ts = np.arange(0.5 * cs, p.d_max_m, 0.5 * cs)
        pts = zq + (r0 + ts)[None, :] * uc[:, None]
        keep = ts[None, :] < (d - cs)[:, None]
        ij = pts[keep].view(np.float64).astype(np.intp)
        flat = ij[0::2] * w + ij[1::2]
        g.cv_flat[flat] = g.cv_flat[flat] * p.grid.clear_factor
    hq = zq + (r0 + d) * uc
    ij = hq.view(np.float64).astype(np.intp)
    flat = ij[0::2] * w + ij[1::2]
    dcv = np.where(d < p.d_max_m, (p.d_max_m - d) * (p.grid.cv_max / (p.d_max_m - p.d_min_m)), 0.0)
    if explained is not None:
        dcv = np.where(explained, 0.0, dcv)
    for f, dv in zip(flat.tolist(), dcv.tolist(), strict=True):  # distinct cells (checked)
        if dv > 0.0:
            g.cv_flat[f] = min(g.cv_flat[f] + dv, p.grid.cv_max)
            g.stamp_flat[f] = t


@settings(max_examples=80, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.sampled_from(["navigator", "paper", "paper_mode"]),
    st.booleans(),
    st.booleans(),
)
def test_grid_update_equals_its_definition_bit_for_bit(
    seed: int, which: str, explain: bool, near: bool
) -> None:
    """GridMapper.update (hits in Python floats, the clearing's cells as one gathered or masked
    array, their flat index by one complex product) gives the very bits of the update written
    out over numpy arrays, step after step, with the window moving."""
    p = {
        "navigator": PFOAParams.navigator(),
        "paper": PFOAParams(),
        "paper_mode": PFOAParams.paper_mode(),
    }[which]
    pl = Planner(p)
    m, g = pl._s.mapper, pl.grid
    ref = CertaintyGrid(p.grid.cell_size_m, p.grid.window_cells, p.grid.cv_max)
    assert m.distinct_hits
    rng = np.random.default_rng(seed)
    x, y, yaw = rng.uniform(2.0, 8.0), rng.uniform(2.0, 8.0), rng.uniform(-math.pi, math.pi)
    body = np.exp(1j * np.asarray(p.robot.ir_angles_rad))
    for k in range(12):
        x, y, yaw = x + rng.uniform(-0.08, 0.08), y + rng.uniform(-0.08, 0.08), yaw + 0.1
        # near: some rays read ≤ d_min + cell·½ (no clearing sample: the prefix's mask), else
        # none does (every ray's samples gathered, its last one repeated)
        readings = (
            [0.0, 0.05, 0.3, 0.77, 1.5, 2.5, INF] if near else [0.17, 0.3, 0.77, 1.5, 2.5, INF]
        )
        ranges = rng.choice(readings, p.robot.n_ir) + rng.uniform(0.0, 0.02, p.robot.n_ir)
        u = body * complex(math.cos(yaw), math.sin(yaw))
        explained = rng.random(p.robot.n_ir) < 0.3 if explain else None
        t = 0.05 * (k + 1)
        m.update(ranges, x, y, u, 0.05, t, explained)
        _update_written_out(p, ref, ranges, x, y, u, t, explained)
        assert np.array_equal(g.cv, ref.cv) and np.array_equal(g.stamp, ref.stamp)
