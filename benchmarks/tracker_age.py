"""The moving-obstacle tracker's velocity error by track age and by time since last fed.

Runs dynamic-bench episodes as ``benchmarks/tracker_error.py`` does, with one shadow tracker
per planner (``--variant NAME:field=value,...``; default: the planner's own parameters).
Each handed-on disc of a filter track is compared with the nearest true mover within 0.5 m,
and the errors are binned by the track's age (now − its birth) and by how long it has gone
unseen (now − when a hit last fed it).  The script also counts the filter births, and the
births that inherited a velocity when the tracker has such a rule, and the hits that went to a
live track and the floor-bound ones among them corrected across their ray only (likewise).

    PYTHONPATH=.:benchmarks .venv/bin/python benchmarks/tracker_age.py --episodes 0-2
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

import numpy as np
import tracker_error as te

import pfoa.movers as mv

AGE_BINS_S = ((0.2, 0.4), (0.4, 0.7), (0.7, 1.2), (1.2, 2.5), (2.5, math.inf))
UNSEEN_BINS_S = ((0.0, 0.03), (0.03, 0.1), (0.1, 0.2), (0.2, 0.5))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", default="0-2")
    ap.add_argument("--movers", type=int, default=10)
    ap.add_argument("--variant", default="v:", help="NAME:field=value,...")
    args = ap.parse_args()
    rows: list[tuple[float, float, float, float]] = []
    births = [0]
    orig_log, orig_init = te.Shadows.log, mv._FilterTrack.__init__

    def log(self: te.Shadows, key: int, t_s: float) -> None:
        if self.seen.get(key) == t_s:
            return
        orig_log(self, key, t_s)
        movers = [s for k, s in self.truth.items() if k.startswith("m")]
        sh = self.trackers[key][0]
        p = sh.params
        if not movers:
            return
        for tr in sh._tracks:
            if not isinstance(tr, mv._FilterTrack) or tr.moved_s < t_s - p.timeout_s:
                continue
            if math.hypot(tr.vx_mps, tr.vy_mps) < p.min_speed_mps or not tr.ready(p):
                continue
            x, y = tr.predict(t_s)
            d, s = min(((math.hypot(s.x_m - x, s.y_m - y), s) for s in movers), key=te._first)
            if d <= self.match_m:
                ev = math.hypot(tr.vx_mps - s.vx_mps, tr.vy_mps - s.vy_mps)
                rows.append((t_s - tr.born_s, t_s - tr.seen_s, ev, d))

    def init(self: mv._FilterTrack, *a: Any, **kw: Any) -> None:
        births[0] += 1
        orig_init(self, *a, **kw)

    te.Shadows.log = log  # type: ignore[method-assign]
    mv._FilterTrack.__init__ = init  # type: ignore[method-assign]
    inherited = [0]
    if hasattr(mv._FilterTrack, "inherit"):
        orig_inherit = mv._FilterTrack.inherit

        def inherit(self: mv._FilterTrack, *a: Any) -> None:
            inherited[0] += 1
            orig_inherit(self, *a)

        mv._FilterTrack.inherit = inherit
    # the hits that went to a live track, and of them the floor-bound ones corrected across
    # their ray only (when the tracker has that rule)
    hits = {"track": 0, "lateral": 0}
    orig_assoc = mv.MoverTracker._associate

    def assoc(self: mv.MoverTracker, t_s: float, centres: Any, best: list[int], *a: Any) -> None:
        hits["track"] += sum(1 for k in best if k >= 0)
        orig_assoc(self, t_s, centres, best, *a)

    mv.MoverTracker._associate = assoc  # type: ignore[method-assign]
    if hasattr(mv._FilterTrack, "_lateral"):
        orig_lateral = mv._FilterTrack._lateral

        def lateral(self: mv._FilterTrack, *a: Any) -> None:
            hits["lateral"] += 1
            orig_lateral(self, *a)

        mv._FilterTrack._lateral = lateral
    box = te.Shadows([te.parse_variant(args.variant)], 0.5)
    te.install(box, {})
    for e in te._episodes(args.episodes):
        te.run_episode(args.movers, e, box)
    a = np.asarray(rows, dtype=float).reshape(-1, 4)
    print(f"disc-steps {a.shape[0]}, velocity error median {np.median(a[:, 2]):.3f} m/s")
    print("| track's age s | disc-steps | velocity error m/s, median (p90) | centre error m |")
    print("|---|---|---|---|")
    for lo, hi in AGE_BINS_S:
        m = (a[:, 0] >= lo) & (a[:, 0] < hi)
        if m.any():
            ev = a[m, 2]
            print(
                f"| {lo}–{hi} | {int(m.sum())} | {np.median(ev):.3f} "
                f"({np.quantile(ev, 0.9):.3f}) | {np.median(a[m, 3]):.3f} |"
            )
    for lo, hi in UNSEEN_BINS_S:
        m = (a[:, 1] >= lo) & (a[:, 1] < hi)
        if m.any():
            print(f"unseen {lo}–{hi} s: {int(m.sum())} disc-steps, {np.median(a[m, 2]):.3f} m/s")
    # births: the planners' own trackers' and the shadows'
    print(f"filter births {births[0]} (planners and shadows), inherited {inherited[0]}")
    print(f"hits to a live track {hits['track']}, floor-bound (across only) {hits['lateral']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
