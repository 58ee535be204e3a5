"""Multistage hybrid A*: the paper's global baseline (its refs. [8], [21]; eq. 17).

eq. 17:  f(n) = g(n) + h(n)

Stage 1 searches a coarse, optimistic grid for a corridor; stage 2 runs hybrid A* over
continuous states (x, y, ψ) with heading bins inside that corridor (the whole map when the
corridor holds no path).  A pure-pursuit follower turns the path into commands and the planner
replans when an IR hit blocks the path ahead, when the robot strays from it, or when the goal
changes.  See :mod:`pfoa.baselines.search` for the search itself and ``docs/baselines.md``.

Maps: by default the static map is known (``world_map``, as in the paper: a global planner).
With ``use_certainty_grid=True`` — or when no ``world_map`` is given — it plans on the robot's
own certainty grid (:class:`pfoa.grid.CertaintyGrid`, eq. 10), built from the IR hits, with
unknown space counted free.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from pfoa.baselines._common import (
    FloatArray,
    make_command,
    sensed_points,
    yaw_rate,
)
from pfoa.baselines.search import (
    ClearanceGrid,
    PlannedPath,
    SearchSettings,
    coarse_graph,
    grid_astar,
    hybrid_astar_search,
)
from pfoa.command import Command, Diagnostics, SteeringMode, stop_command
from pfoa.equations import eq10_delta_cv, wrap_angle
from pfoa.fields import ParamGroup, param
from pfoa.geometry import StaticMap, ray_directions
from pfoa.grid import CertaintyGrid
from pfoa.kinematics import KiwiDrive
from pfoa.robot import RobotParams
from pfoa.search import Polyline
from pfoa.validation import validate_step

__all__ = ["HybridAStarParams", "HybridAStarPlanner"]


@dataclass(frozen=True, slots=True)
class HybridAStarParams(ParamGroup):
    """Parameters of :class:`HybridAStarPlanner` (units in the names)."""

    robot: RobotParams = field(default_factory=RobotParams)
    max_speed_mps: float = param(0.6, "positive")
    arrival_tolerance_m: float = param(0.15, "positive")  # the referee's arrival rule
    # --- configuration space -----------------------------------------------------------
    # obstacles inflated by robot radius + this
    safety_margin_m: float = param(0.10, "non_negative")
    map_cell_m: float = param(0.05, "positive")  # clearance map resolution
    # planning area: map bounds (and start, goal) + this
    map_padding_m: float = param(0.5, "non_negative")
    # --- stage 1 (coarse) --------------------------------------------------------------
    coarse_cell_m: float = param(0.4, "positive")
    coarse_max_expansions: int = param(40_000, "positive_count")
    # stage-2 corridor: the coarse path dilated by this many cells
    corridor_cells: int = param(1, "count")
    # --- stage 2 (fine hybrid A*, eq. 17) -----------------------------------------------
    # state key cell; a primitive advances one such cell
    fine_cell_m: float = param(0.15, "positive")
    heading_bins: int = param(16, "positive_count")
    max_turn_bins: int = param(2, "count")  # ±2 bins (±45° with 16 bins) per primitive
    turn_cost_per_rad: float = param(0.3, "non_negative")  # g: turns
    # g: a primitive turning more ...
    sharp_turn_rad: float = param(math.radians(45.0), "non_negative")
    sharp_turn_penalty_m: float = param(0.5, "non_negative")  # ... pays this manoeuvre penalty
    # g: manoeuvre penalty per metre near obstacles ...
    proximity_cost_per_m: float = param(1.0, "non_negative")
    # ... closer than this (robot surface; paper's 0.3 m)
    preferred_clearance_m: float = param(0.30, "positive")
    # straight connection to the exact goal from this close
    goal_shot_m: float = param(0.3, "positive")
    max_expansions: int = param(60_000, "positive_count")
    # --- path following and replanning --------------------------------------------------
    lookahead_m: float = param(0.35, "positive")  # pure pursuit carrot distance
    # speed ∝ distance to goal inside this radius
    slowdown_radius_m: float = param(0.5, "positive")
    min_speed_mps: float = param(0.08, "positive")
    # IR hits closer than this can block the path
    replan_sense_range_m: float = param(1.5, "positive")
    # blocked: a hit within inflation − this of the path ahead
    block_tolerance_m: float = param(0.05, "non_negative")
    # replan when farther than this from the path
    deviation_replan_m: float = param(0.5, "positive")
    # no path: retry this often (STOPPED meanwhile)
    retry_interval_s: float = param(0.5, "positive")
    # known-map mode: unknown obstacles seen by IR kept this long
    sensed_memory_s: float = param(8.0, "positive")
    # --- certainty-grid option (plan on the robot's own grid, eq. 10) -------------------
    use_certainty_grid: bool = param(False, "switch")
    # a cell at or above this CV is an obstacle
    certainty_threshold: float = param(0.1, "non_negative")
    grid_cell_m: float = param(0.1, "positive")  # section 2: 0.1 m cells
    grid_window_cells: int = param(64, "positive_count")
    grid_decay_tau_s: float = param(10.0, "non_negative")  # 0: no time decay
    grid_clear_factor: float = param(0.6, "share")  # ray clearing; 1: off
    # grid mode: planning area = start/goal box + this
    sensed_padding_m: float = param(3.0, "non_negative")
    # --- body ---------------------------------------------------------------------------
    yaw_gain_per_s: float = param(0.0, "non_negative")  # 0: the omni body keeps its yaw
    max_yaw_rate_radps: float = param(1.5, "positive")

    def _validate(self) -> None:
        if self.heading_bins < 4:
            raise ValueError("HybridAStarParams.heading_bins must be >= 4")
        if not 0 <= self.max_turn_bins < self.heading_bins // 2:
            raise ValueError("HybridAStarParams.max_turn_bins must be in [0, heading_bins/2)")
        for name in ("coarse_max_expansions", "max_expansions", "grid_window_cells"):
            if getattr(self, name) < 2:
                raise ValueError(f"HybridAStarParams.{name} must be >= 2")
        if self.coarse_cell_m < self.map_cell_m:
            raise ValueError("HybridAStarParams.coarse_cell_m must be >= map_cell_m")

    @property
    def inflation_m(self) -> float:
        """Configuration-space inflation: robot radius + safety margin."""
        return self.robot.radius_m + self.safety_margin_m

    @property
    def search_settings(self) -> SearchSettings:
        return SearchSettings(
            inflation_m=self.inflation_m,
            robot_radius_m=self.robot.radius_m,
            heading_bins=self.heading_bins,
            max_turn_bins=self.max_turn_bins,
            step_m=self.fine_cell_m,
            turn_cost_per_rad=self.turn_cost_per_rad,
            sharp_turn_rad=self.sharp_turn_rad,
            sharp_turn_penalty_m=self.sharp_turn_penalty_m,
            proximity_cost_per_m=self.proximity_cost_per_m,
            preferred_clearance_m=self.preferred_clearance_m,
            goal_shot_m=self.goal_shot_m,
            max_expansions=self.max_expansions,
            coarse_cell_m=self.coarse_cell_m,
            coarse_max_expansions=self.coarse_max_expansions,
            corridor_cells=self.corridor_cells,
        )


class HybridAStarPlanner:
    """Multistage hybrid A* with a pure-pursuit follower, behind ``PlannerProtocol``.

    ``world_map``: the known static map (the paper's setting).  When it is ``None`` the planner
    plans on its own certainty grid, exactly as with ``use_certainty_grid=True``
    (:attr:`map_source` tells which).
    """

    def __init__(
        self, params: HybridAStarParams | None = None, *, world_map: StaticMap | None = None
    ) -> None:
        self._params = p = params if params is not None else HybridAStarParams()
        self._drive = KiwiDrive(p.robot)
        self._map = world_map
        self._source = "sensed" if (p.use_certainty_grid or world_map is None) else "known"
        self._settings = p.search_settings
        self._cgrid = CertaintyGrid(p.grid_cell_m, p.grid_window_cells, 1.0)
        n_t = max(1, math.ceil(p.robot.ir_max_range_m / (0.5 * p.grid_cell_m)))
        self._ray_t: FloatArray = np.arange(n_t, dtype=np.float64) * (0.5 * p.grid_cell_m)
        self._base: ClearanceGrid | None = None
        self.reset()

    # --- PlannerProtocol -----------------------------------------------------------------
    @property
    def robot(self) -> RobotParams:
        return self._params.robot

    @property
    def params(self) -> HybridAStarParams:
        return self._params

    @property
    def map_source(self) -> str:
        """``"known"`` (the given static map) or ``"sensed"`` (the robot's certainty grid)."""
        return self._source

    @property
    def path(self) -> PlannedPath | None:
        """The path being followed (None before the first plan or when none was found)."""
        return self._path

    @property
    def plan_count(self) -> int:
        """Plans made since :meth:`reset` (the first one and every replan)."""
        return self._plans

    @property
    def certainty_grid(self) -> CertaintyGrid:
        return self._cgrid

    def reset(self) -> None:
        """Forget the goal, the path, the sensed obstacles and the certainty grid."""
        self._cgrid.reset()
        self._goal: tuple[float, float] | None = None
        self._path: PlannedPath | None = None
        self._line: Polyline | None = None
        self._progress_m = 0.0
        self._time_s = 0.0
        self._plans = 0
        self._last_fail_s = -math.inf
        self._sensed_pts: FloatArray = np.zeros((0, 2))
        self._sensed_t: FloatArray = np.zeros(0)
        self._clear: ClearanceGrid | None = None  # known mode: base + sensed points
        self._last_xy: tuple[float, float] | None = None
        self._last_dir: tuple[float, float] = (1.0, 0.0)
        self._cmd_dist = 0.0  # distance commanded by the previous step
        self._blocked_steps = 0

    def step(
        self, ranges_m: Sequence[float], pose: Sequence[float], goal: Sequence[float], dt: float
    ) -> Command:
        p = self._params
        ranges, pose3, goal2 = validate_step(ranges_m, pose, goal, dt, p.robot.n_ir)
        self._time_s += dt
        x, y, yaw = pose3
        if (
            self._goal is None
            or math.hypot(goal2[0] - self._goal[0], goal2[1] - self._goal[1]) > 1e-3
        ):
            self._goal = goal2
            self._path = None
            self._last_fail_s = -math.inf
        blocking = self._sense(ranges, pose3, dt)
        bump = self._detect_bump(x, y)
        if bump is not None:
            blocking = np.vstack([blocking, bump])

        dist = math.hypot(goal2[0] - x, goal2[1] - y)
        heading_goal = math.atan2(goal2[1] - y, goal2[0] - x)
        if dist <= p.arrival_tolerance_m:
            return stop_command(Diagnostics(mode=SteeringMode.ARRIVED))

        replan = self._path is None or bump is not None
        if not replan:
            dev = self._update_progress(x, y)
            replan = dev > p.deviation_replan_m or self._blocked(blocking)
        if replan:
            if self._path is None and self._time_s - self._last_fail_s < p.retry_interval_s:
                return stop_command(
                    Diagnostics(
                        heading_error_rad=wrap_angle(heading_goal - yaw), mode=SteeringMode.STOPPED
                    )
                )
            self._adopt(self.plan((x, y), goal2))
            if self._path is None:
                self._last_fail_s = self._time_s
                return stop_command(
                    Diagnostics(
                        heading_error_rad=wrap_angle(heading_goal - yaw), mode=SteeringMode.STOPPED
                    )
                )
            self._update_progress(x, y)

        vx, vy = self._pursuit(x, y, dist, dt)
        omega = yaw_rate(p.yaw_gain_per_s, yaw, vx, vy, p.max_yaw_rate_radps)
        err = wrap_angle(math.atan2(vy, vx) - heading_goal) if math.hypot(vx, vy) > 1e-9 else 0.0
        diag = Diagnostics(heading_error_rad=err, mode=SteeringMode.FOLLOW)
        cmd = make_command(self._drive, vx, vy, omega, yaw, diag)
        if cmd.speed_mps > 1e-9:
            self._cmd_dist = cmd.speed_mps * dt
            self._last_dir = (cmd.vx / cmd.speed_mps, cmd.vy / cmd.speed_mps)
        return cmd

    # --- planning ------------------------------------------------------------------------
    def clearance_grid(
        self, start: tuple[float, float], goal: tuple[float, float]
    ) -> ClearanceGrid:
        """The clearance map the next plan from ``start`` to ``goal`` would use."""
        p = self._params
        if self._source == "known":
            assert self._map is not None
            base = self._base
            pad = p.map_padding_m
            if base is None or not all(self._inside(base, q, 0.5 * pad) for q in (start, goal)):
                bounds = _map_bounds(self._map, (start, goal), pad)
                self._base = base = ClearanceGrid.from_map(self._map, bounds, p.map_cell_m)
                self._clear = None
            if self._clear is None:
                self._clear = base.copy()
                self._clear.add_points(self._sensed_pts, self._patch_radius())
            return self._clear
        # the robot's own certainty grid (eq. 10): occupied cells as discs of half a cell
        pad = p.sensed_padding_m
        bounds = (
            min(start[0], goal[0]) - pad,
            min(start[1], goal[1]) - pad,
            max(start[0], goal[0]) + pad,
            max(start[1], goal[1]) + pad,
        )
        grid = ClearanceGrid.empty(bounds, p.map_cell_m)
        cg = self._cgrid
        if cg.center_cell is not None:
            w = cg.window_cells
            h = w // 2
            ci, cj = cg.center_cell
            # offsets within the documented read range of values_around (|d| ≤ W/2 − 1)
            span = np.arange(-(h - 1), h)
            di, dj = np.meshgrid(span, span, indexing="ij")
            cv = cg.values_around(di.ravel(), dj.ravel())
            occ = cv >= max(p.certainty_threshold, 1e-12)
            cs = cg.cell_size_m
            pts = np.stack(
                [(ci + di.ravel()[occ] + 0.5) * cs, (cj + dj.ravel()[occ] + 0.5) * cs], axis=1
            )
            grid.add_points(pts, self._patch_radius(), point_radius=0.5 * cs)
        grid.add_points(self._sensed_pts, self._patch_radius())  # contacts (see _detect_bump)
        return grid

    def plan(self, start: tuple[float, float], goal: tuple[float, float]) -> PlannedPath | None:
        """Both stages from ``start`` to ``goal`` on the current map; None when no path."""
        p = self._params
        s = self._settings
        self._plans += 1
        grid = self.clearance_grid(start, goal)
        b = max(1, round(p.coarse_cell_m / p.map_cell_m))
        si, sj = grid.index(*start)
        gi, gj = grid.index(*goal)
        # coarse threshold: the robot's own radius (what is physically passable); the fine
        # stage then asks for the full inflation.  A coarse miss falls back to a full search.
        thr = max(
            0.0, min(p.robot.radius_m + grid.slack_m, grid.lookup(*start), grid.lookup(*goal))
        )
        coarse_free, edges, kept = coarse_graph(grid, b, thr, ((si, sj), (gi, gj)))
        coarse = grid_astar(coarse_free, kept[0], kept[1], p.coarse_max_expansions, edges=edges)
        if coarse is None:
            return hybrid_astar_search(grid, start, goal, s, None, 0)
        cells: set[tuple[int, int]] = set()
        k = p.corridor_cells
        for ci, cj in coarse.cells:
            for di in range(-k, k + 1):
                for dj in range(-k, k + 1):
                    cells.add((ci + di, cj + dj))
        corridor = (
            cells,
            b * grid.cell_m,
            grid.ox + 0.5 * (b - 1) * grid.cell_m,
            grid.oy + 0.5 * (b - 1) * grid.cell_m,
        )
        path = hybrid_astar_search(grid, start, goal, s, corridor, coarse.expansions)
        if path is None:
            path = hybrid_astar_search(grid, start, goal, s, None, coarse.expansions)
        return path

    def _adopt(self, path: PlannedPath | None) -> None:
        """Follow ``path`` from its start."""
        self._path = path
        self._line = Polyline(path.points) if path is not None else None
        self._progress_m = 0.0

    # --- internals -----------------------------------------------------------------------
    def _patch_radius(self) -> float:
        p = self._params
        return max(p.inflation_m, p.robot.radius_m + p.preferred_clearance_m) + 3.0 * p.map_cell_m

    @staticmethod
    def _inside(grid: ClearanceGrid, q: tuple[float, float], pad: float) -> bool:
        x0, y0, x1, y1 = grid.bounds
        return x0 + pad <= q[0] <= x1 - pad and y0 + pad <= q[1] <= y1 - pad

    def _sense(self, ranges: FloatArray, pose: tuple[float, float, float], dt: float) -> FloatArray:
        """Update the sensed obstacles; return the hits (and joined gaps) that can block."""
        p = self._params
        x, y, yaw = pose
        hits, per_ray = sensed_points(ranges, pose, p.robot)
        # adjacent rays' hits closer than the inflated diameter: the gap between them is not
        # passable anyway, so it is filled with points (thin obstacles between two rays)
        joined = [hits]
        n = per_ray.shape[0]
        gap = 2.0 * p.inflation_m
        for i in range(n):
            a, b = per_ray[i], per_ray[(i + 1) % n]
            if np.isfinite(a).all() and np.isfinite(b).all():
                d = float(np.hypot(*(b - a)))
                if 1e-9 < d < gap:
                    m = max(1, math.ceil(d / p.map_cell_m))
                    t = np.linspace(0.0, 1.0, m + 1)[1:-1, None]
                    joined.append(a + t * (b - a))
        pts = np.vstack(joined)
        near = np.hypot(pts[:, 0] - x, pts[:, 1] - y) <= p.robot.radius_m + p.replan_sense_range_m
        if self._source == "sensed":
            self._update_certainty(ranges, x, y, yaw, dt)
            self._remember(np.zeros((0, 2)))  # only expiry: the grid holds the hits
        else:
            self._remember(pts)
        out: FloatArray = pts[near]
        return out

    def _detect_bump(self, x: float, y: float) -> FloatArray | None:
        """Contact emulation: commanded motion that does not happen means an unseen obstacle.

        A thin wall seen edge-on can slip between two rays 40° apart.  When the robot moved
        less than a quarter of the commanded distance for 3 steps, the point on its rim in the
        commanded direction is remembered as an obstacle (kept ``sensed_memory_s``) and the
        path is replanned.
        """
        p = self._params
        moved = (
            math.inf
            if self._last_xy is None
            else math.hypot(x - self._last_xy[0], y - self._last_xy[1])
        )
        commanded, self._cmd_dist = self._cmd_dist, 0.0
        self._last_xy = (x, y)
        if commanded > 1e-3 and moved < 0.25 * commanded:
            self._blocked_steps += 1
        else:
            self._blocked_steps = 0
        if self._blocked_steps < 3:
            return None
        self._blocked_steps = 0
        r = p.robot.radius_m + 0.01
        rim = np.array([[x + r * self._last_dir[0], y + r * self._last_dir[1]]])
        self._remember(rim, explained_ok=True)
        return rim

    def _remember(self, pts: FloatArray, explained_ok: bool = False) -> None:
        """Keep IR points the map does not explain (unknown obstacles), for sensed_memory_s."""
        p = self._params
        keep = self._sensed_t >= self._time_s - p.sensed_memory_s
        if not keep.all():
            self._sensed_pts, self._sensed_t = self._sensed_pts[keep], self._sensed_t[keep]
            self._clear = None  # rebuilt at the next plan
        if pts.shape[0] == 0:
            return
        grid = self._clear if self._clear is not None else self._base
        if grid is None or explained_ok:  # before the first plan, or a contact: keep all
            new = list(pts)
        else:
            new = [q for q in pts if grid.lookup(float(q[0]), float(q[1])) > 1.5 * p.map_cell_m]
        if not new:
            return
        arr = np.asarray(new)
        self._sensed_pts = np.vstack([self._sensed_pts, arr])
        self._sensed_t = np.concatenate([self._sensed_t, np.full(arr.shape[0], self._time_s)])
        if self._clear is not None:
            self._clear.add_points(arr, self._patch_radius())

    def _update_certainty(
        self, ranges: FloatArray, x: float, y: float, yaw: float, dt: float
    ) -> None:
        """The robot's own certainty grid: recentre, decay, clear along rays, ΔCV (eq. 10)."""
        p = self._params
        r = p.robot
        grid = self._cgrid
        grid.recenter(x, y)
        if p.grid_decay_tau_s > 0.0:
            grid.decay(math.exp(-dt / p.grid_decay_tau_s))
        dirs = ray_directions(r, yaw)
        finite = np.isfinite(ranges)
        d = np.clip(ranges, r.ir_min_range_m, r.ir_max_range_m)
        if p.grid_clear_factor < 1.0:
            length = np.where(finite, d - p.grid_cell_m, r.ir_max_range_m)
            mask = self._ray_t[None, :] < length[:, None]
            dist = (r.radius_m + self._ray_t)[None, :]
            grid.clear_along(
                (x + dist * dirs[:, 0:1])[mask],
                (y + dist * dirs[:, 1:2])[mask],
                p.grid_clear_factor,
            )
        if finite.any():
            df = d[finite]
            grid.add_hits(
                x + (r.radius_m + df) * dirs[finite, 0],
                y + (r.radius_m + df) * dirs[finite, 1],
                # eq. 10: ΔCV = (d_max − d)/(d_max − d_min)·CV_max, CV_max = 1
                eq10_delta_cv(df, r.ir_min_range_m, r.ir_max_range_m, 1.0),
            )

    def _update_progress(self, x: float, y: float) -> float:
        """Advance the closest-point arc length along the path; return the distance to it."""
        assert self._line is not None
        self._progress_m, d = self._line.project(x, y, self._progress_m, 2.0)
        return d

    def _point_at(self, s: float) -> tuple[float, float]:
        assert self._line is not None
        return self._line.point_at(s)

    def _blocked(self, obstacles: FloatArray) -> bool:
        """An IR point within inflation − tolerance of the path ahead (sensor reach)."""
        if obstacles.shape[0] == 0 or self._path is None:
            return False
        p = self._params
        s0 = self._progress_m
        s1 = s0 + p.robot.radius_m + p.robot.ir_max_range_m
        assert self._line is not None
        cum, pts = self._line.cum, self._path.points
        ahead = [self._point_at(s0)]
        ahead += [(float(q[0]), float(q[1])) for q, c in zip(pts, cum, strict=True) if s0 < c < s1]
        ahead.append(self._point_at(s1))
        poly = np.asarray(ahead)
        limit = p.inflation_m - p.block_tolerance_m
        for a, b in itertools.pairwise(poly):
            e = b - a
            ee = float(e @ e)
            rel = obstacles - a
            u = np.clip(rel @ e / ee, 0.0, 1.0) if ee > 0.0 else np.zeros(obstacles.shape[0])
            d = np.hypot(rel[:, 0] - u * e[0], rel[:, 1] - u * e[1])
            if float(d.min()) < limit:
                return True
        return False

    def _pursuit(self, x: float, y: float, dist_goal: float, dt: float) -> tuple[float, float]:
        """Pure pursuit for a holonomic robot: head for the carrot ``lookahead_m`` ahead."""
        p = self._params
        cx, cy = self._point_at(self._progress_m + p.lookahead_m)
        dx, dy = cx - x, cy - y
        norm = math.hypot(dx, dy)
        if norm < 1e-9:
            return 0.0, 0.0
        speed = p.max_speed_mps * min(1.0, dist_goal / p.slowdown_radius_m)
        speed = min(max(speed, p.min_speed_mps), p.max_speed_mps, dist_goal / dt)
        return speed * dx / norm, speed * dy / norm


def _map_bounds(
    world: StaticMap, extra: Sequence[tuple[float, float]], pad: float
) -> tuple[float, float, float, float]:
    xs = [q[0] for q in extra]
    ys = [q[1] for q in extra]
    if world.segments.shape[0]:
        xs += [float(world.segments[:, [0, 2]].min()), float(world.segments[:, [0, 2]].max())]
        ys += [float(world.segments[:, [1, 3]].min()), float(world.segments[:, [1, 3]].max())]
    if world.circles.shape[0]:
        c = world.circles
        xs += [float((c[:, 0] - c[:, 2]).min()), float((c[:, 0] + c[:, 2]).max())]
        ys += [float((c[:, 1] - c[:, 2]).min()), float((c[:, 1] + c[:, 2]).max())]
    return min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad
