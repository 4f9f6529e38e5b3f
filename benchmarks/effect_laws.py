"""Which law of an operator's effect predicts the cloth world's gains best? Law families
against each other on the robot's own folds, held out by whole garments.

The experience is the one ``benchmarks/faithfulness.py --effects both`` refines on: the
closed loop on the training garments (seeds 1000+, ``execute.experience``), two rounds
(the videos' model's folds, then the refined model's). Each law is fitted per operator on
the folds of some garments and predicts the change of the fluents of the others' folds
from the state observed before each; the error is that of the utility gain it predicts
(5-fold cross-validation over whole garments, the same folds for every law):

- ``mean change``: the mean dF of the operator's folds;
- ``linear``: dF_j = a + b F_j per fluent, the one law, refitted as the refined model is
  (``operators.refine.refine_effects``) and applied as the planner applies it;
- ``linear, regimes``: the same with its regime split (chosen inside each training fold,
  by the gain);
- ``linear, paired where it beats the own law``: the refit with ``partners`` (``operators
  refine``'s default): each fluent of a pair (width with height, x with y symmetry) may
  read its partner's start value too, in its own units, where cross-validation over the
  garments beats its own law and the mean change (``effects.fit_effects_paired``); sleeve
  folds keep their own laws; and ``split, or paired where that beats it``: the same with
  its regime splits, the paired law replacing a split only where it beats it held out
  (``effects.beats_held_out``); ``split, or in every fluent where that beats it``: the
  same with ``dense`` (``operators refine``'s default): a fluent's law may read every
  fluent's start value where that beats the law it has, and takes the paired law's place
  against a split (the refined model's default);
- ``linear, paired axes (ridge, always)``: dF_j linear in its own and its partner's
  value, ridge with lambda by inner cross-validation, whatever the held-out error says;
- ``linear, paired axes, split where a half fold swaps them``: the same ridge on each side
  of ``height >= width / 2`` (a fixed threshold: there a fold in half across the width
  leaves the cloth longer than its half-width, and the new width is the old height);
- ``linear, all fluents``: every fluent's change linear in all twelve (scikit-learn's
  RidgeCV, grouped inner cross-validation);
- ``linear per garment kind``: ``linear`` fitted on the folds of the garment's own kind
  where it has 8 from 3 garments, else on all;
- ``gradient boosting`` / ``random forest`` on the gain itself (scikit-learn, all fluents
  and the absolute extents): not a PDDL law, a bound on what the fluents determine.

    python benchmarks/effect_laws.py            # 3-6 min (gathering, then the fits)
    python benchmarks/effect_laws.py --rounds 1 --scale 2

Seeded: the same arguments print the same table.
"""

import argparse
import time

import numpy as np
from sklearn.ensemble import GradientBoostingRegressor, RandomForestRegressor
from sklearn.linear_model import RidgeCV
from sklearn.model_selection import GroupKFold

from deductive_fold.datasets import load_table
from deductive_fold.domain.bundled import bundled_models
from deductive_fold.execute.experience import refine_by_experience, training_garments
from deductive_fold.operators.effects import MIN_MEMBERS
from deductive_fold.operators.refine import MIN_GARMENTS, Experience, refine_effects
from deductive_fold.text import format_table

PAIRS = (("width", "height"), ("x_symmetry", "y_symmetry"))
ALPHAS = (0.01, 0.1, 1.0, 10.0, 100.0)
PER_KIND_GARMENTS = 3      # a kind's own law where it has MIN_MEMBERS folds of this many garments


class Mean:
    def fit(self, S, D, div, groups, names):
        self.d = D.mean(0)
        return self

    def predict(self, S, div):
        return np.tile(self.d, (len(S), 1))


class Linear:
    """The refined model's own refit (``operators.refine.refine_effects``: one law per
    fluent, or with ``regimes`` its split too, judged by the gain) on the folds given,
    applied by ``Operator.delta`` as the planner applies it. An operator with too few
    folds keeps the videos' effect, as in the refined model."""

    def __init__(self, operators, op, regimes=False, utility=None, min_garments=MIN_GARMENTS,
                 partners=False, dense=False):
        self.operators, self.op = operators, op
        self.regimes, self.utility, self.min_garments = regimes, utility, min_garments
        self.partners, self.dense = partners, dense

    def fit(self, S, D, div, groups, names):
        exp = Experience(names, [self.op] * len(S), S, D, div, list(groups))
        self.law = refine_effects(self.operators, exp, MIN_MEMBERS, self.min_garments,
                                  regimes=self.regimes,
                                  utility=self.utility if self.regimes else None,
                                  partners=self.partners,
                                  dense=self.dense).operator(self.op)
        self.relative = [names.index(n) for n in self.operators.scales.relative_fluents]
        self.names = names
        return self

    def predict(self, S, div):
        return np.stack([self.law.delta(x, {self.names[j]: d[j] for j in self.relative})
                         for x, d in zip(S, div)])


class Ridge:
    """Each fluent's change (model coordinates) linear in some fluents (in its units)."""

    def __init__(self, partners=None):
        self.partners = partners          # {j: [k, ...]} or None: all fluents

    def _x(self, S, div, j):
        cols = range(S.shape[1]) if self.partners is None else [j] + self.partners.get(j, [])
        return np.stack([S[:, k] / div[:, j] for k in cols], 1)

    def fit(self, S, D, div, groups, names):
        self.models = []
        n_g = len(set(groups))
        cv = list(GroupKFold(min(5, n_g)).split(S, S, groups)) if n_g >= 2 else None
        for j in range(S.shape[1]):
            X, y = self._x(S, div, j), D[:, j] / div[:, j]
            mu, sd = X.mean(0), X.std(0)
            sd[sd == 0] = 1
            r = RidgeCV(alphas=ALPHAS, cv=cv, scoring="neg_mean_absolute_error")
            self.models.append((r.fit((X - mu) / sd, y), mu, sd))
        return self

    def predict(self, S, div):
        return np.stack([m.predict((self._x(S, div, j) - mu) / sd) * div[:, j]
                         for j, (m, mu, sd) in enumerate(self.models)], 1)


class SwapSplit:
    """A law of ``make`` on each side of ``height >= width / 2``: where a fold in half across
    the width leaves the cloth longer than its half-width, the axes swap (the new width is
    the old height), elsewhere they do not. A fixed threshold, not searched; a side with
    fewer than MIN_MEMBERS folds of PER_KIND_GARMENTS garments keeps the unsplit law."""

    def __init__(self, make, names):
        self.make = make
        self.w, self.h = names.index("width"), names.index("height")

    def _hi(self, S):
        return S[:, self.h] >= 0.5 * S[:, self.w]

    def fit(self, S, D, div, groups, names):
        self.whole = self.make().fit(S, D, div, groups, names)
        self.parts = {}
        for side in (True, False):
            m = self._hi(S) == side
            if m.sum() >= MIN_MEMBERS and len(set(groups[m])) >= PER_KIND_GARMENTS:
                self.parts[side] = self.make().fit(S[m], D[m], div[m], groups[m], names)
        return self

    def predict(self, S, div):
        out = self.whole.predict(S, div)
        hi = self._hi(S)
        for side, law in self.parts.items():
            m = hi == side
            if m.any():
                out[m] = law.predict(S[m], div[m])
        return out


class PerKind:
    def __init__(self, kinds, linear):
        self.kinds, self.linear = kinds, linear

    def fit(self, S, D, div, groups, names):
        self.pooled = self.linear().fit(S, D, div, groups, names)
        self.by_kind = {}
        kind = np.array([self.kinds[g] for g in groups])
        for k in set(kind):
            m = kind == k
            if m.sum() >= MIN_MEMBERS and len(set(groups[m])) >= PER_KIND_GARMENTS:
                self.by_kind[k] = self.linear().fit(S[m], D[m], div[m], groups[m], names)
        return self

    def predict_kind(self, S, div, kinds):
        out = self.pooled.predict(S, div)
        for k, law in self.by_kind.items():
            m = kinds == k
            if m.any():
                out[m] = law.predict(S[m], div[m])
        return out


class OnGain:
    """A regressor of the gain itself (not of dF): returns gains, not changes."""

    def __init__(self, make):
        self.make = make

    def fit(self, S, D, div, groups, names, gain):
        self.r = self.make().fit(self._x(S, div), gain)
        return self

    @staticmethod
    def _x(S, div):
        return np.hstack([S / div, S[:, :3]])

    def predict_gain(self, S, div):
        return self.r.predict(self._x(S, div))


def laws(names, utility, kinds, operators):
    """{law: a factory of the law of one operator (its name)}."""
    j = {n: i for i, n in enumerate(names)}
    partners = {}
    for a, b in PAIRS:
        if a in j and b in j:
            partners[j[a]], partners[j[b]] = [j[b]], [j[a]]
    return {
        "mean change": lambda op: Mean(),
        "linear (one law)": lambda op: Linear(operators, op),
        "linear, regimes": lambda op: Linear(operators, op, True, utility),
        "linear, paired where it beats the own law": lambda op: Linear(
            operators, op, partners=True),
        "split, or paired where that beats it": lambda op: Linear(
            operators, op, True, utility, partners=True),
        "split, or in every fluent where that beats it (the refined model's default)":
            lambda op: Linear(operators, op, True, utility, partners=True, dense=True),
        "linear, paired axes (ridge, always)": lambda op: Ridge(partners),
        "linear, paired axes, split where a half fold swaps them": lambda op: SwapSplit(
            lambda: Ridge(partners), names),
        "linear, all fluents": lambda op: Ridge(None),
        "linear per garment kind": lambda op: PerKind(kinds, lambda: Linear(
            operators, op, min_garments=PER_KIND_GARMENTS)),
        "gradient boosting on the gain": lambda op: OnGain(lambda: GradientBoostingRegressor(
            n_estimators=150, max_depth=2, learning_rate=0.05, random_state=0)),
        "random forest on the gain": lambda op: OnGain(lambda: RandomForestRegressor(
            300, min_samples_leaf=3, random_state=0)),
    }


def cross_validate(exp, utility, operators, n_folds=5):
    """{law: (predicted gains, actual gains, operators)} over held-out garments."""
    names = list(exp.fluent_names)
    S, D, div = exp.start, exp.delta, exp.divisor
    ops, groups = np.asarray(exp.operators), np.asarray(exp.garments)
    kinds = {g: g.split(":")[0] for g in set(groups)}
    kind_of = np.array([kinds[g] for g in groups])
    actual = utility(S + D) - utility(S)
    out = {}
    for name, make in laws(names, utility, kinds, operators).items():
        pred = np.full(len(S), np.nan)
        for fit, test in GroupKFold(n_folds).split(S, S, groups):
            for op in np.unique(ops[test]):
                tr, te = fit[ops[fit] == op], test[ops[test] == op]
                law = make(op)
                if len(tr) < 2:
                    continue
                if isinstance(law, OnGain):
                    law.fit(S[tr], D[tr], div[tr], groups[tr], names, actual[tr])
                    pred[te] = law.predict_gain(S[te], div[te])
                    continue
                law.fit(S[tr], D[tr], div[tr], groups[tr], names)
                d = (law.predict_kind(S[te], div[te], kind_of[te]) if isinstance(law, PerKind)
                     else law.predict(S[te], div[te]))
                pred[te] = utility(S[te] + d) - utility(S[te])
        out[name] = (pred, actual, ops)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=2, help="refinement rounds (default 2)")
    ap.add_argument("--scale", type=int, default=1,
                    help="training garments, K times the benchmark's mix (default 1)")
    ap.add_argument("--folds", type=int, default=5, help="garment folds (default 5)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    utility, operators = bundled_models()
    names = list(operators.fluent_names)
    _, exp, _ = refine_by_experience(utility, operators, args.rounds,
                                     garments=training_garments(args.scale),
                                     demonstrations=(load_table(), utility.train_videos_))
    view = utility.evaluator(names)
    res = cross_validate(exp, view, operators, args.folds)
    n_g = len(set(exp.garments))
    print(f"{len(exp)} folds of {n_g} training garments ({args.rounds} round(s)); "
          f"{args.folds}-fold cross-validation over whole garments; "
          f"{time.perf_counter() - t0:.0f} s")
    op_names = sorted(set(exp.operators))
    rows = []
    for name, (p, a, ops) in res.items():
        ok = np.isfinite(p)          # folds of an operator the other garments never made
        p, a, ops = p[ok], a[ok], ops[ok]
        per_op = [float(np.mean(np.abs(p - a)[ops == o])) for o in op_names]
        rows.append((name, float(np.corrcoef(p, a)[0, 1]), float(np.mean(np.abs(p - a))),
                     float(np.mean(p - a)), *per_op))
    print("Held-out predicted vs actual utility gain per fold: r, MAE, bias; MAE per "
          "operator (folds: " + ", ".join(f"{o} {exp.operators.count(o)}" for o in op_names)
          + ")")
    print(format_table(["law", "r", "MAE", "bias", *op_names], rows))
    kinds = np.array([g.split(":")[0] for g in exp.garments])
    kind_names = sorted(set(kinds))
    rows = []
    for name, (p, a, _) in res.items():
        ok = np.isfinite(p)
        rows.append((name, *(float(np.mean(np.abs(p - a)[ok & (kinds == k)]))
                             for k in kind_names)))
    print("\nThe same held-out MAE per garment kind (folds: "
          + ", ".join(f"{k} {int((kinds == k).sum())}" for k in kind_names) + ")")
    print(format_table(["law", *kind_names], rows))


if __name__ == "__main__":
    main()
