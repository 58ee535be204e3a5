"""A whole match over Zenoh (``pfoa-soccer run``: router, referee, nav, the real simulator).

The referee's scoreboard must agree with the contacts and arrivals the simulator recorded in
results.json: per robot, crash fouls, robot contacts, static collisions and arrival times.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from services.referee.store import RefereeStore

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]


@pytest.mark.timeout(240)
def test_scoreboard_matches_the_simulators_contacts(tmp_path: Path) -> None:
    out = tmp_path / "run"
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "services.cli",
            "run",
            "--scenario",
            str(HERE / "data" / "crash.toml"),
            "--out",
            str(out),
            "--no-progress",
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=200,
        check=False,
    )
    logs = ""
    if (out / "logs" / "referee.log").exists():
        logs = (out / "logs" / "referee.log").read_text(errors="replace")[-3000:]
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:] + logs
    results = json.loads((out / "results.json").read_text())
    score = json.loads((out / "score.json").read_text())
    sim = {r["id"]: r for r in results["robots"]}
    ref = score["robots"]

    # the scene does what it is for: a foul, robot contacts, wall collisions, an arrival
    assert sum(r["crash_fouls"] for r in sim.values()) >= 2
    assert sum(r["robot_contacts"] for r in sim.values()) >= 4
    assert sum(r["static_collisions"] for r in sim.values()) >= 1
    assert any(r["reached"] for r in sim.values())

    assert set(ref) == set(sim)
    for rid, s in sim.items():
        r = ref[rid]
        assert r["fouls"] == s["crash_fouls"], rid
        assert r["fouls"] + r["fouled"] + r["contacts"] == s["robot_contacts"], rid
        assert r["collisions"] == s["static_collisions"], rid
        assert r["arrived"] == bool(s.get("reached")), rid
        if r["arrived"]:
            assert r["arrival_time_s"] == pytest.approx(s["time_s"]), rid
    assert score["dropped"] == {}

    # and the same events are in the referee's SQLite file, each once
    with RefereeStore(out / "referee.sqlite") as store:
        (match,) = store.list_matches()
        stored = store.events(match.match_id)
    # the end of the match is stored too (it scores nothing): every robot arrived
    (end,) = [e for e in stored if e.kind == "match_end"]
    assert end.details["reason"] == "all_arrived", end
    evs = [e for e in stored if e.kind != "match_end"]
    assert len(evs) == score["events"] == len({e.id for e in evs})
