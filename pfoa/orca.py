"""A reciprocal velocity layer: optimal reciprocal collision avoidance (ORCA) against the peers.

The planner's forces (and the route, when there is one) give a *preferred* velocity v_pref;
this layer turns it into the velocity closest to v_pref that keeps clear of every peer for
``horizon_s``, each robot taking its share (``responsibility``, ½) of the avoidance.  The
method is that of van den Berg, Guy, Lin and Manocha, "Reciprocal n-body collision avoidance"
(2011); this is an implementation written from the paper's description:

1. per peer, a half-plane of admissible velocities (:func:`orca_half_plane`): with
   p = p_peer − p_self and v = v_self − v_peer, the velocity obstacle VO^τ is the set of
   relative velocities that bring the two discs (contact distance R) together within τ — a
   cone from the origin tangent to the disc of radius R around p, cut off by the disc of radius
   R/τ around p/τ.  u is the smallest change of v that takes it to the boundary of VO^τ, n̂ the
   boundary's outward normal there; the robot's half-plane is

       ORCA = { v' : (v' − (v_self + ρ·u)) · n̂ ≥ 0 },    ρ = responsibility;

2. a small linear program (:func:`solve`) picks the velocity of the intersection of the
   half-planes and the speed disc |v'| ≤ v_max nearest to v_pref (incremental 2-D LP, each
   constraint added in order; when the half-planes leave nothing, the 3-D LP's answer: the
   velocity that violates the worst of them least).

**The reciprocal tie-break (keep right).**  In an exactly symmetric encounter the relative
velocity lies on the cone's axis and the nearest boundary is the cut-off disc straight ahead:
both robots only brake, and two robots stopped face to face have no relative velocity left to
decide anything.  So when the encounter is symmetric — the relative velocity the robot *wants*,
v_pref − v_peer, approaches the peer, would touch it within τ, and passes its centre by less
than ``symmetry_band_m`` on the left — the half-plane is taken on the cone's right leg
(the tangent clockwise of p), whatever the current relative velocity: the robot sidesteps to its
right.  For the peer all of p, v and v_pref − v_self change sign, so det(p, ·) does not: both
decide the same, each moves to its own right, and they pass (a head-on pair, a circle swap, a
corridor).

Vectors are plain float pairs (a step has a few peers; numpy's per-call cost would dominate).
A half-plane is a point on its boundary line and the line's unit direction; the admissible side
is the left of the direction (det(d, v − q) ≥ 0).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from pfoa.fields import ParamGroup, param

__all__ = [
    "HalfPlane",
    "OrcaParams",
    "encounter_side",
    "keep_lane",
    "obstacle_half_plane",
    "orca_half_plane",
    "orca_velocity",
    "solve",
]

_EPS = 1e-9


@dataclass(frozen=True, slots=True)
class OrcaParams(ParamGroup):
    """Parameters of the reciprocal velocity layer (none is in the PFOA paper).

    - ``horizon_s``: τ, the velocity obstacle's time horizon (collisions later than this are
      not avoided yet).
    - ``responsibility``: ρ, the robot's share of the avoidance (½: both robots run the layer).
    - ``margin_m``: added to the two radii for the contact distance R.  The layer holds R on
      the pose *estimates*, each a few centimetres off, so true passes come closer than this
      (a near peer's disc is first fixed from the robot's own rays: ``PeerParams``'
      ``ir_fix_range_m``).
      0.15 m keeps 0.10 m between the true surfaces in the soccer scenes but adds robot
      contacts with scripted movers in the dynamic benchmark, so the default stays 0.10 m
      (docs/results.md §8.5).
    - ``symmetry_band_m``: the keep-right rule applies while the wanted relative motion passes
      the peer's centre by less than this on the left.
    - ``range_m``: peers whose surface is farther than this are left out.
    - ``yield_mps``: a robot committed to the left gives it up for keep right when the peer
      moves across the line of centres its own way faster than this (the two decided
      differently: :func:`encounter_side`; a very large value: never).
    - ``keep_right``: the tie-break of symmetric encounters (:func:`encounter_side`); off:
      plain ORCA, each leg chosen by where the current relative velocity lies.
    - ``goal_zone_m``: within this distance of its goal the robot gives up a committed side
      once its wanted relative motion clears the peer by R on the other side
      (:func:`encounter_side`'s ``release``): a side committed on the way would turn it round a
      peer beside its goal, away from the goal (0: sides kept everywhere, as before).
    - ``turn_ratio``: the tie-break turns the preferred velocity toward the committed side by
      up to this × its speed (1: 45°), weighted by how fast the peer comes on (or how blocked
      the robot is).
    - ``obstacle_horizon_s``, ``obstacle_margin_m``, ``obstacle_reach_m``: with a peer in
      range, what the rays see nearer than the reach (less the margin) may not be reached
      within the horizon (:func:`obstacle_half_plane`, hard constraints).
    - ``keep_lane``: while a side is committed, the preferred velocity loses its part across
      the line of centres toward the other side (:func:`keep_lane`, applied whole
      against a peer that comes on or while held up; not for a standing peer): what pulls the robot
      back toward the peer's lane (a corridor's walls repelling it to the middle) does not
      undo the sidestep — unless something that is not a peer is nearer than
      ``lane_guard_m`` (then the forces' escape from it is kept whole).
    """

    horizon_s: float = param(1.0, "positive")
    responsibility: float = param(0.5, "share")
    margin_m: float = param(0.10, "non_negative")
    symmetry_band_m: float = param(0.10, "non_negative")
    range_m: float = param(3.0, "positive")
    yield_mps: float = param(0.05, "positive")
    keep_right: bool = param(True, "switch")
    goal_zone_m: float = param(0.6, "non_negative")
    keep_lane: bool = param(True, "switch")
    turn_ratio: float = param(1.0, "non_negative")
    obstacle_horizon_s: float = param(0.5, "positive")
    obstacle_margin_m: float = param(0.05, "non_negative")
    obstacle_reach_m: float = param(0.5, "positive")
    lane_guard_m: float = param(0.15, "non_negative")


@dataclass(frozen=True, slots=True)
class HalfPlane:
    """{v : det(d, v − q) ≥ 0}: the velocities left of the line through q along unit d."""

    qx: float
    qy: float
    dx: float
    dy: float

    def violation(self, vx: float, vy: float) -> float:
        """How far v lies on the wrong side of the line (≤ 0: admissible)."""
        return self.dx * (self.qy - vy) - self.dy * (self.qx - vx)


def _det(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


def encounter_side(
    px: float,
    py: float,
    wx: float,
    wy: float,
    vx: float,
    vy: float,
    contact_m: float,
    band_m: float,
    committed: int = 0,
    peer_v: tuple[float, float] = (0.0, 0.0),
    yield_mps: float = math.inf,
    release: bool = False,
) -> int:
    """The leg of the velocity obstacle the robot passes the peer by: +1 the right one (keep
    right), −1 the left one, 0 none decided (ORCA's own choice).

    p: the peer relative to the robot; w = v_pref − v_peer: the relative velocity the robot
    wants; v = v_self − v_peer: the current one.  An encounter lasts while either approaches
    the peer (w·p > 0 or v·p > 0); a side once ``committed`` is kept as long as it lasts.  A new
    one is decided when w heads for the peer — ahead of it (w·p > 0) and missing its centre by
    less than R: keep right (+1) unless w passes the peer's centre by more than ``band_m`` on the
    left (det(p, w)/|w| > band: −1).  For the peer, p, w and v all change sign and det(p, w)
    does not: both decide the same side, each of its own motion.

    *Disagreement.*  Each robot decides from its own estimates (its preferred velocity, the
    peer's published pose), and far from the peer the miss distance of w is mostly their
    noise: one may take the left (−1) while the other keeps right.  Then both step the same
    way across the line of centres and stay face to face.  What the peer does shows it: with
    n̂ = (p̂_y, −p̂_x) (the robot's right of the line of centres), a peer that keeps the same
    side moves along −side·n̂, one that took the other along +side·n̂.  A robot committed to
    the left whose peer (velocity ``peer_v``) moves along its own sidestep faster than
    ``yield_mps`` — −(v_peer·n̂) > yield — takes the default, keep right (+1); one that keeps
    right keeps it.  So the two agree within a step of seeing it, always on the default.

    *Release.*  With ``release`` (the robot near its goal: :func:`orca_velocity`), a committed
    side is given up (0) when w clears the peer by R on the other side,
    side·det(p, w)/|w| ≥ R: nothing is left to resolve, and keeping the side would turn the
    robot round the peer, away from where it wants to go.
    """
    if wx * px + wy * py <= 0.0 and vx * px + vy * py <= 0.0:
        return 0
    ww = math.hypot(wx, wy)
    if release and committed * _det(px, py, wx, wy) >= contact_m * ww > 0.0:
        return 0  # w clears the peer by R on the side not committed: nothing left to resolve
    if committed == -1:
        n = math.hypot(px, py)
        lateral = (peer_v[0] * py - peer_v[1] * px) / n if n > _EPS else 0.0  # v_peer·n̂
        return 1 if -lateral > yield_mps else -1
    if committed:
        return committed
    if ww <= _EPS:
        return 0
    along = (wx * px + wy * py) / ww
    side = _det(px, py, wx, wy) / ww  # > 0: w passes the peer's centre on its left
    if along <= 0.0 or abs(side) >= contact_m:
        return 0
    return -1 if side > band_m else 1


def orca_half_plane(
    px: float,
    py: float,
    vx: float,
    vy: float,
    contact_m: float,
    horizon_s: float,
    dt_s: float,
    *,
    self_vx: float = 0.0,
    self_vy: float = 0.0,
    responsibility: float = 0.5,
) -> HalfPlane:
    """The robot's ORCA half-plane for one peer.

    p = (px, py): the peer's position relative to the robot; v = (vx, vy): the robot's velocity
    relative to the peer (v_self − v_peer); R = ``contact_m``; τ = ``horizon_s``; the robot's
    own velocity (self_vx, self_vy) places the line: q = v_self + ρ·u.

    - Apart (|p| > R): w = v − p/τ.  On the cut-off disc's side (w·p < 0 and (w·p)² > R²|w|²):
      n̂ = ŵ, u = (R/τ − |w|)·n̂.  Else on the leg v is nearer to — the left leg (counter-
      clockwise of p) when det(p, w) > 0, the right one otherwise — with ℓ = √(|p|² − R²) its
      direction is d = (p_x ℓ − p_y R, p_x R + p_y ℓ)/|p|² (left) or
      −(p_x ℓ + p_y R, −p_x R + p_y ℓ)/|p|² (right), and u = (v·d)d − v.
    - Overlapping (|p| ≤ R): the cut-off of one step: w = v − p/dt, u = (R/dt − |w|)·ŵ.
    """
    return _half_plane(px, py, vx, vy, contact_m, horizon_s, dt_s, self_vx, self_vy, responsibility)


def _half_plane(
    px: float,
    py: float,
    vx: float,
    vy: float,
    contact_m: float,
    horizon_s: float,
    dt_s: float,
    self_vx: float,
    self_vy: float,
    responsibility: float,
) -> HalfPlane:
    """:func:`orca_half_plane` with every argument positional (the layer's own calls: a
    keyword call costs more)."""
    dist_sq = px * px + py * py
    r_sq = contact_m * contact_m
    if dist_sq > r_sq:
        inv_t = 1.0 / horizon_s
        wx, wy = vx - inv_t * px, vy - inv_t * py
        w_sq = wx * wx + wy * wy
        dot = wx * px + wy * py
        if dot < 0.0 and dot * dot > r_sq * w_sq:
            return _cutoff(wx, wy, contact_m * inv_t, self_vx, self_vy, responsibility)
        ell = math.sqrt(dist_sq - r_sq)
        if _det(px, py, wx, wy) > 0.0:
            dx = (px * ell - py * contact_m) / dist_sq
            dy = (px * contact_m + py * ell) / dist_sq
        else:
            dx = -(px * ell + py * contact_m) / dist_sq
            dy = -(-px * contact_m + py * ell) / dist_sq
        s = vx * dx + vy * dy
        ux, uy = s * dx - vx, s * dy - vy
        return HalfPlane(self_vx + responsibility * ux, self_vy + responsibility * uy, dx, dy)
    inv_dt = 1.0 / dt_s
    wx, wy = vx - inv_dt * px, vy - inv_dt * py
    return _cutoff(wx, wy, contact_m * inv_dt, self_vx, self_vy, responsibility)


def _cutoff(
    wx: float, wy: float, radius: float, self_vx: float, self_vy: float, rho: float
) -> HalfPlane:
    """The half-plane on a cut-off disc of ``radius`` (w from its centre to v)."""
    wl = math.hypot(wx, wy)
    if wl <= _EPS:  # v at the disc's centre: any normal; +x (never reached in practice)
        nx, ny = 1.0, 0.0
    else:
        nx, ny = wx / wl, wy / wl
    k = rho * (radius - wl)
    return HalfPlane(self_vx + k * nx, self_vy + k * ny, ny, -nx)


# ------------------------------------------------------------------------------ the LP


def _on_line(
    lines: Sequence[HalfPlane],
    k: int,
    radius: float,
    ox: float,
    oy: float,
    direction: bool,
) -> tuple[float, float] | None:
    """The 1-D program on line k: the point of line k inside the speed disc and every earlier
    half-plane nearest to (ox, oy) (``direction``: farthest along the unit vector (ox, oy));
    None when that part of the line is empty."""
    ln = lines[k]
    dot = ln.qx * ln.dx + ln.qy * ln.dy
    disc = dot * dot + radius * radius - (ln.qx * ln.qx + ln.qy * ln.qy)
    if disc < 0.0:
        return None
    root = math.sqrt(disc)
    lo, hi = -dot - root, -dot + root
    for i in range(k):
        o = lines[i]
        den = _det(ln.dx, ln.dy, o.dx, o.dy)
        num = _det(o.dx, o.dy, ln.qx - o.qx, ln.qy - o.qy)
        if abs(den) <= _EPS:  # parallel: line k outside o's half-plane (beyond rounding)
            if num < -_EPS:
                return None
            continue
        t = num / den
        if den >= 0.0:
            hi = min(hi, t)
        else:
            lo = max(lo, t)
        if lo > hi:
            return None
    if direction:
        t = hi if ox * ln.dx + oy * ln.dy > 0.0 else lo
    else:
        t = min(max(ln.dx * (ox - ln.qx) + ln.dy * (oy - ln.qy), lo), hi)
    return ln.qx + t * ln.dx, ln.qy + t * ln.dy


def _program2(
    lines: Sequence[HalfPlane], radius: float, ox: float, oy: float, direction: bool
) -> tuple[float, float, int]:
    """Incremental 2-D LP: (vx, vy, index of the first line that cannot be met, or len)."""
    if direction:
        vx, vy = ox * radius, oy * radius
    else:
        n = math.hypot(ox, oy)
        vx, vy = (ox * radius / n, oy * radius / n) if n > radius else (ox, oy)
    for k, ln in enumerate(lines):
        if ln.dx * (ln.qy - vy) - ln.dy * (ln.qx - vx) > 0.0:  # ln.violation(vx, vy) > 0
            got = _on_line(lines, k, radius, ox, oy, direction)
            if got is None:
                return vx, vy, k
            vx, vy = got
    return vx, vy, len(lines)


def _program3(
    lines: Sequence[HalfPlane], hard: int, start: int, radius: float, vx: float, vy: float
) -> tuple[float, float]:
    """The 3-D LP's answer when the half-planes from ``start`` on leave nothing: the velocity
    in the speed disc that meets the first ``hard`` ones and minimises the largest violation of
    the others (each in turn, as a 2-D LP on the bisectors with the earlier ones)."""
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
                    continue  # same direction: line k's constraint covers it
                qx, qy = 0.5 * (ln.qx + o.qx), 0.5 * (ln.qy + o.qy)
            else:
                t = _det(o.dx, o.dy, ln.qx - o.qx, ln.qy - o.qy) / den
                qx, qy = ln.qx + t * ln.dx, ln.qy + t * ln.dy
            bx, by = o.dx - ln.dx, o.dy - ln.dy
            bn = math.hypot(bx, by)
            proj.append(HalfPlane(qx, qy, bx / bn, by / bn))
        nx, ny, failed = _program2(proj, radius, -ln.dy, ln.dx, True)
        if failed == len(proj):  # else rounding: keep the previous answer
            vx, vy = nx, ny
        worst = ln.violation(vx, vy)
    return vx, vy


def solve(
    lines: Sequence[HalfPlane],
    pref_vx: float,
    pref_vy: float,
    max_speed_mps: float,
    hard: int = 0,
) -> tuple[float, float, bool]:
    """The velocity within ``max_speed_mps`` that meets every half-plane nearest to v_pref, and
    True; when none meets them all, the one that meets the first ``hard`` (which must admit
    some velocity in the disc, as v = 0 does) and violates the worst of the others least, and
    False."""
    vx, vy, failed = _program2(lines, max_speed_mps, pref_vx, pref_vy, False)
    ok = failed == len(lines)
    if not ok:
        vx, vy = _program3(lines, hard, failed, max_speed_mps, vx, vy)
    n = math.hypot(vx, vy)
    if n > max_speed_mps:  # rounding at nearly parallel lines: back onto the disc
        vx, vy = vx * max_speed_mps / n, vy * max_speed_mps / n
    return vx, vy, ok


def obstacle_half_plane(ux: float, uy: float, gap_m: float, horizon_s: float) -> HalfPlane:
    """Something a ray sees ``gap_m`` away along the unit direction û: do not close that gap
    within ``horizon_s`` — v·û ≤ gap/τ (the line through (gap/τ)·û along (−û_y, û_x); v = 0
    always admissible)."""
    k = max(gap_m, 0.0) / horizon_s
    return HalfPlane(k * ux, k * uy, -uy, ux)


# ------------------------------------------------------------------------------ the layer


def keep_lane(px: float, py: float, side: int, vx: float, vy: float) -> tuple[float, float]:
    """v less its part toward the wrong side of the peer at p: with ŝ = side·(p̂_y, −p̂_x) (the
    robot's right of the line of centres for side +1), v − min(0, v·ŝ)·ŝ."""
    n = math.hypot(px, py)
    if side == 0 or n <= _EPS:
        return vx, vy
    sx, sy = side * py / n, -side * px / n
    a = vx * sx + vy * sy
    return (vx - a * sx, vy - a * sy) if a < 0.0 else (vx, vy)


def _lane_kept(params: OrcaParams, obstacles: Sequence[tuple[float, float, float]]) -> bool:
    """The lane is kept unless something that is not a peer is close (then the forces' escape
    from it goes first)."""
    return params.keep_lane and all(gap >= params.lane_guard_m for _, _, gap in obstacles)


def _shape_preference(
    vx_mps: float,
    vy_mps: float,
    pref_vx: float,
    pref_vy: float,
    near: Sequence[tuple[float, float, float, float, float, int]],
    params: OrcaParams,
    lane: bool,
) -> tuple[float, float]:
    """The keep-right rule on the preferred velocity: per peer with a committed side, the lane
    (:func:`keep_lane`, against a peer that comes on or while held up) and the turn toward the
    side (weighted by how reciprocal the encounter is), summed and capped at ``turn_ratio`` ×
    the preferred speed.  ``near``: (p, v_self − v_peer, R, side) per peer in range."""
    speed = math.hypot(pref_vx, pref_vy)
    # blocked: the robot moves much slower than it wants (at the start, stopped face to face)
    blocked = 1.0 - math.hypot(vx_mps, vy_mps) / speed if speed > _EPS else 0.0
    bx = by = 0.0
    hypot = math.hypot
    for px, py, rvx, rvy, contact, side in near:
        if side == 0:
            continue
        n = hypot(px, py)
        # how reciprocal the encounter is: the peer's own approach, or the robot held up (a
        # standing peer — one that has arrived — is passed by ORCA's legs alone)
        qvx, qvy = vx_mps - rvx, vy_mps - rvy
        coming = -(qvx * px + qvy * py) / (n * speed) if speed > _EPS else 0.0
        weight = min(max(coming, blocked, 0.0), 1.0)
        # a standing peer: no lane to keep; :func:`keep_lane` written out (its |p| is n)
        if lane and (coming > 0.0 or blocked > 0.5) and n > _EPS:
            sx, sy = side * py / n, -side * px / n
            a = pref_vx * sx + pref_vy * sy
            if a < 0.0:
                pref_vx, pref_vy = pref_vx - a * sx, pref_vy - a * sy
        # a committed side still to be made good: the current relative velocity v does not yet
        # pass the peer by R on that side (−side·det(p, v)/|v| < R; at a standstill: not yet)
        vv = hypot(rvx, rvy)
        if vv <= _EPS or -side * (px * rvy - py * rvx) / vv < contact:
            bx, by = bx + weight * side * py / n, by - weight * side * px / n
    bn = math.hypot(bx, by)
    if bn > _EPS:
        gain = params.turn_ratio * speed / max(bn, 1.0)
        pref_vx, pref_vy = pref_vx + gain * bx, pref_vy + gain * by
    return pref_vx, pref_vy


def _mover_half_planes(
    x_m: float,
    y_m: float,
    vx_mps: float,
    vy_mps: float,
    radius_m: float,
    movers: Sequence[tuple[float, float, float, float, float]],
    layer: tuple[float, float, float],
    range_m: float,
    dt_s: float,
) -> list[HalfPlane]:
    """One :func:`orca_half_plane` per mover within ``range_m`` (surface to surface), with
    ``layer`` = (responsibility — 1: the robot takes the whole avoidance —, margin m, horizon s)."""
    rho, margin_m, tau_s = layer
    out = []
    for qx, qy, qvx, qvy, qr in movers:
        px, py = qx - x_m, qy - y_m
        contact = radius_m + qr + margin_m
        if math.hypot(px, py) - contact > range_m:
            continue
        rvx, rvy = vx_mps - qvx, vy_mps - qvy
        out.append(_half_plane(px, py, rvx, rvy, contact, tau_s, dt_s, vx_mps, vy_mps, rho))
    return out


def _peer_half_planes(
    near: list[tuple[float, float, float, float, float, int]],
    params: OrcaParams,
    dt_s: float,
    vx_mps: float,
    vy_mps: float,
) -> list[HalfPlane]:
    """Each near peer's :func:`orca_half_plane` (``near``: p, v, R, side, as in
    :func:`orca_velocity`), in order."""
    tau, rho = params.horizon_s, params.responsibility
    return [
        _half_plane(px, py, rvx, rvy, contact, tau, dt_s, vx_mps, vy_mps, rho)
        for px, py, rvx, rvy, contact, _side in near
    ]


def orca_velocity(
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
    sides: Sequence[int] | None = None,
    obstacles: Sequence[tuple[float, float, float]] = (),
    movers: Sequence[tuple[float, float, float, float, float]] = (),
    mover_layer: tuple[float, float, float] = (1.0, 0.10, 1.0),
    goal_dist_m: float = math.inf,
    gaps: Sequence[float] | None = None,
) -> tuple[float, float, bool, tuple[int, ...]]:
    """The robot's new velocity, whether every half-plane is met, and each peer's side.

    The robot is at (x, y) moving at (vx, vy) and wants (pref_vx, pref_vy); each peer is
    (x, y, vx, vy, radius) now; ``sides``: each peer's side committed so far (0: none).  Per
    peer within ``range_m``, in the given order: its side (:func:`encounter_side`) and its
    :func:`orca_half_plane`; then :func:`solve`.  ``obstacles``: what the robot sees that is
    not a peer, (û_x, û_y, gap from the rim in m); with a peer in range each one nearer than
    ``obstacle_reach_m`` is a hard :func:`obstacle_half_plane` (the layer steers round the
    peers, never into what the rays see).  ``movers`` (:mod:`pfoa.movers`): one more half-plane
    each, no side (:func:`_mover_half_planes`, ``mover_layer``).  ``goal_dist_m``: the robot's
    distance to its goal; nearer than ``goal_zone_m`` a committed side may be released
    (:func:`encounter_side`).  ``gaps``: each peer's |p| − (radius + its radius + ``margin_m``)
    when the caller has worked them out (the same operations: the range test reads them)."""
    near: list[tuple[float, float, float, float, float, int]] = []  # p, v, R, side
    out_sides: list[int] = []
    # near the goal a committed side is given up once w clears the peer on the other side
    release = params.goal_zone_m > goal_dist_m
    far, margin, keep_right = params.range_m, params.margin_m, params.keep_right
    band, yield_mps = params.symmetry_band_m, params.yield_mps
    for k, (qx, qy, qvx, qvy, qr) in enumerate(peers):
        if gaps is not None and gaps[k] > far:  # the range test below, worked out by the caller
            out_sides.append(0)
            continue
        px, py = qx - x_m, qy - y_m
        contact = radius_m + qr + margin
        if gaps is None and math.hypot(px, py) - contact > far:
            out_sides.append(0)
            continue
        rvx, rvy = vx_mps - qvx, vy_mps - qvy
        side = 0
        if keep_right:  # w = v_pref − v_peer; the peer's velocity and the yield speed
            known = sides[k] if sides is not None else 0
            wx, wy = pref_vx - qvx, pref_vy - qvy
            side = encounter_side(
                px, py, wx, wy, rvx, rvy, contact, band, known, (qvx, qvy), yield_mps, release
            )
        out_sides.append(side)
        near.append((px, py, rvx, rvy, contact, side))
    pref_vx, pref_vy = _shape_preference(
        vx_mps, vy_mps, pref_vx, pref_vy, near, params, _lane_kept(params, obstacles)
    )
    v_self = (x_m, y_m, vx_mps, vy_mps, radius_m)
    moving = _mover_half_planes(*v_self, movers, mover_layer, far, dt_s)
    hard = [
        obstacle_half_plane(ux, uy, gap - params.obstacle_margin_m, params.obstacle_horizon_s)
        for ux, uy, gap in obstacles
        if gap < params.obstacle_reach_m
    ]
    lines = hard + _peer_half_planes(near, params, dt_s, vx_mps, vy_mps) + moving
    if not near and not moving:
        n = math.hypot(pref_vx, pref_vy)
        if n > max_speed_mps:
            pref_vx, pref_vy = pref_vx * max_speed_mps / n, pref_vy * max_speed_mps / n
        return pref_vx, pref_vy, True, tuple(out_sides)
    vx, vy, ok = solve(lines, pref_vx, pref_vy, max_speed_mps, hard=len(hard))
    return vx, vy, ok, tuple(out_sides)
