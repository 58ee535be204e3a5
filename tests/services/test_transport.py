"""services.transport: where a session listens (make_config); MatchingFlag over Zenoh."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
import zenoh

from services.transport import (
    MatchingFlag,
    ZenohEndpoints,
    declare_msgpack_publisher,
    make_config,
)
from tests.services.helpers import wait_until


def _listen(ep: ZenohEndpoints) -> object:
    return json.loads(make_config(ep).get_json("listen/endpoints"))


@pytest.mark.parametrize(
    "router", ["tcp/127.0.0.1:7447", "tcp/localhost:7447", "tls/127.0.0.1:7447", "tcp/[::1]:7447"]
)
def test_a_peer_of_a_loopback_router_listens_on_loopback_only(router: str) -> None:
    # the default (tcp/[::]:0) would let gossip link peers over a LAN address
    assert _listen(ZenohEndpoints(mode="peer", connect=(router,))) == ["tcp/127.0.0.1:0"]


def test_a_peer_of_a_remote_router_keeps_zenohs_default() -> None:
    got = _listen(ZenohEndpoints(mode="peer", connect=("tcp/192.168.1.10:7447",)))
    assert got == {"router": ["tcp/[::]:7447"], "peer": ["tcp/[::]:0"]}


def test_a_mixed_connect_list_keeps_zenohs_default() -> None:
    ep = ZenohEndpoints(mode="peer", connect=("tcp/127.0.0.1:7447", "tcp/10.0.0.2:7447"))
    assert isinstance(_listen(ep), dict)


def test_explicit_listen_and_config_file_listen_win(tmp_path: Path) -> None:
    ep = ZenohEndpoints(mode="peer", connect=("tcp/127.0.0.1:1",), listen=("tcp/127.0.0.1:9",))
    assert _listen(ep) == ["tcp/127.0.0.1:9"]
    conf = tmp_path / "peer.json5"
    conf.write_text('{ mode: "peer", listen: { endpoints: ["tcp/127.0.0.1:8"] } }')
    ep = ZenohEndpoints(mode="peer", connect=("tcp/127.0.0.1:1",), config_file=conf)
    assert _listen(ep) == ["tcp/127.0.0.1:8"]


def test_clients_do_not_listen() -> None:
    got = _listen(ZenohEndpoints(mode="client", connect=("tcp/127.0.0.1:7447",)))
    assert isinstance(got, dict)  # untouched: a client opens no listener whatever it says


def test_a_bad_mode_is_refused() -> None:
    with pytest.raises(ValueError, match="zenoh mode"):
        make_config(ZenohEndpoints(mode="server"))


def test_drop_counter_is_bounded_and_counts_everything() -> None:
    from services.transport import DropCounter

    drops = DropCounter(max_reasons=8, max_reason_chars=30)
    for i in range(1000):
        drops.add(f"r{i}")
    drops.add("x" * 31)
    snap = drops.snapshot()
    assert len(snap) == 8 and snap["other"] == 1000 - 7 + 1
    assert drops.total == 1001
    assert drops.add("r3") == "r3"  # a reason already counted keeps its own line


def test_drop_warnings_are_rate_limited_to_a_summary_per_key_and_reason(
    caplog: pytest.LogCaptureFixture,
) -> None:
    import logging

    from services.transport import DropLog

    logger = logging.getLogger("test.droplog")
    dl = DropLog(logger, interval_s=3600.0)
    with caplog.at_level(logging.WARNING, logger="test.droplog"):
        for _ in range(500):
            dl.drop("nav b1: ", "soccer/field0/robot/b1/ir", "ir: ranges_m[]: range")
        dl.drop("nav b1: ", "soccer/field0/robot/b1/pose", "pose: x_m: type")
    assert len(caplog.records) == 2  # one per (key, reason), not 501
    dl2 = DropLog(logger, interval_s=0.0)
    with caplog.at_level(logging.WARNING, logger="test.droplog"):
        caplog.clear()
        dl2.drop("", "k", "r")
        dl2._pending[("k", "r")] = (dl2._pending[("k", "r")][0], 41)
        dl2.drop("", "k", "r")
    assert "dropped 42 more" in caplog.records[-1].getMessage()


def test_matching_flag_follows_subscribers_over_zenoh(
    router_endpoint: str, client_session: zenoh.Session
) -> None:
    """A MatchingFlag turns true when a subscriber of another session reaches the publisher and
    false when it leaves, without anyone asking the session; refresh() reads it at once."""
    conf = make_config(ZenohEndpoints(mode="peer", connect=(router_endpoint,)))
    with zenoh.open(conf) as other:
        pub = declare_msgpack_publisher(client_session, "soccer/field0/robot/b1/imu")
        flag = MatchingFlag(pub)
        try:
            assert not flag.matching and not flag.refresh()
            sub = other.declare_subscriber("soccer/field0/robot/*/imu", lambda s: None)
            assert wait_until(lambda: flag.matching, 10.0)
            assert flag.refresh()
            sub.undeclare()
            assert wait_until(lambda: not flag.matching, 10.0)
            assert not flag.refresh()
        finally:
            flag.close()
            pub.undeclare()


class _FakeStatus:
    def __init__(self, matching: bool) -> None:
        self.matching = matching


class _FakePublisher:
    """A publisher whose matching status is set by the test; its listener is never called."""

    def __init__(self, matching: bool) -> None:
        self.status = _FakeStatus(matching)
        self.undeclared = 0

    @property
    def matching_status(self) -> _FakeStatus:
        return self.status

    def declare_matching_listener(self, handler: object) -> _FakePublisher:
        return self

    def undeclare(self) -> None:
        self.undeclared += 1


def test_refresh_raises_the_flag_but_never_lowers_what_the_listener_said() -> None:
    """The listener runs on Zenoh's thread: a status it wrote after refresh() read the session
    must survive refresh()'s write (a stale False would drop every message)."""
    pub = _FakePublisher(matching=False)
    flag = MatchingFlag(pub)  # type: ignore[arg-type]
    assert flag.matching is False
    flag._on_status(_FakeStatus(True))  # type: ignore[arg-type]  # a subscriber matched meanwhile
    assert flag.refresh() is True and flag.matching is True
    pub.status = _FakeStatus(True)
    flag.matching = False
    assert flag.refresh() is True  # the session says someone listens: raised
    flag.close()
    assert pub.undeclared == 1


def test_call_each_counts_a_failure_in_its_own_drops_and_calls_the_rest() -> None:
    """Three receivers of one message, the second failing: the first and third are called,
    the failure is counted once under the reason in the second's counter only, and a second
    failure within the log interval is counted but not logged again."""
    import logging

    from services.transport import DropCounter, DropLog, call_each

    called: list[str] = []

    def ok(name: str) -> Callable[[], None]:
        return lambda: called.append(name)

    def fails() -> None:
        raise RuntimeError("boom")

    a, b, c = DropCounter(), DropCounter(), DropCounter()
    drop_log = DropLog(logging.getLogger("test"))
    calls = [("nav a", ok("a"), a), ("nav b", fails, b), ("nav c", ok("c"), c)]
    call_each(calls, "clock: handler error", drop_log, logging.getLogger("test"))
    call_each(calls, "clock: handler error", drop_log, logging.getLogger("test"))
    assert called == ["a", "c", "a", "c"]
    assert b.snapshot() == {"clock: handler error": 2}
    assert a.snapshot() == {} and c.snapshot() == {}
    assert drop_log.lines == 1
