"""io/jsontext.py: every JSON file's bytes are the standard library's `json.dumps(obj, indent=1)` + "\\n".

The fast path (orjson, checked against the C encoder) must give those bytes or step aside; these
tests compare the two on generated documents, on the forms where orjson writes differently (tiny
floats, one-digit exponents, NaN, non-ASCII, control characters, double spaces, non-str keys, big
integers), and on NumPy values through `default`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cmdash_tools.io import jsontext
from cmdash_tools.io.atomic import write_json


def reference(obj) -> bytes:
    return (json.dumps(obj, indent=1, default=jsontext.default) + "\n").encode()


floats = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [1e-5, -1e-5, 1e-9, -2.5e-7, 1.5e-10, 0.0001, 0.00012, 10.00001, 100.00005, 1e16, 1e22, -0.0, 5e-324])
text = st.text(max_size=12) | st.sampled_from(["a  b", "0.00001", "1e-9", "time-1", "x\x7f", "\x1f\t\n\"\\/", "é"])
leaves = st.none() | st.booleans() | st.integers(-(2 ** 70), 2 ** 70) | floats | text
documents = st.recursive(leaves, lambda kids: st.lists(kids, max_size=5) | st.dictionaries(text, kids, max_size=5),
                         max_leaves=40)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents)
def test_same_bytes_as_the_standard_library(doc):
    assert jsontext.dumps(doc) == reference(doc)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=30))
def test_finite_floats_take_the_fast_path(xs):
    # Every finite float is written by orjson (the repair covers all its differing forms): nothing falls back.
    got = jsontext._fast({"x": xs})
    assert got is not None
    assert got == reference({"x": xs})


@pytest.mark.parametrize("doc", [
    {"v": float("nan")}, {"v": math.inf}, {"s": "é"}, {"s": "a  b"}, {1: 2}, {"n": 2 ** 70}, {"s": "x\x7f"},
    {"s": "0.00001"}, {"s": "1e-9"},
])
def test_what_orjson_writes_differently_falls_back(doc):
    assert jsontext._fast(doc) is None
    assert jsontext.dumps(doc) == reference(doc)


def test_strings_with_numbers_and_escapes_stay_on_the_fast_path():
    doc = {"id": "time-1", "path": "frames/000001.png", "esc": "\t\"\\/\x1f", "empty": [], "obj": {}, "deep": [[[[]]]]}
    assert jsontext._fast(doc) == reference(doc)


def test_numpy_values_and_paths():
    doc = {"a": np.arange(6, dtype=np.float32).reshape(2, 3) / 7, "f32": np.float32(0.1), "f64": np.float64(1e-7),
           "i": np.int64(-3), "u8": np.uint8(200), "p": Path("/tmp/x"), "m": np.eye(4)}
    assert jsontext.dumps(doc) == reference(doc)
    with pytest.raises(TypeError):
        jsontext.dumps({"x": object()})


def test_write_json_writes_those_bytes(tmp_path):
    doc = {"format": "x/1", "frames": [{"id": f"{k:06d}", "v": [k * 0.1, 1e-6 * k, None]} for k in range(50)]}
    write_json(tmp_path / "a.json", doc)
    assert (tmp_path / "a.json").read_bytes() == reference(doc)
