"""Zenoh plumbing shared by the services: configs, decoded subscriptions, drop accounting.

Nothing here knows the soccer rules; it turns a (mode, endpoints, config file) triple into a
``zenoh.Config`` and wraps subscriptions so that a bad payload is dropped, counted per reason and
logged — never raised into Zenoh's thread.
"""

from __future__ import annotations

import contextlib
import json
import logging
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import zenoh

import schemas
from services.lifecycle import StopFlag

__all__ = [
    "DropCounter",
    "DropLog",
    "DropSink",
    "MatchingFlag",
    "RouterUnreachableError",
    "ZenohEndpoints",
    "alive_tokens",
    "call_each",
    "declare_decoded_subscriber",
    "declare_msgpack_publisher",
    "make_config",
    "open_session",
    "put_msg",
    "reply_msg",
    "wait_matching",
]

log = logging.getLogger(__name__)

MSGPACK = zenoh.Encoding("application/msgpack")


@dataclass(frozen=True)
class ZenohEndpoints:
    """Where a session goes: its mode, the endpoints it connects to and listens on.

    ``config_file`` (JSON5) is read first; ``mode``/``connect``/``listen`` then override it.
    Multicast scouting is off unless ``multicast`` is set (tests and shared networks).
    """

    mode: str = "peer"
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    config_file: Path | None = None
    multicast: bool = False
    extra_json5: Mapping[str, str] = field(default_factory=dict)
    router_timeout_s: float = 30.0  # open_session: how long to wait for the router


def make_config(ep: ZenohEndpoints) -> zenoh.Config:
    if ep.mode not in ("peer", "client", "router"):
        raise ValueError(f"zenoh mode must be peer, client or router, not {ep.mode!r}")
    conf = zenoh.Config.from_file(str(ep.config_file)) if ep.config_file else zenoh.Config()
    conf.insert_json5("mode", json.dumps(ep.mode))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(ep.multicast))
    if ep.connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(ep.connect)))
    if ep.listen:
        conf.insert_json5("listen/endpoints", json.dumps(list(ep.listen)))
    elif _loopback_peer(ep) and not isinstance(json.loads(conf.get_json("listen/endpoints")), list):
        # A peer listens on every interface by default (tcp/[::]:0), and gossip then links the
        # peers to each other over whatever address they advertise.  A peer whose router is on
        # this host keeps its peer-to-peer links on loopback too, unless its config says where.
        conf.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
    for path, value in ep.extra_json5.items():
        conf.insert_json5(path, value)
    return conf


class RouterUnreachableError(RuntimeError):
    """No router within the timeout; the message is one line, for the user."""


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text if len(text) <= 160 else text[:157] + "..."


@contextlib.contextmanager
def open_session(ep: ZenohEndpoints, name: str) -> Iterator[zenoh.Session]:
    """``zenoh.open`` for a service: when ``ep`` connects somewhere, wait (at most
    ``ep.router_timeout_s``) until the session is linked to it, saying once on stderr where it
    waits; then give up with :class:`RouterUnreachableError`.  A client cannot open without its
    router (Zenoh raises); a peer opens alone and would wait silently — both are handled."""
    where = ", ".join(ep.connect) or (
        f"the endpoints of {ep.config_file}" if ep.config_file else ""
    )
    deadline = time.monotonic() + ep.router_timeout_s
    said = False

    def waiting() -> None:
        nonlocal said
        if not said and where:
            print(f"{name}: waiting for the router at {where} (up to {ep.router_timeout_s:.0f} s)",
                  file=sys.stderr, flush=True)  # fmt: skip
            said = True

    def give_up(why: str) -> RouterUnreachableError:
        return RouterUnreachableError(
            f"{name}: no router at {where or 'any endpoint'} after "
            f"{ep.router_timeout_s:.0f} s ({why}); is it running?"
        )

    while True:
        try:
            session = zenoh.open(make_config(ep))
            break
        except zenoh.ZError as exc:
            if ep.mode != "client" or time.monotonic() >= deadline:
                raise give_up(_first_line(exc)) from None
            waiting()
            time.sleep(0.5)
    with session:
        if ep.mode == "peer" and ep.connect:
            while not any(True for _ in session.info.routers_zid()) and not any(
                True for _ in session.info.peers_zid()
            ):
                if time.monotonic() >= deadline:
                    raise give_up("no link")
                waiting()
                time.sleep(0.1)
        if said:
            print(f"{name}: connected", file=sys.stderr, flush=True)
        yield session


def alive_tokens(
    session: zenoh.Session, key_exprs: Sequence[str], settle_s: float = 2.0
) -> list[str]:
    """The liveliness tokens alive now that match any of ``key_exprs`` (sorted keys).

    A peer learns some tokens only over its direct links to other peers, which gossip sets up
    in the first moments of a session: an empty answer is asked again for ``settle_s``."""
    deadline = time.monotonic() + settle_s
    while True:
        found: set[str] = set()
        for k in key_exprs:
            for reply in session.liveliness().get(k, timeout=2.0):
                if reply.ok is not None:
                    found.add(str(reply.ok.key_expr))
        if found or time.monotonic() >= deadline:
            return sorted(found)
        time.sleep(0.25)


def _is_loopback(endpoint: str) -> bool:
    """``tcp/127.0.0.1:7447``, ``tls/localhost:7447``, ``tcp/[::1]:7447`` → True."""
    host = endpoint.split("/", 1)[-1].split("#", 1)[0].rsplit(":", 1)[0].strip("[]")
    return host == "localhost" or host == "::1" or host.startswith("127.")


def _loopback_peer(ep: ZenohEndpoints) -> bool:
    return ep.mode == "peer" and bool(ep.connect) and all(map(_is_loopback, ep.connect))


class DropCounter:
    """Thread-safe count of dropped messages per reason (published in status messages).

    Bounded whatever arrives: at most ``max_reasons`` distinct reasons of at most
    ``max_reason_chars`` characters each; any further reason is counted under ``"other"``.
    Every drop is counted.
    """

    OTHER = "other"

    def __init__(self, max_reasons: int = 64, max_reason_chars: int = 120) -> None:
        self._lock = threading.Lock()
        self._counts: Counter[str] = Counter()
        self.max_reasons = max_reasons
        self.max_reason_chars = max_reason_chars

    def add(self, reason: str) -> str:
        """Count one drop; returns the reason it was counted under."""
        with self._lock:
            if reason not in self._counts and (
                len(reason) > self.max_reason_chars or len(self._counts) >= self.max_reasons - 1
            ):
                reason = self.OTHER
            self._counts[reason] += 1
            return reason

    def snapshot(self) -> dict[str, int]:
        with self._lock:
            return dict(self._counts)

    @property
    def total(self) -> int:
        with self._lock:
            return sum(self._counts.values())


class DropSink(Protocol):
    """Where a dropped message is counted: ``add(reason)`` returns the reason it was counted
    under (a :class:`DropCounter`, or anything that counts in several)."""

    def add(self, reason: str) -> str: ...


class DropLog:
    """Rate-limited drop warnings: the first drop of a (key, reason) is logged at once, later
    ones as one summary line per (key, reason) at most every ``interval_s``."""

    def __init__(self, logger: logging.Logger, interval_s: float = 10.0) -> None:
        self._log = logger
        self._interval_s = interval_s
        self._lock = threading.Lock()
        self._pending: dict[tuple[str, str], tuple[float, int]] = {}  # → (last line, unlogged)
        self.lines = 0  # lines written (for tests)

    def drop(self, prefix: str, key: str, reason: str, detail: object = "") -> bool:
        """Note one drop; True if a line was written for it."""
        now = time.monotonic()
        with self._lock:
            if len(self._pending) > 4096:  # many keys: forget the old ones
                self._pending.clear()
            last, unlogged = self._pending.get((key, reason), (-1e18, 0))
            if now - last < self._interval_s:
                self._pending[(key, reason)] = (last, unlogged + 1)
                return False
            self._pending[(key, reason)] = (now, 0)
            self.lines += 1
        if unlogged:
            self._log.warning(
                "%sdropped %d more on %s (%s) in the last %.0f s",
                prefix,
                unlogged + 1,
                key,
                reason,
                now - last,
            )
        else:
            self._log.warning("%sdropped a message on %s: %s %s", prefix, key, reason, detail)
        return True


def call_each(
    calls: Iterable[tuple[str, Callable[[], None], DropSink]],
    reason: str,
    drop_log: DropLog,
    logger: logging.Logger,
) -> None:
    """Call each ``(label, fn, drops)`` in turn; one that raises counts ``reason`` in its own
    ``drops`` (logged with its traceback, at most once per ``drop_log`` interval per label) and
    does not keep the others from being called: one subscription fanned out to several
    receivers, each of which fails on its own."""
    for label, fn, drops in calls:
        try:
            fn()
        except Exception:
            counted = drops.add(reason)
            if drop_log.drop(f"{label}: ", label, counted):
                logger.warning("%s: %s", label, counted, exc_info=True)


def declare_decoded_subscriber(
    session: zenoh.Session,
    key_expr: str,
    kind: str | Callable[[str], str],
    handler: Callable[[str, dict[str, Any]], None],
    drops: DropSink | Callable[[str], DropSink],
    *,
    name: str = "",
) -> zenoh.Subscriber:
    """Subscribe ``key_expr``; decode each payload as ``kind`` and call ``handler(key, msg)``.

    ``drops`` counts what is dropped; a function of the key gives the counter of each key (a
    wildcard subscription that serves several owners counts each one's drops to it); a
    :class:`DropSink` other than a :class:`DropCounter` may count one drop in several places
    (a subscription shared by several owners of one key).

    ``kind`` may be a function of the key (for wildcard subscriptions).  A payload that does not
    decode is dropped and counted under ``schemas.drop_reason`` (``"<kind>: <field pattern>:
    <code>"``, never text from the message); an exception raised by the handler is logged and
    counted under ``"<kind>: handler error"`` — neither reaches Zenoh.  Drop warnings are
    rate-limited (:class:`DropLog`).
    """
    prefix = f"{name}: " if name else ""
    drop_log = DropLog(log)

    def counter_for(key: str) -> DropSink:
        return drops(key) if callable(drops) else drops

    def on_sample(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if sample.kind != zenoh.SampleKind.PUT:
            return
        k = kind(key) if callable(kind) else kind
        try:
            msg = schemas.decode(k, sample.payload.to_bytes())
        except schemas.SchemaError as exc:
            reason = counter_for(key).add(schemas.drop_reason(k, exc))
            drop_log.drop(prefix, key, reason, f"({exc})")
            return
        try:
            handler(key, msg)
        except Exception:
            reason = counter_for(key).add(f"{k}: handler error")
            if drop_log.drop(prefix, key, reason):
                log.warning("%shandler failed for %s", prefix, key, exc_info=True)

    return session.declare_subscriber(key_expr, on_sample)


def declare_msgpack_publisher(session: zenoh.Session, key: str) -> zenoh.Publisher:
    """A publisher of msgpack payloads that blocks rather than drops under congestion (lockstep
    must lose nothing)."""
    return session.declare_publisher(
        key, encoding=MSGPACK, congestion_control=zenoh.CongestionControl.BLOCK
    )


class MatchingFlag:
    """Whether ``publisher`` has a matching subscriber, kept up to date by a matching listener:
    reading :attr:`matching` costs an attribute, where ``publisher.matching_status`` asks the
    session each time (tens of µs each in a busy simulator with every robot's sensors to check
    every tick).  The listener runs on Zenoh's thread (status changes are rare)."""

    def __init__(self, publisher: zenoh.Publisher) -> None:
        self._pub = publisher
        self.matching = False
        handler = zenoh.handlers.Callback(self._on_status, indirect=False)
        self._listener = publisher.declare_matching_listener(handler)
        self.refresh()

    def _on_status(self, status: zenoh.MatchingStatus) -> None:
        self.matching = bool(status.matching)

    def refresh(self) -> bool:
        """Read the status now (after waiting for subscribers: the listener may not have run
        yet); returns it.  It only ever raises the flag: the listener may have written a newer
        status between this read and this write, and a stale ``True`` costs a put nobody
        receives where a stale ``False`` would silently drop every message until the next
        status change."""
        if self._pub.matching_status.matching:
            self.matching = True
        return self.matching

    def close(self) -> None:
        self._listener.undeclare()


def wait_matching(pubs: Sequence[zenoh.Publisher], timeout_s: float, stop: StopFlag) -> list[str]:
    """Wait (≤ ``timeout_s``, or until ``stop``) until every publisher has a matching
    subscriber; return the keys still unmatched."""
    deadline = time.monotonic() + timeout_s
    missing = list(pubs)
    while missing and time.monotonic() < deadline and not stop.is_set():
        missing = [p for p in missing if not p.matching_status.matching]
        if missing:
            stop.wait(0.02)
    return [str(p.key_expr) for p in missing]


def put_msg(
    target: zenoh.Session | zenoh.Publisher,
    kind: str,
    msg: Mapping[str, Any],
    key: str | None = None,
    *,
    block: bool = True,
) -> None:
    """Encode ``msg`` as ``kind`` and put it (on ``key`` for a session, or on the publisher)."""
    payload = schemas.encode(kind, msg)
    cc = zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP
    if isinstance(target, zenoh.Publisher):
        target.put(payload)
    else:
        if key is None:
            raise ValueError("put_msg on a session needs a key")
        target.put(key, payload, encoding=MSGPACK, congestion_control=cc)


def reply_msg(
    query: zenoh.Query, kind: str, msg: Mapping[str, Any], key: str | None = None
) -> None:
    query.reply(key or query.key_expr, schemas.encode(kind, msg), encoding=MSGPACK)


def split_endpoints(values: Sequence[str] | None) -> tuple[str, ...]:
    """``--connect a,b --connect c`` → (a, b, c)."""
    out: list[str] = []
    for v in values or ():
        out.extend(p.strip() for p in v.split(",") if p.strip())
    return tuple(out)
