"""UtilityEvaluator: a fitted UtilityModel's U and lambdas for many states at once.

    evaluate = model.evaluator(space.fluent_names)   # states in the space's column order
    evaluate(X)                                      # U of each row of X, (N,)
    evaluate.contributions(X)                        # lambda_j of each row, (N, n_fluents)

A search calls U millions of times on states it made itself, so the evaluator skips what
``UtilityModel.utility`` does for a user's input (tables, dicts, shape and NaN checks) and
the fluents whose lambda is identically zero (ranking pursuit leaves the unchosen ones at
0: adding zeros would not change the sum). It reads the model's own normalisation, knots,
values and extrapolation, so it is the model's U, not a second implementation of it (a test
checks every kind against ``utility`` and ``contributions``).
"""

import numpy as np

from ..errors import ModelError
from . import basis


class UtilityEvaluator:
    """U and lambda_j of states whose columns are ``fluent_names`` (see the module
    docstring). The states must be finite floats; nothing is checked."""

    def __init__(self, model, fluent_names=None):
        model._check_fitted()
        own = list(model.fluent_names_)
        names = own if fluent_names is None else list(fluent_names)
        missing = [n for n in own if n not in names]
        if missing:
            raise ModelError(f"the utility needs fluents {missing}, which the states lack "
                             f"(their columns are {', '.join(map(str, names))})")
        self.fluent_names = names
        self.model_fluent_names = own
        self.columns = [names.index(n) for n in own]      # state column of each model fluent
        self.extrapolate = bool(model.extrapolate_)
        self._lambdas = [(col, lo, hi, t, v) for col, lo, hi, t, v in
                         zip(self.columns, model.lo_, model.hi_, model.knots_, model.values_)]
        self._terms = [term for term in self._lambdas if np.any(term[4] != 0)]

    def _lambda(self, X, term):
        col, lo, hi, t, v = term
        return basis.evaluate_lambda((X[:, col] - lo) / (hi - lo), t, v, self.extrapolate)

    def utility(self, X):
        """U of each state, (N,)."""
        X = np.atleast_2d(np.asarray(X, float))
        out = np.zeros(len(X))
        for term in self._terms:
            out = out + self._lambda(X, term)
        return out

    __call__ = utility

    def contributions(self, X):
        """lambda_j of each state, (N, n_fluents) in the model's fluent order."""
        X = np.atleast_2d(np.asarray(X, float))
        if not self._lambdas:
            return np.zeros((len(X), 0))
        return np.column_stack([self._lambda(X, term) for term in self._lambdas])
