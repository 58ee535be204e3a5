"""A method's generated-layout episodes with parameter overrides, in process (as the bench).

    PYTHONPATH=. .venv/bin/python benchmarks/generalize_method_set.py METHOD FIRST-LAST \
        [--noise] [KEY=JSON ...] > D.jsonl

Each family × layout as ``sim.bench.generalize`` runs it (``generate_layout_and_graph``,
``EarlyEnd``, the record by ``episode_record``), the planner made by
``make_planner(METHOD, ..., **overrides)``; one JSON line per run.  The like-for-like rows of
docs/results.md §9.51: ``bug 0-11 max_speed_mps=0.6928``.
"""

from __future__ import annotations

import json
import sys
from typing import Any

from pfoa.registry import make_planner
from sim.bench.generalize import EarlyEnd, GeneralizeTask, episode_record
from sim.layouts import FAMILIES, generate_layout_and_graph
from sim.runner import run_inproc

KEYS = ("family", "layout", "success", "t_over_tstar", "l_over_lstar", "contacts")


def main(argv: list[str]) -> None:
    method, span = argv[0], argv[1]
    noise = "--noise" in argv
    ov = {k: json.loads(v) for k, _, v in (s.partition("=") for s in argv[2:] if s != "--noise")}
    lo, hi = (int(v) for v in span.split("-"))

    def factory(name: str, spec: Any, scenario: Any, world_map: Any) -> Any:
        return make_planner(method, robot=scenario.robot, world_map=world_map, **ov)

    for fam in FAMILIES:
        for k in range(lo, hi + 1):
            sc, graph = generate_layout_and_graph(fam, k, seed=0, noise=noise)
            stop = EarlyEnd(sc)
            res = run_inproc(
                sc, seed=k, planner=method, graph=graph, stop=stop, planner_factory=factory
            )
            rec = episode_record(res, GeneralizeTask(fam, k, (method,), noise=noise), method)
            row = {key: rec.get(key) for key in KEYS}
            row["min_clearance_m"] = rec.get("min_clearance_m")
            row["overrides"] = ov
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
