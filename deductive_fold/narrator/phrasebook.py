"""The phrasebook: every word the narrator says, loaded from the JSON files of
``deductive_fold.explain`` (``explain/`` at the top of the repository).

- ``fluents.json``: per fluent a display name and what the cloth does when it rises or
  falls; a fallback filled from the fluent registry for fluents it does not list;
- ``operators.json``: what doing a fold is called and a noun for it, by the fold the mapping
  makes of an operator at a state (``execute.mapping.FoldFamily.key``, e.g. ``half:height``),
  else by operator name (words only: the planner's --allow/--forbid groups belong to the
  operators, ``operators/groups.py``);
- ``sentences.json``: sentence templates and the printed precision of each kind of number.

``packaged_phrasebook()`` loads them once; ``Phrasebook(path)`` reads another directory with
the same three files (say, a translation).
"""

import functools
import json
import re
from importlib import resources
from pathlib import Path

from ..errors import SchemaError
from ..fluents import fluent_spec

FILES = ("fluents.json", "operators.json", "sentences.json")
_SUFFIX = re.compile(r"_\d+$")


class Phrasebook:
    def __init__(self, directory=None):
        base = (Path(directory) if directory is not None
                else resources.files("deductive_fold.explain"))
        docs = {}
        for name in FILES:
            f = base / name
            try:
                text = f.read_text(encoding="utf-8")
            except (FileNotFoundError, OSError) as exc:
                raise SchemaError(f"phrasebook file missing or unreadable ({exc})", f) from None
            try:
                docs[name] = json.loads(text)
            except json.JSONDecodeError as exc:
                raise SchemaError(f"phrasebook file is not valid JSON ({exc.msg})", f,
                                  exc.lineno) from None
        self.source = str(base)
        try:
            fl, op, se = docs["fluents.json"], docs["operators.json"], docs["sentences.json"]
            self._fluents = dict(fl["fluents"])
            self._fluent_fallback = dict(fl["fallback"])
            self._units = dict(fl["units"])
            self._verbs = dict(op["verbs"])
            self._folds = dict(op.get("folds") or {})
            self._verb_fallback = dict(op["fallback"])
            self.sentences = dict(se["sentences"])
            self.precision = {k: int(v) for k, v in se["precision"].items()}
            self.words = dict(se["words"])
        except (KeyError, TypeError, ValueError) as exc:
            raise SchemaError(f"malformed phrasebook ({type(exc).__name__}: {exc})",
                              self.source) from None

    # -- fluents --------------------------------------------------------------------------
    def _fluent(self, name):
        if name in self._fluents:
            return self._fluents[name]
        spec = fluent_spec(name)
        fill = {"label": name.replace("_", " "), "description": spec.description,
                "unit": spec.unit}
        return {k: v.format(**fill) for k, v in self._fluent_fallback.items()}

    def fluent_name(self, name):
        return self._fluent(name)["name"]

    def change(self, name, direction):
        """What the cloth does when ``name`` rises ("up") or falls ("down")."""
        return self._fluent(name)[direction]

    def unit(self, name):
        unit = fluent_spec(name).unit
        if unit in self._units:
            return self._units[unit]
        return self._units["fallback"].format(unit=unit)

    # -- operators ------------------------------------------------------------------------
    def _verb(self, operator):
        from ..operators.labels import mirror_merged

        for key in (operator, _SUFFIX.sub("", operator), mirror_merged(operator),
                    mirror_merged(_SUFFIX.sub("", operator))):
            if key in self._verbs:
                return self._verbs[key]
        return {k: v.format(name=operator) for k, v in self._verb_fallback.items()}

    def _fold(self, operator, fold):
        if fold is not None and fold in self._folds:
            return self._folds[fold]
        return self._verb(operator)

    def doing(self, operator, fold=None):
        """What doing ``operator`` is called; ``fold``: the mapping's key of the fold it
        makes there (``FoldFamily.key``), whose words come first."""
        return self._fold(operator, fold)["doing"]

    def noun(self, operator, fold=None):
        return self._fold(operator, fold)["noun"]

    # -- sentences ------------------------------------------------------------------------
    def sentence(self, key, **fields):
        try:
            template = self.sentences[key]
        except KeyError:
            raise SchemaError(f"the phrasebook has no sentence {key!r}", self.source) from None
        return template.format(**fields)

    def word(self, key):
        try:
            return self.words[key]
        except KeyError:
            raise SchemaError(f"the phrasebook has no word {key!r}", self.source) from None

    def join_clauses(self, items):
        """Like ``join``; when every clause starts with the same word and the phrasebook
        says so, the word is said once: 'becomes shorter and narrower'."""
        items = list(items)
        first = {x.split(" ", 1)[0] for x in items}
        if (len(items) > 1 and len(first) == 1 and all(" " in x for x in items)
                and self.words.get("merge_shared_first_word") == "yes"):
            items = [items[0]] + [x.split(" ", 1)[1] for x in items[1:]]
        return self.join(items)

    def join(self, items):
        """'a', 'a and b', 'a, b and c' with the phrasebook's words."""
        items = list(items)
        if len(items) <= 1:
            return "".join(items)
        return self.word("list_separator").join(items[:-1]) + self.word("list_last") + items[-1]


@functools.lru_cache(maxsize=1)
def packaged_phrasebook():
    """The packaged phrasebook (loaded once)."""
    return Phrasebook()
