"""One field, one match; and clear one-line failures when a service has no router."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import zenoh

from services.procs import ServiceProcess, free_port
from services.transport import ZenohEndpoints, make_config
from tests.services.helpers import wait_alive

ROOT = Path(__file__).resolve().parents[2]


def _exits(p: ServiceProcess, timeout_s: float) -> tuple[int | None, str]:
    rc = p.wait(timeout_s)
    return rc, p.output()


def _visible(router_endpoint: str, key: str) -> None:
    """Wait until a new session on the router sees the token ``key`` (as a service will)."""
    conf = make_config(ZenohEndpoints(mode="client", connect=(router_endpoint,)))
    with zenoh.open(conf) as other:
        assert wait_alive(other, key, 20.0), key


def _one_line_error(out: str) -> None:
    assert "Traceback" not in out, out
    errors = [line for line in out.splitlines() if line.startswith(("error:", "sim:", "nav:"))]
    assert errors, out


def test_router_given_port_0_prints_the_port_it_listens_on(
    spawn: Callable[..., ServiceProcess],
) -> None:
    router = spawn("router", "router", "--listen", "tcp/127.0.0.1:0")
    deadline = time.monotonic() + 20
    m = None
    while m is None and time.monotonic() < deadline:
        m = re.search(r"router ready: tcp/127\.0\.0\.1:(\d+)", router.output())
        time.sleep(0.1)
    assert m is not None, router.output()
    port = int(m.group(1))
    assert port != 0
    socket.create_connection(("127.0.0.1", port), timeout=2.0).close()


def test_router_on_a_taken_port_fails_in_one_line(
    router_endpoint: str, spawn: Callable[..., ServiceProcess]
) -> None:
    router = spawn("router2", "router", "--listen", router_endpoint)
    rc, out = _exits(router, 20.0)
    assert rc == 1, out
    assert "Traceback" not in out and "router: cannot listen on" in out, out


def test_start_sh_on_a_taken_port_fails_in_one_line_and_leaves_nothing(
    router_endpoint: str, tmp_path: Path
) -> None:
    """Another stack holds the port: start.sh must not join that stack's match."""
    port = router_endpoint.rsplit(":", 1)[1]
    run_dir = tmp_path / "run"
    env = dict(os.environ, RUN_DIR=str(run_dir), PFOA=str(ROOT / ".venv/bin/pfoa-soccer"),
               PY=str(ROOT / ".venv/bin/python"))  # fmt: skip
    start = subprocess.run(
        ["bash", str(ROOT / "deploy/start.sh"), "soccer-2", "--port", port],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert start.returncode != 0, start.stdout
    err = start.stderr.strip().splitlines()
    assert len(err) == 1 and "router could not listen" in err[0], start.stderr
    assert not list(run_dir.glob("*.pid"))
    pids = [int(m) for m in re.findall(r"\(pid (\d+)\)", start.stdout)]
    assert pids, start.stdout
    time.sleep(0.5)
    for pid in pids:
        assert not Path(f"/proc/{pid}").exists() or "Z" in _state(pid), pid


def _state(pid: int) -> str:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return "gone"
    return stat[stat.rindex(")") + 2 :].split()[0]


def test_a_second_simulator_on_the_field_refuses_to_start(
    router_endpoint: str, client_session: zenoh.Session, spawn: Callable[..., ServiceProcess]
) -> None:
    token = client_session.liveliness().declare_token("soccer/field0/alive/sim/other-match")
    try:
        _visible(router_endpoint, "soccer/field0/alive/sim/other-match")
        sim = spawn("sim", "sim", "--connect", router_endpoint, "--scenario", "soccer-2",
                    "--no-progress")  # fmt: skip
        rc, out = _exits(sim, 120.0)
    finally:
        token.undeclare()
    assert rc == 3, out
    assert "another simulator is running on field0" in out, out
    _one_line_error(out)


def test_a_nav_for_a_robot_already_served_refuses_unless_told_to_take_over(
    router_endpoint: str, client_session: zenoh.Session, spawn: Callable[..., ServiceProcess]
) -> None:
    token = client_session.liveliness().declare_token("soccer/field0/alive/nav/b1")
    try:
        _visible(router_endpoint, "soccer/field0/alive/nav/b1")
        args = ("nav", "--connect", router_endpoint, "--robot", "b1", "--scenario-timeout", "0")
        nav = spawn("nav", *args)
        rc, out = _exits(nav, 120.0)
        assert rc == 3, out
        assert "b1 already served by another nav" in out, out
        _one_line_error(out)
        taker = spawn("nav-take-over", *args, "--take-over")
        deadline = time.monotonic() + 120
        while "nav ready" not in taker.output() and time.monotonic() < deadline:
            assert taker.alive(), taker.output()
            time.sleep(0.1)
        assert "nav ready" in taker.output()
    finally:
        token.undeclare()


@pytest.mark.parametrize("mode", ["peer", "client"])
def test_no_router_says_where_it_waits_and_gives_up_in_one_line(
    mode: str, spawn: Callable[..., ServiceProcess]
) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"  # nobody listens there
    t0 = time.monotonic()
    nav = spawn("nav", "nav", "--connect", endpoint, "--zenoh-mode", mode, "--robot", "b1",
                "--router-timeout", "3")  # fmt: skip
    rc, out = _exits(nav, 30.0)
    took = time.monotonic() - t0
    assert rc == 1, out
    assert f"nav: waiting for the router at {endpoint}" in out, out
    assert f"error: nav: no router at {endpoint} after 3 s" in out, out
    assert "Traceback" not in out and "nav ready" not in out, out
    assert took < 20, took
