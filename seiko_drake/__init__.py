"""seiko-drake: SEIKO multi-contact whole-body force control for position-controlled
humanoids, on Drake (Rouxel, Ivaldi, Mouret, RA-L 2024).

The public API is listed in ``__all__`` and importable from here, e.g.
``from seiko_drake import load_scenario, run_scenario`` or
``from seiko_drake import add_seiko_pipeline, RetargetingConfig``.

Names are imported lazily (on first access, PEP 562 ``__getattr__``): importing the
configs or the systems loads pydrake and the numba kernels of ``seiko_drake.compiled``
(about 0.8 s with a warm numba cache, minutes on the very first run), while
``import seiko_drake`` alone, the errors and ``__version__`` stay cheap (about 20 ms).
"""
from importlib import import_module
from importlib.metadata import PackageNotFoundError, version

from seiko_drake.errors import ConfigError, InputError, ModelError, QpFailure, SeikoError

try:
    __version__ = version("seiko-drake")
except PackageNotFoundError:  # a source tree that was not pip-installed
    __version__ = "0+unknown"

#: Public name -> module that defines it.
_LAZY = {
    # configs
    "RetargetingConfig": "seiko_drake.retargeting",
    "ControllerConfig": "seiko_drake.controller",
    "CommandFilterConfig": "seiko_drake.filters",
    "PushForceConfig": "seiko_drake.filters",
    "WrenchFilterConfig": "seiko_drake.filters",
    "AdmittanceConfig": "seiko_drake.filters",
    "StationConfig": "seiko_drake.station",
    "PipelineConfig": "seiko_drake.scenario",
    # Drake systems
    "SeikoRetargeting": "seiko_drake.systems.retargeting",
    "SeikoController": "seiko_drake.systems.controller",
    "ReadModel": "seiko_drake.systems.read_model",
    "ComplementaryWrenchFilter": "seiko_drake.systems.wrench_filter",
    "EffectorAdmittance": "seiko_drake.systems.admittance",
    "RobotStation": "seiko_drake.station",
    "make_station": "seiko_drake.station",
    "MujocoStation": "seiko_drake.mujoco_station",
    "MeshcatOperator": "seiko_drake.systems.operator",
    # wiring the pipeline into a DiagramBuilder
    "add_seiko_pipeline": "seiko_drake.pipeline",
    "SeikoPipeline": "seiko_drake.pipeline",
    # scenarios
    "Scenario": "seiko_drake.scenario",
    "load_scenario": "seiko_drake.scenario",
    "build_scenario": "seiko_drake.run",
    "run_scenario": "seiko_drake.run",
    # live teleoperation
    "run_teleop": "seiko_drake.teleop",
    "TeleopConfig": "seiko_drake.teleop",
}

__all__ = ["__version__", "SeikoError", "ConfigError", "InputError", "ModelError",
           "QpFailure", *_LAZY]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'seiko_drake' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value  # later accesses skip __getattr__
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
