"""Nothing left behind: the services of ``pfoa-soccer run`` and of ``deploy/start.sh`` end with
their parent, whatever signal ends it; checked by PID."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from services.procs import free_port
from tests.services.helpers import run_start_sh

ROOT = Path(__file__).resolve().parents[2]
PFOA = str(ROOT / ".venv/bin/pfoa-soccer")


def _ppid_and_state(pid: int) -> tuple[int, str] | None:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rindex(")") + 2 :].split()
    return int(fields[1]), fields[0]


def _children(pid: int) -> set[int]:
    """Live (non-zombie) direct children of ``pid``."""
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            info = _ppid_and_state(int(entry.name))
            if info is not None and info[0] == pid and info[1] != "Z":
                out.add(int(entry.name))
    return out


def _read(path: Path) -> str:
    try:
        return path.read_text(errors="replace")
    except OSError:
        return ""


def _alive(pid: int) -> bool:
    info = _ppid_and_state(pid)
    return info is not None and info[1] != "Z"


def _wait_gone(pids: set[int], timeout_s: float) -> set[int]:
    deadline = time.monotonic() + timeout_s
    left = set(pids)
    while left and time.monotonic() < deadline:
        left = {p for p in left if _alive(p)}
        time.sleep(0.1)
    return left


def _kill_leftovers(pids: set[int]) -> None:
    for p in pids:
        if _alive(p):
            os.kill(p, signal.SIGKILL)


def _realtime_soccer2(tmp_path: Path) -> Path:
    """soccer-2 paced in real time: its robots arrive about 17 s after the sim's "ready", so a
    signal sent once it is ready lands mid-match, however fast the machine (in lockstep the
    match can be over in a second or two)."""
    text = (ROOT / "sim" / "scenarios" / "soccer-2.toml").read_text()
    assert text.count('timing = "lockstep"') == 1
    path = tmp_path / "soccer-2-realtime.toml"
    path.write_text(text.replace('timing = "lockstep"', 'timing = "realtime"'))
    return path


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGKILL])
def test_run_leaves_no_service_behind(tmp_path: Path, sig: signal.Signals) -> None:
    out = tmp_path / "out"
    scenario = str(_realtime_soccer2(tmp_path))
    parent = subprocess.Popen(
        [PFOA, "run", "--scenario", scenario, "--out", str(out), "--no-progress"],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        start_new_session=True,
    )  # fmt: skip
    kids: set[int] = set()
    try:
        # router, referee, two navs, sim
        deadline = time.monotonic() + 60
        while len(kids) < 5 and time.monotonic() < deadline and parent.poll() is None:
            kids |= _children(parent.pid)
            time.sleep(0.1)
        assert len(kids) == 5, (kids, parent.poll())
        sim_log = out / "logs" / "sim.log"
        while time.monotonic() < deadline and "sim ready" not in _read(sim_log):
            time.sleep(0.1)  # the match is under way
        assert "realtime" in _read(sim_log), _read(sim_log)
        parent.send_signal(sig)
        rc = parent.wait(30)
        left = _wait_gone(kids, 20.0)
        assert not left, f"left behind after {sig.name}: {left}"
        if sig != signal.SIGKILL:
            assert rc == 130, parent.stderr.read() if parent.stderr else rc
            err = parent.stderr.read().decode() if parent.stderr else ""
            assert "interrupted" in err and "Traceback" not in err, err
            results = json.loads((out / "results.json").read_text())
            assert results["interrupted"] is True
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait(10)
        _kill_leftovers(kids)


def _default_signals() -> None:
    """In the child before exec: SIGHUP, SIGTERM and SIGINT at their defaults, as a terminal's
    shell starts start.sh.  A shell cannot trap a signal that was ignored when it started
    (bash), so under ``nohup`` (which ignores SIGHUP for everything below it) start.sh would
    rightly ignore the test's SIGHUP."""
    for sig in (signal.SIGHUP, signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, signal.SIG_DFL)


def _start_env(run_dir: Path) -> dict[str, str]:
    return dict(os.environ, RUN_DIR=str(run_dir), PFOA=PFOA, PY=str(ROOT / ".venv/bin/python"))


def _serving(port: int) -> set[int]:
    """Live processes whose command line names ``127.0.0.1:port``: every service of the stack on
    that port, whether or not start.sh recorded its pid."""
    needle = f"127.0.0.1:{port}".encode()
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if needle in cmdline and _alive(int(entry.name)):
                out.add(int(entry.name))
    return out


def _pfoa_without_sim(tmp_path: Path) -> str:
    """A ``PFOA`` for start.sh that starts the real router, referee and navs, and for ``sim`` a
    stand-in that never says "ready" (it sleeps until killed): start.sh's last step waits for
    the sim, so it stays in its starting phase, whatever the machine's load, until it is ended."""
    wrapper = tmp_path / "pfoa-without-sim"
    wrapper.write_text(
        f'#!/usr/bin/env bash\nif [ "$1" = sim ]; then while :; do sleep 0.1; done; fi\n'
        f'exec {PFOA} "$@"\n'
    )
    wrapper.chmod(0o755)
    return str(wrapper)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGKILL])
def test_start_sh_ended_while_starting_stops_what_it_started(
    tmp_path: Path, sig: signal.Signals
) -> None:
    """Ended between the referee's launch and the stack being up (which cannot come first: the
    sim never gets ready), start.sh stops every service it had started."""
    run_dir = tmp_path / "run"
    start, port, pids = _start_until_referee(tmp_path, run_dir)
    try:
        start.send_signal(sig)
        rc = start.wait(30)
        out = start.stdout.read().decode() if start.stdout else ""
        assert " on tcp/" not in out, f"the stack came up before {sig.name}:\n{out}"
        if sig == signal.SIGKILL:
            assert rc == -signal.SIGKILL, (rc, out)
        else:  # the trap ran
            assert rc == 1 and "interrupted; stopped what it had started" in out, (rc, out)
        time.sleep(0.5)
        pids |= {int(p.read_text()) for p in run_dir.glob("*.pid") if p.read_text().strip()}
        pids |= _serving(port)
        left = _wait_gone(pids, 20.0) | _serving(port)
        assert not left, f"left behind after {sig.name}: {left}"
    finally:
        if start.poll() is None:
            start.kill()
        _kill_leftovers(pids | _serving(port))


def _start_until_referee(
    tmp_path: Path, run_dir: Path, attempts: int = 3
) -> tuple[subprocess.Popen[bytes], int, set[int]]:
    """start.sh launched (its sim never gets ready) and watched until the referee's pid file
    exists: (start.sh, its port, the pids recorded so far).  A port taken by another process
    between ``free_port`` and the router's bind (start.sh then aborts with "could not listen")
    is the harness's race, not what the tests check: a fresh port, at most ``attempts`` times.
    Anything else that ends start.sh before the referee fails with its output."""
    for _ in range(attempts):
        port = free_port()
        start = subprocess.Popen(
            ["bash", str(ROOT / "deploy/start.sh"), "soccer-2", "--mode", "lockstep",
             "--port", str(port)],
            cwd=ROOT, env=dict(_start_env(run_dir), PFOA=_pfoa_without_sim(tmp_path)),
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True,
            preexec_fn=_default_signals,
        )  # fmt: skip
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and start.poll() is None:  # the router and the referee
            if (run_dir / "referee.pid").is_file():
                break
            time.sleep(0.02)
        pids = {int(p.read_text()) for p in run_dir.glob("*.pid") if p.read_text().strip()}
        if start.poll() is None and pids:
            return start, port, pids
        if start.poll() is None:  # the 60 s went by: no referee
            os.killpg(start.pid, signal.SIGKILL)  # start.sh and what it started (its session)
            start.wait(30)
            _kill_leftovers(pids)
        out = start.stdout.read().decode() if start.stdout else ""
        assert "could not listen" in out, f"start.sh finished before it could be ended:\n{out}"
    raise AssertionError(f"start.sh could not listen on a free port in {attempts} attempts")


def _dead_pid() -> int:
    """The pid of a process that has ended and been reaped."""
    gone = subprocess.Popen(["true"])
    gone.wait()
    return gone.pid


def test_launch_child_records_its_pid_and_runs_only_while_the_starter_lives(
    tmp_path: Path,
) -> None:
    """start.sh's services write their own pid before they exec: the pid in the file is the
    service's, and with the starter already gone (a SIGKILL after the fork) nothing runs."""
    launch = str(ROOT / "deploy/launch-child.sh")
    pidfile, marker = tmp_path / "svc.pid", tmp_path / "ran"
    script = f'echo $$ >"{marker}"'
    done = subprocess.run(
        ["bash", launch, str(pidfile), str(os.getpid()), "bash", "-c", script],
        capture_output=True, text=True, timeout=30,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert pidfile.read_text().strip() == marker.read_text().strip()  # exec kept the pid
    marker.unlink()
    dead = _dead_pid()
    done = subprocess.run(
        ["bash", launch, str(pidfile), str(dead), "bash", "-c", script],
        capture_output=True, text=True, timeout=30,
    )  # fmt: skip
    assert done.returncode == 1 and "is gone" in done.stderr, (done.returncode, done.stderr)
    assert not marker.exists() and pidfile.read_text().strip().isdigit()


def test_stop_sh_stops_every_service_at_once_within_the_grace_period(tmp_path: Path) -> None:
    """All at once: one at a time, each waiting for the last, took 15-29 s."""
    run_dir = tmp_path / "run"
    env = _start_env(run_dir)
    start, _ = run_start_sh(["soccer-2", "--mode", "realtime"], env, run_dir, 120)
    pids = {int(p.read_text()) for p in run_dir.glob("*.pid")}
    try:
        assert start.returncode == 0, start.stdout + start.stderr
        assert len(pids) == 5
        t0 = time.monotonic()
        stop = subprocess.run(
            ["bash", str(ROOT / "deploy/stop.sh")], cwd=ROOT, env=dict(env, GRACE="5"),
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        took = time.monotonic() - t0
        assert stop.returncode == 0, stop.stderr
        assert not _wait_gone(pids, 1.0)
        assert took < 5.0, f"stop.sh took {took:.1f} s"
    finally:
        _kill_leftovers(pids)
