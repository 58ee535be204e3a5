"""Realtime: a killed nav's robot is stopped by the watchdog; a restarted nav brings it home."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh

import schemas
from schemas import keys
from services.procs import ServiceProcess
from tests.services.helpers import wait_until

ROOT = Path(__file__).resolve().parents[2]
FIELD = "field0"
WATCHDOG_S = 0.25


def _state(session: zenoh.Session, rid: str) -> dict[str, Any] | None:
    for r in session.get(
        keys.robot_key(FIELD, rid, "robot_state"),
        timeout=2.0,
        consolidation=zenoh.ConsolidationMode.NONE,
    ):
        if r.ok is None:
            continue
        msg = schemas.decode("robot_state", r.ok.payload.to_bytes())
        if msg["source"] == "sim":
            return msg
    return None


def test_killed_nav_stops_its_robot_and_a_restart_brings_it_home(
    router_endpoint: str,
    client_session: zenoh.Session,
    spawn: Callable[..., ServiceProcess],
    tmp_path: Path,
) -> None:
    common = ["--connect", router_endpoint, "--field", FIELD]
    # soccer-2's two robots crossing through the centre, on 4.5 m diagonals instead of 9 m
    # (the robot under way, stopped, and brought home, in half the time)
    soccer2 = (ROOT / "sim" / "scenarios" / "soccer-2.toml").read_text()
    for a, b in (("[-4.0, -2.0]", "[-2.0, -1.0]"), ("[4.0, 2.0]", "[2.0, 1.0]"),
                 ("[-4.0, 2.0]", "[-2.0, 1.0]"), ("[4.0, -2.0]", "[2.0, -1.0]")):  # fmt: skip
        assert soccer2.count(a) == 1
        soccer2 = soccer2.replace(a, b)
    scenario = tmp_path / "soccer-2-short.toml"
    scenario.write_text(soccer2)
    navs = {rid: spawn(f"nav-{rid}", "nav", *common, "--robot", rid) for rid in ("b1", "y1")}
    sim = spawn(
        "sim",
        "sim",
        *common,
        "--scenario",
        str(scenario),
        "--mode",
        "realtime",
        "--duration",
        "90",
        "--out",
        str(tmp_path / "out"),
        "--no-progress",
    )
    s = client_session
    # the robot is under way
    assert wait_until(
        lambda: (st := _state(s, "b1")) is not None and st["command_age_s"] is not None, 60.0
    ), sim.output() + navs["b1"].output()
    assert wait_until(
        lambda: (
            (st := _state(s, "b1")) is not None
            and not st["watchdog_stopped"]
            and max(abs(w) for w in st["wheels_applied_radps"]) > 0.5
        ),
        30.0,
    ), sim.output() + navs["b1"].output()

    # a wildcard query gets the sim's state of every robot, each on its own key
    replies = [
        (str(r.ok.key_expr), schemas.decode("robot_state", r.ok.payload.to_bytes()))
        for r in s.get(
            keys.robot_pattern(FIELD, "robot_state"),
            timeout=2.0,
            consolidation=zenoh.ConsolidationMode.NONE,
        )
        if r.ok is not None
    ]
    sim_replies = sorted((k, m["robot"]) for k, m in replies if m["source"] == "sim")
    assert sim_replies == [(keys.robot_key(FIELD, rid, "robot_state"), rid) for rid in ("b1", "y1")]

    navs["b1"].kill()  # SIGKILL: no goodbye
    assert wait_until(lambda: (st := _state(s, "b1")) is not None and st["watchdog_stopped"], 5.0)
    st = _state(s, "b1")
    assert st is not None
    assert st["wheels_applied_radps"] == [0.0, 0.0, 0.0]
    # measured by the sim on its own clock: the robot was stopped when its latest command was at
    # most watchdog_s old — plus however late the stopping tick ran (a loaded machine), also
    # measured by the sim — and no older command was ever applied
    late_s = st["watchdog_stop_tick_late_s"]
    assert late_s is not None and late_s >= 0.0, st
    assert st["watchdog_stopped_after_s"] <= WATCHDOG_S + late_s + 1e-6, st
    assert st["max_applied_command_age_s"] <= WATCHDOG_S, st

    # the robot physically comes to rest (wheel acceleration limit) and stays there: waited for
    # on its true speed (a loaded machine's sim may run late), then held for 0.5 s
    def at_rest() -> bool:
        st = _state(s, "b1")
        return st is not None and math.hypot(st["truth"]["vx_mps"], st["truth"]["vy_mps"]) < 1e-3

    assert wait_until(at_rest, 10.0), _state(s, "b1")
    st1 = _state(s, "b1")
    time.sleep(0.5)
    st2 = _state(s, "b1")
    assert st1 is not None
    assert st2 is not None
    moved = abs(st2["truth"]["x_m"] - st1["truth"]["x_m"]) + abs(
        st2["truth"]["y_m"] - st1["truth"]["y_m"]
    )
    assert moved < 0.01

    # y1 is unaffected
    sty = _state(s, "y1")
    assert sty is not None
    assert not sty["watchdog_stopped"]

    # a restarted nav instance brings b1 home
    spawn("nav-b1-again", "nav", *common, "--robot", "b1")
    assert wait_until(lambda: (st := _state(s, "b1")) is not None and st["arrived"], 80.0), (
        sim.output()
    )
    assert sim.wait(60.0) == 0, sim.output()
    lateness = json.loads((tmp_path / "out" / "sim_stats.json").read_text())["realtime_tick_late_s"]
    assert lateness["ticks"] > 0 and late_s <= lateness["max_s"], lateness
