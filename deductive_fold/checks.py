"""Checks of single values (hyper-parameters, options, seeds), each failing with one line
that names the value: a DataError by default, or the ``error`` type a caller gives (an
estimator raises ModelError). The CLI's option types (``cli/options.py``) are built on
these, so a flag and the library's keyword refuse the same values with the same words.
"""

import math
import numbers

from .errors import DataError

SEED_MAX = 2 ** 32 - 1    # numpy's legacy generator and scikit-learn take 32-bit seeds


def _range_text(lo, hi, lo_open=False, hi_open=False):
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return ""


def _short(value, n=40):
    r = repr(value)
    return r if len(r) <= n else r[: n - 3] + "..."


def check_integer(value, what, lo=None, hi=None, error=DataError):
    """``value`` as an int if it is an integer (not a bool) within [lo, hi]."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if ok:
        value = int(value)
        ok = (lo is None or value >= lo) and (hi is None or value <= hi)
    if not ok:
        rng = _range_text(lo, hi)
        raise error(f"{what} must be an integer{' ' + rng if rng else ''}, got {_short(value)}")
    return value


def check_number(value, what, lo=None, hi=None, lo_open=False, hi_open=False,
                 error=DataError):
    """``value`` as a float if it is a finite real number (not a bool) within the range
    (``lo_open``/``hi_open``: the bound itself is excluded)."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if ok:
        value = float(value)
        ok = (math.isfinite(value)
              and (lo is None or (value > lo if lo_open else value >= lo))
              and (hi is None or (value < hi if hi_open else value <= hi)))
    if not ok:
        rng = _range_text(lo, hi, lo_open, hi_open)
        raise error(f"{what} must be a finite number{' ' + rng if rng else ''}, got "
                    f"{_short(value)}")
    return value


def check_seed(value, what="seed", error=DataError):
    """A seed: an integer 0 ... SEED_MAX."""
    return check_integer(value, what, 0, SEED_MAX, error)
