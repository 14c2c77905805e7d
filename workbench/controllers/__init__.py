"""Controllers and the protocol they follow (:mod:`workbench.controllers.base`): the paper's
incremental PID (Eq. 38) and RBF-network-tuned PID (Eqs. 39-58), open-loop schedules, and the
designed controllers (positional PID with anti-windup, PVA + I state feedback, force cascade,
sliding mode, active disturbance rejection) with their composable compensators (among them
the adaptive friction levels and the band hold) and the compiled observers."""
from .adaptive import AdaptiveFriction, BandHold
from .adrc import ADRC
from .base import (MEAS_NAMES, N_MEAS, PA, PB, PS, Y, CompiledController, Layout,
                   position_only)
from .compensators import CentreInverse, FrictionFeedForward, InPositionHold
from .force_cascade import ForceCascade
from .observer import ExtendedStateObserver, VelocityObserver
from .openloop import OpenLoop
from .pid import IncrementalPID
from .positional_pid import PositionalPID
from .rbf import RBFTunedPID
from .rbf_network import RBFNetwork
from .sliding_mode import SlidingMode
from .state_feedback import StateFeedback

__all__ = ["CompiledController", "Layout", "position_only", "MEAS_NAMES", "N_MEAS", "Y", "PA",
           "PB", "PS", "OpenLoop", "IncrementalPID", "RBFNetwork", "RBFTunedPID",
           "PositionalPID", "StateFeedback", "ForceCascade", "SlidingMode", "CentreInverse",
           "FrictionFeedForward", "InPositionHold", "VelocityObserver", "ExtendedStateObserver",
           "ADRC", "AdaptiveFriction", "BandHold"]
