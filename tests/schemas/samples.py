"""One valid message per kind (without "v"), shared by the schema tests and the benchmark."""

from __future__ import annotations

import math
from typing import Any

INF = math.inf

CONTACT = {
    "seq": 4,
    "kind": "begin",
    "a": "b1",
    "b": "obstacle:2",
    "tick": 10,
    "time_s": 0.5,
    "rel_speed_mps": 0.8,
    "impulse_ns": 0.02,
    "va_mps": [0.5, -0.1],
    "vb_mps": [0.0, 0.0],
}
ROBOT_TRUTH = {
    "id": "y3",
    "x_m": 1.0,
    "y_m": -2.5,
    "yaw_rad": 0.3,
    "vx_mps": 0.1,
    "vy_mps": 0.0,
    "omega_radps": -0.2,
}
REFEREE_EVENT = {
    "id": "arrival-0123456789abcdef01234567",
    "match_id": "m1",
    "tick": 120,
    "time_s": 6.0,
    "kind": "arrival",
    "robots": ["b1"],
    "details": {"source": "arrival:b1", "travel_time_s": 6.0},
}

GOOD: dict[str, dict[str, Any]] = {
    "clock": {"tick": 0, "time_s": 0.0, "dt_s": 0.05, "mode": "lockstep"},
    "ir": {"tick": 7, "time_s": 0.35, "ranges_m": [0.1, 0.5, INF, 2.0, 1.2, INF, 0.3, 0.9, 1.999]},
    "gps": {"tick": 7, "time_s": 0.35, "x_m": 1.5, "y_m": -0.2, "sigma_m": 0.05},
    "imu": {"tick": 7, "time_s": 0.35, "yaw_rad": -3.1, "yaw_rate_radps": 0.4},
    "pose": {
        "tick": 7,
        "time_s": 0.35,
        "x_m": 1.5,
        "y_m": -0.2,
        "yaw_rad": 0.1,
        "vx_mps": 0.2,
        "vy_mps": 0.0,
        "cov": [0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.001],
    },
    "goal": {"x_m": 9.5, "y_m": 9.8},
    "wheels": {"tick": 7, "time_s": 0.35, "wheel_speeds_radps": [1.0, -2.0, 0.5], "cv_self": 0.4},
    "nav_status": {
        "tick": 7,
        "time_s": 0.35,
        "robot": "b1",
        "planner": "pfoa",
        "cv_self": 0.2,
        "cv_risk": None,
        "heading_error_rad": 0.05,
        "f_att": 1.0,
        "f_rep": 0.3,
        "f_total": 0.8,
        "mode": "valley",
        "sector": 12,
        "reached": False,
        "dropped": {"ir: ranges_m[3]: range": 2},
    },
    "nav_debug": {
        "tick": 7,
        "time_s": 0.35,
        "robot": "b1",
        "planner": "pfoa",
        "mode": "valley",
        "pose": [1.0, 2.0, 0.5],
        "goal": [9.0, 9.0],
        "grid": {
            "cell_size_m": 0.1,
            "window_cells": 2,
            "origin_m": [-2.2, -1.2],
            "cv_max": 10.0,
            "cv_u8": "AAD/gA==",
        },
        "histogram": {"sector_width_deg": 90.0, "values": [0.0, 1.5, 0.3, 0.0], "chosen": 3},
        "route": [[1.0, 2.0], [9.0, 9.0]],
    },
    "truth": {"tick": 7, "time_s": 0.35, "robots": [ROBOT_TRUTH, {**ROBOT_TRUTH, "id": "b1"}]},
    "contacts": {"tick": 10, "time_s": 0.5, "events": [CONTACT]},
    "referee_event": REFEREE_EVENT,
    "scenario": {
        "name": "paper-arena-1",
        "match_id": "m1",
        "seed": 3,
        "timing": "lockstep",
        "control_dt_s": 0.05,
        "duration_s": 30.0,
        "field": {"width_m": 10.0, "height_m": 10.0},
        "robots": [{"id": "b1", "start": [0.0, 0.0], "goal": [9.5, 9.8], "navigated": True}],
        "static_map": {"segments": [[0.0, 0.0, 1.0, 1.0]], "circles": [[2.0, 2.0, 0.5]]},
        "anything_else": {"is": ["allowed", 1]},
    },
    "robot_state": {"robot": "b1", "source": "nav", "goal": [1.0, 2.0], "steps": 12},
    "referee_score": {
        "match_id": "m1",
        "tick": 120,
        "time_s": 6.0,
        "finished": False,
        "events": 1,
        "teams": {"blue": 10.0, "yellow": 0},
        "robots": {"b1": {"points": 10.0}},
    },
    "contacts_log": {"events": [CONTACT], "more": False},
    "truth_log": {
        "frames": [{"tick": 7, "time_s": 0.35, "robots": [ROBOT_TRUTH]}],
        "truncated": True,
    },
    "events_log": {"events": [REFEREE_EVENT], "since": 0},
}
