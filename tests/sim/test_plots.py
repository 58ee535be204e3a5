"""sim.plots.plot_match: the picture ``pfoa-soccer run`` writes next to results.json."""

from __future__ import annotations

import colorsys
import dataclasses
from pathlib import Path
from typing import Any

import matplotlib.colors as mcolors
import pytest
from matplotlib.figure import Figure
from matplotlib.quiver import Quiver

import sim.plots as plots
from sim.recorder import RunResult
from sim.runner import run_inproc
from sim.scenarios import load_scenario


@pytest.fixture(scope="module")
def match() -> tuple[Any, RunResult]:
    sc = load_scenario("soccer-movers")  # 6 navigated robots, 4 movers
    result = run_inproc(sc, seed=0)
    # whatever the planner does, the picture must mark contact begins (not ends): add two
    tick = int(result.trajectory.tick[len(result.trajectory.tick) // 2])  # type: ignore[union-attr]
    extra = [
        {"type": "contact", "kind": kind, "a": a, "b": "wall", "tick": tick, "time_s": 0.0}
        for kind, a in (("begin", "b1"), ("end", "b1"), ("begin", "m1"))
    ]
    return sc, dataclasses.replace(result, events=(*result.events, *extra))


def _capture(monkeypatch: pytest.MonkeyPatch) -> list[Figure]:
    figs: list[Figure] = []
    real = plots._save

    def save(fig: Figure, path: str | Path) -> Path:
        figs.append(fig)
        return real(fig, path)

    monkeypatch.setattr(plots, "_save", save)
    return figs


def test_plot_match_draws_every_robot_by_team_and_every_contact(
    match: tuple[Any, RunResult], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    sc, result = match
    figs = _capture(monkeypatch)
    out = plots.plot_match(tmp_path / "match.png", sc, result)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (ax,) = figs[0].axes
    n_ticks = len(result.trajectory.tick)  # type: ignore[union-attr]
    paths = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == n_ticks]
    assert len(paths) == len(sc.robots) == 10
    team = {r.id: r.team for r in sc.robots}
    solid = [ln for ln in paths if ln.get_linestyle() == "-"]
    dashed = [ln for ln in paths if ln.get_linestyle() == "--"]
    assert len(solid) == len(sc.navigated) == 6 and len(dashed) == 4
    # each robot in its own colour, a shade of its team's: blue hues for blue, yellow for yellow
    colors = plots.robot_colors(sc)
    hues = {"blue": (0.5, 0.7), "yellow": (0.05, 0.2)}
    by_id = dict(zip([r.id for r in result.robots], paths, strict=True))
    for r in sc.navigated:
        line = by_id[r.id]
        assert mcolors.same_color(line.get_color(), colors[r.id])
        hue = colorsys.rgb_to_hsv(*mcolors.to_rgb(line.get_color()))[0]
        assert hues[team[r.id]][0] <= hue <= hues[team[r.id]][1], (r.id, hue)
    assert len({mcolors.to_hex(colors[r.id]) for r in sc.navigated}) == 6
    # goals tied to their robot: a star in its colour, labelled with its id
    stars = [ln for ln in ax.get_lines() if ln.get_marker() == "*"]
    assert len(stars) == 6
    assert {mcolors.to_hex(ln.get_color()) for ln in stars} == {
        mcolors.to_hex(colors[r.id]) for r in sc.navigated
    }
    texts = [t.get_text() for t in ax.texts]
    for r in sc.navigated:
        assert texts.count(r.id) == 2  # at its start and at its goal
    # heading ticks (one quiver per navigated robot) and axes in metres
    assert sum(isinstance(c, Quiver) for c in ax.collections) == 6
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    assert "planner pfoa, seed 0" in ax.get_title()
    begins = [e for e in result.events if e["type"] == "contact" and e["kind"] == "begin"]
    crosses = [ln for ln in ax.get_lines() if ln.get_marker() == "x" and len(ln.get_xdata())]
    assert len(begins) >= 2 and len(crosses) == len(begins)
    arrived = sum(1 for r in result.navigated if r.reached)
    assert f"{arrived}/6 arrived, {len(begins)} contacts" in ax.get_title()


def test_plot_match_marks_who_did_not_arrive(
    match: tuple[Any, RunResult], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    sc, result = match
    robots = tuple(
        dataclasses.replace(r, reached=False, time_s=None) if r.id == "b2" else r
        for r in result.robots
    )
    figs = _capture(monkeypatch)
    plots.plot_match(tmp_path / "m.png", sc, dataclasses.replace(result, robots=robots))
    (ax,) = figs[0].axes
    assert [t.get_text() for t in ax.texts].count("b2 did not arrive") == 1
    end = result.trajectory.state[-1, [r.id for r in result.robots].index("b2"), 0:2]  # type: ignore[union-attr]
    rings = [
        ln
        for ln in ax.get_lines()
        if ln.get_marker() == "o"
        and mcolors.same_color(ln.get_markeredgecolor(), "red")
        and len(ln.get_xdata()) == 1
    ]
    assert len(rings) == 1 and (rings[0].get_xdata()[0], rings[0].get_ydata()[0]) == tuple(end)


def test_plot_match_of_22_robots_has_one_panel_each(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, match: tuple[Any, RunResult]
) -> None:
    sc = load_scenario("soccer-22")
    result = _straight_run(sc, match[1])
    figs = _capture(monkeypatch)
    plots.plot_match(tmp_path / "m22.png", sc, result)
    axes = figs[0].axes
    assert len(axes) == 1 + 22
    titles = [a.get_title() for a in axes[1:]]
    assert sorted(t.split(":")[0] for t in titles) == sorted(r.id for r in sc.navigated)
    assert all("arrived" in t for t in titles)
    # the overview draws no time marks (they tangle); each small panel draws its robot's
    assert not any(isinstance(c, Quiver) for c in axes[0].collections)
    assert all(sum(isinstance(c, Quiver) for c in a.collections) == 1 for a in axes[1:])


def _straight_run(sc: Any, template: RunResult) -> RunResult:
    """A made-up run of ``sc``: every robot straight from its start to its goal in 20 s."""
    import numpy as np

    from sim.recorder import Trajectory

    t = np.linspace(0.0, 20.0, 201)
    n = len(sc.robots)
    state = np.zeros((t.size, n, 6))
    goals = np.zeros((n, 2))
    for i, r in enumerate(sc.robots):
        g = r.goal if r.goal is not None else r.start
        goals[i] = g[:2]
        for d in range(2):
            state[:, i, d] = np.linspace(r.start[d], g[d], t.size)
        state[:, i, 2] = np.arctan2(g[1] - r.start[1], g[0] - r.start[0])
    traj = Trajectory(
        robot_ids=tuple(r.id for r in sc.robots),
        tick=np.arange(t.size, dtype=np.int64),
        t_s=t,
        state=state,
        cv_self=np.full((t.size, n), np.nan),
        wheel_speeds_radps=np.full((t.size, n, 3), np.nan),
        goals=goals,
    )
    base = template.robots[0]
    robots = tuple(
        dataclasses.replace(
            base, id=r.id, team=r.team, navigated=r.navigated, reached=True, time_s=20.0
        )
        for r in sc.robots
    )
    return dataclasses.replace(
        template, scenario=sc.name, robots=robots, events=(), trajectory=traj
    )


def test_plot_match_needs_a_trajectory(match: tuple[Any, RunResult], tmp_path: Path) -> None:
    sc, result = match
    with pytest.raises(ValueError, match="trajectory"):
        plots.plot_match(tmp_path / "m.png", sc, dataclasses.replace(result, trajectory=None))


def test_animate_match_writes_one_frame_per_tenth_of_a_second_up_to_the_cap(
    match: tuple[Any, RunResult], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from matplotlib.patches import Circle
    from PIL import Image

    sc, result = match
    closed: list[Figure] = []
    real_close = plots.plt.close
    monkeypatch.setattr(plots.plt, "close", lambda fig: (closed.append(fig), real_close(fig)))
    out = plots.animate_match(tmp_path / "m.gif", sc, result, fps=10, max_frames=12)
    with Image.open(out) as im:
        assert im.n_frames == 12  # the run lasts > 1.1 s: capped
    (ax,) = closed[-1].axes
    discs = [p for p in ax.patches if isinstance(p, Circle) and p.get_radius() == sc.robot.radius_m]
    assert len(discs) == len(sc.robots)
    ids = [r.id for r in sc.robots]
    assert sorted(t.get_text() for t in ax.texts if t.get_text() in ids) == sorted(ids)
    # a heading line from each disc's centre to its rim, along the robot's yaw
    heads = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 2 and ln.get_color() == "k"]
    assert len(heads) == len(sc.robots)
    last = result.trajectory.state[-1]  # type: ignore[union-attr]
    for disc, (x, y) in zip(discs, last[:, 0:2], strict=True):  # the last frame is the last tick
        assert disc.center == pytest.approx((x, y))
    span = result.end_time_s - result.trajectory.t_s[0]  # type: ignore[union-attr]
    assert f"({span / 1.2:.1f}× real time)" in ax.get_title()


def test_animate_match_rejects_bad_rates(match: tuple[Any, RunResult], tmp_path: Path) -> None:
    sc, result = match
    with pytest.raises(ValueError, match="fps"):
        plots.animate_match(tmp_path / "m.gif", sc, result, fps=0)
