"""The peer table of a nav process: every other robot's latest ``pose`` on the field.

One :class:`PeerFeed` per nav process (shared by the :class:`~services.nav.NavInstance` objects
in it, so each pose is decoded once): it subscribes ``soccer/{field}/robot/*/pose``, keeps the
newest pose per robot (tick, time, position, velocity, covariance) and hands a robot its peers as
:class:`pfoa.Peer` through :func:`pfoa.peers.peers_from_estimates` — the same function, on the
same numbers, as the in-process runner, so a lockstep match over Zenoh plans on the same peers.

- The process's own robots get their own poses from the table too (:meth:`PeerFeed.add_own`):
  each pose is received and decoded once in the process; a malformed pose on a hosted robot's
  key is counted by that robot's nav, any other by the table, whose counts every hosted robot's
  nav publishes beside its own (``nav/status.dropped`` and its state reply) under reasons
  beginning ``peer table: `` (:meth:`PeerFeed.table_drops`): the same counts in each robot of
  the process, so a reader sums them once per process, not once per robot.
- Robots the scenario lists as scripted (movers) are not peers: they stay IR obstacles.
- A pose older than ``max_age_s`` (at the asking robot's pose time) or with a position σ above
  ``max_position_sigma_m`` is left out: that robot is then seen by IR only.
- Lockstep: the sim publishes every robot's tick-k pose before it waits for tick-k commands, so
  a nav plans tick k once it holds tick k of every *expected* peer (the scenario's other
  navigated robots) — :meth:`PeerFeed.ready`.  A peer that does not come within ``wait_s`` (wall
  clock) is given up on for that tick (counted as ``peers: late`` in that robot's nav's drops,
  which its ``nav/status`` and state reply publish), so a lost message costs one late tick, not
  a robot driving on its last command.

What one pose costs a process (with 22 robots on the field every process receives 1100 poses a
second): its decode and entry, and the listeners are called only when the pose can have made
some robot ready — when the lowest or second-lowest tick of the expected robots moved (a robot
waits for every expected robot but itself, so for the lowest tick of the others, which is one of
these two).  The peers handed out are built once per table state and asking time and shared by
the robots of the process (each gets the others': the same tuple :func:`peers_from_estimates`
builds for it, since a robot's peer does not depend on who asks).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any, NamedTuple

import zenoh

from pfoa.peers import Estimate, Peer, PeerParams, peers_from_estimates
from schemas import keys
from services.transport import DropCounter, DropLog, call_each, declare_decoded_subscriber

__all__ = ["TABLE_REASON", "PeerFeed", "PoseEntry"]

log = logging.getLogger(__name__)

# the table's own drops, as the hosted robots' navs publish them: this prefix, then the reason
TABLE_REASON = "peer table: "


class PoseEntry(NamedTuple):
    """The newest pose message of one robot, as published (a named tuple: built for each of
    the 1100 poses a second of a 22-robot field, cheaper than a frozen dataclass)."""

    tick: int
    time_s: float
    estimate: Estimate


def entry_from_msg(msg: dict[str, Any]) -> PoseEntry:
    """A decoded ``pose`` message → its entry (the floats as they travelled)."""
    t = float(msg["time_s"])
    est: Estimate = (
        float(msg["x_m"]),
        float(msg["y_m"]),
        float(msg["vx_mps"]),
        float(msg["vy_mps"]),
        list(map(float, msg["cov"])),
        t,
    )
    return PoseEntry(int(msg["tick"]), t, est)


class PeerFeed:
    """Every robot's newest pose on ``field``, and the peers of a robot from them."""

    def __init__(
        self,
        session: zenoh.Session,
        field_name: str,
        *,
        radius_m: float,
        params: PeerParams | None = None,
        scripted: Iterable[str] = (),
        expected: Iterable[str] = (),
        wait_s: float = 0.5,
        drops: DropCounter | None = None,
    ) -> None:
        self.field = field_name
        self.radius_m = float(radius_m)
        self.params = params or PeerParams()
        self.scripted = frozenset(scripted)
        self.expected = frozenset(expected) - self.scripted
        self.wait_s = float(wait_s)
        self.drops = drops or DropCounter()
        self._lock = threading.Lock()
        self._table: dict[str, PoseEntry] = {}
        # the listeners and where each one's failures count (add_listener)
        self._listeners: list[tuple[Callable[[], None], DropCounter]] = []
        self._drop_log = DropLog(log)
        # the process's own robots: their pose handler and drop counter (add_own)
        self._own: dict[str, tuple[Callable[[str, dict[str, Any]], None], DropCounter]] = {}
        self._waiting: dict[tuple[str, int], float] = {}  # (robot, tick) → when it began waiting
        # the expected robots' newest ticks, their lowest two (what readiness depends on)
        self._expected_ticks = dict.fromkeys(self.expected, -1)
        self._lowest2 = self._lowest_two()
        # the table's version (bumped by every pose) and the peers built from it: (version,
        # asking time) → every robot's peer, sorted by id
        self._version = 0
        self._shared: tuple[int, float, tuple[Peer, ...]] | None = None
        self._closed = threading.Event()
        self._sub = declare_decoded_subscriber(
            session,
            keys.robot_pattern(field_name, "pose"),
            "pose",
            self._on_pose,
            self._drops_for,
            name="peers",
        )
        # wakes the listeners while someone waits, so that a lost pose ends in wait_s
        self._ticker = threading.Thread(target=self._tick_loop, name="peers-wait", daemon=True)
        self._ticker.start()

    # -- Zenoh thread ----------------------------------------------------------------------
    def _drops_for(self, key: str) -> DropCounter:
        """A pose that does not decode (or whose own handler fails) on a robot of this process
        is counted by that robot's nav; any other robot's by the table."""
        own = self._own.get(key.split("/")[3])
        return self.drops if own is None else own[1]

    def _on_pose(self, key: str, msg: dict[str, Any]) -> None:
        rid = key.split("/")[3]
        own = self._own.get(rid)
        listeners = self._enter(rid, msg) if rid not in self.scripted else []
        try:
            if own is not None:
                own[0](key, msg)
        finally:
            self._wake(listeners)  # outside the lock: a listener takes its own

    def _wake(self, listeners: list[tuple[Callable[[], None], DropCounter]]) -> None:
        """Call every listener; one that fails is counted as ``peers: handler error`` in its
        own counter and does not keep the others from being called."""
        calls = (("peers", cb, drops) for cb, drops in listeners)
        call_each(calls, "peers: handler error", self._drop_log, log)

    def _enter(self, rid: str, msg: dict[str, Any]) -> list[tuple[Callable[[], None], DropCounter]]:
        """Put ``msg`` in the table; the listeners to call (none when nobody's readiness can
        have changed, see the module's docstring)."""
        entry = entry_from_msg(msg)
        with self._lock:
            self._table[rid] = entry  # the newest received (a restarted robot counts anew)
            self._version += 1
            if rid not in self._expected_ticks:
                return []  # no robot waits for it
            self._expected_ticks[rid] = entry.tick
            lowest2 = self._lowest_two()
            if lowest2 == self._lowest2:
                return []
            self._lowest2 = lowest2
            return list(self._listeners)

    def _lowest_two(self) -> tuple[int, ...]:
        """The two lowest ticks of the expected robots (fewer with fewer robots); ``sorted``
        (in C) over the 22 ticks of a full field costs less than ``heapq.nsmallest``."""
        return tuple(sorted(self._expected_ticks.values())[:2])

    def _tick_loop(self) -> None:
        period = max(0.01, self.wait_s / 4.0)
        while not self._closed.wait(period):
            with self._lock:
                listeners = list(self._listeners) if self._waiting else []
            self._wake(listeners)

    # -- navs ------------------------------------------------------------------------------
    def add_listener(self, cb: Callable[[], None], drops: DropCounter | None = None) -> None:
        """``cb()`` after every pose (and periodically while a robot waits): recheck
        :meth:`ready`.  A ``cb`` that raises is counted in ``drops`` (the table's by default)
        and the other listeners are still called."""
        with self._lock:
            self._listeners.append((cb, drops or self.drops))

    def add_own(
        self, robot_id: str, handler: Callable[[str, dict[str, Any]], None], drops: DropCounter
    ) -> None:
        """Hand ``robot_id``'s own poses to ``handler(key, msg)`` (a robot of this process: its
        nav needs no pose subscription of its own, so each pose is received and decoded once
        in the process); its malformed poses and ``handler``'s errors count in ``drops``."""
        with self._lock:
            self._own[robot_id] = (handler, drops)

    def remove_own(self, robot_id: str) -> None:
        with self._lock:
            self._own.pop(robot_id, None)

    def remove_listener(self, cb: Callable[[], None]) -> None:
        with self._lock:
            self._listeners = [(c, d) for c, d in self._listeners if c != cb]

    def ready(self, robot_id: str, tick: int) -> bool:
        """Whether ``robot_id`` may plan ``tick``: every expected peer's pose of tick ≥ ``tick``
        is here, or the wait for them has lasted ``wait_s`` (then the late tick is counted as
        ``peers: late`` by ``robot_id``'s nav when it is a robot of this process, else by the
        table)."""
        with self._lock:
            if not self._lowest2 or self._lowest2[0] >= tick:
                missing = []  # every expected robot is there
            else:
                ticks = self._expected_ticks
                missing = [p for p, k in ticks.items() if k < tick and p != robot_id]
            key = (robot_id, tick)
            if not missing:
                self._waiting.pop(key, None)
                return True
            now = time.monotonic()
            began = self._waiting.setdefault(key, now)
            if now - began < self.wait_s:
                return False
            del self._waiting[key]
            own = self._own.get(robot_id)
        # in the asking robot's nav's drops (published in its nav/status and state reply)
        (self.drops if own is None else own[1]).add("peers: late")
        log.warning("peers: %s tick %d: no pose of %s in time", robot_id, tick, sorted(missing))
        return True

    def peers_for(self, robot_id: str, now_s: float) -> tuple[Peer, ...]:
        """The peers of ``robot_id`` at its pose time ``now_s`` (sorted by id): what
        :func:`peers_from_estimates` gives it on the table, built once for every robot of the
        table and shared while the table and ``now_s`` stay the same."""
        with self._lock:
            shared = self._shared
            if shared is None or shared[0] != self._version or shared[1] != now_s:
                est = {rid: e.estimate for rid, e in self._table.items()}
                # no robot's id is empty (schemas.keys): "" asks for every robot's peer
                everyone = peers_from_estimates("", est, now_s, self.radius_m, self.params)
                shared = self._shared = (self._version, now_s, everyone)
        return tuple(p for p in shared[2] if p.id != robot_id)

    def snapshot(self) -> dict[str, dict[str, float]]:
        """Per robot: tick and time of its newest pose (for state queries)."""
        with self._lock:
            return {rid: {"tick": e.tick, "time_s": e.time_s} for rid, e in self._table.items()}

    def table_drops(self) -> dict[str, int]:
        """The table's own drop counts (poses of robots this process does not host that did
        not decode or whose handling failed), each reason prefixed with :data:`TABLE_REASON`:
        what every hosted robot's nav publishes beside its own counts, so that they can be
        read (nothing else publishes them)."""
        return {TABLE_REASON + reason: n for reason, n in self.drops.snapshot().items()}

    def close(self) -> None:
        self._closed.set()
        self._sub.undeclare()
        self._ticker.join(timeout=1.0)
