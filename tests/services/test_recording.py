"""Record a field to MCAP and replay it: file layout, timing, and a replayed match re-scored."""

from __future__ import annotations

import dataclasses
import json
import logging
import threading
import time
from pathlib import Path
from typing import Any

import msgpack
import pytest
import zenoh
from mcap.reader import make_reader
from mcap.writer import Writer

import schemas
from services.lifecycle import StopFlag
from services.match import run_match
from services.procs import ServiceProcess, free_port
from services.recording import (
    RecordedMessage,
    ReplayConfig,
    main_replay,
    read_recording,
    remap_field,
    replay_messages,
)
from services.transport import ZenohEndpoints, make_config
from sim.scenarios import load_scenario
from tests.services.helpers import wait_alive, wait_until


def test_remap_field_changes_only_the_field() -> None:
    assert remap_field("soccer/a/robot/b1/ir", "b") == "soccer/b/robot/b1/ir"
    assert remap_field("soccer/a/clock", None) == "soccer/a/clock"
    assert remap_field("other/a/clock", "b") == "other/a/clock"


def test_replay_keeps_the_recorded_offsets_divided_by_speed() -> None:
    now = [100.0]
    slept: list[float] = []

    def sleep(s: float) -> None:
        slept.append(s)
        now[0] += s

    msgs = [
        RecordedMessage("soccer/f/clock", b"a", 1_000_000_000, 0),
        RecordedMessage("soccer/f/scenario", b"s", 1_500_000_000, 0),
        RecordedMessage("soccer/f/truth", b"b", 3_000_000_000, 0),
    ]
    put: list[tuple[str, bytes, float]] = []
    scen: list[str] = []
    n = replay_messages(
        iter(msgs),
        lambda k, p: put.append((k, p, now[0])),
        speed=2.0,
        field_name="g",
        on_scenario=lambda k, p: scen.append(k),
        clock=lambda: now[0],
        sleep=sleep,
    )
    assert n == 2
    assert [(k, t) for k, _, t in put] == [("soccer/g/clock", 100.0), ("soccer/g/truth", 101.0)]
    assert scen == ["soccer/g/scenario"]  # answered, not published
    assert slept == [0.25, 0.75]


def _write_recording(path: Path, field: str, n: int) -> list[tuple[str, bytes]]:
    """An MCAP file of a scenario reply, then ``n`` messages on the field's clock, truth and
    contacts keys in turn (returned)."""
    kinds = ("clock", "truth", "contacts")
    msgs = [(f"soccer/{field}/{kinds[i % 3]}", b"m%d" % i) for i in range(n)]
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        channels: dict[str, int] = {}
        for i, (key, payload) in enumerate([(f"soccer/{field}/scenario", b"s"), *msgs]):
            if key not in channels:
                channels[key] = w.register_channel(key, "msgpack", 0)
            t_ns = 1_000_000 * i
            w.add_message(channels[key], t_ns, payload, t_ns, i)
        w.finish()
    return msgs


def _replay_in_thread(cfg: ReplayConfig) -> threading.Thread:
    t = threading.Thread(
        target=main_replay, args=(cfg, StopFlag(install_signals=False)), daemon=True
    )
    t.start()
    return t


def test_replay_waits_for_a_late_subscriber_and_it_misses_nothing(
    tmp_path: Path, router_endpoint: str, client_session: zenoh.Session
) -> None:
    rec = tmp_path / "r.mcap"
    msgs = _write_recording(rec, "rec", 30)
    cfg = ReplayConfig(
        rec,
        speed=0.0,
        field="late",
        zenoh=ZenohEndpoints("peer", (router_endpoint,)),
        wait_subscribers_s=60.0,
    )
    t = _replay_in_thread(cfg)
    # the replay is up (it answers its scenario); the subscriber comes well after that
    assert wait_until(
        lambda: any(r.ok is not None for r in client_session.get("soccer/late/scenario")), 30.0
    )
    time.sleep(2.0)
    assert t.is_alive()  # still waiting
    got: list[tuple[str, bytes]] = []
    sub = client_session.declare_subscriber(
        "soccer/late/**", lambda s: got.append((str(s.key_expr), s.payload.to_bytes()))
    )
    t.join(60.0)
    assert not t.is_alive()
    assert wait_until(lambda: len(got) >= len(msgs), 10.0, 0.05)
    sub.undeclare()
    assert got == [(remap_field(k, "late"), p) for k, p in msgs]


def test_replay_warns_of_keys_nobody_subscribes_and_replays_all_the_same(
    tmp_path: Path,
    router_endpoint: str,
    client_session: zenoh.Session,
    caplog: pytest.LogCaptureFixture,
) -> None:
    rec = tmp_path / "r.mcap"
    msgs = _write_recording(rec, "rec", 9)
    got: list[str] = []
    sub = client_session.declare_subscriber(  # the clock only
        "soccer/rec/clock", lambda s: got.append(s.payload.to_bytes().decode())
    )
    cfg = ReplayConfig(rec, speed=0.0, zenoh=ZenohEndpoints("peer", (router_endpoint,)),
                       wait_subscribers_s=2.0)  # fmt: skip
    with caplog.at_level(logging.WARNING, logger="services.recording"):
        t = _replay_in_thread(cfg)
        t.join(60.0)
    assert not t.is_alive()
    assert wait_until(lambda: len(got) == 3, 10.0, 0.05), got
    sub.undeclare()
    assert got == [p.decode() for k, p in msgs if k.endswith("/clock")]
    warned = [r.getMessage() for r in caplog.records if "no subscriber" in r.getMessage()]
    assert len(warned) == 1
    assert "soccer/rec/truth, soccer/rec/contacts" in warned[0]
    assert "soccer/rec/clock" not in warned[0]
    with pytest.raises(ValueError, match="not a field kind"):
        main_replay(dataclasses.replace(cfg, wait_subscribers=("nope",)))


def _score(session: zenoh.Session, field: str, match_id: str, tick: int) -> dict[str, Any] | None:
    for reply in session.get(f"soccer/{field}/referee/score?match_id={match_id}", timeout=2.0):
        if reply.ok is not None:
            s = schemas.decode("referee_score", reply.ok.payload.to_bytes())
            if int(s.get("truth_tick", -1)) >= tick:
                return s
    return None


def test_a_replayed_match_scored_by_a_fresh_referee_gives_the_original_score(
    tmp_path: Path, router_endpoint: str
) -> None:
    rec = tmp_path / "match.mcap"
    run_match(
        load_scenario("soccer-2"),
        seed=0,
        out_dir=tmp_path / "run",
        progress=False,
        router=router_endpoint,
        record=rec,
    )
    original = json.loads((tmp_path / "run" / "score.json").read_text())
    assert original["events"] >= 2  # both robots arrive

    # the file: one channel per key, msgpack as published, the key's JSON Schema attached
    with rec.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    topics = {ch.topic: ch for ch in summary.channels.values()}
    for key in ("soccer/field0/truth", "soccer/field0/robot/b1/ir", "soccer/field0/scenario"):
        ch = topics[key]
        assert ch.message_encoding == "msgpack"
        sch = summary.schemas[ch.schema_id]
        assert sch.encoding == "jsonschema"
        assert json.loads(sch.data) == schemas.schema(schemas.kind_for_key(key))
    truth = [m for m in read_recording(rec) if m.key == "soccer/field0/truth"]
    assert len(truth) > 100
    assert all(m.publish_time_ns > 1.7e18 for m in truth)  # Zenoh (Unix-epoch) timestamps
    ticks = [msgpack.unpackb(m.payload)["tick"] for m in truth]
    assert ticks == sorted(ticks) and len(set(ticks)) == len(ticks)

    # replay on another field of a fresh router, scored by a fresh referee
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    router_conf = make_config(ZenohEndpoints(mode="router", listen=(endpoint,)))
    with zenoh.open(router_conf):
        ref = ServiceProcess(
            "referee2",
            [
                "referee",
                "serve",
                "--connect",
                endpoint,
                "--field",
                "replay",
                "--match-id",
                "again",
                "--db",
                str(tmp_path / "again.sqlite"),
                "--scenario",
                "soccer-2",
                "--no-scoreboard",
            ],
            tmp_path / "logs",
        ).start()
        conf = make_config(ZenohEndpoints(mode="peer", connect=(endpoint,)))
        try:
            with zenoh.open(conf) as session:
                assert wait_alive(session, "soccer/replay/alive/referee/again", 30.0)
                got_scenario: list[bytes] = []
                stop = StopFlag(install_signals=False)
                cfg = ReplayConfig(
                    rec, speed=0.0, field="replay", zenoh=ZenohEndpoints("peer", (endpoint,))
                )
                t = threading.Thread(target=main_replay, args=(cfg, stop), daemon=True)
                t.start()

                def scenario_answered() -> bool:
                    for r in session.get("soccer/replay/scenario", timeout=1.0):
                        if r.ok is not None:
                            got_scenario.append(r.ok.payload.to_bytes())
                    return bool(got_scenario)

                assert wait_until(scenario_answered, 20.0, 0.2)
                assert schemas.decode("scenario", got_scenario[0])["name"] == "soccer-2"
                t.join(120.0)
                assert not t.is_alive()
                again: dict[str, Any] | None = None

                def scored() -> bool:
                    nonlocal again
                    again = _score(session, "replay", "again", ticks[-1])
                    return again is not None

                assert wait_until(scored, 30.0, 0.2)
        finally:
            ref.stop()
    assert again is not None
    assert again["teams"] == original["teams"]
    assert again["robots"] == original["robots"]
    assert again["events"] == original["events"]


@pytest.mark.parametrize(
    ("option", "value"),
    [("--wait-timeout", "-1"), ("--wait-timeout", "inf"), ("--start-delay", "inf"),
     ("--start-delay", "nan")],
)  # fmt: skip
def test_replay_rejects_a_wait_that_is_negative_or_not_finite(
    tmp_path: Path, router_endpoint: str, capsys: pytest.CaptureFixture[str], option: str,
    value: str,
) -> None:  # fmt: skip
    """A clear error, not a wait that never ends (inf), a traceback (an Event's wait of inf
    overflows) or a replay that silently does not wait (-1)."""
    from services.cli import main as cli_main

    rec = tmp_path / "r.mcap"
    _write_recording(rec, "rec", 3)
    args = ["replay", str(rec), "--connect", router_endpoint, "--speed", "0", option, value]
    assert cli_main([*args, "--wait-subscribers", ""]) == 2
    assert f"error: {option} must be a finite number >= 0" in capsys.readouterr().out
