"""Every module of the package imports with only what the project installs."""
import importlib
import pkgutil

import seiko_drake


def test_every_module_imports():
    names = [m.name for m in pkgutil.walk_packages(seiko_drake.__path__, "seiko_drake.")]
    assert "seiko_drake.station" in names and "seiko_drake.cli" in names
    for name in names:
        importlib.import_module(name)


def test_models_are_packaged():
    from seiko_drake.robot import default_robot_file
    assert default_robot_file().is_file()
