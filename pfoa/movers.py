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
are its own, moving or not).  A track unseen for ``timeout_s`` is dropped.  Only tracks faster
than ``min_speed_mps``, fed for ``min_span_s`` and fed a moving hit within the last
``timeout_s`` are handed on: a slow or standing one is left to the grid and eq. 8, and so is one
that only standing hits feed — a wall's hits, sliding along it as the robot drives, after a ray
grazing past the wall's end made one of them look moving (all the hits are tested, those near
a track too).

**A track's position and velocity** (``velocity_filter``, on) come from a constant-velocity
Kalman filter of (x, y, vx, vy) (white acceleration of spectral density q,
``accel_noise_m2ps3``), born at its first centre at rest with speed uncertainty
``birth_speed_sigma_mps``, and corrected by each of its hits in turn.  One ray sees a mover at
a time (9 rays 40° apart), and the axis centre P + r·û is wrong *across* the ray by up to r: a
disc crossing a ray's beam keeps its centres on the ray's line while they jump sideways from
ray to ray, which a slope over the centres turns into velocity.  What one hit does say is that
the disc's rim passes through it, |c − P| = r: with ``rim_update`` each hit whose track
predicts the centre behind it ((c − P)·û > 0) corrects the filter in that one dimension
(σ ``radial_sigma_m``), so the centre slides round the hit as the constant-velocity motion of
the hits over time says; a hit the prediction is in front of corrects it by its axis centre
with an error of ``radial_sigma_m`` along the ray and ``lateral_sigma_m`` across it.  Off, a
track keeps the step centres of the last ``fit_window_s`` and its velocity is their
least-squares slope (once they span ``min_span_s``), its position the last centre; either way
the speed is capped at ``max_speed_mps``.  Measured with ``benchmarks/tracker_error.py``
(docs/results.md §9.40).

**The sensor's floor.**  A surface nearer than the IR sensor's minimum range d_min reads d_min:
such a reading says "this near or nearer", a bound, not a measurement.  A hit that reads d_min
(or less) and goes to a live track whose constant-velocity prediction puts the centre nearer
along the ray than d_min + r (s_pred = (ĉ_pred − o)·û, o the sensor on the rim) takes the
prediction's depth: its centre is o + clamp(s_pred, r, d_min + r)·û, on the ray as every centre
(at s = r the surface touches the rim; nothing rigid comes nearer).  A clamped hit without a
track, or whose prediction is no nearer, is placed at d_min as any hit (``floor_bound``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from pfoa.fields import ParamGroup, param
from pfoa.sums import pairwise_sum

__all__ = ["MoverParams", "MoverTracker", "moving_hits"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
ComplexArray = npt.NDArray[np.complex128]
_Pt = tuple[float, float, float, float]  # a centre (x, y) and its ray's direction (ux, uy)

_RING = 64  # steps of rays kept at most (the memory is ``memory_s``; 64 steps: 1.6 s at 40 Hz)
_ROWS = 4 * _RING  # steps the memory's arrays hold before their last _RING move to the front
# the moving-hit test counts in Python up to this many (hit, ray) pairs near a ray's line, in
# numpy over the whole array beyond (the counts are the same; the cheaper way is taken)
_FEW_PAIRS = 32


@dataclass(frozen=True, slots=True)
class MoverParams(ParamGroup):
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
    - ``floor_bound``: a reading at the sensor's minimum range is a bound on a tracked
      obstacle's depth along the ray, not a measurement (module docstring), or off.
    - ``velocity_filter``: a track's position and velocity from a constant-velocity Kalman
      filter of its hits (on; module docstring), or the least-squares slope of its step
      centres over ``fit_window_s`` (off).  The filter's white acceleration
      (``accel_noise_m2ps3``, spectral density q), a hit's error along its ray
      (``radial_sigma_m``) and an axis centre's across it (``lateral_sigma_m``), a new
      track's speed (``birth_speed_sigma_mps``); ``rim_update``: each hit a point on the rim
      (on) or its axis centre (off).
    """

    enabled: bool = param(True, "switch")
    memory_s: float = param(1.0, "positive")
    lateral_m: float = param(0.06, "positive")
    beyond_m: float = param(0.10, "positive")
    min_passes: int = param(2, "positive_count")
    pass_fraction: float = param(0.25, "fraction")
    reach_m: float = param(1.5, "positive")
    radius_m: float = param(0.20, "positive")
    gate_m: float = param(0.35, "positive")
    fit_window_s: float = param(0.6, "positive")
    min_span_s: float = param(0.2, "positive")
    timeout_s: float = param(0.4, "positive")
    max_speed_mps: float = param(0.6, "positive")
    min_speed_mps: float = param(0.1, "non_negative")
    responsibility: float = param(1.0, "share")
    margin_m: float = param(0.10, "non_negative")
    horizon_s: float = param(1.0, "positive")
    floor_bound: bool = param(True, "switch")
    velocity_filter: bool = param(True, "switch")
    accel_noise_m2ps3: float = param(0.05, "positive")
    radial_sigma_m: float = param(0.06, "positive")
    lateral_sigma_m: float = param(0.2, "positive")
    birth_speed_sigma_mps: float = param(0.3, "positive")
    rim_update: bool = param(True, "switch")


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
    """:func:`moving_hits` on complex points (x + iy; the rays' directions conjugated), as an
    array of ``h``'s shape (:func:`_moving_flags`; the rays of any shape, flattened)."""
    o, u_conj, reach = o.reshape(-1), u_conj.reshape(-1), reach.reshape(-1)
    flags = _moving_flags(h.reshape(-1).tolist(), o, u_conj, reach, params)
    return np.array(flags, dtype=np.bool_).reshape(h.shape)


def _moving_flags(
    h: list[complex], o: ComplexArray, u_conj: ComplexArray, reach: FloatArray, params: MoverParams
) -> list[bool]:
    """:func:`moving_hits` per hit of ``h``: with d = h − o, d·ū = s − iℓ' (s = d·û
    exactly as in the real form, |ℓ'| = ℓ), one product for both.  The rays come as flat arrays
    (the tracker's: its memory's newest steps, one slice); each hit is tested against all of
    them (the counts do not depend on the rays' order).

    Only the (hit, ray) pairs with ℓ ≤ ``lateral_m`` can count.  When they are few (a moving
    robot: rays from elsewhere seldom pass within a few centimetres of a hit) their tests s > 0,
    reach ≥ s ∓ ``beyond_m`` and the counts are done in Python floats on them alone; when there
    are many (a standing robot: its sensor's earlier rays all end on the same hit) over the
    whole hits × rays array in numpy.  Both are the same IEEE subtractions, additions and
    comparisons, so the counts are the same either way.
    """
    n = len(h)
    if not (n and o.size):
        return _pass_rule([0] * n, [0] * n, params)
    # hits × rays (one hit: its row alone, the same subtractions without the outer's set-up)
    r = (h[0] - o)[None, :] if n == 1 else np.subtract.outer(h, o)
    r *= u_conj
    near = np.abs(r.imag) <= params.lateral_m
    pairs = near.reshape(-1).nonzero()[0]  # hit k · rays + ray j
    b = params.beyond_m
    if pairs.shape[0] > _FEW_PAIRS:
        s = r.real
        looked = near
        looked &= s > 0.0
        lim = s - b
        looked &= reach >= lim
        np.add(s, b, out=lim)
        passed = reach >= lim
        passed &= looked
        return _pass_rule(looked.sum(axis=1).tolist(), passed.sum(axis=1).tolist(), params)
    looks, passes = [0] * n, [0] * n
    m = reach.shape[0]
    # each pair's s and reach read as Python floats (``item``, with r's flat index: the same
    # values as a gather)
    rf, reach_at = r.item, reach.item
    for f in pairs.tolist():
        sk = rf(f).real
        if sk > 0.0:
            e = reach_at(f % m)
            if e >= sk - b:  # looked
                i = f // m
                looks[i] += 1
                if e >= sk + b:  # passed
                    passes[i] += 1
    return _pass_rule(looks, passes, params)


def _pass_rule(looks: list[int], passes: list[int], params: MoverParams) -> list[bool]:
    """Moving: passes ≥ ``min_passes`` and ≥ ``pass_fraction`` × looks (the same IEEE product
    and comparisons of small integers as numpy's; p ≥ max(a, b) as p ≥ b and p ≥ a, neither a
    NaN)."""
    frac, least = params.pass_fraction, float(params.min_passes)
    return [p >= least and p >= frac * k for k, p in zip(looks, passes, strict=True)]


def _nearest(pred: list[tuple[float, float]], cx: float, cy: float, gate_m: float) -> int:
    """The live track whose prediction (``pred``: each track's, in order) is nearest to
    (cx, cy) within ``gate_m`` (the last of equals), −1 for none."""
    best, best_d = -1, gate_m
    for k, (px, py) in enumerate(pred):
        d = math.hypot(cx - px, cy - py)
        if d <= best_d:
            best, best_d = k, d
    return best


@dataclass
class _Track:
    t_s: list[float] = field(default_factory=list)
    x_m: list[float] = field(default_factory=list)
    y_m: list[float] = field(default_factory=list)
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    moved_s: float = -math.inf  # when a moving hit last fed it

    @property
    def last_s(self) -> float:
        """When a hit last fed it."""
        return self.t_s[-1]

    def ready(self, params: MoverParams) -> bool:
        """Always: until its window spans ``min_span_s`` the slope is 0, slower than any
        ``min_speed_mps`` > 0, so :meth:`MoverTracker.discs` holds it back as slow (with
        ``min_speed_mps`` 0 it is handed on at once, at rest; a filter track waits)."""
        return True

    def predict(self, t_s: float) -> tuple[float, float]:
        dt = t_s - self.t_s[-1]
        return self.x_m[-1] + self.vx_mps * dt, self.y_m[-1] + self.vy_mps * dt

    def feed(self, t_s: float, pts: list[_Pt], p: MoverParams) -> None:
        """A step's centres (x, y and the ray's direction ux, uy) of this track: their mean
        added to the slope's window."""
        n = len(pts)
        if n == 1:  # sum() of one float is 0.0 + it (a −0.0 becomes 0.0); x / 1 is x
            self.add(t_s, 0.0 + pts[0][0], 0.0 + pts[0][1], p)
            return
        self.add(t_s, sum(a[0] for a in pts) / n, sum(a[1] for a in pts) / n, p)

    def add(self, t_s: float, x_m: float, y_m: float, params: MoverParams) -> None:
        self.t_s.append(t_s)
        self.x_m.append(x_m)
        self.y_m.append(y_m)
        while self.t_s[0] < t_s - params.fit_window_s:
            del self.t_s[0], self.x_m[0], self.y_m[0]
        if self.t_s[-1] - self.t_s[0] < params.min_span_s:  # (float64 either way)
            self.vx_mps = self.vy_mps = 0.0
            return
        vx, vy = _slope(self.t_s, self.x_m, self.y_m)
        speed = math.hypot(vx, vy)
        if speed > params.max_speed_mps:
            vx, vy = vx * params.max_speed_mps / speed, vy * params.max_speed_mps / speed
        self.vx_mps, self.vy_mps = vx, vy


class _FilterTrack:
    """A track as a constant-velocity Kalman filter of (x, y, vx, vy) (module docstring):
    covariance ``cov``, the 4 × 4 P row-major as a flat tuple (P₀₀, P₀₁, …, P₃₃).

    The predict and the updates are written out entry by entry in Python floats (a call on a
    4 × 4 array, numpy's or a list's loop, costs more than its few multiplications): each entry
    by the same operations in the same order as the row-by-row form they replaced, so the bits
    are its bits (``tests/pfoa/test_movers_filter.py`` pins them).  All 16 entries are kept:
    that form's rounding leaves P a last bit off symmetric (after the predict P₀₁ is
    (P₀₁ + dt P₂₁) + dt (P₀₃ + dt P₂₃), P₁₀ is (P₁₀ + dt P₃₀) + dt (P₁₂ + dt P₃₂)), and the
    filter's outputs carry those bits."""

    __slots__ = ("born_s", "cov", "moved_s", "seen_s", "vx_mps", "vy_mps", "x_m", "y_m")

    def __init__(self, t_s: float, pts: list[_Pt], p: MoverParams) -> None:
        """Born at rest at the first centre z₀ (ray û₀): x = (z₀, 0, 0), P = [[R(û₀), 0],
        [0, σ_v² I]] (R: :func:`_centre_cov`, σ_v ``birth_speed_sigma_mps``), then corrected
        by the step's other centres in turn."""
        x, y, ux, uy = pts[0]
        self.born_s = self.seen_s = t_s
        self.moved_s = -math.inf
        self.x_m, self.y_m, self.vx_mps, self.vy_mps = x, y, 0.0, 0.0
        r11, r12, r22 = _centre_cov(ux, uy, p)
        sv = p.birth_speed_sigma_mps**2
        # P = [[R, 0], [0, σ_v² I]]
        # fmt: off
        self.cov: tuple[float, ...] = (
            r11, r12, 0.0, 0.0,
            r12, r22, 0.0, 0.0,
            0.0, 0.0, sv, 0.0,
            0.0, 0.0, 0.0, sv,
        )
        # fmt: on
        for q in pts[1:]:
            self._correct(q, p)
        self._cap(p)

    @property
    def last_s(self) -> float:
        return self.seen_s

    def ready(self, params: MoverParams) -> bool:
        """Fed for at least ``min_span_s`` (as the slope needs its window to span it)."""
        return self.seen_s - self.born_s >= params.min_span_s

    def predict(self, t_s: float) -> tuple[float, float]:
        dt = t_s - self.seen_s
        return self.x_m + self.vx_mps * dt, self.y_m + self.vy_mps * dt

    def feed(self, t_s: float, pts: list[_Pt], p: MoverParams) -> None:
        """Predict to ``t_s`` (x ← F x, P ← F P Fᵀ + Q, F = [[I, dt·I], [0, I]], Q the white
        acceleration's [[q dt³/3, q dt²/2], [q dt²/2, q dt]] per axis), then correct by each
        of the step's centres in turn."""
        dt = t_s - self.seen_s
        if dt > 0.0:
            self.x_m += self.vx_mps * dt
            self.y_m += self.vy_mps * dt
            a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23, a30, a31, a32, a33 = (
                self.cov
            )
            # F P: rows 0, 1 gain dt × rows 2, 3; (F P) Fᵀ: then columns 0, 1 gain dt ×
            # columns 2, 3 (b = F P's entries 02, 03, 12, 13, which the columns 0, 1 add)
            b02, b03 = a02 + dt * a22, a03 + dt * a23
            b12, b13 = a12 + dt * a32, a13 + dt * a33
            q = p.accel_noise_m2ps3
            q3, q2, q1 = q * dt**3 / 3.0, q * dt * dt / 2.0, q * dt
            # + Q: q dt³/3 on 00, 11; q dt²/2 on 02, 20, 13, 31; q dt on 22, 33
            # fmt: off
            self.cov = (
                a00 + dt * a20 + dt * b02 + q3, a01 + dt * a21 + dt * b03, b02 + q2, b03,
                a10 + dt * a30 + dt * b12, a11 + dt * a31 + dt * b13 + q3, b12, b13 + q2,
                a20 + dt * a22 + q2, a21 + dt * a23, a22 + q1, a23,
                a30 + dt * a32, a31 + dt * a33 + q2, a32, a33 + q1,
            )
            # fmt: on
            self.seen_s = t_s
        for pt in pts:
            self._correct(pt, p)
        self._cap(p)

    def _correct(self, pt: _Pt, p: MoverParams) -> None:
        """The update by one centre z (H = [I, 0]): S = P₀₀ + R, K = P Hᵀ S⁻¹,
        x ← x + K (z − H x), P ← P − K H P; with ``rim_update``, when the estimate is behind
        the hit h = z − r·û, by the hit on the rim instead (:meth:`_rim`)."""
        zx, zy, ux, uy = pt
        if p.rim_update:
            hx, hy = zx - p.radius_m * ux, zy - p.radius_m * uy
            dx, dy = self.x_m - hx, self.y_m - hy
            if dx * ux + dy * uy > 0.0:
                self._rim(dx, dy, p)
                return
        r11, r12, r22 = _centre_cov(ux, uy, p)
        a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23, a30, a31, a32, a33 = self.cov
        # S = H P Hᵀ + R (2 × 2, symmetric), S⁻¹ by its adjugate over det S
        s11, s12, s22 = a00 + r11, a01 + r12, a11 + r22
        det = s11 * s22 - s12 * s12
        i11, i12, i22 = s22 / det, -s12 / det, s11 / det
        ex, ey = zx - self.x_m, zy - self.y_m
        # K = P Hᵀ S⁻¹: row i is (P_i0, P_i1) S⁻¹
        g00, g01 = a00 * i11 + a01 * i12, a00 * i12 + a01 * i22
        g10, g11 = a10 * i11 + a11 * i12, a10 * i12 + a11 * i22
        g20, g21 = a20 * i11 + a21 * i12, a20 * i12 + a21 * i22
        g30, g31 = a30 * i11 + a31 * i12, a30 * i12 + a31 * i22
        # x ← x + K e, e = z − H x
        self.x_m += g00 * ex + g01 * ey
        self.y_m += g10 * ex + g11 * ey
        self.vx_mps += g20 * ex + g21 * ey
        self.vy_mps += g30 * ex + g31 * ey
        # P ← P − K H P: entry ij less K_i0 P_0j + K_i1 P_1j (H P: P's rows 0, 1)
        self.cov = (
            a00 - (g00 * a00 + g01 * a10),
            a01 - (g00 * a01 + g01 * a11),
            a02 - (g00 * a02 + g01 * a12),
            a03 - (g00 * a03 + g01 * a13),
            a10 - (g10 * a00 + g11 * a10),
            a11 - (g10 * a01 + g11 * a11),
            a12 - (g10 * a02 + g11 * a12),
            a13 - (g10 * a03 + g11 * a13),
            a20 - (g20 * a00 + g21 * a10),
            a21 - (g20 * a01 + g21 * a11),
            a22 - (g20 * a02 + g21 * a12),
            a23 - (g20 * a03 + g21 * a13),
            a30 - (g30 * a00 + g31 * a10),
            a31 - (g30 * a01 + g31 * a11),
            a32 - (g30 * a02 + g31 * a12),
            a33 - (g30 * a03 + g31 * a13),
        )

    def _rim(self, dx: float, dy: float, p: MoverParams) -> None:
        """The update by a hit h on the rim, |c − h| = r (one dimension; ``(dx, dy)`` =
        c − h): with n̂ = (c − h)/|c − h|, S = n̂ᵀ P₀₀ n̂ + σ_r², K = P Hᵀ n̂ / S,
        x ← x + K (r − |c − h|), P ← P − K n̂ᵀ H P."""
        dist = math.hypot(dx, dy)
        nx, ny = dx / dist, dy / dist
        a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23, a30, a31, a32, a33 = self.cov
        # k = P Hᵀ n̂ (column i: P_i0 n_x + P_i1 n_y); n̂ᵀ H P = kᵀ only up to P's last-bit
        # asymmetry, and the row-by-row form took kᵀ: so does this
        k0, k1 = a00 * nx + a01 * ny, a10 * nx + a11 * ny
        k2, k3 = a20 * nx + a21 * ny, a30 * nx + a31 * ny
        s = k0 * nx + k1 * ny + p.radial_sigma_m**2
        e = p.radius_m - dist
        g0, g1, g2, g3 = k0 / s, k1 / s, k2 / s, k3 / s  # K = k / S
        self.x_m += g0 * e
        self.y_m += g1 * e
        self.vx_mps += g2 * e
        self.vy_mps += g3 * e
        # P ← P − K kᵀ
        # fmt: off
        self.cov = (
            a00 - g0 * k0, a01 - g0 * k1, a02 - g0 * k2, a03 - g0 * k3,
            a10 - g1 * k0, a11 - g1 * k1, a12 - g1 * k2, a13 - g1 * k3,
            a20 - g2 * k0, a21 - g2 * k1, a22 - g2 * k2, a23 - g2 * k3,
            a30 - g3 * k0, a31 - g3 * k1, a32 - g3 * k2, a33 - g3 * k3,
        )
        # fmt: on

    def _cap(self, p: MoverParams) -> None:
        """v ← v·``max_speed_mps``/|v| when faster (the covariance as it is)."""
        speed = math.hypot(self.vx_mps, self.vy_mps)
        if speed > p.max_speed_mps:
            self.vx_mps *= p.max_speed_mps / speed
            self.vy_mps *= p.max_speed_mps / speed


def _centre_cov(ux: float, uy: float, p: MoverParams) -> tuple[float, float, float]:
    """A centre's covariance on the ray û = (ux, uy): σ_r² û ûᵀ + σ_t² n̂ n̂ᵀ (n̂ ⊥ û), as
    (R₁₁, R₁₂, R₂₂)."""
    a, b = p.radial_sigma_m**2, p.lateral_sigma_m**2
    return a * ux * ux + b * uy * uy, (a - b) * ux * uy, a * uy * uy + b * ux * ux


def _slope(t_s: list[float], x_m: list[float], y_m: list[float]) -> tuple[float, float]:
    """The least-squares slopes of x and y over t: with t_c = t − mean(t), (t_c·x, t_c·y)/t_c·t_c.
    Below 16 points in Python floats with numpy's own order of operations: the mean by
    :func:`pfoa.sums.pairwise_sum`, each dot product as ``a @ b`` computes it here (the BLAS
    dot's scalar loop below its 16-element blocks: the products added in order from 0.0), the
    three in one pass; longer windows by the numpy form."""
    n = len(t_s)
    if n >= 16:
        ta = np.asarray(t_s)
        tc = ta - ta.mean()
        d = float(tc @ tc)
        return float(tc @ np.asarray(x_m)) / d, float(tc @ np.asarray(y_m)) / d
    mean = pairwise_sum(t_s) / n
    den = sx = sy = 0.0
    for t, x, y in zip(t_s, x_m, y_m, strict=True):
        c = t - mean
        den += c * c
        sx += c * x
        sy += c * y
    return sx / den, sy / den


class MoverTracker:
    """The rays of the last ``memory_s`` and the tracks of moving IR obstacles."""

    def __init__(
        self,
        params: MoverParams,
        robot_radius_m: float,
        max_range_m: float,
        min_range_m: float = 0.0,
    ) -> None:
        self.params = params
        self.robot_radius_m = float(robot_radius_m)
        self.max_range_m = float(max_range_m)
        self.min_range_m = float(min_range_m)  # the sensor's floor (0: none)
        self._tracks: list[_Track | _FilterTrack] = []
        self._shape(0)

    def _shape(self, rays: int) -> None:
        """An empty memory for steps of ``rays`` rays: per ray its origin (x + iy) on the rim,
        conjugated direction and reach (a ray left out reaches −inf: it never looked at
        anything), step after step in flat arrays of ``_ROWS`` steps (full, the last ``_RING``
        move to the front), so that the newest steps are always one slice; each step's time."""
        self._rays = rays
        self._o: ComplexArray = np.zeros(_ROWS * rays, dtype=np.complex128)
        self._uc: ComplexArray = np.zeros(_ROWS * rays, dtype=np.complex128)
        self._reach: FloatArray = np.zeros(_ROWS * rays)
        self._times = [-math.inf] * _ROWS
        # steps written; the step in the first row; the oldest step that may still be recent
        self._new = self._base = self._old = 0
        self._ordered = True  # every step's time above the one before
        self._last_t = -math.inf

    def reset(self) -> None:
        self._tracks = []
        self._shape(self._rays)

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
        n = ranges_m.size
        if n != self._rays:  # a new memory (the rays before are not tested against)
            self._shape(n)
        if not t_s > self._last_t:  # out of time order: the memory tests each step's time
            self._ordered = False
        k = self._new - self._base
        row = (k if k < _ROWS else self._row()) * n
        # the sensors on the rim, o = (x + iy) + R·û, in Python complex numbers: a real times a
        # complex number (numpy makes the real one complex: the same products), then a sum
        z, rad, ul = complex(x_m, y_m), self.robot_radius_m, u.tolist()
        o = [rad * uk + z for uk in ul]
        self._o[row : row + n] = o
        rl = ranges_m.tolist()
        # how far each ray reached (left out: −inf, it never looked at anything; nothing within
        # d_max, as every reading that is not finite), and the hits within reach_m of the rim
        lim, m, inf = p.reach_m, self.max_range_m, math.inf
        if skip is None:
            reach = [r if -inf < r < inf else m for r in rl]
            idx = [k for k, r in enumerate(rl) if -inf < r <= lim]
        else:
            pairs = list(zip(rl, skip.tolist(), strict=True))
            reach = [-inf if e else (r if -inf < r < inf else m) for r, e in pairs]
            idx = [k for k, (r, e) in enumerate(pairs) if -inf < r <= lim and not e]
        if idx or self._tracks:
            alive = t_s - p.timeout_s
            self._tracks = [tr for tr in self._tracks if tr.last_s >= alive]
            if idx:  # (no hits: nothing to associate)
                self._hits(t_s, idx, rl, o, ul)
        np.conjugate(u, out=self._uc[row : row + n])
        self._reach[row : row + n] = reach
        self._times[self._new - self._base] = self._last_t = t_s
        self._new += 1

    def _row(self) -> int:
        """The row of the step to write; a full memory first moves its last ``_RING`` steps to
        the front (older ones are never recent)."""
        k = self._new - self._base
        if k < _ROWS:
            return k
        n, keep = self._rays, _ROWS - _RING
        for arr in (self._o, self._uc, self._reach):
            arr[: _RING * n] = arr[keep * n :]
        self._times[:_RING] = self._times[keep:]
        self._base += keep
        return _RING

    def _hits(
        self, t_s: float, idx: list[int], rl: list[float], o: list[complex], u: list[complex]
    ) -> None:
        """The step's hits (rays ``idx``) tested against the remembered rays and associated.
        Each hit h = o + r·û and centre h + radius·û in Python complex numbers: numpy's
        products of a real and a complex array (the real one made complex) are these."""
        p = self.params
        rad = p.radius_m
        h: list[complex] = []
        cx: list[float] = []
        cy: list[float] = []
        for k in idx:
            uk = u[k]
            hk = o[k] + rl[k] * uk
            c = hk + rad * uk
            h.append(hk)
            cx.append(c.real)
            cy.append(c.imag)
        if self._tracks:
            pred = [tr.predict(t_s) for tr in self._tracks]
            best = [_nearest(pred, a, b, p.gate_m) for a, b in zip(cx, cy, strict=True)]
            if p.floor_bound:
                self._floor(idx, rl, o, u, pred, best, cx, cy)
        else:  # no live track: none is nearest
            best = [-1] * len(idx)
        # every hit is tested against the remembered rays: a hit near a live track is the
        # track's, moving or not, but only a moving one keeps it alive
        mem = self._memory(t_s)
        moving = _moving_flags(h, *mem, p) if mem is not None else [False] * len(best)
        self._associate(t_s, list(zip(cx, cy, moving, strict=True)), best, [u[k] for k in idx])

    def _floor(
        self,
        idx: list[int],
        rl: list[float],
        o: list[complex],
        u: list[complex],
        pred: list[tuple[float, float]],
        best: list[int],
        cx: list[float],
        cy: list[float],
    ) -> None:
        """The sensor's floor as a bound (module docstring): each hit of ray ``idx[j]`` that
        reads ≤ d_min and goes to track ``best[j]`` gets the centre (``cx``, ``cy``, in place)
        o + s·û with s = min(d_min + r, max(r, s_pred)), s_pred = (c_pred − o)·û."""
        d_min, rad = self.min_range_m, self.params.radius_m
        for j, k in enumerate(idx):
            b = best[j]
            if b < 0 or not rl[k] <= d_min:
                continue
            uk, ok = u[k], o[k]
            s_pred = (pred[b][0] - ok.real) * uk.real + (pred[b][1] - ok.imag) * uk.imag
            if s_pred < d_min + rad:
                c = ok + max(rad, s_pred) * uk
                cx[j], cy[j] = c.real, c.imag

    def _memory(self, t_s: float) -> tuple[ComplexArray, ComplexArray, FloatArray] | None:
        """The remembered rays of the last ``_RING`` steps later than ``t_s`` − ``memory_s``
        (origins, conjugated directions, reaches, flat), None for none.  While the steps came
        in time order those are the newest ones, one slice (each step found out once, as the
        cut-off moves on); else each step's time is tested."""
        thr = t_s - self.params.memory_s
        times, base, new, n = self._times, self._base, self._new, self._rays
        if self._ordered and t_s > self._last_t:
            old = max(self._old, new - _RING)
            while old < new and not times[old - base] > thr:
                old += 1
            self._old = old
            if old == new:
                return None
            a, b = (old - base) * n, (new - base) * n
            return self._o[a:b], self._uc[a:b], self._reach[a:b]
        rows = [j - base for j in range(max(new - _RING, base), new) if times[j - base] > thr]
        if not rows:
            return None
        o, uc = self._o.reshape(_ROWS, n)[rows], self._uc.reshape(_ROWS, n)[rows]
        return o.ravel(), uc.ravel(), self._reach.reshape(_ROWS, n)[rows].ravel()

    def _associate(
        self,
        t_s: float,
        centres: list[tuple[float, float, bool]],
        best: list[int],
        rays: list[complex],
    ) -> None:
        """The step's centres (x, y, moving; ``rays``: each one's ray direction) to the live
        tracks (``best``: each one's :func:`_nearest`, −1 for none) or, moving, to new tracks
        merged within ``gate_m``."""
        p = self.params
        groups: dict[int, list[_Pt]] = {}
        new: list[list[_Pt]] = []
        for (cx, cy, moving), k, uk in zip(centres, best, rays, strict=True):
            pt = (cx, cy, uk.real, uk.imag)
            if k >= 0:
                groups.setdefault(k, []).append(pt)
                if moving:
                    self._tracks[k].moved_s = t_s
            elif moving:
                for g in new:
                    if math.hypot(cx - g[0][0], cy - g[0][1]) <= p.gate_m:
                        g.append(pt)
                        break
                else:
                    new.append([pt])
        for k, pts in groups.items():
            self._tracks[k].feed(t_s, pts, p)
        for pts in new:
            tr: _Track | _FilterTrack
            if p.velocity_filter:
                tr = _FilterTrack(t_s, pts, p)
            else:
                tr = _Track()
                tr.feed(t_s, pts, p)
            tr.moved_s = t_s
            self._tracks.append(tr)

    def discs(self, t_s: float) -> tuple[tuple[float, float, float, float, float], ...]:
        """The moving obstacles now, (x, y, vx, vy, radius): tracks faster than
        ``min_speed_mps``, moved on at their velocity since last seen."""
        if not self._tracks:
            return ()
        p = self.params
        out = []
        since, slow = t_s - p.timeout_s, p.min_speed_mps
        for tr in self._tracks:
            if tr.moved_s < since:  # fed only by standing hits of late
                continue
            if math.hypot(tr.vx_mps, tr.vy_mps) < slow or not tr.ready(p):
                continue
            x, y = tr.predict(t_s)
            out.append((x, y, tr.vx_mps, tr.vy_mps, p.radius_m))
        return tuple(out)
