"""Which operators a plan may use: ``--allow`` / ``--forbid`` by name, pattern or group.

A token is an operator name (``fold_half_v``), a shell-style pattern (``fold_half_*``), or
a group of operators (``sleeve``, ``half``, ``third``: ``operators/groups.py`` owns them).
``allow`` keeps only the operators some token matches; ``forbid`` then drops those some
token matches. An unknown token, or a pattern that matches nothing, is an
error (a typo should not silently allow everything); a group that matches nothing is not,
so "--forbid third" works on a model without third folds. No operator left is an error.
"""

import fnmatch

from ..errors import DataError
from ..operators.groups import GROUPS, group_members
from .errors import NoOperatorsError


def match(token, names, option="--allow"):
    """The operator names ``token`` stands for."""
    token = str(token).strip()
    if not token:
        raise DataError(f"{option}: empty operator name")
    if token in names:
        return [token]
    if token in GROUPS:
        return group_members(token, names)
    if any(c in token for c in "*?["):
        hits = [n for n in names if fnmatch.fnmatchcase(n, token)]
        if not hits:
            raise DataError(f"{option}: pattern {token!r} matches no operator (known: "
                            f"{', '.join(names)})")
        return hits
    raise DataError(f"{option}: unknown operator {token!r} (known: {', '.join(names)}; "
                    f"groups: {', '.join(GROUPS)})")


def _tokens(values, option):
    if isinstance(values, str):
        values = [values]
    out = []
    for v in values or ():
        for t in str(v).split(","):
            if not t.strip():
                raise DataError(f"{option}: empty operator name in {str(v)!r}")
            out.append(t.strip())
    return out


def select_operators(names, allow=None, forbid=None):
    """The allowed operator names (in model order); see the module docstring."""
    names = list(names)
    allow, forbid = _tokens(allow, "--allow"), _tokens(forbid, "--forbid")
    kept = list(names)
    if allow:
        hit = set()
        for t in allow:
            hit.update(match(t, names, "--allow"))
        kept = [n for n in names if n in hit]
    if forbid:
        drop = set()
        for t in forbid:
            drop.update(match(t, names, "--forbid"))
        kept = [n for n in kept if n not in drop]
    if not kept:
        said = " ".join(([f"--allow {' '.join(map(str, allow))}"] if allow else [])
                        + ([f"--forbid {' '.join(map(str, forbid))}"] if forbid else []))
        raise NoOperatorsError(f"no operators left to plan with ({said}); the model has "
                               f"{', '.join(names)}")
    return kept
