"""F_att (eq. 7) toward the context's target, with its norm capped (P3)."""

from __future__ import annotations

import math

from pfoa.context import StepContext
from pfoa.forces import attraction

__all__ = ["Attraction", "RouteAttraction"]


class Attraction:
    """Eq. 7, F_att = k_att·[dx, dy] toward ``ctx.target``, ‖F_att‖ ≤ k_att·saturation_m.

    Writes ‖F_att‖ to ``ctx.f_att_norm`` (eq. 9 and the steering read it).
    """

    __slots__ = ("k_att", "saturation_m")

    def __init__(self, k_att: float, saturation_m: float | None) -> None:
        self.k_att = k_att
        self.saturation_m = saturation_m

    def force(self, ctx: StepContext) -> tuple[float, float]:
        tx, ty = ctx.target
        fx, fy, ctx.f_att_norm = attraction(
            tx - ctx.x_m, ty - ctx.y_m, self.k_att, self.saturation_m
        )
        return fx, fy

    def reset(self) -> None:
        """No memory."""


class RouteAttraction(Attraction):
    """Eq. 7's saturated magnitude toward the goal, pointed at ``ctx.target`` (the route stage's
    look-ahead point): ‖F_att‖ = min(k_att·ρ, k_att·saturation_m) with ρ the goal distance,
    F_att = ‖F_att‖·(target − p)/‖target − p‖.

    The pull keeps the strength eq. 7 gives toward the goal; a look-ahead point 0.8 m ahead
    would otherwise pull too weakly to pass an opening against eq. 8's repulsion from its sides.
    """

    __slots__ = ()

    def force(self, ctx: StepContext) -> tuple[float, float]:
        _, _, fa = attraction(ctx.goal_dx_m, ctx.goal_dy_m, self.k_att, self.saturation_m)
        ctx.f_att_norm = fa
        tx, ty = ctx.target[0] - ctx.x_m, ctx.target[1] - ctx.y_m
        d = math.hypot(tx, ty)
        if d <= 1e-9:
            return 0.0, 0.0
        return fa * tx / d, fa * ty / d
