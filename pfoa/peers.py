"""Peers: the other navigated robots on the field as tracked moving discs.

A robot that publishes its pose (position, velocity, covariance) is handed to the planner as a
:class:`Peer` — a disc of known radius moving at constant velocity — instead of being learnt by
the certainty grid from IR hits.  This module is the bookkeeping of that, pure numpy/math (what
the planner does with its peers, the reciprocal velocity layer, is :mod:`pfoa.orca`):

- :func:`explained_points` and :func:`body_cells` — which IR hits and which certainty-grid cells
  a peer's body explains (so the grid can keep a robot that moves on out of its memory);
- :func:`position_sigma_m`, :func:`peer_from_estimate`, :func:`usable` — from a pose estimate to
  a peer, and the fallback: a peer whose pose is too old or too uncertain is not used (the robot
  is then an ordinary IR obstacle).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from pfoa.fields import ParamGroup, param
from pfoa.movers import MoverParams
from pfoa.orca import OrcaParams

if TYPE_CHECKING:
    from pfoa.command import Command
    from pfoa.interface import PlannerProtocol

__all__ = [
    "Estimate",
    "Peer",
    "PeerParams",
    "body_cells",
    "explained_points",
    "peer_from_estimate",
    "peers_from_estimates",
    "planner_peer_params",
    "position_sigma_m",
    "step_with_peers",
    "usable",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]


@dataclass(frozen=True)
class Peer:
    """Another robot as seen from its published pose (field frame, SI units).

    ``age_s``: how old the pose is at the time of the planner step (≥ 0); the peer is taken to
    have moved on at its velocity meanwhile (:attr:`x_now_m`, :attr:`y_now_m`).  ``id``: the
    peer's robot id; the planner keeps the side it passes this peer on by it (optional).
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
class PeerParams(ParamGroup):
    """Parameters of fleet awareness (none is in the paper, which knows no peers).

    - ``enabled``: fleet awareness on (a planner with these params takes peers) or off.
    - ``max_age_s``, ``max_position_sigma_m``: a pose older or more uncertain than this is not
      used (:func:`usable`, :func:`peer_from_estimate`).
    - ``mask_margin_m``: IR hits / grid cells within the peer's radius plus this are explained by
      its body (:func:`explained_points`, :func:`body_cells`).
    - ``orca``: the planner's reciprocal velocity layer (:mod:`pfoa.orca`).
    - ``movers``: the moving IR obstacles — robots that publish no pose — tracked from the
      robot's own rays and avoided by the same layer (:mod:`pfoa.movers`).
    - ``smoothing_s``: the velocity lag (P8's :func:`pfoa.forces.smooth_velocity`, which never
      delays backing off) on the preferred velocity while a peer's surface is within
      ``smoothing_range_m`` of the robot's (not for a mover alone), for a planner without a
      lag of its own (the navigator): the layer plans from the last command, and an undelayed
      one swings from step to step in a crowd.
    - ``parked_s``, ``parked_speed_mps``: a peer (with an id) whose published speed has stayed
      below ``parked_speed_mps`` for ``parked_s`` is *parked* — a robot that has arrived and
      stands on its goal: its hits and cells stay in the certainty grid like any standing
      obstacle's (the route and eq. 8 go round it; the velocity layer still has its disc), and
      it is handed back to the peer bookkeeping once it moves again.  ``parked_s`` 0: never.
    - ``ir_fix_range_m``, ``ir_fix_gate_m``: the robot's own rays correct where a near peer is
      (:meth:`pfoa.peer_stage.PeerStage.fix`): each reading of at most ``ir_fix_range_m`` whose
      hit lies within ``ir_fix_gate_m`` of the peer's estimated surface moves the peer's disc
      so that its surface passes through the hit (least squares over the hits).  The published
      pose is the peer's estimate less the robot's own, each a filter's estimate a centimetre
      or two off; a ray measures the gap itself.  ``ir_fix_range_m`` 0: off.
    """

    enabled: bool = param(True, "switch")
    max_age_s: float = param(0.5, "positive")
    max_position_sigma_m: float = param(0.25, "positive")
    mask_margin_m: float = param(0.10, "non_negative")
    orca: OrcaParams = field(default_factory=OrcaParams)
    movers: MoverParams = field(default_factory=MoverParams)
    smoothing_s: float = param(0.3, "non_negative")
    smoothing_range_m: float = param(1.0, "non_negative")
    parked_s: float = param(1.0, "non_negative")
    parked_speed_mps: float = param(0.05, "non_negative")
    ir_fix_range_m: float = param(0.5, "non_negative")
    ir_fix_gate_m: float = param(0.05, "non_negative")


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
    fin = math.isfinite
    return (
        fin(peer.x_m)
        and fin(peer.y_m)
        and fin(peer.vx_mps)
        and fin(peer.vy_mps)
        and fin(peer.radius_m)
        and 0.0 <= peer.age_s <= params.max_age_s  # so finite (max_age_s is)
    )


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
