"""Frozen-gain analysis of a designed controller: margins at the plant input and closed-loop
poles on the linearized plant.

The analysis is :mod:`workbench.linear.controller_loop`'s, the one loop analysis of every controller with
a linear part (:class:`workbench.controllers.LinearPart`: the incremental PID and the designed
controllers); this module keeps the names where the design helpers first had them (the same
objects, the same numbers).

Examples
--------
>>> import workbench as wb
>>> loop_analysis is wb.linear.loop_analysis      # its examples: workbench.linear.controller_loop
True
"""
from __future__ import annotations

from ..linear.controller_loop import (GM_MIN_DB, PM_MIN_DEG, Y0_DEFAULT, LoopAnalysis,
                                      MarginCheck, loop_analysis, plant_with_force)

__all__ = ["LoopAnalysis", "loop_analysis", "MarginCheck", "plant_with_force", "GM_MIN_DB",
           "PM_MIN_DEG", "Y0_DEFAULT"]
