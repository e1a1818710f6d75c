"""Typed errors of seiko-drake. Catch :class:`SeikoError` to handle any of them.

Which one is raised says whose mistake it is:

* :class:`ConfigError`: a configuration (scenario file, ``--set`` override, config
  dataclass, robot description) is wrong. Raised while loading or building, before any
  simulation step; the message names the file or the field.
* :class:`InputError`: a value arriving *at run time* is wrong: a System's input port, a
  command or a sensor signal read in a periodic update (non-finite, wrong size, unknown
  effector). The configuration was accepted; what the Diagram fed the System at some tick
  was not. The message names the input.
* :class:`ModelError`: the robot model cannot be built.
* :class:`QpFailure`: a QP could not be solved.

``ConfigError`` and ``InputError`` are both ``ValueError`` (so code that caught
``ValueError`` keeps working), but neither is a subclass of the other.
"""


class SeikoError(Exception):
    """Base class of every error this library raises on purpose."""


class ConfigError(SeikoError, ValueError):
    """A configuration file or value is wrong; the message names the field."""


class InputError(SeikoError, ValueError):
    """A run-time input (input port, command, sensor signal) is wrong at some tick; the
    message names the input. Distinct from :class:`ConfigError`: the configuration was
    valid, the value the System received while simulating is not."""


class ModelError(SeikoError, RuntimeError):
    """The robot model cannot be built (missing package, file, link or joint)."""


class QpFailure(SeikoError, RuntimeError):
    """A QP could not be solved; carries the solver status."""

    def __init__(self, message: str, status: str = "unknown"):
        super().__init__(message)
        self.status = status


__all__ = ["SeikoError", "ConfigError", "InputError", "ModelError", "QpFailure"]
