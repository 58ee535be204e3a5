"""pfoa.movers: moving IR obstacles — moving hits, tracks, and the velocity layer against them."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa import movers
from pfoa.movers import MoverParams, MoverTracker, _Track, moving_hits
from pfoa.orca import OrcaParams, orca_velocity
from pfoa.params import PFOAParams
from pfoa.planner import Planner

P = MoverParams()
# the least-squares slope over the step centres (the velocity filter off): what the plain
# reference tracker below computes
P_SLOPE = MoverParams(velocity_filter=False)
A = np.array


def test_moving_hits_by_hand() -> None:
    """Two remembered rays from (0, 0) along +x, reaching 2.0 m: a hit at (1, 0) lies on both
    (ℓ = 0, s = 1) and both reach 1.0 + 0.10 → 2 passes of 2 looks: moving.  A hit at
    (1, 0.1): ℓ = 0.1 > 0.06, no ray looked at it → not.  With the rays reaching 1.05 m (they
    ended there: looked, s − b = 0.9 ≤ 1.05 < s + b = 1.1) → 0 passes: not moving.  One pass
    of the 2 needed (one ray reaching 2.0, one 1.05): not; and behind the origin (s < 0): not."""
    ox, oy, ux, uy = A([0.0, 0.0]), A([0.0, 0.0]), A([1.0, 1.0]), A([0.0, 0.0])
    hx, hy = A([1.0, 1.0, -1.0]), A([0.0, 0.1, 0.0])
    far = moving_hits(hx, hy, ox, oy, ux, uy, A([2.0, 2.0]), P)
    assert far.tolist() == [True, False, False]
    ended = moving_hits(hx, hy, ox, oy, ux, uy, A([1.05, 1.05]), P)
    assert ended.tolist() == [False, False, False]
    one = moving_hits(hx, hy, ox, oy, ux, uy, A([2.0, 1.05]), P)
    assert one.tolist() == [False, False, False]


def test_pass_fraction_by_hand() -> None:
    """Ten rays looked at (1, 0): 2 passed (a dropout, a long reading), 8 ended on it → 2 < 0.25
    × 10: a wall, not moving; 3 of 10 passed: 3 ≥ 2.5 → moving."""
    n = 10
    ox, oy, ux, uy = np.zeros(n), np.zeros(n), np.ones(n), np.zeros(n)
    reach = np.full(n, 1.0)
    reach[:2] = 2.0
    assert not moving_hits(A([1.0]), A([0.0]), ox, oy, ux, uy, reach, P)[0]
    reach[2] = 2.0
    assert moving_hits(A([1.0]), A([0.0]), ox, oy, ux, uy, reach, P)[0]


def _rays(n: int = 9) -> tuple[np.ndarray, np.ndarray]:
    a = np.arange(n) * 2.0 * math.pi / n
    return np.cos(a), np.sin(a)


def _disc_ranges(
    x: float, y: float, ux: np.ndarray, uy: np.ndarray, cx: float, cy: float, r: float
) -> np.ndarray:
    """Distance from the rim (robot radius 0.2 m) along each ray to a disc, inf when missed or
    beyond 2 m."""
    out = np.full(ux.shape, math.inf)
    for k in range(ux.size):
        ox, oy = x + 0.2 * ux[k], y + 0.2 * uy[k]
        dx, dy = cx - ox, cy - oy
        s = dx * ux[k] + dy * uy[k]
        d2 = dx * dx + dy * dy - s * s
        if s > 0.0 and d2 <= r * r:
            t = s - math.sqrt(r * r - d2)
            if 0.0 <= t <= 2.0:
                out[k] = t
    return out


def test_an_approaching_disc_is_tracked_with_its_velocity() -> None:
    """A disc of 0.2 m at (2.0, 0) driving at the robot at 0.3 m/s, seen along ray 0 (+x):
    the hits are at 2.0 − 0.3t − 0.2 from the centre, so the track's centres (hit + 0.2 m along
    the ray) are exactly the disc's centre and the least-squares slope is −0.3 m/s."""
    ux, uy = _rays()
    tr = MoverTracker(P_SLOPE, 0.2, 2.0)
    for k in range(20):
        t = 0.05 * (k + 1)
        cx = 2.0 - 0.3 * t
        tr.update(t, _disc_ranges(0.0, 0.0, ux, uy, cx, 0.0, 0.2), 0.0, 0.0, ux + 1j * uy)
    (got,) = tr.discs(1.0)
    assert got[0] == pytest.approx(2.0 - 0.3, abs=1e-9)
    assert got[1] == pytest.approx(0.0, abs=1e-9)
    assert got[2] == pytest.approx(-0.3, abs=1e-9)
    assert got[3] == pytest.approx(0.0, abs=1e-9)


def test_a_static_disc_and_a_robot_driving_at_a_wall_make_no_track() -> None:
    ux, uy = _rays()
    tr = MoverTracker(P, 0.2, 2.0)
    for k in range(30):  # standing disc
        tr.update(
            0.05 * (k + 1), _disc_ranges(0.0, 0.0, ux, uy, 1.0, 0.3, 0.2), 0.0, 0.0, ux + 1j * uy
        )
    assert tr.discs(1.5) == ()
    tr.reset()
    for k in range(30):  # the robot drives at a standing disc at 0.4 m/s
        x = 0.02 * k
        ranges = _disc_ranges(x, 0.0, ux, uy, 1.8, 0.0, 0.2)
        tr.update(0.05 * (k + 1), ranges, x, 0.0, ux + 1j * uy)
    assert tr.discs(1.5) == ()


def test_a_static_multi_wall_run_hands_on_few_movers() -> None:
    """Nothing moves: the navigator drives the kinematic sandbox's multi-wall arena (the cost
    benchmark's scene) from (0, 0) toward (9.5, 9.8).  A ray grazing past a wall's end makes a
    wall hit look moving now and then; the wall's own hits, sliding along it as the robot
    drives, would keep that track alive and handed on (about half the steps).  A track no moving
    hit fed for ``timeout_s`` is not handed on: a disc on fewer than 15% of the steps."""
    from pfoa.geometry import StaticMap
    from pfoa.sandbox import KinematicWorld

    walls = [(2.0, 1.5, 5.0, 1.5), (6.0, 3.0, 6.0, 6.5), (1.5, 4.0, 4.0, 5.5)]
    walls += [(7.0, 7.5, 9.0, 7.5), (3.0, 8.0, 5.5, 8.0), (8.0, 1.0, 8.0, 4.0)]
    world = StaticMap.build([*walls, *StaticMap.box(-0.3, -0.3, 10.3, 10.3)])
    planner = Planner(PFOAParams.navigator())
    sim = KinematicWorld(world, planner.robot, (0.0, 0.0, math.pi / 4))
    stage = planner._s.peers
    assert stage is not None
    steps = with_disc = 0
    while steps < 900 and math.hypot(sim.pose[0] - 9.5, sim.pose[1] - 9.8) > 0.15:
        cmd = planner.step(sim.ranges().tolist(), sim.pose, (9.5, 9.8), 0.05)
        sim.step(cmd.wheel_speeds, 0.05)
        steps += 1
        with_disc += bool(stage._moving(planner._t))
    assert steps > 300
    assert with_disc < 0.15 * steps


def test_the_layer_backs_off_a_mover_by_hand() -> None:
    """Robot standing at the origin wanting to stand; a mover at (1, 0) driving at it at
    0.6 m/s: R = 0.2 + 0.2 + 0.1 = 0.5, v = v_self − v_mover = (0.6, 0), w = v − p/τ =
    (−0.4, 0) lies on the cut-off's side, u = (R/τ − |w|)·ŵ = (−0.1, 0).  Responsibility 1:
    the half-plane v'_x ≤ −0.1 → the answer (−0.1, 0); ½: (−0.05, 0)."""
    mover = ((1.0, 0.0, -0.6, 0.0, 0.2),)
    o = OrcaParams()
    vx, vy, ok, sides = orca_velocity(
        0.0, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, (), o, 0.6, 0.05, movers=mover
    )
    assert vx == pytest.approx(-0.1) and vy == pytest.approx(0.0)
    assert ok and sides == ()
    vx, _, _, _ = orca_velocity(
        0.0, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, (), o, 0.6, 0.05, movers=mover,
        mover_layer=(0.5, 0.1, 1.0),
    )  # fmt: skip
    assert vx == pytest.approx(-0.05)


def _closed_loop(params: PFOAParams) -> float:
    """The robot heads for (4, 0) from the origin; a disc drives from (2.5, 0) at it at
    0.45 m/s (it never avoids).  The rays are cast against the disc by hand, the robot flies its
    command.  Returns the smallest surface gap."""
    planner = Planner(params)
    ux0, uy0 = _rays()
    x = y = 0.0
    cx, cy = 2.5, 0.0
    gap = math.inf
    for _ in range(120):
        yaw = 0.0
        ranges = _disc_ranges(x, y, ux0, uy0, cx, cy, 0.2)
        cmd = planner.step(ranges.tolist(), (x, y, yaw), (4.0, 0.0), 0.05)
        x, y = x + cmd.vx * 0.05, y + cmd.vy * 0.05
        cx -= 0.45 * 0.05
        gap = min(gap, math.hypot(cx - x, cy - y) - 0.4)
    return gap


def test_a_robot_gets_out_of_the_way_of_a_mover() -> None:
    """Closed loop: with the moving-obstacle estimate the robot keeps ≥ 0.2 m from a disc that
    drives at it head-on; without it, the potential field alone lets it come closer.  At the
    0.6 m/s of every direction: the cruise (P17) reaches the encounter 15 ticks at 0.69 m/s
    before the mover is tracked, and the side the robot takes is another (docs/results.md
    §9.51)."""
    nav = PFOAParams.navigator({"motion.cruise": False})
    on = _closed_loop(nav)
    off = _closed_loop(nav.replace(**{"peers.movers.enabled": False}))
    assert on >= 0.2
    assert on > off


def _plain_moving_hits(hx, hy, ox, oy, ux, uy, reach, p):  # type: ignore[no-untyped-def]
    """The rule as written, one hit and one ray at a time."""
    out = []
    for x, y in zip(hx, hy, strict=True):
        look = pas = 0
        for a, b, c, d, r in zip(ox, oy, ux, uy, reach, strict=True):
            dx, dy = x - a, y - b
            s = dx * c + dy * d
            if s > 0.0 and abs(dx * d - dy * c) <= p.lateral_m and r >= s - p.beyond_m:
                look += 1
                pas += r >= s + p.beyond_m
        out.append(pas >= p.min_passes and pas >= p.pass_fraction * look)
    return out


@pytest.mark.parametrize("few", [0, 10**9], ids=["numpy counts", "python counts"])
def test_moving_hits_is_the_plain_rule(few: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """The vectorised complex form against the rule hit by hit, on seeded random rays crowded
    round the hits (so that every branch is taken), with the counts over the whole array in
    numpy and over the pairs near a ray's line in Python."""
    monkeypatch.setattr(movers, "_FEW_PAIRS", few)
    rng = np.random.default_rng(3)
    seen: set[bool] = set()
    for _ in range(20):
        m = 200
        ox, oy = rng.uniform(-1, 1, m), rng.uniform(-1, 1, m)
        hx, hy = rng.uniform(-0.5, 0.5, 6), rng.uniform(-0.5, 0.5, 6)
        k = rng.integers(0, 6, m)
        a = np.arctan2(hy[k] - oy, hx[k] - ox) + rng.normal(0.0, 0.03, m)
        ux, uy = np.cos(a), np.sin(a)
        bias = np.where(k % 2 == 0, 0.15, -0.05)  # even hits seen through, odd ones ended on
        reach = np.hypot(hx[k] - ox, hy[k] - oy) + bias + rng.normal(0.0, 0.08, m)
        got = moving_hits(hx, hy, ox, oy, ux, uy, reach, P).tolist()
        assert got == _plain_moving_hits(hx, hy, ox, oy, ux, uy, reach, P)
        seen.update(got)
    assert seen == {True, False}


class _ReferenceTracker(MoverTracker):
    """The tracker's step as first written (every hit tested against every remembered ray,
    then associated): what the cheaper :meth:`MoverTracker.update` must equal to the bit."""

    def __init__(self, params: MoverParams, robot_radius_m: float, max_range_m: float) -> None:
        super().__init__(params, robot_radius_m, max_range_m)
        self._ref_o = np.zeros((64, 0), dtype=np.complex128)
        self._ref_u = np.zeros((64, 0), dtype=np.complex128)
        self._ref_r = np.zeros((64, 0))
        self._ref_t = np.full(64, -math.inf)
        self._ref_next = 0

    def reset(self) -> None:
        super().reset()
        self._ref_t = np.full(64, -math.inf)
        self._ref_next = 0

    def update(
        self,
        t_s: float,
        ranges_m: np.ndarray,
        x_m: float,
        y_m: float,
        u: np.ndarray,
        skip: np.ndarray | None = None,
    ) -> None:
        p = self.params
        finite = np.isfinite(ranges_m)
        o = complex(x_m, y_m) + self.robot_radius_m * u
        use = finite & (ranges_m <= p.reach_m)
        if skip is not None:
            use &= ~skip
        idx = np.flatnonzero(use)
        if idx.size or self._tracks:
            centres: list[tuple[float, float, bool]] = []
            if idx.size:
                ui = u[idx]
                h = o[idx] + ranges_m[idx] * ui
                recent = self._ref_t > t_s - p.memory_s
                if recent.any() and self._ref_r.shape[1] == ranges_m.size:
                    mem_o, mem_u = self._ref_o[recent], self._ref_u[recent]
                    mem_r = self._ref_r[recent]
                    moving = _plain_moving(h, mem_o.ravel(), mem_u.ravel(), mem_r.ravel(), p)
                else:
                    moving = np.zeros(idx.size, dtype=np.bool_)
                c = h + p.radius_m * ui
                centres = [
                    (float(a), float(b), bool(m))
                    for a, b, m in zip(
                        c.real.tolist(), c.imag.tolist(), moving.tolist(), strict=True
                    )
                ]
            self._reference_associate(t_s, centres)
        if self._ref_r.shape[1] != ranges_m.size:
            n = ranges_m.size
            self._ref_o = np.zeros((64, n), dtype=np.complex128)
            self._ref_u = np.zeros((64, n), dtype=np.complex128)
            self._ref_r = np.zeros((64, n))
            self._ref_t[:] = -math.inf
        k = self._ref_next
        self._ref_o[k] = o
        np.conjugate(u, out=self._ref_u[k])
        reach = np.where(finite, ranges_m, self.max_range_m)
        self._ref_r[k] = reach if skip is None else np.where(skip, -math.inf, reach)
        self._ref_t[self._ref_next] = t_s
        self._ref_next = (self._ref_next + 1) % 64

    def _reference_associate(self, t_s: float, centres: list[tuple[float, float, bool]]) -> None:
        p = self.params
        self._tracks = [tr for tr in self._tracks if tr.t_s[-1] >= t_s - p.timeout_s]
        groups: dict[int, list[tuple[float, float]]] = {}
        new: list[list[tuple[float, float]]] = []
        for cx, cy, moving in centres:
            best, best_d = -1, p.gate_m
            for k, tr in enumerate(self._tracks):
                px, py = tr.predict(t_s)
                d = math.hypot(cx - px, cy - py)
                if d <= best_d:
                    best, best_d = k, d
            if best >= 0:
                groups.setdefault(best, []).append((cx, cy))
                if moving:  # a moving hit keeps it handed on
                    self._tracks[best].moved_s = t_s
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
            tr = _ReferenceTrack()
            n = len(pts)
            tr.add(t_s, sum(a for a, _ in pts) / n, sum(b for _, b in pts) / n, p)
            tr.moved_s = t_s
            self._tracks.append(tr)


class _ReferenceTrack(_Track):
    """A track whose velocity is the least-squares fit as first written, in numpy."""

    def add(self, t_s: float, x_m: float, y_m: float, params: MoverParams) -> None:
        super().add(t_s, x_m, y_m, params)  # the window kept as before; the fit redone below
        if self.t_s[-1] - self.t_s[0] < params.min_span_s:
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


def _plain_moving(
    h: np.ndarray, o: np.ndarray, u_conj: np.ndarray, reach: np.ndarray, params: MoverParams
) -> np.ndarray:
    """``pfoa.movers._moving`` as first written: every hit against every remembered ray."""
    if h.size == 0 or o.size == 0:
        return np.zeros(h.shape, dtype=np.bool_)
    r = (h[:, None] - o[None, :]) * u_conj[None, :]
    s = r.real
    b = params.beyond_m
    looked = (s > 0.0) & (np.abs(r.imag) <= params.lateral_m) & (reach[None, :] >= s - b)
    passed = looked & (reach[None, :] >= s + b)
    n_look = np.count_nonzero(looked, axis=1)
    n_pass = np.count_nonzero(passed, axis=1)
    return np.asarray((n_pass >= params.min_passes) & (n_pass >= params.pass_fraction * n_look))


def _tracks_state(tr: MoverTracker) -> list[tuple[object, ...]]:
    return [(t.t_s, t.x_m, t.y_m, t.vx_mps, t.vy_mps, t.moved_s) for t in tr._tracks]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_the_tracker_equals_the_plain_one_to_the_bit(seed: int) -> None:
    """Random walks of a 9-ray robot among two discs driving about and a wall, with dropouts
    and rays explained by a peer: every step the tracks (times, centres, velocities) and the
    discs of :class:`MoverTracker` are the plain tracker's exactly."""
    rng = np.random.default_rng(seed)
    ux, uy = _rays()
    fast, ref = MoverTracker(P_SLOPE, 0.2, 2.0), _ReferenceTracker(P_SLOPE, 0.2, 2.0)
    x, y, yaw = rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-math.pi, math.pi)
    discs = [
        [
            rng.uniform(-1.5, 1.5),
            rng.uniform(-1.5, 1.5),
            rng.uniform(-0.5, 0.5),
            rng.uniform(-0.5, 0.5),
        ]
        for _ in range(2)
    ]
    wall_x = rng.uniform(0.6, 1.5)
    for k in range(60):
        t = 0.05 * (k + 1)
        rot = complex(math.cos(yaw), math.sin(yaw))
        u = (ux + 1j * uy) * rot
        ranges = np.full(ux.shape, math.inf)
        for cx, cy, _, _ in discs:
            ranges = np.minimum(ranges, _disc_ranges(x, y, u.real, u.imag, cx, cy, 0.2))
        ox = x + 0.2 * u.real
        with np.errstate(divide="ignore"):
            tw = np.where(u.real > 1e-9, (wall_x - ox) / u.real, math.inf)
        ranges = np.minimum(ranges, np.where((tw >= 0) & (tw <= 2.0), tw, math.inf))
        ranges = np.where(rng.random(ux.size) < 0.1, math.inf, ranges)  # dropouts
        skip = rng.random(ux.size) < 0.1 if rng.random() < 0.3 else None
        fast.update(t, ranges, x, y, u, skip)
        ref.update(t, ranges, x, y, u, skip)
        assert _tracks_state(fast) == _tracks_state(ref)
        assert fast.discs(t) == ref.discs(t)
        x, y = x + 0.05 * rng.normal(0.0, 0.3), y + 0.05 * rng.normal(0.0, 0.3)
        yaw += rng.normal(0.0, 0.1)
        for d in discs:
            d[0], d[1] = d[0] + 0.05 * d[2], d[1] + 0.05 * d[3]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), hits=st.integers(1, 9), steps=st.integers(1, 30))
def test_moving_on_steps_by_rays_equals_the_plain_one(seed: int, hits: int, steps: int) -> None:
    """``_moving`` on the tracker's steps × rays arrays (strided views of its ring) gives the
    plain form's flags on the same rays flattened, to the bit; rays crowd round the hits so that
    both flags occur."""
    from pfoa.movers import _moving

    rng = np.random.default_rng(seed)
    h = rng.uniform(-0.5, 0.5, hits) + 1j * rng.uniform(-0.5, 0.5, hits)
    o = rng.uniform(-1, 1, (steps, 9)) + 1j * rng.uniform(-1, 1, (steps, 9))
    k = rng.integers(0, hits, (steps, 9))
    d = h[k] - o
    u = d / np.abs(d) * np.exp(1j * rng.normal(0.0, 0.03, (steps, 9)))
    reach = np.abs(d) + rng.choice([0.15, -0.05], (steps, 9)) + rng.normal(0.0, 0.08, (steps, 9))
    ring = np.stack([o, u.conj(), reach + 0j], axis=1)  # as the tracker keeps them
    got = _moving(h, ring[:, 0], ring[:, 1], ring[:, 2].real, P)
    want = _plain_moving(h, o.ravel(), u.conj().ravel(), reach.ravel(), P)
    assert got.tolist() == want.tolist()


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 40),
    t0=st.floats(0.0, 600.0),
    dt=st.sampled_from([0.02, 0.05, 0.1]),
)
def test_the_tracks_fit_equals_numpys_to_the_bit(seed: int, n: int, t0: float, dt: float) -> None:
    """The least-squares slope in Python floats (below 16 points; numpy's above) against the
    numpy form, and the pairwise sum against ``np.add.reduce``, on seeded centres and times as
    a track keeps them (a time accumulated step by step)."""
    from pfoa.movers import _slope
    from pfoa.sums import array_sum, pairwise_sum

    rng = np.random.default_rng(seed)
    t = [t0]
    for _ in range(n - 1):
        t.append(t[-1] + dt)
    x = (rng.uniform(-6.0, 6.0) + np.cumsum(rng.normal(0.0, 0.03, n))).tolist()
    y = (rng.uniform(-4.5, 4.5) + np.cumsum(rng.normal(0.0, 0.03, n))).tolist()
    ta = np.asarray(t)
    tc = ta - ta.mean()
    den = float(tc @ tc)
    want = (float(tc @ np.asarray(x)) / den, float(tc @ np.asarray(y)) / den) if den else None
    if want is not None:
        assert _slope(t, x, y) == want
    for a in (x, y, t):
        if len(a) < 16:
            assert pairwise_sum(a) == float(np.add.reduce(np.asarray(a)))
        assert array_sum(a) == float(np.asarray(a).sum())


def _recorded_tracker_inputs(scene: str, steps: int) -> list[tuple[object, ...]]:
    """The tracker's inputs over a closed-loop run of the navigator in the kinematic sandbox
    (the cost benchmark's scenes: a multi-wall arena, a U trap)."""
    from pfoa.geometry import StaticMap
    from pfoa.sandbox import KinematicWorld

    box = StaticMap.box(-0.3, -0.3, 10.3, 10.3)
    if scene == "multi-wall":
        walls = [(2.0, 1.5, 5.0, 1.5), (6.0, 3.0, 6.0, 6.5), (1.5, 4.0, 4.0, 5.5)]
        walls += [(7.0, 7.5, 9.0, 7.5), (3.0, 8.0, 5.5, 8.0), (8.0, 1.0, 8.0, 4.0)]
        start, goal = (0.0, 0.0, math.pi / 4), (9.5, 9.8)
    else:
        walls = [(4.5, 3.8, 4.5, 6.2), (3.0, 6.2, 4.5, 6.2), (3.0, 3.8, 4.5, 3.8)]
        start, goal = (0.5, 5.0, 0.0), (8.0, 5.0)
    planner = Planner(PFOAParams.navigator())
    sim = KinematicWorld(StaticMap.build([*walls, *box]), planner.robot, start)
    stage = planner._s.peers
    assert stage is not None and stage._movers is not None
    calls: list[tuple[object, ...]] = []
    inner = stage._movers.update

    def record(*a: object) -> None:
        calls.append(tuple(v.copy() if isinstance(v, np.ndarray) else v for v in a))
        inner(*a)  # type: ignore[arg-type]

    stage._movers.update = record  # type: ignore[method-assign,assignment]
    for _ in range(steps):
        if math.hypot(sim.pose[0] - goal[0], sim.pose[1] - goal[1]) <= 0.15:
            break
        cmd = planner.step(sim.ranges().tolist(), sim.pose, goal, 0.05)
        sim.step(cmd.wheel_speeds, 0.05)
    return calls


@pytest.mark.parametrize("scene", ["multi-wall", "u-trap"])
def test_the_tracker_replays_a_recorded_run_as_the_plain_one(scene: str) -> None:
    """A recorded run (more steps than the memory's arrays hold, so that they move their last
    steps to the front), replayed into the tracker and the plain one, twice with a reset
    between, then with the clock going back mid-way and with a step out of time order now and
    then (the memory then tests each step's time): the tracks and discs equal at every step."""
    calls = _recorded_tracker_inputs(scene, 420)
    assert len(calls) > 300
    fast, ref = MoverTracker(P_SLOPE, 0.2, 2.0), _ReferenceTracker(P_SLOPE, 0.2, 2.0)
    for replay in range(4):
        fast.reset()
        ref.reset()
        for k, (t, ranges, x, y, u, skip) in enumerate(calls):
            if replay == 2 and k >= 150:  # back by half the memory, then on again
                t = float(t) - 0.5  # type: ignore[arg-type]
            elif replay == 3 and k % 40 == 39:  # a step now and then out of time order
                t = float(t) - 0.3  # type: ignore[arg-type]
            fast.update(t, ranges, x, y, u, skip)  # type: ignore[arg-type]
            ref.update(t, ranges, x, y, u, skip)  # type: ignore[arg-type]
            assert _tracks_state(fast) == _tracks_state(ref)
            assert fast.discs(t) == ref.discs(t)  # type: ignore[arg-type]


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    back=st.sampled_from([0.0, 0.3, 0.6, 1.5]),
    every=st.integers(5, 90),
)
def test_the_memory_holds_the_recent_steps_of_the_ring(seed: int, back: float, every: int) -> None:
    """Before each step, the rays the tracker tests against are those of the last 64 steps
    later than t − ``memory_s`` (the ring's mask), as a multiset of (origin, direction, reach),
    over 300 steps at 20 Hz with the clock going back by ``back`` every ``every`` steps."""
    rng = np.random.default_rng(seed)
    ux, uy = _rays()
    tr = MoverTracker(P, 0.2, 2.0)
    kept: list[tuple[float, list[tuple[complex, complex, float]]]] = []
    t = 0.0
    for k in range(300):
        t += 0.05 - (back if k % every == every - 1 else 0.0)
        want = sorted(
            (o.real, o.imag, c.real, c.imag, r)
            for ts, rows in kept[-64:]
            if ts > t - P.memory_s
            for o, c, r in rows
        )
        mem = tr._memory(t)
        got = (
            []
            if mem is None
            else sorted(
                (o.real, o.imag, c.real, c.imag, r)
                for o, c, r in zip(*(a.tolist() for a in mem), strict=True)
            )
        )
        assert got == want
        x, y = rng.uniform(-1, 1, 2)
        u = (ux + 1j * uy) * complex(math.cos(k * 0.1), math.sin(k * 0.1))
        ranges = np.where(rng.random(9) < 0.3, math.inf, rng.uniform(0.0, 2.0, 9))
        tr.update(t, ranges, float(x), float(y), u)
        o = complex(float(x), float(y)) + 0.2 * u
        reach = np.where(np.isfinite(ranges), ranges, 2.0)
        kept.append((t, list(zip(o.tolist(), u.conj().tolist(), reach.tolist(), strict=True))))


def test_the_peer_stage_asks_the_tracker_once_a_step_with_the_plain_answer() -> None:
    """PeerStage._moving keeps its answer for a time until the tracker or the peers change (the
    stopping cap and the velocity layer both ask within a step): every answer equals the
    tracker's discs filtered by the peers as written out, before and after a peer comes near
    the tracked disc and leaves again."""
    from pfoa.peer_stage import PeerStage
    from pfoa.peers import Peer, PeerParams

    pp = PeerParams()
    stage = PeerStage(pp, 0.2, 0.6)
    ux, uy = _rays()
    gate = pp.movers.gate_m
    seen = 0
    for k in range(40):
        t = 0.05 * (k + 1)
        cx = 2.0 - 0.3 * t
        peers = [Peer(cx, 0.1, 0.0, 0.0, 0.2, 0.0, "b2")] if 20 <= k < 30 else []
        stage.begin(peers, t)
        stage.track(t, _disc_ranges(0.0, 0.0, ux, uy, cx, 0.0, 0.2), 0.0, 0.0, ux + 1j * uy, None)
        assert stage._movers is not None
        want = tuple(
            m
            for m in stage._movers.discs(t)
            if all(math.hypot(m[0] - d[0], m[1] - d[1]) > d[4] + gate for d in stage._discs)
        )
        assert stage._moving(t) == want and stage._moving(t) == want
        assert stage._moving(t + 0.01) == tuple(
            m
            for m in stage._movers.discs(t + 0.01)
            if all(math.hypot(m[0] - d[0], m[1] - d[1]) > d[4] + gate for d in stage._discs)
        )
        seen += bool(want)
        if 20 <= k < 30:
            assert not want  # the peer explains what moves there
    assert seen >= 10
    stage.reset()
    assert stage._moving(2.0) == ()


def test_a_clamped_hit_takes_a_nearer_prediction_by_hand() -> None:
    """The sensor's floor as a bound: robot at (0, 0), R = 0.2 m, ray 0 along +x (sensor at
    o = (0.2, 0)), d_min = 0.10 m, r = 0.2 m.  A reading of d_min puts the centre at
    o + (0.1 + 0.2)·û = (0.5, 0).  Predicted at (0.45, 0.02) (s_pred = 0.25 < 0.3): the centre
    takes the prediction's depth, (0.45, 0).  Predicted at (0.3, 0) (s_pred = 0.1 < r): no
    nearer than the rim, (0.2 + 0.2, 0) = (0.4, 0).  Predicted at (0.6, 0): no nearer, (0.5, 0)."""
    tr = MoverTracker(P, 0.2, 2.0, 0.10)
    o, u = [0.2 + 0.0j], [1.0 + 0.0j]
    for pred, want in (((0.45, 0.02), 0.45), ((0.3, 0.0), 0.4), ((0.6, 0.0), 0.5)):
        cx, cy = [0.5], [0.0]
        tr._floor([0], [0.10], o, u, [pred], [0], cx, cy)
        assert cx == [pytest.approx(want, abs=1e-12)]
        assert cy == [pytest.approx(0.0, abs=1e-12)]


def test_a_clamped_hit_without_a_track_and_a_normal_hit_stay_by_hand() -> None:
    """A reading of d_min with no track (best −1) stays at d_min: (0.5, 0); a reading of
    0.15 m (above the floor) with a nearer prediction (0.45, 0) stays a measurement:
    o + (0.15 + 0.2)·û = (0.55, 0)."""
    tr = MoverTracker(P, 0.2, 2.0, 0.10)
    o, u = [0.2 + 0.0j], [1.0 + 0.0j]
    cx, cy = [0.5], [0.0]
    tr._floor([0], [0.10], o, u, [(0.45, 0.0)], [-1], cx, cy)
    assert (cx, cy) == ([0.5], [0.0])
    cx, cy = [0.55], [0.0]
    tr._floor([0], [0.15], o, u, [(0.45, 0.0)], [0], cx, cy)
    assert (cx, cy) == ([0.55], [0.0])


@pytest.mark.parametrize(
    ("bound", "kalman"), [(True, False), (False, False), (True, True), (False, True)]
)
def test_a_mover_below_the_floor_keeps_approaching(bound: bool, kalman: bool) -> None:
    """A disc of 0.2 m driving at the robot along ray 0 at 0.3 m/s from x = 1.2, the readings
    clamped at d_min = 0.10 m (its centre below 0.5 m from t ≈ 2.33 s).  At t = 2.6 s the
    centre is truly at 0.42 m.  Taking the floor as a measurement, the slope's track centres
    stop at 0.5 m and its disc stays ≥ 0.5 m off; as a bound, they follow the prediction and
    the disc is nearer than 0.48 m (and never nearer than the rim, x ≥ 0.4).  The velocity
    filter (``kalman``, the default tracker) of the floor's centres slows down (its disc at
    0.471 m); of the bound's, it follows the truth (0.420 m): nearer than 0.45 m."""
    ux, uy = _rays()
    params = MoverParams(floor_bound=bound, velocity_filter=kalman)
    tr = MoverTracker(params, 0.2, 2.0, 0.10)
    for k in range(52):
        t = 0.05 * (k + 1)
        ranges = _disc_ranges(0.0, 0.0, ux, uy, 1.2 - 0.3 * t, 0.0, 0.2)
        ranges = np.where(ranges < 0.10, 0.10, ranges)
        tr.update(t, ranges, 0.0, 0.0, ux + 1j * uy)
    (got,) = tr.discs(2.6)
    if kalman:
        assert (0.4 <= got[0] < 0.45) if bound else got[0] >= 0.45
    elif bound:
        assert 0.4 <= got[0] < 0.48
    else:
        assert got[0] >= 0.5 - 1e-9


@settings(max_examples=300, deadline=None)
@given(
    looks=st.lists(st.integers(0, 500), min_size=0, max_size=12),
    passes=st.lists(st.integers(0, 500), min_size=12, max_size=12),
    frac=st.floats(0.0, 1.0) | st.sampled_from([0.0, 0.25, 1.0 / 3.0, 1.0]),
    least=st.integers(1, 6),
)
def test_pass_rule_is_passes_at_least_the_max(
    looks: list[int], passes: list[int], frac: float, least: int
) -> None:
    """The pass rule in two comparisons is passes ≥ max(fraction × looks, min_passes), the
    numpy form's, on every count (equal counts included)."""
    p = MoverParams(pass_fraction=frac, min_passes=least)
    passes = passes[: len(looks)]
    want = (np.array(passes) >= np.maximum(frac * np.array(looks), float(least))).tolist()
    assert movers._pass_rule(looks, passes, p) == want


@pytest.mark.parametrize("x", [-0.0, 0.0, 1e-300, -2.5, 0.1 + 0.2, 5e-324])
def test_one_centres_mean_is_sum_over_one(x: float) -> None:
    """A track fed one centre takes 0.0 + x, which is ``sum([x]) / 1`` to the bit (−0.0 too)."""
    assert np.float64(0.0 + x).tobytes() == np.float64(sum([x]) / 1).tobytes()


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 400))
def test_one_hits_row_is_the_outer_products_row(seed: int, m: int) -> None:
    """The moving-hit test's one-hit form, (h − o) then × ū as a (1, rays) row, has the bits of
    the hits × rays form for that one hit (the same elementwise subtraction, and the complex
    product on an array of the same shape)."""
    rng = np.random.default_rng(seed)
    h = complex(*rng.uniform(-6.0, 6.0, 2))
    o = rng.uniform(-6.0, 6.0, m) + 1j * rng.uniform(-6.0, 6.0, m)
    uc = np.exp(-1j * rng.uniform(-math.pi, math.pi, m))
    row = (h - o)[None, :]
    row *= uc
    outer = np.subtract.outer(np.array([h]), o)
    outer *= uc
    assert row.tobytes() == outer.tobytes()


def test_a_one_element_complex_product_is_not_the_fused_one() -> None:
    """Why the one-hit form keeps the outer form's shape: numpy's complex product of a single
    element is the plain a·c − b·d (Python's), of two or more the fused multiply-adds of its
    SIMD loop on this machine (AVX2 with FMA), which differ in the last bit (seeded values
    where they do)."""
    rng = np.random.default_rng(0)
    a = complex(*rng.uniform(-6.0, 6.0, 2)) - complex(*rng.uniform(-6.0, 6.0, 2))
    b = complex(np.exp(-1j * rng.uniform(-math.pi, math.pi)))
    one, two = np.array([a]), np.array([a, a])
    one *= b
    two *= b
    assert complex(one[0]) == a * b
    assert complex(two[0]) != a * b


def _drive_past(params: MoverParams) -> tuple[list[float], list[float]]:
    """A disc of 0.2 m driving past a still robot at (0, 0) at v = (−0.1, 0.3) m/s from
    (0.8, −1.2), its hits from the 9 rays' noiseless ray–circle ranges (``_disc_ranges``) at
    20 Hz for 7 s: per step with a handed-on disc, its centre's and velocity's errors."""
    ux, uy = _rays()
    tr = MoverTracker(params, 0.2, 2.0)
    pos: list[float] = []
    vel: list[float] = []
    for k in range(140):
        t = 0.05 * (k + 1)
        cx, cy = 0.8 - 0.1 * t, -1.2 + 0.3 * t
        tr.update(t, _disc_ranges(0.0, 0.0, ux, uy, cx, cy, 0.2), 0.0, 0.0, ux + 1j * uy)
        for x, y, vx, vy, _ in tr.discs(t):
            pos.append(math.hypot(x - cx, y - cy))
            vel.append(math.hypot(vx + 0.1, vy - 0.3))
    return pos, vel


@pytest.mark.parametrize("rim", [True, False])
def test_a_disc_driving_past_gets_its_velocity_from_the_filter(rim: bool) -> None:
    """The disc of ``_drive_past`` (speed |v| = 0.316 m/s).  The slope over the step centres
    cannot get it: while one ray sees the disc every centre lies on that ray's line, so the
    slope's part across the ray is 0 where the truth's is v·n̂ (for ray 0, along +x, 0.3 m/s;
    for ray 8, at −40°, −0.1·sin 40° + 0.3·cos 40° = 0.17 m/s), and the centres jump across
    by up to r between rays: its median error is above 0.2 m/s (measured 0.28).  The filter of
    the hits on the rim (with ``rim_update``; the centres alone without it) makes of the same
    hits a velocity within a quarter of the speed (0.079 m/s) in the median and a centre
    within 0.05 m (measured 0.032 m/s, 0.012 m; the centres alone 0.19 m/s)."""
    pos, vel = _drive_past(P if rim else dataclasses.replace(P, rim_update=False))
    _, slope = _drive_past(P_SLOPE)
    assert len(vel) > 60
    assert float(np.median(slope)) > 0.2
    if rim:
        assert float(np.median(vel)) < 0.079
        assert float(np.median(pos)) < 0.05
    else:  # the centres with their errors across the ray: better than the slope, not enough
        assert 0.079 < float(np.median(vel)) < float(np.median(slope))


def _rows(tr: movers._FilterTrack) -> list[list[float]]:
    """A filter track's P as four rows (``cov`` holds its 16 entries row-major)."""
    return [list(tr.cov[4 * i : 4 * i + 4]) for i in range(4)]


def _born_and_predicted() -> movers._FilterTrack:
    """A filter track born at t = 0 at rest at (1, 0) on the ray û = (1, 0), predicted to
    t = 0.1 s (dt = 0.1, q = 0.05 m²/s³).  Born: P = diag(σ_r², σ_t², σ_v², σ_v²) =
    diag(0.0036, 0.04, 0.09, 0.09).  Predicted per axis: P_pp + dt²·P_vv + q·dt³/3, P_pv =
    dt·P_vv + q·dt²/2 = 0.00925, P_vv + q·dt = 0.095: P₀₀ = 0.0036 + 0.0009 + 0.0000167 =
    0.0045167, P₁₁ = 0.04 + 0.0009 + 0.0000167 = 0.0409167."""
    tr = movers._FilterTrack(0.0, [(1.0, 0.0, 1.0, 0.0)], P)
    want = [[0.0036, 0, 0, 0], [0, 0.04, 0, 0], [0, 0, 0.09, 0], [0, 0, 0, 0.09]]
    assert np.asarray(_rows(tr)) == pytest.approx(np.asarray(want, dtype=float), abs=1e-15)
    tr.feed(0.1, [], P)
    c = _rows(tr)
    assert (tr.x_m, tr.y_m, tr.vx_mps, tr.vy_mps) == (1.0, 0.0, 0.0, 0.0)
    assert (c[0][0], c[1][1], c[2][2], c[3][3]) == pytest.approx(
        (0.0045167, 0.0409167, 0.095, 0.095), abs=1e-7
    )
    assert (c[0][2], c[2][0], c[1][3], c[3][1]) == pytest.approx((0.00925,) * 4)
    assert c[0][1] == c[0][3] == c[1][2] == c[2][3] == 0.0
    return tr


def test_the_velocity_filter_predicts_and_corrects_by_a_centre_by_hand() -> None:
    """The track of ``_born_and_predicted`` corrected by the centre z = (1.1, 0) on û = (1, 0)
    (``rim_update`` off; R = diag(0.0036, 0.04)): S = diag(0.0081167, 0.0809167), x gains
    P₀₀/S₀₀ = 0.55647 and vx P₀₂/S₀₀ = 1.13963 on the innovation 0.1: x = 1.055647,
    vx = 0.113963; P₀₀ ← P₀₀·σ_r²/S₀₀ = 0.0020033, P₁₁ ← P₁₁·σ_t²/S₁₁ = 0.0202266,
    P₀₂ ← P₀₂·σ_r²/S₀₀ = 0.0041027, P₂₂ ← 0.095 − P₀₂²/S₀₀ = 0.0844584.  A feed at the same
    time (dt = 0, no centres) leaves it as it is."""
    tr = _born_and_predicted()
    tr.feed(0.1, [(1.1, 0.0, 1.0, 0.0)], dataclasses.replace(P, rim_update=False))
    assert (tr.x_m, tr.y_m, tr.vx_mps, tr.vy_mps) == pytest.approx(
        (1.055647, 0.0, 0.113963, 0.0), abs=1e-6
    )
    c = _rows(tr)
    assert (c[0][0], c[1][1], c[0][2], c[2][2]) == pytest.approx(
        (0.0020033, 0.0202266, 0.0041027, 0.0844584), abs=1e-7
    )
    assert c[0][2] == pytest.approx(c[2][0], abs=1e-15)
    before = ((tr.x_m, tr.y_m, tr.vx_mps, tr.vy_mps), [row[:] for row in c])
    tr.feed(0.1, [], P)
    assert ((tr.x_m, tr.y_m, tr.vx_mps, tr.vy_mps), _rows(tr)) == before


def test_the_velocity_filter_corrects_by_a_hit_on_the_rim_by_hand() -> None:
    """The track of ``_born_and_predicted`` (centre predicted at (1, 0)).

    On the ray: the centre z = (1.1, 0) on û = (1, 0) is the hit h = z − 0.2·û = (0.9, 0),
    the prediction 0.1 behind it: n̂ = (1, 0), e = r − |c − h| = 0.1, S = P₀₀ + σ_r² — the
    centre update's x and vx (1.055647, 0.113963), but across the ray nothing is measured:
    P₁₁ stays 0.0409167 (the centre update: 0.0202266).

    Across: the centre z = (1.1, 0) on û = (0, 1) is the hit h = (1.1, −0.2); c − h =
    (−0.1, 0.2), ·û = 0.2 > 0 (behind it): |c − h| = √0.05 = 0.223607, e = −0.0236068,
    n̂ = (−0.447214, 0.894427), S = 0.2·P₀₀ + 0.8·P₁₁ + σ_r² = 0.0372367; x ← x + P n̂ e/S:
    (1.0012806, −0.0232013, 0.0026225, −0.0052451).  The hit at the prediction itself
    (z = (1.0, 0.2) on û = (0, 1): c − h = 0) is not behind it: the centre update (R across
    û = (0, 1): σ_t² along x, σ_r² along y) moves y by P₁₁/(P₁₁ + σ_r²)·0.2 = 0.183826."""
    tr = _born_and_predicted()
    tr.feed(0.1, [(1.1, 0.0, 1.0, 0.0)], P)
    assert (tr.x_m, tr.y_m, tr.vx_mps, tr.vy_mps) == pytest.approx(
        (1.055647, 0.0, 0.113963, 0.0), abs=1e-6
    )
    assert _rows(tr)[1][1] == pytest.approx(0.0409167, abs=1e-7)
    tr = _born_and_predicted()
    tr.feed(0.1, [(1.1, 0.0, 0.0, 1.0)], P)
    assert (tr.x_m, tr.y_m, tr.vx_mps, tr.vy_mps) == pytest.approx(
        (1.0012806, -0.0232013, 0.0026225, -0.0052451), abs=1e-7
    )
    tr = _born_and_predicted()
    tr.feed(0.1, [(1.0, 0.2, 0.0, 1.0)], P)
    assert (tr.x_m, tr.y_m) == pytest.approx((1.0, 0.183826), abs=1e-6)


def test_a_filter_track_is_handed_on_once_fed_for_min_span() -> None:
    """The disc of ``test_an_approaching_disc_is_tracked_with_its_velocity`` with the filter
    and ``min_speed_mps`` 0 (so that speed alone would hand a new track on at once): no disc
    while its track has been fed for less than ``min_span_s`` (0.2 s) since its birth — at
    20 Hz, the first four steps of its life — and one from the fifth on."""
    ux, uy = _rays()
    tr = MoverTracker(dataclasses.replace(P, min_speed_mps=0.0), 0.2, 2.0)
    handed: list[tuple[float, int]] = []
    born = math.nan
    for k in range(20):
        t = 0.05 * (k + 1)
        tr.update(
            t, _disc_ranges(0.0, 0.0, ux, uy, 2.0 - 0.3 * t, 0.0, 0.2), 0.0, 0.0, ux + 1j * uy
        )
        if tr._tracks:
            (track,) = tr._tracks
            assert isinstance(track, movers._FilterTrack)
            born = track.born_s
            handed.append((t - born, len(tr.discs(t))))
    assert 0.3 < born < 0.6
    assert [n for _, n in handed[:4]] == [0, 0, 0, 0]
    assert all(n == 1 for _, n in handed[4:]) and len(handed) > 8
    assert all((age >= 0.2 - 1e-9) == (n == 1) for age, n in handed)


def test_the_velocity_filter_caps_the_speed_by_hand() -> None:
    """The track of ``_born_and_predicted`` corrected by the centre z = (2.0, 0) on û = (1, 0)
    (the prediction 0.8 m in front of its hit h = (1.8, 0): by the centre, with the rim too):
    the gains of ``test_the_velocity_filter_predicts_and_corrects_by_a_centre_by_hand`` on the
    innovation 1.0 give x = 1.556468 and vx = 1.13963 m/s, over ``max_speed_mps`` (0.6): the
    velocity is scaled to 0.6 m/s (the position as it is)."""
    tr = _born_and_predicted()
    tr.feed(0.1, [(2.0, 0.0, 1.0, 0.0)], P)
    assert P.max_speed_mps == 0.6
    assert (tr.x_m, tr.y_m) == pytest.approx((1.556468, 0.0), abs=1e-6)
    assert (tr.vx_mps, tr.vy_mps) == pytest.approx((0.6, 0.0), abs=1e-12)


def _closed_loop_off_line(params: PFOAParams, start_m: float, offset_m: float) -> float:
    """:func:`_closed_loop` with the disc starting at (``start_m``, ``offset_m``)."""
    planner = Planner(params)
    ux0, uy0 = _rays()
    x = y = 0.0
    cx, cy = start_m, offset_m
    gap = math.inf
    for _ in range(120):
        ranges = _disc_ranges(x, y, ux0, uy0, cx, cy, 0.2)
        cmd = planner.step(ranges.tolist(), (x, y, 0.0), (4.0, 0.0), 0.05)
        x, y = x + cmd.vx * 0.05, y + cmd.vy * 0.05
        cx -= 0.45 * 0.05
        gap = min(gap, math.hypot(cx - x, cy - y) - 0.4)
    return gap


def test_with_the_cruise_a_robot_gets_out_of_the_way_of_a_mover_off_its_line() -> None:
    """The navigator as it ships (the cruise on, P17): a disc driving at it 5 or 10 cm off its
    line from 2, 2.5 or 3 m is kept ≥ 0.2 m away; without the moving-obstacle estimate one of
    these passes (2.5 m, 5 cm) comes to 0.19 m.  (Exactly head-on the side taken is a coin
    flip either way: :func:`test_a_robot_gets_out_of_the_way_of_a_mover` runs without the
    cruise.)"""
    nav = PFOAParams.navigator()
    scenes = [(s, o) for s in (2.0, 2.5, 3.0) for o in (0.05, 0.1)]
    assert min(_closed_loop_off_line(nav, s, o) for s, o in scenes) >= 0.2
    off = nav.replace(**{"peers.movers.enabled": False})
    assert _closed_loop_off_line(off, 2.5, 0.05) < 0.2
