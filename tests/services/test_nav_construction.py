"""A nav instance (and a nav process's set of them) is built all or nothing.

A session that records what is declared through it fails one chosen declaration: whatever the
instance had already declared or registered must be undone, and the error must propagate.  The
declarations themselves are real Zenoh ones on loopback, so an undone queryable really stops
answering.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import pytest
import zenoh

import services.nav as nav_module
from pfoa import make_planner
from schemas import keys
from services.clock_feed import ClockFeed
from services.nav import NavConfig, NavInstance, build_instances
from services.peers import PeerFeed
from services.transport import ZenohEndpoints

FIELD = "field0"


class _Entity:
    """A declared Zenoh entity that remembers whether it was undeclared."""

    def __init__(self, kind: str, inner: Any) -> None:
        self.kind, self.inner, self.undeclared = kind, inner, False

    def undeclare(self) -> None:
        self.inner.undeclare()
        self.undeclared = True

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


class _Recording:
    """A session that records every publisher, subscriber, queryable and liveliness token
    declared through it, and raises on the ``fail`` one (kind, 1-based count of that kind)."""

    def __init__(self, session: zenoh.Session, fail: tuple[str, int] | None) -> None:
        self.session, self.fail = session, fail
        self.made: list[_Entity] = []
        self._counts: Counter[str] = Counter()

    def _declare(self, kind: str, declare: Any, *args: Any, **kwargs: Any) -> _Entity:
        self._counts[kind] += 1
        if (kind, self._counts[kind]) == self.fail:
            raise RuntimeError(f"{kind} {self._counts[kind]} cannot be declared")
        entity = _Entity(kind, declare(*args, **kwargs))
        self.made.append(entity)
        return entity

    def declare_publisher(self, *args: Any, **kwargs: Any) -> _Entity:
        return self._declare("publisher", self.session.declare_publisher, *args, **kwargs)

    def declare_subscriber(self, *args: Any, **kwargs: Any) -> _Entity:
        return self._declare("subscriber", self.session.declare_subscriber, *args, **kwargs)

    def declare_queryable(self, *args: Any, **kwargs: Any) -> _Entity:
        return self._declare("queryable", self.session.declare_queryable, *args, **kwargs)

    def liveliness(self) -> Any:
        outer = self

        class _Liveliness:
            def declare_token(self, *args: Any, **kwargs: Any) -> _Entity:
                declare = outer.session.liveliness().declare_token
                return outer._declare("token", declare, *args, **kwargs)

        return _Liveliness()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.session, name)


def _state_replies(session: zenoh.Session, rid: str) -> list[Any]:
    key = keys.robot_key(FIELD, rid, "robot_state")
    return [r for r in session.get(key, timeout=1.0) if r.ok is not None]


@pytest.mark.parametrize(
    "fail", [("publisher", 2), ("subscriber", 2), ("queryable", 1), ("token", 1)]
)
def test_a_failed_construction_undoes_every_declaration_and_registration(
    client_session: zenoh.Session, fail: tuple[str, int]
) -> None:
    clock = ClockFeed(client_session, FIELD)
    feed = PeerFeed(client_session, FIELD, radius_m=0.2)
    recording = _Recording(client_session, fail)
    try:
        with pytest.raises(RuntimeError, match="cannot be declared"):
            NavInstance(
                recording,  # type: ignore[arg-type]
                FIELD,
                "b1",
                make_planner("pfoa"),
                "pfoa",
                peer_feed=feed,
                clock_feed=clock,
            )
        assert recording.made, "the failure came before anything was declared"
        assert [e.kind for e in recording.made if not e.undeclared] == []
        assert clock.members() == []
        assert feed._listeners == [] and feed._own == {}
        # the state queryable (declared before the token) answers no more
        assert _state_replies(client_session, "b1") == []
    finally:
        feed.close()
        clock.close()


def test_a_built_instance_closes_everything_once(client_session: zenoh.Session) -> None:
    """The same bookkeeping on success: close() undoes all of it (and a second close is
    harmless)."""
    clock = ClockFeed(client_session, FIELD)
    feed = PeerFeed(client_session, FIELD, radius_m=0.2)
    recording = _Recording(client_session, None)
    nav = NavInstance(
        recording,  # type: ignore[arg-type]
        FIELD, "b1", make_planner("pfoa"), "pfoa", peer_feed=feed, clock_feed=clock,
    )  # fmt: skip
    try:
        kinds = Counter(e.kind for e in recording.made)
        assert kinds == {"publisher": 3, "subscriber": 2, "queryable": 1, "token": 1}, kinds
        assert len(clock.members()) == 1 and "b1" in feed._own
        assert len(_state_replies(client_session, "b1")) == 1
        nav.close()
        nav.close()
        assert all(e.undeclared for e in recording.made)
        assert clock.members() == [] and feed._own == {} and feed._listeners == []
        assert _state_replies(client_session, "b1") == []
    finally:
        feed.close()
        clock.close()


def test_build_instances_closes_those_built_and_the_feeds_when_one_fails(
    router_endpoint: str, client_session: zenoh.Session, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The third of three robots cannot be built: the two built are closed (their queryables
    answer no more), so are the process's peer table and clock feed, and the error propagates."""
    built: list[NavInstance] = []
    feeds_closed: list[str] = []
    real = nav_module.NavInstance

    def flaky(*args: Any, **kwargs: Any) -> NavInstance:
        if args[2] == "b3":
            raise RuntimeError("b3 cannot be built")
        inst = real(*args, **kwargs)
        built.append(inst)
        return inst

    for cls in (PeerFeed, ClockFeed):
        close = cls.close

        def recorded(self: Any, close: Any = close) -> None:
            feeds_closed.append(type(self).__name__)
            close(self)

        monkeypatch.setattr(cls, "close", recorded)
    monkeypatch.setattr(nav_module, "NavInstance", flaky)
    config = NavConfig(
        robots=("b1", "b2", "b3"),
        zenoh=ZenohEndpoints(mode="peer", connect=(router_endpoint,)),
        scenario_timeout_s=0.0,
    )
    feeds: list[PeerFeed | ClockFeed] = []
    with pytest.raises(RuntimeError, match="b3 cannot be built"):
        build_instances(client_session, config, feeds)
    assert [i.robot_id for i in built] == ["b1", "b2"]
    assert sorted(feeds_closed) == ["ClockFeed", "PeerFeed"]
    assert feeds == []  # nothing left for the caller to close
    for rid in ("b1", "b2"):
        assert _state_replies(client_session, rid) == []


def test_build_instances_closes_the_rest_when_one_close_fails_and_keeps_the_error(
    router_endpoint: str, client_session: zenoh.Session, monkeypatch: pytest.MonkeyPatch
) -> None:
    """b3 cannot be built and b2's close raises while undoing: b1 and the feeds are closed all
    the same, and the error that propagates is b3's (not the close's)."""
    real = nav_module.NavInstance
    closed: list[str] = []

    class Flaky(real):  # type: ignore[misc, valid-type]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            if args[2] == "b3":
                raise RuntimeError("b3 cannot be built")
            super().__init__(*args, **kwargs)

        def close(self) -> None:
            super().close()
            closed.append(self.robot_id)
            if self.robot_id == "b2":
                raise OSError("b2's close failed")

    for cls in (PeerFeed, ClockFeed):
        monkeypatch.setattr(
            cls,
            "close",
            lambda self, close=cls.close: (closed.append(type(self).__name__), close(self)),
        )
    monkeypatch.setattr(nav_module, "NavInstance", Flaky)
    config = NavConfig(
        robots=("b1", "b2", "b3"),
        zenoh=ZenohEndpoints(mode="peer", connect=(router_endpoint,)),
        scenario_timeout_s=0.0,
    )
    with pytest.raises(RuntimeError, match="b3 cannot be built"):
        build_instances(client_session, config, [])
    assert closed == ["b2", "b1", "ClockFeed", "PeerFeed"]
    assert _state_replies(client_session, "b1") == []


def _record_closes(monkeypatch: pytest.MonkeyPatch, failing: str | None = None) -> list[str]:
    """Every close of an instance (its robot id) and of a feed (its class), in order; the
    instance ``failing``'s close raises OSError after closing."""
    closed: list[str] = []
    real_close = NavInstance.close

    def close(self: NavInstance) -> None:
        real_close(self)
        closed.append(self.robot_id)
        if self.robot_id == failing:
            raise OSError(f"{failing}'s close failed")

    monkeypatch.setattr(NavInstance, "close", close)
    for cls in (PeerFeed, ClockFeed):
        monkeypatch.setattr(
            cls,
            "close",
            lambda self, close=cls.close: (closed.append(type(self).__name__), close(self)),
        )
    return closed


def _main_config(router_endpoint: str) -> NavConfig:
    return NavConfig(
        robots=("b1", "b2", "b3"),
        zenoh=ZenohEndpoints(mode="peer", connect=(router_endpoint,)),
        scenario_timeout_s=0.0,
    )


def test_main_closes_everything_when_one_close_fails(
    router_endpoint: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """At the stop, b2's close raises: b1 and both feeds are closed all the same (instances
    newest first, then the feeds), and the close's error propagates out of ``main``."""
    from services.lifecycle import StopFlag

    closed = _record_closes(monkeypatch, failing="b2")
    stop = StopFlag(install_signals=False)
    stop.set()
    with pytest.raises(OSError, match="b2's close failed"):
        nav_module.main(_main_config(router_endpoint), stop)
    assert closed == ["b3", "b2", "b1", "ClockFeed", "PeerFeed"]


def test_main_closes_everything_when_the_ready_line_cannot_be_written(
    router_endpoint: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The instances are built, then "nav ready" cannot be printed (its reader has gone):
    every instance and feed is closed and the print's error propagates."""
    from services.lifecycle import StopFlag

    closed = _record_closes(monkeypatch)

    def broken_pipe(*args: Any, **kwargs: Any) -> None:
        raise BrokenPipeError("stdout's reader has gone")

    monkeypatch.setattr(nav_module, "print", broken_pipe, raising=False)
    with pytest.raises(BrokenPipeError):
        nav_module.main(_main_config(router_endpoint), StopFlag(install_signals=False))
    assert closed == ["b3", "b2", "b1", "ClockFeed", "PeerFeed"]
