"""The relevant-fluent mask W of an operator (paper Definition 6), and the fluents a set of
demonstrations agrees on.

Rule (documented; the defaults are the OperatorLearner's ``agree_tol=0.5``,
``change_tol=1.0``). Fluent j is relevant to operator u when either

- its *start values agree* across u's members: the members' standard deviation of F_start_j
  is at most ``agree_tol`` times the standard deviation of F_start_j over all training
  transitions (the operator needs that fluent in a particular range), or
- its *change defines* u: the members' mean dF_j is at least ``change_tol`` times the
  standard deviation of dF_j over all training transitions, in absolute value (u is the
  operator that moves that fluent).

A fluent that is constant over all training transitions (zero spread) carries no
information and is never relevant. An operator with a single member has zero spread in
every fluent, so every non-constant fluent is relevant to it: one demonstration says nothing
about which fluents may vary, and the safe choice is to require them all.
"""

import numpy as np


def spread_scale(values):
    """Per-fluent standard deviation; 0 marks a constant fluent."""
    values = np.atleast_2d(np.asarray(values, float))
    return values.std(axis=0) if len(values) else np.zeros(values.shape[1])


def agreeing(values, scale, tol):
    """Fluents whose spread over ``values`` is at most ``tol`` times ``scale``."""
    s = spread_scale(values)
    scale = np.asarray(scale, float)
    return (scale > 0) & (s <= tol * scale)


def relevance_mask(member_start, member_delta, start_scale, delta_scale, agree_tol=0.5,
                   change_tol=1.0):
    """(W, agree, change): boolean masks over the fluents, W = agree | change."""
    member_delta = np.atleast_2d(np.asarray(member_delta, float))
    delta_scale = np.asarray(delta_scale, float)
    agree = agreeing(member_start, start_scale, agree_tol)
    change = (delta_scale > 0) & (np.abs(member_delta.mean(axis=0)) >= change_tol * delta_scale)
    return agree | change, agree, change
