"""Start and stop service processes (the match runner and the tests use these)."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from services.lifecycle import PARENT_ENV

__all__ = ["ServiceProcess", "free_port", "wait_port"]


def free_port(host: str = "127.0.0.1") -> int:
    """An ephemeral TCP port that is free right now on ``host``."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def wait_port(
    host: str, port: int, timeout_s: float, alive: Callable[[], bool] | None = None
) -> bool:
    """Wait until ``host:port`` accepts connections (False on timeout or when ``alive()`` fails)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if alive is not None and not alive():
            return False
        with contextlib.suppress(OSError), socket.create_connection((host, port), timeout=0.2):
            return True
        time.sleep(0.05)
    return False


@dataclass
class ServiceProcess:
    """One ``pfoa-soccer <command> ...`` child process, with its output in a log file."""

    name: str
    args: Sequence[str]
    log_dir: Path
    env: dict[str, str] | None = None
    proc: subprocess.Popen[bytes] | None = field(default=None, init=False)
    _log: IO[bytes] | None = field(default=None, init=False, repr=False)

    @property
    def log_path(self) -> Path:
        return self.log_dir / f"{self.name}.log"

    def start(self, *, stderr_to_console: bool = False) -> ServiceProcess:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        env = dict(os.environ)
        env.setdefault("PYTHONUNBUFFERED", "1")
        if self.env:
            env.update(self.env)
        env[PARENT_ENV] = str(os.getpid())  # the child ends with us (services.lifecycle)
        cmd = [sys.executable, "-m", "services.cli", *self.args]
        self.proc = subprocess.Popen(
            cmd,
            stdout=self._log,
            stderr=None if stderr_to_console else subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )
        return self

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def wait(self, timeout_s: float | None = None) -> int | None:
        if self.proc is None:
            return None
        try:
            return self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def kill(self, sig: int = signal.SIGKILL) -> None:
        if self.alive() and self.proc is not None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, sig)

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """SIGTERM, then SIGKILL after ``timeout_s``; returns the exit code."""
        rc: int | None = None
        if self.proc is not None:
            if self.proc.poll() is None:
                self.kill(signal.SIGTERM)
                rc = self.wait(timeout_s)
                if rc is None:
                    self.kill(signal.SIGKILL)
                    rc = self.wait(timeout_s)
            else:
                rc = self.proc.returncode
        if self._log is not None:
            self._log.close()
            self._log = None
        return rc

    def output(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""
