"""pfoa.cruise (P17): the top speed in the direction of travel from the wheels, where clear."""

from __future__ import annotations

import math

import pytest

from pfoa.cruise import CruiseLaw, wheel_speed_cap
from pfoa.geometry import StaticMap
from pfoa.kinematics import KiwiDrive
from pfoa.params import PFOAParams
from pfoa.peers import Peer
from pfoa.planner import Planner
from pfoa.robot import RobotParams
from pfoa.sandbox import KinematicWorld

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
