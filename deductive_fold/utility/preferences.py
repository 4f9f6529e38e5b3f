"""Compare a utility with human judgements (paper Figure 3).

The decisions file is CSV with the fixed header ``decision,option_a,option_b,votes_a,votes_b``.
An option is ``V:F`` (a state of the data set: video V, frame F), judged by its utility,
or ``V:F>V:F`` (a transition), judged by its utility gain. Both options of a decision must
be of the same kind.

Preference strengths are normalised to [-1, 1]: the humans' is
(votes_a - votes_b) / (votes_a + votes_b); the model's is p(a) - p(b) under the Gibbs
distribution p proportional to exp(score) over the two options, i.e. tanh((s_a - s_b) / 2).
"""

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from sklearn.base import clone

from ..artifacts import read_text
from ..errors import DataError
from ..table import parse_state_ref

HEADER = ["decision", "option_a", "option_b", "votes_a", "votes_b"]
_TIE = 1e-12


@dataclass(frozen=True)
class Option:
    text: str
    rows: tuple          # (row,) for a state, (row_from, row_to) for a transition

    @property
    def is_transition(self):
        return len(self.rows) == 2


@dataclass(frozen=True)
class Decision:
    name: str
    a: Option
    b: Option
    votes_a: float
    votes_b: float
    line: int


def _option(text, table, path, line):
    parts = text.split(">")
    if len(parts) > 2:
        raise DataError(f"option {text!r} is neither V:F nor V:F>V:F", path, line)
    rows = []
    for p in parts:
        try:
            v, f = parse_state_ref(p)
        except ValueError:
            raise DataError(f"option {text!r} is neither V:F nor V:F>V:F", path, line) from None
        if (v, f) not in table._index:
            raise DataError(f"option {text!r}: no state {v}:{f} in the data set "
                            f"({table.source})", path, line)
        rows.append(table.index(v, f))
    return Option(text.strip(), tuple(rows))


def _votes(text, what, path, line):
    try:
        x = float(text)
    except ValueError:
        raise DataError(f"{what} {text!r} is not a number", path, line) from None
    if not np.isfinite(x) or x < 0:
        raise DataError(f"{what} {text!r} must be a non-negative number", path, line)
    return x


def read_decisions(path, table):
    path = Path(path)
    text = read_text(path, "decisions file", encoding="utf-8-sig")
    reader = csv.reader(text.splitlines())
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise DataError("empty decisions file", path) from None
    if header != HEADER:
        raise DataError(f"header must be {','.join(HEADER)}, found {','.join(header)}", path, 1)
    out = []
    for row in reader:
        line = reader.line_num
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(HEADER):
            raise DataError(f"{len(row)} fields, expected {len(HEADER)}", path, line)
        name, a, b, va, vb = (c.strip() for c in row)
        if not name:
            raise DataError("empty decision name", path, line)
        oa, ob = _option(a, table, path, line), _option(b, table, path, line)
        if oa.is_transition != ob.is_transition:
            raise DataError(f"decision {name!r} compares a state with a transition", path, line)
        va, vb = _votes(va, "votes_a", path, line), _votes(vb, "votes_b", path, line)
        if va + vb <= 0:
            raise DataError(f"decision {name!r} has no votes", path, line)
        out.append(Decision(name, oa, ob, va, vb, line))
    if not out:
        raise DataError("no decisions in the file", path)
    return out


def _score(u, option):
    return u[option.rows[0]] if not option.is_transition else u[option.rows[1]] - u[option.rows[0]]


def _choice(diff):
    return "tie" if abs(diff) <= _TIE else ("a" if diff > 0 else "b")


def compare(model, table, decisions):
    """Per decision: model and human choice, agreement, both strengths in [-1, 1]."""
    u = np.atleast_1d(model.utility(table))
    rows = []
    for d in decisions:
        sa, sb = float(_score(u, d.a)), float(_score(u, d.b))
        human = (d.votes_a - d.votes_b) / (d.votes_a + d.votes_b)
        rows.append({
            "decision": d.name, "option_a": d.a.text, "option_b": d.b.text,
            "score_a": sa, "score_b": sb,
            "model_choice": _choice(sa - sb), "human_majority": _choice(human),
            "agree": _choice(sa - sb) == _choice(human),
            "model_strength": float(np.tanh((sa - sb) / 2.0)), "human_strength": float(human),
        })
    n_agree = sum(r["agree"] for r in rows)
    return {"decisions": rows, "n_decisions": len(rows), "n_agree": n_agree,
            "n_human_ties": sum(r["human_majority"] == "tie" for r in rows)}


def agreement_curve(model, table, decisions, n_max, rankings=("sparse", "dense")):
    """Refit on the first n training videos (n = 1..n_max) for each ranking; count agreement."""
    train = list(model.train_videos_)
    n_max = min(int(n_max), len(train))
    if n_max < 1:
        raise DataError("--curve needs N >= 1")
    curve = []
    for n in range(1, n_max + 1):
        row = {"n_videos": n}
        for ranking in rankings:
            m = clone(model).set_params(ranking=ranking).fit(table, train[:n])
            row[ranking] = compare(m, table, decisions)["n_agree"]
        curve.append(row)
    return {"n_decisions": len(decisions), "rankings": list(rankings), "curve": curve}
