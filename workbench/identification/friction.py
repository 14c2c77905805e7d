"""Friction identification the paper's way (Section 3.1, Figs. 9-12, Tables 1-2).

The paper finds the friction law of Eq. 22 from two experiments on the rig:

* the **creeping test** (Figs. 9-10): chamber A is charged slowly with B vented; the slider
  crawls. The pressure force at the start of a crawl is the breakaway (maximum static) force
  Fsfmax, the force at its end the minimum sliding force;
* the **constant-pressure tests** (Fig. 11, Table 1): the chamber pressures are held by a
  pressure controller, the slider runs at a steady speed, and ``F = A (Pa - Pb)`` (Eq. 23,
  no acceleration) against the speed is fitted by the straight line ``F = Fdf + beta v``.

Here both run on the simulator, whose friction parameters are the known truth, and are analysed
from what a rig would record: the measured position (:class:`~workbench.SensorModel`, default
noise) and the two chamber pressures. The velocity comes from the Kalman filter
(:class:`~workbench.VelocityEstimator`).

Table 1 and Table 2
-------------------
A least-squares line through Table 1 (force ``A p`` with A = 490.87 mm^2 against the speed)
has intercept 18.30 N and slope 44.92 N s/m (:func:`table1_fit`). Table 2's numbers are not
that fit: with the area taken as 3.14 x (12.5 mm)^2 = 490.625 mm^2 (pi rounded to 3.14), its
Fdf = 2.6298 N is 1/10 of that area times the first row's 0.0536 MPa, its beta = 4.4898 is 1/10
of that area times the fitted pressure slope, and its Fsfmax = 3.1891 is 1/10 of that area
times Fig. 10's 0.065 MPa (:func:`table2_from_table1`, each to the printed digits).

Examples
--------
>>> import workbench.identification as ident
>>> fit = ident.table1_fit()
>>> round(fit.Fdf, 2), round(fit.beta, 2)          # [N], [N s/m]
(18.3, 44.92)
>>> {k: round(v, 4) for k, v in ident.table2_from_table1().items()}   # x 1/10: Table 2
{'Fdf': 2.6298, 'beta': 4.4898, 'Fsfmax': 3.1891}
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._checks import keywords_of, number, series
from ..simulate.sensors import SensorModel, _rng
from ..params import ServoParams
from ._rig import _sensor
from .constant_pressure import constant_pressure_test, steady_speed
from .creep import CreepAnalysis, CreepTest, creeping_test

__all__ = ["TABLE1_PRESSURE", "TABLE1_SPEED", "TABLE1_AREA", "TABLE2_PRINTED",
           "FIG10_PRESSURE", "AREA_PI_314", "FrictionFit", "fit_friction", "table1_fit",
           "table2_from_table1", "FrictionIdentification", "identify_friction"]

#: Table 1's pressures [Pa] (gauge pressure of A with B vented, i.e. Pa - Pb).
TABLE1_PRESSURE = np.array([0.0536, 0.0602, 0.0698, 0.0764, 0.0865, 0.0957]) * 1e6
#: Table 1's speeds [m/s].
TABLE1_SPEED = np.array([0.1524, 0.2555, 0.382, 0.4537, 0.5363, 0.6075])
#: Piston area printed in Table 2 [m^2]: 490.87 mm^2 (25 mm bore).
TABLE1_AREA = 490.87e-6
#: The area Table 2's friction values imply [m^2]: 3.14 x (12.5 mm)^2 = 490.625 mm^2.
AREA_PI_314 = 3.14 * 0.0125 ** 2
#: Table 2 as printed [N, N s/m, N, m/s].
TABLE2_PRINTED = dict(Fdf=2.6298, beta=4.4898, Fsfmax=3.1891, Dv=0.12)
#: Fig. 10's pressures of A [Pa, gauge]: breakaway (maximum static friction) and stop (minimum
#: sliding friction).
FIG10_PRESSURE = dict(breakaway=0.065e6, stop=0.045e6)


# ------------------------------------------------------------------ straight-line fit
@dataclass
class FrictionFit:
    """Least-squares line ``F = Fdf + beta v`` through (speed, force) points.

    Attributes
    ----------
    Fdf : float
        Intercept: Coulomb (dynamic) friction [N].
    beta : float
        Slope: viscous coefficient [N s/m].
    Fdf_std, beta_std : float
        Standard errors from the residual scatter [N], [N s/m] (nan with 2 points).
    rms_residual : float
        RMS of the residuals [N].
    r2 : float
        Coefficient of determination [-].
    speed, force : ndarray
        The data [m/s], [N].
    """

    Fdf: float
    beta: float
    Fdf_std: float
    beta_std: float
    rms_residual: float
    r2: float
    speed: np.ndarray = field(repr=False)
    force: np.ndarray = field(repr=False)

    @property
    def n(self) -> int:
        """Number of points."""
        return int(self.speed.size)

    def predict(self, v) -> np.ndarray:
        """Fitted friction [N] at speed(s) `v` [m/s]."""
        return self.Fdf + self.beta * np.asarray(v, dtype=float)

    def as_dict(self) -> dict:
        """Plain-Python summary (for JSON)."""
        return dict(Fdf=self.Fdf, beta=self.beta, Fdf_std=self.Fdf_std, beta_std=self.beta_std,
                    rms_residual=self.rms_residual, r2=self.r2, n=self.n)


def fit_friction(speed, force) -> FrictionFit:
    """Fit ``F = Fdf + beta v`` by ordinary least squares (Fig. 12, Table 2).

    Parameters
    ----------
    speed : array_like
        Steady speeds [m/s], 1-D, > 0 (one direction of motion), at least two distinct.
    force : array_like
        Friction forces [N] at those speeds (``A (Pa - Pb)``, Eq. 23), same length.

    Returns
    -------
    FrictionFit

    Examples
    --------
    >>> fit = fit_friction([0.1, 0.2, 0.3], [27.0, 31.5, 36.0])
    >>> round(fit.Fdf, 6), round(fit.beta, 6)
    (22.5, 45.0)
    >>> fit_friction([0.1, -0.2], [27.0, 31.5])
    Traceback (most recent call last):
    ...
    ValueError: speed must be > 0 m/s (fit one direction of motion), got -0.2 at index 1
    """
    v = series("speed", speed, "m/s", min_length=2)
    f = series("force", force, "N", length=v.size)
    if np.any(v <= 0):
        i = int(np.flatnonzero(v <= 0)[0])
        raise ValueError(f"speed must be > 0 m/s (fit one direction of motion), got {v[i]} at "
                         f"index {i}")
    if np.ptp(v) <= 1e-12 * np.max(v):
        raise ValueError(f"speed needs at least two distinct values, got {v.tolist()}")
    X = np.column_stack([np.ones_like(v), v])
    coef, *_ = np.linalg.lstsq(X, f, rcond=None)
    res = f - X @ coef
    n = v.size
    ss_res = float(res @ res)
    ss_tot = float(np.sum((f - f.mean()) ** 2))
    if n > 2:
        cov = ss_res / (n - 2) * np.linalg.inv(X.T @ X)
        se = np.sqrt(np.diag(cov))
    else:
        se = np.array([math.nan, math.nan])
    return FrictionFit(Fdf=float(coef[0]), beta=float(coef[1]), Fdf_std=float(se[0]),
                       beta_std=float(se[1]), rms_residual=math.sqrt(ss_res / n),
                       r2=1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0, speed=v, force=f)


def table1_fit(area: float = TABLE1_AREA) -> FrictionFit:
    """The least-squares fit through the paper's Table 1 (force = area x pressure).

    Parameters
    ----------
    area : float
        Piston area [m^2]. Default 490.87 mm^2 (Table 2).

    Returns
    -------
    FrictionFit
        Intercept 18.30 N and slope 44.92 N s/m for the default area, against Table 2's
        printed 2.6298 N and 4.4898 N s/m (``docs/model.md``'s errata).

    Examples
    --------
    >>> fit = table1_fit()
    >>> round(fit.rms_residual, 2), round(fit.r2, 3)    # [N], [-]: six points, scattered
    (1.01, 0.98)
    """
    area = number("area", area, "m^2", positive=True)
    return fit_friction(TABLE1_SPEED, area * TABLE1_PRESSURE)


def table2_from_table1(area: float = AREA_PI_314) -> dict:
    """How Table 2's printed friction values arise from Table 1 and Fig. 10 (x 1/10).

    ``Fdf = area p_1 / 10`` (Table 1's first pressure, not the fit's intercept),
    ``beta = area s / 10`` (s: the least-squares slope of pressure against speed) and
    ``Fsfmax = area 0.065 MPa / 10`` (Fig. 10's breakaway pressure), with the area computed with
    pi = 3.14. Each matches the printed value to its last digit.

    Parameters
    ----------
    area : float
        Piston area [m^2]. Default :data:`AREA_PI_314` (490.625 mm^2).

    Returns
    -------
    dict
        ``Fdf`` [N], ``beta`` [N s/m], ``Fsfmax`` [N], each divided by 10 as printed.
    """
    area = number("area", area, "m^2", positive=True)
    slope_p = fit_friction(TABLE1_SPEED, TABLE1_PRESSURE).beta     # [Pa s/m]
    return dict(Fdf=float(area * TABLE1_PRESSURE[0] / 10.0), beta=float(area * slope_p / 10.0),
                Fsfmax=float(area * FIG10_PRESSURE["breakaway"] / 10.0))


# ------------------------------------------------------------------ the whole procedure
@dataclass
class FrictionIdentification:
    """Both experiments on the simulator and the friction parameters they give.

    Attributes
    ----------
    creep : CreepTest
    creep_analysis : CreepAnalysis
    runs : list of ConstantPressureRun
    speeds : list of SteadySpeed
    fit : FrictionFit
    estimates : dict
        ``Fsfmax`` (creep starts), ``F_stop`` (creep ends), ``Fdf``, ``beta`` (fit) [N, N s/m].
    truth : dict
        The simulator's ``Fsfmax``, ``Fdf``, ``beta``, and ``F_stop``: the force at which the
        model stops a slow crawl, Fsfmax.
    """

    creep: CreepTest = field(repr=False)
    creep_analysis: CreepAnalysis = field(repr=False)
    runs: list = field(repr=False)
    speeds: list = field(repr=False)
    fit: FrictionFit = field(repr=False)
    estimates: dict = field(default_factory=dict)
    truth: dict = field(default_factory=dict)

    @property
    def relative_error(self) -> dict:
        """(estimate - truth) / truth for each parameter [-]."""
        return {k: (self.estimates[k] - self.truth[k]) / self.truth[k] for k in self.truth}

    def as_dict(self) -> dict:
        """Plain-Python summary (for JSON)."""
        return dict(estimates=self.estimates, truth=self.truth,
                    relative_error=self.relative_error, fit=self.fit.as_dict(),
                    creep=self.creep_analysis.as_dict(),
                    points=[dict(dp_set=r.dp_set, v=s.v, v_line=s.v_line, v_sem=s.v_sem,
                                 force=s.force, drift=s.drift, v_true=r.true_speed)
                            for r, s in zip(self.runs, self.speeds)])


def identify_friction(params: ServoParams | None = None, sensor: SensorModel | None = None,
                      rng=0, du: float = 0.1, levels=(1.02, 1.1, 1.2, 1.3, 1.4, 1.5),
                      creep_t_end: float = 12.0, run_t_end: float = 3.0,
                      pressure_std: float = 0.0, snap: int | None = None,
                      **steady_kw) -> FrictionIdentification:
    """Identify Fsfmax, Fdf and beta from a simulated creeping test and constant-pressure tests.

    The creeping test comes first and gives the breakaway pressure; the constant-pressure tests
    are then run at `levels` times it (the slider must break away from rest under the held
    force), and their steady speeds and forces are fitted by :func:`fit_friction`.

    Parameters
    ----------
    params : ServoParams, optional
        The simulator's parameters (the truth). Default: the consistent preset.
    sensor : SensorModel, optional
        Position sensor. Default ``SensorModel()`` (5 um noise, 16 bit).
    rng : numpy.random.Generator or int
        Noise source or seed; each test draws from its own child generator.
    du : float
        Creeping-test valve opening [V].
    levels : sequence of float
        Held pressure differences as multiples of the breakaway pressure found, each > 1, at
        least two. Not too close to 1: the slider first accelerates through the zero band
        under the small excess ``A dp - Fsfmax`` (at 1.01 x it takes seconds), and each run
        needs its steady part before the far end (the default 1.5 x gives 0.48 m/s in the
        consistent preset, where m / beta = 11 ms; the paper preset's 0.11 s needs levels
        of at most ~1.12 x).
    creep_t_end, run_t_end : float
        Durations of the creeping test and of each constant-pressure test [s].
    pressure_std : float
        White noise of both pressure transducers [Pa], >= 0, in every test, drawn from the
        test's own child generator of `rng` (seeded). Default 0 (ideal transducers).
    snap : int, optional
        Half-width of the creep analysis' search for the pressure kink [samples]
        (:func:`analyse_creep`). Default: 6 with ideal transducers, 0 (no snapping: the kink
        would be chased into the noise) with ``pressure_std > 0``.
    **steady_kw
        Passed to :func:`steady_speed`.

    Returns
    -------
    FrictionIdentification

    Examples
    --------
    >>> idf = identify_friction(levels=(1.1, 1.5), creep_t_end=3.0)
    >>> {k: round(v, 2) for k, v in idf.estimates.items()}      # truth: 31.89, 31.89, 26.3, 44.9
    {'Fsfmax': 31.9, 'F_stop': 31.9, 'Fdf': 26.3, 'beta': 44.9}
    """
    params = ServoParams.coerce(params)
    keywords_of(steady_speed, steady_kw, "identify_friction()")   # before the simulations
    sensor = _sensor(sensor)
    lv = series("levels", levels, min_length=2)
    if np.any(lv <= 1.0):
        raise ValueError(f"levels must be > 1 (multiples of the breakaway pressure), got "
                         f"{lv.tolist()}")
    pressure_std = number("pressure_std", pressure_std, "Pa", nonneg=True)
    if snap is None and pressure_std > 0:
        snap = 0
    gen = _rng(rng)
    g_creep, *g_runs = gen.spawn(1 + lv.size)
    creep = creeping_test(params, du=du, t_end=creep_t_end, sensor=sensor, rng=g_creep,
                          pressure_std=pressure_std)
    ca = creep.analyse() if snap is None else creep.analyse(snap=snap)
    dp_break = ca.Fsfmax / params.A
    runs, speeds = [], []
    for level, g in zip(lv, g_runs):
        run = constant_pressure_test(params, dp=float(level * dp_break), t_end=run_t_end,
                                     sensor=sensor, rng=g, pressure_std=pressure_std)
        runs.append(run)
        speeds.append(run.steady_speed(**steady_kw))
    fit = fit_friction([s.v for s in speeds], [s.force for s in speeds])
    estimates = dict(Fsfmax=ca.Fsfmax, F_stop=ca.F_stop, Fdf=fit.Fdf, beta=fit.beta)
    truth = dict(Fsfmax=params.Fsfmax, F_stop=params.Fsfmax, Fdf=params.Fdf, beta=params.beta)
    return FrictionIdentification(creep=creep, creep_analysis=ca, runs=runs, speeds=speeds,
                                  fit=fit, estimates=estimates, truth=truth)
