"""Figures of the evaluation (matplotlib, Agg backend, headless), saved as small PNGs.

- :func:`plot_trajectories` — one method's paths over the arenas (the paper's Figs. 6, 10, 11);
- :func:`plot_overlay` — every method's path on one layout per panel (the Koren–Borenstein set);
- :func:`plot_heading_error` — PFOA's heading error over time per arena (Fig. 7);
- :func:`plot_forces` — |F_att|, |F_rep|, |F_total| over time per arena (Fig. 8; green, red, blue
  as in the paper);
- :func:`plot_cv_histograms` — polar CV histogram snapshots per arena (Fig. 9);
- :func:`plot_success_vs_k` — dynamic benchmark: success rate against the number of movers;
- :func:`plot_match` — one run on its field: every robot's path by team, movers dashed, where
  each robot ended, contacts marked (written by ``pfoa-soccer run`` next to results.json);
- :func:`animate_match` — the same run as an animated GIF (``pfoa-soccer run --animate``).

Traces come from :func:`sim.evaluation.trace_run`; trajectories from the paper bench.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon

from sim.evaluation import METHOD_LABELS, Trace
from sim.recorder import RunResult
from sim.scenario import Scenario

__all__ = [
    "DPI",
    "METHOD_COLORS",
    "TEAM_COLORS",
    "animate_match",
    "draw_layout",
    "plot_cv_histograms",
    "plot_forces",
    "plot_heading_error",
    "plot_match",
    "plot_overlay",
    "plot_success_vs_k",
    "plot_trajectories",
]

FloatArray = npt.NDArray[np.float64]
DPI = 80
_START_ZONE_M = 1.0
METHOD_COLORS: dict[str, str] = {
    "pfoa": "tab:blue",
    "pfoa-paper": "tab:cyan",
    "bug": "tab:orange",
    "hybrid-astar": "tab:green",
    "hybrid-astar-sensed": "tab:olive",
    "apf": "tab:purple",
}


TEAM_COLORS: dict[str, str] = {"blue": "tab:blue", "yellow": "goldenrod", "none": "tab:gray"}


def _save(fig: Figure, path: str | Path) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return p


def draw_layout(ax: Axes, scenario: Scenario) -> None:
    """The field boundary, segments (the paper's red lines), circles and polygons."""
    f = scenario.field
    ax.plot(
        [f.x_min_m, f.x_max_m, f.x_max_m, f.x_min_m, f.x_min_m],
        [f.y_min_m, f.y_min_m, f.y_max_m, f.y_max_m, f.y_min_m],
        color="0.3",
        lw=1.0,
    )
    ob = scenario.obstacles
    for x1, y1, x2, y2 in ob.segments:
        ax.plot([x1, x2], [y1, y2], color="red", lw=2.0, solid_capstyle="butt")
    for cx, cy, r in ob.circles:
        ax.add_patch(Circle((cx, cy), r, color="red", alpha=0.6))
    for poly in ob.polygons:
        ax.add_patch(Polygon(poly, closed=True, color="red", alpha=0.6))
    for rb in scenario.navigated:
        ax.plot(rb.start[0], rb.start[1], "ko", ms=4)
        if rb.goal is not None:
            ax.plot(rb.goal[0], rb.goal[1], "k*", ms=8)
    ax.set_aspect("equal")
    ax.set_xlim(f.x_min_m - 0.2, f.x_max_m + 0.2)
    ax.set_ylim(f.y_min_m - 0.2, f.y_max_m + 0.2)
    ax.tick_params(labelsize=7)


def plot_trajectories(
    path: str | Path,
    method: str,
    scenarios: Sequence[Scenario],
    paths: Mapping[str, FloatArray | None],
    title: str = "",
) -> Path:
    """One panel per scenario with ``method``'s path (``paths[scenario name]``, (T, 2))."""
    n = len(scenarios)
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.3), squeeze=False)
    color = METHOD_COLORS.get(method, "tab:blue")
    for k, (ax, sc) in enumerate(zip(axes[0], scenarios, strict=True)):
        draw_layout(ax, sc)
        xy = paths.get(sc.name)
        if xy is not None and len(xy):
            ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.5)
        ax.set_title(f"({chr(97 + k)}) {sc.name}", fontsize=8)
    fig.suptitle(title or f"{METHOD_LABELS.get(method, method)} trajectories", fontsize=10)
    return _save(fig, path)


def plot_overlay(
    path: str | Path,
    scenarios: Sequence[Scenario],
    paths: Mapping[tuple[str, str], FloatArray | None],
    methods: Sequence[str],
    title: str = "",
) -> Path:
    """One panel per scenario, every method's path (``paths[(scenario, method)]``)."""
    n = len(scenarios)
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.2 * rows), squeeze=False)
    for k, sc in enumerate(scenarios):
        ax = axes[k // cols][k % cols]
        draw_layout(ax, sc)
        for meth in methods:
            xy = paths.get((sc.name, meth))
            if xy is not None and len(xy):
                ax.plot(
                    xy[:, 0],
                    xy[:, 1],
                    color=METHOD_COLORS.get(meth),
                    lw=1.2,
                    label=METHOD_LABELS.get(meth, meth),
                )
        ax.set_title(sc.name, fontsize=8)
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    handles, labels = axes[0][0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=len(methods), fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 0.95))
    return _save(fig, path)


def plot_heading_error(path: str | Path, traces: Sequence[Trace]) -> Path:
    """Heading error (degrees) over time, one panel per trace (Fig. 7)."""
    n = len(traces)
    fig, axes = plt.subplots(n, 1, figsize=(6.0, 1.9 * n), squeeze=False, sharex=False)
    for k, (ax, tr) in enumerate(zip(axes[:, 0], traces, strict=True)):
        ax.plot(tr.t_s, np.degrees(tr.heading_error_rad), color="tab:blue", lw=1.0)
        ax.axhline(35.0, color="0.6", ls="--", lw=0.8)
        ax.axhline(-35.0, color="0.6", ls="--", lw=0.8)
        ax.set_ylabel("e_θ (°)", fontsize=8)
        ax.set_title(f"({chr(97 + k)}) {tr.scenario}", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("time (s)", fontsize=8)
    fig.suptitle(f"{METHOD_LABELS.get(traces[0].method, traces[0].method)} heading error")
    fig.tight_layout()
    return _save(fig, path)


def plot_forces(path: str | Path, traces: Sequence[Trace]) -> Path:
    """|F_att| (green), |F_rep| (red), |F_total| (blue) over time, one panel per trace (Fig. 8)."""
    n = len(traces)
    fig, axes = plt.subplots(n, 1, figsize=(6.0, 1.9 * n), squeeze=False)
    for k, (ax, tr) in enumerate(zip(axes[:, 0], traces, strict=True)):
        ax.plot(tr.t_s, tr.f_att, color="green", lw=1.0, label="F_att")
        ax.plot(tr.t_s, tr.f_rep, color="red", lw=1.0, label="F_rep")
        ax.plot(tr.t_s, tr.f_total, color="blue", lw=1.0, label="F_total")
        # the start sits next to two walls: scale to the rest of the run, say so when clipped
        away = np.hypot(*(tr.xy - tr.xy[0]).T) > _START_ZONE_M if len(tr.xy) else None
        if away is not None and away.any():
            top = float(np.nanmax(np.stack([tr.f_att, tr.f_rep, tr.f_total])[:, away]))
            full = float(np.nanmax(np.stack([tr.f_att, tr.f_rep, tr.f_total])))
            if full > 1.3 * top > 0.0:
                ax.set_ylim(0.0, 1.3 * top)
                ax.text(
                    0.01,
                    0.92,
                    f"clipped (start: {full:.0f})",
                    transform=ax.transAxes,
                    fontsize=6,
                    va="top",
                )
        ax.set_ylabel("|F|", fontsize=8)
        ax.set_title(f"({chr(97 + k)}) {tr.scenario}", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time (s)", fontsize=8)
    fig.suptitle(f"{METHOD_LABELS.get(traces[0].method, traces[0].method)} force magnitudes")
    fig.tight_layout()
    return _save(fig, path)


def snapshot_index(tr: Trace) -> int | None:
    """The tick shown in Fig. 9: the first valley-mode tick, else the largest CV_risk, among the
    ticks with a histogram more than 1 m from the start (all ticks when there are none)."""
    if tr.histograms is None or not len(tr.t_s):
        return None
    has = ~np.all(np.isnan(tr.histograms), axis=1) & (np.nansum(tr.histograms, axis=1) > 0)
    # away from the start (a paper arena's start sits 0.3 m from two walls)
    away = np.hypot(*(tr.xy - tr.xy[0]).T) > _START_ZONE_M
    if (has & away).any():
        has &= away
    if not has.any():
        return None
    for i, mode in enumerate(tr.mode):
        if mode == "valley" and has[i]:
            return i
    risk = np.where(has & np.isfinite(tr.cv_risk), tr.cv_risk, -np.inf)
    return int(np.argmax(risk))


def plot_cv_histograms(path: str | Path, traces: Sequence[Trace]) -> Path:
    """A polar CV histogram (eq. 12) snapshot per trace, in the field frame (Fig. 9).

    The bars are the smoothed sector values at :func:`snapshot_index`; the dashed line is the
    goal bearing, the red line the chosen valley sector (when in valley mode).
    """
    n = len(traces)
    fig = plt.figure(figsize=(3.2 * n, 3.6))
    for k, tr in enumerate(traces):
        ax: Any = fig.add_subplot(1, n, k + 1, projection="polar")
        i = snapshot_index(tr)
        if i is None or tr.histograms is None:
            ax.set_title(f"({chr(97 + k)}) {tr.scenario}: no histogram", fontsize=8)
            continue
        h = tr.histograms[i]
        ns = h.shape[0]
        width = 2.0 * math.pi / ns
        theta = tr.yaw[i] + np.arange(ns) * width  # body sector k → field bearing
        ax.bar(theta, h, width=width, color="tab:blue", alpha=0.7, edgecolor="none")
        gx, gy = tr.goal[0] - tr.xy[i, 0], tr.goal[1] - tr.xy[i, 1]
        top = float(np.nanmax(h)) if np.nanmax(h) > 0 else 1.0
        ax.plot([math.atan2(gy, gx)] * 2, [0.0, top], "k--", lw=1.0)
        sec = tr.sector[i]
        if sec is not None:
            ax.plot([tr.yaw[i] + sec * width] * 2, [0.0, top], color="red", lw=1.5)
        ax.set_title(
            f"({chr(97 + k)}) {tr.scenario}\nt = {tr.t_s[i]:.1f} s, "
            f"CV_risk = {tr.cv_risk[i]:.2f}, {tr.mode[i]}",
            fontsize=7,
        )
        ax.tick_params(labelsize=6)
    fig.suptitle("CV histogram snapshots (field-frame bearings)", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def plot_success_vs_k(path: str | Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Success rate (%) against the number of movers K, one line per method, 95 % intervals."""
    fig, ax = plt.subplots(figsize=(5.0, 3.4))
    methods: list[str] = []
    for r in rows:
        if r["method"] not in methods:
            methods.append(r["method"])
    for meth in methods:
        rs = sorted((r for r in rows if r["method"] == meth), key=lambda r: r["k_movers"])
        k = np.array([r["k_movers"] for r in rs], dtype=float)
        s = np.array([100.0 * r["success"] for r in rs])
        lo = np.array([100.0 * r["success_ci95"][0] for r in rs])
        hi = np.array([100.0 * r["success_ci95"][1] for r in rs])
        ax.errorbar(
            k,
            s,
            yerr=[np.maximum(s - lo, 0.0), np.maximum(hi - s, 0.0)],  # rounding at 0 and 100 %
            marker="o",
            ms=4,
            capsize=3,
            color=METHOD_COLORS.get(meth),
            label=METHOD_LABELS.get(meth, meth),
        )
    ax.axhline(95.0, color="0.6", ls="--", lw=0.8)
    ax.set_xlabel("scripted movers K", fontsize=9)
    ax.set_ylabel("success (% of robot runs)", fontsize=9)
    lows = [100.0 * r["success_ci95"][0] for r in rows if math.isfinite(r["success_ci95"][0])]
    bottom = max(0.0, 10.0 * math.floor((min(lows, default=0.0) - 5.0) / 10.0))
    ax.set_ylim(min(bottom, 80.0), 101.5)  # the axis starts at 80 % or lower
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def plot_match(path: str | Path, scenario: Scenario, result: RunResult) -> Path:
    """One run on its field: each robot's true path (navigated robots solid in their team's
    colour, scripted movers grey and dashed), a dot where it ended (filled when it arrived, hollow
    when it did not), and a red ✕ at every contact begin (at the first robot of the pair)."""
    traj = result.trajectory
    if traj is None:
        raise ValueError("plot_match needs the run's trajectory (results.json alone has none)")
    fig, ax = plt.subplots(figsize=(7.0, 7.0 * _aspect(scenario)))
    draw_layout(ax, scenario)
    specs = {r.id: r for r in scenario.robots}
    rows = {rid: i for i, rid in enumerate(traj.robot_ids)}
    for rr in result.robots:
        i = rows[rr.id]
        xy = traj.state[:, i, 0:2]
        color = TEAM_COLORS.get(specs[rr.id].team, "tab:gray") if rr.navigated else "0.55"
        style = "-" if rr.navigated else "--"
        ax.plot(xy[:, 0], xy[:, 1], style, color=color, lw=1.3 if rr.navigated else 0.9)
        face = color if (rr.reached or not rr.navigated) else "none"
        ax.plot(xy[-1, 0], xy[-1, 1], "o", ms=6, mec=color, mfc=face)
        if rr.navigated:
            ax.annotate(rr.id, (xy[0, 0], xy[0, 1]), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")  # fmt: skip
    ticks = {int(t): k for k, t in enumerate(traj.tick)}
    n_contacts = 0
    for ev in result.events:
        if ev.get("type") != "contact" or ev.get("kind") != "begin":
            continue
        k, i = ticks.get(int(ev["tick"])), rows.get(str(ev["a"]))
        if k is None or i is None:
            continue
        ax.plot(traj.state[k, i, 0], traj.state[k, i, 1], "x", color="red", ms=8, mew=2)
        n_contacts += 1
    legend = [
        Line2D([], [], color=TEAM_COLORS["blue"], label="blue"),
        Line2D([], [], color=TEAM_COLORS["yellow"], label="yellow"),
        Line2D([], [], color="0.55", ls="--", label="mover"),
        Line2D([], [], color="red", marker="x", ls="", label="contact"),
        Line2D([], [], color="k", marker="*", ls="", label="goal"),
    ]
    ax.legend(handles=legend, fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    arrived = sum(1 for r in result.navigated if r.reached)
    ax.set_title(
        f"{scenario.name}, seed {result.seed}: {arrived}/{len(result.navigated)} arrived, "
        f"{n_contacts} contacts, {result.end_time_s:.1f} s",
        fontsize=9,
    )
    return _save(fig, path)


def _aspect(scenario: Scenario) -> float:
    f = scenario.field
    return max(0.3, min(2.0, (f.y_max_m - f.y_min_m) / max(f.x_max_m - f.x_min_m, 1e-9)))


def animate_match(
    path: str | Path,
    scenario: Scenario,
    result: RunResult,
    *,
    fps: int = 10,
    max_frames: int = 300,
    trail_s: float = 3.0,
    progress: bool = False,
) -> Path:
    """The run as an animated GIF: robots as discs of their true radius (team colours, movers
    grey), a ``trail_s`` trail behind each, a contact ring where a contact began in the last
    second, and the sim time.  One frame per ``1/fps`` s of sim time, at most ``max_frames``
    (longer runs are played faster; the title says by how much)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    traj = result.trajectory
    if traj is None:
        raise ValueError("animate_match needs the run's trajectory (results.json alone has none)")
    if fps <= 0 or max_frames <= 0:
        raise ValueError(f"fps and max_frames must be > 0, got {fps} and {max_frames}")
    t = traj.t_s
    span_s = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    n_frames = max(1, min(max_frames, int(span_s * fps) + 1))
    frame_t = np.linspace(float(t[0]), float(t[-1]), n_frames)
    frame_k = np.searchsorted(t, frame_t).clip(0, len(t) - 1)
    speedup = span_s / (n_frames / fps) if n_frames > 1 else 1.0
    specs = {r.id: r for r in scenario.robots}
    radius = scenario.robot.radius_m
    fig, ax = plt.subplots(figsize=(6.0, 6.0 * _aspect(scenario)))
    draw_layout(ax, scenario)
    discs, trails = [], []
    for rid in traj.robot_ids:
        spec = specs[rid]
        color = TEAM_COLORS.get(spec.team, "tab:gray") if spec.goal is not None else "0.55"
        disc = Circle((0.0, 0.0), radius, color=color, alpha=0.85)
        ax.add_patch(disc)
        discs.append(disc)
        (trail,) = ax.plot([], [], "-", color=color, lw=1.0, alpha=0.6)
        trails.append(trail)
    rings = ax.plot([], [], "o", ms=16, mfc="none", mec="red", mew=2)[0]
    clock = ax.text(0.01, 0.99, "", transform=ax.transAxes, va="top", fontsize=8)
    begins = [
        (float(e["time_s"]), str(e["a"]))
        for e in result.events
        if e.get("type") == "contact" and e.get("kind") == "begin"
    ]
    rows = {rid: i for i, rid in enumerate(traj.robot_ids)}
    tick_s = span_s / max(len(t) - 1, 1)
    trail_ticks = max(1, round(trail_s / max(tick_s, 1e-9)))
    title = f"{scenario.name}, seed {result.seed}"
    ax.set_title(title + (f" ({speedup:.1f}× real time)" if speedup > 1.05 else ""), fontsize=9)
    bar = _frames_bar(progress, n_frames, scenario.name)

    def draw(j: int) -> list[Any]:
        k = int(frame_k[j])
        lo = max(0, k - trail_ticks)
        for i, (disc, trail) in enumerate(zip(discs, trails, strict=True)):
            disc.center = (float(traj.state[k, i, 0]), float(traj.state[k, i, 1]))
            trail.set_data(traj.state[lo : k + 1, i, 0], traj.state[lo : k + 1, i, 1])
        now = float(t[k])
        hits = [rows[a] for ts, a in begins if now - 1.0 <= ts <= now and a in rows]
        rings.set_data(traj.state[k, hits, 0], traj.state[k, hits, 1])
        clock.set_text(f"t = {now:5.1f} s")
        if bar is not None:
            bar.update(1)
        return [*discs, *trails, rings, clock]

    anim = FuncAnimation(fig, draw, frames=n_frames, blit=False)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        anim.save(str(out), writer=PillowWriter(fps=fps), dpi=DPI)
    finally:
        plt.close(fig)
        if bar is not None:
            bar.close()
    return out


def _frames_bar(enabled: bool, total: int, name: str) -> Any:
    if not enabled:
        return None
    import sys

    from tqdm import tqdm  # type: ignore[import-untyped]

    return tqdm(total=total, desc=f"{name} gif", unit="frame", file=sys.stderr, leave=False)
