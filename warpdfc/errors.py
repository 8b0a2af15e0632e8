"""Exceptions that the command line turns into exit codes.

`InputError` is bad input (config, CLI, data file): exit 2, one ``error:`` line, nothing run.
`CaseFailure` is a run-time failure of one case (NaN, lost particles, history overflow): the
case is recorded as failed, the other cases go on, and the run exits 1.
"""


class InputError(ValueError):
    """Invalid user input, found before any work is done.

    Args:
        key: the dotted config key, CLI option or file that is wrong (``material.tau0``).
        value: the value given.
        allowed: what would be accepted, in words (``a number >= 0``).
    """

    def __init__(self, key: str, value, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"{key}: got {value!r}; {allowed}")


class CaseFailure(RuntimeError):
    """A case stopped at run time; `step` is the step at which the cause was detected."""

    def __init__(self, reason: str, step: int = -1):
        self.reason, self.step = reason, step
        super().__init__(reason if step < 0 else f"{reason} (step {step})")
