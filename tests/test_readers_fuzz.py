"""Property tests of every reader against hostile input (issue 13).

For each reader (table, decisions, utility model, operator model, plan, garment outline,
cloud, recording, numeric options) hypothesis mutates a valid input: a value replaced by
another JSON value (NaN, huge, nested, of another type), a key deleted, the text cut
short or spliced with garbage, a header line changed. The property: the input either
reads as a valid object (checked by using it) or raises the project's error type with a
one-line message naming the file. Any other exception fails the test. Examples are few
(``EXAMPLES``) and unbounded in time, so the suite stays fast; set
``DEDUCTIVE_FOLD_FUZZ=N`` to draw N random ones instead.
"""

import argparse
import contextlib
import io
import json
import math
import os
import shutil

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from deductive_fold.errors import DeductiveFoldError  # noqa: E402

# The suite draws the same examples on every run (derandomize), so CI cannot fail by luck;
# DEDUCTIVE_FOLD_FUZZ=N draws N fresh random examples per reader to look for new failures.
EXAMPLES = int(os.environ.get("DEDUCTIVE_FOLD_FUZZ", "60"))
fuzz = settings(max_examples=EXAMPLES, deadline=None, database=None,
                derandomize="DEDUCTIVE_FOLD_FUZZ" not in os.environ,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

NASTY_TEXT = ["nan", "NaN", "inf", "-inf", "1e999", "-1e999", "1e300", "-0.0", "0", "-1",
              "18446744073709551616", "1" * 5000, "abc", "", " ", "\x00", "\ufffd", "[", "{",
              "}", "\"", ",", "1_0", "0x10", "\u0661\u0662", "1e-320"]
leaves = (st.none() | st.booleans() | st.integers(-2 ** 70, 2 ** 70)
          | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=6)
          | st.sampled_from([10 ** 40, -0.0, 1e300, "x" * 200]))
json_values = st.recursive(leaves, lambda c: st.lists(c, max_size=3)
                           | st.dictionaries(st.text(max_size=5), c, max_size=3), max_leaves=6)


def one_line_naming(exc, path):
    msg = str(exc)
    assert "\n" not in msg, msg
    assert str(path) in msg, msg


def read_or_refuse(read, path, content):
    """Write ``content`` to ``path`` and read it: the object, or None when the reader
    refused it as it must (the project's error, one line naming the file)."""
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8", errors="surrogatepass")
    try:
        return read(path)
    except DeductiveFoldError as exc:
        one_line_naming(exc, path)
        return None


def paths_of(doc, prefix=(), limit=4):
    """Every JSON path of ``doc`` (lists: their first ``limit`` items)."""
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from paths_of(v, prefix + (k,), limit)
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:limit]):
            yield from paths_of(v, prefix + (i,), limit)


@st.composite
def mutated_json(draw, doc):
    """The text of ``doc`` with one hostile change."""
    kind = draw(st.sampled_from(["replace", "replace", "replace", "delete", "cut", "splice",
                                 "nest"]))
    if kind in ("cut", "splice", "nest"):
        text = json.dumps(doc, indent=1)
        i = draw(st.integers(0, len(text)))
        if kind == "cut":
            return text[:i]
        if kind == "nest":
            return "[" * draw(st.integers(60, 3000)) + "1" + "]" * draw(st.integers(0, 3000))
        return text[:i] + draw(st.sampled_from(NASTY_TEXT) | st.text(max_size=8)) + text[i:]
    doc = json.loads(json.dumps(doc))
    paths = [p for p in paths_of(doc) if p]
    path = draw(st.sampled_from(paths))
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    if kind == "delete":
        del parent[path[-1]]
    else:
        parent[path[-1]] = draw(json_values)
    return json.dumps(doc, allow_nan=True)


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("readers_fuzz")


# -- table -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def table_lines(table, work):
    from deductive_fold.table import FluentTable

    small = table.subset(table.video_ids()[:3])
    return FluentTable(small.values, small.videos, small.frames, small.fluent_names,
                       small.units).to_svmrank().splitlines()


@st.composite
def mutated_table(draw, lines):
    lines = list(lines)
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(lines) - 1))
        tok = lines[i].split()
        j = draw(st.integers(0, max(0, len(tok) - 1)))
        bad = draw(st.sampled_from(NASTY_TEXT) | st.text(max_size=6))
        op = draw(st.sampled_from(["value", "token", "drop", "dup", "swap", "cut"]))
        if op == "value" and tok:
            k, sep, _ = tok[j].partition(":")
            tok[j] = f"{k}:{bad}" if sep else bad
        elif op == "token" and tok:
            tok[j] = bad
        elif op == "drop" and tok:
            del tok[j]
        elif op == "dup":
            lines.insert(i, lines[i])
            continue
        elif op == "swap":
            k = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[k] = lines[k], lines[i]
            continue
        elif op == "cut":
            lines[i] = lines[i][: draw(st.integers(0, len(lines[i])))]
            continue
        lines[i] = " ".join(tok)
    return "\n".join(lines) + "\n"


def test_table_reader(table_lines, work):
    from deductive_fold.table import MAX_FLUENT_MAGNITUDE, FluentTable

    path = work / "t.dat"

    @fuzz
    @given(mutated_table(table_lines))
    def check(text):
        t = read_or_refuse(FluentTable.read, path, text)
        if t is None:
            return
        assert len(t) > 0 and np.all(np.abs(t.values) <= MAX_FLUENT_MAGNITUDE)
        assert t.video_ids() and len(set(zip(t.videos, t.frames))) == len(t)
    check()


# -- decisions ---------------------------------------------------------------------------
REFS = ["31:0", "31:27", "32:0>32:9", "32:9>32:14", "99:0", "31:-1", "31:0>", ">", "a:b",
        "31:0>31:1>31:2", "1e999"]


def test_decisions_reader(table, work):
    from deductive_fold.utility.preferences import read_decisions

    path = work / "d.csv"
    cell = st.sampled_from(REFS + NASTY_TEXT) | st.text(max_size=8) | st.integers().map(str)
    row = st.lists(cell, min_size=3, max_size=6).map(",".join)
    header = st.sampled_from(["decision,option_a,option_b,votes_a,votes_b", "decision,a,b",
                              "", "\ufeffdecision,option_a,option_b,votes_a,votes_b"])

    @fuzz
    @given(header, st.lists(row, max_size=4))
    def check(head, rows):
        decisions = read_or_refuse(lambda p: read_decisions(p, table), path,
                                   "\n".join([head] + rows) + "\n")
        if decisions is None:
            return
        for d in decisions:
            assert math.isfinite(d.votes_a + d.votes_b) and d.votes_a + d.votes_b > 0
            assert d.a.is_transition == d.b.is_transition
    check()


# -- JSON artifacts: utility and operator models, plan, outline, execution, grounded plan --
@pytest.fixture(scope="module")
def json_artifacts(models, table, work, coupled_fold_experience):
    """Per reader: (loader, a valid document, a use of what it read)."""
    from deductive_fold.execute import ExecuteSettings, execute, lay_out
    from deductive_fold.execute.record import load_execution
    from deductive_fold.narrator import how
    from deductive_fold.operators import OperatorLearner, load_operators
    from deductive_fold.operators.model import VERSION as OPERATORS_VERSION
    from deductive_fold.planner import load_plan, make_plan
    from deductive_fold.robot.artifact import read_grounded_plan, step_record, write_grounded_plan
    from deductive_fold.robot.execution import Executor
    from deductive_fold.robot.grounding import Grounder
    from deductive_fold.robot.scene import RobotScene
    from deductive_fold.utility import load_utility
    from deductive_fold.world.demos import demonstrate
    from deductive_fold.world.garments import OUTLINE_SCHEMA, load_outline, make_garment

    x = table.values[:5]
    plan = make_plan(*models, table.state("31:0"), "31:0", validate_plan=False)
    cloth, garment = lay_out("towel", seed=0)
    ex = execute(*models, cloth, garment=garment, settings=ExecuteSettings(validate=False))
    demo = demonstrate("towel", ["fold_half_h_from_top"], seed=0)
    with RobotScene() as scene:
        step = Grounder(scene, seed=0).ground(demo.states[0], demo.actions[0])
        done = Executor(scene).execute(step, demo.states[0])
        grounded = write_grounded_plan(work / "grounded_src.json",
                                       [step_record(0, step, demo.states[0], done)],
                                       scene.layout, {"seed": 0})

    def use_utility(model):
        assert np.all(np.isfinite(model.utility(x)))

    def use_operators(model):
        flat = dict(zip(model.fluent_names, x[0]))      # the garment of the first key frame
        model.applicable(x[0], flat=flat)
        assert model.precondition_costs(x[0], flat=flat).shape == (len(model),)
        assert model.assign(x[0], x[0]).shape == (1,)

    def use_plan(plan):
        assert np.all(np.isfinite(plan.state(len(plan) + 1)))
        try:
            how(plan)                  # the narrator reads what the reader let through
        except DeductiveFoldError:
            pass

    def use_outline(g):
        assert g.outline.is_valid and g.area > 0 and g.cloth_area > 0

    def use_execution(ex):
        predicted, one_step, actual = ex.gains()
        assert len(predicted) == len(one_step) == len(actual) == len(ex.done)

    def use_grounded(doc):
        json.dumps(doc, allow_nan=False)      # a plain document: nothing non-finite in it
        for s in doc["steps"]:
            for m in s["moves"]:
                assert all(len(w) == 7 * len(leg["arms"]) for leg in m["legs"]
                           for w in leg["trajectory"]["waypoints"])

    return {
        "utility": (load_utility, {"schema": "deductive-fold/utility-model", "version": 1,
                                   **models[0].to_dict()}, use_utility),
        "operators": (load_operators, {"schema": "deductive-fold/operator-model",
                                       "version": OPERATORS_VERSION, **models[1].to_dict()},
                      use_operators),
        # a model clustered on the extents' log ratios: its own features block
        "operators_ratios": (load_operators, {
            "schema": "deductive-fold/operator-model", "version": OPERATORS_VERSION,
            **OperatorLearner(cluster_on="extent_ratios").fit(
                table, table.video_ids()[:30]).model_.to_dict()}, use_operators),
        # a model refined on (synthetic) experience: paired laws, a kept sleeve response
        "operators_refined": (load_operators, {
            "schema": "deductive-fold/operator-model", "version": OPERATORS_VERSION,
            **_refined_paired(models[1]).to_dict()}, use_operators),
        # ... with a law in every fluent: an effect's coupling matrix
        "operators_coupled": (load_operators, {
            "schema": "deductive-fold/operator-model", "version": OPERATORS_VERSION,
            **_refined_coupled(models[1], coupled_fold_experience).to_dict()}, use_operators),
        "plan": (load_plan, {"schema": "deductive-fold/plan", "version": 1,
                             **plan.to_dict()}, use_plan),
        "outline": (load_outline, {"schema": OUTLINE_SCHEMA, "version": 1,
                                   **make_garment("t-shirt").to_dict()}, use_outline),
        "execution": (load_execution, {"schema": "deductive-fold/execution", "version": 1,
                                       **ex.to_dict()}, use_execution),
        "grounded": (read_grounded_plan, json.loads(grounded.read_text()), use_grounded),
    }


def _refined_paired(operators):
    """The operators refined with paired laws on fold_half_h folds whose width change reads
    the height (dW = -W + 0.5 H)."""
    from deductive_fold.operators.refine import Experience, refine_effects

    rng = np.random.default_rng(0)
    names = list(operators.fluent_names)
    n = 80
    w, h = names.index("width"), names.index("height")
    start = np.tile(operators.operator("fold_half_h").example, (n, 1))
    start[:, w], start[:, h] = rng.uniform(0.2, 0.7, n), rng.uniform(0.2, 0.7, n)
    delta = np.zeros_like(start)
    delta[:, w] = -start[:, w] + 0.5 * start[:, h] + rng.normal(0, 0.002, n)
    exp = Experience(names, ["fold_half_h"] * n, start, delta, np.ones_like(start),
                     [f"g{i % 8}" for i in range(n)])
    refined = refine_effects(operators, exp, partners=True)
    assert refined.operator("fold_half_h").effect_partner.any()
    assert refined.scales.sleeve_response_fixed
    return refined


def _refined_coupled(operators, coupled_fold_experience):
    """The operators refined with a law in every fluent on fold_half_h folds whose width
    change reads a third fluent (the ``coupled_fold_experience`` fixture)."""
    from deductive_fold.operators.refine import refine_effects

    refined = refine_effects(operators, coupled_fold_experience(operators)[0],
                             partners=True, dense=True)
    assert refined.operator("fold_half_h").effect_coupling.any()
    return refined


@pytest.mark.parametrize("reader", ["utility", "operators", "operators_ratios",
                                    "operators_refined", "operators_coupled", "plan",
                                    "outline", "execution", "grounded"])
def test_json_artifact_reader(json_artifacts, work, reader):
    load, doc, use = json_artifacts[reader]
    path = work / f"{reader}.json"

    @fuzz
    @given(mutated_json(doc))
    def check(text):
        obj = read_or_refuse(load, path, text)
        if obj is None:
            return
        use(obj)
        if hasattr(obj, "save"):
            obj.save(work / f"{reader}_again.json")     # what was read can be written back
    check()


# -- cloud -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def cloud_files(work):
    import open3d as o3d

    from deductive_fold.datasets import bundled_path

    lines = bundled_path("kinect_cloth.pcd").read_text().splitlines()
    head = [f"{k} 400" if k in ("WIDTH", "POINTS") else h
            for h in lines[:11] for k in [h.split()[0]]]
    ascii_pcd = ("\n".join(head + lines[11:411]) + "\n").encode()
    (work / "src.pcd").write_bytes(ascii_pcd)
    pc = o3d.io.read_point_cloud(str(work / "src.pcd"))
    o3d.io.write_point_cloud(str(work / "src_bin.pcd"), pc, write_ascii=False)
    o3d.io.write_point_cloud(str(work / "src.ply"), pc, write_ascii=True)
    o3d.io.write_point_cloud(str(work / "src_bin.ply"), pc, write_ascii=False)
    return {n: (work / n).read_bytes() for n in ("src.pcd", "src_bin.pcd", "src.ply",
                                                 "src_bin.ply")}


@st.composite
def mutated_cloud(draw, files):
    """(suffix, bytes, must_refuse): a cloud file with one hostile change, and whether
    it damages the points so that reading it as it is would be wrong."""
    name = draw(st.sampled_from(sorted(files)))
    data = files[name]
    op = draw(st.sampled_from(["cut", "header", "bytes", "token"]))
    refuse = False
    if op == "cut":
        i = draw(st.integers(0, len(data)))
        refuse = len(data) - i >= 40           # more than a point's line or record
        data = data[:i]
    elif op == "header":
        lines = data.split(b"\n")
        i = draw(st.integers(0, 11))
        new = draw(st.sampled_from([b"POINTS 4000", b"POINTS -5", b"POINTS 0", b"DATA x",
                                    b"FIELDS x", b"SIZE 8 8 8", b"element vertex 4000",
                                    b"format binary 1.0", b"", b"WIDTH 1e9",
                                    b"COUNT 2 1 1 1"]))
        refuse = new == (b"POINTS 4000" if name.endswith(".pcd") else b"element vertex 4000")
        lines[i] = new
        data = b"\n".join(lines)
    elif op == "bytes":
        i = draw(st.integers(0, len(data) - 1))
        junk = draw(st.binary(min_size=1, max_size=16))
        data = data[:i] + junk + data[i + len(junk):]
    elif "bin" not in name:
        text = data.decode("latin-1").split("\n")
        start = text.index("end_header") + 1 if name.endswith(".ply") else 11
        i = draw(st.integers(start, start + 399))
        line = draw(st.sampled_from(["abc 1 2 3", "1 2", "nan nan nan nan", "1e999 0 0 0",
                                     "", "1 2 3 4 5 6 7 8", "1 2 3 4 5 6"]))
        per_point = len(text[i].split())
        tokens = line.split()
        refuse = len(tokens) != per_point or "abc" in tokens
        text[i] = line
        data = "\n".join(text).encode("latin-1")
    return name[-4:], data, refuse


def test_cloud_reader(cloud_files, work):
    from deductive_fold.perception.io import read_cloud

    @fuzz
    @given(mutated_cloud(cloud_files))
    def check(case):
        suffix, data, must_refuse = case
        obs = read_or_refuse(read_cloud, work / f"bad{suffix}", data)
        if obs is None:
            return
        assert not must_refuse, "a damaged cloud was read as if whole"
        assert len(obs.points) > 0 and np.all(np.isfinite(obs.points))
    check()


# -- recording ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def recording(work):
    from deductive_fold.world.camera import NoiseModel, VirtualCamera, write_recording
    from deductive_fold.world.demos import demonstrate

    demo = demonstrate("towel", ["fold_half_h_from_top"])
    return write_recording(work / "rec_src", demo.frames(1, 0),
                           VirtualCamera(noise=NoiseModel.none()))


def test_recording_reader(recording, work):
    from deductive_fold.perception.extract import plan_inputs

    files = sorted(p.name for p in recording.iterdir())

    @fuzz
    @given(st.sampled_from(files), st.sampled_from(["delete", "cut", "junk", "json", "extra"]),
           st.data())
    def check(name, op, data):
        rec = work / "rec"
        shutil.rmtree(rec, ignore_errors=True)
        shutil.copytree(recording, rec)
        p = rec / name
        if op == "delete":
            p.unlink()
        elif op == "cut":
            b = p.read_bytes()
            p.write_bytes(b[: data.draw(st.integers(0, len(b)))])
        elif op == "junk":
            b = p.read_bytes()
            i = data.draw(st.integers(0, len(b) - 1))
            p.write_bytes(b[:i] + data.draw(st.binary(min_size=1, max_size=32)) + b[i + 32:])
        elif op == "json" and name == "intrinsics.json":
            p.write_text(data.draw(mutated_json(json.loads(p.read_text()))))
        else:
            extra = data.draw(st.sampled_from(["frame_1_depth.png", "frame_000002.pcd",
                                               "frame_000005_color.png", "frame_x_depth.png"]))
            (rec / extra).write_bytes(data.draw(st.binary(max_size=64)))
        try:
            videos = plan_inputs([rec])
            observations = [ref.read() for v in videos for ref in v.frames]
        except DeductiveFoldError as exc:
            msg = str(exc)
            assert "\n" not in msg and str(rec) in msg, msg
            return
        for obs in observations:
            assert obs.organised and np.isfinite(obs.depth).any()
    check()


# -- numeric options ---------------------------------------------------------------------
NUMERIC = [
    (["learn"], ["--knots", "-C", "--smoothness", "--pursuit-tol", "--max-fluents", "--seed",
                 "--kfold", "--n-train"]),
    (["operators", "learn"], ["-k", "--k-min", "--k-max", "--start-weight", "--agree-tol",
                              "--change-tol", "--epsilon", "--coverage", "--seed"]),
    (["plan"], ["--beam-width", "--max-depth", "--step-cost", "--max-cost", "--epsilon",
                "--tolerance", "--timeout", "--seed", "--min-extent"]),
    (["evaluate", "m.json"], ["--kfold", "--seed"]),
    (["evaluate-preferences", "m.json", "d.csv"], ["--curve", "--draws", "--seed", "--dpi"]),
    (["plot", "m.json"], ["--seed", "--dpi"]),
    (["extract", "c.pcd", "-o", "t.dat"], ["--height-threshold", "--plane-threshold",
                                           "--cluster-eps", "--settle-frames",
                                           "--change-threshold", "--mask-pca-components",
                                           "--first-video", "--seed", "--every"]),
    (["simulate", "--folds", "fold_sleeves", "--out-dir", "r"], ["--seed", "--camera-distance",
                                                          "--camera-tilt", "--still-frames",
                                                          "--motion-frames"]),
    (["domain", "--out-dir", "d"], ["--tolerance", "--timeout"]),
    (["demo"], ["--seed"]),
    (["execute", "--garment", "towel"], ["--seed", "--tolerance", "--max-steps", "--max-depth",
                                         "--max-cost", "--min-extent"]),
]
OPTIONS = [(verb, opt) for verb, opts in NUMERIC for opt in opts]
numeric_text = (st.sampled_from(NASTY_TEXT) | st.text(max_size=10)
                | st.integers(-2 ** 70, 2 ** 70).map(str)
                | st.floats(allow_nan=True, allow_infinity=True).map(repr))


def test_numeric_options(tmp_path, monkeypatch):
    from deductive_fold.cli.main import build_parser

    monkeypatch.chdir(tmp_path)
    parser = build_parser()

    @fuzz
    @given(st.sampled_from(OPTIONS), numeric_text)
    def check(verb_opt, text):
        verb, opt = verb_opt
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            try:
                args = parser.parse_args(verb + [f"{opt}={text}"])
            except SystemExit as exc:
                lines = err.getvalue().strip().splitlines()
                assert exc.code == 2 and len(lines) == 2, err.getvalue()
                assert f"argument {opt}" in lines[0] and lines[1].startswith("hint: "), lines
                return
        value = getattr(args, opt.lstrip("-").replace("-", "_") if opt != "-k" else
                        "n_operators")
        if opt == "--epsilon" and value == "auto":
            return
        assert isinstance(value, (int, float)) and not isinstance(value, bool)
        assert math.isfinite(value), value
        if "seed" in opt:
            assert 0 <= value < 2 ** 32
        if opt == "--min-extent":           # a floor in metres: never negative
            assert value >= 0
    check()


def test_option_types_reject_what_the_library_rejects():
    """The CLI's option types and the estimators refuse the same values."""
    from deductive_fold.cli.options import integer, number, seed
    from deductive_fold.errors import ModelError
    from deductive_fold.utility import UtilityModel
    from deductive_fold.utility.basis import MAX_KNOTS
    from deductive_fold.utility.solvers import MAX_C

    for text in ("-1", str(2 ** 32), "1.5", "x"):
        with pytest.raises(argparse.ArgumentTypeError):
            seed(text)
    with pytest.raises(argparse.ArgumentTypeError, match=r"in \[2, 100\], got 101"):
        integer(2, MAX_KNOTS)(str(MAX_KNOTS + 1))
    with pytest.raises(argparse.ArgumentTypeError, match=r"in \(0, 10000\], got nan"):
        number(0, MAX_C, lo_open=True)("nan")
    for kw in ({"seed": -1}, {"seed": 2 ** 64}, {"n_knots": MAX_KNOTS + 1},
               {"C": MAX_C * 10}, {"C": math.nan}, {"pursuit_tol": -1},
               {"pursuit_tol": math.nan}, {"max_fluents": 0}, {"kind": "quadratic"}):
        with pytest.raises(ModelError):
            UtilityModel(**kw)._check_params()
