"""A real-robot peer (deploy/examples/minimal_robot.py) driven home by localize + nav services."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import zenoh

from schemas import keys
from services.procs import ServiceProcess
from tests.services.helpers import wait_alive

EXAMPLE = Path(__file__).resolve().parents[2] / "deploy" / "examples" / "minimal_robot.py"
# 3 m from the start: ≈ 6 s of driving; the robot ends when the nav says it arrived, at the latest
# after this long (a slow machine gets all of it)
GOAL = (2.4, 1.8)
DURATION_S = 60.0


def test_minimal_robot_peer_arrives_through_localize_and_nav(
    router_endpoint: str, client_session: zenoh.Session, spawn: Callable[..., ServiceProcess]
) -> None:
    common = ["--connect", router_endpoint]
    loc = spawn("localize", "localize", *common, "--robots", "r1")
    nav = spawn(
        "nav",
        "nav",
        *common,
        "--robot",
        "r1",
        "--goal",
        f"{GOAL[0]},{GOAL[1]}",
        "--scenario-timeout",
        "0.3",
    )
    assert wait_alive(client_session, keys.alive_key("field0", "nav", "r1"), 30.0), nav.output()
    assert wait_alive(client_session, keys.alive_key("field0", "localize", "r1"), 30.0), (
        loc.output()
    )
    time.sleep(0.3)
    robot = subprocess.run(
        [sys.executable, str(EXAMPLE), "--connect", router_endpoint, "--robot", "r1",
         "--start", "0,0,0", "--duration", str(DURATION_S), "--until-arrived"],
        capture_output=True,
        text=True,
        timeout=DURATION_S + 30,
    )  # fmt: skip
    assert robot.returncode == 0, robot.stderr
    m = re.search(r"final pose=\(([-\d.]+), ([-\d.]+)\) after [\d.]+ s \(arrived\)", robot.stdout)
    assert m, robot.stdout
    x, y = float(m.group(1)), float(m.group(2))
    # arrived within the nav's tolerance plus GPS noise (σ = 0.05 m per axis, Kalman-filtered)
    assert ((x - GOAL[0]) ** 2 + (y - GOAL[1]) ** 2) ** 0.5 < 0.35, robot.stdout
