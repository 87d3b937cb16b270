"""Exceptions that the command line maps to exit codes (DESIGN.md: 2 bad input, 1 simulation failure)."""


class BadInput(ValueError):
    """The user asked for something that does not exist or is out of range (exit code 2)."""


class SimulationFailed(RuntimeError):
    """The simulation diverged or hit a safety limit (exit code 1).

    ``status`` is the summary.json status string (``"diverged"``, ``"safety_stop"``, ...).
    """

    def __init__(self, status: str, message: str):
        super().__init__(message)
        self.status = status


class ControllerFault(SimulationFailed):
    """A controller raised, named an actuator it does not have or commanded NaN/inf (exit code 1,
    summary.json status ``controller_error``)."""

    def __init__(self, message: str):
        super().__init__("controller_error", message)


class Interrupted(BaseException):
    """SIGTERM (or SIGINT) arrived: a run ends like a failure, with status ``interrupted``
    (the command line exits 128 + the signal's number)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum
