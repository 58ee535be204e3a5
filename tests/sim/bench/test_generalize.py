"""The generalization bench's early end (``sim.bench.generalize.EarlyEnd``)."""

from __future__ import annotations

from sim import metrics as m
from sim.bench.generalize import EarlyEnd, GeneralizeTask, run_generalize_task
from sim.layouts import generate_layout
from sim.loop import Frame
from sim.world import TruthState


def _frame(tick: int, dt: float, rid: str, x: float, y: float) -> Frame:
    return Frame(tick, tick * dt, {rid: TruthState(x, y, 0.0, 0.0, 0.0, 0.0)}, [], {})


def test_out_of_time_when_the_goal_is_beyond_top_speed_in_the_time_left() -> None:
    sc = generate_layout("wall-doors", 0, seed=0)
    r = sc.navigated[0]
    assert r.goal is not None
    vmax = m.max_speed_mps(sc.robot)
    dt = sc.control_dt_s
    gx, gy = r.goal
    rule = EarlyEnd(sc)
    # 2 m (+ tolerance) from the goal with just over 2 m / v_max left: still possible
    n = round((sc.duration_s - 2.0 / vmax - 0.2) / dt)
    rule.on_frame(_frame(n, dt, r.id, gx - 2.0 - sc.arrival_tolerance_m, gy))
    assert not rule.should_stop()
    # the same place with less time left than 2 m / v_max: it cannot arrive any more
    n = round((sc.duration_s - 2.0 / vmax + 0.2) / dt)
    rule.on_frame(_frame(n, dt, r.id, gx - 2.0 - sc.arrival_tolerance_m, gy))
    assert rule.should_stop() and rule.reason == "out of time"


def test_stuck_after_the_window_inside_the_disc_and_not_before() -> None:
    sc = generate_layout("wall-doors", 0, seed=0)
    rid = sc.navigated[0].id
    dt = sc.control_dt_s
    rule = EarlyEnd(sc, stuck_window_s=2.0, stuck_radius_m=0.25)
    window = round(2.0 / dt)
    x0, y0 = 2.0, 2.0
    for k in range(window):  # jittering ±0.2 m round one spot, for less than the window
        rule.on_frame(_frame(k, dt, rid, x0 + (0.2 if k % 2 else -0.2) * 0.5, y0))
        assert not rule.should_stop()
    rule.on_frame(_frame(window, dt, rid, x0, y0))
    assert rule.should_stop() and rule.reason == "stuck"
    # moving on steadily (0.3 m per window) is never stuck
    rule = EarlyEnd(sc, stuck_window_s=2.0, stuck_radius_m=0.25)
    for k in range(4 * window):
        rule.on_frame(_frame(k, dt, rid, 1.0 + 0.3 * k / window, y0))
        assert not rule.should_stop()


def test_an_arriving_episode_is_not_ended_early_and_the_reason_is_recorded() -> None:
    task = GeneralizeTask("wall-doors", 0, ("bug",))
    rec = run_generalize_task(task)["records"][0]
    assert rec["success"] and rec["ended_early"] == ""
