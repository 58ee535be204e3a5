"""Fixtures for tests over real Zenoh on loopback: a router session and service processes."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import zenoh

from services.procs import ServiceProcess, free_port
from services.transport import ZenohEndpoints, make_config


@pytest.fixture
def router_endpoint() -> Iterator[str]:
    """A Zenoh router (zenoh-python, mode router) on 127.0.0.1:<ephemeral>, multicast off."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    conf = make_config(ZenohEndpoints(mode="router", listen=(endpoint,)))
    with zenoh.open(conf):
        yield endpoint


@pytest.fixture
def client_session(router_endpoint: str) -> Iterator[zenoh.Session]:
    """A peer session of the test itself, connected to the router."""
    conf = make_config(ZenohEndpoints(mode="peer", connect=(router_endpoint,)))
    with zenoh.open(conf) as session:
        yield session


@pytest.fixture
def spawn(tmp_path: Path) -> Iterator[Callable[..., ServiceProcess]]:
    """Start ``pfoa-soccer`` subcommands as child processes; all are stopped at teardown."""
    started: list[ServiceProcess] = []

    def _spawn(name: str, *args: str) -> ServiceProcess:
        p = ServiceProcess(name, list(args), tmp_path / "logs")
        started.append(p.start())
        return p

    yield _spawn
    for p in reversed(started):
        p.stop(timeout_s=5.0)


SHORT = """
name = "cli-short"
description = "one robot, 1.5 m in the open"
duration_s = 20.0
paper_mode = true
[field]
x_min_m = -1.0
y_min_m = -1.0
x_max_m = 3.0
y_max_m = 2.0
[[robots]]
id = "r1"
start = [0.0, 0.0]
goal = [1.5, 0.5]
"""


@pytest.fixture
def short_file(tmp_path: Path) -> Path:
    """A one-robot scenario file (1.5 m in the open): a run of it takes seconds."""
    p = tmp_path / "short.toml"
    p.write_text(SHORT)
    return p
