"""From a planned operator to a fold of the cloth world: the one place that decides which
fold primitive (``world.primitives``) an operator is, on a given cloth.

An operator is a cluster of demonstrated fluent changes; the cloth world folds along lines
in the garment's own frame (sleeves, halves and thirds, from a side). Two levels:

``fold_family(operators, name, state, flat)`` -- no cloth needed, so the narrator can say it of
    any plan. The kind of fold is the operator's group (``operators.groups``: ``sleeve``,
    ``half``, ``third``; None for an operator named by its fluent changes). Which way it
    folds is read from its effect *at that state* (``operators.apply``, so a state-dependent
    effect counts as it is there): the principal-axis extent it shortens the most, in
    proportion -- ``width`` (the cloth's long axis: it folds end to end) or ``height`` (its
    short axis: it folds side to side).

``choose_fold(operators, name, state, cloth, flat)`` -- the concrete primitive on a cloth. Every
    primitive of the operator's kind (all kinds for an ungrouped operator) is tried on the
    cloth: a sleeve primitive only where that sleeve is still out (the primitive says so),
    an edge fold along either garment axis from either side. Each candidate's real change
    of the principal-axis fluents (width, height, x and y symmetry), measured on the folded
    geometry (``world.measure``), is set against the operator's predicted change at
    ``state``, each fluent in units of its spread over the demonstrations' changes
    (``FluentScales.delta_std``, times the flat extent for a relative fluent). Two levels,
    as the fold is described: first its axis, then its side. The axis is read from the
    extents alone (width and height): the candidate whose extents come nearest the
    prediction names the axis, the cloth's extent that candidate shortens the most in
    proportion, and only the candidates that shorten that axis stay in (the sides of one
    axis make the same extents; a garment whose extents are far from the demonstrations',
    a long-sleeve shirt 1.1 m across, must not be folded along its other axis because the
    symmetries, whose spreads are a few hundredths, fit that one better). Among those the
    nearest on all four principal fluents wins; candidates within ``TIE`` of it are taken
    in the order of ``world.primitives.ACTION_LABELS`` (left before right, bottom -- the
    hem, nearest the robot -- before top). No candidate:
    ``NoFoldPrimitive`` (e.g. a sleeve fold on a skirt, or a third sleeve).

``flat`` (a GarmentFacts or {fluent: flat value}) is the garment's flat extents, which an
operator model with relative fluents measures width and height in (``Plan.flat``); None for
a model without relative fluents.

The primitives keep their fixed fractions (a half is 0.5, a third 1/3): the mapping picks
the demonstrated fold nearest to what the model predicts, it does not bend a fold line to
make the prediction come true; what the fold then does is what the execution measures.
"""

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..errors import DataError, ModelError
from ..operators.groups import GROUPS, in_group
from ..world.folding import FoldError
from ..world.measure import cloth_fluents
from ..world.primitives import ACTION_LABELS, primitive

# The fluents measured along the cloth's principal axes, which a fold changes directly.
PRINCIPAL_FLUENTS = ("width", "height", "x_symmetry", "y_symmetry")
AXIS_FLUENTS = ("width", "height")      # long-axis and short-axis extent
TIE = 0.05                              # mismatch (in spreads) within which candidates tie
BOTH_SLEEVES = "fold_sleeves"          # the one primitive that folds two sleeves
FAMILY_LABELS = {
    "sleeve": ("fold_left_sleeve", "fold_right_sleeve", BOTH_SLEEVES),
    "half": tuple(a for a in ACTION_LABELS if a.startswith("fold_half_")),
    "third": tuple(a for a in ACTION_LABELS if a.startswith("fold_third_")),
}
assert set(FAMILY_LABELS) == set(GROUPS)     # one family of primitives per operator group


class NoFoldPrimitive(FoldError):
    """No primitive of the cloth world can make the operator's fold on this cloth."""


def sleeves_left(cloth):
    """How many sleeves of ``cloth`` are still out to fold (0, 1 or 2): those a sleeve
    primitive can still fold."""
    n = 0
    for label in FAMILY_LABELS["sleeve"][:2]:
        try:
            primitive(label).plan(cloth)
            n += 1
        except FoldError:
            pass
    return n


def family_of_label(label):
    """The family ("sleeve", "half", "third") of a primitive label, or None (a line fold)."""
    return next((f for f, labels in FAMILY_LABELS.items() if label in labels), None)


def operator_family(name):
    """The operator's kind of fold: its group (``operators.groups``), or None."""
    return next((g for g in GROUPS if in_group(name, g)), None)


@dataclass(frozen=True)
class FoldFamily:
    """What kind of fold an operator makes at a state, without a cloth to look at."""

    operator: str
    family: str          # "sleeve", "half", "third", or None (an ungrouped operator)
    shortens: str        # "width" (long axis: end to end) or "height" (short axis: side to side)
    ratio: float         # predicted extent after / before along that axis
    change: dict         # {fluent: predicted change at the state}

    @property
    def key(self):
        """The phrasebook's key of this fold: "half:height", "sleeve:width", ..."""
        return f"{self.family}:{self.shortens}" if self.family else None


def _predicted_change(operators, name, state, flat):
    x = operators.as_state(state)
    after = np.asarray(operators.apply(x, name, flat), float)
    return x, dict(zip(operators.fluent_names, map(float, after - x)))


def fold_family(operators, name, state, flat=None):
    """The FoldFamily of operator ``name`` at ``state`` (a fluent vector or dict in the
    operators' fluents) of a garment whose flat extents are ``flat``. Needs the width and
    height fluents."""
    names = list(operators.fluent_names)
    missing = [n for n in AXIS_FLUENTS if n not in names]
    if missing:
        raise ModelError(f"the fold mapping reads the principal-axis extents {missing}, "
                         "which the operator model does not have")
    x, change = _predicted_change(operators, name, state, flat)
    rel = {}
    for n in AXIS_FLUENTS:
        before = float(x[names.index(n)])
        rel[n] = change[n] / before if before > 0 else 0.0
    axis = min(AXIS_FLUENTS, key=lambda n: (rel[n], AXIS_FLUENTS.index(n)))
    return FoldFamily(name, operator_family(name), axis, 1.0 + rel[axis], change)


@dataclass(frozen=True)
class FoldChoice:
    """The primitive chosen for an operator on a cloth, and why."""

    operator: str
    label: str                  # the primitive's label, e.g. "fold_half_v_from_left"
    primitive: object           # the world primitive (SleeveFold, EdgeFold)
    action: object              # its FoldAction planned on the cloth
    family: FoldFamily          # the operator's kind and axis at the state
    predicted_change: dict      # {fluent: change} the operator predicts (principal fluents)
    primitive_change: dict      # {fluent: change} the primitive makes, measured on the cloth
    mismatch: float             # RMS difference of the two, in spreads of each fluent
    candidates: list = field(default_factory=list)   # [{label, mismatch, extent_mismatch,
    #                                                    shortens} or {label, rejected}]

    def to_dict(self):
        return {"operator": self.operator, "primitive": self.label,
                "primitive_family": family_of_label(self.label),
                "operator_family": self.family.family, "shortens": self.family.shortens,
                "predicted_ratio": round(self.family.ratio, 5),
                "predicted_change": _rounded(self.predicted_change),
                "primitive_change": _rounded(self.primitive_change),
                "mismatch": round(self.mismatch, 5), "candidates": self.candidates,
                "action": self.action.to_dict()}


def _rounded(d):
    return {k: round(float(v), 6) for k, v in d.items()}


class _Scored(NamedTuple):
    """One candidate primitive, scored against the operator's predicted change."""
    mismatch: float          # RMS over the principal fluents, in spreads
    order: int               # its place in ACTION_LABELS (ties)
    label: str
    primitive: object
    action: object
    made: dict               # {fluent: change} measured on the cloth
    extent_mismatch: float   # RMS over width and height alone
    shortens: str            # the extent it shortens most, in proportion


def _rms(values):
    z = np.array(list(values), float)
    return float(np.sqrt(np.mean(z * z)))


def _shortens(made, before):
    """The principal-axis extent (``AXIS_FLUENTS``) a change ``made`` to the measured fluents
    ``before`` shortens the most, in proportion (ties: width)."""
    rel = {n: made[n] / before[n] if before[n] > 0 else 0.0 for n in AXIS_FLUENTS}
    return min(AXIS_FLUENTS, key=lambda n: (rel[n], AXIS_FLUENTS.index(n)))


def _candidate_labels(family):
    if family is None:
        return [a for f in FAMILY_LABELS for a in FAMILY_LABELS[f]]
    return list(FAMILY_LABELS[family])


def choose_fold(operators, name, state, cloth, flat=None, measure=cloth_fluents):
    """The FoldChoice for operator ``name`` at the fluent ``state`` on ``cloth`` (see the
    module docstring), ``flat`` the garment's flat extents; ``NoFoldPrimitive`` when no
    primitive of its kind can be made. ``measure``: the cloth's fluents (default: measured
    on its geometry)."""
    fam = fold_family(operators, name, state, flat)
    names = list(operators.fluent_names)
    used = [n for n in PRINCIPAL_FLUENTS if n in names]
    # the spreads in table units: relative fluents' are per flat extent (body reference)
    spread = dict(zip(names, operators.scales.nonzero("delta_std")
                      * operators.operator(name).divisor(flat)))
    before = measure(cloth)
    missing = [n for n in used if n not in before]
    if missing:
        raise DataError(f"the cloth's measured fluents lack {missing}")
    predicted = {n: fam.change[n] for n in used}
    scored, rejected = [], []
    for order, label in enumerate(_candidate_labels(fam.family)):
        prim = primitive(label)
        try:
            action = prim.plan(cloth)
            after = measure(action.apply(cloth))
        except FoldError as exc:
            rejected.append({"label": label, "rejected": " ".join(str(exc).split())})
            continue
        made = {n: float(after[n] - before[n]) for n in used}
        z = {n: (made[n] - predicted[n]) / spread[n] for n in used}
        scored.append(_Scored(_rms(z.values()), order, label, prim, action, made,
                              _rms(z[n] for n in AXIS_FLUENTS), _shortens(made, before)))
    if not scored:
        why = "; ".join(f"{r['label']}: {r['rejected']}" for r in rejected)
        kind = f"{fam.family} fold" if fam.family else "fold"
        raise NoFoldPrimitive(f"no {kind} of the cloth world can make {name} on this "
                              f"{cloth.garment.kind} ({why})")
    # the axis first, from the extents; then the side, from all the principal fluents
    axis = min(scored, key=lambda s: (s.extent_mismatch, s.order)).shortens
    same_axis = [s for s in scored if s.shortens == axis]
    best = min(s.mismatch for s in same_axis)
    won = min((s for s in same_axis if s.mismatch <= best + TIE), key=lambda s: s.order)
    candidates = [{"label": s.label, "mismatch": round(s.mismatch, 5),
                   "extent_mismatch": round(s.extent_mismatch, 5), "shortens": s.shortens}
                  for s in scored] + rejected
    return FoldChoice(name, won.label, won.primitive, won.action, fam, predicted, won.made,
                      won.mismatch, candidates)
