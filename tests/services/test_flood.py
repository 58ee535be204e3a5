"""A flood of malformed messages on every key and queryable of a lockstep match changes nothing.

The flood (>= 20 000 messages: garbage, wrong types, NaN, unbounded field names, thousands of
distinct field names, integers past 64-bit range, oversized payloads) runs while the match is
under way and while ``nav/status`` is subscribed (the nav encodes its status then).  The
results must equal the in-process run's, every dropped message must be counted by the service
that received it, under a bounded set of reasons that carry no text of the messages.

Each robot's nav runs in a process of its own here, so a malformed pose on one robot's key is
received twice: by that robot's nav (counted as its own drop) and by the other nav process's
peer table, which subscribes every robot's pose (counted there, and published in that process's
robot's drops under ``peer table: …`` reasons).
"""

from __future__ import annotations

import collections
import dataclasses
import json
import math
import os
import threading
from pathlib import Path
from typing import Any

import msgpack
import pytest
import zenoh

import schemas
from schemas import keys
from services.match import run_match
from services.peers import TABLE_REASON
from sim.runner import run_inproc, write_results
from sim.scenarios import load_scenario
from tests.services.helpers import wait_until

FIELD = "field0"
ROBOTS = ("b1", "y1")
FLOOD_MESSAGES = 20_000
MARK = "zz-flood-name"  # in every invented field name: must never appear in a reason

GOOD: dict[str, dict[str, Any]] = {
    "ir": {"tick": 1, "time_s": 0.05, "ranges_m": [1.0] * 9},
    "pose": {"tick": 1, "time_s": 0.05, "x_m": 0.0, "y_m": 0.0, "yaw_rad": 0.0,
             "vx_mps": 0.0, "vy_mps": 0.0, "cov": [0.0] * 9},
    "goal": {"x_m": 1.0, "y_m": 1.0},
    "clock": {"tick": 1, "time_s": 0.05, "dt_s": 0.05, "mode": "lockstep"},
    "wheels": {"tick": 1, "time_s": 0.05, "wheel_speeds_radps": [1.0, 1.0, 1.0]},
    "truth": {"tick": 1, "time_s": 0.05, "robots": []},
    "contacts": {"tick": 1, "time_s": 0.05, "events": []},
}  # fmt: skip


def _malformed(kind: str, i: int) -> bytes:
    """The ``i``-th malformed payload for ``kind`` (a cycle of ten sorts)."""
    good = GOOD[kind]
    first_num = next(k for k, v in good.items() if isinstance(v, float))
    sort = i % 10
    if sort == 0:
        return b"\xc1\x00\xff not msgpack"
    if sort == 1:
        return msgpack.packb(["a", "list"])
    if sort == 2:
        return msgpack.packb({"v": 1, **good, first_num: "text"})
    if sort == 3:
        return msgpack.packb({"v": 1, **good, first_num: math.nan})
    if sort == 4:  # one unbounded field name
        return msgpack.packb({"v": 1, **good, MARK + "x" * 5000: 1})
    if sort == 5:  # a new field name every time
        return msgpack.packb({"v": 1, **good, f"{MARK}-{i}": 1})
    if sort == 6:  # past the 64-bit signed range (msgpack uint64)
        big = {k: 2**64 - 1 for k, v in good.items() if isinstance(v, int)}
        big = big or {first_num: 2**64 - 1}
        return msgpack.packb({"v": 1, **good, **big})
    if sort == 7:  # a nested value under an invented name, an invented schema version
        return msgpack.packb({"v": 2**63, **good, f"{MARK}{i}": {"a": [1] * 100}})
    if sort == 8 and i % 200 == 8:  # oversized (now and then: they are 64 kB each)
        return b"\x91" + b"\x00" * (schemas.max_payload_bytes(kind) + 16)
    return msgpack.packb({"v": 1, **{k: v for k, v in good.items() if k != first_num}})


def _targets() -> list[tuple[str, str, str]]:
    """(key, kind, who counts it) for every key a service of the match subscribes."""
    out = []
    for rid in ROBOTS:
        for kind in ("ir", "pose", "goal"):
            out.append((keys.robot_key(FIELD, rid, kind), kind, f"nav-{rid}"))
        out.append((keys.robot_key(FIELD, rid, "wheels"), "wheels", "sim"))
    out.append((keys.field_key(FIELD, "clock"), "clock", "clock"))  # every nav, the referee
    out += [(keys.field_key(FIELD, k), k, "referee") for k in ("truth", "contacts")]
    return out


BAD_QUERIES = (
    "log/events?since=99999999999999999999",
    "log/events?since=-99999999999999999999",
    "log/events?since=1e400",
    "log/contacts?since=99999999999999999999",
    "log/truth?since=18446744073709551616",
    "referee/score?match_id=" + "x" * 3000,
    "scenario?" + "a" * 3000,
    "robot/b1/state?since=nan",
)


def _rss_mb() -> dict[str, float]:
    """Resident memory (MB) of this process (it hosts the router) and of its children (the
    services run_match started), by their command name."""
    out: dict[str, float] = {}
    me = os.getpid()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            status = (entry / "status").read_text()
            cmd = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        pid, ppid = int(entry.name), int(fields.get("PPid", "0").strip() or 0)
        if pid != me and ppid != me:
            continue
        name = "router+test" if pid == me else " ".join(c.decode() for c in cmd[3:5])
        kb = float(fields.get("VmRSS", "0 kB").split()[0])
        out[f"{name} ({pid})"] = kb / 1024.0
    return out


def _counts(session: zenoh.Session) -> dict[str, int]:
    """Drops per counting service, from their own state replies and the referee's score."""
    out: dict[str, int] = {}
    for rid in ROBOTS:
        key = keys.robot_key(FIELD, rid, "robot_state")  # the sim and the nav both answer
        for reply in session.get(key, timeout=3.0, consolidation=zenoh.ConsolidationMode.NONE):
            if reply.ok is None:
                continue
            st = schemas.decode("state", reply.ok.payload.to_bytes())
            who = "sim" if st["source"] == "sim" else f"nav-{rid}"
            # a lockstep tick given up on for a peer's pose is no message received, so it is
            # left out of the received-message count (the flood's drops are what is counted);
            # the process's peer table's drops (other robots' poses) are counted apart
            table = {k: v for k, v in st["dropped"].items() if k.startswith(TABLE_REASON)}
            out[who] = sum(
                v for k, v in st["dropped"].items() if k != "peers: late" and k not in table
            )
            if who != "sim":
                out[f"table-{who}"] = sum(table.values())
                out[f"table-reasons-{who}"] = len(table)
            out[f"reasons-{who}"] = len(st["dropped"]) - len(table)
            for reason in st["dropped"]:
                assert MARK not in reason and len(reason) <= 120, reason
    sel = keys.field_key(FIELD, "referee_score")
    for reply in session.get(sel, timeout=3.0):
        if reply.ok is not None:
            score = schemas.decode("referee_score", reply.ok.payload.to_bytes())
            dropped = {k: v for k, v in score["dropped"].items() if "bad query" not in k}
            out["referee"] = sum(dropped.values())
            for reason in score["dropped"]:
                assert MARK not in reason and len(reason) <= 120, reason
    return out


def test_every_flood_payload_is_malformed() -> None:
    for kind in GOOD:
        for i in range(400):
            with pytest.raises(schemas.SchemaError):
                schemas.decode(kind, _malformed(kind, i))


def test_a_flood_of_malformed_messages_changes_nothing_and_is_counted(
    tmp_path: Path, router_endpoint: str, client_session: zenoh.Session
) -> None:
    scenario = dataclasses.replace(load_scenario("soccer-2"), duration_s=16.0)
    write_results(run_inproc(scenario, seed=3, progress=False), tmp_path / "inproc")
    enc = zenoh.Encoding("application/msgpack")
    targets = _targets()
    # built before the match, so that the flood's pace is the puts' alone
    rounds = -(-FLOOD_MESSAGES // len(targets))
    payloads = [
        (key, kind, who, _malformed(kind, i)) for i in range(rounds) for key, kind, who in targets
    ]
    sent: collections.Counter[str] = collections.Counter()
    poses_sent: collections.Counter[str] = collections.Counter()  # per robot's nav
    statuses: list[dict[str, Any]] = []
    clock = {"started": threading.Event(), "ended": threading.Event()}
    flood_done = threading.Event()
    counted: dict[str, Any] = {}
    memory: dict[str, dict[str, float]] = {}
    errors: list[str] = []

    def on_status(sample: zenoh.Sample) -> None:
        statuses.append(schemas.decode("nav_status", sample.payload.to_bytes()))

    def on_clock(sample: zenoh.Sample) -> None:
        try:
            msg = schemas.decode("clock", sample.payload.to_bytes())
        except schemas.SchemaError:
            return  # our own flood
        (clock["started"] if msg.get("running", True) else clock["ended"]).set()

    subs = [
        client_session.declare_subscriber(keys.robot_pattern(FIELD, "nav_status"), on_status),
        client_session.declare_subscriber(keys.field_key(FIELD, "clock"), on_clock),
    ]

    def flood() -> None:
        if not clock["started"].wait(120.0):
            errors.append("the match never started")
            return
        memory["before"] = _rss_mb()
        for key, kind, who, payload in payloads:
            if clock["ended"].is_set():
                break
            client_session.put(
                key, payload, encoding=enc, congestion_control=zenoh.CongestionControl.BLOCK
            )
            sent[who] += 1
            poses_sent[who] += kind == "pose"
        flood_done.set()
        memory["after"] = _rss_mb()
        # every drop counted: each service's own counters reach what was sent to it
        want = {
            "sim": sent["sim"],
            "referee": sent["referee"] + sent["clock"],
            **{f"nav-{r}": sent[f"nav-{r}"] + sent["clock"] for r in ROBOTS},
            # the other robots' poses, in this robot's process's peer table
            **{
                f"table-nav-{r}": sum(poses_sent[f"nav-{o}"] for o in ROBOTS if o != r)
                for r in ROBOTS
            },
        }

        def settled() -> bool:
            counted["last"] = _counts(client_session)
            return all(counted["last"].get(k) == v for k, v in want.items())

        ok = wait_until(settled, 30.0, step_s=0.5)
        counted["want"], counted["ok"] = want, ok

    def query_flood() -> None:
        """The queryables too: every reply to a bad cursor is an error reply."""
        clock["started"].wait(120.0)
        while not flood_done.is_set() and not clock["ended"].is_set():
            for q in BAD_QUERIES:
                for reply in client_session.get(f"soccer/{FIELD}/{q}", timeout=1.0):
                    if q.startswith("log/") and reply.ok is not None:
                        errors.append(f"{q} answered ok")
                    if reply.err is not None:
                        refused[q] += 1
                queries[q] += 1

    queries: collections.Counter[str] = collections.Counter()
    refused: collections.Counter[str] = collections.Counter()
    th = threading.Thread(target=flood, daemon=True)
    th.start()
    qth = threading.Thread(target=query_flood, daemon=True)
    qth.start()
    try:
        run_match(
            scenario,
            seed=3,
            out_dir=tmp_path / "zenoh",
            progress=False,
            scenario_ref="soccer-2",
            extra_sim_args=("--duration", "16", "--command-timeout", "15", "--linger", "3"),
            router=router_endpoint,
            max_nav_processes=len(ROBOTS),  # one robot per nav process (the module's docstring)
        )
    finally:
        clock["ended"].set()
        th.join(60.0)
        qth.join(10.0)
        for s in subs:
            s.undeclare()
    assert not errors, errors
    assert min(queries[q] for q in BAD_QUERIES) >= 1, queries
    # an out-of-range cursor is answered, with an error
    assert all(refused[q] >= 1 for q in BAD_QUERIES if q.startswith("log/")), refused
    total = sum(sent.values())
    assert total >= FLOOD_MESSAGES, f"the match ended after {total} messages"
    assert flood_done.is_set()
    assert counted.get("ok"), (counted.get("last"), counted.get("want"))
    # a fixed vocabulary: 2000+ distinct invented field names gave a handful of reasons
    last = counted["last"]
    assert all(last[f"reasons-nav-{r}"] <= 40 for r in ROBOTS), last
    assert all(last[f"table-reasons-nav-{r}"] <= 40 for r in ROBOTS), last
    assert _results(tmp_path / "inproc") == _results(tmp_path / "zenoh")
    # memory stays bounded: no process grew by more than 64 MB over the flood
    growth = {
        k: memory["after"][k] - v for k, v in memory["before"].items() if k in memory["after"]
    }
    print("memory before, after the flood (MB):", memory)
    assert growth and max(growth.values()) < 64.0, growth
    assert statuses, "nav/status was subscribed but nothing arrived"
    assert {s["robot"] for s in statuses} == set(ROBOTS)


def _results(out: Path) -> dict[str, Any]:
    return json.loads((out / "results.json").read_text())
