"""reduction: components -> system -> modes -> reduced model -> response.

The Python API in brief (see the README)::

    from reduction import read_system, run_study, open_reduced
    study = run_study(read_system("system.toml"))
    model = study.models["epa-component"]          # or open_reduced("out")["epa-component"]
    rs = model.at(clock=75)                        # the reduced system at any configuration
    rs.frequencies_hz, rs.gain("gyro_z", "bearing_torque"), rs.state_space(outputs="velocity")
"""

import importlib
import os

# Idle threads spin: OpenBLAS's (numpy's, scipy's) for 2^28 cycles after a call, Intel OpenMP's
# (MKL's) for 200 ms, each on sched_yield. Beside the component solves' threads on 2 cores that
# was a third of a `medium` run's CPU time (47 s of system time in 80 s, 3.4 million context
# switches); sleeping at once cut it to 12 s and the wall time by 5-7% (README, Benchmarks).
# Both libraries read these once, when they load: set before numpy is imported (the command
# line and `import reduction` first); a value the user set wins. No result changes: the work
# each thread does is the same.
IDLE_THREADS = {"OPENBLAS_THREAD_TIMEOUT": "4", "KMP_BLOCKTIME": "0"}
for _name, _value in IDLE_THREADS.items():
    os.environ.setdefault(_name, _value)

# name -> module: imported when first used (PEP 562), so that ``epa modes`` on a component does
# not pay for the study layer's imports (scipy.signal alone is 0.6 s)
_API = {"open_reduced": "export", "read_system": "io", "ReducedModel": "model",
        "ReducedSystem": "model", "write_outputs": "report", "Settings": "settings",
        "settings_of": "settings", "Study": "study", "run_study": "study",
        "run_studies": "study"}

__all__ = list(_API)


def __getattr__(name: str):
    if name in _API:
        value = getattr(importlib.import_module(f".{_API[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_API])
