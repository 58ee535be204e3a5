"""benchmarks/trace_generalize.py: the traced episode is the bench's, the logs, the geometry."""

from __future__ import annotations

import itertools
import math
import sys
from pathlib import Path

import pytest

from pfoa.geometry import StaticMap
from sim.bench.generalize import GeneralizeTask, run_generalize_task

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import trace_generalize as tg  # benchmarks/ is not a package: on the path above


def test_the_nearest_obstacle_point_by_hand() -> None:
    world = StaticMap.build(segments=[(0.0, 0.0, 2.0, 0.0)], circles=[(5.0, 0.0, 1.0)])
    # above the segment's middle: its foot, 0.5 m
    assert tg.nearest_obstacle(world, 1.0, 0.5) == pytest.approx((1.0, 0.0, 0.5))
    # beyond its end: the end point, hypot(0.3, 0.4) = 0.5 m
    assert tg.nearest_obstacle(world, 2.3, 0.4) == pytest.approx((2.0, 0.0, 0.5))
    # nearer the disc (surface at x = 4, 0.2 m) than the segment's end (2 m)
    assert tg.nearest_obstacle(world, 3.8, 0.0) == pytest.approx((4.0, 0.0, 0.2))


def test_the_traced_run_is_the_benchs_episode_and_logs_every_step() -> None:
    """The corridor's layout 0 (a fraction of a second): the record as the bench has it."""
    rec = run_generalize_task(GeneralizeTask("corridor", 0, ("pfoa",)))["records"][0]
    log = tg.trace("corridor", 0)
    for key in ("success", "time_s", "t_over_tstar", "l_over_lstar", "contacts"):
        assert log.record[key] == rec[key], key
    assert log.record["min_clearance_m"] == rec["min_clearance_m"]
    assert log.record["ended_early"] == rec["ended_early"] == ""
    # one row per planner step up to the arrival, 0.05 s apart
    ts = [row["t"] for row in log.steps]
    assert ts[0] == pytest.approx(0.05) and all(
        b - a == pytest.approx(0.05) for a, b in itertools.pairwise(ts)
    )
    assert ts[-1] == pytest.approx(rec["time_s"], abs=0.051)
    # the first route comes from the goal's search; every adopted route is logged once, in order
    assert log.routes[0]["reason"] == "goal" and log.routes[0]["length_m"] > 0.0
    adopted = [row["adopted"] for row in log.steps if "adopted" in row]
    assert adopted == list(range(1, len(log.routes) + 1))
    assert [r["t"] for r in log.routes] == sorted(r["t"] for r in log.routes)
    # the table: a header, every 1 s and every adoption; each line starts with its time
    lines = tg.step_table(log, 1.0, math.inf, -math.inf)
    assert lines[0].split()[0] == "t" and len(lines) >= 1 + int(rec["time_s"])
    assert float(lines[1].split()[0]) == pytest.approx(0.05)


def test_a_bad_override_is_refused_before_the_run() -> None:
    with pytest.raises(SystemExit, match="--set wants KEY=VALUE"):
        tg.main(["corridor", "0", "--set", "forces.k_rep"])
