"""Design helpers beside the simulator: frozen-gain loop analysis (:mod:`~.loop`), state-feedback
design from targets (:mod:`~.statefb`), tuning on the nonlinear model (:mod:`~.tuning`) and the
tuned presets (:mod:`~.presets`), and the design targets against the rig's own valve limit
(:mod:`~.targets`).

The tuning lives in the module :mod:`~.tuning`; ``workbench.design.tune`` is its function
:func:`~.tuning.tune`. (The module was called ``tune`` once, which ``import
workbench.design.tune`` shadowed by the function: ``from workbench.design.tune import ...`` is
still resolved to :mod:`~.tuning` for existing code.)"""
import sys as _sys

from .loop import LoopAnalysis, MarginCheck, loop_analysis
from .statefb import augmented, design_model, lqr, place
from .targets import (RELATIVE_TARGETS, ValveLimit, edge_targets, relative_targets,
                      valve_limit)
from . import tuning as _tuning
from .tuning import Cost, TuneResult, pulse_objective, serial, tune

_sys.modules.setdefault(__name__ + ".tune", _tuning)     # the module's old path (docstring)

__all__ = ["LoopAnalysis", "MarginCheck", "loop_analysis", "design_model", "augmented", "lqr",
           "place", "tune", "TuneResult", "pulse_objective", "serial", "Cost", "valve_limit",
           "ValveLimit", "RELATIVE_TARGETS", "edge_targets", "relative_targets"]
