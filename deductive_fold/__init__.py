"""deductive-fold: learn why (utility), how (operators) and what (motion) from human
demonstrations of cloth folding, then plan deductively and explain every step.

Follows Shukla, He, Chen and Zhu, "Learning Human Utility from Video Demonstrations for
Deductive Planning in Robotics", CoRL 2017.
"""

__version__ = "0.1.0"

from .errors import DataError, DeductiveFoldError, SchemaError  # noqa: F401


def __getattr__(name):
    # FluentTable brings numpy: imported when first asked for, so that `deductive-fold
    # --version` and `--help` start without it
    if name == "FluentTable":
        from .table import FluentTable
        return FluentTable
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
