"""Calibration of model parameters on a record: bisection of one, least squares of several.

Both take the record and a :class:`ReplaySpec`, the specification they share: the parameters
everything else is taken from, which replay (closed loop under a controller, or open loop),
the stable part scored, the starting command, the supply pressure and the substeps.

A record that does not constrain a parameter
--------------------------------------------
A record without reference edges and motion (the slider held at an end stop, say) gives
the same metric for every value of a parameter, up to noise, and a bisection would return a
value picked by the noise as if calibrated. :func:`bisect` therefore evaluates the metric at
both ends of the bracket and in its middle first and refuses with a
:class:`CalibrationError` when it changes by less than :data:`FLAT_RTOL` (0.1 %) of its
largest value across them; :func:`fit_parameters` refuses when a fitted parameter's
difference step moves the window residuals by less than :data:`FLAT_RTOL` of their size at
the fit (its Jacobian column is ~0; the standard deviations would be meaningless). On the
shipped example the metric changes by 99 % across [0.3, 1], and a 2 % step of the
least-constrained parameter, the mass, moves the residuals by 3 times their size.

Why the bisection works on the slope
------------------------------------
:func:`bisect` with ``method="dichotomous"`` (default) is the classic dichotomous search for
the minimum of a unimodal function: at the midpoint m of the bracket it compares the metric
at ``m - h`` and ``m + h`` (``h = tol / 4``) and keeps the half that holds the smaller value.
That is bisection on the sign of the metric's central-difference slope; it needs no sign
change of a signed quantity and minimises exactly the paper's number. Before it starts it
checks that the metric falls into the bracket from both ends, and fails otherwise ("no
minimum inside the bracket"). ``method="signed"`` bisects instead on the sign change of the
**lead** ``mean((y_sim - y_exp) sgn(r - y_exp))`` over the stable part, positive when the model
runs ahead of the rig towards the reference (too much flow, C too large): monotone in C, one
simulation per step, and it fails when the bracket holds no sign change. Both leave the
truth inside the bracket at every step for a unimodal (monotone) function and return the
midpoint of the final bracket, within ``tol / 2`` of the bracketed optimum.

Why the least-squares residuals are window means
------------------------------------------------
Under the hybrid friction the slider creeps in micro stick-slip steps; a parameter change of
0.1 % shifts those steps by a sample here and there, so the sample-by-sample residual is a
rugged function of the parameters with a narrow well at the truth (on the example record a
1 % change of the mass raises its RMS from the sensor's 5 um to 50-90 um, a 20 % change
hardly more). :func:`fit_parameters` therefore fits the
means of the residual over windows of ``window`` seconds (default 0.5 s) and takes
finite-difference steps of ``diff_step`` (default 2 %) of each parameter, which bridge what
ruggedness remains (on a noise-free record with hidden C, mass and Fdf the fit from the preset
ends within 0.07 % of the truth with 2 %, but 3 % off in the mass with 0.5 %). The reported
standard deviations come from the Jacobian,
``cov = s^2 (J^T J)^-1`` with ``s^2`` the residual variance, once as if the window means were
independent (``std``) and once inflated for their lag-1 autocorrelation rho by
``(1 + rho) / (1 - rho)`` (``std_ar1``). Both describe the curvature of the fitted well only;
``figures/validation`` compares them with the real errors on known truth over noise seeds:
``std_ar1`` is too small by a factor of 1-3 there. Read it as a lower bound.

A fit is only as good as what it does not fit: with Fdf left at the preset's 26.3 N (truth
24 N), fitting C and the mass returns C right and a mass about 35 % low (0.354 kg for 0.55),
which absorbs the friction error. Bisection of C alone is robust to such errors (C dominates
the closed-loop creep speed: 1 % of C moves the metric by about 0.4 mm, 20 % of the mass by
about 0.05 mm).

"""
from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from .._checks import in_range, integer, is_number, number, show
from .._precision import to_std
from ..params import ParameterError, ServoParams
from ..model.plant import DEFAULT_NSUB
from ..options import ModelOptions
from ..simulate import SimulationResult
from .metric import ValidationMetric, check_stable_from, compare, stable_mask
from .replay import check_sample_time, replay_closed_loop, replay_open_loop
from .rigdata import RigData, _data

__all__ = ["CalibrationError", "ReplaySpec", "bisect", "BisectionResult", "fit_parameters",
           "FitResult", "DEFAULT_BOUNDS", "FLAT_RTOL"]

#: Smallest relative change of the metric across a bisection bracket, and of the window
#: residuals for a least-squares parameter's difference step, that counts as the record
#: constraining the parameter [-] (module notes).
FLAT_RTOL = 1e-3


class CalibrationError(ValueError):
    """A calibration that cannot proceed, e.g. a bracket without a minimum or a record that
    does not constrain the parameter."""


@dataclass(frozen=True)
class ReplaySpec:
    """How a record is replayed and scored: what :func:`bisect` and :func:`fit_parameters`
    share.

    Parameters
    ----------
    params : ServoParams, optional
        All parameters not calibrated, and the start of a fit (default: consistent preset).
    replay : {"closed", "open"}
        The controller against the measured reference, or the measured voltage.
    controller : controller, optional
        For ``replay="closed"``; default :meth:`~workbench.IncrementalPID.table4`.
    stable_from : "first_edge" or float
        Start of the part scored (see :func:`~workbench.identification.stable_mask`).
    edge_skip : float
        Also leave out this long after every reference edge [s].
    u0 : float, optional
        Starting command of the closed-loop replay [V] (default: the operating point of the
        parameters replayed).
    supply : {"params", "measured"}
        Supply pressure of the replays.
    nsub : int
        RK4 substeps per sample.
    model : ModelOptions or dict, optional
        The model replayed (:class:`workbench.ModelOptions`; default the paper's), e.g.
        ``{"heat": "wall"}`` to calibrate the model with chamber heat transfer.

    Examples
    --------
    >>> spec = ReplaySpec(replay="open", stable_from=2.0)
    >>> spec.params.C, spec.replay, spec.stable_from
    (0.625, 'open', 2.0)
    >>> ReplaySpec(replay="half")
    Traceback (most recent call last):
    ...
    ValueError: replay must be one of 'closed', 'open', got 'half'
    """

    params: ServoParams | None = None
    replay: str = "closed"
    controller: object = None
    stable_from: object = "first_edge"
    edge_skip: float = 0.0
    u0: float | None = None
    supply: str = "params"
    nsub: int = DEFAULT_NSUB
    model: object = None

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "params", ServoParams.coerce(self.params))
        set_(self, "model", ModelOptions.coerce(self.model).check_params(self.params))
        if self.replay not in ("closed", "open"):
            raise ValueError(f"replay must be one of 'closed', 'open', got {show(self.replay)}")
        if self.controller is not None and not callable(getattr(self.controller, "step", None)):
            raise TypeError(f"controller must have step(r, y) -> u, got "
                            f"{type(self.controller).__name__}")
        set_(self, "stable_from", check_stable_from(self.stable_from))
        set_(self, "edge_skip", number("edge_skip", self.edge_skip, "s", nonneg=True))
        if self.u0 is not None:
            set_(self, "u0", number("u0", self.u0, "V"))
        if self.supply not in ("params", "measured"):
            raise ValueError(f"supply must be one of 'params', 'measured', got "
                             f"{show(self.supply)}")
        set_(self, "nsub", integer("nsub", self.nsub, minimum=1))

    @classmethod
    def coerce(cls, spec) -> "ReplaySpec":
        """`spec` itself, ``ReplaySpec()`` for None, ``ReplaySpec(params=spec)`` for a
        ServoParams; anything else is a TypeError."""
        if spec is None:
            return cls()
        if isinstance(spec, ServoParams):
            return cls(params=spec)
        if not isinstance(spec, cls):
            raise TypeError(f"spec must be a ReplaySpec (or ServoParams), got "
                            f"{type(spec).__name__}")
        return spec

    def replace(self, **changes) -> "ReplaySpec":
        """A copy with some fields changed (checked again)."""
        return dataclasses.replace(self, **changes)

    def run(self, data: RigData, params: ServoParams | None = None) -> SimulationResult:
        """The replay of `data` with `params` (default: the spec's)."""
        p = self.params if params is None else params
        if self.replay == "closed":
            return replay_closed_loop(data, p, self.controller, u0=self.u0, nsub=self.nsub,
                                      supply=self.supply, model=self.model)
        return replay_open_loop(data, p, nsub=self.nsub, supply=self.supply, model=self.model)

    def score(self, data: RigData, sim: SimulationResult,
              params: ServoParams | None = None) -> ValidationMetric:
        """The paper's metric of a replay over the spec's stable part."""
        p = self.params if params is None else params
        return compare(data, sim, p.stroke, self.stable_from, self.edge_skip)

    def mask(self, data: RigData) -> np.ndarray:
        """The samples scored (the stable part); a CalibrationError when there are none."""
        mask = stable_mask(data.t, data.r, self.stable_from, self.edge_skip)
        if not mask.any():
            raise CalibrationError(f"the stable part is empty (stable_from="
                                   f"{self.stable_from!r}, edge_skip={self.edge_skip})")
        return mask


#: The old keyword arguments of bisect and fit_parameters (``model`` is new: only in the spec).
_SPEC_FIELDS = tuple(f.name for f in dataclasses.fields(ReplaySpec) if f.name != "model")


def _spec(func: str, spec, legacy: dict) -> ReplaySpec:
    """The ReplaySpec of a call, with the old keyword arguments (deprecated) folded in."""
    unknown = sorted(set(legacy) - set(_SPEC_FIELDS))
    if unknown:
        raise TypeError(f"{func}() got an unexpected keyword argument {unknown[0]!r}")
    spec = ReplaySpec.coerce(spec)
    if legacy:
        warnings.warn(f"{func}(..., {', '.join(f'{k}=' for k in legacy)}) is deprecated and "
                      f"will be removed in the next release: pass spec=ReplaySpec("
                      f"{', '.join(f'{k}=...' for k in legacy)})", DeprecationWarning,
                      stacklevel=3)
        spec = spec.replace(**legacy)
    return spec


class _Evaluator:
    """Replays of one record for parameter values, cached by value."""

    def __init__(self, data, spec: ReplaySpec):
        self.data, self.spec = _data(data), spec
        check_sample_time(self.data, spec.nsub)          # before any replay
        self.base = spec.params
        self.mask = spec.mask(self.data)
        self.cache = {}
        self.nfev = 0

    def params_for(self, values: dict) -> ServoParams:
        return self.base.replace(**values)

    def run(self, values: dict):
        key = tuple(sorted(values.items()))
        if key not in self.cache:
            p = self.params_for(values)
            sim = self.spec.run(self.data, p)
            self.nfev += 1
            self.cache[key] = (sim, self.spec.score(self.data, sim, p))
        return self.cache[key]


@dataclass(frozen=True, eq=False)
class BisectionResult:
    """Outcome of :func:`bisect`.

    Attributes
    ----------
    name : str
        Calibrated parameter.
    value : float
        Its calibrated value: the midpoint of the final bracket [parameter's unit].
    bracket : tuple
        Final bracket (width <= tol).
    initial_bracket : tuple
        The bracket given.
    tol : float
        Tolerance on the bracket width.
    method : str
        ``"dichotomous"`` or ``"signed"``.
    iterations : int
        Bisection steps.
    nfev : int
        Replays run.
    history : list of dict
        Every replay in order: ``value``, ``mean_abs`` (stable part) [m], ``lead`` [m],
        ``step`` (the bisection step it belonged to; -1 for the end checks).
    brackets : list of tuple
        The bracket before the first step and after every step.
    params : ServoParams
        The parameters with the calibrated value.
    sim : SimulationResult
        Replay at the calibrated value.
    metric : ValidationMetric
        Its metric.
    spec : ReplaySpec
        The specification used.
    """

    name: str
    value: float
    bracket: tuple
    initial_bracket: tuple
    tol: float
    method: str
    iterations: int
    nfev: int
    history: list
    brackets: list
    params: ServoParams
    sim: SimulationResult = field(repr=False)
    metric: ValidationMetric = field(repr=False)
    spec: ReplaySpec | None = field(default=None, repr=False)

    def summary(self) -> str:
        lo, hi = self.initial_bracket
        return (f"{self.name} = {self.value:.6g} (bisection, {self.method}, bracket "
                f"[{lo:g}, {hi:g}], tol {self.tol:g}, {self.iterations} steps, "
                f"{self.nfev} replays)")


def _check_bracket(base, name, bracket, tol):
    if not isinstance(name, str) or name not in base.as_dict():
        raise ValueError(f"name must be a ServoParams field, got {show(name)}")
    try:
        ok = len(bracket) == 2 and all(is_number(b) for b in bracket)
    except TypeError:
        ok = False
    if not ok:
        raise ValueError(f"bracket must be two numbers (lo, hi), got {show(bracket)}")
    lo, hi = number("bracket lo", bracket[0]), number("bracket hi", bracket[1])
    if not lo < hi:
        raise ValueError(f"bracket must have lo < hi, got ({lo}, {hi})")
    tol = number("tol", tol, positive=True)
    if not tol < hi - lo:
        raise ValueError(f"tol must be > 0 and smaller than the bracket width {hi - lo:g}, "
                         f"got {tol}")
    for v in (lo, hi):
        try:
            base.replace(**{name: v})
        except ParameterError as exc:
            raise ValueError(f"bracket end {name} = {v:g} is not a valid parameter: {exc}") \
                from None
    return lo, hi, tol


def _refuse_flat(name, lo, hi, points, still=None) -> None:
    """CalibrationError when the metric at `points` ({value: metric [m]}) changes by less than
    FLAT_RTOL of its largest value across the bracket."""
    vals = np.array(list(points.values()))
    top = float(vals.max())
    change = float(vals.max() - vals.min()) / top if top > 0 else 0.0
    if change < FLAT_RTOL:
        at = ", ".join(f"{v:.6g} m at {x:g}" for x, v in sorted(points.items()))
        raise CalibrationError(
            f"the record does not constrain {name}: the metric changes by {100 * change:.2g} % "
            f"across the bracket [{lo:g}, {hi:g}] ({at}; at least {100 * FLAT_RTOL:g} % "
            f"needed); a record needs reference edges / motion that {name} changes"
            + (f"; {still}" if still else ""))


def _narrow(a, b, tol, max_iter, step, brackets):
    """Apply ``step(a, b, m, k) -> (a, b)`` at the midpoint m until the bracket is narrower
    than `tol`; returns the bracket, the number of steps and `brackets` extended."""
    k = 0
    while b - a > tol:
        if k >= max_iter:
            raise CalibrationError(f"no convergence in {max_iter} steps")
        a, b = step(a, b, 0.5 * (a + b), k)
        k += 1
        brackets.append((a, b))
    return a, b, k, brackets


def _widen(name, end, value, still=None) -> str:
    """What to do when the metric's minimum (or the lead's sign change) lies at or beyond the
    `end` ("lower", "upper" or "either" with `value` the bracket) of the bracket: widen it,
    unless the record does not move (`still`, its reason) or the end is already at the limit
    of the parameter's documented range, where a wider bracket cannot help."""
    if still:
        return (f"{still}, so it does not excite {name}: calibrate on a record whose reference "
                "moves (edges or a sine)")
    md = ServoParams.describe(name)
    lo_lim, hi_lim = md["lo"], md["hi"]
    lo_v, hi_v = value if end == "either" else (value, value)
    ends = dict(lower=lo_lim is not None and lo_v <= lo_lim,
                upper=hi_lim is not None and hi_v >= hi_lim)
    if end == "either":                  # the sign change may lie on either side
        if not (ends["lower"] and ends["upper"]):
            return "widen the bracket"
        end = "upper"
    if not ends[end]:
        return "widen the bracket"
    left = "(" if md["lo_open"] or lo_lim is None else "["
    right = ")" if md["hi_open"] or hi_lim is None else "]"
    rng = (f"{left}{'-inf' if lo_lim is None else f'{lo_lim:g}'}, "
           f"{'inf' if hi_lim is None else f'{hi_lim:g}'}{right}")
    limit = hi_lim if end == "upper" else lo_lim
    return (f"{name} cannot go {'above' if end == 'upper' else 'below'} {limit:g}, the end of "
            f"its documented range {rng}, so no wider bracket helps: the record does not "
            f"excite {name} enough to place its minimum inside")


def _record_text(data: RigData) -> str:
    """How long a record is, e.g. ``rig.csv is 20 ms long (20001 samples at 1e-06 s)``, and a
    hint when it is shorter than one second (a time column in ms labelled [s]?)."""
    d = data.duration
    length = f"{d * 1e3:.3g} ms" if d < 1.0 else f"{d:.4g} s"
    text = f"{data.source or 'the record'} is {length} long ({data.n} samples at {data.Ts:.3g} s)"
    if d < 1.0:
        text += (", shorter than one edge of the loop (rise ~0.4 s): is its time column in "
                 "milliseconds but labelled [s]? (label it 'time [ms]')")
    return text


def _reference_still(data: RigData) -> str | None:
    """Why the record cannot excite a parameter, if its reference never moves."""
    from .metric import EDGE_TOL
    r = np.asarray(data.r, dtype=float)
    if float(np.ptp(r)) <= EDGE_TOL:
        return f"the record's reference never moves (r = {r[0] * 1e3:g} mm throughout)"
    return None


def _search(metric, name, lo, hi, tol, method, max_iter, still=None):
    """The bisection itself on ``metric(x, step) -> (mean_abs [m], lead [m])``.

    Returns the final bracket, the number of steps and the brackets after every step. Checks
    first that the metric depends on the parameter (:func:`_refuse_flat`), then that the
    bracket holds a minimum (``"dichotomous"``) or a sign change of the lead (``"signed"``).
    """
    a, b = lo, hi
    brackets = [(a, b)]
    m0 = 0.5 * (a + b)
    if method == "dichotomous":
        h = tol / 4.0
        fa, fa2 = metric(a, -1)[0], metric(a + 2 * h, -1)[0]
        fb2, fb = metric(b - 2 * h, -1)[0], metric(b, -1)[0]
        first = metric(m0 - h, 0)[0], metric(m0 + h, 0)[0]     # the first step's pair
        _refuse_flat(name, lo, hi, {a: fa, a + 2 * h: fa2, m0 - h: first[0], m0 + h: first[1],
                                    b - 2 * h: fb2, b: fb}, still)
        if not fa2 < fa:
            raise CalibrationError(
                f"the bracket [{lo:g}, {hi:g}] holds no minimum of the metric: it does not fall "
                f"from the lower end ({name} = {a:g}: {fa:.6g} m, {a + 2 * h:g}: {fa2:.6g} m), "
                f"so the minimum is at or below {lo:g}; {_widen(name, 'lower', lo, still)}")
        if not fb2 < fb:
            raise CalibrationError(
                f"the bracket [{lo:g}, {hi:g}] holds no minimum of the metric: it does not fall "
                f"from the upper end ({name} = {b:g}: {fb:.6g} m, {b - 2 * h:g}: {fb2:.6g} m), "
                f"so the minimum is at or above {hi:g}; {_widen(name, 'upper', hi, still)}")

        def slope(a, b, m, k):        # keep the half that holds the smaller value
            f1, f2 = metric(m - h, k)[0], metric(m + h, k)[0]
            return (a, m + h) if f1 < f2 else (m - h, b) if f1 > f2 else (m - h, m + h)

        return _narrow(a, b, tol, max_iter, slope, brackets)
    (ma, sa), (mb, sb) = metric(a, -1), metric(b, -1)
    _refuse_flat(name, lo, hi, {a: ma, m0: metric(m0, 0)[0], b: mb}, still)
    if not (math.isfinite(sa) and math.isfinite(sb)):
        raise CalibrationError("the lead is undefined (no reference?); use "
                               "method='dichotomous'")
    if sa == 0:
        b = a
    elif sb == 0:
        a = b
    elif np.sign(sa) == np.sign(sb):
        raise CalibrationError(
            f"the bracket [{lo:g}, {hi:g}] holds no sign change of the lead (model "
            f"ahead of the rig): {sa:.4g} m at {name} = {lo:g}, {sb:.4g} m at {hi:g}; "
            + _widen(name, "either", (lo, hi), still)
            + ("" if still else " (or use method='dichotomous')"))
    sign_a = np.sign(sa)

    def sign(a, b, m, k):             # keep the half with the sign change of the lead
        sm = metric(m, k)[1]
        if sm == 0:
            return m, m
        return (m, b) if np.sign(sm) == sign_a else (a, m)

    return _narrow(a, b, tol, max_iter, sign, brackets)


def bisect(data: RigData, name: str = "C", bracket=(0.3, 1.0), spec: ReplaySpec | None = None,
           *, tol: float = 1e-3, method: str = "dichotomous", max_iter: int = 60,
           **legacy) -> BisectionResult:
    """Calibrate one parameter by bisection ("dichotomy", Section 5.1) on the paper's metric.

    Parameters
    ----------
    data : RigData
        The measured record.
    name : str
        Parameter to calibrate (a :class:`ServoParams` field). Default ``"C"``.
    bracket : (float, float)
        Interval [lo, hi] searched, in the parameter's unit. Default (0.3, 1.0).
    spec : ReplaySpec or ServoParams, optional
        How the record is replayed and scored, and all other parameters (default
        ``ReplaySpec()``: consistent preset, closed loop under Table 4's PID, stable part from
        the first edge). A ServoParams stands for ``ReplaySpec(params=...)``.
    tol : float
        Width of the final bracket, in the parameter's unit. Default 1e-3.
    method : {"dichotomous", "signed"}
        ``"dichotomous"``: minimise the stable mean |y_sim - y_exp| by bisecting the sign of
        its slope (compare ``f(m - tol/4)`` and ``f(m + tol/4)``); ``"signed"``: bisect the sign
        change of the lead (see the module notes).
    max_iter : int
        Safety limit on bisection steps.
    **legacy
        The old keyword arguments ``params``, ``replay``, ``controller``, ``stable_from``,
        ``edge_skip``, ``u0``, ``supply`` (fields of ReplaySpec): deprecated, kept for one
        release (a DeprecationWarning).

    Returns
    -------
    BisectionResult

    Raises
    ------
    CalibrationError
        The record does not constrain the parameter (the metric changes by less than
        :data:`FLAT_RTOL` across the bracket); ``"dichotomous"``: the metric does not fall
        into the bracket from both ends (the minimum is at or beyond an end); ``"signed"``:
        the lead has the same sign at both ends.
    RigDataError
        The record's sample time cannot be replayed (:func:`check_sample_time`).
    """
    spec = _spec("bisect", spec, legacy)
    ev = _Evaluator(data, spec)
    lo, hi, tol = _check_bracket(ev.base, name, bracket, tol)
    if method not in ("dichotomous", "signed"):
        raise ValueError(f"method must be 'dichotomous' or 'signed', got {show(method)}")
    max_iter = integer("max_iter", max_iter, minimum=1)
    history, seen = [], set()

    def metric(x, step):
        met = ev.run({name: x})[1]
        if (x, step) not in seen:       # the first step's pair is evaluated ahead of it
            seen.add((x, step))
            history.append(dict(value=x, mean_abs=met.stable.mean_abs, lead=met.lead,
                                step=step))
        return met.stable.mean_abs, met.lead

    try:
        a, b, steps, brackets = _search(metric, name, lo, hi, tol, method, max_iter,
                                        _reference_still(data))
    except CalibrationError as exc:
        raise CalibrationError(f"{exc} ({_record_text(data)})") from None
    value = 0.5 * (a + b)
    sim, met = ev.run({name: value})
    history.append(dict(value=value, mean_abs=met.stable.mean_abs, lead=met.lead, step=steps))
    return BisectionResult(name=name, value=value, bracket=(a, b), initial_bracket=(lo, hi),
                           tol=tol, method=method, iterations=steps, nfev=ev.nfev,
                           history=history, brackets=brackets,
                           params=ev.params_for({name: value}), sim=sim, metric=met, spec=spec)


#: Default bounds of :func:`fit_parameters` [parameter's unit]; Fdf's upper bound and Fsfmax's
#: lower bound are the other one's value when only one of the two is fitted.
DEFAULT_BOUNDS = dict(C=(0.05, 1.0), mass=(0.05, 5.0), Fdf=(0.0, None), beta=(0.0, 500.0),
                      Fsfmax=(None, 200.0), Dv=(1e-3, 1.0), Ps=(2e5, 1.1e6))


@dataclass(frozen=True, eq=False)
class FitResult:
    """Outcome of :func:`fit_parameters`.

    Attributes
    ----------
    names : tuple of str
        Fitted parameters.
    values, std, std_ar1 : dict
        Fitted values, their standard deviations from the Jacobian assuming independent window
        residuals, and inflated for the residuals' lag-1 autocorrelation [parameter's unit].
        The values are rounded to two decimal places below the leading digit of their std
        (:func:`workbench._precision.to_std`; the optimiser's last digits change with the
        BLAS kernel), and ``params``, ``sim`` and ``metric`` are those of the rounded values.
    correlation : ndarray
        Correlation matrix of the estimates.
    rho : float
        Lag-1 autocorrelation of the final window residuals.
    rms_residual : float
        RMS of the window residuals at the fit [m].
    success : bool
        scipy's success flag; ``message`` its reason.
    nfev : int
        Replays run.
    params : ServoParams
        Parameters with the fitted values.
    sim : SimulationResult
        Replay at the fit.
    metric : ValidationMetric
        The paper's metric at the fit.
    bounds : dict
        The bounds used.
    sensitivity : dict
        Change of the window residuals for each parameter's difference step, relative to
        their size at the fit [-] (the check of the module notes: >= :data:`FLAT_RTOL`).
    spec : ReplaySpec
        The specification used.
    """

    names: tuple
    values: dict
    std: dict
    std_ar1: dict
    correlation: np.ndarray
    rho: float
    rms_residual: float
    success: bool
    message: str
    nfev: int
    params: ServoParams
    sim: SimulationResult = field(repr=False)
    metric: ValidationMetric = field(repr=False)
    bounds: dict = field(default_factory=dict)
    sensitivity: dict = field(default_factory=dict)
    spec: ReplaySpec | None = field(default=None, repr=False)

    def summary(self) -> str:
        parts = [f"{n} = {self.values[n]:.6g} +/- {self.std_ar1[n]:.2g}" for n in self.names]
        return "least squares: " + ", ".join(parts) + f" ({self.nfev} replays)"


def _window_means(e, w):
    if w <= 1:
        return e
    n = e.size // w * w
    if n == 0:
        return np.array([e.mean()])
    return e[:n].reshape(-1, w).mean(axis=1)


def _fit_names(names, fields) -> tuple:
    if isinstance(names, str):
        names = (names,)
    names = tuple(names)
    if not names or len(set(names)) != len(names):
        raise ValueError(f"names must be distinct parameter names, got {show(names)}")
    for n in names:
        if n not in fields:
            raise ValueError(f"names: {show(n)} is not a ServoParams field")
    return names


def _fit_start(names, fields, x0) -> dict:
    start = {n: fields[n] for n in names}
    if x0:
        unknown = sorted(set(x0) - set(names))
        if unknown:
            raise ValueError(f"x0 names {unknown} are not among the fitted names {names}")
        start.update({k: number(f"x0[{k!r}]", v) for k, v in x0.items()})
    return start


def _fit_bounds(names, fields, start, bounds) -> dict:
    bounds = dict(bounds or {})
    unknown = sorted(set(bounds) - set(names))
    if unknown:
        raise ValueError(f"bounds given for {unknown}, which are not fitted")
    bnd = {}
    for n in names:
        if n in bounds:
            try:
                lo, hi = bounds[n]
            except (TypeError, ValueError):
                raise ValueError(f"bounds for {n} must be (lo, hi), got {show(bounds[n])}") \
                    from None
            lo, hi = number(f"bounds[{n!r}] lo", lo), number(f"bounds[{n!r}] hi", hi)
        elif n in DEFAULT_BOUNDS:
            lo, hi = DEFAULT_BOUNDS[n]
            if n == "Fdf" and hi is None:
                hi = fields["Fsfmax"] if "Fsfmax" not in names else DEFAULT_BOUNDS["Fsfmax"][1]
            if n == "Fsfmax" and lo is None:
                lo = fields["Fdf"] if "Fdf" not in names else 0.0
        else:
            raise ValueError(f"bounds: no default for {n!r}; give bounds={{{n!r}: (lo, hi)}}")
        if not lo < hi:
            raise ValueError(f"bounds for {n} must be finite with lo < hi, got ({lo}, {hi})")
        if not lo <= start[n] <= hi:
            raise ValueError(f"start value {n} = {start[n]:g} is outside its bounds "
                             f"[{lo:g}, {hi:g}]")
        bnd[n] = (lo, hi)
    if "Fdf" in names and "Fsfmax" in names and bnd["Fdf"][1] > bnd["Fsfmax"][0]:
        raise ValueError(f"fitting Fdf and Fsfmax together needs Fdf's upper bound "
                         f"({bnd['Fdf'][1]:g}) <= Fsfmax's lower bound ({bnd['Fsfmax'][0]:g}) "
                         f"so that Fdf <= Fsfmax holds everywhere")
    return bnd


def _sensitivity(sol, names, diff_step) -> dict:
    """Per parameter: ||change of the residuals over its difference step|| / ||residuals||;
    a CalibrationError for a parameter the record does not constrain (< FLAT_RTOL)."""
    step = diff_step * np.maximum(1.0, np.abs(sol.x))
    change = np.linalg.norm(sol.jac, axis=0) * step
    size = float(np.linalg.norm(sol.fun))
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(change > 0, change / size if size > 0 else np.inf, 0.0)
    for n, r in zip(names, rel):
        if not r >= FLAT_RTOL:
            raise CalibrationError(
                f"the record does not constrain {n}: a {100 * diff_step:g} % step of it "
                f"changes the window residuals by {100 * r:.2g} % of their size at the fit "
                f"(at least {100 * FLAT_RTOL:g} % needed; its Jacobian column is ~0); a record "
                f"needs reference edges / motion that {n} changes")
    return {n: float(r) for n, r in zip(names, rel)}


def _uncertainty(sol, p):
    """Residual variance, lag-1 autocorrelation, covariance (scaled), its inflation."""
    dof = max(sol.fun.size - p, 1)
    s2 = 2.0 * sol.cost / dof
    J = sol.jac
    try:
        cov_z = np.linalg.inv(J.T @ J) * s2
    except np.linalg.LinAlgError:
        cov_z = np.full((p, p), np.nan)
    res = sol.fun
    rho = 0.0
    if res.size > 2 and np.dot(res, res) > 0:
        rho = float(np.dot(res[1:], res[:-1]) / np.dot(res, res))
    infl = (1 + rho) / (1 - rho) if 0 < rho < 1 else 1.0
    return s2, rho, cov_z, infl


def fit_parameters(data: RigData, names=("C", "mass", "Fdf"), spec: ReplaySpec | None = None,
                   *, bounds: dict | None = None, x0: dict | None = None, window: float = 0.5,
                   diff_step: float = 0.02, max_nfev: int = 200, **legacy) -> FitResult:
    """Bounded least-squares calibration of several parameters (scipy ``least_squares``).

    Minimises the sum of squares of the window means of y_sim - y_exp over the stable part
    (see the module notes for why window means and a 2 % difference step).

    Parameters
    ----------
    data : RigData
        The measured record.
    names : sequence of str
        Parameters to fit (:class:`ServoParams` fields). Default C, mass, Fdf.
    spec : ReplaySpec or ServoParams, optional
        How the record is replayed and which part is fitted; its params give the start
        values and all other parameters (default ``ReplaySpec()``; a ServoParams stands for
        ``ReplaySpec(params=...)``).
    bounds : dict, optional
        name -> (lo, hi) [parameter's unit]; missing ones from :data:`DEFAULT_BOUNDS`.
    x0 : dict, optional
        Start values overriding the spec's params.
    window : float
        Window of the residual means [s]; 0 fits every sample. Default 0.5.
    diff_step : float
        Relative finite-difference step of each parameter, in (0, 0.5). Default 0.02.
    max_nfev : int
        Limit on replays, passed to scipy.
    **legacy
        The old keyword arguments ``params``, ``replay``, ``controller``, ``stable_from``,
        ``edge_skip``, ``u0``, ``supply``: deprecated, kept for one release.

    Returns
    -------
    FitResult

    Raises
    ------
    CalibrationError
        A fitted parameter the record does not constrain (module notes), or a fit that
        reached an invalid parameter set.
    RigDataError
        The record's sample time cannot be replayed.
    """
    from scipy.optimize import least_squares
    spec = _spec("fit_parameters", spec, legacy)
    ev = _Evaluator(data, spec)
    fields = ev.base.as_dict()
    names = _fit_names(names, fields)
    start = _fit_start(names, fields, x0)
    bnd = _fit_bounds(names, fields, start, bounds)
    window = number("window", window, "s", nonneg=True)
    w = max(1, int(round(window / ev.data.Ts)))
    diff_step = in_range("diff_step", diff_step, 0.0, 0.5, lo_open=True, hi_open=True)
    max_nfev = integer("max_nfev", max_nfev, minimum=1)
    scale = np.array([abs(start[n]) if start[n] != 0 else 0.5 * (bnd[n][0] + bnd[n][1]) or 1.0
                      for n in names])
    mask = ev.mask

    def values_of(z):
        return {n: float(zi * s) for n, zi, s in zip(names, z, scale)}

    def residual(z):
        sim, _ = ev.run(values_of(z))
        return _window_means((sim.y - ev.data.y)[mask], w)

    z0 = np.array([start[n] for n in names]) / scale
    lb = np.array([bnd[n][0] for n in names]) / scale
    ub = np.array([bnd[n][1] for n in names]) / scale
    try:
        sol = least_squares(residual, z0, bounds=(lb, ub), diff_step=diff_step, x_scale=1.0,
                            max_nfev=max_nfev)
    except ParameterError as exc:
        raise CalibrationError(f"the fit reached an invalid parameter set: {exc}") from None
    try:
        sensitivity = _sensitivity(sol, names, diff_step)
    except CalibrationError as exc:
        still = _reference_still(data)
        raise CalibrationError(f"{exc}{f'; {still}' if still else ''} "
                               f"({_record_text(data)})") from None
    s2, rho, cov_z, infl = _uncertainty(sol, len(names))
    sd = np.sqrt(np.clip(np.diag(cov_z), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_z / np.outer(sd, sd)
    std = {n: float(sd[i] * scale[i]) for i, n in enumerate(names)}
    # rounded below the standard deviation before the replay: the optimiser's last digits
    # depend on the BLAS kernel (workbench._precision)
    values = {n: to_std(v, std[n]) for n, v in values_of(sol.x).items()}
    sim, met = ev.run(values)
    return FitResult(names=names, values=values, std=std,
                     std_ar1={n: float(sd[i] * scale[i] * math.sqrt(infl))
                              for i, n in enumerate(names)},
                     correlation=corr, rho=rho, rms_residual=float(math.sqrt(s2)),
                     success=bool(sol.success), message=str(sol.message), nfev=ev.nfev,
                     params=ev.params_for(values), sim=sim, metric=met, bounds=bnd,
                     sensitivity=sensitivity, spec=spec)
