"""Plain-text formatting shared by the library's reports, the demo and the CLI.

Ground floor: imports nothing of the package, so every layer may use it.
"""

import numpy as np


def format_table(headers, rows, floatfmt="{:.3f}"):
    """A plain-text table with right-aligned columns; floats formatted with ``floatfmt``."""
    cells = [[floatfmt.format(c) if isinstance(c, (float, np.floating)) else str(c) for c in r]
             for r in rows]
    widths = [max(len(str(h)), *(len(r[i]) for r in cells)) if cells else len(str(h))
              for i, h in enumerate(headers)]
    line = "  ".join(str(h).rjust(w) for h, w in zip(headers, widths))
    out = [line, "  ".join("-" * w for w in widths)]
    out += ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in cells]
    return "\n".join(out)


def indent(lines, prefix="     "):
    """Each line of ``lines`` (strings that may hold newlines) with ``prefix`` in front."""
    return [prefix + y for x in lines for y in str(x).split("\n")]
