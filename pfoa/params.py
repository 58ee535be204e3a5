"""PFOA parameters: paper defaults (cited by equation) and the project's documented additions.

Everything is a frozen dataclass field with its unit in the name; derived values are properties.
:meth:`PFOAParams.paper_mode` returns the paper-faithful variant (the grid never forgets).
See ``docs/paper-notes.md`` for every interpretation.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from pfoa.robot import RobotParams

__all__ = ["PFOAParams"]


@dataclass(frozen=True, slots=True)
class PFOAParams:
    """Parameters of :class:`pfoa.planner.Planner`."""

    robot: RobotParams = field(default_factory=RobotParams)

    # --- forces (eqs. 7, 8, 9, 14) -------------------------------------------------------
    k_att: float = 1.0  # eq. 7, section 3: k_att = 1.0
    k_rep: float = 0.08  # eq. 8: k_rep = 0.08
    d0_m: float = 1.5  # eq. 8: influence distance d₀ = 1.5 m
    epsilon: float = 0.01  # eq. 9: ε = 0.01
    rep_boost_max: float = 0.7  # eq. 14: F_rep grows by up to 70 % with CV_risk (section 3)
    # ... once CV_risk exceeds this (section 3: "when CV_risk > 0.8, F_rep increases by up to
    # 70 %"): no boost below it, +70 % at CV_risk = 1.  0: grows from CV_risk = 0 (the earlier
    # reading).  docs/paper-notes.md P5.
    rep_boost_onset: float = 0.8
    # addition: ‖F_att‖ ≤ k_att·att_saturation_m (None: eq. 7 unbounded).  Without it eq. 7's
    # 13.65 m attraction overwhelms eq. 8 far from the goal and the robot brushes walls.
    att_saturation_m: float | None = 1.0
    # addition: repulsion fades as (ρ/goal_fade_m)² within goal_fade_m of the goal, so a goal
    # near a wall (the arenas' (9.5, 9.8) sits 0.5 m from one) stays reachable.  0: off.
    goal_fade_m: float = 0.8
    # addition: the grid fills the 40° gaps between the IR rays — the nearest certain cell
    # (CV ≥ occupied_cv) within grid_rep_reach_m of the robot's surface repels like one more
    # eq. 8 reading when the ray nearest its bearing reads farther than it (paper-notes P9).
    # False: IR rays only.
    grid_repulsion: bool = True
    grid_rep_reach_m: float = 0.6
    grid_rep_max_age_s: float = 2.0  # ... among cells hit within this long (inf: any)
    # ... keeping last step's cell unless another is nearer by more than this (one cell: the
    # grid cannot tell closer apart); without it two gap corners take turns every step
    grid_rep_hysteresis_m: float = 0.1
    # ... unless > 0 (then the hysteresis is unused): the cells within this of the nearest one
    # share the term, weighted by how much nearer they are — a soft nearest cell, so two gap
    # corners push equally and neither takes over abruptly (paper-notes P10)
    grid_rep_blend_m: float = 0.1
    occupied_cv: float = 0.1
    ray_gap_deg: float = 8.0  # unused (an earlier gap test); kept so existing overrides load
    damp: float = 0.03  # section 3: viscous damping, F_total −= damp·v_prev (N·s/m, tiny)

    # --- heading control (eqs. 3-6) ------------------------------------------------------
    k_omega: float = 0.8  # eq. 5: k_ω = 0.8
    max_omega_radps: float = 1.5  # rate saturation of eq. 5's ω
    # addition: the heading target of eq. 3 sweeps ± this about the goal bearing (a triangle
    # wave, rate fed forward), so the 40° gaps between the IR rays are looked into: a wall end
    # that falls between two rays is otherwise never seen (paper-notes H5).  0: no sweep.
    ir_sweep_amplitude_deg: float = 0.0
    ir_sweep_period_s: float = 4.0

    # --- translation ---------------------------------------------------------------------
    max_speed_mps: float = 0.6  # Table 2's ≈0.55 m/s
    slowdown_radius_m: float = 0.5  # speed ∝ distance to goal inside this radius
    arrival_tolerance_m: float = 0.15  # the referee's arrival rule (docs/referee.md)
    # addition: stop this much inside arrival_tolerance_m.  With an estimated pose (σ ≈ 0.02 m
    # after P11) the robot otherwise parks where its estimate is inside the tolerance and the
    # truth is not, and waits there; 0 in paper mode (true pose).  docs/paper-notes.md P12.
    arrival_pose_margin_m: float = 0.05
    # addition: first-order lag (time constant) on the commanded velocity; 0: none
    velocity_smoothing_s: float = 0.3
    # ... whose backing-off exception (P8) holds only while the repulsion is one-sided:
    # ‖Σ F_i‖ ≥ this × Σ ‖F_i‖ over the eq. 8 terms and the grid term.  Between two opposing
    # walls the net is a small difference of large noisy terms and its direction flips with
    # each reading; there the lag applies (paper-notes P13: 0.5 halves the noisy sharp turns but
    # is off, it failed the two-robot corridor swap).  0: always (the earlier rule).
    backoff_one_sided_ratio: float = 0.0
    # addition: the planner's position is the given pose blended with the dead reckoning of its
    # own velocity command (a complementary filter, time constant below; 0: the given pose), at
    # most pose_blend_max_offset_m from the given pose.  The Kalman pose lags sideways reversals
    # by up to 0.2 m, which moves the grid's wall cells toward the robot (paper-notes P11).
    # Off by default: 1 s ends the noisy corridor's zigzag but slows the soccer scenes, where
    # robots meet face to face (soccer-movers: the last arrival 30-39 s → 45-51 s).
    pose_blend_tau_s: float = 0.0
    pose_blend_max_offset_m: float = 0.15

    # --- certainty grid (eq. 10) ---------------------------------------------------------
    cv_max: float = 1.0  # eq. 10: CV_max = 1.0; also the cap of a cell's certainty
    cell_size_m: float = 0.1  # section 2: 0.1 m × 0.1 m cells
    grid_window_m: float = 6.4  # rolling (toroidal) window around the robot
    ray_clearing: bool = True  # addition: cells a ray passes through lose certainty
    clear_factor: float = 0.6  # ... multiplied by this each time a ray passes them
    time_decay: bool = True  # addition: every cell decays with time constant decay_tau_s
    decay_tau_s: float = 10.0

    # --- polar histogram (eqs. 11, 12) ---------------------------------------------------
    sector_width_deg: float = 5.0  # not in the paper; Fig. 9 reads in ~5° steps
    smoothing_m: int = 2  # eq. 12: M = 2
    smoothing_sigma_sectors: float = 1.0  # eq. 12's Gaussian ωⱼ: σ = M/2 sectors
    # cells up to this distance from the robot centre enter the histogram (None: R + d_max).
    # 3 m > R + d_max = 2.2 m: the grid's memory of what was seen from elsewhere counts too,
    # so the bottom of a 2.5 m deep U still blocks the goal direction from its mouth.
    histogram_radius_m: float | None = 3.0

    # --- minimum-histogram steering ------------------------------------------------------
    cv_risk_threshold: float = 0.8  # section 3: valley search when CV_risk > 0.8
    cv_risk_hysteresis: float = 0.15  # leave only once CV_risk < threshold − this
    valley_threshold: float = 0.25  # a smoothed sector with h' ≤ this is free
    valley_half_width_sectors: int = 3  # a valley direction needs ±this many free sectors
    goal_clear_half_width_sectors: int = 4  # goal direction clear = ±this many free sectors
    # VFH's valley rule: the valley direction keeps ≥ this many sectors (40°: one IR ray spacing)
    # from both edges of its opening (h' ≤ valley_threshold), as near the goal as that allows; a
    # narrower opening is crossed through its centre.  ≤ valley_half_width_sectors: off (the
    # free sector nearest the goal, 15° from the edge).  docs/paper-notes.md V11.
    valley_margin_sectors: int = 8
    stall_window_s: float = 2.5  # local minimum: no progress over this long ...
    stall_progress_m: float = 0.15  # ... of at least this much (distance to goal)
    # local minimum of the field: ‖F_total‖ < balance_ratio·‖F_att‖ (forces balance) for
    # balance_window_s, farther than slowdown_radius_m from the goal → VALLEY (0: off)
    balance_ratio: float = 0.2
    balance_window_s: float = 0.5
    # the straight path to the goal is blocked: a certain cell (CV ≥ occupied_cv) lies within
    # R + path_clearance_m of the line to the goal, less than block_lookahead_m ahead (eq. 8's
    # d₀: what the repulsion will react to) → VALLEY, which is not left while it is (0: off)
    block_lookahead_m: float = 1.5
    path_clearance_m: float = 0.1
    # the steering direction (goal bearing in FORCE, valley sector in VALLEY) that the
    # attraction points along turns at most this fast; repulsion is not delayed (0: no limit)
    steer_rate_radps: float = 1.0
    valley_min_time_s: float = 1.5  # dwell in VALLEY at least this long (no chatter)
    valley_exit_steps: int = 4  # goal direction clear for this many steps to leave VALLEY
    valley_leave_closer: bool = True  # ... and only once closer to the goal than at entry
    valley_stuck_window_s: float = 3.0  # in VALLEY, no move of valley_stuck_radius_m in this
    valley_stuck_radius_m: float = 0.25  # long → flip the committed scan side
    # in VALLEY, no new closest approach to the goal (by stall_progress_m) for this long: a loop
    # round a dead end on the committed side → flip it (0: off)
    valley_loop_window_s: float = 20.0

    def __post_init__(self) -> None:
        positive = (
            "k_att",
            "d0_m",
            "epsilon",
            "k_omega",
            "max_omega_radps",
            "max_speed_mps",
            "slowdown_radius_m",
            "arrival_tolerance_m",
            "cv_max",
            "cell_size_m",
            "grid_window_m",
            "decay_tau_s",
            "sector_width_deg",
            "smoothing_sigma_sectors",
            "stall_window_s",
            "ir_sweep_period_s",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"PFOAParams.{name} must be finite and > 0, got {value!r}")
        non_negative = (
            "k_rep",
            "rep_boost_max",
            "goal_fade_m",
            "damp",
            "velocity_smoothing_s",
            "pose_blend_tau_s",
            "pose_blend_max_offset_m",
            "arrival_pose_margin_m",
            "cv_risk_hysteresis",
            "valley_threshold",
            "stall_progress_m",
            "valley_min_time_s",
            "balance_ratio",
            "balance_window_s",
            "block_lookahead_m",
            "path_clearance_m",
            "steer_rate_radps",
            "grid_rep_hysteresis_m",
            "grid_rep_blend_m",
            "valley_loop_window_s",
            "ir_sweep_amplitude_deg",
        )
        for name in non_negative:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f"PFOAParams.{name} must be finite and >= 0, got {value!r}")
        if self.att_saturation_m is not None and not (
            math.isfinite(self.att_saturation_m) and self.att_saturation_m > 0.0
        ):
            raise ValueError("PFOAParams.att_saturation_m must be None or finite and > 0")
        if self.arrival_pose_margin_m >= self.arrival_tolerance_m:
            raise ValueError("PFOAParams.arrival_pose_margin_m must be < arrival_tolerance_m")
        if not 0.0 <= self.backoff_one_sided_ratio <= 1.0:
            raise ValueError("PFOAParams.backoff_one_sided_ratio must be within [0, 1]")
        if not 0.0 <= self.rep_boost_onset < 1.0:
            raise ValueError("PFOAParams.rep_boost_onset must be within [0, 1)")
        if self.histogram_reach_m < self.block_lookahead_m + self.robot.radius_m:
            raise ValueError("PFOAParams.block_lookahead_m must lie within the histogram radius")
        if not 0.0 <= self.clear_factor <= 1.0:
            raise ValueError("PFOAParams.clear_factor must be within [0, 1]")
        if self.valley_margin_sectors < 0:
            raise ValueError("PFOAParams.valley_margin_sectors must be >= 0")
        if self.smoothing_m < 0:
            raise ValueError("PFOAParams.smoothing_m must be >= 0")
        n = 360.0 / self.sector_width_deg
        if abs(n - round(n)) > 1e-9:
            raise ValueError("PFOAParams.sector_width_deg must divide 360°")
        if 2 * self.smoothing_m + 1 > self.n_sectors:
            raise ValueError("PFOAParams.smoothing_m is too wide for the sector count")
        if self.grid_window_cells < 8:
            raise ValueError("PFOAParams.grid_window_m must span at least 8 cells")
        if self.histogram_reach_m * 2.0 > self.grid_window_m:
            raise ValueError("PFOAParams.grid_window_m must cover twice the histogram radius")

    # --- derived values ------------------------------------------------------------------
    @property
    def d_min_m(self) -> float:
        """Eq. 10's d_min (the IR sensor's minimum range)."""
        return self.robot.ir_min_range_m

    @property
    def d_max_m(self) -> float:
        """Eq. 10's d_max (the IR sensor's maximum range)."""
        return self.robot.ir_max_range_m

    @property
    def n_sectors(self) -> int:
        return round(360.0 / self.sector_width_deg)

    @property
    def sector_width_rad(self) -> float:
        return math.radians(self.sector_width_deg)

    @property
    def grid_window_cells(self) -> int:
        return round(self.grid_window_m / self.cell_size_m)

    @property
    def histogram_reach_m(self) -> float:
        """Cells within this distance of the robot centre enter eq. 11 (default R + d_max)."""
        if self.histogram_radius_m is not None:
            return self.histogram_radius_m
        return self.robot.radius_m + self.robot.ir_max_range_m

    @property
    def forgetting(self) -> bool:
        """Whether the grid forgets (ray clearing, time decay or an age limit on grid repulsion)."""
        return self.ray_clearing or self.time_decay or self.grid_rep_max_age_s < math.inf

    # --- variants ------------------------------------------------------------------------
    @classmethod
    def paper_mode(cls, **overrides: Any) -> PFOAParams:
        """The paper-faithful variant: the certainty grid only accumulates (no clearing, no decay,
        and the gap-filling repulsion uses cells of any age), and the pose is taken as given
        (paper scenes give the true pose: no dead-reckoning blend, P11, no arrival margin, P12).

        The documented additions that the paper's own arenas need (attraction saturation, the
        goal fade) stay; pass ``att_saturation_m=None, goal_fade_m=0.0`` for the literal eqs.
        """
        base: dict[str, Any] = {
            "ray_clearing": False,
            "time_decay": False,
            "grid_rep_max_age_s": math.inf,
            "pose_blend_tau_s": 0.0,
            "arrival_pose_margin_m": 0.0,
        }
        base.update(overrides)
        return cls(**base)

    def replace(self, **changes: Any) -> PFOAParams:
        return dataclasses.replace(self, **changes)
