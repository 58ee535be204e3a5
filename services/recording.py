"""Record a field to MCAP and replay it on Zenoh.

``record``: every sample on ``soccer/{field}/**`` goes into an MCAP file, one channel per key
(topic = the key), the payload exactly as published (message encoding ``msgpack``), the key's
JSON Schema (``schemas/json/<kind>.json``, schema encoding ``jsonschema``) attached to the channel.
A message's ``publish_time`` is its Zenoh timestamp (the publisher's, or — when the publishing
session stamps nothing, as peers do by default — one taken by the recorder's session on arrival);
its ``log_time`` is the recorder's wall clock on arrival, in nanoseconds since the Unix epoch.
The field's ``scenario`` is a queryable, not a publication: the recorder asks it (until the sim
answers) and writes the reply on the channel ``soccer/{field}/scenario``.

The referee's ``referee/score`` (a queryable too) is asked once a second and recorded the same way.

``replay``: first waits (bounded) for subscribers on the replayed field's ``clock``, ``truth``
and ``contacts`` (those a console and a referee subscribe: nothing of the start is put before
they can hear it), then puts the messages in the order they arrived, each on its key (optionally
on another field) at its ``log_time`` offset divided by ``speed``; the recorded scenario reply is
answered on the replayed field's ``scenario`` key (recorded scores are not: a referee scoring the
replay answers its own).  Viewers, referees and ``zenoh get`` see it as live.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import queue
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import zenoh
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

import schemas
from schemas import keys
from services.lifecycle import StopFlag
from services.transport import MSGPACK, ZenohEndpoints, make_config, wait_matching

__all__ = [
    "RecordConfig",
    "RecordedMessage",
    "Recorder",
    "ReplayConfig",
    "main_record",
    "main_replay",
    "read_recording",
    "remap_field",
    "replay_messages",
]

log = logging.getLogger(__name__)

MESSAGE_ENCODING = "msgpack"
SCHEMA_ENCODING = "jsonschema"


@dataclass(frozen=True)
class RecordConfig:
    out: Path
    field: str = "field0"
    zenoh: ZenohEndpoints = dataclasses.field(default_factory=ZenohEndpoints)
    max_duration_s: float | None = None  # stop after this long (None: until stopped)
    until_match_end: bool = False  # stop once the referee publishes its match_end event
    token_id: str = "recorder"  # holds alive/recorder/{token_id} while recording


@dataclass(frozen=True)
class ReplayConfig:
    path: Path
    speed: float = 1.0  # 2.0: twice as fast; 0: as fast as possible
    field: str | None = None  # replay on this field instead of the recorded one
    zenoh: ZenohEndpoints = dataclasses.field(default_factory=ZenohEndpoints)
    # before the first put: wait until each of these field keys has a subscriber (those a console
    # and a referee subscribe), at most wait_subscribers_s (then warn, and replay all the same)
    wait_subscribers: tuple[str, ...] = ("clock", "truth", "contacts")
    wait_subscribers_s: float = 10.0
    start_delay_s: float = 0.0  # then wait this long too
    linger_s: float = 1.0  # keep answering the scenario after the last message


@dataclass(frozen=True)
class RecordedMessage:
    key: str
    payload: bytes
    log_time_ns: int
    publish_time_ns: int


def timestamp_ns(ts: zenoh.Timestamp) -> int:
    """A Zenoh timestamp's time (NTP64 since the Unix epoch) in nanoseconds."""
    return int(ts.get_time_as_ntp64().as_nanos())


def _kind_of(key: str) -> str | None:
    try:
        return schemas.kind_for_key(key)
    except schemas.SchemaError:
        return None


class Recorder:
    """Writes samples of one field to an MCAP stream from its own thread (the writer is not
    thread-safe, and Zenoh's callbacks must return at once)."""

    def __init__(self, session: zenoh.Session, field_name: str, stream: IO[bytes]) -> None:
        self.field = field_name
        self._session = session
        self._writer = Writer(stream, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="pfoa-soccer")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._inbox: queue.SimpleQueue[tuple[str, bytes, int, int] | None] = queue.SimpleQueue()
        self.count = 0
        self.match_ended = threading.Event()
        self._match_id: str | None = None
        self._thread = threading.Thread(target=self._drain, name="mcap-writer", daemon=True)
        self._thread.start()
        self._sub = session.declare_subscriber(f"soccer/{field_name}/**", self._on_sample)
        self._scenario_thread = threading.Thread(target=self._fetch_scenario, daemon=True)
        self._closing = threading.Event()
        self._scenario_thread.start()

    def _on_sample(self, sample: zenoh.Sample) -> None:
        if sample.kind != zenoh.SampleKind.PUT:
            return
        ts = sample.timestamp or self._session.new_timestamp()
        key = str(sample.key_expr)
        payload = sample.payload.to_bytes()
        self._inbox.put((key, payload, time.time_ns(), timestamp_ns(ts)))

    def _ask(self, key: str) -> bool:
        """Record the first reply to ``key`` (a queryable); False when nobody answered."""
        try:
            replies = list(self._session.get(key, timeout=1.0))
        except Exception:  # the session is closing
            return False
        for reply in replies:
            if reply.ok is not None:
                ts = timestamp_ns(self._session.new_timestamp())
                self._inbox.put((key, reply.ok.payload.to_bytes(), time.time_ns(), ts))
                return True
        return False

    def _fetch_scenario(self) -> None:
        """Ask the scenario until it answers (the sim may start after the recorder), and the
        referee's score once a second (both are queryables, not publications)."""
        scenario = keys.field_key(self.field, "scenario")
        score = keys.field_key(self.field, "referee_score")
        have_scenario = False
        while not self._closing.wait(0.3 if not have_scenario else 1.0):
            if not have_scenario:
                have_scenario = self._ask(scenario)
            self._ask(score)

    def _channel(self, key: str) -> int:
        ch = self._channels.get(key)
        if ch is not None:
            return ch
        kind = _kind_of(key)
        schema_id = 0  # no schema: a key outside the message key space
        if kind is not None:
            schema_id = self._schemas.get(kind, 0)
            if not schema_id:
                data = json.dumps(schemas.schema(kind), sort_keys=True).encode()
                schema_id = self._writer.register_schema(kind, SCHEMA_ENCODING, data)
                self._schemas[kind] = schema_id
        ch = self._writer.register_channel(
            key, MESSAGE_ENCODING, schema_id, metadata={"kind": kind or "", "field": self.field}
        )
        self._channels[key] = ch
        return ch

    def _drain(self) -> None:
        while True:
            item = self._inbox.get()
            if item is None:
                return
            key, payload, log_ns, pub_ns = item
            self._writer.add_message(self._channel(key), log_ns, payload, pub_ns, self.count)
            self.count += 1
            if key.endswith("/referee/events") and b"match_end" in payload:
                self._note_event(payload)

    def _note_event(self, payload: bytes) -> None:
        try:
            ev = schemas.decode("referee_event", payload)
        except schemas.SchemaError:
            return
        if ev["kind"] == "match_end":
            self.match_ended.set()

    def close(self) -> None:
        """Stop listening, write what is queued and finish the file (its index and summary)."""
        self._closing.set()
        self._sub.undeclare()
        self._inbox.put(None)
        self._thread.join()
        self._writer.finish()


def main_record(config: RecordConfig, stop: StopFlag | None = None) -> int:
    """``pfoa-soccer record``: record until stopped (or the time limit, or the match's end)."""
    token_key = keys.alive_key(config.field, "recorder", config.token_id)  # validates names
    stop = stop or StopFlag()
    config.out.parent.mkdir(parents=True, exist_ok=True)
    t_end = None if config.max_duration_s is None else time.monotonic() + config.max_duration_s
    with zenoh.open(make_config(config.zenoh)) as session, config.out.open("wb") as f:
        rec = Recorder(session, config.field, f)
        token = session.liveliness().declare_token(token_key)
        print(f"recording soccer/{config.field}/** to {config.out}", flush=True)
        try:
            while not stop.wait(0.1):
                if t_end is not None and time.monotonic() >= t_end:
                    break
                if config.until_match_end and rec.match_ended.is_set():
                    time.sleep(0.5)  # the last score and status samples after the event
                    break
        finally:
            token.undeclare()
            rec.close()
        print(f"recorded {rec.count} messages", flush=True)
    return 0


def read_recording(path: Path) -> Iterator[RecordedMessage]:
    """The messages of an MCAP file in the order they were written (= the order they arrived)."""
    with path.open("rb") as f:
        reader = make_reader(f)
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            yield RecordedMessage(
                channel.topic, bytes(message.data), message.log_time, message.publish_time
            )


def remap_field(key: str, field_name: str | None) -> str:
    """``soccer/a/robot/b1/ir`` on field ``b`` → ``soccer/b/robot/b1/ir`` (None: unchanged)."""
    if field_name is None:
        return key
    parts = key.split("/", 2)
    if len(parts) < 3 or parts[0] != "soccer":
        return key
    return f"soccer/{field_name}/{parts[2]}"


def replay_messages(
    messages: Iterator[RecordedMessage],
    put: Callable[[str, bytes], None],
    *,
    speed: float = 1.0,
    field_name: str | None = None,
    on_scenario: Callable[[str, bytes], None] | None = None,
    stop: StopFlag | None = None,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> int:
    """Put each message at its recorded offset / ``speed``; return how many were put.

    Scenario replies go to ``on_scenario`` (to be answered, not published).  ``speed`` 0 puts
    them back to back.
    """
    if speed < 0:
        raise ValueError("speed must be >= 0")
    t0_ns: int | None = None
    start = clock()
    n = 0
    for m in messages:
        if stop is not None and stop.is_set():
            break
        key = remap_field(m.key, field_name)
        if t0_ns is None:
            t0_ns = m.log_time_ns
        if speed > 0:
            due = start + (m.log_time_ns - t0_ns) / 1e9 / speed
            wait = due - clock()
            if wait > 0:
                sleep(wait)
        kind = _kind_of(key)
        if kind == "scenario":
            if on_scenario is not None:
                on_scenario(key, m.payload)
            continue
        if kind == "referee_score":  # a recorded reply: the replayed field's referee answers
            continue
        put(key, m.payload)
        n += 1
    return n


def _recorded_field(path: Path) -> str | None:
    """The field of a recording's first message (None: an empty recording)."""
    first = next(read_recording(path), None)
    if first is None:
        return None
    parts = first.key.split("/", 2)
    return parts[1] if len(parts) == 3 and parts[0] == "soccer" else None


def _wait_subscribers(
    config: ReplayConfig, publisher: Callable[[str], zenoh.Publisher], stop: StopFlag
) -> None:
    """Wait (bounded) until the replayed field's ``wait_subscribers`` keys have subscribers;
    warn of those that have none in time."""
    field_name = config.field or _recorded_field(config.path)
    if field_name is None or not config.wait_subscribers:
        return
    pubs = [publisher(keys.field_key(field_name, kind)) for kind in config.wait_subscribers]
    unmatched = wait_matching(pubs, config.wait_subscribers_s, stop)
    if unmatched and not stop.is_set():
        log.warning(
            "replay: no subscriber on %s after %g s; replaying all the same (a subscriber that "
            "comes later misses the first messages)",
            ", ".join(unmatched),
            config.wait_subscribers_s,
        )


def main_replay(config: ReplayConfig, stop: StopFlag | None = None) -> int:
    """``pfoa-soccer replay``: republish a recording on Zenoh with its timing."""
    if config.field is not None:
        keys.field_key(config.field, "clock")  # validates the field name
    for kind in config.wait_subscribers:
        keys.field_key("f", kind)  # validates the kinds (ValueError)
    stop = stop or StopFlag()
    scenario: dict[str, bytes] = {}
    with zenoh.open(make_config(config.zenoh)) as session:
        pubs: dict[str, zenoh.Publisher] = {}

        def publisher(key: str) -> zenoh.Publisher:
            pub = pubs.get(key)
            if pub is None:
                pub = pubs[key] = session.declare_publisher(
                    key, encoding=MSGPACK, congestion_control=zenoh.CongestionControl.BLOCK
                )
            return pub

        def put(key: str, payload: bytes) -> None:
            publisher(key).put(payload)

        def on_scenario(key: str, payload: bytes) -> None:
            if key not in scenario:
                session.declare_queryable(
                    key, lambda q: q.reply(key, scenario[key], encoding=MSGPACK)
                )
            scenario[key] = payload

        # a scenario recorded late is still answered from the start
        for m in read_recording(config.path):
            key = remap_field(m.key, config.field)
            if _kind_of(key) == "scenario":
                on_scenario(key, m.payload)
                break
        _wait_subscribers(config, publisher, stop)
        print(f"replaying {config.path} at speed {config.speed:g}", flush=True)
        if stop.wait(config.start_delay_s):
            return 0
        n = replay_messages(
            read_recording(config.path),
            put,
            speed=config.speed,
            field_name=config.field,
            on_scenario=on_scenario,
            stop=stop,
        )
        print(f"replayed {n} messages", flush=True)
        stop.wait(config.linger_s)
        for pub in pubs.values():
            pub.undeclare()
    return 0
