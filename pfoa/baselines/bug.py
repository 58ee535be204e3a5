"""Critical-point Bug: the paper's Bug baseline (its ref. [20], Das et al. 2020, eq. 18).

The robot moves at constant speed toward the critical point CP, the sensed point that brings it
closest to the target (eq. 18), and follows an obstacle's boundary when no sensed point brings it
closer.  See ``docs/baselines.md`` for how CP is found from the 9 IR rays, the leave condition and
why the planner always terminates.

States:

* ``to_goal``  — straight motion toward CP (``SteeringMode.FORCE``: the plain attraction-only
  motion of this baseline);
* ``follow``   — boundary following (``SteeringMode.FOLLOW``);
* ``stopped``  — goal judged unreachable (a full loop around the obstacle) or the travel budget
  is spent (``SteeringMode.STOPPED``, sticky until :meth:`BugPlanner.reset` or a new goal).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from pfoa.baselines._common import (
    BoolArray,
    FloatArray,
    corridor_free_length,
    make_command,
    sensed_points,
    yaw_rate,
)
from pfoa.command import Command, Diagnostics, SteeringMode, stop_command
from pfoa.equations import wrap_angle
from pfoa.fields import ParamGroup, param
from pfoa.geometry import StaticMap, ray_directions
from pfoa.kinematics import KiwiDrive
from pfoa.robot import RobotParams
from pfoa.validation import validate_step

__all__ = ["BugParams", "BugPlanner", "CriticalPoint", "critical_point"]


@dataclass(frozen=True, slots=True)
class BugParams(ParamGroup):
    """Parameters of :class:`BugPlanner` (units in the names)."""

    robot: RobotParams = field(default_factory=RobotParams)
    # constant travel speed (section 3: "constant magnitude")
    max_speed_mps: float = param(0.6, "positive")
    arrival_tolerance_m: float = param(0.15, "positive")  # the referee's arrival rule
    # corridor half-width = radius + this (CP reachability)
    safety_margin_m: float = param(0.10, "non_negative")
    # boundary following: robot surface ↔ obstacle
    follow_clearance_m: float = param(0.25, "positive")
    # boundary following: pull toward the follow distance
    follow_gain_per_m: float = param(2.5, "positive")
    # δ: CP must be this much closer to the goal than the robot
    progress_margin_m: float = param(0.05, "positive")
    memory_s: float = param(15.0, "positive")  # sensed points are kept this long
    # ... and at most this many (oldest dropped first)
    memory_max_points: int = param(3000, "positive_count")
    # forget points a ray now passes through (movers)
    forget_seen_through: bool = param(True, "switch")
    loop_radius_m: float = param(0.35, "positive")  # back within this of the hit point after ...
    # ... following this far: a full loop → unreachable
    loop_min_length_m: float = param(2.5, "positive")
    max_travel_m: float = param(250.0, "positive")  # commanded path budget per goal; then STOPPED
    # None: STOPPED is final until reset() or a new goal (Bug1: the goal is unreachable).  A
    # number: after that long stopped, forget the memory and start over (moving obstacles can
    # fake a closed loop; a closed trap then loops with pauses, never terminating)
    retry_after_s: float | None = param(None, "positive_or_none")
    # moved < 25 % of the commanded distance this many steps: a contact
    bump_steps: int = param(3, "positive_count")
    # moved less than stall_distance_m over this long while ...
    stall_window_s: float = param(6.0, "positive")
    # ... following: flip the side once, then STOPPED
    stall_distance_m: float = param(0.25, "positive")
    # 0: the omni body keeps its yaw; > 0: turn toward travel
    yaw_gain_per_s: float = param(0.0, "non_negative")
    max_yaw_rate_radps: float = param(1.5, "positive")

    def _validate(self) -> None:
        if self.memory_max_points < 9:
            raise ValueError("BugParams.memory_max_points must be >= 9")
        if self.follow_clearance_m <= self.safety_margin_m:
            raise ValueError("BugParams.follow_clearance_m must exceed safety_margin_m")

    @property
    def corridor_half_width_m(self) -> float:
        return self.robot.radius_m + self.safety_margin_m

    @property
    def follow_distance_m(self) -> float:
        """Centre-to-boundary distance held while following."""
        return self.robot.radius_m + self.follow_clearance_m


@dataclass(frozen=True, slots=True)
class CriticalPoint:
    """The chosen critical point and the candidates it was chosen from."""

    point: tuple[float, float]  # CP, field frame
    distance_to_goal_m: float  # ‖CP − G‖
    direction: tuple[float, float]  # v_CP (eq. 18), unit vector (0, 0 if CP = P)
    candidates: FloatArray  # (n_ir + 1, 2): one per ray, then the goal direction
    reach_m: FloatArray  # (n_ir + 1,): free corridor length along each candidate direction


def critical_point(
    position: tuple[float, float],
    goal: tuple[float, float],
    ray_dirs: FloatArray,
    obstacles: FloatArray,
    half_width_m: float,
    sensor_reach_m: float,
) -> CriticalPoint:
    """Find CP from the IR rays and return v_CP (eq. 18).

    eq. 18:  v_CP(t) = (CP − P(t)) / ‖CP − P(t)‖,  CP = argmin_c ‖c − G‖ over the sensed points c.

    The sensed points are, for each of the 9 rays and for the goal direction, the reachable point
    of that direction closest to G: with ρ the free length of a robot-wide corridor along unit u
    (against the remembered hit points ``obstacles``, and never past what the ray saw: its own
    range less the corridor, or ``sensor_reach_m`` when it saw nothing; ``obstacles`` must hold
    the current hits), the point
    P + clip((G − P)·u, 0, ρ)·u.  The goal direction is capped at min(‖G − P‖, sensor_reach_m).
    """
    p = np.asarray(position, dtype=np.float64)
    g = np.asarray(goal, dtype=np.float64)
    to_goal = g - p
    dist = float(np.hypot(*to_goal))
    n = ray_dirs.shape[0]
    dirs = np.empty((n + 1, 2))
    dirs[:n] = ray_dirs
    dirs[n] = to_goal / dist if dist > 1e-12 else np.array([1.0, 0.0])
    caps = np.full(n + 1, sensor_reach_m)  # a ray that hit is bounded by its hit point
    caps[n] = min(dist, sensor_reach_m)
    reach = np.empty(n + 1)
    cands = np.empty((n + 1, 2))
    for k in range(n + 1):
        cap = float(caps[k])
        rho = corridor_free_length(p, dirs[k], obstacles, half_width_m, cap)
        reach[k] = rho
        t = min(max(float(to_goal @ dirs[k]), 0.0), rho)
        cands[k] = p + t * dirs[k]
    scores = np.hypot(cands[:, 0] - g[0], cands[:, 1] - g[1])
    best = int(np.argmin(scores))
    cp = cands[best]
    step = cp - p
    norm = float(np.hypot(*step))
    v = (float(step[0] / norm), float(step[1] / norm)) if norm > 1e-12 else (0.0, 0.0)  # eq. 18
    return CriticalPoint(
        point=(float(cp[0]), float(cp[1])),
        distance_to_goal_m=float(scores[best]),
        direction=v,
        candidates=cands,
        reach_m=reach,
    )


class BugPlanner:
    """Critical-point Bug (Das et al. 2020) behind :class:`pfoa.interface.PlannerProtocol`.

    ``world_map`` is accepted for the registry's uniform signature and ignored: Bug is a purely
    local, sensor-based planner.
    """

    def __init__(
        self, params: BugParams | None = None, *, world_map: StaticMap | None = None
    ) -> None:
        self._params = params if params is not None else BugParams()
        self._drive = KiwiDrive(self._params.robot)
        del world_map  # unused: sensor-based
        self._mem_pts: FloatArray = np.zeros((0, 2))
        self._mem_t: FloatArray = np.zeros(0)
        self.reset()

    # --- PlannerProtocol -----------------------------------------------------------------
    @property
    def robot(self) -> RobotParams:
        return self._params.robot

    @property
    def params(self) -> BugParams:
        return self._params

    @property
    def state(self) -> str:
        """``to_goal``, ``follow`` or ``stopped``."""
        return self._state

    @property
    def memory_points(self) -> FloatArray:
        """The remembered IR hit points (K, 2), field frame (a copy)."""
        return self._mem_pts.copy()

    def reset(self) -> None:
        """Forget the goal, the state machine and the remembered hit points."""
        self._mem_pts = np.zeros((0, 2))
        self._mem_t = np.zeros(0)
        self._time_s = 0.0
        self._goal: tuple[float, float] | None = None
        self._new_run()

    def _new_run(self) -> None:
        self._state = "to_goal"
        self._stopped_at_s = -math.inf
        self._travel_m = 0.0
        self._hit_point: tuple[float, float] = (0.0, 0.0)
        self._follow_start_dist = math.inf  # distance to goal where following began
        self._follow_best_dist = math.inf  # best distance to goal during this follow phase
        self._follow_len_m = 0.0
        self._follow_side = 1.0  # +1: obstacle on the right (robot turns left), −1: on the left
        self._cp_leave_level = math.inf  # d_best at the last CP-based leave
        self._last_dir: tuple[float, float] = (1.0, 0.0)
        self._last_pos: tuple[float, float] | None = None
        self._trail: list[tuple[float, float, float]] = []  # (t, x, y) within stall_window_s
        self._flipped = False
        self._winding_rad = 0.0  # signed turn of the travel direction while following
        self._cmd_dist = 0.0  # distance commanded by the previous step (v·dt)
        self._blocked_steps = 0

    # Over 80 lines on purpose: one Bug2 step reads top to bottom as its state machine (arrived,
    # stopped and retry, bump, go-to-goal, boundary following) with the transitions in order.
    def step(
        self, ranges_m: Sequence[float], pose: Sequence[float], goal: Sequence[float], dt: float
    ) -> Command:
        p = self._params
        ranges, pose3, goal2 = validate_step(ranges_m, pose, goal, dt, p.robot.n_ir)
        if (
            self._goal is None
            or math.hypot(goal2[0] - self._goal[0], goal2[1] - self._goal[1]) > 1e-3
        ):
            self._goal = goal2
            self._new_run()
        self._time_s += dt
        self._remember(ranges, pose3)

        x, y, yaw = pose3
        gx, gy = goal2
        dist = math.hypot(gx - x, gy - y)
        heading_goal = math.atan2(gy - y, gx - x)
        moved = (
            0.0
            if self._last_pos is None
            else math.hypot(x - self._last_pos[0], y - self._last_pos[1])
        )
        self._last_pos = (x, y)
        self._detect_bump(moved, self._cmd_dist, x, y)
        self._cmd_dist = 0.0
        if dist <= p.arrival_tolerance_m:
            return stop_command(Diagnostics(mode=SteeringMode.ARRIVED))
        if self._state == "stopped":
            if p.retry_after_s is None or self._time_s - self._stopped_at_s < p.retry_after_s:
                return stop_command(
                    Diagnostics(
                        heading_error_rad=wrap_angle(heading_goal - yaw), mode=SteeringMode.STOPPED
                    )
                )
            self._new_run()
            self._mem_pts, self._mem_t = np.zeros((0, 2)), np.zeros(0)
            self._remember(ranges, pose3)
        if self._travel_m >= p.max_travel_m:
            return self._stop(heading_goal - yaw)

        self._trail.append((self._time_s, x, y))
        while self._trail and self._trail[0][0] < self._time_s - p.stall_window_s:
            self._trail.pop(0)
        if self._state == "follow":
            self._follow_len_m += moved
            if self._stalled():
                if self._flipped:
                    return self._stop(heading_goal - yaw)
                self._flipped = True
                self._follow_side = -self._follow_side
                self._trail = [(self._time_s, x, y)]

        pos = np.array([x, y])
        sensor_reach = p.robot.radius_m + p.robot.ir_max_range_m
        local = self._local_points(pos, sensor_reach + p.corridor_half_width_m)
        cp = critical_point(
            (x, y),
            goal2,
            ray_directions(p.robot, yaw),
            local,
            p.corridor_half_width_m,
            sensor_reach,
        )
        delta = p.progress_margin_m

        if self._state == "follow":
            self._follow_best_dist = min(self._follow_best_dist, dist)
            progressed = (
                dist < self._follow_start_dist - delta and cp.distance_to_goal_m < dist - delta
            )
            cp_better = (
                cp.distance_to_goal_m < self._follow_best_dist - delta
                and self._follow_best_dist < self._cp_leave_level - delta
            )
            if progressed or cp_better:
                if cp_better and not progressed:
                    self._cp_leave_level = self._follow_best_dist
                self._state = "to_goal"
            elif (
                self._follow_len_m > p.loop_min_length_m
                and abs(self._winding_rad) >= 1.5 * math.pi
                and math.hypot(x - self._hit_point[0], y - self._hit_point[1]) < p.loop_radius_m
            ):
                return self._stop(heading_goal - yaw)  # Bug1: a full loop, no leave point

        if self._state == "to_goal":
            if cp.distance_to_goal_m < dist - delta:
                # eq. 18: v_CP = (CP − P)/‖CP − P‖, driven at the constant speed
                speed = min(p.max_speed_mps, dist / dt)
                vx, vy = speed * cp.direction[0], speed * cp.direction[1]
                return self._command(vx, vy, yaw, heading_goal, SteeringMode.FORCE, dt)
            self._start_follow(pos, dist, heading_goal, cp)

        vx, vy = self._follow_velocity(pos, local)
        return self._command(vx, vy, yaw, heading_goal, SteeringMode.FOLLOW, dt)

    # --- internals -----------------------------------------------------------------------
    def _stop(self, heading_error: float) -> Command:
        self._state = "stopped"
        self._stopped_at_s = self._time_s
        return stop_command(
            Diagnostics(heading_error_rad=wrap_angle(heading_error), mode=SteeringMode.STOPPED)
        )

    def _command(
        self, vx: float, vy: float, yaw: float, heading_goal: float, mode: SteeringMode, dt: float
    ) -> Command:
        p = self._params
        omega = yaw_rate(p.yaw_gain_per_s, yaw, vx, vy, p.max_yaw_rate_radps)
        speed = math.hypot(vx, vy)
        self._travel_m += speed * dt
        self._cmd_dist = speed * dt
        if speed > 1e-9:
            if mode is SteeringMode.FOLLOW:
                lx, ly = self._last_dir
                self._winding_rad += wrap_angle(math.atan2(vy, vx) - math.atan2(ly, lx))
            self._last_dir = (vx / speed, vy / speed)
        err = wrap_angle(math.atan2(vy, vx) - heading_goal) if speed > 1e-9 else 0.0
        return make_command(
            self._drive, vx, vy, omega, yaw, Diagnostics(heading_error_rad=err, mode=mode)
        )

    def _detect_bump(self, moved: float, commanded: float, x: float, y: float) -> None:
        """Contact emulation: commanded motion that does not happen means an unseen obstacle.

        Thin obstacles can slip between two 40°-apart rays.  When the robot moved less than a
        quarter of what was commanded for ``bump_steps`` steps, the point on its rim in the
        commanded direction is remembered as an obstacle, so CP and the follower avoid it.
        """
        p = self._params
        if commanded > 1e-3 and moved < 0.25 * commanded:
            self._blocked_steps += 1
        else:
            self._blocked_steps = 0
        if self._blocked_steps >= p.bump_steps:
            lx, ly = self._last_dir
            r = p.robot.radius_m + 0.01
            rim = np.array([[x + r * lx, y + r * ly]])
            self._mem_pts = np.vstack([self._mem_pts, rim])
            self._mem_t = np.concatenate([self._mem_t, [self._time_s]])
            self._blocked_steps = 0

    def _stalled(self) -> bool:
        """Following, yet within stall_distance_m of where it was stall_window_s ago."""
        p = self._params
        t0, x0, y0 = self._trail[0]
        if self._time_s - t0 < p.stall_window_s * 0.98:
            return False
        _, x1, y1 = self._trail[-1]
        return math.hypot(x1 - x0, y1 - y0) < p.stall_distance_m

    def _remember(self, ranges: FloatArray, pose: tuple[float, float, float]) -> None:
        p = self._params
        hits, _ = sensed_points(ranges, pose, p.robot)
        keep = self._mem_t >= self._time_s - p.memory_s
        if self._mem_pts.shape[0] and self._params.forget_seen_through:
            keep &= ~self._seen_through(ranges, pose)
        pts = np.vstack([self._mem_pts[keep], hits])
        ts = np.concatenate([self._mem_t[keep], np.full(hits.shape[0], self._time_s)])
        if pts.shape[0] > p.memory_max_points:
            pts = pts[-p.memory_max_points :]
            ts = ts[-p.memory_max_points :]
        self._mem_pts, self._mem_t = pts, ts

    def _seen_through(self, ranges: FloatArray, pose: tuple[float, float, float]) -> BoolArray:
        """Remembered points a ray now passes through (a moved obstacle): to be forgotten."""
        r = self._params.robot
        x, y, yaw = pose
        dirs = ray_directions(r, yaw)
        seen = np.where(np.isfinite(ranges), ranges, r.ir_max_range_m) - 0.15
        rel = self._mem_pts[None, :, :] - (np.array([x, y]) + r.radius_m * dirs)[:, None, :]
        along = rel[..., 0] * dirs[:, 0:1] + rel[..., 1] * dirs[:, 1:2]
        cross = rel[..., 0] * dirs[:, 1:2] - rel[..., 1] * dirs[:, 0:1]
        through = (along > 0.0) & (along < seen[:, None]) & (np.abs(cross) < 0.01)
        out: BoolArray = np.asarray(through.any(axis=0), dtype=bool)
        return out

    def _local_points(self, pos: FloatArray, radius: float) -> FloatArray:
        pts = self._mem_pts
        if pts.shape[0] == 0:
            return pts
        d = np.hypot(pts[:, 0] - pos[0], pts[:, 1] - pos[1])
        out: FloatArray = pts[d <= radius]
        return out

    def _start_follow(
        self, pos: FloatArray, dist: float, heading_goal: float, cp: CriticalPoint
    ) -> None:
        """Enter boundary following; go round on the side of the best ray candidate."""
        self._state = "follow"
        self._hit_point = (float(pos[0]), float(pos[1]))
        self._follow_start_dist = dist
        self._follow_best_dist = dist
        self._follow_len_m = 0.0
        self._winding_rad = 0.0
        self._flipped = False
        self._trail = self._trail[-1:]
        n = cp.candidates.shape[0] - 1
        g = np.array([math.cos(heading_goal), math.sin(heading_goal)])
        rel = cp.candidates[:n] - pos
        # the most promising ray: the reachable point nearest to the goal, ties → longest reach
        score = np.hypot(*(cp.candidates[:n] - (pos + g * dist)).T) - 1e-3 * cp.reach_m[:n]
        k = int(np.argmin(score))
        u = rel[k] if float(np.hypot(*rel[k])) > 1e-9 else np.array(self._last_dir)
        cross = g[0] * u[1] - g[1] * u[0]
        self._follow_side = 1.0 if cross >= 0.0 else -1.0  # best way left → obstacle on right

    def _follow_velocity(self, pos: FloatArray, local: FloatArray) -> tuple[float, float]:
        """Boundary following at ``follow_distance_m`` with the obstacle on ``_follow_side``."""
        p = self._params
        side = self._follow_side
        v = p.max_speed_mps
        d_f = p.follow_distance_m
        dmin = math.inf
        if local.shape[0]:
            rel = local - pos
            d = np.hypot(rel[:, 0], rel[:, 1])
            # only the boundary on the follow side (right of travel for side +1) is followed;
            # the other wall of a narrow passage must not pull the robot round
            lx, ly = self._last_dir
            on_side = side * (lx * rel[:, 1] - ly * rel[:, 0]) <= 0.25 * d
            if on_side.any():
                d = np.where(on_side, d, np.inf)
            i = int(np.argmin(d))
            dmin = float(d[i])
        if dmin <= d_f + 0.75:
            n_hat = rel[i] / max(dmin, 1e-9)  # toward the boundary
            # tangent with the obstacle on the right (side +1): n̂ rotated by +90°
            t = np.array([-side * n_hat[1], side * n_hat[0]])
            corr = float(np.clip(p.follow_gain_per_m * (dmin - d_f), -0.8, 0.8))
            u = t + corr * n_hat
            u = u / float(np.hypot(*u))
        else:
            # lost the boundary: arc toward the obstacle side on a circle of radius d_f
            turn = -side * v * 0.05 / d_f
            c, s = math.cos(turn), math.sin(turn)
            lx, ly = self._last_dir
            u = np.array([c * lx - s * ly, s * lx + c * ly])
        # never drive into a remembered point: turn away from the boundary until free
        need = v * 0.1 + 0.02
        base = math.atan2(u[1], u[0])
        for k in (*range(13), *range(-1, -7, -1)):
            ang = base + side * k * math.radians(15.0)
            cand = np.array([math.cos(ang), math.sin(ang)])
            if corridor_free_length(pos, cand, local, p.robot.radius_m + 0.02, need) >= need:
                return v * float(cand[0]), v * float(cand[1])
        return 0.0, 0.0
