"""F_rep from the IR rays (eq. 8)."""

from __future__ import annotations

from pfoa.context import StepContext
from pfoa.forces import repulsion

__all__ = ["RayRepulsion"]


class RayRepulsion:
    """Eq. 8 over the rays: Σᵢ k_rep·(1/dᵢ − 1/d₀)/dᵢ²·r̂ᵢ for dᵢ < d₀, dᵢ ≥ d_min (P1, P2)."""

    __slots__ = ("d0_m", "d_min_m", "k_rep")

    def __init__(self, k_rep: float, d0_m: float, d_min_m: float) -> None:
        self.k_rep = k_rep
        self.d0_m = d0_m
        self.d_min_m = d_min_m

    def force(self, ctx: StepContext) -> tuple[float, float]:
        return repulsion(ctx.ranges_m, ctx.ray_x, ctx.ray_y, self.k_rep, self.d0_m, self.d_min_m)

    def reset(self) -> None:
        """No memory."""
