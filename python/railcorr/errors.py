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


class OutputError(RailcorrError, OSError):
    """A result, checkpoint or figure could not be written: the disk is full, the folder is
    read-only or not ours. Raised by the atomic writers (:func:`railcorr._io.write_atomic`,
    :func:`railcorr.interaction.results.write_netcdf_atomic`), which never touch the file they
    replace before the new one is complete: the previous version (e.g. a run's last checkpoint)
    is intact.

    Attributes
    ----------
    path:
        The file that was being written.
    errno:
        The operating system's error number (``errno.ENOSPC``, ``EROFS``, ``EACCES`` …).
    reason:
        The condition in words, e.g. ``"no space left on the device (ENOSPC)"``.
    """

    def __init__(self, path: str, errno: int, reason: str, advice: str = "") -> None:
        self.path = path
        self.reason = reason
        text = f"cannot write {path}: {reason}" + (f"; {advice}" if advice else "")
        OSError.__init__(self, errno, text)
        self.filename = path

    def __str__(self) -> str:
        return str(self.strerror)
