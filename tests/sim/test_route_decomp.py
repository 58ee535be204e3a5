"""benchmarks/route_decomp.py: the oracle's seeded memory, the path measures, the episode."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from pfoa.geometry import StaticMap
from pfoa.route import RouteParams
from sim.bench.generalize import GeneralizeTask, run_generalize_task

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import route_decomp as rd  # benchmarks/ is not a package: on the path above


def _seeded(world: StaticMap) -> set[tuple[int, int]]:
    layer = rd._Logged(RouteParams(), 0.2, world, {"routes": [], "steps": []})
    layer._seed(SimpleNamespace(cell_size_m=0.1))
    mem = layer._mem
    assert mem is not None
    return {(int(a) + mem.oi, int(b) + mem.oj) for a, b in np.argwhere(mem.occ)}


def test_the_oracle_seeds_the_cells_on_a_wall_and_a_disc_and_nothing_else_by_hand() -> None:
    # cells of 0.1 m: a cell is seeded when its centre is nearer than half its diagonal
    # (0.0707 m) to a surface.  The wall y = 0 from x = 0.02 to 0.98: the centres at y = ±0.05
    # of columns 0–9 (0.05 m off it); column −1's and 10's are hypot(0.07, 0.05) = 0.086 m off
    wall = {(i, j) for i in range(10) for j in (-1, 0)}
    # the disc r = 0.1 m centred on the corner (0.5, 0.5): the four cells round it (centres
    # 0.0707 m from the centre, 0.029 m from the surface) and the eight beside them (centres
    # 0.158 m from it, 0.058 m from the surface); the diagonal ones (0.212 m, 0.112 m) are not
    disc = {(4, 4), (4, 5), (5, 4), (5, 5)}
    disc |= {(3, 4), (3, 5), (6, 4), (6, 5), (4, 3), (5, 3), (4, 6), (5, 6)}
    world = StaticMap.build(segments=[(0.02, 0.0, 0.98, 0.0)], circles=[(0.5, 0.5, 0.1)])
    assert _seeded(world) == wall | disc  # the disc lies outside the wall's box: seeded too


def test_the_moving_average_length_of_a_zigzag_by_hand() -> None:
    # (0,0) (1,1) (2,0) (3,1) (4,0): 4·√2 as it is; averaged over 2 samples the midpoints
    # (0.5, 0.5) … (3.5, 0.5), between the kept ends: √0.5 + 3 + √0.5
    xy = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0], [4.0, 0.0]])
    assert rd.smoothed_length(xy, 1) == pytest.approx(4 * math.sqrt(2.0))
    assert rd.smoothed_length(xy, 2) == pytest.approx(3.0 + 2 * math.sqrt(0.5))


def test_the_route_pulled_taut_by_hand() -> None:
    route = np.array([[0.0, 0.0], [0.0, 1.0], [2.0, 1.0], [2.0, 0.0]])
    # nothing in the way: the straight line from the start to the end
    assert rd.taut(route, StaticMap.build(circles=[(5.0, 5.0, 0.1)]), 0.2) == pytest.approx(2.0)
    # a wall x = 1 up to y = 0.5, 0.2 m kept: from the start the farthest of the route's points
    # (0.1 m apart) in sight is (1.3, 1) — the wall's end (1, 0.5) is |1 − 0.5·x| / hypot(x, 1)
    # from the line to (x, 1): 0.213 m at x = 1.3, 0.174 m at 1.4 — and from there the end
    length = rd.taut(route, StaticMap.build(segments=[(1.0, -1.0, 1.0, 0.5)]), 0.2)
    assert length == pytest.approx(math.hypot(1.3, 1.0) + math.hypot(0.7, 1.0))


def test_the_unchanged_run_is_the_benchs_episode() -> None:
    """The corridor's layout 0 (a fraction of a second): every metric as the bench has it."""
    rec = run_generalize_task(GeneralizeTask("corridor", 0, ("pfoa",)))["records"][0]
    out = rd.run("corridor", 0, noise=False, oracle=False, overrides={})
    assert (out["success"], out["contacts"]) == (rec["success"], rec["contacts"])
    assert out["T_Tstar"] == rec["t_over_tstar"] and out["L_Lstar"] == rec["l_over_lstar"]
    assert out["L_star"] == rec["l_star_m"] and out["clear"] == rec["min_clearance_m"]
    # the positions' polyline up to the arrival: within 1 % of the bench's ∫|v| dt
    assert out["L"] == pytest.approx(rec["l_over_lstar"] * rec["l_star_m"], rel=0.01)
    assert out["L"] >= out["L_sm0.25"] >= out["L_sm1.0"] > 0.9 * out["L_star"]


@pytest.mark.parametrize(
    ("argv", "said"),
    [
        (["--set", "forces.k_rep"], "--set wants KEY=VALUE"),
        (["--set", "forces.k_rep=abc"], "not a JSON value"),
        (["--set", "forces.nosuch=1"], "nosuch"),
        (["--families", "nosuch"], "invalid choice"),
        (["--only-oracle", "--no-oracle"], "not allowed with"),
        (["--layouts", "-1"], "--layouts"),
    ],
)
def test_bad_arguments_are_refused_before_any_run(
    argv: list[str], said: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        rd.main(["--layouts", "1", *argv])
    out, err = capsys.readouterr()
    assert exc.value.code != 0 and said in f"{exc.value.code}{err}" and out == ""
