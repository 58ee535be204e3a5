"""Robot geometry and drive limits shared by the planners, the simulator and real robots.

Frames: field frame x, y in metres, yaw counter-clockwise from +x; body frame +x
forward.  IR sensor i (i = 0..8) points at body angle i·40° (the paper's "distributed
circumferentially at 40° angular intervals", section 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pfoa.validation import require_finite

__all__ = ["RobotParams"]


@dataclass(frozen=True, slots=True)
class RobotParams:
    """A three-wheeled omnidirectional (kiwi-drive) robot with 9 IR range sensors.

    Wheel i sits at body angle ``wheel_angles_rad[i]`` at ``wheel_base_m`` from the centre and
    drives tangentially (counter-clockwise positive).  The default angles put wheel 1 at the back
    (180°) and the robot's front between wheels 0 (60°) and 2 (300°).

    ``max_wheel_speed_radps`` = 12 rad/s with a 0.05 m wheel gives a 0.6 m/s rim speed: the robot
    can then translate at ≥ 0.6 m/s in every direction (worst direction: 0.6 / cos 30° ≥ 0.6), the
    ≈0.6 m/s of the paper arenas.
    """

    radius_m: float = 0.20
    wheel_radius_m: float = 0.05
    wheel_base_m: float = 0.17
    wheel_angles_rad: tuple[float, float, float] = (
        math.radians(60.0),
        math.radians(180.0),
        math.radians(300.0),
    )
    max_wheel_speed_radps: float = 12.0
    max_wheel_accel_radps2: float = 60.0
    n_ir: int = 9
    ir_spacing_rad: float = math.radians(40.0)
    ir_min_range_m: float = 0.10  # eq. 10's d_min
    ir_max_range_m: float = 2.00  # eq. 10's d_max

    def __post_init__(self) -> None:
        require_finite(
            self,
            ("radius_m", "wheel_radius_m", "wheel_base_m", "max_wheel_speed_radps"),
            strict=True,
        )
        if len(self.wheel_angles_rad) != 3:
            raise ValueError("RobotParams.wheel_angles_rad must hold exactly 3 angles")
        if not 0.0 < self.ir_min_range_m < self.ir_max_range_m:
            raise ValueError("RobotParams needs 0 < ir_min_range_m < ir_max_range_m")
        if self.n_ir < 1:
            raise ValueError("RobotParams.n_ir must be >= 1")

    @property
    def ir_angles_rad(self) -> tuple[float, ...]:
        """Body-frame bearing of each IR sensor: i·40° (section 2)."""
        return tuple(i * self.ir_spacing_rad for i in range(self.n_ir))

    @property
    def max_rim_speed_mps(self) -> float:
        """Wheel rim speed at the wheel-speed limit."""
        return self.max_wheel_speed_radps * self.wheel_radius_m

    @property
    def max_rim_accel_mps2(self) -> float:
        """Wheel rim acceleration at the acceleration limit (the body's in its worst direction)."""
        return self.max_wheel_accel_radps2 * self.wheel_radius_m

    @property
    def max_translation_speed_mps(self) -> float:
        """Speed reachable in every direction (ω = 0): rim speed / max_i |sin(θ_i − α)| ≥ rim."""
        slowest = min(
            1.0 / max(abs(math.sin(a - math.radians(k))) for a in self.wheel_angles_rad)
            for k in range(360)
        )
        return self.max_rim_speed_mps * slowest
