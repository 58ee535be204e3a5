"""Sensor-fault safety for navigation: slow down on stale IR, stop on blind or lost robots.

A planner trusts its inputs; this layer decides how much of its command to let through:

- IR age: the pose's time minus the time of the IR sample the planner used, on the robot's own
  clock.  A silent sensor (no new samples) and a stuck driver (the same sample re-sent, its
  ``time_s`` not advancing) both show up as a growing age.  Up to ``ir_slow_age_s`` the command
  passes; between that and ``ir_stop_age_s`` it is scaled down linearly (all three wheels by one
  factor, so the direction of travel is kept); past ``ir_stop_age_s`` the robot stops.
- pose uncertainty: the Kalman filter keeps predicting through a GPS dropout and its position
  covariance grows; when the position standard deviation (√ of the larger eigenvalue of the x, y
  block) passes ``max_position_sigma_m`` the robot stops until fixes bring it back.

In lockstep the simulator pairs every pose with its own tick's IR, so the age is 0 and this layer
never changes a lockstep result.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from pfoa.peers import position_sigma_m  # √λ_max of the covariance's (x, y) block

__all__ = ["SafetyParams", "SafetyVerdict", "assess"]


@dataclass(frozen=True)
class SafetyParams:
    ir_slow_age_s: float = 0.15  # IR older than this: slow down
    ir_stop_age_s: float = 0.50  # IR older than this: stop (driving blind)
    max_position_sigma_m: float = 0.50  # pose σ beyond this: stop (lost)

    def __post_init__(self) -> None:
        if not 0.0 <= self.ir_slow_age_s < self.ir_stop_age_s:
            raise ValueError("SafetyParams needs 0 <= ir_slow_age_s < ir_stop_age_s")
        if not self.max_position_sigma_m > 0.0:
            raise ValueError("SafetyParams.max_position_sigma_m must be > 0")


@dataclass(frozen=True)
class SafetyVerdict:
    scale: float  # 1.0: pass the command; 0.0: stop
    mode: str | None  # None when nothing is wrong, else "ir-slow", "ir-stale", "pose-uncertain"
    ir_age_s: float
    position_sigma_m: float


def assess(
    params: SafetyParams, pose_time_s: float, ir_time_s: float, cov9: Sequence[float]
) -> SafetyVerdict:
    age = max(0.0, pose_time_s - ir_time_s)
    sigma = position_sigma_m(cov9)
    if sigma > params.max_position_sigma_m:
        return SafetyVerdict(0.0, "pose-uncertain", age, sigma)
    if age >= params.ir_stop_age_s:
        return SafetyVerdict(0.0, "ir-stale", age, sigma)
    if age > params.ir_slow_age_s:
        span = params.ir_stop_age_s - params.ir_slow_age_s
        return SafetyVerdict((params.ir_stop_age_s - age) / span, "ir-slow", age, sigma)
    return SafetyVerdict(1.0, None, age, sigma)
