"""benchmarks/trace_soccer.py: one step's lost seconds, split along the chain of velocities."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import trace_soccer as ts  # benchmarks/ is not a package: on the path above


def _lost() -> dict[str, float]:
    return dict.fromkeys(ts.KEYS + ts.HITS + ts.CF, 0.0)


def test_step_loss_hand_computed() -> None:
    # goal along +x; the wish 0.5 m/s at 90° − 60° off x is (0.25, 0.433); the target 45° off
    row = {
        "wish": (0.25, 0.5 * math.sqrt(3) / 2),
        "lagged": (0.2, 0.3),
        "layer": (0.1, 0.3),
        "presat": (0.1, 0.3),
        "cmd": (0.09, 0.27),
        "target": (1.0, 1.0),
        "n_peer": 1,
        "n_mover": 0,
    }
    lost = _lost()
    ts._step_loss(lost, row, (0.0, 0.0), (1.0, 0.0), 0.05, 0.05, 0.6, False, False)
    k = 0.05 / 0.6
    assert lost["speed"] == pytest.approx(k * 0.1)  # 0.6 − |w| = 0.1
    assert lost["route"] == pytest.approx(k * 0.5 * (1 - math.sqrt(0.5)))  # |w|(1 − cos 45°)
    assert lost["forces"] == pytest.approx(k * (0.5 - 0.25) - lost["route"])
    assert lost["lag"] == pytest.approx(k * 0.05)
    assert lost["peer"] == pytest.approx(k * 0.1) and lost["mover"] == 0.0
    assert lost["sat"] == pytest.approx(k * 0.01)
    assert lost["ramp"] == pytest.approx(k * (0.09 - 0.05))
    # the links add up to the step's loss dt·(1 − v·ĝ/v_c)
    assert sum(lost[key] for key in ts.KEYS) == pytest.approx(0.05 * (1 - 0.05 / 0.6))


def test_step_loss_start_and_goal_zone_take_the_whole_step() -> None:
    row = {"cmd": (0.3, 0.0), "target": (1.0, 0.0)}
    lost = _lost()
    ts._step_loss(lost, row, (0.0, 0.0), (1.0, 0.0), 0.3, 0.05, 0.6, True, False)
    ts._step_loss(lost, row, (0.0, 0.0), (1.0, 0.0), 0.15, 0.05, 0.6, False, True)
    assert lost["start"] == pytest.approx(0.025) and lost["goal"] == pytest.approx(0.0375)
    assert sum(lost[key] for key in ts.KEYS) == pytest.approx(0.0625)


def test_the_step_log_keeps_the_planners_own_cruise_speed_and_d0() -> None:
    """``--set motion.max_speed_mps=0.4 --set forces.d0_m=1.0``: the split's v_c and the
    forces' d₀ are the planner's, not the defaults (0.6 m/s, 1.5 m)."""
    from pfoa import make_planner

    log = ts.StepLog()
    pl = make_planner("pfoa", **{"motion.max_speed_mps": 0.4, "forces.d0_m": 1.0})
    log.robot_of[id(pl)] = "b1"
    orig = ts._install(log)
    try:
        pl.step([2.0] * 9, (0.0, 0.0, 0.0), (3.0, 0.0), 0.05)
    finally:
        ts._restore(orig)
    (row,) = log.rows["b1"]
    assert row["vc"] == 0.4 and row["d0"] == 1.0 and row["radius"] == pl.params.robot.radius_m


def test_hit_class_reads_d0_from_the_step() -> None:
    """A ray of 1.2 m is within the default d₀ (1.5 m) but not within the step's d₀ = 1.0 m."""
    row = {"ray": (1.2, 1.0, 0.0), "d0": 1.0, "radius": 0.2}
    state = np.zeros((1, 6))
    assert ts._hit_class(row, (0.0, 0.0), state, 0, [True], (-6.0, -4.5, 6.0, 4.5)) == "f:none"
    row["d0"] = 1.5
    assert ts._hit_class(row, (0.0, 0.0), state, 0, [True], (-6.0, -4.5, 6.0, 4.5)) == "f:other"
