"""The plain potential field baseline: eqs. 7, 8 and 15 with heading control — no grid, no
histogram, no CV weighting, no valley steering, no memory (beyond the velocity lag).

It shares the force law, the translation law and the heading loop with :class:`pfoa.Planner`
(:mod:`pfoa.forces`, :mod:`pfoa.heading`), so the difference between the two is exactly the
paper's contribution.  It is trapped by a U-shaped obstacle that opens toward the robot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from pfoa.command import Command, Diagnostics, SteeringMode, stop_command
from pfoa.fields import ParamGroup, param
from pfoa.forces import (
    CommandBuilder,
    attraction,
    goal_fade,
    repulsion,
    smooth_velocity,
    travel_velocity,
)
from pfoa.geometry import StaticMap, ray_directions
from pfoa.heading import HeadingController
from pfoa.kinematics import KiwiDrive
from pfoa.robot import RobotParams
from pfoa.validation import validate_step

__all__ = ["PotentialFieldParams", "PotentialFieldPlanner"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PotentialFieldParams(ParamGroup):
    """Parameters of the plain potential field (the same defaults as :class:`PFOAParams`)."""

    robot: RobotParams = field(default_factory=RobotParams)
    k_att: float = param(1.0, "positive")  # eq. 7
    k_rep: float = param(0.08, "non_negative")  # eq. 8
    d0_m: float = param(1.5, "positive")  # eq. 8
    att_saturation_m: float | None = 1.0
    goal_fade_m: float = param(0.8, "non_negative")
    k_omega: float = param(0.8, "positive")  # eq. 5
    max_omega_radps: float = param(1.5, "positive")
    max_speed_mps: float = param(0.6, "positive")
    slowdown_radius_m: float = param(0.5, "positive")
    arrival_tolerance_m: float = param(0.15, "positive")
    # first-order lag on the commanded velocity; 0: none
    velocity_smoothing_s: float = param(0.3, "non_negative")


class PotentialFieldPlanner:
    """F_total = F_att − F_rep followed at up to max speed; the body turns toward the goal."""

    def __init__(
        self, params: PotentialFieldParams | None = None, *, world_map: StaticMap | None = None
    ) -> None:
        del world_map  # local method: the map is not used
        p = params if params is not None else PotentialFieldParams()
        self.params = p
        self._drive = KiwiDrive(p.robot)
        self._heading = HeadingController(p.k_omega, p.max_omega_radps)
        self._cmd = CommandBuilder(self._drive)
        self._full_speed_force = p.k_att * p.slowdown_radius_m
        self._v_prev = (0.0, 0.0)

    @property
    def robot(self) -> RobotParams:
        return self.params.robot

    def reset(self) -> None:
        """Forget the previous velocity (the only state: the velocity lag)."""
        self._v_prev = (0.0, 0.0)

    def step(
        self,
        ranges_m: Sequence[float] | npt.ArrayLike,
        pose: Sequence[float],
        goal: Sequence[float],
        dt: float,
    ) -> Command:
        p = self.params
        ranges, pose_t, goal_t = validate_step(ranges_m, pose, goal, dt, p.robot.n_ir)
        yaw = pose_t[2]
        hs = self._heading.update(pose_t, goal_t)
        dist = math.hypot(hs.dx, hs.dy)
        fax, fay, fa = attraction(hs.dx, hs.dy, p.k_att, p.att_saturation_m)
        ux, uy = ray_directions(p.robot, yaw).T
        frx, fry = repulsion(
            ranges, ux.tolist(), uy.tolist(), p.k_rep, p.d0_m, p.robot.ir_min_range_m
        )
        g = goal_fade(dist, p.goal_fade_m)
        frx, fry = frx * g, fry * g
        ftx, fty = fax - frx, fay - fry  # eq. 15
        arrived = dist <= p.arrival_tolerance_m
        diag = Diagnostics(
            heading_error_rad=hs.e_theta_rad,
            f_att=fa,
            f_rep=math.hypot(frx, fry),
            f_total=math.hypot(ftx, fty),
            mode=SteeringMode.ARRIVED if arrived else SteeringMode.FORCE,
        )
        if arrived:
            self._v_prev = (0.0, 0.0)
            return stop_command(diag)
        vx, vy = travel_velocity(ftx, fty, p.max_speed_mps, self._full_speed_force)
        if p.velocity_smoothing_s > 0.0:
            vx, vy = smooth_velocity(
                (vx, vy), self._v_prev, (frx, fry), float(dt), p.velocity_smoothing_s
            )
        cmd = self._cmd.build(vx, vy, hs.omega_radps, yaw, diag)
        self._v_prev = (cmd.vx, cmd.vy)
        return cmd
