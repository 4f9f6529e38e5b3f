"""Action labels, for naming and judging operators only (the learner never clusters on them).

The fluents do not change under mirroring: a fold from the left and the same fold from the
right give the same width, height, thickness, symmetries and Hu moments (all are invariant
to reflecting the mask). So left/right and top/bottom variants of a fold cannot be told
apart from fluents, and ``mirror_merged`` folds them into one label:
``fold_left_sleeve``/``fold_right_sleeve`` -> ``fold_sleeve``,
``fold_half_h_from_bottom``/``fold_half_h_from_top`` -> ``fold_half_h``, and so on.
"""

import re
from collections import Counter

_SIDE = re.compile(r"_(?:left|right|top|bottom)(?=_|$)")
_FROM = re.compile(r"_from(?=_|$)")


def mirror_merged(label):
    """The label with its side (left, right, top, bottom) removed; None stays None."""
    if label is None:
        return None
    out = _FROM.sub("", _SIDE.sub("", str(label)))
    return re.sub(r"__+", "_", out).strip("_")


def majority(labels):
    """Most common non-None label (ties: alphabetical), or None."""
    counts = Counter(x for x in labels if x is not None)
    if not counts:
        return None
    top = max(counts.values())
    return sorted(k for k, v in counts.items() if v == top)[0]
