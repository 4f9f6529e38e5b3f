"""Solvers of the max-margin ranking problem (paper eq. 2) in the lambda increments d:

    minimise  1/2 ||d||^2 + C * sum_i xi_i
    s.t.      D_i . d >= 1 - xi_i,  xi_i >= 0

where each row D_i is features(later) - features(earlier) of one ranking pair.

``cvxpy`` states it literally and solves it with CLARABEL: the reference. ``liblinear``
solves the same objective by dual coordinate descent (scikit-learn's LinearSVC with hinge
loss and no intercept): each pair becomes one sample, half of them sign-flipped so both
classes exist, which leaves every hinge term unchanged. It is much faster and reaches the
cvxpy optimum to solver tolerance (tests/test_utility_solvers.py checks it).
"""

import warnings

import numpy as np
import scipy.sparse as sp

from ..errors import ModelError

SOLVERS = ("liblinear", "cvxpy")


def objective(d, D, C):
    margins = D @ d
    return 0.5 * float(d @ d) + C * float(np.maximum(0.0, 1.0 - margins).sum())


def solve_ranking_svm(D, C=1.0, solver="liblinear", tol=1e-6, max_iter=100_000, seed=0):
    """Return (d, info) for the pair-difference matrix ``D`` (dense or scipy sparse)."""
    n, p = D.shape
    if n == 0:
        raise ModelError("no ranking pairs to learn from (need videos with >= 2 key frames)")
    if p == 0:
        return np.zeros(0), {"solver": solver, "objective": C * n, "converged": True}
    if n == 1 and solver == "liblinear":
        # One pair: d = a * D_1 with a = min(C, 1 / ||D_1||^2) solves eq. 2 exactly
        # (liblinear needs two classes, which one pair cannot give).
        row = np.asarray(D.toarray() if sp.issparse(D) else D, float).ravel()
        nn = float(row @ row)
        d = row * (min(C, 1.0 / nn) if nn > 0 else 0.0)
        return d, {"solver": "closed form (one pair)", "objective": objective(d, row[None], C),
                   "converged": True}
    if solver == "cvxpy":
        return _solve_cvxpy(D, C)
    if solver == "liblinear":
        return _solve_liblinear(D, C, tol, max_iter, seed)
    raise ModelError(f"unknown solver {solver!r} (choose from {', '.join(SOLVERS)})")


def _solve_cvxpy(D, C):
    import cvxpy as cp

    Dm = D.toarray() if sp.issparse(D) else np.asarray(D)
    n, p = Dm.shape
    d = cp.Variable(p)
    xi = cp.Variable(n, nonneg=True)
    prob = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(d) + C * cp.sum(xi)), [Dm @ d >= 1 - xi])
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        raise ModelError(f"CLARABEL failed on the ranking problem: {exc}") from None
    if d.value is None:
        raise ModelError(f"the ranking problem has no solution (status {prob.status})")
    dv = np.asarray(d.value, float)
    return dv, {"solver": "cvxpy/CLARABEL", "objective": objective(dv, Dm, C),
                "status": prob.status, "converged": prob.status == "optimal"}


def _solve_liblinear(D, C, tol, max_iter, seed):
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.svm import LinearSVC

    n = D.shape[0]
    y = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    X = (sp.diags(y) @ D).tocsr() if sp.issparse(D) else D * y[:, None]
    svc = LinearSVC(loss="hinge", dual=True, C=C, fit_intercept=False, tol=tol,
                    max_iter=max_iter, random_state=seed)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConvergenceWarning)
        svc.fit(X, y)
    converged = not any(issubclass(w.category, ConvergenceWarning) for w in caught)
    d = svc.coef_.ravel().astype(float)
    return d, {"solver": "liblinear", "objective": objective(d, D, C),
               "iterations": int(np.max(svc.n_iter_)), "converged": converged}
