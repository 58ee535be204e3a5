"""services.sim_commands: the lockstep wait, the realtime watchdog and the per-robot counters,
fed by hand (no Zenoh)."""

from __future__ import annotations

import threading
import time

from services.lifecycle import StopFlag
from services.sim_commands import CommandInbox, LockstepSource, RealtimeSource, SimCounters
from sim.loop import ZERO_WHEELS, Frame
from sim.scenario import RobotSpec

DT = 0.05
B1 = RobotSpec(id="b1", start=(0.0, 0.0, 0.0), goal=(1.0, 0.0), planner="pfoa")
Y1 = RobotSpec(id="y1", start=(0.0, 1.0, 0.0), goal=(1.0, 1.0), planner="pfoa")


def _frame(tick: int) -> Frame:
    return Frame(tick, tick * DT, {}, [], {})


def _wheels(inbox: CommandInbox, rid: str, tick: int, w: float, cv: float | None = None) -> None:
    msg: dict[str, object] = {"tick": tick, "wheel_speeds_radps": [w, -w, 0.5 * w]}
    if cv is not None:
        msg["cv_self"] = cv
    inbox.on_wheels(f"soccer/field0/robot/{rid}/cmd/wheels", msg)


def test_lockstep_holds_a_late_robots_last_command_and_counts_it() -> None:
    inbox, counters = CommandInbox(), SimCounters(["b1", "y1", "m1"])
    src = LockstepSource(inbox, counters, DT, timeout_s=0.05)
    _wheels(inbox, "b1", 2, 1.0)
    _wheels(inbox, "y1", 2, 2.0)
    _wheels(inbox, "b1", 3, 3.0, cv=0.4)
    t0 = time.monotonic()
    got = src.commands(_frame(3), [B1, Y1])
    assert time.monotonic() - t0 >= 0.05  # waited for y1 to the timeout
    assert got.wheels == {"b1": (3.0, -3.0, 1.5), "y1": (2.0, -2.0, 1.0)}  # y1's held
    assert got.cv_self == {"b1": 0.4}
    assert counters.totals("late_commands") == {"y1": 1}
    assert counters.robots["b1"].wheels_applied_radps == (3.0, -3.0, 1.5)
    # a robot that never sent anything gets zero wheel speeds, and no command age
    got = src.commands(_frame(4), [B1, Y1])
    assert counters.totals("late_commands") == {"b1": 1, "y1": 2}
    inbox.latest.pop("y1")
    got = src.commands(_frame(5), [Y1])
    assert got.wheels == {"y1": ZERO_WHEELS}
    assert counters.robots["y1"].command_age_s is None
    assert counters.totals("watchdog_stops") == {}  # no watchdog in lockstep


def test_lockstep_wait_is_woken_once_by_the_last_awaited_answer() -> None:
    """The loop's wait is woken when the last robot it waits for answers its tick — not by
    each answer, an older tick's, or a robot it does not wait for."""
    inbox = CommandInbox()
    notified: list[int] = []
    notify_all = inbox.cond.notify_all

    def counting_notify_all() -> None:
        notified.append(1)
        notify_all()

    inbox.cond.notify_all = counting_notify_all  # type: ignore[method-assign]
    _wheels(inbox, "b1", 6, 1.0)  # before anyone waits: no wake-up
    got: list[set[str]] = []
    waiter = threading.Thread(
        target=lambda: got.append(inbox.wait_tick(["b1", "y1", "b2"], 7, 10.0))
    )
    waiter.start()
    deadline = time.monotonic() + 5.0
    while inbox._awaited is None and time.monotonic() < deadline:
        time.sleep(0.001)
    assert inbox._awaited == (7, {"b1", "y1", "b2"})
    _wheels(inbox, "y1", 6, 1.0)  # an older tick
    _wheels(inbox, "m1", 7, 1.0)  # not awaited
    _wheels(inbox, "b1", 7, 1.0)
    _wheels(inbox, "y1", 7, 1.0)
    assert notified == [] and waiter.is_alive()
    _wheels(inbox, "b2", 8, 1.0)  # a later tick answers this one too
    waiter.join(5.0)
    assert not waiter.is_alive() and got == [set()]
    assert notified == [1]
    assert inbox._awaited is None
    _wheels(inbox, "b1", 8, 1.0)  # nobody waits
    assert notified == [1]


def _realtime(realtime_factor: float) -> tuple[CommandInbox, SimCounters, RealtimeSource]:
    inbox, counters = CommandInbox(), SimCounters(["b1"])
    src = RealtimeSource(
        inbox,
        counters,
        DT,
        watchdog_s=0.25,
        realtime_factor=realtime_factor,
        stop=StopFlag(install_signals=False),
    )
    return inbox, counters, src


def test_realtime_watchdog_stops_a_stale_robot_once_and_a_fresh_command_restarts_it() -> None:
    inbox, counters, src = _realtime(1.0)
    src.t_wall0 = time.monotonic() - 1000.0  # every tick is already due: no wait
    t_sent = time.monotonic()
    _wheels(inbox, "b1", 0, 1.0)
    assert src.commands(_frame(0), [B1]).wheels == {"b1": (1.0, -1.0, 0.5)}
    fresh = [time.monotonic() - t_sent]  # the most the applied commands' ages can be
    assert not counters.robots["b1"].watchdog_stopped
    # 0.21 s old: it would be 0.26 s old before the next tick → not applied
    tick, w, _ = inbox.latest["b1"]
    t_set = time.monotonic()
    inbox.latest["b1"] = (tick, w, t_set - 0.21)
    assert src.commands(_frame(1), [B1]).wheels == {"b1": ZERO_WHEELS}
    waited = time.monotonic() - t_set  # the age it had at the stop is 0.21 s + at most this
    assert src.commands(_frame(2), [B1]).wheels == {"b1": ZERO_WHEELS}
    c = counters.robots["b1"]
    assert c.watchdog_stopped and c.watchdog_stops == 1  # one stop, however long it lasts
    assert c.watchdog_stopped_after_s is not None
    assert 0.21 <= c.watchdog_stopped_after_s <= 0.21 + waited
    # tick 1 was due ≈ 1000 s before it ran: the stop records how late its tick was
    assert c.watchdog_stop_tick_late_s is not None
    assert 999.0 < c.watchdog_stop_tick_late_s < 1000.0
    t_sent = time.monotonic()
    _wheels(inbox, "b1", 3, 2.0)
    assert src.commands(_frame(3), [B1]).wheels == {"b1": (2.0, -2.0, 1.0)}
    fresh.append(time.monotonic() - t_sent)
    assert not c.watchdog_stopped and c.watchdog_stops == 1
    assert c.max_applied_command_age_s <= max(fresh)  # the 0.21 s old one was not applied
    reply = counters.state_reply("b1", arrived=False)
    assert reply is None  # no truth published yet
    c.truth = {"id": "b1", "x_m": 0.0}
    reply = counters.state_reply("b1", arrived=True)
    assert reply is not None
    assert reply["arrived"] and reply["watchdog_stops"] == 1 and not reply["watchdog_stopped"]
    assert reply["wheels_applied_radps"] == [2.0, -2.0, 1.0]
    assert reply["watchdog_stop_tick_late_s"] == c.watchdog_stop_tick_late_s
    lateness = src.tick_lateness()
    assert lateness["ticks"] == 4 and 999.0 < lateness["max_s"] < 1000.0


def test_realtime_ticks_run_at_their_time_or_late_and_the_lateness_is_measured() -> None:
    _, _, src = _realtime(2.0)  # a tick every DT / 2 wall seconds
    src.start()
    for tick in range(3):
        src.commands(_frame(tick), [B1])
        # never before the tick's wall-clock time (the end of its control period)
        assert time.monotonic() >= src.t_wall0 + (tick + 1) * DT / 2.0
    lateness = src.tick_lateness()
    assert lateness["ticks"] == 3
    assert 0.0 <= lateness["mean_s"] <= lateness["max_s"]
    time.sleep(0.1)  # tick 3 is due 0.1 s after the start: after this sleep it runs late
    t_before = time.monotonic()
    src.commands(_frame(3), [B1])
    late_at_least = t_before - (src.t_wall0 + 4 * DT / 2.0)
    assert src.tick_lateness()["max_s"] >= late_at_least > 0.0


def test_realtime_waits_for_the_ticks_wall_clock_end() -> None:
    inbox, counters = CommandInbox(), SimCounters(["b1"])
    src = RealtimeSource(
        inbox,
        counters,
        DT,
        watchdog_s=0.25,
        realtime_factor=2.0,
        stop=StopFlag(install_signals=False),
    )
    src.start()
    t0 = src.t_wall0
    src.commands(_frame(3), [B1])  # tick 3 ends at 0.2 sim s = 0.1 wall s at 2×
    assert time.monotonic() - t0 >= 0.1


def test_realtime_watchdog_looks_one_wall_clock_period_ahead_at_any_factor() -> None:
    """At half speed the next tick is 2 × DT of wall time away: a command 0.16 s old would be
    0.26 s old by then (the watchdog is 0.25 s), so it is not applied (it was, looking one DT
    of wall time ahead); at twice the speed a 0.21 s old one still is (0.235 s by then)."""
    for factor, age, applied in ((0.5, 0.16, False), (2.0, 0.21, True)):
        inbox, counters, src = _realtime(factor)
        src.t_wall0 = time.monotonic() - 1000.0  # every tick is already due: no wait
        _wheels(inbox, "b1", 0, 1.0)
        tick, w, _ = inbox.latest["b1"]
        inbox.latest["b1"] = (tick, w, time.monotonic() - age)
        got = src.commands(_frame(0), [B1]).wheels["b1"]
        assert (got != ZERO_WHEELS) is applied, (factor, got)
        assert counters.robots["b1"].watchdog_stopped is not applied
