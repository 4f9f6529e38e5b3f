import json

import numpy as np
import pytest

from deductive_fold.datasets import load_segments
from deductive_fold.errors import DataError, ModelError, SchemaError
from deductive_fold.operators import OperatorLearner, load_operators
from deductive_fold.operators import evaluate as ev
from deductive_fold.operators.labels import majority, mirror_merged
from deductive_fold.operators.model import FLAT_CEILING


@pytest.fixture(scope="module")
def learner(table, split):
    return OperatorLearner().fit(table, split[0], load_segments())


@pytest.fixture(scope="module")
def model(learner):
    return learner.model_


def test_save_load_round_trip(model, tmp_path, table):
    path = model.save(tmp_path / "ops.json")
    doc = json.loads(path.read_text())
    assert doc["schema"] == "deductive-fold/operator-model" and doc["version"] == 5
    back = load_operators(path)
    assert back.to_dict() == model.to_dict()
    x = table.state("40:0")
    flat = dict(zip(table.fluent_names, x))
    for a, b in zip(model, back):
        assert a.precondition_cost(x, flat) == b.precondition_cost(x, flat)
        assert a.in_region(x, flat=flat) == b.in_region(x, flat=flat)
        assert np.array_equal(a.apply(x, flat), b.apply(x, flat))


def test_version_1_files_still_read(model, tmp_path, table):
    """A version-1 file (mean effects, absolute fluents) reads as a model whose effect is
    the mean change everywhere and that needs no flat extents."""
    doc = json.loads(model.save(tmp_path / "v2.json").read_text())
    doc["version"] = 1
    del doc["scales"]["relative_fluents"]
    del doc["scales"]["body_ratio"]          # of the relative fluents: none in version 1
    for key in ("support_min", "support_max"):
        del doc["demonstrations"][key]
    for op in doc["operators"]:
        op["effect"] = {k: op["effect"][k] for k in ("mean", "std")}
    (tmp_path / "v1.json").write_text(json.dumps(doc))
    old = load_operators(tmp_path / "v1.json")
    x = table.state("40:0")
    for op in old:
        assert not op.linear.any() and np.allclose(op.apply(x) - x, op.effect_mean)
        assert op.precondition_cost(x) >= 0


def test_schema_errors_say_what_is_wrong(model, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"schema": "deductive-fold/utility-model", "version": 1}))
    with pytest.raises(SchemaError, match="expected schema 'deductive-fold/operator-model'"):
        load_operators(bad)
    doc = json.loads(model.save(tmp_path / "ok.json").read_text())
    doc["operators"][0]["effect"]["mean"] = [0.0, 1.0]
    bad.write_text(json.dumps(doc))
    with pytest.raises(SchemaError, match=r"operators\[0\].effect.mean: expected 12 numbers"):
        load_operators(bad)
    doc = json.loads((tmp_path / "ok.json").read_text())
    doc["operators"][0]["relevant_fluents"] = ["wingspan"]
    bad.write_text(json.dumps(doc))
    with pytest.raises(SchemaError, match="relevant_fluents.0.: unknown name 'wingspan'"):
        load_operators(bad)
    with pytest.raises(SchemaError, match="file not found"):
        load_operators(tmp_path / "missing.json")


def test_missing_or_short_feature_and_demonstration_fields(model, tmp_path):
    """A SchemaError naming the file and field, not a KeyError from deep inside."""
    bad = tmp_path / "bad.json"
    for part, key, value, message in (
            ("features", "centres", None, "features.centres: missing"),
            ("demonstrations", "final_std", None, "demonstrations.final_std: missing"),
            ("demonstrations", "state_std", [1.0], r"demonstrations.state_std: expected 12"),
            ("demonstrations", "goal_fluents", ["wingspan"], "goal_fluents.0.: unknown name"),
            ("features", "cluster_on", "labels", "features.cluster_on: must be one of"),
            ("features", "cluster_on", "extent_ratios", "features.ratio_mean: missing")):
        doc = json.loads(model.save(tmp_path / "ok.json").read_text())
        if value is None:
            del doc[part][key]
        else:
            doc[part][key] = value
        bad.write_text(json.dumps(doc))
        with pytest.raises(SchemaError, match=message) as err:
            load_operators(bad)
        assert str(bad) in str(err.value)


ONE = {"width": 1.0, "height": 1.0}     # a flat garment of unit extents: model units


def test_precondition_cost_probability_and_region(model, table):
    op = model[0]
    pg_u = op.example
    assert op.precondition_cost(pg_u, ONE) == 0 and op.precondition_probability(pg_u, ONE) == 1
    far = pg_u.copy()
    j = int(np.flatnonzero(op.relevant)[0])
    far[j] += 3 * model.scales.start_std[j]
    assert op.precondition_cost(far, ONE) == pytest.approx(3.0)
    assert op.precondition_probability(far, ONE) == pytest.approx(np.exp(-4.5 / op.cost_scale ** 2))
    irrelevant = [k for k in range(model.n_fluents) if not op.relevant[k]]
    if irrelevant:                       # changing a fluent outside W costs nothing
        y = pg_u.copy()
        y[irrelevant[0]] += 100
        assert op.precondition_cost(y, ONE) == 0 and op.in_region(y, flat=ONE)
    lo, hi = op.region()
    inside = np.where(op.relevant, hi, pg_u)
    assert op.in_region(inside, flat=ONE)
    just_out = inside.copy()
    just_out[j] = hi[j] + 1e-9
    assert not op.in_region(just_out, flat=ONE)
    # the region is the members' box widened by epsilon x range ...
    pad = model.epsilon * model.scales.start_range
    assert lo[j] == pytest.approx(op.start_min[j] - pad[j])
    # ... but for an upper bound on a relative extent at the flat size or beyond, which is
    # lifted to FLAT_CEILING times it (fold_sleeve starts flat: its width and height)
    top = op.start_max + pad
    lifted = model.scales.relative & op.region_mask & (top >= 1.0)
    assert lifted[j] and (hi[lifted] == np.maximum(top[lifted], FLAT_CEILING)).all()
    assert (hi[op.region_mask & ~lifted] == top[op.region_mask & ~lifted]).all()
    seen_wider = pg_u.copy()
    seen_wider[lifted] = 1.05
    assert op.in_region(seen_wider, flat=ONE)
    # a bound under the flat size stays, and epsilon widens it
    other = next(o for o in model.operators
                 if (o.region_mask & ~(model.scales.relative & (o.start_max + pad >= 1.0))).any())
    lo2, hi2 = other.region()
    k = int(np.flatnonzero(other.region_mask & (hi2 < 1.0))[0])
    out2 = other.example.copy()
    out2[other.region_mask] = (lo2[other.region_mask] + hi2[other.region_mask]) / 2
    assert other.in_region(out2, flat=ONE)
    out2[k] = hi2[k] + 1e-9
    assert not other.in_region(out2, flat=ONE)
    assert other.in_region(out2, epsilon=model.epsilon + 0.01, flat=ONE)
    # vectorised over states
    X = np.stack([pg_u, far])
    assert op.precondition_cost(X, ONE).shape == (2,) and op.in_region(X, flat=ONE).shape == (2,)


def test_effect_and_apply(model, table):
    op = model.operator(model.names[1])
    x = table.state("31:0")
    flat = dict(zip(table.fluent_names, x))
    div = model.scales.divisor(flat)
    # dF = (intercept + slope * F / flat) * flat, per fluent
    assert np.allclose(op.apply(x, flat) - x,
                       (op.effect_intercept + op.effect_slope * x / div) * div)
    assert np.allclose(op.apply(x, ONE) - x, op.effect_intercept + op.effect_slope * x)
    assert op.linear.any() and not op.linear.all()     # some changes depend on the state
    assert op.spread.shape == op.effect.shape and np.all(op.spread >= 0)
    assert np.array_equal(model.apply(x, op.name, flat), op.apply(x, flat))
    with pytest.raises(ModelError, match="relative to the garment's flat extents"):
        op.apply(x)
    with pytest.raises(ModelError, match="no operator 'nope'"):
        model.operator("nope")
    with pytest.raises(DataError, match="12"):
        model.as_state([1.0, 2.0])
    assert np.array_equal(model.as_state(dict(zip(model.fluent_names, x))), x)


def test_assignment_without_labels_matches_membership(model, learner):
    tr = learner.transitions_
    assigned = model.assign_transitions(tr)
    assert np.mean(assigned == learner.labels_) > 0.95   # k-means: nearest centre


def test_applicable_operators(model, table):
    x = table.state("31:0")
    flat = dict(zip(table.fluent_names, x))
    names = [op.name for op in model.applicable(x, flat=flat)]
    assert names and all(model.operator(n).in_region(x, flat=flat) for n in names)
    assert len(model.precondition_costs(x, flat)) == len(model)


def test_mirror_merged_labels():
    assert mirror_merged("fold_left_sleeve") == mirror_merged("fold_right_sleeve") == "fold_sleeve"
    assert mirror_merged("fold_half_h_from_top") == "fold_half_h"
    assert mirror_merged("fold_third_v_from_right") == "fold_third_v"
    assert mirror_merged("fold_sleeves") == "fold_sleeves"
    assert mirror_merged(None) is None
    assert majority(["b", "a", "b", None, "a"]) == "a" and majority([None]) is None
    merged = {mirror_merged(s.label) for s in load_segments()}
    assert len(merged) == 6


def test_done_means_on_the_paper_split(model, table, split):
    """Operators learned on the 30 training videos, judged on the 15 test videos."""
    res = ev.evaluate(model, table, split[1], load_segments())
    assert res["n_test_videos"] == 15 and res["n_test_transitions"] == 73
    assert res["precondition_recall"] >= 0.90
    assert res["agreement_train"]["ari_merged"] >= 0.4
    assert res["agreement_test"]["ari_merged"] >= 0.4
    for part in ("agreement_train", "agreement_test"):
        a = res[part]
        assert a["n_merged_labels"] < a["n_labels"]
        assert a["ari_merged"] > a["ari"]    # mirror variants are indistinguishable
    assert set(res["effect_error"]) == set(model.fluent_names)
    # better than predicting the same mean change for every transition, in every fluent
    assert all(0 < v < 1 for v in res["effect_error_relative"].values())
    assert sum(r["n_test"] for r in res["per_operator"]) == 73


def test_evaluate_needs_test_videos(model, table):
    with pytest.raises(DataError, match="no test videos"):
        ev.evaluate(model, table, [])


def test_operators_share_the_models_scales_and_epsilon(model, tmp_path):
    """One owner: the model's FluentScales and epsilon, which each operator is made with;
    nothing is injected into an operator afterwards."""
    from dataclasses import replace

    from deductive_fold.operators import FluentScales, OperatorModel

    sc = model.scales
    assert all(op.scales is sc and op.epsilon == model.epsilon for op in model)
    assert model.fluent_names == sc.fluent_names == model[0].fluent_names
    assert np.array_equal(sc.s, np.where(sc.start_std > 0, sc.start_std, 1.0))
    assert np.array_equal(sc.nonzero("delta_std"), np.where(sc.delta_std > 0, sc.delta_std, 1))
    with pytest.raises(ValueError):
        sc.start_std[0] = 1.0                      # shared, so read-only
    doc = json.loads(model.save(tmp_path / "ops.json").read_text())
    assert doc["scales"] == {"start_std": sc.start_std.tolist(),
                             "start_range": sc.start_range.tolist(),
                             "delta_std": sc.delta_std.tolist(),
                             "relative_fluents": ["width", "height"],
                             "body_ratio": sc.body_ratio}
    back = load_operators(tmp_path / "ops.json")
    assert all(op.scales is back.scales for op in back)
    other = FluentScales(fluent_names=sc.fluent_names, start_std=sc.start_std * 2,
                         start_range=sc.start_range, delta_std=sc.delta_std)
    parts = dict(units=model.units, scales=sc, epsilon=model.epsilon, features=model.features,
                 selection=model.selection, demonstrations=model.demonstrations,
                 training=model.training, hyperparameters=model.hyperparameters)
    for op in (replace(model[0], scales=other), replace(model[0], epsilon=0.3)):
        with pytest.raises(ModelError, match="other scales or another epsilon"):
            OperatorModel(operators=[op], **parts)
    with pytest.raises(TypeError):                 # keyword-only
        OperatorModel(model.units, sc, model.epsilon, list(model))
    with pytest.raises(ValueError, match=r"scales.delta_std has shape \(2,\)"):
        FluentScales(fluent_names=sc.fluent_names, start_std=sc.start_std,
                     start_range=sc.start_range, delta_std=[1.0, 2.0])


def test_learner_notes_name_the_operators(table):
    """Per-operator notes carry the operator's final name (no note is parsed back)."""
    m = OperatorLearner(n_operators=7).fit(table, [1, 2, 3]).model_
    per_op = [n for n in m.notes if n.startswith("operator ")]
    assert per_op
    for note in per_op:
        name, _, text = note[len("operator "):].partition(": ")
        assert text in m.operator(name).notes
    assert sum(len(op.notes) for op in m) == len(per_op)
