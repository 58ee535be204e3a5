"""The PFOA planner: certainty grid → polar histogram → potential field, with valley steering.

One :meth:`Planner.step` per control tick:

1. validate the input (:func:`pfoa.validation.validate_step`);
2. heading (eqs. 1-6): e_θ toward the goal, ω = k_ω·e_θ saturated;
3. certainty grid (eq. 10): recentre the rolling window, decay, clear along each ray, add ΔCV at
   each hit;
4. polar histogram (eq. 11) in the body frame, Gaussian-smoothed (eq. 12);
5. forces: F_att (eq. 7, saturated), F_rep from the 9 ranges (eq. 8) plus the nearest recently
   hit grid cells that the rays miss (a soft nearest, P10), faded near the goal; CV_self
   (eq. 9), CV_risk (eq. 13),
   F'_rep = (1 + 0.7·clip((CV_risk − 0.8)/0.2, 0, 1))·F_rep (eq. 14),
   F_total = F_att − F'_rep (eq. 15) − damp·v_prev;
6. steering mode: FORCE follows F_total; VALLEY (entered when CV_risk > 0.8, progress stalls,
   the forces balance away from the goal, or a certain cell blocks the straight path to the
   goal within d₀) redirects the attraction along the free sector nearest the goal direction
   (scan side kept, flipped when stuck), and leaves once the goal direction is clear, the path
   is not blocked and the robot is closer to the goal than where VALLEY began (after a minimum
   dwell, for a few consecutive steps); the direction the attraction points along (goal bearing
   or valley) turns at most 1 rad/s, the repulsion acts undelayed;
7. translation along the driving force (omni robot) through a 0.3 s velocity lag that never
   delays backing off (optionally only from a one-sided repulsion, P13, off); wheel speeds
   through the kiwi drive with common-scale saturation.

With an estimated pose the position is first blended with the dead-reckoned command (P11), and
the robot stops 0.05 m inside the arrival tolerance (P12); paper mode takes the pose as given.

All state lives on the instance; two planners with different parameters share a process freely.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from pfoa.command import Command, Diagnostics, SteeringMode
from pfoa.equations import eq9_cv_self, eq13_cv_risk, repulsion_weight
from pfoa.forces import (
    CommandBuilder,
    attraction,
    goal_fade,
    repulsion,
    repulsion_total,
    smooth_velocity,
    stop_command,
    travel_velocity,
)
from pfoa.geometry import StaticMap
from pfoa.grid import CertaintyGrid
from pfoa.heading import HeadingController, ir_sweep
from pfoa.histogram import PolarHistogram, sector_of
from pfoa.kinematics import KiwiDrive
from pfoa.odometry import DriveModel, PositionBlend
from pfoa.params import PFOAParams
from pfoa.robot import RobotParams
from pfoa.steering import StallDetector, ValleyFinder
from pfoa.validation import validate_step

__all__ = ["Planner"]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]


class Planner:
    """PFOA with a grid certainty map and a minimum histogram (the paper's method)."""

    def __init__(self, params: PFOAParams | None = None, *, world_map: StaticMap | None = None):
        # world_map is accepted for the registry's uniform signature and ignored: PFOA is local.
        del world_map
        p = params if params is not None else PFOAParams()
        self.params = p
        self._drive = KiwiDrive(p.robot)
        self._heading = HeadingController(p.k_omega, p.max_omega_radps)
        self._grid = CertaintyGrid(p.cell_size_m, p.grid_window_cells, p.cv_max)
        self._hist = PolarHistogram(
            p.cell_size_m,
            p.histogram_reach_m,
            p.n_sectors,
            p.smoothing_m,
            p.smoothing_sigma_sectors,
            min_radius_m=0.5 * p.robot.radius_m,
        )
        self._stall = StallDetector(p.stall_window_s, p.stall_progress_m)
        self._valleys = ValleyFinder(
            p.n_sectors, p.valley_half_width_sectors, p.goal_clear_half_width_sectors
        )
        self._cmd = CommandBuilder(self._drive)
        ir = np.asarray(p.robot.ir_angles_rad, dtype=np.float64)
        self._ir_c: ComplexArray = np.exp(1j * ir)  # body-frame ray directions as complex
        cs = p.cell_size_m
        # sample distances along a ray from its sensor, half a cell apart, and from the centre
        self._ray_t: FloatArray = np.arange(0.5 * cs, p.d_max_m, 0.5 * cs)
        self._ray_r: FloatArray = (p.robot.radius_m + self._ray_t)[None, :]
        self._full_speed_force = p.k_att * p.slowdown_radius_m
        self._dcv_scale = p.cv_max / (p.d_max_m - p.d_min_m)  # eq. 10
        # two rays' hits are ≥ 2·(R + d_min)·sin(spacing/2) apart (adjacent rays, both at d_min);
        # beyond a cell diagonal they never share a cell
        r_min = p.robot.radius_m + p.d_min_m
        gap = min(p.robot.ir_spacing_rad, math.pi) if p.robot.n_ir > 1 else math.pi
        self._distinct_hits = 2.0 * r_min * math.sin(gap / 2.0) > math.sqrt(2.0) * cs * 1.001
        self._no_points: ComplexArray = np.zeros(0, dtype=np.complex128)
        # the gap-filling grid repulsion looks at the histogram's cells near the robot, nearest
        # first (by cell-centre distance)
        near = np.flatnonzero(self._hist.dist_m <= p.robot.radius_m + p.grid_rep_reach_m + 0.5 * cs)
        near = near[np.argsort(self._hist.dist_m[near], kind="stable")]
        self._near: npt.NDArray[np.intp] = near.astype(np.intp)
        di_h, dj_h = self._hist.offsets
        self._near_flat = self._grid.flat_offsets(di_h[near], dj_h[near])
        di, dj = self._hist.offsets
        self._near_dx: FloatArray = (di[near] * cs).astype(np.float64)
        self._near_dy: FloatArray = (dj[near] * cs).astype(np.float64)
        self._near_di: npt.NDArray[np.intp] = di[near].astype(np.intp)
        self._near_dj: npt.NDArray[np.intp] = dj[near].astype(np.intp)
        self._near_r: FloatArray = self._hist.dist_m[near].astype(np.float64)
        self._grid_rep_cell: tuple[int, int] | None = None  # world cell of the last grid term
        # the straight-path check looks at the histogram's cells within the lookahead
        ahead = np.flatnonzero(self._hist.dist_m <= p.block_lookahead_m + p.robot.radius_m + cs)
        self._ahead: npt.NDArray[np.intp] = ahead.astype(np.intp)
        self._ahead_dx: FloatArray = (di[ahead] * cs).astype(np.float64)
        self._ahead_dy: FloatArray = (dj[ahead] * cs).astype(np.float64)
        self._t = 0.0
        self._mode = SteeringMode.FORCE
        self._valley_since = 0.0
        self._exit_count = 0
        self._valley_side = 0  # committed scan sense in VALLEY: +1 ccw, −1 cw, 0 none yet
        self._valley_entry_dist = math.inf  # distance to the goal when VALLEY began
        self._progress = (math.inf, 0.0)  # (distance, time): closest approach to the goal
        self._preferred_side = 0  # the side a loop flip chose: kept for this goal
        self._anchor = (0.0, 0.0, 0.0)  # (x, y, t): where the robot was last seen moving
        self._balanced_since: float | None = None
        self._steer: float | None = None
        self._v_prev = (0.0, 0.0)
        self._goal: tuple[float, float] | None = None
        self._pos = (
            PositionBlend(p.pose_blend_tau_s, p.pose_blend_max_offset_m)
            if p.pose_blend_tau_s > 0.0
            else None
        )
        self._wheels = DriveModel(self._drive)
        self._last_cmd: tuple[tuple[float, float, float], float] = ((0.0, 0.0, 0.0), 0.0)

    # --- PlannerProtocol ---------------------------------------------------------------
    @property
    def robot(self) -> RobotParams:
        return self.params.robot

    @property
    def grid(self) -> CertaintyGrid:
        """The certainty grid (read it; the planner owns it)."""
        return self._grid

    @property
    def mode(self) -> SteeringMode:
        return self._mode

    @property
    def time_s(self) -> float:
        """The planner's clock: the sum of the dt of every step since construction or reset."""
        return self._t

    @property
    def valley_side(self) -> int:
        """The committed valley scan sense: +1 counter-clockwise, −1 clockwise, 0 none."""
        return self._valley_side

    def reset(self) -> None:
        """Forget the grid, the steering mode and the progress memory."""
        self._grid.reset()
        self._stall.reset()
        self._t = 0.0
        self._mode = SteeringMode.FORCE
        self._valley_since = 0.0
        self._exit_count = 0
        self._valley_side = 0
        self._valley_entry_dist = math.inf
        self._anchor = (0.0, 0.0, 0.0)
        self._balanced_since = None
        self._steer = None
        self._progress = (math.inf, 0.0)
        self._preferred_side = 0
        self._grid_rep_cell = None
        self._v_prev = (0.0, 0.0)
        self._goal = None
        if self._pos is not None:
            self._pos.reset()
        self._wheels.reset()
        self._last_cmd = ((0.0, 0.0, 0.0), 0.0)

    def step(
        self,
        ranges_m: Sequence[float] | npt.ArrayLike,
        pose: Sequence[float],
        goal: Sequence[float],
        dt: float,
    ) -> Command:
        p = self.params
        ranges, pose_t, goal_t = validate_step(ranges_m, pose, goal, dt, p.robot.n_ir)
        x, y, yaw = pose_t
        if self._pos is not None:  # the given pose blended with dead reckoning (P11)
            v_drive = self._wheels.advance(self._last_cmd[0], self._last_cmd[1], float(dt))
            x, y = self._pos.update(x, y, v_drive, float(dt))
            pose_t = (x, y, yaw)
        self._t += float(dt)
        t = self._t

        sweep, sweep_rate = ir_sweep(t, math.radians(p.ir_sweep_amplitude_deg), p.ir_sweep_period_s)
        hs = self._heading.update(pose_t, goal_t, sweep, sweep_rate)  # eqs. 1-6
        dist = math.hypot(hs.dx, hs.dy)
        if goal_t != self._goal:  # a new goal: progress and valley memory start afresh
            self._goal = goal_t
            self._new_episode(t, dist)

        c, s_ = math.cos(yaw), math.sin(yaw)
        u = self._ir_c * complex(c, s_)  # field-frame ray directions
        self._update_grid(ranges, x, y, u, float(dt))
        hist = self._hist.compute(self._grid, yaw)  # eqs. 11, 12
        ux, uy = u.real, u.imag

        # forces (eqs. 7, 8, 9, 13, 14, 15)
        fax, fay, fa = attraction(hs.dx, hs.dy, p.k_att, p.att_saturation_m)
        frx, fry = repulsion(ranges, ux, uy, p.k_rep, p.d0_m, p.d_min_m)
        f_sum = 0.0
        if p.backoff_one_sided_ratio > 0.0:
            f_sum = repulsion_total(ranges, p.k_rep, p.d0_m, p.d_min_m)
        if p.grid_repulsion:
            gx, gy = self._grid_repulsion(x, y, yaw, ranges)
            frx, fry = frx + gx, fry + gy
            f_sum += math.hypot(gx, gy)
        # backing off is immediate (P8) only from a one-sided repulsion, not where opposing
        # terms cancel (P13)
        one_sided = math.hypot(frx, fry) >= p.backoff_one_sided_ratio * f_sum
        g = goal_fade(dist, p.goal_fade_m)
        frx, fry = frx * g, fry * g
        cv_self = eq9_cv_self(hs.e_theta_rad, fa, math.hypot(frx, fry), p.epsilon)
        cv_risk = eq13_cv_risk(cv_self)
        w = repulsion_weight(cv_risk, p.rep_boost_max, p.rep_boost_onset)  # eq. 14
        frx, fry = w * frx, w * fry
        damp_x, damp_y = p.damp * self._v_prev[0], p.damp * self._v_prev[1]
        ftx, fty = fax - frx - damp_x, fay - fry - damp_y

        def diagnostics(mode: SteeringMode, sector: int | None, f_total: float) -> Diagnostics:
            return Diagnostics(
                cv_self=cv_self,
                cv_risk=cv_risk,
                heading_error_rad=hs.e_theta_rad,
                f_att=fa,
                f_rep=math.hypot(frx, fry),
                f_total=f_total,
                mode=mode,
                sector=sector,
                histogram=hist,
            )

        if dist <= p.arrival_tolerance_m - p.arrival_pose_margin_m:  # P12
            self._v_prev = (0.0, 0.0)
            self._last_cmd = ((0.0, 0.0, 0.0), yaw)
            self._new_episode(t, dist)
            return stop_command(diagnostics(SteeringMode.ARRIVED, None, math.hypot(ftx, fty)))

        # local minimum: the forces balance (eq. 15's F_total ≈ 0) away from the goal
        balanced = math.hypot(ftx, fty) < p.balance_ratio * fa and dist > p.slowdown_radius_m
        blocked = p.block_lookahead_m > 0.0 and self._path_blocked(x, y, hs.dx, hs.dy, dist)
        # the goal's body bearing: e_θ is the error to the swept target (H5), less the sweep
        e_goal = math.remainder(hs.e_theta_rad - sweep, 2.0 * math.pi)
        sector = self._update_mode(
            t, x, y, dist, cv_risk, hist, e_goal, balanced=balanced, blocked=blocked
        )
        # the steering direction: the goal bearing (eq. 7's direction) or the valley sector
        if self._mode is SteeringMode.VALLEY:
            assert sector is not None
            ang = yaw + sector * p.sector_width_rad
        else:
            ang = math.atan2(fay, fax)
        if p.steer_rate_radps > 0.0:
            ang = self._limit_steer(ang, p.steer_rate_radps * float(dt))
        if self._mode is SteeringMode.VALLEY or p.steer_rate_radps > 0.0:
            # ‖F_att‖ along the steering direction, minus the (undelayed) repulsion
            dx_, dy_ = fa * math.cos(ang) - frx - damp_x, fa * math.sin(ang) - fry - damp_y
        else:
            dx_, dy_ = ftx, fty
        vx, vy = travel_velocity(dx_, dy_, p.max_speed_mps, self._full_speed_force)
        if p.velocity_smoothing_s > 0.0:
            vx, vy = smooth_velocity(
                (vx, vy),
                self._v_prev,
                (frx, fry) if one_sided else (0.0, 0.0),
                float(dt),
                p.velocity_smoothing_s,
            )
        diag = diagnostics(self._mode, sector, math.hypot(dx_, dy_))
        cmd = self._cmd.build(vx, vy, hs.omega_radps, yaw, diag)
        self._v_prev = (cmd.vx, cmd.vy)
        self._last_cmd = (cmd.wheel_speeds, yaw)
        return cmd

    # --- internals ---------------------------------------------------------------------
    def _new_episode(self, t: float, dist: float) -> None:
        """Back to FORCE with a fresh stall window (new goal, or arrived)."""
        self._stall.reset(t, dist)
        self._mode = SteeringMode.FORCE
        self._exit_count = 0
        self._valley_side = 0
        self._valley_entry_dist = math.inf
        self._balanced_since = None
        self._steer = None
        self._progress = (dist, t)
        self._preferred_side = 0

    def _limit_steer(self, target: float, max_step: float) -> float:
        """The steering direction, turned toward ``target`` by at most ``max_step`` (rad)."""
        if self._steer is None:
            self._steer = target
        else:
            err = math.remainder(target - self._steer, 2.0 * math.pi)
            self._steer = math.remainder(
                self._steer + max(-max_step, min(max_step, err)), 2.0 * math.pi
            )
        return self._steer

    def _update_grid(
        self, ranges: FloatArray, x: float, y: float, u: ComplexArray, dt: float
    ) -> None:
        """Eq. 10 at every hit, after time decay and ray clearing (when enabled).

        ``u``: field-frame ray directions as complex numbers.  Every point touched lies within
        R + d_max of the robot, inside the window by construction (params check it).
        """
        p = self.params
        grid = self._grid
        grid.recenter(x, y)
        if p.time_decay:
            grid.decay(math.exp(-dt / p.decay_tau_s))
        cs = p.cell_size_m
        inv = 1.0 / cs
        zq = (complex(x, y) - grid.origin_m) * inv  # robot centre in window cell units
        uq = u * inv
        # readings clipped to [d_min, d_max]; inf (nothing within d_max) → one cell beyond d_max:
        # such a ray is cleared all along and its "hit" adds ΔCV = 0
        d = np.minimum(np.maximum(ranges, p.d_min_m), p.d_max_m + cs)
        hits = zq + (p.robot.radius_m + d) * uq
        dcv = np.maximum(p.d_max_m - d, 0.0) * self._dcv_scale  # eq. 10
        if p.ray_clearing:
            # clear up to one cell before each hit
            mask = self._ray_t < (d - cs)[:, None]
            pts = (zq + self._ray_r * uq[:, None])[mask]
        else:
            pts = self._no_points
        grid.update_cells(
            pts, p.clear_factor, hits, dcv, distinct_hits=self._distinct_hits, t=self._t
        )

    def _grid_repulsion(
        self, x: float, y: float, yaw: float, ranges: FloatArray
    ) -> tuple[float, float]:
        """One eq. 8 term for the nearest certain cell that the nearest IR ray does not see.

        Reads the cell values the histogram gathered this step.  The cell counts only when the
        ray nearest its bearing reads farther than the cell (+ one cell): the ray passes beside
        it, so eq. 8 misses it.  A cell the ray sees (or hides behind a nearer reading) is left
        to eq. 8.  The cell chosen last step is kept while it is no more than
        ``grid_rep_hysteresis_m`` farther than the nearest one: two cells at (almost) the same
        distance on either side of the robot — the corners of a gap — would otherwise take
        turns every step and push it left, right, left, ...
        """
        p = self.params
        cv = self._hist.last_values.take(self._near)
        occ = cv >= p.occupied_cv
        if p.grid_rep_max_age_s < math.inf:  # only cells hit recently: no ghosts of movers
            stamps = self._grid.stamp.reshape(-1).take(self._near_flat)
            occ &= stamps >= self._t - p.grid_rep_max_age_s
        k = int(occ.argmax())
        if not occ[k]:
            self._grid_rep_cell = None
            return 0.0, 0.0
        center = self._grid.center_cell
        assert center is not None
        if p.grid_rep_blend_m > 0.0:
            return self._grid_repulsion_blend(x, y, yaw, ranges, occ, center)
        if self._grid_rep_cell is not None and p.grid_rep_hysteresis_m > 0.0:
            oi, oj = self._grid_rep_cell[0] - center[0], self._grid_rep_cell[1] - center[1]
            same = np.flatnonzero((self._near_di == oi) & (self._near_dj == oj) & occ)
            if same.size and (self._near_r[same[0]] <= self._near_r[k] + p.grid_rep_hysteresis_m):
                k = int(same[0])
        self._grid_rep_cell = (center[0] + int(self._near_di[k]), center[1] + int(self._near_dj[k]))
        cs = p.cell_size_m
        cx = float(self._near_dx[k]) + (center[0] + 0.5) * cs - x
        cy = float(self._near_dy[k]) + (center[1] + 0.5) * cs - y
        dist = math.hypot(cx, cy)
        d = dist - p.robot.radius_m
        if d >= p.grid_rep_reach_m or dist < 1e-9:
            return 0.0, 0.0
        spacing = p.robot.ir_spacing_rad
        n_ir = p.robot.n_ir
        ray = round(((math.atan2(cy, cx) - yaw) % (2.0 * math.pi)) / spacing) % n_ir
        if float(ranges[ray]) <= d + cs:
            return 0.0, 0.0  # the nearest ray sees it (or something nearer): eq. 8 has it
        d = max(d, p.d_min_m)
        if d >= p.d0_m:
            return 0.0, 0.0
        mag = p.k_rep * (1.0 / d - 1.0 / p.d0_m) / (d * d)
        return mag * cx / dist, mag * cy / dist

    def _grid_repulsion_blend(
        self,
        x: float,
        y: float,
        yaw: float,
        ranges: FloatArray,
        occ: npt.NDArray[np.bool_],
        center: tuple[int, int],
    ) -> tuple[float, float]:
        """The gap-filling term as a soft nearest cell (``grid_rep_blend_m`` > 0).

        The certain cells within ``grid_rep_blend_m`` of the nearest one (surface distance d)
        share the term: weights w = 1 − (d − d_near)/blend, normalised; each cell brings its
        eq. 8 term k_rep·(1/d − 1/d₀)/d² along its direction (d ≥ d_min, 0 beyond d₀), or none
        when the ray nearest its bearing sees it (eq. 8 has it already):
        F_grid = Σᵢ wᵢ·k_rep·(1/dᵢ − 1/d₀)/dᵢ²·r̂ᵢ / Σᵢ wᵢ;
        when a ray sees the nearest cell itself there is no term at all (as with one cell).
        Two corners of a gap's mouth at (almost) the same distance push about equally, so their
        sideways parts cancel and the robot is centred, and a cell gains or loses its share
        gradually as the robot moves: no switching from one corner to the other (which pushed
        the robot left, right, left) and no memory (which held it off the gap's centre).
        """
        p = self.params
        cs = p.cell_size_m
        idx = np.flatnonzero(occ)
        cx = self._near_dx[idx] + ((center[0] + 0.5) * cs - x)
        cy = self._near_dy[idx] + ((center[1] + 0.5) * cs - y)
        dist = np.hypot(cx, cy)
        d = dist - p.robot.radius_m
        d_near = float(d.min())
        if d_near >= p.grid_rep_reach_m:
            return 0.0, 0.0
        sel = np.flatnonzero((d < d_near + p.grid_rep_blend_m) & (dist > 1e-9))
        if sel.size == 0:
            return 0.0, 0.0
        cx, cy, dist, d = cx[sel], cy[sel], dist[sel], d[sel]
        w = 1.0 - (d - d_near) / p.grid_rep_blend_m
        spacing = p.robot.ir_spacing_rad
        rel = (np.arctan2(cy, cx) - yaw) % (2.0 * math.pi)
        ray = np.rint(rel / spacing).astype(np.intp) % p.robot.n_ir
        unseen = ranges.take(ray) > d + cs  # else the nearest ray sees it: eq. 8 has it
        if not unseen[d <= d_near + 1e-9].all():
            # a ray sees a nearest obstacle: eq. 8 has it (as P9); every cell tied for nearest
            # is asked, so a scene and its mirror image get mirrored terms
            return 0.0, 0.0
        dc = np.maximum(d, p.d_min_m)
        mag = np.where(unseen & (dc < p.d0_m), p.k_rep * (1.0 / dc - 1.0 / p.d0_m) / (dc * dc), 0.0)
        scale = w * mag / (dist * float(w.sum()))
        return float((scale * cx).sum()), float((scale * cy).sum())

    def _path_blocked(self, x: float, y: float, dx: float, dy: float, dist: float) -> bool:
        """Whether a certain cell lies on the straight path to the goal within the lookahead.

        The path is the band of half-width R + ``path_clearance_m`` around the line from the
        robot toward the goal, from the robot to min(``block_lookahead_m``, distance to the
        goal) + R ahead: a cell there (CV ≥ ``occupied_cv``) is an obstacle the robot would
        drive into, or brake in front of, if it kept heading for the goal.  Reads the cell
        values the histogram gathered this step.
        """
        p = self.params
        if dist < 1e-9:
            return False
        center = self._grid.center_cell
        assert center is not None
        cs = p.cell_size_m
        cv = self._hist.last_values.take(self._ahead)
        occ = cv >= p.occupied_cv
        if not occ.any():
            return False
        rx = self._ahead_dx[occ] + ((center[0] + 0.5) * cs - x)
        ry = self._ahead_dy[occ] + ((center[1] + 0.5) * cs - y)
        gx, gy = dx / dist, dy / dist
        proj = rx * gx + ry * gy
        perp = np.abs(rx * gy - ry * gx)
        reach = min(p.block_lookahead_m, dist) + p.robot.radius_m
        hit = (proj > 0.0) & (proj <= reach) & (perp < p.robot.radius_m + p.path_clearance_m)
        return bool(hit.any())

    def _update_mode(
        self,
        t: float,
        x: float,
        y: float,
        dist: float,
        cv_risk: float,
        hist: FloatArray,
        e_goal: float,
        *,
        balanced: bool = False,
        blocked: bool = False,
    ) -> int | None:
        """FORCE ⇄ VALLEY with hysteresis; the chosen body-frame sector in VALLEY, else None.

        Enter VALLEY on CV_risk > threshold, a stall (no progress), forces balanced for
        ``balance_window_s`` (a local minimum) or the straight path ``blocked``; leave it only
        while the path is not blocked (plus the leave conditions of docs/paper-notes.md V4).
        """
        p = self.params
        n = p.n_sectors
        goal_sector = sector_of(e_goal, n)  # the goal's body bearing (eq. 4 without the sweep)
        if dist < self._progress[0] - p.stall_progress_m:
            self._progress = (dist, t)
        if self._mode is SteeringMode.FORCE:
            stalled = self._stall.update(t, dist)
            if balanced:
                if self._balanced_since is None:
                    self._balanced_since = t
            else:
                self._balanced_since = None
            trapped = (
                self._balanced_since is not None and t - self._balanced_since >= p.balance_window_s
            )
            if cv_risk > p.cv_risk_threshold or stalled or trapped or blocked:
                self._balanced_since = None
                self._mode = SteeringMode.VALLEY
                self._valley_since = t
                self._exit_count = 0
                self._valley_side = self._preferred_side  # 0 (choose) unless a loop flipped it
                self._valley_entry_dist = dist
                self._anchor = (x, y, t)
        else:
            clear = self._valleys.is_clear(hist, goal_sector, p.valley_threshold) and not blocked
            calm = cv_risk < p.cv_risk_threshold - p.cv_risk_hysteresis
            # Bug2-like leave condition: only once closer to the goal than where VALLEY began
            closer = dist < self._valley_entry_dist or not p.valley_leave_closer
            self._exit_count = self._exit_count + 1 if clear and calm and closer else 0
            ax, ay, at = self._anchor
            if math.hypot(x - ax, y - ay) > p.valley_stuck_radius_m:
                self._anchor = (x, y, t)
            elif t - at > p.valley_stuck_window_s:
                # stuck while following the valley (a dead end on this side): try the other
                self._valley_side = -self._valley_side
                self._anchor = (x, y, t)
            if p.valley_loop_window_s > 0.0 and t - self._progress[1] > p.valley_loop_window_s:
                # no new closest approach to the goal for that long, in VALLEY and moving: a
                # loop round a dead end on this side.  Take the other side, also on re-entry.
                self._valley_side = -self._valley_side
                self._preferred_side = self._valley_side
                self._progress = (dist, t)
            if t - self._valley_since >= p.valley_min_time_s and (
                self._exit_count >= p.valley_exit_steps
            ):
                self._mode = SteeringMode.FORCE
                self._valley_side = 0
                self._stall.reset(t, dist)
                return None
        if self._mode is not SteeringMode.VALLEY:
            return None
        sector, self._valley_side, _free = self._valleys.choose(
            hist, goal_sector, p.valley_threshold, self._valley_side, p.valley_margin_sectors
        )
        return sector
