"""benchmarks/soccer_passes.py: passes counted once at their minimum, and their split."""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import soccer_passes as sp  # benchmarks/ is not a package: on the path above


def test_a_pass_is_counted_once_at_its_minimum_with_its_split_by_hand() -> None:
    # a (navigated, radius 0.2) at the origin; b (a scripted mover) on the x axis at centre
    # distances 0.6, 0.49, 0.48, 0.49, 0.6, 0.49 m: true gaps 0.2, 0.09, 0.08, 0.09, 0.2, 0.09 —
    # two intervals below 0.10 m, the first at its minimum 0.08 m (record 2, t = 0.10 s)
    xs = [0.6, 0.49, 0.48, 0.49, 0.6, 0.49]
    st = np.zeros((len(xs), 2, 6))
    st[:, 1, 0] = xs
    st[:, 1, 3] = -0.2  # b's true velocity: 0.2 m/s toward a
    tr = SimpleNamespace(robot_ids=("a", "b"), t_s=np.arange(len(xs)) * 0.05, state=st)
    sc = SimpleNamespace(robot=SimpleNamespace(radius_m=0.2), navigated=[SimpleNamespace(id="a")])
    # a's planner: pose estimate 0.01 m off along −x, its layer's disc of b 0.5 m from it (gap
    # 0.10 m on the layer's side); a commanded (0.1, 0) at every step and stood (true v = 0)
    row = {"x": -0.01, "y": 0.0, "cmd": (0.1, 0.0), "held": False, "ok": True}
    rows = [{**row, "t": float(t), "movers": ((0.49, 0.0, 0, 0, 0.2),)} for t in tr.t_s]
    log = SimpleNamespace(rows={"a": rows})
    res = SimpleNamespace(trajectory=tr)
    out = sp.passes(sc, res, log, 0.10, 0.10)
    assert [(p["pair"], p["t"], p["kind"]) for p in out] == [
        ("a-b", pytest.approx(0.10), "nav-mover"),
        ("a-b", pytest.approx(0.25), "nav-mover"),
    ]
    first = out[0]
    assert first["true"] == pytest.approx(0.08)
    view = first["views"]["a"]
    # the layer's gap 0.5 − 0.4 = 0.10 m, the truth at that step 0.08 m: the estimates' +0.02 m
    assert view["layer"] == pytest.approx(0.10) and view["est"] == pytest.approx(0.02)
    # over the window (records 0 and 1, 0.05 s each): the commands close (0.1 + 0.2)·0.1 m,
    # the body's response (a stood: true − command = −0.1 m/s) opens 0.1·0.1 m
    assert first["cmd"] == pytest.approx(0.03) and first["ramp"] == pytest.approx(-0.01)
    assert first["drop"] == pytest.approx(0.12)


@pytest.mark.parametrize("seeds", ["abc", "3-1", "0-x", ""])
def test_bad_seeds_are_refused_before_any_run(
    seeds: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        sp.main(["soccer-movers", "--seeds", seeds])
    out, err = capsys.readouterr()
    assert exc.value.code == 2 and "--seeds" in err and out == ""


def test_the_summary_row_is_soccer_seeds_row_by_hand() -> None:
    # two navigated robots: one arrived (T/T* 1.8, 1 robot contact, 0.05 m the nearest), one
    # not (no T/T*, 0.12 m the nearest)
    fields = ("reached", "robot_contacts", "min_robot_clearance_m", "t_over_tstar")
    runs = ((True, 1, 0.05, 1.8), (False, 0, 0.12, None))
    nav = [SimpleNamespace(**dict(zip(fields, r, strict=True))) for r in runs]
    assert sp.result_row(3, SimpleNamespace(navigated=nav)) == "| 3 | 1/2 | 1 | 0.050 | 1.80 |"
