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


@pytest.mark.parametrize("smoothness, knots, seed", [(1.0, "uniform", 0), (10.0, "quantile", 1)])
def test_smoothness_penalty_fast_solver_reaches_cvxpy_optimum(smoothness, knots, seed):
    tab = synthetic_table(12, 5, n_fluents=4, noise=0.3, seed=seed)
    kw = dict(C=1.0, n_knots=7, knots=knots, smoothness=smoothness, pursuit=False)
    ref = UtilityModel(solver="cvxpy", **kw).fit(tab)
    fast = UtilityModel(solver="liblinear", tol=1e-9, **kw).fit(tab)
    assert fast.objective_ == pytest.approx(ref.objective_, rel=1e-5)
    for a, b in zip(fast.values_, ref.values_):
        np.testing.assert_allclose(a, b, atol=2e-3)
    # The penalty does what it says: the knot values' second differences shrink.
    rough = UtilityModel(solver="cvxpy", **{**kw, "smoothness": 0.0}).fit(tab)
    curv = [sum(float(np.sum(np.diff(v, 2) ** 2)) for v in m.values_) for m in (rough, ref)]
    assert curv[1] < 0.5 * curv[0]


def test_second_differences_are_those_of_the_knot_values():
    from deductive_fold.utility.basis import second_differences

    theta = np.array([0.0, 0.3, 0.5, 1.2, 1.0])
    S = second_differences(np.linspace(0, 1, 5))
    np.testing.assert_allclose(S @ np.diff(theta), np.diff(theta, 2))
    assert second_differences(np.array([0.0, 1.0])).shape == (0, 1)


def test_duality_gap_bounds_the_distance_to_the_optimum():
    """A loose fit's certificate holds: every score difference of the liblinear solution
    lies within the two fits' tie tolerances of CLARABEL's; a tight fit has a small gap."""
    tab = synthetic_table(15, 5, n_fluents=5, noise=0.3, seed=3)
    kw = dict(C=1.0, smoothness=2.0, pursuit=False)
    ref = UtilityModel(solver="cvxpy", **kw).fit(tab)
    for tol in (1e-2, 1e-8):
        fast = UtilityModel(tol=tol, **kw).fit(tab)
        F = fast.features(tab)
        i, j = np.triu_indices(len(F), 1)
        phi = F[i] - F[j]
        d_fast = np.concatenate([np.diff(v) for v in fast.values_])
        d_ref = np.concatenate([np.diff(v) for v in ref.values_])
        err = np.abs(phi @ (d_fast - d_ref))
        # both solutions lie within their own certified radius of the exact optimum
        assert np.all(err <= fast.tie_tolerance(phi) + ref.tie_tolerance(phi))
    assert fast.solver_info_["duality_gap"] < 1e-6
