"""The README's tour runs as written: every command of its code block, in order, in a
fresh working directory holding only what the repository holds (deductive_fold/, examples/),
with the virtual environment's bin/ on PATH as `source .venv/bin/activate` puts it. Each
command must exit 0 and leave nothing outside outputs/. The demo is marked slow."""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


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


COMMANDS = tour_commands()


def test_the_tour_is_found_and_names_no_placeholder():
    assert len(COMMANDS) >= 30 and COMMANDS[0] == "deductive-fold demo --out-dir outputs"
    for c in COMMANDS:
        assert "..." not in c and "[" not in c and "my_" not in c, c
        assert all(not a.startswith(("rec1", "/")) for a in shlex.split(c)), c


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("tour")
    for name in ("deductive_fold", "examples"):
        (d / name).symlink_to(ROOT / name)
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}"
                                f"{os.environ.get('PATH', '')}",
               VIRTUAL_ENV=str(Path(sys.executable).parent.parent), MPLBACKEND="Agg")
    return d, env


@pytest.mark.parametrize("command", [
    pytest.param(c, marks=pytest.mark.slow) if " demo " in f" {c} " else c
    for c in COMMANDS])
def test_tour_command_runs_as_written(workdir, command):
    d, env = workdir
    proc = subprocess.run(command, shell=True, cwd=d, env=env, capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, f"{command}\n{proc.stderr[-2000:]}"
    stray = sorted(p.name for p in d.iterdir()
                   if p.name not in ("deductive_fold", "examples", "outputs"))
    assert not stray, f"{command} left {stray} outside outputs/"
