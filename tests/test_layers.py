"""The layers import one way (DESIGN.md, "Layout and layers"): nothing outside
``deductive_fold/cli/`` imports the CLI, and every module of the package imports only from
its own layer and the layers below it.

Imports are read with ``ast`` (not grepped), so ``from ..cli import x``, ``from .. import
cli``, ``import deductive_fold.cli.main as m`` and ``importlib.import_module("...")`` with a
literal name all count, wherever they stand (inside functions too).
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "deductive_fold"

# Bottom to top. A module may import its own layer and the layers before it.
LAYERS = [
    ("base types", {"errors", "fluents", "text", "checks", "fields", "progress", "lazy",
                    "figure_formats", "parallel"}),
    ("artifacts and tables", {"", "artifacts", "table", "recording", "datasets", "segments",
                              "plotting", "explain"}),
    ("perception", {"perception"}),
    ("world", {"world"}),
    ("utility", {"utility"}),
    ("operators", {"operators"}),
    ("domain", {"domain"}),
    ("planner", {"planner"}),
    ("grounding", {"robot", "execute"}),
    ("narrator", {"narrator"}),
    ("report and demo", {"report", "demo"}),
    ("CLI", {"cli", "__main__"}),    # __main__: ``python -m deductive_fold`` runs the CLI
]
RANK = {part: i for i, (_, parts) in enumerate(LAYERS) for part in parts}

def module_name(path, root=ROOT):
    """``deductive_fold/planner/plan.py`` -> ("deductive_fold.planner.plan", False);
    a package's ``__init__.py`` -> (its name, True)."""
    parts = list(Path(path).resolve().relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def _resolve(node, module, is_package):
    """The absolute module an ``ImportFrom`` reads from, or None if it is relative and the
    file is not inside a package."""
    if not node.level:
        return node.module
    if module is None:
        return None
    base = module.split(".") if is_package else module.split(".")[:-1]
    if node.level - 1 > len(base) - 1:
        return None
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imported_modules(path, module=None, is_package=False):
    """(line, absolute module name) of every import in ``path`` that names a module of
    this package. For ``from X import a, b`` both ``X.a`` and ``X.b`` are listed (each may
    be a submodule). ``module``: the file's own dotted name, to resolve relative imports."""
    tree = ast.parse(Path(path).read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(node, module, is_package)
            if base:
                found += [(node.lineno, f"{base}.{a.name}") for a in node.names]
        elif (isinstance(node, ast.Call) and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and getattr(node.func, "attr", getattr(node.func, "id", None))
              in ("import_module", "__import__")):
            name = node.args[0].value
            if name.startswith("."):
                pkg = next((k.value for k in node.keywords if k.arg == "package"
                            and isinstance(k.value, ast.Constant)), None)
                if pkg is None and len(node.args) > 1 and isinstance(node.args[1], ast.Constant):
                    pkg = node.args[1].value
                if not isinstance(pkg, str):
                    continue
                dots = len(name) - len(name.lstrip("."))
                base = pkg.split(".")[:len(pkg.split(".")) - (dots - 1)]
                name = ".".join(base + [name.lstrip(".")])
            found.append((node.lineno, name))
    return [(line, name) for line, name in found
            if name == PACKAGE or name.startswith(PACKAGE + ".")]


def part_of(name):
    """The top-level entry of the package a dotted name belongs to ("" for the package)."""
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else ""


def cli_imports(path, root=ROOT):
    """Imports of ``deductive_fold.cli`` in ``path``: [(line, module)]."""
    module, is_package = (module_name(path, root) if Path(path).resolve().is_relative_to(
        root / PACKAGE) else (None, False))
    return [(line, name) for line, name in imported_modules(path, module, is_package)
            if part_of(name) == "cli"]


def upward_imports(path, root=ROOT):
    """Imports of ``path`` (a module of the package) from a layer above its own:
    [(line, module, its layer, the imported layer)]."""
    module, is_package = module_name(path, root)
    own = part_of(module)
    out = []
    for line, name in imported_modules(path, module, is_package):
        other = part_of(name)
        if other in RANK and RANK[other] > RANK[own]:
            out.append((line, name, LAYERS[RANK[own]][0], LAYERS[RANK[other]][0]))
    return out


def _sources(*dirs):
    return sorted(p for d in dirs for p in (ROOT / d).rglob("*.py"))


def _rel(path):
    return path.relative_to(ROOT).as_posix()


def test_nothing_outside_the_cli_imports_it():
    top = {ROOT / PACKAGE / "cli", ROOT / PACKAGE / "__main__.py"}
    files = [p for p in _sources(PACKAGE, "benchmarks", "examples")
             if not any(p.is_relative_to(t) for t in top)]
    assert len(files) > 50
    bad = [f"{_rel(p)}:{line} imports {name}" for p in files for line, name in cli_imports(p)]
    assert not bad, "only deductive_fold/cli/ may import the CLI:\n" + "\n".join(bad)


def test_every_entry_of_the_package_has_a_layer():
    entries = {p.stem if p.is_file() else p.name for p in (ROOT / PACKAGE).iterdir()
               if (p.suffix == ".py" and p.stem != "__init__")
               or (p.is_dir() and (p / "__init__.py").exists())}
    missing = sorted(entries - set(RANK))
    assert not missing, f"place {missing} in LAYERS of {_rel(Path(__file__))}"


def test_layers_import_only_downward():
    bad = [f"{_rel(p)}:{line} ({own}) imports {name} ({other})"
           for p in _sources(PACKAGE) for line, name, own, other in upward_imports(p)]
    assert not bad, "imports that go up a layer:\n" + "\n".join(bad)


# -- the checkers themselves catch what they must ------------------------------------------
PLANTED = {
    "absolute": "import deductive_fold.cli.main\n",
    "absolute_as": "import deductive_fold.cli as c\n",
    "from_absolute": "from deductive_fold.cli.common import emit\n",
    "from_package": "from deductive_fold import cli\n",
    "relative": "def f():\n    from ..cli import common\n    return common\n",
    "relative_module": "from ..cli.common import emit\n",
    "relative_package": "from .. import text, cli\n",
    "importlib": "import importlib\nm = importlib.import_module('deductive_fold.cli.main')\n",
    "importlib_relative": ("import importlib\n"
                           "m = importlib.import_module('..cli', 'deductive_fold.x')\n"),
}


def _plant(tmp_path, source, where="deductive_fold/planner/bad.py"):
    path = tmp_path / where
    path.parent.mkdir(parents=True, exist_ok=True)
    for d in list(path.relative_to(tmp_path).parents)[:-1]:
        (tmp_path / d / "__init__.py").touch()
    path.write_text(source)
    return path


@pytest.mark.parametrize("case", sorted(PLANTED))
def test_cli_checker_finds_a_planted_import(tmp_path, case):
    path = _plant(tmp_path, PLANTED[case])
    found = cli_imports(path, root=tmp_path)
    assert found and all(part_of(name) == "cli" for _, name in found), case


def test_cli_checker_passes_clean_code_and_reads_scripts(tmp_path):
    clean = ("import deductive_fold.text\nfrom ..text import format_table\n"
             "from .cli_like import x\nfrom .. import planner\nimport click\n")
    assert cli_imports(_plant(tmp_path, clean), root=tmp_path) == []
    script = _plant(tmp_path, "from deductive_fold.cli.main import main\n",
                    "examples/uses_cli.py")
    assert cli_imports(script, root=tmp_path) == [(1, "deductive_fold.cli.main.main")]
    # a relative import in a script outside the package names no module of the package
    assert cli_imports(_plant(tmp_path, "from ..cli import x\n", "examples/rel.py"),
                       root=tmp_path) == []


def test_layer_checker_finds_an_upward_import(tmp_path):
    path = _plant(tmp_path, "from ..narrator import why\nfrom ..domain import goal_box\n",
                  "deductive_fold/operators/bad.py")
    found = upward_imports(path, root=tmp_path)
    assert [(n, own, other) for _, n, own, other in found] == [
        ("deductive_fold.narrator.why", "operators", "narrator"),
        ("deductive_fold.domain.goal_box", "operators", "domain")]
    ok = _plant(tmp_path, "from ..operators import OperatorModel\nfrom ..text import indent\n",
                "deductive_fold/domain/good.py")
    assert upward_imports(ok, root=tmp_path) == []
