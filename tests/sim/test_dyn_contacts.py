"""benchmarks/dyn_contacts.py: who drove into whom, and what lies behind the robot."""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import dyn_contacts as dc  # benchmarks/ is not a package: on the path above


def _tape(robot_x: float) -> dc.Tape:
    """b1 at (robot_x, 0) backing off along −x at 0.1 m/s, the mover m1 0.45 m ahead (+x)
    coming at it at 0.4 m/s, a third body m2 far away; 11 ticks of 0.05 s, the planner's disc
    of m1 0.05 m off its true centre, 0.1 m/s off its velocity."""
    tape = dc.Tape(["b1", "m1", "m2"], SimpleNamespace(planners={}))  # type: ignore[arg-type]
    for k in range(11):
        tape.t.append(0.05 * k)
        tape.state.append(
            [[robot_x, 0.0, 0.0, -0.1, 0.0], [robot_x + 0.45, 0.0, 3.14, -0.4, 0.0],
             [3.0, 3.0, 0.0, 0.0, 0.0]]
        )  # fmt: skip
        disc = (robot_x + 0.45, 0.05, -0.3, 0.0, 0.2)
        tape.know.append({"b1": {"mode": "FORCE", "movers": [disc], "v_cmd": (-0.1, 0.0)}})
    return tape


def _contact(tape: dc.Tape) -> dict[str, Any]:
    c = {"kind": "begin", "a": "b1", "b": "m1", "rel_speed_mps": 0.3, "row": 10}
    return dc.contact_row(tape, c, "b1", "m1", {"b1"}, (4.0, 0.0))


def test_the_mover_drives_into_a_robot_backing_off_by_hand() -> None:
    """The line of centres is +x: the robot's closing speed −0.1, the mover's +0.4; 0.5 s
    before (10 ticks) the same speeds; the disc 0.05 m and 0.1 m/s off, held 0.55 s."""
    row = _contact(_tape(0.0))
    assert row["other_kind"] == "mover" and not row["parked"]
    assert row["nav_closing"] == pytest.approx(-0.1) and row["other_closing"] == pytest.approx(0.4)
    assert row["nav_speed_back"] == pytest.approx(0.1) and row["other_speed_back"] == pytest.approx(
        0.4
    )
    # the robot moves along −x, the mover is at +x: straight behind it
    assert abs(row["other_bearing_rel_deg"]) == pytest.approx(180.0)
    assert row["known_now"] == "disc" and row["pos_err_now"] == pytest.approx(0.05)
    assert row["vel_err_now"] == pytest.approx(0.1)
    assert row["tracked_for_s"] == pytest.approx(0.5) and row["gap_when_tracked"] == pytest.approx(
        0.05
    )
    assert row["pinned_by"] == ""
    assert row["goal_dist"] == pytest.approx(4.0)


def test_pinned_against_the_wall_by_hand() -> None:
    """At x = −5.65 the wall x = −6 is 0.35 − 0.2 = 0.15 m from the rim straight behind."""
    assert _contact(_tape(-5.65))["pinned_by"] == "wall"
    assert _contact(_tape(-5.35))["pinned_by"] == ""  # 0.45 m: beyond 0.3 m


def test_a_run_backing_off_is_counted_going_back_by_hand() -> None:
    """The goal at +x, the robot moving along −x at 0.1 m/s for 11 ticks of 0.05 s: 0.55 s
    away from the goal, slow (< 0.1 m/s: no, 0.1 is not below), commanded back 0.55 s; the
    route's target (4, 0) ahead: no detour."""
    tape = _tape(0.0)
    for k in tape.know:
        k["b1"]["pose"] = (0.0, 0.0)
        k["b1"]["target"] = (4.0, 0.0)
    row = dc.stall_row(tape, "b1", (4.0, 0.0))
    assert row["retreat_s"] == pytest.approx(0.55) and row["progress_s"] == 0.0
    assert row["slow_s"] == 0.0 and row["commanded_back_s"] == pytest.approx(0.55)
    assert row["route_detour_s"] == 0.0 and row["final_dist"] == pytest.approx(4.0)
