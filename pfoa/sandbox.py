"""A small kinematic stand-in for the simulator (no pymunk): integrate wheel speeds, cast IR rays.

For closed-loop tests of the planners and for trying a planner on a laptop.  The robot moves with
the forward kinematics of its saturated wheel speeds (no traction limits, no dynamics); IR ranges
are cast from each sensor on the body's edge along its ray, clipped to
[d_min, d_max] and ``inf`` beyond d_max.  Contact with an obstacle is recorded, not resolved: a
robot that touches a wall is stopped there and ``contacts`` counts it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from pfoa.equations import wrap_angle
from pfoa.geometry import StaticMap, cast_rays, has_arrived, point_clearance
from pfoa.interface import PlannerProtocol
from pfoa.kinematics import KiwiDrive, body_to_field
from pfoa.robot import RobotParams

__all__ = ["EpisodeResult", "KinematicWorld", "run_episode"]


@dataclass
class KinematicWorld:
    world: StaticMap
    robot: RobotParams
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    contacts: int = 0
    _drive: KiwiDrive = field(init=False, repr=False)
    _in_contact: bool = field(init=False, default=False, repr=False)

    def __post_init__(self) -> None:
        self._drive = KiwiDrive(self.robot)

    def ranges(self) -> npt.NDArray[np.float64]:
        x, y, yaw = self.pose
        ang = yaw + np.asarray(self.robot.ir_angles_rad)
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        origins = np.array([x, y]) + self.robot.radius_m * dirs
        d = cast_rays(origins, dirs, self.robot.ir_max_range_m, self.world)
        return np.where(np.isinf(d), d, np.maximum(d, self.robot.ir_min_range_m))

    def clearance(self) -> float:
        """Distance from the robot's surface to the nearest obstacle surface."""
        return point_clearance(self.pose[:2], self.world) - self.robot.radius_m

    def step(self, wheel_speeds_radps: npt.ArrayLike, dt: float, substeps: int = 5) -> None:
        phi = self._drive.saturate(wheel_speeds_radps)
        bvx, bvy, omega = self._drive.forward(phi)
        h = dt / substeps
        for _ in range(substeps):
            x, y, yaw = self.pose
            vx, vy = body_to_field(bvx, bvy, yaw)
            nxt = (
                x + vx * h,
                y + vy * h,
                wrap_angle(yaw + omega * h),
            )
            if point_clearance(nxt[:2], self.world) < self.robot.radius_m:
                if not self._in_contact:
                    self.contacts += 1
                self._in_contact = True
                self.pose = (x, y, nxt[2])  # blocked: keep position, allow turning
            else:
                self._in_contact = False
                self.pose = nxt


@dataclass
class EpisodeResult:
    reached: bool
    time_s: float
    contacts: int
    min_clearance_m: float
    path: npt.NDArray[np.float64]  # (T, 3): x, y, yaw


def run_episode(
    planner: PlannerProtocol,
    world: StaticMap,
    start: tuple[float, float, float],
    goal: tuple[float, float],
    *,
    dt_s: float = 0.05,
    time_limit_s: float = 60.0,
    tolerance_m: float = 0.15,
) -> EpisodeResult:
    """Run one closed-loop episode with perfect pose and noise-free IR."""
    sim = KinematicWorld(world, planner.robot, start)
    path = [start]
    min_clear = sim.clearance()
    t = 0.0
    steps = round(time_limit_s / dt_s)
    for _ in range(steps):
        if has_arrived(sim.pose[0], sim.pose[1], goal, tolerance_m):
            return EpisodeResult(True, t, sim.contacts, min_clear, np.array(path))
        cmd = planner.step(sim.ranges().tolist(), sim.pose, goal, dt_s)
        sim.step(cmd.wheel_speeds, dt_s)
        t += dt_s
        path.append(sim.pose)
        min_clear = min(min_clear, sim.clearance())
    reached = has_arrived(sim.pose[0], sim.pose[1], goal, tolerance_m)
    return EpisodeResult(reached, t, sim.contacts, min_clear, np.array(path))
