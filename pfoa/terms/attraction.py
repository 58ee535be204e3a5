"""F_att (eq. 7) toward the context's target, with its norm capped (P3)."""

from __future__ import annotations

from pfoa.context import StepContext
from pfoa.forces import attraction

__all__ = ["Attraction"]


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
