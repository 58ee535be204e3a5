"""The JSON Schema documents: present for every kind, loaded from the package, draft 2020-12 shape,
and the validator compiled from them rejects what they do not allow."""

from __future__ import annotations

import json
import re
from importlib import resources
from pathlib import Path
from typing import Any

import pytest

import schemas
from schemas import codec

DRAFT = "https://json-schema.org/draft/2020-12/schema"
ROOT = Path(__file__).resolve().parents[2]

# draft 2020-12 keyword → the JSON type its value must have (the subset the documents may use)
_VALUE_SHAPE: dict[str, Any] = {
    "$schema": str,
    "$id": str,
    "$ref": str,
    "$comment": str,
    "title": str,
    "description": str,
    "type": (str, list),
    "enum": list,
    "anyOf": list,
    "minimum": (int, float),
    "maximum": (int, float),
    "exclusiveMinimum": (int, float),
    "exclusiveMaximum": (int, float),
    "minLength": int,
    "maxLength": int,
    "pattern": str,
    "items": dict,
    "minItems": int,
    "maxItems": int,
    "properties": dict,
    "required": list,
    "additionalProperties": (bool, dict),
    "propertyNames": dict,
    "minProperties": int,
    "maxProperties": int,
    "$defs": dict,
    "const": object,
    "default": object,
    "examples": list,
    "x-allowInf": bool,
    "x-kind": str,
    "x-key": str,
    "x-maxPayloadBytes": int,
}
_JSON_TYPES = {"null", "boolean", "integer", "number", "string", "array", "object"}


def _documents() -> dict[str, dict[str, Any]]:
    pkg = resources.files("schemas") / "json"
    return {
        p.name[:-5]: json.loads(p.read_text(encoding="utf-8"))
        for p in pkg.iterdir()
        if p.name.endswith(".json")
    }


DOCS = _documents()


def _check_shape(s: Any, where: str, root: dict[str, Any]) -> None:
    assert isinstance(s, dict), f"{where}: a schema is an object"
    for k, v in s.items():
        assert k in _VALUE_SHAPE, f"{where}: unknown keyword {k}"
        if k in ("default", "const"):
            continue
        shape = _VALUE_SHAPE[k]
        assert isinstance(v, shape), f"{where}/{k}: wrong value type {type(v).__name__}"
        if shape is int or k in ("minLength", "maxLength", "minItems", "maxItems"):
            assert not isinstance(v, bool) and v >= 0, f"{where}/{k}: non-negative integer"
        if k in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
            assert not isinstance(v, bool)
    if "type" in s:
        names = [s["type"]] if isinstance(s["type"], str) else s["type"]
        assert names and set(names) <= _JSON_TYPES and len(set(names)) == len(names), where
    if "required" in s:
        req = s["required"]
        assert all(isinstance(r, str) for r in req) and len(set(req)) == len(req), where
        if s.get("additionalProperties") is False:
            assert set(req) <= set(s.get("properties", {})), f"{where}: required but not a property"
    if "enum" in s:
        assert s["enum"], where
    if "pattern" in s:
        re.compile(s["pattern"])
        assert s["pattern"].startswith("^") and s["pattern"].endswith("$"), f"{where}: anchor"
    if "$ref" in s:
        assert s["$ref"].startswith("#/$defs/"), where
        assert s["$ref"][len("#/$defs/") :] in root.get("$defs", {}), f"{where}: dangling $ref"
    if "minItems" in s and "maxItems" in s:
        assert s["minItems"] <= s["maxItems"], where
    for k in ("properties", "$defs"):
        for name, sub in s.get(k, {}).items():
            _check_shape(sub, f"{where}/{k}/{name}", root)
    for k in ("items", "propertyNames"):
        if k in s:
            _check_shape(s[k], f"{where}/{k}", root)
    if isinstance(s.get("additionalProperties"), dict):
        _check_shape(s["additionalProperties"], f"{where}/additionalProperties", root)
    for i, sub in enumerate(s.get("anyOf", [])):
        _check_shape(sub, f"{where}/anyOf/{i}", root)


def test_one_document_per_kind() -> None:
    assert set(DOCS) == set(schemas.KINDS)
    assert len(DOCS) == 18


@pytest.mark.parametrize("kind", sorted(DOCS))
def test_document_is_draft_2020_12(kind: str) -> None:
    doc = DOCS[kind]
    assert doc["$schema"] == DRAFT
    assert doc["$id"].endswith(f"/{kind}.json")
    assert doc["x-kind"] == kind
    assert doc["type"] == "object"
    assert doc["properties"]["v"] == {"const": 1, "description": "schema version"}
    assert "v" in doc["required"]
    assert isinstance(doc["title"], str) and doc["title"]
    _check_shape(doc, kind, doc)
    # the key pattern matches the key space
    key = doc["x-key"].replace("{field}", "field0").replace("{id}", "b1")
    assert schemas.kind_for_key(key) == kind


@pytest.mark.parametrize("kind", sorted(DOCS))
def test_document_is_what_the_codec_uses(kind: str) -> None:
    assert schemas.schema(kind) == DOCS[kind]
    # the file in the source tree is the packaged one
    src = json.loads((ROOT / "schemas" / "json" / f"{kind}.json").read_text(encoding="utf-8"))
    assert src == DOCS[kind]


def test_docs_mention_every_kind() -> None:
    text = (ROOT / "docs" / "messages.md").read_text(encoding="utf-8")
    for kind in schemas.KINDS:
        assert f"`{kind}`" in text, kind


# ----------------------------------------------------------------------------- the compiler


def _compile(s: dict[str, Any]) -> Any:
    return codec._Compiler(s, "t").compile(s)


def _ok(v: Any, x: Any) -> bool:
    try:
        v(x)
        return True
    except codec._CheckError:
        return False


def test_compiler_rejects_unsupported_keywords() -> None:
    for bad in (
        {"type": "object", "oneOf": []},
        {"type": "string", "format": "date"},
        {"type": "number", "multipleOf": 2},
        {"type": "array", "uniqueItems": True},
        {"type": "frobnicate"},
        {"$ref": "https://elsewhere/x.json"},
        {"$ref": "#/$defs/missing"},
        {"type": "string", "minimum": 1},  # keyword of another type
        {"minimum": 1},  # no type
        {"type": "number", "minimum": "1"},
        {"type": "string", "maxLength": -1},
        {"type": "string", "pattern": "("},
        {"type": "object", "required": "x"},
    ):
        with pytest.raises(ValueError, match="schema t"):
            _compile(bad)


def test_compiler_semantics() -> None:
    v = _compile({"type": ["integer", "null"], "minimum": 0, "maximum": 3})
    assert [_ok(v, x) for x in (0, 3, None, 4, -1, 1.0, True, "1")] == [
        True, True, True, False, False, False, False, False,
    ]  # fmt: skip
    v = _compile({"type": "number", "exclusiveMinimum": 0, "exclusiveMaximum": 1})
    assert [_ok(v, x) for x in (0.5, 0, 1, 1e-300, float("inf"), float("nan"))] == [
        True, False, False, True, False, False,
    ]  # fmt: skip
    v = _compile({"type": "number", "minimum": 0, "x-allowInf": True})
    assert [_ok(v, x) for x in (float("inf"), -float("inf"), float("nan"), 0)] == [
        True, False, False, True,
    ]  # fmt: skip
    v = _compile({"type": "string", "minLength": 1, "maxLength": 3, "pattern": "^a"})
    assert [_ok(v, x) for x in ("a", "abc", "", "abcd", "ba", b"a")] == [
        True, True, False, False, False, False,
    ]  # fmt: skip
    v = _compile({"enum": ["a", "b"]})
    assert [_ok(v, x) for x in ("a", "b", "c", 1)] == [True, True, False, False]
    v = _compile({"enum": [1, None]})
    assert [_ok(v, x) for x in (1, None, True, 1.0)] == [True, True, False, False]
    v = _compile({"anyOf": [{"type": "string"}, {"type": "integer"}]})
    assert [_ok(v, x) for x in ("a", 1, 1.5)] == [True, True, False]
    v = _compile(
        {
            "type": "object",
            "properties": {"a": {"type": "boolean"}},
            "required": ["a"],
            "additionalProperties": {"type": "integer"},
            "propertyNames": {"type": "string", "maxLength": 2},
            "maxProperties": 3,
        }
    )
    assert _ok(v, {"a": True, "bb": 1})
    assert not _ok(v, {"a": 1})
    assert not _ok(v, {"bb": 1})
    assert not _ok(v, {"a": True, "bbb": 1})
    assert not _ok(v, {"a": True, "bb": "x"})
    assert not _ok(v, {"a": True, "b": 1, "c": 2, "d": 3})
    assert not _ok(v, {"a": True, 1: 1})
    v = _compile(
        {
            "$defs": {"n": {"type": "array", "items": {"$ref": "#/$defs/n"}, "maxItems": 1}},
            "$ref": "#/$defs/n",
        }
    )
    assert _ok(v, [[[]]])
    assert not _ok(v, [[], []])
