"""The viscous damping of section 3: F_damp = damp·v_prev (subtracted from F_total)."""

from __future__ import annotations

from pfoa.context import StepContext

__all__ = ["Damping"]


class Damping:
    """F_damp = damp·v_prev, the force eq. 15's F_total loses to damping (N·s/m × m/s)."""

    __slots__ = ("damp_ns_per_m",)

    def __init__(self, damp_ns_per_m: float) -> None:
        self.damp_ns_per_m = damp_ns_per_m

    def force(self, ctx: StepContext) -> tuple[float, float]:
        vx, vy = ctx.v_prev
        return self.damp_ns_per_m * vx, self.damp_ns_per_m * vy

    def reset(self) -> None:
        """No memory (the previous velocity is the planner's)."""
