"""Helpers shared by the CLI verbs: JSON output, state parsing, progress."""

import json
import sys

import numpy as np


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


def format_table(headers, rows, floatfmt="{:.3f}"):
    """A plain-text table with right-aligned numeric columns."""
    cells = [[floatfmt.format(c) if isinstance(c, (float, np.floating)) else str(c) for c in r]
             for r in rows]
    widths = [max(len(str(h)), *(len(r[i]) for r in cells)) if cells else len(str(h))
              for i, h in enumerate(headers)]
    line = "  ".join(str(h).rjust(w) for h, w in zip(headers, widths))
    out = [line, "  ".join("-" * w for w in widths)]
    out += ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in cells]
    return "\n".join(out)
