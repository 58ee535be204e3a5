"""``pfoa-soccer bench swap``: robots exchanging places across a circle, and head-on in a corridor.

Writes ``DIR/episodes.jsonl`` (one line per episode, as they finish), ``DIR/table.md`` and
``DIR/table.json``; see :mod:`sim.bench.swap` and docs/results.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["register_swap"]


def register_swap(
    bsub: Any,
    common: Callable[[argparse.ArgumentParser, tuple[str, ...]], None],
    ints: Callable[[str], list[int]],
    positive: Callable[[str], int],
) -> None:
    from sim.bench.swap import SWAP_DURATION_S, SWAP_FLEET, SWAP_METHODS, SWAP_SIZES

    sp = bsub.add_parser(
        "swap",
        help="N robots exchanging places across a circle; two head-on in a corridor",
        description="Writes DIR/episodes.jsonl, DIR/table.md and DIR/table.json. Episodes run "
        "episode-major (every layout, method and fleet setting of episode e before e+1).",
    )
    common(sp, SWAP_METHODS)
    sp.add_argument(
        "--sizes",
        type=ints,
        default=list(SWAP_SIZES),
        metavar="N,N,...",
        help="robots on the circle (default " + ",".join(map(str, SWAP_SIZES)) + ")",
    )
    sp.add_argument(
        "--episodes", type=positive, default=5, help="episodes (seeds) per cell (default 5)"
    )
    sp.add_argument(
        "--fleet",
        nargs="+",
        choices=("off", "on"),
        default=list(SWAP_FLEET),
        help="fleet awareness: the planners get their peers' poses (default: "
        + " ".join(SWAP_FLEET)
        + ")",
    )
    sp.add_argument("--no-corridor", action="store_true", help="the circle swaps only")
    sp.add_argument(
        "--time-limit",
        type=float,
        default=SWAP_DURATION_S,
        metavar="S",
        help=f"episode time limit in sim seconds (default {SWAP_DURATION_S:g})",
    )
    sp.set_defaults(func=_swap)


def _swap(args: argparse.Namespace) -> int:
    from services.commands.bench import _meta
    from sim.bench.pool import run_tasks
    from sim.bench.swap import run_swap_task, tasks, write_swap_table

    if not args.time_limit > 0.0:
        print("error: --time-limit must be > 0", file=sys.stderr)
        return 2
    if any(n < 2 for n in args.sizes):
        print("error: a swap needs at least 2 robots", file=sys.stderr)
        return 2
    todo = tasks(
        args.sizes,
        args.methods,
        args.fleet,
        args.episodes,
        corridor=not args.no_corridor,
        duration_s=args.time_limit,
    )
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    jsonl = out / "episodes.jsonl"
    with jsonl.open("w", encoding="utf-8") as fh:

        def append(rec: dict[str, Any]) -> None:
            fh.write(json.dumps(rec, allow_nan=False) + "\n")
            fh.flush()

        t0 = time.perf_counter()
        try:
            records = run_tasks(
                run_swap_task,
                todo,
                jobs=args.jobs,
                progress=not args.no_progress,
                desc="bench swap",
                on_result=append,
            )
        except ValueError as exc:  # e.g. fleet on for a planner without peers
            print(f"error: {exc}", file=sys.stderr)
            return 2
        wall = time.perf_counter() - t0
    meta = _meta(
        {
            "episodes_per_cell": args.episodes,
            "time_limit_s": args.time_limit,
            "episodes_total": len(records),
            "wall_s": round(wall, 1),
            "jobs": args.jobs,
        }
    )
    md, js = write_swap_table(out, records, meta=meta)
    print(md.read_text())
    print(f"table: {md}\njson: {js}\n{len(records)} episodes in {wall:.1f} s")
    return 0
