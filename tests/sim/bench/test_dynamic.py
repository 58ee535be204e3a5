"""sim.bench.dynamic and sim.bench.episode: crash fouls, episode records, the scene generator."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from services.referee.rules import RefereeRules, classify_contact
from sim import metrics as m
from sim.bench import dynamic
from sim.bench.episode import NOISY_SENSORS
from sim.recorder import RobotResult, RunResult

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
    rec = dynamic.dynamic_record(result, dynamic.DynamicTask(5, "pfoa", 3))
    assert rec["fouls_by_navigated"] == 3 and rec["fouls_by_movers"] == 1
    assert rec["contact_begins"] == 5 and rec["all_arrived"] is False
    assert [(b["id"], b["reached"]) for b in rec["robots"]] == [("b1", True), ("y1", False)]
    (row,) = dynamic.dynamic_rows([rec])
    assert row["success"] == 0.5 and row["episode_success"] == 0.0
    assert row["t_over_tstar"].mean == pytest.approx(1.3)
    assert row["fouls_by_navigated"] == 3
    (t_succ, t_foul) = dynamic.dynamic_targets([row])
    assert not t_succ.met and not t_foul.met


# ---------------------------------------------------------------------- scene generator


def test_dynamic_scenario_is_seeded_and_the_same_for_every_method() -> None:
    a = dynamic.dynamic_scenario(5, 7, method="pfoa")
    b = dynamic.dynamic_scenario(5, 7, method="bug")
    c = dynamic.dynamic_scenario(5, 8, method="pfoa")
    assert [r.start for r in a.robots] == [r.start for r in b.robots]
    assert [r.mover for r in a.robots] == [r.mover for r in b.robots]
    assert {r.planner for r in b.navigated} == {"bug"}
    assert [r.start for r in a.robots] != [r.start for r in c.robots]
    assert a == dynamic.dynamic_scenario(5, 7, method="pfoa")


@pytest.mark.parametrize("k", dynamic.DYN_MOVERS)
def test_dynamic_scenario_layout(k: int) -> None:
    sc = dynamic.dynamic_scenario(k, 3)
    assert len(sc.navigated) == dynamic.DYN_NAVIGATED
    movers = [r for r in sc.robots if r.mover is not None]
    assert len(movers) == k
    assert {r.mover.kind for r in movers if r.mover} == set(
        ("waypoints", "bounce", "random_walk")[: min(k, 3)]
    )
    assert sc.sensors == NOISY_SENSORS and not sc.paper_mode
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
    task = dynamic.DynamicTask(2, "apf", 0, n_navigated=2, duration_s=8.0)
    a, b = dynamic.run_dynamic_task(task), dynamic.run_dynamic_task(task)
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b
    assert a["n_navigated"] == 2 and len(a["robots"]) == 2
    assert all(not bot["reached"] for bot in a["robots"])  # 9 m in 8 s is out of reach


def test_fleet_switch_builds_the_planners_with_and_without_peers() -> None:
    """``fleet``: on/off reaches a planner that takes peers (the records say which); an IR-only
    method runs as it is and is recorded ``off``."""
    on = dynamic.run_dynamic_task(
        dynamic.DynamicTask(2, "pfoa", 0, n_navigated=2, duration_s=4.0, fleet="on")
    )
    off = dynamic.run_dynamic_task(
        dynamic.DynamicTask(2, "pfoa", 0, n_navigated=2, duration_s=4.0, fleet="off")
    )
    apf = dynamic.run_dynamic_task(
        dynamic.DynamicTask(2, "apf", 0, n_navigated=2, duration_s=4.0, fleet="on")
    )
    assert (on["fleet"], off["fleet"], apf["fleet"]) == ("on", "off", "off")
    default = dynamic.run_dynamic_task(
        dynamic.DynamicTask(2, "pfoa", 0, n_navigated=2, duration_s=4.0)
    )
    assert "fleet" not in default
    assert default["robots"] == on["robots"]
