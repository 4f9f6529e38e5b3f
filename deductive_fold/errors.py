"""The project's own error types and the exit codes of the command line.

Each expected failure raises one of these types; the CLI prints it as one line and exits
with the type's ``exit_code``. The codes have one meaning each, listed in ``EXIT_CODES``
(the README and ``deductive-fold --help`` print this table):
"""

EXIT_OK = 0           # done
EXIT_FAILURE = 1      # an unexpected failure (a bug: the traceback is printed)
EXIT_USAGE = 2        # usage or input error: a bad option, file or value (argparse's too)
EXIT_NO_PLAN = 3      # no plan exists: unsolvable, goal unreachable, nothing applicable
EXIT_TIMEOUT = 4      # a time limit ran out before an answer (the best so far is kept)
EXIT_PARTIAL = 5      # done in part: some units (recordings, demonstrations) failed, listed
EXIT_INTERRUPTED = 130  # interrupted (Ctrl-C; 128 + n for signal n); nothing half-written kept

EXIT_CODES = {
    EXIT_OK: "done",
    EXIT_FAILURE: "unexpected failure (a bug; a traceback is printed)",
    EXIT_USAGE: "usage or input error: a bad option, file or value",
    EXIT_NO_PLAN: "no plan exists: the task is unsolvable, its goal unreachable or no "
                  "operator applies",
    EXIT_TIMEOUT: "a time limit ran out before an answer (the best result so far is written)",
    EXIT_PARTIAL: "done in part: some recordings or demonstrations failed (each named); what "
                  "succeeded is written (--strict: nothing is)",
    EXIT_INTERRUPTED: "interrupted by Ctrl-C (SIGTERM gives 143, SIGHUP 129: 128 + the "
                      "signal's number); nothing half-written is kept",
}


class DeductiveFoldError(Exception):
    """Base class of expected, user-facing failures (bad input, unreachable goal ...)."""

    exit_code = EXIT_USAGE


class DataError(DeductiveFoldError, ValueError):
    """A data file or value is malformed. The message names the file and line."""

    def __init__(self, message, path=None, line=None):
        self.path = str(path) if path is not None else None
        self.line = line
        self.message = message      # without the file and line
        where = ""
        if self.path is not None:
            where = self.path + (f":{line}" if line is not None else "") + ": "
        super().__init__(where + message)


class SchemaError(DataError):
    """An artifact (JSON model, plan ...) has the wrong schema or version."""


class ModelError(DeductiveFoldError):
    """A model cannot be fitted or used as asked (e.g. not fitted, unknown fluent)."""


class GroundingError(DeductiveFoldError):
    """A plan step cannot be grounded on the robot. ``kind`` says why: one of
    ``GroundingError.KINDS``; the message is one line, ``"<kind>: <what and where>"``.
    No motion exists for the step (exit code 3), or, for a time-out, none was found in
    time (4)."""

    KINDS = ("unreachable grasp", "IK failure", "no collision-free path", "time-out")

    def __init__(self, kind, message):
        if kind not in self.KINDS:
            raise ValueError(f"unknown grounding failure kind {kind!r}")
        self.kind = kind
        self.exit_code = EXIT_TIMEOUT if kind == "time-out" else EXIT_NO_PLAN
        self.detail = " ".join(str(message).split())
        super().__init__(f"{kind}: {self.detail}")


class NoPlanError(DeductiveFoldError):
    """No plan exists for the task as given: it is unsolvable, its goal cannot be reached,
    or no operator applies. Not an input error: the input was fine, the answer is "no"."""

    exit_code = EXIT_NO_PLAN


class TimeLimitError(DeductiveFoldError):
    """A time limit ran out before an answer was found."""

    exit_code = EXIT_TIMEOUT


class CheckFailed(DeductiveFoldError):
    """An internal check of a result failed (e.g. a plan does not validate in its own
    problem): not the user's input, a fault of the program."""

    exit_code = EXIT_FAILURE
