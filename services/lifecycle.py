"""Process lifecycle for services: stop on SIGTERM/SIGINT, die with the parent."""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
from types import FrameType

__all__ = ["PARENT_ENV", "StopFlag", "die_with_parent"]

#: Set by a parent (``services.procs.ServiceProcess``) to its pid: the child then ends with it.
PARENT_ENV = "PFOA_SOCCER_PARENT_PID"
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(sig: int = signal.SIGTERM) -> bool:
    """If ``$PFOA_SOCCER_PARENT_PID`` names our parent, ask the kernel for ``sig`` when that
    parent ends, however it ends (SIGKILL included: Linux ``PR_SET_PDEATHSIG``).  A parent
    that is already gone ends this process now.  Returns whether the request was made."""
    raw = os.environ.pop(PARENT_ENV, None)
    if raw is None or not raw.isdigit():
        return False
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    if os.getppid() != int(raw):  # the parent died before the request took effect
        os._exit(128 + int(sig))
    return True


class StopFlag:
    """An Event set by SIGTERM or SIGINT (when installed from the main thread)."""

    def __init__(self, install_signals: bool = True) -> None:
        self.event = threading.Event()
        if install_signals and threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, self._on_signal)
            signal.signal(signal.SIGINT, self._on_signal)

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        self.event.set()

    def set(self) -> None:
        self.event.set()

    def is_set(self) -> bool:
        return self.event.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        return self.event.wait(timeout)
