"""Operator effects refined by the robot's own experience: an explicit extension.

The default operator model learns everything from the people's videos. In the cloth world
its folds do not do exactly what the videos' folds did (a sleeve fold there shortens the
garment more than a person's did; a fold in half halves more exactly), so the gains it
predicts are off by a bias the robot can measure on its own folds. ``refine_effects`` keeps
the model as the videos made it -- its operators, their members, precondition regions,
masks, occurrence limits and scales -- and refits only each operator's effect, per fluent
``dF = intercept + slope * F`` in model coordinates, from the transitions the robot made
itself (``Experience``: the operator it planned, the fluents observed before and after, the
garment's flat extents), with the same cross-validated ridge as the videos' effects
(``effects.fit_effects``, whole garments held out instead of whole videos).

(Keeping the videos' law per fluent where its held-out error of the fluent's change is the
smaller one was tried: it made the predicted gains worse, as errors that are small one
fluent at a time add up in the gain.)

An operator with fewer than ``min_members`` experienced transitions, or from fewer than
``min_garments`` garments, keeps the videos' effect. The refined model says so in its
``training["effects"]`` and in each refined operator's notes; a refined operator's spread
(``effect_std``) is that of the residuals of its refitted law, what the law leaves
unexplained and the closed loop tolerates of an observation; the experience must come from
garments (kinds, seeds) other than those it is then judged on.

    exp = execute.experience.from_executions(executions, operators)   # an Experience
    refined = refine_effects(operators, exp)

``regimes=True`` also lets an operator's effect split in two parts of the state, a law each
(``effects.fit_regimes``: height against a multiple of width, e.g. a strip folded lengthwise
against a sheet), where cross-validation over whole garments, by the error of the gain the
utility predicts, beats the one law (``Operator.regime``; the PDDL makes each part its own
action, ``domain.problem``), by one standard error of its per-fold differences too. Held
out by whole garments (``benchmarks/effect_laws.py``, the split chosen inside each fold)
the split laws predict the gains no better than one law (the README's table of law
families has the figures).

``partners=True`` (the default of ``refine_by_experience`` and ``operators refine``;
``--no-paired`` turns it off) lets a fluent's law read its partner axis too
(``effects.fit_effects_paired``: width with height, x with y symmetry), where
cross-validation over the garments beats its own law. An operator takes a split or paired
laws, not both (a part of a split reads its fluents' own values): where it could take
either, the paired law is cross-validated on the split's folds and by the split's error
(``effects.cv_error_paired``), and the paired law replaces the split only where it beats
it as the split beat the one law, by 2% and one standard error of the per-fold
differences (``effects.beats_held_out``); on a tie the split stays. The operator's
``effect_selection["split_or_paired"]`` records both errors. (Until 25 December a kept
split always won: on twice the training garments it took ``fold_half_h`` from the paired
law, whose held-out error of the gain was 0.237 against the split's 0.284, and the closed
loop's per-step r from 0.74 to 0.70. Giving a tie to the paired law instead cost 0.03-0.04
of r on the benchmark's garments and on 35 others: README, "Laws of the fluents".) Held out
by whole garments, on the experience of the model before it, the paired law predicted the
gains best of every law family (r 0.86, MAE 0.21 against one law's 0.78, 0.26; gradient
boosting on the gain 0.83, 0.24), on the experience gathered with it second to a ridge on
all twelve fluents (0.77, 0.24 against 0.81, 0.23; ``benchmarks/effect_laws.py``); in the
faithfulness benchmark's closed loop it took the per-step r from 0.75 to 0.82, the MAE
from 0.28 to 0.24.

``dense=True`` (the default of ``refine_by_experience`` and ``operators refine`` since the
fifth stop of 25 December; ``--no-all-fluents`` turns it off) lets a fluent's law read
every fluent's start value (``effects.fit_effects_dense``), where cross-validation over
the garments beats the law the fluent has; not a sleeve fold's. It takes the paired law's
place in the contest with a split. On the faithfulness benchmark it took the closed
loop's per-step r from 0.77 to 0.86 and the MAE from 0.25 to 0.22 (README, "Laws in every
fluent").

A sleeve fold's change in the experience is its law plus the garment's sleeve extra
(``Experience.extra``), which the model the experience was seen with solved from its own
sleeve laws; the law is refitted on the change less that extra, and the refined model
predicts with the same extras: it keeps that model's ``FluentScales.sleeve_response``
(``sleeve_response_fixed``, saved in its file) instead of solving them anew from the
refitted laws (which over-predicted both sleeve folds, fold_sleeve_2 by 0.27 of gain a fold).
"""

from dataclasses import dataclass, replace

import numpy as np

from ..errors import DataError
from .effects import (
    MIN_MEMBERS,
    beats_held_out,
    coupling_term,
    cv_error_paired,
    fit_effects,
    fit_effects_dense,
    fit_effects_paired,
    fit_regimes,
    partner_values,
)
from .model import REGIME_PARTS, THRESHOLD_DIGITS, OperatorModel, Regime, RegimePart

MIN_GARMENTS = 4


@dataclass
class Experience:
    """Transitions the robot made: per transition its operator, the state before and the
    change (table units, (n, m)), the divisor into model coordinates (the garment's flat
    extents of relative fluents, or body references, 1 elsewhere, (n, m)), the garment it
    was made on, and the sleeve extra its fold changes besides the learned change
    (``Operator.extra``, table units; None: 0 everywhere): a change in model coordinates
    is ``(delta - extra) / divisor``."""
    fluent_names: list
    operators: list
    start: np.ndarray
    delta: np.ndarray
    divisor: np.ndarray
    garments: list
    extra: np.ndarray = None

    def __post_init__(self):
        if self.extra is None:
            self.extra = np.zeros_like(np.asarray(self.divisor, float))

    @property
    def learned_delta(self):
        """(n, m) the part of each change an operator's law is to explain (table units):
        the change less its sleeve extra."""
        return self.delta - self.extra

    def __len__(self):
        return len(self.operators)

    def summary(self):
        return {"transitions": len(self), "garments": len(set(self.garments)),
                "per_operator": {o: self.operators.count(o) for o in sorted(set(self.operators))}}


def refine_effects(model, experience, min_members=MIN_MEMBERS, min_garments=MIN_GARMENTS,
                   source="cloth-world experience", regimes=False, utility=None,
                   partners=False, dense=False):
    """A copy of ``model`` whose operators' effects are refitted on ``experience`` (see the
    module docstring); ``source`` says where the experience comes from.

    ``regimes``: also try a regime split of each operator's effect (``effects.fit_regimes``:
    a linear law on each side of one linear condition, kept where cross-validation over
    whole garments beats the one law), judged by the error of the predicted utility when
    ``utility`` (a callable: utility of (n, m) states in table units) is given, else by the
    fluents' changes.

    ``partners``: each fluent of a pair (width and height, x and y symmetry) may read its
    partner's start value too (``effects.fit_effects_paired``), where cross-validation over
    the garments says so; not a sleeve fold's (its laws compose to the garment's body,
    ``FluentScales.sleeve_response``, one fluent at a time). Where an operator could take
    a split or paired laws, the paired law replaces the split only where it beats it held
    out (the module docstring).

    ``dense``: a fluent's law may read every fluent's start value
    (``effects.fit_effects_dense``), where cross-validation over the garments says it
    beats the law the fluent has; not a sleeve fold's. It takes the paired law's place in
    the contest with a split."""
    if list(experience.fluent_names) != list(model.fluent_names):
        raise DataError("the experience's fluents are not the operator model's")
    ops = np.asarray(experience.operators)
    unknown = sorted(set(ops) - set(model.names))
    if unknown:
        raise DataError(f"the experience has transitions of operators the model does not "
                        f"know: {', '.join(unknown)}")
    refined, kept, operators = [], [], []
    for op in model.operators:
        idx = np.flatnonzero(ops == op.name)
        groups = np.asarray(experience.garments)[idx]
        n_g = len(set(groups))
        if len(idx) < min_members or n_g < min_garments:
            kept.append(f"{op.name} ({len(idx)} transitions on {n_g} garments)")
            operators.append(op)
            continue
        S = experience.start[idx] / experience.divisor[idx]
        D = experience.learned_delta[idx] / experience.divisor[idx]
        own = fit_effects(S, D, groups, model.fluent_names, min_members, min_garments)
        intercept, slope, selection = own
        cross = coupling = None
        P = partner_values(experience.start[idx], experience.divisor[idx], model.fluent_names)
        if partners and not op.folds_sleeve:
            intercept, slope, cross, selection = fit_effects_paired(
                S, D, P, groups, model.fluent_names, min_members, min_garments)
        if dense and not op.folds_sleeve:
            intercept, slope, cross, coupling, selection = fit_effects_dense(
                experience.start[idx], experience.divisor[idx], D, groups,
                model.fluent_names, (intercept, slope, cross, selection), min_members,
                min_garments)
        reads = (cross is not None and np.any(cross)) or (coupling is not None
                                                           and np.any(coupling))
        regime, contest = None, None
        if regimes:
            regime, score = _regime(model, experience, idx, S, D, groups, min_members,
                                    min_garments, utility)
        if regime is not None and reads:
            # a split or the paired law: the paired law replaces the split only where it
            # beats it held out as the split beat the one law, on the same folds, by the
            # same error (that of the gain where the utility is given); a tie keeps the split
            paired_folds = cv_error_paired(experience.start[idx], experience.divisor[idx], D,
                                           groups, model.fluent_names, score, min_members,
                                           min_garments, dense=dense, paired=partners)
            replaced, why, se = beats_held_out(regime.report["cv_folds"], paired_folds)
            contest = {"cv_error_split": float(regime.report["cv_error"]),
                       "cv_error_paired": float(paired_folds.sum()), "standard_error": se,
                       "kept": "paired" if replaced else "split" + (f" ({why})" if why else ""),
                       "candidate": "all fluents" if dense else "paired"}
            if replaced:
                regime = None
        if regime is not None and (cross is not None or coupling is not None):
            # the split's parts read their own values only: its one law does too
            (intercept, slope, selection), cross, coupling = own, None, None
        selection = {**selection, "source": source, "transitions": int(len(idx)),
                     "garments": n_g, "std": "of the residuals of the refitted law"}
        if regimes:
            selection["regime"] = "split: " + regime.describe() if regime else "none"
        if contest is not None:
            selection["split_or_paired"] = contest
        # the spread is what the law leaves unexplained (the closed loop's tolerance of an
        # observation): of the residuals, not of the changes, which the law partly explains
        a, b = intercept, slope
        if regime is not None:
            k = _parts(regime, experience, idx, model)
            a = np.array([p.intercept for p in regime.parts])[k]
            b = np.array([p.slope for p in regime.parts])[k]
        residual = D - (a + b * S)
        if cross is not None:
            residual = residual - cross * np.nan_to_num(P)
        if coupling is not None:
            residual = residual - coupling_term(coupling, experience.start[idx],
                                                experience.divisor[idx])
        operators.append(replace(op, effect_intercept=intercept, effect_slope=slope,
                                 effect_partner=cross, effect_coupling=coupling,
                                 regime=regime, effect_mean=D.mean(0),
                                 effect_std=residual.std(0),
                                 effect_selection=selection,
                                 notes=list(op.notes) + [f"effect refitted on {len(idx)} "
                                                         f"transitions of {n_g} garments "
                                                         f"({source})"]))
        refined.append(op.name)
    doc = model.to_dict()
    training = dict(model.training)
    training["effects"] = {"source": source, "refined": refined, "kept_from_videos": kept,
                           "regimes": {op.name: op.regime.describe() for op in operators
                                       if op.regime is not None} if regimes else None,
                           "paired": sorted(op.name for op in operators
                                            if np.any(op.effect_partner)) if partners
                           else None,
                           "all_fluents": sorted(op.name for op in operators
                                                 if np.any(op.effect_coupling)) if dense
                           else None,
                           **experience.summary(), "min_members": int(min_members),
                           "min_garments": int(min_garments)}
    # the sleeve laws were fitted on the changes less the extras ``model``'s response gave
    # the experience (``Experience.extra``): the refined model predicts with those extras,
    # not with the ones its own laws would solve for (a t-shirt's height then fell 3.5 cm
    # short of, or beyond, what the fits say)
    scales = model.scales
    if scales.sleeve_response is not None:
        scales = replace(scales, sleeve_response_fixed=True)
        operators = [replace(op, scales=scales) for op in operators]
    return OperatorModel(units=model.units, scales=scales, epsilon=model.epsilon,
                         operators=operators, features=model.features,
                         selection=model.selection, demonstrations=model.demonstrations,
                         training=training, hyperparameters=model.hyperparameters,
                         notes=list(doc["notes"]) + [f"effects refined on {source}: "
                                                     + (", ".join(refined) or "none")])


def _parts(regime, experience, idx, model):
    """The regime part (0 lo, 1 hi) of each of the transitions ``idx``."""
    return regime.above(experience.start[idx], experience.divisor[idx],
                        list(model.fluent_names)).astype(int)


def _regime(model, experience, idx, S, D, groups, min_members, min_garments, utility):
    """(the Regime of one operator's transitions ``idx`` or None, ``effects.fit_regimes``;
    the score it was judged by, None: the fluents' changes)."""
    names = list(model.fluent_names)
    start, div = experience.start[idx], experience.divisor[idx]
    extra = experience.extra[idx]
    score = None
    if utility is not None:
        actual = utility(start + D * div + extra)

        def score(rows, predicted):
            return np.abs(utility(start[rows] + predicted * div[rows] + extra[rows])
                          - actual[rows])
    split, report = fit_regimes(start, div, D, groups, names, score=score,
                                min_members=min_members, min_videos=min_garments)
    if split is None:
        return None, score
    t = round(float(split["threshold"]), THRESHOLD_DIGITS)
    above = Regime(split["fluent"], split["over"], t, ()).above(start, div, names)
    parts = []
    for name, side in zip(REGIME_PARTS, (False, True)):
        rows = np.flatnonzero(above == side)
        a, b, sel = fit_effects(S[rows], D[rows], groups[rows], names, min_members,
                                min_garments)
        parts.append(RegimePart(name, a, b, (D[rows] - (a + b * S[rows])).std(0),
                                len(rows), sel))
    return Regime(split["fluent"], split["over"], t, tuple(parts),
                  {"cv_error": split["cv_error"], "cv_error_unsplit": split["cv_error_unsplit"],
                   "cv_folds": split["cv_folds"],
                   "criterion": "utility" if utility is not None else "fluent changes",
                   "candidates": report["candidates"], "rule": report["rule"]}), score
