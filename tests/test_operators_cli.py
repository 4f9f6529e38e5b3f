import json

import pytest

from deductive_fold.operators import load_operators


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    from deductive_fold.cli.main import main
    path = tmp_path_factory.mktemp("ops") / "operators.json"
    assert main(["operators", "learn", "-o", str(path), "--json"]) == 0
    return path


def test_learn_reports_selection_and_test_scores(tmp_path, run_cli):
    out = tmp_path / "k4.json"
    rc, stdout, _ = run_cli("operators", "learn", "-k", 4, "--epsilon", 0.1, "-o", out, "--json")
    assert rc == 0
    res = json.loads(stdout)
    m = load_operators(out)
    assert len(m) == 4 and res["selection"]["mode"] == "fixed" and m.epsilon == 0.1
    assert res["test"]["n_test_videos"] == 15
    assert {"ari", "nmi", "ari_merged", "nmi_merged"} <= set(res["test"]["agreement_test"])
    rc, text, _ = run_cli("operators", "learn", "-o", tmp_path / "auto.json")
    assert rc == 0
    assert "chosen by silhouette" in text and "mirror-merged" in text
    assert "precondition recall" in text and "effect error" in text


def test_learn_without_labels_names_by_changes(tmp_path, run_cli):
    rc, stdout, _ = run_cli("operators", "learn", "--no-labels", "-o", tmp_path / "m.json",
                            "--json")
    res = json.loads(stdout)
    assert rc == 0 and res["test"].get("agreement_test") is None
    assert all(("_down" in n or "_up" in n) for n in res["operators"])


def test_show_with_a_state(model_file, run_cli, table):
    rc, stdout, _ = run_cli("operators", "show", model_file, "--from", "31:0", "--json")
    assert rc == 0
    res = json.loads(stdout)
    m = load_operators(model_file)
    x = table.state("31:0")
    flat = dict(zip(table.fluent_names, x))      # 31:0 is the flat garment of video 31
    for op, r in zip(m, res["state"]["operators"]):
        assert r["precondition_cost"] == pytest.approx(float(op.precondition_cost(x, flat)))
        assert r["in_region"] == bool(op.in_region(x, flat=flat))
        assert r["next_state"]["width"] == pytest.approx(float(op.apply(x, flat)[1]))
    rc, text, _ = run_cli("operators", "show", model_file, "--fluents",
                          *(repr(float(v)) for v in x))
    assert rc == 0 and "P(X = pg | u)" in text


def test_evaluate_and_plot(model_file, run_cli, tmp_path):
    rc, stdout, _ = run_cli("operators", "evaluate", model_file, "--json")
    res = json.loads(stdout)
    assert rc == 0 and res["n_test_videos"] == 15 and res["precondition_recall"] >= 0.9
    png = tmp_path / "fig" / "operators.png"
    rc, stdout, _ = run_cli("operators", "plot", model_file, "-o", png, "--json")
    assert rc == 0 and json.loads(stdout)["figure"] == str(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image as mpimg
    h, w = mpimg.imread(png).shape[:2]
    assert 1.6 < w / h < 1.9                      # a 16:9 slide, whatever k is
    for fmt, magic in (("pdf", b"%PDF-"), ("svg", b"<?xml")):
        rc, stdout, _ = run_cli("operators", "plot", model_file, "-o", tmp_path / f"o.{fmt}",
                                "--json")
        assert rc == 0 and (tmp_path / f"o.{fmt}").read_bytes().startswith(magic)


@pytest.mark.parametrize("argv, words", [
    (["learn", "--data", "{tmp}/missing.dat", "-o", "{tmp}/m.json"], "file not found"),
    (["learn", "--actions", "{tmp}/missing.txt", "-o", "{tmp}/m.json"], "file not found"),
    (["show", "{tmp}/missing.json"], "file not found"),
    (["show", "{model}", "--from", "99:0"], "no state 99:0"),
    (["show", "{model}", "--from", "x"], "not a state reference"),
    (["show", "{model}", "--fluents", "1", "2"], "2 values given"),
    (["evaluate", "{model}", "--test-videos", "99"], "not in the table"),
    (["plot", "{tmp}/missing.json", "-o", "{tmp}/f.png"], "file not found"),
])
def test_bad_input_is_one_line_exit_2_nothing_written(argv, words, run_cli, tmp_path,
                                                      model_file):
    argv = [a.format(tmp=tmp_path, model=model_file) for a in argv]
    before = set(tmp_path.iterdir())
    rc, stdout, err = run_cli("operators", *argv)
    assert rc == 2 and words in err
    assert len(err.strip().splitlines()) == 1 and err.startswith("deductive-fold operators:")
    assert set(tmp_path.iterdir()) == before
