"""benchmarks/dyn_time.py: a run's time split into the line, the detour and the slowness."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import dyn_time as dt_  # benchmarks/ is not a package: on the path above

V = 0.6  # the top speed the split is against


def _tape(vx: float, vy: float, mover: tuple[float, float, float, float]) -> dt_.Tape:
    """b1 from (0, 0) at (vx, vy) for 20 ticks of 0.05 s (1 s); m1 at ``mover`` (x, y, vx, vy)
    throughout; b1's step records say the law wanted (vx, vy) at ``law`` speed, the layer
    passed it on unchanged, the look-ahead point straight at the goal (4, 0)."""
    tape = dt_.Tape(["b1", "m1"])
    for k in range(21):
        t = 0.05 * k
        tape.t.append(t)
        tape.state.append([(vx * t, vy * t, vx, vy), mover])
        speed = math.hypot(vx, vy)
        tape.steps.setdefault("b1", []).append(
            {
                "row": k,
                "law": speed,
                "law_v": (vx, vy),
                "att_v": (1.0, 0.0),
                "pre": speed,
                "out": speed,
                "out_v": (vx, vy),
                "goal_m": 4.0 - vx * t,
                "pose": (vx * t, vy * t),
                "target": (vx * t + 0.8, 0.0),
            }
        )
    return tape


def _split(tape: dt_.Tape) -> dict[str, float]:
    acc = dt_.account(tape, "b1", (4.0, 0.0), 1.0, V, {"b1"}, 0.5, 0.8)
    return acc["seconds"]


def test_the_line_at_top_speed_is_all_line() -> None:
    """0.6 m/s straight at the goal for 1 s: 1 s of line, nothing lost."""
    s = _split(_tape(V, 0.0, (3.0, 3.0, 0.0, 0.0)))
    assert s["line"] == pytest.approx(1.0)
    assert sum(v for k, v in s.items() if k.startswith(("slow", "detour"))) == pytest.approx(0.0)


def test_half_speed_loses_half_the_time_to_slowness() -> None:
    """0.3 m/s straight at the goal, the law wanting only that: 0.5 s of line, 0.5 s lost to
    the law (the goal 4 m away, beyond the final approach)."""
    s = _split(_tape(0.3, 0.0, (3.0, 3.0, 0.0, 0.0)))
    assert s["line"] == pytest.approx(0.5)
    assert s["slow_law"] == pytest.approx(0.5)
    assert s["detour_forces"] == pytest.approx(0.0, abs=1e-9)


def test_driving_at_60_degrees_off_the_goal_is_a_detour_of_the_forces() -> None:
    """0.6 m/s at 60° off the goal with the look-ahead point (and the attraction) at the goal:
    the goal distance shrinks by g = 4 − |(4 − 0.3, −0.52)| = 0.264 m (less than 0.6·cos 60°:
    the goal's bearing turns as the robot leaves the line), the rest of the second,
    (0.6 − g)/0.6 = 0.56 s, is the forces' detour; nothing slow."""
    c, s60 = math.cos(math.pi / 3), math.sin(math.pi / 3)
    s = _split(_tape(V * c, V * s60, (3.0, 3.0, 0.0, 0.0)))
    gained = 4.0 - math.hypot(4.0 - V * c, V * s60)
    assert s["line"] == pytest.approx(gained / V, abs=0.006)  # the split rounds to 0.01 s
    assert gained == pytest.approx(0.2637, abs=1e-4)
    # the look-ahead point 0.8 m ahead on y = 0 is a few degrees off the goal: ±0.03 s of it
    assert s["detour_forces"] == pytest.approx((V - gained) / V, abs=0.02)
    assert s["line"] + sum(v for k, v in s.items() if k.startswith("detour")) == pytest.approx(
        1.0, abs=0.02
    )
    assert s["slow_law"] == pytest.approx(0.0, abs=1e-9)


def test_a_mover_driving_at_the_robot_counts_as_chasing() -> None:
    """m1 0.3 m behind b1 (surface gap 0.3 − 0.4 < 0.5 m), driving at it at 0.4 m/s along +x,
    b1 fleeing at 0.6 m/s along +x (cos 1 with the mover's direction): chased, and ahead of it,
    the whole second; a mover beside it driving across (+y, away) is not chasing."""
    tape = _tape(V, 0.0, (-0.3, 0.0, 0.4, 0.0))
    # the mover's state is fixed in the tape: its velocity toward b1 is what counts
    acc = dt_.account(tape, "b1", (4.0, 0.0), 1.0, V, {"b1"}, 0.5, 0.8)
    assert acc["seconds"]["chased_s"] == pytest.approx(1.0)
    assert acc["seconds"]["chased_ahead_s"] == pytest.approx(1.0)
    assert "chasing mover" in acc["by_near"]
    closing, along = dt_.chaser(tape, 0, 0, 0.5, 0.1)
    assert closing == pytest.approx(0.4) and along == pytest.approx(1.0)
    away = _tape(V, 0.0, (0.0, 0.5, 0.0, 0.4))
    assert dt_.chaser(away, 0, 0, 0.5, 0.1)[0] == 0.0


def _rec(method: str, episode: int, tts: list[float]) -> dict[str, object]:
    robots = [
        {"id": f"b{i}", "reached": True, "t_over_tstar": v} for i, v in enumerate(tts, start=1)
    ]
    return {"k_movers": 10, "method": method, "episode": episode, "robots": robots}


def test_pairing_two_methods_finds_the_tail_by_hand() -> None:
    """Ten episodes of two robots (20 runs, rank bands of 10, 5, 3, 1, 1 runs): a equals b
    except episode 3's b2 (3.0 against 1.2): the means 1.29 and 1.2, the whole difference
    +0.09 = (3.0 − 1.2)/20 in the slowest band (95–100 %), that run first among the pairs, and
    nothing left without it."""
    recs = []
    for e in range(10):
        recs.append(_rec("a", e, [1.2, 3.0 if e == 3 else 1.2]))
        recs.append(_rec("b", e, [1.2, 1.2]))
    text = dt_.pair_methods(recs, 10, "a", "b", 1)
    assert "a 20 runs, mean 1.290; b 20 runs, mean 1.200" in text
    assert "95%–100%: +0.090" in text and "90%–95%: +0.000" in text
    assert "mean a − b +0.090; without the 1 largest +0.000; a slower in 1" in text
    assert "episode 3 b2: 3.000 against 1.200 (+1.800)" in text
