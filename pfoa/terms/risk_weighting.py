"""The risk weighting of the repulsion: CV_self (eq. 9), CV_risk (eq. 13), F'_rep (eq. 14)."""

from __future__ import annotations

import math

from pfoa.context import StepContext
from pfoa.equations import eq9_cv_self, eq13_cv_risk, repulsion_weight

__all__ = ["RiskWeighting"]


class RiskWeighting:
    """F'_rep = CV × F_rep with CV = 1 + boost·clip((CV_risk − onset)/(1 − onset), 0, 1).

    CV_self = cos(e_θ)·‖F_att‖/(‖F_att‖ + ‖F_rep‖ + ε) (eq. 9) from the faded, unweighted
    repulsion ``ctx.f_rep`` (P6), CV_risk = 1 − CV_self (eq. 13); both written to the context.
    """

    __slots__ = ("boost_max", "epsilon", "onset")

    def __init__(self, epsilon: float, boost_max: float, onset: float) -> None:
        self.epsilon = epsilon
        self.boost_max = boost_max
        self.onset = onset

    def force(self, ctx: StepContext) -> tuple[float, float]:
        frx, fry = ctx.f_rep
        cv_self = eq9_cv_self(ctx.e_theta_rad, ctx.f_att_norm, math.hypot(frx, fry), self.epsilon)
        cv_risk = eq13_cv_risk(cv_self)
        ctx.cv_self, ctx.cv_risk = cv_self, cv_risk
        w = repulsion_weight(cv_risk, self.boost_max, self.onset)  # eq. 14
        ctx.rep_weight = w
        return w * frx, w * fry

    def reset(self) -> None:
        """No memory."""
