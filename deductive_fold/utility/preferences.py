"""Compare a utility with human judgements (paper Figure 3).

The decisions file is CSV with the fixed header ``decision,option_a,option_b,votes_a,votes_b``.
An option is ``V:F`` (a state of the data set: video V, frame F), judged by its utility,
or ``V:F>V:F`` (a transition), judged by its utility gain. Both options of a decision must
be of the same kind.

Preference strengths are normalised to [-1, 1]: the humans' is
(votes_a - votes_b) / (votes_a + votes_b); the model's is p(a) - p(b) under the Gibbs
distribution p proportional to exp(score) over the two options, i.e. tanh((s_a - s_b) / 2).

A model tie: when |s_a - s_b| is within the model's tie tolerance for that comparison (the
most the solver's duality gap lets it differ from the exact optimum's, see
``solvers.py``), its sign is the solver's, not the data's. Such a decision is a tie,
reported with its strength and tolerance, and counted apart: never as agreement, never as
disagreement. Humans tie when the votes are equal.

``decisions_from_videos`` builds decisions from held-out demonstrations instead of people:
a state late in one video against an early state of another, and a transition that makes
much more of its video's progress against one that makes little, each "voted" for by the
relative progress (key-frame position / (key frames - 1)).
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
MAX_VOTES = 1e12           # votes of one option (a count of people)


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
    if not (np.isfinite(x) and 0 <= x <= MAX_VOTES):
        raise DataError(f"{what} {text[:20]!r} must be a number 0 ... {MAX_VOTES:g}", path, line)
    return x


def read_decisions(path, table):
    path = Path(path)
    text = read_text(path, "decisions file", encoding="utf-8-sig")
    reader = csv.reader(text.splitlines())
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise DataError("empty decisions file", path) from None
    except csv.Error as exc:
        raise DataError(f"not valid CSV ({exc})", path, 1) from None
    if header != HEADER:
        raise DataError(f"header must be {','.join(HEADER)}, found {','.join(header)}", path, 1)
    out = []
    rows = iter(reader)
    while True:
        try:
            row = next(rows)
        except StopIteration:
            break
        except csv.Error as exc:
            raise DataError(f"not valid CSV ({exc})", path, reader.line_num) from None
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


def write_decisions(path, decisions):
    """Write ``decisions`` as a decisions CSV (atomically)."""
    from ..artifacts import atomic_write_text

    lines = [",".join(HEADER)] + [f"{d.name},{d.a.text},{d.b.text},{d.votes_a:g},{d.votes_b:g}"
                                  for d in decisions]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def _state_option(table, row):
    return Option(f"{int(table.videos[row])}:{int(table.frames[row])}", (int(row),))


def _progress(table, videos):
    rows, prog, vid = [], [], []
    for v in videos:
        r = table.rows_of(v)
        if len(r) >= 2:
            rows.extend(r)
            prog.extend(np.arange(len(r)) / (len(r) - 1))
            vid.extend([v] * len(r))
    return np.array(rows, int), np.array(prog), np.array(vid)


def decisions_from_videos(table, videos, kind="states", min_gap=0.5):
    """Decisions between different ``videos`` whose relative progress differs by at
    least ``min_gap``, the more advanced option "voted" 1 to 0: ``kind="states"`` compares
    states; ``kind="transitions"`` compares the gains of within-video transitions (i < j)
    by their progress span. Deterministic: every such pair, in table order."""
    rows, prog, vid = _progress(table, videos)
    if kind == "states":
        opts = [_state_option(table, r) for r in rows]
        value, owner = prog, vid
    elif kind == "transitions":
        opts, value, owner = [], [], []
        for v in dict.fromkeys(vid):
            idx = np.flatnonzero(vid == v)
            for a in range(len(idx)):
                for b in range(a + 1, len(idx)):
                    ra, rb = rows[idx[a]], rows[idx[b]]
                    opts.append(Option(f"{_state_option(table, ra).text}>"
                                       f"{_state_option(table, rb).text}", (int(ra), int(rb))))
                    value.append(prog[idx[b]] - prog[idx[a]])
                    owner.append(v)
        value, owner = np.array(value), np.array(owner)
    else:
        raise DataError(f"kind must be states or transitions, got {kind!r}")
    i, j = np.nonzero((value[:, None] - value[None, :] >= min_gap)
                      & (owner[:, None] != owner[None, :]))
    return [Decision(f"{kind[0]}{n + 1}", opts[a], opts[b], 1.0, 0.0, 0)
            for n, (a, b) in enumerate(zip(i, j))]


def _signed_rows(decisions, table_rows):
    """Sparse (n, n_rows) matrix M with M @ (anything per row) = score_a - score_b."""
    import scipy.sparse as sp

    r, c, v = [], [], []
    for k, d in enumerate(decisions):
        for option, sign in ((d.a, 1.0), (d.b, -1.0)):
            ends = ((option.rows[1], sign), (option.rows[0], -sign)) if option.is_transition \
                else ((option.rows[0], sign),)
            for row, s in ends:
                r.append(k)
                c.append(row)
                v.append(s)
    return sp.csr_matrix((v, (r, c)), shape=(len(decisions), table_rows))


def score_decisions(model, table, decisions, M=None):
    """Arrays (score_a - score_b, tie tolerance) of the model over ``decisions``;
    ``M`` is ``_signed_rows`` of them when the caller reuses it over many models."""
    M = _signed_rows(decisions, len(table)) if M is None else M
    diff = M @ np.atleast_1d(model.utility(table))
    return diff, model.tie_tolerance(M @ model.features(table))


def outcomes(diff, tol, human):
    """Per decision "agree", "disagree" or "tie" (the model's), from the model's score
    differences, its tolerances and the humans' signed strengths."""
    model = np.where(np.abs(diff) <= tol, 0, np.sign(diff))
    out = np.where(model == np.sign(human), "agree", "disagree")
    return np.where(model == 0, "tie", out)


def compare(model, table, decisions):
    """Per decision: model and human choice, agreement, both strengths in [-1, 1], the
    tie tolerance; totals with model ties counted apart."""
    u = np.atleast_1d(model.utility(table))
    sa_sb = [(_score(u, d.a), _score(u, d.b)) for d in decisions]
    diff, tol = score_decisions(model, table, decisions)
    human = np.array([(d.votes_a - d.votes_b) / (d.votes_a + d.votes_b) for d in decisions])
    outcome = outcomes(diff, tol, human)
    rows = []
    for d, (sa, sb), x, t, h, o in zip(decisions, sa_sb, diff, tol, human, outcome):
        rows.append({
            "decision": d.name, "option_a": d.a.text, "option_b": d.b.text,
            "score_a": sa, "score_b": sb, "tie_tolerance": float(t),
            "model_choice": "tie" if o == "tie" else ("a" if x > 0 else "b"),
            "human_majority": "tie" if h == 0 else ("a" if h > 0 else "b"),
            "agree": None if o == "tie" else bool(o == "agree"),
            "model_strength": float(np.tanh(x / 2.0)), "human_strength": float(h),
        })
    return {"decisions": rows, "n_decisions": len(rows),
            "n_agree": int(np.sum(outcome == "agree")),
            "n_disagree": int(np.sum(outcome == "disagree")),
            "n_model_ties": int(np.sum(outcome == "tie")),
            "n_human_ties": int(np.sum(human == 0))}


def _score(u, option):
    rows = option.rows
    return float(u[rows[0]] if not option.is_transition else u[rows[1]] - u[rows[0]])


def _curve_fit(shared, unit):
    """Agreements and model ties of one refit of ``agreement_curve`` (a unit of work)."""
    model, table, decisions, M, human = shared
    ranking, subset = unit
    m = clone(model).set_params(ranking=ranking).fit(table, subset)
    o = outcomes(*score_decisions(m, table, decisions, M), human)
    return int(np.sum(o == "agree")), int(np.sum(o == "tie"))


def agreement_curve(model, table, decisions, n_max, draws=10, seed=0,
                    rankings=("sparse", "dense"), progress=True, runner=None):
    """Refit on ``draws`` random subsets of n of the model's training videos (n = 1..n_max;
    one subset when n is all of them) for each ranking; per n the agreements, model ties,
    and their median, min and max. The refits run on ``runner`` (a
    :class:`deductive_fold.parallel.Runner`; None: in this process), with the same subsets
    and results either way."""
    from ..parallel import Runner

    train = list(model.train_videos_)
    n_max = min(int(n_max), len(train))
    if n_max < 1:
        raise DataError("--curve needs N >= 1")
    if draws < 1:
        raise DataError("--draws needs at least 1 draw per size")
    rng = np.random.default_rng(seed)
    M = _signed_rows(decisions, len(table))
    human = np.array([(d.votes_a - d.votes_b) / (d.votes_a + d.votes_b) for d in decisions])
    sizes = [(n, [train] if n == len(train) else
              [sorted(rng.choice(train, n, replace=False).tolist()) for _ in range(draws)])
             for n in range(1, n_max + 1)]
    units = [(ranking, sub) for _, subsets in sizes for ranking in rankings
             for sub in subsets]
    names = [f"n={n} {ranking} subset {j + 1}" for n, subsets in sizes for ranking in rankings
             for j in range(len(subsets))]
    fits = iter((runner or Runner()).map(
        _curve_fit, units, names=names, desc="agreement curve", unit="fit", progress=progress,
        strict=True, shared=(model, table, decisions, M, human)).results)
    curve = []
    for n, subsets in sizes:
        row = {"n_videos": n, "subsets": subsets}
        for ranking in rankings:
            agree, ties = zip(*[next(fits) for _ in subsets])
            row[ranking] = {"agree": list(agree), "model_ties": list(ties),
                            "median": float(np.median(agree)), "min": int(min(agree)),
                            "max": int(max(agree))}
        curve.append(row)
    return {"n_decisions": len(decisions), "rankings": list(rankings), "draws": draws,
            "seed": seed, "curve": curve}
