"""The old (private) home of :mod:`workbench.controllers.linear_part`, kept for code that
imports it from here."""
from .linear_part import N_LIN_MEAS, LinearPart, matrices

__all__ = ["matrices", "LinearPart", "N_LIN_MEAS"]
