"""The clock of a nav process over real Zenoh: one subscription, handed to every hosted instance.

Each instance must keep what a clock subscription of its own gave it: every clock message (in
order), a malformed one counted once in *each* instance's drops, a failing handler counted in
its own instance's only.
"""

from __future__ import annotations

import time
from typing import Any

import zenoh

import schemas
from pfoa import make_planner
from schemas import keys
from services.clock_feed import ClockFeed
from services.nav import NavInstance
from services.transport import DropCounter
from tests.services.helpers import wait_until

FIELD = "field0"
_ENC = zenoh.Encoding("application/msgpack")
_BAD = b"\xc1 not msgpack"
_MALFORMED = "clock: <payload>: malformed"


def _clock(tick: int, dt_s: float, mode: str) -> dict[str, Any]:
    return {"tick": tick, "time_s": tick * dt_s, "dt_s": dt_s, "mode": mode}


def _put(session: zenoh.Session, msg: dict[str, Any] | bytes) -> None:
    payload = msg if isinstance(msg, bytes) else schemas.encode("clock", msg)
    session.put(keys.field_key(FIELD, "clock"), payload, encoding=_ENC)


def test_feed_hands_every_member_each_clock_and_counts_drops_per_member(
    client_session: zenoh.Session,
) -> None:
    feed = ClockFeed(client_session, FIELD)
    got: dict[str, list[int]] = {"b1": [], "b2": [], "b3": []}
    drops = {rid: DropCounter() for rid in got}

    def handler(rid: str) -> Any:
        def on_clock(key: str, msg: dict[str, Any]) -> None:
            assert key == keys.field_key(FIELD, "clock")
            got[rid].append(msg["tick"])
            if rid == "b2" and msg["tick"] == 2:
                raise RuntimeError("b2's handler fails on tick 2")

        return on_clock

    for rid in got:
        feed.add(rid, handler(rid), drops[rid])
    try:
        time.sleep(0.3)  # the subscription reaches the router
        for tick in range(1, 4):
            _put(client_session, _clock(tick, 0.02, "lockstep"))
        assert wait_until(lambda: all(len(v) == 3 for v in got.values()), 5.0), got
        assert got == {rid: [1, 2, 3] for rid in got}  # the others got tick 2 and 3 too
        assert drops["b2"].snapshot() == {"clock: handler error": 1}
        assert drops["b1"].total == drops["b3"].total == 0
        _put(client_session, _BAD)  # decoded once, counted in every member's drops
        assert wait_until(lambda: drops["b1"].total == 1 and drops["b3"].total == 1, 5.0)
        assert drops["b1"].snapshot() == drops["b3"].snapshot() == {_MALFORMED: 1}
        assert drops["b2"].snapshot() == {"clock: handler error": 1, _MALFORMED: 1}
        feed.remove("b3")
        _put(client_session, _clock(4, 0.02, "lockstep"))
        _put(client_session, _BAD)
        assert wait_until(lambda: got["b1"][-1] == 4 and drops["b1"].total == 2, 5.0)
        assert got["b3"] == [1, 2, 3] and drops["b3"].total == 1
    finally:
        feed.close()


def test_navs_sharing_a_clock_feed_behave_as_with_their_own_subscription(
    client_session: zenoh.Session,
) -> None:
    """Two navs on one feed and one on a subscription of its own: the same tick period and
    mode, and a malformed clock counted once by each (none subscribes the clock twice)."""
    feed = ClockFeed(client_session, FIELD)
    planner = make_planner("pfoa")
    navs = [
        NavInstance(client_session, FIELD, rid, planner, "pfoa", clock_feed=feed)
        for rid in ("b1", "b2")
    ]
    navs.append(NavInstance(client_session, FIELD, "b3", planner, "pfoa"))
    try:
        time.sleep(0.3)  # the subscriptions reach the router
        _put(client_session, _clock(7, 0.02, "lockstep"))

        def settled() -> bool:
            return all(n._dt_s == 0.02 and n._lockstep for n in navs)

        assert wait_until(settled, 5.0), [(n._dt_s, n._lockstep) for n in navs]
        _put(client_session, _clock(8, 0.05, "realtime"))
        assert wait_until(lambda: all(not n._lockstep and n._dt_s == 0.05 for n in navs), 5.0)
        _put(client_session, _BAD)
        assert wait_until(lambda: all(n.drops.total == 1 for n in navs), 5.0)
        time.sleep(0.2)  # a second subscription would count it again by now
        assert [n.drops.snapshot() for n in navs] == [{_MALFORMED: 1}] * 3
        closed = navs.pop(0)
        closed.close()  # a closed nav leaves the feed; the other still gets the clock
        _put(client_session, _BAD)
        assert wait_until(lambda: navs[0].drops.total == 2, 5.0)
        assert closed.drops.total == 1
    finally:
        for n in navs:
            n.close()
        feed.close()
