"""The reciprocal rule on its own: discs that know each other, without sensors or a planner.

:func:`simulate_discs` moves N discs toward their goals, each wanting v_max toward its goal
(less when the goal is nearer than one step) and flying the velocity that the reciprocal
velocity layer of :mod:`pfoa.orca` picks from the others' true positions and velocities.  This
is the layer in isolation — how the planner feeds it is the planner's business — and it is what
:func:`plot_reciprocal_rule` draws for the docs: a head-on pair and a four-way cross, exactly
symmetric, with the keep-right tie-break off (plain ORCA: the discs brake to a standstill facing
each other) and on (each passes the others on its right).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from pfoa.orca import OrcaParams, orca_velocity

__all__ = ["CROSS_4", "HEAD_ON", "plot_reciprocal_rule", "simulate_discs"]

FloatArray = npt.NDArray[np.float64]
Layout = tuple[tuple[tuple[float, float], ...], tuple[tuple[float, float], ...]]

HEAD_ON: Layout = (((-2.0, 0.0), (2.0, 0.0)), ((2.0, 0.0), (-2.0, 0.0)))
CROSS_4: Layout = (
    ((-2.0, 0.0), (0.0, -2.0), (2.0, 0.0), (0.0, 2.0)),
    ((2.0, 0.0), (0.0, 2.0), (-2.0, 0.0), (0.0, -2.0)),
)


def simulate_discs(
    starts: Sequence[tuple[float, float]],
    goals: Sequence[tuple[float, float]],
    params: OrcaParams,
    *,
    radius_m: float = 0.2,
    speed_mps: float = 0.6,
    dt_s: float = 0.05,
    duration_s: float = 20.0,
    goal_tolerance_m: float = 0.05,
) -> FloatArray:
    """Positions (ticks + 1, N, 2); a disc within ``goal_tolerance_m`` of its goal stops there
    (and is still a peer to the others, standing still).  Each disc keeps its committed sides
    (:func:`pfoa.orca.encounter_side`) from step to step, as the planner's peer stage does."""
    pos = np.asarray(starts, dtype=np.float64).copy()
    goal = np.asarray(goals, dtype=np.float64)
    n = len(pos)
    vel = np.zeros((n, 2))
    sides: list[list[int]] = [[0] * (n - 1) for _ in range(n)]
    out = [pos.copy()]
    for _ in range(round(duration_s / dt_s)):
        new_vel = np.zeros((n, 2))
        for i in range(n):
            to_goal = goal[i] - pos[i]
            dist = float(np.hypot(*to_goal))
            if dist <= goal_tolerance_m:
                continue
            pref = to_goal / dist * min(speed_mps, dist / dt_s)
            others = [
                (float(pos[j, 0]), float(pos[j, 1]), float(vel[j, 0]), float(vel[j, 1]), radius_m)
                for j in range(n)
                if j != i
            ]
            vx, vy, _, got = orca_velocity(
                float(pos[i, 0]), float(pos[i, 1]), float(vel[i, 0]), float(vel[i, 1]),
                radius_m, float(pref[0]), float(pref[1]), others, params, speed_mps, dt_s,
                sides[i], goal_dist_m=dist,
            )  # fmt: skip
            sides[i] = list(got)
            new_vel[i] = (vx, vy)
        vel = new_vel
        pos = pos + vel * dt_s
        out.append(pos.copy())
    return np.asarray(out)


def min_gap_m(traj: FloatArray, radius_m: float = 0.2) -> float:
    """Smallest surface-to-surface distance between any two discs over a trajectory."""
    n = traj.shape[1]
    best = math.inf
    for i in range(n):
        for j in range(i + 1, n):
            d = np.hypot(*(traj[:, i] - traj[:, j]).T)
            best = min(best, float(d.min()) - 2.0 * radius_m)
    return best


def plot_reciprocal_rule(path: str | Path, params: OrcaParams | None = None) -> Path:
    """A 2 × 2 figure: head-on pair and four-way cross, keep right off (top: plain ORCA) and
    on."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    on = params or OrcaParams()
    off = dataclasses.replace(on, keep_right=False)
    fig, axes = plt.subplots(2, 2, figsize=(8.0, 8.0))
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    for col, (name, (starts, goals)) in enumerate(
        (("head-on pair", HEAD_ON), ("four-way cross", CROSS_4))
    ):
        for row, (label, p) in enumerate((("plain ORCA", off), ("with keep right", on))):
            ax = axes[row][col]
            traj = simulate_discs(starts, goals, p)
            for i in range(traj.shape[1]):
                c = colours[i % len(colours)]
                ax.plot(traj[:, i, 0], traj[:, i, 1], color=c, lw=1.5)
                ax.add_patch(Circle(tuple(traj[-1, i]), 0.2, color=c, alpha=0.35))
                ax.plot(*goals[i], marker="x", color=c, ms=8)
                ax.annotate(
                    "", xy=tuple(traj[12, i]), xytext=tuple(traj[0, i]),
                    arrowprops={"arrowstyle": "->", "color": c},
                )  # fmt: skip
            gap = min_gap_m(traj)
            arrived = np.hypot(*(traj[-1] - np.asarray(goals)).T) <= 0.06
            ax.set_title(
                f"{name}: {label}\n{int(arrived.sum())}/{len(goals)} arrive, min gap {gap:.2f} m",
                fontsize=9,
            )
            ax.set_aspect("equal")
            ax.set_xlim(-2.6, 2.6)
            ax.set_ylim(-2.6, 2.6)
            ax.grid(alpha=0.3)
    fig.suptitle("Reciprocal velocities: both keep right (discs ≤ 0.6 m/s, 20 s, shaded: final)")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out
