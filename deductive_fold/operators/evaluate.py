"""Judging learned operators with the labels they never saw, and on held-out videos.

- Clustering agreement: adjusted Rand index and normalised mutual information of the
  operators against the 11 labels of ``actions.txt`` and against the mirror-merged labels
  (``labels.py``). The fluents are invariant under mirroring, so left/right and top/bottom
  variants of a fold cannot be told apart; the merged labels are the fair yardstick.
  Training transitions are judged by their cluster, test transitions by the operator they
  are assigned to (nearest cluster centre; no labels). Unlabelled transitions are skipped.
- Precondition recall: the share of test transitions whose start state lies in the
  precondition region of the operator they are assigned to.
- Effect error: mean |predicted dF - observed dF| per fluent over the test transitions, the
  prediction being the assigned operator's mean dF; also relative to the error of
  predicting the training transitions' overall mean dF (1 = no better than that).
"""

import numpy as np
from sklearn.metrics import adjusted_rand_score, normalized_mutual_info_score

from ..errors import DataError
from .labels import mirror_merged
from .transitions import Transitions


def agreement(assigned, labels):
    """ARI and NMI of ``assigned`` against ``labels`` and their mirror-merged version."""
    keep = [i for i, x in enumerate(labels) if x is not None]
    if not keep:
        return None
    a = [int(assigned[i]) for i in keep]
    raw = [labels[i] for i in keep]
    merged = [mirror_merged(x) for x in raw]
    return {"n": len(keep), "n_transitions": len(labels),
            "n_labels": len(set(raw)), "n_merged_labels": len(set(merged)),
            "ari": float(adjusted_rand_score(raw, a)),
            "nmi": float(normalized_mutual_info_score(raw, a)),
            "ari_merged": float(adjusted_rand_score(merged, a)),
            "nmi_merged": float(normalized_mutual_info_score(merged, a))}


def evaluate(model, table, test_videos, segments=None):
    """Scores of ``model`` on ``test_videos`` of ``table`` (and, with ``segments``, the
    clustering agreement on its training videos and the test videos)."""
    test_videos = [int(v) for v in test_videos]
    if not test_videos:
        raise DataError("no test videos to evaluate the operators on")
    missing = [n for n in model.fluent_names if n not in table.fluent_names]
    if missing:
        raise DataError(f"table lacks the operator model's fluents {missing}", table.source)
    table = table.select_fluents(model.fluent_names)
    test = Transitions.from_table(table, test_videos, segments)
    if len(test) == 0:
        raise DataError("the test videos have no transitions (one key frame each)")
    assigned = model.assign_transitions(test)
    flats = flat_states(table, test)
    inside = np.array([model[k].in_region(s, flat=f)
                       for k, s, f in zip(assigned, test.start, flats)])
    predicted = np.array([model[k].delta(s, f) for k, s, f in zip(assigned, test.start, flats)])
    err = np.abs(predicted - test.delta)
    div = np.array([model.scales.divisor(f) for f in flats])
    err_mean = np.abs(np.array([model[k].effect_mean for k in assigned]) * div - test.delta)
    train = Transitions.from_table(table, model.training["videos"], segments)
    baseline = np.abs(train.delta.mean(0) - test.delta)
    names = model.fluent_names
    counts = np.bincount(assigned, minlength=len(model))
    out = {
        "n_test_videos": len(test_videos), "n_test_transitions": len(test),
        "epsilon": model.epsilon,
        "precondition_recall": float(inside.mean()),
        "outside_region": [r for r, ok in zip(test.refs, inside) if not ok],
        "effect_error": dict(zip(names, err.mean(0).tolist())),
        "effect_error_mean_change": dict(zip(names, err_mean.mean(0).tolist())),
        "effect_error_relative": dict(zip(names, (err.mean(0) / np.where(
            baseline.mean(0) > 0, baseline.mean(0), 1.0)).tolist())),
        "assigned_counts": dict(zip(model.names, counts.tolist())),
        "per_operator": [{"operator": op.name, "n_test": int(counts[k]),
                          "precondition_recall": (float(inside[assigned == k].mean())
                                                  if counts[k] else None)}
                         for k, op in enumerate(model)],
    }
    if segments is not None:
        members = member_clusters(model, train)
        if np.any(members < 0):   # another table than the model's: fall back to assignment
            members = model.assign_transitions(train)
        out["agreement_train"] = agreement(members, train.labels)
        out["agreement_test"] = agreement(assigned, test.labels)
    return out


def flat_states(table, trans):
    """Per transition, {fluent: value} of its video's first key frame (the flat garment)."""
    first = {int(v): dict(zip(table.fluent_names, table.values[table.rows_of(int(v))[0]]))
             for v in np.unique(trans.videos)}
    return [first[int(v)] for v in trans.videos]


def member_clusters(model, trans):
    """Operator index of each transition by membership (the clustering itself); transitions
    that are no member of any operator get -1."""
    where = {ref: k for k, op in enumerate(model) for ref in op.members}
    return np.array([where.get(r, -1) for r in trans.refs])
