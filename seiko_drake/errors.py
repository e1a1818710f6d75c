"""Typed errors of seiko-drake. Catch :class:`SeikoError` to handle any of them."""


class SeikoError(Exception):
    """Base class of every error this library raises on purpose."""


class ConfigError(SeikoError, ValueError):
    """A configuration file or value is wrong; the message names the field."""


class ModelError(SeikoError, RuntimeError):
    """The robot model cannot be built (missing package, file, link or joint)."""


class QpFailure(SeikoError, RuntimeError):
    """A QP could not be solved; carries the solver status."""

    def __init__(self, message: str, status: str = "unknown"):
        super().__init__(message)
        self.status = status


class InputError(SeikoError, ValueError):
    """A run-time input is unusable (e.g. a non-finite command or measurement reaching a
    SEIKO core); configuration errors are :class:`ConfigError`."""
