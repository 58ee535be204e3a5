"""pfoa.movers: a new track born from its earlier hits in the memory (``birth_history_s``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pfoa.movers import MoverParams, MoverTracker, _FilterTrack

DT_S = 0.025  # 40 Hz


def _tracker(p: MoverParams, rays: list[float]) -> tuple[MoverTracker, np.ndarray]:
    """A tracker of a robot of radius 0.2 m at the origin, d_max 2.0 m, rays at ``rays``
    radians."""
    u = np.exp(1j * np.asarray(rays, dtype=float))
    return MoverTracker(p, robot_radius_m=0.2, max_range_m=2.0, min_range_m=0.1), u


def test_a_track_born_with_history_runs_the_filter_from_its_first_step() -> None:
    # history: z0 = (2.1, 0) at t = 0 on a ray along +x; now z1 = (2.06, 0) at t = 0.1.
    # Born at z0 at rest: P00 = σ_r² = 0.0036, P22 = σ_v² = 0.09.  Predict dt = 0.1, q 0.05:
    # P00 = 0.0036 + 0.1·(0.1·0.09) + 0.05·0.001/3 = 0.00451667, P20 = 0.009 + 0.05·0.01/2 =
    # 0.00925.  The hit h = z1 − 0.2 = 1.86, the estimate 2.1 lies behind it: rim update,
    # dist 0.24, e = 0.2 − 0.24 = −0.04, S = P00 + 0.0036 = 0.00811667;
    # vx = (0.00925 / S)·e = −0.0455852, x = 2.1 + (P00 / S)·e = 2.0777413.
    p = MoverParams()
    tr = _FilterTrack(0.1, [(2.06, 0.0, 1.0, 0.0)], p, [(0.0, [(2.1, 0.0, 1.0, 0.0)])])
    assert tr.vx_mps == pytest.approx(-0.0455852, abs=1e-6)
    assert tr.x_m == pytest.approx(2.0777413, abs=1e-6)
    assert tr.vy_mps == 0.0 and tr.y_m == 0.0
    assert tr.born_s == 0.1 and tr.seen_s == 0.1  # handed on after min_span_s, as any track


def test_history_chains_back_the_remembered_hits_near_the_new_centre() -> None:
    # one ray along +x reads 1.70, 1.65, nothing, 1.60 at t = 0, 0.025, 0.05, 0.075
    # (beyond reach_m 1.5: remembered, not tested); a ray along +y reads 1.60 (centre
    # (0, 2.0), 2.8 m from the new centre: not the track's).  Centres o + (e + r)·û:
    # 0.2 + 1.9 = 2.1, 2.05, 2.0.  A new centre (1.95, 0) at t = 0.1 chains back to all three
    # (each within gate_m 0.35 of the one after), oldest first; with birth_history_s 0.06 only
    # the steps from t = 0.04 on.  (Every remembered hit: ``history_moving`` off.)
    p = MoverParams(birth_history_s=1.0, history_moving=False)
    tm, u = _tracker(p, [0.0, math.pi / 2])
    for k, r in enumerate([1.70, 1.65, math.inf, 1.60]):
        tm.update(k * DT_S, np.array([r, 1.60]), 0.0, 0.0, u)
    hist = tm._history(0.1, [(1.95, 0.0, 1.0, 0.0)])
    assert [t for t, _ in hist] == [0.0, DT_S, 3 * DT_S]
    assert [len(pts) for _, pts in hist] == [1, 1, 1]
    assert [pts[0][0] for _, pts in hist] == pytest.approx([2.1, 2.05, 2.0])
    assert all(pts[0][1:] == pytest.approx((0.0, 1.0, 0.0)) for _, pts in hist)
    tm.params = dataclasses.replace(p, birth_history_s=0.06)
    assert [t for t, _ in tm._history(0.1, [(1.95, 0.0, 1.0, 0.0)])] == [3 * DT_S]


@pytest.mark.parametrize("moving_only", [False, True])
def test_history_moving_takes_only_the_hits_that_were_moving_when_read(moving_only: bool) -> None:
    # the ray along +x reads 1.90, nothing, nothing, 1.60 (remembered reach 1.90, 2.0, 2.0,
    # 1.60; sensor at x = 0.2).  The hit of t = 0.075 (s = 1.60 along the ray) was looked at
    # by the three rays before it (reach ≥ 1.50) and passed by all three (reach ≥ 1.70):
    # moving.  The hit of t = 0 had no ray before it: standing.  Both centres (2.3 and 2.0)
    # chain back from (1.95, 0) at t = 0.1; with ``history_moving`` only the moving one.
    p = MoverParams(birth_history_s=1.0, history_moving=moving_only)
    tm, u = _tracker(p, [0.0])
    for k, r in enumerate([1.90, math.inf, math.inf, 1.60]):
        tm.update(k * DT_S, np.array([r]), 0.0, 0.0, u)
    hist = tm._history(0.1, [(1.95, 0.0, 1.0, 0.0)])
    assert [t for t, _ in hist] == ([3 * DT_S] if moving_only else [0.0, 3 * DT_S])
    assert [pts[0][0] for _, pts in hist] == pytest.approx([2.0] if moving_only else [2.3, 2.0])


@pytest.mark.parametrize(("history_s", "moving"), [(0.0, False), (1.0, True)])
def test_a_mover_driving_in_from_beyond_reach_is_born_with_its_velocity(
    history_s: float, moving: bool
) -> None:
    # a disc drives at the robot along its ray at 0.4 m/s: read 1.90, 1.89, ... (0.01 m a
    # step), beyond reach_m 1.5 until 1.50.  The first hit within reach is a moving one (the
    # earlier readings passed it) and is born: at rest (off), or from the 40 remembered hits,
    # approaching at the true 0.4 m/s (on: −0.401, from the hits that were moving).
    p = MoverParams(birth_history_s=history_s)
    tm, u = _tracker(p, [0.0])
    for k in range(41):
        tm.update(k * DT_S, np.array([1.90 - 0.01 * k]), 0.0, 0.0, u)
    (tr,) = tm._tracks
    assert isinstance(tr, _FilterTrack) and tr.born_s == 40 * DT_S
    if moving:
        assert tr.vx_mps == pytest.approx(-0.4, abs=0.02) and tr.vy_mps == 0.0
    else:
        assert tr.vx_mps == 0.0 and tr.vy_mps == 0.0
