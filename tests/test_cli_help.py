"""Every verb of the parser has a ``--help`` that says what it does, shows examples and
lists each of its options with an explanation, and ``--json`` and ``--no-progress``; the
README's tour names every verb; ``--version`` and ``--help`` start without the numerical
libraries."""

import argparse
from pathlib import Path

import pytest

from deductive_fold.cli.common import VERBS
from deductive_fold.cli.main import build_parser

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()
KNOWN = {"learn", "utility", "evaluate", "evaluate-preferences", "plot", "operators learn",
         "operators show", "operators evaluate", "operators plot", "domain", "plan", "why",
         "how", "why-not", "extract", "simulate", "garments", "demo", "execute", "report",
         "ground", "what", "gains"}


def verbs(parser=None, name=""):
    """(name, parser) of every leaf verb, e.g. ("operators show", <parser>)."""
    parser = parser or build_parser()
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield name, parser
    for sub in subs:
        for child, p in sub.choices.items():
            yield from verbs(p, f"{name} {child}".strip())


ALL = dict(verbs())


def _flat(text):
    return " ".join(text.split())


def test_the_parser_has_the_known_verbs_and_the_readme_names_them():
    assert KNOWN <= set(ALL), sorted(KNOWN - set(ALL))
    missing = sorted(v for v in ALL if f"deductive-fold {v}" not in README)
    assert not missing, f"the README's tour does not show: {missing}"


@pytest.mark.parametrize("name", sorted(ALL))
def test_help_describes_the_verb_and_each_option(name, run_cli, capsys):
    parser = ALL[name]
    with pytest.raises(SystemExit) as exc:
        run_cli(*name.split(), "--help")
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: deductive-fold {name} "), out[:80]
    assert parser.description and len(parser.description.split()) >= 8, \
        f"{name}: give add_parser a description= of what the verb does"
    assert _flat(parser.description) in _flat(out)
    listed = out.split("\noptions:\n", 1)
    assert len(listed) == 2, f"{name}: no options section"
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        what = "/".join(action.option_strings) or action.dest
        assert action.help and len(action.help.split()) >= 2, f"{name} {what}: no help text"
        shown = action.option_strings or [action.metavar or action.dest]
        assert all(s in out for s in shown), f"{name}: {what} missing from --help"
        assert _flat(action.help.split("%(")[0]) in _flat(out), f"{name} {what}"
    flags = {o for a in parser._actions for o in a.option_strings}
    assert {"--help", "--json", "--no-progress"} <= flags, name
    examples = out.split("\nexamples:\n", 1)
    assert len(examples) == 2, f"{name}: no examples in --help (common.add_verb)"
    shown = [x.strip() for x in examples[1].split("\n\n")[0].splitlines()]
    assert shown and all(x.startswith(f"deductive-fold {name}") for x in shown), shown
    # the codes this verb can return, and no other (common.VERB_CODES)
    from deductive_fold.cli.common import VERB_CODES
    from deductive_fold.errors import EXIT_CODES

    codes = _flat(out).split("exit codes: ", 1)[1]
    assert codes.startswith("0 done, 2 usage or input error"), name
    for c in (3, 4, 5):
        said = f", {c} {EXIT_CODES[c].split(':')[0].split(' (')[0]}" in codes
        assert said == (c in VERB_CODES.get(name, ())), (name, c, codes)


def test_one_meaning_per_flag_name():
    """-o/--out is a file, --out-dir a folder, --fluents a fluent vector (values), --from a
    state; a flag name means the same in every verb."""
    meaning = {}
    for parser in ALL.values():
        for a in parser._actions:
            for flag in a.option_strings:
                meaning.setdefault(flag, set()).add((a.metavar, a.nargs, bool(a.choices)))
    assert meaning["-o"] == meaning["--out"]
    assert all(m in ("FILE", "TABLE.dat") for m, _, _ in meaning["--out"]), meaning["--out"]
    assert all(m in ("DIR", "RECORDING_DIR") for m, _, _ in meaning["--out-dir"])
    assert meaning["--fluents"] == {("X", "+", False)}
    assert {m for m, _, _ in meaning["--from"]} <= {"V:F", "SOURCE"}
    for old in ("--output", "--state", "--plot", "--pictures", "--pddl-plan"):
        assert old not in meaning, f"{old} was renamed (README, Conventions)"


def test_every_verb_is_listed_in_its_group():

    listed = [name for _, verbs in VERBS for name, _, _ in verbs]
    tops = {name.split()[0] for name in ALL}
    assert sorted(listed) == sorted(tops), "add the verb to cli/common.py VERBS"


@pytest.mark.parametrize("argv", [["--version"], ["--help"]])
def test_version_and_help_import_no_numerical_library(argv):
    """They start in well under a second because nothing heavy is imported."""
    import subprocess
    import sys

    code = ("import sys; from deductive_fold.cli.main import main\n"
            "try:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
            "heavy = [m for m in ('numpy', 'scipy', 'sklearn', 'unified_planning', 'cvxpy', "
            "'matplotlib', 'open3d', 'cv2', 'pybullet') if m in sys.modules]\n"
            "print('HEAVY', heavy)")
    proc = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "HEAVY []" in proc.stdout, proc.stdout[-300:]


def test_a_verbs_help_imports_no_slow_library():
    """``deductive-fold VERB --help`` builds only that verb's parser: its module must not
    load scikit-learn, scipy, the solvers, the cloth world or the plotting (the package
    __init__s export lazily; defaults shown in --help live in light modules)."""
    import subprocess
    import sys

    code = ("import sys\nfrom deductive_fold.cli.main import build_parser\n"
            "from deductive_fold.cli.common import VERBS\n"
            "slow = ('scipy', 'sklearn', 'cvxpy', 'unified_planning.model', 'matplotlib', "
            "'open3d', 'cv2', 'pybullet', 'pinocchio', 'ompl', 'PIL')\n"
            "for _, verbs in VERBS:\n"
            "    for name, _, _ in verbs:\n"
            "        build_parser(name)\n"
            "        print(name, [m for m in slow if m in sys.modules])\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == len({n for _, verbs in VERBS for n, _, _ in verbs}) >= 15
    loaded = [line for line in lines if not line.endswith(" []")]
    assert not loaded, f"the first verb whose parser loads them: {loaded[0]}"


def test_the_estimators_defaults_are_the_ones_help_shows():
    from deductive_fold.operators import OperatorLearner
    from deductive_fold.operators import params as operator_params
    from deductive_fold.operators.learner import CRITERIA
    from deductive_fold.utility import UtilityModel
    from deductive_fold.utility import params as utility_params

    assert UtilityModel().get_params() == utility_params.DEFAULTS
    assert OperatorLearner().get_params() == operator_params.DEFAULTS
    assert tuple(CRITERIA) == operator_params.CRITERION_NAMES


def test_the_top_level_help_lists_every_verb(run_cli, capsys):
    with pytest.raises(SystemExit):
        run_cli("--help")
    out = capsys.readouterr().out
    tops = {name.split()[0] for name in ALL}
    assert all(f"    {t} " in out or f"    {t}\n" in out for t in tops), out
