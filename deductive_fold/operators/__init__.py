"""HOW: operators learned from the fluent changes of demonstrations (paper section 4).

Transitions between consecutive key frames are clustered (scikit-learn, no labels) into
operators; each has a relevant-fluent mask W, a representative example pg_u, a precondition
cost, probability and region, and an effect (mean dF and its spread).
"""

from .learner import OperatorLearner, learn_operators  # noqa: F401
from .model import FluentScales, Operator, OperatorModel, load_operators  # noqa: F401
from .transitions import Transitions  # noqa: F401
