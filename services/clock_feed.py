"""The field's ``clock`` for the nav instances of one process: one subscription, fanned out.

The simulator publishes ``soccer/{field}/clock`` every tick (50 a second at 50 Hz); each
:class:`~services.nav.NavInstance` needs it (the tick period, lockstep or not).  One
:class:`ClockFeed` per nav process receives and decodes each clock message once and hands it to
every hosted instance in the order they were added, so a process hosting eleven robots decodes
50 clock messages a second instead of 550.  Each instance keeps what its own subscription gave
it: a clock message that does not decode is dropped and counted in *every* hosted instance's
drops (under the same reason); a handler that fails counts ``clock: handler error`` in its own
instance's drops only, and the other instances still get the message.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from functools import partial
from typing import Any

import zenoh

from schemas import keys
from services.transport import DropCounter, DropLog, call_each, declare_decoded_subscriber

__all__ = ["ClockFeed"]

log = logging.getLogger(__name__)

Handler = Callable[[str, dict[str, Any]], None]


class _EveryMember:
    """A drop counted in every member's counter (a :class:`~services.transport.DropSink`)."""

    def __init__(self, feed: ClockFeed) -> None:
        self._feed = feed

    def add(self, reason: str) -> str:
        counted = reason
        for _, drops in self._feed.members():
            counted = drops.add(reason)
        return counted


class ClockFeed:
    """One subscription to ``field_name``'s clock, handed to every added instance."""

    def __init__(self, session: zenoh.Session, field_name: str) -> None:
        self._lock = threading.Lock()
        self._members: dict[str, tuple[Handler, DropCounter]] = {}
        self._drop_log = DropLog(log)
        self._sub = declare_decoded_subscriber(
            session,
            keys.field_key(field_name, "clock"),
            "clock",
            self._on_clock,
            _EveryMember(self),
            name="clock",
        )

    def add(self, robot_id: str, handler: Handler, drops: DropCounter) -> None:
        """Hand ``robot_id``'s nav every clock message (``handler(key, msg)``); count its
        dropped clock messages in ``drops``."""
        with self._lock:
            self._members[robot_id] = (handler, drops)

    def remove(self, robot_id: str) -> None:
        with self._lock:
            self._members.pop(robot_id, None)

    def members(self) -> list[tuple[Handler, DropCounter]]:
        with self._lock:
            return list(self._members.values())

    def _on_clock(self, key: str, msg: dict[str, Any]) -> None:
        with self._lock:
            members = list(self._members.items())
        calls = ((f"nav {rid}", partial(h, key, msg), drops) for rid, (h, drops) in members)
        call_each(calls, "clock: handler error", self._drop_log, log)  # outside the lock

    def close(self) -> None:
        self._sub.undeclare()
