"""The planner's force terms, one module each, all with the interface of :class:`ForceTerm`.

* :mod:`~pfoa.terms.attraction` — F_att (eq. 7, saturated);
* :mod:`~pfoa.terms.ray_repulsion` — F_rep from the IR rays (eq. 8);
* :mod:`~pfoa.terms.grid_gap` — eq. 8 for the grid cells between the rays (P9, P10);
* :mod:`~pfoa.terms.risk_weighting` — F'_rep = CV·F_rep from CV_self, CV_risk (eqs. 9, 13, 14);
* :mod:`~pfoa.terms.damping` — the viscous damping of section 3.

The planner composes them as F_total = F_att − CV·(g·Σ F_rep) − F_damp (eq. 15), with Σ over
its repulsion terms in order and g the goal fade; which terms are present is decided when the
planner is built.
"""

from __future__ import annotations

from typing import Protocol

from pfoa.context import StepContext

__all__ = ["ForceTerm"]


class ForceTerm(Protocol):
    """A force from the step's context (field frame, (fx, fy)); ``reset`` forgets any memory."""

    def force(self, ctx: StepContext) -> tuple[float, float]: ...

    def reset(self) -> None: ...
