"""The project's own error types. The CLI turns each into one line and exit code 2."""


class DeductiveFoldError(Exception):
    """Base class of expected, user-facing failures (bad input, unreachable goal ...)."""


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
    ``GroundingError.KINDS``; the message is one line, ``"<kind>: <what and where>"``."""

    KINDS = ("unreachable grasp", "IK failure", "no collision-free path", "time-out")

    def __init__(self, kind, message):
        if kind not in self.KINDS:
            raise ValueError(f"unknown grounding failure kind {kind!r}")
        self.kind = kind
        self.detail = " ".join(str(message).split())
        super().__init__(f"{kind}: {self.detail}")
