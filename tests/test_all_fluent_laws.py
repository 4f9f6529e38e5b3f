"""Laws in every fluent: a fluent's change affine in every fluent's start value (``operators
refine``'s default). The estimator recovers one where the data hold it and keeps the
law the fluent has where they do not; the model file keeps it (and refuses a malformed
one); and the planner's space, the Problem (PDDL) and UP's simulator hold exactly the same
affine effect, which reads the other fluents."""

import json

import numpy as np
import pytest

from deductive_fold.errors import SchemaError
from deductive_fold.operators import load_operators
from deductive_fold.operators.effects import (
    fit_effects_dense,
    fit_effects_paired,
    partner_values,
)
from deductive_fold.operators.model import VERSION
from deductive_fold.operators.refine import refine_effects

NAMES = ["width", "height", "thickness", "hu1"]


def _fold(n=200, n_groups=10, seed=0, reads=0.8):
    """dW = -0.5 W + reads * T (T the thickness), height halves, thickness doubles; hu1
    varies and changes nothing."""
    rng = np.random.default_rng(seed)
    w, h = rng.uniform(0.3, 1.0, n), rng.uniform(0.3, 1.0, n)
    th, hu = rng.uniform(0.05, 0.3, n), rng.uniform(2.0, 3.0, n)
    start = np.column_stack([w, h, th, hu])
    delta = np.column_stack([-0.5 * w + reads * th, -0.5 * h, th, np.zeros(n)])
    delta += rng.normal(0, 0.003, delta.shape)
    return start, delta, np.repeat(np.arange(n_groups), n // n_groups)


def test_a_law_in_every_fluent_is_recovered_where_the_data_hold_one():
    start, delta, groups = _fold()
    div = np.ones_like(start)
    a, b, c, C, sel = fit_effects_dense(start, div, delta, groups, NAMES)
    assert "width" in sel["all_fluents"]
    assert C[0, 2] == pytest.approx(0.8, abs=0.05) and b[0] == pytest.approx(-0.5, abs=0.05)
    assert abs(C[0, 3]) < 0.02 and C[0, 0] == 0 and c[0] == 0
    assert sel["all_fluents"]["width"]["cv_mae_all_fluents"] < sel["all_fluents"]["width"][
        "cv_mae_best_other"]
    # the height halves by its own value: the paired or own law it has is kept
    assert "height" not in sel["all_fluents"] and not C[1].any()
    pred = a + b * start + c * np.nan_to_num(partner_values(start, div, NAMES)) \
        + start @ C.T
    assert np.abs(pred[:, 0] - delta[:, 0]).mean() < 0.01


def test_the_law_the_fluent_has_is_kept_where_the_others_add_nothing():
    start, delta, groups = _fold(reads=0.0, seed=1)
    div = np.ones_like(start)
    base = fit_effects_paired(start, delta, partner_values(start, div, NAMES), groups, NAMES)
    a, b, c, C, sel = fit_effects_dense(start, div, delta, groups, NAMES, base)
    assert "width" not in sel["all_fluents"] or np.abs(C[0]).max() < 0.05
    assert b[0] == pytest.approx(-0.5, abs=0.05)


@pytest.fixture(scope="module")
def dense_model(operators, coupled_fold_experience):
    exp, q = coupled_fold_experience(operators)
    return refine_effects(operators, exp, source="synthetic", partners=True, dense=True), q


def test_refine_fits_a_law_in_every_fluent_and_predicts_with_it(dense_model, operators,
                                                                coupled_fold_experience):
    model, q = dense_model
    op = model.operator("fold_half_h")
    names = list(model.fluent_names)
    w, h = names.index("width"), names.index("height")
    assert op.effect_coupling[w, q] == pytest.approx(0.4, abs=0.04)
    assert op.effect_slope[w] == pytest.approx(-0.6, abs=0.05)
    assert model.training["effects"]["all_fluents"] == ["fold_half_h"]
    assert (w, q) in {(j, k) for j, k, _ in op.cross_terms()}
    x = np.array(op.example, float)
    x[w], x[h] = 0.5, 0.6
    assert op.delta(x, {"width": 0.8, "height": 0.7})[w] == pytest.approx(
        -0.3 + 0.4 * x[q], abs=0.02)
    assert f"{names[q]}" in op.describe_effect(5).split("width", 1)[1]
    # without it the same experience gives no coupling; no sleeve fold reads other fluents
    plain = refine_effects(operators, coupled_fold_experience(operators)[0], partners=True)
    assert not plain.operator("fold_half_h").effect_coupling.any()
    assert plain.training["effects"]["all_fluents"] is None
    assert all(not o.effect_coupling.any() for o in model if o.folds_sleeve)


def test_the_model_file_keeps_the_coupling_and_refuses_a_malformed_one(dense_model, tmp_path):
    model, q = dense_model
    path = model.save(tmp_path / "ops.json")
    doc = json.loads(path.read_text())
    assert doc["version"] == VERSION == 5
    assert load_operators(path).to_dict() == model.to_dict()
    i = model.names.index("fold_half_h")
    m = len(model.fluent_names)
    for bad, what in (([[0.0] * m] * (m - 1), "rows"), ([[1.0] * m] * m, "diagonal"),
                      ([["x"] * m] * m, "coupling[0][0]")):
        d = json.loads(path.read_text())
        d["operators"][i]["effect"]["coupling"] = bad
        path.write_text(json.dumps(d))
        with pytest.raises(SchemaError) as exc:
            load_operators(path)
        msg = str(exc.value)
        assert f"operators[{i}].effect.coupling" in msg and what in msg and "\n" not in msg


def test_the_space_the_problem_and_ups_simulator_hold_the_same_law(
        dense_model, models, table, tmp_path, problem_round_trips, states_around,
        spaces_agree):
    """The Problem's action assigns width := k width + c_q q + offset; from_problem reads
    every term back; both spaces apply and step alike; UP's simulator reaches the space's
    states exactly; a plan validates; the PDDL round-trips; `plan --fluents` asks for q."""
    from deductive_fold.domain import goal_box
    from deductive_fold.domain.task import model_fluents
    from deductive_fold.planner.plan import planning_problem
    from deductive_fold.planner.space import FluentSpace

    utility, _ = models
    ops, q = dense_model
    x0 = table.state("36:0")
    space = FluentSpace.from_operators(ops, x0)
    fp = planning_problem(ops, space, goal_box(ops, x0).bounds)
    back = FluentSpace.from_problem(fp.problem)
    i, k = space.index("fold_half_h"), back.index("fold_half_h")
    w = space.fluent_names.index("width")
    reads = {(j, p): c for j, p, c in space.cross[i]}
    assert reads[w, q] != 0
    assert {(j, p): c for j, p, c in back.cross[k]} == reads
    for x in spaces_agree(space, back, "fold_half_h", states_around(space, 300)):
        y = space.children(x[None], np.array([0]), np.array([i]))[0]
        assert (y == space.step(x, i)).all()
    domain = problem_round_trips(fp, space, utility, ops, table, x0, "36:0", tmp_path / "pddl")
    assert f"({ops.fluent_names[q]} ?g)" in domain.split("fold_half_h", 1)[1]
    assert ops.fluent_names[q] in model_fluents(ops)


def test_a_split_meets_the_law_in_every_fluent_on_the_same_footing(operators,
                                                                   half_fold_experience):
    """Where an operator could take a split or laws in every fluent, the contest records
    the candidate law and both held-out errors; without paired laws (`--no-paired`) the
    candidate is the law in every fluent on top of each fluent's own law, and it is fitted
    so too (no partner slope anywhere)."""
    def starts(rng, flat_w, flat_h):
        w = flat_w * rng.uniform(0.3, 1.0, len(flat_w))
        return w, w * rng.uniform(0.2, 1.3, len(flat_w))

    def law(w, h, flat_w, flat_h):     # a sheet halves its height, a strip barely moves
        return -0.5 * w + 0.5 * h, np.where(h >= 0.6 * w, -0.5 * h, -0.02 * flat_h)
    exp = half_fold_experience(operators, 160, starts, law)
    for partners in (True, False):
        model = refine_effects(operators, exp, source="synthetic", regimes=True,
                               partners=partners, dense=True)
        op = model.operator("fold_half_h")
        contest = op.effect_selection["split_or_paired"]
        assert contest["candidate"] == "all fluents"
        # the width follows the height strongly: the law that reads it beats the split
        assert contest["kept"] == "paired" and op.regime is None
        assert contest["cv_error_paired"] < contest["cv_error_split"]
        assert op.effect_coupling.any()
        if not partners:
            assert not op.effect_partner.any()
        assert (op.regime is None) or not (op.effect_partner.any()
                                           or op.effect_coupling.any())
