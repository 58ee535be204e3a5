"""The generalization bench's episodes in process with navigator parameters overridden (a screen
of a parameter without a commit; docs/experiments/route-wide-margin-nearest-price.md).

Each run is the bench's own (``generate_layout_and_graph(family, k, seed=0, noise=…)``,
``EarlyEnd``, ``run_inproc(sc, seed=k, planner="pfoa", graph=graph, stop=…)``, the record by
``episode_record``), with ``--set KEY=VALUE`` (repeatable; VALUE as JSON) applied to the
navigator's parameters; with no ``--set`` the records equal the bench's to the digit.  One JSON
line per run (family, layout, success, T/T*, contacts, min clearance).

    PYTHONPATH=. .venv/bin/python benchmarks/generalize_set.py --families slalom,trap \
        --layouts 0-11 [--noise] [--runs trap:4,slalom:1] [--set KEY=VALUE] > D.jsonl
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from typing import Any

from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory

from pfoa.params import PFOAParams, with_overrides
from pfoa.planner import Planner
from sim.bench.generalize import EarlyEnd, GeneralizeTask, episode_record
from sim.layouts import FAMILIES, generate_layout_and_graph
from sim.runner import run_inproc

KEYS = ("family", "layout", "success", "t_over_tstar", "contacts", "min_clearance_m")


def run(family: str, k: int, noise: bool, overrides: dict[str, Any]) -> dict[str, Any]:
    sc, graph = generate_layout_and_graph(family, k, seed=0, noise=noise)

    def factory(name: str, spec: Any, scenario: Any, world_map: Any) -> Planner:
        return Planner(
            with_overrides(PFOAParams.navigator(), {"robot": scenario.robot, **overrides})
        )

    stop = EarlyEnd(sc)
    res = run_inproc(sc, seed=k, planner="pfoa", graph=graph, stop=stop, planner_factory=factory)
    rec = episode_record(res, GeneralizeTask(family, k, ("pfoa",), noise=noise), "pfoa")
    return {key: rec[key] for key in KEYS}


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--layouts", default="0-11", help="first-last")
    ap.add_argument("--runs", help="family:layout,... instead of --families × --layouts")
    ap.add_argument("--noise", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="JSON value")
    a = ap.parse_args(argv)
    ov = parse_overrides(a.set)
    if a.runs:
        pairs = [(x.split(":")[0], int(x.split(":")[1])) for x in a.runs.split(",")]
    else:
        lo, hi = (int(v) for v in a.layouts.split("-"))
        pairs = [(f, k) for f in a.families.split(",") for k in range(lo, hi + 1)]
    for fam, k in pairs:
        print(json.dumps(run(fam, k, a.noise, ov)), flush=True)


if __name__ == "__main__":
    main()
