"""io/schema_compiled.py: the compiled check says yes exactly when jsonschema finds no error."""

import copy
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cmdash_tools.errors import DataError
from cmdash_tools.io import schema as S
from cmdash_tools.io.imageset import set_schema
from cmdash_tools.io.schema_compiled import compile_check
from cmdash_tools.io.tables import manifest_schema
from cmdash_tools.io.warmup import WARMUP_SCHEMA

TRUTH = {
    "lines": [{"image": [[1.0, 2.0], [30.5, 40]], "robot": [[100.0, -20.0], [900, 15.5]], "width_px": [2.0, 1.5]}],
    "corners": [{"type": "L", "image": [10, 20], "robot": [500.0, 0.0], "heading": 0.5}],
    "center_circle": None,
    "robots": [{"bbox": [1, 2, 30, 40], "team": "red", "distance": 800.0, "robot": [800, 10]}],
    "ball": {"image": [5.0, 6.0], "radius_px": 3.5, "robot": None},
    "goals": [{"color": "yellow", "posts": [{"image": [3, 4], "robot": [2500.0, 300.0]}]}],
    "beacons": [{"bands": ["pink", "skyblue"], "image": [50, 60], "robot": None}],
}
SET = {"format": "cmdash-imageset/1", "kind": "field",
       "camera": {"width": 208, "height": 160, "fx": 200.0, "fy": 200.0, "cx": 104.0, "cy": 80.0},
       "classes": ["unknown", "green"],
       "frames": [{"id": "000001", "image": "frames/000001.png", "mask": None, "truth": TRUTH,
                   "camera_pose": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], "robot_pose": [0, 0, 0.1]}]}
MANIFEST = {"format": "cmdash-tables/1", "tables": {"colortable": {"file": "c.bin", "kind": "colortable",
                                                                    "shape": [64, 64, 64]}},
            "files": {"c.bin": "abc"}}

SCHEMAS = {"items": (S.ITEMS, TRUTH), "set": (set_schema(), SET), "manifest": (manifest_schema(), MANIFEST)}

ODD = [None, True, False, 0, 1, 3.0, -7, 2.5, -1e9, 1e12, math.nan, math.inf, "", "x", "L", "red", [], {},
       [1, 2], [[1, 2], [3, 4]], [1, 2, 3, 4], {"image": [1, 2]}]


def jsonschema_ok(schema, doc) -> bool:
    return next(iter(S.Validator(schema).iter_errors(doc)), None) is None


def paths(doc, prefix=()):
    """Every key path into doc (dict keys and list indices)."""
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for k, v in enumerate(doc):
            yield from paths(v, prefix + (k,))


def mutate(doc, path, op, value):
    doc = copy.deepcopy(doc)
    if not path:
        return value
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    last = path[-1]
    if op == "delete":
        del parent[last]
    elif op == "extra" and isinstance(parent, dict):
        parent["zz_extra"] = value
    elif op == "append" and isinstance(parent, list):
        parent.append(value)
    else:
        parent[last] = value
    return doc


@pytest.mark.parametrize("name", sorted(SCHEMAS))
def test_compiles_and_accepts_the_valid_document(name):
    schema, doc = SCHEMAS[name]
    check = compile_check(schema)
    assert check is not None
    assert jsonschema_ok(schema, doc) and check(doc)


def test_every_reader_schema_compiles():
    for schema in (S.ITEMS, set_schema(), manifest_schema(), WARMUP_SCHEMA):
        assert compile_check(schema) is not None


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(sorted(SCHEMAS)), st.data())
def test_mutations_agree_with_jsonschema(name, data):
    schema, doc = SCHEMAS[name]
    all_paths = list(paths(doc))
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(all_paths))
        op = data.draw(st.sampled_from(["replace", "delete", "extra", "append"]))
        if op == "delete" and not path:
            op = "replace"
        doc = mutate(doc, path, op, data.draw(st.sampled_from(ODD)))
        all_paths = list(paths(doc))
    assert compile_check(schema)(doc) == jsonschema_ok(schema, doc)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10, 10) | st.floats(allow_nan=True) | st.sampled_from(["L", "T", "x", ""]),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.sampled_from(
        ["lines", "image", "robot", "corners", "type", "ball", "radius_px", "robots", "bbox", "format", "kind"]),
        inner, max_size=4), max_leaves=20)


@settings(max_examples=300, deadline=None)
@given(json_values)
def test_random_documents_agree_with_jsonschema(doc):
    for schema, _ in SCHEMAS.values():
        assert compile_check(schema)(doc) == jsonschema_ok(schema, doc)


def test_unknown_keyword_is_not_compiled_and_validate_still_names_the_key():
    schema = {"type": "object", "properties": {"a": {"type": "string", "pattern": "^x"}}}
    assert compile_check(schema) is None
    S.validate({"a": "xy"}, schema, "f.json")
    with pytest.raises(DataError, match="f.json: a: "):
        S.validate({"a": "y"}, schema, "f.json")


def test_validate_message_unchanged_for_a_bad_truth():
    bad = mutate(TRUTH, ("ball", "radius_px"), "replace", "big")
    with pytest.raises(DataError, match=r"set.json: frames/0/truth/ball/radius_px: 'big' is not of type 'number'"):
        S.validate(bad, S.ITEMS, "set.json", "frames/0/truth")
