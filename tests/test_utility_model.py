import json

import numpy as np
import pytest
from sklearn.base import clone

from deductive_fold.errors import DataError, ModelError, SchemaError
from deductive_fold.utility import UtilityModel, load_utility, ranking_pairs
from deductive_fold.utility import evaluate as ev
from deductive_fold.utility.synthetic import synthetic_table


@pytest.fixture(scope="module")
def dense(table, split):
    return UtilityModel(ranking="dense").fit(table, split[0])


def test_done_dense_fit_generalises_to_test_videos(dense, table, split):
    test = split[1]
    assert ev.first_last_violations(dense, table, test) == []
    assert ev.dense_pairwise_accuracy(dense, table, test) >= 0.97


def test_pursuit_finds_shape_fluents_first(table, split):
    m = UtilityModel(ranking="dense", pursuit=True).fit(table, split[0])
    assert m.selected_[:2] == ["height", "width"]  # the paper's first two as well
    viol = [t["violations"] for t in m.pursuit_trace_]
    assert viol == sorted(viol, reverse=True) and viol[-1] < 0.01 * m.n_pairs_
    assert ev.first_last_violations(m, table, split[1]) == []
    unused = [j for j, n in enumerate(m.fluent_names_) if n not in m.selected_]
    assert all(np.all(m.values_[j] == 0) for j in unused)


def test_pursuit_recovers_relevant_synthetic_fluents():
    tab = synthetic_table(40, 6, n_fluents=8, relevant=0.0, seed=4)
    # Make f3 and f6 informative; the rest stay pure noise.
    prog = np.tile(np.linspace(0, 1, 6), 40)
    tab.values[:, 2] = prog + np.random.default_rng(0).normal(0, 0.25, len(prog))
    tab.values[:, 5] = -prog ** 2 + np.random.default_rng(1).normal(0, 0.25, len(prog))
    m = UtilityModel(pursuit=True, pursuit_tol=0.005).fit(tab)
    assert set(m.selected_[:2]) == {"f3", "f6"}


def test_sparse_and_dense_pairs(table, split):
    sparse = ranking_pairs(table, split[0], "sparse")
    dense = ranking_pairs(table, split[0], "dense")
    assert len(sparse) == 30
    sizes = [len(table.rows_of(v)) for v in split[0]]
    assert len(dense) == sum(n * (n - 1) // 2 for n in sizes)
    assert np.all(table.frames[dense[:, 1]] > table.frames[dense[:, 0]])
    assert np.all(table.videos[dense[:, 1]] == table.videos[dense[:, 0]])


def test_contributions_gain_and_gibbs(dense, table):
    X = table.values[:10]
    c = dense.contributions(X)
    np.testing.assert_allclose(c.sum(axis=1), dense.utility(X))
    g, per = dense.gain(X[0], X[5])
    assert g == pytest.approx(dense.utility(X[5]) - dense.utility(X[0]))
    np.testing.assert_allclose(per.sum(), g)
    p = dense.gibbs(X)
    assert p.sum() == pytest.approx(1.0)
    assert np.argmax(p) == np.argmax(dense.utility(X))
    # lambda values at the knots equal the stored knot values
    j = dense.fluent_names_.index("height")
    lo, hi = dense.lo_[j], dense.hi_[j]
    x = np.tile(X[0], (len(dense.knots_[j]), 1))
    x[:, j] = lo + dense.knots_[j] * (hi - lo)
    np.testing.assert_allclose(dense.contributions(x)[:, j], dense.values_[j], atol=1e-12)


def test_piecewise_is_clamped_and_linear_extrapolates(table, split):
    pw = UtilityModel().fit(table, split[0])
    lin = UtilityModel(kind="linear").fit(table, split[0])
    x = table.state("31:0")
    far = x.copy()
    far[2] = -5.0       # height far below anything seen
    near = x.copy()
    near[2] = pw.lo_[2]
    assert pw.utility(far) == pytest.approx(pw.utility(near))
    assert lin.utility(far) != pytest.approx(lin.utility(near))
    assert ev.first_last_violations(lin, table, split[1]) == []


def test_save_load_roundtrip(dense, table, tmp_path):
    path = dense.save(tmp_path / "u.json")
    doc = json.loads(path.read_text())
    assert doc["schema"] == "deductive-fold/utility-model" and doc["version"] == 1
    back = load_utility(path)
    np.testing.assert_allclose(back.utility(table.values), dense.utility(table.values))
    assert back.get_params() == dense.get_params()
    assert back.selected_ == dense.selected_
    assert clone(back).get_params() == dense.get_params()


def test_loader_says_what_is_wrong(dense, tmp_path):
    p = tmp_path / "u.json"
    doc = dense.to_dict()
    bad = {"schema": "deductive-fold/plan", "version": 1}
    p.write_text(json.dumps(bad))
    with pytest.raises(SchemaError, match="expected schema"):
        load_utility(p)
    p.write_text(json.dumps({"schema": "deductive-fold/utility-model", "version": 9}))
    with pytest.raises(SchemaError, match="version 9"):
        load_utility(p)
    doc["lambdas"][0]["knots"] = [0.0]
    p.write_text(json.dumps({"schema": "deductive-fold/utility-model", "version": 1, **doc}))
    with pytest.raises(SchemaError, match="bad knots"):
        load_utility(p)
    p.write_text("{not json")
    with pytest.raises(SchemaError, match="not valid JSON"):
        load_utility(p)


def test_bad_inputs_and_parameters(dense, table):
    with pytest.raises(DataError, match="NaN"):
        dense.utility(np.full(12, np.nan))
    with pytest.raises(DataError, match="expects 12"):
        dense.utility(np.zeros(3))
    with pytest.raises(ModelError, match="not fitted"):
        UtilityModel().utility(np.zeros(12))
    with pytest.raises(ModelError, match="n_knots"):
        UtilityModel(n_knots=1).fit(table)
    with pytest.raises(ModelError, match="C must"):
        UtilityModel(C=-1).fit(table)


def test_same_inputs_same_outputs(table, split):
    a = UtilityModel(pursuit=True, seed=3).fit(table, split[0])
    b = UtilityModel(pursuit=True, seed=3).fit(table, split[0])
    np.testing.assert_array_equal(a.utility(table.values), b.utility(table.values))


def test_cross_validation_over_videos(table):
    cv = ev.cross_validate(UtilityModel(), table, k=3, seed=1)
    assert len(cv["folds"]) == 3
    assert sum(f["n_videos"] for f in cv["folds"]) == 45
    assert cv["dense_pairwise_accuracy_mean"] > 0.9
