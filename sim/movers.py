"""Scripted movers: robots without a planner that follow waypoints, bounce, or random-walk.

A mover is a robot like any other (same body, wheel limits and traction): each control tick it
turns its script into a field-frame velocity (vx, vy, ω), which the world converts to saturated
wheel speeds.  Scripts read the mover's true pose (they are part of the world, not navigation)
and the contact normals that began in the previous tick (for bouncing).

All movers hold their start yaw (a small proportional yaw loop) and move omnidirectionally.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pfoa.equations import wrap_angle
from sim.scenario import MoverSpec

__all__ = [
    "BounceMover",
    "Mover",
    "RandomWalkMover",
    "WaypointMover",
    "make_mover",
]

_YAW_GAIN = 2.0  # 1/s
_WAYPOINT_TOL_M = 0.10
_STOP_GAIN = 1.5  # 1/s: speed = gain · distance near the last waypoint of an open path


def _reflect(heading: float, normals: Sequence[tuple[float, float]]) -> float:
    """Reflect a heading off each contact normal it moves into (normals point at the mover)."""
    hx, hy = math.cos(heading), math.sin(heading)
    for nx, ny in normals:
        norm = math.hypot(nx, ny)
        if norm == 0.0:
            continue
        nx, ny = nx / norm, ny / norm
        dot = hx * nx + hy * ny
        if dot < 0.0:
            hx, hy = hx - 2.0 * dot * nx, hy - 2.0 * dot * ny
    return math.atan2(hy, hx)


class Mover:
    """Base: holds the start yaw; subclasses give the translation."""

    def __init__(self, spec: MoverSpec, start_yaw_rad: float) -> None:
        self.spec = spec
        self.yaw_ref_rad = start_yaw_rad

    def _omega(self, yaw_rad: float) -> float:
        return -_YAW_GAIN * wrap_angle(yaw_rad - self.yaw_ref_rad)

    def command(
        self,
        time_s: float,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        normals: Sequence[tuple[float, float]] = (),
    ) -> tuple[float, float, float]:
        """Field-frame (vx, vy, ω) for the coming control tick."""
        raise NotImplementedError


class WaypointMover(Mover):
    """Visits ``waypoints`` in order at ``speed_mps``; loops, or stops at the last one."""

    def __init__(self, spec: MoverSpec, start_yaw_rad: float) -> None:
        super().__init__(spec, start_yaw_rad)
        if not spec.waypoints:
            raise ValueError("a waypoints mover needs at least one waypoint")
        self.index = 0
        self.done = False

    def command(
        self,
        time_s: float,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        normals: Sequence[tuple[float, float]] = (),
    ) -> tuple[float, float, float]:
        wps = self.spec.waypoints
        omega = self._omega(yaw_rad)
        last = len(wps) - 1
        tx, ty = wps[self.index]
        dist = math.hypot(tx - x_m, ty - y_m)
        final = self.index == last and not self.spec.loop
        for _ in range(len(wps)):
            if final or dist > _WAYPOINT_TOL_M:
                break
            self.index = (self.index + 1) % len(wps)
            tx, ty = wps[self.index]
            dist = math.hypot(tx - x_m, ty - y_m)
            final = self.index == last and not self.spec.loop
        if final:
            speed = min(self.spec.speed_mps, _STOP_GAIN * dist)
            if dist < 0.01:
                self.done = True
                return 0.0, 0.0, omega
        else:
            speed = self.spec.speed_mps
        if dist == 0.0:
            return 0.0, 0.0, omega
        return speed * (tx - x_m) / dist, speed * (ty - y_m) / dist, omega


class BounceMover(Mover):
    """Moves along a heading at ``speed_mps`` and reflects off whatever it touches."""

    def __init__(self, spec: MoverSpec, start_yaw_rad: float) -> None:
        super().__init__(spec, start_yaw_rad)
        self.heading_rad = spec.heading_rad

    def command(
        self,
        time_s: float,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        normals: Sequence[tuple[float, float]] = (),
    ) -> tuple[float, float, float]:
        if normals:
            self.heading_rad = _reflect(self.heading_rad, normals)
        v = self.spec.speed_mps
        return (
            v * math.cos(self.heading_rad),
            v * math.sin(self.heading_rad),
            self._omega(yaw_rad),
        )


class RandomWalkMover(BounceMover):
    """Bounces, and picks a new uniform heading every ``turn_interval_s`` from its own RNG."""

    def __init__(self, spec: MoverSpec, start_yaw_rad: float, rng: np.random.Generator) -> None:
        super().__init__(spec, start_yaw_rad)
        self.rng = rng
        self.heading_rad = float(rng.uniform(-math.pi, math.pi))
        self.next_turn_s = spec.turn_interval_s

    def command(
        self,
        time_s: float,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        normals: Sequence[tuple[float, float]] = (),
    ) -> tuple[float, float, float]:
        if self.spec.turn_interval_s > 0.0 and time_s + 1e-9 >= self.next_turn_s:
            self.heading_rad = float(self.rng.uniform(-math.pi, math.pi))
            while self.next_turn_s <= time_s + 1e-9:
                self.next_turn_s += self.spec.turn_interval_s
        return super().command(time_s, x_m, y_m, yaw_rad, normals)


def make_mover(spec: MoverSpec, start_yaw_rad: float, rng: np.random.Generator) -> Mover:
    if spec.kind == "waypoints":
        return WaypointMover(spec, start_yaw_rad)
    if spec.kind == "bounce":
        return BounceMover(spec, start_yaw_rad)
    if spec.kind == "random_walk":
        return RandomWalkMover(spec, start_yaw_rad, rng)
    raise ValueError(f"unknown mover kind {spec.kind!r}")
