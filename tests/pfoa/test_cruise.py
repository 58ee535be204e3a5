"""pfoa.cruise (P17): the top speed in the direction of travel from the wheels, where clear."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pfoa.cruise import CruiseLaw, wheel_speed_cap
from pfoa.geometry import StaticMap
from pfoa.kinematics import KiwiDrive
from pfoa.params import PFOAParams
from pfoa.peers import Peer
from pfoa.planner import Planner
from pfoa.robot import RobotParams
from pfoa.sandbox import KinematicWorld
from tests.pfoa.test_stopping import _arrival_time

ROBOT = RobotParams()
ANGLES = ROBOT.wheel_angles_rad  # 60°, 180°, 300°
COS30 = math.cos(math.radians(30.0))


def test_the_cap_by_hand() -> None:
    """Rim 12 rad/s × 0.05 m = 0.6 m/s, L = 0.17 m.  Straight ahead (β = 0): sᵢ = sin(−60°),
    sin(−180°), sin(−300°) = −cos 30°, 0, +cos 30° → 0.6/cos 30° = 0.6928 m/s; across
    (β = 90°): sᵢ = ½, −1, ½ → 0.6 m/s; at 30° (a wheel's axis): sᵢ = −½, ½, 1 → 0.6.  With
    ω = 0.3 rad/s straight ahead the wheel at 300° takes L·ω = 0.051 m/s: (0.6 − 0.051)/cos 30°
    = 0.6339 m/s; with ω = 1: (0.6 − 0.17)/cos 30° = 0.4965 m/s; either sign of ω alike."""
    cap = wheel_speed_cap
    assert cap(0.0, 0.0, ANGLES, 0.6, 0.17) == pytest.approx(0.6 / COS30)
    assert cap(math.pi / 2, 0.0, ANGLES, 0.6, 0.17) == pytest.approx(0.6)
    assert cap(math.radians(30.0), 0.0, ANGLES, 0.6, 0.17) == pytest.approx(0.6)
    assert cap(math.radians(60.0), 0.0, ANGLES, 0.6, 0.17) == pytest.approx(0.6 / COS30)
    assert cap(0.0, 0.3, ANGLES, 0.6, 0.17) == pytest.approx(0.549 / COS30)
    assert cap(0.0, -0.3, ANGLES, 0.6, 0.17) == pytest.approx(0.549 / COS30)
    assert cap(0.0, 1.0, ANGLES, 0.6, 0.17) == pytest.approx(0.43 / COS30)
    assert cap(0.0, 4.0, ANGLES, 0.6, 0.17) == 0.0  # the turn alone exceeds the wheels


@pytest.mark.parametrize("beta_deg", [0.0, 17.0, 45.0, 90.0, 133.0, 200.0, 301.0])
@pytest.mark.parametrize("omega", [0.0, 0.4, -0.9, 1.5])
def test_at_the_cap_the_busiest_wheel_is_at_its_limit(beta_deg: float, omega: float) -> None:
    """The inverse kinematics at the cap: max |φ̇ᵢ| = 12 rad/s exactly (the wheels' limit)."""
    b = math.radians(beta_deg)
    v = wheel_speed_cap(b, omega, ANGLES, ROBOT.max_rim_speed_mps, ROBOT.wheel_base_m)
    wheels = KiwiDrive(ROBOT).inverse(v * math.cos(b), v * math.sin(b), omega)
    assert max(abs(w) for w in wheels) == pytest.approx(ROBOT.max_wheel_speed_radps)


def test_the_gate_and_the_floor_by_hand() -> None:
    """Clear 0.3 m, full 0.6 m: the nearest thing at 0.2 m → 0.6 m/s; at 0.45 m (half way)
    0.6 + ½·(0.6928 − 0.6) = 0.6464 m/s; at 1 m 0.6928; across the body (β = 90°) or in a
    hard turn (ω = 1: the cap 0.4965 < 0.6) 0.6 m/s at any distance, never less."""
    law = CruiseLaw(ROBOT, 0.6, 0.3, 0.6)
    assert law.top_speed(1.0, 0.0, 0.0, 0.0, 0.2) == 0.6
    assert law.top_speed(1.0, 0.0, 0.0, 0.0, 0.45) == pytest.approx(0.6 + 0.5 * (0.6 / COS30 - 0.6))
    assert law.top_speed(1.0, 0.0, 0.0, 0.0, 1.0) == pytest.approx(0.6 / COS30)
    assert law.top_speed(0.0, 1.0, 0.0, 0.0, 1.0) == pytest.approx(0.6)  # across
    assert law.top_speed(0.0, 1.0, math.pi / 2, 0.0, 1.0) == pytest.approx(0.6 / COS30)  # ahead
    assert law.top_speed(1.0, 0.0, 0.0, 1.0, 1.0) == 0.6
    assert law.top_speed(0.0, 0.0, 0.0, 0.0, 1.0) == 0.6


def _top_speed(
    world: StaticMap,
    start: tuple[float, float, float],
    cruise: bool,
    within_m: float = math.inf,
    peers: tuple[Peer, ...] = (),
) -> float:
    """The navigator's fastest commanded speed driving from ``start`` toward (4, start y) for
    2 s, over the steps with an IR reading below ``within_m``."""
    pl = Planner(PFOAParams.navigator({"motion.cruise": cruise}))
    sim = KinematicWorld(world, pl.robot, start)
    top = 0.0
    for _ in range(40):
        ranges = sim.ranges()
        cmd = pl.step(ranges, sim.pose, (4.0, start[1]), 0.05, peers=peers)
        if min(ranges) < within_m or within_m == math.inf:
            top = max(top, cmd.speed_mps)
        sim.step(cmd.wheel_speeds, 0.05)
    return top


def test_the_navigator_cruises_in_the_open_and_not_beside_a_wall() -> None:
    """Facing its goal in the open the navigator drives at 0.69 m/s (0.6 without the cruise);
    along a wall 0.25 m from its surface, while a reading is below the 0.3 m of
    ``motion.cruise_clear_m``, at 0.6 m/s."""
    open_world = StaticMap.build([(-3.0, -3.0, 6.0, -3.0)])
    assert _top_speed(open_world, (0.0, 0.0, 0.0), True) == pytest.approx(0.6 / COS30, abs=1e-3)
    assert _top_speed(open_world, (0.0, 0.0, 0.0), False) == pytest.approx(0.6)
    wall = StaticMap.build([(-3.0, 0.45, 6.0, 0.45)])
    assert 0.5 < _top_speed(wall, (0.0, 0.0, 0.0), True, 0.3) <= 0.6 + 1e-9


def test_with_a_peer_known_the_layer_holds_the_command_to_max_speed() -> None:
    """A standing peer 4 m behind (far outside every gate): the velocity layer keeps its limit,
    0.6 m/s, so the cruise gives nothing."""
    open_world = StaticMap.build([(-3.0, -3.0, 6.0, -3.0)])
    peer = (Peer(-4.0, 0.0, 0.0, 0.0, 0.2, 0.0, "b9"),)
    assert _top_speed(open_world, (0.0, 0.0, 0.0), True, peers=peer) <= 0.6 + 1e-9


def test_the_ramp_off_its_middle_and_the_gate_itself() -> None:
    """Clear 0.3 m, full 0.6 m: at 0.36 m a fifth of the way, 0.6 + 0.2·(0.6928 − 0.6) =
    0.6186 m/s (its middle, 0.45 m, reads ½ whichever way the ramp runs); at 0.54 m four
    fifths; the gate itself is 0 inside the clear distance, never negative."""
    law = CruiseLaw(ROBOT, 0.6, 0.3, 0.6)
    extra = 0.6 / COS30 - 0.6
    assert law.top_speed(1.0, 0.0, 0.0, 0.0, 0.36) == pytest.approx(0.6 + 0.2 * extra)
    assert law.top_speed(1.0, 0.0, 0.0, 0.0, 0.54) == pytest.approx(0.6 + 0.8 * extra)
    assert law.gate(0.36) == pytest.approx(0.2)
    assert law.gate(0.2) == 0.0
    assert law.gate(0.3) == 0.0
    assert law.gate(0.6) == 1.0


def test_the_body_direction_is_the_field_direction_less_the_yaw() -> None:
    """Travel along 45° (field) at yaw 45°: β = 0, straight ahead, 0.6928 m/s; at yaw −45°
    β = 90°, across, 0.6 m/s (the cap is even in β and repeats every 60° at ω = 0, so a yaw
    of 90° cannot tell β = α − yaw from α + yaw)."""
    law = CruiseLaw(ROBOT, 0.6, 0.3, 0.6)
    c = math.cos(math.pi / 4)
    assert law.top_speed(c, c, math.pi / 4, 0.0, 1.0) == pytest.approx(0.6 / COS30)
    assert law.top_speed(c, c, -math.pi / 4, 0.0, 1.0) == pytest.approx(0.6)


@pytest.mark.parametrize("bad", [(math.nan, 0.0), (0.0, math.nan), (math.nan, math.nan)])
def test_a_direction_or_turn_that_is_not_a_number_allows_nothing_more(
    bad: tuple[float, float],
) -> None:
    """A NaN β or ω makes every wheel's bound NaN: the cap is 0 (not inf), the top speed
    ``max_speed``; a NaN distance closes the gate."""
    assert wheel_speed_cap(bad[0], bad[1], ANGLES, 0.6, 0.17) == 0.0
    law = CruiseLaw(ROBOT, 0.6, 0.3, 0.6)
    assert law.top_speed(1.0, 0.0, bad[0], bad[1], 1.0) == 0.6
    assert law.gate(math.nan) == 0.0
    assert law.top_speed(1.0, 0.0, 0.0, 0.0, math.nan) == 0.6


def test_a_certain_grid_cell_the_rays_miss_closes_the_gate() -> None:
    """A certain cell 20° off every ray, ~0.2 m from the surface (the rays read nothing): the
    gap-filling term's nearest cell is the cruise's nearest thing, below the 0.3 m of
    ``motion.cruise_clear_m``; without the cell nothing is near."""
    kw = {"grid.time_decay": False, "grid.ray_clearing": False, "peers.enabled": False}
    pl = Planner(PFOAParams.navigator(kw))
    pl.step([math.inf] * 9, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05)
    assert pl._nearest() == math.inf
    b, r = math.radians(20.0), ROBOT.radius_m + 0.2
    pl.grid.add_hits(
        np.array([0.05 + r * math.cos(b)]),
        np.array([0.05 + r * math.sin(b)]),
        np.array([1.0]),
        t=pl.time_s,
    )
    pl.step([math.inf] * 9, (0.05, 0.05, 0.0), (5.05, 0.05), 0.05)
    gap = pl._s.grid_gap
    assert gap is not None
    assert 0.1 < gap.near_m < 0.3
    assert pl._nearest() == gap.near_m


def test_without_the_stopping_cap_the_plain_law_cruises_too() -> None:
    """``motion.stopping_cap`` off (P8's law as it is): 0.69 m/s in the open as with the cap."""
    open_world = StaticMap.build([(-3.0, -3.0, 6.0, -3.0)])
    pl = Planner(PFOAParams.navigator({"motion.stopping_cap": False}))
    sim = KinematicWorld(open_world, pl.robot, (0.0, 0.0, 0.0))
    top = 0.0
    for _ in range(40):
        cmd = pl.step(sim.ranges(), sim.pose, (4.0, 0.0), 0.05)
        top = max(top, cmd.speed_mps)
        sim.step(cmd.wheel_speeds, 0.05)
    assert top == pytest.approx(0.6 / COS30, abs=1e-3)


def _arrival(cruise: bool) -> tuple[float, float]:
    """The navigator alone in the open, 2.5 m to its goal, goal braking on, the wheels ramped
    at 3 m/s² as in the simulator: (time until within the arrival tolerance, the distance from
    the goal where it came to rest)."""
    return _arrival_time(True, cruise)


def test_goal_braking_from_the_cruise_still_stops_at_the_goal() -> None:
    """P15's braking is a speed of its own: from 0.69 m/s as from 0.6 it comes to rest at the
    0.10 m stop distance (c·dt + c²/2a = ρ − 0.10; P8's proportional law alone would let it
    come closer), and the ≈ 2 m cruised save ≈ 2·(1/0.6 − 1/0.693) = 0.45 s."""
    t0, rest0 = _arrival(False)
    t1, rest1 = _arrival(True)
    assert t1 < t0 - 0.35
    assert rest0 == pytest.approx(0.10, abs=1e-3)
    assert rest1 == pytest.approx(0.10, abs=1e-3)


def test_wheels_faster_than_max_speed_cruise_to_max_speed_over_cos_30() -> None:
    """A robot with 40 rad/s wheels (2 m/s at the rim) keeps ``max_speed`` = 0.6 m/s as its
    limit in the worst direction: straight ahead the cruise allows 0.6/cos 30° = 0.6928 m/s,
    not the drive's 2/cos 30° = 2.309 m/s; across, 0.6 m/s."""
    fast = dataclasses.replace(ROBOT, max_wheel_speed_radps=40.0)
    law = CruiseLaw(fast, 0.6, 0.3, 0.6)
    assert law.top_speed(1.0, 0.0, 0.0, 0.0, 1.0) == pytest.approx(0.6 / COS30)
    assert law.top_speed(0.0, 1.0, 0.0, 0.0, 1.0) == pytest.approx(0.6)
    # the default robot's rim, 12 × 0.05 = 0.6000000000000001 m/s, is max_speed itself
    assert CruiseLaw(ROBOT, 0.6, 0.3, 0.6)._rim == ROBOT.max_rim_speed_mps
