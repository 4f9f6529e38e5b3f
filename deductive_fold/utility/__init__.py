"""WHY: the utility learned from ranked demonstration states (paper section 3).

U(pg) = sum_j lambda_j(f_j(pg)), one piecewise-linear lambda per normalised fluent, fitted
by a max-margin ranking problem with slack; relevant fluents chosen by ranking pursuit.
"""

from .evaluator import UtilityEvaluator  # noqa: F401
from .model import UtilityModel, load_utility  # noqa: F401
from .pairs import ranking_pairs  # noqa: F401
from .pursuit import ranking_pursuit  # noqa: F401
