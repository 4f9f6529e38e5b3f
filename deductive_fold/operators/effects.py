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

``fit_regimes`` splits an operator's members in two parts of the state, a law each;
``fit_effects_paired`` lets a fluent's law read its partner axis too (width with height, x
with y symmetry), where that predicts better held out. The experience-refined model uses
both (``refine.py``), one of them per operator: where an operator could take either,
``cv_error_paired`` scores the paired law on the folds and by the error the split was
judged on, and the paired law replaces the split only where it beats it as the split beat
the one law (``beats_held_out``: by ``MIN_GAIN`` and one standard error).
``fit_effects_dense`` lets a fluent's law read every fluent's start value, where that beats
the law it has (``operators refine``'s default; ``--no-all-fluents``: not). The videos'
model keeps one law of each fluent's own value.
"""

import numpy as np
from sklearn.model_selection import GroupKFold

from .params import partner_index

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


# -- regimes: a linear law per part of the state ------------------------------------------
# A fold's effect may depend on the state in a way one line does not follow: a fold in half
# of a tall strip and of a wide sheet change the principal-axis extents differently. A
# regime split divides an operator's members by one linear condition on the state in the
# table's units -- ``F_a >= t * F_b`` (a ratio of two fluents, e.g. height >= 0.5 width) or
# ``F_a >= t * flat_a`` (a threshold in model coordinates) -- and fits ``fit_effects`` on
# each side. The split is kept only where cross-validation over whole groups (videos,
# garments) beats the unsplit law, each side has ``min_members`` members from
# ``min_videos`` groups, the gain clears ``min_gain`` of the unsplit law's error, and it
# clears one standard error of the paired per-fold differences too (the one-standard-error
# rule of CART): the best of some twenty candidate splits, chosen on the same folds it is
# judged on, looks better than it is. Without that rule the refit on the faithfulness
# benchmark's experience split three operators, and held out by whole garments (an outer
# cross-validation, the split chosen inside each fold) the split laws predicted the gains
# worse than one law each (r 0.72 against 0.78, MAE 0.274 against 0.251).
RATIO_PAIRS = (("height", "width"),)
QUANTILES = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)
MIN_GAIN = 0.02


def split_values(start_abs, divisor, fluent, over, fluent_names):
    """Per member the value a condition compares with its threshold: ``F_a / F_b`` for a
    ratio (``over`` a fluent name), ``F_a / flat_a`` (model coordinates) otherwise."""
    a = fluent_names.index(fluent)
    if over is None:
        return start_abs[:, a] / divisor[:, a]
    b = fluent_names.index(over)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(start_abs[:, b] > 0, start_abs[:, a] / start_abs[:, b], np.inf)


def _error(score, idx, start, delta, predicted):
    if score is None:
        return float(np.abs(delta[idx] - predicted).sum())
    return float(np.sum(score(idx, predicted)))


def fit_regimes(start_abs, divisor, delta, groups, fluent_names, score=None,
                candidates=None, min_members=MIN_MEMBERS, min_videos=MIN_VIDEOS,
                n_folds=N_FOLDS, min_gain=MIN_GAIN):
    """The regime split of one operator's members, or None where the unsplit law is as
    good (see above). ``start_abs`` (n, m) table units, ``divisor`` (n, m) into model
    coordinates, ``delta`` (n, m) model coordinates, ``groups`` (n,). ``score(idx,
    predicted)``: per member of ``idx`` the error of a predicted change (model coordinates;
    default: the summed absolute error of the fluents' changes). ``candidates``: (fluent,
    over) pairs to split on (default ``RATIO_PAIRS`` present in ``fluent_names``).

    Returns {"fluent", "over", "threshold", "parts": [(intercept, slope, selection) for
    below, above], "cv_error": split, "cv_error_unsplit": unsplit, "members": [n_below,
    n_above]} or None with the reason in the second element: (split or None, report)."""
    S_abs = np.atleast_2d(np.asarray(start_abs, float))
    div = np.atleast_2d(np.asarray(divisor, float))
    D = np.atleast_2d(np.asarray(delta, float))
    Z = S_abs / div
    groups = np.asarray(groups)
    n = len(D)
    n_groups = len(np.unique(groups))
    if candidates is None:
        candidates = [p for p in RATIO_PAIRS if all(x in fluent_names for x in p)]
    report = {"candidates": [], "rule": f"regime split where {min(n_folds, n_groups)}-fold "
                                        "cross-validation over groups beats the unsplit law "
                                        f"by {min_gain:.0%} and by one standard error of "
                                        "the per-fold differences"}
    if n < 2 * min_members or n_groups < min_videos:
        report["rule"] = f"no split: {n} member(s) in {n_groups} group(s)"
        return None, report
    splits = list(GroupKFold(n_splits=min(n_folds, n_groups)).split(D, D, groups))

    def law(rows):
        a, b, _ = fit_effects(Z[rows], D[rows], groups[rows], fluent_names, min_members,
                              min_videos, n_folds)
        return a, b

    def cv(side_of):
        """Per fold of ``splits`` the summed held-out error, divided by n (their sum is
        the mean error)."""
        err = np.zeros(len(splits))
        for i, (fit, out) in enumerate(splits):
            full = law(fit)
            pred = full[0] + full[1] * Z[out]
            if side_of is not None:
                for side in (False, True):
                    f_rows, o_mask = fit[side_of[fit] == side], side_of[out] == side
                    if not o_mask.any():
                        continue
                    if (len(f_rows) >= min_members
                            and len(np.unique(groups[f_rows])) >= min_videos):
                        a, b = law(f_rows)
                        pred[o_mask] = a + b * Z[out][o_mask]
            err[i] = _error(score, out, Z, D, pred)
        return err / n

    base_folds = cv(None)
    base = float(base_folds.sum())
    report["cv_error_unsplit"] = base
    best = None
    for fluent, over in candidates:
        v = split_values(S_abs, div, fluent, over, fluent_names)
        for t in np.unique(np.round(np.quantile(v[np.isfinite(v)], QUANTILES), 3)):
            side = v >= t
            counts = [int((~side).sum()), int(side.sum())]
            if min(counts) < min_members or min(
                    len(np.unique(groups[~side])), len(np.unique(groups[side]))) < min_videos:
                continue
            folds = cv(side)
            e = float(folds.sum())
            report["candidates"].append({"fluent": fluent, "over": over,
                                         "threshold": float(t), "cv_error": e,
                                         "members": counts})
            if best is None or e < best[0]:
                best = (e, fluent, over, float(t), side, counts, folds)
    if best is None:
        report["kept"] = "unsplit"
        return None, report
    beats, why, se = beats_held_out(base_folds, best[6], min_gain)
    if se is not None:
        report["standard_error"] = se       # of the summed difference, base - split
    if not beats:
        report["kept"] = "unsplit" + (f" ({why})" if why else "")
        return None, report
    e, fluent, over, t, side, counts, folds = best
    parts = []
    for s in (False, True):
        rows = np.flatnonzero(side == s)
        parts.append(fit_effects(Z[rows], D[rows], groups[rows], fluent_names, min_members,
                                 min_videos, n_folds))
    report["kept"] = "split"
    return {"fluent": fluent, "over": over, "threshold": t, "parts": parts,
            "cv_error": e, "cv_error_unsplit": base, "cv_folds": folds.tolist(),
            "members": counts}, report


def beats_held_out(kept_folds, candidate_folds, min_gain=MIN_GAIN):
    """Whether a candidate law whose held-out error per fold is ``candidate_folds`` beats
    the law it would replace (``kept_folds``, the same folds): by ``min_gain`` of its error
    and by one standard error of the per-fold differences; a split against the one law,
    the paired law against a split. (beats, why not or None, the standard error or None
    where the margin already fails)."""
    other, split = np.asarray(kept_folds, float), np.asarray(candidate_folds, float)
    if not split.sum() < (1 - min_gain) * other.sum():
        return False, None, None
    diff = other - split                   # per fold, what the candidate saves
    se = float(diff.std(ddof=1) * np.sqrt(len(diff))) if len(diff) > 1 else 0.0
    if not float(diff.sum()) > se:
        return False, "within one standard error", se
    return True, None, se


# -- paired axes: a fluent's change linear in its partner's value too ----------------------
# A fold that turns the cloth's long side into its short one (a fold in half of a sheet
# whose halves end up taller than wide) moves width by what height was, and the shape of
# what is left (its symmetries) by the other axis's symmetry: each fluent of a pair
# (``params.PARTNER_PAIRS``: width with height, x with y symmetry) may take its partner's start
# value as a second input, in the fluent's own units (the partner divided by the fluent's
# divisor, so the law stays affine in the table's units: dF_j = a div_j + b F_j + c F_p).
# Per fluent, cross-validation over whole groups chooses among the mean change, the law in
# the fluent's own start value and the law in both, and lam for each.
def partner_values(start_abs, divisor, fluent_names):
    """(n, m) each fluent's partner's start value in the fluent's units (divided by the
    fluent's divisor); NaN where the fluent has no partner."""
    S = np.atleast_2d(np.asarray(start_abs, float))
    div = np.atleast_2d(np.asarray(divisor, float))
    p = np.asarray(partner_index(fluent_names))
    out = np.full(S.shape, np.nan)
    has = p >= 0
    out[:, has] = S[:, p[has]] / div[:, has]
    return out


def ridge_2d(X, d, lam):
    """(a, (b1, b2)) minimising ||d - a - X b||^2 + lam * n * ||b||^2 (X: (n, 2))."""
    Xc, dc = X - X.mean(0), d - d.mean()
    A = Xc.T @ Xc + lam * len(d) * np.eye(2)
    try:
        b = np.linalg.solve(A, Xc.T @ dc)
    except np.linalg.LinAlgError:
        b = np.linalg.lstsq(A, Xc.T @ dc, rcond=None)[0]
    return float(d.mean() - X.mean(0) @ b), b


def fit_effects_paired(start, delta, partner, groups, fluent_names=None,
                       min_members=MIN_MEMBERS, min_videos=MIN_VIDEOS, n_folds=N_FOLDS):
    """(intercept, slope, partner_slope, selection): ``fit_effects``, and for each fluent
    with a partner (``partner`` (n, m) from ``partner_values``, NaN elsewhere) the law in
    both start values too, kept where its held-out error beats both the mean change and
    the own law's. ``partner_slope`` (m,) multiplies the partner's value in the fluent's
    units (0 where the law does not read it)."""
    S, D = np.atleast_2d(np.asarray(start, float)), np.atleast_2d(np.asarray(delta, float))
    P = np.atleast_2d(np.asarray(partner, float))
    groups = np.asarray(groups)
    intercept, slope, sel = fit_effects(S, D, groups, fluent_names, min_members, min_videos,
                                        n_folds)
    cross = np.zeros(S.shape[1])
    n_videos = len(np.unique(groups))
    if len(S) < min_members or n_videos < min_videos:
        return intercept, slope, cross, sel
    splits = list(GroupKFold(n_splits=min(n_folds, n_videos)).split(S, D, groups))
    paired = {}
    for j in range(S.shape[1]):
        if not np.all(np.isfinite(P[:, j])):
            continue
        X = np.column_stack([S[:, j], P[:, j]])
        sd = X.std(0)
        if not np.all(sd > 0) or not D[:, j].std() > 0:
            continue
        mu = X.mean(0)
        Z = (X - mu) / sd
        name = fluent_names[j] if fluent_names else str(j)
        own = sel["linear"].get(name, {}).get("cv_mae_linear")
        e_mean, _ = _cv_errors(S[:, j], D[:, j], groups, splits)
        best_other = min(e_mean, own) if own is not None else e_mean
        errs = np.zeros(len(LAMBDAS))
        for fit, out in splits:
            for i, lam in enumerate(LAMBDAS):
                a, b = ridge_2d(Z[fit], D[fit, j], lam)
                errs[i] += np.abs(D[out, j] - a - Z[out] @ b).sum()
        errs /= len(D)
        k = int(np.argmin(errs))
        if errs[k] < best_other:
            a, b = ridge_2d(Z, D[:, j], LAMBDAS[k])
            slope[j], cross[j] = b[0] / sd[0], b[1] / sd[1]
            intercept[j] = a - b[0] * mu[0] / sd[0] - b[1] * mu[1] / sd[1]
            paired[name] = {"lambda": LAMBDAS[k], "cv_mae_paired": float(errs[k]),
                            "cv_mae_best_other": float(best_other)}
    sel = {**sel, "paired": paired,
           "rule": sel["rule"] + "; in the partner axis too where that beats both"}
    return intercept, slope, cross, sel


def cv_error_paired(start_abs, divisor, delta, groups, fluent_names, score=None,
                    min_members=MIN_MEMBERS, min_videos=MIN_VIDEOS, n_folds=N_FOLDS,
                    dense=False, paired=True):
    """The held-out error of ``fit_effects_paired`` per fold, on the folds and by the
    ``score`` that ``fit_regimes`` judges a split by (same arguments; the law, its lambdas
    and which fluents read their partner are chosen again inside each fold), each fold's
    summed error divided by the members: comparable fold by fold with a split's
    ``cv_folds``, and their sum with its ``cv_error`` (``beats_held_out``). ``dense``: the
    law of ``fit_effects_dense`` on top (every fluent's start value where that beats);
    ``paired=False``: on top of ``fit_effects`` (each fluent's own law) instead."""
    S_abs = np.atleast_2d(np.asarray(start_abs, float))
    div = np.atleast_2d(np.asarray(divisor, float))
    D = np.atleast_2d(np.asarray(delta, float))
    Z = S_abs / div
    P = partner_values(S_abs, div, fluent_names)
    groups = np.asarray(groups)
    n_groups = len(np.unique(groups))
    splits = list(GroupKFold(n_splits=min(n_folds, n_groups)).split(D, D, groups))
    err = np.zeros(len(splits))
    for i, (fit, out) in enumerate(splits):
        if paired:
            base = fit_effects_paired(Z[fit], D[fit], P[fit], groups[fit], fluent_names,
                                      min_members, min_videos, n_folds)
        else:
            a, b, sel = fit_effects(Z[fit], D[fit], groups[fit], fluent_names, min_members,
                                    min_videos, n_folds)
            base = (a, b, np.zeros(D.shape[1]), sel)
        a, b, c, _ = base
        pred = a + b * Z[out] + c * np.nan_to_num(P[out])
        if dense:
            a, b, c, C, _ = fit_effects_dense(S_abs[fit], div[fit], D[fit], groups[fit],
                                              fluent_names, base, min_members, min_videos,
                                              n_folds)
            pred = (a + b * Z[out] + c * np.nan_to_num(P[out])
                    + coupling_term(C, S_abs[out], div[out]))
        err[i] = _error(score, out, Z, D, pred)
    return err / len(D)


# -- all fluents: a fluent's change linear in every fluent's start value -------------------
# The richest law that is still a PDDL numeric assignment: dF_j = a div_j + sum_k c_jk F_k
# (table units), every start value as an input in the fluent's own units (divided by the
# fluent's divisor, as the partner is). Held out by whole garments it predicted the gains
# of the cloth world's folds best of the laws of the fluents (README, "Laws of the
# fluents"). Per fluent it is kept where cross-validation over whole groups beats the
# law the fluent has (the mean change, its own law or the paired one), lam chosen inside.
def coupling_inputs(start_abs, divisor, j):
    """(n, m) every fluent's start value in fluent j's units (divided by its divisor)."""
    S = np.atleast_2d(np.asarray(start_abs, float))
    div = np.atleast_2d(np.asarray(divisor, float))
    return S / div[:, j:j + 1]


def ridge_nd(Z, d, lam):
    """(a, b) minimising ||d - a - Z b||^2 + lam * n * ||b||^2 (Z: (n, p), standardised)."""
    Zc, dc = Z - Z.mean(0), d - d.mean()
    A = Zc.T @ Zc + lam * len(d) * np.eye(Z.shape[1])
    try:
        b = np.linalg.solve(A, Zc.T @ dc)
    except np.linalg.LinAlgError:
        b = np.linalg.lstsq(A, Zc.T @ dc, rcond=None)[0]
    return float(d.mean() - Z.mean(0) @ b), b


def fit_effects_dense(start_abs, divisor, delta, groups, fluent_names=None, base=None,
                      min_members=MIN_MEMBERS, min_videos=MIN_VIDEOS, n_folds=N_FOLDS):
    """(intercept, slope, partner_slope, coupling, selection): the law of each fluent in
    every fluent's start value, kept where its held-out error beats the law ``base`` (the
    (intercept, slope, partner_slope, selection) of ``fit_effects_paired`` or of
    ``fit_effects`` with partner_slope None; default: ``fit_effects_paired``'s) gives the
    fluent. ``start_abs`` (n, m) table units, ``divisor`` (n, m), ``delta`` (n, m) model
    coordinates. ``coupling`` (m, m) multiplies F_k in fluent j's change (table units; its
    diagonal 0, a fluent's own value is read by ``slope``); where a fluent takes this law
    its partner slope is 0."""
    S_abs = np.atleast_2d(np.asarray(start_abs, float))
    div = np.atleast_2d(np.asarray(divisor, float))
    D = np.atleast_2d(np.asarray(delta, float))
    groups = np.asarray(groups)
    n, m = D.shape
    if base is None:
        base = fit_effects_paired(S_abs / div, D, partner_values(S_abs, div, fluent_names),
                                  groups, fluent_names, min_members, min_videos, n_folds)
    intercept, slope, cross, sel = base
    intercept, slope = np.array(intercept, float), np.array(slope, float)
    cross = np.zeros(m) if cross is None else np.array(cross, float)
    coupling = np.zeros((m, m))
    n_videos = len(np.unique(groups))
    if n < min_members or n_videos < min_videos:
        return intercept, slope, cross, coupling, sel
    splits = list(GroupKFold(n_splits=min(n_folds, n_videos)).split(D, D, groups))
    dense = {}
    for j in range(m):
        if not D[:, j].std() > 0:
            continue
        X = coupling_inputs(S_abs, div, j)
        sd = X.std(0)
        cols = np.flatnonzero(sd > 0)
        if len(cols) < 2:
            continue
        mu = X[:, cols].mean(0)
        Z = (X[:, cols] - mu) / sd[cols]
        name = fluent_names[j] if fluent_names else str(j)
        e_mean, _ = _cv_errors(S_abs[:, j] / div[:, j], D[:, j], groups, splits)
        others = [e_mean, sel.get("linear", {}).get(name, {}).get("cv_mae_linear"),
                  sel.get("paired", {}).get(name, {}).get("cv_mae_paired")]
        best_other = min(e for e in others if e is not None)
        errs = np.zeros(len(LAMBDAS))
        for fit, out in splits:
            for i, lam in enumerate(LAMBDAS):
                a, b = ridge_nd(Z[fit], D[fit, j], lam)
                errs[i] += np.abs(D[out, j] - a - Z[out] @ b).sum()
        errs /= n
        k = int(np.argmin(errs))
        if errs[k] < best_other:
            a, b = ridge_nd(Z, D[:, j], LAMBDAS[k])
            c = np.zeros(m)
            c[cols] = b / sd[cols]
            intercept[j] = a - float(c[cols] @ mu)
            slope[j], cross[j] = c[j], 0.0
            c[j] = 0.0
            coupling[j] = c
            dense[name] = {"lambda": LAMBDAS[k], "cv_mae_all_fluents": float(errs[k]),
                           "cv_mae_best_other": float(best_other)}
    sel = {**sel, "all_fluents": dense,
           "rule": sel.get("rule", "") + "; in every fluent where that beats the fluent's "
                                         "law"}
    return intercept, slope, cross, coupling, sel


def coupling_term(coupling, start_abs, divisor=None):
    """(n, m) sum_k coupling_jk F_k per fluent (table units), divided by ``divisor`` when
    given (model coordinates)."""
    S = np.atleast_2d(np.asarray(start_abs, float))
    out = S @ np.asarray(coupling, float).T
    return out if divisor is None else out / np.atleast_2d(np.asarray(divisor, float))
