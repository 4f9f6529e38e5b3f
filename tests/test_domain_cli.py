import json

import pytest

from deductive_fold.domain import read_pddl
from deductive_fold.domain.enhsp import PlannerUnavailable, check_enhsp


@pytest.fixture(scope="module")
def ops_file(tmp_path_factory):
    from deductive_fold.cli.main import main
    path = tmp_path_factory.mktemp("ops") / "operators.json"
    assert main(["operators", "learn", "-o", str(path)]) == 0
    return path


def _final(table, video):
    return f"{video}:{int(table.frames[table.rows_of(video)[-1]])}"


def test_domain_from_a_state_to_a_state(ops_file, run_cli, tmp_path, table):
    out = tmp_path / "d"
    rc, stdout, _ = run_cli("domain", "--operators", ops_file, "--from", "40:0",
                            "--goal", _final(table, 40), "--goal-fluents", "all",
                            "--tolerance", 3, "--out-dir", out, "--json")
    assert rc == 0
    res = json.loads(stdout)
    assert res["operators_source"] == str(ops_file) and res["initial"]["state"] == "40:0"
    assert len(res["goal"]["bounds"]) == 12
    p = read_pddl(out / "domain.pddl", out / "problem.pddl")
    assert len(p.actions) == len(res["actions"]) and len(p.fluents) == 20  # + flat extents,
    # the sleeves' predicate and one occurrence count per operator


def test_domain_from_a_fluent_vector_to_given_bounds(ops_file, run_cli, tmp_path, table):
    x = table.state("33:0")
    rc, stdout, _ = run_cli("domain", "--operators", ops_file, "--fluents",
                            *(repr(float(v)) for v in x), "--goal", "width=0.15:0.3",
                            "height=0.2", "--out-dir", tmp_path / "d", "--json")
    assert rc == 0
    res = json.loads(stdout)
    assert res["goal"]["bounds"]["width"] == [0.15, 0.3]
    lo, hi = res["goal"]["bounds"]["height"]
    assert lo < 0.2 < hi
    assert res["initial"]["fluents"]["width"] == pytest.approx(x[1], abs=1e-4)


def test_domain_solve_prints_the_plan(ops_file, run_cli, tmp_path):
    try:
        check_enhsp()
    except PlannerUnavailable as exc:
        pytest.skip(str(exc))
    rc, stdout, _ = run_cli("domain", "--operators", ops_file, "--from", "36:0",
                            "--out-dir", tmp_path / "d", "--solve", "--json")
    assert rc == 0
    s = json.loads(stdout)["solve"]
    assert s["status"] == "solved" and s["plan"] and len(s["states"]) == len(s["plan"]) + 1
    # the plan is saved beside the domain and problem, and validates against them as read
    from unified_planning.engines import SequentialPlanValidator
    from unified_planning.io import PDDLReader

    d = tmp_path / "d"
    assert s["plan_file"] == str(d / "plan.pddl")
    reader = PDDLReader()
    problem = reader.parse_problem(str(d / "domain.pddl"), str(d / "problem.pddl"))
    plan = reader.parse_plan(problem, str(d / "plan.pddl"))
    assert [a.action.name for a in plan.actions] == [a.split("(")[0] for a in s["actions"]]
    assert SequentialPlanValidator().validate(problem, plan).status.name == "VALID"


@pytest.mark.parametrize("argv, words", [
    (["--operators", "{tmp}/missing.json"], "file not found"),
    (["--data", "{tmp}/missing.dat"], "file not found"),
    (["--operators", "{ops}", "--from", "99:0"], "no state 99:0"),
    (["--operators", "{ops}", "--from", "zz"], "not a state reference"),
    (["--operators", "{ops}", "--goal", "wingspan=1:2"], "unknown fluent 'wingspan'"),
    (["--operators", "{ops}", "--goal", "width=0.3:0.1"], "exceeds"),
    (["--operators", "{ops}", "--goal", "width=abc"], "not a number"),
    (["--operators", "{ops}", "--goal-fluents", "wingspan"], "unknown fluent"),
    (["--operators", "{ops}", "--fluents", *["0.1"] * 12], "--goal is needed"),
    (["--operators", "{ops}", "--tolerance", "-1"], "tolerance"),
    (["--operators", "{ops}", "--from", "31:0", "--fluents", "1"], "at most one"),
])
def test_bad_input_is_one_line_exit_2_nothing_written(argv, words, run_cli, tmp_path, ops_file):
    argv = [a.format(tmp=tmp_path, ops=ops_file) for a in argv]
    rc, _, err = run_cli("domain", *argv, "--out-dir", tmp_path / "out")
    assert rc == 2 and words in err, err
    lines = err.strip().splitlines()          # a usage error adds a hint
    assert lines[1:] in ([], ["hint: deductive-fold domain --help"]), err
    assert err.startswith("deductive-fold domain:")
    assert not (tmp_path / "out").exists()


def test_out_must_be_a_directory(run_cli, tmp_path, ops_file):
    f = tmp_path / "file"
    f.write_text("x")
    rc, _, err = run_cli("domain", "--operators", ops_file, "--out-dir", f)
    assert rc == 2 and "not a directory" in err and f.read_text() == "x"
