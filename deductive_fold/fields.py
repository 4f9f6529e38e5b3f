"""Typed fields of a parsed JSON artifact.

Each reader takes the value, the JSON path it came from (``where``, e.g.
``lambdas[2].values``) and the file (``source``), and returns the value in the type the
code needs, or raises a SchemaError naming the file, the path and what was found, so a
malformed artifact never surfaces later as a TypeError deep inside a computation.

    lo = fields.numbers(doc["normalisation"]["lo"], "normalisation.lo", path, n=12)
"""

import math
import numbers as _numbers

import numpy as np

from .errors import SchemaError

MISSING = object()


def describe(v, n=40):
    """A short description of a found value: its JSON type and a clipped repr."""
    kind = {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
            type(None): "null"}.get(type(v))
    if kind is None:
        kind = "a number" if isinstance(v, _numbers.Number) else type(v).__name__
    r = repr(v)
    return f"{kind} {r if len(r) <= n else r[: n - 3] + '...'}"


def fail(source, where, what):
    raise SchemaError(f"{where}: {what}", source)


def get(doc, key, where, source, default=MISSING):
    """``doc[key]`` of an object ``doc`` (``where`` is doc's path); ``default`` if absent
    and one is given, else a SchemaError saying the key is missing."""
    obj(doc, where, source)
    if key in doc:
        return doc[key]
    if default is MISSING:
        fail(source, f"{where}.{key}" if where else key, "missing")
    return default


def obj(v, where, source):
    if not isinstance(v, dict):
        fail(source, where or "document", f"expected an object, got {describe(v)}")
    return v


def array(v, where, source):
    if not isinstance(v, list):
        fail(source, where, f"expected a list, got {describe(v)}")
    return v


def string(v, where, source, optional=False):
    if optional and v is None:
        return None
    if not isinstance(v, str):
        fail(source, where, f"expected a string, got {describe(v)}")
    return v


def boolean(v, where, source):
    if not isinstance(v, bool):
        fail(source, where, f"expected true or false, got {describe(v)}")
    return v


def number(v, where, source, lo=None, hi=None, optional=False):
    """A finite number (not a boolean) within [lo, hi], as a float."""
    if optional and v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, _numbers.Real) or not math.isfinite(v):
        fail(source, where, f"expected a finite number, got {describe(v)}")
    v = float(v)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        fail(source, where, f"{v:g} is outside [{'-inf' if lo is None else f'{lo:g}'}, "
                            f"{'inf' if hi is None else f'{hi:g}'}]")
    return v


def integer(v, where, source, lo=None, hi=None, optional=False):
    """An integer (a whole JSON number, not a boolean) within [lo, hi]."""
    if optional and v is None:
        return None
    if isinstance(v, float) and v.is_integer():
        v = int(v)
    if isinstance(v, bool) or not isinstance(v, _numbers.Integral):
        fail(source, where, f"expected an integer, got {describe(v)}")
    v = int(v)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        fail(source, where, f"{v} is outside [{lo}, {hi if hi is not None else 'inf'}]")
    return v


def numbers(v, where, source, n=None, lo=None, hi=None):
    """A list of finite numbers (of length ``n`` if given) as a float array."""
    array(v, where, source)
    if n is not None and len(v) != n:
        fail(source, where, f"expected {n} numbers, got {len(v)}")
    for i, x in enumerate(v):
        number(x, f"{where}[{i}]", source, lo, hi)
    return np.array(v, dtype=float).reshape(len(v))


def integers(v, where, source, n=None, lo=None, hi=None):
    array(v, where, source)
    if n is not None and len(v) != n:
        fail(source, where, f"expected {n} integers, got {len(v)}")
    return [integer(x, f"{where}[{i}]", source, lo, hi) for i, x in enumerate(v)]


def strings(v, where, source, n=None, unique=False, allowed=None):
    """A list of strings (of length ``n``; all different; each one of ``allowed``)."""
    array(v, where, source)
    if n is not None and len(v) != n:
        fail(source, where, f"expected {n} names, got {len(v)}")
    for i, x in enumerate(v):
        string(x, f"{where}[{i}]", source)
        if allowed is not None and x not in allowed:
            fail(source, f"{where}[{i}]", f"unknown name {x[:40]!r} (known: "
                                          f"{', '.join(list(allowed)[:12])})")
    if unique and len(set(v)) != len(v):
        fail(source, where, "names are not unique")
    return list(v)


def string_map(v, where, source):
    """An object of strings (or nulls), e.g. an artifact's ``sources``; null or absent: {}."""
    v = {} if v is None else obj(v, where, source)
    for k, x in v.items():
        string(x, f"{where}.{k}", source, optional=True)
    return dict(v)


def matrix(v, where, source, shape):
    """A list of equal-length lists of finite numbers with ``shape`` (rows, cols)."""
    rows = array(v, where, source)
    if len(rows) != shape[0]:
        fail(source, where, f"expected {shape[0]} rows, got {len(rows)}")
    return np.array([numbers(r, f"{where}[{i}]", source, shape[1]) for i, r in enumerate(rows)],
                    dtype=float).reshape(shape)
