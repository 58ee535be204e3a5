"""Compare two benches' ``episodes.jsonl`` episode by episode (a change's before and after).

    .venv/bin/python benchmarks/compare_episodes.py BEFORE/episodes.jsonl AFTER/episodes.jsonl \
        [--show 40]

Episodes are matched by their keys — generated layouts by (family, layout, method, noise), the
dynamic bench by (K, method, episode), the swaps by (layout, N, method, fleet, episode) — and
compared without their timing fields (every field ending in ``wall_s`` or ``cpu_s``, such as
``layout_cpu_s``). Prints how many are identical,
each differing episode's outcome before → after (up to ``--show``), and for generated layouts
each family's row of the bench's table before → after (``sim.bench.generalize``: arrivals,
runs with a contact, T/T* median over arrivals, clearance median and 5th percentile).  The
same commit and command give identical episodes whatever the machine's load, so "identical"
is the test of a change that must not act.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sim.bench.generalize import generalize_rows

TIMING_SUFFIXES = ("wall_s", "cpu_s")  # wall_s, cpu_s, layout_cpu_s, ...
OUTCOME = (
    "success",
    "all_arrived",
    "t_over_tstar",
    "contacts",
    "robot_contacts",
    "min_clearance_m",
    "min_robot_clearance_m",
    "time_s",
    "end_time_s",
)

Record = Mapping[str, Any]
Key = tuple[Any, ...]


def episode_key(rec: Record) -> Key:
    """The key that names one episode of any bench's ``episodes.jsonl``."""
    if "family" in rec:
        return ("generalize", rec["family"], rec["layout"], rec["method"], rec.get("noise"))
    if "k_movers" in rec:
        return ("dynamic", rec["k_movers"], rec["method"], rec["episode"])
    if "n" in rec and "fleet" in rec:
        return ("swap", rec["layout"], rec["n"], rec["method"], rec["fleet"], rec["episode"])
    raise ValueError(f"not an episode of a known bench (keys: {sorted(rec)})")


def load(path: Path) -> dict[Key, Record]:
    """Every episode of an ``episodes.jsonl``, by key (a repeated key: the later line)."""
    out: dict[Key, Record] = {}
    with path.open(encoding="utf-8") as fh:
        for n, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as exc:
                raise ValueError(f"{path}:{n}: not JSON ({exc.msg})") from None
            out[episode_key(rec)] = rec
    return out


def untimed(rec: Record) -> dict[str, Any]:
    return {k: v for k, v in rec.items() if not k.endswith(TIMING_SUFFIXES)}


def _fmt(row: Mapping[str, Any]) -> str:
    def f(v: float | None) -> str:
        return "-" if v is None else f"{v:.3f}"

    return (
        f"{row['arrived']}/{row['runs']} arrived, {row['runs_with_contact']} with contact, "
        f"T/T* {f(row['t_over_tstar_median'])}, clearance {f(row['min_clearance_median_m'])} / "
        f"{f(row['min_clearance_p5_m'])} m"
    )


def compare(before: Mapping[Key, Record], after: Mapping[Key, Record], show: int) -> list[str]:
    """The report's lines (see the module's docstring)."""
    common = sorted(set(before) & set(after), key=repr)
    differ = [k for k in common if untimed(before[k]) != untimed(after[k])]
    lines = [
        f"{len(common)} episodes in both, {len(common) - len(differ)} identical; "
        f"{len(set(before) - set(after))} only before, {len(set(after) - set(before))} only after"
    ]
    for k in differ[:show]:
        a, b = before[k], after[k]
        was = {f: a[f] for f in OUTCOME if f in a}
        now = {f: b[f] for f in OUTCOME if f in b and b[f] != a.get(f)}
        ua, ub = untimed(a), untimed(b)
        other = sorted(f for f in set(ua) | set(ub) if f not in OUTCOME and ua.get(f) != ub.get(f))
        lines.append(
            f"{k}: {was} -> {now}" + (f"; also differ: {', '.join(other)}" if other else "")
        )
    if len(differ) > show:
        lines.append(f"... and {len(differ) - show} more")
    gen = [k for k in common if k[0] == "generalize"]
    for noise in sorted({k[4] for k in gen}, key=repr):
        ks = [k for k in gen if k[4] == noise]
        # the bench's own rows (sim.bench.generalize): the same statistics as its table.md
        rows_a = generalize_rows([before[k] for k in ks])
        rows_b = {(r["family"], r["method"]): r for r in generalize_rows([after[k] for k in ks])}
        for ra in rows_a:
            rb = rows_b[(ra["family"], ra["method"])]
            lines.append(f"{ra['family']} {ra['method']} noise={noise}: {_fmt(ra)} -> {_fmt(rb)}")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--show", type=int, default=40, help="differing episodes listed (default 40)")
    args = ap.parse_args(argv)
    if args.show < 0:
        ap.error("--show must be ≥ 0")
    try:
        before, after = load(args.before), load(args.after)
    except (OSError, ValueError) as exc:
        print(f"compare_episodes: {exc}", file=sys.stderr)
        return 2
    print("\n".join(compare(before, after, args.show)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
