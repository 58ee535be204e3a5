"""Round trips and rejections of every message kind, through the public codec API."""

from __future__ import annotations

import copy
import math
import re
from typing import Any

import msgpack
import numpy as np
import pytest

import schemas
from schemas import SchemaError

from .samples import GOOD

NAN = math.nan
INF = math.inf
DELETE = object()


def _set(msg: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """Copy of ``msg`` with ``path`` ("a.b[2].c") set to ``value`` (or deleted)."""
    out = copy.deepcopy(msg)
    parts = [p for p in re.split(r"\.|(\[\d+\])", path) if p]
    node: Any = out
    for p in parts[:-1]:
        node = node[int(p[1:-1])] if p.startswith("[") else node[p]
    last = parts[-1]
    key: Any = int(last[1:-1]) if last.startswith("[") else last
    if value is DELETE:
        del node[key]
    else:
        node[key] = value
    return out


# ----------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("kind", schemas.KINDS)
def test_round_trip(kind: str) -> None:
    msg = GOOD[kind]
    payload = schemas.encode(kind, msg)
    assert isinstance(payload, bytes)
    out = schemas.decode(kind, payload)
    assert out == {"v": 1, **msg}
    # the payload is a plain msgpack map with the version
    raw = msgpack.unpackb(payload)
    assert raw["v"] == 1


def test_every_kind_has_a_sample() -> None:
    assert set(GOOD) == set(schemas.KINDS)


def test_ir_inf_survives_and_floats_are_float64() -> None:
    out = schemas.decode("ir", schemas.encode("ir", GOOD["ir"]))
    assert out["ranges_m"][2] == INF
    assert out["ranges_m"][8] == 1.999  # exact: float64 on the wire


def test_encode_accepts_numpy_and_tuples() -> None:
    msg = {
        "tick": np.int64(3),
        "time_s": np.float32(0.25),
        "ranges_m": np.array([0.1] * 8 + [np.inf]),
    }
    out = schemas.decode("ir", schemas.encode("ir", msg))
    assert out["tick"] == 3
    assert out["time_s"] == 0.25
    assert out["ranges_m"][-1] == INF
    w = schemas.decode(
        "wheels", schemas.encode("wheels", {**GOOD["wheels"], "wheel_speeds_radps": (1, 2, 3)})
    )
    assert w["wheel_speeds_radps"] == [1, 2, 3]


def test_encode_rejects_numpy_nan_and_2d() -> None:
    with pytest.raises(SchemaError) as ei:
        schemas.encode("ir", {**GOOD["ir"], "ranges_m": np.array([0.1] * 8 + [np.nan])})
    assert ei.value.field == "ranges_m[8]"
    with pytest.raises(SchemaError) as ei:
        schemas.encode("ir", {**GOOD["ir"], "ranges_m": np.zeros((3, 3))})
    assert ei.value.field == "ranges_m"


def test_optional_fields() -> None:
    g = schemas.decode("goal", schemas.encode("goal", {"x_m": 1, "y_m": 2, "yaw_rad": None}))
    assert g["yaw_rad"] is None
    g = schemas.decode("goal", schemas.encode("goal", {"x_m": 1, "y_m": 2, "yaw_rad": 1.5}))
    assert g["yaw_rad"] == 1.5


def test_version_is_added_and_checked() -> None:
    assert msgpack.unpackb(schemas.encode("goal", {"x_m": 1.0, "y_m": 2.0})) == {
        "v": 1,
        "x_m": 1.0,
        "y_m": 2.0,
    }
    schemas.encode("goal", {"v": 1, "x_m": 1.0, "y_m": 2.0})  # explicit v=1 is fine
    for bad_v in (2, 0, "1", True, 1.0):
        with pytest.raises(SchemaError) as ei:
            schemas.encode("goal", {"v": bad_v, "x_m": 1.0, "y_m": 2.0})
        assert (ei.value.field, ei.value.code) == ("v", "version")
        payload = msgpack.packb({"v": bad_v, "x_m": 1.0, "y_m": 2.0})
        with pytest.raises(SchemaError) as ei:
            schemas.decode("goal", payload)
        assert (ei.value.field, ei.value.code) == ("v", "version")
    with pytest.raises(SchemaError) as ei:
        schemas.decode("goal", msgpack.packb({"x_m": 1.0, "y_m": 2.0}))
    assert (ei.value.field, ei.value.code) == ("v", "missing")


def test_aliases() -> None:
    assert schemas.KIND_ALIASES["state"] == "robot_state"
    for alias, kind in schemas.KIND_ALIASES.items():
        assert schemas.decode(alias, schemas.encode(kind, GOOD[kind])) == {"v": 1, **GOOD[kind]}


def test_schema_error_shape() -> None:
    with pytest.raises(SchemaError) as ei:
        schemas.encode("ir", _set(GOOD["ir"], "ranges_m[3]", -0.5))
    e = ei.value
    assert isinstance(e, ValueError)
    assert e.field == "ranges_m[3]"
    assert e.code == "range"
    assert e.reason == "must be ≥ 0"  # stable: no value in the reason
    assert "ranges_m[3]" in str(e)
    assert "-0.5" in str(e)


# ----------------------------------------------------------------------------- rejections

GENERIC = [
    # (kind, path, value, field, code)
    ("ir", "ranges_m", [0.5] * 8, "ranges_m", "length"),
    ("ir", "ranges_m", [0.5] * 10, "ranges_m", "length"),
    ("ir", "ranges_m[3]", NAN, "ranges_m[3]", "non_finite"),
    ("ir", "ranges_m[4]", -INF, "ranges_m[4]", "range"),
    ("ir", "ranges_m[0]", -0.01, "ranges_m[0]", "range"),
    ("ir", "ranges_m[1]", "1.0", "ranges_m[1]", "type"),
    ("ir", "ranges_m[2]", True, "ranges_m[2]", "type"),
    ("ir", "ranges_m", {"0": 1.0}, "ranges_m", "type"),
    ("ir", "tick", -1, "tick", "range"),
    ("ir", "tick", 1.0, "tick", "type"),
    ("ir", "tick", True, "tick", "type"),
    ("ir", "time_s", DELETE, "time_s", "missing"),
    ("ir", "time_s", INF, "time_s", "non_finite"),
    ("ir", "extra", 1, "extra", "unknown_field"),
    ("clock", "dt_s", 0.0, "dt_s", "range"),
    ("clock", "mode", "fast", "mode", "enum"),
    ("clock", "mode", 1, "mode", "enum"),
    ("clock", "tick", None, "tick", "type"),
    ("gps", "sigma_m", 0.0, "sigma_m", "range"),
    ("gps", "x_m", INF, "x_m", "non_finite"),
    ("gps", "y_m", NAN, "y_m", "non_finite"),
    ("gps", "x_m", 1e9, "x_m", "range"),
    ("imu", "yaw_rad", NAN, "yaw_rad", "non_finite"),
    ("imu", "yaw_rate_radps", False, "yaw_rate_radps", "type"),
    ("imu", "yaw_rate_radps", DELETE, "yaw_rate_radps", "missing"),
    ("pose", "cov", [0.0] * 8, "cov", "length"),
    ("pose", "cov[8]", INF, "cov[8]", "non_finite"),
    ("pose", "vx_mps", "fast", "vx_mps", "type"),
    ("pose", "yaw_rad", DELETE, "yaw_rad", "missing"),
    ("goal", "x_m", NAN, "x_m", "non_finite"),
    ("goal", "y_m", DELETE, "y_m", "missing"),
    ("goal", "yaw_rad", "north", "yaw_rad", "type"),
    ("goal", "yaw_rad", INF, "yaw_rad", "non_finite"),
    ("goal", "x", 1.0, "x", "unknown_field"),
    ("wheels", "wheel_speeds_radps", [1.0, 2.0], "wheel_speeds_radps", "length"),
    ("wheels", "wheel_speeds_radps[2]", NAN, "wheel_speeds_radps[2]", "non_finite"),
    ("wheels", "wheel_speeds_radps[0]", 1e6, "wheel_speeds_radps[0]", "range"),
    ("wheels", "wheel_speeds_radps", 1.0, "wheel_speeds_radps", "type"),
    ("wheels", "cv_self", NAN, "cv_self", "non_finite"),
    ("wheels", "cv_self", "high", "cv_self", "type"),
    ("nav_status", "cv_self", NAN, "cv_self", "non_finite"),
    ("nav_status", "reached", 0, "reached", "type"),
    ("nav_status", "sector", 1.5, "sector", "type"),
    ("nav_status", "sector", -1, "sector", "range"),
    ("nav_status", "robot", "B1", "robot", "pattern"),
    ("nav_status", "dropped", {"x": -1}, "dropped.x", "range"),
    ("nav_status", "dropped", {"x": 1.5}, "dropped.x", "type"),
    ("nav_status", "f_rep", -0.1, "f_rep", "range"),
    ("nav_status", "planner", DELETE, "planner", "missing"),
    ("nav_debug", "pose", [1.0, 2.0], "pose", "length"),
    ("nav_debug", "grid.cv_u8", "AA==*", "grid.cv_u8", "pattern"),
    ("nav_debug", "grid.origin_m[1]", NAN, "grid.origin_m[1]", "non_finite"),
    ("nav_debug", "grid.cell_size_m", 0.0, "grid.cell_size_m", "range"),
    ("nav_debug", "histogram.values[1]", -1.0, "histogram.values[1]", "range"),
    ("nav_debug", "histogram.chosen", 1.5, "histogram.chosen", "type"),
    ("nav_debug", "route[0]", [1.0], "route[0]", "length"),
    ("nav_debug", "mode", DELETE, "mode", "missing"),
    ("truth", "robots[1].x_m", NAN, "robots[1].x_m", "non_finite"),
    ("truth", "robots[0].id", "", "robots[0].id", "length"),
    ("truth", "robots[0].id", "a/b", "robots[0].id", "pattern"),
    ("truth", "robots[0].omega_radps", DELETE, "robots[0].omega_radps", "missing"),
    ("truth", "robots[0].z_m", 0.0, "robots[0].z_m", "unknown_field"),
    ("truth", "robots", {"b1": {}}, "robots", "type"),
    ("contacts", "events[0].kind", "middle", "events[0].kind", "enum"),
    ("contacts", "events[0].rel_speed_mps", -1.0, "events[0].rel_speed_mps", "range"),
    ("contacts", "events[0].va_mps", [1.0], "events[0].va_mps", "length"),
    ("contacts", "events[0].vb_mps[1]", INF, "events[0].vb_mps[1]", "non_finite"),
    ("contacts", "events[0].b", "obstacle:x", "events[0].b", "pattern"),
    ("contacts", "events[0].seq", DELETE, "events[0].seq", "missing"),
    ("referee_event", "kind", "goal", "kind", "enum"),
    ("referee_event", "robots[0]", 7, "robots[0]", "type"),
    ("referee_event", "details", [], "details", "type"),
    ("referee_event", "id", DELETE, "id", "missing"),
    ("referee_event", "time_s", -1.0, "time_s", "range"),
    ("scenario", "name", DELETE, "name", "missing"),
    ("scenario", "control_dt_s", 0, "control_dt_s", "range"),
    ("scenario", "robots[0].id", "B 1", "robots[0].id", "pattern"),
    ("scenario", "robots[0].goal", [1.0], "robots[0].goal", "length"),
    (
        "scenario",
        "static_map",
        {"segments": [[0, 0, 1, NAN]]},
        "static_map.segments[0][3]",
        "non_finite",
    ),
    ("scenario", "timing", "slow", "timing", "enum"),
    ("robot_state", "source", DELETE, "source", "missing"),
    ("robot_state", "goal", "home", "goal", "type"),
    ("robot_state", "dropped", {"r": "many"}, "dropped.r", "type"),
    ("referee_score", "match_id", DELETE, "match_id", "missing"),
    ("referee_score", "teams", {"blue": "ten"}, "teams.blue", "type"),
    ("referee_score", "teams", {"blue": NAN}, "teams.blue", "non_finite"),
    ("referee_score", "finished", "no", "finished", "type"),
    ("contacts_log", "events[0].seq", -3, "events[0].seq", "range"),
    ("contacts_log", "more", 1, "more", "type"),
    ("contacts_log", "events", DELETE, "events", "missing"),
    ("truth_log", "frames[0].robots[0].vy_mps", NAN, "frames[0].robots[0].vy_mps", "non_finite"),
    ("truth_log", "frames[0].tick", DELETE, "frames[0].tick", "missing"),
    ("events_log", "events[0].kind", "x", "events[0].kind", "enum"),
]


def test_every_kind_has_rejection_cases() -> None:
    assert {c[0] for c in GENERIC} == set(schemas.KINDS)


@pytest.mark.parametrize(
    ("kind", "path", "value", "field", "code"),
    GENERIC,
    ids=[f"{c[0]}:{c[1]}:{c[4]}" for c in GENERIC],
)
def test_rejected(kind: str, path: str, value: Any, field: str, code: str) -> None:
    bad = _set(GOOD[kind], path, value)
    with pytest.raises(SchemaError) as ei:
        schemas.encode(kind, bad)
    assert (ei.value.field, ei.value.code) == (field, code), str(ei.value)
    # the same message arriving on the wire is rejected the same way
    payload = msgpack.packb({"v": 1, **bad})
    with pytest.raises(SchemaError) as ei:
        schemas.decode(kind, payload)
    assert (ei.value.field, ei.value.code) == (field, code), str(ei.value)


def test_inf_allowed_only_where_stated() -> None:
    for kind, msg in GOOD.items():
        if kind == "ir":
            continue
        for name, value in msg.items():
            if isinstance(value, float):
                with pytest.raises(SchemaError) as ei:
                    schemas.encode(kind, {**msg, name: INF})
                assert ei.value.field == name


def test_reply_kinds_allow_unknown_fields_publish_kinds_do_not() -> None:
    for kind in (
        "scenario",
        "robot_state",
        "referee_score",
        "contacts_log",
        "truth_log",
        "events_log",
    ):
        schemas.encode(kind, {**GOOD[kind], "zz_extra": {"a": [1, 2]}})
    for kind in (
        "clock",
        "ir",
        "gps",
        "imu",
        "pose",
        "goal",
        "wheels",
        "nav_status",
        "truth",
        "contacts",
        "referee_event",
    ):
        with pytest.raises(SchemaError) as ei:
            schemas.encode(kind, {**GOOD[kind], "zz_extra": 1})
        assert (ei.value.field, ei.value.code) == ("zz_extra", "unknown_field")


# ----------------------------------------------------------------------------- payload level


def test_oversized_rejected_before_unpacking() -> None:
    limit = schemas.max_payload_bytes("ir")
    # valid msgpack prefix but huge: must fail on size, not on parsing
    payload = schemas.encode("ir", GOOD["ir"]) + b"\x00" * limit
    with pytest.raises(SchemaError) as ei:
        schemas.decode("ir", payload)
    assert ei.value.code == "too_large"
    assert ei.value.field == ""


def test_oversized_on_encode() -> None:
    big = {**GOOD["nav_status"], "extra": {"blob": "x" * 300_000}}
    with pytest.raises(SchemaError) as ei:
        schemas.encode("nav_status", big)
    assert ei.value.code == "too_large"


@pytest.mark.parametrize(
    "payload",
    [
        b"",
        b"\xc1",  # never-used byte
        b"\x92\x01\x02",  # an array, not a map
        b"\xa3abc",  # a string
        b"\x81\x01\x02",  # int map key
        b"\xdf\xff\xff\xff\xff",  # map header claiming 4 G entries
        b"\x91" * 5000 + b"\x80",  # deep nesting
    ],
)
def test_garbage_is_schema_error(payload: bytes) -> None:
    with pytest.raises(SchemaError) as ei:
        schemas.decode("ir", payload)
    assert ei.value.field == ""


def test_trailing_bytes_rejected() -> None:
    with pytest.raises(SchemaError) as ei:
        schemas.decode("goal", schemas.encode("goal", GOOD["goal"]) + b"\x00")
    assert ei.value.code == "malformed"


def test_payload_types() -> None:
    p = schemas.encode("goal", GOOD["goal"])
    assert schemas.decode("goal", bytearray(p))["x_m"] == 9.5
    assert schemas.decode("goal", memoryview(p))["x_m"] == 9.5
    with pytest.raises(SchemaError):
        schemas.decode("goal", "not bytes")  # type: ignore[arg-type]
    with pytest.raises(SchemaError):
        schemas.decode("goal", None)  # type: ignore[arg-type]


def test_bytes_and_ext_values_rejected() -> None:
    payload = msgpack.packb({"v": 1, "x_m": b"\x00" * 8, "y_m": 1.0})
    with pytest.raises(SchemaError) as ei:
        schemas.decode("goal", payload)
    assert (ei.value.field, ei.value.code) == ("x_m", "type")
    payload = msgpack.packb({"v": 1, "x_m": msgpack.ExtType(5, b"xx"), "y_m": 1.0})
    with pytest.raises(SchemaError) as ei:
        schemas.decode("goal", payload)
    assert ei.value.field == "x_m"
    payload = msgpack.packb({"v": 1, b"x_m": 1.0, "y_m": 1.0}, use_bin_type=True)
    with pytest.raises(SchemaError):
        schemas.decode("goal", payload)


def test_unknown_kind() -> None:
    with pytest.raises(SchemaError) as ei:
        schemas.encode("nope", {})
    assert ei.value.code == "unknown_kind"
    with pytest.raises(SchemaError):
        schemas.decode("nope", b"\x80")


def test_non_mapping_message() -> None:
    with pytest.raises(SchemaError):
        schemas.encode("goal", [1, 2])  # type: ignore[arg-type]


def test_encoding_constant() -> None:
    assert schemas.ENCODING == "application/msgpack"
    assert schemas.MSGPACK_ENCODING == schemas.ENCODING


def test_schema_error_pickles() -> None:
    import pickle

    e = SchemaError("a[1]", "must be a number", "type", "x")
    e2 = pickle.loads(pickle.dumps(e))
    assert (e2.field, e2.reason, e2.code) == ("a[1]", "must be a number", "type")


# ----------------------------------------------------------------------------- drop reasons


def _drop_reason_of(kind: str, payload: bytes) -> str:
    with pytest.raises(SchemaError) as ei:
        schemas.decode(kind, payload)
    return schemas.drop_reason(kind, ei.value)


def test_drop_reasons_carry_no_text_of_the_message() -> None:
    """A field name of the sender's choosing is ``*`` in the reason, however long; an index
    is ``[]``: the reasons of a kind form a fixed vocabulary."""
    long_name = "attacker" + "x" * 5000
    r = _drop_reason_of("ir", msgpack.packb({"v": 1, **GOOD["ir"], long_name: 1}))
    assert r == "ir: *: unknown_field"
    reasons = {
        _drop_reason_of("goal", msgpack.packb({"v": 1, **GOOD["goal"], f"name{i}": i}))
        for i in range(2000)
    }
    assert reasons == {"goal: *: unknown_field"}
    ranges = [1.0] * 9
    ranges[3] = -1.0
    r = _drop_reason_of("ir", msgpack.packb({"v": 1, **GOOD["ir"], "ranges_m": ranges}))
    assert r == "ir: ranges_m[]: range"
    # a map whose keys are free text (nav/status "dropped"): the key is "*" too
    status = {**GOOD["nav_status"], "dropped": {long_name[:200]: -1}}
    r = _drop_reason_of("nav_status", msgpack.packb({"v": 1, **status}))
    assert r == "nav_status: dropped.*: range"
    # the human-readable field still names it, shortened
    with pytest.raises(SchemaError) as ei:
        schemas.decode("ir", msgpack.packb({"v": 1, **GOOD["ir"], long_name: 1}))
    assert ei.value.field.startswith("attacker") and len(ei.value.field) <= 40
    assert len(str(ei.value)) < 200


def test_drop_reason_of_an_unknown_kind_and_of_a_version() -> None:
    r = _drop_reason_of("ir", msgpack.packb({"v": 2**64 - 1, **GOOD["ir"]}))
    assert r == "ir: v: version"
    assert schemas.drop_reason("no-such-kind", SchemaError("", "x", "weird")) == (
        "unknown: <payload>: invalid"
    )
