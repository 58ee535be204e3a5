"""pfoa.orca: ORCA half-planes by hand, the linear program's properties, the reciprocal rule."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pfoa.orca import (
    HalfPlane,
    OrcaParams,
    encounter_side,
    keep_lane,
    orca_half_plane,
    orca_velocity,
    solve,
)
from sim.fleet_demo import min_gap_m, simulate_discs

# τ = 1 s, ρ = ½, margin 0.15 m (not the default 0.10 m), band 0.1 m, range 3 m, turn ratio 1
P = OrcaParams(margin_m=0.15)

# ---------------------------------------------------------------------------- by hand


def test_leg_half_plane_by_hand() -> None:
    """p = (2, 0), v = (1, 0), R = 0.5, τ = 4: w = v − p/τ = (0.5, 0), w·p > 0 → a leg;
    det(p, w) = 0 → the right one.  ℓ = √3.75, d = −(2ℓ, −0.5)/4 = (−ℓ/2, ¼); v·d = −ℓ/2,
    u = (v·d)d − v = (ℓ²/4 − 1, −ℓ/8) = (−1/16, −ℓ/8); with v_self = (0.5, 0) and ρ = ½:
    q = (0.5 − 1/32, −ℓ/16)."""
    ell = math.sqrt(3.75)
    h = orca_half_plane(2.0, 0.0, 1.0, 0.0, 0.5, 4.0, 0.05, self_vx=0.5, self_vy=0.0)
    assert (h.dx, h.dy) == pytest.approx((-ell / 2, 0.25))
    assert (h.qx, h.qy) == pytest.approx((0.5 - 1 / 32, -ell / 16))
    assert h.violation(0.5, 0.0) > 0.0  # keeping on: not admissible
    assert h.violation(0.5, -0.2) < 0.0  # a sidestep to the right is


def test_cutoff_half_plane_by_hand() -> None:
    """p = (2, 0), v = (0.25, 0), R = 0.5, τ = 2: w = (−0.75, 0), w·p = −1.5 < 0 and
    (w·p)² = 2.25 > R²|w|² → the cut-off disc: u = (R/τ − |w|)·ŵ = (0.5, 0) — permissive (the
    contact is 6 s away); with v_self = (0.125, 0): q = (0.375, 0), d = (0, 1), x ≤ 0.375."""
    h = orca_half_plane(2.0, 0.0, 0.25, 0.0, 0.5, 2.0, 0.05, self_vx=0.125, self_vy=0.0)
    assert (h.qx, h.qy, h.dx, h.dy) == pytest.approx((0.375, 0.0, 0.0, 1.0))
    assert h.violation(0.375, 3.0) == pytest.approx(0.0)
    assert h.violation(0.4, 0.0) > 0.0 > h.violation(0.3, 0.0)


def test_overlap_half_plane_by_hand() -> None:
    """Overlapping (|p| = 0.3 < R = 0.5), at rest, dt = 0.1: w = −p/dt = (−3, 0),
    u = (R/dt − 3)·(−1, 0) = (−2, 0); ρ = ½: back off at 1 m/s or more (x ≤ −1)."""
    h = orca_half_plane(0.3, 0.0, 0.0, 0.0, 0.5, 1.0, 0.1)
    assert (h.qx, h.qy, h.dx, h.dy) == pytest.approx((-1.0, 0.0, 0.0, 1.0))


def test_face_to_face_both_step_right_by_hand() -> None:
    """Two robots (r = 0.2 m) at rest 1 m apart, each wanting 0.6 m/s at the other: R = 0.2 +
    0.2 + 0.15 = 0.55; keep right (+1) for both.  A's right of the line of centres ŝ = (0, −1);
    the turn adds 0.6·ŝ: v_pref = (0.6, −0.6).  Half-plane: w = −p/τ = (−1, 0), the cut-off of
    radius R/τ = 0.55: u = (|w| − R/τ, 0) = (0.45, 0), q = ½u = (0.225, 0), x ≤ 0.225.  Nearest
    to v_pref on x = 0.225 within 0.6 m/s: y = −√(0.36 − 0.225²).  B: the mirror image.  With
    the old margin 0.10 m (R = 0.5) the line was x ≤ 0.25: the margin moves it by ½·0.05/τ."""
    y = math.sqrt(0.36 - 0.225**2)
    a = orca_velocity(0.0, 0.0, 0.0, 0.0, 0.2, 0.6, 0.0, [(1.0, 0.0, 0.0, 0.0, 0.2)], P, 0.6, 0.05)
    b = orca_velocity(1.0, 0.0, 0.0, 0.0, 0.2, -0.6, 0.0, [(0.0, 0.0, 0.0, 0.0, 0.2)], P, 0.6, 0.05)
    assert a[:3] == pytest.approx((0.225, -y, True))
    assert b[:3] == pytest.approx((-0.225, y, True))
    assert a[3] == b[3] == (1,)
    old = OrcaParams(margin_m=0.10)
    peer = [(1.0, 0.0, 0.0, 0.0, 0.2)]
    c = orca_velocity(0.0, 0.0, 0.0, 0.0, 0.2, 0.6, 0.0, peer, old, 0.6, 0.05)
    assert c[:2] == pytest.approx((0.25, -math.sqrt(0.36 - 0.0625)))


def test_encounter_side_by_hand() -> None:
    """Head-on (det 0): keep right; passing 0.15 m left (> band): left; 0.6 m (> R): no
    encounter; receding: none; a committed side is kept while approaching."""
    assert encounter_side(2.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.5, 0.1) == 1
    w = (1.0, 0.15 / 2.0)  # w·p / |w| ≈ 2, det(p, w)/|w| ≈ 0.15
    assert encounter_side(2.0, 0.0, *w, 1.0, 0.0, 0.5, 0.1) == -1
    assert encounter_side(2.0, 0.0, 1.0, 0.35, 1.0, 0.0, 0.5, 0.1) == 0
    assert encounter_side(2.0, 0.0, -1.0, 0.0, -1.0, 0.0, 0.5, 0.1, committed=1) == 0
    assert encounter_side(2.0, 0.0, 1.0, 0.35, 1.0, 0.0, 0.5, 0.1, committed=-1) == -1


def test_a_robot_committed_left_yields_when_its_peer_steps_the_same_way_by_hand() -> None:
    """Peer at p = (2, 0): n̂ = (p̂_y, −p̂_x) = (0, −1) (the robot's right).  Committed left
    (−1), the robot steps along −n̂ = +y.  A peer moving (−0.6, 0.06) steps +y too: v_peer·n̂ =
    −0.06, −(−0.06) > 0.05: it kept right, the robot takes keep right (+1).  At 0.04 m/s across,
    or stepping −y (it took the left too), the robot keeps the left.  Committed right, the robot
    keeps it whatever the peer does; without a yield speed (the default ∞) nothing changes."""
    a = (2.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.5, 0.1)
    assert encounter_side(*a, committed=-1, peer_v=(-0.6, 0.06), yield_mps=0.05) == 1
    assert encounter_side(*a, committed=-1, peer_v=(-0.6, 0.04), yield_mps=0.05) == -1
    assert encounter_side(*a, committed=-1, peer_v=(-0.6, -0.3), yield_mps=0.05) == -1
    assert encounter_side(*a, committed=1, peer_v=(-0.6, -0.3), yield_mps=0.05) == 1
    assert encounter_side(*a, committed=-1, peer_v=(-0.6, 0.3)) == -1
    # the encounter over (neither w nor v approaches): no side, yielding or not
    gone = (2.0, 0.0, -1.0, 0.0, -1.0, 0.0, 0.5, 0.1)
    assert encounter_side(*gone, committed=-1, peer_v=(-0.6, 0.3), yield_mps=0.05) == 0


def test_two_robots_that_decided_differently_agree_on_keep_right() -> None:
    """A at the origin committed left, B at (2, 0) committed right; both step +y (A to its
    left, B to its right), as each one's velocity layer asks.  A sees B step its way: it takes
    keep right; B keeps right.  After that both sidesteps are opposite (A −y, B +y)."""
    va, vb = (0.5, 0.2), (-0.5, 0.2)
    rv = (va[0] - vb[0], va[1] - vb[1])
    kw = {"yield_mps": 0.05}
    side_a = encounter_side(2.0, 0.0, *rv, *rv, 0.5, 0.1, committed=-1, peer_v=vb, **kw)
    neg = (-rv[0], -rv[1])
    side_b = encounter_side(-2.0, 0.0, *neg, *neg, 0.5, 0.1, committed=1, peer_v=va, **kw)
    assert side_a == side_b == 1


def test_keep_lane_by_hand() -> None:
    """Peer at (1, 0), keep right: ŝ = (0, −1); (0.5, 0.3) loses its +y part, (0.5, −0.3)
    keeps everything; no side: unchanged."""
    assert keep_lane(1.0, 0.0, 1, 0.5, 0.3) == pytest.approx((0.5, 0.0))
    assert keep_lane(1.0, 0.0, 1, 0.5, -0.3) == (0.5, -0.3)
    assert keep_lane(1.0, 0.0, 0, 0.5, 0.3) == (0.5, 0.3)


def test_near_its_goal_the_robot_keeps_no_side_by_hand() -> None:
    """A peer stands at (−0.6, 0); the robot, at rest at the origin, wants (−0.1, −0.5) (its
    goal to the south) and is committed to keep right of it (+1).  R = 0.2 + 0.2 + 0.1 =
    0.5 m; w = v_pref = (−0.1, −0.5) still approaches the peer (w·p = 0.06 > 0), so the
    encounter lasts although w passes it on the left by det(p, w)/|w| = 0.3/0.51 = 0.59 m > R.
    The peer's half-plane: w′ = v − p/τ = (0.6, 0), on the cut-off side (w′·p = −0.36,
    0.36² > R²|w′|² = 0.09): n̂ = (1, 0), u = (R/τ − |w′|)n̂ = (−0.1, 0), admissible
    v_x ≥ ½u_x = −0.05.

    Far from its goal (1 m): blocked = 1 (at rest), the lane drops the part toward the left
    of the line of centres (ŝ = (0, 1), v_pref·ŝ = −0.5: v_pref → (−0.1, 0)), the turn adds
    |v_pref|·ŝ = 0.5099·(0, 1), and the program moves v_x onto the half-plane's line:
    (−0.05, 0.5099), away from the goal.  Within ``goal_zone_m`` (0.6 m; here 0.3 m) the side
    is given up (w clears the peer by 0.59 m ≥ R on the side not committed): v_pref is only
    projected onto the line, (−0.05, −0.5), toward the goal."""
    peer = [(-0.6, 0.0, 0.0, 0.0, 0.2)]
    q = OrcaParams()
    assert q.goal_zone_m == 0.6
    args = (0.0, 0.0, 0.0, 0.0, 0.2, -0.1, -0.5, peer, q, 0.6, 0.05, [1])
    vx, vy, ok, sides = orca_velocity(*args, goal_dist_m=1.0)
    assert (vx, vy) == pytest.approx((-0.05, math.hypot(0.1, 0.5)))
    assert ok and sides == (1,)
    vx, vy, ok, sides = orca_velocity(*args, goal_dist_m=0.3)
    assert (vx, vy) == pytest.approx((-0.05, -0.5))
    assert ok and sides == (0,)
    # the zone is open: at exactly goal_zone_m from the goal the side is still kept
    assert orca_velocity(*args, goal_dist_m=0.6)[3] == (1,)
    # a head-on peer near the goal (w through it): the side stays
    head_on = orca_velocity(0.0, 0.0, 0.0, 0.0, 0.2, 0.5, 0.0, [(1.0, 0.0, -0.5, 0.0, 0.2)], q,
                            0.6, 0.05, [1], goal_dist_m=0.3)  # fmt: skip
    assert head_on[3] == (1,)
    # the zone at 0: sides kept everywhere (the earlier behaviour)
    off = dataclasses.replace(q, goal_zone_m=0.0)
    got = orca_velocity(*args[:8], off, *args[9:], goal_dist_m=0.3)
    assert got[:2] == pytest.approx((-0.05, math.hypot(0.1, 0.5))) and got[3] == (1,)


def test_no_peer_in_range_caps_the_speed() -> None:
    far = [(10.0, 0.0, 0.0, 0.0, 0.2)]
    assert orca_velocity(0.0, 0.0, 0.0, 0.0, 0.2, 0.3, 0.4, far, P, 0.6, 0.05) == (
        0.3,
        0.4,
        True,
        (0,),
    )
    got = orca_velocity(0.0, 0.0, 0.0, 0.0, 0.2, 1.2, 0.0, [], P, 0.6, 0.05)
    assert got == (0.6, 0.0, True, ())


def test_params_validated() -> None:
    with pytest.raises(ValueError, match="horizon_s"):
        OrcaParams(horizon_s=0.0)
    with pytest.raises(ValueError, match="responsibility"):
        OrcaParams(responsibility=0.0)
    with pytest.raises(ValueError, match="keep_right"):
        OrcaParams(keep_right=1)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------- properties

unit = st.floats(-1.0, 1.0, allow_nan=False)
angle = st.floats(0.0, 2.0 * math.pi, allow_nan=False)


@st.composite
def feasible_lines(draw: st.DrawFn) -> tuple[list[HalfPlane], tuple[float, float]]:
    """1–6 half-planes that all admit a point v0 inside the 0.6 m/s disc."""
    v0 = (draw(st.floats(-0.3, 0.3)), draw(st.floats(-0.3, 0.3)))
    lines = []
    for _ in range(draw(st.integers(1, 6))):
        a = draw(angle)
        slack = draw(st.floats(0.0, 0.3))
        dx, dy = math.cos(a), math.sin(a)
        lines.append(HalfPlane(v0[0] + dy * slack, v0[1] - dx * slack, dx, dy))
    return lines, v0


@settings(max_examples=200, deadline=None)
@given(feasible_lines(), unit, unit)
def test_lp_meets_every_half_plane_when_feasible(
    case: tuple[list[HalfPlane], tuple[float, float]], px: float, py: float
) -> None:
    """When the half-planes and the speed disc meet, the answer is in all of them, and no
    sampled admissible velocity is nearer to the preferred one."""
    lines, _ = case
    vx, vy, ok = solve(lines, px, py, 0.6)
    assert ok
    assert max(h.violation(vx, vy) for h in lines) <= 1e-9
    assert math.hypot(vx, vy) <= 0.6 + 1e-9
    g = np.linspace(-0.6, 0.6, 61)
    xx, yy = np.meshgrid(g, g)
    adm = xx**2 + yy**2 <= 0.36
    for h in lines:
        adm &= h.dx * (h.qy - yy) - h.dy * (h.qx - xx) <= 0.0
    if adm.any():
        best = float(np.hypot(xx - px, yy - py)[adm].min())
        assert math.hypot(vx - px, vy - py) <= best + 1e-9


@settings(max_examples=100, deadline=None)
@given(feasible_lines())
def test_lp_keeps_an_admissible_preference(
    case: tuple[list[HalfPlane], tuple[float, float]],
) -> None:
    lines, v0 = case
    vx, vy, ok = solve(lines, *v0, 0.6)
    assert ok and (vx, vy) == pytest.approx(v0)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(angle, st.floats(0.7, 2.0)), min_size=2, max_size=6), unit, unit)
def test_lp_infeasible_stays_in_the_speed_disc(
    raw: list[tuple[float, float]], px: float, py: float
) -> None:
    """Half-planes that demand more than 0.6 m/s in opposite ways cannot all be met: the answer
    says so and stays within the speed."""
    lines = []
    for a, far in raw:
        dx, dy = math.cos(a), math.sin(a)
        lines.append(HalfPlane(-dy * far, dx * far, dx, dy))  # |v| ≥ far along the left normal
    lines.append(HalfPlane(-lines[0].qx, -lines[0].qy, -lines[0].dx, -lines[0].dy))
    vx, vy, ok = solve(lines, px, py, 0.6)
    assert not ok
    assert math.hypot(vx, vy) <= 0.6 + 1e-9


coord = st.floats(-3.0, 3.0, allow_nan=False)
speed = st.floats(-0.6, 0.6, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(coord, coord, speed, speed, speed, speed, speed, speed)
def test_half_planes_are_reciprocal(
    px: float, py: float, vax: float, vay: float, vbx: float, vby: float, wx: float, wy: float
) -> None:
    """For B the geometry turns half a turn: q_B − v_B = −(q_A − v_A), d_B = −d_A; and both
    decide the same side (p, the wanted and the current relative velocity all change sign)."""
    assume(math.hypot(px, py) > 1e-3)
    a = orca_half_plane(px, py, vax - vbx, vay - vby, 0.5, 1.0, 0.05, self_vx=vax, self_vy=vay)
    b = orca_half_plane(-px, -py, vbx - vax, vby - vay, 0.5, 1.0, 0.05, self_vx=vbx, self_vy=vby)
    assume(abs(px * (vay - vby) - py * (vax - vbx)) > 1e-9)  # off the legs' tie
    assert (b.qx - vbx, b.qy - vby) == pytest.approx((-(a.qx - vax), -(a.qy - vay)), abs=1e-9)
    assert (b.dx, b.dy) == pytest.approx((-a.dx, -a.dy), abs=1e-9)
    rv = (vax - vbx, vay - vby)
    side_a = encounter_side(px, py, wx, wy, *rv, 0.5, 0.1)
    side_b = encounter_side(-px, -py, -wx, -wy, -rv[0], -rv[1], 0.5, 0.1)
    assert side_a == side_b


@settings(max_examples=25, deadline=None)
@given(angle, st.floats(1.2, 2.5), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
def test_two_discs_never_touch(a: float, half: float, ox: float, oy: float) -> None:
    """Two discs crossing (starts and goals on a circle, offset): the velocities the layer
    picks keep them apart (surface gap ≥ 0) and both arrive."""
    c, s = math.cos(a), math.sin(a)
    starts = ((ox - half * c, oy - half * s), (ox + half * c, oy + half * s))
    goals = (starts[1], starts[0])
    traj = simulate_discs(starts, goals, P, duration_s=25.0)
    assert min_gap_m(traj) >= 0.0
    assert np.hypot(*(traj[-1] - np.asarray(goals)).T).max() <= 0.06


def test_plain_orca_is_the_rule_off() -> None:
    """keep_right off: no side is ever committed."""
    off = dataclasses.replace(P, keep_right=False)
    got = orca_velocity(
        0.0, 0.0, 0.0, 0.0, 0.2, 0.6, 0.0, [(1.0, 0.0, 0.0, 0.0, 0.2)], off, 0.6, 0.05
    )
    assert got[3] == (0,)
    assert got[:2] == pytest.approx((0.225, 0.0))  # the cut-off: brake only (R = 0.55)


def test_a_peer_moving_alongside_is_passed_in_front_by_hand() -> None:
    """The 12-swap's slowest robot, traced on one step: the peer at p = (0.51, 0) moves at
    (−0.2, −0.46) m/s beside the robot (at (−0.25, −0.49): v = (−0.05, −0.03)); the robot
    wants w = (0.03, −0.03) relative to it — across the peer's path.  w·p = 0.0153 > 0, and
    w passes the centre by det(p, w)/|w| = −0.0153/0.0424 = −0.36 m, |−0.36| < R = 0.5 m and
    not more than the band on the left: keep right (+1), committed or new.  Its turn
    ŝ = (p̂_y, −p̂_x) = (0, −1) points along the peer's motion (ŝ·v_peer = 0.46 > 0): the rule
    sends the robot round the *front* of a peer moving alongside, never behind it (passing
    behind it, tried as a tie-break, measured worse: docs/experiments/
    orca-pass-behind-alongside.md)."""
    args = (0.51, 0.0, 0.03, -0.03, -0.05, -0.03, 0.5, 0.1)
    peer_v = (-0.2, -0.46)
    assert encounter_side(*args, 0, peer_v, 0.05) == 1
    assert encounter_side(*args, 1, peer_v, 0.05) == 1


_peer_disc = st.tuples(
    st.floats(-4.0, 4.0),
    st.floats(-4.0, 4.0),
    st.floats(-0.6, 0.6),
    st.floats(-0.6, 0.6),
    st.sampled_from([0.1, 0.2, 0.35]),
)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(_peer_disc, max_size=21),
    st.tuples(
        st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)
    ),
    st.lists(st.sampled_from([-1, 0, 1]), min_size=21, max_size=21),
    st.sampled_from([0.2, 1.0, math.inf]),
)
def test_orca_velocity_with_the_callers_gaps_equals_it_without(
    discs: list[tuple[float, float, float, float, float]],
    v: tuple[float, float, float, float],
    committed: list[int],
    goal_dist_m: float,
) -> None:
    """The range test read from ``gaps`` (each peer's |p| − (R + r + margin), worked out as the
    peer stage does) gives the same velocity, feasibility and sides, to the bit, as the test
    worked out inside; peers inside, across and beyond the 3 m range."""
    x, y, rad = 0.3, -0.2, 0.2
    gaps = [math.hypot(qx - x, qy - y) - (rad + qr + P.margin_m) for qx, qy, _, _, qr in discs]
    args = (x, y, v[0], v[1], rad, v[2], v[3], discs, P, 0.5, 0.05, committed[: len(discs)])
    kw = {"obstacles": [(1.0, 0.0, 0.3)], "movers": [(1.0, 1.0, -0.3, 0.0, 0.2)]}
    want = orca_velocity(*args, **kw, goal_dist_m=goal_dist_m)  # type: ignore[arg-type]
    got = orca_velocity(*args, **kw, goal_dist_m=goal_dist_m, gaps=gaps)  # type: ignore[arg-type]
    assert got == want
    assert [math.copysign(1.0, a) for a in got[:2]] == [math.copysign(1.0, a) for a in want[:2]]
