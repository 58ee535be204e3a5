"""The input contract shared by every planner's ``step`` (a ValueError naming the problem)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

__all__ = ["validate_step"]


def validate_step(
    ranges_m: Sequence[float] | npt.ArrayLike,
    pose: Sequence[float],
    goal: Sequence[float],
    dt: float,
    n_ir: int,
) -> tuple[npt.NDArray[np.float64], tuple[float, float, float], tuple[float, float]]:
    """Check one planner step's inputs; return ranges as an array, pose and goal as floats.

    ``ranges_m``: ``n_ir`` values, each ≥ 0 or ``+inf`` (nothing within d_max); NaN and negative
    values are rejected.  ``pose`` = (x, y, yaw), ``goal`` = (x, y[, yaw]), all finite; ``dt`` > 0
    and finite.
    """
    ranges = _fast_ranges(ranges_m, n_ir)
    if ranges is None:
        ranges = _checked_ranges(ranges_m, n_ir)
    pose_t = _fast_pose(pose)
    goal_t = _fast_goal(goal)
    if pose_t is None:
        pose_t = _pose(pose)
    if goal_t is None:
        goal_t = _goal(goal)
    _dt(dt)
    return ranges, pose_t, goal_t


def _fast_ranges(ranges_m: object, n_ir: int) -> npt.NDArray[np.float64] | None:
    """The ranges when they are plainly valid (a list/tuple of numbers or a float64 vector, none
    NaN or negative), checked in Python floats — cheaper than numpy for nine values; else None
    (then :func:`_checked_ranges` finds the problem)."""
    if isinstance(ranges_m, np.ndarray):
        if ranges_m.dtype != np.float64 or ranges_m.shape != (n_ir,):
            return None
        vals: Sequence[object] = ranges_m.tolist()
        arr = ranges_m
    elif type(ranges_m) is list or type(ranges_m) is tuple:
        vals = ranges_m
        if len(vals) != n_ir:
            return None
        arr = None
    else:
        return None
    for v in vals:
        if not (isinstance(v, float) and v >= 0.0):  # NaN or negative (−inf too)
            return None
    return arr if arr is not None else np.array(vals, dtype=np.float64)


def _fast_pose(pose: object) -> tuple[float, float, float] | None:
    """``pose`` itself when it is a tuple of three finite Python floats (the common case), else
    None (then :func:`_pose` converts and checks it)."""
    if type(pose) is tuple and len(pose) == 3:
        px, py, pyaw = pose
        if (
            type(px) is float
            and type(py) is float
            and type(pyaw) is float
            and math.isfinite(px + py + pyaw)
        ):
            return px, py, pyaw
    return None


def _fast_goal(goal: object) -> tuple[float, float] | None:
    """(x, y) when ``goal`` is a tuple of two or three finite Python floats, else None (then
    :func:`_goal` converts and checks it)."""
    if type(goal) is tuple:
        if len(goal) == 2:
            gx, gy = goal
            if type(gx) is float and type(gy) is float and math.isfinite(gx + gy):
                return gx, gy
        elif len(goal) == 3:  # (x, y, yaw): checked as a pose
            pose = _fast_pose(goal)
            if pose is not None:
                return pose[0], pose[1]
    return None


def _checked_ranges(ranges_m: object, n_ir: int) -> npt.NDArray[np.float64]:
    try:
        ranges = np.asarray(ranges_m, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"ranges_m must be {n_ir} numbers: {exc}") from None
    if ranges.shape != (n_ir,):
        raise ValueError(f"ranges_m must hold {n_ir} values, got shape {ranges.shape}")
    if np.isnan(ranges).any():
        raise ValueError(f"ranges_m[{int(np.flatnonzero(np.isnan(ranges))[0])}] is NaN")
    if (ranges < 0.0).any():
        i = int(np.flatnonzero(ranges < 0.0)[0])
        raise ValueError(f"ranges_m[{i}] is negative ({float(ranges[i])!r})")
    if (ranges == -np.inf).any():
        raise ValueError("ranges_m holds -inf")
    return ranges


def _pose(pose: Sequence[float]) -> tuple[float, float, float]:
    try:
        px, py, pyaw = (float(v) for v in pose)
    except (TypeError, ValueError):
        raise ValueError(f"pose must be (x, y, yaw), got {pose!r}") from None
    if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pyaw)):
        raise ValueError(f"pose must be finite, got {(px, py, pyaw)!r}")
    return px, py, pyaw


def _goal(goal: Sequence[float]) -> tuple[float, float]:
    try:
        g = [float(v) for v in goal]
    except (TypeError, ValueError):
        raise ValueError(f"goal must be (x, y), got {goal!r}") from None
    if len(g) not in (2, 3):
        raise ValueError(f"goal must be (x, y) or (x, y, yaw), got {len(g)} values")
    if not all(math.isfinite(v) for v in g):
        raise ValueError(f"goal must be finite, got {tuple(g)!r}")
    return g[0], g[1]


def _dt(dt: float) -> float:
    dt_f = float(dt)
    if not (math.isfinite(dt_f) and dt_f > 0.0):
        raise ValueError(f"dt must be finite and > 0, got {dt!r}")
    return dt_f
