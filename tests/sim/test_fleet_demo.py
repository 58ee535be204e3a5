"""The reciprocal rule in isolation (sim.fleet_demo): symmetric encounters of discs."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from pfoa.orca import OrcaParams
from sim.fleet_demo import CROSS_4, HEAD_ON, min_gap_m, plot_reciprocal_rule, simulate_discs


def _arrived(traj: np.ndarray, goals: object) -> np.ndarray:
    return np.asarray(np.hypot(*(traj[-1] - np.asarray(goals)).T) <= 0.06)


@pytest.mark.parametrize("layout", [HEAD_ON, CROSS_4], ids=["head-on", "cross-4"])
def test_keep_right_resolves_the_symmetric_encounter(layout: object) -> None:
    """Exactly symmetric starts: with the rule every disc arrives and none touches another."""
    starts, goals = layout  # type: ignore[misc]
    traj = simulate_discs(starts, goals, OrcaParams())
    assert _arrived(traj, goals).all()
    assert min_gap_m(traj) > 0.05
    # each passes on its own right: disc 0 drives +x and dips to −y on the way
    assert traj[:, 0, 1].min() < -0.1 and traj[:, 0, 1].max() <= 1e-9


@pytest.mark.parametrize("layout", [HEAD_ON, CROSS_4], ids=["head-on", "cross-4"])
def test_without_the_rule_symmetric_discs_deadlock(layout: object) -> None:
    """Plain ORCA (keep_right off) on exactly symmetric starts: the cut-offs only brake, the
    discs close in and stand."""
    starts, goals = layout  # type: ignore[misc]
    traj = simulate_discs(starts, goals, dataclasses.replace(OrcaParams(), keep_right=False))
    assert not _arrived(traj, goals).any()
    assert min_gap_m(traj) > 0.05  # stopped, not crashed


def _circle_12() -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """Twelve discs on a 1.5 m circle, each 2 cm off its place (seeded), goals opposite."""
    rng = np.random.default_rng(0)
    starts, goals = [], []
    for k in range(12):
        a = 2.0 * math.pi * k / 12
        x, y = 1.5 * math.cos(a), 1.5 * math.sin(a)
        dx, dy = 0.02 * rng.standard_normal(2)
        starts.append((x + float(dx), y + float(dy)))
        goals.append((-x, -y))
    return starts, goals


@pytest.mark.parametrize("zone_m", [0.0, 0.6], ids=["sides-everywhere", "goal-zone"])
def test_near_the_goal_no_side_ends_the_orbits_of_a_12_swap(zone_m: float) -> None:
    """A 12-disc circle swap: with every side kept up to the goal (zone 0) discs close to their
    goals are turned round peers beside them and some are still moving after 40 s; with sides
    given up within 0.6 m of the goal once the disc's wanted motion clears the peer on the other
    side (the default) all twelve arrive, none touching another (docs/results.md §8.8)."""
    starts, goals = _circle_12()
    params = dataclasses.replace(OrcaParams(), goal_zone_m=zone_m)
    traj = simulate_discs(starts, goals, params, duration_s=40.0)
    arrived = int(_arrived(traj, goals).sum())
    assert min_gap_m(traj) > 0.05
    if zone_m == 0.0:
        assert arrived <= 10
    else:
        assert arrived == 12


def test_figure_is_written(tmp_path: Path) -> None:
    out = plot_reciprocal_rule(tmp_path / "rule.png")
    assert out.is_file() and out.stat().st_size > 10_000
