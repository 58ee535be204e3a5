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

Traces come from :func:`sim.bench.traces.trace_run`; trajectories from the paper bench.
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

from sim.bench.tables import METHOD_LABELS
from sim.bench.traces import Trace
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
    "pfoa-route": "tab:pink",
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


def draw_layout(ax: Axes, scenario: Scenario, *, goals: bool = True) -> None:
    """The field boundary, segments (the paper's red lines), circles and polygons, axes in
    metres; with ``goals``, each navigated robot's start (dot) and goal (star) in black."""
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
    for rb in scenario.navigated if goals else ():
        ax.plot(rb.start[0], rb.start[1], "ko", ms=4)
        if rb.goal is not None:
            ax.plot(rb.goal[0], rb.goal[1], "k*", ms=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)", fontsize=7)
    ax.set_ylabel("y (m)", fontsize=7)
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
    """|F_att| (green, eq. 7), |F_rep| (red, eq. 8 weighted by eq. 14), |F_total| (blue, eq. 15)
    over time, one panel per trace (Fig. 8).  Forces are in the planner's force units (k_att ·
    metres); a panel whose start spikes is clipped, and says so."""
    n = len(traces)
    fig, axes = plt.subplots(n, 1, figsize=(6.0, 1.9 * n), squeeze=False)
    for k, (ax, tr) in enumerate(zip(axes[:, 0], traces, strict=True)):
        ax.plot(tr.t_s, tr.f_att, color="green", lw=1.0, label="|F_att| (eq. 7)")
        ax.plot(tr.t_s, tr.f_rep, color="red", lw=1.0, label="|F_rep| (eqs. 8, 14)")
        ax.plot(tr.t_s, tr.f_total, color="blue", lw=1.0, label="|F_total| (eq. 15)")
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
                    f"clipped: {full:.0f} at the start (two walls within {_START_ZONE_M:g} m)",
                    transform=ax.transAxes,
                    fontsize=6,
                    va="top",
                )
        ax.set_ylabel("|F| (force units)", fontsize=8)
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
    goal bearing, the grey line the heading, the red line the chosen valley sector (when in
    valley mode) — all named in the first panel's legend; bearings in degrees from +x.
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
        ax.bar(theta, h, width=width, color="tab:blue", alpha=0.7, edgecolor="none",
               label="h' per sector (eq. 12)")  # fmt: skip
        gx, gy = tr.goal[0] - tr.xy[i, 0], tr.goal[1] - tr.xy[i, 1]
        top = float(np.nanmax(h)) if np.nanmax(h) > 0 else 1.0
        ax.plot([math.atan2(gy, gx)] * 2, [0.0, top], "k--", lw=1.0, label="goal bearing")
        ax.plot([tr.yaw[i]] * 2, [0.0, top], color="0.5", lw=1.0, label="heading")
        sec = tr.sector[i]
        if sec is not None:
            ax.plot([tr.yaw[i] + sec * width] * 2, [0.0, top], color="red", lw=1.5,
                    label="chosen valley sector")  # fmt: skip
        if k == 0:
            ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(-0.15, -0.08), ncol=2)
        ax.set_title(
            f"({chr(97 + k)}) {tr.scenario}\nt = {tr.t_s[i]:.1f} s, "
            f"CV_risk = {tr.cv_risk[i]:.2f}, {tr.mode[i]}",
            fontsize=7,
        )
        ax.tick_params(labelsize=6)
    fig.suptitle("CV histogram snapshots (field-frame bearings, ° from +x; radius: h')",
                 fontsize=9)  # fmt: skip
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.94))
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


def robot_colors(scenario: Scenario) -> dict[str, Any]:
    """One colour per robot: shades of its team's colour (blue, yellow), other teams from a
    qualitative map, scripted movers grey — so 11 robots of a team stay tellable apart."""
    maps = {"blue": plt.get_cmap("Blues"), "yellow": plt.get_cmap("YlOrBr")}
    out: dict[str, Any] = {}
    others = plt.get_cmap("tab10")
    nav = [r for r in scenario.robots if r.navigated]
    for team in dict.fromkeys(r.team for r in nav):
        mates = [r for r in nav if r.team == team]
        for k, r in enumerate(mates):
            if team in maps:
                shade = 0.75 if len(mates) == 1 else 0.95 - 0.5 * k / (len(mates) - 1)
                if team == "yellow":
                    shade = 0.55 if len(mates) == 1 else 0.4 + 0.45 * k / (len(mates) - 1)
                out[r.id] = maps[team](shade)
            else:
                out[r.id] = others(len(out) % 10)
    for r in scenario.robots:
        out.setdefault(r.id, "0.55")
    return out


def _time_step_s(span_s: float) -> float:
    """Time marks along the paths: about six per run, at a round number of seconds."""
    for step in (1.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 60.0):
        if span_s / step <= 7:
            return step
    return 120.0


def _draw_path(
    ax: Axes,
    t: FloatArray,
    state: FloatArray,
    color: Any,
    *,
    navigated: bool,
    step_s: float,
    label_times: bool,
    radius_m: float,
    until_s: float | None = None,
) -> None:
    """A path with a heading tick and a time mark every ``step_s`` of sim time (up to
    ``until_s``, the arrival; a mark closer than 1.5 radii to the last one is left out, so a
    robot standing still does not pile them up)."""
    xy = state[:, 0:2]
    thin = step_s <= 0.0  # an overview of many robots
    ax.plot(xy[:, 0], xy[:, 1], "-" if navigated else "--", color=color,
            lw=(0.8 if thin else 1.3) if navigated else 0.9,
            alpha=(0.75 if thin else 0.9) if navigated else 0.7)  # fmt: skip
    if thin:
        return
    until = t[-1] if until_s is None else min(until_s, t[-1])
    marks = np.searchsorted(t, np.arange(t[0] + step_s, until + 1e-9, step_s))
    marks = _spread(marks[marks < len(t)], xy, 1.5 * radius_m)
    if not navigated or not len(marks):
        return
    yaw = state[marks, 2]
    ax.quiver(xy[marks, 0], xy[marks, 1], np.cos(yaw), np.sin(yaw), color=color, angles="xy",
              scale_units="xy", scale=1.0 / (2.5 * radius_m), width=0.004, headwidth=3,
              headlength=3, zorder=3)  # fmt: skip
    ax.plot(xy[marks, 0], xy[marks, 1], "o", ms=2.5, color="k", zorder=4)
    if label_times:
        for k in marks:
            ax.annotate(f"{t[k]:.0f}", (xy[k, 0], xy[k, 1]), fontsize=5.5, color="0.25",
                        xytext=(2, -7), textcoords="offset points")  # fmt: skip


def _spread(marks: npt.NDArray[np.intp], xy: FloatArray, min_gap_m: float) -> list[int]:
    kept: list[int] = []
    for k in marks:
        if not kept or math.dist(xy[k], xy[kept[-1]]) >= min_gap_m:
            kept.append(int(k))
    return kept


def _match_title(scenario: Scenario, result: RunResult, n_contacts: int) -> str:
    planners = sorted({r.planner for r in result.navigated if r.planner})
    planner = result.planner or ", ".join(planners) or "-"
    arrived = sum(1 for r in result.navigated if r.reached)
    return (
        f"{scenario.name} — planner {planner}, seed {result.seed}\n"
        f"{arrived}/{len(result.navigated)} arrived, {n_contacts} contacts, "
        f"{result.end_time_s:.1f} s of {result.duration_s:.0f} s"
    )


def plot_match(path: str | Path, scenario: Scenario, result: RunResult) -> Path:
    """One run on its field, axes in metres: each robot's true path in its own colour (shades of
    its team's; scripted movers grey and dashed), a heading tick and a time mark every few
    seconds along it, its goal (a star in its colour, labelled with its id, joined to where it
    ended by a thin dotted line), a filled dot where it ended when it arrived and a red-ringed
    hollow one when it did not, and a red ✕ at every contact begin.

    With more than 8 navigated robots the paths tangle: the overview then draws them thin and
    without marks, and one small panel per navigated robot below shows its path alone, marked.
    """
    traj = result.trajectory
    if traj is None:
        raise ValueError("plot_match needs the run's trajectory (results.json alone has none)")
    nav = [r for r in result.robots if r.navigated]
    many = len(nav) > 8
    w = 12.0 if many else 10.0
    h_over = w * (0.75 if many else 0.8) * _aspect(scenario)
    cols = 6
    grid_rows = math.ceil(len(nav) / cols) if many else 0
    small_h = (w / cols) * _aspect(scenario) + 0.35
    fig = plt.figure(figsize=(w, h_over + grid_rows * small_h))
    gs = fig.add_gridspec(1 + grid_rows, cols, height_ratios=[h_over] + [small_h] * grid_rows)
    ax = fig.add_subplot(gs[0, :])
    ends = [r.time_s if r.reached and r.time_s else result.end_time_s for r in nav]
    step_s = _time_step_s(float(np.median(ends)) if ends else result.end_time_s)
    n_contacts = _match_panel(ax, scenario, result, step_s, marks=not many)
    ax.legend(handles=_match_legend(step_s), fontsize=7, loc="upper left",
              bbox_to_anchor=(1.01, 1.0))  # fmt: skip
    ax.set_title(_match_title(scenario, result, n_contacts), fontsize=10)
    for k, rr in enumerate(nav if many else ()):
        sub = fig.add_subplot(gs[1 + k // cols, k % cols])
        own_s = _time_step_s(rr.time_s if rr.reached and rr.time_s else result.end_time_s)
        _match_panel(sub, scenario, result, own_s, marks=True, only=rr.id)
        when = f"arrived {rr.time_s:.1f} s" if rr.reached else "did not arrive"
        when += f", dots every {own_s:g} s"
        sub.set_title(f"{rr.id}: {when}", fontsize=8, color="k" if rr.reached else "red")
        sub.set_xlabel("")
        sub.set_ylabel("")
        sub.tick_params(labelsize=5)
    if many:
        fig.text(0.5, 0.005, "small panels: one robot each (the others grey), x and y in metres",
                 ha="center", fontsize=7)  # fmt: skip
    return _save(fig, path)


def _match_legend(step_s: float) -> list[Line2D]:
    return [
        Line2D([], [], color=TEAM_COLORS["blue"], label="blue team"),
        Line2D([], [], color=TEAM_COLORS["yellow"], label="yellow team"),
        Line2D([], [], color="0.55", ls="--", label="scripted mover"),
        Line2D([], [], color="k", marker="*", ls="", label="goal (robot's colour)"),
        Line2D([], [], color="k", marker="o", ls="", label="end: arrived"),
        Line2D([], [], color="red", marker="o", mfc="none", ls="", ms=9, label="end: not arrived"),
        Line2D([], [], color="k", marker=r"$\rightarrow$", ls="", label="heading"),
        Line2D([], [], color="k", marker="o", ms=2.5, ls="", label=f"every {step_s:g} s"),
        Line2D([], [], color="red", marker="x", ls="", label="contact"),
    ]


def _match_panel(
    ax: Axes,
    scenario: Scenario,
    result: RunResult,
    step_s: float,
    *,
    marks: bool,
    only: str | None = None,
) -> int:
    """Draw the run (or robot ``only``, the others faint) on ``ax``; return the contacts drawn."""
    traj = result.trajectory
    assert traj is not None
    draw_layout(ax, scenario, goals=False)
    colors = robot_colors(scenario)
    rows = {rid: i for i, rid in enumerate(traj.robot_ids)}
    for rr in result.robots:
        i = rows[rr.id]
        st = traj.state[:, i, :]
        if only is not None and rr.id != only:
            ax.plot(st[:, 0], st[:, 1], "-", color="0.8", lw=0.4)
            continue
        c = colors[rr.id]
        _draw_path(ax, traj.t_s, st, c, navigated=rr.navigated, step_s=step_s if marks else 0.0,
                   label_times=marks and only is None, radius_m=scenario.robot.radius_m,
                   until_s=rr.time_s if rr.reached else None)  # fmt: skip
        if rr.navigated:
            _draw_goal_and_end(ax, rr, st, traj.goals[i], c, many=not marks)
    return _draw_contacts(ax, result, traj, rows) if only is None else 0


def _draw_goal_and_end(
    ax: Axes, rr: Any, st: FloatArray, goal: FloatArray, color: Any, *, many: bool
) -> None:
    end = st[-1, 0:2]
    if np.all(np.isfinite(goal)):
        ax.plot(goal[0], goal[1], "*", ms=11 if not many else 9, color=color, mec="k", mew=0.5)
        ax.annotate(rr.id, (goal[0], goal[1]), fontsize=7, color="k", xytext=(5, 3),
                    textcoords="offset points")  # fmt: skip
        ax.plot([end[0], goal[0]], [end[1], goal[1]], ":", color=color, lw=0.8)
    ax.annotate(rr.id, (st[0, 0], st[0, 1]), fontsize=7, xytext=(3, 3),
                textcoords="offset points", color="0.2")  # fmt: skip
    if rr.reached:
        ax.plot(end[0], end[1], "o", ms=6, color=color, mec="k", mew=0.5)
    else:
        ax.plot(end[0], end[1], "o", ms=6, mec=color, mfc="none", mew=1.5)
        ax.plot(end[0], end[1], "o", ms=11, mec="red", mfc="none", mew=1.2)
        ax.annotate(f"{rr.id} did not arrive", (end[0], end[1]), fontsize=6.5, color="red",
                    xytext=(6, -9), textcoords="offset points")  # fmt: skip


def _draw_contacts(ax: Axes, result: RunResult, traj: Any, rows: Mapping[str, int]) -> int:
    ticks = {int(t): k for k, t in enumerate(traj.tick)}
    n = 0
    for ev in result.events:
        if ev.get("type") != "contact" or ev.get("kind") != "begin":
            continue
        k, i = ticks.get(int(ev["tick"])), rows.get(str(ev["a"]))
        if k is None or i is None:
            continue
        ax.plot(traj.state[k, i, 0], traj.state[k, i, 1], "x", color="red", ms=8, mew=2)
        n += 1
    return n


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
    """The run as an animated GIF: robots as discs of their true radius (each in its colour, as
    in :func:`plot_match`; movers grey) with their id and a heading line, their goals as stars,
    a ``trail_s`` trail behind each, a contact ring where a contact began in the last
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
    radius = scenario.robot.radius_m
    fig, ax = plt.subplots(figsize=(6.0, 6.0 * _aspect(scenario)))
    draw_layout(ax, scenario, goals=False)
    discs, trails, headings, labels = _gif_artists(ax, scenario, traj.robot_ids)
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
            x, y, yaw = (float(v) for v in traj.state[k, i, 0:3])
            disc.center = (x, y)
            trail.set_data(traj.state[lo : k + 1, i, 0], traj.state[lo : k + 1, i, 1])
            headings[i].set_data([x, x + radius * math.cos(yaw)], [y, y + radius * math.sin(yaw)])
            labels[i].set_position((x, y + 1.1 * radius))
        now = float(t[k])
        hits = [rows[a] for ts, a in begins if now - 1.0 <= ts <= now and a in rows]
        rings.set_data(traj.state[k, hits, 0], traj.state[k, hits, 1])
        clock.set_text(f"t = {now:5.1f} s")
        if bar is not None:
            bar.update(1)
        return [*discs, *trails, *headings, *labels, rings, clock]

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


def _gif_artists(ax: Axes, scenario: Scenario, robot_ids: Sequence[str]) -> tuple[list[Any], ...]:
    """Per robot: its disc, trail, heading line and id label; each goal as a star."""
    specs = {r.id: r for r in scenario.robots}
    radius = scenario.robot.radius_m
    discs, trails, headings, labels = [], [], [], []
    colors = robot_colors(scenario)
    for rid in robot_ids:
        color = colors.get(rid, "0.55")
        disc = Circle((0.0, 0.0), radius, color=color, alpha=0.85)
        ax.add_patch(disc)
        discs.append(disc)
        (trail,) = ax.plot([], [], "-", color=color, lw=1.0, alpha=0.6)
        trails.append(trail)
        (heading,) = ax.plot([], [], "-", color="k", lw=1.2)
        headings.append(heading)
        labels.append(ax.text(0.0, 0.0, rid, fontsize=6, ha="center", va="bottom"))
        goal = specs[rid].goal
        if goal is not None:
            ax.plot(goal[0], goal[1], "*", ms=9, color=color, mec="k", mew=0.4)
    return discs, trails, headings, labels


def _frames_bar(enabled: bool, total: int, name: str) -> Any:
    if not enabled:
        return None
    import sys

    from tqdm import tqdm  # type: ignore[import-untyped]

    return tqdm(total=total, desc=f"{name} gif", unit="frame", file=sys.stderr, leave=False)
