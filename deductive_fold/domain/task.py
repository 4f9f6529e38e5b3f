"""The start and the goal of a folding task, from what a person writes.

    start = start_state(table, operators, "31:0")                 # a state of the data
    start = start_state(table, operators, "rec/")   # or TABLE.dat:V:F, a cloud (sources.py)
    start = start_state(table, operators, fluents=["width=0.6", "height=0.5"],
                        utility=utility)   # only the fluents the models read
    start = start_state(table, operators)     # the first held-out video's initial state
    box, label = parse_goal(["width=0.1:0.3", "height=0.2"], operators, table)
    box, label = parse_goal(["31:27"], operators, table)         # a box around a state
    box, label = parse_goal(None, operators, table, start.ref)   # around its video's end

A start is a source of ``sources.py`` (a key frame ``V:F`` of the table, ``TABLE.dat:V:F``,
a recording directory, a point cloud), or a fluent vector: its values in the model's fluent
order, or ``NAME=VALUE`` for the fluents the models read (``model_fluents``: the utility's
selected fluents and every fluent an operator's precondition or effect reads); a fluent no
model reads may be left out and takes the demonstrations' mean start value, which changes
nothing the planner decides. A goal is one state ``V:F`` (the box of
``goal_box`` around it), or ``NAME=LO:HI`` bounds and ``NAME=VALUE`` targets (a target
gets the box of ``goal_box`` on its fluent, around the demonstrations' mean final state).
Errors are ``DataError``s that start with ``what`` (the option the text came from).
"""

import math
from typing import NamedTuple

from ..errors import DataError
from ..table import parse_fluent_vector, parse_state_ref
from .problem import GOAL_TOLERANCE, GoalBox, goal_box, state_of_video


class Start(NamedTuple):
    """An initial state: the fluent vector (the operators' fluent order), a label for
    people ("31:0" or "given fluents"), the (video, frame) it is, if it is one, and the
    table that key frame belongs to."""
    fluents: object
    label: str
    ref: tuple = None
    table: object = None


def model_fluents(operators, utility=None):
    """The fluents the models read, in the operators' order: the utility's selected
    fluents, every operator's relevant fluents (its precondition), the fluents a
    state-dependent effect reads and those measured relative to the garment's flat size."""
    names = list(operators.fluent_names)
    used = set(getattr(utility, "selected_", None) or []) if utility is not None else set()
    used |= set(getattr(operators, "relative_fluents", None) or [])
    for op in operators:
        used |= set(op.relevant_fluents)
        slope = getattr(op, "effect_slope", None)
        if slope is not None:
            used |= {n for n, b in zip(names, slope) if b}
        if hasattr(op, "cross_terms"):      # a paired law reads the partner's value, a
            used |= {names[k] for _, k, _ in op.cross_terms()}   # law in all fluents others
    return [n for n in names if n in used]


def _readers(name, operators, utility):
    who = ["the utility"] if utility is not None and name in (utility.selected_ or []) else []
    return who + [op.name for op in operators if name in op.relevant_fluents]


def given_fluents(tokens, operators, utility=None, what="fluent vector"):
    """The fluent vector of ``tokens``: every fluent in order, or ``NAME=VALUE`` for (at
    least) each fluent the models read; the others take the mean start value of the
    demonstrated transitions. A DataError names what is missing and who reads it."""
    tokens = [str(t) for t in tokens]
    names = list(operators.fluent_names)
    if not any("=" in t for t in tokens):
        return parse_fluent_vector(tokens, names, what)
    bad = [t for t in tokens if "=" not in t]
    if bad:
        raise DataError(f"{what}: {bad[0]!r} is not NAME=VALUE (give every fluent as "
                        "NAME=VALUE, or all values in order)")
    given = dict(t.partition("=")[::2] for t in tokens)
    unknown = [k for k in given if k not in names]
    if unknown:
        raise DataError(f"{what}: unknown fluent {unknown[0]!r} (the model has "
                        f"{', '.join(names)})")
    needed = model_fluents(operators, utility)
    missing = [n for n in needed if n not in given]
    if missing:
        readers = list(dict.fromkeys(r for n in missing for r in _readers(n, operators,
                                                                             utility)))
        rest = ("; the fluents no model reads may be left out" if len(needed) < len(names)
                else "")
        raise DataError(f"{what}: missing {', '.join(missing)} (read by "
                        f"{', '.join(readers) or 'the models'}){rest}")
    mean = operators.features["start_mean"]
    full = [given[n] if n in given else repr(float(mean[j])) for j, n in enumerate(names)]
    return parse_fluent_vector(full, names, what)


def held_out_start(table, operators):
    """(video, frame) of the first key frame of the first video of ``table`` that the
    operators were not trained on (of its first video if they saw them all)."""
    seen = {int(v) for v in operators.training.get("videos", [])}
    held = [v for v in table.video_ids() if v not in seen] or table.video_ids()
    return held[0], int(table.frames[table.rows_of(held[0])[0]])


def start_state(table, operators, ref=None, fluents=None, what=("start", "fluent vector"),
                utility=None):
    """The Start of ``ref`` (a source of ``sources.py``: "V:F" of ``table``,
    "TABLE.dat:V:F", a recording directory, a cloud file), of ``fluents`` (tokens of a
    fluent vector, see ``given_fluents``; ``utility`` says which fluents it reads) or, given
    neither, ``held_out_start``. ``what``: the names of the two inputs, for messages."""
    from .sources import state_source

    if ref is not None and fluents is not None:
        raise DataError(f"give at most one of {what[0]} V:F and {what[1]}")
    if fluents is not None:
        return Start(given_fluents(fluents, operators, utility, what[1]), "given fluents")
    if ref is not None:
        return Start(*state_source(ref, table, operators, what[0]))
    at = held_out_start(table, operators)
    return Start(state_of_video(table, at, operators), f"{at[0]}:{at[1]}", at, table)


def _number(text, what):
    try:
        v = float(text)
    except ValueError:
        raise DataError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise DataError(f"{what}: {text!r} is not finite")
    return v


def parse_goal(tokens, operators, table, start_ref=None, tolerance=GOAL_TOLERANCE,
               fluents="agreeing", what="goal"):
    """(GoalBox, label) of goal ``tokens`` (see the module docstring). Without tokens, the
    box around the final state of the video of ``start_ref``. ``fluents``: which fluents
    a box around a state constrains (``problem.goal_fluents``); ``tolerance``: its
    half-width in std of the demonstrations' final states."""
    names = list(operators.fluent_names)
    missing = [n for n in names if n not in table.fluent_names]
    if missing:
        raise DataError(f"table lacks the operator model's fluents {missing}", table.source)
    sub = table.select_fluents(names)
    if not tokens:
        if start_ref is None:
            raise DataError(f"{what} is needed when the initial state is a fluent vector")
        rows = sub.rows_of(start_ref[0])
        return (goal_box(operators, sub.values[rows[-1]], tolerance, fluents),
                f"{start_ref[0]}:{int(sub.frames[rows[-1]])}")
    if len(tokens) == 1 and "=" not in tokens[0]:
        ref = parse_state_ref(tokens[0], what)
        return goal_box(operators, sub.state(ref), tolerance, fluents), f"{ref[0]}:{ref[1]}"
    bounds, targets = {}, {}
    for tok in tokens:
        name, eq, val = tok.partition("=")
        if not eq:
            raise DataError(f"{what}: {tok!r} is not NAME=LO:HI or NAME=VALUE (or one V:F)")
        if name not in names:
            raise DataError(f"{what}: unknown fluent {name!r} (known: {', '.join(names)})")
        if ":" in val.lstrip("-"):
            i = val.index(":", 1)
            lo, hi = _number(val[:i], f"{what} {name}"), _number(val[i + 1:], f"{what} {name}")
            if lo > hi:
                raise DataError(f"{what} {name}: lower bound {lo} exceeds upper bound {hi}")
            bounds[name] = (lo, hi)
        else:
            targets[name] = _number(val, f"{what} {name}")
    if targets:
        x = operators.demonstrations["final_mean"].copy()
        for n, v in targets.items():
            x[names.index(n)] = v
        bounds.update(goal_box(operators, x, tolerance, list(targets)).bounds)
    return GoalBox(bounds, note="given bounds"), "given bounds"


def garment_of_start(table, start, sleeves=2):
    """The GarmentFacts of a Start's garment: from the first key frame of its video (where
    the garment lies flat) when it is a ``V:F`` of ``table``, else None (the planner then
    takes the start itself as the flat garment)."""
    from .garment import GarmentFacts

    if start.ref is None or table is None:
        return None
    rows = table.rows_of(int(start.ref[0]))
    first = dict(zip(table.fluent_names, table.values[rows[0]].tolist()))
    return GarmentFacts.from_state(first, sleeves=sleeves,
                                   source=f"first key frame of video {int(start.ref[0])}")
