"""DriveRamp: the modelled wheels ramp like the simulator's, and give the mean body velocity."""

from __future__ import annotations

import numpy as np
import pytest

from estimation import DriveRamp
from sim.scenario import FieldSpec, RobotSpec, Scenario, SensorSpec
from sim.world import World


def test_ramp_by_hand() -> None:
    """Identity kinematics, a_max = 10 rad/s², dt = 0.1 s (reach 1 rad/s per step)."""
    d = DriveRamp(1, np.eye(3), 10.0)
    cmd = np.array([[2.0, 0.0, -1.0]])
    # peak 2 > reach 1: halfway at the end of the step, a quarter of the way on average
    np.testing.assert_allclose(d.advance(cmd, 0.1), [[0.5, 0.0, -0.25]])
    np.testing.assert_allclose(d.wheels, [[1.0, 0.0, -0.5]])
    # peak 1 = reach: arrives at the end of the step; mean 1 − 1/2 of the rest
    np.testing.assert_allclose(d.advance(cmd, 0.1), [[1.5, 0.0, -0.75]])
    np.testing.assert_allclose(d.wheels, [[2.0, 0.0, -1.0]])
    np.testing.assert_allclose(d.advance(cmd, 0.1), [[2.0, 0.0, -1.0]])  # holds the command
    d.reset()
    np.testing.assert_array_equal(d.wheels, np.zeros((1, 3)))
    with pytest.raises(ValueError, match="max_wheel_accel"):
        DriveRamp(1, np.eye(3), 0.0)
    with pytest.raises(ValueError, match="forward"):
        DriveRamp(1, np.eye(2), 1.0)


def test_ramp_follows_the_simulated_wheels() -> None:
    """The model's wheel speeds are the simulator's after every tick (same ramp, same limit)."""
    sc = Scenario(
        name="t",
        field=FieldSpec(0.0, 0.0, 6.0, 4.0),
        robots=(RobotSpec("a", (3.0, 2.0, 0.0)),),
        sensors=SensorSpec(),
    )
    w = World(sc, seed=0)
    d = DriveRamp(1, w.kiwi.forward_matrix, sc.robot.max_wheel_accel_radps2)
    rng = np.random.default_rng(2)
    for k in range(30):
        if k % 6 == 0:
            cmd = w.kiwi.saturate(rng.uniform(-12.0, 12.0, 3))
        w.step({"a": cmd})
        d.advance(w.command_of("a").reshape(1, 3), sc.control_dt_s)
        np.testing.assert_allclose(d.wheels[0], w.wheel_speeds("a"), atol=1e-9)
