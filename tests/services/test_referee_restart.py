"""The referee, SIGKILLed mid-match against the real simulator and started again, ends with the
same score as an uninterrupted referee of the same lockstep scenario and seed."""

from __future__ import annotations

import dataclasses
import json
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh

import schemas
from schemas import keys
from services.match import run_match
from services.procs import ServiceProcess
from sim.scenarios import load_scenario
from tests.services.helpers import wait_alive, wait_until

SCENARIO = "soccer-movers"
SEED = 2
DURATION_S = 30.0
KILL_AT_TICK = 150


def _comparable(score: dict[str, Any]) -> dict[str, Any]:
    return {"robots": score["robots"], "teams": score["teams"], "events": score["events"]}


def _score(session: zenoh.Session, match_id: str, want_tick: int) -> dict[str, Any]:
    selector = f"{keys.field_key('field0', 'referee_score')}?match_id={match_id}"
    latest: dict[str, Any] = {}

    def caught_up() -> bool:
        for r in session.get(selector, timeout=2.0):
            if r.ok is not None:
                latest.update(schemas.decode("referee_score", r.ok.payload.to_bytes()))
        return int(latest.get("truth_tick", -1)) >= want_tick

    assert wait_until(caught_up, 20.0, step_s=0.2), latest
    return latest


def test_killed_referee_catches_up_and_scores_the_same(
    tmp_path: Path,
    router_endpoint: str,
    client_session: zenoh.Session,
    spawn: Callable[..., ServiceProcess],
) -> None:
    scenario = dataclasses.replace(load_scenario(SCENARIO), duration_s=DURATION_S)
    sim_args = ("--duration", str(DURATION_S), "--command-timeout", "15")
    # A: an uninterrupted match
    run_match(scenario, seed=SEED, out_dir=tmp_path / "a", progress=False, scenario_ref=SCENARIO,
              match_id="whole", router=router_endpoint, extra_sim_args=sim_args)  # fmt: skip
    score_a = json.loads((tmp_path / "a" / "score.json").read_text())
    assert score_a["events"] > 0

    # B: the same match, the referee killed at tick 150 and started again
    common = ["--connect", router_endpoint]
    ref_args = ["referee", "serve", *common, "--match-id", "killed", "--scenario", SCENARIO,
                "--db", str(tmp_path / "b.sqlite"), "--no-scoreboard"]  # fmt: skip
    referee = spawn("referee-1", *ref_args)
    navigated = ",".join(r.id for r in scenario.navigated)
    spawn("nav", "nav", *common, "--robots", navigated)
    assert wait_alive(client_session, keys.alive_key("field0", "referee", "killed"), 30.0)
    tick = [-1]
    passed = threading.Event()

    def on_clock(sample: zenoh.Sample) -> None:
        tick[0] = schemas.decode("clock", sample.payload.to_bytes())["tick"]
        if tick[0] >= KILL_AT_TICK:
            passed.set()

    sub = client_session.declare_subscriber(keys.field_key("field0", "clock"), on_clock)
    sim = spawn("sim", "sim", *common, "--scenario", SCENARIO, "--seed", str(SEED),
                "--match-id", "killed", "--out", str(tmp_path / "b"), "--no-progress",
                "--wait-for", "referee/killed", "--linger", "120", *sim_args)  # fmt: skip
    assert passed.wait(60.0), sim.output()
    referee.kill()  # SIGKILL mid-match
    assert referee.wait(10.0) is not None
    killed_at = tick[0]
    spawn("referee-2", *ref_args)
    # the match's end: the sim writes sim_stats.json, then lingers (answering the referee's
    # catch-up queries) until it is stopped once the referee has scored the last tick
    stats: dict[str, Any] = {}

    def ended() -> bool:
        try:
            stats.update(json.loads((tmp_path / "b" / "sim_stats.json").read_text()))
        except (OSError, ValueError):
            return False
        return True

    assert wait_until(ended, 120.0, step_s=0.2), sim.output()
    sub.undeclare()
    assert KILL_AT_TICK <= killed_at < stats["last_truth_tick"]
    score_b = _score(client_session, "killed", stats["last_truth_tick"])
    assert sim.alive(), sim.output()  # still lingering: the score did not wait for its end
    assert sim.stop(10.0) == 0, sim.output()
    assert _comparable(score_b) == _comparable(score_a)
