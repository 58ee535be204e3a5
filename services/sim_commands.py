"""The simulator service's command sources: wheel commands from the nav services over Zenoh.

Both feed :class:`sim.loop.TickLoop` (the same loop the in-process runner runs):

- :class:`LockstepSource` — after the tick's messages are published, wait (bounded by
  ``command_timeout_s``) until every robot the loop asks for has answered this tick (the
  navigated robots not arrived; every navigated one when the scenario holds arrived robots);
  a late robot is counted (``late_commands``) and its last command held.  Same scenario and
  seed → the same results as the in-process runner.
- :class:`RealtimeSource` — wait for the tick's wall-clock time; the watchdog does not apply a
  command that would be older than ``watchdog_s`` before the next tick (the robot gets zero
  wheel speeds, counted in ``watchdog_stops``), so no robot runs on a command older than
  ``watchdog_s``.  A tick runs at its wall-clock time or late (a loaded machine): how late is
  measured, so a stop's command age (at most ``watchdog_s`` plus its tick's lateness) can be
  checked against it.

:class:`CommandInbox` holds the latest ``cmd/wheels`` per robot (the subscriber's callback
writes it); :class:`RobotCounters` is what the service knows of one robot (the ``state``
reply, the counts in ``sim_stats.json``), kept in a :class:`SimCounters` under one lock.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections.abc import Iterable, Sequence
from typing import Any

from services.lifecycle import StopFlag
from sim.loop import ZERO_WHEELS, Frame, TickCommands, Wheels
from sim.scenario import RobotSpec

__all__ = [
    "CommandInbox",
    "LockstepSource",
    "RealtimeSource",
    "RobotCounters",
    "SimCounters",
]

log = logging.getLogger("services.sim_service")


class CommandInbox:
    """Latest wheel command per robot, with the tick it answers and when it arrived."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.latest: dict[str, tuple[int, Wheels, float]] = {}
        self.cv_self: dict[tuple[str, int], float] = {}
        # while wait_tick waits: the tick and the robots that have not answered it yet
        self._awaited: tuple[int, set[str]] | None = None

    def on_wheels(self, key: str, msg: dict[str, Any]) -> None:
        rid = key.split("/")[3]
        w = msg["wheel_speeds_radps"]
        cv = msg.get("cv_self")
        tick = int(msg["tick"])
        with self.cond:
            if cv is not None:
                self.cv_self[(rid, tick)] = float(cv)
            self.latest[rid] = (tick, (float(w[0]), float(w[1]), float(w[2])), time.monotonic())
            awaited = self._awaited
            if awaited is None or tick < awaited[0] or rid not in awaited[1]:
                return  # nobody waits for it (in realtime nobody waits at all)
            awaited[1].discard(rid)
            if not awaited[1]:  # the last one: wake the loop (once a tick, not per robot)
                self.cond.notify_all()

    def wait_tick(self, robots: Iterable[str], tick: int, timeout_s: float) -> set[str]:
        """Wait until every robot has answered ``tick``; return the late ones."""
        want = set(robots)
        deadline = time.monotonic() + timeout_s
        with self.cond:
            try:
                while True:
                    late = {r for r in want if self.latest.get(r, (-1,))[0] < tick}
                    remaining = deadline - time.monotonic()
                    if not late or remaining <= 0:
                        return late
                    self._awaited = (tick, set(late))
                    self.cond.wait(remaining)
            finally:
                self._awaited = None


@dataclasses.dataclass
class RobotCounters:
    """What the simulator knows of one robot beyond the world: the last truth it published,
    the command it applied and the counts of the timing rules."""

    truth: dict[str, Any] | None = None  # the robot's entry of the last truth message
    wheels_applied_radps: Wheels = ZERO_WHEELS
    command_age_s: float | None = None  # age of the applied command when applied
    late_commands: int = 0  # lockstep: ticks it missed
    watchdog_stopped: bool = False  # realtime: stopped now
    watchdog_stops: int = 0
    watchdog_stopped_after_s: float | None = None  # command age at the last stop
    watchdog_stop_tick_late_s: float | None = None  # how late the tick of the last stop ran
    max_applied_command_age_s: float = 0.0


class SimCounters:
    """A :class:`RobotCounters` per robot, read by the query thread, written by the loop."""

    def __init__(self, robot_ids: Iterable[str]) -> None:
        self.lock = threading.Lock()
        self.robots: dict[str, RobotCounters] = {rid: RobotCounters() for rid in robot_ids}

    def state_reply(self, rid: str, arrived: bool) -> dict[str, Any] | None:
        """The body of robot ``rid``'s ``state`` reply (source "sim"); None before tick 0."""
        with self.lock:
            c = dataclasses.replace(self.robots[rid])
        if c.truth is None:
            return None
        return {
            "source": "sim",
            "robot": rid,
            "truth": c.truth,
            "arrived": arrived,
            "late_commands": c.late_commands,
            "wheels_applied_radps": list(c.wheels_applied_radps),
            "command_age_s": c.command_age_s,
            "watchdog_stopped": c.watchdog_stopped,
            "watchdog_stops": c.watchdog_stops,
            "watchdog_stopped_after_s": c.watchdog_stopped_after_s,
            "watchdog_stop_tick_late_s": c.watchdog_stop_tick_late_s,
            "max_applied_command_age_s": c.max_applied_command_age_s,
        }

    def totals(self, name: str) -> dict[str, int]:
        """The non-zero count ``name`` (``late_commands``, ``watchdog_stops``) per robot."""
        with self.lock:
            return {rid: getattr(c, name) for rid, c in self.robots.items() if getattr(c, name)}


class _ZenohSource:
    """Applies the latest command of every robot the loop asks for (the two timing modes' shared
    part)."""

    watchdog_s: float | None = None  # None: no watchdog (lockstep)

    def __init__(self, inbox: CommandInbox, counters: SimCounters, control_dt_s: float) -> None:
        self.inbox = inbox
        self.counters = counters
        self.control_dt_s = control_dt_s

    def _tick_late_s(self, frame: Frame, now: float) -> float | None:
        """How late past its wall-clock time tick ``frame`` is applied (None: no schedule)."""
        return None

    @property
    def _period_s(self) -> float:
        """Wall-clock seconds from one tick to the next (what the watchdog looks ahead)."""
        return self.control_dt_s

    def _apply(self, frame: Frame, active: Sequence[RobotSpec]) -> TickCommands:
        now = time.monotonic()
        late_s = self._tick_late_s(frame, now)
        out = TickCommands()
        with self.inbox.cond:
            for r in active:
                entry = self.inbox.latest.get(r.id)
                age = None if entry is None else now - entry[2]
                stale = age is None or (
                    self.watchdog_s is not None and age + self._period_s > self.watchdog_s
                )
                out.wheels[r.id] = ZERO_WHEELS if stale or entry is None else entry[1]
                self._count(r.id, out.wheels[r.id], age, stale, late_s)
                cv = self.inbox.cv_self.pop((r.id, frame.tick), None)
                if cv is not None:
                    out.cv_self[r.id] = cv
        return out

    def _count(
        self, rid: str, wheels: Wheels, age: float | None, stale: bool, late_s: float | None
    ) -> None:
        with self.counters.lock:
            c = self.counters.robots[rid]
            if stale and age is not None and not c.watchdog_stopped:
                c.watchdog_stopped = True
                c.watchdog_stops += 1
                c.watchdog_stopped_after_s = age
                c.watchdog_stop_tick_late_s = late_s
                log.warning("sim: watchdog stopped %s (command %.3f s old)", rid, age)
            elif not stale and age is not None:
                c.watchdog_stopped = False
                c.max_applied_command_age_s = max(c.max_applied_command_age_s, age)
            c.wheels_applied_radps = wheels
            c.command_age_s = age


class LockstepSource(_ZenohSource):
    """Wait (≤ ``timeout_s``) for this tick's command of every robot asked for, then apply."""

    def __init__(
        self, inbox: CommandInbox, counters: SimCounters, control_dt_s: float, timeout_s: float
    ) -> None:
        super().__init__(inbox, counters, control_dt_s)
        self.timeout_s = timeout_s

    def commands(self, frame: Frame, active: Sequence[RobotSpec]) -> TickCommands:
        late = self.inbox.wait_tick([r.id for r in active], frame.tick, self.timeout_s)
        if late:
            with self.counters.lock:
                for rid in late:
                    self.counters.robots[rid].late_commands += 1
            log.warning(
                "sim: tick %d: late commands from %s (held)", frame.tick, ", ".join(sorted(late))
            )
        return self._apply(frame, active)


class RealtimeSource(_ZenohSource):
    """Wait until the tick's end in wall-clock time (``realtime_factor`` sim s per wall s),
    then apply the latest commands through the watchdog."""

    def __init__(
        self,
        inbox: CommandInbox,
        counters: SimCounters,
        control_dt_s: float,
        *,
        watchdog_s: float,
        realtime_factor: float,
        stop: StopFlag,
    ) -> None:
        super().__init__(inbox, counters, control_dt_s)
        self.watchdog_s = watchdog_s
        self.realtime_factor = realtime_factor
        self.stop = stop
        self.t_wall0 = time.monotonic()  # sim time 0; reset by start()
        self.max_tick_late_s = 0.0  # the latest any tick was applied past its wall-clock time
        self.sum_tick_late_s = 0.0
        self.ticks = 0

    def start(self) -> None:
        self.t_wall0 = time.monotonic()

    @property
    def _period_s(self) -> float:
        return self.control_dt_s / self.realtime_factor  # a control period of wall-clock time

    def _due(self, frame: Frame) -> float:
        """Tick ``frame``'s wall-clock time (monotonic): the end of its control period."""
        return self.t_wall0 + (frame.time_s + self.control_dt_s) / self.realtime_factor

    def _tick_late_s(self, frame: Frame, now: float) -> float:
        late = max(0.0, now - self._due(frame))
        self.max_tick_late_s = max(self.max_tick_late_s, late)
        self.sum_tick_late_s += late
        self.ticks += 1
        return late

    def tick_lateness(self) -> dict[str, float | int]:
        """How late the ticks were applied past their wall-clock times (``sim_stats.json``)."""
        mean = self.sum_tick_late_s / self.ticks if self.ticks else 0.0
        return {"ticks": self.ticks, "max_s": self.max_tick_late_s, "mean_s": mean}

    def commands(self, frame: Frame, active: Sequence[RobotSpec]) -> TickCommands:
        # never before the tick's time (an Event's wait may wake early): a tick is on time or late
        due = self._due(frame)
        while (left := due - time.monotonic()) > 0 and not self.stop.wait(left):
            pass
        return self._apply(frame, active)
