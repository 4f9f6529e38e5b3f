"""Packaging: ``python -m deductive_fold`` runs the CLI, every third-party module the
package imports is a declared dependency, the licence files are where pyproject says."""

import ast
import importlib.metadata as md
import re
import subprocess
import sys
from pathlib import Path

import pytest

from deductive_fold import __version__

tomllib = pytest.importorskip("tomllib")  # Python 3.11+

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def _canonical(name):
    return re.sub(r"[-_.]+", "-", name).lower()


def _declared(extra=None):
    deps = (PYPROJECT["project"]["dependencies"] if extra is None
            else PYPROJECT["project"]["optional-dependencies"][extra])
    return {_canonical(re.split(r"[<>=!~;\[ ]", d, maxsplit=1)[0]) for d in deps}


def test_python_dash_m_runs_the_cli():
    version = subprocess.run([sys.executable, "-m", "deductive_fold", "--version"],
                             capture_output=True, text=True, timeout=120)
    assert version.returncode == 0, version.stderr
    assert version.stdout.strip() == f"deductive-fold {__version__}"
    bad = subprocess.run([sys.executable, "-m", "deductive_fold", "utility", "missing.json",
                          "31:0"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.startswith("deductive-fold utility: error:") and "missing.json" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def test_every_imported_distribution_is_declared():
    modules = set()
    for path in (ROOT / "deductive_fold").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                modules |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                modules.add(node.module.split(".")[0])
    modules -= set(sys.stdlib_module_names) | {"deductive_fold"}
    assert {"numpy", "sklearn", "threadpoolctl", "unified_planning"} <= modules
    owners = md.packages_distributions()
    # cmeel wheels (pin: the module pinocchio) install under cmeel.prefix/.../site-packages
    for dist in md.distributions():
        for f in dist.files or ():
            parts = f.parts
            if len(parts) > 2 and parts[0] == "cmeel.prefix" and parts[-1] == "__init__.py" \
                    and parts[-3] == "site-packages":
                owners.setdefault(parts[-2], []).append(dist.metadata["Name"])
    unknown = sorted(m for m in modules if m not in owners)
    assert not unknown, f"imported but not installed by any distribution: {unknown}"
    declared = _declared() | _declared("cluster")     # Dask: imported only for --workers
    undeclared = sorted(f"{m} ({', '.join(owners[m])})" for m in modules
                        if not any(_canonical(d) in declared for d in owners[m]))
    assert not undeclared, f"add to [project] dependencies of pyproject.toml: {undeclared}"


def test_robot_libraries_and_dev_tools_are_declared():
    assert {"pin", "ompl", "pybullet"} <= _declared()      # the robot layer needs them
    assert {"pytest", "ruff"} <= _declared("dev")
    pinned = {_canonical(line.split("==")[0])
              for line in (ROOT / "constraints.txt").read_text().splitlines() if "==" in line}
    missing = sorted((_declared() | _declared("dev") | _declared("cluster")) - pinned)
    assert not missing, f"pin these in constraints.txt: {missing}"


def test_licence_files():
    assert PYPROJECT["project"]["license"] == "MIT"
    files = PYPROJECT["project"]["license-files"]
    assert "LICENSE" in files and "deductive_fold/data/cloth_folding/LICENSE" in files
    for name in files:
        text = (ROOT / name).read_text()
        assert text.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in text, name
