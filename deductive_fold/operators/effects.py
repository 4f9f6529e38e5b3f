"""State-dependent effects: each fluent's change as a linear function of its start value.

A fold in half takes away half of what is there: the real ``fold_half_v`` lowers height
by 0.05 to 0.39 m, in proportion to the height before it. So each operator predicts, per
fluent j, ``dF_j = intercept_j + slope_j * F_j`` from its members' transitions (the way
numeric action-model learners such as N-SAM learn linear effects), in model coordinates
(relative fluents divided by the garment's flat value, see ``model.py``).

The slope is a ridge regression on the standardised start value, ``min ||dF - a - b z||^2
+ alpha b^2`` (the intercept is not penalised, as in scikit-learn's ``Ridge``), closed form
for one input. ``alpha = lam * n`` with lam on ``LAMBDAS`` shrinks the slope by 1/(1+lam),
so the grid means the same for any number of members. lam and the choice between the
linear law and the mean change are made by cross-validation over whole videos
(scikit-learn's ``GroupKFold``: the members of one demonstration are never split): the
linear law is kept when its held-out mean absolute error beats the mean change's.

The mean change (slope 0) is kept for a cluster with fewer than ``min_members`` members
or ``min_videos`` videos, and for a fluent whose start values do not vary.
"""

import numpy as np
from sklearn.model_selection import GroupKFold

LAMBDAS = (0.0, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0)
MIN_MEMBERS = 8
MIN_VIDEOS = 4
N_FOLDS = 5


def ridge_1d(z, d, lam):
    """(a, b) minimising ||d - a - b z||^2 + lam * n * b^2 (z, d: (n,))."""
    zc, dc = z - z.mean(), d - d.mean()
    b = float(zc @ dc) / (float(zc @ zc) + lam * len(z)) if float(zc @ zc) > 0 else 0.0
    return float(d.mean() - b * z.mean()), b


def _cv_errors(z, d, groups, splits):
    """Held-out MAE of the mean change and of the ridge law at each lam."""
    err_mean, err_lin = 0.0, np.zeros(len(LAMBDAS))
    for fit, out in splits:
        err_mean += np.abs(d[out] - d[fit].mean()).sum()
        for i, lam in enumerate(LAMBDAS):
            a, b = ridge_1d(z[fit], d[fit], lam)
            err_lin[i] += np.abs(d[out] - a - b * z[out]).sum()
    return err_mean / len(d), err_lin / len(d)


def fit_effects(start, delta, groups, fluent_names=None, min_members=MIN_MEMBERS,
                min_videos=MIN_VIDEOS, n_folds=N_FOLDS):
    """(intercept (m,), slope (m,), selection) of one operator's members: ``start`` and
    ``delta`` (n, m) in model coordinates, ``groups`` (n,) their videos. ``selection``
    says per fluent which law was kept, lam, and the held-out errors it was chosen by."""
    S, D = np.atleast_2d(np.asarray(start, float)), np.atleast_2d(np.asarray(delta, float))
    groups = np.asarray(groups)
    n, m = S.shape
    intercept, slope = D.mean(0), np.zeros(m)
    n_videos = len(np.unique(groups))
    if n < min_members or n_videos < min_videos:
        return intercept, slope, {"rule": f"mean change: {n} member(s) in {n_videos} "
                                          f"video(s), fewer than {min_members} in "
                                          f"{min_videos}"}
    splits = list(GroupKFold(n_splits=min(n_folds, n_videos)).split(S, D, groups))
    chosen = {}
    for j in range(m):
        sd = S[:, j].std()
        if not sd > 0 or not D[:, j].std() > 0:
            continue
        z = (S[:, j] - S[:, j].mean()) / sd
        e_mean, e_lin = _cv_errors(z, D[:, j], groups, splits)
        k = int(np.argmin(e_lin))
        if e_lin[k] < e_mean:
            a, b = ridge_1d(z, D[:, j], LAMBDAS[k])
            # back from the standardised input: dF = a + b (F - mu) / sd
            slope[j] = b / sd
            intercept[j] = a - b * S[:, j].mean() / sd
            chosen[fluent_names[j] if fluent_names else str(j)] = {
                "lambda": LAMBDAS[k], "cv_mae_linear": float(e_lin[k]),
                "cv_mae_mean": float(e_mean)}
    return intercept, slope, {"rule": f"linear where {min(n_folds, n_videos)}-fold "
                                      "cross-validation over videos beats the mean change",
                              "linear": chosen}
