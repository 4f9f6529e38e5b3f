"""Ranking pursuit: choose the relevant fluents greedily (paper section 3).

Start with no fluent (every pair is a violation: U is constant). At each step fit the
max-margin utility with each remaining fluent added, and keep the one whose model leaves
the fewest violated training pairs (ties: lower objective). Stop when the best addition
removes fewer than ``tol`` * n_pairs violations (at least one), when no violation is
left, or at ``max_fluents``. The trace records, per step, the violations after it and the
runners-up (every candidate's violations); the stop record says why pursuit ended and, if
a candidate was refused, which one and what it would have removed.
"""

import numpy as np
import scipy.sparse as sp

from ..progress import progress
from .solvers import solve_ranking_svm


def _violations(D, d):
    return int(np.sum(D @ d <= 1e-12))


def ranking_pursuit(blocks, names, C=1.0, tol=0.01, max_fluents=None, solver="liblinear",
                    solver_tol=1e-6, seed=0, penalties=None):
    """Return (selected names in pursuit order, trace of dicts per step, stop record).

    ``penalties`` are the smoothness rows of each fluent's increments (or None)."""
    n_pairs = blocks[0].shape[0] if blocks else 0
    max_fluents = len(names) if max_fluents is None else min(int(max_fluents), len(names))
    need = max(1, int(np.ceil(tol * n_pairs)))
    selected, trace = [], []
    current = n_pairs
    stop = {"reason": "every fluent chosen", "need": need}
    m = len(names)
    most = sum(m - s for s in range(max_fluents))    # fits if pursuit never stops early
    with progress(total=most, desc="ranking pursuit", unit="fit") as bar:
        while True:
            if current == 0:
                stop = {"reason": "no violated pair left", "need": need}
                break
            if len(selected) >= max_fluents:
                stop = {"reason": f"max_fluents = {max_fluents} reached", "need": need}
                break
            candidates = []
            for j, name in enumerate(names):
                if name in selected:
                    continue
                cols = [names.index(s) for s in selected] + [j]
                D = sp.hstack([blocks[c] for c in cols], format="csr")
                P = None if penalties is None else sp.block_diag([penalties[c] for c in cols],
                                                                 format="csr")
                d, info = solve_ranking_svm(D, C=C, solver=solver, tol=solver_tol, seed=seed, P=P,
                                            certify=False)
                bar.update(1)
                candidates.append((_violations(D, d), info["objective"], j))
            candidates.sort()
            violations, obj, j = candidates[0]
            runners = [{"fluent": names[c], "violations": v} for v, _, c in candidates]
            if current - violations < need:
                stop = {"reason": "the best next fluent removes fewer violations than needed",
                        "need": need, "fluent": names[j], "violations": violations,
                        "removed": current - violations, "candidates": runners}
                break
            selected.append(names[j])
            current = violations
            trace.append({"step": len(selected), "fluent": names[j], "violations": violations,
                          "n_pairs": n_pairs, "objective": obj, "candidates": runners})
    return selected, trace, stop
