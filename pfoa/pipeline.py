"""The stages of one :class:`~pfoa.planner.Planner`, built from its parameters.

Which optional stages are present — the route (the navigator), the VALLEY mode, the gap-filling
grid repulsion, the straight-path check, the rate limit on the steering direction, the velocity
lag — is decided here, once;
the planner's step runs whatever it is given, with no switch on parameters.  A new stage is a new
field here and a line in the step (a repulsion term: one more entry of ``repulsions``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pfoa.cruise import CruiseLaw
from pfoa.forces import CommandBuilder, NoLag, VelocityLag, velocity_lag
from pfoa.grid import CertaintyGrid
from pfoa.heading import HeadingController
from pfoa.histogram import PolarHistogram
from pfoa.kinematics import KiwiDrive
from pfoa.mapping import GridMapper
from pfoa.modes import DirectSteering, ModeMachine, RateLimitedSteering
from pfoa.params import PFOAParams
from pfoa.path_check import NoPathCheck, PathCheck, make_path_check
from pfoa.peer_stage import PeerStage
from pfoa.route import RouteLayer
from pfoa.stopping import TranslationLaw
from pfoa.terms import ForceTerm
from pfoa.terms.attraction import Attraction, RouteAttraction
from pfoa.terms.damping import Damping
from pfoa.terms.grid_gap import GridGapRepulsion
from pfoa.terms.ray_repulsion import RayRepulsion
from pfoa.terms.risk_weighting import RiskWeighting

__all__ = ["Stages", "build_stages"]

ComplexArray = npt.NDArray[np.complex128]


@dataclass(slots=True)
class Stages:
    """Everything a planner step runs, in pipeline order, and the constants it reads."""

    heading: HeadingController  # eqs. 1-6
    sweep: tuple[float, float]  # the IR sweep's amplitude (rad) and period (s), H5
    ir_body: ComplexArray  # body-frame ray directions as complex numbers
    grid: CertaintyGrid
    mapper: GridMapper  # eq. 10 and forgetting
    histogram: PolarHistogram  # eqs. 11, 12
    # the route stage (the navigator; None in the paper's method): the attraction's target
    route: RouteLayer | None
    head_to_target: bool  # the heading control turns the body toward the route's target
    # the pass-through's (R, the way's half width, how far ahead), None: no pass-through
    pass_through: tuple[float, float, float] | None
    attraction: Attraction  # eq. 7 (with the route: its magnitude toward the goal, eq. 7)
    repulsions: tuple[ForceTerm, ...]  # eq. 8 terms, summed in this order (rays first)
    weighting: RiskWeighting  # eqs. 9, 13, 14
    damping: Damping
    modes: ModeMachine  # FORCE ⇄ VALLEY
    valley: bool  # the FORCE ⇄ VALLEY machine runs (the paper's); False: FORCE only
    path: PathCheck | NoPathCheck
    steer: DirectSteering | RateLimitedSteering
    translation: TranslationLaw  # velocity from the driving force (eq. 15), stopping cap or not
    goal_turn_rate_radps: float | None  # MotionParams.goal_turn_cap: the steering's rate; None: off
    # MotionParams.cruise: the top speed in the direction of travel where clear; None: off
    cruise: CruiseLaw | None
    # the gap-filling grid term, whose nearest cell the cruise reads (None: no such term)
    grid_gap: GridGapRepulsion | None
    lag: VelocityLag | NoLag
    command: CommandBuilder
    n_ir: int
    goal_fade_m: float
    d0_m: float  # eq. 8's influence distance
    stop_distance_m: float
    hold_release_m: float  # MotionParams.hold_release_m
    balance_ratio: float
    slowdown_radius_m: float
    max_speed_mps: float
    full_speed_force: float
    # fleet awareness (pfoa.peer_stage): peers kept out of the grid, ORCA velocities; None: off
    peers: PeerStage | None

    def terms(self) -> tuple[ForceTerm, ...]:
        """Every force term, for ``reset``."""
        return (self.attraction, *self.repulsions, self.weighting, self.damping)


def build_stages(p: PFOAParams) -> Stages:
    """The stages for ``p``: optional ones present or absent by its parameters."""
    f, m, st = p.forces, p.motion, p.steering
    grid = CertaintyGrid(p.grid.cell_size_m, p.grid.window_cells, p.grid.cv_max)
    hist = _histogram(p)
    modes = ModeMachine(st, p.histogram.n_sectors)
    route = RouteLayer(p.route, robot_radius_m=p.robot.radius_m) if p.route.enabled else None
    inflation_m = p.robot.radius_m + p.route.margin_m
    stages = Stages(
        heading=HeadingController(m.k_omega, m.max_omega_radps),
        sweep=(math.radians(m.ir_sweep_amplitude_deg), m.ir_sweep_period_s),
        ir_body=np.exp(1j * np.asarray(p.robot.ir_angles_rad)),
        grid=grid,
        mapper=GridMapper(p, grid),
        histogram=hist,
        route=route,
        head_to_target=route is not None and p.route.head_to_target,
        pass_through=(
            (p.robot.radius_m, inflation_m, f.d0_m)
            if route is not None and p.route.pass_through
            else None
        ),
        attraction=(
            RouteAttraction(f.k_att, f.att_saturation_m)
            if route is not None
            else Attraction(f.k_att, f.att_saturation_m)
        ),
        repulsions=_repulsions(p, grid, hist),
        weighting=RiskWeighting(f.epsilon, f.rep_boost_max_ratio, f.rep_boost_onset_cv_risk),
        damping=Damping(f.damp_ns_per_m),
        modes=modes,
        valley=st.valley,
        path=make_path_check(p, grid, hist),
        steer=_steering(p, modes),
        translation=_translation_law(p),
        goal_turn_rate_radps=(
            st.steer_rate_radps if m.goal_turn_cap and st.steer_rate_radps > 0.0 else None
        ),
        cruise=(
            CruiseLaw(p.robot, m.max_speed_mps, m.cruise_clear_m, m.cruise_full_m)
            if m.cruise
            else None
        ),
        grid_gap=None,
        lag=velocity_lag(m.velocity_smoothing_s),
        command=CommandBuilder(KiwiDrive(p.robot)),
        n_ir=p.robot.n_ir,
        goal_fade_m=f.goal_fade_m,
        d0_m=f.d0_m,
        stop_distance_m=m.stop_distance_m,
        hold_release_m=m.hold_release_m,
        balance_ratio=st.balance_ratio,
        slowdown_radius_m=m.slowdown_radius_m,
        max_speed_mps=m.max_speed_mps,
        full_speed_force=f.k_att * m.slowdown_radius_m,
        peers=_peer_stage(p, grid),
    )
    gaps = [t for t in stages.repulsions if isinstance(t, GridGapRepulsion)]
    stages.grid_gap = gaps[0] if gaps else None
    return stages


def _histogram(p: PFOAParams) -> PolarHistogram:
    h = p.histogram
    return PolarHistogram(
        p.grid.cell_size_m,
        p.histogram_reach_m,
        h.n_sectors,
        h.smoothing_sectors,
        h.smoothing_sigma_sectors,
        min_radius_m=0.5 * p.robot.radius_m,
    )


def _repulsions(p: PFOAParams, grid: CertaintyGrid, hist: PolarHistogram) -> tuple[ForceTerm, ...]:
    """Eq. 8's terms, the rays first; the gap-filling grid repulsion when switched on."""
    f = p.forces
    repulsions: list[ForceTerm] = [RayRepulsion(f.k_rep, f.d0_m, p.d_min_m)]
    if f.grid_repulsion:
        repulsions.append(GridGapRepulsion(p, grid, hist))
    return tuple(repulsions)


def _steering(p: PFOAParams, modes: ModeMachine) -> DirectSteering | RateLimitedSteering:
    st, h = p.steering, p.histogram
    if st.steer_rate_radps > 0.0:
        return RateLimitedSteering(h.sector_width_rad, st.steer_rate_radps, modes)
    return DirectSteering(h.sector_width_rad)


def _translation_law(p: PFOAParams) -> TranslationLaw:
    """Eq. 15's velocity from the driving force, with the stopping cap and the goal braking
    when switched on."""
    f, m = p.forces, p.motion
    return TranslationLaw(
        f.k_rep,
        f.d0_m,
        p.d_min_m,
        m.max_speed_mps,
        f.k_att * m.slowdown_radius_m,
        p.robot.max_rim_accel_mps2,
        capped=m.stopping_cap,
        goal=(m.stop_distance_m, m.goal_decel_mps2) if m.goal_braking else None,
    )


def _peer_stage(p: PFOAParams, grid: CertaintyGrid) -> PeerStage | None:
    """Fleet awareness (peers kept out of the grid, ORCA velocities); None when off."""
    if not p.peers.enabled:
        return None
    return PeerStage(
        p.peers,
        p.robot.radius_m,
        p.motion.max_speed_mps,
        grid,
        p.grid.occupied_cv,
        p.robot.ir_max_range_m,
        # the stage's lag: only for a planner without its own (the navigator)
        p.peers.smoothing_s if p.motion.velocity_smoothing_s == 0.0 else 0.0,
        p.robot.ir_min_range_m,
    )
