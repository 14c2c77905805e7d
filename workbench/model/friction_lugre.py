"""The LuGre law's module under its earlier path (kept for code written against it).

The law lives in :mod:`workbench.model.friction.lugre` (one module per friction law,
:mod:`workbench.model.friction`); this module re-exports its public names.
"""
from .friction.lugre import (LAW, RK4_REAL_LIMIT, SUBSTEP_MARGIN, LuGre,  # noqa: F401
                             SubstepWarning, check_substep, lugre_nsub)

__all__ = ["lugre_nsub", "check_substep", "SubstepWarning", "RK4_REAL_LIMIT",
           "SUBSTEP_MARGIN", "LuGre", "LAW"]
