"""The bytes of every JSON file cmdash writes: `json.dumps(obj, indent=1, default=...) + "\\n"`, faster.

The files' bytes are pinned (tests compare outputs byte for byte, `input_sha256` digests name
inputs, runs on 1 and N workers must agree), so the format stays exactly what the standard
library's indenting encoder writes: one space per level, "," at line ends, ": " after keys, floats
as `repr`, strings ASCII-escaped, NaN written as NaN. That encoder is pure Python (CPython's C
encoder does not indent), about 1 µs per value: ~1 s for a 2,000-frame detections.json.

`dumps` gets the same bytes from C code:

1. orjson writes the document twice, compact and with OPT_INDENT_2. Its layout is the standard
   library's but for two spaces per level and its floats: it writes values under 1e-4 in decimal
   ("0.00001", repr: "1e-05") and one-digit exponents without the zero ("1e-9", repr: "1e-09");
   `_python_floats` rewrites exactly those two forms (both are shortest round-trip digits of the
   same double, so repr(float(text)) is the standard library's text).
2. The check: the compact text must equal the standard library's C encoder (json.dumps with
   separators (",", ":"): the same leaves as the indenting encoder, by the same float repr and
   string escaping). Everything orjson writes differently is caught here: a non-ASCII or control
   character in a string, NaN (orjson: null), a number rewritten inside a string, a non-str key
   (orjson refuses it), an integer past 64 bits.
3. The indented text's levels are halved ("  " -> " "), which needs the compact text to hold no
   two spaces in a row (they could only be inside a string).

When a check fails, or orjson refuses the document, the standard library's indenting encoder
writes it, so the result is always its bytes (tests/test_jsontext.py compares the two on
generated documents).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import orjson

# orjson's float forms that repr writes differently (see the module docstring). The patterns start with
# a literal so that re skips to them fast; a match inside a longer number ("10.00001", a string's
# "time-1") is left alone by the callbacks' look at the byte before it.
_DECIMAL_TINY = re.compile(rb"0\.0000\d+")
_EXP_MINUS = re.compile(rb"e-\d(?!\d)")
_DIGITS = frozenset(b"0123456789")
_NUMBER_BYTES = frozenset(b"0123456789.")


def default(o):
    """What the writers serialise beyond JSON's types: NumPy arrays and scalars, paths."""
    import numpy as np

    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _python_floats(b: bytes) -> bytes:
    """orjson's text with its floats written as repr writes them."""
    if b"0.0000" in b:
        def tiny(m):
            a = m.start()
            return m.group() if a and b[a - 1] in _NUMBER_BYTES else repr(float(m.group())).encode()
        b = _DECIMAL_TINY.sub(tiny, b)
    if b"e-" in b:
        def exp(m):
            a = m.start()
            return b"e-0" + m.group()[2:] if a and b[a - 1] in _DIGITS else m.group()
        b = _EXP_MINUS.sub(exp, b)
    return b


def _fast(obj) -> bytes | None:
    """The indented bytes by orjson, or None when they might differ from the standard library's."""
    try:
        compact = _python_floats(orjson.dumps(obj, default=default))
        if b"  " in compact:
            return None
        ref = json.dumps(obj, separators=(",", ":"), default=default)
    except (TypeError, ValueError, OverflowError, RecursionError):
        return None          # the standard library's encoder decides (and raises what it raises)
    if compact != ref.encode():
        return None
    indented = _python_floats(orjson.dumps(obj, default=default, option=orjson.OPT_INDENT_2))
    return indented.replace(b"  ", b" ") + b"\n"


def dumps(obj) -> bytes:
    """`(json.dumps(obj, indent=1, default=default) + "\\n").encode()`, byte for byte."""
    fast = _fast(obj)
    if fast is not None:
        return fast
    return (json.dumps(obj, indent=1, default=default) + "\n").encode()
