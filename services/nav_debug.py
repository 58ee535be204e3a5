"""``robot/{id}/nav/debug``: what a robot's planner sees, for whoever is looking.

The certainty grid, the polar histogram with the chosen valley sector and the planned route of
one robot, published by its nav service only while a subscriber matches the key (a viewer showing
that robot), and at most every ``min_interval_s`` of the robot's clock and ``min_wall_interval_s``
of wall time (a lockstep match may run many times faster than real time).  Nobody looking costs
one attribute read per step (the publisher's matching status, kept by a matching listener).
"""

from __future__ import annotations

import base64
import math
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import zenoh

from schemas import keys
from services.transport import MatchingFlag, declare_msgpack_publisher, put_msg

__all__ = ["NavDebugPublisher", "debug_message"]


class NavDebugPublisher:
    def __init__(
        self,
        session: zenoh.Session,
        field_name: str,
        robot_id: str,
        *,
        min_interval_s: float = 0.1,
        min_wall_interval_s: float = 0.2,
    ) -> None:
        self.robot_id = robot_id
        self.min_interval_s = min_interval_s
        self.min_wall_interval_s = min_wall_interval_s
        self._last_t = -math.inf
        self._last_wall = -math.inf
        self._pub = declare_msgpack_publisher(
            session, keys.robot_key(field_name, robot_id, "nav_debug")
        )
        try:
            self._heard = MatchingFlag(self._pub)
        except BaseException:
            self._pub.undeclare()  # all or nothing
            raise

    def maybe_publish(self, time_s: float, build: Callable[[], Mapping[str, Any]]) -> bool:
        """Publish ``build()`` (a :func:`debug_message`) if someone listens and the interval has
        passed; ``build`` runs only then."""
        if not self._heard.matching:
            return False
        if self._last_t <= time_s < self._last_t + self.min_interval_s:
            return False
        wall = time.monotonic()
        if wall < self._last_wall + self.min_wall_interval_s:  # a fast lockstep match
            return False
        self._last_t, self._last_wall = time_s, wall
        put_msg(self._pub, "nav_debug", build())
        return True

    def close(self) -> None:
        self._heard.close()
        self._pub.undeclare()


def debug_message(
    planner: Any,
    planner_name: str,
    robot_id: str,
    tick: int,
    time_s: float,
    pose: tuple[float, float, float],
    goal: tuple[float, float] | None,
    mode: str,
    diagnostics: Any,
) -> dict[str, Any]:
    """The ``nav_debug`` body from what the planner exposes (grid, histogram, path): each part
    is nil for a planner without it."""
    return {
        "tick": tick,
        "time_s": time_s,
        "robot": robot_id,
        "planner": planner_name,
        "mode": mode[:32],
        "pose": [float(pose[0]), float(pose[1]), float(pose[2])],
        "goal": [float(goal[0]), float(goal[1])] if goal is not None else None,
        "grid": _grid(getattr(planner, "grid", None)),
        "histogram": _histogram(planner, diagnostics),
        "route": _route(getattr(planner, "path", None)),
    }


def _grid(grid: Any) -> dict[str, Any] | None:
    """The window as one byte per cell (base64): 64 × 64 cells are 5.5 kB, checked in one go."""
    cv = getattr(grid, "cv", None)
    if cv is None or grid.center_cell is None:
        return None
    origin = complex(grid.origin_m)
    cv_max = float(grid.cv_max)
    u8 = np.clip(np.rint(np.asarray(cv) * (255.0 / cv_max)), 0, 255).astype(np.uint8)
    return {
        "cell_size_m": float(grid.cell_size_m),
        "window_cells": int(grid.window_cells),
        "origin_m": [origin.real, origin.imag],
        "cv_max": cv_max,
        "cv_u8": base64.b64encode(u8.tobytes()).decode("ascii"),
    }


def _histogram(planner: Any, diagnostics: Any) -> dict[str, Any] | None:
    hist = getattr(diagnostics, "histogram", None)
    params = getattr(planner, "params", None)
    histogram = getattr(params, "histogram", None)  # PFOAParams' groups
    steering = getattr(params, "steering", None)
    if hist is None or histogram is None or steering is None:
        return None
    sector = getattr(diagnostics, "sector", None)
    return {
        "sector_width_deg": float(histogram.sector_width_deg),
        "values": np.round(np.asarray(hist, dtype=np.float64), 4).tolist(),
        "threshold": float(steering.valley_threshold_cv),
        "chosen": int(sector) if sector is not None else None,
    }


def _route(path: Any) -> list[list[float]] | None:
    points = getattr(path, "points", None)
    if points is None:
        return None
    pts = np.asarray(points, dtype=np.float64)[:4096, :2]
    return pts.tolist()  # type: ignore[no-any-return]
