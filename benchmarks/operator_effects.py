"""Held-out effect error per fluent: state-dependent effects against the mean change.

Each operator predicts the change dF of a transition it is assigned; the error is the mean
absolute difference from the observed change, on transitions of videos the operators were
not learned from. Four operator models, all with the same clusters (the clustering sees the
fluents as measured):

- ``mean, absolute``: the mean change of the members, in the table's units (version-1
  models: ``OperatorLearner(relative_fluents=(), linear_effects=False)``);
- ``mean, relative``: the mean change with width and height relative to the flat garment;
- ``linear, absolute``: dF = a + b F per fluent, ridge with cross-validation over videos;
- ``linear, relative``: both (the default ``OperatorLearner()``).

Held out: the paper's 15 test videos (learned on its 30 training videos), and 5-fold
cross-validation over all 45 videos (whole videos per fold).

    python benchmarks/operator_effects.py
"""

import numpy as np

from deductive_fold.datasets import kfold_videos, load_segments, load_table, paper_split
from deductive_fold.operators import OperatorLearner
from deductive_fold.operators.evaluate import evaluate
from deductive_fold.text import format_table

VARIANTS = {
    "mean, absolute": dict(relative_fluents=(), linear_effects=False),
    "mean, relative": dict(linear_effects=False),
    "linear, absolute": dict(relative_fluents=()),
    "linear, relative": dict(),
}
FLUENTS = ("thickness", "width", "height", "x_symmetry", "y_symmetry")


def errors(table, train, test, segments, params):
    model = OperatorLearner(**params).fit(table, train, segments).model_
    ev = evaluate(model, table, test)
    return np.array([ev["effect_error"][n] for n in FLUENTS]), ev["n_test_transitions"]


def main():
    table, segments = load_table(), load_segments()
    train, test = paper_split(table)
    rows = []
    for name, params in VARIANTS.items():
        e, n = errors(table, train, test, segments, params)
        folds = [errors(table, tr, te, segments, params)
                 for tr, te in kfold_videos(table.video_ids(), 5, seed=0)]
        cv = sum(f[0] * f[1] for f in folds) / sum(f[1] for f in folds)
        rows.append([name] + [f"{v:.4f}" for v in e] + [f"{v:.4f}" for v in cv[1:3]])
    print(f"Held-out mean absolute effect error ({n} transitions of the 15 test videos; "
          "5-fold over whole videos for the last two columns)")
    print(format_table(["effects"] + list(FLUENTS) + ["width (5-fold)", "height (5-fold)"],
                       rows))


if __name__ == "__main__":
    main()
