"""deductive-fold: learn why (utility), how (operators) and what (motion) from human
demonstrations of cloth folding, then plan deductively and explain every step.

Follows Shukla, He, Chen and Zhu, "Learning Human Utility from Video Demonstrations for
Deductive Planning in Robotics", CoRL 2017.
"""

__version__ = "0.1.0"

from .errors import DataError, DeductiveFoldError, SchemaError  # noqa: F401
from .table import FluentTable  # noqa: F401
