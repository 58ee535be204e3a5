"""The referee as a Zenoh service: ``main(RefereeConfig) -> int``.

Subscribes ``soccer/{field}/truth`` and ``soccer/{field}/contacts``; every new scored event is
committed to SQLite (services.referee.store) and only then published on
``soccer/{field}/referee/events``; answers ``zenoh get soccer/{field}/referee/score``; holds the
liveliness token ``soccer/{field}/alive/referee/{match_id}``.

Threads: Zenoh callbacks only push raw samples and queries into one bounded inbox; a single main
loop decodes, scores, stores, publishes and replies — so truth is processed in tick order and no
lock guards the state (docs/services.md, "Threads and callbacks", compares the services).

Catch-up ("nothing lost"): on start (or restart) the referee loads its match's events and
watermarks (last truth tick, last contact seq) from SQLite, subscribes, then pages through the
simulator's ``log/contacts?since=SEQ`` and ``log/truth?since=TICK`` queryables before it handles
the buffered live samples; a gap in the live stream (tick or seq jump) triggers the same catch-up
(rate-limited once a gap query finds nothing). A score query with ``sync`` in its parameters
catches up before it answers.
Everything is idempotent (deterministic event ids, UNIQUE in SQLite), so a replay is harmless.
"""

from __future__ import annotations

import contextlib
import dataclasses as dc
import logging
import queue
import signal
import sqlite3
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import zenoh

import schemas
from schemas import keys
from services.referee.rules import (
    RefereeEvent,
    RefereeRules,
    RefereeState,
    Scoreboard,
    ScoreWeights,
    format_scoreboard,
)
from services.referee.store import RefereeStore
from services.transport import (
    DropCounter,
    ZenohEndpoints,
    declare_msgpack_publisher,
    make_config,
    reply_msg,
)

__all__ = ["RefereeConfig", "RefereeService", "main", "score_reply"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RefereeConfig:
    """Everything one referee process needs (the CLI builds it; tests build it directly)."""

    match_id: str
    field: str = "field0"
    db_path: Path = Path("referee.sqlite")
    zenoh: ZenohEndpoints = dc.field(default_factory=ZenohEndpoints)
    # the match
    goals: Mapping[str, tuple[float, float]] = dc.field(default_factory=dict)
    teams: Mapping[str, str] = dc.field(default_factory=dict)
    scenario: str = ""
    rules: RefereeRules = dc.field(default_factory=RefereeRules)
    weights: ScoreWeights = dc.field(default_factory=ScoreWeights)
    # robustness and catch-up
    inbox_max: int = 100_000  # samples + queries waiting for the main loop
    query_timeout_s: float = 2.0  # one log query
    catchup_max_pages: int = 1_000  # log replies per catch-up (each one bounded by the sim)
    events_page: int = 1_000  # most events in one log/events reply
    gap_query_interval_s: float = 0.5  # at most one gap catch-up per stream this often
    progress_interval_s: float = 0.25  # watermark commits while no event is committed
    max_runtime_s: float | None = None  # stop by itself after this long (None: until signalled)
    print_scoreboard: bool = True  # print the scoreboard to stdout on exit

    def __post_init__(self) -> None:
        for name in ("match_id", "field"):
            if not schemas.keys.is_valid_id(getattr(self, name)):
                raise ValueError(f"{name} {getattr(self, name)!r} must match [a-z0-9_-]+ (≤ 64)")


def _settings(cfg: RefereeConfig) -> dict[str, Any]:
    return {
        "goals": {k: list(v) for k, v in cfg.goals.items()},
        "teams": dict(cfg.teams),
        "rules": asdict(cfg.rules),
        "weights": asdict(cfg.weights),
    }


def _drop_reason(kind: str, exc: schemas.SchemaError) -> str:
    return f"{kind}: {exc.field or '<payload>'}: {exc.code}"


def score_reply(
    board: Scoreboard,
    *,
    field: str,
    truth_tick: int,
    time_s: float,
    contact_seq: int,
    dropped: Mapping[str, int],
    duplicates: int,
    received: Mapping[str, int] | None = None,
    finished: bool = False,
) -> dict[str, Any]:
    """The ``referee_score`` message: schema fields plus the full tables (extra properties)."""
    d = board.to_dict()
    return {
        "match_id": board.match_id,
        "tick": max(truth_tick, 0),
        "time_s": time_s,
        "finished": finished,
        "events": board.events,
        "teams": {t["team"]: t["points"] for t in d["teams"]},
        "robots": {r["robot"]: r for r in d["robots"]},
        "team_table": {t["team"]: t for t in d["teams"]},
        "counts": d["counts"],
        "field": field,
        "truth_tick": truth_tick,
        "contact_seq": contact_seq,
        "dropped": dict(dropped),
        "duplicates": duplicates,
        "received": dict(received or {}),
    }


class RefereeService:
    """The main loop's state: one match, one store, one session (see the module docstring)."""

    def __init__(self, cfg: RefereeConfig, store: RefereeStore, stop: threading.Event) -> None:
        self.cfg = cfg
        self.store = store
        self.stop = stop
        info = store.ensure_match(
            cfg.match_id, cfg.field, scenario=cfg.scenario, settings=_settings(cfg)
        )
        self.state = RefereeState(
            cfg.match_id,
            cfg.goals,
            cfg.rules,
            cfg.weights,
            cfg.teams,
            events=store.events(cfg.match_id),
            truth_tick=info.truth_tick,
            contact_seq=info.contact_seq,
            robots=info.robots,
        )
        self.truth_time_s = 0.0
        self.dropped = DropCounter()  # written by Zenoh callbacks (inbox full) and the loop
        self.inbox: queue.Queue[tuple[str, Any]] = queue.Queue(maxsize=cfg.inbox_max)
        self.session: zenoh.Session | None = None
        self.publisher: zenoh.Publisher | None = None
        self._saved = (info.truth_tick, info.contact_seq, tuple(sorted(info.robots)))
        self._last_save = time.monotonic()
        self._last_gap = {"truth": -1e9, "contacts": -1e9}
        # False once a gap query found nothing new (the stream skips by design): rate-limit then
        self._gap_productive = {"truth": True, "contacts": True}
        self.published = 0
        self.received: Counter[str] = Counter()  # decoded messages per source, this run
        log.info(
            "referee %s: loaded %d events, truth tick %d, contact seq %d",
            cfg.match_id,
            len(self.state.events),
            info.truth_tick,
            info.contact_seq,
        )

    # ------------------------------------------------------------------ Zenoh callbacks
    def _push(self, item: tuple[str, Any]) -> None:
        try:
            self.inbox.put_nowait(item)
        except queue.Full:
            self.dropped.add(f"{item[0]}: inbox full")

    def _on_sample(self, kind: str) -> Any:
        def cb(sample: zenoh.Sample) -> None:
            if sample.kind == zenoh.SampleKind.PUT:
                self._push((kind, sample.payload.to_bytes()))

        return cb

    # ------------------------------------------------------------------ decoding
    def _decode(self, kind: str, payload: bytes) -> dict[str, Any] | None:
        try:
            msg = schemas.decode(kind, payload)
            self.received[kind] += 1
            return msg
        except schemas.SchemaError as exc:
            reason = _drop_reason(kind, exc)
            self.dropped.add(reason)
            log.warning("referee: dropped %s payload (%d bytes): %s", kind, len(payload), exc)
            return None

    # ------------------------------------------------------------------ events
    def _commit_and_publish(self, new: list[RefereeEvent]) -> None:
        if not new:
            return
        self.store.add_events(new, progress=(self.state.truth_tick, self.state.contact_seq))
        self._publish(new)

    def _publish(self, events: list[RefereeEvent]) -> None:
        done: list[str] = []
        for ev in events:
            try:
                payload = schemas.encode("referee_event", ev.to_msg())
            except schemas.SchemaError as exc:  # a bug, not a network problem: keep it stored
                log.error("referee: event %s does not encode: %s", ev.id, exc)
                continue
            if self.publisher is not None:
                self.publisher.put(payload)
                done.append(ev.id)
                self.published += 1
        self.store.mark_published(done)

    def _save_progress(self, force: bool = False) -> None:
        robots = tuple(sorted(self.state.robots))
        now_key = (self.state.truth_tick, self.state.contact_seq, robots)
        if now_key == self._saved:
            return
        if not force and time.monotonic() - self._last_save < self.cfg.progress_interval_s:
            return
        self.store.save_progress(
            self.cfg.match_id, now_key[0], now_key[1], robots if robots != self._saved[2] else None
        )
        self._saved = now_key
        self._last_save = time.monotonic()

    # ------------------------------------------------------------------ handling
    def handle_truth(self, msg: Mapping[str, Any], *, live: bool) -> None:
        tick = int(msg["tick"])
        if live and tick > self.state.truth_tick + 1 and self._gap_allowed("truth"):
            log.info("referee: truth gap %d → %d, catching up", self.state.truth_tick, tick)
            self._gap_productive["truth"] = self.catch_up_truth() > 0
        if tick > self.state.truth_tick:
            self.truth_time_s = float(msg["time_s"])
        self._commit_and_publish(self.state.on_truth(msg))

    def handle_contacts(self, msg: Mapping[str, Any], *, live: bool) -> None:
        seqs = [int(e["seq"]) for e in msg["events"]]
        if (
            live
            and seqs
            and min(seqs) > max(self.state.contact_seq, 0) + 1  # seqs count from 0 or 1
            and self._gap_allowed("contacts")
        ):
            log.info(
                "referee: contact seq gap %d → %d, catching up", self.state.contact_seq, min(seqs)
            )
            self._gap_productive["contacts"] = self.catch_up_contacts() > 0
        self._commit_and_publish(self.state.on_contacts(msg))

    def _gap_allowed(self, stream: str) -> bool:
        """Fill every gap while gap queries find what was missing; else at most one per interval."""
        now = time.monotonic()
        if (
            not self._gap_productive[stream]
            and now - self._last_gap[stream] < self.cfg.gap_query_interval_s
        ):
            return False
        self._last_gap[stream] = now
        return True

    def handle(self, item: tuple[str, Any]) -> None:
        kind, obj = item
        if kind == "query":
            self.answer(obj)
            return
        if kind == "events_query":
            self.answer_events(obj)
            return
        msg = self._decode(kind, obj)
        if msg is None:
            return
        try:
            if kind == "truth":
                self.handle_truth(msg, live=True)
            else:
                self.handle_contacts(msg, live=True)
        except sqlite3.Error:
            raise  # the store is the point: no event may be counted without being on disk
        except (KeyError, TypeError, ValueError) as exc:  # schema-valid but unusable
            self.dropped.add(f"{kind}: unusable: {type(exc).__name__}")
            log.warning("referee: dropped %s message: %r", kind, exc)
        except Exception as exc:  # a bug on a strange message must not stop the referee
            self.dropped.add(f"{kind}: internal error: {type(exc).__name__}")
            log.exception("referee: failed on a %s message", kind)

    # ------------------------------------------------------------------ catch-up
    def _query_log(self, what: str, since: int) -> list[dict[str, Any]]:
        assert self.session is not None
        kind = f"{what}_log"
        selector = f"{keys.field_key(self.cfg.field, kind)}?since={since}"
        out: list[dict[str, Any]] = []
        try:
            replies = self.session.get(
                selector,
                consolidation=zenoh.ConsolidationMode.NONE,
                timeout=self.cfg.query_timeout_s,
            )
            for reply in replies:
                if reply.ok is None:
                    self.dropped.add(f"{kind}: error reply")
                    continue
                msg = self._decode(kind, reply.ok.payload.to_bytes())
                if msg is not None:
                    out.append(msg)
        except zenoh.ZError as exc:
            self.dropped.add(f"{kind}: query failed")
            log.warning("referee: %s failed: %s", selector, exc)
        return out

    def catch_up_contacts(self) -> int:
        """Page through ``log/contacts?since=`` until nothing new; returns the items seen."""
        seen = 0
        for _ in range(self.cfg.catchup_max_pages):
            since = self.state.contact_seq
            replies = self._query_log("contacts", since)
            items = [e for r in replies for e in r["events"] if int(e["seq"]) > since]
            if items:
                seen += len(items)
                ev0 = items[0]
                self._commit_and_publish(
                    self.state.on_contacts(
                        {"tick": ev0["tick"], "time_s": ev0["time_s"], "events": items}
                    )
                )
            if not items or all(_more(r) is False for r in replies):
                break
        return seen

    def catch_up_truth(self) -> int:
        """Page through ``log/truth?since=`` (in tick order) until nothing new."""
        seen = 0
        for _ in range(self.cfg.catchup_max_pages):
            since = self.state.truth_tick
            replies = self._query_log("truth", since)
            frames = sorted(
                (f for r in replies for f in r["frames"] if int(f["tick"]) > since),
                key=lambda f: int(f["tick"]),
            )
            for f in frames:
                self.handle_truth(f, live=False)
            seen += len(frames)
            if not frames or all(_more(r) is False for r in replies):
                break
        return seen

    def catch_up(self) -> None:
        n_c = self.catch_up_contacts()
        n_t = self.catch_up_truth()
        if n_c or n_t:
            log.info("referee: caught up %d contact events, %d truth frames", n_c, n_t)
        self._save_progress(force=True)

    # ------------------------------------------------------------------ score
    def scoreboard(self) -> Scoreboard:
        return self.state.scoreboard()

    def reply_dict(self) -> dict[str, Any]:
        return score_reply(
            self.scoreboard(),
            field=self.cfg.field,
            truth_tick=self.state.truth_tick,
            time_s=self.truth_time_s,
            contact_seq=self.state.contact_seq,
            dropped=self.dropped.snapshot(),
            duplicates=self.state.duplicates,
            received=dict(self.received),
            finished=bool(self.cfg.goals) and set(self.cfg.goals) <= self.state.arrived,
        )

    def answer(self, query: zenoh.Query) -> None:
        """``referee/score[?match_id=M][;sync]``: the score (only M's referee answers; ``sync``
        catches up from the simulator's logs first), on its own key, so that a wildcard query
        (``soccer/**``) knows the kind."""
        self._reply(query, "referee_score", self._score_page)

    def answer_events(self, query: zenoh.Query) -> None:
        """``log/events?since=CURSOR[;match_id=M]``: the stored events of this match (or of
        match M in the same store; a referee whose store lacks M stays silent) recorded after
        CURSOR, a page at a time; the reply's ``since`` is the cursor to ask from next, ``more``
        says whether to."""
        self._reply(query, "events_log", self._events_page)

    def _score_page(self, params: Any) -> dict[str, Any] | None:
        want = params.get("match_id")
        if want is not None and want != self.cfg.match_id:
            return None  # another referee's match
        if params.get("sync") is not None:
            self.catch_up()
        return self.reply_dict()

    def _events_page(self, params: Any) -> dict[str, Any] | None:
        match_id = params.get("match_id") or self.cfg.match_id
        if match_id != self.cfg.match_id and self.store.match(match_id) is None:
            return None  # another referee's match, not in this store
        try:
            cursor = int(params.get("since") or -1)
        except ValueError:
            cursor = -1
        rows, more = self.store.events_after(match_id, cursor, self.cfg.events_page)
        return {
            "match_id": match_id,
            "since": rows[-1][0] if rows else cursor,
            "more": more,
            "events": [ev.to_msg() for _, ev in rows],
        }

    def _reply(
        self,
        query: zenoh.Query,
        kind: str,
        page: Callable[[Any], dict[str, Any] | None],
    ) -> None:
        """Answer ``query`` with ``page(parameters)`` encoded as ``kind`` on ``kind``'s own key
        (nothing when it returns None); a failure is logged, never raised into the loop."""
        try:
            msg = page(query.parameters)
            if msg is not None:
                reply_msg(query, kind, msg, keys.field_key(self.cfg.field, kind))
        except Exception:
            log.exception("referee: %s query failed", kind)
        finally:
            with contextlib.suppress(Exception):
                query.drop()

    # ------------------------------------------------------------------ loop
    def run(self, session: zenoh.Session) -> None:
        self.session = session
        fld = self.cfg.field
        subs = [
            session.declare_subscriber(keys.field_key(fld, kind), self._on_sample(kind))
            for kind in ("truth", "contacts")
        ]
        queryable = session.declare_queryable(
            keys.field_key(fld, "referee_score"), lambda q: self._push(("query", q))
        )
        events_log = session.declare_queryable(
            keys.field_key(fld, "events_log"), lambda q: self._push(("events_query", q))
        )
        self.publisher = declare_msgpack_publisher(session, keys.field_key(fld, "referee_event"))
        try:
            self._publish(self.store.events(self.cfg.match_id, unpublished_only=True))
            self.catch_up()
            token = session.liveliness().declare_token(
                keys.alive_key(fld, "referee", self.cfg.match_id)
            )
            try:
                self._loop()
            finally:
                token.undeclare()
        finally:
            self._save_progress(force=True)
            queryable.undeclare()
            events_log.undeclare()
            for s in subs:
                s.undeclare()
            self.publisher.undeclare()
            self.publisher = None

    def _loop(self) -> None:
        deadline = (
            time.monotonic() + self.cfg.max_runtime_s
            if self.cfg.max_runtime_s is not None
            else None
        )
        while not self.stop.is_set():
            if deadline is not None and time.monotonic() >= deadline:
                break
            try:
                item = self.inbox.get(timeout=0.05)
            except queue.Empty:
                self._save_progress()
                continue
            self.handle(item)
            self._save_progress()


def _more(reply: Mapping[str, Any]) -> bool | None:
    """The log reply's "more items" flag (``truncated``; ``more`` accepted too); None if absent."""
    for k in ("truncated", "more"):
        v = reply.get(k)
        if isinstance(v, bool):
            return v
    return None


def main(config: RefereeConfig, stop: threading.Event | None = None) -> int:
    """Run the referee until SIGTERM/SIGINT, ``stop`` is set or ``max_runtime_s``; exit code."""
    stop = stop or threading.Event()
    restore: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():

        def on_signal(signum: int, frame: FrameType | None) -> None:
            stop.set()

        for sig in (signal.SIGTERM, signal.SIGINT):
            restore[sig] = signal.signal(sig, on_signal)
    try:
        return _serve(config, stop)
    except sqlite3.Error as exc:
        log.error("referee: SQLite failed (%s): %s", config.db_path, exc)
        return 1
    finally:
        for signum, old in restore.items():
            signal.signal(signum, old)


def _serve(config: RefereeConfig, stop: threading.Event) -> int:
    with RefereeStore(config.db_path) as store:
        service = RefereeService(config, store, stop)
        try:
            session_cm = zenoh.open(make_config(config.zenoh))
        except zenoh.ZError as exc:
            log.error("referee: cannot open a Zenoh session: %s", exc)
            return 1
        with session_cm as session:
            service.run(session)
        board = service.scoreboard()
        log.info(
            "referee %s: %d events, dropped %s",
            config.match_id,
            board.events,
            service.dropped.snapshot(),
        )
        if config.print_scoreboard:
            print(format_scoreboard(board), flush=True)
            if service.dropped.total:
                print(f"dropped messages: {service.dropped.snapshot()}", file=sys.stderr)
    return 0
