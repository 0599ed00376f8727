"""The exit statuses of ``mobman`` (:data:`EXIT_STATUSES`) and which error ends with which
(:func:`exit_status`)."""

from __future__ import annotations

from mobman_pin.errors import DivergenceError, MobmanError, UserCodeError

#: Exit statuses, as ``mobman --help`` lists them.
EXIT_STATUSES = {0: "done", 1: "some sweep or bench pairs failed, or a self-check failed",
                 2: "bad input (one line naming the field and what is allowed)",
                 3: "a run diverged (its time series up to the divergence is kept)",
                 4: "your code raised (a controller's import, constructor, reset or compute)",
                 130: "interrupted (Ctrl-C)"}


def exit_status(exc: MobmanError) -> int:
    """The exit status of an error the package raised on purpose (:data:`EXIT_STATUSES`)."""
    if isinstance(exc, DivergenceError):
        return 3
    return 4 if isinstance(exc, UserCodeError) else 2

