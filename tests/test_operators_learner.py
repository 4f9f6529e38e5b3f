import numpy as np
import pytest
from sklearn.base import clone

from deductive_fold.datasets import load_segments
from deductive_fold.errors import DataError, ModelError
from deductive_fold.operators import OperatorLearner, Transitions
from deductive_fold.operators.learner import decorrelation_weights
from deductive_fold.operators.relevance import relevance_mask
from deductive_fold.segments import ActionSegment
from deductive_fold.table import FluentTable


@pytest.fixture(scope="module")
def segments():
    return load_segments()


@pytest.fixture(scope="module")
def fitted(table, split, segments):
    return OperatorLearner().fit(table, split[0], segments)


def test_transitions_are_consecutive_key_frames(table, segments):
    tr = Transitions.from_table(table, [1, 2], segments)
    n = len(table.rows_of(1)) + len(table.rows_of(2)) - 2
    assert len(tr) == n
    assert tr.refs[0] == "1:0-1:9" and tr.labels[0] == "fold_right_sleeve"
    assert np.allclose(tr.start[0] + tr.delta[0], tr.end[0])
    assert np.allclose(tr.end[0], tr.start[1])          # chained within a video
    full = Transitions.from_table(table, None, segments)
    assert len(full) == len(table) - len(table.video_ids())
    assert sum(x is None for x in full.labels) == 4      # actions.txt leaves 4 unlabelled


def test_labels_never_change_the_clustering(table, split, segments, fitted):
    """The learner must not use the labels: none, the real ones or scrambled ones give the
    same clusters, regions and effects; only the names differ."""
    plain = OperatorLearner().fit(table, split[0])
    rng = np.random.default_rng(1)
    labels = [s.label for s in segments]
    rng.shuffle(labels)
    scrambled = [ActionSegment(lab, s.video, s.start_frame, s.end_frame, s.line)
                 for lab, s in zip(labels, segments)]
    other = OperatorLearner().fit(table, split[0], scrambled)
    for m in (plain, other):
        assert np.array_equal(m.labels_, fitted.labels_)
        for a, b in zip(m.model_, fitted.model_):
            assert a.members == b.members
            assert np.array_equal(a.relevant, b.relevant)
            assert np.array_equal(a.effect_mean, b.effect_mean)
            assert np.array_equal(a.start_min, b.start_min)
        assert m.model_.epsilon == fitted.model_.epsilon
    assert plain.model_[0].member_labels is None
    assert not any(n.startswith("fold_") for n in plain.model_.names)   # named by changes


def test_number_of_operators_chosen_by_silhouette(fitted):
    sel = fitted.model_.selection
    assert sel["mode"] == "auto" and sel["criterion"] == "silhouette"
    scores = {int(k): v for k, v in sel["scores"].items()}
    assert set(scores) == set(range(2, 13))
    assert sel["k"] == max(scores, key=scores.get) == len(fitted.model_)


def test_override_and_other_criteria(table, split):
    m = OperatorLearner(n_operators=7).fit(table, split[0]).model_
    assert len(m) == 7 and m.selection["mode"] == "fixed"
    for crit in ("calinski_harabasz", "davies_bouldin"):
        m = OperatorLearner(criterion=crit, k_max=6, method="ward").fit(table, split[0]).model_
        assert 2 <= len(m) <= 6 and m.selection["criterion"] == crit


def test_estimator_contract_and_determinism(table, split, fitted):
    twin = clone(fitted).fit(table, split[0], load_segments())
    assert twin.get_params() == fitted.get_params()
    assert twin.model_.to_dict() == fitted.model_.to_dict()


def test_every_operator_is_sound(table, fitted):
    m = fitted.model_
    members = [r for op in m for r in op.members]
    assert sorted(members) == sorted(Transitions.from_table(table, m.training["videos"]).refs)
    for op in m:
        assert op.example_ref in op.members
        a, _, b = op.example_ref.partition("-")
        flat = lambda ref: dict(zip(table.fluent_names, table.state(  # noqa: E731
            ref.split(":")[0] + ":0")))                # each real video starts flat
        assert np.allclose(op.example * m.scales.divisor(flat(a)), table.state(a))
        assert op.precondition_cost(table.state(a), flat(a)) == pytest.approx(0, abs=1e-12)
        assert op.relevant.any()
        assert np.array_equal(op.relevant, op.agree | op.change)
        for ref in op.members:                      # members' own starts are inside
            start = ref.partition("-")[0]
            assert op.in_region(table.state(start), epsilon=0.0, flat=flat(start))
    assert len(set(m.names)) == len(m)
    assert m.names[0].startswith("fold_sleeve")      # ordered as folds happen


def test_relevance_rule():
    start = np.array([[1.0, 0.0, 5.0], [1.0, 1.0, 5.0], [1.02, 2.0, 5.0]])
    delta = np.array([[-1.0, 0.1, 0.0], [-1.2, -0.1, 0.0], [-0.8, 0.0, 0.0]])
    W, agree, change = relevance_mask(start, delta, start_scale=np.array([0.5, 0.5, 0.0]),
                                      delta_scale=np.array([0.5, 0.5, 0.0]))
    assert agree.tolist() == [True, False, False]    # fluent 2 varies; fluent 3 is constant
    assert change.tolist() == [True, False, False]
    assert W.tolist() == [True, False, False]


def test_decorrelation_counts_a_copied_fluent_once():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=200), rng.normal(size=200)
    w = decorrelation_weights(np.column_stack([a, a, a, b, np.zeros(200)]))
    assert np.allclose(w[:3], 1 / np.sqrt(3), atol=1e-3)
    assert w[3] == pytest.approx(1.0, abs=0.1) and w[4] == 1.0


# -- degenerate clusters ------------------------------------------------------------------
def _table(rows, names=("a", "b", "c")):
    """rows: list of (video, frame, values)."""
    v, f, x = zip(*rows)
    return FluentTable(np.array(x, float), v, f, list(names))


def test_one_member_cluster_gets_documented_fallback():
    rows = []
    for v in range(1, 7):          # six videos of the same two-step fold ...
        jitter = 0.01 * v
        rows += [(v, 0, [1 + jitter, 1, 0]), (v, 1, [0.5 + jitter, 1, 0]), (v, 2, [0.5, 0.5, 0])]
    rows += [(7, 0, [1, 1, 0]), (7, 1, [3, 3, 0])]   # ... and one odd transition
    learner = OperatorLearner(n_operators=3).fit(_table(rows))
    m = learner.model_
    single = [op for op in m if op.n_members == 1]
    assert len(single) == 1
    op = single[0]
    assert np.allclose(op.effect_std, 0) and op.cost_scale == 1.0
    assert op.relevant_fluents == ["a", "b"]                  # c is constant: never relevant
    assert any("one member" in n for n in op.notes)
    assert any("constant" in n for n in m.notes)
    assert any(op.name in n and "one member" in n for n in m.notes)
    assert op.in_region(op.example) and op.precondition_probability(op.example) == 1.0
    assert np.all(np.isfinite(m.precondition_costs([1, 1, 0])))


def test_all_equal_transitions_give_one_operator():
    rows = [(v, f, [1.0 - 0.5 * f, 2.0, 3.0]) for v in range(1, 5) for f in range(2)]
    m = OperatorLearner().fit(_table(rows)).model_
    assert len(m) == 1 and m.selection["mode"] == "fallback"
    assert any("distinct" in n for n in m.notes)
    op = m[0]
    assert op.n_members == 4 and np.allclose(op.effect_std, 0)
    assert op.in_region(op.example)


def test_too_few_distinct_transitions_for_a_fixed_k():
    rows = [(v, f, [1.0 - 0.5 * f, 2.0, 3.0]) for v in range(1, 4) for f in range(2)]
    with pytest.raises(ModelError, match="cannot make 2 operators from 1 distinct"):
        OperatorLearner(n_operators=2).fit(_table(rows))


def test_no_transitions_is_a_clear_error():
    with pytest.raises(ModelError, match="no transitions"):
        OperatorLearner().fit(_table([(1, 0, [1, 2, 3]), (2, 0, [1, 2, 3])]))


@pytest.mark.parametrize("params, words", [
    ({"criterion": "bic"}, "criterion"), ({"k_min": 1}, "k_min"),
    ({"n_operators": 0}, "n_operators"),
    ({"epsilon": -1}, "epsilon"), ({"start_weight": -0.1}, "start_weight"),
    ({"cluster_on": "labels"}, "cluster_on"),
])
def test_bad_hyperparameters(table, params, words):
    with pytest.raises(ModelError, match=words):
        OperatorLearner(**params).fit(table, [1, 2, 3])


def test_clustering_on_extent_ratios_sets_the_horizontal_thirds_apart(table, split, segments,
                                                                       tmp_path):
    """cluster_on="extent_ratios": the clustering sees only what a fold keeps of width,
    height and area, which puts all 13 horizontal third folds of the training videos in one
    operator (named by its majority, fold_third_h), where the default joins them to the
    halves; the model file keeps the features, and assign() reproduces the clustering."""
    from deductive_fold.operators import load_operators
    from deductive_fold.operators.labels import mirror_merged

    learner = OperatorLearner(cluster_on="extent_ratios").fit(table, split[0], segments)
    model = learner.model_
    labels = np.array([mirror_merged(x) for x in learner.transitions_.labels], dtype=object)
    assert "fold_third_h" in model.names
    third = model.names.index("fold_third_h")
    assert np.all(learner.labels_[labels == "fold_third_h"] == third)
    default = OperatorLearner().fit(table, split[0], segments)
    assert not any("third" in n for n in default.model_.names)
    path = model.save(tmp_path / "ops.json")
    back = load_operators(path)
    assert back.features["cluster_on"] == "extent_ratios"
    trans = learner.transitions_
    assert np.array_equal(back.assign(trans.start, trans.delta), learner.labels_)
    assert np.array_equal(default.model_.assign(trans.start, trans.delta), default.labels_)


def test_extent_ratios_need_positive_extents():
    rows = [(1, 0, [1.0, 0.5, 0.3]), (1, 1, [0.6, 0.5, 0.3]), (1, 2, [0.6, 0.0, 0.3]),
            (2, 0, [1.0, 0.5, 0.3]), (2, 1, [0.5, 0.5, 0.3])]
    with pytest.raises(DataError, match="height 0 is not > 0"):
        OperatorLearner(cluster_on="extent_ratios").fit(_table(rows, ["width", "height", "x"]))
    with pytest.raises(DataError, match="needs the fluents width, height"):
        OperatorLearner(cluster_on="extent_ratios").fit(_table(rows))
