"""Scenario: everything a run needs, as frozen dataclasses (loaded from TOML by ``sim.scenarios``).

Units are SI and in the field names; angles in radians (TOML files give degrees where a person
writes them, in fields ending ``_deg``, converted by the loader).
"""

from __future__ import annotations

import dataclasses as dc
from dataclasses import dataclass
from typing import Literal

from pfoa.robot import RobotParams

__all__ = [
    "FieldSpec",
    "GpsNoise",
    "ImuNoise",
    "IrNoise",
    "MoverSpec",
    "ObstacleSpec",
    "RobotSpec",
    "Scenario",
    "SensorSpec",
]

TimingMode = Literal["lockstep", "realtime"]


@dataclass(frozen=True)
class FieldSpec:
    """Playing area; ``walls`` puts a wall on each side (a 0.2 m robot must fit inside)."""

    x_min_m: float = -0.3
    y_min_m: float = -0.3
    x_max_m: float = 10.3
    y_max_m: float = 10.3
    walls: bool = True
    wall_thickness_m: float = 0.05


@dataclass(frozen=True)
class ObstacleSpec:
    """Static obstacles. segments: (x1, y1, x2, y2); circles: (x, y, r); polygons: vertex lists."""

    segments: tuple[tuple[float, float, float, float], ...] = ()
    circles: tuple[tuple[float, float, float], ...] = ()
    polygons: tuple[tuple[tuple[float, float], ...], ...] = ()
    segment_thickness_m: float = 0.05


@dataclass(frozen=True)
class MoverSpec:
    """A scripted robot (a dynamic obstacle): no planner, follows its script.

    kind = "waypoints": visit ``waypoints`` in order (``loop`` to repeat);
    kind = "bounce": move along ``heading_rad`` and reflect off whatever it touches;
    kind = "random_walk": pick a new heading every ``turn_interval_s`` from the run's seeded RNG.
    """

    kind: Literal["waypoints", "bounce", "random_walk"] = "waypoints"
    speed_mps: float = 0.4
    waypoints: tuple[tuple[float, float], ...] = ()
    loop: bool = True
    heading_rad: float = 0.0
    turn_interval_s: float = 2.0


@dataclass(frozen=True)
class RobotSpec:
    """One robot: navigated (``planner`` set, ``goal`` set) or scripted (``mover`` set)."""

    id: str
    start: tuple[float, float, float]  # x, y, yaw
    goal: tuple[float, float] | None = None
    planner: str | None = "pfoa"
    mover: MoverSpec | None = None
    team: Literal["blue", "yellow", "none"] = "none"

    @property
    def navigated(self) -> bool:
        return self.mover is None and self.planner is not None and self.goal is not None


@dataclass(frozen=True)
class IrNoise:
    """IR noise: σ = sigma0 + k·d² (m), dropouts, a cone sampled by ``cone_rays`` rays."""

    enabled: bool = False
    sigma0_m: float = 0.005
    sigma_k_per_m: float = 0.02
    dropout_prob: float = 0.02
    cone_half_angle_rad: float = 0.05235987755982988  # 3°
    cone_rays: int = 3
    rate_hz: float = 26.0


@dataclass(frozen=True)
class GpsNoise:
    enabled: bool = True
    sigma_m: float = 0.05
    rate_hz: float = 10.0


@dataclass(frozen=True)
class ImuNoise:
    enabled: bool = True
    yaw_sigma_rad: float = 0.01
    yaw_rate_sigma_radps: float = 0.01


@dataclass(frozen=True)
class SensorSpec:
    ir: IrNoise = dc.field(default_factory=IrNoise)
    gps: GpsNoise = dc.field(default_factory=GpsNoise)
    imu: ImuNoise = dc.field(default_factory=ImuNoise)
    use_kalman_pose: bool = True  # False: navigation gets true pose (paper mode)


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str = ""
    field: FieldSpec = dc.field(default_factory=FieldSpec)
    obstacles: ObstacleSpec = dc.field(default_factory=ObstacleSpec)
    robots: tuple[RobotSpec, ...] = ()
    robot: RobotParams = dc.field(default_factory=RobotParams)
    sensors: SensorSpec = dc.field(default_factory=SensorSpec)
    duration_s: float = 60.0
    timing: TimingMode = "lockstep"
    control_dt_s: float = 0.05
    physics_dt_s: float = 1.0 / 200.0
    arrival_tolerance_m: float = 0.15
    paper_mode: bool = False  # noise off, no grid forgetting, true pose
    # an arrived navigated robot keeps getting its planner's commands (it holds station at its
    # goal and gives way to the others); its arrival stays latched; never in paper mode
    hold_after_arrival: bool = True

    @property
    def holds_after_arrival(self) -> bool:
        """Whether arrived robots keep being commanded (``hold_after_arrival``, off in paper
        mode)."""
        return self.hold_after_arrival and not self.paper_mode

    @property
    def navigated(self) -> tuple[RobotSpec, ...]:
        return tuple(r for r in self.robots if r.navigated)

    @property
    def robot_ids(self) -> tuple[str, ...]:
        return tuple(r.id for r in self.robots)
