"""``pfoa-soccer bench generalize``: every method on generated layouts in families.

Runs ``sim.bench.generalize`` over the layouts of ``sim.layouts`` (layout-major, so a cut run is
balanced) and writes ``DIR/episodes.jsonl``, ``DIR/paths.jsonl``, ``DIR/table.md``,
``DIR/table.json`` and ``DIR/FAMILY.png``; ``--table-only`` rebuilds the table and figures from
the two files.  See docs/results.md and docs/outputs.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from services.commands.bench import _meta, _positive, add_common_options
from sim.bench.pool import read_jsonl

__all__ = ["register_generalize"]


def register_generalize(bsub: Any) -> None:
    from sim.bench.generalize import default_methods
    from sim.layouts import FAMILIES

    gp = bsub.add_parser(
        "generalize",
        help="every method on generated layouts in families (forests, doors, rooms, ...)",
        description="Writes DIR/episodes.jsonl, DIR/table.md, DIR/table.json (by family and "
        "method) and DIR/FAMILY.png (a sample of layouts with every method's path). The "
        "layouts depend only on --seed, the family and the index: the same for every method "
        "and for noise off and on.",
    )
    add_common_options(gp, default_methods())
    gp.add_argument("--layouts", type=_positive, default=50, help="layouts per family (default 50)")
    gp.add_argument(
        "--families",
        nargs="+",
        choices=FAMILIES,
        default=list(FAMILIES),
        help=f"default: {' '.join(FAMILIES)}",
    )
    gp.add_argument("--seed", type=int, default=0, help="the layouts' stream (default 0)")
    gp.add_argument(
        "--noise", action="store_true", help="sensor noise and the Kalman pose on (default off)"
    )
    gp.add_argument("--no-figures", action="store_true", help="tables only")
    gp.add_argument(
        "--no-early-end",
        action="store_true",
        help="run every failing episode to its time limit (default: end it once it cannot "
        "arrive in time or has stayed within 0.25 m for 20 s; the same rule for every method)",
    )
    gp.add_argument(
        "--resume",
        action="store_true",
        help="keep the layouts DIR/episodes.jsonl already holds for every method (with the "
        "same --seed, --noise and early end) and run only the others",
    )
    gp.add_argument(
        "--table-only",
        action="store_true",
        help="run nothing: rebuild the table and figures from DIR/episodes.jsonl and "
        "DIR/paths.jsonl (of a partial run: the layouts every family and method completed)",
    )
    gp.set_defaults(func=_generalize)


def _generalize(args: argparse.Namespace) -> int:
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    wall = 0.0
    if args.table_only:
        records = read_jsonl(out / "episodes.jsonl")
        if not records:
            print(f"error: no episodes in {out / 'episodes.jsonl'}", file=sys.stderr)
            return 2
    else:
        records, wall = _generalize_run(args, out)
    from sim.bench.generalize import complete_layouts, write_generalize_table
    from sim.layouts import FAMILIES

    methods = list(dict.fromkeys(str(r["method"]) for r in records))
    seen = {str(r["family"]) for r in records}
    families = [f for f in FAMILIES if f in seen]
    n_done = complete_layouts(records)
    records = [r for r in records if int(r["layout"]) < n_done]
    order = {m: i for i, m in enumerate(methods)}
    records.sort(key=lambda r: (r["family"], r["layout"], order[r["method"]]))
    noise = bool(records[0]["noise"]) if records else args.noise
    # CPU seconds of the workers (process time, measured in each): the episodes, and generating
    # and checking the layouts
    episodes_cpu = sum(float(r.get("cpu_s", 0.0)) for r in records)
    layouts_cpu = sum(float(r.get("layout_cpu_s", 0.0)) for r in records)
    seed = int(records[0].get("layout_seed", args.seed)) if records else args.seed
    meta = _meta(
        {
            "layouts_per_family": n_done,
            "families": " ".join(families),
            "seed": seed,
            "noise": noise,
            "episodes": len(records),
            "wall_s_this_call": round(wall, 1),
            "cpu_s": round(episodes_cpu, 1),
            "layouts_cpu_s": round(layouts_cpu, 1),
            "worker_cpu_s": round(episodes_cpu + layouts_cpu, 1),
            "jobs": args.jobs,
            "early_end": not getattr(args, "no_early_end", False),
        }
    )
    md, js = write_generalize_table(out, records, meta=meta)
    print(md.read_text())
    if not args.no_figures:
        for fig in _generalize_figures(out, families, methods, seed=seed, noise=noise):
            print(f"figure: {fig}")
    print(f"table: {md}\njson: {js}\n{len(records)} episodes")
    worker = episodes_cpu + layouts_cpu
    print(
        f"CPU: {worker:.1f} s in the workers (episodes {episodes_cpu:.1f} s, layouts "
        f"{layouts_cpu:.1f} s) = {worker / 120.0:.1f} min on 2 cores"
    )
    return 0


def _generalize_run(args: argparse.Namespace, out: Path) -> tuple[list[dict[str, Any]], float]:
    """Run the tasks, appending to DIR/episodes.jsonl and DIR/paths.jsonl as they finish."""
    from sim.bench.generalize import FIGURE_LAYOUTS, GeneralizeTask, run_generalize_task
    from sim.bench.pool import run_tasks

    methods = tuple(args.methods)
    # layout-major: layout i of every family before layout i + 1, so a partial run is balanced
    tasks = [
        GeneralizeTask(
            fam,
            i,
            methods,
            seed=args.seed,
            noise=args.noise,
            keep_paths=i < FIGURE_LAYOUTS,
            early_end=not args.no_early_end,
        )
        for i in range(args.layouts)
        for fam in args.families
    ]
    kept: list[dict[str, Any]] = []
    kept_paths: list[dict[str, Any]] = []
    if args.resume:
        kept, kept_paths = _resumable(args, out, methods)
        done = {(str(r["family"]), int(r["layout"])) for r in kept}
        tasks = [t for t in tasks if (t.family, t.index) not in done]
    with (
        (out / "episodes.jsonl").open("w", encoding="utf-8") as fh,
        (out / "paths.jsonl").open("w", encoding="utf-8") as fp,
    ):
        for rec in kept:
            fh.write(json.dumps(rec, allow_nan=False) + "\n")
        for line in kept_paths:
            fp.write(json.dumps(line, allow_nan=False) + "\n")

        def keep(res: dict[str, Any]) -> None:
            for rec in res["records"]:
                fh.write(json.dumps(rec, allow_nan=False) + "\n")
            fh.flush()
            first = res["records"][0]
            for meth, xy in res["paths"].items():
                line = {"family": first["family"], "layout": first["layout"], "method": meth}
                line["xy"] = [[round(float(x), 3), round(float(y), 3)] for x, y in xy]
                fp.write(json.dumps(line, allow_nan=False) + "\n")
            fp.flush()

        t0 = time.perf_counter()
        results = run_tasks(
            run_generalize_task,
            tasks,
            jobs=args.jobs,
            progress=not args.no_progress,
            desc="bench generalize",
            on_result=keep,
        )
        wall = time.perf_counter() - t0
    if kept:
        print(f"{len(tasks)} layouts run, {len(kept)} episodes kept", file=sys.stderr)
    return kept + [rec for res in results for rec in res["records"]], wall


def _resumable(
    args: argparse.Namespace, out: Path, methods: tuple[str, ...]
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The records (and sample paths) of an earlier run in DIR worth keeping: those of a
    (family, layout) asked for again, run with the same layout seed, noise and early end, that
    hold every requested method (a layout cut short by an interrupted run is run again)."""
    early_end = not args.no_early_end
    wanted = set(methods)
    by_layout: dict[tuple[str, int], dict[str, dict[str, Any]]] = {}
    for r in read_jsonl(out / "episodes.jsonl"):
        if (
            str(r["family"]) in args.families
            and int(r["layout"]) < args.layouts
            and int(r.get("layout_seed", 0)) == args.seed
            and bool(r["noise"]) == args.noise
            and bool(r.get("early_end", True)) == early_end
            and str(r["method"]) in wanted
        ):
            by_layout.setdefault((str(r["family"]), int(r["layout"])), {})[str(r["method"])] = r
    done = {key for key, recs in by_layout.items() if set(recs) == wanted}
    kept = [by_layout[key][m] for key in sorted(done) for m in methods]
    paths = [
        line
        for line in read_jsonl(out / "paths.jsonl")
        if (str(line["family"]), int(line["layout"])) in done and str(line["method"]) in wanted
    ]
    return kept, paths


def _generalize_figures(
    out: Path, families: list[str], methods: list[str], *, seed: int, noise: bool
) -> list[Path]:
    """DIR/FAMILY.png: the sample layouts (regenerated) with the paths in DIR/paths.jsonl."""
    import numpy as np

    from sim import plots
    from sim.layouts import generate_layout

    paths: dict[tuple[str, str], Any] = {}
    layouts: dict[str, set[int]] = {}
    for line in read_jsonl(out / "paths.jsonl"):
        name = f"{line['family']}-{int(line['layout']):03d}"
        paths[(name, str(line["method"]))] = np.asarray(line["xy"], dtype=np.float64)
        layouts.setdefault(str(line["family"]), set()).add(int(line["layout"]))
    figs = []
    for fam in families:
        idx = sorted(layouts.get(fam, ()))
        if not idx:
            continue
        scs = [generate_layout(fam, i, seed=seed) for i in idx]
        title = f"{fam}: layouts {idx[0]}–{idx[-1]}" + (", noise on" if noise else "")
        figs.append(plots.plot_overlay(out / f"{fam}.png", scs, paths, methods, title=title))
    return figs
