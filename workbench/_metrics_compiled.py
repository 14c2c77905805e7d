"""Compiled kernels of the tracking metrics: the one implementation of the arithmetic behind
:mod:`workbench.metrics`.

:mod:`workbench.metrics` checks its arguments and calls these; the ensemble engines
(:mod:`workbench.ensemble`) reduce a run to its row with :func:`reduce_run`, inside compiled
code when a batch of runs is computed in one call, or after :func:`workbench.simulate` for a
run made on its own. Both use the same functions on the same arrays, so the two give the same
numbers bit for bit. The conventions (the left rectangle rule, edges, segments, interpolated
crossings) are those of :mod:`workbench.metrics`.

Every sum is taken sample by sample in time order (not numpy's pairwise sum).

Arrays: t [s] strictly increasing, e = r - y [m], y [m], u [V]; ``t_stop`` [s] is the end of the
last sample's interval (NaN: the last sample has weight 0).
"""
from __future__ import annotations

import math

import numpy as np

from ._jit import jit

__all__ = ["weight", "integrals", "max_abs", "ss_error", "band_crossing", "time_to_band",
           "settling_time", "rise_time", "overshoot", "total_variation", "mode_time",
           "segment", "reduce_run", "SEG_FIELDS", "OVERALL_FIELDS", "N_SEG", "N_OVERALL"]

#: Columns of :func:`reduce_run`'s OVERALL row.
OVERALL_FIELDS = ("iae", "itae", "rms", "max_abs_error", "ss_error", "endstop_time", "u_tv")
N_OVERALL = len(OVERALL_FIELDS)
#: Columns of a segment's row (:func:`segment`); the band metrics are kept apart, per band.
SEG_FIELDS = ("constant", "iae", "itae", "rms", "max_abs_error", "ss_error", "rise_time",
              "overshoot", "overshoot_pct")
N_SEG = len(SEG_FIELDS)


@jit(inline="always")
def weight(t, k, t_stop):
    """dt of sample k: ``t[k+1] - t[k]``; the last sample's ends at t_stop (NaN: weight 0)."""
    if k < t.shape[0] - 1:
        return t[k + 1] - t[k]
    if math.isnan(t_stop):
        return 0.0
    return t_stop - t[k]


@jit
def integrals(t, e, t_stop, t0, out):
    """out <- [IAE [m s], ITAE [m s^2] about t0, sum e^2 dt [m^2 s], span sum dt [s]]."""
    a = 0.0
    b = 0.0
    c = 0.0
    d = 0.0
    for k in range(t.shape[0]):
        w = weight(t, k, t_stop)
        ae = abs(e[k])
        a += ae * w
        b += (t[k] - t0) * ae * w
        c += e[k] * e[k] * w
        d += w
    out[0] = a
    out[1] = b
    out[2] = c
    out[3] = d


@jit
def max_abs(e):
    """Largest |e| (NaN for an empty array)."""
    if e.shape[0] == 0:
        return math.nan
    m = abs(e[0])
    for k in range(1, e.shape[0]):
        a = abs(e[k])
        if a > m:
            m = a
    return m


@jit
def ss_error(t, e, fraction):
    """Mean |e| over the samples in the last `fraction` of ``t[-1] - t[0]``."""
    n = t.shape[0]
    t_cut = t[n - 1] - fraction * (t[n - 1] - t[0])
    thr = t_cut - 1e-12 * max(1.0, abs(t_cut))
    s = 0.0
    c = 0
    for k in range(n):
        if t[k] >= thr:
            s += abs(e[k])
            c += 1
    return s / c if c else math.nan


@jit
def band_crossing(t, e, band, k0):
    """The first time >= t[k0] at which |e| <= band, interpolated linearly on
    ``band - |e|``; NaN if never."""
    for k in range(k0, t.shape[0]):
        s1 = band - abs(e[k])
        if s1 >= 0.0:
            if k == k0:
                return t[k0]
            s0 = band - abs(e[k - 1])
            return t[k - 1] + (t[k] - t[k - 1]) * (-s0) / (s1 - s0)
    return math.nan


@jit
def time_to_band(t, e, band):
    """Time [s] from t[0] to the first time |e| <= band; NaN if never."""
    tc = band_crossing(t, e, band, 0)
    return tc - t[0] if not math.isnan(tc) else math.nan


@jit
def settling_time(t, e, band):
    """Time [s] from t[0] after which |e| <= band to the end; 0 if it never leaves, NaN if
    the last sample is outside."""
    n = t.shape[0]
    j = -1
    for k in range(n - 1, -1, -1):
        if abs(e[k]) > band:
            j = k
            break
    if j < 0:
        return 0.0
    if j == n - 1:
        return math.nan
    return band_crossing(t, e, band, j) - t[0]


@jit
def _progress_crossing(t, y, start, step, frac):
    """First time at which ``(y - start) / step - frac >= 0``, interpolated; NaN if never."""
    for k in range(t.shape[0]):
        s1 = (y[k] - start) / step - frac
        if s1 >= 0.0:
            if k == 0:
                return t[0]
            s0 = (y[k - 1] - start) / step - frac
            return t[k - 1] + (t[k] - t[k - 1]) * (-s0) / (s1 - s0)
    return math.nan


@jit
def rise_time(t, y, target, start, lo, hi):
    """Time [s] from the `lo` to the `hi` fraction of the step start -> target; NaN for a zero
    step or if the `hi` level is never reached."""
    step = target - start
    if step == 0.0:
        return math.nan
    t_lo = _progress_crossing(t, y, start, step, lo)
    t_hi = _progress_crossing(t, y, start, step, hi)
    return t_hi - t_lo if not math.isnan(t_hi) else math.nan


@jit
def overshoot(y, target, start, relative):
    """Largest excursion of y beyond target in the step's direction [m] (>= 0), or [%] of
    |target - start| when `relative`; NaN for a zero step."""
    step = target - start
    if step == 0.0 or y.shape[0] == 0:
        return math.nan
    sg = 1.0 if step > 0.0 else -1.0
    m = sg * (y[0] - target)
    for k in range(1, y.shape[0]):
        v = sg * (y[k] - target)
        if v > m:
            m = v
    over = max(0.0, m)
    return 100.0 * over / abs(step) if relative else over


@jit
def total_variation(u):
    """sum |u_k - u_(k-1)| [V]."""
    s = 0.0
    for k in range(1, u.shape[0]):
        s += abs(u[k] - u[k - 1])
    return s


@jit
def mode_time(t, mode, code, t_stop):
    """Time [s] (left rectangle rule) of the samples whose mode is `code`."""
    s = 0.0
    for k in range(t.shape[0]):
        if mode[k] == code:
            s += weight(t, k, t_stop)
    return s


@jit
def segment(t, r, y, e, t_stop, band, ss_fraction, bands, out, band_out):
    """The metrics of one segment (samples of t, r, y, e = r - y), which ends at t_stop.

    out <- SEG_FIELDS (constant as 1.0/0.0; metrics NaN where not defined, as in
    :mod:`workbench.metrics`); band_out[b] <- (time to band, settling time) [s] for each of
    `bands` [m] (NaN unless r is constant over the segment and it has 2 samples or more).
    Step metrics are measured from y at the segment's start towards r's level; the rise time
    and the percentage overshoot only for steps larger than `band`."""
    n = t.shape[0]
    level = r[0]
    y_start = y[0]
    constant = True
    for k in range(1, n):
        if r[k] != level:
            constant = False
            break
    acc = np.empty(4)
    integrals(t, e, t_stop, t[0], acc)
    out[0] = 1.0 if constant else 0.0
    out[1] = acc[0]
    out[2] = acc[1]
    out[3] = math.sqrt(acc[2] / acc[3]) if acc[3] > 0.0 else math.nan
    out[4] = max_abs(e)
    out[5] = ss_error(t, e, ss_fraction) if n > 1 else abs(e[0])
    out[6] = math.nan
    out[7] = math.nan
    out[8] = math.nan
    for b in range(bands.shape[0]):
        band_out[b, 0] = math.nan
        band_out[b, 1] = math.nan
    if constant and n > 1:
        for b in range(bands.shape[0]):
            band_out[b, 0] = time_to_band(t, e, bands[b])
            band_out[b, 1] = settling_time(t, e, bands[b])
        if level != y_start:
            out[7] = overshoot(y, level, y_start, False)
        if abs(level - y_start) > band:
            out[6] = rise_time(t, y, level, y_start, 0.1, 0.9)
            out[8] = overshoot(y, level, y_start, True)


@jit(nogil=True)
def reduce_run(t, r, y, u, mode, bounds, bands, ss_fraction, endstop, e, overall, seg,
               seg_bands):
    """A run's row: `overall` <- OVERALL_FIELDS over the whole run (the last sample weight
    0); for each segment s between ``bounds[s]`` and ``bounds[s + 1]`` (the first from
    sample 0, the last to the end), ``seg[s]`` <- SEG_FIELDS and ``seg_bands[s, b]`` <- (time
    to band, settling time) for each of `bands` (the first is the band of the step metrics).
    `e` is scratch of t's length (it receives r - y)."""
    n = t.shape[0]
    for k in range(n):
        e[k] = r[k] - y[k]
    acc = np.empty(4)
    integrals(t, e, math.nan, t[0], acc)
    overall[0] = acc[0]
    overall[1] = acc[1]
    overall[2] = math.sqrt(acc[2] / acc[3]) if acc[3] > 0.0 else math.nan
    overall[3] = max_abs(e)
    overall[4] = ss_error(t, e, ss_fraction)
    overall[5] = mode_time(t, mode, endstop, math.nan)
    overall[6] = total_variation(u)
    for s in range(bounds.shape[0] - 1):
        i0 = bounds[s]
        i1 = bounds[s + 1]
        t_stop = t[i1] if i1 < n else math.nan
        segment(t[i0:i1], r[i0:i1], y[i0:i1], e[i0:i1], t_stop, bands[0], ss_fraction, bands,
                seg[s], seg_bands[s])
