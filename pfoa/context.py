"""The per-step context that the planner's stages read and fill, and the peers it can carry.

One :class:`StepContext` lives on each :class:`~pfoa.planner.Planner` and is overwritten at
every step (no allocation per step).  The planner fills the inputs (time, pose, goal, ranges,
ray directions, the heading state, the histogram, any peers) before the force terms run; each
term reads what it needs and may write what later stages read (the attraction its norm, the risk
weighting eqs. 9 and 13).  A stage that changes where the attraction points writes
:attr:`StepContext.target` before the attraction runs; a stage that reacts to other robots
reads :attr:`StepContext.peers`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from pfoa.peers import Peer

__all__ = ["Peer", "StepContext"]

FloatArray = npt.NDArray[np.float64]


def _empty() -> FloatArray:
    return np.zeros(0)


@dataclass(slots=True)
class StepContext:
    """What one planner step knows, in the order the stages learn it (field frame, SI units)."""

    # --- inputs (set by the planner before the stages run) ---------------------------------
    t_s: float = 0.0  # the planner's clock after this step's dt
    dt_s: float = 0.0
    x_m: float = 0.0  # the planner's position (the given pose)
    y_m: float = 0.0
    yaw_rad: float = 0.0
    goal: tuple[float, float] = (0.0, 0.0)
    # where the attraction (eq. 7) points: the goal, unless a stage sets a nearer target
    target: tuple[float, float] = (0.0, 0.0)
    goal_dx_m: float = 0.0  # eqs. 1, 2: goal − position
    goal_dy_m: float = 0.0
    goal_dist_m: float = math.inf  # ρ, the distance to the goal
    goal_bearing_rad: float = 0.0  # the goal's body bearing (wrapped)
    e_theta_rad: float = 0.0  # eq. 4: the heading error to the (swept) heading target
    omega_radps: float = 0.0  # eq. 5's ω, saturated
    ranges_m: FloatArray = field(default_factory=_empty)  # the IR readings (validated)
    ray_x: list[float] = field(default_factory=list)  # field-frame unit vectors of the rays
    ray_y: list[float] = field(default_factory=list)
    # eq. 12's h', body frame: computed on the first call in a step (a stage that never asks
    # for it costs nothing)
    histogram: Callable[[], FloatArray] = _empty
    peers: tuple[Peer, ...] = ()
    v_prev: tuple[float, float] = (0.0, 0.0)  # the last step's commanded velocity
    # --- filled by the stages --------------------------------------------------------------
    f_att_norm: float = 0.0  # ‖F_att‖ (eq. 7, saturated), by the attraction
    f_rep: tuple[float, float] = (0.0, 0.0)  # Σ F_rep, faded near the goal (eq. 9's F_rep)
    cv_self: float = math.nan  # eq. 9, by the risk weighting
    cv_risk: float = math.nan  # eq. 13, by the risk weighting
    rep_weight: float = 1.0  # eq. 14's CV (F'_rep = CV·F_rep), by the risk weighting
