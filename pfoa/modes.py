"""The FORCE ⇄ VALLEY state machine of the minimum-histogram steering, with one state object.

FORCE follows F_total (eq. 15).  VALLEY is entered when CV_risk > threshold (section 3), when
progress stalls, when the forces balance (a local minimum of the field) for a while away from
the goal, or when a certain cell blocks the straight path to the goal; it redirects the
attraction along the free sector nearest the goal direction (the scan side kept, flipped when
stuck or looping) and is left — after a minimum dwell, for a few consecutive steps — once the
goal direction is clear, the path is not blocked, CV_risk is calm and the robot is closer to
the goal than where VALLEY began (docs/paper-notes.md V4).

The steering direction (the goal bearing in FORCE, the valley sector in VALLEY) that the
attraction points along is turned at most ``steer_rate_radps`` per second by
:class:`RateLimitedSteering` (:class:`DirectSteering` without a limit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pfoa.command import SteeringMode
from pfoa.context import StepContext
from pfoa.equations import wrap_angle
from pfoa.histogram import sector_of
from pfoa.params import SteeringParams
from pfoa.steering import StallDetector, ValleyFinder

__all__ = [
    "DirectSteering",
    "ModeMachine",
    "RateLimitedSteering",
    "SteeringState",
    "driving_force",
]


@dataclass(slots=True)
class SteeringState:
    """Everything the steering remembers between steps."""

    mode: SteeringMode = SteeringMode.FORCE
    valley_since_s: float = 0.0  # when VALLEY began
    exit_count: int = 0  # consecutive steps the leave conditions held
    valley_side: int = 0  # committed scan sense in VALLEY: +1 ccw, −1 cw, 0 none yet
    valley_entry_dist_m: float = math.inf  # distance to the goal when VALLEY began
    progress: tuple[float, float] = (math.inf, 0.0)  # (distance, time): closest approach
    preferred_side: int = 0  # the side a loop flip chose: kept for this goal
    anchor: tuple[float, float, float] = (0.0, 0.0, 0.0)  # (x, y, t): last seen moving
    balanced_since_s: float | None = None  # since when the forces balance
    steer_rad: float | None = None  # the rate-limited steering direction

    def new_episode(self, t: float, dist: float) -> None:
        """Back to FORCE with fresh progress memory (new goal, or arrived)."""
        self.mode = SteeringMode.FORCE
        self.exit_count = 0
        self.valley_side = 0
        self.valley_entry_dist_m = math.inf
        self.balanced_since_s = None
        self.steer_rad = None
        self.progress = (dist, t)
        self.preferred_side = 0


class ModeMachine:
    """FORCE ⇄ VALLEY with hysteresis over a :class:`SteeringState`."""

    __slots__ = ("_n", "_p", "_stall", "_valleys", "state")

    def __init__(self, p: SteeringParams, n_sectors: int) -> None:
        self._p = p
        self._n = n_sectors
        self._stall = StallDetector(p.stall_window_s, p.stall_progress_m)
        self._valleys = ValleyFinder(
            n_sectors, p.valley_half_width_sectors, p.goal_clear_half_width_sectors
        )
        self.state = SteeringState()

    def reset(self) -> None:
        self._stall.reset()
        self.state = SteeringState()

    def new_episode(self, t: float, dist: float) -> None:
        self._stall.reset(t, dist)
        self.state.new_episode(t, dist)

    def update(
        self, ctx: StepContext, *, balanced: bool = False, blocked: bool = False
    ) -> int | None:
        """One step: the chosen body-frame sector in VALLEY, else None.

        Reads the context's time, position, distance to the goal, CV_risk, histogram and the
        goal's body bearing; ``balanced``: the forces balance away from the goal this step;
        ``blocked``: a certain cell lies on the straight path to the goal.
        """
        p, s = self._p, self.state
        t, dist = ctx.t_s, ctx.goal_dist_m
        goal_sector = sector_of(ctx.goal_bearing_rad, self._n)
        if dist < s.progress[0] - p.stall_progress_m:
            s.progress = (dist, t)
        if s.mode is SteeringMode.FORCE:
            self._in_force(ctx, balanced, blocked)
        elif self._in_valley(ctx, goal_sector, blocked):
            return None
        if s.mode is not SteeringMode.VALLEY:
            return None
        sector, s.valley_side, _free = self._valleys.choose(
            ctx.histogram(),
            goal_sector,
            p.valley_threshold_cv,
            s.valley_side,
            p.valley_margin_sectors,
        )
        return sector

    def _in_force(self, ctx: StepContext, balanced: bool, blocked: bool) -> None:
        """FORCE: enter VALLEY on risk, a stall, balanced forces (for a while) or a block."""
        p, s = self._p, self.state
        t, dist = ctx.t_s, ctx.goal_dist_m
        stalled = self._stall.update(t, dist)
        if balanced:
            if s.balanced_since_s is None:
                s.balanced_since_s = t
        else:
            s.balanced_since_s = None
        trapped = s.balanced_since_s is not None and t - s.balanced_since_s >= p.balance_window_s
        if ctx.cv_risk > p.cv_risk_threshold or stalled or trapped or blocked:
            s.balanced_since_s = None
            s.mode = SteeringMode.VALLEY
            s.valley_since_s = t
            s.exit_count = 0
            s.valley_side = s.preferred_side  # 0 (choose) unless a loop flipped it
            s.valley_entry_dist_m = dist
            s.anchor = (ctx.x_m, ctx.y_m, t)

    def _in_valley(self, ctx: StepContext, goal_sector: int, blocked: bool) -> bool:
        """VALLEY: flip the scan side when stuck or looping; True when it is left (to FORCE)."""
        p, s = self._p, self.state
        t, x, y, dist, cv_risk = ctx.t_s, ctx.x_m, ctx.y_m, ctx.goal_dist_m, ctx.cv_risk
        hist = ctx.histogram()
        clear = self._valleys.is_clear(hist, goal_sector, p.valley_threshold_cv) and not blocked
        calm = cv_risk < p.cv_risk_threshold - p.cv_risk_hysteresis
        # Bug2-like leave condition: only once closer to the goal than where VALLEY began
        closer = dist < s.valley_entry_dist_m or not p.valley_leave_closer
        s.exit_count = s.exit_count + 1 if clear and calm and closer else 0
        ax, ay, at = s.anchor
        if math.hypot(x - ax, y - ay) > p.valley_stuck_radius_m:
            s.anchor = (x, y, t)
        elif t - at > p.valley_stuck_window_s:
            # stuck while following the valley (a dead end on this side): try the other
            s.valley_side = -s.valley_side
            s.anchor = (x, y, t)
        if p.valley_loop_window_s > 0.0 and t - s.progress[1] > p.valley_loop_window_s:
            # no new closest approach to the goal for that long, in VALLEY and moving: a loop
            # round a dead end on this side.  Take the other side, also on re-entry.
            s.valley_side = -s.valley_side
            s.preferred_side = s.valley_side
            s.progress = (dist, t)
        if t - s.valley_since_s >= p.valley_min_time_s and s.exit_count >= p.valley_exit_steps:
            s.mode = SteeringMode.FORCE
            s.valley_side = 0
            self._stall.reset(t, dist)
            return True
        return False


class DirectSteering:
    """No rate limit: FORCE drives along F_total itself, VALLEY along the valley sector."""

    __slots__ = ("_sector_rad",)

    def __init__(self, sector_width_rad: float) -> None:
        self._sector_rad = sector_width_rad

    def direction(
        self, sector: int | None, yaw: float, fax: float, fay: float, dt: float
    ) -> float | None:
        """The valley sector's field bearing in VALLEY; None in FORCE (drive along F_total)."""
        return None if sector is None else yaw + sector * self._sector_rad


class RateLimitedSteering:
    """The steering direction turns at most ``rate_radps`` toward the goal bearing or valley.

    The direction lives in the shared :class:`SteeringState` (``steer_rad``), so a new episode
    starts it afresh.
    """

    __slots__ = ("_modes", "_rate", "_sector_rad")

    def __init__(self, sector_width_rad: float, rate_radps: float, modes: ModeMachine) -> None:
        self._sector_rad = sector_width_rad
        self._rate = rate_radps
        self._modes = modes

    def direction(self, sector: int | None, yaw: float, fax: float, fay: float, dt: float) -> float:
        """F_att's bearing (FORCE) or the valley sector's (VALLEY), approached at the rate."""
        ang = math.atan2(fay, fax) if sector is None else yaw + sector * self._sector_rad
        s = self._modes.state
        if s.steer_rad is None:
            s.steer_rad = ang
        else:
            step = self._rate * dt
            err = wrap_angle(ang - s.steer_rad)
            s.steer_rad = wrap_angle(s.steer_rad + max(-step, min(step, err)))
        return s.steer_rad


def driving_force(
    angle: float | None,
    f_att_norm: float,
    f_sub: tuple[float, float, float, float],
    f_total: tuple[float, float],
) -> tuple[float, float]:
    """What the robot translates along: ``f_total`` (eq. 15) when there is no steering
    direction, else ‖F_att‖ along ``angle`` minus ``f_sub`` = (F'_rep, F_damp) as (x, y, x, y),
    which act undelayed."""
    if angle is None:
        return f_total
    rx, ry, dx, dy = f_sub
    return f_att_norm * math.cos(angle) - rx - dx, f_att_norm * math.sin(angle) - ry - dy
