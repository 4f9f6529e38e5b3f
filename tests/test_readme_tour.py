"""The README's tour runs as written: every command of its code block, in order, in one
fresh working directory holding only what the repository holds (deductive_fold/,
examples/), so each line reads only what an earlier line wrote. Each command must exit 0
and leave nothing outside outputs/.

A few lines run as a new user runs them, in a subprocess with the virtual environment's
bin/ on PATH as `source .venv/bin/activate` puts it; the others run in-process through
``deductive_fold.cli.main.main``, the function the console script calls, with the same
arguments and working directory (a subprocess would only add 2-3 s of imports each). A
line with shell syntax, or not a ``deductive-fold`` command, always runs in a shell."""

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from deductive_fold.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
# verbs whose first tour line also runs in a subprocess, from PATH: cheap ones
IN_A_SHELL = ("garments", "why")
SHELL_SYNTAX = set("|&;<>$`(){}*?")


def tour_commands(text=README):
    """The command lines of the tour's code block (continuations joined, comments and
    blank lines dropped)."""
    tour = text.split("## A tour of the command line", 1)[1].split("\n## ", 1)[0]
    lines, out = [line[4:] for line in tour.splitlines() if line.startswith("    ")], []
    joined = "\n".join(lines).replace("\\\n", " ")
    for line in joined.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        out.append(re.sub(r"\s+#.*$", "", line))
    return out


def in_process_argv(command):
    """The arguments to give ``main`` for ``command``, or None if it must run in a shell
    (not a deductive-fold command, or shell syntax outside quotes)."""
    lexer = shlex.shlex(command, posix=True, punctuation_chars="|&;<>()")
    lexer.whitespace_split = True
    words = list(lexer)
    if not words or words[0] != "deductive-fold" or any(
            set(w) <= SHELL_SYNTAX for w in words) or any(c in command for c in "$`*?"):
        return None
    return words[1:]


COMMANDS = tour_commands()
FIRST_OF = {verb: next((c for c in COMMANDS if shlex.split(c)[1:2] == [verb]), None)
            for verb in IN_A_SHELL}


def test_the_tour_is_found_and_names_no_placeholder():
    assert len(COMMANDS) >= 30 and COMMANDS[0] == "deductive-fold demo --out-dir outputs"
    for c in COMMANDS:
        assert "..." not in c and "[" not in c and "my_" not in c, c
        assert all(not a.startswith(("rec1", "/")) for a in shlex.split(c)), c
    assert all(FIRST_OF.values()), f"the tour lost a line of {IN_A_SHELL}: {FIRST_OF}"


def test_in_process_argv_sends_shell_syntax_to_a_shell():
    assert in_process_argv('deductive-fold utility m.json "31:0>31:27"') == [
        "utility", "m.json", "31:0>31:27"]
    for command in ("deductive-fold why p.json > out.txt", "deductive-fold how p.json | less",
                    "python examples/plan.py", "deductive-fold plan --from $X", "cd outputs"):
        assert in_process_argv(command) is None, command


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("tour")
    for name in ("deductive_fold", "examples"):
        (d / name).symlink_to(ROOT / name)
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}"
                                f"{os.environ.get('PATH', '')}",
               VIRTUAL_ENV=str(Path(sys.executable).parent.parent), MPLBACKEND="Agg")
    return d, env


def run_in_a_shell(command, d, env):
    proc = subprocess.run(command, shell=True, cwd=d, env=env, capture_output=True,
                          text=True, timeout=900)
    return proc.returncode, proc.stdout, proc.stderr


def run_in_process(argv, d, monkeypatch, capsys):
    monkeypatch.chdir(d)
    try:
        rc = main(argv)
    except SystemExit as exc:                # argparse: a usage error, or --help
        rc = exc.code if isinstance(exc.code, int) else 2
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("command", [
    pytest.param(c, marks=pytest.mark.slow) if " demo " in f" {c} " else c
    for c in COMMANDS])
def test_tour_command_runs_as_written(workdir, command, monkeypatch, capsys):
    d, env = workdir
    argv = in_process_argv(command)
    if argv is None or command in FIRST_OF.values():
        rc, out, err = run_in_a_shell(command, d, env)
    else:
        rc, out, err = run_in_process(argv, d, monkeypatch, capsys)
    assert rc == 0, f"{command}\n{err[-2000:]}"
    assert out.strip(), f"{command} printed nothing"
    stray = sorted(p.name for p in d.iterdir()
                   if p.name not in ("deductive_fold", "examples", "outputs"))
    assert not stray, f"{command} left {stray} outside outputs/"
    if argv and argv[0] == "demo":
        check_demo_outputs(d / "outputs", out)
    if argv and argv[:2] == ["report", "outputs/execution_faults.json"]:
        assert "robot" in out.split("(", 1)[1].split(")")[0], out    # the robot's pictures


def check_demo_outputs(out_dir, printed):
    """What `make demo` promises: the model, its figures, the summary, the report."""
    assert (out_dir / "utility.json").exists() and (out_dir / "report.html").exists()
    figs = {p.name for p in (out_dir / "figures").glob("*.png")}
    assert {"utility_lambdas.png", "ranking_pursuit.png", "utility_landscape.png"} <= figs
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["schema"] == "deductive-fold/demo-summary"
    variants = summary["stages"]["utility"]["variants"]
    assert variants["piecewise, dense, all fluents, s=10"]["dense_pairwise_accuracy"] == 1.0
    assert np.isclose(variants["piecewise, dense, pursuit, s=10"]["dense_pairwise_accuracy"],
                      1.0, atol=0.03)
    assert "all 12 fluents (no pursuit)" in printed
