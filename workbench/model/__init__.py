"""The numeric model: valve, hybrid friction, integrator, plant, operating points, steady sliding.

Everything here is generated from, or checked against, the symbolic derivation
(:mod:`workbench.symbolic`, through :mod:`workbench.codegen`): the state vector's names and
length, the parameter indices and the friction-mode codes come from the generated model.
"""
from __future__ import annotations

from .accuracy import LAW_V_MAX, law_substeps
from .operating import OperatingPoint, operating_point
from .plant import (BAND, DEFAULT_NSUB, ENDSTOP, MODE_NAMES, SLIP, STATE_NAMES, STICK, Plant,
                    advance, check_state, classify)
from .steady import static_friction
from .valve import U_CENTRE, U_MAX, U_MIN

__all__ = ["Plant", "OperatingPoint", "operating_point", "MODE_NAMES", "STATE_NAMES", "STICK",
           "BAND", "SLIP", "ENDSTOP", "DEFAULT_NSUB", "advance", "classify", "check_state",
           "U_MIN", "U_CENTRE", "U_MAX", "law_substeps", "LAW_V_MAX", "static_friction"]
