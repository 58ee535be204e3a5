"""Every close pass of a navigated robot in a soccer scene, and what made each one.

Runs a soccer scenario in process exactly as ``benchmarks/soccer_seeds.py`` does (with the
logging of ``benchmarks/soccer_contact.py``) and prints one row per *pass*: an interval in which
the true surfaces of a pair with a navigated robot are nearer than ``--below-m`` (0.10 m),
counted once, at its minimum.  Per navigated robot of the pair, at its planner step at the
minimum (or the last one before it):

- ``layer``: the gap the velocity layer was given (the disc handed to it — a peer's after the
  rays' fix, or a tracked mover's — nearest to the other body's true centre, from the robot's
  own pose estimate); ``est`` = layer − true: the estimates' share of the deficit
  (``--below-m`` − true), the rest (``--below-m`` − layer) the layer's own;
- ``lmin``: the smallest layer gap over the ``--window-s`` before the minimum;
- ``inf``: the steps of that window whose half-planes admitted nothing (the 3-D LP's answer);
- ``ramp``: what the body's response (true velocity − command, both bodies; a scripted mover's
  command is its true velocity) closed of the true gap over the window, m;
- ``cmd``: what the two commands closed of the true gap over the window, m (the true gap's drop
  is cmd + ramp).

    .venv/bin/python benchmarks/soccer_passes.py soccer-movers --seeds 0-9 [--set KEY=VALUE]
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory
from soccer_contact import run
from soccer_seeds import result_row
from trace_soccer import _seeds


def _seed_list(text: str) -> list[int]:
    try:
        seeds = _seeds(text)
    except ValueError:
        seeds = []
    if not seeds or min(seeds) < 0:
        raise argparse.ArgumentTypeError(f"wants A-B (A <= B) or A,B,..., got {text!r}")
    return seeds


def _rows_by_t(rows: list[dict[str, Any]]) -> dict[int, dict[str, Any]]:
    return {round(r["t"] / 0.05): r for r in rows}


def passes(sc: Any, res: Any, log: Any, below_m: float, window_s: float) -> list[dict[str, Any]]:
    """The run's passes below ``below_m`` (see the module's docstring)."""
    tr = res.trajectory
    rad = sc.robot.radius_m
    nav = {r.id for r in sc.navigated}
    ids = list(tr.robot_ids)
    by_t = {rid: _rows_by_t(rows) for rid, rows in log.rows.items()}
    out = []
    for i, a in enumerate(ids):
        for j in range(i + 1, len(ids)):
            b = ids[j]
            if not ({a, b} & nav):
                continue
            d = tr.state[:, j, :2] - tr.state[:, i, :2]
            gap = np.hypot(d[:, 0], d[:, 1]) - 2 * rad
            below = gap < below_m
            k = 0
            while k < len(gap):
                if not below[k]:
                    k += 1
                    continue
                e = k
                while e < len(gap) and below[e]:
                    e += 1
                m = int(k + np.argmin(gap[k:e]))
                out.append(_one(tr, (i, j), m, gap, nav, by_t, window_s, rad, below_m))
                k = e
    return out


def _one(
    tr: Any,
    ij: tuple[int, int],
    m: int,
    gap: Any,
    nav: set[str],
    by_t: dict[str, dict[int, dict[str, Any]]],
    window_s: float,
    rad: float,
    below_m: float,
) -> dict[str, Any]:
    i, j = ij
    ids = tr.robot_ids
    t = float(tr.t_s[m])
    k0 = int(np.searchsorted(tr.t_s, t - window_s))
    row: dict[str, Any] = {"pair": f"{ids[i]}-{ids[j]}", "t": t, "true": float(gap[m])}
    row["kind"] = "nav-nav" if {ids[i], ids[j]} <= nav else "nav-mover"
    # what the commands and the bodies' response closed of the true gap over the window
    cmd_close = ramp_close = 0.0
    for kk in range(k0, m):
        dt = float(tr.t_s[kk + 1] - tr.t_s[kk])
        p = tr.state[kk, j, :2] - tr.state[kk, i, :2]
        u = p / max(float(np.linalg.norm(p)), 1e-9)
        vt = [tr.state[kk, n, 3:5] for n in (i, j)]
        vc = []
        for n in (i, j):
            r = by_t.get(ids[n], {}).get(round(float(tr.t_s[kk]) / 0.05))
            vc.append(np.array(r["cmd"]) if r is not None else tr.state[kk, n, 3:5])
        cmd_close += float((vc[0] - vc[1]) @ u) * dt
        ramp_close += float(((vt[0] - vc[0]) - (vt[1] - vc[1])) @ u) * dt
    row["cmd"], row["ramp"] = cmd_close, ramp_close
    row["drop"] = float(gap[k0] - gap[m])
    views = {}
    for me, other in ((i, j), (j, i)):
        if ids[me] not in nav:
            continue
        rows = by_t[ids[me]]
        km = round(t / 0.05)
        r = rows.get(km) or rows.get(km - 1)
        if r is None:
            continue
        lgaps, inf = [], 0
        for kk in range(round((t - window_s) / 0.05), km + 1):
            rr = rows.get(kk)
            if rr is None:
                continue
            kt = min(int(np.searchsorted(tr.t_s, rr["t"] - 1e-9)), len(tr.t_s) - 1)
            lg = _layer_gap(rr, tr.state[kt, other, :2], rad)
            if not math.isnan(lg):
                lgaps.append(lg)
            inf += rr.get("ok") is False
        kt = min(int(np.searchsorted(tr.t_s, r["t"] - 1e-9)), len(tr.t_s) - 1)
        me_true = tr.state[kt, me, :2]
        true_gap = float(np.linalg.norm(tr.state[kt, other, :2] - me_true)) - 2 * rad
        lg = _layer_gap(r, tr.state[kt, other, :2], rad)
        views[ids[me]] = {
            "layer": lg,
            "est": lg - true_gap,
            "lmin": min(lgaps, default=math.nan),
            "inf": inf,
            "held": r["held"],
        }
    row["views"] = views
    row["deficit"] = below_m - row["true"]
    return row


def _layer_gap(r: dict[str, Any], other_xy: Any, rad: float) -> float:
    cand = list(r.get("peers", ())) + list(r.get("movers", ()))
    if not cand:
        return math.nan
    d = min(cand, key=lambda c: math.hypot(c[0] - other_xy[0], c[1] - other_xy[1]))
    if math.hypot(d[0] - other_xy[0], d[1] - other_xy[1]) > 0.3:
        return math.nan  # no disc of the other body
    return math.hypot(d[0] - r["x"], d[1] - r["y"]) - rad - d[4]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--seeds", type=_seed_list, default="0-9", help="e.g. 0-9 or 0,3,4")
    ap.add_argument("--below-m", type=float, default=0.10)
    ap.add_argument("--window-s", type=float, default=1.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    overrides = parse_overrides(a.set)
    head = "| seed | pair | kind | t s | true m | drop m (cmd / ramp) | per navigated robot: "
    print(head + "layer m, est m, lmin m, infeasible steps, held |")
    print("|---|---|---|---|---|---|---|")
    summary: list[str] = []
    for seed in a.seeds:
        sc, res, log = run(a.scenario, seed, overrides)
        summary.append(result_row(seed, res))
        for p in sorted(passes(sc, res, log, a.below_m, a.window_s), key=lambda p: p["t"]):
            v = "; ".join(
                f"{k}: {x['layer']:.3f}, {x['est']:+.3f}, {x['lmin']:.3f}, {x['inf']}, {x['held']}"
                for k, x in p["views"].items()
            )
            print(
                f"| {seed} | {p['pair']} | {p['kind']} | {p['t']:.2f} | {p['true']:.3f} "
                f"| {p['drop']:.3f} ({p['cmd']:.3f} / {p['ramp']:+.3f}) | {v} |",
                flush=True,
            )
    print("\n| seed | arrived | robot contacts (navigated) | min robot clearance m | max T/T* |")
    print("|---|---|---|---|---|")
    print("\n".join(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
