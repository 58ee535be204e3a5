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
   symmetric encounter), within ``max_speed_mps``;
4. :meth:`PeerStage.track` — what moves among the IR hits that are not a peer's (robots that
   publish no pose, :mod:`pfoa.movers`): tracked discs with a velocity, avoided by the same
   layer without reciprocity.

A peer that is not usable is ignored by every step above: it stays an IR obstacle, in the grid
like any other.  With no peers the stage changes nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from math import hypot

import numpy as np
import numpy.typing as npt

from pfoa.context import StepContext
from pfoa.forces import velocity_lag
from pfoa.grid import CertaintyGrid
from pfoa.movers import MoverTracker
from pfoa.orca import orca_velocity
from pfoa.peers import Peer, PeerParams

__all__ = ["PeerStage", "fit_disc"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


class PeerStage:
    """The peers of one planner step: grid mask, grid forgetting and the velocity layer."""

    __slots__ = (
        "_di",
        "_discs",
        "_dj",
        "_flat",
        "_grid",
        "_ir_min_m",
        "_lag",
        "_masked",
        "_movers",
        "_moving_now",
        "_occupied_cv",
        "_peers",
        "_sides",
        "_still",
        "max_speed_mps",
        "params",
        "radius_m",
    )

    def __init__(
        self,
        params: PeerParams,
        radius_m: float,
        max_speed_mps: float,
        grid: CertaintyGrid | None = None,
        occupied_cv: float = 0.1,
        ir_max_range_m: float = 2.0,
        smoothing_s: float = 0.0,
        ir_min_range_m: float = 0.10,
    ) -> None:
        self.params = params
        self._ir_min_m = float(ir_min_range_m)
        self.radius_m = float(radius_m)
        self.max_speed_mps = float(max_speed_mps)
        self._grid = grid
        self._occupied_cv = float(occupied_cv)
        self._di = self._dj = self._flat = np.zeros(0, dtype=np.intp)
        if grid is not None:  # the window offsets within reach of the robot's rim
            cs = grid.cell_size_m
            n = min(
                math.ceil((self.radius_m + params.orca.obstacle_reach_m) / cs) + 1,
                grid.window_cells // 2 - 1,
            )
            d = np.arange(-n, n + 1)
            di, dj = np.meshgrid(d, d, indexing="ij")
            keep = np.hypot(di, dj) <= n
            self._di, self._dj = di[keep].astype(np.intp), dj[keep].astype(np.intp)
            self._flat = grid.flat_offsets(self._di, self._dj)  # constant: the window moves
        self._peers: tuple[Peer, ...] = ()
        self._discs: tuple[tuple[float, float, float, float, float], ...] = ()
        self._masked: tuple[tuple[float, float, float, float], ...] = ()
        self._sides: dict[str, int] = {}  # peer id → the side committed in its encounter
        self._still: dict[str, float] = {}  # peer id → since when it has stood (parked_s)
        self._lag = velocity_lag(smoothing_s)
        self._movers = (
            MoverTracker(params.movers, self.radius_m, ir_max_range_m, self._ir_min_m)
            if params.movers.enabled
            else None
        )
        # (t, _moving(t)) since the tracker's and the peers' last change (a step asks twice)
        self._moving_now: tuple[float, tuple[tuple[float, float, float, float, float], ...]] | None
        self._moving_now = None

    @property
    def sides(self) -> dict[str, int]:
        """The sides committed so far, by peer id (+1 right, −1 left)."""
        return dict(self._sides)

    def reset(self) -> None:
        """Forget the committed sides and the moving obstacles."""
        self._sides = {}
        self._still = {}
        self._moving_now = None
        if self._movers is not None:
            self._movers.reset()

    def track(
        self,
        t_s: float,
        ranges_m: FloatArray,
        x_m: float,
        y_m: float,
        u: npt.NDArray[np.complex128],
        explained: BoolArray | None,
    ) -> None:
        """The step's readings (``u``: the field-frame ray directions, complex) to the
        moving-obstacle tracker (those ending on a peer left out); nothing when it is off."""
        if self._movers is not None:
            self._moving_now = None
            self._movers.update(t_s, ranges_m, x_m, y_m, u, explained)

    @property
    def peers(self) -> tuple[Peer, ...]:
        """This step's usable peers."""
        return self._peers

    @property
    def discs(self) -> tuple[tuple[float, float, float, float, float], ...]:
        """This step's peers as the velocity layer takes them: (x, y, vx, vy, r) now, after
        :meth:`fix`."""
        return self._discs

    def begin(self, peers: Sequence[Peer], t_s: float = 0.0) -> tuple[Peer, ...]:
        """Start a step at ``t_s``: keep the usable peers (in the given order)."""
        if not peers and not self._peers:  # none now, none before: nothing to rebuild
            return self._peers
        self._moving_now = None  # _moving leaves out what is near a peer
        params = self.params
        fin, max_age = math.isfinite, params.max_age_s
        # with parking on, since when each peer with an id has stood (speed below
        # parked_speed_mps), by id: parked once that is parked_s ago
        park, slow, still = params.parked_s > 0.0, params.parked_speed_mps, self._still
        standing: dict[str, float] = {}
        kept, discs = [], []
        for p in peers:  # one pass: the usable ones (pfoa.peers.usable, inline), their discs now
            x, y, vx, vy, r, age = p.x_m, p.y_m, p.vx_mps, p.vy_mps, p.radius_m, p.age_s
            if fin(x) and fin(y) and fin(vx) and fin(vy) and fin(r) and 0.0 <= age <= max_age:
                kept.append(p)
                discs.append((x + vx * age, y + vy * age, vx, vy, r))  # Peer.x_now_m, y_now_m
                if park and p.id and hypot(vx, vy) < slow:
                    standing[p.id] = still.get(p.id, t_s)
        self._peers, self._discs = tuple(kept), tuple(discs)
        # the discs of the grid mask and forgetting, as (x, y, r, r²) with r = radius +
        # mask_margin_m: the parked peers left out (their hits and cells stay in the grid)
        margin = params.mask_margin_m
        parked: set[str] = set()
        if park:
            self._still = standing
            parked = {k for k, since in standing.items() if t_s - since >= params.parked_s}
        if parked:
            self._masked = tuple(
                (d[0], d[1], d[4] + margin, (d[4] + margin) * (d[4] + margin))
                for p, d in zip(kept, discs, strict=True)
                if p.id not in parked
            )
        else:
            self._masked = tuple(
                [(qx, qy, rm, rm * rm) for qx, qy, _, _, r in discs for rm in (r + margin,)]
            )
        return self._peers

    def explained_rays(
        self,
        ranges_m: FloatArray | list[float],
        x_m: float,
        y_m: float,
        ux: FloatArray | list[float],
        uy: FloatArray | list[float],
    ) -> BoolArray | None:
        """Per ray: its (finite) reading ends on a peer's body (the hit is the sensor on the rim,
        radius + reading along the ray, within the peer's radius + ``mask_margin_m``:
        :func:`pfoa.peers.explained_points` for all rays and peers at once).  ``None`` when
        there is no peer.

        In Python floats (a few rays, a few peers near: cheaper than numpy's per-call
        overhead); a peer farther from the robot than the longest ray's hit plus its radius
        (and a nanometre for rounding) can hold no hit and is left out first."""
        if not self._masked:
            return None
        rad, isfinite = self.radius_m, math.isfinite
        ranges = _floats(ranges_m)
        rays = [
            (k, rad + d, cx, cy)
            for k, (d, cx, cy) in enumerate(zip(ranges, _floats(ux), _floats(uy), strict=True))
            if isfinite(d)
        ]
        out = [False] * len(ranges)
        far = max((reach for _, reach, _, _ in rays), default=0.0) + 1e-9
        near = [
            (qx, qy, rr) for qx, qy, r, rr in self._masked if hypot(qx - x_m, qy - y_m) <= far + r
        ]
        for k, reach, cx, cy in rays if near else ():
            hx, hy = x_m + reach * cx, y_m + reach * cy
            for qx, qy, rr in near:  # (any() over a generator, without the generator)
                if (hx - qx) * (hx - qx) + (hy - qy) * (hy - qy) <= rr:
                    out[k] = True
                    break
        return np.array(out, dtype=np.bool_)

    def fix(
        self,
        ranges_m: FloatArray | list[float],
        x_m: float,
        y_m: float,
        ux: FloatArray | list[float],
        uy: FloatArray | list[float],
    ) -> None:
        """Correct each peer's disc (the velocity layer's, :attr:`discs`) from the robot's own
        rays: a reading d ≤ ``ir_fix_range_m`` puts a surface at the hit
        h = (x, y) + (R + d)·û (the sensor on the rim), and each disc goes through
        :func:`fit_disc` with the step's hits whose nearest rim is its own (a ray hits one
        surface; of equal ones, the first peer's).  The published poses are two filters' estimates
        (the peer's and the robot's own), each a centimetre or two off; a ray measures the gap
        itself.  Off with ``ir_fix_range_m`` 0."""
        reach = self.params.ir_fix_range_m
        if not self._discs or reach <= 0.0:
            return
        rad, d_min = self.radius_m, self._ir_min_m
        hits = [
            (x_m + (rad + d) * cx, y_m + (rad + d) * cy, d <= d_min)
            for d, cx, cy in zip(_floats(ranges_m), _floats(ux), _floats(uy), strict=True)
            if d <= reach  # (inf: no hit)
        ]
        if not hits:
            return
        gate, discs = self.params.ir_fix_gate_m, self._discs
        if len(discs) == 1:
            self._discs = (fit_disc(discs[0], hits, gate),)
        else:  # a ray hits one surface: each hit to the disc whose rim is nearest it
            own: list[list[tuple[float, float, bool]]] = [[] for _ in discs]
            for h in hits:
                miss = [abs(_rim_residual(d, h)) for d in discs]
                k = min(range(len(discs)), key=miss.__getitem__)  # (the first of equal ones)
                own[k].append(h)
            self._discs = tuple(fit_disc(d, o, gate) for d, o in zip(discs, own, strict=True))
        self._moving_now = None

    def forget(self, grid: CertaintyGrid) -> None:
        """Empty the grid cells under each peer's body (radius + ``mask_margin_m``): the cells
        of :func:`pfoa.peers.body_cells`; a grid not yet centred anywhere holds nothing to
        forget.

        Only a cell that is not 0 changes when emptied (× 0: 0 stays 0 and −0 stays −0), and
        in a match there are few of those in the window (the peers' cells were emptied the
        steps before: docs/performance.md), so the test runs over those cells, in Python
        floats: a cell is a peer's when it is among the peer's candidates (its row ⌊x/c⌋ − k …
        ⌊x/c⌋ + k, its column likewise) and the squared distance from the peer's centre to the
        nearest point of its square, an x part plus a y part, is within (radius + margin)² —
        the same operations on the same operands as the vectorised form over every candidate
        cell that this replaced (tests/pfoa/test_peer_stage.py), so the same cells."""
        if grid.center_cell is None or not self._masked:
            return
        cells = grid.cv_flat
        held = (cells != 0.0).nonzero()[0].tolist()  # (NaN is not 0 either)
        if not held:
            return
        cs, w = grid.cell_size_m, grid.window_cells
        ci, cj = grid.center_cell
        lo_i, lo_j = ci - w // 2, cj - w // 2  # the window's first row and column
        k = math.ceil(max(m[2] for m in self._masked) / cs) + 1
        rows: dict[int, list[tuple[int, int]]] = {}  # window row → its held cells (column, index)
        for f in held:
            r, c = divmod(f, w)
            got = rows.get(r)
            if got is None:
                rows[r] = [(c, f)]
            else:
                got.append((c, f))
        r_min, r_max = held[0] // w - k, held[-1] // w + k  # (held is in storage order)
        floor = math.floor
        out = []
        for x, y, _, rr in self._masked:
            a = floor(x / cs) - lo_i  # the peer's cell, window rows and columns
            if not r_min <= a <= r_max:
                continue
            b = floor(y / cs) - lo_j
            for r in range(a - k, a + k + 1):
                got = rows.get(r)
                if got is None:
                    continue
                ax = -1.0  # (not yet: a square is never negative)
                for c, f in got:
                    if -k <= c - b <= k:
                        if ax < 0.0:  # the x part of row i: (min(max(x, i·c), (i + 1)·c) − x)²
                            i = r + lo_i
                            ax = min(max(x, i * cs), (i + 1) * cs) - x
                            ax = ax * ax
                        j = c + lo_j
                        ay = min(max(y, j * cs), (j + 1) * cs) - y
                        if ax + ay * ay <= rr:
                            out.append(f)
        if out:
            grid.scale_flat(np.array(out, dtype=np.intp), 0.0)

    def obstacles(self, x_m: float, y_m: float, bins: int = 16) -> list[tuple[float, float, float]]:
        """What the grid holds near the robot (CV ≥ ``occupied_cv`` within ``obstacle_reach_m``
        of its rim), as (û_x, û_y, gap m) from its centre toward the nearest occupied cell of
        each of ``bins`` bearings; the gap is to the cell's near edge (centre less half a
        cell)."""
        grid = self._grid
        if grid is None or grid.center_cell is None or self._di.size == 0:
            return []
        # (``nonzero()[0]``: np.flatnonzero's answer on a 1-D array without its Python-level
        # ravel; nothing occupied near on most steps, found by one count)
        held = grid.cv_flat.take(self._flat) >= self._occupied_cv
        if not np.count_nonzero(held):
            return []
        occ = held.nonzero()[0]
        cs = grid.cell_size_m
        ci, cj = grid.center_cell
        dx = (ci + self._di.take(occ) + 0.5) * cs - x_m
        dy = (cj + self._dj.take(occ) + 0.5) * cs - y_m
        dist = np.hypot(dx, dy)
        gap = dist - self.radius_m - 0.5 * cs
        near = gap < self.params.orca.obstacle_reach_m
        if not np.count_nonzero(near):
            return []
        dx, dy, dist, gap = dx[near], dy[near], dist[near], gap[near]
        b = np.floor((np.arctan2(dy, dx) + math.pi) / (2.0 * math.pi) * bins).astype(np.intp)
        b = np.minimum(b, bins - 1)
        # per bin, in bin order, its nearest cell (the first of equal gaps): a stable sort by
        # gap within bin, each bin's first
        order = np.lexsort((gap, b))
        bs = b[order]
        first = order[np.concatenate(([True], bs[1:] != bs[:-1])).nonzero()[0]]
        out = []
        for ex, ey, ed, eg in zip(
            dx[first].tolist(),
            dy[first].tolist(),
            dist[first].tolist(),
            gap[first].tolist(),
            strict=True,
        ):
            d = max(ed, 1e-9)
            out.append((ex / d, ey / d, eg))
        return out

    def _moving(self, t_s: float) -> tuple[tuple[float, float, float, float, float], ...]:
        """The moving IR obstacles now (:meth:`pfoa.movers.MoverTracker.discs`), less those
        within a peer's radius + the tracker's gate of a peer: what moves there is the peer
        (its hits beyond the mask, a pose estimate a little off).  Computed once for a time
        while neither the tracker nor the peers change (the stopping cap and the velocity
        layer both ask within a step)."""
        if self._movers is None:
            return ()
        now = self._moving_now
        if now is not None and now[0] == t_s:
            return now[1]
        out = self._movers.discs(t_s)
        if out and self._discs:  # (no peer: every disc is kept)
            gate = self.params.movers.gate_m
            out = tuple(
                m
                for m in out
                if all(
                    math.hypot(m[0] - qx, m[1] - qy) > qr + gate for qx, qy, _, _, qr in self._discs
                )
            )
        self._moving_now = (t_s, out)
        return out

    def moving_within(self, x_m: float, y_m: float, t_s: float, reach_m: float) -> bool:
        """Whether a peer or a moving IR obstacle (:meth:`_moving`) is within ``reach_m`` of the
        robot's surface (surface to surface)."""
        moving = self._moving(t_s)
        if not (moving or self._discs):
            return False
        rad = self.radius_m
        for discs in (self._discs, moving):  # (any() over a generator, without the generator)
            for qx, qy, _, _, qr in discs:
                if hypot(qx - x_m, qy - y_m) - (rad + qr) <= reach_m:
                    return True
        return False

    def velocity(
        self,
        ctx: StepContext,
        pref_vx: float,
        pref_vy: float,
        f_rep: tuple[float, float] = (0.0, 0.0),
    ) -> tuple[float, float]:
        """The velocity nearest to the preferred one that keeps clear of this step's peers
        (:func:`pfoa.orca.orca_velocity`, from the robot's position and last command in
        ``ctx``) and never runs into what the certainty grid holds (:meth:`obstacles`; the
        peers are kept out of it); the preferred one itself when there is no peer.  A side
        chosen for a peer (by its id) is kept while the encounter lasts
        (:func:`pfoa.orca.encounter_side`).  With a peer within
        ``PeerParams.smoothing_range_m``, the preferred velocity first goes through the stage's
        velocity lag (``PeerParams.smoothing_s``, for a planner without its own; ``f_rep``: the
        step's F'_rep, the lag never delays backing off)."""
        movers = self._moving(ctx.t_s)
        if not self._discs and not movers:
            return pref_vx, pref_vy
        orca, mp = self.params.orca, self.params.movers
        peers, discs = self._peers, self._discs
        committed = self._sides  # none committed: orca_velocity's default, every side 0
        known = [committed.get(p.id, 0) if p.id else 0 for p in peers] if committed else None
        # each peer's and mover's gap, surface to surface less the layer's margin, once
        x, y, rad, margin = ctx.x_m, ctx.y_m, self.radius_m, orca.margin_m
        gaps = [math.hypot(qx - x, qy - y) - (rad + qr + margin) for qx, qy, _, _, qr in discs]
        # what the grid holds only counts with a peer in range (orca_velocity's own test)
        in_range = any(g <= orca.range_m for g in gaps) or any(
            math.hypot(qx - x, qy - y) - (rad + qr + margin) <= orca.range_m
            for qx, qy, _, _, qr in movers
        )
        seen = self.obstacles(x, y) if in_range else []
        near = self.params.smoothing_range_m
        if any(g <= near for g in gaps):  # a peer near: the lag (a mover alone is fled undelayed)
            pref_vx, pref_vy = self._lag.apply((pref_vx, pref_vy), ctx.v_prev, f_rep, ctx.dt_s)
        vx, vy, _, sides = orca_velocity(
            ctx.x_m,
            ctx.y_m,
            ctx.v_prev[0],
            ctx.v_prev[1],
            self.radius_m,
            pref_vx,
            pref_vy,
            discs,
            orca,
            self.max_speed_mps,
            ctx.dt_s,
            known,
            seen,
            movers,
            (mp.responsibility, mp.margin_m, mp.horizon_s),
            ctx.goal_dist_m,
            gaps,
        )
        self._sides = (
            {p.id: k for p, k in zip(peers, sides, strict=True) if p.id and k} if any(sides) else {}
        )
        return vx, vy


Disc = tuple[float, float, float, float, float]


def _floats(a: FloatArray | list[float]) -> list[float]:
    """The values as a list of Python floats: a list as it is (the planner hands the step's
    readings and ray directions over once converted), an array by ``tolist`` (the same
    floats)."""
    return a if type(a) is list else np.asarray(a).tolist()


def fit_disc(disc: Disc, hits: Sequence[tuple[float, float, bool]], gate_m: float) -> Disc:
    """A disc (x, y, vx, vy, r) moved so that its rim passes through the IR hits near it.

    A hit h whose residual e = r − |c − h| (c the disc's centre; e > 0: the disc reaches past
    the hit) is within ±``gate_m`` is taken as a point of the rim.  With n̂ = (c − h)/|c − h|
    per hit, one Gauss–Newton step of the fixed-radius fit min Σ(r − |c + δ − h|)² moves c by
    δ = (Σ n̂n̂ᵀ + λI)⁻¹ Σ e·n̂ (λ = 10⁻³, so that a single hit moves c along its own n̂ only),
    its length capped at ``gate_m`` (no hit it uses is farther off the rim; two hits on a short
    arc leave the step across their normals ill-conditioned).
    A hit flagged True (a reading at the sensor's minimum range: "this near or nearer") may
    only bring the disc closer: inside the disc (e > 0) it is left out.  No hit near it: the
    disc unchanged."""
    qx, qy, vx, vy, qr = disc
    a11 = a12 = a22 = b1 = b2 = 0.0
    for hx, hy, clamped in hits:
        ex, ey = qx - hx, qy - hy
        dist = hypot(ex, ey)
        e = qr - dist
        # (a clamped hit inside the disc agrees with it: it neither pushes nor holds it)
        if abs(e) > gate_m or dist <= 1e-9 or (clamped and e > 0.0):
            continue
        nx, ny = ex / dist, ey / dist
        a11, a12, a22 = a11 + nx * nx, a12 + nx * ny, a22 + ny * ny
        b1, b2 = b1 + e * nx, b2 + e * ny
    if a11 + a22 <= 0.0:
        return disc
    a11, a22 = a11 + 1e-3, a22 + 1e-3
    det = a11 * a22 - a12 * a12
    dx, dy = (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det
    step = hypot(dx, dy)
    if step > gate_m:  # hits on a short arc: the step across their normals is ill-conditioned
        dx, dy = dx * (gate_m / step), dy * (gate_m / step)
    return (qx + dx, qy + dy, vx, vy, qr)


def _rim_residual(disc: Disc, hit: tuple[float, float, bool]) -> float:
    """:func:`fit_disc`'s residual e = r − |c − h| of a hit (0 for a clamped hit inside)."""
    e = disc[4] - hypot(disc[0] - hit[0], disc[1] - hit[1])
    return min(e, 0.0) if hit[2] else e
