"""Key builders, the parser and kind_for_key over the key space."""

from __future__ import annotations

import pytest

import schemas
from schemas import SchemaError, keys

EXPECTED = {
    "soccer/field0/clock": ("field0", None, "clock"),
    "soccer/field0/truth": ("field0", None, "truth"),
    "soccer/field0/contacts": ("field0", None, "contacts"),
    "soccer/field0/referee/events": ("field0", None, "referee_event"),
    "soccer/field0/referee/score": ("field0", None, "referee_score"),
    "soccer/field0/scenario": ("field0", None, "scenario"),
    "soccer/field0/log/contacts": ("field0", None, "contacts_log"),
    "soccer/field0/log/truth": ("field0", None, "truth_log"),
    "soccer/field0/log/events": ("field0", None, "events_log"),
    "soccer/f-2/robot/b1/ir": ("f-2", "b1", "ir"),
    "soccer/field0/robot/y11/gps": ("field0", "y11", "gps"),
    "soccer/field0/robot/b1/imu": ("field0", "b1", "imu"),
    "soccer/field0/robot/b1/pose": ("field0", "b1", "pose"),
    "soccer/field0/robot/b1/goal": ("field0", "b1", "goal"),
    "soccer/field0/robot/mover_3/cmd/wheels": ("field0", "mover_3", "wheels"),
    "soccer/field0/robot/b1/nav/status": ("field0", "b1", "nav_status"),
    "soccer/field0/robot/b1/state": ("field0", "b1", "robot_state"),
}


def test_every_kind_has_a_key() -> None:
    assert {k for _, _, k in EXPECTED.values()} == set(schemas.KINDS)
    assert set(schemas.KINDS) == keys.KINDS_WITH_KEYS


@pytest.mark.parametrize("key", sorted(EXPECTED))
def test_parse_and_build(key: str) -> None:
    field, rid, kind = EXPECTED[key]
    assert keys.parse(key) == (field, rid, kind)
    assert schemas.kind_for_key(key) == kind
    assert keys.key_for(kind, field, rid) == key
    if rid is None:
        assert keys.field_key(field, kind) == key
    else:
        assert keys.robot_key(field, rid, kind) == key


def test_parse_accepts_selectors_and_keyexpr_like() -> None:
    assert keys.parse("soccer/field0/log/contacts?since=12") == ("field0", None, "contacts_log")

    class KE:
        def __str__(self) -> str:
            return "soccer/field0/robot/b2/goal"

    assert schemas.kind_for_key(KE()) == "goal"


@pytest.mark.parametrize(
    "key",
    [
        "",
        "soccer",
        "soccer/field0",
        "soccer/**",
        "soccer/field0/robot/*/ir",
        "soccer/field0/robot/B1/ir",
        "soccer/field0/robot/b1",
        "soccer/field0/robot/b1/cmd",
        "soccer/field0/robot/b1/ir/extra",
        "soccer/Field0/clock",
        "soccer/field0/alive/nav/b1",
        "football/field0/clock",
        "soccer//clock",
    ],
)
def test_not_message_keys(key: str) -> None:
    with pytest.raises(ValueError, match=r"soccer|key suffix|expected"):
        keys.parse(key)
    with pytest.raises(SchemaError) as ei:
        schemas.kind_for_key(key)
    assert ei.value.code == "unknown_key"


def test_builders_validate_names() -> None:
    assert keys.robot_pattern("field0", "ir") == "soccer/field0/robot/*/ir"
    assert keys.alive_key("field0", "nav", "b1") == "soccer/field0/alive/nav/b1"
    for bad in ("B1", "a b", "", "a/b", "*", "x" * 65):
        with pytest.raises(ValueError, match="does not match"):
            keys.robot_key("field0", bad, "ir")
        with pytest.raises(ValueError, match="does not match"):
            keys.field_key(bad, "clock")
    with pytest.raises(ValueError, match="not a robot kind"):
        keys.robot_key("field0", "b1", "clock")
    with pytest.raises(ValueError, match="not a field kind"):
        keys.field_key("field0", "ir")
    with pytest.raises(ValueError, match="give a robot id"):
        keys.key_for("ir", "field0")
    with pytest.raises(ValueError, match="takes no robot id"):
        keys.key_for("clock", "field0", "b1")
    assert keys.is_valid_id("b1") and not keys.is_valid_id("b1!")
