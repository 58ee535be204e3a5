"""The dynamic bench's K = 10 episodes for one method with parameter overrides, in process.

    PYTHONPATH=. .venv/bin/python benchmarks/dyn_k10_set.py OUT.jsonl FIRST LAST \
        [--method apf] [KEY=JSON ...]

Episodes FIRST..LAST-1, each as the bench builds it without a fleet setting
(``dynamic_scenario(10, ep, method=...)``, world seed = episode), every navigated robot's planner
made by ``make_planner(method, ..., **overrides)``, the record by ``dynamic_record``: with no
overrides the bench's own record (the plain field's 30 episodes checked to the digit,
docs/results.md §9.51).  The like-for-like row there: ``--method apf max_speed_mps=0.6928``.
"""

from __future__ import annotations

import json
import sys
from typing import Any

from pfoa.registry import make_planner
from sim.bench.dynamic import DynamicTask, dynamic_record, dynamic_scenario
from sim.runner import run_inproc


def main(argv: list[str]) -> None:
    method = "apf"
    if "--method" in argv:
        i = argv.index("--method")
        method = argv[i + 1]
        argv = argv[:i] + argv[i + 2 :]
    out, first, last = argv[0], int(argv[1]), int(argv[2])
    ov = {k: json.loads(v) for k, _, v in (s.partition("=") for s in argv[3:])}

    def factory(name: str, spec: Any, sc: Any, wm: Any) -> Any:
        return make_planner(method, robot=sc.robot, world_map=wm, paper_mode=sc.paper_mode, **ov)

    with open(out, "w") as f:
        for ep in range(first, last):
            sc = dynamic_scenario(10, ep, method=method)
            res = run_inproc(sc, seed=ep, planner_factory=factory)
            rec = dynamic_record(res, DynamicTask(10, method, ep))
            rec["overrides"] = ov
            f.write(json.dumps(rec) + "\n")
            f.flush()


if __name__ == "__main__":
    main(sys.argv[1:])
