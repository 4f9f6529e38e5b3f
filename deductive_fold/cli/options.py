"""Argparse ``type=`` callables for numeric options and output paths.

Each converts the text and checks it with the library's own check (``checks.py``,
``artifacts.check_output_*``), so a bad value is an argparse error of one line
(``argument --seed: ...``, exit 2) before anything runs or is written. They hang on the
option, not on its name: renaming a flag keeps them.

    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--knots", type=integer(2, MAX_KNOTS), default=6)
    p.add_argument("-C", type=number(0, MAX_C, lo_open=True), default=1.0)
    p.add_argument("-o", "--out", type=output_file, default="outputs/utility.json")
"""

import argparse
import re

from ..artifacts import check_output_dir, check_output_file
from ..checks import SEED_MAX, check_integer, check_number
from ..errors import DataError

_INT = re.compile(r"^\s*[+-]?[0-9]+\s*$")


def _parse_int(text):
    if not _INT.match(str(text)):
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer")
    return int(text)


def _parse_float(text):
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _argument_error(fn, *a, **k):
    try:
        return fn(*a, **k)
    except DataError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def integer(lo=None, hi=None):
    """An integer within [lo, hi]."""
    def convert(text):
        return _argument_error(check_integer, _parse_int(text), "value", lo, hi)
    convert.__name__ = "integer"
    return convert


def number(lo=None, hi=None, lo_open=False, hi_open=False):
    """A finite number within the range (``*_open``: the bound itself excluded)."""
    def convert(text):
        return _argument_error(check_number, _parse_float(text), "value", lo, hi, lo_open,
                               hi_open)
    convert.__name__ = "number"
    return convert


def seed(text):
    """A seed: an integer 0 ... SEED_MAX."""
    value = _parse_int(text)
    if not 0 <= value <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"{text.strip()} is not a seed (an integer 0 to "
                                         f"{SEED_MAX})")
    return value


def output_file(text):
    """A file a verb will write: a regular file or a new path in a writable folder."""
    _argument_error(check_output_file, text)
    return text


def output_dir(text):
    """A folder a verb writes files into: an existing writable folder or a new path."""
    _argument_error(check_output_dir, text)
    return text


def replaced_dir(text):
    """A folder a verb replaces as a whole (a recording): not a symlink, or a new path."""
    _argument_error(check_output_dir, text, True)
    return text
