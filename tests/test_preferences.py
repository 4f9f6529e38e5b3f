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
    assert out.strip().endswith("1 of 2 decisions agree with the human majority, 1 disagree, "
                                "0 are model ties")


def test_curve_draws_random_subsets_and_carries_the_numbers(tmp_path, run_cli, model_path):
    path = write_csv(tmp_path / "d.csv", [["d1", "31:27", "31:0", 9, 1],
                                          ["d2", "35:0", "35:27", 1, 9]])
    fig = tmp_path / "curve.pdf"
    rc, out, _ = run_cli("evaluate-preferences", model_path[0], path, "--curve", 3,
                         "--draws", 4, "-o", fig, "--json")
    assert rc == 0 and fig.read_bytes()[:5] == b"%PDF-"
    import json
    res = json.loads(out)
    curve = res["curve"]["curve"]
    assert [r["n_videos"] for r in curve] == [1, 2, 3]
    train = set(model_path[1].train_videos_)
    for r in curve:
        assert len(r["subsets"]) == 4 and all(len(s) == r["n_videos"] for s in r["subsets"])
        assert all(set(s) <= train for s in r["subsets"])
        for k in ("sparse", "dense"):
            agree = r[k]["agree"]
            assert len(agree) == 4 and all(0 <= a + t <= 2 for a, t in
                                           zip(agree, r[k]["model_ties"]))
            assert r[k]["min"] <= r[k]["median"] <= r[k]["max"]
            assert r[k]["median"] == pytest.approx(float(np.median(agree)))
    assert len({tuple(s) for s in curve[0]["subsets"]}) > 1      # random, not the first n


def test_a_tie_is_reported_as_a_tie_with_its_strength(tmp_path, table, model_path):
    """Consecutive transitions of training videos whose gains sit on the hinge margin
    differ by solver noise only: the model calls them ties, never a choice. (The issue's
    model: pursuit, no smoothness; its gains 1.0000002 and 0.9999999 were called a choice.)"""
    m = UtilityModel(pursuit=True, smoothness=0.0).fit(table, model_path[1].train_videos_)
    u = m.utility(table)
    steps = [(r[i], r[i + 1]) for v in m.train_videos_ for r in [table.rows_of(v)]
             for i in range(len(r) - 1)]
    gains = np.array([u[b] - u[a] for a, b in steps])
    pinned = [s for s, g in zip(steps, gains) if abs(g - 1.0) < 1e-6]
    assert len(pinned) >= 2
    ref = lambda r: f"{table.videos[r]}:{table.frames[r]}"  # noqa: E731
    (a0, a1), (b0, b1) = pinned[:2]
    rows = [["pinned", f"{ref(a0)}>{ref(a1)}", f"{ref(b0)}>{ref(b1)}", 6, 4],
            ["same", "31:0", "31:0", 7, 3],
            ["clear", "31:27", "31:0", 9, 1]]
    res = prefs.compare(m, table, prefs.read_decisions(write_csv(tmp_path / "t.csv", rows),
                                                       table))
    by = {r["decision"]: r for r in res["decisions"]}
    for name in ("pinned", "same"):
        assert by[name]["model_choice"] == "tie" and by[name]["agree"] is None
        assert abs(by[name]["score_a"] - by[name]["score_b"]) <= by[name]["tie_tolerance"]
        assert abs(by[name]["model_strength"]) < 1e-2
    assert by["clear"]["model_choice"] == "a" and by["clear"]["agree"] is True
    assert abs(by["clear"]["score_a"] - by["clear"]["score_b"]) > 100 * by["clear"]["tie_tolerance"]
    assert (res["n_agree"], res["n_disagree"], res["n_model_ties"]) == (1, 0, 2)


def test_decisions_from_held_out_videos(tmp_path, table, split):
    test = split[1][:4]
    states = prefs.decisions_from_videos(table, test, "states")
    trans = prefs.decisions_from_videos(table, test, "transitions")
    assert states and trans
    for d in states + trans:
        va = {table.videos[r] for r in d.a.rows}
        vb = {table.videos[r] for r in d.b.rows}
        assert va.isdisjoint(vb) and va | vb <= set(test) and (d.votes_a, d.votes_b) == (1, 0)
    path = prefs.write_decisions(tmp_path / "derived.csv", states[:5] + trans[:5])
    back = prefs.read_decisions(path, table)
    assert [(d.a.rows, d.b.rows) for d in back] == [(d.a.rows, d.b.rows)
                                                    for d in states[:5] + trans[:5]]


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


def test_comparison_suite_agrees_with_the_held_out_measures(table, split, model_path):
    from deductive_fold.utility import evaluate as ev

    m = UtilityModel(pursuit=True, smoothness=0.0).fit(table, split[0][:5])
    suite = ev.ComparisonSuite(table, split[1])
    s = suite.score(m)
    assert s["first_last"]["violations"] == len(ev.first_last_violations(m, table, split[1]))
    # agreement beyond the tolerance, plus ties, covers what the plain accuracy counts
    acc = ev.dense_pairwise_accuracy(m, table, split[1])
    assert s["dense"]["agree"] <= acc <= s["dense"]["agree"] + s["dense"]["ties"]
    assert s["cross_states"]["n"] == len(prefs.decisions_from_videos(table, split[1], "states",
                                                                    0.5))
    for k in ("dense", "cross_states", "cross_gains"):
        assert 0.9 < s[k]["agree"] <= 1 and s[k]["min_margin_ratio"] > 1
