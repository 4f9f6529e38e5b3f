"""Every case of the fuzz pass of issue 13, each a test: crashes, hangs, partial writes,
silent accepts and output paths. ``benchmarks/fuzz_cli.py`` runs the same cases (and
generated ones) through the CLI in subprocesses and prints the table of outcomes."""

import json
import os
import re
import stat
import subprocess

import pytest

from deductive_fold.datasets import bundled_path
from deductive_fold.errors import SchemaError

BUNDLED = bundled_path("fluents.dat")


def one_line_error(rc, err, *words, usage=False):
    """Exit 2 and one line naming what is wrong (a usage error: and a hint)."""
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == (2 if usage else 1), err
    if usage:
        assert lines[1].startswith("hint: deductive-fold") and lines[1].endswith("--help")
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert "Traceback" not in err


@pytest.fixture(scope="module")
def files(models, tmp_path_factory):
    """A utility model, an operator model and a plan, saved."""
    from deductive_fold.datasets import load_table
    from deductive_fold.planner import make_plan

    d = tmp_path_factory.mktemp("hostile")
    utility, operators = models
    utility.save(d / "u.json")
    operators.save(d / "ops.json")
    plan = make_plan(utility, operators, load_table().state("31:0"), "31:0",
                     validate_plan=False)
    plan.save(d / "plan.json")
    return d


def edited(src, dst, edit):
    doc = json.loads(src.read_text())
    edit(doc)
    dst.write_text(json.dumps(doc))
    return dst


# -- crashes -----------------------------------------------------------------------------
def test_table_of_1e300_is_refused_with_its_line(run_cli, tmp_path):
    text = re.sub(r"(\d+):[-0-9.e]+", r"\1:1e300", BUNDLED.read_text().split("\n", 20)[-1])
    (tmp_path / "t.dat").write_text(text)
    rc, _, err = run_cli("learn", "--data", tmp_path / "t.dat", "-o", tmp_path / "n.json")
    one_line_error(rc, err, "t.dat:1:", "beyond the largest fluent magnitude 1e+09")
    assert not (tmp_path / "n.json").exists()


@pytest.mark.parametrize("reader", ["utility", "operators", "plan"])
def test_deeply_nested_json_is_a_schema_error(tmp_path, reader):
    from deductive_fold.operators import load_operators
    from deductive_fold.planner import load_plan
    from deductive_fold.utility import load_utility

    load = {"utility": load_utility, "operators": load_operators, "plan": load_plan}[reader]
    p = tmp_path / "deep.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(SchemaError, match="nested more than 64 levels"):
        load(p)
    p.write_text('{"schema": ' + "[" * 70 + "]" * 70 + "}")
    with pytest.raises(SchemaError, match="nested more than 64 levels"):
        load(p)


@pytest.mark.parametrize("edit, where", [
    (lambda d: d["normalisation"].update(hi=10 ** 40), "normalisation.hi: expected a list"),
    (lambda d: d.update(training=10 ** 40), "training: expected an object"),
    (lambda d: d["lambdas"][0].update(values=-0.0), "lambdas[0].values: expected a list"),
    (lambda d: d["normalisation"]["hi"].__setitem__(0, 10 ** 40), "normalisation.hi[0]"),
    (lambda d: d["training"].update(videos="1-30"), "training.videos: expected a list"),
    (lambda d: d["lambdas"][1]["knots"].__setitem__(1, True), "lambdas[1].knots[1]"),
])
def test_utility_model_with_wrong_types(files, tmp_path, run_cli, edit, where):
    bad = edited(files / "u.json", tmp_path / "u.json", edit)
    rc, _, err = run_cli("utility", bad, "31:0")
    one_line_error(rc, err, str(bad), where)


def test_operator_units_nan_at_plan(files, tmp_path, run_cli):
    bad = tmp_path / "ops.json"
    bad.write_text((files / "ops.json").read_text().replace('"units": [\n    "m"',
                                                            '"units": [\n    NaN', 1))
    assert "NaN" in bad.read_text()
    rc, _, err = run_cli("plan", "--from", "31:0", "--utility", files / "u.json",
                         "--operators", bad, "-o", tmp_path / "p.json")
    one_line_error(rc, err, str(bad), "non-finite number NaN")
    edited(files / "ops.json", bad, lambda d: d["units"].__setitem__(0, 5))
    rc, _, err = run_cli("plan", "--from", "31:0", "--utility", files / "u.json",
                         "--operators", bad, "-o", tmp_path / "p.json")
    one_line_error(rc, err, "units[0]: expected a string")
    assert not (tmp_path / "p.json").exists()


@pytest.mark.parametrize("edit, where", [
    (lambda d: d.update(sources=float("inf")), "non-finite number Infinity"),
    (lambda d: d.update(sources=3), "sources: expected an object"),
    (lambda d: d["models"]["utility"].update(training=3),
     "models.utility.training: expected an object"),
    (lambda d: d["goal"].update(box={"width": [0.3, 0.1]}), "goal.box.width: lower bound"),
    (lambda d: d.update(demonstrations={"videos": "all"}), "demonstrations.videos"),
])
def test_plan_with_wrong_types(files, tmp_path, run_cli, edit, where):
    bad = edited(files / "plan.json", tmp_path / "plan.json", edit)
    rc, _, err = run_cli("why", bad)
    one_line_error(rc, err, str(bad), where)


@pytest.mark.parametrize("argv", [
    ["learn", "-o", "{d}"],
    ["extract", str(bundled_path("kinect_cloth.pcd")), "-o", "{d}"],
    ["evaluate-preferences", "{u}", "{dec}", "--curve", "1", "-o", "{d}"],
    ["operators", "plot", "{ops}", "-o", "{d}"],
    ["plan", "--from", "31:0", "-o", "{d}"],
])
def test_output_naming_a_directory(files, tmp_path, run_cli, argv):
    (tmp_path / "dir").mkdir()
    (tmp_path / "dec.csv").write_text("decision,option_a,option_b,votes_a,votes_b\n"
                                      "q1,31:27,31:0,9,1\n")
    argv = [a.format(d=tmp_path / "dir", u=files / "u.json", ops=files / "ops.json",
                     dec=tmp_path / "dec.csv") for a in argv]
    rc, _, err = run_cli(*argv)
    one_line_error(rc, err, str(tmp_path / "dir"), "is a directory; give a file name",
                   usage=True)
    assert list((tmp_path / "dir").iterdir()) == []


def test_output_under_a_file(tmp_path, run_cli):
    (tmp_path / "f").write_text("a file\n")
    rc, _, err = run_cli("learn", "-o", tmp_path / "f" / "o.json")
    one_line_error(rc, err, "is a file, not a folder", usage=True)
    rc, _, err = run_cli("learn", "-o", tmp_path / "f" / "deeper" / "o.json")
    one_line_error(rc, err, "is a file, not a folder", usage=True)


@pytest.fixture
def unwritable(tmp_path):
    """A folder nobody may write in (as root: immutable, since root ignores modes)."""
    d = tmp_path / "ro"
    d.mkdir()
    os.chmod(d, 0o555)
    immutable = os.geteuid() == 0
    if immutable and subprocess.run(["chattr", "+i", str(d)], capture_output=True).returncode:
        pytest.skip("cannot make a folder unwritable for root here (no chattr +i)")
    yield d
    if immutable:
        subprocess.run(["chattr", "-i", str(d)], check=True)
    os.chmod(d, 0o755)


def test_output_in_an_unwritable_folder(unwritable, run_cli, tmp_path):
    from deductive_fold.artifacts import atomic_write_text
    from deductive_fold.errors import DataError

    rc, _, err = run_cli("learn", "-o", unwritable / "o.json")
    one_line_error(rc, err, f"cannot write in folder {unwritable}: permission denied",
                   usage=True)
    rc, _, err = run_cli("simulate", "--garment", "towel", "--folds", "fold_half_h_from_top",
                         "--out-dir", unwritable / "rec")
    one_line_error(rc, err, "permission denied", usage=True)
    with pytest.raises(DataError, match="permission denied"):
        atomic_write_text(unwritable / "sub" / "x.txt", "x")
    assert list(unwritable.iterdir()) == []


@pytest.mark.parametrize("argv, words", [
    (["learn", "--pursuit-tol", "nan"], "argument --pursuit-tol: value must be a finite number"),
    (["learn", "--seed", "-1"], "argument --seed: -1 is not a seed"),
    (["learn", "--seed", "18446744073709551616"], "is not a seed (an integer 0 to 4294967295)"),
    (["simulate", "--garment", "towel", "--folds", "fold_half_h_from_top", "--seed", "-1",
      "--out-dir", "{tmp}/r"], "argument --seed: -1 is not a seed"),
    (["extract", str(bundled_path("kinect_cloth.pcd")), "-o", "{tmp}/t.dat", "--seed", "-1"],
     "argument --seed"),
    (["plot", "m.json", "--seed", "abc"], "argument --seed: 'abc' is not an integer"),
])
def test_bad_option_values_are_usage_errors(run_cli, tmp_path, argv, words):
    argv = [a.format(tmp=tmp_path) for a in argv]
    rc, _, err = run_cli(*argv, *(["-o", tmp_path / "n.json"] if argv[0] == "learn" else []))
    one_line_error(rc, err, words, usage=True)
    assert not (tmp_path / "n.json").exists() and not (tmp_path / "r").exists()


@pytest.mark.parametrize("videos, words", [
    ("5-1", "range '5-1' runs backwards"),
    ("1-9999999999", "are not in the table"),
    ("1-99999999999999", "is not a number or range A-B"),
    ("1,1,2", "names video(s) [1] twice"),
    ("1-45", "no videos left to test on"),
    (",", "names no video"),
])
def test_train_video_lists(run_cli, tmp_path, videos, words):
    rc, _, err = run_cli("learn", "--train-videos", videos, "-o", tmp_path / "n.json")
    one_line_error(rc, err, words)
    assert not (tmp_path / "n.json").exists()


def test_train_and_test_videos_must_not_overlap(run_cli, tmp_path):
    rc, _, err = run_cli("learn", "--train-videos", "1-30", "--test-videos", "25-45", "-o",
                         tmp_path / "n.json")
    one_line_error(rc, err, "video(s) [25, 26, 27, 28, 29] ... are both training and test")


# -- hangs: limits -----------------------------------------------------------------------
def test_table_larger_than_the_limit(run_cli, tmp_path):
    from deductive_fold.table import MAX_TABLE_BYTES

    line = b"0 qid:1 " + b" ".join(b"%d:0.5" % k for k in range(1, 13)) + b"\n"
    with open(tmp_path / "big.dat", "wb") as fh:
        fh.write(line * (MAX_TABLE_BYTES // len(line) + 1))
    rc, _, err = run_cli("learn", "--data", tmp_path / "big.dat", "-o", tmp_path / "n.json")
    one_line_error(rc, err, "big.dat: fluent table file is larger than the limit of 32 MiB")


def test_too_many_ranking_pairs(run_cli, tmp_path):
    from deductive_fold.utility.pairs import MAX_RANKING_PAIRS

    n = 760           # one video of n key frames: n (n - 1) / 2 dense pairs
    assert n * (n - 1) // 2 > MAX_RANKING_PAIRS
    rows = [f"{f} qid:{1 + (f >= n)} 1:{f / n:.4f} 2:{(f % 7) / 7:.4f}" for f in range(n + 3)]
    (tmp_path / "long.dat").write_text("\n".join(rows) + "\n")
    rc, _, err = run_cli("learn", "--data", tmp_path / "long.dat", "--train-videos", "1",
                         "-o", tmp_path / "n.json")
    one_line_error(rc, err, "288420 dense ranking pairs exceed the limit of 250000")
    rc, _, err = run_cli("learn", "--data", tmp_path / "long.dat", "--train-videos", "1",
                         "--ranking", "sparse", "-o", tmp_path / "n.json")
    assert rc == 0, err


def test_too_many_transitions_for_the_operators(tmp_path):
    import numpy as np

    from deductive_fold.errors import DataError
    from deductive_fold.operators import OperatorLearner
    from deductive_fold.operators.learner import MAX_TRANSITIONS
    from deductive_fold.table import FluentTable

    n = MAX_TRANSITIONS + 2
    rng = np.random.default_rng(0)
    t = FluentTable(rng.random((n, 3)), np.ones(n, int), np.arange(n), ["a", "b", "c"])
    with pytest.raises(DataError, match=f"{n - 1} transitions exceed the limit of 10000"):
        OperatorLearner().fit(t)


@pytest.mark.parametrize("argv, words", [
    (["learn", "--knots", "1000000"], "argument --knots: value must be an integer in [2, 100]"),
    (["learn", "-C", "1e308"], "argument -C: value must be a finite number in (0, 10000]"),
    (["simulate", "--garment", "towel", "--folds", "fold_half_h_from_top", "--still-frames",
      "100000", "--out-dir", "{tmp}/r"], "--still-frames: value must be an integer in [1, 2000]"),
    (["operators", "learn", "--k-max", "100000"], "--k-max: value must be an integer in"),
    (["plan", "--max-depth", "1000000"], "--max-depth: value must be an integer in [1, 100]"),
    (["plan", "--max-depth", "0"], "--max-depth: value must be an integer in [1, 100], got 0"),
    (["execute", "--garment", "towel", "--max-steps", "0"],
     "--max-steps: value must be an integer in [1, 100], got 0"),
    (["plan", "--beam-width", "0"], "--beam-width: value must be an integer >= 1, got 0"),
])
def test_limits_are_usage_errors(run_cli, tmp_path, argv, words):
    argv = [a.format(tmp=tmp_path) for a in argv]
    rc, _, err = run_cli(*argv, *(["-o", tmp_path / "n.json"] if "-o" not in argv else []))
    one_line_error(rc, err, words, usage=True)


def test_frames_limit_holds_in_the_library(tmp_path):
    from deductive_fold.errors import DataError
    from deductive_fold.world.demos import demonstrate

    demo = demonstrate("towel", ["fold_half_h_from_top"])
    with pytest.raises(DataError, match="3000 frames exceed the limit of 2000"):
        demo.frames(1000, 1000)
    assert not list(tmp_path.iterdir())


# -- partial writes ----------------------------------------------------------------------
@pytest.mark.parametrize("k", ["1", "-1", "1000"])
def test_bad_kfold_keeps_the_existing_model(run_cli, tmp_path, k):
    out = tmp_path / "existing.json"
    out.write_text("keep me\n")
    rc, _, err = run_cli("learn", "--kfold", k, "-o", out)
    assert rc == 2 and "k" in err
    assert out.read_text() == "keep me\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["existing.json"]


# -- accepted silently -------------------------------------------------------------------
@pytest.mark.parametrize("value", ["NaN", "1e999", "-Infinity"])
def test_utility_normalisation_not_finite(files, tmp_path, run_cli, value):
    text = (files / "u.json").read_text()
    bad = tmp_path / "u.json"
    bad.write_text(re.sub(r'("hi": \[\s*)([-0-9.e]+)', rf"\g<1>{value}", text, count=1))
    rc, out, err = run_cli("utility", bad, "31:0")
    one_line_error(rc, err, str(bad), f"non-finite number {value}")
    assert out == ""


@pytest.mark.parametrize("kind, words", [
    ("half", "header declares 9034 points, the file holds 4517 (cut short?)"),
    ("claims10x", "header declares 90340 points, the file holds 9034"),
    ("abc", ":3023: value 'abc' is not a number"),
])
def test_damaged_clouds_are_refused(run_cli, tmp_path, kind, words):
    lines = bundled_path("kinect_cloth.pcd").read_text().splitlines()
    head, body = lines[:11], lines[11:]
    if kind == "half":
        body = body[: len(body) // 2]
    elif kind == "claims10x":
        head = [re.sub(r"^(POINTS|WIDTH) (\d+)", lambda m: f"{m[1]} {10 * int(m[2])}", h)
                for h in head]
    else:
        body[len(body) // 3] = "abc 0.1 abc 0"
    (tmp_path / "bad.pcd").write_text("\n".join(head + body) + "\n")
    rc, out, err = run_cli("extract", tmp_path / "bad.pcd", "-o", tmp_path / "t.dat")
    one_line_error(rc, err, str(tmp_path / "bad.pcd"), words)
    assert not (tmp_path / "t.dat").exists()


@pytest.mark.parametrize("argv, words", [
    (["--max-fluents", "0"], "argument --max-fluents: value must be an integer >= 1"),
    (["--pursuit-tol", "-1"], "argument --pursuit-tol: value must be a finite number in [0, 1)"),
    (["--pursuit-tol", "1"], "in [0, 1), got 1"),
])
def test_learn_option_ranges(run_cli, tmp_path, argv, words):
    rc, _, err = run_cli("learn", *argv, "-o", tmp_path / "n.json")
    one_line_error(rc, err, words, usage=True)


@pytest.mark.parametrize("edit, words", [
    (lambda d: d.update(kind="quadratic"), "kind: a string 'quadratic' differs"),
    (lambda d: (d.update(kind="quadratic"), d["hyperparameters"].update(kind="quadratic")),
     "kind must be one of ('piecewise', 'linear')"),
    (lambda d: d["fluent_names"].reverse(), "lambdas: are for the fluents ['thickness'"),
    (lambda d: d["lambdas"][0].update(extrapolate=True), "lambdas: a piecewise model's"),
    (lambda d: d.update(selected_fluents=["wingspan"]), "unknown name 'wingspan'"),
    (lambda d: d["hyperparameters"].update(C=-1), "C must be a finite number in (0, 10000]"),
    (lambda d: d["hyperparameters"].update(colour="red"), "hyperparameters: unknown colour"),
    (lambda d: d["lambdas"][0]["knots"].__setitem__(-1, 2.0), "has bad knots"),
])
def test_utility_model_semantics(files, tmp_path, run_cli, edit, words):
    bad = edited(files / "u.json", tmp_path / "u.json", edit)
    rc, _, err = run_cli("utility", bad, "31:0")
    one_line_error(rc, err, str(bad), words)


# -- other: output targets, modes, usage errors ------------------------------------------
@pytest.mark.parametrize("kind", ["symlink", "fifo", "device"])
def test_output_onto_a_special_file_is_refused(run_cli, tmp_path, kind):
    target = tmp_path / "target.json"
    target.write_text("keep me\n")
    out = tmp_path / "out.json"
    if kind == "symlink":
        out.symlink_to(target)
        says = "is a symbolic link; refusing to replace it"
    elif kind == "fifo":
        os.mkfifo(out)
        says = "is not a regular file (a device, FIFO or socket)"
    else:
        if os.geteuid() != 0:
            pytest.skip("making a device node needs root")
        os.mknod(out, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        says = "is not a regular file (a device, FIFO or socket)"
    before = os.lstat(out)
    rc, _, err = run_cli("learn", "-o", out)
    one_line_error(rc, err, str(out), says, usage=True)
    after = os.lstat(out)
    assert (after.st_mode, after.st_ino) == (before.st_mode, before.st_ino)
    assert target.read_text() == "keep me\n"


def test_library_writers_refuse_special_files_too(tmp_path):
    from deductive_fold.artifacts import atomic_write_text
    from deductive_fold.errors import DataError

    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "link").symlink_to(tmp_path / "elsewhere")
    for name in ("fifo", "link"):
        with pytest.raises(DataError, match="refusing to replace it"):
            atomic_write_text(tmp_path / name, "x")
    assert stat.S_ISFIFO(os.lstat(tmp_path / "fifo").st_mode)
    assert not (tmp_path / "elsewhere").exists()


def test_written_files_respect_the_umask(tmp_path, models):
    from deductive_fold.artifacts import atomic_write_text
    from deductive_fold.world.camera import NoiseModel, VirtualCamera, write_recording
    from deductive_fold.world.demos import demonstrate

    old = os.umask(0o027)
    try:
        p = models[0].save(tmp_path / "u.json")
        assert stat.S_IMODE(p.stat().st_mode) == 0o640
        os.chmod(p, 0o604)                       # a replaced file keeps its own mode
        models[0].save(p)
        assert stat.S_IMODE(p.stat().st_mode) == 0o604
        rec = write_recording(tmp_path / "rec", demonstrate("towel", []).frames(1, 0),
                              VirtualCamera(noise=NoiseModel.none()))
        assert stat.S_IMODE(rec.stat().st_mode) == 0o750
        assert {stat.S_IMODE(f.stat().st_mode) for f in rec.iterdir()} == {0o640}
        atomic_write_text(tmp_path / "new" / "deep" / "x.txt", "x")
        assert stat.S_IMODE((tmp_path / "new" / "deep" / "x.txt").stat().st_mode) == 0o640
    finally:
        os.umask(old)


@pytest.mark.parametrize("argv, words", [
    (["learn", "--no-such-option"], "unrecognized arguments: --no-such-option"),
    (["learn", "--kind", "cubic"], "argument --kind: invalid choice: 'cubic'"),
    (["learn", "--knots", "six"], "argument --knots: 'six' is not an integer"),
    (["frobnicate"], "argument COMMAND: invalid choice: 'frobnicate'"),
    (["operators"], "the following arguments are required: VERB"),
])
def test_usage_errors_are_one_line_and_a_hint(run_cli, argv, words):
    rc, out, err = run_cli(*argv)
    one_line_error(rc, err, words, usage=True)
    assert "usage:" not in err and out == ""
