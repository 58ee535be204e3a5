"""benchmarks/trace_steps.py: the velocity layer's inputs per peer, logged step by step."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import trace_steps as tsp  # benchmarks/ is not a package: on the path above

import pfoa.orca as orca_mod
import pfoa.peer_stage as ps
from pfoa import make_planner
from pfoa.peers import Peer
from pfoa.planner import Planner


def test_one_step_is_logged_with_its_peer_and_the_hooks_are_undone() -> None:
    """A robot at the origin heading for (3, 0), a peer 1.0 m ahead coming on at 0.5 m/s: the
    layer's gap to it is 1.0 − 0.2 − 0.2 − 0.10 (margin) = 0.50 m; the row holds the wish, the
    lagged and shaped preference, the answer and the peer's side before and after the step."""
    pl = make_planner("pfoa")
    log = tsp.StepLog()
    log.robot_of[id(pl)] = "b1"
    before = (Planner.step, ps.PeerStage.velocity, ps.orca_velocity, orca_mod._shape_preference)
    orig = tsp.install(log)
    try:
        peer = Peer(1.0, 0.0, -0.5, 0.0, 0.2, 0.0, "y1")
        pl.step([2.0] * 9, (0.0, 0.0, 0.0), (3.0, 0.0), 0.05, peers=(peer,))
    finally:
        tsp.restore(orig)
    after = (Planner.step, ps.PeerStage.velocity, ps.orca_velocity, orca_mod._shape_preference)
    assert after == before
    (row,) = log.rows["b1"]
    assert row["ids"] == ["y1"] and row["before"] == {}
    assert row["gaps"] == pytest.approx([0.50], abs=1e-9)
    assert row["gd"] == pytest.approx(3.0)
    for key in ("wish", "lagged", "shaped", "layer", "cmd", "sides", "after"):
        assert key in row
    assert row["sides"] == (1,) and row["after"] == {"y1": 1}  # head-on: keep right
    assert math.hypot(*row["layer"]) <= 0.6 + 1e-9


def test_step_line_shows_a_side_change() -> None:
    row = {
        "t": 1.25,
        "gd": 2.0,
        "held": False,
        "wish": (0.6, 0.0),
        "lagged": (0.5, 0.0),
        "shaped": (0.4, -0.3),
        "layer": (0.4, -0.3),
        "ok": False,
        "cmd": (0.4, -0.3),
        "ids": ["b3", "y2"],
        "gaps": [0.5, 1.5],
        "sides": (1, -1),
        "before": {"y2": -1},
    }
    line = tsp.step_line(row)
    assert "b3:0.50:+0>+1" in line  # a new side in this step
    assert "y2" not in line  # 1.5 m: beyond the printed 1 m
    assert "INF" in line and "sh (+0.40,-0.30)" in line
