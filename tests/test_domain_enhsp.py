import os
import sys
import time

import pytest

from deductive_fold.domain import PlannerUnavailable, build_problem, check_enhsp, solve
from deductive_fold.domain.enhsp import video_task
from deductive_fold.domain.problem import GoalBox

java_missing = None
try:
    check_enhsp()
except PlannerUnavailable as exc:  # the set-up installs Java 17; say why if it did not
    java_missing = str(exc)
needs_enhsp = pytest.mark.skipif(java_missing is not None, reason=f"ENHSP cannot run: "
                                                                  f"{java_missing}")


@pytest.fixture(scope="module")
def model(operators):
    return operators


@needs_enhsp
@pytest.mark.parametrize("video", [31, 44])
def test_enhsp_folds_a_test_video(model, table, video):
    from unified_planning.shortcuts import PlanValidator

    fp = video_task(model, table, video)
    res = solve(fp, timeout=30)
    assert res.status == "solved" and res.plan, res.message
    assert all(p in model.names for p in res.plan)
    final = res.states[-1]
    assert all(lo <= final[n] <= hi for n, (lo, hi) in fp.goal.bounds.items())
    # every step applies in UP's simulator, which reaches the exact states solve reports
    from fractions import Fraction

    from unified_planning.shortcuts import SequentialSimulator
    with SequentialSimulator(problem=fp.problem, name="sequential_simulator") as sim:
        state = sim.get_initial_state()
        for k, ai in enumerate(fp.action_instances(res.plan), 1):
            assert sim.is_applicable(state, ai), (k, ai)
            state = sim.apply(state, ai)
            for n, f in fp.fluent_of.items():
                assert Fraction(state.get_value(f(fp.garment)).constant_value()) == \
                    res.states[k][n]
    # and unified-planning's own validator agrees
    from unified_planning.shortcuts import get_environment
    get_environment().credits_stream = None
    with PlanValidator(name="sequential_plan_validator") as v:
        from unified_planning.plans import SequentialPlan
        plan = SequentialPlan(fp.action_instances(res.plan))
        assert v.validate(fp.problem, plan).status.name == "VALID"


@needs_enhsp
def test_unreachable_goal_and_hard_time_limit(model, table):
    far = build_problem(model, table.state("31:0"), GoalBox({"width": (5.0, 6.0)}))
    res = solve(far, timeout=30)
    assert res.status in ("unsolvable", "timeout") and not res.plan
    t0 = time.perf_counter()
    res = solve(video_task(model, table, 31), timeout=0.05)
    assert res.status == "timeout" and "0.05" in res.message
    assert time.perf_counter() - t0 < 5


def test_missing_java_says_what_to_install(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(PlannerUnavailable) as e:
        check_enhsp()
    msg = str(e.value)
    assert "\n" not in msg and "no `java` is on PATH" in msg and "openjdk-17-jre-headless" in msg


def test_old_java_says_what_to_install(monkeypatch, tmp_path):
    java = tmp_path / "java"
    java.write_text("#!/bin/sh\necho 'openjdk version \"11.0.20\" 2023-07-18' >&2\n")
    java.chmod(0o755)
    monkeypatch.setenv("PATH", str(tmp_path) + os.pathsep + os.environ.get("PATH", ""))
    with pytest.raises(PlannerUnavailable, match=r"Java 17 or newer, .* is Java 11; install"):
        check_enhsp()


def test_missing_enhsp_package_says_what_to_install(monkeypatch):
    if java_missing and "java" in java_missing.lower():
        pytest.skip("no Java here: the Java check comes first")
    monkeypatch.setitem(sys.modules, "up_enhsp", None)
    with pytest.raises(PlannerUnavailable, match="pip install up-enhsp"):
        check_enhsp()
    with pytest.raises(PlannerUnavailable, match="unknown engine"):
        check_enhsp("tamer")


def test_cli_without_java_is_one_line_and_writes_nothing(monkeypatch, tmp_path, run_cli):
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    rc, out, err = run_cli("domain", "--out-dir", tmp_path / "dom", "--solve")
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "openjdk-17-jre-headless" in err and "Traceback" not in err
    assert not (tmp_path / "dom").exists()


def test_solve_needs_a_time_limit(model, table):
    from deductive_fold.errors import DeductiveFoldError
    with pytest.raises(DeductiveFoldError, match="time limit"):
        solve(video_task(model, table, 31), timeout=0)
