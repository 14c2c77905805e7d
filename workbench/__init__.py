"""workbench: position control of a pneumatic rodless-cylinder servo (Zhang et al.).

SI units inside, absolute pressures. ``docs/model.md`` documents the model and its reading of
the paper.
"""
from ._startup import guard as _guard_command_start

_guard_command_start()                  # Ctrl-C while the `workbench` command starts

from ._version import __version__  # noqa: E402

from ._numba_cache import configure as _configure_numba_cache  # noqa: E402

_configure_numba_cache()

from . import reference  # noqa: E402
from .controllers import (ADRC, AdaptiveFriction, BandHold, CentreInverse,  # noqa: E402
                          CompiledController, ExtendedStateObserver, ForceCascade,
                          FrictionFeedForward, IncrementalPID, InPositionHold, Layout, OpenLoop,
                          PositionalPID, RBFNetwork, RBFTunedPID, SlidingMode, StateFeedback,
                          position_only)
from .errors import SimulationError  # noqa: E402
from .model import OperatingPoint, Plant, operating_point  # noqa: E402
from .params import ERRATA_FIELDS, ParameterError, ServoParams  # noqa: E402
from .simulate import (PressureSensor, SensorModel, Sensors, SimulationResult,  # noqa: E402
                       read_csv, simulate)

__all__ = ["ServoParams", "ParameterError", "ERRATA_FIELDS", "ModelOptions", "SimulationError",
           "symbolic",
           "reference", "Plant", "operating_point", "OperatingPoint", "IncrementalPID",
           "OpenLoop", "RBFNetwork", "RBFTunedPID", "PositionalPID", "StateFeedback",
           "ForceCascade", "SlidingMode", "ADRC", "CentreInverse", "FrictionFeedForward",
           "InPositionHold", "AdaptiveFriction", "BandHold", "ExtendedStateObserver", "design",
           "CompiledController", "Layout", "position_only", "Sensors", "PressureSensor",
           "simulate", "SimulationResult", "read_csv", "estimation", "SensorModel",
           "VelocityEstimator", "linear", "linearize", "metrics", "calibration",
           "identification", "ensemble", "Grid", "MonteCarlo", "Cases", "Outputs",
           "run_ensemble", "export", "__version__"]

# Heavy parts (sympy, filterpy/scipy.stats, python-control) load on first use, so that
# `import workbench` stays quick for simulation work.
_LAZY = {
    "ModelOptions": ("workbench.options", "ModelOptions"),
    "symbolic": ("workbench.symbolic", None),
    "estimation": ("workbench.estimation", None),
    "linear": ("workbench.linear", None),
    "VelocityEstimator": ("workbench.estimation", "VelocityEstimator"),
    "linearize": ("workbench.linear", "linearize"),
    "metrics": ("workbench.metrics", None),
    "calibration": ("workbench.calibration", None),
    "identification": ("workbench.identification", None),
    "design": ("workbench.design", None),
    "ensemble": ("workbench.ensemble", None),
    "export": ("workbench.export", None),
    "Grid": ("workbench.ensemble", "Grid"),
    "MonteCarlo": ("workbench.ensemble", "MonteCarlo"),
    "Cases": ("workbench.ensemble", "Cases"),
    "Outputs": ("workbench.ensemble", "Outputs"),
    "run_ensemble": ("workbench.ensemble", "run_ensemble"),
}


def __getattr__(name):
    if name in _LAZY:
        import importlib
        mod_name, attr = _LAZY[name]
        mod = importlib.import_module(mod_name)
        value = mod if attr is None else getattr(mod, attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'workbench' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
