"""Paired laws: a fluent's change linear in its partner axis too (width with height, x with
y symmetry). The estimator recovers one where the data hold it and keeps the own law where
they do not; the model file keeps it; and the planner's space, the Problem (PDDL) and UP's
simulator hold exactly the same affine effect, which reads the partner fluent."""

import json

import numpy as np
import pytest

from deductive_fold.errors import ModelError, SchemaError
from deductive_fold.operators import load_operators
from deductive_fold.operators.effects import (
    fit_effects_paired,
    partner_index,
    partner_values,
)
from deductive_fold.operators.model import VERSION
from deductive_fold.operators.refine import refine_effects
from deductive_fold.operators.report import law_choice_lines

NAMES = ["width", "height", "thickness"]


def _turning_fold(n=200, n_groups=10, seed=0, paired=True):
    """A fold in half whose width after it is what the height was (the halves end up
    taller than wide): dW = -W + 0.5 H; height halves; thickness doubles."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.3, 1.0, n)
    h = rng.uniform(0.3, 1.0, n)
    th = rng.uniform(0.005, 0.05, n)
    start = np.column_stack([w, h, th])
    dw = -w + 0.5 * h if paired else -0.4 * w
    delta = np.column_stack([dw, -0.5 * h, th]) + rng.normal(0, 0.003, (n, 3))
    return start, delta, np.repeat(np.arange(n_groups), n // n_groups)


def test_the_partners_are_width_with_height_and_the_symmetries():
    names = ["thickness", "width", "height", "x_symmetry", "y_symmetry", "hu1"]
    assert partner_index(names) == [-1, 2, 1, 4, 3, -1]
    S = np.array([[0.01, 0.8, 0.4, 0.45, 0.35, 3.1]])
    div = np.array([[1, 0.8, 0.5, 1, 1, 1]])
    P = partner_values(S, div, names)
    assert np.isnan(P[0, 0]) and np.isnan(P[0, 5])
    assert P[0, 1] == pytest.approx(0.4 / 0.8) and P[0, 2] == pytest.approx(0.8 / 0.5)
    assert P[0, 3] == pytest.approx(0.35) and P[0, 4] == pytest.approx(0.45)


def test_a_paired_law_is_recovered_where_the_data_hold_one():
    start, delta, groups = _turning_fold()
    P = partner_values(start, np.ones_like(start), NAMES)
    a, b, c, sel = fit_effects_paired(start, delta, P, groups, NAMES)
    assert b[0] == pytest.approx(-1.0, abs=0.05) and c[0] == pytest.approx(0.5, abs=0.05)
    assert "width" in sel["paired"]
    assert sel["paired"]["width"]["cv_mae_paired"] < sel["paired"]["width"][
        "cv_mae_best_other"]
    assert c[2] == 0                       # thickness has no partner


def test_the_own_law_is_kept_where_the_partner_adds_nothing():
    start, delta, groups = _turning_fold(paired=False, seed=1)
    P = partner_values(start, np.ones_like(start), NAMES)
    a, b, c, sel = fit_effects_paired(start, delta, P, groups, NAMES)
    assert b[0] == pytest.approx(-0.4, abs=0.05)
    # the partner's coefficient is kept only where it beats the own law held out
    assert c[0] == 0 or abs(c[0]) < 0.05


def _experience(model, build, seed=0):
    """fold_half_h transitions whose width change reads height: dW = -W + 0.5 H (model
    coordinates of width: both divided by the flat width); height loses 30%."""
    def starts(rng, flat_w, flat_h):
        return (flat_w * rng.uniform(0.3, 1.0, len(flat_w)),
                flat_h * rng.uniform(0.3, 1.0, len(flat_h)))

    def law(w, h, flat_w, flat_h):
        return -w + 0.5 * h, -0.3 * h
    return build(model, 120, starts, law, seed)


@pytest.fixture(scope="module")
def paired_model(operators, half_fold_experience):
    return refine_effects(operators, _experience(operators, half_fold_experience),
                          source="synthetic", partners=True)


def test_refine_fits_a_paired_law_and_predicts_with_it(paired_model, operators,
                                                       half_fold_experience):
    op = paired_model.operator("fold_half_h")
    w, h = paired_model.fluent_names.index("width"), paired_model.fluent_names.index("height")
    assert op.effect_partner[w] == pytest.approx(0.5, abs=0.05)
    assert op.effect_slope[w] == pytest.approx(-1.0, abs=0.05)
    assert paired_model.training["effects"]["paired"] == ["fold_half_h"]
    flat = {"width": 0.8, "height": 0.7}
    x = np.array(op.example, float)
    x[w], x[h] = 0.5, 0.6
    assert op.delta(x, flat)[w] == pytest.approx(-0.5 + 0.5 * 0.6, abs=0.02)
    assert "+0.50 height" in op.describe_effect(5) or "+0.49 height" in op.describe_effect(5)
    # without partners the same experience gives the own law only
    own = refine_effects(operators, _experience(operators, half_fold_experience), partners=False)
    assert not np.any(own.operator("fold_half_h").effect_partner)
    # no sleeve fold reads a partner: its laws compose to the garment's body
    assert all(not np.any(o.effect_partner) for o in paired_model if o.folds_sleeve)


def test_the_model_file_keeps_the_partner_and_older_files_read_without(paired_model,
                                                                       operators, tmp_path):
    path = paired_model.save(tmp_path / "ops.json")
    doc = json.loads(path.read_text())
    assert doc["version"] == VERSION == 5
    back = load_operators(path)
    assert back.to_dict() == paired_model.to_dict()
    i = paired_model.names.index("fold_half_h")
    doc["operators"][i]["effect"]["partner"] = [0.1]
    path.write_text(json.dumps(doc))
    with pytest.raises(SchemaError) as exc:
        load_operators(path)
    assert f"operators[{i}].effect.partner" in str(exc.value) and "\n" not in str(exc.value)
    # a model without paired laws writes no partner and reads as before (version 3 too)
    plain = operators.save(tmp_path / "plain.json")
    doc = json.loads(plain.read_text())
    assert not any("partner" in o["effect"] for o in doc["operators"])
    doc["version"] = 3
    plain.write_text(json.dumps(doc))
    assert load_operators(plain).to_dict() == operators.to_dict()


def test_a_split_operator_reads_no_partner(paired_model):
    from dataclasses import replace

    from deductive_fold.operators.model import Regime, RegimePart

    op = paired_model.operator("fold_half_h")
    m = len(op.fluent_names)
    part = RegimePart("lo", np.zeros(m), np.zeros(m), np.zeros(m), 10)
    regime = Regime("height", "width", 0.5, (part, replace(part, name="hi")))
    with pytest.raises(ModelError, match="partner"):
        replace(op, regime=regime)


def test_the_space_the_problem_and_ups_simulator_hold_the_same_paired_effect(
        paired_model, models, table, tmp_path, problem_round_trips, states_around,
        spaces_agree):
    """The Problem's action assigns width := k width + c height + offset; from_problem
    reads the partner back; both spaces apply and step alike; UP's simulator reaches the
    space's states exactly; a plan validates; the PDDL round-trips."""
    from deductive_fold.domain import goal_box
    from deductive_fold.planner.plan import planning_problem
    from deductive_fold.planner.space import FluentSpace

    utility, _ = models
    ops = paired_model
    x0 = table.state("36:0")
    space = FluentSpace.from_operators(ops, x0)
    assert space.cross is not None
    fp = planning_problem(ops, space, goal_box(ops, x0).bounds)
    back = FluentSpace.from_problem(fp.problem)
    i, k = space.index("fold_half_h"), back.index("fold_half_h")
    w, h = space.fluent_names.index("width"), space.fluent_names.index("height")
    reads = {(j, q): c for j, q, c in space.cross[i]}
    assert reads[w, h] != 0 and dict(((j, q), c) for j, q, c in back.cross[k]) == reads
    spaces_agree(space, back, "fold_half_h", states_around(space, 300))
    domain = problem_round_trips(fp, space, utility, ops, table, x0, "36:0", tmp_path / "pddl")
    assert "height" in domain


def test_how_says_which_steps_read_the_other_extent(paired_model, operators, models, table):
    """A step of an operator with a paired law of an extent says so, with the law's numbers
    and the other extent it starts from; a step of an operator without one says nothing of
    it, and neither does a plan of the videos' model."""
    import re

    from deductive_fold.narrator import how
    from deductive_fold.planner import make_plan

    utility, _ = models
    names = list(paired_model.fluent_names)
    plan = make_plan(utility, paired_model, table.state("36:0"), "36:0",
                     demonstrations=(table, utility.train_videos_))
    text, said = how(plan).text, 0
    for i, step in enumerate(plan.steps, 1):
        block = text.split(f"Step {i}: ")[1].split(f"Step {i + 1}: ")[0]
        op = paired_model.operator(step["operator"])
        if not np.any(op.effect_partner):
            assert "reads the" not in block
            continue
        m = re.search(r"Its effect on the width \(long axis\) reads the height \(short axis\) "
                      r"too: the width \(long axis\) changes by ([+-]\d\.\d{3}) times itself, "
                      r"([+-]\d\.\d{3}) times the height \(short axis\) \((\d\.\d{3}) m here\)",
                      block)
        assert m, block
        w = names.index("width")
        assert float(m.group(1)) == pytest.approx(op.effect_slope[w], abs=5e-4)
        assert float(m.group(2)) == pytest.approx(op.effect_partner[w], abs=5e-4)
        assert float(m.group(3)) == pytest.approx(step["fluents_before"]["height"], abs=5e-4)
        said += 1
    assert said >= 1
    videos = make_plan(utility, operators, table.state("36:0"), "36:0",
                       demonstrations=(table, utility.train_videos_))
    assert "reads the" not in how(videos).text


def test_the_paired_law_replaces_a_split_only_where_it_beats_it(operators,
                                                                  half_fold_experience):
    """Asked for both, an operator whose effect could split in regimes or read its partner
    axis takes the paired law only where it beats the split held out (the same folds, the
    same error, ``effects.beats_held_out``), and its record says both errors; split, it
    keeps the laws of each fluent's own value (the parts and the one law), with the record
    of where they came from."""
    def starts(rng, flat_w, flat_h):
        w = flat_w * rng.uniform(0.3, 1.0, len(flat_w))
        return w, w * rng.uniform(0.2, 1.3, len(flat_w))

    def refined(width_reads_height):
        def law(w, h, flat_w, flat_h):   # a sheet halves its height, a strip barely moves
            return -0.5 * w + width_reads_height * h, np.where(h >= 0.6 * w, -0.5 * h,
                                                               -0.02 * flat_h)
        exp = half_fold_experience(operators, 160, starts, law)
        model = refine_effects(operators, exp, source="synthetic", regimes=True,
                               partners=True)
        # what `operators refine` prints of the choice: the kept law and its errors
        c = model.operator("fold_half_h").effect_selection["split_or_paired"]
        line, = [x for x in law_choice_lines(model) if "fold_half_h:" in x]
        assert line.startswith("  fold_half_h: the " + (
            "paired law" if c["kept"] == "paired" else "split"))
        assert f"split {c['cv_error_split']:.3f}, paired {c['cv_error_paired']:.3f}" in line
        return model.operator("fold_half_h")

    w = operators.fluent_names.index("width")
    # the width follows the height strongly: the paired law (whose height law reads the
    # width too) predicts better than the split, which cannot read the height for the width
    paired = refined(0.5)
    contest = paired.effect_selection["split_or_paired"]
    assert contest["kept"] == "paired" and contest["cv_error_paired"] < contest[
        "cv_error_split"]
    assert paired.regime is None and paired.effect_partner[w] == pytest.approx(0.5, abs=0.1)
    assert paired.effect_selection["regime"] == "none"
    # barely: the split's height laws win, and the split reads no partner
    split = refined(0.05)
    contest = split.effect_selection["split_or_paired"]
    assert contest["kept"] == "split" and contest["cv_error_split"] < contest[
        "cv_error_paired"]
    assert split.regime is not None and not split.effect_partner.any()
    assert split.effect_selection["source"] == "synthetic"
    assert split.effect_selection["regime"].startswith("split: height >=")


def test_the_videos_learner_fits_paired_laws_when_asked(table, split, models, run_cli,
                                                       tmp_path):
    """OperatorLearner(paired_effects=True) (``operators learn --paired``): a body fold's
    law of an extent may read the other where held-out videos say so, no sleeve fold's;
    the default learner reads none; its plans validate in UP."""
    from deductive_fold.datasets import load_segments
    from deductive_fold.operators import OperatorLearner
    from deductive_fold.planner import make_plan

    segments = load_segments()
    default = OperatorLearner().fit(table, split[0], segments).model_
    assert not any(op.effect_partner.any() for op in default)
    paired = OperatorLearner(paired_effects=True).fit(table, split[0], segments).model_
    assert paired.names == default.names
    read = {op.name for op in paired if op.effect_partner.any()}
    assert read and not any(op.folds_sleeve for op in paired if op.name in read)
    utility, _ = models
    plan = make_plan(utility, paired, table.state("36:0"), "36:0",
                     demonstrations=(table, utility.train_videos_))
    assert plan.validation["status"] == "VALID" and plan.validation["states_match"]
    out = tmp_path / "ops.json"
    code, _, _ = run_cli("operators", "learn", "--paired", "-o", str(out), "--no-progress")
    assert code == 0
    assert {op.name for op in load_operators(out) if op.effect_partner.any()} == read
