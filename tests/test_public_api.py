"""The package's public API: every name of seiko_drake.__all__ resolves, lazily."""
import subprocess
import sys

import seiko_drake


def test_every_name_in_all_resolves():
    assert len(set(seiko_drake.__all__)) == len(seiko_drake.__all__)
    for name in seiko_drake.__all__:
        value = getattr(seiko_drake, name)
        assert value is not None, name
        if name != "__version__":
            assert getattr(value, "__name__", name) == name, name
    for name in ("RetargetingConfig", "ControllerConfig", "WrenchFilterConfig",
                 "AdmittanceConfig", "SeikoRetargeting", "SeikoController", "ReadModel",
                 "ComplementaryWrenchFilter", "EffectorAdmittance", "add_seiko_pipeline",
                 "Scenario", "load_scenario", "run_scenario", "InputError", "ConfigError"):
        assert name in seiko_drake.__all__, name
    assert set(seiko_drake.__all__) <= set(dir(seiko_drake))


def test_star_import_and_identity():
    ns: dict = {}
    exec("from seiko_drake import *", ns)
    from seiko_drake.scenario import load_scenario
    from seiko_drake.systems.controller import SeikoController
    assert ns["load_scenario"] is load_scenario and ns["SeikoController"] is SeikoController


def test_unknown_name_is_an_attribute_error():
    try:
        seiko_drake.no_such_name  # noqa: B018
    except AttributeError as e:
        assert "no_such_name" in str(e)
    else:
        raise AssertionError("expected AttributeError")


def test_import_is_lazy():
    """import seiko_drake loads neither pydrake nor numba (the kernels load on first use)."""
    code = ("import sys, seiko_drake; seiko_drake.InputError; seiko_drake.__version__; "
            "print(sorted(m for m in ('numba', 'pydrake', 'seiko_drake.compiled') "
            "if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"
