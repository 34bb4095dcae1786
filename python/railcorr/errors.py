"""Exceptions raised by railcorr.

Every error about user input names the field, the offending value and what is allowed, so that a
message read in a log is enough to fix the input.
"""

from __future__ import annotations


class RailcorrError(Exception):
    """Base class of every railcorr error."""


class ConfigError(RailcorrError, ValueError):
    """Invalid input: a field of a config file, a CLI option or an API argument.

    Attributes
    ----------
    field:
        Dotted name of the offending field, e.g. ``"track.railpad_stiffness_N_m"``.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}")


class ConvergenceError(RailcorrError, RuntimeError):
    """An iterative solver stopped before meeting its tolerance."""

    def __init__(self, solver: str, iterations: int, residual: float, tolerance: float) -> None:
        self.solver = solver
        self.iterations = iterations
        self.residual = residual
        self.tolerance = tolerance
        super().__init__(
            f"{solver} did not converge: {iterations} iterations, residual {residual:.3e} "
            f"(tolerance {tolerance:.3e})"
        )
