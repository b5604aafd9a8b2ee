"""The one validation layer at the boundary of every reader: JSON Schema (the `jsonschema` library).

A reader parses its file with `atomic.read_json` (which already refuses NaN, Infinity and numbers that
overflow to them, naming the key), then calls `validate(obj, SCHEMA, path)`: the first violation is a
DataError naming the file, the key (as a path such as `frames/3/camera/fx`) and the value, e.g.

    set.json: frames/0/truth/ball/radius_px: 'big' is not of type 'number'

Schemas are plain dicts built from the shared pieces below (`number(min, max)`, `point(n)`, `POSE`,
`MATRIX4`, ...) so that a new format's reader is a schema plus one call (docs/formats.md, "Validating
a new format"). Checks that relate several values (a pose that is a rigid transform, cx inside the image)
stay in the model that owns the meaning, after the schema has fixed the types.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import DataError

# Bounds that no real input reaches but that keep every later float computation finite: image
# coordinates in pixels, lengths in mm (the field is 6 m; 1e7 mm is 10 km), times in s.
PIXELS = 1e5
MM = 1e7


def number(minimum: float | None = None, maximum: float | None = None, *, exclusive_min: bool = False,
           integer: bool = False) -> dict:
    """A JSON number (never a bool) in [minimum, maximum]; `exclusive_min` makes the lower bound strict."""
    s: dict = {"type": "integer" if integer else "number"}
    if minimum is not None:
        s["exclusiveMinimum" if exclusive_min else "minimum"] = minimum
    if maximum is not None:
        s["maximum"] = maximum
    return s


def numeric(shape: list, bound: float, min_items: int = 0) -> dict:
    """A nested list of finite numbers of `shape` (None: any length, at least `min_items` for the first),
    each within +/- bound: the keyword `x-numeric`, checked in one pass (a warm-up's thousands of
    samples would take seconds as one subschema per number)."""
    return {"x-numeric": {"shape": list(shape), "bound": bound, "min_items": min_items}}


def point(n: int = 2, bound: float = PIXELS) -> dict:
    """[x1, ..., xn], each finite and within +/- bound."""
    return numeric([n], bound)


def matrix(rows: int, cols: int, bound: float = MM) -> dict:
    return numeric([rows, cols], bound)


def points(n: int, bound: float, min_items: int = 0) -> dict:
    """[[x1, ..., xn], ...]: a list of points (a trajectory, correspondences)."""
    return numeric([None, n], bound, min_items)


def array_of(item: dict, min_items: int = 0) -> dict:
    return {"type": "array", "items": item, "minItems": min_items}


def obj(required: dict | None = None, optional: dict | None = None, *, closed: bool = False) -> dict:
    """An object with the given required and optional keys (extra keys kept unless `closed`)."""
    props = {**(required or {}), **(optional or {})}
    s = {"type": "object", "properties": props, "required": list(required or {})}
    if closed:
        s["additionalProperties"] = False
    return s


def nullable(s: dict) -> dict:
    return {"anyOf": [{"type": "null"}, s]}


NAME = {"type": "string", "minLength": 1}
POSE = point(3, MM)                        # [x, y, theta] mm, mm, rad
MATRIX4 = matrix(4, 4)                     # T_a_b, row-major, mm
COV2 = matrix(2, 2, 1e14)
COV3 = matrix(3, 3, 1e14)
PIXEL = point(2, PIXELS)
GROUND = point(2, MM)

CAMERA = obj({"width": number(1, 10000, integer=True), "height": number(1, 10000, integer=True),
              "fx": number(0, 1e6, exclusive_min=True), "fy": number(0, 1e6, exclusive_min=True),
              "cx": number(-PIXELS, PIXELS), "cy": number(-PIXELS, PIXELS)})

TIME = number(-1e9, 1e9)                   # s (a run's or a scenario's clock: any start, ~30 years either way)
AGE = number(0, 1e9)                       # s since something was last seen
COUNT = number(0, 2**53, integer=True)
VISIBLE = number(0, 1)                     # the truth's `visible_fraction`: a share of the item in view
HEADING = number(-100, 100)                # rad (any turn count a writer may leave unwrapped)
# The field's landmark colours (calib_data/field_2005.json): goals yellow or sky blue, beacons two
# bands of pink with yellow or sky blue.
GOAL_COLOR = {"enum": ["yellow", "skyblue"]}
BAND_COLOR = {"enum": ["pink", "yellow", "skyblue"]}

# Truth and detections share one schema (spec/formats.md, "Truth and detections"); the optional keys
# beyond the spec are the truth's extras (synth/truth.py, synth/landmark_truth.py).
ITEMS = obj(optional={
    "lines": array_of(obj({"image": matrix(2, 2, PIXELS)}, {"robot": matrix(2, 2, MM)})),
    "corners": array_of(obj({"type": {"enum": ["L", "T", "X"]}, "image": PIXEL},
                            {"robot": GROUND, "heading": HEADING, "visible_fraction": VISIBLE})),
    "center_circle": nullable(obj({"image": PIXEL}, {"robot": GROUND, "heading": HEADING,
                                                     "visible_fraction": VISIBLE})),
    "robots": array_of(obj({"bbox": point(4, PIXELS)},
                           {"team": {"type": "string"}, "distance": nullable(number(0, MM)),
                            "robot": nullable(GROUND), "visible_fraction": VISIBLE})),
    "ball": nullable(obj({"image": PIXEL}, {"radius_px": number(0, PIXELS, exclusive_min=True),
                                            "robot": nullable(GROUND), "visible_fraction": VISIBLE})),
    "goals": array_of(obj({"color": GOAL_COLOR},
                          {"posts": array_of(obj({"image": PIXEL},
                                                 {"robot": nullable(GROUND), "side": {"enum": ["left", "right"]},
                                                  "visible_fraction": VISIBLE}))})),
    "beacons": array_of(obj({"bands": {**array_of(BAND_COLOR, 2), "maxItems": 2}, "image": PIXEL},
                            {"robot": nullable(GROUND), "visible_fraction": VISIBLE, "base_visible": VISIBLE,
                             "field": nullable(GROUND), "band_pixels": array_of(COUNT)})),
})


def _finite_number(checker, instance) -> bool:
    return isinstance(instance, (int, float)) and not isinstance(instance, bool) and math.isfinite(instance)


def _finite_integer(checker, instance) -> bool:
    # 3.0 is an integer to JSON Schema; a table size or a pixel count in a file must be written as one.
    return isinstance(instance, int) and not isinstance(instance, bool)


def _numeric_errors(instance, shape, bound, min_items, path=()):
    import jsonschema

    if not shape:
        if not _finite_number(None, instance):
            yield jsonschema.ValidationError(f"{_value(instance)} is not a finite number", path=path, instance=instance)
        elif not -bound <= instance <= bound:
            yield jsonschema.ValidationError(f"{instance!r} is outside [-{bound:g}, {bound:g}]", path=path,
                                             instance=instance)
        return
    n = shape[0]
    what = f"a list of {n}" if n is not None else "a list"
    if not isinstance(instance, list):
        yield jsonschema.ValidationError(f"{_value(instance)} is not {what}", path=path, instance=instance)
        return
    if (n is not None and len(instance) != n) or len(instance) < (min_items if not path else 0):
        want = n if n is not None else f"at least {min_items}"
        yield jsonschema.ValidationError(f"has {len(instance)} items, expected {want}", path=path, instance=instance)
        return
    for k, v in enumerate(instance):
        for e in _numeric_errors(v, shape[1:], bound, min_items, path + (k,)):
            yield e
            return


def _x_numeric(validator, spec, instance, schema):
    yield from _numeric_errors(instance, spec["shape"], spec["bound"], spec["min_items"])


# Draft 2020-12 with "number" meaning a finite number (values parsed from text, a .col's merge "nan",
# are checked by the same schemas as JSON ones) and the `x-numeric` keyword for arrays of numbers.
# Built on first use (`Validator`, a module attribute): importing jsonschema takes about as long as
# importing NumPy, and a valid document never needs it (the compiled check accepts it), so neither a
# command nor each of its worker processes pays for it unless a document is wrong.
_VALIDATOR: list = []


def _validator_class():
    if not _VALIDATOR:
        import jsonschema

        _VALIDATOR.append(jsonschema.validators.extend(
            jsonschema.Draft202012Validator, validators={"x-numeric": _x_numeric},
            type_checker=jsonschema.Draft202012Validator.TYPE_CHECKER.redefine_many(
                {"number": _finite_number, "integer": _finite_integer})))
    return _VALIDATOR[0]


def __getattr__(name: str):
    if name == "Validator":
        return _validator_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _where(error: jsonschema.ValidationError) -> str:
    return "/".join(str(p) for p in error.absolute_path) or "(top level)"


def _value(v) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


_CHECKS: dict = {}


def _compiled(schema: dict):
    """The compiled check of `schema`, kept while the schema lives (keyed by identity: the schemas are
    module constants or built once per file read; the entry holds the schema, so an id is not reused)."""
    hit = _CHECKS.get(id(schema))
    if hit is not None and hit[0] is schema:
        return hit[1]
    from .schema_compiled import compile_check

    if len(_CHECKS) >= 256:
        _CHECKS.clear()
    check = compile_check(schema)
    _CHECKS[id(schema)] = (schema, check)
    return check


def validate(doc, schema: dict, source: str | Path | None, where: str = "") -> None:
    """DataError(source, "<where/key>: <what> (got <value>)") at the first violation of `schema`.

    `where` prefixes the key path when `doc` is a part of a file (a frame's truth inside set.json).
    A valid document is accepted by the schema's compiled check (io/schema_compiled.py, ~100x faster);
    jsonschema runs only to find and name what is wrong.
    """
    check = _compiled(schema)
    if check is not None and check(doc):
        return
    import jsonschema

    error = jsonschema.exceptions.best_match(_validator_class()(schema).iter_errors(doc))
    if error is None:
        return
    key = _where(error)
    if where:
        key = where if key == "(top level)" else f"{where}/{key}"
    message = error.message
    if error.validator == "type" and error.validator_value in ("number", "integer") and isinstance(error.instance, float):
        finite = math.isfinite(error.instance)
        message = f"{error.instance!r} is not {'an integer' if finite else 'a finite number'}"
    elif _value(error.instance) not in message and not isinstance(error.instance, (dict, list)):
        message = f"{message} (got {_value(error.instance)})"
    raise DataError(source, f"{key}: {message}")


def find_nonfinite(doc, path: str = ""):
    """The key path of the first NaN or infinite number in a parsed JSON document, else None."""
    if isinstance(doc, float):
        return (path or "(top level)") if not math.isfinite(doc) else None
    if isinstance(doc, dict):
        items = doc.items()
    elif isinstance(doc, list):
        items = enumerate(doc)
    else:
        return None
    for k, v in items:
        found = find_nonfinite(v, f"{path}/{k}" if path else str(k))
        if found is not None:
            return found
    return None
