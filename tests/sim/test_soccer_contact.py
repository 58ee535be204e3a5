"""benchmarks/soccer_contact.py: speeds along the line of centres, the steps inside a margin."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import soccer_contact as scn  # benchmarks/ is not a package: on the path above


def _traj(states: list[list[list[float]]], ids: tuple[str, ...]) -> SimpleNamespace:
    st = np.array(states, dtype=float)  # (T, N, 6): x, y, yaw, vx, vy, ω
    return SimpleNamespace(robot_ids=ids, t_s=np.arange(len(st)) * 0.05, state=st)


def test_along_hand_computed() -> None:
    # a at the origin moving (0.3, 0.4); b at (3, 4) moving (−0.6, 0): the line a→b is (0.6, 0.8)
    tr = _traj([[[0, 0, 0, 0.3, 0.4, 0], [3, 4, 0, -0.6, 0, 0]]], ("a", "b"))
    va, vb = scn._along(tr, 0, 1, 0)
    assert va == pytest.approx(0.3 * 0.6 + 0.4 * 0.8)  # 0.5 toward b
    assert vb == pytest.approx(0.6 * 0.6)  # 0.36 toward a


def test_inside_margin_takes_the_nearest_mover_disc_from_the_pose_estimate() -> None:
    # robot r (radius 0.2) at the origin, mover m truly 0.45 m off (gap 0.05); the layer's disc
    # (r 0.2) 0.5 m off the robot's estimate (0.0, 0.0): gap 0.10; a second disc far away
    tr = _traj([[[0, 0, 0, 0, 0, 0], [0.45, 0, 0, 0, 0, 0]]], ("r", "m"))
    sc = SimpleNamespace(robot=SimpleNamespace(radius_m=0.2), navigated=[SimpleNamespace(id="r")])
    log = scn._Log()
    row = {"t": 0.0, "x": 0.0, "y": 0.0, "movers": ((0.5, 0.0, 0, 0, 0.2), (3.0, 0.0, 0, 0, 0.2))}
    log.rows["r"] = [row]
    out = scn.inside_margin(sc, SimpleNamespace(trajectory=tr), log, 0.10)
    assert out == [(pytest.approx(0.05), pytest.approx(0.10))]
    log.rows["r"] = [{"t": 0.0, "x": 0.0, "y": 0.0}]  # no disc handed: nan
    (only,) = scn.inside_margin(sc, SimpleNamespace(trajectory=tr), log, 0.10)
    assert only[0] == pytest.approx(0.05) and math.isnan(only[1])
    assert scn.inside_margin(sc, SimpleNamespace(trajectory=tr), log, 0.04) == []  # not nearer
