"""The console's state: folding samples into what the page draws (no Zenoh, no browser)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

import schemas
from services.recording import RecordedMessage
from services.viewer.server import _dumps
from services.viewer.sources import FileSource, load_run
from services.viewer.state import FieldState, StateParams

F = "soccer/f"


def _truth(t: float, *robots: tuple[str, float, float, float]) -> bytes:
    return schemas.encode(
        "truth",
        {
            "tick": round(t / 0.05),
            "time_s": t,
            "robots": [
                {
                    "id": i,
                    "x_m": x,
                    "y_m": y,
                    "yaw_rad": yaw,
                    "vx_mps": 0.0,
                    "vy_mps": 0.0,
                    "omega_radps": 0.0,
                }
                for i, x, y, yaw in robots
            ],
        },
    )


def _clock(t: float) -> bytes:
    return schemas.encode(
        "clock", {"tick": round(t / 0.05), "time_s": t, "dt_s": 0.05, "mode": "lockstep"}
    )


def test_trails_keep_one_point_per_step_and_drop_the_old() -> None:
    st = FieldState("f", StateParams(trail_s=1.0, trail_step_s=0.2))
    for k in range(31):  # 0 .. 1.5 s, one truth per 0.05 s, absorbed each time
        t = 0.05 * k
        st.feed(f"{F}/truth", _truth(t, ("b1", t, 0.0, 0.0)), wall_s=t)
        st.absorb()
    trail = st.robots["b1"].trail
    times = [round(p[2], 2) for p in trail]
    assert times == [0.6, 0.8, 1.0, 1.2, 1.4]  # ≥ 0.2 s apart, none older than 1.5 − 1.0 s
    assert [round(p[0], 2) for p in trail] == times  # x = t in this run


def test_only_the_latest_high_rate_sample_is_decoded_but_every_event_is() -> None:
    st = FieldState("f")
    for k in range(5):
        st.feed(f"{F}/truth", _truth(0.05 * k, ("b1", float(k), 0.0, 0.0)), wall_s=0.0)
    ev = {"match_id": "m", "tick": 1, "time_s": 0.05, "robots": ["b1"], "details": {}}
    for k in ("a", "b"):
        st.feed(f"{F}/referee/events", schemas.encode("referee_event", {**ev, "id": k,
                "kind": "arrival"}), wall_s=0.0)  # fmt: skip
    snap = st.snapshot()
    (r,) = snap["robots"]
    assert r["x_m"] == 4.0  # the newest truth
    assert [e["id"] for e in snap["events"]] == ["a", "b"]
    st.feed(f"{F}/truth", b"\x00garbage", wall_s=0.0)
    assert st.snapshot()["dropped"] == 1


def test_rtf_is_sim_seconds_per_wall_second() -> None:
    st = FieldState("f")
    for k in range(5):  # 0.2 s of sim time per 0.1 s of wall time
        st.feed(f"{F}/clock", _clock(0.2 * k), wall_s=10.0 + 0.1 * k)
        st.absorb()
    assert st.rtf == pytest.approx(2.0)
    st.feed(f"{F}/clock", _clock(0.0), wall_s=11.0)  # a new match: the clock starts again
    st.absorb()
    assert st.rtf is None


def test_ir_infinity_travels_as_null_and_contacts_flash_between_the_pair() -> None:
    st = FieldState("f", StateParams(flash_s=1.0))
    st.feed(f"{F}/clock", _clock(2.0), wall_s=0.0)
    st.feed(f"{F}/truth", _truth(2.0, ("a", 0.0, 0.0, 0.0), ("b", 1.0, 2.0, 0.0)), wall_s=0.0)
    ranges = [math.inf] * 9
    ranges[3] = 0.5
    st.feed(f"{F}/robot/a/ir", schemas.encode("ir", {"tick": 40, "time_s": 2.0,
            "ranges_m": ranges}), wall_s=0.0)  # fmt: skip
    st.absorb()
    contact = {"seq": 0, "kind": "begin", "a": "a", "b": "b", "tick": 40, "time_s": 2.0,
               "rel_speed_mps": 0.3, "impulse_ns": 0.0, "va_mps": [0.0, 0.0],
               "vb_mps": [0.0, 0.0]}  # fmt: skip
    st.feed(f"{F}/contacts", schemas.encode("contacts", {"tick": 40, "time_s": 2.0,
            "events": [contact]}), wall_s=0.0)  # fmt: skip
    snap = st.snapshot()
    a = next(r for r in snap["robots"] if r["id"] == "a")
    assert a["ir_m"] == [None, None, None, 0.5, None, None, None, None, None]
    (flash,) = snap["contacts"]
    assert (flash["x_m"], flash["y_m"]) == (0.5, 1.0)  # midway between the two robots
    json.loads(_dumps(snap))  # strict JSON: no Infinity, no NaN
    st.feed(f"{F}/clock", _clock(3.5), wall_s=0.0)
    assert st.snapshot()["contacts"] == []  # 1.5 s later: gone


def test_a_real_robot_is_placed_by_its_pose_when_no_sim_truth_comes() -> None:
    st = FieldState("f", StateParams(truth_stale_s=1.0))
    pose = {"tick": 1, "time_s": 0.05, "x_m": 3.0, "y_m": 1.0, "yaw_rad": 0.5, "vx_mps": 0.0,
            "vy_mps": 0.0, "cov": [0.0] * 9}  # fmt: skip
    st.feed(f"{F}/robot/r1/pose", schemas.encode("pose", pose), wall_s=5.0)
    (r,) = st.snapshot()["robots"]
    assert (r["id"], r["x_m"], r["y_m"], r["yaw_rad"]) == ("r1", 3.0, 1.0, 0.5)
    # with fresh truth the pose (a filter's estimate) does not move the robot
    st.feed(f"{F}/truth", _truth(0.1, ("r1", 0.0, 0.0, 0.0)), wall_s=6.0)
    st.absorb()
    st.feed(f"{F}/robot/r1/pose", schemas.encode("pose", {**pose, "x_m": 9.0}), wall_s=6.5)
    (r,) = st.snapshot()["robots"]
    assert r["x_m"] == 0.0


def _recording() -> list[RecordedMessage]:
    """A lockstep match recorded at 4× real time: 0.2 s of sim per 0.05 s of wall."""
    out = []
    for k in range(21):
        t, wall_ns = 0.2 * k, 1_000_000_000 + 50_000_000 * k
        out.append(RecordedMessage(f"{F}/clock", _clock(t), wall_ns, wall_ns))
        out.append(RecordedMessage(f"{F}/truth", _truth(t, ("b1", t, 0.0, 0.0)), wall_ns, wall_ns))
    return out


def test_a_recording_plays_on_the_match_clock_with_pause_and_seek() -> None:
    st = FieldState("f")
    src = FileSource(_recording(), st, "rec")
    assert src.duration_s == pytest.approx(4.0)  # sim seconds, not the 1 s it took to record
    src.seek(2.0)
    snap = st.snapshot()
    assert snap["clock"]["time_s"] == pytest.approx(2.0)
    assert snap["robots"][0]["x_m"] == pytest.approx(2.0)
    assert snap["rtf"] == pytest.approx(4.0)  # the recorded match's pace
    src.control({"type": "pause"})
    src.advance(1.0)
    assert src.position_s == pytest.approx(2.0)
    src.control({"type": "play"})
    src.control({"type": "speed", "x": 2.0})
    src.advance(0.5)
    assert src.position_s == pytest.approx(3.0)
    assert st.snapshot()["clock"]["time_s"] == pytest.approx(3.0)
    src.advance(10.0)
    assert src.position_s == pytest.approx(4.0) and not src.playing  # stops at the end
    src.control({"type": "seek", "t_s": 0.4})
    assert st.snapshot()["robots"][0]["x_m"] == pytest.approx(0.4)  # back in time
    assert src.put_goal("b1", 1.0, 1.0)["ok"] is False


def test_a_run_folder_without_a_recording_plays_its_trajectory(tmp_path: Path) -> None:
    from sim.runner import run_inproc, write_results
    from sim.scenarios import load_scenario

    sc = load_scenario("soccer-2")
    result = run_inproc(sc, seed=0)
    write_results(result, tmp_path)
    messages, name = load_run(tmp_path)
    assert name == str(tmp_path)
    st = FieldState("field0")
    src = FileSource(messages, st, name)
    assert src.duration_s == pytest.approx(result.end_time_s - result.trajectory.t_s[0])  # type: ignore[union-attr]
    src.seek(src.duration_s)
    snap: dict[str, Any] = st.snapshot()
    assert sorted(r["id"] for r in snap["robots"]) == ["b1", "y1"]
    assert st.scenario is not None and st.scenario["name"] == "soccer-2"
    last = result.trajectory.state[-1]  # type: ignore[union-attr]
    b1 = next(r for r in snap["robots"] if r["id"] == "b1")
    assert (b1["x_m"], b1["y_m"]) == pytest.approx(tuple(last[0, 0:2]))
