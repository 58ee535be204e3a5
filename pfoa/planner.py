"""The PFOA planner: certainty grid → polar histogram → potential field, with valley steering.

One :meth:`Planner.step` per control tick runs a fixed pipeline of stages:

1. validate the input (:func:`pfoa.validation.validate_step`); the position is the given one;
2. certainty grid (eq. 10, :mod:`pfoa.mapping`): recentre the rolling window, decay, clear
   along each ray, add ΔCV at each hit;
3. route (the navigator only, :mod:`pfoa.route`): a route to the goal on the robot's own grid
   and the look-ahead point on it, written to ``ctx.target`` (else the target is the goal);
   heading (eqs. 1-6, :mod:`pfoa.heading`): e_θ toward the target, ω = k_ω·e_θ saturated;
4. polar histogram (eq. 11) in the body frame, Gaussian-smoothed (eq. 12, :mod:`pfoa.histogram`),
   computed when first asked for (VALLEY steering, a reader of the command's diagnostics);
5. forces (:mod:`pfoa.terms`): F_att (eq. 7, saturated) toward the context's target (with the
   route: eq. 7's magnitude toward the goal, pointed at the target); the
   repulsion terms summed in order — the 9 rays (eq. 8), the grid cells between them (P9, P10)
   — and faded near the goal; the risk weighting F'_rep = CV·F_rep from CV_self (eq. 9) and
   CV_risk (eq. 13) (eq. 14) — with the route, less its push back along the way to the target
   when no ray sees anything on that way; damping; F_total = F_att − F'_rep − F_damp (eq. 15);
6. arrival: stopped within the arrival tolerance less the pose margin (P12); with fleet
   awareness the robot holds station there: at rest, but the reciprocal velocity layer still
   moves it aside for a peer, and until pushed out of the arrival tolerance it stays ARRIVED;
7. steering mode (:mod:`pfoa.modes`; the navigator has no VALLEY): FORCE follows F_total;
   VALLEY redirects the attraction along the free sector nearest the goal; the direction the
   attraction points along turns at most ``steering.steer_rate_radps``, the repulsion acts
   undelayed;
8. translation along the driving force (omni robot) through a velocity lag that never delays
   backing off (P8); wheel speeds through the kiwi drive with common-scale saturation.

Which optional stages are present (the route, VALLEY, grid repulsion, the path check, the rate
limit, the lag) is decided when the planner is built; the step reads no
parameter to decide it.
The stages share one :class:`~pfoa.context.StepContext` per planner: a stage that moves the
attraction's target writes ``ctx.target``, one that reacts to other robots reads ``ctx.peers``.

All state lives on the instance; two planners with different parameters share a process freely.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from pfoa.command import Command, Diagnostics, SteeringMode, stop_command
from pfoa.context import StepContext
from pfoa.equations import wrap_angle
from pfoa.forces import goal_fade
from pfoa.geometry import StaticMap
from pfoa.grid import CertaintyGrid
from pfoa.heading import ir_sweep
from pfoa.histogram import StepHistogram
from pfoa.modes import driving_force
from pfoa.params import PFOAParams
from pfoa.peers import Peer, PeerParams
from pfoa.pipeline import build_stages
from pfoa.robot import RobotParams
from pfoa.route import RouteLayer
from pfoa.stopping import goal_turn_speed
from pfoa.terms import ForceTerm
from pfoa.validation import validate_step

__all__ = ["Planner"]

FloatArray = npt.NDArray[np.float64]


def _no_histogram() -> FloatArray:
    raise RuntimeError("the step's histogram is read from its command's diagnostics")


class Planner:
    """PFOA with a grid certainty map and a minimum histogram: the paper's method
    (``PFOAParams()``), or the navigator with the route stage (``PFOAParams.navigator()``)."""

    def __init__(self, params: PFOAParams | None = None, *, world_map: StaticMap | None = None):
        # world_map is accepted for the registry's uniform signature and ignored: PFOA is local.
        del world_map
        self.params = params if params is not None else PFOAParams()
        self._s = build_stages(self.params)  # pfoa.pipeline: which stages, decided here
        self._ctx = StepContext()
        self._t = 0.0
        self._goal: tuple[float, float] | None = None
        self._held = False  # at the goal and holding station there (fleet awareness, _holds)
        # this step's h' (eqs. 11, 12), computed when first asked for; the last step's, held
        # weakly: while a command's diagnostics still hold it, the next step first copies the
        # grid cells it needs (StepHistogram.detach), before it changes the grid
        self._hist: StepHistogram | None = None
        self._last_hist: weakref.ref[StepHistogram] | None = None

    # --- PlannerProtocol ---------------------------------------------------------------
    @property
    def robot(self) -> RobotParams:
        return self.params.robot

    @property
    def peer_params(self) -> PeerParams | None:
        """The peer parameters when fleet awareness is on (the step then uses its peers)."""
        return self._s.peers.params if self._s.peers is not None else None

    @property
    def grid(self) -> CertaintyGrid:
        """The certainty grid (read it; the planner owns it)."""
        return self._s.grid

    @property
    def mode(self) -> SteeringMode:
        return self._s.modes.state.mode

    @property
    def time_s(self) -> float:
        """The planner's clock: the sum of the dt of every step since construction or reset."""
        return self._t

    @property
    def valley_side(self) -> int:
        """The committed valley scan sense: +1 counter-clockwise, −1 clockwise, 0 none."""
        return self._s.modes.state.valley_side

    @property
    def route(self) -> RouteLayer | None:
        """The route stage (None in the paper's method)."""
        return self._s.route

    @property
    def repulsion_terms(self) -> tuple[ForceTerm, ...]:
        """The repulsion terms, summed in this order (the rays first)."""
        return self._s.repulsions

    def reset(self) -> None:
        """Forget the grid, the steering mode and the progress memory."""
        s = self._s
        self._detach_last()
        s.grid.reset()
        s.modes.reset()
        for term in s.terms():
            term.reset()
        if s.route is not None:
            s.route.reset()
        if s.peers is not None:
            s.peers.reset()
        self._ctx = StepContext()
        self._t = 0.0
        self._goal = None
        self._held = False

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
        s = self._s
        ranges, pose_t, goal_t = validate_step(ranges_m, pose, goal, dt, s.n_ir)
        dt = float(dt)
        self._detach_last()  # before the grid changes
        ctx = self._sense(ranges, pose_t, goal_t, dt, peers)
        # forces (eqs. 7, 8, 9, 13, 14, 15)
        fax, fay = s.attraction.force(ctx)
        frx, fry = s.repulsions[0].force(ctx)
        for term in s.repulsions[1:]:
            gx, gy = term.force(ctx)
            frx, fry = frx + gx, fry + gy
        g = goal_fade(ctx.goal_dist_m, s.goal_fade_m)
        ctx.f_rep = (frx * g, fry * g)
        frx, fry = s.weighting.force(ctx)  # eq. 14's F'_rep
        cut = None  # the direction whose push back the pass-through removed
        if s.pass_through is not None:
            frx, fry, cut = _pass_through(frx, fry, ctx, *s.pass_through)
        damp_x, damp_y = s.damping.force(ctx)
        ftx, fty = fax - frx - damp_x, fay - fry - damp_y  # eq. 15
        f_total = math.hypot(ftx, fty)
        f_rep = math.hypot(frx, fry)
        dist = ctx.goal_dist_m
        if self._holds(dist):  # arrived (P12): at rest, or giving way to a peer
            return self._hold(dist, (frx, fry), f_rep, f_total)
        # FORCE ⇄ VALLEY; a local minimum: the forces balance (F_total ≈ 0) away from the goal
        balanced = f_total < s.balance_ratio * ctx.f_att_norm and dist > s.slowdown_radius_m
        sector = None
        if s.valley:
            blocked = s.path.blocked(ctx.x_m, ctx.y_m, ctx.goal_dx_m, ctx.goal_dy_m, dist)
            sector = s.modes.update(ctx, balanced=balanced, blocked=blocked)
        ang = s.steer.direction(sector, ctx.yaw_rad, fax, fay, dt)
        dx_, dy_ = driving_force(ang, ctx.f_att_norm, (frx, fry, damp_x, damp_y), (ftx, fty))
        # along the driving force (eq. 15), with the stopping cap or without (pfoa.stopping);
        # the cap assumes a still field: not while something moving is within d₀ (asked only
        # when the cap is on)
        still = (
            not s.translation.capped
            or s.peers is None
            or not s.peers.moving_within(ctx.x_m, ctx.y_m, ctx.t_s, s.d0_m)
        )
        top = None  # MotionParams.cruise: this step's top speed (pfoa.cruise)
        if s.cruise is not None:
            top = s.cruise.top_speed(dx_, dy_, ctx.yaw_rad, ctx.omega_radps, self._nearest())
        v = s.translation.velocity(ctx, dx_, dy_, g * ctx.rep_weight, cut, still, top)
        rate = s.goal_turn_rate_radps
        # on the final approach (the attraction at the goal itself): MotionParams.goal_turn_cap
        if rate is not None and ang is not None and ctx.target == ctx.goal:
            cap = goal_turn_speed(ang, ctx.goal_dx_m, ctx.goal_dy_m, rate)
            speed = math.hypot(v[0], v[1])
            if speed > cap:
                v = (v[0] * cap / speed, v[1] * cap / speed)
        vx, vy = s.lag.apply(v, ctx.v_prev, (frx, fry), dt)
        if s.peers is not None:  # the reciprocal velocity layer against the peers (pfoa.orca)
            vx, vy = s.peers.velocity(ctx, vx, vy, (frx, fry))
        diag = self._diagnostics(s.modes.state.mode, sector, f_rep, math.hypot(dx_, dy_))
        cmd = s.command.build(vx, vy, ctx.omega_radps, ctx.yaw_rad, diag)
        ctx.v_prev = (cmd.vx, cmd.vy)
        return cmd

    def _nearest(self) -> float:
        """The nearest thing sensed this step from the robot's surface: the IR readings (those
        on a peer left to the peer, whom the velocity layer holds to ``max_speed``) and the
        gap-filling term's nearest certain cell (the cruise's gate, :mod:`pfoa.cruise`)."""
        s, ctx = self._s, self._ctx
        near = float(ctx.ranges_m.min()) if ctx.ranges_m.size else math.inf
        if s.grid_gap is not None and s.grid_gap.near_m < near:
            near = s.grid_gap.near_m
        return near

    # --- arrival ---------------------------------------------------------------------------
    def _holds(self, dist: float) -> bool:
        """Whether this step is at the goal (ARRIVED): within the stop distance (P12); with
        fleet awareness and peers handed to the step, once there, until pushed out of the
        arrival tolerance (a robot that gave way stays at rest where it was left, so the stop
        distance is no edge to jitter on; farther out the forces bring it back).  Alone (no
        peers) the stop distance is the edge, as without fleet awareness."""
        s = self._s
        inside = dist <= s.stop_distance_m
        if s.peers is None or not self._ctx.peers:
            self._held = False
            return inside
        self._held = inside or (self._held and dist <= s.hold_release_m)
        return self._held

    def _hold(
        self, dist: float, f_rep_xy: tuple[float, float], f_rep: float, f_total: float
    ) -> Command:
        """At the goal: at rest — unless, with peers handed to the step, the reciprocal
        velocity layer moves the robot aside (a preferred velocity of zero: the layer's share
        of the avoidance, against the peers and the moving IR obstacles it tracks), without
        turning."""
        s, ctx = self._s, self._ctx
        s.modes.new_episode(ctx.t_s, dist)
        diag = self._diagnostics(SteeringMode.ARRIVED, None, f_rep, f_total)
        if s.peers is not None and ctx.peers:
            vx, vy = s.peers.velocity(ctx, 0.0, 0.0, f_rep_xy)
            if vx != 0.0 or vy != 0.0:
                cmd = s.command.build(vx, vy, 0.0, ctx.yaw_rad, diag)
                ctx.v_prev = (cmd.vx, cmd.vy)
                return cmd
        ctx.v_prev = (0.0, 0.0)
        return stop_command(diag)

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
        s, ctx = self._s, self._ctx
        x, y, yaw = pose
        self._t += dt
        t = self._t
        u = s.ir_body * complex(math.cos(yaw), math.sin(yaw))  # field-frame ray directions
        seen = ranges  # the readings the force terms repel from (a peer's: the velocity layer's)
        xy = u.view(np.float64).tolist()  # x0, y0, x1, y1, …
        ray_x, ray_y = xy[0::2], xy[1::2]
        if s.peers is not None and s.peers.begin(peers, t):
            # the readings and directions as Python floats once, for both (the same values)
            rl = ranges.tolist()
            explained = s.peers.explained_rays(rl, x, y, ray_x, ray_y)
            s.peers.fix(rl, x, y, ray_x, ray_y)  # the layer's discs from the rays
            if explained is not None and not np.count_nonzero(explained):
                explained = None  # no ray ends on a peer: the grid and the tracker as without
            s.mapper.update(ranges, x, y, u, dt, t, explained)
            s.peers.forget(s.grid)
            if explained is not None:
                seen = np.where(explained, math.inf, ranges)
        else:
            explained = None
            s.mapper.update(ranges, x, y, u, dt, t)
        if s.peers is not None:  # what moves among the other hits (pfoa.movers)
            s.peers.track(t, ranges, x, y, u, explained)
        # the attraction's target: the goal, or the route's look-ahead point
        target = goal if s.route is None else s.route.target(s.grid, (x, y), goal, t)
        head = target if s.head_to_target else goal
        sweep, sweep_rate = ir_sweep(t, *s.sweep)
        hs = s.heading.update((x, y, yaw), head, sweep, sweep_rate)  # eqs. 1-6
        gdx, gdy = (hs.dx, hs.dy) if head is goal else (goal[0] - x, goal[1] - y)
        dist = math.hypot(gdx, gdy)
        if goal != self._goal:  # a new goal: progress and valley memory start afresh
            self._goal = goal
            self._held = False
            s.modes.new_episode(t, dist)
        # eqs. 11, 12: computed when first asked for (the steering in VALLEY, a reader of the
        # diagnostics)
        ctx.histogram = self._hist = s.histogram.for_step(s.grid, yaw)
        ctx.t_s, ctx.dt_s, ctx.x_m, ctx.y_m, ctx.yaw_rad = t, dt, x, y, yaw
        ctx.goal, ctx.target = goal, target
        ctx.goal_dx_m, ctx.goal_dy_m, ctx.goal_dist_m = gdx, gdy, dist
        ctx.e_theta_rad, ctx.omega_radps = hs.e_theta_rad, hs.omega_radps
        # the heading target's body bearing: e_θ is the error to the swept target (H5), less the
        # sweep
        ctx.goal_bearing_rad = wrap_angle(hs.e_theta_rad - sweep)
        ctx.ranges_m = seen
        ctx.ray_x, ctx.ray_y = ray_x, ray_y
        ctx.peers = peers if type(peers) is tuple else tuple(peers)
        return ctx

    def _detach_last(self) -> None:
        """Let the last command's histogram, if someone still holds it, keep its step's cells."""
        last = self._last_hist() if self._last_hist is not None else None
        if last is not None:
            last.detach()
        self._last_hist = None

    def _diagnostics(
        self, mode: SteeringMode, sector: int | None, f_rep: float, f_total: float
    ) -> Diagnostics:
        ctx, hist = self._ctx, self._hist
        assert hist is not None
        self._last_hist = weakref.ref(hist)
        self._hist = None  # the command's diagnostics hold it now (and the weak reference)
        ctx.histogram = _no_histogram
        # positional (cheaper than keywords): cv_self, cv_risk, heading_error_rad, f_att,
        # f_rep, f_total, mode, sector, histogram_source
        return Diagnostics(
            ctx.cv_self,
            ctx.cv_risk,
            ctx.e_theta_rad,
            ctx.f_att_norm,
            f_rep,
            f_total,
            mode,
            sector,
            hist,
        )


def _pass_through(
    frx: float, fry: float, ctx: StepContext, radius_m: float, corridor_m: float, reach_m: float
) -> tuple[float, float, tuple[float, float] | None]:
    """F'_rep less its part that pushes back along the route, unless a ray sees something on
    the way; with t̂ when that part was removed (else None).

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
        return frx, fry, None
    tx, ty = tx / d, ty / d
    along = frx * tx + fry * ty
    if along <= 0.0:
        return frx, fry, None
    for r, ux, uy in zip(ctx.ranges_m.tolist(), ctx.ray_x, ctx.ray_y, strict=True):
        if r < reach_m:
            hx, hy = (radius_m + r) * ux, (radius_m + r) * uy
            ahead = hx * tx + hy * ty
            if 0.0 < ahead < reach_m and abs(hx * ty - hy * tx) < corridor_m:
                return frx, fry, None
    return frx - along * tx, fry - along * ty, (tx, ty)
