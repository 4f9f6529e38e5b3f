"""Every verb of the parser has a ``--help`` that says what it does and lists each of its
options with an explanation, and ``--json``; the README's tour names every verb."""

import argparse
from pathlib import Path

import pytest

from deductive_fold.cli.main import build_parser

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()
KNOWN = {"learn", "utility", "evaluate", "evaluate-preferences", "plot", "operators learn",
         "operators show", "operators evaluate", "operators plot", "domain", "plan", "why",
         "how", "why-not", "extract", "simulate", "garments", "demo", "execute"}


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
    assert {"--help", "--json"} <= flags, name


def test_the_top_level_help_lists_every_verb(run_cli, capsys):
    with pytest.raises(SystemExit):
        run_cli("--help")
    out = capsys.readouterr().out
    tops = {name.split()[0] for name in ALL}
    assert all(f"    {t} " in out or f"    {t}\n" in out for t in tops), out
