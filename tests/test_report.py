"""``deductive-fold report``: one self-contained HTML page about a plan, loaded in a real
headless browser (Debian's chromium, installed by tools/setup-system.sh) that must show it
without a console error, and a screenshot of it; the PDDL beside it validates."""

import re
import shutil
import subprocess

import pytest

from deductive_fold.planner.plan import make_plan
from deductive_fold.report import write_report

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--no-first-run", "--enable-logging=stderr", "--v=0",
                  "--hide-scrollbars"]


@pytest.fixture(scope="module")
def report(tmp_path_factory, models, table):
    utility, operators = models
    d = tmp_path_factory.mktemp("report")
    plan = make_plan(utility, operators, table.state("31:0"), "31:0",
                     demonstrations=(table, utility.train_videos_))
    plan.save(d / "plan.json")
    res = write_report(d / "plan.json", d / "report.html")
    return d, res, (d / "report.html").read_text(), plan


def test_the_page_is_self_contained_and_holds_every_section(report):
    d, res, page, plan = report
    assert len(plan) >= 3
    assert res["sections"] == ["summary", "pictures", "utility", "contributions", "why",
                               "how", "pddl", "absent"]
    # nothing is fetched: every picture is a data URI, no script, no remote reference
    srcs = re.findall(r'src="([^"]*)"', page)
    assert len(srcs) >= 3 and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "<script" not in page and "http://" not in page and "https://" not in page
    first = plan.steps[0]
    for words in (f"Plan from 31:0: {len(plan)} folds", "SequentialPlanValidator", "VALID",
                  f"raises utility by {first['gain']:.2f} (from {first['utility_before']:.2f}",
                  *plan.operators, "(define (domain", "Not in this report"):
        assert words in page, words


def test_the_pddl_beside_the_page_validates_as_read(report):
    from unified_planning.engines import SequentialPlanValidator
    from unified_planning.io import PDDLReader

    d, res, page, plan = report
    pddl = d / "report_pddl"
    assert res["pddl"] == [str(pddl / n) for n in ("domain.pddl", "problem.pddl", "plan.pddl")]
    reader = PDDLReader()          # a fresh reader: only the files, no object of the plan
    problem = reader.parse_problem(str(pddl / "domain.pddl"), str(pddl / "problem.pddl"))
    read = reader.parse_plan(problem, str(pddl / "plan.pddl"))
    assert [a.action.name for a in read.actions] == plan.operators
    assert SequentialPlanValidator().validate(problem, read).status.name == "VALID"
    assert 'href="report_pddl/plan.pddl"' in page        # linked relative to the page


def test_the_steps_are_pictured_by_the_fold_mapping(report):
    """Each step is made the fold the mapping chooses, as far as the cloth world can: a
    step it cannot make is named in a note, and the steps after it are not drawn."""
    _, res, page, plan = report
    n = len(res["pictured_steps"])
    assert n >= 1
    for i, label in enumerate(res["pictured_steps"], start=1):
        assert f"step {i}: {plan.steps[i - 1]['operator']} → {label}" in page
    if n < len(plan):
        assert res["notes"][0].startswith(f"step {n + 1} ({plan.steps[n]['operator']}) "
                                          "cannot be made on the t-shirt as it lies")
        assert "cannot be made on the t-shirt" in page
    else:
        assert res["notes"] == []


def _chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    assert exe, "chromium is missing: run `bash tools/setup-system.sh` (make setup does)"
    return exe


def _load(page, tmp_path, *extra):
    """Load ``page`` headless: (DOM after load, console/load errors, process)."""
    proc = subprocess.run([_chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path}/prof",
                           *extra, f"file://{page}"], capture_output=True, text=True,
                          timeout=180)
    errors = [line for line in proc.stderr.splitlines()
              if re.search(r"CONSOLE|Failed to load|net::ERR|Uncaught", line)]
    return proc.stdout, errors, proc


def test_the_console_check_catches_an_error(tmp_path):
    """The check below can fail: a page that logs an error and loads a missing picture
    is caught."""
    bad = tmp_path / "bad.html"
    bad.write_text('<html><body><img src="missing.png"><script>console.error("boom")'
                   "</script></body></html>")
    _, errors, _ = _load(bad, tmp_path, "--dump-dom")
    assert any("boom" in e for e in errors), errors


@pytest.mark.slow
def test_the_report_loads_in_a_headless_browser_without_errors(report, tmp_path):
    d, _, _, plan = report
    page = d / "report.html"
    dom, errors, proc = _load(page, tmp_path, "--dump-dom")
    assert proc.returncode == 0, proc.stderr[-1000:]
    assert not errors, errors
    assert f"Plan from 31:0: {len(plan)} folds" in dom and "What each fluent contributes" in dom
    shot = d / "report.png"
    _, errors, proc = _load(page, tmp_path, "--window-size=1200,2600", f"--screenshot={shot}")
    assert proc.returncode == 0 and not errors, errors
    from matplotlib.image import imread
    img = imread(shot)
    assert img.shape[:2] == (2600, 1200)
    assert img[..., :3].std() > 0.05            # not a blank page


def test_an_execution_report_sets_predicted_against_actual_gain(run_cli, tmp_path):
    ex = tmp_path / "execution.json"
    rc, _, err = run_cli("execute", "--garment", "towel", "--seed", "0", "--no-validate",
                         "-o", ex)
    assert rc == 0, err
    rc, out, err = run_cli("report", ex, "-o", tmp_path / "ex.html", "--json")
    assert rc == 0, err
    import json
    res = json.loads(out)
    assert res["kind"] == "execution" and "gains" in res["sections"]
    page = (tmp_path / "ex.html").read_text()
    doc = json.loads(ex.read_text())
    for s in doc["steps"]:
        if s["status"] == "done":       # every step's predicted and actual gain is shown
            assert f"{s['predicted']['gain']:+.3f}" in page
            assert f"{s['observed']['gain']:+.3f}" in page
    assert "predicted against actual gain" in page
    # the folds it made, replayed from the record and checked against it
    assert "pictures" in res["sections"] and res["notes"] == []
    assert '<img alt="the folds it made" src="data:image/png;base64,' in page
    done = [s for s in doc["steps"] if s["status"] == "done"]
    done[-1]["cloth"]["bounds_m"][0] += 0.05         # a record the replay cannot reproduce
    ex.write_text(json.dumps(doc))
    rc, out, err = run_cli("report", ex, "-o", tmp_path / "bad.html", "--json")
    assert rc == 0, err
    notes = json.loads(out)["notes"]
    assert len(notes) == 1, notes
    assert notes[0].startswith(f"not pictured: replaying step {done[-1]['index']} ")
    assert 'alt="the folds it made"' not in (tmp_path / "bad.html").read_text()
    # the robot's pictures of a fold, as an execution lists them (execute --robot
    # --pictures-dir), are embedded; a listed picture that is gone is said, not drawn
    done[-1]["cloth"]["bounds_m"][0] -= 0.05
    from matplotlib.image import imsave
    shot = tmp_path / "robot" / "step1_move0_grasp.png"
    shot.parent.mkdir()
    imsave(shot, [[0.0, 1.0], [1.0, 0.0]])
    done[0].setdefault("actuator", {})["pictures"] = [str(shot), str(tmp_path / "gone.png")]
    ex.write_text(json.dumps(doc))
    rc, out, err = run_cli("report", ex, "-o", tmp_path / "robot.html", "--json")
    assert rc == 0, err
    res = json.loads(out)
    assert "robot" in res["sections"]
    assert len(res["notes"]) == 1 and "gone.png" in res["notes"][0], res["notes"]
    page = (tmp_path / "robot.html").read_text()
    assert f'alt="step {done[0]["index"]}: move 1: grasp" src="data:image/png;base64,' in page
    assert f"{done[0]['operator']} → {done[0]['executed']['label']}" in page


def test_a_report_to_a_folder_writes_nothing(run_cli, report, tmp_path):
    """-o naming a folder is refused before the PDDL beside the page is written."""
    d, _, _, _ = report
    folder = tmp_path / "adir"
    folder.mkdir()
    rc, _, err = run_cli("report", d / "plan.json", "-o", folder)
    assert rc == 2 and "is a directory; give a file name" in err
    assert not (tmp_path / "adir_pddl").exists() and not any(folder.iterdir())
