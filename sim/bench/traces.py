"""Diagnostics traces for the figures: one navigated robot's pose and planner diagnostics per tick.

``trace_run(scenario, method, seed=0, robot_id=None) -> Trace`` runs the tick loop
(:mod:`sim.loop`) in-process, exactly as :func:`sim.runner.run_inproc` does, with a
:class:`TraceObserver` that keeps every command's :class:`pfoa.command.Diagnostics` (heading
error, forces, CV, mode, sector, histogram) of one robot (the first navigated one by default).
``sim.plots`` draws the paper's Figs. 7–9 from traces.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from sim.loop import Frame, Observer, PlannerSource, TickCommands, TickLoop
from sim.scenario import Scenario

__all__ = ["Trace", "TraceObserver", "trace_run"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Trace:
    """Per control tick of one navigated robot: pose, the command's diagnostics."""

    scenario: str
    method: str
    robot_id: str
    goal: tuple[float, float]
    t_s: FloatArray  # (T,)
    xy: FloatArray  # (T, 2) true position
    yaw: FloatArray  # (T,) true yaw
    heading_error_rad: FloatArray
    f_att: FloatArray
    f_rep: FloatArray
    f_total: FloatArray
    cv_self: FloatArray
    cv_risk: FloatArray
    mode: tuple[str, ...]
    sector: tuple[int | None, ...]
    histograms: FloatArray | None  # (T, n_sectors) body frame, nan rows where none
    arrived_s: float | None


_COLUMNS = ("t", "x", "y", "yaw", "he", "fa", "fr", "ft", "cv", "cvr", "mode", "sector", "hist")


class TraceObserver(Observer):
    """Keeps the true pose and the planner's diagnostics of ``robot_id`` at every tick at which
    it was commanded (from its start until it arrives)."""

    def __init__(self, robot_id: str) -> None:
        self.robot_id = robot_id
        self.cols: dict[str, list[Any]] = {k: [] for k in _COLUMNS}

    def on_commands(
        self, frame: Frame, commands: TickCommands, arrived: Mapping[str, float]
    ) -> None:
        d = commands.diagnostics.get(self.robot_id)
        if d is None:
            return
        cols, tr = self.cols, frame.truth[self.robot_id]
        cols["t"].append(frame.time_s)
        cols["x"].append(tr.x_m)
        cols["y"].append(tr.y_m)
        cols["yaw"].append(tr.yaw_rad)
        cols["he"].append(d.heading_error_rad)
        cols["fa"].append(d.f_att)
        cols["fr"].append(d.f_rep)
        cols["ft"].append(d.f_total)
        cols["cv"].append(d.cv_self)
        cols["cvr"].append(d.cv_risk)
        cols["mode"].append(d.mode.value if hasattr(d.mode, "value") else str(d.mode))
        cols["sector"].append(d.sector)
        cols["hist"].append(None if d.histogram is None else np.asarray(d.histogram))

    def histograms(self) -> FloatArray | None:
        """(T, n_sectors), nan rows at ticks without a histogram; None if there was none."""
        hists = [h for h in self.cols["hist"] if h is not None]
        if not hists:
            return None
        width = hists[0].shape[0]
        out = np.full((len(self.cols["hist"]), width), np.nan)
        for i, h in enumerate(self.cols["hist"]):
            if h is not None and h.shape[0] == width:
                out[i] = h
        return out

    def column(self, key: str) -> FloatArray:
        return np.asarray(self.cols[key], dtype=np.float64)


def trace_run(
    scenario: Scenario, method: str | None = None, *, seed: int = 0, robot_id: str | None = None
) -> Trace:
    """Step ``scenario`` like :func:`sim.runner.run_inproc` and keep one robot's diagnostics."""
    from sim.runner import make_planners
    from sim.world import World

    world = World(scenario, seed=seed)
    obs = world.reset(seed=seed)
    navigated = scenario.navigated
    if not navigated:
        raise ValueError(f"{scenario.name}: no navigated robot")
    rid = robot_id or navigated[0].id
    spec = next(r for r in navigated if r.id == rid)
    assert spec.goal is not None
    source = PlannerSource(scenario, make_planners(scenario, world, method))
    tracer = TraceObserver(rid)
    loop = TickLoop(world, obs, source, [tracer])
    loop.run()
    col = tracer.column
    return Trace(
        scenario=scenario.name,
        method=method or str(spec.planner),
        robot_id=rid,
        goal=(float(spec.goal[0]), float(spec.goal[1])),
        t_s=col("t"),
        xy=np.stack([col("x"), col("y")], axis=1) if tracer.cols["x"] else np.zeros((0, 2)),
        yaw=col("yaw"),
        heading_error_rad=col("he"),
        f_att=col("fa"),
        f_rep=col("fr"),
        f_total=col("ft"),
        cv_self=col("cv"),
        cv_risk=col("cvr"),
        mode=tuple(tracer.cols["mode"]),
        sector=tuple(tracer.cols["sector"]),
        histograms=tracer.histograms(),
        arrived_s=loop.arrived.get(rid),
    )
