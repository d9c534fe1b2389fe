"""reduction: components -> system -> modes -> reduced model -> response.

The Python API in brief (see the README)::

    from reduction import read_system, run_study, open_reduced
    study = run_study(read_system("system.toml"))
    model = study.models["epa-component"]          # or open_reduced("out")["epa-component"]
    rs = model.at(clock=75)                        # the reduced system at any configuration
    rs.frequencies_hz, rs.gain("gyro_z", "bearing_torque"), rs.state_space(outputs="velocity")
"""

import importlib

# name -> module: imported when first used (PEP 562), so that ``epa modes`` on a component does
# not pay for the study layer's imports (scipy.signal alone is 0.6 s)
_API = {"open_reduced": "export", "read_system": "io", "ReducedModel": "model",
        "ReducedSystem": "model", "write_outputs": "report", "Settings": "settings",
        "settings_of": "settings", "Study": "study", "run_study": "study"}

__all__ = list(_API)


def __getattr__(name: str):
    if name in _API:
        value = getattr(importlib.import_module(f".{_API[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_API])
