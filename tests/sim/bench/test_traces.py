"""sim.bench.traces and sim.plots: a diagnostics trace, and every figure drawn from it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pfoa.robot import RobotParams
from sim import plots
from sim.bench import traces
from sim.scenario import FieldSpec, ObstacleSpec, RobotSpec, Scenario, SensorSpec

# -------------------------------------------------------------------- traces and figures


def _small() -> Scenario:
    return Scenario(
        name="small",
        field=FieldSpec(x_min_m=-1.0, y_min_m=-1.5, x_max_m=4.0, y_max_m=1.5),
        obstacles=ObstacleSpec(circles=((1.5, 0.05, 0.3),)),
        robots=(RobotSpec(id="r1", start=(0.0, 0.0, 0.0), goal=(3.2, 0.0), planner="pfoa"),),
        robot=RobotParams(),
        sensors=SensorSpec(),
        duration_s=25.0,
        paper_mode=True,
    )


@pytest.fixture(scope="module")
def small_trace() -> traces.Trace:
    return traces.trace_run(_small(), "pfoa")


def test_trace_run_keeps_the_diagnostics_of_every_command(small_trace: traces.Trace) -> None:
    tr = small_trace
    n = tr.t_s.size
    assert n > 20 and tr.arrived_s is not None
    for a in (tr.heading_error_rad, tr.f_att, tr.f_rep, tr.f_total, tr.cv_self, tr.yaw):
        assert a.shape == (n,)
    assert tr.xy.shape == (n, 2) and len(tr.mode) == n and len(tr.sector) == n
    assert tr.histograms is not None and tr.histograms.shape[0] == n
    assert np.nanmax(tr.f_rep) > 0.0  # it passed the disc
    assert np.all(np.diff(tr.t_s) > 0)
    # the same run as the runner's: same arrival time
    from sim.runner import run_inproc

    assert run_inproc(_small(), planner="pfoa").robots[0].time_s == pytest.approx(tr.arrived_s)


def test_every_figure_is_a_small_png(tmp_path: Path, small_trace: traces.Trace) -> None:
    sc = _small()
    figs = [
        plots.plot_trajectories(tmp_path / "a.png", "pfoa", [sc], {"small": small_trace.xy}),
        plots.plot_overlay(
            tmp_path / "b.png", [sc], {("small", "pfoa"): small_trace.xy}, ["pfoa", "bug"]
        ),
        plots.plot_heading_error(tmp_path / "c.png", [small_trace]),
        plots.plot_forces(tmp_path / "d.png", [small_trace]),
        plots.plot_cv_histograms(tmp_path / "e.png", [small_trace]),
    ]
    rows = [
        {
            "method": "pfoa",
            "k_movers": k,
            "success": s,
            "success_ci95": [s - 0.05, min(1, s + 0.05)],
        }
        for k, s in ((0, 1.0), (5, 0.9))
    ]
    # Wilson's upper end at 100 % may round just below 1
    rows.append({"method": "bug", "k_movers": 0, "success": 1.0, "success_ci95": [0.96, 1 - 1e-12]})
    figs.append(plots.plot_success_vs_k(tmp_path / "f.png", rows))
    for f in figs:
        data = f.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        assert 2_000 < len(data) < 150_000
    i = plots.snapshot_index(small_trace)
    assert i is not None and np.hypot(*(small_trace.xy[i] - small_trace.xy[0])) > 1.0
