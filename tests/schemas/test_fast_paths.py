"""The number checks' fast paths (``schemas.codec._Fast``) accept exactly what the checks
accept: every kind's validator, compiled with and without them, gives the same verdict (and the
same error) on messages whose fields are replaced by awkward values."""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import schemas
from schemas import codec

from .samples import GOOD

KINDS = st.sampled_from(schemas.KINDS)
SETTINGS = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
BIG = sys.float_info.max
# the values at and around the schemas' bounds, and what a fast path must not wave through
EDGES = [0, -0, 0.0, -0.0, 1, -1, 9007199254740991, 9007199254740992, 10000, 10000.0, 1e12]
EDGES += [math.nextafter(10000.0, math.inf), -10000.000001, BIG, -BIG, math.inf, -math.inf]
EDGES += [math.nan, 2**1100, -(2**1100), 5e-324, True, False, None, "1.0"]
NUMBERS = (
    st.sampled_from(EDGES)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(-2e4, 2e4).map(np.float64)
    | st.integers(-5, 5).map(np.int64)
    | st.floats(-2.0, 2.0).map(np.float32)
)


def _verdict(check: Any, msg: Any) -> tuple[str, str, str] | None:
    try:
        check(msg)
    except codec._CheckError as f:
        e = f.to_error()
        return (e.code, e.field, e.reason)
    return None


def _reference(kind: str) -> Any:
    doc = codec._REGISTRY[kind].schema
    return codec._Compiler(doc, kind, fast_paths=False).compile(doc)


REFERENCE = {kind: _reference(kind) for kind in schemas.KINDS}


def _replace_numbers(node: Any, draw: Any) -> Any:
    """``node`` with each number (and each list of numbers' items) maybe replaced."""
    if isinstance(node, dict):
        return {k: _replace_numbers(v, draw) for k, v in node.items()}
    if isinstance(node, list):
        return [_replace_numbers(v, draw) for v in node]
    if isinstance(node, (int, float)) and not isinstance(node, bool) and draw(st.booleans()):
        return draw(NUMBERS)
    return node


def _number_paths(node: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """The paths of every number in ``node`` (dict keys and list indices)."""
    if isinstance(node, dict):
        return [p for k, v in node.items() for p in _number_paths(v, (*path, k))]
    if isinstance(node, list):
        return [p for i, v in enumerate(node) for p in _number_paths(v, (*path, i))]
    return [path] if isinstance(node, (int, float)) and not isinstance(node, bool) else []


def _with(node: Any, path: tuple[Any, ...], value: Any) -> Any:
    if not path:
        return value
    out = dict(node) if isinstance(node, dict) else list(node)
    out[path[0]] = _with(node[path[0]], path[1:], value)
    return out


def test_every_number_of_every_kind_at_every_edge() -> None:
    """Each number of each kind's sample, set to each edge value in turn, and each list of
    numbers set whole to it: the same verdict with and without the fast paths."""
    for kind in schemas.KINDS:
        good = {"v": 1, **GOOD[kind]}
        for path in _number_paths(good):
            for value in EDGES:
                msg = _with(good, path, value)
                assert _verdict(codec._REGISTRY[kind].check, msg) == _verdict(
                    REFERENCE[kind], msg
                ), (kind, path, value)
                if path and isinstance(path[-1], int):  # the whole list at this value
                    whole = _with(good, path[:-1], [value] * (path[-1] + 1))
                    assert _verdict(codec._REGISTRY[kind].check, whole) == _verdict(
                        REFERENCE[kind], whole
                    ), (kind, path, value)


@SETTINGS
@given(kind=KINDS, data=st.data())
def test_fast_paths_give_the_checks_verdicts(kind: str, data: st.DataObject) -> None:
    msg = _replace_numbers({"v": 1, **GOOD[kind]}, data.draw)
    assert _verdict(codec._REGISTRY[kind].check, msg) == _verdict(REFERENCE[kind], msg)


def test_fast_paths_are_taken_and_reject_by_falling_back() -> None:
    check = codec._REGISTRY["pose"].check
    good = {"v": 1, **GOOD["pose"]}
    assert _verdict(check, good) is None
    for field, value, code in [
        ("x_m", math.nan, "non_finite"),
        ("x_m", math.inf, "non_finite"),
        ("x_m", 10000.5, "range"),
        ("tick", 1.0, "type"),
        ("tick", True, "type"),
        ("time_s", -0.0 - 1e-300, "range"),
    ]:
        assert _verdict(check, {**good, field: value})[0] == code, (field, value)
    cov = [*good["cov"][:8], math.nan]
    assert _verdict(check, {**good, "cov": cov})[:2] == ("non_finite", "cov[8]")
    assert _verdict(check, {**good, "cov": [*good["cov"][:8], np.float64(0.5)]}) is None
    # ir's ranges allow +inf (x-allowInf): the fast path takes it, NaN still falls back
    ir = {"v": 1, **GOOD["ir"]}
    assert _verdict(codec._REGISTRY["ir"].check, {**ir, "ranges_m": [math.inf] * 9}) is None
    bad = {**ir, "ranges_m": [math.nan] * 9}
    assert _verdict(codec._REGISTRY["ir"].check, bad)[0] == "non_finite"


def test_fast_interval_is_inside_the_bounds() -> None:
    lo, hi, floats_ok = codec._fast_interval(None, 5.0, 0.0, None, unbounded=BIG)
    assert lo == 5e-324 and hi == 5.0 and not floats_ok
    assert codec._fast_interval(None, None, None, 1.0, unbounded=math.inf)[:2] == (
        -math.inf,
        math.nextafter(1.0, 0.0),
    )


def test_a_list_of_integers_takes_no_float_through_its_fast_path() -> None:
    """No kind has a list of integers yet: one compiled here, with and without the fast paths,
    gives the same verdicts on the values an integer list's fast path must not wave through."""
    doc = {
        "type": "object",
        "properties": {
            "ticks": {"type": "array", "items": {"type": "integer", "minimum": 0, "maximum": 10}}
        },
    }
    compiler = codec._Compiler(doc, "ticks", fast_paths=True)
    fast = compiler.compile(doc)
    assert list(compiler.fast.values()) == [(0, 10, False)]  # the fast path is there
    ref = codec._Compiler(doc, "ticks", fast_paths=False).compile(doc)
    values = [[0, 10], [1.0], [0.0, 1], [True], [-1], [11], [2**70], [1, 2.5], [math.nan]]
    values += [[np.int64(3)], [np.float64(3.0)]]
    for ticks in values:
        assert _verdict(fast, {"ticks": ticks}) == _verdict(ref, {"ticks": ticks}), ticks
    assert _verdict(fast, {"ticks": [0, 10]}) is None
    assert _verdict(fast, {"ticks": [0.0, 1]}) == ("type", "ticks[0]", "must be an integer")
