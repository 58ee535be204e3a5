"""Whatever arrives on the wire, decode raises SchemaError or returns a valid message — nothing
else."""

from __future__ import annotations

import contextlib
import math
from typing import Any

import msgpack
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import schemas
from schemas import SchemaError, zenoh_cli_codec

from .samples import GOOD

KINDS = st.sampled_from(schemas.KINDS)
SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# msgpack-able values, including the awkward ones (NaN, inf, bytes, big ints, ext types)
LEAVES = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**63), max_value=2**64 - 1)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20)
    | st.binary(max_size=20)
    | st.builds(msgpack.ExtType, st.integers(0, 127), st.binary(max_size=8))
)
VALUES = st.recursive(
    LEAVES,
    lambda inner: (
        st.lists(inner, max_size=10)
        | st.dictionaries(st.text(max_size=12) | st.integers(0, 5), inner, max_size=8)
    ),
    max_leaves=40,
)


def _decode_or_schema_error(kind: str, payload: bytes) -> dict[str, Any] | None:
    err: SchemaError | None = None
    try:
        out = schemas.decode(kind, payload)
    except SchemaError as e:
        err = e
    if err is not None:
        assert isinstance(err.field, str)
        assert isinstance(err.reason, str) and err.reason
        return None
    assert isinstance(out, dict) and out["v"] == 1
    # a decoded message re-encodes to an equivalent one (NaN, allowed in free-form fields such
    # as robot_state's goal, equals itself here)
    assert _same(schemas.decode(kind, schemas.encode(kind, out)), out)
    return out


def _same(a: Any, b: Any) -> bool:
    """Structural equality in which NaN equals NaN."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if type(a) is not type(b) and not (isinstance(a, int | float) and isinstance(b, int | float)):
        return False
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def test_same_treats_nan_as_equal_and_nothing_else() -> None:
    nan = float("nan")
    assert _same({"goal": [nan, 1.0]}, {"goal": [nan, 1.0]})
    assert not _same({"goal": [nan]}, {"goal": [0.0]})
    assert not _same([1, 2], [1, 2, 3])
    assert not _same({"a": True}, {"a": "True"})


def test_a_nan_in_a_free_form_field_decodes_and_re_encodes() -> None:
    """The example hypothesis found: robot_state's goal (any array) holding a NaN."""
    msg = {"v": 1, **GOOD["robot_state"], "goal": [float("nan")]}
    out = _decode_or_schema_error("robot_state", msgpack.packb(msg, use_bin_type=True))
    assert out is not None and math.isnan(out["goal"][0])


@SETTINGS
@given(kind=KINDS, payload=st.binary(max_size=512))
def test_random_bytes(kind: str, payload: bytes) -> None:
    _decode_or_schema_error(kind, payload)


@SETTINGS
@given(kind=KINDS, value=VALUES)
def test_random_msgpack_values(kind: str, value: Any) -> None:
    try:
        payload = msgpack.packb(value, use_bin_type=True)
    except (OverflowError, ValueError, TypeError):
        return
    _decode_or_schema_error(kind, payload)


@SETTINGS
@given(kind=KINDS, data=st.data())
def test_valid_message_with_one_field_replaced(kind: str, data: st.DataObject) -> None:
    msg = {"v": 1, **GOOD[kind]}
    name = data.draw(st.sampled_from(sorted(msg)))
    msg[name] = data.draw(VALUES)
    try:
        payload = msgpack.packb(msg, use_bin_type=True)
    except (OverflowError, ValueError, TypeError):
        return
    _decode_or_schema_error(kind, payload)


@SETTINGS
@given(kind=KINDS, data=st.data())
def test_truncated_and_flipped_payloads(kind: str, data: st.DataObject) -> None:
    payload = bytearray(schemas.encode(kind, GOOD[kind]))
    cut = data.draw(st.integers(0, len(payload)))
    flips = data.draw(
        st.lists(st.tuples(st.integers(0, len(payload) - 1), st.integers(0, 255)), max_size=4)
    )
    for i, b in flips:
        payload[i] = b
    _decode_or_schema_error(kind, bytes(payload[:cut] if cut < len(payload) else payload))


@SETTINGS
@given(kind=KINDS, value=VALUES)
def test_random_values_on_encode(kind: str, value: Any) -> None:
    msg = value if isinstance(value, dict) else {"x": value}
    with contextlib.suppress(SchemaError):
        schemas.encode(kind, msg)


@SETTINGS
@given(payload=st.binary(max_size=256), kind=KINDS)
def test_cli_decoder_only_schema_errors(payload: bytes, kind: str) -> None:
    from schemas import keys

    key = keys.key_for(kind, "field0", "b1" if kind in keys.ROBOT_KINDS else None)
    try:
        out = zenoh_cli_codec.decode(key, payload)
    except SchemaError:
        return
    assert isinstance(out, str)
