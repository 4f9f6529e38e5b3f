"""WHY: the utility learned from ranked demonstration states (paper section 3).

U(pg) = sum_j lambda_j(f_j(pg)), one piecewise-linear lambda per normalised fluent, fitted
by a max-margin ranking problem with slack; relevant fluents chosen by ranking pursuit.
"""

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    ".evaluator": ["UtilityEvaluator"],
    ".model": ["UtilityModel", "load_utility"],
    ".pairs": ["ranking_pairs"],
    ".pursuit": ["ranking_pursuit"],
})
