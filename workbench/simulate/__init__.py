"""Simulation: the closed loop (compiled or Python), its result, the sensors in the loop, and
difference-equation runs.

* :func:`simulate` (:mod:`workbench.simulate.run`) runs the sampled loop; :func:`prepare`
  checks and packs a run without running it; many prepared runs go through one compiled call
  in :func:`workbench.simulate.batch.run_jobs` (the ensembles' batch path);
* :func:`substeps` (:mod:`workbench.model.accuracy`): the substeps an accuracy budget
  needs;
* :class:`SimulationResult` and :func:`read_csv` (:mod:`workbench.simulate.result`);
* :class:`Sensors`, :class:`SensorModel`, :class:`PressureSensor`
  (:mod:`workbench.simulate.sensors`);
* :func:`run_difference_plant` (:mod:`workbench.simulate.difference`) for textbook plants.
"""
from __future__ import annotations

from .difference import DifferenceRun, book_plant, run_difference_plant
from .result import SimulationResult, read_csv
from ..model.accuracy import substeps
from .run import MAX_MEMORY, estimate_memory, prepare, simulate
from .sensors import PressureSensor, SensorModel, Sensors

__all__ = ["simulate", "prepare", "substeps", "SimulationResult", "read_csv", "Sensors", "SensorModel",
           "PressureSensor", "MAX_MEMORY", "estimate_memory", "run_difference_plant",
           "DifferenceRun", "book_plant"]
