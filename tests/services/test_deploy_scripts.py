"""deploy/start.sh and deploy/stop.sh start the stack as separate processes and stop it cleanly."""

from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path

from tests.services.helpers import run_start_sh

ROOT = Path(__file__).resolve().parents[2]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _all_arrive(run_dir: Path) -> None:
    """Wait (≤ 240 s) for the sim's results.json; every navigated robot arrived."""
    results = run_dir / "results" / "results.json"
    deadline = time.monotonic() + 240
    while not results.exists() and time.monotonic() < deadline:
        time.sleep(0.5)
    assert results.exists(), (run_dir / "sim.log").read_text()
    time.sleep(1.0)  # results.json is written before the sim exits
    res = json.loads(results.read_text())
    assert all(r["reached"] for r in res["robots"] if r["navigated"]), res["robots"]


def _stop(env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    """Run deploy/stop.sh (the callers check it after their ``finally``)."""
    return subprocess.run(["bash", str(ROOT / "deploy/stop.sh")], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)  # fmt: skip


def _assert_stopped_cleanly(stop: subprocess.CompletedProcess[str]) -> None:
    assert stop.returncode == 0, stop.stderr
    assert "killing" not in stop.stdout, stop.stdout  # every service honoured SIGTERM


def test_start_runs_a_lockstep_match_and_stop_ends_every_process(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    env = dict(os.environ, RUN_DIR=str(run_dir), PFOA=str(ROOT / ".venv/bin/pfoa-soccer"),
               PY=str(ROOT / ".venv/bin/python"))  # fmt: skip
    start, _ = run_start_sh(["soccer-2", "--mode", "lockstep"], env, run_dir, 60)
    try:
        assert start.returncode == 0, start.stderr
        pids = {p.stem: int(p.read_text()) for p in run_dir.glob("*.pid")}
        assert set(pids) == {"router", "referee", "nav-b1", "nav-y1", "sim"}, pids
        _all_arrive(run_dir)
    finally:
        stop = _stop(env)
    _assert_stopped_cleanly(stop)
    assert not list(run_dir.glob("*.pid"))
    for name, pid in pids.items():
        assert not _alive(pid), name
    # the referee recorded the match durably
    assert (run_dir / "referee.sqlite").stat().st_size > 0


def test_start_secure_runs_the_match_in_the_secure_profile(tmp_path: Path) -> None:
    from services.secure import load_profile

    run_dir, creds = tmp_path / "run", tmp_path / "creds"
    env = dict(os.environ, RUN_DIR=str(run_dir), PFOA=str(ROOT / ".venv/bin/pfoa-soccer"),
               PY=str(ROOT / ".venv/bin/python"), SECURE_DIR=str(creds))  # fmt: skip
    start, port = run_start_sh(["soccer-2", "--mode", "lockstep", "--secure"], env, run_dir, 120)
    pids: dict[str, int] = {}
    try:
        assert start.returncode == 0, start.stderr
        assert f"tls/127.0.0.1:{port}" in start.stdout and "viewer.json5" in start.stdout
        pids = {p.stem: int(p.read_text()) for p in run_dir.glob("*.pid")}
        assert set(pids) == {"router", "referee", "nav-b1", "nav-y1", "sim"}, pids
        # every service is a client of the TLS router, as its own principal
        argv = {
            n: Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0") for n, pid in pids.items()
        }
        assert f"tls/127.0.0.1:{port}".encode() in argv["router"]
        assert str(creds / "router.json5").encode() in argv["router"]
        for name in ("referee", "nav-b1", "nav-y1", "sim"):
            assert str(creds / f"{name}.json5").encode() in argv[name], argv[name]
            assert b"client" in argv[name] and f"tls/127.0.0.1:{port}".encode() in argv[name]
        _all_arrive(run_dir)
    finally:
        stop = _stop(env)
    _assert_stopped_cleanly(stop)
    for name, pid in pids.items():
        assert not _alive(pid), name
    # the referee scored the match; no secret reached a log or the terminal
    assert (run_dir / "referee.sqlite").stat().st_size > 0
    secrets = load_profile(creds).secrets()
    assert secrets
    printed = start.stdout + start.stderr + stop.stdout
    logs = "".join(p.read_text(errors="replace") for p in run_dir.glob("*.log"))
    assert not [x for x in secrets if x in logs or x in printed]
