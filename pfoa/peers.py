"""Peers: the other navigated robots on the field as tracked moving discs.

A robot that publishes its pose (position, velocity, covariance) is handed to the planner as a
:class:`Peer` — a disc of known radius moving at constant velocity — instead of being learnt by
the certainty grid from IR hits.  This module is the geometry of that, pure numpy/math:

- :func:`closest_approach` and :func:`time_to_collision` — two discs at constant velocity;
- :func:`ttc_force` — a repulsion that grows as the predicted time to collision shrinks, so a
  peer repels by where it *will* be, not by where it is (equation below);
- :func:`passing_side` and :func:`side_force` — a reciprocal, deterministic rule that breaks
  symmetric encounters: both robots keep right;
- :func:`peer_force` — the two together, and :func:`peers_force` over a sequence of peers;
- :func:`explained_points` and :func:`body_cells` — which IR hits and which certainty-grid cells
  a peer's body explains (so the grid can keep a robot that moves on out of its memory);
- :func:`position_sigma_m`, :func:`peer_from_estimate`, :func:`usable` — from a pose estimate to
  a peer, and the fallback: a peer whose pose is too old or too uncertain is not used (the robot
  is then an ordinary IR obstacle).

Notation (field frame): the robot is at p_s with velocity v_s, the peer at p_p with v_p;
p = p_p − p_s and v = v_p − v_s are the peer's position and velocity relative to the robot;
R = r_s + r_p + margin is the contact distance (radii plus a safety margin).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from pfoa.orca import OrcaParams

if TYPE_CHECKING:
    from pfoa.command import Command
    from pfoa.interface import PlannerProtocol

__all__ = [
    "Estimate",
    "Peer",
    "PeerParams",
    "body_cells",
    "closest_approach",
    "explained_points",
    "passing_side",
    "peer_force",
    "peer_from_estimate",
    "peers_force",
    "peers_from_estimates",
    "planner_peer_params",
    "position_sigma_m",
    "side_force",
    "step_with_peers",
    "time_to_collision",
    "ttc_force",
    "usable",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]

_EPS = 1e-12


@dataclass(frozen=True)
class Peer:
    """Another robot as seen from its published pose (field frame, SI units).

    ``age_s``: how old the pose is at the time of the planner step (≥ 0); the peer is taken to
    have moved on at its velocity meanwhile (:attr:`x_now_m`, :attr:`y_now_m`).  ``id``: the
    peer's robot id, used only to break exact ties deterministically (optional).
    """

    x_m: float
    y_m: float
    vx_mps: float
    vy_mps: float
    radius_m: float
    age_s: float
    id: str = ""

    @property
    def x_now_m(self) -> float:
        return self.x_m + self.vx_mps * self.age_s

    @property
    def y_now_m(self) -> float:
        return self.y_m + self.vy_mps * self.age_s


@dataclass(frozen=True)
class PeerParams:
    """Parameters of the peer term (none is in the paper, which knows no peers).

    - ``enabled``: fleet awareness on (a planner with these params takes peers) or off.
    - ``horizon_s``: predictions look this far ahead; a collision predicted later is ignored.
    - ``margin_m``: added to the two radii for the contact distance R of the prediction.
    - ``ttc_gain``, ``ttc_softening_s``: the TTC force's scale k and τ₀ (see :func:`ttc_force`).
    - ``side_gain``: the keep-right push as a fraction of the TTC force (:func:`side_force`).
    - ``symmetry_band_m``: keep right unless the predicted miss already passes left by more.
    - ``max_age_s``, ``max_position_sigma_m``: a pose older or more uncertain than this is not
      used (:func:`usable`, :func:`peer_from_estimate`).
    - ``mask_margin_m``: IR hits / grid cells within the peer's radius plus this are explained by
      its body (:func:`explained_points`, :func:`body_cells`).
    - ``orca``: the planner's reciprocal velocity layer (:mod:`pfoa.orca`), which is what a
      planner does with its peers; the force terms above are the prediction geometry.
    """

    enabled: bool = True
    horizon_s: float = 3.0
    margin_m: float = 0.10
    ttc_gain: float = 1.0
    ttc_softening_s: float = 0.25
    side_gain: float = 0.5
    symmetry_band_m: float = 0.10
    max_age_s: float = 0.5
    max_position_sigma_m: float = 0.25
    mask_margin_m: float = 0.10
    orca: OrcaParams = field(default_factory=OrcaParams)

    def __post_init__(self) -> None:
        for name in ("horizon_s", "ttc_softening_s", "max_age_s", "max_position_sigma_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"PeerParams.{name} must be finite and > 0, got {v!r}")
        for name in ("margin_m", "ttc_gain", "side_gain", "symmetry_band_m", "mask_margin_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"PeerParams.{name} must be finite and >= 0, got {v!r}")


# ------------------------------------------------------------------------------ prediction


def closest_approach(
    px: float, py: float, vx: float, vy: float, horizon_s: float
) -> tuple[float, float]:
    """(t*, d*): when within [0, horizon] the relative position p + v·t is shortest, and its
    length.

        t* = clamp(−(p·v) / |v|², 0, T),   d* = |p + v·t*|

    (t* = 0 when |v| = 0: the distance never changes.)
    """
    vv = vx * vx + vy * vy
    t = 0.0 if vv == 0.0 else min(max(-(px * vx + py * vy) / vv, 0.0), horizon_s)
    return t, math.hypot(px + vx * t, py + vy * t)


def time_to_collision(
    px: float, py: float, vx: float, vy: float, contact_m: float, horizon_s: float
) -> float:
    """The first t ∈ [0, horizon] with |p + v·t| = R; 0 if already within R; ``inf`` if none.

    |p + v·t|² = R² is the quadratic a·t² + 2b·t + c = 0 with a = |v|², b = p·v,
    c = |p|² − R²; the discs approach only while b < 0, and touch first at

        τ = (−b − √(b² − a·c)) / a = c / (−b + √(b² − a·c))     (when b² ≥ a·c)

    (the second form, which has no cancellation when |v| is small, is the one computed).
    """
    c = px * px + py * py - contact_m * contact_m
    if c <= 0.0:
        return 0.0
    a = vx * vx + vy * vy
    b = px * vx + py * vy
    if a == 0.0 or b >= 0.0:
        return math.inf
    disc = b * b - a * c
    if disc < 0.0:
        return math.inf
    tau = c / (-b + math.sqrt(disc))
    return tau if tau <= horizon_s else math.inf


# ------------------------------------------------------------------------------ forces


def _relative(
    x_m: float, y_m: float, vx_mps: float, vy_mps: float, peer: Peer
) -> tuple[float, float, float, float]:
    """(p, v): the peer's position (now) and velocity relative to the robot."""
    return peer.x_now_m - x_m, peer.y_now_m - y_m, peer.vx_mps - vx_mps, peer.vy_mps - vy_mps


def _normal(px: float, py: float, self_id: str, peer_id: str) -> tuple[float, float]:
    """Unit vector from the peer to the robot, −p/|p|; for coincident centres (p = 0) ±x by
    id order (the robot whose id sorts first takes +x), so the two still part reciprocally."""
    n = math.hypot(px, py)
    if n > _EPS:
        return -px / n, -py / n
    return (1.0, 0.0) if self_id <= peer_id else (-1.0, 0.0)


def ttc_force(
    x_m: float,
    y_m: float,
    vx_mps: float,
    vy_mps: float,
    radius_m: float,
    peer: Peer,
    params: PeerParams,
    self_id: str = "",
) -> tuple[float, float]:
    """Time-to-collision repulsion on the robot from one peer (a 2-vector, force units of k).

        |F| = k · max(T − τ, 0) / (τ + τ₀),     F̂ = −(p + v·τ) / |p + v·τ|

    τ is :func:`time_to_collision` with R = r_s + r_p + margin and horizon T; F̂ points from the
    peer to the robot at the predicted moment of contact (so the robot steps out of the way of
    where the peer will be); τ₀ keeps |F| finite at τ = 0 (|F| = k·T/τ₀ when already within R,
    pointing straight apart).  No collision within T: no force.  This is the predictive force of
    Karamouzas, Heil, van Beek and Overmars, "A predictive collision avoidance model for
    pedestrian simulation" (2009), with the softening τ₀ in place of their cap.
    """
    px, py, vx, vy = _relative(x_m, y_m, vx_mps, vy_mps, peer)
    contact = radius_m + peer.radius_m + params.margin_m
    tau = time_to_collision(px, py, vx, vy, contact, params.horizon_s)
    if not math.isfinite(tau):
        return 0.0, 0.0
    mag = params.ttc_gain * max(params.horizon_s - tau, 0.0) / (tau + params.ttc_softening_s)
    nx, ny = _normal(px + vx * tau, py + vy * tau, self_id, peer.id)
    return mag * nx, mag * ny


def passing_side(
    x_m: float,
    y_m: float,
    vx_mps: float,
    vy_mps: float,
    peer: Peer,
    params: PeerParams,
) -> int:
    """+1: pass the peer on the right (keep right); −1: on the left.

    With d̂ = −v/|v| the robot's direction of motion relative to the peer and r̂ = (d̂_y, −d̂_x)
    its right, m = −(p + v·t*) the robot's offset from the peer at closest approach
    (:func:`closest_approach`) and m⊥ = m·r̂ its sideways part:

        side = +1 if m⊥ ≥ −band else −1

    Reciprocal: for the peer v, p and m change sign, so r̂ does and m⊥ does not — both robots
    compute the same m⊥ and the same side, and each moves to its own right (opposite directions
    in the field).  A symmetric encounter (m⊥ ≈ 0) is decided the same way by both (+1, both keep
    right); only an encounter already passing left by more than ``symmetry_band_m`` keeps its
    geometric side.  Without relative motion there is no encounter: +1.
    """
    px, py, vx, vy = _relative(x_m, y_m, vx_mps, vy_mps, peer)
    speed = math.hypot(vx, vy)
    if speed <= _EPS:
        return 1
    rx, ry = -vy / speed, vx / speed  # right of d̂ = −v/|v|: (d̂_y, −d̂_x)
    t, _ = closest_approach(px, py, vx, vy, params.horizon_s)
    m_perp = -(px + vx * t) * rx - (py + vy * t) * ry
    return 1 if m_perp >= -params.symmetry_band_m else -1


def side_force(
    x_m: float,
    y_m: float,
    vx_mps: float,
    vy_mps: float,
    peer: Peer,
    params: PeerParams,
    ttc_magnitude: float,
) -> tuple[float, float]:
    """The reciprocal push sideways: F_side = g · |F_ttc| · side · r̂ (see :func:`passing_side`
    for r̂ and side); zero without relative motion or without a predicted collision."""
    vx, vy = peer.vx_mps - vx_mps, peer.vy_mps - vy_mps
    speed = math.hypot(vx, vy)
    if speed <= _EPS or ttc_magnitude <= 0.0:
        return 0.0, 0.0
    side = passing_side(x_m, y_m, vx_mps, vy_mps, peer, params)
    g = params.side_gain * ttc_magnitude * side / speed
    return g * -vy, g * vx


def peer_force(
    x_m: float,
    y_m: float,
    vx_mps: float,
    vy_mps: float,
    radius_m: float,
    peer: Peer,
    params: PeerParams,
    self_id: str = "",
) -> tuple[float, float]:
    """F_ttc + F_side of one peer (:func:`ttc_force`, :func:`side_force`); zero if the peer is
    not :func:`usable`."""
    if not usable(peer, params):
        return 0.0, 0.0
    fx, fy = ttc_force(x_m, y_m, vx_mps, vy_mps, radius_m, peer, params, self_id)
    mag = math.hypot(fx, fy)
    sx, sy = side_force(x_m, y_m, vx_mps, vy_mps, peer, params, mag)
    return fx + sx, fy + sy


def peers_force(
    x_m: float,
    y_m: float,
    vx_mps: float,
    vy_mps: float,
    radius_m: float,
    peers: Sequence[Peer],
    params: PeerParams,
    self_id: str = "",
) -> tuple[float, float]:
    """The sum of :func:`peer_force` over ``peers`` (in the given order)."""
    fx = fy = 0.0
    for peer in peers:
        gx, gy = peer_force(x_m, y_m, vx_mps, vy_mps, radius_m, peer, params, self_id)
        fx += gx
        fy += gy
    return fx, fy


# ------------------------------------------------------------------------------ the grid


def explained_points(
    px: FloatArray, py: FloatArray, peers: Sequence[Peer], params: PeerParams
) -> BoolArray:
    """Which points (e.g. IR hits, field frame) lie on a usable peer's body: within its radius
    plus ``mask_margin_m`` of where it is now.  Such hits belong to the peer, not to the grid."""
    out = np.zeros(np.shape(px), dtype=np.bool_)
    for peer in peers:
        if not usable(peer, params):
            continue
        r = peer.radius_m + params.mask_margin_m
        out |= (px - peer.x_now_m) ** 2 + (py - peer.y_now_m) ** 2 <= r * r
    return out


def body_cells(peer: Peer, cell_size_m: float, margin_m: float) -> tuple[IntArray, IntArray]:
    """World cells (i, j) = (⌊x/c⌋, ⌊y/c⌋) whose square meets the disc of radius
    r + ``margin_m`` around the peer's position now: the cells its body explains."""
    if cell_size_m <= 0.0:
        raise ValueError("body_cells needs cell_size_m > 0")
    r = peer.radius_m + margin_m
    cx, cy = peer.x_now_m, peer.y_now_m
    i = np.arange(math.floor((cx - r) / cell_size_m), math.floor((cx + r) / cell_size_m) + 1)
    j = np.arange(math.floor((cy - r) / cell_size_m), math.floor((cy + r) / cell_size_m) + 1)
    ii, jj = np.meshgrid(i, j, indexing="ij")
    # nearest point of each cell's square to the centre
    nx = np.clip(cx, ii * cell_size_m, (ii + 1) * cell_size_m)
    ny = np.clip(cy, jj * cell_size_m, (jj + 1) * cell_size_m)
    keep = (nx - cx) ** 2 + (ny - cy) ** 2 <= r * r
    return ii[keep].astype(np.intp), jj[keep].astype(np.intp)


# ------------------------------------------------------------------------------ estimates


def position_sigma_m(cov: Sequence[float] | FloatArray) -> float:
    """The position's standard deviation along its worst axis: √λ_max of the (x, y) block of a
    row-major 3 × 3 (x, y, yaw) covariance (nan in → nan out)."""
    c = np.asarray(cov, dtype=np.float64).reshape(3, 3)
    a, b, d = float(c[0, 0]), 0.5 * float(c[0, 1] + c[1, 0]), float(c[1, 1])
    lam = 0.5 * (a + d) + math.sqrt(max(0.25 * (a - d) ** 2 + b * b, 0.0))
    return math.sqrt(max(lam, 0.0))


def usable(peer: Peer, params: PeerParams) -> bool:
    """A peer is used when its pose is at most ``max_age_s`` old and its numbers are finite."""
    vals = (peer.x_m, peer.y_m, peer.vx_mps, peer.vy_mps, peer.radius_m, peer.age_s)
    return all(math.isfinite(v) for v in vals) and 0.0 <= peer.age_s <= params.max_age_s


def peer_from_estimate(
    x_m: float,
    y_m: float,
    vx_mps: float,
    vy_mps: float,
    cov: Sequence[float] | FloatArray,
    stamp_s: float,
    now_s: float,
    radius_m: float,
    params: PeerParams,
    peer_id: str = "",
) -> Peer | None:
    """A pose estimate stamped ``stamp_s`` as a :class:`Peer` at ``now_s``; ``None`` when it is
    more than ``max_age_s`` old — or as far ahead (clocks that disagree) — or its position σ
    exceeds ``max_position_sigma_m``: that robot then stays an IR obstacle.  A pose stamped a
    little after ``now_s`` (a peer's next message that overtook the robot's own, or a clock
    slightly ahead) is taken as current: age 0."""
    age = now_s - stamp_s
    if not (abs(age) <= params.max_age_s):
        return None
    age = max(age, 0.0)
    sigma = position_sigma_m(cov)
    if not (sigma <= params.max_position_sigma_m):
        return None
    peer = Peer(float(x_m), float(y_m), float(vx_mps), float(vy_mps), float(radius_m), age, peer_id)
    return peer if usable(peer, params) else None


Estimate = tuple[float, float, float, float, Sequence[float] | FloatArray, float]
"""A robot's published pose estimate: (x_m, y_m, vx_mps, vy_mps, row-major 3 × 3 cov, stamp_s)."""


def peers_from_estimates(
    self_id: str,
    estimates: Mapping[str, Estimate],
    now_s: float,
    radius_m: float,
    params: PeerParams,
) -> tuple[Peer, ...]:
    """Every other robot's estimate as a :class:`Peer` (:func:`peer_from_estimate`), sorted by
    id so that every caller sums the same terms in the same order; the stale and the uncertain
    are left out (IR obstacles)."""
    out = []
    for rid in sorted(estimates):
        if rid == self_id:
            continue
        x, y, vx, vy, cov, stamp = estimates[rid]
        peer = peer_from_estimate(x, y, vx, vy, cov, stamp, now_s, radius_m, params, rid)
        if peer is not None:
            out.append(peer)
    return tuple(out)


def planner_peer_params(planner: object) -> PeerParams | None:
    """The :class:`PeerParams` a planner plans its peers with (its ``peer_params`` attribute),
    or ``None`` when it does not take peers (IR-only planners, fleet awareness off): callers
    then neither gather peers for it nor pass ``peers=`` to its ``step``."""
    params = getattr(planner, "peer_params", None)
    return params if isinstance(params, PeerParams) and params.enabled else None


def step_with_peers(
    planner: PlannerProtocol,
    ranges_m: Any,
    pose: Sequence[float],
    goal: Sequence[float],
    dt: float,
    peers: Sequence[Peer] | None,
) -> Command:
    """``planner.step(...)``, with ``peers=`` when there are peers to hand (``None``: the
    planner does not take peers, see :func:`planner_peer_params`)."""
    if peers is None:
        return planner.step(ranges_m, pose, goal, dt)
    step: Any = planner.step
    result: Command = step(ranges_m, pose, goal, dt, peers=peers)
    return result
