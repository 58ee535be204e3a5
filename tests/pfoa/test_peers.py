"""pfoa.peers: two discs by hand, and properties of the prediction, the forces and the rule."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import pfoa
from pfoa.peers import (
    Peer,
    PeerParams,
    body_cells,
    closest_approach,
    explained_points,
    passing_side,
    peer_force,
    peer_from_estimate,
    peers_force,
    planner_peer_params,
    position_sigma_m,
    time_to_collision,
    ttc_force,
    usable,
)

P = PeerParams()  # horizon 3 s, margin 0.1 m, k = 1, τ₀ = 0.25 s, side gain 0.5, band 0.1 m


def test_exported_from_pfoa() -> None:
    assert pfoa.Peer is Peer and pfoa.PeerParams is PeerParams
    assert Peer(1.0, 2.0, 0.0, 0.0, 0.2, 0.0) == Peer(1.0, 2.0, 0.0, 0.0, 0.2, 0.0, "")


# ---------------------------------------------------------------------------- by hand


def test_head_on_pair_by_hand() -> None:
    """Robot at (0, 0) moving +x at 1 m/s, peer at (3, 0) moving −x at 1 m/s, radii 0.2 m,
    margin 0.1 m: R = 0.5 m, p = (3, 0), v = (−2, 0).  a = 4, b = −6, c = 9 − 0.25 = 8.75,
    b² − ac = 1, τ = (6 − 1)/4 = 1.25 s (3 − 2·1.25 = 0.5 ✓).  |F| = (3 − 1.25)/(1.25 + 0.25)
    = 7/6, pointing from the peer's contact position to the robot: −x.  Closest approach at
    t* = 1.5 s with m = 0: symmetric, so both keep right — the robot (moving +x) to −y, with
    0.5·7/6 = 7/12."""
    assert time_to_collision(3.0, 0.0, -2.0, 0.0, 0.5, 3.0) == pytest.approx(1.25)
    assert closest_approach(3.0, 0.0, -2.0, 0.0, 3.0) == pytest.approx((1.5, 0.0))
    peer = Peer(3.0, 0.0, -1.0, 0.0, 0.2, 0.0, "y1")
    fx, fy = ttc_force(0.0, 0.0, 1.0, 0.0, 0.2, peer, P)
    assert (fx, fy) == pytest.approx((-7 / 6, 0.0))
    assert passing_side(0.0, 0.0, 1.0, 0.0, peer, P) == 1
    assert peer_force(0.0, 0.0, 1.0, 0.0, 0.2, peer, P) == pytest.approx((-7 / 6, -7 / 12))
    # the peer's view: it moves −x, its right is +y
    me = Peer(0.0, 0.0, 1.0, 0.0, 0.2, 0.0, "b1")
    assert peer_force(3.0, 0.0, -1.0, 0.0, 0.2, me, P) == pytest.approx((7 / 6, 7 / 12))


def test_offset_pair_by_hand() -> None:
    """Peer at (3, 0.3): c = 9.09 − 0.25 = 8.84, b² − ac = 36 − 35.36 = 0.64, τ = (6 − 0.8)/4
    = 1.3 s; then p + vτ = (0.4, 0.3), |·| = 0.5 ✓, F̂ = (−0.8, −0.6), |F| = 1.7/1.55.  At
    t* = 1.5 s the robot is 0.3 m to the peer's −y: m⊥ = +0.3 along the robot's right (−y), so
    it keeps right, where the geometry already sends it."""
    peer = Peer(3.0, 0.3, -1.0, 0.0, 0.2, 0.0)
    assert time_to_collision(3.0, 0.3, -2.0, 0.0, 0.5, 3.0) == pytest.approx(1.3)
    mag = 1.7 / 1.55
    assert ttc_force(0.0, 0.0, 1.0, 0.0, 0.2, peer, P) == pytest.approx((-0.8 * mag, -0.6 * mag))
    assert passing_side(0.0, 0.0, 1.0, 0.0, peer, P) == 1
    total = peer_force(0.0, 0.0, 1.0, 0.0, 0.2, peer, P)
    assert total == pytest.approx((-0.8 * mag, -0.6 * mag - 0.5 * mag))


def test_passing_left_is_kept_when_clearly_left() -> None:
    """Peer at (3, −0.3): the robot passes 0.3 m on the peer's left (m⊥ = −0.3 < −0.1):
    side −1, and the push goes to the robot's left (+y)."""
    peer = Peer(3.0, -0.3, -1.0, 0.0, 0.2, 0.0)
    assert passing_side(0.0, 0.0, 1.0, 0.0, peer, P) == -1
    fx, fy = peer_force(0.0, 0.0, 1.0, 0.0, 0.2, peer, P)
    assert fx < 0.0 and fy > 0.0
    # within the band (0.05 m left): keep right after all
    near = Peer(3.0, -0.05, -1.0, 0.0, 0.2, 0.0)
    assert passing_side(0.0, 0.0, 1.0, 0.0, near, P) == 1


def test_no_force_when_parting_or_beyond_horizon() -> None:
    behind = Peer(-3.0, 0.0, -1.0, 0.0, 0.2, 0.0)  # moving away
    assert peer_force(0.0, 0.0, 1.0, 0.0, 0.2, behind, P) == (0.0, 0.0)
    far = Peer(10.0, 0.0, -1.0, 0.0, 0.2, 0.0)  # contact at (10 − 0.5)/2 = 4.75 s > 3 s
    assert time_to_collision(10.0, 0.0, -2.0, 0.0, 0.5, 3.0) == math.inf
    assert peer_force(0.0, 0.0, 1.0, 0.0, 0.2, far, P) == (0.0, 0.0)
    wide = Peer(3.0, 1.0, -1.0, 0.0, 0.2, 0.0)  # misses by 1 m > 0.5 m
    assert peer_force(0.0, 0.0, 1.0, 0.0, 0.2, wide, P) == (0.0, 0.0)


def test_overlapping_now_pushes_straight_apart() -> None:
    """Within R already (τ = 0): |F| = k·T/τ₀ = 12, along −p; coincident centres by id."""
    peer = Peer(0.3, 0.4, 0.0, 0.0, 0.2, 0.0)  # |p| = 0.5 ≤ R = 0.5
    assert ttc_force(0.0, 0.0, 0.0, 0.0, 0.2, peer, P) == pytest.approx((-0.6 * 12, -0.8 * 12))
    same = Peer(0.0, 0.0, 0.0, 0.0, 0.2, 0.0, "b2")
    assert ttc_force(0.0, 0.0, 0.0, 0.0, 0.2, same, P, "b1") == pytest.approx((12.0, 0.0))
    me = Peer(0.0, 0.0, 0.0, 0.0, 0.2, 0.0, "b1")
    assert ttc_force(0.0, 0.0, 0.0, 0.0, 0.2, me, P, "b2") == pytest.approx((-12.0, 0.0))


def test_age_extrapolates_and_stale_is_ignored() -> None:
    """A 0.2 s old pose of a peer at (3.2, 0) moving −x at 1 m/s is at (3.0, 0) now: the
    head-on numbers; older than max_age_s (0.5 s): no force at all."""
    aged = Peer(3.2, 0.0, -1.0, 0.0, 0.2, 0.2)
    assert (aged.x_now_m, aged.y_now_m) == pytest.approx((3.0, 0.0))
    assert ttc_force(0.0, 0.0, 1.0, 0.0, 0.2, aged, P) == pytest.approx((-7 / 6, 0.0))
    stale = Peer(3.0, 0.0, -1.0, 0.0, 0.2, 0.6)
    assert not usable(stale, P)
    assert peer_force(0.0, 0.0, 1.0, 0.0, 0.2, stale, P) == (0.0, 0.0)
    assert not usable(Peer(math.nan, 0.0, 0.0, 0.0, 0.2, 0.0), P)


def test_sigma_and_peer_from_estimate() -> None:
    """cov diag(0.04, 0.01, ·) → σ = 0.2 m; with off-diagonal 0.012 on diag(0.025, 0.025): the
    eigenvalues are 0.025 ± 0.012, σ = √0.037."""
    assert position_sigma_m([0.04, 0, 0, 0, 0.01, 0, 0, 0, 1.0]) == pytest.approx(0.2)
    cov = [0.025, 0.012, 0, 0.012, 0.025, 0, 0, 0, 0]
    assert position_sigma_m(cov) == pytest.approx(math.sqrt(0.037))
    ok = [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.0]
    p = peer_from_estimate(1.0, 2.0, 0.5, 0.0, ok, 10.0, 10.25, 0.2, P, "b3")
    assert p == Peer(1.0, 2.0, 0.5, 0.0, 0.2, 0.25, "b3")
    assert peer_from_estimate(1.0, 2.0, 0.5, 0.0, ok, 10.0, 10.6, 0.2, P) is None  # stale
    ahead = peer_from_estimate(1.0, 2.0, 0.5, 0.0, ok, 10.1, 10.0, 0.2, P)  # overtook ours
    assert ahead is not None and ahead.age_s == 0.0
    assert peer_from_estimate(1.0, 2.0, 0.5, 0.0, ok, 10.6, 10.0, 0.2, P) is None  # clock off
    vague = [0.09, 0, 0, 0, 0.01, 0, 0, 0, 0.0]  # σ = 0.3 m > 0.25 m
    assert peer_from_estimate(1.0, 2.0, 0.5, 0.0, vague, 10.0, 10.0, 0.2, P) is None
    bad = [math.nan] * 9
    assert peer_from_estimate(1.0, 2.0, 0.5, 0.0, bad, 10.0, 10.0, 0.2, P) is None


def test_explained_points_and_body_cells_by_hand() -> None:
    """A peer at (0.25, 0.25), r = 0.2 m, margin 0.1 m: the disc of radius 0.3 m.  Hits at
    0.29 m and 0.31 m from it; cells of 0.1 m: the disc spans cells −1..5 on each axis, and
    the corner cell (−1, −1) (nearest point (0, 0), 0.354 m away) is out, (−1, 2) (nearest
    point (0, 0.25), 0.25 m) is in."""
    peer = Peer(0.25, 0.25, 0.0, 0.0, 0.2, 0.0)
    px = np.array([0.25 + 0.29, 0.25 + 0.31, 0.25])
    py = np.array([0.25, 0.25, 0.25 - 0.29])
    assert explained_points(px, py, [peer], P).tolist() == [True, False, True]
    stale = Peer(0.25, 0.25, 0.0, 0.0, 0.2, 1.0)
    assert not explained_points(px, py, [stale], P).any()
    ii, jj = body_cells(peer, 0.1, 0.1)
    cells = set(zip(ii.tolist(), jj.tolist(), strict=True))
    assert (-1, 2) in cells and (2, 2) in cells and (5, 2) in cells
    assert (-1, -1) not in cells and (5, 5) not in cells and (6, 2) not in cells
    assert min(ii) == -1 and max(ii) == 5


# ---------------------------------------------------------------------------- properties

coord = st.floats(-5.0, 5.0, allow_nan=False)
speed = st.floats(-1.5, 1.5, allow_nan=False)
radius = st.floats(0.05, 0.4, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(coord, coord, speed, speed, coord, coord, speed, speed, radius, radius)
def test_reciprocal(
    x1: float,
    y1: float,
    vx1: float,
    vy1: float,
    x2: float,
    y2: float,
    vx2: float,
    vy2: float,
    r1: float,
    r2: float,
) -> None:
    """What one robot does about the other is the mirror of what the other does: F₁₂ = −F₂₁
    (the TTC term and the keep-right term; both pick the same side)."""
    assume(math.hypot(x2 - x1, y2 - y1) > 1e-6)
    a = Peer(x1, y1, vx1, vy1, r1, 0.0, "a")
    b = Peer(x2, y2, vx2, vy2, r2, 0.0, "b")
    f12 = peer_force(x1, y1, vx1, vy1, r1, b, P, "a")
    f21 = peer_force(x2, y2, vx2, vy2, r2, a, P, "b")
    assert f12 == pytest.approx((-f21[0], -f21[1]), abs=1e-9)
    assert passing_side(x1, y1, vx1, vy1, b, P) == passing_side(x2, y2, vx2, vy2, a, P)


@settings(max_examples=200, deadline=None)
@given(coord, coord, speed, speed, st.floats(0.1, 1.0))
def test_ttc_is_the_first_touch(px: float, py: float, vx: float, vy: float, rr: float) -> None:
    """At τ the discs are R apart, never closer before; with no τ they stay > R over the
    horizon; the closest approach is no farther than any sampled instant."""
    tau = time_to_collision(px, py, vx, vy, rr, 3.0)
    ts = np.linspace(0.0, 3.0, 301)
    d = np.hypot(px + vx * ts, py + vy * ts)
    t_star, d_star = closest_approach(px, py, vx, vy, 3.0)
    assert 0.0 <= t_star <= 3.0
    assert d_star <= d.min() + 1e-9
    if math.isinf(tau):
        assert d.min() > rr - 1e-9
    elif tau == 0.0:
        assert math.hypot(px, py) <= rr
    else:
        assert math.hypot(px + vx * tau, py + vy * tau) == pytest.approx(rr, abs=1e-6)
        assert (d[ts < tau - 1e-6] >= rr - 1e-9).all()


@settings(max_examples=150, deadline=None)
@given(coord, coord, speed, speed, coord, coord, speed, speed, st.floats(-math.pi, math.pi))
def test_rotation_equivariant(
    x1: float,
    y1: float,
    vx1: float,
    vy1: float,
    x2: float,
    y2: float,
    vx2: float,
    vy2: float,
    th: float,
) -> None:
    """Rotating the scene rotates the force (the rule is 'right', not a field direction)."""
    c, s = math.cos(th), math.sin(th)

    def rot(x: float, y: float) -> tuple[float, float]:
        return c * x - s * y, s * x + c * y

    assume(math.hypot(x2 - x1, y2 - y1) > 1e-6)  # coincident centres part along ±x by id
    peer = Peer(x2, y2, vx2, vy2, 0.2, 0.0)
    f = peer_force(x1, y1, vx1, vy1, 0.2, peer, P)
    # keep away from the side rule's threshold, where a rounding may flip the side
    px, py, vx, vy = x2 - x1, y2 - y1, vx2 - vx1, vy2 - vy1
    sp = math.hypot(vx, vy)
    if sp > 1e-6:
        t, _ = closest_approach(px, py, vx, vy, P.horizon_s)
        m_perp = (-(px + vx * t) * -vy - (py + vy * t) * vx) / sp
        assume(abs(m_perp + P.symmetry_band_m) > 1e-6)
    rp = Peer(*rot(x2, y2), *rot(vx2, vy2), 0.2, 0.0)
    g = peer_force(*rot(x1, y1), *rot(vx1, vy1), 0.2, rp, P)
    assert g == pytest.approx(rot(*f), abs=1e-7)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(coord, coord, speed, speed), max_size=5), coord, coord)
def test_sum_and_points_in_cells(
    peers_raw: list[tuple[float, float, float, float]], hx: float, hy: float
) -> None:
    """peers_force is the sum of peer_force; an explained point lies in one of body_cells."""
    peers = [Peer(x, y, vx, vy, 0.2, 0.0) for x, y, vx, vy in peers_raw]
    total = peers_force(0.0, 0.0, 0.5, 0.0, 0.2, peers, P)
    parts = [peer_force(0.0, 0.0, 0.5, 0.0, 0.2, p, P) for p in peers]
    assert total == pytest.approx((sum(f[0] for f in parts), sum(f[1] for f in parts)))
    hit = explained_points(np.array([hx]), np.array([hy]), peers, P)[0]
    cell = (math.floor(hx / 0.1), math.floor(hy / 0.1))
    in_cells = any(
        cell in set(zip(*(a.tolist() for a in body_cells(p, 0.1, P.mask_margin_m)), strict=True))
        for p in peers
    )
    if hit:
        assert in_cells


def test_planner_peer_params_only_when_enabled() -> None:
    class _Takes:
        def __init__(self, params: PeerParams) -> None:
            self.peer_params = params

    assert planner_peer_params(_Takes(PeerParams())) == PeerParams()
    assert planner_peer_params(_Takes(PeerParams(enabled=False))) is None
    assert planner_peer_params(object()) is None  # an IR-only planner


def test_params_validated() -> None:
    with pytest.raises(ValueError, match="horizon_s"):
        PeerParams(horizon_s=0.0)
    with pytest.raises(ValueError, match="side_gain"):
        PeerParams(side_gain=-1.0)
