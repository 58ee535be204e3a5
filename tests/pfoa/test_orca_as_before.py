"""pfoa.orca's velocity layer against the form it had before its loop was written out.

The layer's loop reads its parameters once, calls :func:`pfoa.orca.encounter_side` without
packed tuples, builds the half-planes by positional calls, writes :func:`pfoa.orca.keep_lane`,
the passing test and the LP's violation test out, and may read the range test from the
caller's ``gaps``.  Python floats are IEEE doubles without fused multiply-add: the same
operations in the same order give the same bits for every input.  The form before is kept
here as the reference (``_orca_velocity_as_before``: the loop, the keep-right rule with
:func:`keep_lane` and the passing test as calls, the half-planes by keyword calls of
:func:`pfoa.orca.orca_half_plane`, the LP with :meth:`HalfPlane.violation`); the two are fed
what the soccer replay does not hold — peers at zero distance, overlapping, exactly at the
range limit, at rest relative to the robot, signed zeros, non-finite values, no peers, the goal
zone, a tie at the symmetry band, and parameters other than the defaults — and must agree to
the bit (velocity, feasibility, sides), or raise alike.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa.orca import (
    _EPS,
    HalfPlane,
    OrcaParams,
    _det,
    _lane_kept,
    _on_line,
    encounter_side,
    keep_lane,
    obstacle_half_plane,
    orca_half_plane,
    orca_velocity,
)

# ------------------------------------------------------------------ the form before


def _program2_as_before(
    lines: Sequence[HalfPlane], radius: float, ox: float, oy: float, direction: bool
) -> tuple[float, float, int]:
    if direction:
        vx, vy = ox * radius, oy * radius
    else:
        n = math.hypot(ox, oy)
        vx, vy = (ox * radius / n, oy * radius / n) if n > radius else (ox, oy)
    for k, ln in enumerate(lines):
        if ln.violation(vx, vy) > 0.0:
            got = _on_line(lines, k, radius, ox, oy, direction)
            if got is None:
                return vx, vy, k
            vx, vy = got
    return vx, vy, len(lines)


def _program3_as_before(
    lines: Sequence[HalfPlane], hard: int, start: int, radius: float, vx: float, vy: float
) -> tuple[float, float]:
    worst = 0.0
    for k in range(max(start, hard), len(lines)):
        ln = lines[k]
        if ln.violation(vx, vy) <= worst:
            continue
        proj: list[HalfPlane] = list(lines[:hard])
        for j in range(hard, k):
            o = lines[j]
            den = _det(ln.dx, ln.dy, o.dx, o.dy)
            if abs(den) <= _EPS:
                if ln.dx * o.dx + ln.dy * o.dy > 0.0:
                    continue
                qx, qy = 0.5 * (ln.qx + o.qx), 0.5 * (ln.qy + o.qy)
            else:
                t = _det(o.dx, o.dy, ln.qx - o.qx, ln.qy - o.qy) / den
                qx, qy = ln.qx + t * ln.dx, ln.qy + t * ln.dy
            bx, by = o.dx - ln.dx, o.dy - ln.dy
            bn = math.hypot(bx, by)
            proj.append(HalfPlane(qx, qy, bx / bn, by / bn))
        nx, ny, failed = _program2_as_before(proj, radius, -ln.dy, ln.dx, True)
        if failed == len(proj):
            vx, vy = nx, ny
        worst = ln.violation(vx, vy)
    return vx, vy


def _solve_as_before(
    lines: Sequence[HalfPlane], pref_vx: float, pref_vy: float, max_speed_mps: float, hard: int
) -> tuple[float, float, bool]:
    vx, vy, failed = _program2_as_before(lines, max_speed_mps, pref_vx, pref_vy, False)
    ok = failed == len(lines)
    if not ok:
        vx, vy = _program3_as_before(lines, hard, failed, max_speed_mps, vx, vy)
    n = math.hypot(vx, vy)
    if n > max_speed_mps:
        vx, vy = vx * max_speed_mps / n, vy * max_speed_mps / n
    return vx, vy, ok


def _passing_as_before(
    px: float, py: float, vx: float, vy: float, side: int, contact_m: float
) -> bool:
    vv = math.hypot(vx, vy)
    if side == 0:
        return False
    return vv <= _EPS or -side * _det(px, py, vx, vy) / vv < contact_m


def _shape_preference_as_before(
    vx_mps: float,
    vy_mps: float,
    pref_vx: float,
    pref_vy: float,
    near: list[tuple[float, float, float, float, float, int]],
    params: OrcaParams,
    lane: bool,
) -> tuple[float, float]:
    speed = math.hypot(pref_vx, pref_vy)
    blocked = 1.0 - math.hypot(vx_mps, vy_mps) / speed if speed > _EPS else 0.0
    bx = by = 0.0
    for px, py, rvx, rvy, contact, side in near:
        if side == 0:
            continue
        n = math.hypot(px, py)
        qvx, qvy = vx_mps - rvx, vy_mps - rvy
        coming = -(qvx * px + qvy * py) / (n * speed) if speed > _EPS else 0.0
        weight = min(max(coming, blocked, 0.0), 1.0)
        if lane and (coming > 0.0 or blocked > 0.5):
            pref_vx, pref_vy = keep_lane(px, py, side, pref_vx, pref_vy)
        if _passing_as_before(px, py, rvx, rvy, side, contact):
            bx, by = bx + weight * side * py / n, by - weight * side * px / n
    bn = math.hypot(bx, by)
    if bn > _EPS:
        gain = params.turn_ratio * speed / max(bn, 1.0)
        pref_vx, pref_vy = pref_vx + gain * bx, pref_vy + gain * by
    return pref_vx, pref_vy


def _orca_velocity_as_before(
    x_m: float,
    y_m: float,
    vx_mps: float,
    vy_mps: float,
    radius_m: float,
    pref_vx: float,
    pref_vy: float,
    peers: Sequence[tuple[float, float, float, float, float]],
    params: OrcaParams,
    max_speed_mps: float,
    dt_s: float,
    sides: Sequence[int] | None,
    obstacles: Sequence[tuple[float, float, float]],
    movers: Sequence[tuple[float, float, float, float, float]],
    mover_layer: tuple[float, float, float],
    goal_dist_m: float,
) -> tuple[float, float, bool, tuple[int, ...]]:
    near: list[tuple[float, float, float, float, float, int]] = []
    out_sides: list[int] = []
    release = params.goal_zone_m > goal_dist_m
    for k, (qx, qy, qvx, qvy, qr) in enumerate(peers):
        px, py = qx - x_m, qy - y_m
        contact = radius_m + qr + params.margin_m
        if math.hypot(px, py) - contact > params.range_m:
            out_sides.append(0)
            continue
        rvx, rvy = vx_mps - qvx, vy_mps - qvy
        side = 0
        if params.keep_right:
            known = sides[k] if sides is not None else 0
            w = (pref_vx - qvx, pref_vy - qvy)
            band = params.symmetry_band_m
            yield_at = ((qvx, qvy), params.yield_mps)
            side = encounter_side(px, py, *w, rvx, rvy, contact, band, known, *yield_at, release)
        out_sides.append(side)
        near.append((px, py, rvx, rvy, contact, side))
    pref_vx, pref_vy = _shape_preference_as_before(
        vx_mps, vy_mps, pref_vx, pref_vy, near, params, _lane_kept(params, obstacles)
    )
    rho, m_margin, m_tau = mover_layer
    moving = []
    for qx, qy, qvx, qvy, qr in movers:
        px, py = qx - x_m, qy - y_m
        contact = radius_m + qr + m_margin
        if math.hypot(px, py) - contact > params.range_m:
            continue
        moving.append(
            orca_half_plane(
                px,
                py,
                vx_mps - qvx,
                vy_mps - qvy,
                contact,
                m_tau,
                dt_s,
                self_vx=vx_mps,
                self_vy=vy_mps,
                responsibility=rho,
            )
        )
    hard = [
        obstacle_half_plane(ux, uy, gap - params.obstacle_margin_m, params.obstacle_horizon_s)
        for ux, uy, gap in obstacles
        if gap < params.obstacle_reach_m
    ]
    peer_lines = [
        orca_half_plane(
            px,
            py,
            rvx,
            rvy,
            contact,
            params.horizon_s,
            dt_s,
            self_vx=vx_mps,
            self_vy=vy_mps,
            responsibility=params.responsibility,
        )
        for px, py, rvx, rvy, contact, _side in near
    ]
    lines = hard + peer_lines + moving
    if not near and not moving:
        n = math.hypot(pref_vx, pref_vy)
        if n > max_speed_mps:
            pref_vx, pref_vy = pref_vx * max_speed_mps / n, pref_vy * max_speed_mps / n
        return pref_vx, pref_vy, True, tuple(out_sides)
    vx, vy, ok = _solve_as_before(lines, pref_vx, pref_vy, max_speed_mps, len(hard))
    return vx, vy, ok, tuple(out_sides)


# ------------------------------------------------------------------ the comparison


def _bits(a: float) -> bytes:
    return struct.pack("<d", a)


def _outcome(fn: object, *args: object, **kw: object) -> tuple[object, ...]:
    """The answer as bits (velocity), feasibility and sides; or the exception's type."""
    try:
        vx, vy, ok, sides = fn(*args, **kw)  # type: ignore[operator]
    except ArithmeticError as e:  # (a peer at zero distance with a committed side)
        return (type(e),)
    return (_bits(vx), _bits(vy), ok, sides)


def _gaps(
    x: float, y: float, rad: float, peers: Sequence[tuple[float, ...]], margin: float
) -> list[float]:
    """Each peer's gap as the peer stage works it out (``PeerStage.velocity``)."""
    return [math.hypot(qx - x, qy - y) - (rad + qr + margin) for qx, qy, _, _, qr in peers]


def _agree(
    x: float,
    y: float,
    v: tuple[float, float],
    pref: tuple[float, float],
    peers: list[tuple[float, float, float, float, float]],
    params: OrcaParams,
    sides: list[int] | None,
    obstacles: list[tuple[float, float, float]],
    movers: list[tuple[float, float, float, float, float]],
    goal_dist_m: float,
) -> tuple[object, ...]:
    """The new form, with and without the caller's gaps, against the form before."""
    rad, layer = 0.2, (1.0, 0.10, 1.0)
    args = (x, y, *v, rad, *pref, peers, params, 0.5, 0.05, sides, obstacles, movers, layer)
    want = _outcome(_orca_velocity_as_before, *args, goal_dist_m)
    assert _outcome(orca_velocity, *args, goal_dist_m) == want
    gaps = _gaps(x, y, rad, peers, params.margin_m)
    assert _outcome(orca_velocity, *args, goal_dist_m, gaps) == want
    return want


_zeros = st.sampled_from([0.0, -0.0, 1e-10, -1e-10, 5e-324])
_coord = st.floats(-3.5, 3.5) | _zeros
_speed = st.floats(-0.6, 0.6) | _zeros
_odd = st.sampled_from([math.nan, math.inf, -math.inf])
_params = st.builds(
    OrcaParams,
    horizon_s=st.sampled_from([0.3, 1.0, 2.5]),
    responsibility=st.sampled_from([0.25, 0.5, 1.0]),
    margin_m=st.sampled_from([0.0, 0.10, 0.15]),
    symmetry_band_m=st.sampled_from([0.0, 0.10, 0.3]),
    range_m=st.sampled_from([0.5, 3.0]),
    yield_mps=st.sampled_from([0.05, 1e9]),
    keep_right=st.booleans(),
    goal_zone_m=st.sampled_from([0.0, 0.6, 2.0]),
    keep_lane=st.booleans(),
    turn_ratio=st.sampled_from([0.0, 0.5, 1.0]),
    lane_guard_m=st.sampled_from([0.0, 0.15]),
)


@st.composite
def _scene(draw: st.DrawFn) -> tuple[object, ...]:
    x, y = draw(st.sampled_from([(0.0, 0.0), (0.3, -0.2), (-0.0, -0.0)]))
    v = (draw(_speed), draw(_speed))
    pref = (draw(_speed), draw(_speed))
    params = draw(_params)
    peers = []
    for _ in range(draw(st.integers(0, 6))):
        kind = draw(st.sampled_from(["free", "free", "zero", "limit", "odd"]))
        qr = draw(st.sampled_from([0.1, 0.2, 0.35]))
        qv = draw(st.sampled_from(["same", "free"]))
        qvx, qvy = v if qv == "same" else (draw(_speed), draw(_speed))  # v_rel = 0 or not
        if kind == "zero":  # on the robot, to the bit or by a signed zero
            qx, qy = x + draw(_zeros), y + draw(_zeros)
        elif kind == "limit":  # its gap at the range limit, or an ulp either side
            d = (0.2 + qr + params.margin_m) + params.range_m
            d = draw(st.sampled_from([d, math.nextafter(d, 0.0), math.nextafter(d, 9.0)]))
            a = draw(st.sampled_from([0.0, 0.5 * math.pi, math.pi, 1.0]))
            qx, qy = x + d * math.cos(a), y + d * math.sin(a)
        elif kind == "odd":
            qx, qy = draw(st.sampled_from([(draw(_odd), 0.5), (0.5, draw(_odd))]))
            qvx = draw(_speed | _odd)
        else:
            qx, qy = x + draw(_coord), y + draw(_coord)
        peers.append((qx, qy, qvx, qvy, qr))
    sides = draw(st.none() | st.lists(st.sampled_from([-1, 0, 1]), min_size=6, max_size=6))
    obstacles = draw(
        st.lists(
            st.tuples(
                st.sampled_from([1.0, -1.0, 0.0]),
                st.sampled_from([0.0, 1.0, -0.0]),
                st.floats(0.0, 0.8),
            ),
            max_size=3,
        )
    )
    movers = draw(st.lists(st.tuples(_coord, _coord, _speed, _speed, st.just(0.2)), max_size=2))
    goal = draw(st.sampled_from([math.inf, 0.0, 0.3, 0.6, 1.5]))
    return x, y, v, pref, peers, params, sides, obstacles, movers, goal


@settings(max_examples=1500, deadline=None)
@given(_scene())
def test_orca_velocity_equals_the_form_before(scene: tuple[object, ...]) -> None:
    """Every scene: the same bits, feasibility and sides as the form before (with and without
    the caller's gaps), or the same exception."""
    _agree(*scene)  # type: ignore[arg-type]


# ------------------------------------------------------------------ by hand


def test_a_peer_exactly_at_the_range_limit_is_in_range() -> None:
    """R = 0.25 + 0.5 + 0.25 = 1 m, the peer 4 m ahead coming on at 0.5 m/s: its gap
    4 − 1 = 3 m is the range (exact in binary), so it is in range (the test is gap > range).
    Keep right decides +1 (w = (1, 0) heads for its centre); the peer comes on at the full
    preferred speed (weight 1), so the preference turns by 1 × 0.5 m/s toward −ŷ: (0.5, −0.5),
    capped at 0.5 m/s: (1, −1)·0.5/√2.  Its half-plane (relative v = (1, 0), w = v − p/τ =
    (−3, 0), on the cut-off: v'_x ≤ 0.5 + ½·2 = 1.5) leaves that.  One ulp farther (a gap
    3 m + 2 ulp) it is out: side 0, the preference (0.5, 0) as it is.  With the caller's gaps
    as without, as before."""
    params = OrcaParams(margin_m=0.25)
    for d, side in ((4.0, 1), (math.nextafter(4.0, 9.0), 0)):
        peers = [(d, 0.0, -0.5, 0.0, 0.5)]
        args = (0.0, 0.0, 0.5, 0.0, 0.25, 0.5, 0.0, peers, params, 0.5, 0.05, None)
        gaps = _gaps(0.0, 0.0, 0.25, peers, params.margin_m)
        assert gaps[0] == 3.0 if side else gaps[0] > 3.0
        h = 0.5 / math.sqrt(2.0)
        for kw in ({}, {"gaps": gaps}):
            vx, vy, ok, sides = orca_velocity(*args, **kw)  # type: ignore[arg-type]
            assert sides == (side,) and ok
            assert (vx, vy) == (pytest.approx(h), pytest.approx(-h)) if side else (0.5, 0.0)
        want = _orca_velocity_as_before(*args, (), (), (1.0, 0.10, 1.0), math.inf)
        assert orca_velocity(*args, gaps=gaps) == want


def test_a_peer_on_the_robot_has_no_side_and_the_overlap_half_plane() -> None:
    """p = (0, 0) (and (−0, −0)): w·p = v·p = 0, so no encounter and side 0; the overlap
    cut-off w = v − p/dt = v = (0.3, 0): R/dt = 0.4/0.05 = 8 m/s, so the line holds v' with
    (v' − (v + ½(8 − 0.3)·x̂))·x̂ ≥ 0 — v'_x ≥ 4.15, beyond the 0.5 m/s disc: infeasible; the
    3-D LP's answer is the disc's point along +x, (0.5, 0) (as the form before)."""
    for z in (0.0, -0.0):
        peers = [(z, z, 0.0, 0.0, 0.1)]
        args = (0.0, 0.0, 0.3, 0.0, 0.2, 0.1, 0.4, peers, OrcaParams(), 0.5, 0.05, [1])
        vx, vy, ok, sides = orca_velocity(*args)
        assert sides == (0,) and ok is False
        assert (vx, vy) == (0.5, 0.0)
        assert _agree(0.0, 0.0, (0.3, 0.0), (0.1, 0.4), peers, OrcaParams(), [1], [], [], 9.0)


def test_a_tie_at_the_symmetry_band_keeps_right() -> None:
    """p = (2, 0), a standing peer, w = v_pref = 0.2·(cos a, sin a) with sin a = 0.05: w passes
    its centre by det(p, w)/|w| = 2 sin a ≈ 0.1 m on the left (< R = 0.5).  With the band that
    miss exactly (a tie) it is not beyond the band: keep right (+1); with the band one ulp
    less, −1 (left) — as before."""
    a = math.asin(0.05)
    pref = (0.2 * math.cos(a), 0.2 * math.sin(a))
    miss = _det(2.0, 0.0, *pref) / math.hypot(*pref)
    for band, side in ((miss, 1), (math.nextafter(miss, 0.0), -1)):
        params = OrcaParams(symmetry_band_m=band)
        peers = [(2.0, 0.0, 0.0, 0.0, 0.2)]
        want = _agree(0.0, 0.0, (0.0, 0.0), pref, peers, params, None, [], [], math.inf)
        assert want[3] == (side,)


def test_no_peers_with_and_without_movers_equal_the_form_before() -> None:
    """No peer: the preference capped at the speed (0.6, 0.8)·0.5 = (0.3, 0.4) without movers;
    with a mover ahead its half-plane (and no side), as before."""
    want = _agree(0.0, 0.0, (0.0, 0.0), (0.6, 0.8), [], OrcaParams(), None, [], [], 9.0)
    assert want == (_bits(0.3), _bits(0.4), True, ())
    mover = [(0.8, 0.0, -0.3, 0.0, 0.2)]
    got = _agree(0.0, 0.0, (0.3, 0.0), (0.5, 0.0), [], OrcaParams(), None, [], mover, 9.0)
    assert got[:2] != (_bits(0.5), _bits(0.0)) and got[3] == ()


def test_keep_right_off_and_other_horizons_equal_the_form_before() -> None:
    """Head-on at 1.5 m with the keep-right rule off (every side 0, plain ORCA) and on, at
    horizons 0.5, 1 and 3 s and responsibilities ½ and 1: as before, to the bit."""
    peers = [(1.5, 0.0, -0.4, 0.0, 0.2)]
    for keep_right in (False, True):
        for tau in (0.5, 1.0, 3.0):
            for rho in (0.5, 1.0):
                params = OrcaParams(keep_right=keep_right, horizon_s=tau, responsibility=rho)
                got = _agree(0.0, 0.0, (0.4, 0.0), (0.4, 0.0), peers, params, [1], [], [], 9.0)
                assert got[3] == ((1,) if keep_right else (0,))


# ------------------------------------------------------------------ the keep-right rule alone


def _shape(fn: object, *args: object) -> tuple[object, ...]:
    try:
        got = fn(*args)  # type: ignore[operator]
    except ArithmeticError as e:  # (a peer at zero distance with a committed side)
        return (type(e),)
    return tuple(_bits(a) for a in got)


_tiny = st.sampled_from([0.0, -0.0, 1e-10, -1e-10, 1e-9, -1e-9, 2e-9, 5e-324])
_near_any = st.tuples(
    st.floats(-3.0, 3.0) | _tiny,
    st.floats(-3.0, 3.0) | _tiny,
    _speed,
    _speed,
    st.sampled_from([0.45, 0.5, 2.0]),
    st.sampled_from([-1, 0, 1]),
)


@settings(max_examples=1500, deadline=None)
@given(st.lists(_near_any, max_size=10), _speed, _speed, _speed, _speed, st.booleans(), _params)
def test_shape_preference_equals_the_form_before_at_any_distance(
    near: list[tuple[float, float, float, float, float, int]],
    vx: float,
    vy: float,
    pvx: float,
    pvy: float,
    lane: bool,
    params: OrcaParams,
) -> None:
    """The keep-right rule alone (its answer would be hidden by an infeasible overlap LP for a
    peer on the robot): peers at |p| ≤ 1e-9 or zero, signed zeros, as before to the bit or the
    same exception."""
    from pfoa.orca import _shape_preference

    got = _shape(_shape_preference, vx, vy, pvx, pvy, near, params, lane)
    assert got == _shape(_shape_preference_as_before, vx, vy, pvx, pvy, near, params, lane)


def test_a_peer_a_tenth_of_a_nanometre_off_keeps_no_lane_by_hand() -> None:
    """p = (1e-10, 0) coming on (v = v_self − v_peer = (0.4, 0), robot at rest, side +1):
    |p| ≤ 1e-9, so no lane (no direction to keep one by: the preference (0.5, 0.2) keeps its
    0.2 across); the turn: blocked = 1, weight 1, b = (0, −1), gain = |v_pref| = √0.29:
    (0.5, 0.2 − √0.29)."""
    from pfoa.orca import _shape_preference

    near = [(1e-10, 0.0, 0.4, 0.0, 0.5, 1)]
    got = _shape_preference(0.0, 0.0, 0.5, 0.2, near, OrcaParams(), True)
    assert got == (0.5, 0.2 - math.hypot(0.5, 0.2))
    assert got == _shape_preference_as_before(0.0, 0.0, 0.5, 0.2, near, OrcaParams(), True)


def test_a_side_made_good_by_exactly_r_turns_no_more_by_hand() -> None:
    """p = (2, 0), v = (0, −0.5), side +1, R = 2: −side·det(p, v)/|v| = −(2·(−0.5))/0.5 = 2 = R
    exactly: the current relative velocity passes the peer by R on its side — no turn (the
    passing test is < R); the robot at (0.3, 0) wants (0.5, 0): coming −0.6, blocked 0.4, no
    lane either: (0.5, 0) as it is."""
    from pfoa.orca import _shape_preference

    near = [(2.0, 0.0, 0.0, -0.5, 2.0, 1)]
    got = _shape_preference(0.3, 0.0, 0.5, 0.0, near, OrcaParams(), True)
    assert got == (0.5, 0.0)
    assert got == _shape_preference_as_before(0.3, 0.0, 0.5, 0.0, near, OrcaParams(), True)
