"""Tracking metrics of a closed-loop run: integral errors, and step metrics per reference edge.

A run is three equally long arrays: sample times t [s] (strictly increasing), reference r [m]
and position y [m], or a :class:`~workbench.SimulationResult` holding them. The error is
``e = r - y`` [m].

Conventions (one place, so that every number in the figure sets means the same)
--------------------------------------------------------------------------------
* **Integrals** use the left rectangle rule: sample k stands for ``[t_k, t_(k+1))``, the same
  interval over which the simulator holds r and u, and the last sample has weight 0. So
  ``IAE = sum_k |e_k| (t_(k+1) - t_k)`` covers ``[t_0, t_(n-1)]`` exactly, and the integrals of
  the segments between edges add up to the integral of the whole run. For a smooth error the
  difference from the exact integral is at most ``max|de/dt| Ts T / 2``.
* **ITAE** ``= sum_k (t_k - t_0) |e_k| dt_k``, with t_0 the start of the run, or of the segment
  for the per-edge values. **RMS** ``= sqrt(sum_k e_k^2 dt_k / (t_(n-1) - t_0))``.
* **Edges** of a piecewise-constant reference are the samples k >= 1 with
  ``|r_k - r_(k-1)| > tol``. Segment i runs from its edge to the next edge (or to the end of
  the run); segment 0 starts at t_0 and is labelled ``"start"`` (its "step" is from the initial
  position y_0 to r_0, so it depends on the initial condition and is left out of the averages).
* **Step metrics of a segment** (only where r is constant over it; NaN otherwise) are measured
  from the position at the edge, ``y_s = y(t_edge)``, towards the new level r_s:

  - *rise time*: from ``y_s + 0.1 (r_s - y_s)`` to ``y_s + 0.9 (r_s - y_s)``, each crossing
    linearly interpolated between samples (a first-order response ``1 - exp(-t/tau)`` gives
    ``tau ln 9 = 2.197 tau``); NaN if the 90 % level is never reached;
  - *time to band*: from the edge to the first time ``|e| <= band`` (default 1 mm),
    interpolated; NaN if never;
  - *settling time*: from the edge to the time after which ``|e| <= band`` holds up to the end
    of the segment; NaN if the last sample of the segment is still outside;
  - *overshoot*: the largest excursion beyond r_s in the direction of the step [m], >= 0, and
    as a percentage of ``|r_s - y_s|``;
  - *steady-state error*: the mean of ``|e|`` over the samples of the last ``ss_fraction``
    (default 20 %, 2 s of a 10 s pulse half-period) of the segment [m]. It is computed for
    every segment and for the whole run (for a sine it is then the mean error of the last part).

  Steps smaller than the band (``|r_s - y_s| <= band``) have no rise time or overshoot
  percentage (NaN).
* **Actuator and contact metrics** (:func:`edge_metrics`, needing the result's command and
  friction mode): the *end-stop contact time* is the time [s] spent in the friction mode
  ``endstop``, each sample standing for ``[t_k, t_(k+1))`` like the integrals; the *valve-command
  total variation* is ``sum_k |u_k - u_(k-1)|`` [V] of the applied (saturated) command, the difference
  ``u_k - u_(k-1)`` belonging to sample k (so the segments' variations add up to the run's). Whether a
  response *stays* within a band after a delay d is ``settling_time(band) <= d``: it reached the
  band by the edge + d and never left it up to the next edge.

The arithmetic is compiled (:mod:`workbench._metrics_compiled`), one implementation shared
with the ensembles' reduction of each run; sums are taken sample by sample in time order.

Examples
--------
>>> import numpy as np
>>> from workbench import metrics
>>> t = np.arange(0, 10.001, 0.001)
>>> r = np.where(t >= 2.0, 0.05, 0.0)
>>> y = np.where(t >= 2.0, 0.05 * (1 - np.exp(-(t - 2.0) / 0.5)), 0.0)
>>> m = metrics.tracking_metrics(t, r, y)
>>> m.edges.tolist(), round(m.segments[1]["rise_time"], 4)     # 2.197 tau, tau = 0.5 s
([2000], 1.0986)
>>> round(m.overall["iae"], 6)    # 0.05 m x 0.5 s, plus the rectangle rule's 0.05 m x Ts / 2
0.025025
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _checks
from . import _metrics_compiled as _K

__all__ = ["METRIC_UNITS", "EDGE_UNITS", "TrackingMetrics", "find_edges", "is_piecewise_constant",
           "iae", "itae", "rms_error", "max_abs_error", "rise_time", "time_to_band",
           "settling_time", "overshoot", "steady_state_error", "tracking_metrics", "endstop_time",
           "total_variation", "band_label", "edge_metrics", "BAND", "segment_arrays",
           "segment_dict", "segment_bounds"]

#: Units of every metric in :class:`TrackingMetrics` (``overall`` and ``segments``).
METRIC_UNITS = dict(t_start="s", t_end="s", r="m", y_start="m", step="m", iae="m s",
                    itae="m s^2", rms="m", max_abs_error="m", rise_time="s", t_band="s",
                    settling_time="s", overshoot="m", overshoot_pct="%", ss_error="m")

#: Default settling band [m].
BAND = 1e-3


# ------------------------------------------------------------------------------ validation
def _series(name, x, n=None):
    """A finite 1-D float array (of the length of t when `n` is given): the library rule of
    :mod:`workbench._checks` (strings, bools and complex values are TypeErrors)."""
    arr = _checks.series(name, x, min_length=0)
    if n is not None and arr.size != n:
        raise ValueError(f"{name} must have the length of t ({n}), got {arr.size}")
    return arr


def _time(t, min_len=2):
    t = _series("t", t)
    if t.size < min_len:
        raise ValueError(f"t must have at least {min_len} samples, got {t.size}")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise ValueError(f"t must be strictly increasing, got t[{k}] = {t[k]} >= "
                         f"t[{k + 1}] = {t[k + 1]}")
    return t


def _te(t, e, name="e"):
    t = _time(t)
    return t, _series(name, e, t.size)


def _positive(name, value, unit):
    return _checks.number(name, value, unit, positive=True)


def _fraction(name, value, lo_open=True):
    return _checks.fraction(name, value, open_low=lo_open)


def _finite_float(name, value, unit):
    return _checks.number(name, value, unit)


# ------------------------------------------------------------------------------ edges
def find_edges(r, tol: float = 1e-9) -> np.ndarray:
    """Indices k >= 1 at which the reference jumps: ``|r_k - r_(k-1)| > tol``.

    Parameters
    ----------
    r : array_like
        Reference samples [m].
    tol : float
        Smallest change counted as an edge [m] (> 0). Default 1e-9 m.

    Returns
    -------
    ndarray of int
        Sample indices of the edges (the first sample at the new level).

    Examples
    --------
    >>> find_edges([0.0, 0.0, 0.1, 0.1, -0.1]).tolist()
    [2, 4]
    """
    r = _series("r", r)
    tol = _positive("tol", tol, "m")
    return np.flatnonzero(np.abs(np.diff(r)) > tol) + 1


def is_piecewise_constant(r, tol: float = 1e-9, min_samples: int = 5) -> bool:
    """True if every segment between edges, except the last, has >= `min_samples` samples.

    A sampled sine changes at every sample and is not piecewise constant; the paper's pulse is.

    Parameters
    ----------
    r : array_like
        Reference samples [m].
    tol : float
        Edge threshold [m] (:func:`find_edges`).
    min_samples : int
        Shortest allowed segment [samples] (>= 1).

    Examples
    --------
    >>> import numpy as np
    >>> is_piecewise_constant(np.repeat([0.0, 1.0, 0.0], 10)), is_piecewise_constant(np.sin(np.arange(50.0)))
    (True, False)
    """
    if isinstance(min_samples, bool) or not isinstance(min_samples, (int, np.integer)) \
            or min_samples < 1:
        raise ValueError(f"min_samples must be an integer >= 1, got {min_samples!r}")
    r = _series("r", r)
    bounds = np.concatenate([[0], find_edges(r, tol), [r.size]])
    lengths = np.diff(bounds)[:-1]
    return bool(np.all(lengths >= min_samples))


def segment_bounds(r) -> np.ndarray:
    """The segment bounds of a run's reference r [m] (samples): 0, the edges of a
    piecewise-constant reference (:func:`find_edges`; none for a sine), n (what
    :func:`tracking_metrics` splits the run at)."""
    idx = find_edges(r) if is_piecewise_constant(r) else np.zeros(0, int)
    return np.concatenate([[0], idx, [r.size]]).astype(np.int64)


# ------------------------------------------------------------------------------ integrals
def iae(t, e, t_stop: float | None = None) -> float:
    """Integral of the absolute error [m s], left rectangle rule (module conventions).

    Parameters
    ----------
    t : array_like
        Sample times [s], strictly increasing.
    e : array_like
        Error r - y [m].
    t_stop : float, optional
        End [s] of the last sample's interval, >= t[-1]: the last sample counts for
        ``t_stop - t[-1]``. Default: it ends the integral (weight 0). A run whose every sample
        stands for one sample period Ts (the figure sets' IAE of a whole run, ``sum |e_k| Ts``
        over all samples) passes ``t[-1] + Ts``.

    Examples
    --------
    >>> iae([0.0, 1.0, 2.0], [1.0, -2.0, 5.0])    # |1| x 1 s + |-2| x 1 s; the last sample ends it
    3.0
    >>> iae([0.0, 1.0, 2.0], [1.0, -2.0, 5.0], t_stop=3.0)    # ... plus |5| x 1 s
    8.0
    """
    if t_stop is None:
        return float(_integrals(*_te(t, e))[0])
    t = _time(t, min_len=1)                # one sample is an integral with t_stop
    e = _series("e", e, t.size)
    t_stop = _finite_float("t_stop", t_stop, "s")
    if not t_stop >= t[-1]:
        raise ValueError(f"t_stop must be >= the last sample time {t[-1]:g} s, got {t_stop!r}")
    return float(_integrals(t, e, t_stop)[0])


def itae(t, e, t0: float | None = None) -> float:
    """Integral of time times absolute error [m s^2]: ``sum (t_k - t0) |e_k| dt_k``.

    Parameters
    ----------
    t : array_like
        Sample times [s].
    e : array_like
        Error [m].
    t0 : float, optional
        Time origin [s]. Default t[0].

    Examples
    --------
    >>> itae([0.0, 1.0, 2.0, 3.0], [1.0, 1.0, 1.0, 1.0])    # 0 + 1 + 2
    3.0
    """
    t, e = _te(t, e)
    t0 = float(t[0]) if t0 is None else _finite_float("t0", t0, "s")
    return float(_integrals(t, e, t0=t0)[1])


def rms_error(t, e) -> float:
    """Root-mean-square error [m] over ``[t_0, t_(n-1)]``, time-weighted like :func:`iae`.

    Examples
    --------
    >>> rms_error([0.0, 1.0, 2.0], [3.0, -3.0, 100.0])
    3.0
    """
    acc = _integrals(*_te(t, e))
    return float(math.sqrt(acc[2] / acc[3]))


def max_abs_error(e) -> float:
    """Largest |e| [m].

    Examples
    --------
    >>> max_abs_error([0.001, -0.003, 0.002])
    0.003
    """
    e = _series("e", e)
    if e.size == 0:
        raise ValueError("e must not be empty")
    return float(_K.max_abs(e))


def steady_state_error(t, e, fraction: float = 0.2) -> float:
    """Mean |e| [m] over the samples in the last `fraction` of the time span.

    Parameters
    ----------
    t : array_like
        Sample times [s].
    e : array_like
        Error [m].
    fraction : float
        Part of the span ``t_(n-1) - t_0`` at the end that counts, in (0, 1]. Default 0.2.

    Examples
    --------
    >>> steady_state_error([0.0, 1.0, 2.0, 3.0, 4.0], [9.0, 9.0, 9.0, 1.0, -3.0], 0.25)
    2.0
    """
    t, e = _te(t, e)
    fraction = _fraction("fraction", fraction)
    return float(_K.ss_error(t, e, fraction))


# ------------------------------------------------------------------------------ step metrics
def _integrals(t, e, t_stop=math.nan, t0=None):
    """[IAE, ITAE about t0 (default t[0]), sum e^2 dt, sum dt] (compiled)."""
    acc = np.empty(4)
    _K.integrals(t, e, t_stop, float(t[0]) if t0 is None else t0, acc)
    return acc


def rise_time(t, y, target: float, start: float | None = None, lo: float = 0.1,
              hi: float = 0.9) -> float:
    """Time [s] from the `lo` to the `hi` fraction of the step from `start` to `target`.

    Parameters
    ----------
    t : array_like
        Sample times [s].
    y : array_like
        Position [m].
    target : float
        The level stepped to [m].
    start : float, optional
        The level stepped from [m]. Default y[0].
    lo, hi : float
        Fractions of the step, 0 <= lo < hi <= 1. Default 0.1 and 0.9.

    Returns
    -------
    float
        Rise time [s] (crossings interpolated linearly); NaN if the step is zero or the `hi`
        level is never reached.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 10.0, 100001)
    >>> round(rise_time(t, 1.0 - np.exp(-t), 1.0), 4)       # ln 9
    2.1972
    """
    t = _time(t)
    y = _series("y", y, t.size)
    target = _finite_float("target", target, "m")
    start = float(y[0]) if start is None else _finite_float("start", start, "m")
    lo, hi = _fraction("lo", lo, lo_open=False), _fraction("hi", hi)
    if not lo < hi:
        raise ValueError(f"lo must be < hi, got lo = {lo}, hi = {hi}")
    # the first sample at or past `hi` cannot come before the first one at or past `lo`
    return _float(_K.rise_time(t, y, target, start, lo, hi))


def time_to_band(t, e, band: float = BAND) -> float:
    """Time [s] from t[0] to the first time ``|e| <= band`` (interpolated); NaN if never.

    Examples
    --------
    >>> time_to_band([0.0, 1.0, 2.0, 3.0], [0.004, 0.003, 0.0, 0.0], 0.001)   # |e| = 1 mm at 1.667 s
    1.6666666666666665
    """
    t, e = _te(t, e)
    band = _positive("band", band, "m")
    return _float(_K.time_to_band(t, e, band))


def settling_time(t, e, band: float = BAND) -> float:
    """Time [s] from t[0] after which ``|e| <= band`` up to the last sample (interpolated).

    Returns 0 if |e| never leaves the band, NaN if the last sample is outside it.

    Examples
    --------
    >>> settling_time([0.0, 1.0, 2.0, 3.0, 4.0], [0.004, 0.0, 0.003, 0.0, 0.0], 0.001)
    2.6666666666666665
    """
    t, e = _te(t, e)
    band = _positive("band", band, "m")
    return _float(_K.settling_time(t, e, band))


def overshoot(y, target: float, start: float | None = None, relative: bool = False) -> float:
    """Largest excursion of y beyond `target` in the direction of the step, >= 0.

    Parameters
    ----------
    y : array_like
        Position [m].
    target : float
        Level stepped to [m].
    start : float, optional
        Level stepped from [m]. Default y[0].
    relative : bool
        Return it as a percentage of ``|target - start|`` [%] instead of metres.

    Returns
    -------
    float
        Overshoot [m] (or [%]); NaN for a zero step.

    Examples
    --------
    >>> overshoot([0.0, 0.8, 1.1, 0.95, 1.0], 1.0), overshoot([0.0, 1.2, 1.0], 1.0, relative=True)
    (0.10000000000000009, 19.999999999999996)
    """
    y = _series("y", y)
    if y.size == 0:
        raise ValueError("y must not be empty")
    target = _finite_float("target", target, "m")
    start = float(y[0]) if start is None else _finite_float("start", start, "m")
    return _float(_K.overshoot(y, target, start, bool(relative)))


# ------------------------------------------------------------------------------ whole runs
@dataclass
class TrackingMetrics:
    """Metrics of one run: over the whole run, and per segment between reference edges.

    Attributes
    ----------
    overall : dict
        ``iae`` [m s], ``itae`` [m s^2], ``rms`` [m], ``max_abs_error`` [m], ``ss_error`` [m]
        (mean |e| over the last ``ss_fraction`` of the run), ``t_start``, ``t_end`` [s].
    segments : list of dict
        One per segment (keys in :data:`METRIC_UNITS` plus ``index`` (sample of the edge),
        ``kind`` ("start" for segment 0, "edge" for a detected edge, "split" for a
        user-given boundary) and ``constant`` (r constant over it)).
    edges : ndarray of int
        Sample indices where the segments after the first begin.
    band : float
        Settling band [m].
    ss_fraction : float
        End fraction of a segment used for the steady-state error [-].
    """

    overall: dict
    segments: list = field(default_factory=list)
    edges: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    band: float = BAND
    ss_fraction: float = 0.2

    def summary(self, include_start: bool = False) -> dict:
        """Averages over the edges (segment 0 left out unless `include_start`).

        Returns ``n_edges``, ``n_band_missed`` (edges whose error never entered the band) and
        the means of ``rise_time``, ``t_band``, ``settling_time``, ``overshoot``,
        ``overshoot_pct`` and ``ss_error`` over the edges where they are defined (NaN if none),
        plus the worst (largest) ``t_band`` and ``ss_error``.
        """
        segs = [s for s in self.segments if include_start or s["kind"] != "start"]
        out = dict(n_edges=len(segs),
                   n_band_missed=int(sum(math.isnan(s["t_band"]) for s in segs)))
        for k in ("rise_time", "t_band", "settling_time", "overshoot", "overshoot_pct",
                  "ss_error"):
            vals = np.array([s[k] for s in segs], dtype=float)
            ok = vals[~np.isnan(vals)]
            out[f"mean_{k}"] = float(ok.mean()) if ok.size else math.nan
        for k in ("t_band", "ss_error"):
            vals = np.array([s[k] for s in segs], dtype=float)
            out[f"max_{k}"] = float(np.max(vals)) if vals.size and not np.any(np.isnan(vals)) \
                else math.nan
        return out

    def rows(self, keys=None) -> list:
        """The segments as a list of dicts restricted to `keys` (default: every metric)."""
        keys = list(METRIC_UNITS) if keys is None else list(keys)
        return [{k: s[k] for k in ["kind"] + keys} for s in self.segments]


def _unpack(result_or_t, r, y):
    if r is None and y is None:
        res = result_or_t
        try:
            return res.t, res.r, res.y
        except AttributeError:
            raise TypeError("pass a SimulationResult, or the arrays t, r, y; got "
                            f"{type(res).__name__} alone") from None
    if r is None or y is None:
        raise TypeError("pass both r and y with t (or a SimulationResult alone)")
    return result_or_t, r, y


def _segment(t, r, y, i0, i1, kind, band, ss_fraction, t_stop):
    """Metrics of samples i0..i1-1; the segment ends at t_stop (the next edge's time)."""
    ts, rs, ys = t[i0:i1], r[i0:i1], y[i0:i1]
    out, band_out = segment_arrays(ts, rs, ys, rs - ys, t_stop, (band,), ss_fraction)
    return segment_dict(out, band_out[0], int(i0), kind, ts, rs, ys, t_stop)


def segment_arrays(t, r, y, e, t_stop, bands, ss_fraction):
    """(out, band_out) of :func:`workbench._metrics_compiled.segment` for a segment's samples;
    t_stop None for a segment that ends with the run."""
    out = np.empty(_K.N_SEG)
    bands = np.asarray(bands, dtype=float)
    band_out = np.empty((bands.size, 2))
    _K.segment(t, r, y, e, math.nan if t_stop is None else float(t_stop), float(bands[0]),
               ss_fraction, bands, out, band_out)
    return out, band_out


def segment_dict(out, band_out, index, kind, ts, rs, ys, t_stop) -> dict:
    """A segment of :class:`TrackingMetrics` from the compiled rows (`band_out`: the
    (time to band, settling time) of its band)."""
    constant = bool(out[0])
    level, y_start = float(rs[0]), float(ys[0])
    seg = dict(index=int(index), kind=kind, constant=constant, t_start=float(ts[0]),
               t_end=float(t_stop if t_stop is not None else ts[-1]), r=level if constant
               else math.nan, y_start=y_start, step=level - y_start if constant else math.nan)
    for name, v in zip(_K.SEG_FIELDS[1:], out[1:]):
        seg[name] = _float(v)
    seg["t_band"], seg["settling_time"] = _float(band_out[0]), _float(band_out[1])
    return seg


def _float(v) -> float:
    """v as a float; NaN as the one ``math.nan`` (so rows holding it compare equal)."""
    v = float(v)
    return math.nan if v != v else v


def tracking_metrics(result_or_t, r=None, y=None, *, band: float = BAND,
                     ss_fraction: float = 0.2, edges=None, tol: float = 1e-9) -> TrackingMetrics:
    """Overall and per-segment tracking metrics (module conventions).

    Parameters
    ----------
    result_or_t : SimulationResult or array_like
        A run (its ``t``, ``r``, ``y`` are used), or the sample times t [s].
    r, y : array_like, optional
        Reference and position [m], when `result_or_t` is t.
    band : float
        Settling band [m] (> 0). Default 1e-3 (1 mm).
    ss_fraction : float
        End fraction of each segment (and of the run) for the steady-state error, in (0, 1].
        Default 0.2.
    edges : None, "auto", "none" or array_like of float
        Where segments begin: ``None``/``"auto"`` detects the edges of a piecewise-constant
        reference (:func:`find_edges`) and uses none if the reference is not piecewise
        constant (:func:`is_piecewise_constant`, e.g. a sine); ``"none"`` gives the whole run
        as one segment; an array gives split times [s] (each segment then starts at the first
        sample at or after the time; step metrics only where r is constant over the segment).
    tol : float
        Edge threshold [m].

    Returns
    -------
    TrackingMetrics

    Raises
    ------
    ValueError
        For arrays of different lengths, non-finite values, times that do not increase, fewer
        than two samples, a non-positive band or a fraction outside (0, 1].

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(30) * 0.1
    >>> r = np.repeat([0.0, 0.01, 0.0], 10)
    >>> m = tracking_metrics(t, r, r.copy())
    >>> [s["kind"] for s in m.segments], m.edges.tolist(), m.overall["iae"]
    (['start', 'edge', 'edge'], [10, 20], 0.0)
    """
    t, r, y = _unpack(result_or_t, r, y)
    t = _time(t)
    r, y = _series("r", r, t.size), _series("y", y, t.size)
    band = _positive("band", band, "m")
    ss_fraction = _fraction("ss_fraction", ss_fraction)
    e = r - y
    acc = _integrals(t, e)
    overall = dict(t_start=float(t[0]), t_end=float(t[-1]), iae=float(acc[0]),
                   itae=float(acc[1]), rms=float(math.sqrt(acc[2] / acc[3])),
                   max_abs_error=float(_K.max_abs(e)),
                   ss_error=float(_K.ss_error(t, e, ss_fraction)))
    kind = "edge"
    if edges is None or (isinstance(edges, str) and edges == "auto"):
        idx = find_edges(r, tol) if is_piecewise_constant(r, tol) else np.zeros(0, dtype=int)
    elif isinstance(edges, str) and edges == "none":
        idx = np.zeros(0, dtype=int)
    elif isinstance(edges, str):
        raise ValueError(f"edges must be 'auto', 'none' or an array of times [s], got {edges!r}")
    else:
        times = _series("edges", np.atleast_1d(edges))
        bad = times[(times <= t[0]) | (times > t[-1])]
        if bad.size:
            raise ValueError(f"edges must be split times inside (t[0], t[-1]] = ({t[0]:g}, "
                             f"{t[-1]:g}] s, got {bad[0]}")
        idx = np.unique(np.searchsorted(t, np.sort(times) - 1e-12 * max(1.0, abs(t[-1])),
                                        side="left"))
        kind = "split"
    bounds = np.concatenate([[0], idx, [t.size]]).astype(int)
    segments = []
    for i in range(bounds.size - 1):
        i0, i1 = int(bounds[i]), int(bounds[i + 1])
        t_stop = float(t[i1]) if i1 < t.size else None
        segments.append(_segment(t, r, y, i0, i1, "start" if i == 0 else kind, band,
                                 ss_fraction, t_stop))
    return TrackingMetrics(overall=overall, segments=segments, edges=idx.astype(int),
                           band=band, ss_fraction=ss_fraction)


# ------------------------------------------------------------------------------ actuator
def endstop_time(result_or_t, mode=None, endstop: int | None = None) -> float:
    """Time [s] spent at an end stop: the sum of ``dt_k`` over the samples whose friction mode
    is ``endstop`` (left rectangle rule, module conventions).

    Parameters
    ----------
    result_or_t : SimulationResult or array_like
        A run (its ``t``, ``mode`` and ``mode_names`` are used), or the sample times t [s].
    mode : array_like of int, optional
        Friction-mode codes per sample, when `result_or_t` is t.
    endstop : int, optional
        The end-stop mode code. Default: from the result's ``mode_names``, else the base
        model's (:data:`workbench.model.ENDSTOP`).

    Examples
    --------
    >>> endstop_time([0.0, 0.5, 1.0, 1.5], [0, 3, 3, 3])    # the last sample has weight 0
    1.0
    """
    if mode is None:
        try:
            t, mode = result_or_t.t, result_or_t.mode
        except AttributeError:
            raise TypeError("pass a SimulationResult, or the arrays t and mode; got "
                            f"{type(result_or_t).__name__} alone") from None
    else:
        t = result_or_t
    t = _time(t)
    mode = _series("mode", mode, t.size)
    if endstop is None:
        endstop = _endstop_code(result_or_t)
    return float(_K.mode_time(t, mode, float(endstop), math.nan))


def total_variation(u) -> float:
    """Total variation ``sum_k |u_k - u_(k-1)|`` of a command [V] (0 for one sample).

    Examples
    --------
    >>> total_variation([5.0, 6.0, 4.0, 4.0])
    3.0
    """
    u = _series("u", u)
    if u.size == 0:
        raise ValueError("u must not be empty")
    return float(_K.total_variation(u))


def band_label(band: float) -> str:
    """Key suffix of a band in :func:`edge_metrics`: the band in mm, e.g. ``"0.05mm"``.

    Examples
    --------
    >>> band_label(1e-3), band_label(5e-5)
    ('1mm', '0.05mm')
    """
    return f"{_positive('band', band, 'm') * 1e3:.6g}mm"


#: Units of the per-edge keys of :func:`edge_metrics` (per band: ``t_<band>`` [s],
#: ``settle_<band>`` [s], ``stays_<band>`` [bool]).
EDGE_UNITS = dict(t_edge="s", r="m", y_start="m", step="m", rise_time="s", overshoot="m",
                  ss_error="m", iae="m s", max_abs_error_after="m", endstop_time="s", tv="V")


def edge_metrics(result, *, bands=(BAND,), within: float = 1.0, ss_fraction: float = 0.2,
                 tol: float = 1e-9) -> list:
    """Per-edge step, band, contact and actuator metrics of a run with a piecewise-constant
    reference (module conventions).

    Parameters
    ----------
    result : SimulationResult
        The run (``t``, ``r``, ``y``, ``u``, ``mode``).
    bands : sequence of float
        Bands [m] for the time to band, the settling time and whether the response stays.
        Default (1 mm,).
    within : float
        The delay after the edge [s] by which the response must be in the band and stay
        (``stays_<band>``), and from which ``max_abs_error_after`` is taken. Default 1 s.
    ss_fraction : float
        End fraction of the segment for the steady-state error, in (0, 1].
    tol : float
        Edge threshold [m].

    Returns
    -------
    list of dict
        One per edge (the start segment left out, and an edge at the last sample, which has
        no response to measure), keys :data:`EDGE_UNITS` plus, per band
        with label L (:func:`band_label`), ``t_L`` (first entry [s] after the edge),
        ``settle_L`` (entry after which it stays [s]) and ``stays_L`` (``settle_L <=
        within``).

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> t = np.arange(0, 4.0, 0.001)
    >>> r = np.where(t >= 1.0, 0.01, 0.0)
    >>> y = np.where(t >= 1.0, 0.01 * (1 - np.exp(-(t - 1.0) / 0.1)), 0.0)
    >>> run = SimpleNamespace(t=t, r=r, y=y, u=10 * r, mode=0 * t)
    >>> row = edge_metrics(run, bands=(1e-3, 5e-5))[0]
    >>> round(row["t_1mm"], 3), round(row["t_0.05mm"], 3), row["stays_0.05mm"], row["tv"]
    (0.23, 0.53, True, 0.1)
    """
    t, r, y = _time(result.t), result.r, result.y
    r, y = _series("r", r, t.size), _series("y", y, t.size)
    u = _series("u", result.u, t.size)
    bands = [_positive("band", b, "m") for b in np.atleast_1d(bands)]
    within = _positive("within", within, "s")
    m = tracking_metrics(t, r, y, band=bands[0], ss_fraction=ss_fraction, tol=tol)
    bounds = list(m.edges) + [t.size]
    e = r - y
    mode = _series("mode", result.mode, t.size)
    code = float(_endstop_code(result))
    rows = []
    for j, seg in enumerate(m.segments[1:]):
        i0, i1 = int(bounds[j]), int(bounds[j + 1])
        if i1 - i0 < 2:
            continue
        ts, es = t[i0:i1], e[i0:i1]
        after = ts >= ts[0] + within - 1e-9 * max(1.0, abs(ts[0]))
        t_stop = float(t[i1]) if i1 < t.size else math.nan
        row = dict(t_edge=seg["t_start"], r=seg["r"], y_start=seg["y_start"], step=seg["step"],
                   rise_time=seg["rise_time"], overshoot=seg["overshoot"],
                   ss_error=seg["ss_error"], iae=seg["iae"],
                   max_abs_error_after=float(_K.max_abs(es[after])) if np.any(after)
                   else math.nan,
                   endstop_time=float(_K.mode_time(ts, mode[i0:i1], code, t_stop)),
                   tv=float(_K.total_variation(u[max(i0 - 1, 0):i1])))
        for b in bands:
            lab = band_label(b)
            row[f"t_{lab}"] = time_to_band(ts, es, b) if ts.size > 1 else math.nan
            row[f"settle_{lab}"] = settling_time(ts, es, b) if ts.size > 1 else math.nan
            row[f"stays_{lab}"] = bool(row[f"settle_{lab}"] <= within)
        rows.append(row)
    return rows


def _endstop_code(result) -> int:
    names = getattr(result, "mode_names", None)
    if names is not None and "endstop" in names:
        return names.index("endstop")
    from ._generated import ENDSTOP
    return ENDSTOP
