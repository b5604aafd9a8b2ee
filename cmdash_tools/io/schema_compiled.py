"""A compiled yes/no check for io/schema.py's schemas: the fast path of `schema.validate`.

`jsonschema` walks a schema for every value it checks (an object per keyword and per value), which
made reading a large image set's set.json cost ~10 ms per frame: more than the core's segmentation
and detectors of that frame. `compile_check(schema)` turns a schema into nested closures once; a valid
document (the common case) is then accepted at the cost of a few dict and isinstance look-ups per value.
It answers only yes or no: on "no", `schema.validate` runs jsonschema as before, which names the key
and the value, so jsonschema stays the one authority on what is wrong and how it is said.

Why not a library: fastjsonschema (the compiling validator on PyPI) knows neither the project's
`x-numeric` keyword nor its types (a "number" is finite, an "integer" is an int, never 3.0), and
supports drafts up to 7 only; the subset here is what io/schema.py's builders emit. A schema using any
keyword outside it compiles to None, and `validate` then always uses jsonschema.

Every keyword applies only to the instances of its type, as in JSON Schema (a "minimum" says nothing
about a string). tests/test_schema_compiled.py checks the closures against jsonschema on generated
documents.
"""

from __future__ import annotations

import math
from typing import Any, Callable

Check = Callable[[Any], bool]

_TYPES: dict[str, Check] = {
    "null": lambda x: x is None,
    "boolean": lambda x: isinstance(x, bool),
    "string": lambda x: isinstance(x, str),
    "object": lambda x: isinstance(x, dict),
    "array": lambda x: isinstance(x, list),
    # io/schema.py's type checker: a number is finite and never a bool; an integer is an int.
    "number": lambda x: isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x),
    "integer": lambda x: isinstance(x, int) and not isinstance(x, bool),
}

_KNOWN = {"type", "properties", "required", "additionalProperties", "items", "minItems", "maxItems", "enum",
          "const", "anyOf", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "minLength",
          "x-numeric", "description", "title"}


class _Unsupported(Exception):
    pass


def compile_check(schema: dict) -> Check | None:
    """A function doc -> bool that is True exactly when jsonschema (io/schema.py's Validator) finds no
    error; None when the schema uses a keyword this compiler does not know."""
    try:
        return _compile(schema)
    except _Unsupported:
        return None


def _is_num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _compile(s) -> Check:
    if s is True or s == {}:
        return lambda x: True
    if not isinstance(s, dict) or set(s) - _KNOWN:
        raise _Unsupported
    checks: list[Check] = []
    if "type" in s:
        names = [s["type"]] if isinstance(s["type"], str) else list(s["type"])
        if any(n not in _TYPES for n in names):
            raise _Unsupported
        fs = [_TYPES[n] for n in names]
        checks.append(fs[0] if len(fs) == 1 else (lambda x, fs=fs: any(f(x) for f in fs)))
    for key in ("enum", "const"):
        if key in s:
            values = s["enum"] if key == "enum" else [s["const"]]
            # jsonschema's equality tells True from 1; strings and null compare plainly.
            if not all(v is None or isinstance(v, str) for v in values):
                raise _Unsupported
            allowed = frozenset(values)
            checks.append(lambda x, a=allowed: (x is None or isinstance(x, str)) and x in a)
    checks += _number_checks(s)
    if "minLength" in s:
        checks.append(lambda x, n=s["minLength"]: not isinstance(x, str) or len(x) >= n)
    checks += _object_checks(s)
    checks += _array_checks(s)
    if "anyOf" in s:
        subs = [_compile(a) for a in s["anyOf"]]
        checks.append(lambda x, subs=subs: any(f(x) for f in subs))
    if "x-numeric" in s:
        spec = s["x-numeric"]
        checks.append(_numeric_check(list(spec["shape"]), float(spec["bound"]), int(spec["min_items"])))
    if len(checks) == 1:
        return checks[0]
    return lambda x, cs=tuple(checks): all(c(x) for c in cs)


def _number_checks(s: dict) -> list[Check]:
    out = []
    ops = {"minimum": lambda x, b: x >= b, "maximum": lambda x, b: x <= b,
           "exclusiveMinimum": lambda x, b: x > b, "exclusiveMaximum": lambda x, b: x < b}
    for key, op in ops.items():
        if key in s:
            if not _is_num(s[key]):     # draft 4's boolean exclusiveMinimum is not this draft's
                raise _Unsupported
            out.append(lambda x, b=s[key], op=op: not _is_num(x) or op(x, b))
    return out


def _object_checks(s: dict) -> list[Check]:
    out = []
    props = {k: _compile(v) for k, v in (s.get("properties") or {}).items()}
    required = tuple(s.get("required") or ())
    extra = s.get("additionalProperties", True)
    rest = None if extra is True else (lambda x: False) if extra is False else _compile(extra)
    if props or required or rest is not None:
        items = tuple(props.items())
        names = frozenset(props)

        def check(x, items=items, required=required, rest=rest, names=names):
            if not isinstance(x, dict):
                return True
            for k in required:
                if k not in x:
                    return False
            for k, f in items:
                if k in x and not f(x[k]):
                    return False
            return rest is None or all(rest(v) for k, v in x.items() if k not in names)

        out.append(check)
    return out


def _array_checks(s: dict) -> list[Check]:
    out = []
    if "items" in s:
        if not isinstance(s["items"], (dict, bool)):   # the tuple form is prefixItems in this draft
            raise _Unsupported
        f = _compile(s["items"]) if s["items"] is not False else (lambda x: False)
        out.append(lambda x, f=f: not isinstance(x, list) or all(f(v) for v in x))
    if "minItems" in s:
        out.append(lambda x, n=s["minItems"]: not isinstance(x, list) or len(x) >= n)
    if "maxItems" in s:
        out.append(lambda x, n=s["maxItems"]: not isinstance(x, list) or len(x) <= n)
    return out


def _numeric_check(shape: list, bound: float, min_items: int) -> Check:
    """The `x-numeric` keyword (io/schema.py numeric()): nested lists of `shape`, finite numbers within
    +/- bound; the outer list at least min_items long."""

    def num(x) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool) and -bound <= x <= bound

    def level(x, dims, outer) -> bool:
        if not dims:
            return num(x)
        n = dims[0]
        if not isinstance(x, list):
            return False
        if (n is not None and len(x) != n) or (outer and len(x) < min_items):
            return False
        rest = dims[1:]
        if not rest:
            return all(num(v) for v in x)
        return all(level(v, rest, False) for v in x)

    return lambda x: level(x, shape, True)
