"""The project's exception family: one base class, subclasses that carry data."""

from __future__ import annotations


class MobmanError(Exception):
    """Base class of every error this package raises on purpose."""


class ParameterError(MobmanError, ValueError):
    """A parameter (of a robot, a scenario, a controller, ...) is missing, unknown or out of range.

    Attributes:
        field: name of the offending field.
        value: the value that was given (``None`` when the field is missing).
        allowed: human-readable allowed range or set, e.g. ``"> 0"`` or ``"one of pd, gpi"``.
    """

    def __init__(self, field: str, value: object, allowed: str, hint: str = "") -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        self.hint = hint
        message = f"{field} = {value!r} is not allowed: expected {allowed}"
        if hint:
            message += f" ({hint})"
        super().__init__(message)

    def __reduce__(self):  # picklable with its fields (errors cross Dask's process boundary)
        return type(self), (self.field, self.value, self.allowed, self.hint)


class UrdfError(MobmanError, ValueError):
    """A URDF file or string cannot be turned into a model; the message says where and why."""


class DivergenceError(MobmanError, RuntimeError):
    """A simulation produced a non-finite or runaway state.

    Attributes:
        time: simulation time [s] at which the divergence was detected.
        axis: name of the first offending axis (e.g. ``"q2"``).
        value: the offending value.
        result: the run up to the divergence (a :class:`~mobman_pin.results.result.Result`),
            when the simulator had one.
    """

    def __init__(self, time: float, axis: str, value: float, what: str = "state",
                 advice: str = "reduce the control period, soften the gains or check the "
                               "reference") -> None:
        self.time = time
        self.axis = axis
        self.value = value
        self.what = what
        self.advice = advice
        self.result = None
        super().__init__(
            f"simulation diverged at t = {time:.4f} s: {what} of axis {axis} is {value!r}; "
            f"{advice}"
        )

    def __reduce__(self):  # picklable with its fields; the partial result stays behind
        return type(self), (self.time, self.axis, self.value, self.what, self.advice)


class SingularConfigurationError(MobmanError, ArithmeticError):
    """The Jacobian is (numerically) rank deficient where a full-rank one is needed.

    Attributes:
        sigma_min: smallest singular value found. tol: the threshold it fell below.
    """

    def __init__(self, sigma_min: float, tol: float) -> None:
        self.sigma_min = sigma_min
        self.tol = tol
        super().__init__(
            f"the Jacobian is singular here (smallest singular value {sigma_min:.3g} < {tol:.3g});"
            " use the damped pseudoinverse (mobman_pin.robot.kinematics.damped_pinv)"
        )


class ViewerError(MobmanError, RuntimeError):
    """The meshcat server could not be started or did not answer in time; the message says why."""


class UserCodeError(ParameterError):
    """The user's own code raised: a controller's module while it was imported, its
    constructor, ``reset`` or ``compute``. The message names the class, the method and the
    line; the original exception is the ``__cause__`` (``mobman --debug`` prints it)."""


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a run between two chunks of ticks (:func:`~mobman_pin.sim.loop.simulate`).

    Attributes:
        time: the last tick run [s]. result: the run up to it (a
            :class:`~mobman_pin.results.result.Result`).
    """

    def __init__(self, time: float, result: object) -> None:
        self.time = time
        self.result = result
        super().__init__(f"interrupted at t = {time:.4f} s")
