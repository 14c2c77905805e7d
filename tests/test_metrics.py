"""Tracking metrics against hand computations on small synthetic signals."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose

import workbench as wb
from workbench import metrics

TS = 1e-3


def first_order(tau, height=0.05, t_edge=1.0, t_end=12.0, y0=0.0):
    """Step from y0 to y0 + height at t_edge, first-order response with time constant tau."""
    t = np.arange(0.0, t_end + TS / 2, TS)
    r = np.where(t >= t_edge, y0 + height, y0)
    y = np.where(t >= t_edge, y0 + height * (1 - np.exp(-(t - t_edge) / tau)), y0)
    return t, r, y


@pytest.mark.parametrize("tau", [0.2, 0.5, 1.5])
@pytest.mark.parametrize("height", [0.05, -0.12])
def test_first_order_rise_band_and_settling(tau, height):
    t, r, y = first_order(tau, height)
    m = metrics.tracking_metrics(t, r, y, band=1e-3)
    seg = m.segments[1]
    assert seg["kind"] == "edge" and seg["index"] == 1000
    # linear interpolation of an exponential between 1 ms samples: error ~ Ts^2 / tau << 1e-5 s
    assert_allclose(seg["rise_time"], tau * math.log(9.0), atol=1e-5)
    assert_allclose(tau * math.log(9.0) / tau, 2.1972245773, rtol=1e-10)
    # |e| = |h| exp(-t / tau) = 1 mm at tau ln(|h| / 1 mm); monotone, so settling = first entry
    expect = tau * math.log(abs(height) / 1e-3)
    assert_allclose(seg["t_band"], expect, atol=1e-5)
    assert_allclose(seg["settling_time"], expect, atol=1e-5)
    assert seg["overshoot"] == 0.0 and seg["overshoot_pct"] == 0.0
    # the response never overshoots: the steady-state error is the mean of the exponential
    # tail over the last 20 % (2.2 s) of the segment; compare with the sample mean itself
    sel = t >= t[-1] - 0.2 * (t[-1] - 1.0) - 1e-12
    assert_allclose(seg["ss_error"], np.mean(np.abs(r - y)[sel]), rtol=1e-12)


def test_rise_time_function_matches_ln9():
    t = np.linspace(0.0, 10.0, 100001)
    # dense grid: interpolation error below 1e-7 s
    assert_allclose(metrics.rise_time(t, 1 - np.exp(-t), 1.0), math.log(9.0), atol=1e-7)
    # 20-80 % of a first-order step: ln(0.8 / 0.2) = ln 4
    assert_allclose(metrics.rise_time(t, 1 - np.exp(-t), 1.0, lo=0.2, hi=0.8), math.log(4.0),
                    atol=1e-7)


def test_ramp_iae_and_itae_by_hand():
    # e = t on [0, T] with n intervals of h: the left rectangle rule gives h^2 n (n - 1) / 2
    h, n = 0.01, 500
    t = np.arange(n + 1) * h
    T = n * h
    e = t.copy()
    assert_allclose(metrics.iae(t, e), h * h * n * (n - 1) / 2, rtol=1e-12)   # exact sum
    # and the continuous integral T^2 / 2 within the rule's T h / 2
    assert abs(metrics.iae(t, e) - T * T / 2) <= T * h / 2 + 1e-12
    # a constant error c: ITAE = c sum_k t_k h = c h^2 n (n - 1) / 2 (exact sum)
    c = 0.003
    assert_allclose(metrics.itae(t, np.full_like(t, c)), c * h * h * n * (n - 1) / 2,
                    rtol=1e-12)
    # a shifted origin: sum (t_k - t0) c h
    assert_allclose(metrics.itae(t, np.full_like(t, c), t0=-1.0),
                    c * (h * h * n * (n - 1) / 2 + 1.0 * n * h), rtol=1e-12)


def test_rms_of_a_sine_over_whole_periods():
    t = np.arange(0, 4 * math.pi + 1e-9, 1e-3 * math.pi)
    e = 0.02 * np.sin(t)
    # rectangle rule over two whole periods of a sine: exact to ~1e-12 (equally spaced samples)
    assert_allclose(metrics.rms_error(t, e), 0.02 / math.sqrt(2), rtol=1e-9)
    assert_allclose(metrics.max_abs_error(e), 0.02, rtol=1e-6)


def test_overshoot_of_an_underdamped_second_order_step():
    zeta, wn = 0.3, 4.0
    t = np.arange(0.0, 10.0, 1e-4)
    wd = wn * math.sqrt(1 - zeta ** 2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2)
                                       * np.sin(wd * t))
    expect = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    # peak sampled at 0.1 ms, flat to second order there: relative error < 1e-6
    assert_allclose(metrics.overshoot(y, 1.0, relative=True), expect, rtol=1e-6)
    assert_allclose(metrics.overshoot(-y, -1.0), expect / 100, rtol=1e-6)   # downward step


def test_steady_state_error_by_hand():
    t = np.arange(11.0)                      # 0..10 s, last 20 % = t >= 8 s: samples 8, 9, 10
    e = np.array([5, 5, 5, 5, 5, 5, 5, 5, 1.0, -2.0, 3.0])
    assert metrics.steady_state_error(t, e) == pytest.approx(2.0, abs=1e-15)
    assert metrics.steady_state_error(t, e, fraction=1.0) == pytest.approx(46 / 11, abs=1e-14)


def test_band_and_settling_by_hand():
    t = np.arange(6.0)
    e = np.array([0.005, 0.002, 0.0005, 0.003, 0.0, 0.0])
    # first entry between t = 1 (2 mm) and t = 2 (0.5 mm): 1 + (2 - 1) / (2 - 0.5)
    assert_allclose(metrics.time_to_band(t, e, 1e-3), 1 + 1 / 1.5, rtol=1e-12)
    # last exit at t = 3 (3 mm) back in at 3 + 2/3
    assert_allclose(metrics.settling_time(t, e, 1e-3), 3 + 2 / 3, rtol=1e-12)
    assert metrics.settling_time(t, np.zeros(6), 1e-3) == 0.0
    assert math.isnan(metrics.settling_time(t, np.full(6, 0.01), 1e-3))
    assert math.isnan(metrics.time_to_band(t, np.full(6, 0.01), 1e-3))


def test_not_reached_gives_nan():
    t, r, y = first_order(0.5, 0.05)
    y = np.minimum(y, 0.04)                  # stalls at 80 % of the step
    seg = metrics.tracking_metrics(t, r, y).segments[1]
    assert math.isnan(seg["rise_time"]) and math.isnan(seg["t_band"])
    assert math.isnan(seg["settling_time"])
    assert_allclose(seg["ss_error"], 0.01, rtol=1e-12)   # 10 mm short throughout the tail


def test_pulse_edges_and_segments_partition_the_integrals():
    ref = wb.reference.pulse()
    t = np.arange(40001) * TS
    r = ref(t)
    y = 0.8 * r                              # any y will do for the partition
    assert metrics.is_piecewise_constant(r)
    assert metrics.find_edges(r).tolist() == [2000, 12000, 22000, 32000]
    m = metrics.tracking_metrics(t, r, y)
    kinds = [s["kind"] for s in m.segments]
    assert kinds == ["start", "edge", "edge", "edge", "edge"]
    assert [s["t_start"] for s in m.segments] == [0.0, 2.0, 12.0, 22.0, 32.0]
    assert [s["t_end"] for s in m.segments] == [2.0, 12.0, 22.0, 32.0, 40.0]
    # segments cover [t0, t_end] once each: the sums agree to rounding
    assert_allclose(sum(s["iae"] for s in m.segments), m.overall["iae"], rtol=1e-12)
    # |e| = 0.2 x 0.09 m everywhere: IAE = 0.018 m x 40 s
    assert_allclose(m.overall["iae"], 0.018 * 40.0, rtol=1e-12)
    assert m.summary()["n_edges"] == 4


def test_sine_has_no_edges_but_windows_work():
    t = np.arange(0, 20.0 + TS / 2, TS)
    r = 0.09 * np.sin(0.5 * t)
    y = 0.09 * np.sin(0.5 * t - 0.1)
    assert not metrics.is_piecewise_constant(r)
    m = metrics.tracking_metrics(t, r, y)
    assert len(m.segments) == 1 and m.edges.size == 0
    assert not m.segments[0]["constant"] and math.isnan(m.segments[0]["rise_time"])
    w = metrics.tracking_metrics(t, r, y, edges=[4 * math.pi])
    assert [s["kind"] for s in w.segments] == ["start", "split"]
    assert w.segments[1]["index"] == int(math.ceil(4 * math.pi / TS))
    # e = 0.09 (sin a - sin(a - 0.1)) = 2 0.09 sin(0.05) cos(a - 0.05): amplitude 8.996 mm,
    # RMS amplitude / sqrt 2 over the first whole period
    assert_allclose(w.segments[0]["rms"], 2 * 0.09 * math.sin(0.05) / math.sqrt(2), rtol=1e-4)


def test_result_object_and_arrays_agree():
    t, r, y = first_order(0.3)
    res = wb.SimulationResult(t=t, r=r, y=y, v=np.zeros_like(t), pa=np.zeros_like(t),
                              pb=np.zeros_like(t), u=np.zeros_like(t),
                              mode=np.zeros(t.size, dtype=int))
    a = metrics.tracking_metrics(res)
    b = metrics.tracking_metrics(SimpleNamespace(t=t, r=r, y=y))
    c = metrics.tracking_metrics(t, r, y)
    assert a.overall == b.overall == c.overall
    assert a.rows() == c.rows()


def test_start_segment_measures_from_the_initial_position():
    t = np.arange(0, 5.0, TS)
    r = np.full_like(t, -0.09)
    y = -0.09 * (1 - np.exp(-t / 0.4))
    seg = metrics.tracking_metrics(t, r, y).segments[0]
    assert seg["kind"] == "start" and seg["y_start"] == 0.0
    assert_allclose(seg["rise_time"], 0.4 * math.log(9), atol=1e-5)   # as above
    assert_allclose(seg["step"], -0.09, rtol=1e-15)


@pytest.mark.parametrize("call,exc,match", [
    (lambda: metrics.tracking_metrics([0.0, 1.0], [0.0, 1.0], [0.0]), ValueError,
     r"y must have the length of t \(2\), got 1"),
    (lambda: metrics.tracking_metrics([0.0, 1.0], [0.0, math.nan], [0.0, 0.0]), ValueError,
     "r must be finite, got nan at index 1"),
    (lambda: metrics.tracking_metrics([0.0, 0.0], [0.0, 1.0], [0.0, 0.0]), ValueError,
     "t must be strictly increasing"),
    (lambda: metrics.tracking_metrics([0.0], [0.0], [0.0]), ValueError,
     "t must have at least 2 samples, got 1"),
    (lambda: metrics.tracking_metrics([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], band=0.0),
     ValueError, "band must be > 0 m, got 0.0"),
    (lambda: metrics.tracking_metrics([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], ss_fraction=1.5),
     ValueError, r"ss_fraction must be in \(0, 1\], got 1.5"),
    (lambda: metrics.tracking_metrics([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], edges="every"),
     ValueError, "edges must be 'auto', 'none' or an array"),
    (lambda: metrics.tracking_metrics([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], edges=[5.0]),
     ValueError, "edges must be split times inside"),
    (lambda: metrics.tracking_metrics([0.0, 1.0], [0.0, 1.0]), TypeError, "both r and y"),
    (lambda: metrics.tracking_metrics(np.zeros(3)), TypeError, "SimulationResult"),
    (lambda: metrics.tracking_metrics([[0.0, 1.0]], [0.0, 1.0], [0.0, 1.0]), ValueError,
     "t must be 1-D"),
    (lambda: metrics.rise_time([0.0, 1.0], [0.0, 1.0], 1.0, lo=0.9, hi=0.1), ValueError,
     "lo must be < hi"),
    (lambda: metrics.rise_time([0.0, 1.0], [0.0, 1.0], math.inf), ValueError,
     r"target must be finite \[m\], got inf"),
    (lambda: metrics.find_edges([0.0, 1.0], tol=-1.0), ValueError,
     "tol must be > 0 m, got -1.0"),
    (lambda: metrics.is_piecewise_constant([0.0, 1.0], min_samples=0), ValueError,
     "min_samples must be an integer >= 1, got 0"),
    (lambda: metrics.steady_state_error([0.0, 1.0], [0.0, 1.0], 0.0), ValueError,
     r"fraction must be in \(0, 1\], got 0.0"),
    (lambda: metrics.overshoot([], 1.0), ValueError, "y must not be empty"),
    (lambda: metrics.iae([0.0, 1.0], "ab"), TypeError, "e must be an array of numbers"),
    # the library's number rule: strings, bools and None are not numbers, even where float()
    # would take them
    (lambda: metrics.tracking_metrics([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], band="0.1"),
     TypeError, r"band must be a number \[m\], got str '0.1'"),
    (lambda: metrics.tracking_metrics([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], band=True),
     TypeError, r"band must be a number \[m\], got bool True"),
    (lambda: metrics.steady_state_error([0.0, 1.0], [0.0, 1.0], fraction=None), TypeError,
     "fraction must be a number, got None"),
    (lambda: metrics.rise_time([0.0, 1.0], [0.0, 1.0], "1.0"), TypeError,
     "target must be a number"),
    (lambda: metrics.iae([0.0, 1.0], [True, False]), TypeError,
     "e must be an array of real numbers"),
])
def test_bad_input(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


def test_zero_step_has_no_rise_time_or_overshoot():
    assert math.isnan(metrics.rise_time([0.0, 1.0], [0.5, 0.5], 0.5))
    assert math.isnan(metrics.overshoot([0.5, 0.5], 0.5))


# ------------------------------------------------------------------------------ actuator
def _run(t, r, y, u=None, mode=None):
    """A result-like object with the fields edge_metrics and endstop_time read."""
    return SimpleNamespace(t=t, r=r, y=y, e=r - y, u=np.zeros_like(t) if u is None else u,
                           mode=np.zeros(t.size, dtype=int) if mode is None else mode,
                           mode_names=("stick", "band", "slip", "endstop"))


def test_endstop_time_counts_the_samples_in_the_endstop_mode():
    t = np.arange(0.0, 1.0, 0.01)                    # 100 samples, dt = 10 ms
    mode = np.zeros(t.size, dtype=int)
    mode[20:50] = 3                                  # 30 samples = 0.3 s (left rectangles)
    assert_allclose(metrics.endstop_time(t, mode), 0.3, atol=1e-12)   # sum of 30 dt values
    assert_allclose(metrics.endstop_time(_run(t, t, t, mode=mode)), 0.3, atol=1e-12)
    mode[-1] = 3                                     # the last sample has weight 0
    assert_allclose(metrics.endstop_time(t, mode), 0.3, atol=1e-12)


def test_endstop_time_of_a_run_that_hits_the_stop():
    """The RBF-tuned PID of Table 5 runs into the +100 mm stop after the 22 s edge on the
    consistent preset (figures/controllers): the metric equals the mode count times Ts."""
    res = wb.simulate(wb.Plant(), wb.RBFTunedPID.table5(), wb.reference.pulse(), 30.0)
    n = int(np.sum(res.mode[:-1] == 3))
    assert n > 0
    assert_allclose(metrics.endstop_time(res), n * 1e-3, rtol=1e-9)   # uniform Ts, rounding


def test_total_variation_by_hand():
    assert metrics.total_variation([1.0]) == 0.0
    assert metrics.total_variation([0.0, 10.0, 0.0, 5.0]) == 25.0


def test_edge_metrics_of_first_order_steps():
    """Two steps (+10 mm at 1 s, back at 4 s) answered by first-order responses, tau 0.1 s:
    |e| = 10 mm exp(-t/tau) enters 1 mm at tau ln 10 and 0.05 mm at tau ln 200."""
    tau = 0.1
    t = np.arange(0.0, 7.0, TS)
    r = np.where((t >= 1.0) & (t < 4.0), 0.01, 0.0)
    y = np.zeros_like(t)
    up, down = (t >= 1.0) & (t < 4.0), t >= 4.0
    y[up] = 0.01 * (1 - np.exp(-(t[up] - 1.0) / tau))
    y[down] = y[up][-1] * np.exp(-(t[down] - 4.0) / tau)
    u = 5.0 + 100.0 * r                              # a command that jumps 1 V at each edge
    mode = np.where((t > 4.5) & (t < 4.6), 3, 0)
    rows = metrics.edge_metrics(_run(t, r, y, u, mode), bands=(1e-3, 5e-5), within=1.0)
    assert len(rows) == 2
    for row in rows:
        # interpolation of an exponential between 1 ms samples: error << 1e-5 s
        assert_allclose(row["t_1mm"], tau * math.log(10.0), atol=1e-5)
        assert_allclose(row["t_0.05mm"], tau * math.log(200.0), atol=1e-5)
        assert_allclose(row["settle_0.05mm"], row["t_0.05mm"], atol=1e-12)   # monotone
        assert row["stays_1mm"] and row["stays_0.05mm"]
        assert_allclose(row["rise_time"], tau * math.log(9.0), atol=1e-5)
        assert row["overshoot"] == 0.0
        assert row["tv"] == 1.0                      # the edge's jump belongs to the segment
    # 10 mm exp(-1 s / tau) after 1 s: 0.45 um
    assert_allclose(rows[0]["max_abs_error_after"], 0.01 * math.exp(-10.0), rtol=1e-2)
    assert rows[0]["endstop_time"] == 0.0
    # samples 4.501 .. 4.599 s: 99 samples of 1 ms (tolerance: rounding of the sum)
    assert_allclose(rows[1]["endstop_time"], 0.099, atol=1e-9)


def test_edge_metrics_stays_is_false_when_the_band_is_left_late():
    t = np.arange(0.0, 4.0, TS)
    r = np.where(t >= 1.0, 0.01, 0.0)
    y = np.where(t >= 1.0, 0.01, 0.0)
    y[(t > 2.5) & (t < 2.6)] = 0.0098                # a 0.2 mm excursion 1.5 s after the edge
    row = metrics.edge_metrics(_run(t, r, y), bands=(1e-3, 5e-5))[0]
    assert row["stays_1mm"] and not row["stays_0.05mm"]
    assert_allclose(row["max_abs_error_after"], 2e-4, atol=1e-12)


@pytest.mark.parametrize("call, exc, match", [
    (lambda: metrics.endstop_time(np.zeros(3)), TypeError, "SimulationResult"),
    (lambda: metrics.total_variation([]), ValueError, "u must not be empty"),
    (lambda: metrics.band_label(-1e-3), ValueError, "band must be > 0 m"),
    (lambda: metrics.edge_metrics(_run(np.arange(3.0), np.zeros(3), np.zeros(3)),
                                  within=0.0), ValueError, "within must be > 0 s"),
])
def test_bad_input_of_the_actuator_metrics(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


# ------------------------------------------------------------------ the one place (issue 23)
def test_iae_with_t_stop_counts_the_last_sample():
    """t_stop = t[-1] + Ts: every sample stands for one period, the whole-run IAE the figure
    sets write (sum |e_k| Ts over all samples, to rounding: the compiled sum runs in time
    order, numpy's pairwise)."""
    rng = np.random.default_rng(23)
    t = np.arange(4001) * 1e-3
    e = rng.normal(0.0, 0.01, t.size)
    assert_allclose(metrics.iae(t, e, t_stop=t[-1] + 1e-3), np.sum(np.abs(e)) * 1e-3,
                    rtol=1e-12)
    assert metrics.iae(t, e, t_stop=t[-1]) == metrics.iae(t, e)
    assert metrics.iae([2.0], [-0.5], t_stop=3.0) == 0.5           # one sample: its own period
    with pytest.raises(ValueError, match="t_stop must be >= the last sample time"):
        metrics.iae(t, e, t_stop=t[-1] - 1e-3)
    with pytest.raises(ValueError, match="t_stop"):
        metrics.iae(t, e, t_stop=math.nan)


def test_no_ad_hoc_iae_or_total_variation_outside_metrics():
    """Every IAE (sum |e| dt) and total variation (sum |diff u|) of the library, the studies
    and the notebooks goes through workbench.metrics: no source line sums absolute errors or
    absolute differences by hand."""
    import re
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent
    pattern = re.compile(r"(np\.)?sum\(\s*(np\.)?abs\(|abs\([^()]*(\([^()]*\))?[^()]*\)\.sum\(")
    files = [f for d in ("workbench", "analysis", "examples") for f in (root / d).rglob("*.py")]
    files += sorted((root / "notebooks").rglob("*.ipynb"))
    found = []
    for f in files:
        if f.name in ("metrics.py", "_metrics_compiled.py", "_generated.py"):
            continue
        for k, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1):
            if pattern.search(line) and "!=" not in line and ">=" not in line:
                found.append(f"{f.relative_to(root)}:{k}: {line.strip()}")
    assert found == []
