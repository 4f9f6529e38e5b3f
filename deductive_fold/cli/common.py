"""Helpers shared by the CLI verbs: the --json flag and JSON output."""

import json
import sys

import numpy as np

# Exit codes (until one convention for every verb, issue 14): 2 is bad usage or input
# (``main`` turns every DeductiveFoldError into one line and 2); EXIT_NO_PLAN says that no
# plan exists from the given or observed state.
EXIT_INPUT = 2
EXIT_NO_PLAN = 3


def add_json_flag(parser):
    parser.add_argument("--json", action="store_true", help="print machine-readable JSON")


def _default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"cannot serialise {type(o).__name__}")


def emit(args, text, data):
    """Print ``data`` as JSON under ``--json``, otherwise the human ``text``."""
    if getattr(args, "json", False):
        json.dump(data, sys.stdout, indent=2, default=_default)
        sys.stdout.write("\n")
    else:
        print(text)


def add_figure_args(parser):
    """--format and --dpi of a verb that writes figures."""
    from ..plotting import DPI, DPI_RANGE, FORMATS
    from .options import number

    parser.add_argument("--format", choices=list(FORMATS),
                        help="figure format (default: from the file's suffix, else png)")
    parser.add_argument("--dpi", type=number(*DPI_RANGE), default=DPI,
                        help="resolution of raster output (default %(default)g)")


def figure_kwargs(args):
    return {"fmt": args.format, "dpi": args.dpi}
