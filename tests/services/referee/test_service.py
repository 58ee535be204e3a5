"""The referee service over real Zenoh on loopback, against the scripted fake simulator.

* kill-and-restart: two referee processes watch the same scripted match; one is SIGKILLed mid-match
  and started again while the match goes on; both end with the score that the pure rules give for
  the whole script, and nothing is counted or stored twice;
* bad payloads on both subscribed keys are dropped and counted per reason; the service keeps
  scoring, and a second run on the same file resumes from SQLite.
"""

from __future__ import annotations

import contextlib
import re
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import msgpack
import pytest
import zenoh

import schemas
from services.referee.rules import (
    RefereeRules,
    RefereeState,
    ScoreWeights,
    format_score_reply,
    format_scoreboard,
)
from services.referee.service import RefereeConfig, main
from services.referee.store import RefereeStore
from services.transport import ZenohEndpoints
from tests.services.referee import fakesim
from tests.services.referee.zhelp import (
    RefereeProcess,
    free_port,
    get_score,
    router_config,
    wait_alive,
    wait_score,
)

FIELD = "reftest"


def expected_board(match_id: str) -> Any:
    """The score of the whole script by the pure rules, fed in order with nothing lost."""
    st = RefereeState(match_id, fakesim.GOALS, RefereeRules(), ScoreWeights())
    for t in fakesim.scripted_match():
        st.on_truth(t.truth)
        if t.contacts:
            st.on_contacts(t.contacts)
    return st


def _comparable(score: dict[str, Any]) -> tuple[Any, ...]:
    return (score["robots"], score["teams"], score["counts"], score["events"])


@pytest.mark.timeout(120)
def test_kill_and_restart_matches_uninterrupted_run(tmp_path: Path) -> None:
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    script = fakesim.scripted_match()
    final_tick, final_seq = script[-1].truth["tick"], fakesim.last_seq(script)
    goals = [f"--goal={rid}={x},{y}" for rid, (x, y) in fakesim.GOALS.items()]

    def args(match_id: str) -> list[str]:
        return [
            "--connect",
            endpoint,
            "--field",
            FIELD,
            "--match-id",
            match_id,
            "--db",
            str(tmp_path / f"{match_id}.sqlite"),
            *goals,
        ]

    published: list[tuple[str, str]] = []
    lock = threading.Lock()

    def on_event(sample: zenoh.Sample) -> None:
        ev = schemas.decode("referee_event", sample.payload.to_bytes())
        with lock:
            published.append((ev["match_id"], ev["id"]))

    procs: list[RefereeProcess] = []
    with zenoh.open(router_config(port)) as session:
        sim = fakesim.FakeSim(session, FIELD)
        sub = session.declare_subscriber(f"soccer/{FIELD}/referee/events", on_event)
        try:
            ref_a = RefereeProcess(args("ma"), tmp_path / "ma.log")
            procs.append(ref_a)
            ref_b = RefereeProcess(args("mb"), tmp_path / "mb.log")
            procs.append(ref_b)
            for m, p in (("ma", ref_a), ("mb", ref_b)):
                assert wait_alive(session, f"soccer/{FIELD}/alive/referee/{m}", 30.0), p.output()
            killed_at = None
            for t in script:
                tick = t.truth["tick"]
                sim.publish(t)
                if tick == 50:
                    # b has scored the first part of the match, then dies without a word
                    wait_score(
                        session,
                        FIELD,
                        "mb",
                        truth_tick=50,
                        contact_seq=3,
                        timeout_s=15.0,
                        sync=False,
                    )
                    assert ref_b.kill(signal.SIGKILL) == -signal.SIGKILL
                    killed_at = tick
                if tick == 110:  # restarted while the match goes on; it catches up from the log
                    ref_b = RefereeProcess(args("mb"), tmp_path / "mb.log")
                    procs.append(ref_b)
                if tick == 150:  # ... and sees the end of the match live (a lost tick, a replay)
                    assert wait_alive(session, f"soccer/{FIELD}/alive/referee/mb", 30.0)
                time.sleep(0.012)
            assert killed_at == 50
            # a referee started after the last tick has only its start-up catch-up to go by
            ref_c = RefereeProcess(args("mc"), tmp_path / "mc.log")
            procs.append(ref_c)
            assert wait_alive(session, f"soccer/{FIELD}/alive/referee/mc", 30.0), ref_c.output()
            late = get_score(session, FIELD, "mc")  # no sync: what it has on its own
            score_a = wait_score(
                session, FIELD, "ma", truth_tick=final_tick, contact_seq=final_seq, timeout_s=20.0
            )
            score_b = wait_score(
                session, FIELD, "mb", truth_tick=final_tick, contact_seq=final_seq, timeout_s=30.0
            )
            both = get_score(session, FIELD)  # no match_id: every referee answers
            # the stored events, paged by cursor from log/events (b: its two runs' events)
            logged: dict[str, list[str]] = {}
            for m in ("ma", "mb"):
                logged[m], cursor = [], -1
                for _ in range(50):
                    (page,) = [  # one reply: the referees of other matches stay silent
                        schemas.decode("events_log", r.ok.payload.to_bytes())
                        for r in session.get(
                            f"soccer/{FIELD}/log/events?match_id={m};since={cursor}",
                            timeout=5.0,
                            consolidation=zenoh.ConsolidationMode.NONE,
                        )
                        if r.ok is not None
                    ]
                    assert page["match_id"] == m
                    logged[m] += [e["id"] for e in page["events"]]
                    cursor = page["since"]
                    if not page["more"]:
                        break
            assert sorted(s["match_id"] for s in both) == ["ma", "mb", "mc"]
            assert sim.queries["truth"] > 0
            assert sim.queries["contacts"] > 0
        finally:
            sub.undeclare()
            sim.close()
            rcs = [p.kill(signal.SIGTERM) for p in procs if p.proc.poll() is None]
            for p in procs:
                p.close()
    assert rcs == [0, 0, 0], [p.output()[-3000:] for p in procs]

    want = expected_board("ma")
    board = want.scoreboard()
    # the script's facts, independently of the referee: arrivals at their ticks (b1's arrival
    # tick was lost live and must come from the log), 4 fouls, 2 contacts... see fakesim
    arrivals = {e.robots[0]: e.tick for e in want.events.values() if e.kind == "arrival"}
    assert arrivals == {"b2": 29, "y1": 81, "b1": 155}
    assert board.counts == {"arrival": 3, "foul": 4, "contact": 3, "collision": 4}
    expected = {r.robot: r for r in board.robots}

    for score in (score_a, score_b):
        assert score["duplicates"] >= 1, score  # the republished batches
        assert score["received"]["truth"] > 0, score
        assert score["received"]["truth_log"] > 0, score  # the lost tick came from the log
        assert score["received"]["contacts_log"] > 0, score
        assert score["dropped"] == {}
        assert score["events"] == board.events
        assert score["counts"] == board.counts
        for rid, row in score["robots"].items():
            assert row["points"] == expected[rid].points, rid
            assert row["arrival_time_s"] == expected[rid].arrival_time_s, rid
        assert score["teams"] == {t.team: t.points for t in board.teams}
    assert _comparable(score_a) == _comparable(score_b)
    assert score_a["finished"] is False  # y2 never arrives
    assert format_score_reply(score_a) == format_scoreboard(board)
    assert len(late) == 1
    assert _comparable(late[0]) == _comparable(score_a)
    assert late[0]["received"].get("truth", 0) == 0  # all of it came from the log

    # nothing stored twice, nothing left unpublished, and b's two runs stored the same events as a
    stored = {}
    for m in ("ma", "mb"):
        with RefereeStore(tmp_path / f"{m}.sqlite") as store:
            evs = store.events(m)
            assert len(evs) == board.events
            assert len({e.id for e in evs}) == len(evs)
            assert store.events(m, unpublished_only=True) == []
            stored[m] = sorted((e.tick, e.kind, e.robots, e.source) for e in evs)
    assert stored["ma"] == stored["mb"]
    for m in ("ma", "mb"):
        with RefereeStore(tmp_path / f"{m}.sqlite") as store:
            assert sorted(logged[m]) == sorted(e.id for e in store.events(m)), m
    with lock:
        pub = list(published)
    for m in ("ma", "mb"):
        ids = [i for mm, i in pub if mm == m]
        assert len(set(ids)) == board.events  # every event reached subscribers
    assert len([i for mm, i in pub if mm == "ma"]) == board.events  # a published each once
    out_b = (tmp_path / "mb.log").read_text(errors="replace")
    assert "Scoreboard" in out_b
    # the restarted run resumed from SQLite: it loaded the first part's events and watermarks
    assert re.search(r"referee mb: loaded [1-9]\d* events, truth tick [1-9]\d*", out_b), out_b


def _bad_payloads() -> list[tuple[str, bytes, str]]:
    """(key suffix, payload, expected drop reason)."""
    good_truth = {
        "tick": 1,
        "time_s": 0.05,
        "robots": [
            {
                "id": "b1",
                "x_m": 0.0,
                "y_m": 0.0,
                "yaw_rad": 0.0,
                "vx_mps": 0.0,
                "vy_mps": 0.0,
                "omega_radps": 0.0,
            }
        ],
    }
    nan_truth = {"v": 1, **good_truth}
    nan_truth["robots"] = [{**good_truth["robots"][0], "x_m": float("nan")}]
    wrong_type = {"v": 1, "tick": "one", "time_s": 0.0, "robots": []}
    no_version = dict(good_truth)
    contact = {
        "seq": 0,
        "kind": "begin",
        "a": "b1",
        "b": "y1",
        "tick": 1,
        "time_s": 0.05,
        "rel_speed_mps": 2.0,
        "impulse_ns": 0.1,
        "va_mps": [1.0, 0.0],
        "vb_mps": [0.0, 0.0],
    }
    short_v = {"v": 1, "tick": 1, "time_s": 0.05, "events": [{**contact, "va_mps": [1.0]}]}
    neg_speed = {"v": 1, "tick": 1, "time_s": 0.05, "events": [{**contact, "rel_speed_mps": -1}]}
    pack = msgpack.packb
    return [
        ("truth", b"\xc1garbage", "truth: <payload>: malformed"),
        ("truth", pack([1, 2, 3]), "truth: <payload>: type"),
        ("truth", pack(nan_truth), "truth: robots[0].x_m: non_finite"),
        ("truth", pack(wrong_type), "truth: tick: type"),
        ("truth", pack(no_version), "truth: v: missing"),
        ("truth", b"\x00" * 70_000, "truth: <payload>: too_large"),
        ("contacts", b"", "contacts: <payload>: malformed"),
        ("contacts", pack(short_v), "contacts: events[0].va_mps: length"),
        ("contacts", pack(neg_speed), "contacts: events[0].rel_speed_mps: range"),
        ("contacts", b"\x00" * (1 << 20), "contacts: <payload>: too_large"),
    ]


def _run_main(cfg: RefereeConfig, stop: threading.Event, rc: list[int]) -> None:
    rc.append(main(cfg, stop))


@contextlib.contextmanager
def _referee_in_thread(cfg: RefereeConfig, session: zenoh.Session) -> Iterator[None]:
    """The referee's ``main(cfg)`` in a thread, alive on ``session``'s router, for the block;
    then stopped, and it must end (within 15 s) with exit code 0."""
    stop = threading.Event()
    rc: list[int] = []
    th = threading.Thread(target=_run_main, args=(cfg, stop, rc), daemon=True)
    th.start()
    try:
        assert wait_alive(session, f"soccer/{cfg.field}/alive/referee/{cfg.match_id}", 20.0)
        yield
    finally:
        stop.set()
        th.join(timeout=15)
    assert not th.is_alive()
    assert rc == [0]


def _in_thread_config(match_id: str, tmp_path: Path, port: int) -> RefereeConfig:
    """A referee run in this process (``_run_main``) for robot b1, on the router at ``port``."""
    return RefereeConfig(
        match_id=match_id,
        field=FIELD,
        db_path=tmp_path / "ref.sqlite",
        zenoh=ZenohEndpoints(connect=(f"tcp/127.0.0.1:{port}",)),
        goals={"b1": (0.0, 0.0)},
        query_timeout_s=0.5,
        print_scoreboard=False,
    )


@pytest.mark.timeout(60)
def test_bad_payloads_are_dropped_counted_and_scoring_goes_on(tmp_path: Path) -> None:
    port = free_port()
    cfg = _in_thread_config("bad", tmp_path, port)
    enc = zenoh.Encoding(schemas.ENCODING)
    block = zenoh.CongestionControl.BLOCK
    with zenoh.open(router_config(port)) as session:
        for run in (1, 2):
            with _referee_in_thread(cfg, session):
                if run == 1:
                    bad = _bad_payloads()
                    for suffix, payload, _ in bad:
                        session.put(
                            f"soccer/{FIELD}/{suffix}",
                            payload,
                            encoding=enc,
                            congestion_control=block,
                        )
                    session.put(
                        f"soccer/{FIELD}/truth",
                        schemas.encode(
                            "truth",
                            {
                                "tick": 3,
                                "time_s": 0.15,
                                "robots": [
                                    {
                                        "id": "b1",
                                        "x_m": 0.1,
                                        "y_m": 0.0,
                                        "yaw_rad": 0.0,
                                        "vx_mps": 0.0,
                                        "vy_mps": 0.0,
                                        "omega_radps": 0.0,
                                    }
                                ],
                            },
                        ),
                        encoding=enc,
                    )
                    session.put(
                        f"soccer/{FIELD}/contacts",
                        schemas.encode(
                            "contacts",
                            {
                                "tick": 4,
                                "time_s": 0.2,
                                "events": [
                                    {
                                        "seq": 0,
                                        "kind": "begin",
                                        "a": "b1",
                                        "b": "wall",
                                        "tick": 4,
                                        "time_s": 0.2,
                                        "rel_speed_mps": 0.5,
                                        "impulse_ns": 0.1,
                                        "va_mps": [0.5, 0.0],
                                        "vb_mps": [0.0, 0.0],
                                    }
                                ],
                            },
                        ),
                        encoding=enc,
                    )
                    score = wait_score(
                        session,
                        FIELD,
                        "bad",
                        truth_tick=3,
                        contact_seq=0,
                        timeout_s=10.0,
                        sync=False,
                    )
                    want: dict[str, int] = {}
                    for _, _, reason in bad:
                        want[reason] = want.get(reason, 0) + 1
                    # a large payload may overtake or trail the small ones: poll (bounded)
                    deadline = time.monotonic() + 10.0
                    while score["dropped"] != want and time.monotonic() < deadline:
                        time.sleep(0.05)
                        score = get_score(session, FIELD, "bad")[0]
                    assert score["dropped"] == want
                    first = score
                else:
                    # a second run on the same file: the events are loaded, not re-scored
                    score = wait_score(
                        session,
                        FIELD,
                        "bad",
                        truth_tick=3,
                        contact_seq=0,
                        timeout_s=10.0,
                        sync=True,
                    )
                    assert score["dropped"] == {}
                    assert score["robots"] == first["robots"]
                assert score["counts"] == {"arrival": 1, "foul": 0, "contact": 0, "collision": 1}
                assert score["robots"]["b1"]["arrival_time_s"] == 0.15
                assert score["finished"] is True  # b1, the only robot with a goal, arrived
                assert score["robots"]["b1"]["points"] == pytest.approx(100 - 0.15 - 10 - 10 * 0.5)
    with RefereeStore(cfg.db_path) as store:
        assert len(store.events("bad")) == 2


@pytest.mark.timeout(60)
def test_score_reply_carries_its_own_key_for_a_wildcard_query(tmp_path: Path) -> None:
    """``zenoh get -s 'soccer/**'`` must be able to tell the score reply by its key (the codec of
    zenoh-cli validates and names a reply by its key; the query's ``**`` says nothing)."""
    port = free_port()
    cfg = _in_thread_config("keys", tmp_path, port)
    with zenoh.open(router_config(port)) as session, _referee_in_thread(cfg, session):
        for selector in (f"soccer/{FIELD}/**", f"soccer/{FIELD}/referee/*?match_id=keys"):
            replies = [
                r.ok
                for r in session.get(
                    selector, timeout=3.0, consolidation=zenoh.ConsolidationMode.NONE
                )
                if r.ok is not None
            ]
            by_key = {str(r.key_expr): r for r in replies}
            want = {f"soccer/{FIELD}/referee/score"}
            if "**" in selector:  # the events log answers too, on its own key
                want.add(f"soccer/{FIELD}/log/events")
            assert set(by_key) == want and len(replies) == len(want)
            for key, r in by_key.items():
                msg = schemas.decode(schemas.kind_for_key(key), r.payload.to_bytes())
                assert msg["match_id"] == "keys"
