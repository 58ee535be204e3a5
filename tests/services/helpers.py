"""Small helpers shared by the service tests (real Zenoh on loopback)."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import zenoh

from services.procs import free_port

ROOT = Path(__file__).resolve().parents[2]


def is_alive(session: zenoh.Session, key: str) -> bool:
    """Whether a liveliness token matching ``key`` exists right now."""
    return any(r.ok is not None for r in session.liveliness().get(key, timeout=0.5))


def wait_until(pred: Callable[[], bool], timeout_s: float, step_s: float = 0.05) -> bool:
    """Poll ``pred`` until it holds (True) or ``timeout_s`` passes (False)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(step_s)
    return False


def wait_alive(session: zenoh.Session, key: str, timeout_s: float) -> bool:
    return wait_until(lambda: is_alive(session, key), timeout_s, step_s=0.1)


def run_start_sh(
    args: Sequence[str], env: dict[str, str], run_dir: Path, timeout_s: float, attempts: int = 3
) -> tuple[subprocess.CompletedProcess[str], int]:
    """``deploy/start.sh ARGS --port P`` run to its end on a port that was free a moment ago:
    (the run, P).  Another process can take P between ``free_port`` and the router's bind
    (seconds later: start.sh loads the scenario, maybe makes credentials, first); only then —
    the router's log says it cannot listen — start.sh runs again on a fresh port, at most
    ``attempts`` times, saying so.  Any other outcome is the caller's to check."""
    for _ in range(attempts):
        port = free_port()
        done = subprocess.run(
            ["bash", str(ROOT / "deploy/start.sh"), *args, "--port", str(port)],
            cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout_s,
        )  # fmt: skip
        router_log = run_dir / "router.log"
        log = router_log.read_text(errors="replace") if router_log.is_file() else ""
        if done.returncode == 0 or "cannot listen on" not in log:
            return done, port
        print(f"start.sh: port {port} was taken before its router bound it; a fresh port")
    raise AssertionError(f"start.sh found no free port in {attempts} attempts")
