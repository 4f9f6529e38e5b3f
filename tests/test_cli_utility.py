import json

import pytest

from deductive_fold.utility import load_utility


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    from deductive_fold.cli.main import main
    path = tmp_path_factory.mktemp("cli") / "u.json"
    assert main(["learn", "-o", str(path), "--json"]) == 0
    return path


def test_learn_json_reports_pursuit_and_heldout(tmp_path, run_cli):
    out = tmp_path / "m.json"
    rc, stdout, _ = run_cli("learn", "--ranking", "sparse", "--knots", 4, "-C", 2, "--no-pursuit",
                            "-o", out, "--json")
    assert rc == 0
    res = json.loads(stdout)
    m = load_utility(out)
    assert m.ranking == "sparse" and m.n_knots == 4 and m.C == 2.0 and not m.pursuit
    assert res["test"]["n_videos"] == 15
    assert res["selected_fluents"] == m.selected_


def test_learn_with_kfold(tmp_path, run_cli):
    rc, stdout, _ = run_cli("learn", "--kfold", 3, "--seed", 2, "-o", tmp_path / "m.json",
                            "--json")
    cv = json.loads(stdout)["cross_validation"]
    assert rc == 0 and cv["k"] == 3 and cv["seed"] == 2
    assert sorted(v for f in cv["folds"] for v in f["videos"]) == list(range(1, 46))


def test_utility_of_state_matches_model(model_file, run_cli, table):
    rc, out, _ = run_cli("utility", model_file, "31:0", "--json")
    res = json.loads(out)
    m = load_utility(model_file)
    assert rc == 0 and res["utility"] == pytest.approx(m.utility(table.state("31:0")))
    assert sum(res["contributions"].values()) == pytest.approx(res["utility"])
    rc, out, _ = run_cli("utility", model_file, "31:0>31:27", "--json")
    res = json.loads(out)
    assert res["gain"] == pytest.approx(m.utility(table.state("31:27"))
                                        - m.utility(table.state("31:0")))


def test_utility_of_fluent_vector(model_file, run_cli, table):
    x = table.state("40:0")
    rc, out, _ = run_cli("utility", model_file, "--fluents", *(str(float(v)) for v in x), "--json")
    assert rc == 0
    assert json.loads(out)["utility"] == pytest.approx(load_utility(model_file).utility(x))
    named = [f"{n}={float(v)!r}" for n, v in zip(table.fluent_names, x)]
    rc2, out2, _ = run_cli("utility", model_file, "--fluents", *named, "--json")
    assert json.loads(out2)["utility"] == json.loads(out)["utility"]


@pytest.mark.parametrize("args, words", [
    (["--fluents", "1", "2"], "2 values given"),
    (["--fluents", *(["nan"] * 12)], "non-finite"),
    (["--fluents", *(["0.1"] * 11), "abc"], "hu7='abc' is not a number"),
    (["99:0"], "no state 99:0"),
    (["not-a-state"], "not a state reference"),
    ([], "exactly one"),
])
def test_utility_bad_input(model_file, run_cli, args, words):
    rc, _, err = run_cli("utility", model_file, *args)
    assert rc == 2 and err.count("\n") == 1 and words in err


def test_evaluate_and_kfold(model_file, run_cli):
    rc, out, _ = run_cli("evaluate", model_file, "--kfold", 3, "--json")
    res = json.loads(out)
    assert rc == 0
    assert res["held_out"]["first_last_violations"] == 0
    assert res["held_out"]["dense_pairwise_accuracy"] >= 0.97
    assert len(res["cross_validation"]["folds"]) == 3


def test_missing_model_file(run_cli, tmp_path):
    rc, _, err = run_cli("evaluate", tmp_path / "none.json")
    assert rc == 2 and "none.json" in err and "not found" in err


def test_plot_writes_three_pngs(model_file, run_cli, tmp_path):
    rc, out, _ = run_cli("plot", model_file, "--out-dir", tmp_path, "--json")
    figs = json.loads(out)
    assert rc == 0
    for key in ("lambdas", "pursuit", "landscape"):
        data = open(figs[key], "rb").read()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


MAGIC = {"png": b"\x89PNG\r\n\x1a\n", "pdf": b"%PDF-", "svg": b"<?xml"}


@pytest.mark.parametrize("fmt", ["pdf", "svg"])
def test_plot_format_writes_that_format(model_file, run_cli, tmp_path, fmt):
    rc, out, _ = run_cli("plot", model_file, "--out-dir", tmp_path, "--format", fmt, "--json")
    assert rc == 0
    for path in json.loads(out).values():
        data = open(path, "rb").read()
        assert path.endswith("." + fmt) and data.startswith(MAGIC[fmt])
        if fmt == "svg":
            assert b"<svg" in data[:2000]


def test_plot_dpi_sets_the_raster_size(model_file, run_cli, tmp_path):
    import matplotlib.image as mpimg

    sizes = []
    for dpi in (60, 120):
        rc, out, _ = run_cli("plot", model_file, "--out-dir", tmp_path / str(dpi), "--dpi", dpi,
                             "--json")
        sizes.append(mpimg.imread(json.loads(out)["pursuit"]).shape[1])
    assert rc == 0 and sizes[1] == pytest.approx(2 * sizes[0], rel=0.05)


def test_lambda_figure_draws_only_the_fluents_used_and_lists_the_rest(table, split,
                                                                     monkeypatch, tmp_path):
    from deductive_fold.utility import UtilityModel, plots

    seen = {}
    monkeypatch.setattr(plots, "save_figure", lambda fig, path, fmt, dpi: seen.update(fig=fig))
    m = UtilityModel(pursuit=True).fit(table, split[0])
    assert 0 < len(m.selected_) < len(m.fluent_names_)
    plots.plot_lambdas(m, table, tmp_path / "l.png")
    axes = [ax for ax in seen["fig"].axes if ax.axison]
    assert [ax.get_title().split()[1] for ax in axes] == m.selected_     # "#1 height (...)"
    ys = {ax.get_ylim() for ax in axes}
    assert len(ys) == 1                                          # one shared utility axis
    caption = seen["fig"]._supxlabel.get_text()
    assert all(n in caption for n in m.fluent_names_ if n not in m.selected_)


def test_figure_suffix_and_format_must_agree(tmp_path):
    from deductive_fold.errors import DataError
    from deductive_fold.plotting import figure_path

    assert figure_path(tmp_path / "a.svg") == (tmp_path / "a.svg", "svg")
    assert figure_path(tmp_path / "a", "pdf") == (tmp_path / "a.pdf", "pdf")
    assert figure_path(tmp_path / "a") == (tmp_path / "a.png", "png")
    with pytest.raises(DataError, match="suffix .png but the format asked is pdf"):
        figure_path(tmp_path / "a.png", "pdf")
    with pytest.raises(DataError, match="not a supported format"):
        figure_path(tmp_path / "a.jpg")

