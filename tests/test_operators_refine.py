"""Operator effects refined on the robot's own experience (operators/refine.py) and the
experience read from executions (execute/experience.py)."""

from dataclasses import replace

import numpy as np
import pytest

from deductive_fold.errors import DataError
from deductive_fold.execute.experience import TRAINING_GARMENTS, from_executions
from deductive_fold.operators import load_operators
from deductive_fold.operators.model import OperatorModel
from deductive_fold.operators.refine import Experience, refine_effects

FLAT = {"width": 0.7, "height": 0.6}


def synthetic(ops, name, n=24, garments=6, seed=0):
    """Transitions of ``name`` whose height (relative to the flat height) halves exactly
    and whose width drops by 0.05 flat widths, from varied start states."""
    rng = np.random.default_rng(seed)
    names = list(ops.fluent_names)
    div = ops.scales.divisor(FLAT)
    op = ops.operator(name)
    start = np.tile(op.example * div, (n, 1))
    h, w = names.index("height"), names.index("width")
    start[:, h] = rng.uniform(0.3, 1.0, n) * FLAT["height"]
    start[:, w] = rng.uniform(0.4, 1.0, n) * FLAT["width"]
    delta = np.zeros_like(start)
    delta[:, h] = -0.5 * start[:, h]
    delta[:, w] = -0.05 * FLAT["width"]
    return Experience(names, [name] * n, start, delta, np.tile(div, (n, 1)),
                      [f"g{i % garments}" for i in range(n)])


def test_refined_effect_recovers_the_experienced_law_and_keeps_the_rest(operators):
    refined = refine_effects(operators, synthetic(operators, "fold_half_v"))
    names = list(operators.fluent_names)
    h, w = names.index("height"), names.index("width")
    new, old = refined.operator("fold_half_v"), operators.operator("fold_half_v")
    assert new.effect_slope[h] == pytest.approx(-0.5, abs=0.02)
    assert new.effect_intercept[h] == pytest.approx(0.0, abs=0.02)
    assert new.effect_mean[w] == pytest.approx(-0.05)
    x = new.example * operators.scales.divisor(FLAT)
    assert new.apply(x, FLAT)[h] == pytest.approx(0.5 * x[h], rel=0.05)
    # the precondition region, mask and members are still the videos'
    assert np.array_equal(new.start_min, old.start_min) and new.members == old.members
    assert np.array_equal(new.relevant, old.relevant)
    # the operators without experience keep the videos' effect
    other = refined.operator("fold_half_h")
    assert np.array_equal(other.effect_slope, operators.operator("fold_half_h").effect_slope)
    eff = refined.training["effects"]
    assert eff["refined"] == ["fold_half_v"] and eff["transitions"] == 24
    assert any(k.startswith("fold_half_h ") for k in eff["kept_from_videos"])
    # the default model is untouched
    assert not np.allclose(old.effect_slope[h], -0.5, atol=0.02)


def test_too_little_experience_keeps_the_videos_effect(operators):
    few = synthetic(operators, "fold_half_v", n=24, garments=2)
    refined = refine_effects(operators, few)
    assert refined.training["effects"]["refined"] == []
    assert np.array_equal(refined.operator("fold_half_v").effect_intercept,
                          operators.operator("fold_half_v").effect_intercept)


def test_refined_model_round_trips_through_its_file(operators, tmp_path):
    refined = refine_effects(operators, synthetic(operators, "fold_half_v"))
    back = load_operators(refined.save(tmp_path / "refined.json"))
    assert back.training["effects"]["refined"] == ["fold_half_v"]
    assert np.allclose(back.operator("fold_half_v").effect_slope,
                       refined.operator("fold_half_v").effect_slope)


def test_experience_of_unknown_operators_or_other_fluents_is_refused(operators):
    exp = synthetic(operators, "fold_half_v")
    exp.operators[0] = "fold_twice"
    with pytest.raises(DataError, match="fold_twice"):
        refine_effects(operators, exp)
    exp = synthetic(operators, "fold_half_v")
    exp.fluent_names = exp.fluent_names[::-1]
    with pytest.raises(DataError, match="fluents"):
        refine_effects(operators, exp)


def test_experience_from_an_execution(models, table):
    from deductive_fold.execute import ExecuteSettings, execute, lay_out

    utility, ops = models
    cloth, garment = lay_out("towel", seed=1001)
    ex = execute(utility, ops, cloth, demonstrations=(table, utility.train_videos_),
                 garment=garment, settings=ExecuteSettings(validate=False, max_steps=2))
    exp = from_executions([ex.to_dict()], ops)
    done = ex.done
    assert len(exp) == len(done) >= 1
    assert exp.operators == [s["operator"] for s in done]
    names = list(ops.fluent_names)
    after = np.array([done[0]["observed"]["fluents_after"][n] for n in names])
    assert np.allclose(exp.start[0] + exp.delta[0], after)
    f = ex.initial["garment_facts"]
    # a towel's half fold measures it against its body reference: all of it is body
    assert f["body_width"] == pytest.approx(f["flat_width"])
    assert exp.divisor[0][names.index("width")] == pytest.approx(
        f["body_width"] / ops.scales.body_ratio["width"])
    assert not exp.extra.any()                             # no sleeves, no sleeve extras
    with pytest.raises(DataError, match="garment facts"):
        from_executions([{"steps": ex.to_dict()["steps"]}], ops)


def test_training_garments_are_not_the_benchmarks():
    from deductive_fold.execute.experience import training_garments

    seeds = {s for _, s, _ in TRAINING_GARMENTS}
    assert min(seeds) >= 1000 and len(TRAINING_GARMENTS) == 35
    more = training_garments(2)
    assert len(more) == 70 and set(TRAINING_GARMENTS) < set(more)
    assert sum(k == "t-shirt" for k, _, _ in more) == 40 and min(s for _, s, _ in more) >= 1000
    with pytest.raises(DataError, match="scale"):
        training_garments(0)


def test_operators_refine_cli_learns_from_execution_files(models, table, tmp_path, run_cli):
    import json

    from deductive_fold.execute import ExecuteSettings, execute, lay_out

    utility, ops = models
    files = []
    for seed in (1001, 1002):
        cloth, garment = lay_out("towel", seed=seed)
        ex = execute(utility, ops, cloth, demonstrations=(table, utility.train_videos_),
                     garment=garment, settings=ExecuteSettings(validate=False, max_steps=2))
        files.append(str(ex.save(tmp_path / f"ex{seed}.json")))
    out = tmp_path / "refined.json"
    code, text, _ = run_cli("operators", "refine", "--executions", *files, "--operators",
                            "bundled", "--min-transitions", "2", "--min-garments", "2",
                            "--no-regimes", "-o", str(out), "--json")
    assert code == 0
    data = json.loads(text)
    assert data["transitions"] == 4 and data["garments"] == 2
    assert data["refined"] and set(data["refined"]) <= set(ops.names)
    back = load_operators(out)
    assert back.training["effects"]["refined"] == data["refined"]
    assert data["regimes"] is None
    # regimes (the default): 4 folds are too few for two parts of 2 from 2 garments each
    code, text, _ = run_cli("operators", "refine", "--executions", *files, "--operators",
                            "bundled", "--utility", "bundled", "--min-transitions", "2",
                            "--min-garments", "2", "-o", str(out), "--json")
    assert code == 0 and json.loads(text)["regimes"] == {}
    assert all(op.regime is None for op in load_operators(out))
    paired = json.loads(text)["paired"]                # paired laws by default
    assert isinstance(paired, list) and set(paired) <= set(ops.names)
    assert {op.name for op in load_operators(out) if op.effect_partner.any()} == set(paired)
    code, text, _ = run_cli("operators", "refine", "--executions", *files, "--operators",
                            "bundled", "--min-transitions", "2", "--min-garments", "2",
                            "--no-regimes", "--no-paired", "-o", str(out), "--json")
    assert code == 0 and json.loads(text)["paired"] is None
    assert not any(op.effect_partner.any() for op in load_operators(out))
    # laws in every fluent by default: the file holds those the run names, and says so
    code, text, _ = run_cli("operators", "refine", "--executions", *files, "--operators",
                            "bundled", "--min-transitions", "2", "--min-garments", "2",
                            "--no-regimes", "-o", str(out))
    assert code == 0 and "laws that read every fluent: " in text
    said = text.split("laws that read every fluent: ", 1)[1].split("\n", 1)[0]
    read = sorted(op.name for op in load_operators(out) if op.effect_coupling.any())
    assert said == (", ".join(read) or "none (no fluent's held-out error fell)")
    code, text, _ = run_cli("operators", "refine", "--executions", *files, "--operators",
                            "bundled", "--min-transitions", "2", "--min-garments", "2",
                            "--no-regimes", "--no-all-fluents", "-o", str(out), "--json")
    assert code == 0 and json.loads(text)["all_fluents"] is None
    assert not any(op.effect_coupling.any() for op in load_operators(out))
    code, _, err = run_cli("operators", "refine", "--executions", str(tmp_path / "none.json"),
                           "--operators", "bundled", "-o", str(tmp_path / "x.json"))
    assert code == 2 and "none.json" in err and not (tmp_path / "x.json").exists()


def test_a_refined_spread_is_what_the_law_leaves_unexplained(operators):
    refined = refine_effects(operators, synthetic(operators, "fold_half_v"))
    h = list(operators.fluent_names).index("height")
    op = refined.operator("fold_half_v")
    # the height change is exactly -0.5 F: the law explains all of it
    assert op.effect_std[h] == pytest.approx(0.0, abs=0.01)
    assert op.effect_selection["std"].startswith("of the residuals")


def test_refining_in_rounds_pools_each_rounds_folds_of_the_same_garments(models, table):
    """Round 2 runs the closed loop with round 1's refined model on the same garments and
    refits on the folds of both rounds; a garment is one group in both."""
    from deductive_fold.execute.experience import refine_by_experience

    utility, ops = models
    garments = (("towel", 1001, False), ("towel", 1002, False), ("shorts", 1001, False))
    refined, pooled, executions = refine_by_experience(
        utility, ops, rounds=2, garments=garments,
        demonstrations=(table, utility.train_videos_), min_members=2, min_garments=2)
    assert [len(docs) for docs in executions] == [3, 3]
    # round 1 plans with the videos' model, round 2 with round 1's refined one
    first = [d["models"]["operators"]["training"].get("effects") for d in executions[0]]
    second = [d["models"]["operators"]["training"]["effects"] for d in executions[1]]
    assert first == [ops.training.get("effects")] * 3
    assert all(e["rounds"] == 1 and e["refined"] for e in second)
    done = [s for docs in executions for d in docs for s in d["steps"]
            if s["status"] == "done" and not (s.get("detection") or {}).get("flagged")]
    assert len(pooled) == len(done) and len(done) > len(
        [s for d in executions[0] for s in d["steps"] if s["status"] == "done"])
    assert sorted(set(pooled.garments)) == ["shorts:1001", "towel:1001", "towel:1002"]
    eff = refined.training["effects"]
    assert eff["rounds"] == 2 and eff["transitions"] == len(done) and eff["garments"] == 3
    assert "2 rounds" in eff["source"]
    with pytest.raises(DataError, match="rounds must be an integer >= 1, got 0"):
        refine_by_experience(utility, ops, rounds=0, garments=garments)


def test_a_sleeve_folds_extra_is_not_part_of_its_learned_law(operators):
    """Each step of a long-sleeve shirt's sleeve fold changes the width by the learned law
    plus the garment's sleeve extra; the law refitted on such steps is the law alone, and
    the refined model, given the same garment, predicts the whole change again."""
    from deductive_fold.domain import GarmentFacts

    shirt = GarmentFacts.from_kind("long-sleeve-shirt", seed=1)
    # its body on the synthetic transitions' flat extents, so their divisor is its own
    facts = replace(shirt, flat_width=FLAT["width"], flat_height=FLAT["height"],
                    body_width=shirt.body_width * FLAT["width"] / shirt.flat_width,
                    body_height=shirt.body_height * FLAT["height"] / shirt.flat_height)
    base = synthetic(operators, "fold_sleeve_2")
    op = operators.operator("fold_sleeve_2")
    extra = np.tile(op.extra(facts), (len(base), 1))
    w = list(operators.fluent_names).index("width")
    assert extra[0, w] < -0.1                      # the arms: a fifth of the flat width
    exp = Experience(base.fluent_names, base.operators, base.start, base.delta + extra,
                     base.divisor, base.garments, extra)
    assert np.allclose(exp.learned_delta, base.delta)
    refined = refine_effects(operators, exp)
    new = refined.operator("fold_sleeve_2")
    plain = refine_effects(operators, base).operator("fold_sleeve_2")
    assert np.allclose(new.effect_intercept, plain.effect_intercept)
    assert np.allclose(new.effect_slope, plain.effect_slope)
    # ... and it predicts with the extra the law was fitted against: the videos' model's
    # response, kept (and saved), not the one its own refitted laws would solve for
    assert refined.scales.sleeve_response == operators.scales.sleeve_response
    assert refined.scales.sleeve_response_fixed and not operators.scales.sleeve_response_fixed
    assert np.allclose(new.extra(facts), extra[0])
    predicted = np.array([new.delta(x, facts) for x in exp.start])
    assert np.allclose(predicted[:, w], exp.delta[:, w], atol=0.01)
    back = OperatorModel.from_dict(refined.to_dict())
    assert back.scales.sleeve_response == refined.scales.sleeve_response
    assert np.allclose(back.operator("fold_sleeve_2").extra(facts), extra[0])
    # read as if the extra were the fold's own, the law would take it in
    blind = Experience(base.fluent_names, base.operators, base.start, base.delta + extra,
                       base.divisor, base.garments)
    wrong = refine_effects(operators, blind).operator("fold_sleeve_2")
    assert wrong.effect_mean[w] == pytest.approx(
        new.effect_mean[w] + extra[0, w] / base.divisor[0, w])
