"""Solvers of the max-margin ranking problem (paper eq. 2) in the lambda increments d:

    minimise  1/2 ||d||^2 + 1/2 ||P d||^2 + C * sum_i xi_i
    s.t.      D_i . d >= 1 - xi_i,  xi_i >= 0

where each row D_i is features(later) - features(earlier) of one ranking pair and P (the
smoothness penalty, optional) stacks sqrt(smoothness) times the second differences of each
lambda's knot values (``basis.second_differences``).

``cvxpy`` states it literally and solves it with CLARABEL: the reference. ``liblinear``
solves the same objective by dual coordinate descent (scikit-learn's LinearSVC with hinge
loss and no intercept): with Q = I + P'P = R'R (Cholesky), w = R d turns the problem into a
plain ranking SVM in w on the rows D R^-1; each pair becomes one sample, half of them
sign-flipped so both classes exist, which leaves every hinge term unchanged. It is much
faster and reaches the cvxpy optimum to solver tolerance (tests/test_utility_solvers.py).

Every solution carries a certificate of how far it can be from the exact optimum:
``duality_gap`` builds a dual-feasible point from it and bounds P(w) - P(w*) >= 1/2
||w - w*||^2 (the objective is 1-strongly convex in w), so ``radius`` = sqrt(2 gap) bounds
||w - w*||. A score difference phi . d then differs from the optimum's by at most
||R^-T phi|| * radius: within that, its sign is the solver's, not the data's (a tie).
"""

import warnings

import numpy as np
import scipy.sparse as sp
from scipy.linalg import solve_triangular
from scipy.optimize import lsq_linear

from ..errors import ModelError
from .params import MAX_C, SOLVERS  # noqa: F401 (MAX_C: read here by tests and the README)

NUMERIC_FLOOR = 1e-9     # below this a score difference is float round-off at any gap


def penalty_factor(P, p):
    """Upper-triangular R with R'R = I + P'P (the identity when there is no penalty)."""
    if P is None or P.shape[0] == 0:
        return np.eye(p)
    P = P.toarray() if sp.issparse(P) else np.asarray(P, float)
    return np.linalg.cholesky(np.eye(p) + P.T @ P).T


def objective(d, D, C, P=None):
    margins = D @ d
    smooth = 0.0 if P is None or P.shape[0] == 0 else float(np.sum((P @ d) ** 2))
    return 0.5 * float(d @ d) + 0.5 * smooth + C * float(np.maximum(0.0, 1.0 - margins).sum())


def duality_gap(d, D, C, P=None, band=1e-3):
    """P(d) - dual(alpha) >= P(d) - P(d*) for a dual-feasible alpha (0 <= alpha <= C)
    built from d: C on violated pairs, 0 on pairs beyond the margin, and on pairs within
    ``band`` of it the box-constrained least squares fit of the stationarity condition
    Q d = D' alpha. Weak duality makes it a bound whatever alpha is; the fit makes it tight."""
    Dm = D.toarray() if sp.issparse(D) else np.asarray(D, float)
    n, p = Dm.shape
    if p == 0:
        return 0.0
    R = penalty_factor(P, p)
    Dw = solve_triangular(R, Dm.T, trans="T").T          # D R^-1
    w = R @ d
    m = Dm @ d
    alpha = np.where(m < 1.0 - band, C, 0.0)
    free = np.abs(m - 1.0) <= band
    if free.any():
        target = w - Dw[~free].T @ alpha[~free]
        alpha[free] = lsq_linear(Dw[free].T, target, bounds=(0.0, C), method="bvls").x
    v = Dw.T @ alpha
    dual = float(alpha.sum() - 0.5 * v @ v)
    return max(objective(d, Dm, C, P) - dual, 0.0)


def score_bound(phi, R, radius):
    """Largest change of each score difference phi . d (rows of ``phi``) between the
    solution and the exact optimum: ||R^-T phi|| * radius, with the numeric floor."""
    phi = np.atleast_2d(np.asarray(phi, float))
    if phi.shape[1] == 0:
        return np.full(len(phi), NUMERIC_FLOOR)
    g = phi @ solve_triangular(R, np.eye(len(R)))         # rows (R^-T phi)^T = phi R^-1
    return np.linalg.norm(g, axis=1) * radius + NUMERIC_FLOOR


def solve_ranking_svm(D, C=1.0, solver="liblinear", tol=1e-6, max_iter=100_000, seed=0,
                      P=None, certify=True):
    """Return (d, info) for the pair-difference matrix ``D`` (dense or scipy sparse) and
    the optional smoothness rows ``P``; ``info`` carries the objective and, if
    ``certify``, the duality gap and the radius sqrt(2 gap) of the optimum's ball in w."""
    n, p = D.shape
    if n == 0:
        raise ModelError("no ranking pairs to learn from (need videos with >= 2 key frames)")
    if p == 0:
        return np.zeros(0), {"solver": solver, "objective": C * n, "converged": True,
                             "duality_gap": 0.0, "radius": 0.0}
    if solver == "cvxpy":
        d, info = _solve_cvxpy(D, C, P)
    elif solver == "liblinear":
        d, info = _solve_liblinear(D, C, tol, max_iter, seed, P)
    else:
        raise ModelError(f"unknown solver {solver!r} (choose from {', '.join(SOLVERS)})")
    info["objective"] = objective(d, D, C, P)
    if certify:
        gap = duality_gap(d, D, C, P)
        info.update(duality_gap=gap, radius=float(np.sqrt(2 * gap)))
    return d, info


def _solve_cvxpy(D, C, P):
    import cvxpy as cp

    Dm = D.toarray() if sp.issparse(D) else np.asarray(D)
    n, p = Dm.shape
    d = cp.Variable(p)
    xi = cp.Variable(n, nonneg=True)
    reg = 0.5 * cp.sum_squares(d)
    if P is not None and P.shape[0]:
        reg = reg + 0.5 * cp.sum_squares((P.toarray() if sp.issparse(P) else P) @ d)
    prob = cp.Problem(cp.Minimize(reg + C * cp.sum(xi)), [Dm @ d >= 1 - xi])
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        raise ModelError(f"CLARABEL failed on the ranking problem: {exc}") from None
    if d.value is None:
        raise ModelError(f"the ranking problem has no solution (status {prob.status})")
    return np.asarray(d.value, float), {"solver": "cvxpy/CLARABEL", "status": prob.status,
                                        "converged": prob.status == "optimal"}


def _solve_liblinear(D, C, tol, max_iter, seed, P):
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.svm import LinearSVC

    n, p = D.shape
    R = None if P is None or P.shape[0] == 0 else penalty_factor(P, p)
    X = D if R is None else solve_triangular(R, (D.toarray() if sp.issparse(D) else D).T,
                                             trans="T").T
    if n == 1:
        # One pair: w = a * X_1 with a = min(C, 1 / ||X_1||^2) solves it exactly
        # (liblinear needs two classes, which one pair cannot give).
        row = np.asarray(X.toarray() if sp.issparse(X) else X, float).ravel()
        nn = float(row @ row)
        w = row * (min(C, 1.0 / nn) if nn > 0 else 0.0)
        info = {"solver": "closed form (one pair)", "converged": True}
    else:
        y = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
        Xs = (sp.diags(y) @ X).tocsr() if sp.issparse(X) else X * y[:, None]
        svc = LinearSVC(loss="hinge", dual=True, C=C, fit_intercept=False, tol=tol,
                        max_iter=max_iter, random_state=seed)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ConvergenceWarning)
            svc.fit(Xs, y)
        w = svc.coef_.ravel().astype(float)
        info = {"solver": "liblinear", "iterations": int(np.max(svc.n_iter_)),
                "converged": not any(issubclass(x.category, ConvergenceWarning)
                                     for x in caught)}
    d = w if R is None else solve_triangular(R, w)
    return d, info
