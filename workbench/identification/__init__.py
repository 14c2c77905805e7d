"""Identification and calibration: friction the paper's way, and the model against rig records.

Two halves, one package:

* **friction identification** (Section 3.1, Figs. 9-12, Tables 1-2): the paper's Table 1 fit
  (:mod:`.friction`), the creeping test (:mod:`.creep`) and the constant-pressure tests
  (:mod:`.constant_pressure`) simulated on the model with known friction, and the whole
  procedure, :func:`identify_friction`;
* **calibration and validation against measured rig data** (Section 5.1, Figs. 17-18). The
  paper validates its model on its rig: the simulated and the measured positions under the
  Table 4 PID and the pulse reference differ by 0.005175054 m on average, 2.588 % of the
  200 mm stroke, with the orifice correction C = 0.6250 found by bisection ("the dichotomy
  method"). The package lets a user do the same with their own records:

  - a **measured-data format** (CSV, units in the header) with a validating loader,
    :func:`load_rig_csv` / :func:`parse_rig_csv` -> :class:`RigData` (:mod:`.rigdata`);
  - **replay** of a record on the model: open loop, driven by the measured voltage
    (:func:`replay_open_loop`), or closed loop, the controller against the measured reference
    (:func:`replay_closed_loop`), both from the measured initial state (:func:`initial_state`)
    (:mod:`.replay`);
  - **the paper's metric**, mean |y_sim - y_exp| [m] and in % of the stroke, plus RMS and
    maximum, over the whole record and over its "stable" part (:func:`validation_metric`,
    :func:`compare`) (:mod:`.metric`);
  - **bisection of one parameter** (C by default) on that metric, :func:`bisect`, and a bounded
    **least-squares fit** of several parameters with uncertainties, :func:`fit_parameters`
    (:mod:`.calibrate`);
  - **synthetic records** from the model with known (hidden) parameters, sensor noise and any
    start position, :func:`synthetic_rig_data`, to prove the calibration on known truth; one
    ships with the package (:func:`example_path`, :func:`load_example`) (:mod:`.synthetic`);
  - the comparison figure, :func:`plot_comparison` (:mod:`.plotting`).

``workbench.calibration`` is an alias of this package kept for existing code: it holds the
same calibration objects (``wb.calibration.load_example()`` and
``import workbench.calibration as cal`` work as before).

Examples
--------
>>> import numpy as np
>>> import workbench.identification as ident
>>> text = '''time [s],reference [m],position [mm],valve voltage [V]
... 0.000,0.0,0.0,5.0
... 0.001,0.0,0.5,5.2
... 0.002,0.0,1.0,5.4
... '''
>>> data = ident.parse_rig_csv(text)
>>> data.y.tolist(), data.Ts
([0.0, 0.0005, 0.001], 0.001)
>>> m = ident.validation_metric(data.t, np.array([0.0, 0.0, 0.004]), data.y, stable_from=0.0)
>>> round(m.whole.mean_abs * 1e3, 4), round(m.whole.pct, 4)   # (0.5 + 3) / 3 mm; % of 200 mm
(1.1667, 0.5833)
>>> fit = ident.table1_fit()
>>> round(fit.Fdf, 2), round(fit.beta, 2)          # [N], [N s/m]
(18.3, 44.92)
"""
from __future__ import annotations

from .calibrate import (DEFAULT_BOUNDS, FLAT_RTOL, BisectionResult, CalibrationError, FitResult,
                        ReplaySpec, bisect, fit_parameters)
from .constant_pressure import (ConstantPressureRun, SteadySpeed, constant_pressure_test,
                                steady_speed)
from .creep import CREEP_ACCEL_STD, CreepAnalysis, CreepTest, analyse_creep, creeping_test
from .dynamic_friction import (CrawlForces, CreepComparison, DynamicFrictionFit, crawl_forces,
                               dynamic_friction_fit, friction_laws_creep, plot_creep_comparison)
from .friction import (AREA_PI_314, FIG10_PRESSURE, TABLE1_AREA, TABLE1_PRESSURE, TABLE1_SPEED,
                       TABLE2_PRINTED, FrictionFit, FrictionIdentification, fit_friction,
                       identify_friction, table1_fit, table2_from_table1)
from .metric import (EDGE_TOL, PAPER_C, PAPER_MEAN_ERROR, PAPER_PCT, ErrorStats, ValidationMetric,
                     check_stable_from, compare, lead, stable_mask, validation_metric)
from .plotting import (FIGURE_FORMATS, plot_comparison, plot_errors, save_comparison,
                       save_comparison_png)
from .replay import (MAX_SUBSTEP, TIME_TOL, VoltageReplay, check_sample_time, initial_state,
                     replay, replay_closed_loop, replay_open_loop)
from .rigdata import RigData, RigDataError, load_rig_csv, parse_rig_csv
from .synthetic import (EXAMPLE_SETTINGS, EXAMPLE_TRUTH, example_path, load_example,
                        synthetic_rig_data, write_example)

#: The calibration half of the package: what ``workbench.calibration`` holds.
CALIBRATION_NAMES = (
    "RigData", "RigDataError", "CalibrationError", "parse_rig_csv", "load_rig_csv",
    "initial_state", "VoltageReplay", "replay_open_loop", "replay_closed_loop", "replay",
    "check_sample_time", "MAX_SUBSTEP", "TIME_TOL",
    "ErrorStats", "ValidationMetric", "stable_mask", "check_stable_from", "EDGE_TOL",
    "validation_metric", "compare", "lead",
    "ReplaySpec", "bisect", "BisectionResult", "fit_parameters", "FitResult", "DEFAULT_BOUNDS",
    "FLAT_RTOL",
    "synthetic_rig_data", "example_path", "load_example", "write_example", "EXAMPLE_TRUTH",
    "EXAMPLE_SETTINGS", "plot_comparison", "plot_errors", "save_comparison",
    "save_comparison_png", "FIGURE_FORMATS", "PAPER_MEAN_ERROR",
    "PAPER_PCT", "PAPER_C")
#: The friction half (the old ``workbench.identification`` module).
FRICTION_NAMES = (
    "TABLE1_PRESSURE", "TABLE1_SPEED", "TABLE1_AREA", "TABLE2_PRINTED", "FIG10_PRESSURE",
    "AREA_PI_314", "CREEP_ACCEL_STD", "FrictionFit", "fit_friction", "table1_fit",
    "table2_from_table1", "CreepTest", "creeping_test", "CreepAnalysis", "analyse_creep",
    "ConstantPressureRun", "constant_pressure_test", "SteadySpeed", "steady_speed",
    "FrictionIdentification", "identify_friction",
    "DynamicFrictionFit", "dynamic_friction_fit", "CrawlForces", "crawl_forces",
    "CreepComparison", "friction_laws_creep", "plot_creep_comparison")

__all__ = list(FRICTION_NAMES + CALIBRATION_NAMES) + ["FRICTION_NAMES", "CALIBRATION_NAMES"]

# The errors are raised across the package: give them their public home in messages.
RigDataError.__module__ = CalibrationError.__module__ = __name__
