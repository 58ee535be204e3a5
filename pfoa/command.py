"""What every planner returns: the command and its diagnostics record."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
import numpy.typing as npt

__all__ = ["Command", "Diagnostics", "SteeringMode", "stop_command"]


class SteeringMode(str, Enum):  # noqa: UP042 — str(mode) stays "SteeringMode.X"
    """Which rule produced a command."""

    FORCE = "force"  # plain F_total following (eq. 15)
    VALLEY = "valley"  # minimum-histogram steering along a valley sector
    FOLLOW = "follow"  # baseline-specific: boundary following (Bug) / path following (A*)
    # at the goal (within tolerance; PFOA: the stop distance, P12): stopped — or, PFOA held
    # with peers, moved aside by the velocity layer without turning
    ARRIVED = "arrived"
    STOPPED = "stopped"  # no safe motion (e.g. blind sensors, no path)


@dataclass(frozen=True, slots=True)
class Diagnostics:
    """Why the planner chose a command (published on ``nav/status``)."""

    cv_self: float = float("nan")  # eq. 9
    cv_risk: float = float("nan")  # eq. 13
    heading_error_rad: float = 0.0  # eq. 4
    f_att: float = 0.0  # |F_att|, eq. 7
    f_rep: float = 0.0  # |F_rep| (CV-weighted, eq. 14)
    f_total: float = 0.0  # |F_total|, eq. 15
    mode: SteeringMode = SteeringMode.FORCE
    sector: int | None = None  # chosen histogram sector (VALLEY mode)
    # eq. 12's h', or what computes it when first read (the planner's: only if someone asks)
    histogram_source: npt.NDArray[np.float64] | Callable[[], npt.NDArray[np.float64]] | None = (
        field(default=None, repr=False, compare=False)
    )

    @property
    def histogram(self) -> npt.NDArray[np.float64] | None:
        """Eq. 12's smoothed polar histogram h' of the step (body frame), None if none."""
        src = self.histogram_source
        return src() if callable(src) else src


@dataclass(frozen=True, slots=True)
class Command:
    """A motion command: field-frame velocity and the saturated wheel speeds that realise it."""

    vx: float  # m/s, field frame
    vy: float  # m/s, field frame
    omega: float  # rad/s
    wheel_speeds: tuple[float, float, float]  # rad/s
    diagnostics: Diagnostics = field(default_factory=Diagnostics)

    @property
    def speed_mps(self) -> float:
        return float(np.hypot(self.vx, self.vy))


def stop_command(diagnostics: Diagnostics | None = None) -> Command:
    """Zero velocity and zero wheel speeds, with the diagnostics that say why."""
    return Command(0.0, 0.0, 0.0, (0.0, 0.0, 0.0), diagnostics or Diagnostics())
