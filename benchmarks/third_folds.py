"""Can the operators learn the recipe's third fold without labels? A measurement.

The recipe sleeves-half-third-half (24 layers on a t-shirt) has a third fold; the default
operators have none (they fold the body in halves: 32 layers), which is what keeps the
median stack of ``faithfulness.py`` above 1.25 x the recipe's. This prints, on the 152
training transitions of the paper split (labels read here only to judge, as ``operators
evaluate`` does):

1. each mirror-merged label's extent ratios (F_end / F_start of width, height, and of
   their product, the box's area): what a third fold does against a half fold;
2. the operators of the default clustering (``OperatorLearner()``, on the fluents'
   changes) and of ``OperatorLearner(cluster_on="extent_ratios")`` (on the log extent
   ratios alone), with their members' labels;
3. for each, and for a two-component Gaussian mixture (scikit-learn, BIC) on the log
   extent ratios of each default operator's members, the cluster holding the most third
   folds of an axis: how many of that axis's third folds it holds (recall), what share of
   it they are (purity) and what else it holds.

    python benchmarks/third_folds.py
    deductive-fold operators learn --cluster-on extent_ratios -o ratios.json
    python benchmarks/faithfulness.py --operators ratios.json   # what its plans do

Seeded (the learners and the mixtures, seed 0): the same data print the same table.
"""

from collections import Counter

import numpy as np
from sklearn.metrics import adjusted_rand_score
from sklearn.mixture import GaussianMixture

from deductive_fold.datasets import load_segments, load_table, paper_split
from deductive_fold.operators import OperatorLearner
from deductive_fold.operators.labels import mirror_merged
from deductive_fold.operators.model import extent_log_ratios
from deductive_fold.text import format_table

THIRDS = ("fold_third_h", "fold_third_v")
SEED = 0


def best_for(labels, clusters, third):
    """(recall, purity, what else) of the cluster holding the most ``third`` folds."""
    total = int(np.sum(labels == third))
    if not total:
        return 0.0, 0.0, ""
    ids = np.unique(clusters)
    counts = [int(np.sum((clusters == c) & (labels == third))) for c in ids]
    c = ids[int(np.argmax(counts))]
    inside = clusters == c
    others = ", ".join(f"{a} {b}" for a, b in Counter(labels[inside]).most_common()
                       if a != third)
    return max(counts) / total, max(counts) / int(inside.sum()), others


def members(learner, labels):
    return [[name, int(np.sum(learner.labels_ == i)),
             ", ".join(f"{k} {v}" for k, v in
                       Counter(labels[learner.labels_ == i]).most_common())]
            for i, name in enumerate(learner.model_.names)]


def main():
    table, segments = load_table(), load_segments()
    train, _ = paper_split(table)
    learners = {on: OperatorLearner(cluster_on=on, seed=SEED).fit(table, train, segments)
                for on in ("changes", "extent_ratios")}
    default = learners["changes"]
    trans = default.transitions_
    labels = np.array([mirror_merged(x) or "(none)" for x in trans.labels], dtype=object)
    R = extent_log_ratios(trans.start, trans.end, trans.fluent_names)

    rows = []
    for lab in sorted(set(labels) - {"(none)"}):
        m = labels == lab
        cells = []
        for j in range(3):
            r = np.exp(R[m, j])
            cells.append(f"{np.median(r):.2f} [{np.percentile(r, 10):.2f}, "
                         f"{np.percentile(r, 90):.2f}]")
        rows.append([lab, int(m.sum())] + cells)
    print(f"1. Extent ratios F_end / F_start per label ({len(trans)} training transitions of "
          f"{len(train)} videos): median [10th, 90th percentile]")
    print(format_table(["label", "n", "width", "height", "area"], rows))

    for on, learner in learners.items():
        sel = learner.model_.selection
        print(f"\n2. OperatorLearner(cluster_on={on!r}): {len(learner.model_)} operators "
              f"(k by {sel['criterion']}), ARI {adjusted_rand_score(labels, learner.labels_):.2f}"
              " against the labels; their members' labels")
        print(format_table(["operator", "members", "labels"], members(learner, labels)))

    rows = []
    for on, learner in learners.items():
        for third in THIRDS:
            rows.append([f"the operators clustered on {on}", third,
                         *best_for(labels, learner.labels_, third)])
    model = default.model_
    for i, name in enumerate(model.names):
        idx = np.flatnonzero(default.labels_ == i)
        within = labels[idx]
        if len(idx) < 8 or not any(np.any(within == t) for t in THIRDS):
            continue
        one = GaussianMixture(1, random_state=SEED).fit(R[idx])
        two = GaussianMixture(2, n_init=10, random_state=SEED).fit(R[idx])
        split = two.bic(R[idx]) < one.bic(R[idx])
        parts = two.predict(R[idx]) if split else np.zeros(len(idx), int)
        for third in THIRDS:
            if not np.any(within == third):
                continue
            rec, pur, others = best_for(within, parts, third)
            rec *= np.sum(within == third) / np.sum(labels == third)
            rows.append([f"a mixture within {name} ({'split' if split else 'no split'} by "
                         "BIC)", third, rec, pur, others])
    print("\n3. The cluster holding the most third folds of each axis: its recall of them, "
          "its purity and what else it holds")
    print(format_table(["split", "third folds", "recall", "purity", "with them"], rows,
                       "{:.2f}"))
    print("\nA third fold keeps 0.66-0.67 of the extent it folds and a half fold 0.50-0.59, "
          "but people's halves spread over 0.46-0.69, and a sleeve fold keeps 0.81 of the "
          "height, near a vertical third's 0.66: a split on the extents finds the "
          "horizontal thirds only with halves beside them, and the vertical ones with "
          "sleeve folds.")


if __name__ == "__main__":
    main()
