"""Helpers shared by the baseline planners: sensed points, corridor checks, commands.

Private to :mod:`pfoa.baselines`; numpy only, no state.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from pfoa.command import Command, Diagnostics
from pfoa.equations import wrap_angle
from pfoa.geometry import ray_directions
from pfoa.kinematics import KiwiDrive, body_to_field
from pfoa.robot import RobotParams

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def sensed_points(
    ranges: FloatArray, pose: tuple[float, float, float], robot: RobotParams
) -> tuple[FloatArray, FloatArray]:
    """Field-frame hit points of the finite IR ranges and, per ray, the hit (NaN where free).

    Each range is measured from its sensor on the body's edge along its ray, so a
    hit lies at ``centre + (radius + range)·u``.  Returns ``(hits (K, 2), per_ray (n_ir, 2))``.
    """
    x, y, yaw = pose
    dirs = ray_directions(robot, yaw)
    finite = np.isfinite(ranges)
    reach = robot.radius_m + np.where(finite, ranges, 0.0)
    per_ray = np.array([x, y]) + dirs * reach[:, None]
    per_ray[~finite] = np.nan
    return per_ray[finite], per_ray


def corridor_free_length(
    origin: FloatArray, direction: FloatArray, points: FloatArray, half_width: float, cap: float
) -> float:
    """How far a disc of radius ``half_width`` can move from ``origin`` along ``direction``.

    Obstacles are the ``points`` (K, 2).  The disc first touches a point q at along-track
    s − √(w² − c²), where s and c are q's along- and cross-track offsets; the free length is the
    smallest such value (≥ 0), capped at ``cap``.
    """
    if points.shape[0] == 0:
        return cap
    rel = points - origin
    s = rel @ direction
    c = rel[:, 0] * direction[1] - rel[:, 1] * direction[0]
    w2 = half_width * half_width
    mask = (np.abs(c) < half_width) & (s > 0.0)
    if not mask.any():
        return cap
    touch = s[mask] - np.sqrt(w2 - c[mask] ** 2)
    return float(min(cap, max(0.0, float(touch.min()))))


def segment_clear(a: FloatArray, b: FloatArray, points: FloatArray, radius: float) -> bool:
    """True when no point lies within ``radius`` of the segment a–b."""
    if points.shape[0] == 0:
        return True
    e = b - a
    ee = float(e @ e)
    rel = points - a
    u = np.clip(rel @ e / ee, 0.0, 1.0) if ee > 0.0 else np.zeros(points.shape[0])
    d = np.hypot(rel[:, 0] - u * e[0], rel[:, 1] - u * e[1])
    return bool(d.min() >= radius)


def make_command(
    drive: KiwiDrive,
    vx: float,
    vy: float,
    omega: float,
    yaw: float,
    diagnostics: Diagnostics,
) -> Command:
    """Field-frame request → saturated wheel speeds; the command reports the realised velocity.

    The saturation (:meth:`KiwiDrive.saturate`) scales all wheels by one factor, so the realised
    velocity has the requested direction and v/ω ratio.
    """
    wheels = drive.wheels_for_field_velocity(vx, vy, omega, yaw)
    bvx, bvy, w = drive.forward(wheels)
    fvx, fvy = body_to_field(bvx, bvy, yaw)
    return Command(
        vx=fvx,
        vy=fvy,
        omega=w,
        wheel_speeds=(float(wheels[0]), float(wheels[1]), float(wheels[2])),
        diagnostics=diagnostics,
    )


def yaw_rate(gain_per_s: float, yaw: float, vx: float, vy: float, max_radps: float) -> float:
    """Optional body rotation toward the direction of travel: ω = k·wrap(ψ_v − yaw), saturated."""
    if gain_per_s <= 0.0 or math.hypot(vx, vy) < 1e-9:
        return 0.0
    err = wrap_angle(math.atan2(vy, vx) - yaw)
    return float(np.clip(gain_per_s * err, -max_radps, max_radps))


__all__ = [
    "BoolArray",
    "FloatArray",
    "corridor_free_length",
    "make_command",
    "segment_clear",
    "sensed_points",
    "yaw_rate",
]
