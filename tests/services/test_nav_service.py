"""The nav service as a real process over real Zenoh: commands per pose, bad input survived."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any

import msgpack
import zenoh

import schemas
from schemas import keys
from services.procs import ServiceProcess
from tests.services.helpers import wait_alive, wait_until

FIELD = "field0"
RID = "b1"
ENC = zenoh.Encoding("application/msgpack")
# Zenoh's default for put is to drop under congestion; on a loaded CI machine a burst of puts can
# overflow the transmission queue, and a test that counts deliveries must not lose any.
BLOCK = zenoh.CongestionControl.BLOCK


class _Inbox:
    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.wheels: dict[int, list[float]] = {}
        self.status: list[dict[str, Any]] = []

    def on_wheels(self, s: zenoh.Sample) -> None:
        msg = schemas.decode("wheels", s.payload.to_bytes())
        with self.cond:
            self.wheels[msg["tick"]] = msg["wheel_speeds_radps"]
            self.cond.notify_all()

    def on_status(self, s: zenoh.Sample) -> None:
        msg = schemas.decode("nav_status", s.payload.to_bytes())
        with self.cond:
            self.status.append(msg)
            self.cond.notify_all()

    def wait_tick(self, tick: int, timeout_s: float) -> list[float] | None:
        deadline = time.monotonic() + timeout_s
        with self.cond:
            while tick not in self.wheels and time.monotonic() < deadline:
                self.cond.wait(deadline - time.monotonic())
            return self.wheels.get(tick)


def _put(session: zenoh.Session, kind: str, msg: dict[str, Any]) -> None:
    session.put(
        keys.robot_key(FIELD, RID, kind),
        schemas.encode(kind, msg),
        encoding=ENC,
        congestion_control=BLOCK,
    )


def _sensors(session: zenoh.Session, tick: int, x: float, ranges: list[float]) -> None:
    t = tick * 0.05
    _put(session, "ir", {"tick": tick, "time_s": t, "ranges_m": ranges})
    time.sleep(0.02)  # outside lockstep, nav plans on each pose with the latest IR
    _put(
        session,
        "pose",
        {
            "tick": tick,
            "time_s": t,
            "x_m": x,
            "y_m": 0.0,
            "yaw_rad": 0.0,
            "vx_mps": 0.0,
            "vy_mps": 0.0,
            "cov": [0.0] * 9,
        },
    )


def _nav_state(session: zenoh.Session) -> dict[str, Any]:
    replies = [
        schemas.decode("robot_state", r.ok.payload.to_bytes())
        for r in session.get(
            keys.robot_key(FIELD, RID, "robot_state"),
            timeout=5.0,
            consolidation=zenoh.ConsolidationMode.NONE,
        )
        if r.ok is not None
    ]
    assert [r["source"] for r in replies] == ["nav"]
    return replies[0]


def _first_command(s: zenoh.Session, inbox: _Inbox, nav: ServiceProcess) -> tuple[int, list[float]]:
    """The nav's first command planned with an IR scan: (its tick, its wheel speeds).

    A tick's IR and pose reach the nav on separate subscriber threads, so its pose can be planned
    before its IR is handled, however long the test waits between the two puts (20 ms) on a
    loaded machine: the nav then answers "no-ir" with zero wheel speeds.  Only that case is sent
    again, as the next tick (the IR is there by then), at most 5 times, each time saying so."""
    free = [math.inf] * 9
    for tick in range(5):
        _sensors(s, tick, 0.0, free)
        wheels = inbox.wait_tick(tick, 10.0)
        assert wheels is not None, nav.output()
        status = _nav_state(s)["status"]
        assert status["tick"] == tick, status
        if status["mode"] != "no-ir":
            return tick, wheels
        print(f"nav planned tick {tick}'s pose before its IR was handled: the next tick")
    raise AssertionError(f"no IR in 5 ticks: {nav.output()}")


def test_nav_answers_every_pose_and_survives_malformed_payloads(
    router_endpoint: str, client_session: zenoh.Session, spawn: Callable[..., ServiceProcess]
) -> None:
    inbox = _Inbox()
    s = client_session
    subs = [
        s.declare_subscriber(keys.robot_key(FIELD, RID, "wheels"), inbox.on_wheels),
        s.declare_subscriber(keys.robot_key(FIELD, RID, "nav_status"), inbox.on_status),
    ]
    nav = spawn(
        "nav",
        "nav",
        "--connect",
        router_endpoint,
        "--robot",
        RID,
        "--goal",
        "5,0",
        "--planner",
        "pfoa",
        "--scenario-timeout",
        "0.3",
    )
    assert wait_alive(s, keys.alive_key(FIELD, "nav", RID), 30.0), nav.output()
    time.sleep(0.3)  # subscriptions propagate after the token

    free = [math.inf] * 9
    start, first = _first_command(s, inbox, nav)
    assert max(abs(w) for w in first) > 0.1  # a goal 5 m ahead: it drives

    # Every subscribed key gets garbage, wrong types, NaN, wrong lengths and an oversized payload.
    bad_payloads: list[tuple[str, bytes]] = []
    for kind in ("ir", "pose", "goal"):
        key = keys.robot_key(FIELD, RID, kind)
        bad_payloads += [
            (key, b"\xc1\xff garbage"),
            (key, msgpack.packb({"v": 1, "tick": "seven"})),
            (key, msgpack.packb([1, 2, 3])),
            (key, b"\x00" * (schemas.max_payload_bytes(kind) + 1)),
        ]
    nan_ir = {"v": 1, "tick": 1, "time_s": 0.05, "ranges_m": [math.nan] * 9}
    short_ir = {"v": 1, "tick": 1, "time_s": 0.05, "ranges_m": [1.0] * 8}
    nan_goal = {"v": 1, "x_m": math.nan, "y_m": 0.0}
    bad_payloads += [
        (keys.robot_key(FIELD, RID, "ir"), msgpack.packb(nan_ir)),
        (keys.robot_key(FIELD, RID, "ir"), msgpack.packb(short_ir)),
        (keys.robot_key(FIELD, RID, "goal"), msgpack.packb(nan_goal)),
        (keys.field_key(FIELD, "clock"), b"not msgpack at all \xc1"),
    ]
    for key, payload in bad_payloads:
        s.put(key, payload, encoding=ENC, congestion_control=BLOCK)

    # it still answers, and it is still heading for the same goal
    for tick in range(start + 1, start + 6):
        _sensors(s, tick, 0.0, free)
        assert inbox.wait_tick(tick, 10.0) is not None, nav.output()

    # the drops are counted per reason in nav/status and in the state queryable
    # subscriber callbacks run on their own threads: a bad payload on one key may be counted
    # after a later good one on another, so keep stepping until the count settles
    tick = start + 6

    def counted() -> int:
        nonlocal tick
        _sensors(s, tick, 0.0, free)
        inbox.wait_tick(tick, 5.0)
        tick += 1
        with inbox.cond:
            return sum(inbox.status[-1]["dropped"].values())

    settled = wait_until(lambda: counted() >= len(bad_payloads), 20.0)
    with inbox.cond:
        last = inbox.status[-1]
    assert settled, (len(bad_payloads), last["dropped"], nav.output())
    assert sum(last["dropped"].values()) == len(bad_payloads), last["dropped"]
    assert any(r.startswith("ir: ranges_m") for r in last["dropped"]), last["dropped"]
    assert sum(_nav_state(s)["dropped"].values()) == len(bad_payloads)
    assert nav.alive()
    for sub in subs:
        sub.undeclare()
    assert nav.stop(timeout_s=10.0) == 0


def test_nav_rejects_a_bad_robot_id(spawn: Callable[..., ServiceProcess]) -> None:
    nav = spawn("nav-bad", "nav", "--connect", "tcp/127.0.0.1:9", "--robot", "B 1", "--goal", "1,1")
    rc = nav.wait(30.0)
    assert rc not in (None, 0)
    assert "does not match" in nav.output()
