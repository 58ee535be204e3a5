"""sim.evaluation and sim.plots: statistics, records, tables, scene generator, traces, figures.

The metric functions themselves (sharp turns, clearance, L*) are tested on hand-made
trajectories in tests/sim/test_metrics.py; here a hand-made trajectory goes through the
recorder into a paper record (T/T*, L/L*, sharp turns on a layout whose shortest path is known).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pfoa.robot import RobotParams
from services.referee.rules import RefereeRules, classify_contact
from sim import evaluation as ev
from sim import metrics as m
from sim import plots
from sim.recorder import Recorder, RobotResult, RunResult, scenario_graph
from sim.scenario import FieldSpec, ObstacleSpec, RobotSpec, Scenario, SensorSpec

# ----------------------------------------------------------------------------- statistics


def test_stat_is_mean_and_sample_sd_of_the_finite_values() -> None:
    s = ev.stat([1.0, 2.0, 3.0, None, math.nan, 4.0])
    assert s.n == 4
    assert s.mean == pytest.approx(2.5)
    assert s.sd == pytest.approx(np.std([1, 2, 3, 4], ddof=1))
    assert s.fmt(1) == "2.5 ± 1.3"
    one = ev.stat([True])
    assert (one.mean, one.sd, one.n, one.fmt(2)) == (1.0, 0.0, 1, "1.00")
    empty = ev.stat([None])
    assert empty.n == 0 and math.isnan(empty.mean) and empty.fmt() == "—"
    assert empty.to_dict() == {"mean": None, "sd": None, "n": 0}


def test_wilson_interval_known_values() -> None:
    lo, hi = ev.wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4) and hi == pytest.approx(0.5962, abs=1e-4)
    lo, hi = ev.wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = ev.wilson_interval(100, 100)
    assert hi == 1.0 and lo == pytest.approx(0.9630, abs=1e-4)
    assert all(math.isnan(v) for v in ev.wilson_interval(0, 0))


# ------------------------------------------------------- T*, L* through the recorder


def _wall_scenario() -> Scenario:
    # a wall x = 5 from y = -3 to y = 1 between start (0, 0) and goal (10, 0)
    return Scenario(
        name="wall",
        field=FieldSpec(x_min_m=-1.0, y_min_m=-5.0, x_max_m=11.0, y_max_m=5.0),
        obstacles=ObstacleSpec(segments=((5.0, -3.0, 5.0, 1.0),), segment_thickness_m=0.05),
        robots=(RobotSpec(id="r1", start=(0.0, 0.0, 0.0), goal=(10.0, 0.0), planner="pfoa"),),
        duration_s=60.0,
        paper_mode=True,
    )


def _record_polyline(sc: Scenario, pts: np.ndarray, speed: float, dt: float = 0.05) -> RunResult:
    """Feed a constant-speed walk along ``pts`` to a Recorder, as true state."""
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.arange(0.0, cum[-1] + 1e-9, speed * dt)
    s = np.append(s, cum[-1]) if s[-1] < cum[-1] - 1e-9 else s
    x, y = np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])
    vx, vy = np.gradient(x, dt), np.gradient(y, dt)
    rec = Recorder(sc, seed=0, planner="pfoa")
    for k in range(s.size):
        st = {"x_m": x[k], "y_m": y[k], "yaw_rad": 0.0, "vx_mps": vx[k], "vy_mps": vy[k]}
        rec.record(k, k * dt, {"r1": {**st, "omega_radps": 0.0}}, (), {"r1": 0.5})
    return rec.finish()


def test_paper_record_of_the_shortest_path_at_top_speed_has_t_over_tstar_one() -> None:
    sc = _wall_scenario()
    l_star, path = scenario_graph(sc).shortest_path((0.0, 0.0), (10.0, 0.0))
    assert 10.3 < l_star < 10.4  # round the wall's upper end (hand value in test_metrics)
    vmax = m.max_speed_mps(sc.robot)
    rec = ev.paper_record(_record_polyline(sc, path, vmax))
    assert rec["success"] is True
    assert rec["t_over_tstar"] == pytest.approx(1.0, abs=0.02)
    assert rec["l_over_lstar"] == pytest.approx(1.0, abs=0.02)
    assert rec["t_star_s"] == pytest.approx(l_star / vmax)
    assert rec["speed_mps"] == pytest.approx(vmax, rel=0.02)
    assert rec["min_clearance_m"] == pytest.approx(m.INFLATION_MARGIN_M, abs=0.01)
    assert rec["mean_cv"] == pytest.approx(0.5)
    assert rec["collisions"] == 0


def test_paper_record_of_a_slow_detour_with_two_corners() -> None:
    sc = _wall_scenario()
    # up to y = 2, across, back down: L = 2 + 10 + 2 = 14 m at 0.4 m/s, two 90° corners
    pts = np.array([(0.0, 0.0), (0.0, 2.0), (10.0, 2.0), (10.0, 0.0)])
    res = _record_polyline(sc, pts, 0.4)
    rec = ev.paper_record(res)
    l_star = rec["l_star_m"]
    # arrival is 0.15 m short of the goal (the arrival tolerance)
    assert rec["time_s"] == pytest.approx((14.0 - 0.15) / 0.4, abs=0.06)
    assert rec["l_over_lstar"] == pytest.approx((14.0 - 0.15) / l_star, rel=0.01)
    assert rec["t_over_tstar"] == pytest.approx(
        rec["time_s"] / (l_star / m.max_speed_mps(sc.robot))
    )
    assert rec["sharp_turns"] == 2  # one per corner
    assert rec["min_clearance_m"] == pytest.approx(1.0 - 0.025 - 0.2, abs=1e-6)
    assert rec["angle_over_length_radpm"] == pytest.approx(math.pi / 13.85, rel=0.02)


# ------------------------------------------------------------------- rows and targets


def _rec(scen: str, meth: str, seed: int, **kw: Any) -> dict[str, Any]:
    base: dict[str, Any] = {
        "scenario": scen,
        "method": meth,
        "seed": seed,
        "success": True,
        "time_s": 20.0,
        "speed_mps": 0.5,
        "sharp_turns": 2,
        "min_clearance_m": 0.35,
        "collisions": 0,
        "mean_cv": 0.5,
        "path_length_m": 10.0,
        "t_over_tstar": 1.2,
        "l_over_lstar": 1.05,
        "angle_over_length_radpm": 0.3,
    }
    base.update(kw)
    return base


def test_paper_rows_average_over_seeds_and_keep_the_paper_values() -> None:
    recs = [
        _rec("paper-arena-1", "pfoa-paper", 0, time_s=18.0),
        _rec("paper-arena-1", "pfoa-paper", 1, time_s=22.0),
        _rec("paper-arena-1", "pfoa-paper", 2, success=False, time_s=None, t_over_tstar=None),
    ]
    (row,) = ev.paper_rows(recs)
    assert (row["runs"], row["arrived"], row["seeds"]) == (3, 2, [0, 1, 2])
    assert row["ours"]["success"].mean == pytest.approx(2 / 3)
    assert row["ours"]["time_s"].mean == pytest.approx(20.0)
    assert row["ours"]["time_s"].n == 2  # over the arrived runs only
    assert row["ours"]["sharp_turns"].n == 3
    assert row["paper"] == ev.PaperRow(19.0, 0.53, 3, 0.32)


def test_paper_targets_pass_and_fail_on_the_numbers() -> None:
    good = [
        _rec("paper-arena-1", "pfoa", 0, sharp_turns=2),
        _rec("paper-arena-1", "bug", 0, sharp_turns=5),
        _rec("paper-arena-1", "hybrid-astar", 0, sharp_turns=4),
    ]
    rows = ev._attach_records(ev.paper_rows(good), good)
    assert all(t.met for t in ev.paper_targets(rows))
    bad = [
        _rec("paper-arena-1", "pfoa", 0, sharp_turns=4, min_clearance_m=0.29, t_over_tstar=1.6),
        _rec("paper-arena-1", "pfoa", 1, collisions=1),
        _rec("paper-arena-1", "bug", 0, sharp_turns=5),
        _rec("paper-arena-1", "hybrid-astar", 0, sharp_turns=4),
    ]
    rows = ev._attach_records(ev.paper_rows(bad), bad)
    met = {t.name.split(": ", 1)[1]: t.met for t in ev.paper_targets(rows)}
    assert met == {
        "reached, 0 collisions": False,  # one seed touched
        "min clearance ≥ 0.30 m": False,  # the worst seed counts
        "T/T* ≤ 1.5": True,  # the mean of 1.6 and 1.2
        "fewer sharp turns than Bug and hybrid A*": True,  # mean 3.0 against 5 and 4
    }


def test_sharp_turn_target_needs_fewer_than_both_baselines() -> None:
    recs = [
        _rec("kb-gap", "pfoa", 0, sharp_turns=4),
        _rec("kb-gap", "bug", 0, sharp_turns=5),
        _rec("kb-gap", "hybrid-astar", 0, sharp_turns=4),
    ]
    rows = ev._attach_records(ev.paper_rows(recs), recs)
    (sharp,) = [t for t in ev.paper_targets(rows) if "sharp" in t.name]
    assert not sharp.met and "Bug 5.0" in sharp.detail and "Hybrid A* 4.0" in sharp.detail


def test_write_paper_table_files_columns_and_paper_values(tmp_path: Path) -> None:
    recs = [_rec("paper-arena-2", meth, 0) for meth in ev.PAPER_METHODS]
    md, js = ev.write_paper_table(tmp_path, recs, meta={"commit": "abc"})
    text = md.read_text()
    for col in ("time s", "speed m/s", "sharp turns", "min clear m", "collisions", "mean CV"):
        assert f"| {col} " in text or f" {col} |" in text
    for col in ("path m", "T/T*", "L/L*", "angle/L rad/m", "paper time s", "paper clear m"):
        assert col in text
    assert "| PFOA (paper) | 2 | 20.0 / 1.8 |" in text  # the paper's impossible 1.8 s beside ours
    assert "| paper-arena-2 | PFOA navigator | 1/1 | 20.0 |" in text  # no paper value
    doc = json.loads(js.read_text())
    assert doc["meta"] == {"commit": "abc"}
    rows = {(r["scenario"], r["method"]): r for r in doc["rows"]}
    assert rows[("paper-arena-2", "pfoa-paper")]["paper"]["time_s"] == 1.8
    assert rows[("paper-arena-2", "pfoa")]["paper"] is None
    assert rows[("paper-arena-2", "apf")]["paper"] is None
    assert rows[("paper-arena-2", "pfoa")]["ours"]["time_s"] == {"mean": 20.0, "sd": 0.0, "n": 1}
    assert len(doc["episodes"]) == len(ev.PAPER_METHODS) and doc["targets"]


# ------------------------------------------------------------------------ crash fouls


def _contact(seq: int, a: str, b: str, rel: float, va: float, vb: float) -> dict[str, Any]:
    return {
        "seq": seq,
        "kind": "begin",
        "a": a,
        "b": b,
        "tick": seq,
        "time_s": 0.05 * seq,
        "rel_speed_mps": rel,
        "impulse_ns": 0.1,
        "va_mps": [va, 0.0],
        "vb_mps": [-vb, 0.0],
    }


CONTACTS = [
    _contact(1, "b1", "m1", 1.8, 0.6, 1.2),  # the mover is faster: its foul
    _contact(2, "b1", "y1", 1.6, 0.9, 0.7),  # within 0.3 m/s: both
    _contact(3, "b1", "m2", 1.0, 0.5, 0.5),  # slow: a plain contact
    _contact(4, "y1", "wall", 2.0, 2.0, 0.0),  # a wall: a collision, never a foul
    _contact(5, "y1", "m1", 1.7, 1.5, 0.2),  # y1 faster: y1's foul
]


def test_crash_fouls_agree_with_the_referee_rule() -> None:
    rules = RefereeRules()
    ids = {"b1", "y1", "m1", "m2"}
    referee: dict[str, int] = dict.fromkeys(ids, 0)
    for c in CONTACTS:
        e = classify_contact(c, "match", rules)
        if e is not None and e.kind == "foul":
            for rid in e.details["at_fault"]:
                referee[rid] += 1
    assert m.crash_fouls(CONTACTS, ids) == referee == {"b1": 1, "y1": 2, "m1": 1, "m2": 0}


def test_dynamic_record_attributes_fouls_to_navigated_robots_and_movers() -> None:
    def robot(rid: str, nav: bool, **kw: Any) -> RobotResult:
        return RobotResult.from_dict({"id": rid, "navigated": nav, "collisions": 0, **kw})

    result = RunResult(
        scenario="x",
        seed=3,
        planner="pfoa",
        duration_s=45.0,
        end_time_s=30.0,
        ticks=600,
        robots=(
            robot("b1", True, reached=True, time_s=20.0, t_over_tstar=1.3, crash_fouls=1),
            robot("y1", True, reached=False, crash_fouls=2),
            robot("m1", False),
            robot("m2", False),
        ),
        events=(
            *({"type": "contact", **c} for c in CONTACTS),
            {"type": "arrival", "robot": "b1"},
        ),
    )
    rec = ev.dynamic_record(result, ev.DynamicTask(5, "pfoa", 3))
    assert rec["fouls_by_navigated"] == 3 and rec["fouls_by_movers"] == 1
    assert rec["contact_begins"] == 5 and rec["all_arrived"] is False
    assert [(b["id"], b["reached"]) for b in rec["robots"]] == [("b1", True), ("y1", False)]
    (row,) = ev.dynamic_rows([rec])
    assert row["success"] == 0.5 and row["episode_success"] == 0.0
    assert row["t_over_tstar"].mean == pytest.approx(1.3)
    assert row["fouls_by_navigated"] == 3
    (t_succ, t_foul) = ev.dynamic_targets([row])
    assert not t_succ.met and not t_foul.met


# ---------------------------------------------------------------------- scene generator


def test_dynamic_scenario_is_seeded_and_the_same_for_every_method() -> None:
    a = ev.dynamic_scenario(5, 7, method="pfoa")
    b = ev.dynamic_scenario(5, 7, method="bug")
    c = ev.dynamic_scenario(5, 8, method="pfoa")
    assert [r.start for r in a.robots] == [r.start for r in b.robots]
    assert [r.mover for r in a.robots] == [r.mover for r in b.robots]
    assert {r.planner for r in b.navigated} == {"bug"}
    assert [r.start for r in a.robots] != [r.start for r in c.robots]
    assert a == ev.dynamic_scenario(5, 7, method="pfoa")


@pytest.mark.parametrize("k", ev.DYN_MOVERS)
def test_dynamic_scenario_layout(k: int) -> None:
    sc = ev.dynamic_scenario(k, 3)
    assert len(sc.navigated) == ev.DYN_NAVIGATED
    movers = [r for r in sc.robots if r.mover is not None]
    assert len(movers) == k
    assert {r.mover.kind for r in movers if r.mover} == set(
        ("waypoints", "bounce", "random_walk")[: min(k, 3)]
    )
    assert sc.sensors == ev.NOISY_SENSORS and not sc.paper_mode
    starts = np.array([r.start[:2] for r in sc.robots])
    goals = np.array([r.goal for r in sc.navigated])
    for pts in (starts, goals):
        d = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
        d[np.diag_indices(len(pts))] = np.inf
        assert d.min() >= 0.8
    r = sc.robot.radius_m
    assert np.all(m.wall_clearance_m(starts, sc.field) > r)
    assert np.all(m.wall_clearance_m(goals, sc.field) > r)
    for nav in sc.navigated:
        assert nav.goal is not None
        assert np.sign(nav.start[0]) == -np.sign(nav.goal[0])  # crosses the field
        assert abs(nav.goal[0] - nav.start[0]) >= 8.6


def test_a_dynamic_episode_runs_and_is_reproducible() -> None:
    task = ev.DynamicTask(2, "apf", 0, n_navigated=2, duration_s=8.0)
    a, b = ev.run_dynamic_task(task), ev.run_dynamic_task(task)
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b
    assert a["n_navigated"] == 2 and len(a["robots"]) == 2
    assert all(not bot["reached"] for bot in a["robots"])  # 9 m in 8 s is out of reach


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
def small_trace() -> ev.Trace:
    return ev.trace_run(_small(), "pfoa")


def test_trace_run_keeps_the_diagnostics_of_every_command(small_trace: ev.Trace) -> None:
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


def test_every_figure_is_a_small_png(tmp_path: Path, small_trace: ev.Trace) -> None:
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
