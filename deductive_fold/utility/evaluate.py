"""Held-out evaluation of a utility: first<last violations, dense pairwise accuracy,
Kendall tau of utility against time, and k-fold cross-validation over videos."""

import numpy as np
import scipy.sparse as sp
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


def _cv_fold(shared, unit):
    """One fold of ``cross_validate`` (a unit of work: runs on a worker)."""
    model, table = shared
    i, train, test = unit
    m = clone(model).fit(table, train)
    r = evaluate(m, table, test)
    r.pop("kendall_tau_per_video")
    r["fold"] = i + 1
    r["selected_fluents"] = list(m.selected_)
    return r


def cross_validate(model, table, videos=None, k=5, seed=0, progress=True, runner=None):
    """Refit a clone of ``model`` on k-1 folds of whole videos, evaluate on the held-out
    fold (``progress``: a bar over the folds, on a terminal only). The folds run on
    ``runner`` (a :class:`deductive_fold.parallel.Runner`; None: in this process), the
    results in fold order either way."""
    from ..parallel import Runner

    videos = table.video_ids() if videos is None else list(videos)
    units = [(i, train, test) for i, (train, test) in enumerate(kfold_videos(videos, k, seed))]
    folds = (runner or Runner()).map(_cv_fold, units, names=[f"fold {i + 1}" for i, _, _ in
                                                             units],
                                     desc="cross-validation", unit="fold", progress=progress,
                                     strict=True, shared=(model, table)).results
    acc = [f["dense_pairwise_accuracy"] for f in folds]
    return {"k": k, "seed": seed, "folds": folds,
            "dense_pairwise_accuracy_mean": float(np.mean(acc)),
            "dense_pairwise_accuracy_std": float(np.std(acc)),
            "first_last_violations_total": int(sum(f["first_last_violations"] for f in folds)),
            "kendall_tau_mean": float(np.nanmean([f["kendall_tau_mean"] for f in folds]))}


class ComparisonSuite:
    """Held-out comparisons built once and scored for many models, ties counted apart:

    - ``dense``: within-video pairs, later > earlier (dense pairwise accuracy);
    - ``first_last``: each video's final state > its first (violations = not preferred);
    - ``cross_states``: a state of one video against a state of another video at least
      ``min_gap`` behind it in relative progress;
    - ``cross_gains``: the gains of transitions of different videos whose relative
      progress spans differ by at least ``min_gap``.

    ``score(model)`` gives per kind the share agreeing (beyond the model's tie tolerance),
    the share of ties, the count, and the smallest |difference| / tolerance among the
    choices it made (> 1 by construction: no choice rests on solver noise)."""

    def __init__(self, table, videos, min_gap=0.5):
        from . import preferences as prefs

        self.table = table
        self.videos = [int(v) for v in videos]
        n = len(table)
        self.matrices = {}
        for kind, ranking in (("dense", "dense"), ("first_last", "sparse")):
            P = ranking_pairs(table, self.videos, ranking)
            rows = np.repeat(np.arange(len(P)), 2)
            vals = np.tile([1.0, -1.0], len(P))
            self.matrices[kind] = sp.csr_matrix((vals, (rows, P[:, ::-1].ravel())),
                                                shape=(len(P), n))
        for kind, what in (("cross_states", "states"), ("cross_gains", "transitions")):
            ds = prefs.decisions_from_videos(table, self.videos, what, min_gap)
            self.matrices[kind] = prefs._signed_rows(ds, n)

    def score(self, model):
        u = np.atleast_1d(model.utility(self.table))
        F = model.features(self.table)
        out = {}
        for kind, M in self.matrices.items():
            diff = M @ u
            tol = model.tie_tolerance(M @ F)
            tie = np.abs(diff) <= tol
            chosen = ~tie
            n = M.shape[0]
            out[kind] = {"agree": float(np.mean(diff > tol)) if n else float("nan"),
                         "ties": float(np.mean(tie)) if n else float("nan"),
                         "n": int(n),
                         "min_margin_ratio": float(np.min(np.abs(diff[chosen]) / tol[chosen]))
                         if chosen.any() else float("nan")}
        out["first_last"]["violations"] = int(round((1 - out["first_last"]["agree"])
                                                    * out["first_last"]["n"]))
        return out
