"""Robot geometry and drive limits shared by the planners, the simulator and real robots.

Frames: field frame x, y in metres, yaw counter-clockwise from +x; body frame +x
forward.  IR sensor i (i = 0..8) points at body angle i·40° (the paper's "distributed
circumferentially at 40° angular intervals", section 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pfoa.fields import ParamGroup, param

__all__ = ["RobotParams"]


@dataclass(frozen=True, slots=True)
class RobotParams(ParamGroup):
    """A three-wheeled omnidirectional (kiwi-drive) robot with 9 IR range sensors.

    Wheel i sits at body angle ``wheel_angles_rad[i]`` at ``wheel_base_m`` from the centre and
    drives tangentially (counter-clockwise positive).  The default angles put wheel 1 at the back
    (180°) and the robot's front between wheels 0 (60°) and 2 (300°).

    ``max_wheel_speed_radps`` = 12 rad/s with a 0.05 m wheel gives a 0.6 m/s rim speed: the robot
    can then translate at ≥ 0.6 m/s in every direction (worst direction: 0.6 / cos 30° ≥ 0.6), the
    ≈0.6 m/s of the paper arenas.
    """

    radius_m: float = param(0.20, "positive")
    wheel_radius_m: float = param(0.05, "positive")
    wheel_base_m: float = param(0.17, "positive")
    # three angles (checked in _validate)
    wheel_angles_rad: tuple[float, float, float] = (
        math.radians(60.0),
        math.radians(180.0),
        math.radians(300.0),
    )
    max_wheel_speed_radps: float = param(12.0, "positive")
    max_wheel_accel_radps2: float = param(60.0, "positive")
    n_ir: int = param(9, "positive_count")
    ir_spacing_rad: float = param(math.radians(40.0), "positive")
    ir_min_range_m: float = param(0.10, "positive")  # eq. 10's d_min
    ir_max_range_m: float = param(2.00, "positive")  # eq. 10's d_max

    def _validate(self) -> None:
        if len(self.wheel_angles_rad) != 3:
            raise ValueError("RobotParams.wheel_angles_rad must hold exactly 3 angles")
        if not all(math.isfinite(a) for a in self.wheel_angles_rad):
            raise ValueError(
                f"RobotParams.wheel_angles_rad must be finite, got {self.wheel_angles_rad!r}"
            )
        if not 0.0 < self.ir_min_range_m < self.ir_max_range_m:
            raise ValueError("RobotParams needs 0 < ir_min_range_m < ir_max_range_m")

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
