"""sim.bench.paper: records, rows, targets and tables of the paper bench.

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

from sim import metrics as m
from sim.bench import paper
from sim.recorder import Recorder, RunResult, scenario_graph
from sim.scenario import FieldSpec, ObstacleSpec, RobotSpec, Scenario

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
    rec = paper.paper_record(_record_polyline(sc, path, vmax))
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
    rec = paper.paper_record(res)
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
    (row,) = paper.paper_rows(recs)
    assert (row["runs"], row["arrived"], row["seeds"]) == (3, 2, [0, 1, 2])
    assert row["ours"]["success"].mean == pytest.approx(2 / 3)
    assert row["ours"]["time_s"].mean == pytest.approx(20.0)
    assert row["ours"]["time_s"].n == 2  # over the arrived runs only
    assert row["ours"]["sharp_turns"].n == 3
    assert row["paper"] == paper.PaperRow(19.0, 0.53, 3, 0.32)


def test_paper_targets_pass_and_fail_on_the_numbers() -> None:
    good = [
        _rec("paper-arena-1", "pfoa-paper", 0, sharp_turns=2),
        _rec("paper-arena-1", "bug", 0, sharp_turns=5),
        _rec("paper-arena-1", "hybrid-astar", 0, sharp_turns=4),
    ]
    rows = paper._attach_records(paper.paper_rows(good), good)
    assert all(t.met for t in paper.paper_targets(rows))
    bad = [
        _rec(
            "paper-arena-1", "pfoa-paper", 0, sharp_turns=4, min_clearance_m=0.29, t_over_tstar=1.6
        ),
        _rec("paper-arena-1", "pfoa-paper", 1, collisions=1),
        _rec("paper-arena-1", "bug", 0, sharp_turns=5),
        _rec("paper-arena-1", "hybrid-astar", 0, sharp_turns=4),
    ]
    rows = paper._attach_records(paper.paper_rows(bad), bad)
    met = {t.name.split(": ", 1)[1]: t.met for t in paper.paper_targets(rows)}
    assert met == {
        "reached, 0 collisions": False,  # one seed touched
        "min clearance ≥ 0.30 m": False,  # the worst seed counts
        "T/T* ≤ 1.5": True,  # the mean of 1.6 and 1.2
        "fewer sharp turns than Bug and hybrid A*": True,  # mean 3.0 against 5 and 4
    }


def test_sharp_turn_target_needs_fewer_than_both_baselines() -> None:
    recs = [
        _rec("kb-gap", "pfoa-paper", 0, sharp_turns=4),
        _rec("kb-gap", "bug", 0, sharp_turns=5),
        _rec("kb-gap", "hybrid-astar", 0, sharp_turns=4),
    ]
    rows = paper._attach_records(paper.paper_rows(recs), recs)
    (sharp,) = [t for t in paper.paper_targets(rows) if "sharp" in t.name]
    assert not sharp.met and "Bug 5.0" in sharp.detail and "Hybrid A* 4.0" in sharp.detail


def test_write_paper_table_files_columns_and_paper_values(tmp_path: Path) -> None:
    recs = [_rec("paper-arena-2", meth, 0) for meth in paper.PAPER_METHODS]
    md, js = paper.write_paper_table(tmp_path, recs, meta={"commit": "abc"})
    text = md.read_text()
    for col in ("time s", "speed m/s", "sharp turns", "min clear m", "collisions", "mean CV"):
        assert f"| {col} " in text or f" {col} |" in text
    for col in ("path m", "T/T*", "L/L*", "angle/L rad/m", "paper time s", "paper clear m"):
        assert col in text
    assert "| PFOA (paper) | 2 | 20.0 / 1.8 |" in text  # the paper's impossible 1.8 s beside ours
    doc = json.loads(js.read_text())
    assert doc["meta"] == {"commit": "abc"}
    rows = {(r["scenario"], r["method"]): r for r in doc["rows"]}
    assert rows[("paper-arena-2", "pfoa-paper")]["paper"]["time_s"] == 1.8
    assert rows[("paper-arena-2", "apf")]["paper"] is None
    assert rows[("paper-arena-2", "pfoa-paper")]["ours"]["time_s"] == {
        "mean": 20.0,
        "sd": 0.0,
        "n": 1,
    }
    assert len(doc["episodes"]) == len(paper.PAPER_METHODS) and doc["targets"]
