"""PFOA parameters in groups: paper defaults (cited by equation) and the documented additions.

:class:`PFOAParams` holds one frozen dataclass per part of the planner — :class:`ForceParams`,
:class:`GridParams`, :class:`HistogramParams`, :class:`SteeringParams`, :class:`MotionParams` —
and the robot (:class:`~pfoa.robot.RobotParams`).  Every field carries its unit in its name and
its own check in its metadata (:func:`param`); a group validates its fields from that metadata,
:class:`PFOAParams` the constraints between groups.  Derived values are properties.

Overrides are written with dotted keys, ``forces.d0_m`` or ``histogram.smoothing_sectors``
(:func:`with_overrides`, :meth:`PFOAParams.paper_mode`); an unknown key is a ``ValueError`` that
names the key and the keys its group has.  :meth:`PFOAParams.paper_mode` returns the
paper-faithful variant (the grid never forgets).  See ``docs/paper-notes.md`` for every
interpretation.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

from pfoa.fields import ParamGroup, param
from pfoa.peers import PeerParams
from pfoa.robot import RobotParams
from pfoa.route import RouteParams

__all__ = [
    "ForceParams",
    "GridParams",
    "HistogramParams",
    "MotionParams",
    "PFOAParams",
    "RouteParams",
    "SteeringParams",
    "flat_keys",
    "param",
    "with_overrides",
]

T = TypeVar("T")

# --- the groups -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ForceParams(ParamGroup):
    """The force field: eqs. 7, 8, 9, 14, damping, and the grid's gap-filling repulsion."""

    k_att: float = param(1.0, "positive")  # eq. 7, section 3: k_att = 1.0
    k_rep: float = param(0.08, "non_negative")  # eq. 8: k_rep = 0.08
    d0_m: float = param(1.5, "positive")  # eq. 8: influence distance d₀ = 1.5 m
    epsilon: float = param(0.01, "positive")  # eq. 9: ε = 0.01
    # eq. 14: F_rep grows by up to 70 % with CV_risk (section 3) ...
    rep_boost_max_ratio: float = param(0.7, "non_negative")
    # ... once CV_risk exceeds this (section 3: "when CV_risk > 0.8, F_rep increases by up to
    # 70 %"): no boost below it, +70 % at CV_risk = 1.  0: grows from CV_risk = 0.
    # docs/paper-notes.md P5.
    rep_boost_onset_cv_risk: float = param(0.8, "onset")
    # addition: ‖F_att‖ ≤ k_att·att_saturation_m (None: eq. 7 unbounded).  Without it eq. 7's
    # attraction far from the goal overwhelms eq. 8 and the robot brushes walls (P3).
    att_saturation_m: float | None = param(1.0, "positive_or_none")
    # addition: repulsion fades as (ρ/goal_fade_m)² within goal_fade_m of the goal, so a goal
    # near a wall stays reachable (P4).  0: off.
    goal_fade_m: float = param(0.8, "non_negative")
    # section 3: viscous damping, F_total −= damp·v_prev (N·s/m, tiny)
    damp_ns_per_m: float = param(0.03, "non_negative")
    # addition: the grid fills the 40° gaps between the IR rays — the nearest certain cells
    # (CV ≥ grid.occupied_cv) within grid_rep_reach_m of the robot's surface repel like one
    # more eq. 8 reading when the ray nearest their bearing reads farther (paper-notes P9).
    # False: IR rays only.
    grid_repulsion: bool = param(True, "switch")
    grid_rep_reach_m: float = param(0.6, "non_negative")
    grid_rep_max_age_s: float = param(2.0, "positive_or_inf")  # ... among cells hit this recently
    # ... the cells within this of the nearest one share the term, weighted by how much nearer
    # they are — a soft nearest cell, so two gap corners push equally (paper-notes P10)
    grid_rep_blend_m: float = param(0.1, "positive")


@dataclass(frozen=True, slots=True)
class GridParams(ParamGroup):
    """The certainty grid (eq. 10) and its forgetting."""

    cv_max: float = param(1.0, "positive")  # eq. 10: CV_max = 1.0; also the cap of a cell
    cell_size_m: float = param(0.1, "positive")  # section 2: 0.1 m × 0.1 m cells
    window_m: float = param(6.4, "positive")  # rolling (toroidal) window around the robot
    ray_clearing: bool = param(True, "switch")  # addition: cells a ray passes lose certainty
    clear_factor: float = param(0.6, "fraction")  # ... multiplied by this per pass
    time_decay: bool = param(True, "switch")  # addition: every cell decays with decay_tau_s
    decay_tau_s: float = param(10.0, "positive")
    occupied_cv: float = param(0.1, "any")  # a cell with CV ≥ this is an obstacle (P9, V9)

    @property
    def window_cells(self) -> int:
        return round(self.window_m / self.cell_size_m)

    def _validate(self) -> None:
        if self.window_cells < 8:
            raise ValueError("GridParams.window_m must span at least 8 cells")


@dataclass(frozen=True, slots=True)
class HistogramParams(ParamGroup):
    """The polar histogram (eqs. 11, 12)."""

    sector_width_deg: float = param(5.0, "positive")  # not in the paper; Fig. 9's ~5° steps
    smoothing_sectors: int = param(2, "count")  # eq. 12: M = 2 sectors either side
    smoothing_sigma_sectors: float = param(1.0, "positive")  # eq. 12's Gaussian ωⱼ: σ = M/2
    # cells up to this distance from the robot centre enter the histogram (None: R + d_max).
    # 3 m > R + d_max = 2.2 m: the grid's memory of what was seen from elsewhere counts too,
    # so the bottom of a 2.5 m deep U still blocks the goal direction from its mouth.
    radius_m: float | None = param(3.0, "positive_or_none")

    @property
    def n_sectors(self) -> int:
        return round(360.0 / self.sector_width_deg)

    @property
    def sector_width_rad(self) -> float:
        return math.radians(self.sector_width_deg)

    def _validate(self) -> None:
        n = 360.0 / self.sector_width_deg
        if abs(n - round(n)) > 1e-9:
            raise ValueError("HistogramParams.sector_width_deg must divide 360°")
        if 2 * self.smoothing_sectors + 1 > self.n_sectors:
            raise ValueError("HistogramParams.smoothing_sectors is too wide for the sector count")


@dataclass(frozen=True, slots=True)
class SteeringParams(ParamGroup):
    """Minimum-histogram steering: the FORCE ⇄ VALLEY machine and the steering direction."""

    # the VALLEY mode is present (the paper's minimum-histogram steering); False: FORCE only —
    # the navigator, whose route (``route.enabled``) already goes round what VALLEY would
    valley: bool = param(True, "switch")
    cv_risk_threshold: float = param(0.8, "any")  # section 3: valley search when CV_risk > 0.8
    cv_risk_hysteresis: float = param(0.15, "non_negative")  # leave once < threshold − this
    valley_threshold_cv: float = param(0.25, "non_negative")  # a sector with h' ≤ this is free
    valley_half_width_sectors: int = param(3, "count")  # a valley needs ±this many free sectors
    goal_clear_half_width_sectors: int = param(4, "count")  # goal clear: ±this many free
    # VFH's valley rule: the valley direction keeps ≥ this many sectors (40°: one IR ray spacing)
    # from both edges of its opening, as near the goal as that allows; a narrower opening is
    # crossed through its centre.  ≤ valley_half_width_sectors: off.  docs/paper-notes.md V11.
    valley_margin_sectors: int = param(8, "count")
    stall_window_s: float = param(2.5, "positive")  # local minimum: no progress this long ...
    stall_progress_m: float = param(0.15, "non_negative")  # ... of at least this much
    # local minimum of the field: ‖F_total‖ < balance_ratio·‖F_att‖ (forces balance) for
    # balance_window_s, farther than motion.slowdown_radius_m from the goal → VALLEY (0: off)
    balance_ratio: float = param(0.2, "non_negative")
    balance_window_s: float = param(0.5, "non_negative")
    # the straight path to the goal is blocked: a certain cell lies within R + path_clearance_m
    # of the line to the goal, less than block_lookahead_m ahead (eq. 8's d₀: what the
    # repulsion will react to) → VALLEY, which is not left while it is (0: off)
    block_lookahead_m: float = param(1.5, "non_negative")
    path_clearance_m: float = param(0.1, "non_negative")
    # the steering direction (goal bearing in FORCE, valley sector in VALLEY) that the
    # attraction points along turns at most this fast; repulsion is not delayed (0: no limit)
    steer_rate_radps: float = param(1.0, "non_negative")
    valley_min_time_s: float = param(1.5, "non_negative")  # dwell in VALLEY at least this long
    valley_exit_steps: int = param(4, "count")  # goal clear for this many steps to leave VALLEY
    valley_leave_closer: bool = param(True, "switch")  # ... and only once closer than at entry
    valley_stuck_window_s: float = param(3.0, "non_negative")  # no move of the radius below in
    valley_stuck_radius_m: float = param(0.25, "non_negative")  # this long → flip the scan side
    # in VALLEY, no new closest approach to the goal (by stall_progress_m) for this long: a loop
    # round a dead end on the committed side → flip it (0: off)
    valley_loop_window_s: float = param(20.0, "non_negative")


@dataclass(frozen=True, slots=True)
class MotionParams(ParamGroup):
    """Heading control (eqs. 3-6), translation, arrival and the planner's own position."""

    k_omega: float = param(0.8, "positive")  # eq. 5: k_ω = 0.8
    max_omega_radps: float = param(1.5, "positive")  # rate saturation of eq. 5's ω
    # addition: the heading target of eq. 3 sweeps ± this about the goal bearing (a triangle
    # wave, rate fed forward), so the 40° gaps between the IR rays are looked into
    # (paper-notes H5).  0: no sweep.
    ir_sweep_amplitude_deg: float = param(0.0, "non_negative")
    ir_sweep_period_s: float = param(4.0, "positive")
    max_speed_mps: float = param(0.6, "positive")  # Table 2's ≈0.55 m/s
    slowdown_radius_m: float = param(0.5, "positive")  # speed ∝ distance to goal inside this
    arrival_tolerance_m: float = param(0.15, "positive")  # the referee's rule (docs/referee.md)
    # addition: stop this much inside arrival_tolerance_m, so that a robot with an estimated
    # pose stops where the truth is inside the tolerance too; 0 in paper mode (true pose).
    # docs/paper-notes.md P12.
    arrival_pose_margin_m: float = param(0.05, "non_negative")
    # addition: first-order lag (time constant) on the commanded velocity that never delays
    # backing off an obstacle (P8); 0: none
    velocity_smoothing_s: float = param(0.3, "non_negative")
    # addition: the velocity's part along each stiff direction of eq. 8's field is capped at the
    # speed the wheels can still stop from before the force's zero (pfoa.stopping, P14); False:
    # the explicit law (the paper's method)
    stopping_cap: bool = param(False, "switch")
    # addition: the goal's slowdown is the distance the wheels need to stop at the stop distance
    # (v ≤ c, c·dt + c²/2a = ρ − stop distance, a = goal_decel_mps2), and inside
    # slowdown_radius_m full speed is ‖F‖ = ‖F_att‖ (what survives of the attraction), not
    # k_att·slowdown_radius_m: the proportional slowdown of P8 no longer throttles the last
    # half metre (pfoa.stopping, P15); False: P8's law (the paper's method)
    goal_braking: bool = param(False, "switch")
    goal_decel_mps2: float = param(1.5, "positive")  # half the rim's 3 m/s²: a margin for the pose
    # addition: on the final approach (the attraction at the goal itself) no faster than the
    # rate-limited steering can still turn into the goal: v ≤ ω_s·ρ/(2·sin θ), θ the steering
    # direction's angle off the goal (sin θ taken as 1 past 90°), ω_s steering.steer_rate_radps
    # (pfoa.stopping.goal_turn_speed); False: no such limit
    goal_turn_cap: bool = param(False, "switch")
    # addition: the top speed in the direction of travel is what the wheels allow there with
    # eq. 5's turn (max_speed_mps up to the rim speed / cos 30° = 0.693 m/s straight ahead),
    # never below max_speed_mps, in full only with nothing sensed (IR, grid cell) within
    # cruise_full_m of the surface and not at all within cruise_clear_m (a linear ramp between);
    # with a peer or tracked mover known the velocity layer keeps max_speed_mps: pfoa.cruise,
    # docs/paper-notes.md P17; False: max_speed_mps in every direction
    cruise: bool = param(False, "switch")
    cruise_clear_m: float = param(0.3, "non_negative")
    cruise_full_m: float = param(0.6, "non_negative")

    @property
    def stop_distance_m(self) -> float:
        """The planner stops (ARRIVED) this close to the goal by its own position (P12)."""
        return self.arrival_tolerance_m - self.arrival_pose_margin_m

    @property
    def hold_release_m(self) -> float:
        """Addition: with peers handed to the step, a robot held at its goal (ARRIVED, giving
        way) drives back to it only beyond this, the arrival tolerance (P12)."""
        return self.arrival_tolerance_m

    def _validate(self) -> None:
        if self.arrival_pose_margin_m >= self.arrival_tolerance_m:
            raise ValueError("MotionParams.arrival_pose_margin_m must be < arrival_tolerance_m")
        if self.cruise_full_m <= self.cruise_clear_m:
            raise ValueError("MotionParams.cruise_full_m must be > cruise_clear_m")


@dataclass(frozen=True, slots=True)
class PFOAParams:
    """Parameters of :class:`pfoa.planner.Planner`, one group per part of it."""

    robot: RobotParams = field(default_factory=RobotParams)
    forces: ForceParams = field(default_factory=ForceParams)
    grid: GridParams = field(default_factory=GridParams)
    histogram: HistogramParams = field(default_factory=HistogramParams)
    steering: SteeringParams = field(default_factory=SteeringParams)
    motion: MotionParams = field(default_factory=MotionParams)
    # fleet awareness: the other robots handed to the step as peers (pfoa.peers, pfoa.orca);
    # not the paper's: on in the soccer scenes, off in paper mode (:meth:`paper_mode`)
    peers: PeerParams = field(default_factory=PeerParams)
    route: RouteParams = field(default_factory=RouteParams)  # the route stage (off: the paper's)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, _GROUP_TYPES[f.name]):
                raise ValueError(
                    f"PFOAParams.{f.name} must be a {_GROUP_TYPES[f.name].__name__}, got {value!r}"
                )
        if self.histogram_reach_m < self.steering.block_lookahead_m + self.robot.radius_m:
            raise ValueError("steering.block_lookahead_m must lie within the histogram radius")
        if self.histogram_reach_m * 2.0 > self.grid.window_m:
            raise ValueError("grid.window_m must cover twice the histogram radius")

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
    def histogram_reach_m(self) -> float:
        """Cells within this distance of the robot centre enter eq. 11 (default R + d_max)."""
        if self.histogram.radius_m is not None:
            return self.histogram.radius_m
        return self.robot.radius_m + self.robot.ir_max_range_m

    @property
    def forgetting(self) -> bool:
        """Whether the grid forgets (ray clearing, time decay or an age limit on grid repulsion)."""
        g = self.grid
        return g.ray_clearing or g.time_decay or self.forces.grid_rep_max_age_s < math.inf

    # --- variants ------------------------------------------------------------------------
    @classmethod
    def paper_mode(cls, overrides: Mapping[str, Any] | None = None, **kw: Any) -> PFOAParams:
        """The paper-faithful variant: the certainty grid only accumulates (no clearing, no decay,
        and the gap-filling repulsion uses cells of any age), and no arrival margin (paper scenes
        give the true pose, P12).

        The documented additions that the paper's own arenas need (attraction saturation, the
        goal fade) stay; pass ``{"forces.att_saturation_m": None, "forces.goal_fade_m": 0.0}``
        for the literal eqs.  ``overrides`` (dotted keys) and ``kw`` (group names, ``robot``)
        are applied on top, as by :func:`with_overrides`.
        """
        base: dict[str, Any] = {
            "grid.ray_clearing": False,
            "grid.time_decay": False,
            "forces.grid_rep_max_age_s": math.inf,
            "motion.arrival_pose_margin_m": 0.0,
            "peers.enabled": False,
        }
        base.update(overrides or {})
        base.update(kw)
        return with_overrides(cls(), base)

    @classmethod
    def navigator(
        cls, overrides: Mapping[str, Any] | None = None, *, paper_grid: bool = False
    ) -> PFOAParams:
        """The navigator: the paper's local layer under a route on the robot's own grid.

        The route stage is on (eq. 7's attraction pulls toward a look-ahead point on a route
        planned on the certainty grid, and the body turns toward it) and the VALLEY mode is off
        (the route goes round what it would), and so is the velocity lag (P8): its immediate
        backing-off drives the robot from one side of a narrow opening to the other at full
        speed, a lateral oscillation that stalls it there (docs/results.md); and the translation
        law has the stopping cap (:mod:`pfoa.stopping`): in the same openings the wheels'
        acceleration limit made it weave across them; and it brakes for the goal by the
        stopping distance (``motion.goal_braking``) rather than slowing in proportion to the
        distance over the last half metre, and on the final approach no faster than its
        rate-limited steering can still turn into the goal (``motion.goal_turn_cap``).
        ``paper_grid``: with the paper-mode grid and pose (:meth:`paper_mode`).  ``overrides``
        (dotted keys) are applied on top.
        """
        base: dict[str, Any] = {
            "route.enabled": True,
            "steering.valley": False,
            "motion.velocity_smoothing_s": 0.0,
            "motion.stopping_cap": True,
            "motion.goal_braking": True,
            "motion.goal_turn_cap": True,
            "motion.cruise": True,
        }
        base.update(overrides or {})
        return cls.paper_mode(base) if paper_grid else with_overrides(cls(), base)

    def replace(self, **changes: Any) -> PFOAParams:
        """A copy with the given fields (groups, ``robot``) or dotted keys replaced."""
        return with_overrides(self, changes)


_GROUP_TYPES: dict[str, type] = {
    "robot": RobotParams,
    "forces": ForceParams,
    "grid": GridParams,
    "histogram": HistogramParams,
    "steering": SteeringParams,
    "motion": MotionParams,
    "peers": PeerParams,
    "route": RouteParams,
}


# --- dotted keys ------------------------------------------------------------------------------


def flat_keys(params: object, prefix: str = "") -> dict[str, Any]:
    """Every leaf parameter of a (nested) params dataclass by dotted key, with its value."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(params):  # type: ignore[arg-type]
        value = getattr(params, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out.update(flat_keys(value, key + "."))
        else:
            out[key] = value
    return out


def _unknown(params: object, key: str, path: str) -> ValueError:
    names = [f.name for f in dataclasses.fields(params)]  # type: ignore[arg-type]
    close = difflib.get_close_matches(key, names, n=1)
    hint = f" (did you mean {path}{close[0]}?)" if close else ""
    return ValueError(
        f"{type(params).__name__} has no parameter {path}{key}{hint}; "
        f"known: {', '.join(path + n for n in names)}"
    )


def with_overrides(params: T, overrides: Mapping[str, Any], _path: str = "") -> T:
    """``params`` with ``overrides`` applied; keys are field names or dotted paths into groups.

    ``{"forces.d0_m": 1.2, "grid.time_decay": False}`` replaces two leaves (each group is
    rebuilt once, so its checks see all of its new values together); a group's own name with a
    group instance (or a mapping of its fields) replaces or updates the whole group.  An unknown
    key raises ``ValueError`` naming the key and the fields that exist there.
    """
    if not overrides:
        return params
    names = {f.name for f in dataclasses.fields(params)}  # type: ignore[arg-type]
    direct: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for key, value in overrides.items():
        head, _, rest = key.partition(".")
        if head not in names:
            raise _unknown(params, head, _path)
        current = getattr(params, head)
        is_group = dataclasses.is_dataclass(current) and not isinstance(current, type)
        if rest:
            if not is_group:
                raise ValueError(f"parameter {_path}{head} has no fields (got key {key!r})")
            nested.setdefault(head, {})[rest] = value
        elif is_group and isinstance(value, Mapping):
            nested.setdefault(head, {}).update(value)
        else:
            direct[head] = value
    for head, sub in nested.items():
        base = direct.get(head, getattr(params, head))
        direct[head] = with_overrides(base, sub, f"{_path}{head}.")
    return dataclasses.replace(params, **direct)  # type: ignore[type-var]
