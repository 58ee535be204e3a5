"""A real-robot peer on its own network host loses its link: it stops within the watchdog time,
then resumes and arrives when the link comes back.

The robot runs in a network namespace that this test creates (a veth pair between it and the
host), connected to a router listening on the veth's host address; nav and localize run on the
host. Cutting the veth is the network failure.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import zenoh

from schemas import keys
from services.procs import ServiceProcess, free_port
from services.transport import ZenohEndpoints, make_config
from tests.services.helpers import wait_alive

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "deploy" / "examples" / "minimal_robot.py"
WATCHDOG_S = 0.25
RATE_HZ = 20.0
# 3.7 m from the start: ≈ 8 s of driving, the 2 s cut and the restart; the robot ends when the nav
# says it arrived, at the latest after this long (a slow machine gets all of it)
GOAL = (3.5, 1.2)
DURATION_S = 60.0


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=10)


@pytest.fixture
def robot_host() -> Iterator[tuple[str, str, str]]:
    """(netns name, host-side veth, host-side address) — removed at teardown."""
    n = os.getpid() % 250 + 1
    tag = f"{os.getpid() % 100000}"
    ns, vh, vn = f"pfoa{tag}", f"vh{tag}", f"vn{tag}"
    host_ip, robot_ip = f"10.231.{n}.1", f"10.231.{n}.2"
    _ip("netns", "add", ns)
    try:
        _ip("link", "add", vh, "type", "veth", "peer", "name", vn)
        _ip("link", "set", vn, "netns", ns)
        _ip("addr", "add", f"{host_ip}/30", "dev", vh)
        _ip("link", "set", vh, "up")
        _ip("netns", "exec", ns, "ip", "addr", "add", f"{robot_ip}/30", "dev", vn)
        _ip("netns", "exec", ns, "ip", "link", "set", vn, "up")
        _ip("netns", "exec", ns, "ip", "link", "set", "lo", "up")
        yield ns, vh, host_ip
    finally:
        subprocess.run(["ip", "link", "del", vh], capture_output=True, timeout=10)
        subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=10)


def test_robot_stops_on_link_loss_and_resumes(
    robot_host: tuple[str, str, str], spawn: Callable[..., ServiceProcess], tmp_path: Path
) -> None:
    ns, vh, host_ip = robot_host
    local = f"tcp/127.0.0.1:{free_port()}"
    field_ep = f"tcp/{host_ip}:{free_port()}"
    conf = make_config(ZenohEndpoints(mode="router", listen=(local, field_ep)))
    trace = tmp_path / "trace.csv"
    with zenoh.open(conf) as router:
        common = ["--connect", local]
        spawn("localize", "localize", *common, "--robots", "r1")
        spawn("nav", "nav", *common, "--robot", "r1", "--goal", f"{GOAL[0]},{GOAL[1]}",
              "--scenario-timeout", "0")  # fmt: skip
        assert wait_alive(router, keys.alive_key("field0", "nav", "r1"), 30.0)
        assert wait_alive(router, keys.alive_key("field0", "localize", "r1"), 30.0)
        robot = subprocess.Popen(
            ["ip", "netns", "exec", ns, sys.executable, str(EXAMPLE), "--connect", field_ep,
             "--robot", "r1", "--start", "0,0,0", "--duration", str(DURATION_S),
             "--until-arrived", "--log", str(trace)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        try:
            # wait until the robot is well under way, then cut its link for 2 s
            deadline = time.monotonic() + 40
            while time.monotonic() < deadline:
                rows = trace.read_text().splitlines() if trace.exists() else []
                if rows and float(rows[-1].split(",")[1]) > 2.0:
                    break
                time.sleep(0.05)
            else:
                pytest.fail("the robot never got going")
            _ip("link", "set", vh, "down")
            t_cut = time.monotonic()
            time.sleep(2.0)
            _ip("link", "set", vh, "up")
            t_restore = time.monotonic()
            out, err = robot.communicate(timeout=DURATION_S + 30)
        finally:
            if robot.poll() is None:
                robot.kill()
    assert robot.returncode == 0, err
    rows = [tuple(float(v) for v in line.split(",")) for line in trace.read_text().splitlines()]
    # stopped within the watchdog time (+ one sensor period): no motion from then to the restore
    stop_by = t_cut + WATCHDOG_S + 1.0 / RATE_HZ
    held = [(x, y) for t, x, y, _ in rows if stop_by <= t <= t_restore]
    assert len(held) > 20
    assert max(abs(x - held[0][0]) + abs(y - held[0][1]) for x, y in held) < 1e-3, held[:5]
    # the robot's own watchdog did it: no command arrived during the cut
    ages = [age for t, _, _, age in rows if stop_by <= t <= t_restore]
    assert min(ages) > WATCHDOG_S
    # then it resumed and arrived
    m = re.search(r"final pose=\(([-\d.]+), ([-\d.]+)\) after [\d.]+ s \(arrived\)", out)
    assert m, out
    x, y = float(m.group(1)), float(m.group(2))
    assert ((x - GOAL[0]) ** 2 + (y - GOAL[1]) ** 2) ** 0.5 < 0.35, out
