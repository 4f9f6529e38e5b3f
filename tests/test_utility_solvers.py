import numpy as np
import pytest

from deductive_fold.utility import UtilityModel
from deductive_fold.utility.solvers import objective, solve_ranking_svm
from deductive_fold.utility.synthetic import synthetic_table


@pytest.mark.parametrize("C, seed", [(0.1, 0), (1.0, 1), (10.0, 2)])
def test_fast_solver_reaches_cvxpy_optimum(C, seed):
    tab = synthetic_table(15, 5, n_fluents=6, noise=0.3, seed=seed)
    ref = UtilityModel(solver="cvxpy", C=C, pursuit=False).fit(tab)
    fast = UtilityModel(solver="liblinear", C=C, tol=1e-8, pursuit=False).fit(tab)
    assert fast.objective_ == pytest.approx(ref.objective_, rel=1e-5)
    np.testing.assert_allclose(fast.utility(tab), ref.utility(tab), atol=1e-3)


def test_bundled_fit_matches_cvxpy(table, split):
    ref = UtilityModel(solver="cvxpy", pursuit=False).fit(table, split[0])
    fast = UtilityModel(pursuit=False).fit(table, split[0])
    assert fast.objective_ == pytest.approx(ref.objective_, rel=1e-4)


def test_objective_is_eq2():
    D = np.array([[1.0, 0.0], [0.0, -1.0]])
    d = np.array([2.0, 0.5])
    # 1/2 (4 + 0.25) + C * (max(0, 1-2) + max(0, 1+0.5))
    assert objective(d, D, 2.0) == pytest.approx(2.125 + 3.0)
    # Separable: the hard-margin optimum is d = (1, -1) for both solvers.
    for solver in ("cvxpy", "liblinear"):
        d_opt, info = solve_ranking_svm(D, C=100.0, solver=solver, tol=1e-8)
        np.testing.assert_allclose(d_opt, [1.0, -1.0], atol=1e-4)
        assert info["objective"] == pytest.approx(1.0, abs=1e-4)


def test_single_pair_closed_form_matches_cvxpy():
    D = np.array([[0.5, -0.25, 0.0]])
    for C in (0.1, 10.0):
        d_fast, info = solve_ranking_svm(D, C=C)
        d_ref, ref = solve_ranking_svm(D, C=C, solver="cvxpy")
        np.testing.assert_allclose(d_fast, d_ref, atol=1e-5)
        assert info["objective"] == pytest.approx(ref["objective"], rel=1e-5)
