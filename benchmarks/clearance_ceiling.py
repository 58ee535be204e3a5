"""The best min clearance any path start → goal can keep on the generated layouts (the ceiling),
beside what the navigator kept (docs/results.md §9.43).

For every layout of the generalization bench (``sim.layouts.generate_layout``, its own seeds)
the *ceiling* is the bottleneck (maximin) clearance: the largest c such that a path from the
start to the goal keeps the robot's surface at least c from every obstacle and arena wall,
measured exactly as the bench measures a run's min clearance (``sim.metrics`` obstacle and wall
distances, robot radius subtracted).  It is computed on a grid of ``--cell`` m: the exact
clearance at every cell centre, then a binary search on the threshold for the start's and the
goal's cells in one 8-connected component (``scipy.ndimage.label``).  The grid answer is within
half a cell's diagonal (0.007 m at 0.01 m) of the continuous one.  The path only has to reach the
goal's arrival disc (``arrival_tolerance_m``), as a run does.

With ``--episodes`` (a bench's ``episodes.jsonl``) each line also has the run's
``min_clearance_m`` and their ratio; the summary is per family: the ceiling's median / p5, the
runs' median / p5 and the median ratio.

    PYTHONPATH=. .venv/bin/python benchmarks/clearance_ceiling.py --layouts 50 \
        --episodes /work/wt/baseline/s12/gen50/episodes.jsonl --out D.jsonl
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from sim import metrics as m
from sim.layouts import FAMILIES, generate_layout
from sim.scenario import Scenario

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class CeilingParams:
    cell_m: float = 0.01  # the grid the clearance is sampled on
    tol_m: float = 0.0005  # the binary search stops at this width
    length_cell_m: float = 0.02  # the grid of the path lengths (a coarser one: Dijkstra's)
    # the clearances whose shortest path is measured (robot surface, m)
    length_steps_m: tuple[float, ...] = (0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50)
    length_ratio: float = 1.1  # the bounded ceiling: paths at most this × the shortest


@dataclass(frozen=True)
class Ceiling:
    clearance_m: float  # best min clearance of any path start → arrival disc (robot surface)
    start_m: float  # the start's own clearance (no path can keep more)
    goal_m: float  # the best clearance inside the goal's arrival disc
    shortest_m: float  # the shortest path keeping clearance ≥ 0 (robot just fits)
    # per length_steps_m: the shortest path keeping that clearance (inf: none)
    lengths_m: tuple[float, ...] = ()
    # the largest of length_steps_m whose path is at most length_ratio × shortest_m (0: none)
    bounded_m: float = 0.0


def clearance_field(sc: Scenario, cell_m: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(xs, ys, C): cell centres, and C[j, i] the robot-surface clearance at (xs[i], ys[j])."""
    f = sc.field
    xs = np.arange(f.x_min_m + cell_m / 2, f.x_max_m, cell_m)
    ys = np.arange(f.y_min_m + cell_m / 2, f.y_max_m, cell_m)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    c = np.full(pts.shape[0], np.inf)
    for k in range(0, pts.shape[0], 20000):  # bounded memory for the point × segment table
        p = pts[k : k + 20000]
        c[k : k + 20000] = np.minimum(
            m.obstacle_clearance_m(p, sc.obstacles), m.wall_clearance_m(p, f)
        )
    return xs, ys, c.reshape(gy.shape) - sc.robot.radius_m


def _index(xs: FloatArray, ys: FloatArray, p: Sequence[float]) -> tuple[int, int]:
    return int(np.argmin(np.abs(ys - p[1]))), int(np.argmin(np.abs(xs - p[0])))


def bottleneck(
    C: FloatArray, start: tuple[int, int], goal_cells: npt.NDArray[np.bool_], tol_m: float
) -> float:
    """The largest t with the start joined to a goal cell through cells of C ≥ t (8-connected)."""
    lo, hi = -1.0, float(min(C[start], np.max(C[goal_cells])))
    eight = np.ones((3, 3), dtype=bool)

    def joined(t: float) -> bool:
        lab, _ = ndimage.label(t <= C, structure=eight)
        s = lab[start]
        return bool(s and np.any(lab[goal_cells] == s))

    if joined(hi):
        return hi
    while hi - lo > tol_m:
        mid = 0.5 * (lo + hi)
        if joined(mid):
            lo = mid
        else:
            hi = mid
    return lo


# 16-connected moves (the 8 neighbours and the 8 knight's moves): a grid path's length is within
# 2.7 % of the straight line's whatever its direction (8-connected: 8.2 %)
_MOVES = (
    (1, 0), (0, 1), (1, 1), (1, -1), (2, 1), (1, 2), (2, -1), (1, -2),
)  # fmt: skip


def path_lengths(
    C: FloatArray,
    start: tuple[int, int],
    goal_cells: npt.NDArray[np.bool_],
    thresholds: Sequence[float],
    cell_m: float,
) -> list[float]:
    """Per threshold t: the shortest 16-connected path (m) from the start to a goal cell through
    cells of C ≥ t (a knight's move needs both its ends and the two cells it passes between);
    inf when there is none."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    ny, nx = C.shape
    idx = np.arange(C.size).reshape(C.shape)
    out = []
    for t in thresholds:
        ok = t <= C
        rows, cols, w = [], [], []
        for dj, di in _MOVES:
            j0, j1 = max(0, -dj), min(ny, ny - dj)
            i0, i1 = max(0, -di), min(nx, nx - di)
            a = ok[j0:j1, i0:i1] & ok[j0 + dj : j1 + dj, i0 + di : i1 + di]
            if abs(dj) + abs(di) == 3:  # a knight's move: the two cells beside its line too
                sj, si = (dj // 2, di // 2) if abs(dj) == 2 else (dj, di)
                hj, hi = (dj - sj, di - si)
                a &= ok[j0 + sj : j1 + sj, i0 + si : i1 + si]
                a &= ok[j0 + hj : j1 + hj, i0 + hi : i1 + hi]
            u = idx[j0:j1, i0:i1][a]
            v = idx[j0 + dj : j1 + dj, i0 + di : i1 + di][a]
            rows.append(u)
            cols.append(v)
            w.append(np.full(u.size, math.hypot(dj, di) * cell_m))
        g = coo_matrix(
            (np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))),
            shape=(C.size, C.size),
        ).tocsr()
        dist = dijkstra(g, directed=False, indices=idx[start])
        out.append(float(np.min(dist[idx[goal_cells]])) if ok[start] else math.inf)
    return out


def ceiling(sc: Scenario, params: CeilingParams | None = None) -> Ceiling:
    p = params or CeilingParams()
    spec = sc.navigated[0]
    assert spec.goal is not None
    xs, ys, C = clearance_field(sc, p.cell_m)
    gx, gy = np.meshgrid(xs, ys)
    disc = np.hypot(gx - spec.goal[0], gy - spec.goal[1]) <= sc.arrival_tolerance_m
    if not disc.any():
        disc[_index(xs, ys, spec.goal)] = True
    s = _index(xs, ys, spec.start[:2])
    # the start's cell holds the start's own clearance (its centre may lie up to half a cell's
    # diagonal nearer a wall than the start itself)
    st = np.asarray([spec.start[:2]], dtype=np.float64)
    C[s] = min(m.obstacle_clearance_m(st, sc.obstacles)[0], m.wall_clearance_m(st, sc.field)[0])
    C[s] -= sc.robot.radius_m
    xs2, ys2, C2 = clearance_field(sc, p.length_cell_m)
    gx2, gy2 = np.meshgrid(xs2, ys2)
    disc2 = np.hypot(gx2 - spec.goal[0], gy2 - spec.goal[1]) <= sc.arrival_tolerance_m
    if not disc2.any():
        disc2[_index(xs2, ys2, spec.goal)] = True
    ls = path_lengths(
        C2, _index(xs2, ys2, spec.start[:2]), disc2, (0.0, *p.length_steps_m), p.length_cell_m
    )
    ok = [t for t, L in zip(p.length_steps_m, ls[1:], strict=True) if p.length_ratio * ls[0] >= L]
    return Ceiling(
        clearance_m=bottleneck(C, s, disc, p.tol_m),
        start_m=float(C[s]),
        goal_m=float(np.max(C[disc])),
        shortest_m=ls[0],
        lengths_m=tuple(ls[1:]),
        bounded_m=max(ok, default=0.0),
    )


def _nearest_feature(sc: Scenario, q: FloatArray) -> str:
    """What the surface nearest to point q is: a wall's end or side, a box's corner or side, a
    disc, the arena wall."""
    best, what = m.wall_clearance_m(q[None], sc.field)[0], "arena wall"
    ob = sc.obstacles
    for x1, y1, x2, y2 in ob.segments:
        e = np.array([x2 - x1, y2 - y1])
        u = float(np.clip(np.dot(q - (x1, y1), e) / max(float(e @ e), 1e-12), 0.0, 1.0))
        d = float(np.hypot(*(q - (x1, y1) - u * e))) - 0.5 * ob.segment_thickness_m
        if d < best:
            best, what = d, "wall end" if u in (0.0, 1.0) else "wall side"
    for cx, cy, r in ob.circles:
        d = float(np.hypot(q[0] - cx, q[1] - cy)) - r
        if d < best:
            best, what = d, "disc"
    for poly in ob.polygons:
        v = np.asarray(poly, dtype=np.float64)
        for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
            e = b - a
            u = float(np.clip(np.dot(q - a, e) / max(float(e @ e), 1e-12), 0.0, 1.0))
            d = float(np.hypot(*(q - a - u * e)))
            if d < best:
                best, what = d, "box corner" if u in (0.0, 1.0) else "box side"
    return what


def where(sc: Scenario, xy: FloatArray, cell_m: float = 0.01) -> dict:
    """Where along a run's path ``xy`` (N, 2) its min clearance falls, and what was there.

    ``run_m``: the path's min clearance (densified to 0.01 m); ``feature``: the nearest surface
    there; ``turn_deg``: the path's heading change over ±0.4 m of arc round that point;
    ``cross_m``: the best clearance on the line across the path there (±0.6 m, up to the first
    obstacle on either side) — what centring in that opening would have kept.
    """
    seg = np.diff(xy, axis=0)
    n = np.maximum(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / 0.01), 1).astype(int)
    dense = np.concatenate(
        [xy[i] + seg[i] * (np.arange(k)[:, None] / k) for i, k in enumerate(n)] + [xy[-1:]]
    )
    r = sc.robot.radius_m
    c = np.minimum(m.obstacle_clearance_m(dense, sc.obstacles), m.wall_clearance_m(dense, sc.field))
    c = c - r
    k = int(np.argmin(c))
    q = dense[k]
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(dense, axis=0).T))])
    a0 = int(np.searchsorted(arc, arc[k] - 0.4))
    a1 = min(int(np.searchsorted(arc, arc[k] + 0.4)), dense.shape[0] - 1)
    h0 = dense[min(a0 + 5, k)] - dense[a0] if k > a0 else dense[k] - dense[max(k - 1, 0)]
    h1 = dense[a1] - dense[max(a1 - 5, k)] if a1 > k else dense[min(k + 1, a1)] - dense[k]
    turn = abs(math.degrees(math.atan2(h0[0] * h1[1] - h0[1] * h1[0], float(h0 @ h1))))
    d = dense[min(k + 3, len(dense) - 1)] - dense[max(k - 3, 0)]
    d = d / max(float(np.hypot(*d)), 1e-9)
    nrm = np.array([-d[1], d[0]])
    best = float(c[k])
    for sgn in (1.0, -1.0):
        t = np.arange(0.0, 0.6, cell_m)
        pts = q + sgn * t[:, None] * nrm
        cc = np.minimum(
            m.obstacle_clearance_m(pts, sc.obstacles), m.wall_clearance_m(pts, sc.field)
        )
        cc = cc - r
        stop = np.flatnonzero(cc < -r)  # the centre line meets an obstacle: the far side
        cc = cc[: stop[0]] if stop.size else cc
        if cc.size:
            best = max(best, float(cc.max()))
    return {
        "run_path_m": round(float(c[k]), 4),
        "at": [round(float(q[0]), 3), round(float(q[1]), 3)],
        "feature": _nearest_feature(sc, q),
        "turn_deg": round(turn, 1),
        "cross_m": round(best, 4),
    }


def _pct(v: Sequence[float], q: float) -> float:
    return float(np.percentile(np.asarray(v, dtype=np.float64), q)) if len(v) else math.nan


def summary(rows: Sequence[dict]) -> list[dict]:
    """Per family and for all: ceiling median / p5, runs' median / p5, median ratio run/ceiling."""
    out = []
    fams = [f for f in FAMILIES if any(r["family"] == f for r in rows)]
    for fam in [*fams, "all"]:
        rs = [r for r in rows if fam in ("all", r["family"])]
        ceil = [r["ceiling_m"] for r in rs]
        row = {
            "family": fam,
            "n": len(rs),
            "ceiling_med_m": _pct(ceil, 50),
            "ceiling_p5_m": _pct(ceil, 5),
            "ceiling_ge_0.30": sum(c >= 0.30 for c in ceil),
            "ceiling_ge_0.20": sum(c >= 0.20 for c in ceil),
            "bounded_med_m": _pct([r["bounded_m"] for r in rs], 50),
            "bounded_p5_m": _pct([r["bounded_m"] for r in rs], 5),
        }
        runs = [r for r in rs if r.get("run_m") is not None]
        if runs:
            row["run_med_m"] = _pct([r["run_m"] for r in runs], 50)
            row["run_p5_m"] = _pct([r["run_m"] for r in runs], 5)
            row["ratio_med"] = _pct([r["run_m"] / r["ceiling_m"] for r in runs], 50)
            row["ratio_p5"] = _pct([r["run_m"] / r["ceiling_m"] for r in runs], 5)
        out.append(row)
    return out


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--layouts", type=int, default=50, help="per family")
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cell", type=float, default=CeilingParams.cell_m, help="m")
    ap.add_argument(
        "--length-cell", type=float, default=CeilingParams.length_cell_m, help="m (path lengths)"
    )
    ap.add_argument("--episodes", action="append", default=[], help="episodes.jsonl (repeatable)")
    ap.add_argument("--out", help="one JSON line per layout (default: none)")
    a = ap.parse_args(argv)
    runs: dict[tuple[str, int, bool], float] = {}
    for path in a.episodes:
        with open(path) as fh:
            for line in fh:
                e = json.loads(line)
                if e.get("method", "pfoa") == "pfoa" and e.get("min_clearance_m") is not None:
                    runs[(e["family"], int(e["layout"]), bool(e["noise"]))] = e["min_clearance_m"]
    noises = sorted({k[2] for k in runs}) or [False]
    params = CeilingParams(cell_m=a.cell, length_cell_m=a.length_cell)
    rows: list[dict] = []
    for fam in a.families.split(","):
        for k in range(a.layouts):
            c = ceiling(generate_layout(fam, k, seed=a.seed), params)
            for noise in noises:
                row: dict = {
                    "family": fam,
                    "layout": k,
                    "noise": noise,
                    "ceiling_m": round(c.clearance_m, 4),
                    "start_m": round(c.start_m, 4),
                    "goal_m": round(c.goal_m, 4),
                    "shortest_m": round(c.shortest_m, 3),
                    "lengths_m": {
                        f"{t:.2f}": round(L, 3)
                        for t, L in zip(params.length_steps_m, c.lengths_m, strict=True)
                    },
                    "bounded_m": c.bounded_m,
                    "run_m": runs.get((fam, k, noise)),
                }
                rows.append(row)
    if a.out:
        with open(a.out, "w") as fh:
            for r in rows:
                fh.write(json.dumps(r) + "\n")
    for noise in noises:
        print(f"## noise {'on' if noise else 'off'}\n")
        print(table([r for r in rows if r["noise"] == noise], params.length_ratio))


def table(rows: Sequence[dict], ratio: float) -> str:
    """The summary as a markdown table."""
    out = [
        f"| family | n | ceiling med / p5 m | ≥ 0.30 / ≥ 0.20 | ceiling within {ratio} × "
        "shortest med / p5 m | run med / p5 m | run / ceiling med / p5 |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in summary(rows):
        out.append(
            f"| {s['family']} | {s['n']} | {s['ceiling_med_m']:.3f} / {s['ceiling_p5_m']:.3f} | "
            f"{s['ceiling_ge_0.30']} / {s['ceiling_ge_0.20']} | "
            f"{s['bounded_med_m']:.2f} / {s['bounded_p5_m']:.2f} | "
            f"{s.get('run_med_m', math.nan):.3f} / {s.get('run_p5_m', math.nan):.3f} | "
            f"{s.get('ratio_med', math.nan):.2f} / {s.get('ratio_p5', math.nan):.2f} |"
        )
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    main()
