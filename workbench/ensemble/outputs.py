"""What an ensemble keeps of each run, and the run itself (on the worker).

Each run is reduced where it ran to a row of numbers, so that an ensemble's memory is bounded
by what the user asks to keep, not by the runs' length:

* over the whole run: ``iae_m_s``, ``itae_m_s2``, ``rms_m``, ``max_abs_error_m``, ``ss_error_m``
  (:func:`workbench.metrics.tracking_metrics`), ``endstop_time_s``
  (:func:`workbench.metrics.endstop_time`) and ``u_tv_V``
  (:func:`workbench.metrics.total_variation`, the valve command's total variation);
* over the reference's edges (segment 0, the start, left out): ``edges`` and, aggregated as
  the mean and the max over the edges, ``rise_time``, ``overshoot`` [m], ``overshoot_pct``,
  ``ss_error`` [m] and, for each settling band, the time to the band ``t_band_<band>`` and the
  settling time ``settling_<band>`` [s], with ``edges_missed_<band>`` (edges that never reach
  it). A mean is over the edges where the metric is defined; a max is NaN when an edge has no
  value (never reached the band). Band labels: 1e-3 m is ``1mm``, 5e-5 m ``50um``;
* optionally every edge's values (``per_edge=True``: ``<metric>_e<k>_<unit>``, k = 1, 2, ...);
* optionally decimated traces (every N-th sample and/or a time window) of chosen signals;
* optionally the user's own numbers (``extra``: a function of the
  :class:`~workbench.SimulationResult` returning a dict of floats; for process and Dask engines
  it must be importable or picklable).

A run that fails is a row too: status ``failed`` (:class:`~workbench.SimulationError`, the
trace up to the failure kept), ``no_rest_state`` (:class:`~workbench.errors.OperatingPointError`)
or ``bad_input`` (a parameter set or controller value refused, e.g. ``Fdf > Fsfmax``), with the
error's first line as its message and NaN metrics.
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from .._checks import flag, integer, number, show

__all__ = ["Outputs", "band_label", "metric_columns", "UNITS", "run_one", "run_chunk",
           "STATUSES"]

#: Status of a run: done, stopped by the simulator, no rest state, refused input.
STATUSES = ("ok", "failed", "no_rest_state", "bad_input")

#: Signals a trace can keep: SimulationResult attribute -> unit.
_SIGNALS = dict(r="m", y="m", v="m/s", pa="Pa", pb="Pa", u="V", e="m", mode="-")

#: The whole-run metrics: column -> (key of TrackingMetrics.overall, unit).
_OVERALL = (("iae_m_s", "iae", "m s"), ("itae_m_s2", "itae", "m s^2"), ("rms_m", "rms", "m"),
            ("max_abs_error_m", "max_abs_error", "m"), ("ss_error_m", "ss_error", "m"))
#: Step metrics of the edges: (segment key, column stem, unit suffix, unit).
_STEP = (("rise_time", "rise_time", "s", "s"), ("overshoot", "overshoot", "m", "m"),
         ("overshoot_pct", "overshoot", "pct", "%"), ("ss_error", "ss_error", "m", "m"))


def band_label(band: float) -> str:
    """Column label of a band [m]: ``1mm``, ``50um``, ``2p5um``.

    Examples
    --------
    >>> band_label(1e-3), band_label(5e-5), band_label(2.5e-6)
    ('1mm', '50um', '2p5um')
    """
    mm = band * 1e3
    if abs(mm - round(mm)) < 1e-9 and round(mm) >= 1:
        return f"{int(round(mm))}mm"
    um = band * 1e6
    if abs(um - round(um)) < 1e-6:
        return f"{int(round(um))}um"
    return f"{um:g}um".replace(".", "p")


@dataclass(frozen=True)
class Outputs:
    """What each run of an ensemble keeps (see the module docstring).

    Parameters
    ----------
    bands : tuple of float
        Settling bands [m] for the times to band and settling times; the first is also the
        band of :func:`~workbench.metrics.tracking_metrics`. Default (1e-3,).
    ss_fraction : float
        End fraction of each segment for the steady-state error, in (0, 1]. Default 0.2.
    per_edge : bool
        Also keep every edge's step metrics. Default False.
    trace_every : int, optional
        Keep every N-th sample of the `signals` (None: no traces unless `trace_window`).
    trace_window : (float, float), optional
        Keep only the samples with t0 <= t <= t1 [s].
    signals : tuple of str
        Signals of the traces: any of r, y, v, pa, pb, u, e, mode. Default ("y", "u").
    extra : callable, optional
        ``extra(result) -> dict`` of the user's own numbers (floats) per run.

    Examples
    --------
    >>> Outputs(bands=(1e-3, 5e-5)).metric_names()[:4]
    ['iae_m_s', 'itae_m_s2', 'rms_m', 'max_abs_error_m']
    >>> Outputs(signals=("y", "x"))
    Traceback (most recent call last):
    ...
    ValueError: signals must be among r, y, v, pa, pb, u, e, mode, got 'x'
    """

    bands: tuple = (1e-3,)
    ss_fraction: float = 0.2
    per_edge: bool = False
    trace_every: int | None = None
    trace_window: tuple | None = None
    signals: tuple = ("y", "u")
    extra: object = None

    def __post_init__(self):
        bands = self.bands
        if isinstance(bands, (int, float)) and not isinstance(bands, bool):
            bands = (bands,)
        if isinstance(bands, str) or not hasattr(bands, "__iter__") or not len(bands):
            raise ValueError(f"bands must be a non-empty list of bands [m], got {show(bands)}")
        bands = tuple(number("bands", b, "m", positive=True) for b in bands)
        labels = [band_label(b) for b in bands]
        if len(set(labels)) != len(labels):
            raise ValueError(f"bands must be distinct, got {show(list(bands))}")
        object.__setattr__(self, "bands", bands)
        object.__setattr__(self, "ss_fraction", number("ss_fraction", self.ss_fraction,
                                                       lo=0.0, hi=1.0, positive=True))
        flag("per_edge", self.per_edge)
        if self.trace_every is not None:
            integer("trace_every", self.trace_every, minimum=1)
        if self.trace_window is not None:
            w = self.trace_window
            if isinstance(w, str) or not hasattr(w, "__len__") or len(w) != 2:
                raise ValueError(f"trace_window must be (t0, t1) [s], got {show(w)}")
            t0, t1 = number("trace_window t0", w[0], "s", nonneg=True), \
                number("trace_window t1", w[1], "s")
            if not t1 > t0:
                raise ValueError(f"trace_window must have t0 < t1, got {show(tuple(w))}")
            object.__setattr__(self, "trace_window", (t0, t1))
        sig = (self.signals,) if isinstance(self.signals, str) else tuple(self.signals)
        for s in sig:
            if s not in _SIGNALS:
                raise ValueError(f"signals must be among {', '.join(_SIGNALS)}, got {show(s)}")
        if not sig:
            raise ValueError("signals must name at least one signal")
        object.__setattr__(self, "signals", sig)
        if self.extra is not None and not callable(self.extra):
            raise TypeError(f"extra must be a callable or None, got {type(self.extra).__name__}")

    @property
    def traces(self) -> bool:
        """True when runs keep traces."""
        return self.trace_every is not None or self.trace_window is not None

    def metric_names(self) -> list:
        """The metric columns every row has (per-edge and extra columns come on top)."""
        return list(metric_columns(self))

    def as_dict(self) -> dict:
        from .spec import callable_name
        return dict(bands=list(self.bands), ss_fraction=self.ss_fraction,
                    per_edge=self.per_edge, trace_every=self.trace_every,
                    trace_window=None if self.trace_window is None else list(self.trace_window),
                    signals=list(self.signals),
                    extra=None if self.extra is None else callable_name(self.extra))

    @classmethod
    def from_dict(cls, d) -> "Outputs":
        """From :meth:`as_dict`'s form (``extra`` cannot be restored from a name)."""
        if not isinstance(d, dict):
            raise ValueError(f"outputs must be a table, got {show(d)}")
        allowed = set(cls.__dataclass_fields__) - {"extra"}
        unknown = sorted(set(d) - allowed)
        if unknown:
            raise ValueError(f"outputs: unknown setting {unknown[0]!r} (allowed: "
                             f"{', '.join(sorted(allowed))})")
        kw = dict(d)
        for k in ("bands", "signals", "trace_window"):
            if isinstance(kw.get(k), list):
                kw[k] = tuple(kw[k])
        return cls(**kw)


def metric_columns(outputs: Outputs) -> dict:
    """Column -> unit of the metrics every row has, in order."""
    cols = {c: u for c, _, u in _OVERALL}
    cols.update(endstop_time_s="s", u_tv_V="V", edges="-")
    for key, stem, suf, unit in _STEP:
        for agg in ("mean", "max"):
            cols[f"{stem}_{agg}_{suf}"] = unit
    for b in outputs.bands:
        lb = band_label(b)
        for stem in ("t_band", "settling"):
            for agg in ("mean", "max"):
                cols[f"{stem}_{lb}_{agg}_s"] = "s"
        cols[f"edges_missed_{lb}"] = "-"
    return cols


#: Units of the columns that are not metrics.
UNITS = dict(run="-", status="-", message="-")


def _agg(vals, how):
    vals = np.asarray(vals, dtype=float)
    if vals.size == 0:
        return math.nan
    if how == "mean":
        ok = vals[~np.isnan(vals)]
        return float(ok.mean()) if ok.size else math.nan
    return float(np.max(vals)) if not np.any(np.isnan(vals)) else math.nan


def reduce(res, outputs: Outputs) -> dict:
    """The row of metrics of one finished run."""
    from .. import metrics
    b0 = outputs.bands[0]
    tm = metrics.tracking_metrics(res, band=b0, ss_fraction=outputs.ss_fraction)
    row = {c: tm.overall[k] for c, k, _ in _OVERALL}
    row["endstop_time_s"] = metrics.endstop_time(res.t, res.mode)
    row["u_tv_V"] = metrics.total_variation(res.u)
    segs = [s for s in tm.segments if s["kind"] != "start"]
    row["edges"] = float(len(segs))
    for key, stem, suf, _ in _STEP:
        vals = [s[key] for s in segs]
        for agg in ("mean", "max"):
            row[f"{stem}_{agg}_{suf}"] = _agg(vals, agg)
    per_band = {b0: segs}
    if len(outputs.bands) > 1:
        per_band.update(_other_bands(res, tm, outputs.bands[1:]))
    for b in outputs.bands:
        lb = band_label(b)
        for key, stem in (("t_band", "t_band"), ("settling_time", "settling")):
            vals = [s[key] for s in per_band[b]]
            for agg in ("mean", "max"):
                row[f"{stem}_{lb}_{agg}_s"] = _agg(vals, agg)
        row[f"edges_missed_{lb}"] = float(sum(math.isnan(s["t_band"]) for s in per_band[b]))
    if outputs.per_edge:
        for k, s in enumerate(segs, start=1):
            for key, stem, suf, _ in _STEP:
                row[f"{stem}_e{k}_{suf}"] = float(s[key])
            for b in outputs.bands:
                sb = per_band[b][k - 1]
                lb = band_label(b)
                row[f"t_band_{lb}_e{k}_s"] = float(sb["t_band"])
                row[f"settling_{lb}_e{k}_s"] = float(sb["settling_time"])
    if outputs.extra is not None:
        extra = outputs.extra(res)
        if not isinstance(extra, dict):
            raise TypeError(f"outputs.extra must return a dict of name -> number, got "
                            f"{type(extra).__name__}")
        for k, v in extra.items():
            if k in row:
                raise ValueError(f"outputs.extra returned {k!r}, a metric column's name")
            row[k] = float(v)
    return row


def _other_bands(res, tm, bands) -> dict:
    """Band -> the edges' ``t_band`` and ``settling_time`` for bands other than tm's, on tm's
    segments (what tracking_metrics(res, band=b) gives, without its other metrics)."""
    from .. import metrics
    bounds = [s["index"] for s in tm.segments] + [res.t.size]
    e = res.r - res.y
    out = {b: [] for b in bands}
    for s, i0, i1 in zip(tm.segments, bounds[:-1], bounds[1:]):
        if s["kind"] == "start":
            continue
        for b in bands:
            if s["constant"] and i1 - i0 > 1:
                ts, es = res.t[i0:i1], e[i0:i1]
                out[b].append(dict(t_band=metrics.time_to_band(ts, es, b),
                                   settling_time=metrics.settling_time(ts, es, b)))
            else:
                out[b].append(dict(t_band=math.nan, settling_time=math.nan))
    return out


def _trace(res, outputs: Outputs):
    """The kept samples of the signals: (t, {signal: array}) or None."""
    if not outputs.traces:
        return None
    sel = np.arange(res.t.size)
    if outputs.trace_window is not None:
        t0, t1 = outputs.trace_window
        sel = sel[(res.t >= t0 - 1e-12) & (res.t <= t1 + 1e-12)]
    if outputs.trace_every is not None:
        sel = sel[::outputs.trace_every]
    return res.t[sel].copy(), {s: np.asarray(getattr(res, s))[sel].astype(float)
                               for s in outputs.signals}


class _Cache:
    """Plants and operating points by parameter set (runs that share parameters share them);
    at most `size` entries."""

    def __init__(self, size: int = 64):
        self.size = size
        self.data = {}
        self.lock = threading.Lock()

    def get(self, params, y0, model=None):
        from ..model import Plant, operating_point
        key = (params, y0, model)
        hit = self.data.get(key)
        if hit is None:
            hit = ((Plant(params), operating_point(params, y0)) if model is None else
                   (Plant(params, model), operating_point(params, y0, model=model)))
            with self.lock:
                if len(self.data) >= self.size:
                    self.data.pop(next(iter(self.data)))
                self.data[key] = hit
        return hit


_CACHE = _Cache()


def _first_line(exc) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def run_one(spec, run, cache=None):
    """Make, simulate and reduce one run: (index, status, message, metrics, trace); `cache`
    holds the plants and operating points (default: this process's)."""
    from ..errors import OperatingPointError, SimulationError
    from ..simulate import simulate
    cache = _CACHE if cache is None else cache
    try:
        params = spec.make_params(run)
        model = spec.make_model(run)
        plant, op = cache.get(params, spec.y0, None if model.is_base else model)
        controller = spec.make_controller(run)
        reference = spec.make_reference(run)
        sensors = spec.make_sensors(run)
        res = simulate(plant, controller, reference, spec.t_end, x0=op.x, Ts=spec.Ts,
                       nsub=spec.make_nsub(run), u0=op.u, sensors=sensors)
    except SimulationError as exc:
        part = exc.result
        trace = _trace(part, spec.outputs) if part is not None and part.t.size else None
        return run.index, "failed", _first_line(exc), {}, trace
    except OperatingPointError as exc:
        return run.index, "no_rest_state", _first_line(exc), {}, None
    except ValueError as exc:                # ParameterError, a controller's refused value
        return run.index, "bad_input", _first_line(exc), {}, None
    return run.index, "ok", "", reduce(res, spec.outputs), _trace(res, spec.outputs)


def run_chunk(spec, indices, stop=None) -> list:
    """Runs `indices` of `spec` in order (the unit of work of every engine); stops early,
    between runs, when the event `stop` is set."""
    out = []
    for i in indices:
        if stop is not None and stop.is_set():
            break
        out.append(run_one(spec, spec.run(int(i))))
    return out
