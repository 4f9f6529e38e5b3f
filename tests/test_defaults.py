"""Each default has one owner: the estimators own their hyper-parameters, the planner its
search settings, the domain the goal tolerance, ``domain.bundled`` the default models; the
CLI, the demo and the tests read them from there."""

import dataclasses
import inspect

from deductive_fold.cli.main import build_parser
from deductive_fold.datasets import load_segments, load_table
from deductive_fold.domain.bundled import (
    bundled_models,
    default_operators,
    default_utility,
    is_bundled,
    learn_models,
)
from deductive_fold.domain.problem import GOAL_TOLERANCE
from deductive_fold.operators import OperatorLearner
from deductive_fold.planner.plan import PlannerSettings
from deductive_fold.planner.search import BEAM_WIDTH, MAX_DEPTH, search_plans
from deductive_fold.utility import UtilityModel, load_utility


def _args(*argv):
    return build_parser().parse_args([str(a) for a in argv])


def test_cli_learn_and_the_library_have_the_same_utility_defaults():
    from deductive_fold.cli.utility import learn_from_args

    args = _args("learn")
    table = load_table()
    cli = learn_from_args(args, table, table.video_ids()[:3])
    assert cli.get_params() == UtilityModel().get_params()
    # the CLI's defaults, chosen by benchmarks/utility_selection.py
    assert (UtilityModel().pursuit, UtilityModel().smoothness) == (False, 10.0)


def test_cli_operators_learn_has_the_learners_defaults():
    from deductive_fold.cli.operators import learner_from_args

    assert learner_from_args(_args("operators", "learn")).get_params() == \
        OperatorLearner().get_params()


def test_planner_defaults_have_one_source():
    args = _args("plan")
    d = PlannerSettings()
    assert (d.beam_width, d.max_depth) == (BEAM_WIDTH, MAX_DEPTH)
    for field in ("beam_width", "max_depth", "step_cost", "applicability", "max_cost",
                  "epsilon", "bounds", "timeout"):
        assert getattr(args, field) == getattr(d, field), field
    assert args.tolerance == GOAL_TOLERANCE == _args("domain", "--out-dir", "x").tolerance
    defaults = {p.name: p.default for p in inspect.signature(search_plans).parameters.values()}
    assert (defaults["beam_width"], defaults["max_depth"]) == (BEAM_WIDTH, MAX_DEPTH)
    assert {f.name: f.default for f in dataclasses.fields(PlannerSettings)}["mode"] == "beam"


def test_the_bundled_models_are_the_estimators_defaults_fitted_once(table, split):
    utility, operators = bundled_models()
    assert bundled_models() == (utility, operators)           # cached: the same objects
    assert utility.get_params() == UtilityModel().get_params()
    fresh_u = UtilityModel().fit(table, split[0])
    assert fresh_u.to_dict() == utility.to_dict()
    fresh_o = OperatorLearner().fit(table, split[0], load_segments()).model_
    assert fresh_o.to_dict() == operators.to_dict()
    assert operators.names == fresh_o.names and len(operators) >= 2


def test_learn_models_knows_the_bundled_split_by_its_content(split):
    again = load_table()                                      # another object, same data
    segments = load_segments()
    assert is_bundled(again, split[0], segments)
    m = learn_models(again, split[0], segments)
    assert (m.utility, m.operators) == bundled_models()
    assert m.source == "learned on the bundled data's paper split"
    assert default_utility(again, split[0]) is m.utility
    assert default_operators(again, split[0], segments) is m.operators
    assert not is_bundled(again, split[0], None)              # no labels: other names
    assert not is_bundled(again, split[0][:20], segments)
    other = load_table()
    other.values[0, 0] += 1e-3
    assert not is_bundled(other, split[0], segments)
    m20 = learn_models(again, split[0][:20], segments)
    assert m20.utility is not m.utility and m20.utility.train_videos_ == split[0][:20]
    assert m20.source.startswith("learned on videos 1,2,3")


def test_a_seed_gives_its_own_cached_models():
    u0, _ = bundled_models(0)
    u1, _ = bundled_models(1)
    assert u1 is not u0 and u1.seed == 1 and bundled_models(1)[0] is u1


def test_cli_learn_writes_the_bundled_default_model(run_cli, tmp_path):
    rc, _, err = run_cli("learn", "-o", tmp_path / "u.json")
    assert rc == 0, err
    assert load_utility(tmp_path / "u.json").to_dict() == bundled_models()[0].to_dict()
