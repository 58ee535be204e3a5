"""The dynamic benchmark with fleet awareness off and on, beside the plain potential field.

``pfoa-soccer bench dynamic`` runs each method as the registry builds it; this runs the same
scenes (``sim.bench.dynamic.dynamic_scenario``, episode e = seed e) with the navigator
(``pfoa``) and the paper's method (``pfoa-paper``) built with fleet awareness off and on
(``sim.bench.swap.fleet_factory``) and the plain potential field, episode-major, appending one
JSON line per episode to ``--out`` as it finishes, then prints the table over the episodes
every cell has (so a stopped run still gives a balanced table)::

    .venv/bin/python benchmarks/bench_fleet_dynamic.py --episodes 4 --out runs/fleet-dynamic.jsonl
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from sim.bench.dynamic import DynamicTask, dynamic_record, dynamic_rows, dynamic_scenario
from sim.bench.pool import run_tasks
from sim.bench.swap import fleet_factory
from sim.runner import run_inproc

CELLS = (
    ("pfoa", "off"),
    ("pfoa", "on"),
    ("pfoa-paper", "off"),
    ("pfoa-paper", "on"),
    ("apf", "off"),
)


def run(task: tuple[int, str, str, int]) -> dict[str, Any]:
    k, method, fleet, episode = task
    sc = dynamic_scenario(k, episode, method=method)
    result = run_inproc(sc, seed=episode, planner_factory=fleet_factory(fleet))
    return dynamic_record(result, DynamicTask(k, f"{method}-{fleet}", episode))


def table(records: list[dict[str, Any]]) -> str:
    cells = Counter((r["method"], r["k_movers"]) for r in records)
    n = min(cells.values())
    keep = [r for r in records if r["episode"] < n]
    lines = [
        f"episodes per cell: {n}",
        "| method | K | episodes | success | clean | T/T* | robot contacts/run | fouls (nav) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in dynamic_rows(keep):
        lines.append(
            f"| {row['method']} | {row['k_movers']} | {row['episodes']} | "
            f"{100 * row['success']:.1f} % ({row['arrived']}/{row['robot_runs']}) | "
            f"{100 * row['clean_success']:.1f} % | {row['t_over_tstar'].fmt(2)} | "
            f"{row['robot_contacts_per_run'].fmt(2)} | {row['fouls_by_navigated']} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--movers", default="0,2,5,10", help="K values (default 0,2,5,10)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, required=True, help="episodes, one JSON line each")
    args = ap.parse_args(argv)
    ks = [int(k) for k in args.movers.split(",")]
    tasks = [(k, m, f, e) for e in range(args.episodes) for k in ks for m, f in CELLS]
    args.out.write_text("")

    def save(rec: dict[str, Any]) -> None:
        with args.out.open("a") as fh:
            fh.write(json.dumps(rec) + "\n")

    records = run_tasks(run, tasks, jobs=args.jobs, on_result=save)
    print(table(records))
    return 0


if __name__ == "__main__":
    sys.exit(main())
