"""The planner's expected failures; the CLI prints each as one line and exits with its
``exit_code`` (``errors.EXIT_CODES``: 3 when no plan exists)."""

from unified_planning.exceptions import UPUsageError

from ..errors import DeductiveFoldError, NoPlanError


class NoOperatorsError(NoPlanError):
    """The allowed/forbidden options leave no operator to plan with."""


class NotApplicableError(NoPlanError):
    """None of the available operators applies to the initial state."""


class GoalUnreachable(NoPlanError):
    """An explicit goal cannot be reached; ``plan`` holds the best reachable plan."""

    def __init__(self, message, plan=None):
        super().__init__(message)
        self.plan = plan


class UnsupportedProblem(DeductiveFoldError):
    """A unified-planning Problem is not of the form the fluent-space planners handle."""


class EngineParameterError(DeductiveFoldError, UPUsageError):
    """A planner engine was made with an unknown or malformed param (raised by
    ``OneshotPlanner(name=..., params=...)``, before anything is solved)."""
