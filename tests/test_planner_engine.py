"""The planners as unified-planning OneshotPlanner engines, by name, on the domain's
Problem; ENHSP swapped in on the same Problem."""

import io
import re
import warnings

import numpy as np
import pytest
from unified_planning.engines import PlanGenerationResultStatus as S
from unified_planning.engines import SequentialPlanValidator
from unified_planning.exceptions import UPUsageError
from unified_planning.shortcuts import OneshotPlanner, get_environment

from deductive_fold.domain import build_problem
from deductive_fold.domain.bundled import bundled_task
from deductive_fold.planner.baseline import greedy_plan, member_examples
from deductive_fold.planner.engine import (
    BEAM_NAME,
    GREEDY_NAME,
    BeamPlannerEngine,
    register_engines,
)
from deductive_fold.planner.errors import EngineParameterError
from deductive_fold.planner.search import search_plans
from deductive_fold.planner.space import FluentSpace
from deductive_fold.utility import UtilityModel


@pytest.fixture(scope="module")
def task(table, models):
    """The bundled task: video 31's initial state to the box around its final state."""
    get_environment().credits_stream = None
    register_engines()
    utility, ops = models
    return utility, ops, bundled_task(ops, table)


def _utility_of(utility, fp, plan):
    states = fp.simulate([fp.operator_name(a.action.name) for a in plan.actions])
    return float(utility.utility([float(states[-1][n]) for n in utility.fluent_names_]))


def test_engines_are_registered_once():
    assert register_engines() == [BEAM_NAME, GREEDY_NAME]
    assert register_engines() == [BEAM_NAME, GREEDY_NAME]
    engines = get_environment().factory.engines
    assert BEAM_NAME in engines and GREEDY_NAME in engines


def test_beam_engine_solves_the_domain_problem(task, tmp_path):
    utility, ops, fp = task
    path = utility.save(tmp_path / "utility.json")
    with OneshotPlanner(name=BEAM_NAME, params={"utility": str(path)}) as planner:
        res = planner.solve(fp.problem)
    assert res.status == S.SOLVED_SATISFICING and res.engine_name == BEAM_NAME
    assert SequentialPlanValidator().validate(fp.problem, res.plan).status.name == "VALID"
    # the best utility among plans ending in the goal box, as the library search finds it
    space = FluentSpace.from_problem(fp.problem)
    lib = search_plans(space, utility.evaluator(space.fluent_names))
    u = _utility_of(utility, fp, res.plan)
    assert u == pytest.approx(float(lib.utility[lib.best_in_goal]), abs=1e-9)
    assert float(res.metrics["utility"]) == pytest.approx(u, abs=1e-9)


def test_beam_engine_says_when_the_goal_is_out_of_reach(task, table):
    from deductive_fold.domain import GoalBox

    utility, ops, _ = task
    far = build_problem(ops, table.state("31:0"), GoalBox({"width": (2.0, 3.0)}))
    with OneshotPlanner(name=BEAM_NAME, params={"utility": utility, "max_depth": 6}) as p:
        res = p.solve(far.problem)
    assert res.status == S.UNSOLVABLE_INCOMPLETELY and res.plan is None
    assert res.metrics["best_reachable_plan"].split()[0].startswith("fold_")
    assert float(res.metrics["best_reachable_utility"]) > float(res.metrics["initial_utility"])
    assert "best reachable plan" in res.log_messages[0].message


def test_greedy_engine_is_the_paper_baseline(task, table):
    """On video 31 the baseline reaches the goal box: a non-empty plan, valid in the
    Problem, and the one the library's greedy_plan finds on the same space."""
    utility, ops, fp = task
    with OneshotPlanner(name=GREEDY_NAME, params={"operators": ops}) as planner:
        res = planner.solve(fp.problem)
    assert res.engine_name == GREEDY_NAME
    assert res.status == S.SOLVED_SATISFICING, res.log_messages
    names = [fp.operator_name(a.action.name) for a in res.plan.actions]
    assert len(names) >= 2 and names[0].startswith("fold_sleeve")
    assert SequentialPlanValidator().validate(fp.problem, res.plan).status.name == "VALID"
    assert 1 <= len(names) <= int(res.metrics["expansions"])
    space = FluentSpace.from_operators(ops, table.state("31:0")).with_goal(fp.goal.bounds)
    goal = [fp.goal.bounds[n] for n in ops.fluent_names if n in fp.goal.bounds]
    weights = np.array([n in fp.goal.bounds for n in ops.fluent_names], float)
    target = np.array([sum(fp.goal.bounds[n]) / 2 if n in fp.goal.bounds else 0.0
                       for n in ops.fluent_names], float)
    lib = greedy_plan(space, member_examples(ops, table), target, weights,
                      goal_box={n: tuple(map(float, b)) for n, b in fp.goal.bounds.items()},
                      distance_scale=ops.demonstrations["state_std"], applicability="space")
    assert goal and lib.reached_box and lib.plan == names


def test_engine_params_are_checked_when_the_engine_is_made(task):
    utility, ops, _ = task
    bad = [(BEAM_NAME, {"utility": utility, "beam_widht": 4}, "did you mean 'beam_width'"),
           (BEAM_NAME, {"utility": utility, "mode": "bfs"}, "'mode' must be one of"),
           (BEAM_NAME, {"utility": utility, "beam_width": 0}, "'beam_width' must be an integer"),
           (BEAM_NAME, {"utility": utility, "max_depth": 2.5}, "'max_depth' must be an integer"),
           (BEAM_NAME, {"utility": utility, "step_cost": float("nan")}, "'step_cost'"),
           (BEAM_NAME, {"utility": ops}, "must be a UtilityModel"),
           (BEAM_NAME, {}, "needs the engine param 'utility'"),
           (BEAM_NAME, {"utility": UtilityModel()}, "not fitted"),
           (BEAM_NAME, {"utility": utility, "fluent_names": ["width"]}, "'fluent_names'"),
           (GREEDY_NAME, {"operators": ops, "max_expansion": 5}, "did you mean 'max_expansions'"),
           (GREEDY_NAME, {"operators": ops, "applicability": "maybe"}, "'applicability'"),
           (GREEDY_NAME, {"operators": ops, "target": {"nope": 1.0}}, "unknown fluent 'nope'"),
           (GREEDY_NAME, {"operators": ops, "target": {"width": "x"}}, "target['width']"),
           (GREEDY_NAME, {"operators": utility}, "must be a OperatorModel")]
    for name, params, message in bad:
        with pytest.raises(EngineParameterError, match=re.escape(message)) as err:
            OneshotPlanner(name=name, params=params)
        assert isinstance(err.value, UPUsageError) and name in str(err.value)


def test_ups_default_checks_are_kept(task):
    """Made directly, an engine raises on a problem kind it does not declare (UP's default);
    by name, UP's factory turns that into a warning and the engine says why."""
    from unified_planning.shortcuts import MinimizeSequentialPlanLength

    utility, _, fp = task
    metric = fp.problem.clone()
    metric.add_quality_metric(MinimizeSequentialPlanLength())
    engine = BeamPlannerEngine(utility=utility)
    assert engine.error_on_failed_checks and not engine.skip_checks
    with pytest.raises(UPUsageError, match="cannot establish"):
        engine.solve(metric)
    with OneshotPlanner(name=BEAM_NAME, params={"utility": utility}) as planner:
        with pytest.warns(UserWarning, match="cannot establish"):
            res = planner.solve(metric)
    assert res.status == S.SOLVED_SATISFICING      # the metric is ignored, as UP allows


def test_ignored_solve_arguments_warn(task):
    utility, ops, fp = task
    for name, params in ((BEAM_NAME, {"utility": utility}), (GREEDY_NAME, {"operators": ops})):
        with OneshotPlanner(name=name, params=params) as planner:
            with pytest.warns(UserWarning, match=f"{name} ignores heuristic") as got:
                res = planner.solve(fp.problem, heuristic=lambda state: 0.0)
            assert res.status == S.SOLVED_SATISFICING and len(got) == 1
            with pytest.warns(UserWarning, match="ignores output_stream"):
                planner.solve(fp.problem, output_stream=io.StringIO())
            with warnings.catch_warnings():
                warnings.simplefilter("error")          # timeout is used: no warning
                planner.solve(fp.problem, timeout=60)


@pytest.mark.filterwarnings("ignore:We cannot establish")   # UP's kind check, then ours
def test_unsupported_problems_are_refused(task):
    from unified_planning.shortcuts import BoolType, Fluent, Object, Problem, UserType

    utility, _, fp = task
    two = fp.problem.clone()
    two.add_object(Object("towel", UserType("garment")))
    with OneshotPlanner(name=BEAM_NAME, params={"utility": utility}) as planner:
        res = planner.solve(two)
    assert res.status == S.UNSUPPORTED_PROBLEM and "2 garments" in res.log_messages[0].message
    boolean = Problem("b")
    boolean.add_fluent(Fluent("folded", BoolType()), default_initial_value=False)
    with OneshotPlanner(name=BEAM_NAME, params={"utility": utility}) as planner:
        res = planner.solve(boolean)
    assert res.status == S.UNSUPPORTED_PROBLEM


def test_enhsp_on_the_same_problem(task):
    from deductive_fold.domain.enhsp import PlannerUnavailable, check_enhsp

    try:
        check_enhsp()
    except PlannerUnavailable as exc:
        pytest.skip(str(exc))
    utility, _, fp = task
    from deductive_fold.domain.enhsp import ENHSP_PARAMS
    with OneshotPlanner(name="enhsp", params={"params": ENHSP_PARAMS["enhsp"]}) as planner:
        enhsp = planner.solve(fp.problem, timeout=30)
    with OneshotPlanner(name=BEAM_NAME, params={"utility": utility}) as planner:
        beam = planner.solve(fp.problem)
    assert enhsp.status in (S.SOLVED_SATISFICING, S.SOLVED_OPTIMALLY)
    for res in (enhsp, beam):
        assert SequentialPlanValidator().validate(fp.problem, res.plan).status.name == "VALID"
    assert _utility_of(utility, fp, beam.plan) >= _utility_of(utility, fp, enhsp.plan) - 1e-9
