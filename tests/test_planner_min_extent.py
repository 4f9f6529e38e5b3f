"""A user's floor on the extents (``min_extent``, ``plan/execute --min-extent``): above the
data's floor it holds in the search, in the Problem UP checks, in a plan read back and in
every plan the closed loop makes; plan.json says whose floor holds and what it cost; bad
values are refused in one line."""

import json
import math

import numpy as np
import pytest

from deductive_fold.errors import ModelError
from deductive_fold.planner import PlannerSettings, load_plan, make_plan
from deductive_fold.planner.support import extent_floor, support_floor

EXTENTS = ("width", "height")


def narrowest(plan):
    names = plan.fluent_names
    return {n: min(plan.state(i)[names.index(n)] for i in range(1, len(plan) + 2))
            for n in EXTENTS}


def test_a_user_floor_above_the_data_holds_and_says_what_it_cost(models, table, split,
                                                                  tmp_path):
    utility, ops = models
    demos = (table, split[0])
    free = make_plan(utility, ops, table.state("31:0"), demonstrations=demos,
                     validate_plan=False)
    floor = 0.25
    assert min(narrowest(free).values()) < floor - 0.01     # the floor has work to do
    plan = make_plan(utility, ops, table.state("31:0"), demonstrations=demos,
                     min_extent=floor)
    assert all(v >= floor - 1e-4 for v in narrowest(plan).values()), narrowest(plan)
    assert plan.validation["valid"] and plan.validation["states_match"]
    doc = plan.settings["support_floor"]
    assert doc["source"] == {"width": "user", "height": "user"}
    assert doc["bounds"] == {"width": floor, "height": floor} and doc["user"] == floor
    assert doc["demonstrations"] == pytest.approx(support_floor(ops))
    limited = plan.goal["min_extent_limited"]
    assert limited["utility_without_min_extent"] == pytest.approx(free.totals["utility_final"])
    assert limited["utility_with_min_extent"] < limited["utility_without_min_extent"]
    assert limited["plan_without_min_extent"] == free.operators
    plan.save(tmp_path / "plan.json")
    again = load_plan(tmp_path / "plan.json")
    assert again.planner_settings().min_extent == floor
    space = again.space()                              # rebuilt with the user's floor
    assert all(space.settings["state_bounds"][n][0] == floor for n in EXTENTS)
    assert all(space.replay(again.operators)[1])
    # the user's floor is the user's: lifting the data's support keeps it
    lifted = make_plan(utility, ops, table.state("31:0"), demonstrations=demos,
                       validate_plan=False, min_extent=floor, support_margin=None)
    assert all(v >= floor - 1e-4 for v in narrowest(lifted).values())
    assert lifted.settings["support_floor"]["source"] == {"width": "user", "height": "user"}


def test_a_user_floor_below_the_data_changes_nothing(models, table, split):
    utility, ops = models
    demos = (table, split[0])
    plan = make_plan(utility, ops, table.state("31:0"), demonstrations=demos,
                     validate_plan=False)
    low = make_plan(utility, ops, table.state("31:0"), demonstrations=demos,
                    validate_plan=False, min_extent=0.05)
    assert low.operators == plan.operators
    assert low.settings["support_floor"]["source"] == {"width": "demonstrations",
                                                       "height": "demonstrations"}
    assert low.settings["support_floor"]["bounds"] == plan.settings["support_floor"]["bounds"]
    assert low.goal["min_extent_limited"] is None
    assert plan.settings["support_floor"]["user"] is None


def test_the_higher_floor_holds_per_extent(models):
    _, ops = models
    data = support_floor(ops)
    between = (data["width"] + data["height"]) / 2     # above height's, below width's
    floor, source = extent_floor(ops, min_extent=between)
    lo, hi = min(data, key=data.get), max(data, key=data.get)
    assert source == {lo: "user", hi: "demonstrations"}
    assert floor == {lo: between, hi: data[hi]}


hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

values = (st.floats(allow_nan=True, allow_infinity=True) | st.integers(-10, 10)
          | st.text(max_size=4) | st.booleans() | st.none() | st.lists(st.floats(), max_size=2))


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(values)
def test_min_extent_is_a_finite_number_of_metres_or_none(value):
    ok = value is None or (isinstance(value, (int, float)) and not isinstance(value, bool)
                           and math.isfinite(value) and value >= 0)
    try:
        PlannerSettings(min_extent=value).check()
    except ModelError as exc:
        assert not ok and "\n" not in str(exc) and "min_extent" in str(exc)
    else:
        assert ok, value


@pytest.mark.parametrize("verb", [["plan", "--from", "31:0"], ["execute", "--garment", "towel"]])
@pytest.mark.parametrize("bad", ["nan", "-0.1", "inf", "wide", ""])
def test_bad_floors_are_one_line_errors(run_cli, tmp_path, verb, bad):
    out = tmp_path / "out.json"
    rc, _, err = run_cli(*verb, "--min-extent", bad, "-o", out)
    lines = err.strip().splitlines()
    assert rc == 2 and "argument --min-extent" in lines[0] and len(lines) == 2, err
    assert not out.exists()


def test_the_cli_floors_plans_and_executions(run_cli, tmp_path):
    out = tmp_path / "plan.json"
    rc, text, err = run_cli("plan", "--from", "31:0", "--min-extent", "0.3", "--no-validate",
                            "-o", out)
    assert rc == 0, err
    assert "the floor of 0.3 m on width and height (--min-extent) kept the plan" in text
    doc = json.loads(out.read_text())
    assert doc["settings"]["min_extent"] == 0.3
    assert doc["settings"]["support_floor"]["source"] == {"width": "user", "height": "user"}
    ex = tmp_path / "execution.json"
    rc, _, err = run_cli("execute", "--garment", "towel", "--seed", "0", "--no-validate",
                         "--min-extent", "0.3", "-o", ex, "--json")
    assert rc == 0, err
    doc = json.loads(ex.read_text())
    assert doc["settings"]["planner"]["min_extent"] == 0.3
    done = [s for s in doc["steps"] if s["status"] == "done"]
    assert done
    for s in done:            # every plan the loop made predicted nothing under the floor
        assert min(s["predicted"]["fluents_after"][n] for n in EXTENTS) >= 0.3 - 1e-4
    assert np.isfinite(doc["totals"]["utility_final"])


@pytest.mark.parametrize("applicability", ["region", "cost"])
def test_no_fold_starts_below_the_floor(models, table, applicability):
    """The floor is a precondition of every fold on the state it starts from, in the
    fluent space and in the Problem UP checks (and in the space read back from that
    Problem), whatever the fold's predicted effect on that extent."""
    from unified_planning.shortcuts import SequentialSimulator

    from deductive_fold.domain.problem import GoalBox, build_problem
    from deductive_fold.planner.space import FluentSpace

    _, ops = models
    names = list(ops.fluent_names)
    x = np.array(ops.as_state(table.state("31:0")), float)
    flat = {n: float(x[names.index(n)]) for n in EXTENTS}
    x[names.index("height")] = 0.2
    # without sleeves: with them out only a sleeve fold could start (the sleeves' order)
    kw = dict(applicability=applicability, max_cost=30.0, flat=flat, order=False)
    free = FluentSpace.from_operators(ops, x, **kw).applicable(
        FluentSpace.from_operators(ops, x, **kw).initial[None])[0]
    assert free.any()                                   # something applies without a floor
    for lo, expect in ((0.21, np.zeros_like(free)), (0.19, free)):
        floor = {"height": lo}
        space = FluentSpace.from_operators(ops, x, floor=floor, **kw)
        ok = space.applicable(space.initial[None])[0]
        assert (ok == expect).all(), (lo, ok)
        if lo > 0.2:
            why = space.violations(space.initial, space.operator_names[int(np.argmax(free))])
            assert {"kind": "region", "fluent": "height", "side": "below"}.items() <= \
                next(v for v in why if v.get("fluent") == "height").items()
        fp = build_problem(ops, x, GoalBox({"width": (0.0, 10.0)}), flat=flat, floor=floor,
                           applicability=applicability, max_cost=30.0, order=False)
        with SequentialSimulator(problem=fp.problem, name="sequential_simulator") as sim:
            state = sim.get_initial_state()
            up = [sim.is_applicable(state, fp.action_instances([n])[0])
                  for n in space.operator_names]
        assert up == list(expect), (lo, up)
        if applicability == "region":
            back = FluentSpace.from_problem(fp.problem, cost_model=ops)
            assert list(back.applicable(back.initial[None])[0]) == list(expect)


def test_a_plan_that_only_the_limits_block_says_so(models, table, split):
    """Folded to a strip 0.13 m high (a pair of shorts after a half fold each way), no
    operator applies: every fold left would make the cloth lower than anyone folded it
    (the data's floor), or, with a user's floor above, start under it. The error says
    which operators only those limits keep out, and by what; without the support they
    apply."""
    from deductive_fold.domain.garment import GarmentFacts
    from deductive_fold.planner import NotApplicableError

    utility, ops = models
    x = dict(zip(ops.fluent_names, map(float, ops.as_state(table.state("31:0")))))
    x.update(width=0.393, height=0.129)
    kw = dict(demonstrations=(table, split[0]), validate_plan=False,
              garment=GarmentFacts("shorts", 0, 0.506, 0.392, "test"),
              occurrences={"fold_half_h": 1, "fold_half_v": 1})
    with pytest.raises(NotApplicableError, match="only the limits on where plans go keep "
                       "fold_half_v from applying: it would make height 0.06") as caught:
        make_plan(utility, ops, x, **kw)
    limited = {b["operator"]: b["limits"] for b in caught.value.support_limited}
    assert set(limited) == {"fold_half_v", "fold_half_h"}
    floor = support_floor(ops)["height"]
    for limits in limited.values():
        (w,) = limits
        assert w["limit"] == "demonstrations" and w["fluent"] == "height"
        assert w["after"] < w["bound"] == pytest.approx(floor, abs=1e-4)
    with pytest.raises(NotApplicableError, match="under the user's floor") as caught:
        make_plan(utility, ops, x, min_extent=0.2, **kw)
    for b in caught.value.support_limited:
        assert {w["limit"] for w in b["limits"]} == {"user"}
        assert {"kind": "start", "fluent": "height", "bound": 0.2}.items() <= \
            b["limits"][0].items()
    free = make_plan(utility, ops, x, support_margin=None, **kw)
    assert free.operators and free.operators[0] in limited


def test_an_execution_says_when_only_the_limits_end_it(run_cli, tmp_path):
    """A towel lies 0.48 m high; asked for no fold on cloth under 0.5 m, the loop has no
    plan (exit 3), and execution.json's end names the folds only that floor keeps out."""
    from deductive_fold.errors import EXIT_NO_PLAN

    ex = tmp_path / "execution.json"
    rc, _, err = run_cli("execute", "--garment", "towel", "--seed", "0", "--no-validate",
                         "--min-extent", "0.5", "-o", ex)
    assert rc == EXIT_NO_PLAN and "only the limits on where plans go" in err, err
    end = json.loads(ex.read_text())["end"]
    assert end["reason"] == "no plan" and end["support_limited"]
    for b in end["support_limited"]:
        assert {w["limit"] for w in b["limits"]} == {"user"}
        assert any(w["kind"] == "start" and w["bound"] == 0.5 for w in b["limits"])
