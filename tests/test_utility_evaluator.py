"""The utility model's own fast evaluator is the model: the same U and lambdas as
``utility``/``contributions`` for every kind of fit, on states inside and far outside the
training range, in any column order."""

import numpy as np
import pytest

from deductive_fold.errors import ModelError
from deductive_fold.utility import UtilityEvaluator, UtilityModel

KINDS = {
    "piecewise dense pursuit": dict(ranking="dense", pursuit=True),
    "piecewise dense": dict(ranking="dense", pursuit=False),
    "piecewise sparse quantile": dict(ranking="sparse", knots="quantile", n_knots=8,
                                      pursuit=False),
    "linear dense": dict(kind="linear", ranking="dense", pursuit=False),
    "linear sparse": dict(kind="linear", ranking="sparse", pursuit=False),
}


@pytest.fixture(scope="module", params=list(KINDS))
def fitted(request, table, split):
    return request.param, UtilityModel(**KINDS[request.param]).fit(table, split[0])


@pytest.fixture(scope="module")
def states(table):
    """Key frames with noise, and states far below and above every training value."""
    X = table.values
    lo, hi = X.min(axis=0), X.max(axis=0)
    rng = np.random.default_rng(0)
    noisy = X + rng.normal(0, 0.3, X.shape) * (hi - lo)
    far = np.vstack([lo - (1 + rng.random(X.shape[1])) * (hi - lo),
                     hi + (1 + rng.random(X.shape[1])) * (hi - lo)])
    return np.vstack([X, noisy, far]), far


def test_evaluator_is_the_model(fitted, states, table):
    name, model = fitted
    X, _ = states
    # the states as a planning space holds them: other column order, one extra column
    order = list(np.random.default_rng(1).permutation(len(table.fluent_names)))
    names = [table.fluent_names[j] for j in order] + ["not_a_model_fluent"]
    Xs = np.column_stack([X[:, order], np.full(len(X), 123.0)])
    ev = model.evaluator(names)
    assert isinstance(ev, UtilityEvaluator) and ev.model_fluent_names == model.fluent_names_
    assert np.array_equal(ev.contributions(Xs), model.contributions(X)), name
    assert np.allclose(ev(Xs), model.utility(X), rtol=0, atol=1e-12), name
    assert np.array_equal(ev.utility(Xs[:1]), ev(Xs[0]))       # one state is a row too
    # the default column order is the model's own
    assert np.allclose(model.evaluator()(X), model.utility(X), rtol=0, atol=1e-12)


def test_outside_the_training_range(fitted, states):
    """A piecewise lambda is held constant beyond the range, the linear baseline goes on:
    the evaluator follows the model's extrapolation, not a fixed rule."""
    name, model = fitted
    _, far = states
    ev = model.evaluator()
    clipped = np.clip(far, model.lo_, model.hi_)
    moved = ~np.isclose(ev.contributions(far), ev.contributions(clipped), rtol=0, atol=1e-12)
    used = np.array([np.any(v != 0) for v in model.values_])
    if model.kind == "linear":
        assert model.extrapolate_ and moved[:, used].all(), name
    else:
        assert not model.extrapolate_ and not moved.any(), name
    assert np.allclose(ev(far), model.utility(far), rtol=0, atol=1e-12)


def test_pursuit_leaves_zero_lambdas_the_evaluator_skips(table, split):
    model = UtilityModel(**KINDS["piecewise dense pursuit"]).fit(table, split[0])
    zero = [n for n, v in zip(model.fluent_names_, model.values_) if not np.any(v != 0)]
    assert zero and len(zero) < len(model.fluent_names_)
    ev = model.evaluator()
    assert np.all(ev.contributions(table.values)[:, [model.fluent_names_.index(n)
                                                     for n in zero]] == 0)


def test_evaluator_needs_a_fitted_model_and_its_fluents(fitted, table):
    _, model = fitted
    with pytest.raises(ModelError, match="not fitted"):
        UtilityModel().evaluator()
    with pytest.raises(ModelError, match=r"needs fluents \['width'\]"):
        model.evaluator([n for n in table.fluent_names if n != "width"])
