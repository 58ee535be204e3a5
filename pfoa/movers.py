"""Moving obstacles from the robot's own IR: hits where earlier rays saw free space.

A robot that publishes no pose (a scripted mover, an opponent) is seen only by the IR rays.
The certainty grid treats what they see as static, and the potential field (eq. 8) repels from
where the obstacle *is*: an obstacle that drives at the robot pushes it back at the speed the
balance of forces allows, not at the speed needed to get out of the way.  This module tells the
moving hits from the static ones and turns them into tracked discs with a velocity, which the
reciprocal velocity layer (:mod:`pfoa.orca`) avoids like a peer that does not reciprocate
(the robot takes the whole avoidance).

**A moving hit.**  The tracker remembers the last ``memory_s`` of rays (origin on the rim,
direction, how far each read; a ray with nothing within d_max reads d_max).  An earlier ray
*looked at* a hit point P when P lies within ``lateral_m`` of its line, in front of its origin,
and the ray reached at least P's distance along it less ``beyond_m``; it *passed* P when it
reached ``beyond_m`` beyond P.  P is a moving hit when at least ``min_passes`` earlier rays
passed it and they are at least ``pass_fraction`` of the rays that looked at it: space seen free
is now occupied.  A wall's hits are looked at by rays that ended on it (a dropout or a noisy long
reading passes it now and then, well under the fraction); an obstacle that drives into view is
where rays went through a moment ago.

**Tracks.**  Each moving hit is a disc of ``radius_m`` behind the hit (centre P + r·û).  The
centres of a step are merged within ``gate_m`` and assigned to the nearest track predicted
within ``gate_m`` (any finite hit near a live track keeps it: once tracked, the obstacle's hits
are its own, moving or not); a track keeps the centres of the last ``fit_window_s`` and its
velocity is their least-squares slope (once they span ``min_span_s``; capped at
``max_speed_mps``).  A track unseen for ``timeout_s`` is dropped.  Only tracks faster than
``min_speed_mps`` and fed a moving hit within the last ``timeout_s`` are handed on: a slow or
standing one is left to the grid and eq. 8, and so is one that only standing hits feed — a
wall's hits, sliding along it as the robot drives, after a ray grazing past the wall's end made
one of them look moving (all the hits are tested, those near a track too).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from pfoa.validation import require_finite

__all__ = ["MoverParams", "MoverTracker", "moving_hits"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
ComplexArray = npt.NDArray[np.complex128]

_RING = 64  # steps of rays kept at most (the memory is ``memory_s``; 64 steps: 1.6 s at 40 Hz)


@dataclass(frozen=True, slots=True)
class MoverParams:
    """Parameters of the moving-obstacle estimate (none is in the PFOA paper).

    - ``enabled``: on (moving IR obstacles are avoided in velocity space) or off.
    - ``memory_s``, ``lateral_m``, ``beyond_m``, ``min_passes``, ``pass_fraction``, ``reach_m``:
      what a moving hit is (module docstring); only hits within ``reach_m`` of the rim count.
    - ``radius_m``: a moving obstacle is taken as a disc of this radius (a robot's).
    - ``gate_m``, ``fit_window_s``, ``min_span_s``, ``timeout_s``, ``max_speed_mps``,
      ``min_speed_mps``: the tracks.
    - ``responsibility``: the robot's share of the avoidance (1: the obstacle does not avoid).
    - ``margin_m``, ``horizon_s``: the velocity layer's margin added to the radii and its time
      horizon against a moving obstacle (:func:`pfoa.orca.orca_half_plane`).
    """

    enabled: bool = True
    memory_s: float = 1.0
    lateral_m: float = 0.06
    beyond_m: float = 0.10
    min_passes: int = 2
    pass_fraction: float = 0.25
    reach_m: float = 1.5
    radius_m: float = 0.20
    gate_m: float = 0.35
    fit_window_s: float = 0.6
    min_span_s: float = 0.2
    timeout_s: float = 0.4
    max_speed_mps: float = 0.6
    min_speed_mps: float = 0.1
    responsibility: float = 1.0
    margin_m: float = 0.10
    horizon_s: float = 1.0

    def __post_init__(self) -> None:
        require_finite(
            self,
            (
                "memory_s",
                "lateral_m",
                "beyond_m",
                "reach_m",
                "radius_m",
                "gate_m",
                "fit_window_s",
                "min_span_s",
                "timeout_s",
                "max_speed_mps",
                "horizon_s",
            ),
            strict=True,
        )
        require_finite(self, ("min_speed_mps", "margin_m"), strict=False)
        if not (0.0 <= self.pass_fraction <= 1.0):
            raise ValueError(
                f"MoverParams.pass_fraction must be in [0, 1], got {self.pass_fraction!r}"
            )
        if not (0.0 < self.responsibility <= 1.0):
            raise ValueError(
                f"MoverParams.responsibility must be in (0, 1], got {self.responsibility!r}"
            )
        if not isinstance(self.enabled, bool) or not isinstance(self.min_passes, int):
            raise ValueError("MoverParams.enabled must be a bool, min_passes an int")


def moving_hits(
    hx: FloatArray,
    hy: FloatArray,
    ox: FloatArray,
    oy: FloatArray,
    ux: FloatArray,
    uy: FloatArray,
    reach: FloatArray,
    params: MoverParams,
) -> BoolArray:
    """Per hit point (hx, hy): a moving hit against the remembered rays — origin (ox, oy),
    unit direction (ux, uy), how far each reached — by the module's rule: with s the distance
    of P along a ray and ℓ its distance from the ray's line, the ray looked at P when s > 0,
    ℓ ≤ ``lateral_m`` and reach ≥ s − ``beyond_m``; it passed P when also reach ≥ s +
    ``beyond_m``; moving: passes ≥ ``min_passes`` and passes ≥ ``pass_fraction`` × looks."""
    return _moving(hx + 1j * hy, ox + 1j * oy, ux - 1j * uy, reach, params)


def _moving(
    h: ComplexArray, o: ComplexArray, u_conj: ComplexArray, reach: FloatArray, params: MoverParams
) -> BoolArray:
    """:func:`moving_hits` on complex points (x + iy; the rays' directions conjugated): with
    d = h − o, d·ū = s − iℓ' (s = d·û exactly as in the real form, |ℓ'| = ℓ), one product for
    both."""
    if h.size == 0 or o.size == 0:
        return np.zeros(h.shape, dtype=np.bool_)
    # the rays may come as any array (the tracker's: steps × rays); each hit against all
    axes = tuple(range(1, o.ndim + 1))
    r = h.reshape(h.shape + (1,) * o.ndim) - o
    r *= u_conj
    s = r.real
    b = params.beyond_m
    looked = s > 0.0
    looked &= np.abs(r.imag) <= params.lateral_m
    lim = s - b
    looked &= reach >= lim
    passed = reach >= np.add(s, b, out=lim)
    passed &= looked
    n_look = looked.sum(axis=axes)  # the counts (np.count_nonzero's, at half its overhead)
    n_pass = passed.sum(axis=axes)
    # passes ≥ min_passes and ≥ pass_fraction × looks, as one comparison (small integers)
    need = np.maximum(params.pass_fraction * n_look, float(params.min_passes))
    out: BoolArray = n_pass >= need
    return out


@dataclass
class _Track:
    t_s: list[float] = field(default_factory=list)
    x_m: list[float] = field(default_factory=list)
    y_m: list[float] = field(default_factory=list)
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    moved_s: float = -math.inf  # when a moving hit last fed it

    def predict(self, t_s: float) -> tuple[float, float]:
        dt = t_s - self.t_s[-1]
        return self.x_m[-1] + self.vx_mps * dt, self.y_m[-1] + self.vy_mps * dt

    def add(self, t_s: float, x_m: float, y_m: float, params: MoverParams) -> None:
        self.t_s.append(t_s)
        self.x_m.append(x_m)
        self.y_m.append(y_m)
        while self.t_s[0] < t_s - params.fit_window_s:
            del self.t_s[0], self.x_m[0], self.y_m[0]
        if self.t_s[-1] - self.t_s[0] < params.min_span_s:  # (float64 either way)
            self.vx_mps = self.vy_mps = 0.0
            return
        t = np.asarray(self.t_s)
        tc = t - t.mean()
        den = float(tc @ tc)
        vx = float(tc @ np.asarray(self.x_m)) / den
        vy = float(tc @ np.asarray(self.y_m)) / den
        speed = math.hypot(vx, vy)
        if speed > params.max_speed_mps:
            vx, vy = vx * params.max_speed_mps / speed, vy * params.max_speed_mps / speed
        self.vx_mps, self.vy_mps = vx, vy


class MoverTracker:
    """The rays of the last ``memory_s`` and the tracks of moving IR obstacles."""

    def __init__(self, params: MoverParams, robot_radius_m: float, max_range_m: float) -> None:
        self.params = params
        self.robot_radius_m = float(robot_radius_m)
        self.max_range_m = float(max_range_m)
        # the remembered rays, a ring of steps × (origin (x + iy), conjugated direction, reach
        # (the real part; a ray left out reaches −inf: it never looked at anything)) × rays;
        # each step's time
        self._ring: ComplexArray = np.zeros((_RING, 3, 0), dtype=np.complex128)
        self._ring_t: FloatArray = np.full(_RING, -math.inf)
        self._next = 0
        self._tracks: list[_Track] = []

    def reset(self) -> None:
        self._ring_t[:] = -math.inf
        self._next = 0
        self._tracks = []

    def update(
        self,
        t_s: float,
        ranges_m: FloatArray,
        x_m: float,
        y_m: float,
        u: ComplexArray,
        skip: BoolArray | None = None,
    ) -> None:
        """One step's readings (``u``: the field-frame ray directions as complex numbers;
        ``skip``: rays whose hit is a peer's body, which neither count as hits nor are
        remembered)."""
        p = self.params
        finite = np.isfinite(ranges_m)
        o = complex(x_m, y_m) + self.robot_radius_m * u  # the sensors on the rim
        use = finite & (ranges_m <= p.reach_m)
        if skip is not None:
            use &= ~skip
        idx = np.flatnonzero(use)
        if idx.size or self._tracks:
            self._tracks = [tr for tr in self._tracks if tr.t_s[-1] >= t_s - p.timeout_s]
            centres: list[tuple[float, float, bool]] = []
            if idx.size:
                ui = u[idx]
                h = o[idx] + ranges_m[idx] * ui
                c = h + p.radius_m * ui
                cx, cy = c.real.tolist(), c.imag.tolist()
                best = [self._nearest(t_s, a, b) for a, b in zip(cx, cy, strict=True)]
                # every hit is tested against the remembered rays: a hit near a live track is
                # the track's, moving or not, but only a moving one keeps it alive
                need = list(range(len(best)))
                moving = [False] * len(best)
                if need and self._ring.shape[2] == ranges_m.size:
                    recent = self._ring_t > t_s - p.memory_s
                    if recent.any():
                        mem = self._ring[recent]
                        hit = h if len(need) == len(best) else h[need]
                        got = _moving(hit, mem[:, 0], mem[:, 1], mem[:, 2].real, p)
                        for k, m in zip(need, got.tolist(), strict=True):
                            moving[k] = m
                centres = list(zip(cx, cy, moving, strict=True))
                self._associate(t_s, centres, best)
            else:
                self._associate(t_s, [], [])
        if self._ring.shape[2] != ranges_m.size:
            self._ring = np.zeros((_RING, 3, ranges_m.size), dtype=np.complex128)
            self._ring_t[:] = -math.inf
        row = self._ring[self._next]
        row[0] = o
        np.conjugate(u, out=row[1])
        reach = np.where(finite, ranges_m, self.max_range_m)
        row[2] = reach if skip is None else np.where(skip, -math.inf, reach)
        self._ring_t[self._next] = t_s
        self._next = (self._next + 1) % _RING

    def _nearest(self, t_s: float, cx: float, cy: float) -> int:
        """The live track whose prediction is nearest to (cx, cy) within ``gate_m`` (the last
        of equals), −1 for none."""
        best, best_d = -1, self.params.gate_m
        for k, tr in enumerate(self._tracks):
            px, py = tr.predict(t_s)
            d = math.hypot(cx - px, cy - py)
            if d <= best_d:
                best, best_d = k, d
        return best

    def _associate(
        self, t_s: float, centres: list[tuple[float, float, bool]], best: list[int]
    ) -> None:
        """The step's centres (x, y, moving) to the live tracks (``best``: each one's
        :meth:`_nearest`, −1 for none) or, moving, to new tracks merged within ``gate_m``."""
        p = self.params
        groups: dict[int, list[tuple[float, float]]] = {}
        new: list[list[tuple[float, float]]] = []
        for (cx, cy, moving), k in zip(centres, best, strict=True):
            if k >= 0:
                groups.setdefault(k, []).append((cx, cy))
                if moving:
                    self._tracks[k].moved_s = t_s
            elif moving:
                for g in new:
                    if math.hypot(cx - g[0][0], cy - g[0][1]) <= p.gate_m:
                        g.append((cx, cy))
                        break
                else:
                    new.append([(cx, cy)])
        for k, pts in groups.items():
            n = len(pts)
            self._tracks[k].add(t_s, sum(a for a, _ in pts) / n, sum(b for _, b in pts) / n, p)
        for pts in new:
            tr = _Track()
            n = len(pts)
            tr.add(t_s, sum(a for a, _ in pts) / n, sum(b for _, b in pts) / n, p)
            tr.moved_s = t_s
            self._tracks.append(tr)

    def discs(self, t_s: float) -> tuple[tuple[float, float, float, float, float], ...]:
        """The moving obstacles now, (x, y, vx, vy, radius): tracks faster than
        ``min_speed_mps``, moved on at their velocity since last seen."""
        p = self.params
        out = []
        for tr in self._tracks:
            if tr.moved_s < t_s - p.timeout_s:  # fed only by standing hits of late
                continue
            if math.hypot(tr.vx_mps, tr.vy_mps) < p.min_speed_mps:
                continue
            x, y = tr.predict(t_s)
            out.append((x, y, tr.vx_mps, tr.vy_mps, p.radius_m))
        return tuple(out)
