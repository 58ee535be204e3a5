"""pfoa.movers: moving IR obstacles — moving hits, tracks, and the velocity layer against them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pfoa.movers import MoverParams, MoverTracker, moving_hits
from pfoa.orca import OrcaParams, orca_velocity
from pfoa.params import PFOAParams
from pfoa.planner import Planner

P = MoverParams()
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
    tr = MoverTracker(P, 0.2, 2.0)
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
    drives at it head-on; without it, the potential field alone lets it come closer."""
    on = _closed_loop(PFOAParams.navigator())
    off = _closed_loop(PFOAParams.navigator().replace(**{"peers.movers.enabled": False}))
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


def test_moving_hits_is_the_plain_rule() -> None:
    """The vectorised complex form against the rule hit by hit, on seeded random rays crowded
    round the hits (so that every branch is taken)."""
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
