"""Design helpers beside the simulator: frozen-gain loop analysis (:mod:`~.loop`), state-feedback
design from targets (:mod:`~.statefb`), tuning on the nonlinear model (:mod:`~.tune`) and the
tuned presets (:mod:`~.presets`), and the design targets against the rig's own valve limit
(:mod:`~.targets`)."""
from .loop import LoopAnalysis, MarginCheck, loop_analysis
from .statefb import augmented, design_model, lqr, place
from .targets import (RELATIVE_TARGETS, ValveLimit, edge_targets, relative_targets,
                      valve_limit)
from .tune import Cost, TuneResult, pulse_objective, serial, tune

__all__ = ["LoopAnalysis", "MarginCheck", "loop_analysis", "design_model", "augmented", "lqr",
           "place", "tune", "TuneResult", "pulse_objective", "serial", "Cost", "valve_limit",
           "ValveLimit", "RELATIVE_TARGETS", "edge_targets", "relative_targets"]
