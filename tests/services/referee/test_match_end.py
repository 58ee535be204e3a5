"""The referee ends a match on the simulator's last clock: a match_end event with the reason
(stored, published), and the score says ``finished`` — also when time ran out."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import pytest
import zenoh

import schemas
from services.referee.store import RefereeStore
from tests.services.referee.test_service import FIELD, _in_thread_config, _referee_in_thread
from tests.services.referee.zhelp import free_port, get_score, router_config

ENC = zenoh.Encoding(schemas.ENCODING)


def _put(session: zenoh.Session, suffix: str, kind: str, msg: dict[str, Any]) -> None:
    session.put(f"soccer/{FIELD}/{suffix}", schemas.encode(kind, msg), encoding=ENC,
                congestion_control=zenoh.CongestionControl.BLOCK)  # fmt: skip


@pytest.mark.timeout(90)
def test_a_timed_out_match_ends_finished_with_its_reason(tmp_path: Path) -> None:
    port = free_port()
    cfg = _in_thread_config("timeout-match", tmp_path, port)
    events: list[dict[str, Any]] = []
    lock = threading.Lock()

    def on_event(sample: zenoh.Sample) -> None:
        with lock:
            events.append(schemas.decode("referee_event", sample.payload.to_bytes()))

    with zenoh.open(router_config(port)) as session:
        sub = session.declare_subscriber(f"soccer/{FIELD}/referee/events", on_event)
        with _referee_in_thread(cfg, session):
            robot = {"id": "b1", "x_m": 5.0, "y_m": 0.0, "yaw_rad": 0.0, "vx_mps": 0.0,
                     "vy_mps": 0.0, "omega_radps": 0.0}  # fmt: skip
            _put(session, "truth", "truth", {"tick": 0, "time_s": 0.0, "robots": [robot]})
            (before,) = get_score(session, FIELD, cfg.match_id)
            assert before["finished"] is False
            clock = {"tick": 200, "time_s": 10.0, "dt_s": 0.05, "mode": "lockstep",
                     "match_id": cfg.match_id, "running": False,
                     "end_reason": "time_up"}  # fmt: skip
            _put(session, "clock", "clock", {**clock, "match_id": "another-match"})
            _put(session, "clock", "clock", clock)
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline and not any(e["kind"] == "match_end" for e in events):
                time.sleep(0.05)
            (score,) = get_score(session, FIELD, cfg.match_id)
        sub.undeclare()
    ends = [e for e in events if e["kind"] == "match_end"]
    assert len(ends) == 1, events
    assert ends[0]["details"]["reason"] == "time_up"
    assert ends[0]["details"]["missing"] == ["b1"]
    assert score["finished"] is True
    assert score["end"] == {"reason": "time_up", "tick": 200}
    assert score["events"] == 0  # the end scores nothing
    with RefereeStore(cfg.db_path) as store:
        assert [e.kind for e in store.events(cfg.match_id)] == ["match_end"]
