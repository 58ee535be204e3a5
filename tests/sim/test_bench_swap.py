"""sim.bench.swap: the swap layouts, the episode record and the table's aggregates."""

from __future__ import annotations

import math
from typing import Any

import pytest

from pfoa.peers import planner_peer_params
from sim.bench.swap import (
    CIRCLE_RADIUS_M,
    SwapTask,
    circle_scenario,
    corridor_scenario,
    fleet_factory,
    run_swap_task,
    swap_rows,
    tasks,
    write_swap_table,
)
from sim.scenarios import load_scenario


@pytest.mark.parametrize("n", [4, 8, 12])
def test_circle_robots_swap_to_the_opposite_point(n: int) -> None:
    sc = circle_scenario(n)
    assert len(sc.navigated) == n and len({r.id for r in sc.robots}) == n
    for r in sc.robots:
        assert r.goal is not None
        assert math.hypot(r.start[0], r.start[1]) == pytest.approx(CIRCLE_RADIUS_M, abs=1e-6)
        assert r.goal == (-r.start[0], -r.start[1])
        # facing the goal (the centre)
        assert math.cos(r.start[2] - math.atan2(-r.start[1], -r.start[0])) == pytest.approx(1.0)
    # neighbours on the circle: 2R·sin(π/N) apart (12 robots: 0.78 m, 0.38 m of gap)
    a, b = sc.robots[0].start, sc.robots[1].start
    gap = math.hypot(a[0] - b[0], a[1] - b[1])
    assert gap == pytest.approx(2 * CIRCLE_RADIUS_M * math.sin(math.pi / n), abs=1e-5)
    assert not sc.paper_mode and sc.sensors.use_kalman_pose and sc.sensors.ir.enabled


def test_soccer_swap_8_is_the_benchmark_circle() -> None:
    sc, ref = load_scenario("soccer-swap-8"), circle_scenario(8)
    assert sc.robots == ref.robots
    assert (sc.field, sc.sensors, sc.duration_s) == (ref.field, ref.sensors, ref.duration_s)


def test_corridor_is_head_on_between_two_walls() -> None:
    sc = corridor_scenario()
    (b1, y1) = sc.navigated
    assert b1.goal == y1.start[:2] and y1.goal == b1.start[:2]
    ys = sorted(
        {seg[1] for seg in sc.obstacles.segments} | {seg[3] for seg in sc.obstacles.segments}
    )
    assert ys == [-0.7, 0.7]  # 1.4 m wide: two 0.4 m robots pass with room to spare


def test_fleet_factory_on_needs_a_planner_that_takes_peers() -> None:
    sc = circle_scenario(4)
    spec = sc.robots[0]
    off = fleet_factory("off")("apf", spec, sc, None)  # type: ignore[arg-type]
    assert planner_peer_params(off) is None
    with pytest.raises(ValueError, match="peers"):
        fleet_factory("on")("apf", spec, sc, None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="fleet"):
        fleet_factory("maybe")


def test_one_short_episode_record() -> None:
    """Two robots 3 m apart, 4 s: nobody arrives; the record is complete and consistent."""
    rec = run_swap_task(SwapTask("circle", 2, "apf", "off", 0, duration_s=4.0))
    assert rec["layout"] == "circle" and rec["n"] == 2 and rec["fleet"] == "off"
    assert not rec["all_arrived"] and len(rec["robots"]) == 2
    assert all(b["t_over_tline"] is None for b in rec["robots"])
    assert rec["min_robot_clearance_m"] == min(b["min_robot_clearance_m"] for b in rec["robots"])
    assert rec["robot_contacts"] <= rec["contact_begins"]


def _rec(n: int, times: list[float | None], clearance: float, contacts: int) -> dict[str, Any]:
    return {
        "layout": "circle",
        "n": n,
        "method": "pfoa",
        "fleet": "off",
        "episode": 0,
        "all_arrived": all(t is not None for t in times),
        "contact_begins": contacts,
        "robot_contacts": contacts,
        "min_robot_clearance_m": clearance,
        "robots": [
            {"reached": t is not None, "t_over_tline": t, "min_robot_clearance_m": clearance}
            for t in times
        ],
        "wall_s": 1.0,
    }


def test_rows_by_hand(tmp_path: Any) -> None:
    """Two episodes: (1.2, 1.4) all arrived, 0 contacts, clearance 0.3; (1.6, —) 2 contacts,
    clearance 0.1 → 1/2 all arrived, 3/4 arrived, T/T_line 1.4 ± 0.2, worst 1.6, 0.1 m."""
    recs = [_rec(2, [1.2, 1.4], 0.3, 0), _rec(2, [1.6, None], 0.1, 2)]
    (row,) = swap_rows(recs)
    assert (row["all_arrived"], row["arrived"], row["robot_runs"]) == (1, 3, 4)
    assert row["robot_contacts"] == 2 and row["min_robot_clearance_m"] == 0.1
    assert row["t_over_tline"].mean == pytest.approx(1.4)
    assert row["t_over_tline"].sd == pytest.approx(0.2)
    assert row["t_over_tline_max"] == 1.6
    md, js = write_swap_table(tmp_path, recs, meta={"command": "test"})
    assert "| circle | 2 | PFOA | off | 2 | 1/2 | 3/4 | 2 | 2 | 1.40 ± 0.20 | 1.60 | 0.100 |" in (
        md.read_text()
    )
    assert js.is_file()


def test_tasks_are_episode_major() -> None:
    ts = tasks([4, 8], ["pfoa", "apf"], ["off"], 2)
    assert len(ts) == 2 * 3 * 2
    assert [t.episode for t in ts[:6]] == [0] * 6
    assert {t.layout for t in ts} == {"circle", "corridor"}
    # the plain potential field takes no peers: off only
    both = tasks([4], ["pfoa", "apf"], ["off", "on"], 1, corridor=False)
    assert [(t.method, t.fleet) for t in both] == [("pfoa", "off"), ("pfoa", "on"), ("apf", "off")]


@pytest.mark.parametrize("n", [2, 4])
def test_fleet_aware_pfoa_passes_head_on_and_the_cross(n: int) -> None:
    """The reciprocal rule with the planner and the simulator: two robots head-on, four in a
    cross (all meeting at the centre spot), sensor noise on: all arrive, no contact."""
    rec = run_swap_task(SwapTask("circle", n, "pfoa", "on", 0, duration_s=30.0))
    assert rec["all_arrived"], rec["robots"]
    assert rec["contact_begins"] == 0
    assert rec["min_robot_clearance_m"] > 0.1
