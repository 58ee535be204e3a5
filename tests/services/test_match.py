"""End-to-end matches over real Zenoh: separate router, nav, referee and sim processes."""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import time
from pathlib import Path
from typing import Any

import msgpack
import numpy as np
import pytest
import zenoh

import schemas
from schemas import keys
from services.match import run_match
from sim.runner import run_inproc, write_results
from sim.scenarios import load_scenario


def _results(out: Path) -> dict[str, Any]:
    return json.loads((out / "results.json").read_text())


def test_lockstep_over_zenoh_gives_the_inproc_results(tmp_path: Path) -> None:
    scenario = dataclasses.replace(load_scenario("soccer-2"), duration_s=20.0)
    inproc_dir, zenoh_dir = tmp_path / "inproc", tmp_path / "zenoh"
    write_results(run_inproc(scenario, seed=7, progress=False), inproc_dir)
    run_match(
        scenario,
        seed=7,
        out_dir=zenoh_dir,
        progress=False,
        scenario_ref="soccer-2",
        extra_sim_args=("--duration", "20", "--command-timeout", "15"),
        referee=False,
    )
    a, b = _results(inproc_dir), _results(zenoh_dir)
    assert a["robots"], a
    assert a == b


def test_lockstep_with_a_robot_held_after_arrival_gives_the_inproc_results(
    tmp_path: Path,
) -> None:
    """The give-way corridor (tests/sim/test_hold_after_arrival.py), 12 s: a arrives at 3 s
    and is held (its nav keeps commanding it) while b comes at it; over Zenoh in lockstep the
    results and the trajectory are the in-process ones bit for bit."""
    from tests.sim.test_hold_after_arrival import GIVE_WAY_CORRIDOR

    ref = tmp_path / "give-way-corridor.toml"
    ref.write_text(GIVE_WAY_CORRIDOR.replace("duration_s = 30.0", "duration_s = 12.0"))
    scenario = load_scenario(str(ref))
    assert scenario.holds_after_arrival and scenario.duration_s == 12.0
    inproc_dir, zenoh_dir = tmp_path / "inproc", tmp_path / "zenoh"
    inproc = run_inproc(scenario, seed=0, progress=False)
    write_results(inproc, inproc_dir)
    run_match(
        scenario,
        seed=0,
        out_dir=zenoh_dir,
        progress=False,
        scenario_ref=str(ref),
        extra_sim_args=("--command-timeout", "15"),
        referee=False,
    )
    a, b = _results(inproc_dir), _results(zenoh_dir)
    assert a == b
    ia = inproc.robot("a")
    assert ia.reached and ia.time_s is not None and ia.time_s < 4.0
    traj = inproc.trajectory
    assert traj is not None
    i = scenario.robot_ids.index("a")
    moved = np.hypot(*traj.state[traj.t_s >= ia.time_s, i, 0:2].T)
    assert moved.max() > 0.15  # a moved for b after its arrival (held, not standing)
    with np.load(inproc_dir / "trajectory.npz") as x, np.load(zenoh_dir / "trajectory.npz") as y:
        assert sorted(x.files) == sorted(y.files)
        for k in x.files:
            nan = x[k].dtype.kind == "f"
            assert np.array_equal(x[k], y[k], equal_nan=nan), k


@pytest.mark.slow
def test_dynamic_scene_every_robot_arrives_without_crash_fouls(tmp_path: Path) -> None:
    """soccer-movers: 6 navigated robots, each its own nav process, through 4 scripted movers."""
    scenario = load_scenario("soccer-movers")
    assert len(scenario.navigated) >= 6
    assert len(scenario.robots) > len(scenario.navigated)
    run_match(scenario, seed=1, out_dir=tmp_path, progress=False, max_nav_processes=6)
    res = _results(tmp_path)
    by_id = {r["id"]: r for r in res["robots"]}
    for rid in (r.id for r in scenario.navigated):
        assert by_id[rid]["reached"], by_id[rid]
        assert math.isfinite(by_id[rid]["time_s"])
    score = json.loads((tmp_path / "score.json").read_text())
    for rid in (r.id for r in scenario.navigated):
        assert score["robots"][rid]["arrived"], score["robots"][rid]
        assert score["robots"][rid]["fouls"] == 0, score["robots"][rid]
    # the referee saw every contact the simulator recorded
    contacts = [e for e in res["events"] if e["type"] == "contact" and e["kind"] == "begin"]
    seen = sum(r["contacts"] + r["collisions"] + r["fouls"] for r in score["robots"].values())
    assert seen >= len(contacts)


def _bad_payloads(kind: str) -> list[bytes]:
    """Garbage, wrong types, NaN, wrong lengths and an oversized payload for one kind."""
    good = {
        "ir": {"tick": 1, "time_s": 0.05, "ranges_m": [1.0] * 9},
        "pose": {"tick": 1, "time_s": 0.05, "x_m": 0.0, "y_m": 0.0, "yaw_rad": 0.0,
                 "vx_mps": 0.0, "vy_mps": 0.0, "cov": [0.0] * 9},
        "goal": {"x_m": 1.0, "y_m": 1.0},
        "clock": {"tick": 1, "time_s": 0.05, "dt_s": 0.05, "mode": "lockstep"},
        "wheels": {"tick": 1, "time_s": 0.05, "wheel_speeds_radps": [1.0, 1.0, 1.0]},
        "truth": {"tick": 1, "time_s": 0.05, "robots": []},
        "contacts": {"tick": 1, "time_s": 0.05, "events": []},
    }[kind]  # fmt: skip
    first_num = next(k for k, v in good.items() if isinstance(v, float))
    first_list = next((k for k, v in good.items() if isinstance(v, list) and v), None)
    out = [
        b"\xc1\x00\xff not msgpack",
        msgpack.packb(["a", "list"]),
        msgpack.packb({"v": 1, **good, first_num: "text"}),
        msgpack.packb({"v": 1, **good, first_num: math.nan}),
        b"\x91" + b"\x00" * (schemas.max_payload_bytes(kind) + 16),
    ]
    if first_list:
        out.append(msgpack.packb({"v": 1, **good, first_list: good[first_list][:-1]}))
    return out


def test_malformed_payloads_on_every_key_change_nothing(
    tmp_path: Path, router_endpoint: str, client_session: zenoh.Session
) -> None:
    """Bad payloads on every key a service subscribes are dropped and counted; the lockstep
    match still gives exactly the in-process results."""
    scenario = dataclasses.replace(load_scenario("soccer-2"), duration_s=10.0)
    write_results(run_inproc(scenario, seed=3, progress=False), tmp_path / "inproc")
    f = "field0"
    targets = [
        (keys.robot_key(f, rid, kind), kind)
        for rid in ("b1", "y1")
        for kind in ("ir", "pose", "goal", "wheels")
    ] + [(keys.field_key(f, k), k) for k in ("clock", "truth", "contacts")]
    enc = zenoh.Encoding("application/msgpack")
    sent = [0]
    stop = threading.Event()
    nav_drops: dict[str, int] = {}

    def on_status(sample: zenoh.Sample) -> None:
        msg = schemas.decode("nav_status", sample.payload.to_bytes())
        nav_drops[msg["robot"]] = sum(msg["dropped"].values())

    sub = client_session.declare_subscriber(keys.robot_pattern(f, "nav_status"), on_status)

    def chaos() -> None:
        deadline = time.monotonic() + 120.0
        rounds = 0
        while not stop.is_set() and time.monotonic() < deadline and rounds < 2000:
            for key, kind in targets:
                for payload in _bad_payloads(kind):
                    client_session.put(key, payload, encoding=enc)
                    sent[0] += 1
            rounds += 1
            stop.wait(0.05)

    th = threading.Thread(target=chaos, daemon=True)
    th.start()
    try:
        run_match(
            scenario,
            seed=3,
            out_dir=tmp_path / "zenoh",
            progress=False,
            scenario_ref="soccer-2",
            extra_sim_args=("--duration", "10", "--command-timeout", "15"),
            router=router_endpoint,
        )
    finally:
        stop.set()
        th.join(10.0)
        sub.undeclare()
    assert sent[0] > 100
    assert _results(tmp_path / "inproc") == _results(tmp_path / "zenoh")
    stats = json.loads((tmp_path / "zenoh" / "sim_stats.json").read_text())
    assert sum(stats["dropped"].values()) > 0, stats
    assert all(k.startswith("wheels: ") for k in stats["dropped"]), stats
    assert nav_drops.get("b1", 0) > 0, nav_drops
    assert nav_drops.get("y1", 0) > 0, nav_drops
    score = json.loads((tmp_path / "zenoh" / "score.json").read_text())
    assert score["robots"]["b1"]["fouls"] == 0


def test_default_nav_processes_one_per_core_at_most_six(monkeypatch: pytest.MonkeyPatch) -> None:
    from services import match

    for cores, want in ((1, 1), (2, 2), (4, 4), (6, 6), (32, 6)):
        monkeypatch.setattr(match.os, "sched_getaffinity", lambda _pid, n=cores: set(range(n)))
        assert match.default_nav_processes() == want
    # 22 robots on two cores: two processes of eleven
    robots = [f"r{i}" for i in range(22)]
    assert [len(g) for g in match._chunks(robots, 2)] == [11, 11]
