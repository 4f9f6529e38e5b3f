"""Ranking pursuit: choose the relevant fluents greedily (paper section 3).

Start with no fluent (every pair is a violation: U is constant). At each step fit the
max-margin utility with each remaining fluent added, and keep the one whose model leaves
the fewest violated training pairs (ties: lower objective). Stop when the best addition
removes fewer than ``tol`` * n_pairs violations (at least one), when no violation is
left, or at ``max_fluents``. The trace records the violations after each step.
"""

import numpy as np
import scipy.sparse as sp

from .solvers import solve_ranking_svm


def _violations(D, d):
    return int(np.sum(D @ d <= 1e-12))


def ranking_pursuit(blocks, names, C=1.0, tol=0.01, max_fluents=None, solver="liblinear",
                    solver_tol=1e-6, seed=0):
    """Return (selected names in pursuit order, trace of dicts per step)."""
    n_pairs = blocks[0].shape[0] if blocks else 0
    max_fluents = len(names) if max_fluents is None else min(int(max_fluents), len(names))
    need = max(1, int(np.ceil(tol * n_pairs)))
    selected, trace = [], []
    current = n_pairs
    while len(selected) < max_fluents and current > 0:
        best = None
        for j, name in enumerate(names):
            if name in selected:
                continue
            cols = [names.index(s) for s in selected] + [j]
            D = sp.hstack([blocks[c] for c in cols], format="csr")
            d, info = solve_ranking_svm(D, C=C, solver=solver, tol=solver_tol, seed=seed)
            cand = (_violations(D, d), info["objective"], j)
            if best is None or cand[:2] < best[:2]:
                best = cand
        violations, obj, j = best
        if current - violations < need:
            break
        selected.append(names[j])
        current = violations
        trace.append({"step": len(selected), "fluent": names[j], "violations": violations,
                      "n_pairs": n_pairs, "objective": obj})
    return selected, trace
