"""HOW: operators learned from the fluent changes of demonstrations (paper section 4).

Transitions between consecutive key frames are clustered (scikit-learn, no labels) into
operators; each has a relevant-fluent mask W, a representative example pg_u, a precondition
cost, probability and region, and an effect (mean dF and its spread).
"""

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    ".learner": ["OperatorLearner", "learn_operators"],
    ".model": ["FluentScales", "Operator", "OperatorModel", "load_operators"],
    ".transitions": ["Transitions"],
})
