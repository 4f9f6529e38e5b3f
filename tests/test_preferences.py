import csv

import numpy as np
import pytest

from deductive_fold.utility import UtilityModel
from deductive_fold.utility import preferences as prefs


def write_csv(path, rows, header=prefs.HEADER):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


@pytest.fixture(scope="module")
def model_path(tmp_path_factory, table, split):
    m = UtilityModel(pursuit=True).fit(table, split[0])
    return m.save(tmp_path_factory.mktemp("m") / "u.json"), m


def test_compare_states_and_transitions(tmp_path, table, model_path):
    _, m = model_path
    path = write_csv(tmp_path / "d.csv", [
        ["final_vs_first", "31:27", "31:0", 9, 1],      # humans prefer the folded state
        ["first_vs_final", "32:0", "32:26", 3, 7],
        ["gain", "31:0>31:27", "31:0>31:9", 6, 4],
        ["tie", "33:0", "33:41", 5, 5],
    ])
    decisions = prefs.read_decisions(path, table)
    res = prefs.compare(m, table, decisions)
    rows = {r["decision"]: r for r in res["decisions"]}
    u = m.utility(table)
    ua, ub = u[table.index(31, 27)], u[table.index(31, 0)]
    assert rows["final_vs_first"]["score_a"] == pytest.approx(ua)
    assert rows["final_vs_first"]["model_strength"] == pytest.approx(np.tanh((ua - ub) / 2))
    assert rows["final_vs_first"]["human_strength"] == pytest.approx(0.8)
    assert rows["final_vs_first"]["agree"] and rows["first_vs_final"]["agree"]
    assert rows["gain"]["score_a"] == pytest.approx(ua - ub)
    assert rows["tie"]["human_majority"] == "tie" and not rows["tie"]["agree"]
    assert all(-1 <= r["model_strength"] <= 1 for r in res["decisions"])
    assert res["n_agree"] == sum(r["agree"] for r in res["decisions"])


def test_cli_prints_each_decision_and_total(tmp_path, run_cli, model_path):
    path = write_csv(tmp_path / "d.csv", [["d1", "31:27", "31:0", 9, 1],
                                          ["d2", "31:0", "31:27", 8, 2]])
    rc, out, _ = run_cli("evaluate-preferences", model_path[0], path)
    assert rc == 0
    assert "d1" in out and "d2" in out
    assert out.strip().endswith("1 of 2 decisions agree with the human majority")


def test_curve_table_and_png(tmp_path, run_cli, model_path):
    path = write_csv(tmp_path / "d.csv", [["d1", "31:27", "31:0", 9, 1],
                                          ["d2", "35:0", "35:27", 1, 9]])
    png = tmp_path / "curve.png"
    rc, out, _ = run_cli("evaluate-preferences", model_path[0], path, "--curve", 3,
                         "--plot", png, "--json")
    assert rc == 0 and png.stat().st_size > 1000
    import json
    res = json.loads(out)
    assert [r["n_videos"] for r in res["curve"]["curve"]] == [1, 2, 3]
    assert all(0 <= r["dense"] <= 2 and 0 <= r["sparse"] <= 2 for r in res["curve"]["curve"])


@pytest.mark.parametrize("rows, header, words, line", [
    ([["d1", "31:27", "99:0", 1, 2]], prefs.HEADER, "no state 99:0", 2),
    ([["d1", "31:27", "31:0", 1, 2], ["d2", "31:1", "31:0", 1, 2]], prefs.HEADER,
     "no state 31:1", 3),
    ([["d1", "31:27", "31:0>31:9", 1, 2]], prefs.HEADER, "state with a transition", 2),
    ([["d1", "31:27", "31:0", "x", 2]], prefs.HEADER, "not a number", 2),
    ([["d1", "31:27", "31:0", 0, 0]], prefs.HEADER, "no votes", 2),
    ([["d1", "31:27", "31:0", 1]], prefs.HEADER, "4 fields", 2),
    ([["d1", "31:27", "31:0", 1, 2]], ["a", "b", "c", "d", "e"], "header must be", 1),
])
def test_bad_decisions_give_one_line_and_exit_2(tmp_path, run_cli, model_path, rows, header,
                                                words, line):
    path = write_csv(tmp_path / "bad.csv", rows, header)
    rc, _, err = run_cli("evaluate-preferences", model_path[0], path)
    assert rc == 2
    assert err.count("\n") == 1
    assert f"bad.csv:{line}:" in err and words in err
