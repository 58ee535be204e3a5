"""The Planner API contract (and the potential field baseline's)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa import (
    Command,
    PFOAParams,
    Planner,
    PlannerProtocol,
    PotentialFieldParams,
    PotentialFieldPlanner,
    RobotParams,
    SteeringMode,
    make_planner,
)
from pfoa.equations import eq8_repulsive_force, eq9_cv_self, repulsion_weight
from pfoa.params import ForceParams, GridParams, HistogramParams, MotionParams, SteeringParams

INF = math.inf
FREE = [INF] * 9


@pytest.fixture(params=["pfoa", "apf"])
def planner(request: pytest.FixtureRequest) -> PlannerProtocol:
    return make_planner(request.param)


def test_public_construction() -> None:
    p = Planner(PFOAParams())
    assert p.robot == RobotParams()
    assert Planner(PFOAParams(), world_map=None).robot == p.robot
    assert isinstance(p, PlannerProtocol)
    assert isinstance(PotentialFieldPlanner(PotentialFieldParams()), PlannerProtocol)
    assert isinstance(make_planner("pfoa", **{"forces.k_rep": 0.1}), Planner)
    assert isinstance(make_planner("apf"), PotentialFieldPlanner)
    assert PFOAParams().robot == RobotParams()


def test_paper_defaults() -> None:
    p = PFOAParams()
    f, g, h, st, m = p.forces, p.grid, p.histogram, p.steering, p.motion
    assert (f.k_att, f.k_rep, f.d0_m, m.k_omega, f.epsilon, g.cv_max) == (
        1.0,
        0.08,
        1.5,
        0.8,
        0.01,
        1.0,
    )
    assert (p.d_min_m, p.d_max_m) == (0.1, 2.0)
    assert (g.cell_size_m, h.sector_width_deg, h.n_sectors, h.smoothing_sectors) == (
        0.1,
        5.0,
        72,
        2,
    )
    assert (st.cv_risk_threshold, m.max_speed_mps, m.arrival_tolerance_m) == (0.8, 0.6, 0.15)
    assert (f.rep_boost_max_ratio, f.rep_boost_onset_cv_risk) == (0.7, 0.8)  # section 3, eq. 14
    assert st.block_lookahead_m == f.d0_m  # the straight-path check looks as far as eq. 8 acts
    assert h.sector_width_rad == pytest.approx(math.radians(5.0))


def test_bad_params_are_rejected() -> None:
    with pytest.raises(ValueError, match="sector_width_deg"):
        PFOAParams(histogram=HistogramParams(sector_width_deg=7.0))
    with pytest.raises(ValueError, match="d0_m"):
        PFOAParams(forces=ForceParams(d0_m=-1.0))
    with pytest.raises(ValueError, match="window_m"):
        PFOAParams(grid=GridParams(window_m=3.0))
    with pytest.raises(ValueError, match="k_att"):
        PotentialFieldParams(k_att=0.0)


def test_command_shape(planner: PlannerProtocol) -> None:
    cmd = planner.step(FREE, (0.0, 0.0, 0.0), (5.0, 5.0), 0.05)
    assert isinstance(cmd, Command)
    assert len(cmd.wheel_speeds) == 3
    assert all(isinstance(w, float) for w in cmd.wheel_speeds)
    assert 0.0 < cmd.speed_mps <= 0.6 + 1e-9
    d = cmd.diagnostics
    assert d.f_att == pytest.approx(1.0)  # saturated attraction
    assert d.f_rep == 0.0
    assert d.mode is SteeringMode.FORCE or d.mode is SteeringMode.VALLEY
    assert d.heading_error_rad == pytest.approx(math.pi / 4)


def test_pfoa_diagnostics() -> None:
    cmd = Planner(PFOAParams(motion=MotionParams(velocity_smoothing_s=0.0))).step(
        FREE, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05
    )
    d = cmd.diagnostics
    assert d.cv_self == pytest.approx(1.0 / 1.01)  # eq. 9: aligned, no repulsion
    assert d.cv_risk == pytest.approx(1.0 - d.cv_self)  # eq. 13
    assert d.histogram is not None and d.histogram.shape == (72,)
    assert d.mode is SteeringMode.FORCE and d.sector is None
    assert cmd.vx == pytest.approx(0.6) and cmd.vy == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("ranges", "pose", "goal", "dt", "match"),
    [
        ([1.0] * 8, (0, 0, 0), (1, 1), 0.05, "9 values"),
        ([1.0] * 8 + [float("nan")], (0, 0, 0), (1, 1), 0.05, "NaN"),
        ([1.0] * 8 + [-0.5], (0, 0, 0), (1, 1), 0.05, "negative"),
        (FREE, (0, float("inf"), 0), (1, 1), 0.05, "pose"),
        (FREE, (0, 0), (1, 1), 0.05, "pose"),
        (FREE, (0, 0, 0), (float("nan"), 1), 0.05, "goal"),
        (FREE, (0, 0, 0), (1,), 0.05, "goal"),
        (FREE, (0, 0, 0), (1, 1), 0.0, "dt"),
        (FREE, (0, 0, 0), (1, 1), -0.05, "dt"),
        (FREE, (0, 0, 0), (1, 1), float("nan"), "dt"),
        ("abc", (0, 0, 0), (1, 1), 0.05, "ranges_m"),
    ],
)
def test_bad_input_raises_value_error(
    planner: PlannerProtocol, ranges: object, pose: object, goal: object, dt: float, match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        planner.step(ranges, pose, goal, dt)  # type: ignore[arg-type]


def test_accepts_numpy_and_tuples(planner: PlannerProtocol) -> None:
    a = planner.step(np.full(9, INF), np.array([0.0, 0.0, 0.0]), np.array([2.0, 1.0]), 0.05)
    planner.reset()
    b = planner.step(tuple(FREE), (0.0, 0.0, 0.0), (2.0, 1.0, 0.5), 0.05)
    assert a.wheel_speeds == pytest.approx(b.wheel_speeds)


def test_arrival_stops(planner: PlannerProtocol) -> None:
    cmd = planner.step(FREE, (1.0, 1.0, 0.3), (1.07, 1.03), 0.05)
    assert cmd.diagnostics.mode is SteeringMode.ARRIVED
    assert (cmd.vx, cmd.vy, cmd.omega) == (0.0, 0.0, 0.0)
    assert cmd.wheel_speeds == (0.0, 0.0, 0.0)


def test_arrival_stops_inside_the_tolerance_by_the_pose_margin() -> None:
    """Paper-notes P12: with an estimated pose PFOA stops 0.05 m inside the 0.15 m tolerance
    (0.12 m from the goal it still drives); in paper mode (true pose) at the tolerance."""
    goal = (1.12, 1.0)
    est = Planner().step(FREE, (1.0, 1.0, 0.0), goal, 0.05)
    assert est.diagnostics.mode is not SteeringMode.ARRIVED
    assert est.vx > 0.0
    paper = Planner(PFOAParams.paper_mode()).step(FREE, (1.0, 1.0, 0.0), goal, 0.05)
    assert paper.diagnostics.mode is SteeringMode.ARRIVED


def test_repulsion_pushes_away_in_the_planner(planner: PlannerProtocol) -> None:
    """An obstacle 0.15 m ahead with the goal beyond it: the command backs away."""
    cmd = planner.step([0.15] + [INF] * 8, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05)
    assert cmd.vx < 0.0


def test_eq14_weighting_in_the_planner() -> None:
    params = PFOAParams(forces=ForceParams(grid_repulsion=False, goal_fade_m=0.0))
    pl = Planner(params)
    ranges = [0.6, INF, INF, INF, INF, INF, INF, INF, 0.9]
    cmd = pl.step(ranges, (0.0, 0.0, 0.0), (3.0, 0.0), 0.05)
    dirs = [[math.cos(a), math.sin(a)] for a in params.robot.ir_angles_rad]
    raw = eq8_repulsive_force(ranges, dirs, 0.08, 1.5)
    raw_norm = math.hypot(*raw)
    cv_self = eq9_cv_self(0.0, 1.0, raw_norm, 0.01)
    assert cmd.diagnostics.cv_self == pytest.approx(cv_self)
    # eq. 14 as read in paper-notes P5: the boost starts at CV_risk = 0.8, so at
    # this moderate risk (≈ 0.2) the weight is 1 (it was 1 + 0.7·CV_risk before)
    w = repulsion_weight(1 - cv_self, 0.7, 0.8)
    assert w == 1.0
    assert cmd.diagnostics.f_rep == pytest.approx(raw_norm * w)
    earlier = Planner(params.replace(**{"forces.rep_boost_onset_cv_risk": 0.0}))
    cmd = earlier.step(ranges, (0.0, 0.0, 0.0), (3.0, 0.0), 0.05)
    assert cmd.diagnostics.f_rep == pytest.approx(raw_norm * repulsion_weight(1 - cv_self, 0.7))


def test_heading_turns_toward_the_goal(planner: PlannerProtocol) -> None:
    left = planner.step(FREE, (0.0, 0.0, 0.0), (0.0, 5.0), 0.05)
    assert left.omega > 0.0
    planner.reset()
    right = planner.step(FREE, (0.0, 0.0, 0.0), (0.0, -5.0), 0.05)
    assert right.omega < 0.0
    planner.reset()
    behind = planner.step(FREE, (0.0, 0.0, 0.0), (-5.0, 0.1), 0.05)
    assert abs(behind.omega) <= 1.5 + 1e-9  # rate saturation


def test_wheel_speeds_are_saturated(planner: PlannerProtocol) -> None:
    cmd = planner.step(FREE, (0.0, 0.0, 0.0), (-5.0, 0.3), 0.05)
    assert max(abs(w) for w in cmd.wheel_speeds) <= planner.robot.max_wheel_speed_radps + 1e-9


def test_two_planners_share_a_process() -> None:
    """Different gains, interleaved: each behaves exactly as it does alone."""
    a_params, b_params = (
        PFOAParams(),
        PFOAParams(
            forces=ForceParams(k_rep=0.3),
            motion=MotionParams(max_speed_mps=0.4),
            grid=GridParams(decay_tau_s=3.0),
        ),
    )
    inputs = [
        ([0.8, 1.2, INF, INF, 0.5, INF, INF, 1.9, 0.4], (0.1 * k, 0.05 * k, 0.02 * k), (6.0, 2.0))
        for k in range(40)
    ]
    alone_a = [Planner(a_params)]
    alone_b = [Planner(b_params)]
    ref_a = [alone_a[0].step(r, p, g, 0.05) for r, p, g in inputs]
    ref_b = [alone_b[0].step(r, p, g, 0.05) for r, p, g in inputs]
    pa, pb = Planner(a_params), Planner(b_params)
    for k, (r, p, g) in enumerate(inputs):
        ca, cb = pa.step(r, p, g, 0.05), pb.step(r, p, g, 0.05)
        assert ca.wheel_speeds == ref_a[k].wheel_speeds
        assert cb.wheel_speeds == ref_b[k].wheel_speeds
    assert ref_a[-1].wheel_speeds != ref_b[-1].wheel_speeds


def test_reset_forgets_the_grid_and_memory() -> None:
    pl = Planner()
    seq = [([0.5] * 9, (0.02 * k, 0.0, 0.0), (4.0, 0.0)) for k in range(80)]
    first = [pl.step(r, p, g, 0.05) for r, p, g in seq]
    assert pl.grid.total() > 0.0
    pl.reset()
    assert pl.grid.total() == 0.0 and pl.mode is SteeringMode.FORCE
    again = [pl.step(r, p, g, 0.05) for r, p, g in seq]
    assert [c.wheel_speeds for c in again] == [c.wheel_speeds for c in first]


def test_high_cv_risk_switches_to_valley_steering() -> None:
    """Facing away from the goal: cos(e_θ) < 0 → CV_self < 0 → CV_risk > 0.8 → VALLEY."""
    pl = Planner()
    cmd = pl.step(FREE, (0.0, 0.0, math.pi), (5.0, 0.0), 0.05)
    assert cmd.diagnostics.cv_risk > 0.8
    assert cmd.diagnostics.mode is SteeringMode.VALLEY
    assert cmd.diagnostics.sector is not None
    # with an empty grid the valley is the goal direction itself (body bearing 180°)
    assert cmd.diagnostics.sector == 36
    assert cmd.vx > 0.0


def test_valley_scans_from_the_goal_not_from_the_swept_target() -> None:
    """With the IR sweep on (H5) the valley search still starts at the goal's bearing."""
    pl = Planner(
        PFOAParams(motion=MotionParams(ir_sweep_amplitude_deg=20.0, ir_sweep_period_s=4.0))
    )
    for _ in range(20):  # t = 1.0 s: the sweep is at its +20° top
        cmd = pl.step(FREE, (0.0, 0.0, math.pi), (5.0, 0.0), 0.05)
    assert cmd.diagnostics.heading_error_rad == pytest.approx(math.radians(-160.0), abs=1e-6)
    assert cmd.diagnostics.mode is SteeringMode.VALLEY
    # empty grid: the valley is the goal direction (body bearing 180°), not the target's 200°
    assert cmd.diagnostics.sector == 36


def test_stall_switches_to_valley_and_back() -> None:
    """No progress for stall_window_s → VALLEY; goal direction clear and closer → FORCE."""
    params = PFOAParams(steering=SteeringParams(stall_window_s=1.0, valley_min_time_s=0.5))
    pl = Planner(params)
    modes = []
    x = 0.0
    for k in range(80):
        if k >= 25:  # held in place for 1.25 s, then moving toward the goal again
            x += 0.03
        modes.append(pl.step(FREE, (x, 0.0, 0.0), (5.0, 0.0), 0.05).diagnostics.mode)
    assert modes[0] is SteeringMode.FORCE
    assert SteeringMode.VALLEY in modes
    first_valley = modes.index(SteeringMode.VALLEY)
    assert 19 <= first_valley <= 22  # after 1 s without progress
    assert all(m is SteeringMode.VALLEY for m in modes[first_valley:25])  # not closer yet
    # the goal direction is free and the robot gets closer: VALLEY ends after its dwell
    assert SteeringMode.FORCE in modes[first_valley:]
    back = first_valley + modes[first_valley:].index(SteeringMode.FORCE)
    assert back - first_valley >= 10  # minimum dwell 0.5 s


def test_valley_is_kept_until_closer_than_at_entry() -> None:
    """Bug2-like leave condition: a clear goal direction alone does not end VALLEY."""
    pl = Planner(PFOAParams(steering=SteeringParams(stall_window_s=1.0, valley_min_time_s=0.5)))
    modes = [pl.step(FREE, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05).diagnostics.mode for _ in range(80)]
    first_valley = modes.index(SteeringMode.VALLEY)
    assert all(m is SteeringMode.VALLEY for m in modes[first_valley:])
    off = Planner(
        PFOAParams(
            steering=SteeringParams(
                stall_window_s=1.0, valley_min_time_s=0.5, valley_leave_closer=False
            )
        )
    )
    modes = [off.step(FREE, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05).diagnostics.mode for _ in range(80)]
    first_valley = modes.index(SteeringMode.VALLEY)
    assert SteeringMode.FORCE in modes[first_valley:]


def test_stuck_in_valley_flips_the_scan_side() -> None:
    pl = Planner(PFOAParams(steering=SteeringParams(stall_window_s=1.0, valley_stuck_window_s=2.0)))
    sides = []
    for _ in range(140):
        pl.step(FREE, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05)
        sides.append(pl.valley_side)
    assert pl.mode is SteeringMode.VALLEY
    first = next(s for s in sides if s != 0)
    assert -first in sides[sides.index(first) :]


def test_a_new_goal_starts_a_fresh_progress_window() -> None:
    """Drive to goal A, park, get goal B: FORCE, no instant 'stall' left over from goal A."""
    # scripted poses, not the drive's response to the commands: taken as given
    pl = Planner(PFOAParams(steering=SteeringParams(stall_window_s=1.0)))
    for k in range(40):  # approach A from 1.2 m, making progress
        pl.step(FREE, (0.0 + 0.03 * k, 1.0, 0.0), (1.3, 1.0), 0.05)
    for _ in range(60):  # 3 s parked at A
        cmd = pl.step(FREE, (1.25, 1.0, 0.0), (1.3, 1.0), 0.05)
        assert cmd.diagnostics.mode is SteeringMode.ARRIVED
    modes = [
        pl.step(FREE, (1.25 + 0.03 * k, 1.0, 0.0), (6.0, 1.0), 0.05).diagnostics.mode
        for k in range(30)
    ]
    assert all(m is SteeringMode.FORCE for m in modes)


def _balance_range(params: PFOAParams) -> float:
    """The ray-0 reading at which eq. 8 equals the saturated attraction (F_total = 0)."""
    fp = params.forces
    lo, hi = params.d_min_m, fp.d0_m
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        f = fp.k_rep * (1.0 / mid - 1.0 / fp.d0_m) / (mid * mid)
        lo, hi = (mid, hi) if f > fp.k_att * 1.0 else (lo, mid)
    return 0.5 * (lo + hi)


def test_balanced_forces_switch_to_valley_quickly() -> None:
    """Paper-notes V1: F_total ≈ 0 away from the goal (a local minimum of the field) → VALLEY
    after balance_window_s (0.5 s), long before the 2.5 s stall window."""
    base = PFOAParams(
        forces=ForceParams(grid_repulsion=False), steering=SteeringParams(block_lookahead_m=0.0)
    )
    ranges = [_balance_range(base)] + [INF] * 8

    def modes(params: PFOAParams, n: int) -> list[SteeringMode]:
        pl = Planner(params)
        return [
            pl.step(ranges, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05).diagnostics.mode for _ in range(n)
        ]

    quick = modes(base, 20)
    assert quick[0] is SteeringMode.FORCE
    first = quick.index(SteeringMode.VALLEY)
    assert 9 <= first <= 12  # 0.5 s of balance
    slow = modes(base.replace(**{"steering.balance_ratio": 0.0}), 20)
    assert all(m is SteeringMode.FORCE for m in slow)  # only the stall window (2.5 s) is left


def test_a_blocked_straight_path_switches_to_valley() -> None:
    """Paper-notes V8: a certain cell on the straight path to the goal within d₀ → VALLEY; the
    same obstacle beside the path, or farther than d₀, leaves FORCE alone."""

    def first_mode(ranges: list[float], params: PFOAParams | None = None) -> SteeringMode:
        pl = Planner(params or PFOAParams())
        return pl.step(ranges, (0.0, 0.0, 0.0), (8.0, 0.0), 0.05).diagnostics.mode

    ahead = [1.0] + [INF] * 8  # a hit 1.2 m ahead of the centre
    assert first_mode(ahead) is SteeringMode.VALLEY
    assert (
        first_mode(ahead, PFOAParams(steering=SteeringParams(block_lookahead_m=0.0)))
        is SteeringMode.FORCE
    )
    beside = [INF, INF, 1.0] + [INF] * 6  # the same distance at 80°
    assert first_mode(beside) is SteeringMode.FORCE
    far = [1.6] + [INF] * 8  # 1.8 m ahead: beyond d₀ + R
    assert first_mode(far) is SteeringMode.FORCE


def test_steering_direction_turns_at_a_limited_rate() -> None:
    """Paper-notes V9: the direction the attraction points along turns ≤ steer_rate·dt per step
    (here the goal bearing jumps by 45° when the pose estimate jumps); without the limit the
    command swings toward the new bearing at once (only the 0.3 s velocity lag slows it)."""

    def second_direction(params: PFOAParams) -> float:
        pl = Planner(params)
        pl.step(FREE, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05)
        cmd = pl.step(FREE, (0.0, 5.0, 0.0), (5.0, 0.0), 0.05)
        return math.atan2(cmd.vy, cmd.vx)

    limited = second_direction(PFOAParams())
    assert -0.05 - 1e-9 <= limited < 0.0  # 1 rad/s × 0.05 s
    unlimited = second_direction(PFOAParams(steering=SteeringParams(steer_rate_radps=0.0)))
    assert unlimited < -0.1


def _blocked_over_every_cell(pl: Planner, x: float, y: float, dx: float, dy: float) -> bool:
    """The straight-path test written out over every histogram cell within the lookahead."""
    p, hist, grid = pl.params, pl._s.histogram, pl.grid
    cs, r0 = p.grid.cell_size_m, p.robot.radius_m
    look, band = p.steering.block_lookahead_m, r0 + p.steering.path_clearance_m
    dist = math.hypot(dx, dy)
    di, dj = hist.offsets
    ahead = hist.dist_m <= look + r0 + cs
    occ = ahead & (hist.last_values >= p.grid.occupied_cv)
    center = grid.center_cell
    assert center is not None
    rx = di[occ] * cs + ((center[0] + 0.5) * cs - x)
    ry = dj[occ] * cs + ((center[1] + 0.5) * cs - y)
    gx, gy = dx / dist, dy / dist
    proj, perp = rx * gx + ry * gy, np.abs(rx * gy - ry * gx)
    reach = min(look, dist) + r0
    return bool(((proj > 0.0) & (proj <= reach) & (perp < band)).any())


@settings(max_examples=150, deadline=None)
@given(
    st.floats(0.0, 0.0999),
    st.floats(0.0, 0.0999),
    st.floats(-math.pi, math.pi),
    st.floats(0.05, 3.0),
    st.integers(0, 2**32 - 1),
)
def test_path_check_equals_the_band_test_over_every_cell(
    fx: float, fy: float, bearing: float, dist: float, seed: int
) -> None:
    """The path check looks only at a precomputed superset of the band's cells per direction
    bin; it decides as the band test over every cell within the lookahead does."""
    pl = Planner(PFOAParams(grid=GridParams(time_decay=False, ray_clearing=False)))
    x, y = 3.0 + fx, 4.0 + fy  # anywhere in its cell
    pl.step([INF] * 9, (x, y, 0.0), (9.0, 9.0), 0.05)  # centre the window
    rng = np.random.default_rng(seed)
    dx, dy = dist * math.cos(bearing), dist * math.sin(bearing)
    gx, gy = dx / dist, dy / dist
    # cells anywhere within 2 m, and cells near the band's edges (the borderline cases)
    a, r = rng.uniform(-math.pi, math.pi, 6), rng.uniform(0.1, 2.0, 6)
    along = rng.uniform(-0.1, min(1.5, dist) + 0.3, 6)
    side = rng.choice([-1.0, 1.0], 6) * (0.3 + rng.uniform(-0.08, 0.08, 6))
    hx = np.concatenate((x + r * np.cos(a), x + along * gx - side * gy))
    hy = np.concatenate((y + r * np.sin(a), y + along * gy + side * gx))
    pl.grid.add_hits(hx, hy, np.full(12, 0.5))
    pl._s.histogram.gather(pl.grid)
    assert pl._s.path.blocked(x, y, dx, dy, dist) == _blocked_over_every_cell(pl, x, y, dx, dy)


def test_diagnostics_fields_in_the_order_the_planner_passes_them() -> None:
    """Planner._diagnostics builds Diagnostics positionally (cheaper than keywords): its fields
    must stay in this order, and a step's record must carry the step's context values."""
    from dataclasses import fields

    from pfoa.command import Diagnostics

    assert [f.name for f in fields(Diagnostics)] == [
        "cv_self",
        "cv_risk",
        "heading_error_rad",
        "f_att",
        "f_rep",
        "f_total",
        "mode",
        "sector",
        "histogram_source",
    ]
    pl = Planner()
    d = pl.step([0.4] + [math.inf] * 8, (1.0, 1.0, 0.0), (5.0, 2.0), 0.05).diagnostics
    ctx = pl._ctx
    assert (d.cv_self, d.cv_risk, d.heading_error_rad, d.f_att) == (
        ctx.cv_self,
        ctx.cv_risk,
        ctx.e_theta_rad,
        ctx.f_att_norm,
    )
    assert d.mode is pl.mode and d.histogram is not None


def test_the_goals_fast_check_equals_the_plain_one() -> None:
    """validate_step's fast goal check (tuples of floats) gives what the converting check
    gives, and leaves every problem to it: (x, y) and (x, y, yaw), ints, NaN, inf, wrong
    lengths."""
    from pfoa.validation import _goal, validate_step

    r = [INF] * 9
    for goal in [(1.0, 2.0), (1.0, 2.0, 0.5), (1, 2), (1.0, 2.0, 3), [1.0, 2.0], (-0.0, 5e300)]:
        assert validate_step(r, (0.0, 0.0, 0.0), goal, 0.05, 9)[2] == _goal(goal)
    for bad in [(1.0, math.nan), (1.0, 2.0, math.inf), (1.0,), (1.0, 2.0, 3.0, 4.0), (INF, 0.0)]:
        with pytest.raises(ValueError, match="goal"):
            validate_step(r, (0.0, 0.0, 0.0), bad, 0.05, 9)
