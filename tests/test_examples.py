"""Every script in examples/ runs as a user would run it (a fresh Python process, from the
repository root) and prints what it promises; the slow ones are marked."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def run(name, *args):
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{name} failed:\n{proc.stderr[-2000:]}"
    return proc.stdout


def check_extract_kinect(tmp_path):
    out = run("extract_kinect.py", "--debug-dir", tmp_path)
    assert out.startswith("9034 points; input taken as segmented")
    rows = re.findall(r"^\s*(thickness|width|height|x_symmetry|y_symmetry|hu\d)\s+(-?[\d.]+)"
                      r".*\s(yes|NO)\b", out, re.M)
    assert [r[0] for r in rows] == ["thickness", "width", "height", "x_symmetry",
                                    "y_symmetry"] + [f"hu{i}" for i in range(1, 8)]
    assert all(r[2] == "yes" for r in rows)            # every fluent inside the data's range
    assert "dictionary fluents:" in out and "layer_count" in out
    assert sorted(p.suffix for p in tmp_path.iterdir()) and \
        all(p.suffix == ".png" for p in tmp_path.iterdir())


def check_fold_primitives(tmp_path):
    out = run("fold_primitives.py", "--pictures", tmp_path)
    labels = re.findall(r"^(fold_\w+) \((one|two) hands?\)$", out, re.M)
    assert [x[0] for x in labels] == ["fold_sleeves", "fold_half_v_from_left",
                                      "fold_third_h_from_bottom", "fold_half_h_from_top"]
    assert len(re.findall(r"hand: grasp \(.*\) at \d+ mm -> place \(", out)) >= 4
    layers = [int(n) for n in re.findall(r"after: .* m, (\d+) layers", out)]
    assert len(layers) == 4 and layers == sorted(layers) and layers[-1] >= 8
    assert (tmp_path / "overview.png").exists()


def check_ground_and_execute(tmp_path):
    out = run("ground_and_execute.py", "--out", tmp_path / "grounded.json")
    steps = re.findall(r"^(fold_\w+): (\d) move\(s\), (\d+) IK solves", out, re.M)
    assert [s[0] for s in steps] == ["fold_sleeves", "fold_half_v_from_left",
                                     "fold_third_h_from_bottom", "fold_half_h_from_top"]
    assert [int(s[1]) for s in steps] == [2, 1, 1, 1]          # both sleeves: two moves
    offs = [(float(a), float(b)) for a, b in
            re.findall(r"fold line ([\d.]+) mm and ([\d.]+) deg off", out)]
    assert len(offs) == 5 and all(mm < 2.0 and deg < 0.5 for mm, deg in offs)
    layers = [int(n) for n in re.findall(r"cloth: (\d+) layers", out)]
    assert layers == sorted(layers) and layers[-1] >= 16
    from deductive_fold.robot import read_grounded_plan
    assert len(read_grounded_plan(tmp_path / "grounded.json")["steps"]) == 4


def check_learn_operators(tmp_path):
    out = run("learn_operators.py")
    k = int(re.match(r"(\d+) operators, k chosen by silhouette", out).group(1))
    assert 2 <= k <= 12
    assert len(re.findall(r"members  W = ", out)) == k
    at = out.split("\nat ", 1)[1]
    assert len(re.findall(r"P\(X=pg\|u\) \d\.\d{3}", at)) == k
    assert re.search(r" applicable ", at)          # something applies to a flat shirt


def check_learn_utility(tmp_path):
    out = run("learn_utility.py")
    assert out.startswith("fluents with a lambda: thickness, width, height, x_symmetry")
    assert "\nfluents ranking pursuit would choose: height, width\n" in out
    u = [float(x) for x in re.findall(r"^U\(31:\d+\) = +(-?[\d.]+)", out, re.M)]
    assert len(u) == 5 and u == sorted(u)            # later key frames are preferred
    p = [float(x) for x in out.rsplit(":", 1)[1].split()]
    assert len(p) == 5 and abs(sum(p) - 1) < 0.01 and p[-1] == max(p)


def check_decisions_from_videos(tmp_path):
    from deductive_fold.datasets import load_table
    from deductive_fold.utility.preferences import read_decisions

    out = run("decisions_from_videos.py", "-o", tmp_path / "d.csv", "--n", 5)
    assert out.startswith("10 decisions from the 15 held-out videos")
    decisions = read_decisions(tmp_path / "d.csv", load_table())
    assert len(decisions) == 10 and sum(d.b.is_transition for d in decisions) == 5
    assert {(d.votes_a, d.votes_b) for d in decisions} <= {(1, 0), (0, 1)}


def check_no_sleeve_folds(tmp_path):
    out = run("no_sleeve_folds.py")
    plans = dict(re.findall(r"^(\d+:0, [^:]+): (.*)$", out, re.M))
    assert set(plans) == {f"{s}, {o}" for s in ("36:0", "31:0")
                          for o in ("all operators", "forbid sleeve", "allow half")}
    # the regions bound sizes, so a flat shirt can be folded in half with its sleeves out
    for case in ("36:0, forbid sleeve", "36:0, allow half", "31:0, forbid sleeve",
                 "31:0, allow half"):
        assert plans[case] and "sleeve" not in plans[case], case


def check_plan_and_explain(tmp_path):
    out = run("plan_and_explain.py")
    head = re.match(r"plan from 31:0: (.*)  \(utility (-?[\d.]+) -> (-?[\d.]+), "
                    r"UP validator: VALID\)", out)
    assert head and float(head.group(3)) > float(head.group(2))
    n = len(head.group(1).split(" > "))
    assert all(f"Step {i}:" in out for i in range(1, n + 1))
    assert f"The plan has {n} steps" in out and "Step 2: A " in out   # why, how, why-not


def _bounds(text):
    return {n: (float(a), float(b)) for n, a, b in
            re.findall(r"(\w+) in \[(-?[\d.]+), (-?[\d.]+)\]", text)}


def check_plan_with_enhsp(tmp_path):
    out = run("plan_with_enhsp.py")
    assert re.search(r"^ENHSP: solved in [\d.]+ s$", out, re.M)
    steps = re.findall(r"^  (\S+)\s+width (-?[\d.]+)  height (-?[\d.]+)$", out, re.M)
    assert steps[0][0] == "(start)" and len(steps) >= 2
    goal = _bounds(out.split("\ngoal: ", 1)[1].split("\n", 1)[0])
    last = {"width": float(steps[-1][1]), "height": float(steps[-1][2])}
    for name, (lo, hi) in goal.items():     # the plan's final state is inside the goal box
        assert lo - 1e-3 <= last[name] <= hi + 1e-3, (name, last[name], lo, hi)


def check_plan_with_up_engines(tmp_path):
    out = run("plan_with_up_engines.py")
    rows = {m[0]: (m[1], float(m[2])) for m in
            re.findall(r"^(\S+)\s+(SOLVED_\w+)\s+utility\s+(-?[\d.]+)", out, re.M)}
    assert set(rows) == {"deductive-fold-beam", "deductive-fold-greedy", "enhsp"}, out
    beam = rows["deductive-fold-beam"][1]
    assert all(beam >= u - 1e-3 for _, u in rows.values())   # the beam maximises utility


def check_simulated_vs_real_fluents(tmp_path):
    doc = json.loads(run("simulated_vs_real_fluents.py", "--n", 3, "--json"))
    assert doc["n"] == 3 and len(doc["fluents"]) == 12
    assert doc["ranking"]["n"] == 3 and doc["ranking"]["agreement"] == 1.0
    inside = [r[t]["inside"] for r in doc["fluents"] for t in ("initial", "final")]
    assert sum(inside) / len(inside) >= 0.8
    text = run("simulated_vs_real_fluents.py", "--n", 2, "--seed", 1)
    assert "2 simulated t-shirt demonstrations (seed 1)" in text
    assert re.search(r"ranks the final state above the initial one in \d+% of 2 ", text)


SLOW = {"no_sleeve_folds", "plan_with_enhsp", "plan_with_up_engines",
        "simulated_vs_real_fluents"}
CHECKS = {name[len("check_"):]: fn for name, fn in globals().items()
          if name.startswith("check_")}


def test_every_example_has_a_check():
    scripts = {p.stem for p in EXAMPLES.glob("*.py")}
    assert scripts == set(CHECKS), f"add check_<name> for {sorted(scripts - set(CHECKS))}"


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n
                                  for n in sorted(CHECKS)])
def test_example(name, tmp_path):
    CHECKS[name](tmp_path)
