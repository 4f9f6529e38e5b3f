"""Plans stay where people fold: the support of the demonstrated states and the smallest
gain a step must make.

Support. The operators are learned from demonstrated states; beyond them the effects are
extrapolations and the utility is flat (each lambda is constant past its training range),
so a plan that folds a 0.66 m wide cloth to 2 mm, or stacks a hundred layers, looks free.
``support_bounds`` keeps every state a plan makes within the range of the training key
frames on the length fluents (thickness, width, height; width and height relative to the
garment's flat extents, as the operators measure them), widened on each side by
``margin`` (``SUPPORT_MARGIN``, 10%) of that range. The planner's ``support_margin=None``
lifts the limit, for a user who asks.

Floor. Relative bounds alone let a large garment's cloth shrink to what is a sliver in
metres (the Kinect cloth, 0.66 m wide, folded in half three times), and a small one's
never reach what people make. ``support_floor`` adds an absolute floor on the extents (the
relative fluents, width and height): the smallest value any training key frame shows, in
the table's units (0.146 m wide, 0.121 m high on the bundled data). No margin widens it:
it is the narrowest cloth people folded to. The planner merges it into the state bounds
(no fold makes an extent narrower); ``support_margin=None`` lifts it with the support.

User floor. The data's floor is what people did (they start 13 of 152 training folds on
cloth under 0.15 m across); a user may ask for more. ``extent_floor`` merges a user's
``min_extent`` (metres, on every extent) into the data's floor: per extent the higher of
the two holds, and it says whose it is ("user" or "demonstrations"). A user's floor is
also a precondition of every fold on the state it starts from (``start_floor``): no fold
on cloth narrower than asked, even where the camera saw a fold fall short of the
prediction, or where an operator's predicted effect leaves that extent as it is or widens
it. (The data's floor is not: the closed loop's last folds start, a few times in 150, on
cloth the camera sees under it, and stopping there costs more utility than the fold
does.) A user floor holds even when the support is lifted (``support_margin=None``): the
user asked for it. It never lowers the data's floor; to fold below that, lift the
support.

Minimum gain. Each demonstrated step gains utility; ``min_step_gain`` is half the 5th
percentile of the training demonstrations' step gains (``GAIN_QUANTILE``, ``GAIN_SHARE``):
a planned step must gain at least that, and plans whose scores are within it of the best
count as equally good, so the shorter one wins.
"""

import numpy as np

from ..checks import check_number
from ..errors import ModelError
from .space import physical_bounds

SUPPORT_MARGIN = 0.1
GAIN_QUANTILE = 0.05
GAIN_SHARE = 0.5


def support_bounds(operators, margin=SUPPORT_MARGIN):
    """{fluent: (lo, hi)} in the operators' model coordinates: the demonstrated key frames'
    range on the length fluents, widened by ``margin`` of it; {} if ``margin`` is None or
    the model does not record its demonstrations' support (version-1 files)."""
    demo = operators.demonstrations
    if margin is None or "support_min" not in demo:
        return {}
    if not (np.isfinite(margin) and margin >= 0):
        raise ModelError(f"support_margin must be a number >= 0 or None, got {margin!r}")
    lo, hi = np.asarray(demo["support_min"], float), np.asarray(demo["support_max"], float)
    names = list(operators.fluent_names)
    out = {}
    for n in physical_bounds(names, getattr(operators, "units", None)):
        j = names.index(n)
        pad = margin * (hi[j] - lo[j])
        out[n] = (float(max(lo[j] - pad, 0.0)), float(hi[j] + pad))
    return out


def support_floor(operators, margin=SUPPORT_MARGIN):
    """{fluent: lo} in the table's units: the smallest value of each relative fluent (the
    garment's extents) over the training key frames; {} if ``margin`` is None (no support
    limit) or the model does not record them (version-1 files, or before ``extent_min``)."""
    demo = operators.demonstrations
    if margin is None or "extent_min" not in demo:
        return {}
    names = list(operators.fluent_names)
    return {n: float(demo["extent_min"][names.index(n)])
            for n in operators.scales.relative_fluents}


def extent_floor(operators, margin=SUPPORT_MARGIN, min_extent=None):
    """(floor {fluent: lo}, sources {fluent: "user" | "demonstrations"}): the data's floor
    (``support_floor``) raised to ``min_extent`` (metres, None: no user floor) on every
    extent (relative fluent), each labelled with whose value holds (a tie is the
    user's: it holds whatever the data say)."""
    data = support_floor(operators, margin)
    if min_extent is None:
        return data, {n: "demonstrations" for n in data}
    min_extent = check_number(min_extent, "min_extent (metres)", 0, error=ModelError)
    floor, source = {}, {}
    for n in operators.scales.relative_fluents:
        d = data.get(n)
        if d is not None and d > float(min_extent):
            floor[n], source[n] = d, "demonstrations"
        else:
            floor[n], source[n] = float(min_extent), "user"
    return floor, source


def start_floor(operators, min_extent=None):
    """{fluent: min_extent} on every extent (relative fluent): the least value a fold may
    start at, the user's floor; {} without one."""
    if min_extent is None:
        return {}
    min_extent = check_number(min_extent, "min_extent (metres)", 0, error=ModelError)
    return {n: min_extent for n in operators.scales.relative_fluents}


def with_floor(bounds, floor):
    """The state bounds {fluent: (lo, hi)} with each ``floor`` {fluent: lo} raising its lo."""
    out = dict(bounds)
    for n, lo in floor.items():
        a, b = out.get(n, (-np.inf, np.inf))
        out[n] = (max(float(a), float(lo)), float(b))
    return out


def step_gains(utility_of, table, videos):
    """The utility gain of every step of the ``videos`` of ``table``."""
    sub = table.select_fluents(utility_of.fluent_names)
    gains = []
    for v in videos:
        U = utility_of(sub.values[sub.rows_of(int(v))])
        gains.extend(np.diff(U).tolist())
    return np.array(gains)


def min_step_gain(utility_of, table, videos):
    """``GAIN_SHARE`` x the ``GAIN_QUANTILE`` quantile of the demonstrated step gains (0 if
    the demonstrations have no steps or that quantile is not positive)."""
    g = step_gains(utility_of, table, videos)
    if not len(g):
        return 0.0
    return float(max(GAIN_SHARE * np.quantile(g, GAIN_QUANTILE), 0.0))
