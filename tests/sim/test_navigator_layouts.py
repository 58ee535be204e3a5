"""The experimental navigator (``pfoa-route``) on one generated layout of each family.

Not the generalization bench (``pfoa-soccer bench generalize``): one layout per family, to
catch a regression in seconds.  Each run is the bench's episode (the layout's own time limit of
2 T* + 8 s, the pymunk world, the metrics of ``sim.recorder``).
"""

from __future__ import annotations

import pytest

from sim.layouts import FAMILIES, generate_layout_and_graph
from sim.runner import run_inproc


@pytest.mark.parametrize("family", FAMILIES)
def test_the_navigator_reaches_the_goal_without_contact(family: str) -> None:
    sc, graph = generate_layout_and_graph(family, 0, seed=0, noise=False)
    result = run_inproc(sc, seed=0, planner="pfoa-route", graph=graph)
    r = result.navigated[0]
    assert r.reached, f"{family} 0: stopped {r.final_distance_m:.2f} m from the goal"
    assert r.collisions == 0
    assert r.min_clearance_m is None or r.min_clearance_m > 0.05
