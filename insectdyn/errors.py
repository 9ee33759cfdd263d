"""Exceptions raised by insectdyn.

Every error names the offending field and, where there is one, the allowed range, so that the
command line can print it as one line (see :mod:`insectdyn.cli`).
"""


class InsectdynError(Exception):
    """Base class of every error insectdyn raises on purpose."""


class ParameterError(InsectdynError, ValueError):
    """An invalid parameter file, URDF, kinematics or option."""


class ConvergenceError(InsectdynError, RuntimeError):
    """A solver diverged or did not converge; the message carries the residual."""
