"""The design benchmark: controllers on the paper's pulse and the Table 6 sine, both presets,
ideal and noisy sensors; tidy rows of metrics, and the issue's targets checked.

Each run is 40 s from the mid-stroke operating point (bumpless from its voltage), Ts = 1 ms.
A controller enters as ``factory(params, reference_name) -> controller``: designed on the
preset it runs on (its compensators and observer from that preset's parameters; tuned gains are
the same on both presets) and free to depend on the reference (the paper pairs the RBF-tuned
PID's Table 5 with the pulse and Table 6 with the sine). Errors are of the *true* position, also
with the noisy sensor (:meth:`workbench.Sensors.noisy`, seeded).

Rows (all SI, metrics of :mod:`workbench.metrics`):

* :attr:`Benchmark.rows`: one per run: ``iae`` [m s], ``endstop_time`` [s], ``peak_abs_y``
  [m], ``touches_stop``
  (|y| reached the stroke end at a sample, or the mode was ``endstop``), ``tv`` [V]; for the
  pulse the worst over the edges of ``rise_time``, ``t_1mm``, ``t_0.05mm``, ``settle_*``,
  ``max_abs_error_after``, ``ss_error``, ``overshoot`` and whether every edge stays in each
  band from 1 s on; for the sine ``max_abs_error_p2`` and ``rms_p2`` over the second period
  [4 pi, 8 pi] s.
* :attr:`Benchmark.edge_rows`: one per edge of every pulse run (:func:`~workbench.metrics.edge_metrics`).

:func:`targets` turns them into the issue's target table, :func:`relative_targets_rows` adds the
targets stated against each rig's own valve limit (:mod:`workbench.design.targets`) from the
kept runs.

Examples
--------
>>> import workbench as wb
>>> b = benchmark({"pid": lambda p, ref: wb.PositionalPID.reported()}, presets=("consistent",),
...               references=("pulse",), sensors=("ideal",), t_end=14.0)
>>> row = b.row("pid", "consistent", "pulse", "ideal")
>>> round(row["iae"] * 1e3, 1), row["stays_1mm"], row["touches_stop"]       # [mm s]
(118.9, True, False)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import metrics
from .._checks import choice, integer, number
from ..params import ServoParams
from .targets import RELATIVE_TARGETS, SINE_WINDOW, edge_targets

__all__ = ["Benchmark", "benchmark", "targets", "relative_targets_rows", "BANDS", "SINE_WINDOW",
           "TARGETS", "NOISY_BAND"]

#: The bands [m] of the pulse metrics: 1 mm, 0.1 mm (the noisy target), 0.05 mm.
BANDS = (1e-3, 1e-4, 5e-5)
#: The noisy sensor's band [m].
NOISY_BAND = 1e-4
#: The issue's targets: fine band ideal [m], noisy [m], within [s], rise [s], overshoot [m],
#: sine max error [m], IAE ratio of the tuned PID to Table 4 [-].
TARGETS = dict(fine_ideal=5e-5, fine_noisy=1e-4, within=1.0, rise=0.4, overshoot=1e-3,
               sine=1e-3, iae_ratio=5.0)


def _worst(rows, key, fn=max):
    vals = [r[key] for r in rows]
    if any(isinstance(v, float) and math.isnan(v) for v in vals):
        return math.inf if fn is max else -math.inf
    return float(fn(vals))


@dataclass
class Benchmark:
    """Results of :func:`benchmark`: ``rows``, ``edge_rows`` (module notes) and ``runs``
    (key -> SimulationResult, internals dropped but ``u_raw``; None if not kept)."""

    rows: list = field(default_factory=list)
    edge_rows: list = field(default_factory=list)
    runs: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)

    def row(self, controller, preset, reference, sensor) -> dict:
        """The run row of one case."""
        for r in self.rows:
            if (r["controller"], r["preset"], r["reference"], r["sensor"]) == \
                    (controller, preset, reference, sensor):
                return r
        raise KeyError(f"no run ({controller!r}, {preset!r}, {reference!r}, {sensor!r})")

    def select(self, **where) -> list:
        """The run rows whose fields equal `where`."""
        return [r for r in self.rows if all(r.get(k) == v for k, v in where.items())]

    def edges(self, **where) -> list:
        """The edge rows whose fields equal `where`."""
        return [r for r in self.edge_rows if all(r.get(k) == v for k, v in where.items())]


def _pulse(res, within):
    rows = metrics.edge_metrics(res, bands=BANDS, within=within)
    out = dict(n_edges=len(rows))
    for k in ("rise_time", "overshoot", "ss_error", "max_abs_error_after"):
        out[k] = _worst(rows, k)
    out["rise_time_min"] = _worst(rows, "rise_time", min)
    for b in BANDS:
        lab = metrics.band_label(b)
        out[f"t_{lab}"] = _worst(rows, f"t_{lab}")
        out[f"settle_{lab}"] = _worst(rows, f"settle_{lab}")
        out[f"stays_{lab}"] = all(r[f"stays_{lab}"] for r in rows)
    return out, rows


def _sine(res):
    sel = (res.t >= SINE_WINDOW[0]) & (res.t <= SINE_WINDOW[1])
    e = res.e[sel]
    return dict(max_abs_error_p2=float(np.max(np.abs(e))),
                rms_p2=float(np.sqrt(np.mean(e * e)))), []


def benchmark(controllers: dict, *, presets=("consistent", "paper"), references=("pulse", "sine"),
              sensors=("ideal", "noisy"), seed: int = 0, t_end: float = 40.0, Ts: float = 1e-3,
              within: float = 1.0, keep_runs: bool = False, progress=None) -> Benchmark:
    """Run every controller on every case (module notes).

    Parameters
    ----------
    controllers : dict
        Name -> ``factory(params, reference_name) -> controller``.
    presets : sequence of str
        Parameter presets. Default both.
    references : sequence of {"pulse", "sine"}
        Default both (``wb.reference.pulse()``, ``wb.reference.sine()``).
    sensors : sequence of {"ideal", "noisy"}
        Default both; "noisy" is ``Sensors.noisy(seed)``.
    seed : int
        Seed of the noisy sensor.
    t_end : float
        Run length [s]. Default 40.
    Ts : float
        Sample time [s].
    within : float
        The delay after an edge for "stays in the band" [s]. Default 1.
    keep_runs : bool
        Keep the results (internals dropped) in ``.runs``.
    progress : callable, optional
        Called with a label before each run.

    Returns
    -------
    Benchmark
    """
    from .. import reference as refs
    from ..model.plant import Plant
    from ..simulate import Sensors, simulate

    if not isinstance(controllers, dict) or not controllers:
        raise TypeError(f"controllers must be a non-empty dict name -> factory(params, "
                        f"reference_name), got {type(controllers).__name__}")
    for ref in references:
        choice("references", ref, ("pulse", "sine"))
    for s in sensors:
        choice("sensors", s, ("ideal", "noisy"))
    seed = integer("seed", seed, minimum=0)
    t_end = number("t_end", t_end, "s", positive=True)
    out = Benchmark(settings=dict(presets=list(presets), references=list(references),
                                  sensors=list(sensors), seed=seed, t_end=t_end, Ts=Ts,
                                  within=within))
    for preset in presets:
        params = ServoParams.preset(preset)
        plant = Plant(params)
        for ref_name in references:
            ref = refs.pulse() if ref_name == "pulse" else refs.sine()
            for name, factory in controllers.items():
                for sensor in sensors:
                    if progress is not None:
                        progress(f"{name} {preset} {ref_name} {sensor}")
                    sens = Sensors.noisy(seed) if sensor == "noisy" else None
                    res = simulate(plant, factory(params, ref_name), ref, t_end, Ts=Ts,
                                   sensors=sens)
                    key = dict(controller=name, preset=preset, reference=ref_name,
                               sensor=sensor)
                    extra, edges = (_pulse(res, within) if ref_name == "pulse"
                                    else _sine(res))
                    peak = float(np.max(np.abs(res.y)))
                    es = metrics.endstop_time(res)
                    touches = peak >= params.y_max * (1 - 1e-9) or es > 0
                    out.rows.append(dict(key, iae=metrics.iae(res.t, res.e), endstop_time=es,
                                         peak_abs_y=peak, touches_stop=touches,
                                         tv=metrics.total_variation(res.u), **extra))
                    out.edge_rows += [dict(key, **r) for r in edges]
                    if keep_runs:
                        res.internals = {"u_raw": res.internals["u_raw"]}
                        out.runs[(name, preset, ref_name, sensor)] = res
    return out


def targets(bench: Benchmark, preset: str = "consistent", pid: str | None = None,
            baseline: str | None = None) -> list:
    """The issue's targets for every controller of `bench` on `preset` (module notes).

    Parameters
    ----------
    bench : Benchmark
        With the pulse and the sine, ideal and noisy, on `preset`.
    preset : str
        Which preset's runs.
    pid, baseline : str, optional
        The tuned positional PID and the Table 4 PID: the IAE-ratio target (pulse, ideal) is
        checked for `pid` against `baseline` when both are given.

    Returns
    -------
    list of dict
        One per target: ``target`` (its wording), ``key``, and per controller name a pair
        ``(value, met)``: the measured number in SI (m, s or -) and whether it meets it.
    """
    T = TARGETS
    names = list(dict.fromkeys(r["controller"] for r in bench.select(preset=preset)))
    fine, noisy = metrics.band_label(T["fine_ideal"]), metrics.band_label(T["fine_noisy"])

    def get(name, ref, sensor, key):
        return bench.row(name, preset, ref, sensor)[key]

    rows = []

    def add(key, text, fn):
        row = dict(key=key, target=text)
        for n in names:
            row[n] = fn(n)
        rows.append(row)

    add("fine_ideal", f"within {T['fine_ideal'] * 1e3:g} mm of every pulse target from "
        f"{T['within']:g} s after each edge on, ideal sensor (worst abs(e) from then on)",
        lambda n: (get(n, "pulse", "ideal", "max_abs_error_after"),
                   get(n, "pulse", "ideal", f"stays_{fine}")))
    add("fine_noisy", f"the same within {T['fine_noisy'] * 1e3:g} mm, noisy sensor (worst "
        "abs(e))", lambda n: (get(n, "pulse", "noisy", "max_abs_error_after"),
                          get(n, "pulse", "noisy", f"stays_{noisy}")))
    add("rise", f"10-90 % rise time <= {T['rise']:g} s on every edge (worst)",
        lambda n: (get(n, "pulse", "ideal", "rise_time"),
                   get(n, "pulse", "ideal", "rise_time") <= T["rise"]))
    add("overshoot", f"overshoot <= {T['overshoot'] * 1e3:g} mm (worst, ideal and noisy)",
        lambda n: (max(get(n, "pulse", s, "overshoot") for s in ("ideal", "noisy")),
                   max(get(n, "pulse", s, "overshoot") for s in ("ideal", "noisy"))
                   <= T["overshoot"]))
    add("endstop", "no end-stop contact, pulse and sine, ideal and noisy (largest abs(y); "
        "the stops are at the stroke ends)",
        lambda n: (max(get(n, r, s, "peak_abs_y") for r in ("pulse", "sine")
                       for s in ("ideal", "noisy")),
                   not any(get(n, r, s, "touches_stop") for r in ("pulse", "sine")
                           for s in ("ideal", "noisy"))))
    add("sine", f"sine: max abs(e) <= {T['sine'] * 1e3:g} mm over the second period (worst of "
        "ideal and noisy)",
        lambda n: (max(get(n, "sine", s, "max_abs_error_p2") for s in ("ideal", "noisy")),
                   max(get(n, "sine", s, "max_abs_error_p2") for s in ("ideal", "noisy"))
                   <= T["sine"]))
    if pid is not None and baseline is not None:
        ratio = get(baseline, "pulse", "ideal", "iae") / get(pid, "pulse", "ideal", "iae")
        row = dict(key="iae_ratio", target=f"tuned positional PID's pulse IAE at least "
                   f"{T['iae_ratio']:g}x below the Table 4 PID's (ratio)")
        for n in names:
            r = get(baseline, "pulse", "ideal", "iae") / get(n, "pulse", "ideal", "iae")
            row[n] = (r, r >= T["iae_ratio"]) if n == pid else (r, None)
        row[pid] = (ratio, ratio >= T["iae_ratio"])
        rows.append(row)
    return rows


def relative_targets_rows(bench: Benchmark, preset: str = "consistent") -> list:
    """The two targets that the relative set states differently (:data:`~workbench.design.
    targets.RELATIVE_TARGETS`), for every controller of `bench` on `preset`, in the form of
    :func:`targets`' rows: the rise against 1.1 x the rig's valve-limited rise (worst ratio
    over the edges), and the band (0.05 mm ideal, 0.1 mm noisy) held from max(1 s, the valve
    limit's 90 % arrival + 0.5 s) after each edge (worst abs(e) from then on). Overshoot,
    end stops and the sine are the same in both sets (:func:`targets`). Needs the pulse runs
    kept (``benchmark(..., keep_runs=True)``).

    Returns
    -------
    list of dict
        ``key``, ``target`` and per controller ``(value, met)``.
    """
    R = RELATIVE_TARGETS
    names = list(dict.fromkeys(r["controller"] for r in bench.select(preset=preset)))
    if not bench.runs:
        raise ValueError("relative_targets_rows needs the runs: call benchmark(..., "
                         "keep_runs=True)")
    rows = [dict(key="rel_rise", target=f"10-90 % rise <= {R['rise_factor']:g} x the rig's "
                 "valve-limited rise on every edge (worst ratio)"),
            dict(key="rel_fine_ideal", target=f"within {R['band'] * 1e3:g} mm from max("
                 f"{R['within']:g} s, valve-limited 90 % arrival + {R['after_arrival']:g} s) "
                 "after each edge, ideal sensor (worst abs(e) from then on)"),
            dict(key="rel_fine_noisy", target=f"the same within {NOISY_BAND * 1e3:g} mm, "
                 "noisy sensor (worst abs(e))")]
    for n in names:
        ideal = edge_targets(bench.runs[(n, preset, "pulse", "ideal")])
        ratios = [r["rise_ratio"] for r in ideal]       # an edge that never rises: inf (as
        ratio = math.inf if any(math.isnan(v) for v in ratios) else max(ratios)  # targets)
        rows[0][n] = (ratio, all(r["rise_ok"] for r in ideal))
        rows[1][n] = (max(r["max_abs_error_after"] for r in ideal),
                      all(r["band_ok"] for r in ideal))
        if (n, preset, "pulse", "noisy") in bench.runs:
            noisy = edge_targets(bench.runs[(n, preset, "pulse", "noisy")],
                                 targets=dict(band=NOISY_BAND))
            rows[2][n] = (max(r["max_abs_error_after"] for r in noisy),
                          all(r["band_ok"] for r in noisy))
        else:
            rows[2][n] = (math.nan, None)
    return rows
