"""The PFOA planner: certainty grid → polar histogram → potential field, with valley steering.

One :meth:`Planner.step` per control tick runs a fixed pipeline of stages:

1. validate the input (:func:`pfoa.validation.validate_step`); the position is the given one or
   its blend with the dead-reckoned command (P11, :mod:`pfoa.odometry`);
2. certainty grid (eq. 10, :mod:`pfoa.mapping`): recentre the rolling window, decay, clear
   along each ray, add ΔCV at each hit;
3. route (the navigator only, :mod:`pfoa.route`): a route to the goal on the robot's own grid
   and the look-ahead point on it, written to ``ctx.target`` (else the target is the goal);
   heading (eqs. 1-6, :mod:`pfoa.heading`): e_θ toward the target, ω = k_ω·e_θ saturated;
4. polar histogram (eq. 11) in the body frame, Gaussian-smoothed (eq. 12, :mod:`pfoa.histogram`);
5. forces (:mod:`pfoa.terms`): F_att (eq. 7, saturated) toward the context's target (with the
   route: eq. 7's magnitude toward the goal, pointed at the target); the
   repulsion terms summed in order — the 9 rays (eq. 8), the grid cells between them (P9, P10)
   — and faded near the goal; the risk weighting F'_rep = CV·F_rep from CV_self (eq. 9) and
   CV_risk (eq. 13) (eq. 14) — with the route, less its push back along the way to the target
   when no ray sees anything on that way; damping; F_total = F_att − F'_rep − F_damp (eq. 15);
6. arrival: stopped within the arrival tolerance less the pose margin (P12);
7. steering mode (:mod:`pfoa.modes`; the navigator has no VALLEY): FORCE follows F_total;
   VALLEY redirects the attraction along the free sector nearest the goal; the direction the
   attraction points along turns at most ``steering.steer_rate_radps``, the repulsion acts
   undelayed;
8. translation along the driving force (omni robot) through a velocity lag that never delays
   backing off (P8); wheel speeds through the kiwi drive with common-scale saturation.

Which optional stages are present (the route, VALLEY, grid repulsion, the path check, the rate
limit, the lag, the pose blend) is decided when the planner is built; the step reads no
parameter to decide it.
The stages share one :class:`~pfoa.context.StepContext` per planner: a stage that moves the
attraction's target writes ``ctx.target``, one that reacts to other robots reads ``ctx.peers``.

All state lives on the instance; two planners with different parameters share a process freely.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from pfoa.command import Command, Diagnostics, SteeringMode
from pfoa.context import Peer, StepContext
from pfoa.forces import CommandBuilder, goal_fade, stop_command, travel_velocity, velocity_lag
from pfoa.geometry import StaticMap
from pfoa.grid import CertaintyGrid
from pfoa.heading import HeadingController, ir_sweep
from pfoa.histogram import PolarHistogram
from pfoa.kinematics import KiwiDrive
from pfoa.mapping import GridMapper
from pfoa.modes import DirectSteering, ModeMachine, RateLimitedSteering
from pfoa.odometry import BlendedPosition, GivenPosition
from pfoa.params import PFOAParams
from pfoa.path_check import make_path_check
from pfoa.robot import RobotParams
from pfoa.route import RouteLayer
from pfoa.terms import ForceTerm
from pfoa.terms.attraction import Attraction, RouteAttraction
from pfoa.terms.damping import Damping
from pfoa.terms.grid_gap import GridGapRepulsion
from pfoa.terms.ray_repulsion import RayRepulsion
from pfoa.terms.risk_weighting import RiskWeighting
from pfoa.validation import validate_step

__all__ = ["Planner"]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]


class Planner:
    """PFOA with a grid certainty map and a minimum histogram: the paper's method
    (``PFOAParams()``), or the navigator with the route stage (``PFOAParams.navigator()``)."""

    def __init__(self, params: PFOAParams | None = None, *, world_map: StaticMap | None = None):
        # world_map is accepted for the registry's uniform signature and ignored: PFOA is local.
        del world_map
        p = params if params is not None else PFOAParams()
        self.params = p
        f, m, st = p.forces, p.motion, p.steering
        drive = KiwiDrive(p.robot)
        self._heading = HeadingController(m.k_omega, m.max_omega_radps)
        self._grid = CertaintyGrid(p.grid.cell_size_m, p.grid.window_cells, p.grid.cv_max)
        h = p.histogram
        self._hist = PolarHistogram(
            p.grid.cell_size_m,
            p.histogram_reach_m,
            h.n_sectors,
            h.smoothing_sectors,
            h.smoothing_sigma_sectors,
            min_radius_m=0.5 * p.robot.radius_m,
        )
        self._mapper = GridMapper(p, self._grid)
        self._ir_c: ComplexArray = np.exp(1j * np.asarray(p.robot.ir_angles_rad))
        self._sweep = (math.radians(m.ir_sweep_amplitude_deg), m.ir_sweep_period_s)
        # the force terms (pfoa.terms), present or absent by the parameters
        # the route stage (the navigator): eq. 7 pulls toward a look-ahead point on a route
        # planned on the grid, the body turns toward it; absent in the paper's method
        self._route = (
            RouteLayer(p.route, robot_radius_m=p.robot.radius_m) if p.route.enabled else None
        )
        self._head_to_target = p.route.enabled and p.route.head_to_target
        self._route_pass = p.route.pass_through
        # (R, the route's inflation R + margin: the way's half width, eq. 8's d₀: how far ahead)
        self._pass_geometry = (p.robot.radius_m, p.robot.radius_m + p.route.margin_m, f.d0_m)
        self._attraction = (
            RouteAttraction(f.k_att, f.att_saturation_m)
            if self._route is not None
            else Attraction(f.k_att, f.att_saturation_m)
        )
        repulsions: list[ForceTerm] = [RayRepulsion(f.k_rep, f.d0_m, p.d_min_m)]
        if f.grid_repulsion:
            repulsions.append(GridGapRepulsion(p, self._grid, self._hist))
        self._repulsions: tuple[ForceTerm, ...] = tuple(repulsions)
        self._weighting = RiskWeighting(f.epsilon, f.rep_boost_max_ratio, f.rep_boost_onset_cv_risk)
        self._damping = Damping(f.damp_ns_per_m)
        # steering and motion
        self._modes = ModeMachine(st, h.n_sectors)
        self._valley = st.valley  # the FORCE/VALLEY machine runs (the paper's); else FORCE only
        self._path = make_path_check(p, self._grid, self._hist)
        self._steer = (
            RateLimitedSteering(h.sector_width_rad, st.steer_rate_radps, self._modes)
            if st.steer_rate_radps > 0.0
            else DirectSteering(h.sector_width_rad)
        )
        self._lag = velocity_lag(m.velocity_smoothing_s)
        self._full_speed_force = f.k_att * m.slowdown_radius_m
        self._cmd = CommandBuilder(drive)
        self._pos = (
            BlendedPosition(drive, m.pose_blend_tau_s, m.pose_blend_max_offset_m)
            if m.pose_blend_tau_s > 0.0
            else GivenPosition()
        )
        self._ctx = StepContext()
        self._t = 0.0
        self._goal: tuple[float, float] | None = None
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
        return self._modes.state.mode

    @property
    def time_s(self) -> float:
        """The planner's clock: the sum of the dt of every step since construction or reset."""
        return self._t

    @property
    def valley_side(self) -> int:
        """The committed valley scan sense: +1 counter-clockwise, −1 clockwise, 0 none."""
        return self._modes.state.valley_side

    @property
    def route(self) -> RouteLayer | None:
        """The route stage (None in the paper's method)."""
        return self._route

    @property
    def repulsion_terms(self) -> tuple[ForceTerm, ...]:
        """The repulsion terms, summed in this order (the rays first)."""
        return self._repulsions

    def reset(self) -> None:
        """Forget the grid, the steering mode and the progress memory."""
        self._grid.reset()
        self._modes.reset()
        for term in (self._attraction, *self._repulsions, self._weighting, self._damping):
            term.reset()
        self._pos.reset()
        if self._route is not None:
            self._route.reset()
        self._ctx = StepContext()
        self._t = 0.0
        self._goal = None
        self._last_cmd = ((0.0, 0.0, 0.0), 0.0)

    def step(
        self,
        ranges_m: Sequence[float] | npt.ArrayLike,
        pose: Sequence[float],
        goal: Sequence[float],
        dt: float,
        *,
        peers: Sequence[Peer] = (),
    ) -> Command:
        """One control tick; ``peers``: other robots, for stages that react to them."""
        ranges, pose_t, goal_t = validate_step(ranges_m, pose, goal, dt, self.params.robot.n_ir)
        dt = float(dt)
        ctx = self._sense(ranges, pose_t, goal_t, dt, peers)
        # forces (eqs. 7, 8, 9, 13, 14, 15)
        fax, fay = self._attraction.force(ctx)
        frx, fry = self._repulsions[0].force(ctx)
        for term in self._repulsions[1:]:
            gx, gy = term.force(ctx)
            frx, fry = frx + gx, fry + gy
        g = goal_fade(ctx.goal_dist_m, self.params.forces.goal_fade_m)
        ctx.f_rep = (frx * g, fry * g)
        frx, fry = self._weighting.force(ctx)  # eq. 14's F'_rep
        if self._route is not None and self._route_pass:
            frx, fry = _pass_through(frx, fry, ctx, *self._pass_geometry)
        damp_x, damp_y = self._damping.force(ctx)
        ftx, fty = fax - frx - damp_x, fay - fry - damp_y  # eq. 15
        f_total = math.hypot(ftx, fty)
        f_rep = math.hypot(frx, fry)
        dist = ctx.goal_dist_m
        if dist <= self.params.motion.stop_distance_m:  # P12
            ctx.v_prev = (0.0, 0.0)
            self._last_cmd = ((0.0, 0.0, 0.0), ctx.yaw_rad)
            self._modes.new_episode(ctx.t_s, dist)
            return stop_command(self._diagnostics(SteeringMode.ARRIVED, None, f_rep, f_total))
        balanced = f_total < self.params.steering.balance_ratio * ctx.f_att_norm
        sector = self._steering_sector(ctx, balanced) if self._valley else None
        dx_, dy_ = self._steer.drive(
            sector,
            ctx.yaw_rad,
            (fax, fay, ctx.f_att_norm),
            (frx, fry, damp_x, damp_y),
            (ftx, fty),
            dt,
        )
        v = travel_velocity(dx_, dy_, self.params.motion.max_speed_mps, self._full_speed_force)
        vx, vy = self._lag.apply(v, ctx.v_prev, (frx, fry), dt)
        diag = self._diagnostics(self._modes.state.mode, sector, f_rep, math.hypot(dx_, dy_))
        cmd = self._cmd.build(vx, vy, ctx.omega_radps, ctx.yaw_rad, diag)
        ctx.v_prev = (cmd.vx, cmd.vy)
        self._last_cmd = (cmd.wheel_speeds, ctx.yaw_rad)
        return cmd

    # --- stages --------------------------------------------------------------------------
    def _sense(
        self,
        ranges: FloatArray,
        pose: tuple[float, float, float],
        goal: tuple[float, float],
        dt: float,
        peers: Sequence[Peer],
    ) -> StepContext:
        """Position, grid (eq. 10), the route stage's target, heading (eqs. 1-6) toward it and
        histogram (eqs. 11, 12) into ctx."""
        ctx = self._ctx
        x, y = self._pos.position(pose[0], pose[1], self._last_cmd, dt)
        yaw = pose[2]
        self._t += dt
        t = self._t
        u = self._ir_c * complex(math.cos(yaw), math.sin(yaw))  # field-frame ray directions
        self._mapper.update(ranges, x, y, u, dt, t)
        # the attraction's target: the goal, or the route's look-ahead point
        target = goal if self._route is None else self._route.target(self._grid, (x, y), goal, t)
        sweep, sweep_rate = ir_sweep(t, *self._sweep)
        head = target if self._head_to_target else goal
        hs = self._heading.update((x, y, yaw), head, sweep, sweep_rate)  # eqs. 1-6
        gdx, gdy = (hs.dx, hs.dy) if head is goal else (goal[0] - x, goal[1] - y)
        dist = math.hypot(gdx, gdy)
        if goal != self._goal:  # a new goal: progress and valley memory start afresh
            self._goal = goal
            self._modes.new_episode(t, dist)
        ctx.histogram = self._hist.compute(self._grid, yaw)  # eqs. 11, 12
        ctx.t_s, ctx.dt_s, ctx.x_m, ctx.y_m, ctx.yaw_rad = t, dt, x, y, yaw
        ctx.goal, ctx.target = goal, target
        ctx.goal_dist_m = dist
        ctx.e_theta_rad = hs.e_theta_rad
        ctx.ranges_m = ranges
        ctx.ray_x, ctx.ray_y = u.real.tolist(), u.imag.tolist()
        ctx.peers = tuple(peers)
        ctx.omega_radps = hs.omega_radps
        # the target's body bearing: e_θ is the error to the swept target (H5), less the sweep
        ctx.goal_bearing_rad = math.remainder(hs.e_theta_rad - sweep, 2.0 * math.pi)
        ctx.goal_dx_m, ctx.goal_dy_m = gdx, gdy
        return ctx

    def _steering_sector(self, ctx: StepContext, balanced_forces: bool) -> int | None:
        """The FORCE/VALLEY step: the valley sector in VALLEY, else None."""
        dist = ctx.goal_dist_m
        # local minimum: the forces balance (eq. 15's F_total ≈ 0) away from the goal
        balanced = balanced_forces and dist > self.params.motion.slowdown_radius_m
        blocked = self._path.blocked(ctx.x_m, ctx.y_m, ctx.goal_dx_m, ctx.goal_dy_m, dist)
        return self._modes.update(
            ctx.t_s,
            ctx.x_m,
            ctx.y_m,
            dist,
            ctx.cv_risk,
            ctx.histogram,
            ctx.goal_bearing_rad,
            balanced=balanced,
            blocked=blocked,
        )

    def _diagnostics(
        self, mode: SteeringMode, sector: int | None, f_rep: float, f_total: float
    ) -> Diagnostics:
        ctx = self._ctx
        return Diagnostics(
            cv_self=ctx.cv_self,
            cv_risk=ctx.cv_risk,
            heading_error_rad=ctx.e_theta_rad,
            f_att=ctx.f_att_norm,
            f_rep=f_rep,
            f_total=f_total,
            mode=mode,
            sector=sector,
            histogram=ctx.histogram,
        )


def _pass_through(
    frx: float, fry: float, ctx: StepContext, radius_m: float, corridor_m: float, reach_m: float
) -> tuple[float, float]:
    """F'_rep less its part that pushes back along the route, unless a ray sees something on
    the way.

    With t̂ the unit vector toward the look-ahead point: F'_rep − max(0, F'_rep·t̂)·t̂
    (F_total = F_att − F'_rep, eq. 15, so F'_rep·t̂ > 0 is repulsion from what lies ahead).
    Kept whole when a ray's hit point p = (R + d)·û lies on the way, 0 < p·t̂ < ``reach_m`` and
    |p × t̂| < ``corridor_m``: then the push back is what keeps the robot off it.  Beside the way
    (the sides of an opening) eq. 8 still pushes sideways; it no longer holds the robot at the
    mouth.
    """
    tx, ty = ctx.target[0] - ctx.x_m, ctx.target[1] - ctx.y_m
    d = math.hypot(tx, ty)
    if d <= 1e-9:
        return frx, fry
    tx, ty = tx / d, ty / d
    along = frx * tx + fry * ty
    if along <= 0.0:
        return frx, fry
    for r, ux, uy in zip(ctx.ranges_m.tolist(), ctx.ray_x, ctx.ray_y, strict=True):
        if r < reach_m:
            hx, hy = (radius_m + r) * ux, (radius_m + r) * uy
            ahead = hx * tx + hy * ty
            if 0.0 < ahead < reach_m and abs(hx * ty - hy * tx) < corridor_m:
                return frx, fry
    return frx - along * tx, fry - along * ty
