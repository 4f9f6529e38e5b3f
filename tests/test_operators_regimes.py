"""Regime splits of an operator's effect: the estimator recovers a piecewise-linear law, the
saved model keeps it, and the PDDL holds exactly what the planner uses (one action per
part, the part's condition a precondition)."""

import itertools
import json

import numpy as np
import pytest

from deductive_fold.errors import SchemaError
from deductive_fold.operators import load_operators
from deductive_fold.operators.effects import beats_held_out, fit_regimes
from deductive_fold.operators.model import VERSION, OperatorModel
from deductive_fold.operators.refine import refine_effects

NAMES = ["width", "height", "thickness"]


def _piecewise(n=240, n_groups=12, seed=0, split=True):
    """Synthetic transitions: a fold that halves the height of a sheet (height >= 0.5
    width) and takes a fixed 0.05 off a strip; width and thickness change linearly."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.3, 1.0, n)
    h = w * rng.uniform(0.15, 1.2, n)
    th = rng.uniform(0.005, 0.05, n)
    start = np.column_stack([w, h, th])
    sheet = h >= 0.5 * w
    dh = np.where(sheet, -0.5 * h, -0.05) if split else -0.3 * h
    delta = np.column_stack([-0.1 * w + 0.02, dh, th]) + rng.normal(0, 0.004, (n, 3))
    groups = np.repeat(np.arange(n_groups), n // n_groups)
    return start, delta, groups, sheet


def test_the_split_recovers_a_known_piecewise_linear_effect():
    start, delta, groups, sheet = _piecewise()
    div = np.ones_like(start)
    split, report = fit_regimes(start, div, delta, groups, NAMES)
    assert split is not None and report["kept"] == "split"
    assert (split["fluent"], split["over"]) == ("height", "width")
    assert 0.4 <= split["threshold"] <= 0.6
    lo, hi = split["parts"]
    assert hi[1][1] == pytest.approx(-0.5, abs=0.05)      # height slope of the sheet part
    assert lo[1][1] == pytest.approx(0.0, abs=0.1)        # ... the strip's: a constant
    assert lo[0][1] == pytest.approx(-0.05, abs=0.02)
    assert split["cv_error"] < 0.5 * split["cv_error_unsplit"]


def test_one_law_is_kept_where_the_data_have_one():
    start, delta, groups, _ = _piecewise(split=False, seed=1)
    split, report = fit_regimes(start, np.ones_like(start), delta, groups, NAMES)
    assert split is None and report["kept"] == "unsplit"
    # too few members for two parts of 8
    split, report = fit_regimes(start[:12], np.ones((12, 3)), delta[:12], groups[:12], NAMES)
    assert split is None and report["rule"].startswith("no split")


def test_a_split_within_one_standard_error_of_one_law_is_not_kept():
    """One law holds for every group but one, whose sheets fold three times as much: the
    best split saves more than MIN_GAIN of the unsplit law's held-out error, all of it in
    the fold that holds that group, so the saving lies within one standard error of the
    per-fold differences and one law is kept (the one-standard-error rule)."""
    from deductive_fold.operators.effects import MIN_GAIN

    rng = np.random.default_rng(3)
    n, n_groups = 240, 12
    w = rng.uniform(0.3, 1.0, n)
    h = w * rng.uniform(0.15, 1.2, n)
    start = np.column_stack([w, h, rng.uniform(0.005, 0.05, n)])
    groups = np.repeat(np.arange(n_groups), n // n_groups)
    dh = np.where((groups == 1) & (h >= 0.5 * w), -0.9 * h, -0.3 * h)
    delta = np.column_stack([-0.1 * w + 0.02, dh, start[:, 2]]) + rng.normal(0, 0.004, (n, 3))
    split, report = fit_regimes(start, np.ones_like(start), delta, groups, NAMES)
    best = min(c["cv_error"] for c in report["candidates"])
    base = report["cv_error_unsplit"]
    assert best < (1 - MIN_GAIN) * base          # the margin alone would split
    assert split is None and report["kept"] == "unsplit (within one standard error)"
    assert 0 < base - best <= report["standard_error"]


def _experience(model, build, seed=0):
    """fold_half_h transitions with a regime (a sheet, height >= 0.6 width, halves its
    height; a strip loses 2% of its flat height), the other operators' none (too few)."""
    def starts(rng, flat_w, flat_h):
        w = flat_w * rng.uniform(0.3, 1.0, len(flat_w))
        return w, w * rng.uniform(0.2, 1.3, len(flat_w))

    def law(w, h, flat_w, flat_h):
        return np.zeros_like(w), np.where(h >= 0.6 * w, -0.5 * h, -0.02 * flat_h)
    return build(model, 160, starts, law, seed)


@pytest.fixture(scope="module")
def split_model(operators, half_fold_experience):
    return refine_effects(operators, _experience(operators, half_fold_experience),
                          source="synthetic", regimes=True)


def test_refine_splits_an_operator_where_the_experience_has_two_laws(split_model, operators):
    op = split_model.operator("fold_half_h")
    r = op.regime
    assert r is not None and (r.fluent, r.over) == ("height", "width")
    assert 0.45 <= r.threshold <= 0.75 and round(r.threshold, 4) == r.threshold
    assert [p.name for p in r.parts] == ["lo", "hi"]
    j = split_model.fluent_names.index("height")
    assert r.parts[1].slope[j] == pytest.approx(-0.5, abs=0.05)
    assert "split" in op.effect_selection["regime"]
    # the prediction takes the part the state lies in (height relative to its flat value)
    flat = {"width": 0.8, "height": 0.7}
    x = operators.operator("fold_half_h").example * np.r_[1, 0.8, 0.7, np.ones(9)]
    sheet, strip = x.copy(), x.copy()
    sheet[1], sheet[2] = 0.5, 0.45
    strip[1], strip[2] = 0.5, 0.1
    assert op.part(sheet, flat) == 1 and op.part(strip, flat) == 0
    assert op.delta(sheet, flat)[j] == pytest.approx(-0.5 * 0.45, abs=0.03)
    assert op.delta(strip, flat)[j] == pytest.approx(-0.02 * 0.7, abs=0.02)
    # the other operators had too few transitions: the videos' law, no split
    assert all(o.regime is None for o in split_model if o.name != "fold_half_h")


def test_a_model_with_regimes_round_trips_with_its_schema_version(split_model, tmp_path):
    path = split_model.save(tmp_path / "ops.json")
    doc = json.loads(path.read_text())
    assert doc["version"] == VERSION == 5
    back = load_operators(path)
    a, b = split_model.operator("fold_half_h"), back.operator("fold_half_h")
    assert b.regime.to_dict() == a.regime.to_dict()
    rng = np.random.default_rng(3)
    X = a.example * rng.uniform(0.3, 1.2, (50, len(a.example)))
    X[:, 1] = rng.uniform(0.3, 0.8, 50)
    X[:, 2] = X[:, 1] * rng.uniform(0.2, 1.3, 50)
    flat = {"width": 0.7, "height": 0.8}
    assert np.allclose(b.delta(X, flat), a.delta(X, flat))
    assert len(set(a.part(X, flat))) == 2
    assert back.to_dict() == split_model.to_dict()


@pytest.mark.parametrize("change, where", [
    (lambda r: r.update(threshold=0.12345), "effect.regime.threshold"),
    (lambda r: r["parts"][0].update(name="tall"), "effect.regime.parts[0].name"),
    (lambda r: r.update(over="wingspan"), "effect.regime.over"),
    (lambda r: r["parts"][1].update(slope=[0.1]), "effect.regime.parts[1].slope"),
    (lambda r: r.update(parts=r["parts"][:1]), "effect.regime.parts"),
])
def test_a_malformed_regime_is_a_one_line_error(split_model, tmp_path, change, where):
    path = split_model.save(tmp_path / "ops.json")
    doc = json.loads(path.read_text())
    i = split_model.names.index("fold_half_h")
    change(doc["operators"][i]["effect"]["regime"])
    path.write_text(json.dumps(doc))
    with pytest.raises(SchemaError) as exc:
        load_operators(path)
    msg = str(exc.value)
    assert "\n" not in msg and f"operators[{i}].{where}" in msg and str(path) in msg


def test_the_planner_and_the_pddl_hold_the_same_regime_parts(split_model, models, table,
                                                             tmp_path, up_reaches,
                                                             states_around):
    """One action per part with the part's condition as a precondition: the fluent space
    of the model and the space read back from its Problem apply and step alike, and a
    plan that uses both parts validates in UP's simulator state by state."""
    from deductive_fold.domain import goal_box, read_pddl, write_pddl
    from deductive_fold.domain.pddl import compare
    from deductive_fold.planner import make_plan
    from deductive_fold.planner.plan import planning_problem
    from deductive_fold.planner.space import FluentSpace

    utility, _ = models
    ops = split_model
    x0 = table.state("36:0")
    space = FluentSpace.from_operators(ops, x0)
    fp = planning_problem(ops, space, goal_box(ops, x0).bounds)
    names = [a.name for a in fp.problem.actions]
    assert "fold_half_h__lo" in names and "fold_half_h__hi" in names
    assert "fold_half_h" not in names and fp.operator_name("fold_half_h__hi") == "fold_half_h"
    back = FluentSpace.from_problem(fp.problem)
    X = states_around(space, 400)
    ok, ok_back = space.applicable(X), back.applicable(X)
    j = space.index("fold_half_h")
    lo, hi = back.index("fold_half_h__lo"), back.index("fold_half_h__hi")
    assert (ok[:, j] == (ok_back[:, lo] | ok_back[:, hi])).all()
    assert not (ok_back[:, lo] & ok_back[:, hi]).any()
    above = space.above(X, np.full(len(X), j))
    assert ok[:, j].any() and above[ok[:, j]].any() and (~above[ok[:, j]]).any()
    for x, a in zip(X[ok[:, j]], above[ok[:, j]]):
        assert (space.step(x, j) == back.step(x, hi if a else lo)).all()
    for name in space.operator_names:
        if name != "fold_half_h":
            k = back.index(name)
            assert (ok[:, space.index(name)] == ok_back[:, k]).all()
    # a sequence that folds in half as a sheet and then as a strip: UP's simulator of the
    # Problem, given each step's part action, reaches the space's states exactly
    seq = next(list(s) for s in itertools.product(space.operator_names, repeat=4)
               if s.count("fold_half_h") >= 2 and all(space.replay(list(s))[1])
               and len({int(space.above(x[None], [j])[0]) for x, o in
                        zip(space.replay(list(s))[0], s) if o == "fold_half_h"}) == 2)
    states, _ = space.replay(seq)
    up_reaches(fp, space, seq, states)
    # the planner's plans validate there too, and say which part each step took
    plan = make_plan(utility, ops, x0, "36:0", demonstrations=(table, utility.train_videos_))
    v = plan.validation
    assert v["status"] == "VALID" and v["states_match"] and not v["mismatches"]
    assert all(s["action"].startswith(f"fold_half_h__{s['part']}(") for s in plan.steps
               if s["operator"] == "fold_half_h")
    domain, problem = write_pddl(fp.problem, tmp_path / "pddl")
    text = domain.read_text()
    assert "(:action fold_half_h__hi" in text and "(:action fold_half_h__lo" in text
    assert compare(fp.problem, read_pddl(domain, problem)) is None


def test_a_model_without_regimes_is_unchanged(operators):
    assert all(op.regime is None for op in operators)
    doc = operators.to_dict()
    assert not any("regime" in o["effect"] for o in doc["operators"])
    again = OperatorModel.from_dict(doc)
    assert again.to_dict() == doc


def test_how_says_which_law_a_step_follows_and_the_numbers_it_compares(split_model, models,
                                                                       table):
    """A step of an operator split in regimes says which part's law it follows (at least /
    less than the threshold times the other fluent), with the state's numbers; the part
    is recomputed here from the model's regime on the state before the step."""
    import re

    from deductive_fold.narrator import how
    from deductive_fold.planner import make_plan

    utility, _ = models
    plan = make_plan(utility, split_model, table.state("36:0"), "36:0",
                     demonstrations=(table, utility.train_videos_))
    names = list(split_model.fluent_names)
    text = how(plan).text
    said = 0
    for i, step in enumerate(plan.steps, 1):
        op = split_model.operator(step["operator"])
        block = text.split(f"Step {i}: ")[1].split(f"Step {i + 1}: ")[0]
        if op.regime is None:
            assert "law learned" not in block
            continue
        r = op.regime
        x = plan.state(i)
        hi = bool(r.above(x, split_model.scales.divisor(plan.flat), names))
        assert step["part"] == ("hi" if hi else "lo")
        m = re.search(r"law learned for cloth whose height \(short axis\) is (at least|less "
                      r"than) (\d\.\d{3}) times its width \(long axis\): here its height "
                      r"\(short axis\) is (\d\.\d{3}) m and its width \(long axis\) "
                      r"(\d\.\d{3}) m\.", block)
        assert m, block
        assert m.group(1) == ("at least" if hi else "less than")
        assert float(m.group(2)) == pytest.approx(r.threshold, abs=5e-4)
        assert float(m.group(3)) == pytest.approx(x[names.index("height")], abs=5e-4)
        assert float(m.group(4)) == pytest.approx(x[names.index("width")], abs=5e-4)
        said += 1
    assert said >= 1


def test_a_split_against_the_flat_extent_reads_the_body_reference(split_model, models):
    """A regime whose condition is on a relative extent alone (``over`` None) compares it
    with the extent the fold measures the garment in: for a fold after the sleeves, the
    body reference of a garment whose body is known. The planner, the PDDL's action parts
    and the narrator's sentence all take that number."""
    import re
    from dataclasses import replace

    from deductive_fold.domain import GarmentFacts
    from deductive_fold.narrator import how
    from deductive_fold.operators import OperatorModel
    from deductive_fold.operators.model import Regime
    from deductive_fold.planner import make_plan

    utility, _ = models
    op = split_model.operator("fold_half_h")
    flat_split = replace(op, regime=Regime("width", None, 0.4, op.regime.parts))
    ops = [flat_split if o.name == "fold_half_h" else o for o in split_model]
    model = OperatorModel(units=split_model.units, scales=split_model.scales,
                          epsilon=split_model.epsilon, operators=ops,
                          features=split_model.features, selection=split_model.selection,
                          demonstrations=split_model.demonstrations,
                          training=split_model.training,
                          hyperparameters=split_model.hyperparameters)
    facts = GarmentFacts.from_kind("towel", seed=3)
    x0 = np.array(model.demonstrations["final_mean"], float)
    names = list(model.fluent_names)
    x0[names.index("width")], x0[names.index("height")] = facts.flat_width, facts.flat_height
    plan = make_plan(utility, model, x0, "a flat towel", garment=facts)
    assert plan.validation["valid"] and plan.validation["states_match"]
    ref = plan.flat["body_ref_width"]
    assert ref == pytest.approx(facts.body_width / model.scales.body_ratio["width"], abs=1e-4)
    text, said = how(plan).text, 0
    for i, step in enumerate(plan.steps, 1):
        if step["operator"] != "fold_half_h":
            continue
        x = plan.state(i)
        hi = x[names.index("width")] >= 0.4 * ref
        assert step["part"] == ("hi" if hi else "lo")
        block = text.split(f"Step {i}: ")[1].split(f"Step {i + 1}: ")[0]
        m = re.search(r"is (at least|less than) 0\.400 times its body's reference width "
                      r"\(long axis\) \(the flat width \(long axis\) a demonstrated t-shirt "
                      r"with its body would have\): here its width \(long axis\) is "
                      r"(\d\.\d{3}) m and that reference (\d\.\d{3}) m\.", block)
        assert m, block
        assert m.group(1) == ("at least" if hi else "less than")
        assert float(m.group(2)) == pytest.approx(x[names.index("width")], abs=5e-4)
        assert float(m.group(3)) == pytest.approx(ref, abs=5e-4)
        said += 1
    assert said >= 1


def test_a_split_must_beat_the_law_without_it_by_a_margin_and_a_standard_error():
    """``beats_held_out``, the one rule a split meets against the one law and the paired
    law against a split: 2% of that law's held-out error, and one standard error of the
    per-fold differences."""
    law = np.array([0.10, 0.10, 0.10, 0.10, 0.10])
    assert beats_held_out(law, law * 0.99) == (False, None, None)       # under the margin
    noisy = law - np.array([0.09, -0.07, 0.08, -0.06, 0.01])        # 10% better, all chance
    beats, why, se = beats_held_out(law, noisy)
    assert not beats and why == "within one standard error" and se > (law - noisy).sum()
    steady = law * 0.9 + np.array([0.001, -0.001, 0.0, 0.001, -0.001])
    beats, why, se = beats_held_out(law, steady)
    assert beats and why is None and 0 < se < (law - steady).sum()
