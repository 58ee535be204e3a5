"""The planner's peer stage: what a planner does with the peers handed to its step.

Per step, with the step's peers (:class:`pfoa.peers.Peer`, the usable ones — recent and certain
enough, see :func:`pfoa.peers.usable`):

1. :meth:`PeerStage.explained_rays` — which IR readings end on a peer's body; the grid update
   leaves those hits out (ΔCV = 0: a tracked robot is not a static obstacle to remember), while
   the ray still clears the cells before its hit;
2. :meth:`PeerStage.forget` — the cells under each peer's body are emptied, so that what the grid
   learnt of a robot before it was tracked (or while it was not: stale, uncertain) does not
   outlive it;
3. :meth:`PeerStage.force` — the push of :func:`pfoa.peers.peers_force` (time-to-collision
   repulsion plus the keep-right rule), scaled by ``scale`` (the planner passes its saturated
   attraction, so a collision predicted in about a second pushes as hard as the goal pulls).

A peer that is not usable is ignored by all three: it stays an IR obstacle, in the grid like any
other.  With no peers the stage changes nothing.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from pfoa.grid import CertaintyGrid
from pfoa.peers import Peer, PeerParams, body_cells, explained_points, peers_force, usable

__all__ = ["PeerStage"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


class PeerStage:
    """The peers of one planner step: grid mask, grid forgetting and the peer force."""

    __slots__ = ("_peers", "params", "radius_m", "scale")

    def __init__(self, params: PeerParams, radius_m: float, scale: float) -> None:
        self.params = params
        self.radius_m = float(radius_m)
        self.scale = float(scale)
        self._peers: tuple[Peer, ...] = ()

    @property
    def peers(self) -> tuple[Peer, ...]:
        """This step's usable peers."""
        return self._peers

    def begin(self, peers: Sequence[Peer]) -> tuple[Peer, ...]:
        """Start a step: keep the usable peers (in the given order)."""
        self._peers = tuple(p for p in peers if usable(p, self.params))
        return self._peers

    def explained_rays(
        self,
        ranges_m: FloatArray,
        x_m: float,
        y_m: float,
        ux: FloatArray,
        uy: FloatArray,
    ) -> BoolArray | None:
        """Per ray: its (finite) reading ends on a peer's body (the hit is the sensor on the rim,
        radius + reading along the ray, :func:`pfoa.peers.explained_points`).  ``None`` when
        there is no peer."""
        if not self._peers:
            return None
        finite = np.isfinite(ranges_m)
        d = np.where(finite, ranges_m, 0.0)
        reach = self.radius_m + d
        hit = explained_points(x_m + reach * ux, y_m + reach * uy, self._peers, self.params)
        return np.asarray(hit & finite)

    def forget(self, grid: CertaintyGrid) -> None:
        """Empty the grid cells under each peer's body (radius + ``mask_margin_m``); a grid not
        yet centred anywhere holds nothing to forget."""
        if grid.center_cell is None:
            return
        cs = grid.cell_size_m
        for peer in self._peers:
            ii, jj = body_cells(peer, cs, self.params.mask_margin_m)
            if ii.size:
                grid.scale_points((ii + 0.5) * cs + 1j * ((jj + 0.5) * cs), 0.0)

    def force(self, x_m: float, y_m: float, vx_mps: float, vy_mps: float) -> tuple[float, float]:
        """The push away from the peers: scale · Σ (F_ttc + F_side), from the robot's position
        and its velocity (the planner's last command)."""
        if not self._peers:
            return 0.0, 0.0
        fx, fy = peers_force(x_m, y_m, vx_mps, vy_mps, self.radius_m, self._peers, self.params)
        return self.scale * fx, self.scale * fy
