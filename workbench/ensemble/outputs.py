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

from .._checks import callable_name, flag, integer, number, show
from ..metrics import segment_bounds

__all__ = ["Outputs", "band_label", "metric_columns", "UNITS", "run_one", "run_chunk", "STATUSES",
           "segment_bounds", "reduce_arrays", "row_from", "add_extra", "reduce", "batchable"]

#: Status of a run: done, stopped by the simulator (or its controller or reference factory
#: raised an error other than ValueError/TypeError), no rest state, refused input (a
#: ValueError/TypeError: a parameter set, controller or reference refused the run's values).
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


def reduce_arrays(t, r, y, u, mode, endstop: int, outputs: Outputs, bounds=None):
    """The compiled reduction of one run (:func:`workbench._metrics_compiled.reduce_run`):
    (overall, seg, seg_bands) arrays for :func:`row_from`."""
    from .._metrics_compiled import N_OVERALL, N_SEG, reduce_run
    bounds = segment_bounds(r) if bounds is None else bounds
    nseg, nb = bounds.size - 1, len(outputs.bands)
    overall, seg = np.empty(N_OVERALL), np.empty((nseg, N_SEG))
    seg_bands = np.empty((nseg, nb, 2))
    reduce_run(t, r, y, u, mode, bounds, np.asarray(outputs.bands, dtype=float),
               outputs.ss_fraction, endstop, np.empty(t.size), overall, seg, seg_bands)
    return overall, seg, seg_bands


#: Whole-run metric columns in the order of the compiled OVERALL row.
_OVERALL_COLS = ("iae_m_s", "itae_m_s2", "rms_m", "max_abs_error_m", "ss_error_m",
                 "endstop_time_s", "u_tv_V")
#: Step metrics of the edges: column stem and suffix -> index in the compiled segment row.
_SEG_INDEX = dict(rise_time=6, overshoot=7, overshoot_pct=8, ss_error=5)


def row_from(overall, seg, seg_bands, outputs: Outputs) -> dict:
    """A run's row of metrics from its compiled reduction (module notes); segment 0, the
    start, is left out of the edges' aggregates."""
    row = {c: float(v) for c, v in zip(_OVERALL_COLS, overall)}
    edges, eb = seg[1:], seg_bands[1:]
    row["edges"] = float(edges.shape[0])
    for key, stem, suf, _ in _STEP:
        vals = edges[:, _SEG_INDEX[key]]
        for agg in ("mean", "max"):
            row[f"{stem}_{agg}_{suf}"] = _agg(vals, agg)
    for b, band in enumerate(outputs.bands):
        lb = band_label(band)
        for q, stem in enumerate(("t_band", "settling")):
            for agg in ("mean", "max"):
                row[f"{stem}_{lb}_{agg}_s"] = _agg(eb[:, b, q], agg)
        row[f"edges_missed_{lb}"] = float(np.sum(np.isnan(eb[:, b, 0])))
    if outputs.per_edge:
        for k in range(1, edges.shape[0] + 1):
            for key, stem, suf, _ in _STEP:
                row[f"{stem}_e{k}_{suf}"] = float(edges[k - 1, _SEG_INDEX[key]])
            for b, band in enumerate(outputs.bands):
                lb = band_label(band)
                row[f"t_band_{lb}_e{k}_s"] = float(eb[k - 1, b, 0])
                row[f"settling_{lb}_e{k}_s"] = float(eb[k - 1, b, 1])
    return row


def add_extra(row: dict, res, outputs: Outputs) -> dict:
    """The user's own numbers (``outputs.extra(res)``) added to a row."""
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


def reduce(res, outputs: Outputs) -> dict:
    """The row of metrics of one finished run (the compiled reduction, then ``extra``)."""
    from ..metrics import _endstop_code
    parts = reduce_arrays(res.t, res.r, res.y, res.u, res.mode, _endstop_code(res), outputs)
    return add_extra(row_from(*parts, outputs), res, outputs)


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
    """Plants and operating points by parameter set and model (runs that share them share
    them); at most `size` entries."""

    def __init__(self, size: int = 64):
        self.size = size
        self.data = {}
        self.lock = threading.Lock()

    def get(self, params, y0, model=None):
        from ..model import Plant, operating_point
        key = (params, y0, model)
        hit = self.data.get(key)
        if hit is None:
            plant = Plant(params, model)
            hit = (plant, operating_point(params, y0, model=plant.options),
                   operating_point(params, 0.0, model=plant.options) if y0 != 0.0 else None)
            with self.lock:
                if len(self.data) >= self.size:
                    self.data.pop(next(iter(self.data)))
                self.data[key] = hit
        return hit


_CACHE = _Cache()


def _first_line(exc) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _reference_key(ref):
    """What identifies a reference's samples within a chunk: the name and settings of one made
    by :mod:`workbench.reference`'s functions, else the object itself."""
    from ..reference import Reference
    if isinstance(ref, Reference) and getattr(ref.fn, "__module__", "") == "workbench.reference":
        return ("wb", ref.name, repr(sorted(ref.settings.items())))
    return ("id", id(ref))


def _make(build, run, what):
    """``(True, object)`` from a factory of the specification (the user's code), or ``(None,
    status, message)`` when it raised: ``bad_input`` for a ValueError or TypeError (it refused
    the run's values), ``failed`` for any other error, the message naming the factory."""
    try:
        return True, build(run)
    except (ValueError, TypeError) as exc:
        return None, "bad_input", _first_line(exc)
    except Exception as exc:           # the user's factory: a row, not an aborted ensemble
        return None, "failed", (f"the {what} factory raised {type(exc).__name__}: "
                                f"{_first_line(exc)}")


def _prepare(spec, run, cache, refs: dict):
    """(job, None) of a run ready for the loop, or (None, result tuple) of a run refused
    before it ran; `refs` holds the reference samples by Reference object (one per chunk)."""
    from ..errors import OperatingPointError
    from ..simulate import prepare
    try:
        params = spec.make_params(run)
        model = spec.make_model(run)
        plant, op, mid = cache.get(params, spec.y0, model)
        made = _make(spec.make_controller, run, "controller")
        if made[0] is None:
            return None, (run.index,) + made[1:] + ({}, None)
        controller = made[1]
        made = _make(spec.make_reference, run, "reference")
        if made[0] is None:
            return None, (run.index,) + made[1:] + ({}, None)
        reference = made[1]
        sensors = spec.make_sensors(run)
        nsub = spec.make_nsub(run)
        key = _reference_key(reference)
        job = prepare(plant, controller, reference, spec.t_end, x0=op.x, Ts=spec.Ts,
                      nsub=nsub, u0=op.u, sensors=sensors,
                      accuracy=spec.accuracy if nsub is None else None,
                      op=mid or op, r=refs.get(key, (None, None))[1])
        refs[key] = (reference, job.r)        # keeps the Reference alive: its id stays unique
    except OperatingPointError as exc:
        return None, (run.index, "no_rest_state", _first_line(exc), {}, None)
    except ValueError as exc:                # ParameterError, a controller's refused value
        return None, (run.index, "bad_input", _first_line(exc), {}, None)
    return job, None


def _finish(spec, run, job):
    """Run one prepared job the way :func:`workbench.simulate` does and reduce it."""
    from ..errors import SimulationError
    try:
        res = job.execute()
    except SimulationError as exc:
        part = exc.result
        trace = _trace(part, spec.outputs) if part is not None and part.t.size else None
        return run.index, "failed", _first_line(exc), {}, trace
    except ValueError as exc:
        return run.index, "bad_input", _first_line(exc), {}, None
    return run.index, "ok", "", reduce(res, spec.outputs), _trace(res, spec.outputs)


def run_one(spec, run, cache=None):
    """Make, simulate and reduce one run: (index, status, message, metrics, trace); `cache`
    holds the plants and operating points (default: this process's)."""
    job, refused = _prepare(spec, run, _CACHE if cache is None else cache, {})
    return refused if job is None else _finish(spec, run, job)


def batchable(spec) -> bool:
    """True when the runs of `spec` can be computed in batches (no traces and no ``extra``,
    which need each run's whole result)."""
    return not spec.outputs.traces and spec.outputs.extra is None


def run_chunk(spec, indices, stop=None, batch: bool | None = None) -> list:
    """Runs `indices` of `spec` in order (the unit of work of every engine); stops early,
    between runs, when the event `stop` is set.

    With `batch` (default: when :func:`batchable`), the compiled runs of the chunk are
    computed together (:func:`workbench.simulate.batch.run_jobs`: one compiled call per
    controller kernel, reference and model, no trace kept); the rows are the same, bit for
    bit, as those of one :func:`workbench.simulate` per run."""
    batch = batchable(spec) if batch is None else bool(batch)
    refs: dict = {}
    out, pending = [], []
    for i in indices:
        if stop is not None and stop.is_set():
            break
        run = spec.run(int(i))
        job, refused = _prepare(spec, run, _CACHE, refs)
        if job is None:
            out.append(refused)
        elif batch and job.compiled:
            out.append(None)
            pending.append((len(out) - 1, run, job))
        else:
            out.append(_finish(spec, run, job))
    if pending:
        from ..simulate.batch import run_jobs
        bounds = {id(r): segment_bounds(r) for _, r in refs.values()}
        results = run_jobs([job for _, _, job in pending], spec.outputs, bounds)
        for (k, run, _), o in zip(pending, results):
            if o.status == "ok":
                out[k] = (run.index, "ok", "", row_from(*o.arrays, spec.outputs), None)
            else:
                out[k] = (run.index, "failed", o.message, {}, None)
    return out
