"""pfoa.movers' track filter written out entry by entry: the bits of the row-by-row form.

``_FilterTrack`` writes the predict P ← F P Fᵀ + Q and the updates P ← P − K H P out entry by
entry over a flat tuple of P's 16 entries.  Python floats are IEEE doubles with no fused
multiply-add, so an entry computed by the same operations in the same order has the same bits;
the equality therefore holds for every input as long as each written-out entry keeps its
operations' order (``a + dt·b + dt·c`` is ``(a + dt·b) + dt·c``, and a product or a sum of two
terms is the same in either order).  ``_RowFilter`` below is the row-by-row form (P as four
lists, the loops over its rows) the written-out one replaced, kept here as the reference: the
two are fed the same random sequences of centres — axis and rim updates, several centres a
step, steps without time passing, births from several centres — and every state's bits
(x, y, vx, vy and all 16 entries of P, which the rounding leaves a last bit off symmetric)
must agree.
"""

from __future__ import annotations

import dataclasses
import math
import struct

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa.movers import MoverParams, _centre_cov, _FilterTrack, _Pt


class _RowFilter:
    """The row-by-row form (P as a list of four row lists)."""

    def __init__(self, t_s: float, pts: list[_Pt], p: MoverParams):
        x, y, ux, uy = pts[0]
        self.born_s = self.seen_s = t_s
        self.x_m, self.y_m, self.vx_mps, self.vy_mps = x, y, 0.0, 0.0
        r11, r12, r22 = _centre_cov(ux, uy, p)
        sv = p.birth_speed_sigma_mps**2
        self.cov = [
            [r11, r12, 0.0, 0.0],
            [r12, r22, 0.0, 0.0],
            [0.0, 0.0, sv, 0.0],
            [0.0, 0.0, 0.0, sv],
        ]
        for q in pts[1:]:
            self._correct(q, p)
        self._cap(p)

    def feed(self, t_s: float, pts: list[_Pt], p: MoverParams) -> None:
        dt = t_s - self.seen_s
        if dt > 0.0:
            self.x_m += self.vx_mps * dt
            self.y_m += self.vy_mps * dt
            c = self.cov
            r0 = [c[0][j] + dt * c[2][j] for j in range(4)]
            r1 = [c[1][j] + dt * c[3][j] for j in range(4)]
            c[0], c[1] = r0, r1
            for row in c:
                row[0] += dt * row[2]
                row[1] += dt * row[3]
            q = p.accel_noise_m2ps3
            q3, q2, q1 = q * dt**3 / 3.0, q * dt * dt / 2.0, q * dt
            c[0][0] += q3
            c[1][1] += q3
            c[0][2] += q2
            c[2][0] += q2
            c[1][3] += q2
            c[3][1] += q2
            c[2][2] += q1
            c[3][3] += q1
            self.seen_s = t_s
        for pt in pts:
            self._correct(pt, p)
        self._cap(p)

    def _correct(self, pt: _Pt, p: MoverParams) -> None:
        zx, zy, ux, uy = pt
        if p.rim_update:
            hx, hy = zx - p.radius_m * ux, zy - p.radius_m * uy
            dx, dy = self.x_m - hx, self.y_m - hy
            if dx * ux + dy * uy > 0.0:
                self._rim(dx, dy, p)
                return
        r11, r12, r22 = _centre_cov(ux, uy, p)
        c = self.cov
        s11, s12, s22 = c[0][0] + r11, c[0][1] + r12, c[1][1] + r22
        det = s11 * s22 - s12 * s12
        i11, i12, i22 = s22 / det, -s12 / det, s11 / det
        ex, ey = zx - self.x_m, zy - self.y_m
        gain = [(c[i][0] * i11 + c[i][1] * i12, c[i][0] * i12 + c[i][1] * i22) for i in range(4)]
        self.x_m += gain[0][0] * ex + gain[0][1] * ey
        self.y_m += gain[1][0] * ex + gain[1][1] * ey
        self.vx_mps += gain[2][0] * ex + gain[2][1] * ey
        self.vy_mps += gain[3][0] * ex + gain[3][1] * ey
        h0, h1 = c[0][:], c[1][:]
        for i in range(4):
            a, b = gain[i]
            row = c[i]
            for j in range(4):
                row[j] -= a * h0[j] + b * h1[j]

    def _rim(self, dx: float, dy: float, p: MoverParams) -> None:
        dist = math.hypot(dx, dy)
        nx, ny = dx / dist, dy / dist
        c = self.cov
        col = [c[i][0] * nx + c[i][1] * ny for i in range(4)]
        s = col[0] * nx + col[1] * ny + p.radial_sigma_m**2
        e = p.radius_m - dist
        gain = [g / s for g in col]
        self.x_m += gain[0] * e
        self.y_m += gain[1] * e
        self.vx_mps += gain[2] * e
        self.vy_mps += gain[3] * e
        for i in range(4):
            row, g = c[i], gain[i]
            for j in range(4):
                row[j] -= g * col[j]

    def _cap(self, p: MoverParams) -> None:
        speed = math.hypot(self.vx_mps, self.vy_mps)
        if speed > p.max_speed_mps:
            self.vx_mps *= p.max_speed_mps / speed
            self.vy_mps *= p.max_speed_mps / speed


def _bits(tr: _FilterTrack | _RowFilter) -> bytes:
    cov = tr.cov if isinstance(tr, _FilterTrack) else [v for row in tr.cov for v in row]
    state = (tr.x_m, tr.y_m, tr.vx_mps, tr.vy_mps, tr.seen_s, *cov)
    return struct.pack(f"{len(state)}d", *state)


def _run(steps: list[tuple[float, list[_Pt]]], p: MoverParams) -> int:
    """Feeds both forms ``steps`` (the first births them); asserts their bits agree after each
    step; returns how many steps P was not exactly symmetric after (that the full P matters)."""
    (t0, pts0), rest = steps[0], steps[1:]
    new, old = _FilterTrack(t0, pts0, p), _RowFilter(t0, pts0, p)
    assert _bits(new) == _bits(old)
    skew = 0
    for t_s, pts in rest:
        new.feed(t_s, pts, p)
        old.feed(t_s, pts, p)
        assert _bits(new) == _bits(old)
        c = old.cov
        skew += any(c[i][j] != c[j][i] for i in range(4) for j in range(i))
    return skew


def _mover_steps(rng: np.random.Generator, n: int, hits: int) -> list[tuple[float, list[_Pt]]]:
    """A disc of 0.2 m driving past at up to 0.6 m/s, seen 40 Hz by rays 40° apart with
    jittered directions and noisy centres; up to ``hits`` centres a step, now and then a step
    without time passing."""
    cx, cy = rng.uniform(-2.0, 2.0, 2)
    vx, vy = rng.uniform(-0.6, 0.6, 2)
    t = float(rng.uniform(0.0, 100.0))
    out: list[tuple[float, list[_Pt]]] = []
    for _ in range(n):
        if rng.random() > 0.05:
            t += 0.025
        cx, cy = cx + vx * 0.025, cy + vy * 0.025
        pts: list[_Pt] = []
        for _ in range(int(rng.integers(1, hits + 1))):
            a = float(rng.integers(0, 9)) * 2.0 * math.pi / 9.0 + float(rng.normal(0.0, 0.05))
            ux, uy = math.cos(a), math.sin(a)
            pts.append((cx + float(rng.normal(0, 0.08)), cy + float(rng.normal(0, 0.08)), ux, uy))
        out.append((t, pts))
    return out


def test_random_movers_bit_for_bit_rim_and_axis() -> None:
    """200 tracks of 80 steps each, the rim update on and off: the same bits throughout, and
    P does go off symmetric (in most steps), so that the full 4 × 4 is the filter's state."""
    rng = np.random.default_rng(11)
    skew = steps = 0
    for p in (MoverParams(), MoverParams(rim_update=False)):
        for _ in range(100):
            seq = _mover_steps(rng, 80, 3)
            skew += _run(seq, p)
            steps += len(seq) - 1
    assert skew > steps // 2


_UNIT = st.floats(-math.pi, math.pi, allow_nan=False)
_POS = st.floats(-5.0, 5.0, allow_nan=False)
_PT = st.tuples(_POS, _POS, _UNIT).map(lambda v: (v[0], v[1], math.cos(v[2]), math.sin(v[2])))
_STEP = st.tuples(st.floats(0.0, 0.5, allow_nan=False), st.lists(_PT, min_size=1, max_size=4))


@settings(max_examples=300, deadline=None)
@given(
    st.lists(_STEP, min_size=2, max_size=12),
    st.booleans(),
    st.floats(1e-3, 10.0),
    st.floats(0.01, 0.5),
    st.floats(0.01, 1.0),
)
def test_any_sequence_bit_for_bit(
    seq: list[tuple[float, list[_Pt]]], rim: bool, q: float, sr: float, st_m: float
) -> None:
    """Any centres, any time steps (0 included), any noise: the same bits."""
    p = dataclasses.replace(
        MoverParams(),
        rim_update=rim,
        accel_noise_m2ps3=q,
        radial_sigma_m=sr,
        lateral_sigma_m=st_m,
    )
    t = 0.0
    steps: list[tuple[float, list[_Pt]]] = []
    for dt, pts in seq:
        t += dt
        steps.append((t, pts))
    _run(steps, p)


def test_the_reference_is_the_filter_it_replaced_by_hand() -> None:
    """The reference itself, one axis update by hand: born at (0, 0) on ray +x, P =
    diag(σ_r², σ_t², σ_v², σ_v²) = diag(0.0036, 0.04, 0.09, 0.09); 0.1 s later
    P⁻₀₀ = 0.0036 + 0.01·0.09 + q·0.001/3, and the centre (1, 0) on +x (rim off) gives
    x = K₀₀ · 1 with K₀₀ = P⁻₀₀ / (P⁻₀₀ + 0.0036)."""
    p = MoverParams(rim_update=False)
    old = _RowFilter(0.0, [(0.0, 0.0, 1.0, 0.0)], p)
    new = _FilterTrack(0.0, [(0.0, 0.0, 1.0, 0.0)], p)
    old.feed(0.1, [(1.0, 0.0, 1.0, 0.0)], p)
    new.feed(0.1, [(1.0, 0.0, 1.0, 0.0)], p)
    p00 = 0.0036 + 0.01 * 0.09 + 0.05 * 0.001 / 3.0
    assert math.isclose(old.x_m, p00 / (p00 + 0.0036), rel_tol=1e-12)
    assert old.y_m == 0.0 and new.y_m == 0.0
    assert _bits(new) == _bits(old)
