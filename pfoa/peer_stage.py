"""The planner's peer stage: what a planner does with the peers handed to its step.

Per step, with the step's peers (:class:`pfoa.peers.Peer`, the usable ones — recent and certain
enough, see :func:`pfoa.peers.usable`):

1. :meth:`PeerStage.explained_rays` — which IR readings end on a peer's body; the grid update
   leaves those hits out (ΔCV = 0: a tracked robot is not a static obstacle to remember), while
   the ray still clears the cells before its hit;
2. :meth:`PeerStage.forget` — the cells under each peer's body are emptied, so that what the grid
   learnt of a robot before it was tracked (or while it was not: stale, uncertain) does not
   outlive it;
3. :meth:`PeerStage.velocity` — the reciprocal velocity layer (:mod:`pfoa.orca`): the
   velocity the planner's forces ask for is replaced by the nearest one that keeps clear of
   every peer for the horizon (each robot taking half of the avoidance, keep right in a
   symmetric encounter), within ``max_speed_mps``.

A peer that is not usable is ignored by all three: it stays an IR obstacle, in the grid like any
other.  With no peers the stage changes nothing.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from pfoa.grid import CertaintyGrid
from pfoa.orca import orca_velocity
from pfoa.peers import Peer, PeerParams, body_cells, explained_points, usable

__all__ = ["PeerStage"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


class PeerStage:
    """The peers of one planner step: grid mask, grid forgetting and the velocity layer."""

    __slots__ = ("_discs", "_peers", "_sides", "max_speed_mps", "params", "radius_m")

    def __init__(self, params: PeerParams, radius_m: float, max_speed_mps: float) -> None:
        self.params = params
        self.radius_m = float(radius_m)
        self.max_speed_mps = float(max_speed_mps)
        self._peers: tuple[Peer, ...] = ()
        self._discs: tuple[tuple[float, float, float, float, float], ...] = ()
        self._sides: dict[str, int] = {}  # peer id → the side committed in its encounter

    @property
    def sides(self) -> dict[str, int]:
        """The sides committed so far, by peer id (+1 right, −1 left)."""
        return dict(self._sides)

    def reset(self) -> None:
        """Forget the committed sides."""
        self._sides = {}

    @property
    def peers(self) -> tuple[Peer, ...]:
        """This step's usable peers."""
        return self._peers

    def begin(self, peers: Sequence[Peer]) -> tuple[Peer, ...]:
        """Start a step: keep the usable peers (in the given order)."""
        self._peers = tuple(p for p in peers if usable(p, self.params))
        self._discs = tuple(
            (p.x_now_m, p.y_now_m, p.vx_mps, p.vy_mps, p.radius_m) for p in self._peers
        )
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

    def velocity(
        self,
        x_m: float,
        y_m: float,
        pref_vx: float,
        pref_vy: float,
        v_now: tuple[float, float],
        dt_s: float,
    ) -> tuple[float, float]:
        """The velocity nearest to the preferred one that keeps clear of this step's peers
        (:func:`pfoa.orca.orca_velocity`; ``v_now``: the robot's velocity, its last command);
        the preferred one itself when there is no peer.  A side chosen for a peer (by its id)
        is kept while the encounter lasts (:func:`pfoa.orca.encounter_side`)."""
        if not self._discs:
            return pref_vx, pref_vy
        peers = self._peers
        known = [self._sides.get(p.id, 0) if p.id else 0 for p in peers]
        vx, vy, _, sides = orca_velocity(
            x_m,
            y_m,
            v_now[0],
            v_now[1],
            self.radius_m,
            pref_vx,
            pref_vy,
            self._discs,
            self.params.orca,
            self.max_speed_mps,
            dt_s,
            known,
        )
        self._sides = {p.id: k for p, k in zip(peers, sides, strict=True) if p.id and k}
        return vx, vy
