"""Held-out evaluation of a utility: first<last violations, dense pairwise accuracy,
Kendall tau of utility against time, and k-fold cross-validation over videos."""

import numpy as np
from scipy.stats import kendalltau
from sklearn.base import clone

from ..datasets import kfold_videos
from .pairs import ranking_pairs


def _u(model, table):
    return model.utility(table)


def first_last_violations(model, table, videos=None):
    """Videos whose final state does not have a strictly higher utility than the first."""
    videos = table.video_ids() if videos is None else list(videos)
    u = np.atleast_1d(_u(model, table))
    P = ranking_pairs(table, videos, "sparse")
    bad = u[P[:, 1]] <= u[P[:, 0]]
    return [int(table.videos[P[i, 0]]) for i in np.flatnonzero(bad)]


def dense_pairwise_accuracy(model, table, videos=None):
    """Share of ordered within-video pairs (earlier, later) with U(later) > U(earlier)."""
    u = np.atleast_1d(_u(model, table))
    P = ranking_pairs(table, videos, "dense")
    if len(P) == 0:
        return float("nan")
    return float(np.mean(u[P[:, 1]] > u[P[:, 0]]))


def kendall_taus(model, table, videos=None):
    """Kendall tau between key-frame order and utility, per video."""
    videos = table.video_ids() if videos is None else list(videos)
    u = np.atleast_1d(_u(model, table))
    out = {}
    for v in videos:
        rows = table.rows_of(v)
        if len(rows) >= 2 and np.ptp(u[rows]) > 0:
            out[int(v)] = float(kendalltau(np.arange(len(rows)), u[rows]).statistic)
        else:
            out[int(v)] = float("nan") if len(rows) < 2 else 0.0
    return out


def evaluate(model, table, videos=None):
    """All held-out measures as a dict."""
    videos = table.video_ids() if videos is None else list(videos)
    viol = first_last_violations(model, table, videos)
    taus = kendall_taus(model, table, videos)
    finite = [t for t in taus.values() if np.isfinite(t)]
    return {
        "videos": [int(v) for v in videos],
        "n_videos": len(videos),
        "first_last_violations": len(viol),
        "violating_videos": viol,
        "dense_pairwise_accuracy": dense_pairwise_accuracy(model, table, videos),
        "n_dense_pairs": int(len(ranking_pairs(table, videos, "dense"))),
        "kendall_tau_mean": float(np.mean(finite)) if finite else float("nan"),
        "kendall_tau_per_video": taus,
    }


def cross_validate(model, table, videos=None, k=5, seed=0):
    """Refit a clone of ``model`` on k-1 folds of whole videos, evaluate on the held-out fold."""
    videos = table.video_ids() if videos is None else list(videos)
    folds = []
    for i, (train, test) in enumerate(kfold_videos(videos, k, seed)):
        m = clone(model).fit(table, train)
        r = evaluate(m, table, test)
        r.pop("kendall_tau_per_video")
        r["fold"] = i + 1
        r["selected_fluents"] = list(m.selected_)
        folds.append(r)
    acc = [f["dense_pairwise_accuracy"] for f in folds]
    return {"k": k, "seed": seed, "folds": folds,
            "dense_pairwise_accuracy_mean": float(np.mean(acc)),
            "dense_pairwise_accuracy_std": float(np.std(acc)),
            "first_last_violations_total": int(sum(f["first_last_violations"] for f in folds)),
            "kendall_tau_mean": float(np.nanmean([f["kendall_tau_mean"] for f in folds]))}
