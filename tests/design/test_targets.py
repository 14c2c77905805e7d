"""The valve limit of an edge is a bound (no design, no random or bang-bang command sequence
from an admissible rest beats it), why the old estimate was beaten, the admissible floor's
invariance, and the relative targets of a run."""
from __future__ import annotations

import math

import numpy as np
import pytest

import workbench as wb
from workbench import metrics
from workbench.design import targets as T
from workbench.model.plant import STICK
from workbench.model.valve import U_MAX, U_MIN

P = wb.ServoParams.consistent()
PLANT = wb.Plant(P)
Y0, Y1 = -0.09, 0.09
#: Times are read from 1 ms samples with linear interpolation: two runs of the same travel
#: agree to far better than this; a real difference of the start state or of the command
#: moves them by milliseconds.
TOL = 1e-6


def _first_crossing(t, s):
    """First time [s] at which s (starting < 0) reaches >= 0, interpolated; NaN if never
    (written out here: the library's own crossing is what is under test)."""
    idx = np.flatnonzero(s >= 0.0)
    if idx.size == 0:
        return math.nan
    k = int(idx[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (t[k] - t[k - 1]) * (-s[k - 1]) / (s[k] - s[k - 1]))


@pytest.fixture(scope="module")
def limit():
    return T.valve_limit(P, y_from=Y0, y_to=Y1)


def _times(res, y0=Y0, y1=Y1):
    y = np.minimum(res.y, y1) if y1 > y0 else np.maximum(res.y, y1)
    s = (y - y0) / (y1 - y0)
    return metrics.rise_time(res.t, y, y1, y0), _first_crossing(res.t, s - 0.9)


def _floor_state(P_floor, d):
    wa, wb_ = T._weights(P, wb.ModelOptions(), Y0)
    pb = (P_floor * (wa + wb_) - wa * d) / (wa + wb_)
    return np.array([Y0, 0.0, pb + d, pb])


def test_the_old_estimate_is_the_travel_from_the_balanced_rest_and_the_designs_start_better():
    op = wb.operating_point(P, Y0)
    old_rise, _, _ = T.travel(P, None, op.x, Y1)
    assert old_rise == pytest.approx(0.3976, abs=5e-5)           # the study's 0.3976 s
    res = wb.simulate(PLANT, wb.ForceCascade.tuned(), wb.reference.pulse(), 14.0)
    k = 2000                                                     # the edge at 2 s
    row = metrics.edge_metrics(res)[0]
    assert row["rise_time"] < old_rise                          # beaten ...
    own = T.valve_limit(P, y_from=Y0, y_to=Y1, state=res.x[k])    # ... from its own state
    # the design is exactly valve-limited from where it was: the same travel, 0.1 ms
    assert row["rise_time"] == pytest.approx(own.rise_time, abs=1e-4)
    assert res.x[k, 2] - res.x[k, 3] > 0.8 * P.Fsfmax / P.A      # pre-loaded towards the edge


def test_no_design_beats_the_valve_limit(limit):
    designs = [wb.ForceCascade.tuned(), wb.SlidingMode.design(), wb.StateFeedback.lqr(P),
               wb.PositionalPID.tuned()]
    for c in designs:
        res = wb.simulate(PLANT, c, wb.reference.pulse(), 22.0)
        for row in T.edge_targets(res):
            k = int(round(row["t_edge"] / 1e-3))
            s = (res.y[k:] - res.y[k]) / (row["r"] - res.y[k])
            arrival = _first_crossing(res.t[k:], s - 0.9) - res.t[k]
            assert row["rise_time"] >= row["rise_limit"] - TOL, type(c).__name__
            assert arrival >= row["arrival_limit"] - 1e-3, type(c).__name__   # 1 sample


def test_the_limit_is_the_fastest_travel_from_the_admissible_states(limit):
    rng = np.random.default_rng(11)
    dmax = P.Fsfmax / P.A
    for _ in range(12):                           # on the floor and above it, any pre-load
        Pm = limit.floor_pressure + rng.uniform(0.0, 50e3)
        x0 = _floor_state(Pm, rng.uniform(-1.0, 1.0) * dmax * (1 - 1e-6))
        rise, arrival, _ = T.travel(P, None, x0, Y1)
        assert rise >= limit.rise_time - TOL and arrival >= limit.arrival_time - TOL


def test_no_command_sequence_after_the_edge_beats_the_arrival_limit(limit):
    rng = np.random.default_rng(3)
    x0 = np.array(limit.x0_arrival)
    n = 1500
    for i in range(24):
        if i % 3 == 0:                                     # bang-bang, centre included
            seg = rng.integers(5, 250, 12)
            cmd = np.repeat(rng.choice([U_MIN, 5.0, U_MAX], 12, p=[0.15, 0.15, 0.7]), seg)
        elif i % 3 == 1:                                   # a partial opening, then full
            cmd = np.r_[np.full(rng.integers(1, 300), rng.uniform(5.0, U_MAX)),
                        np.full(n, U_MAX)]
        else:                                              # random dips from full open
            cmd = np.where(rng.random(n) < 0.2, rng.uniform(U_MIN, U_MAX, n), U_MAX)
        cmd = np.r_[cmd, np.full(n, U_MAX)][:n]
        res = wb.simulate(PLANT, wb.OpenLoop(cmd), Y1, 1.4, x0=x0)
        _, arrival = _times(res)
        assert not arrival < limit.arrival_time - TOL, i


class _StuckExplorer:
    """Random valve commands that keep the slider stuck: held for random durations, and
    switched to the other side once the pressure force passes 60 % of the static level
    (the valve moves it by up to about 4 N per sample)."""

    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)
        self.u, self.left = 5.0, 0

    def step(self, r, meas):
        fp = P.A * (meas[1] - meas[2])
        if fp > 0.6 * P.Fsfmax:
            self.u, self.left = self.rng.uniform(U_MIN, 4.96), self.rng.integers(1, 20)
        elif fp < -0.6 * P.Fsfmax:
            self.u, self.left = self.rng.uniform(5.04, U_MAX), self.rng.integers(1, 20)
        elif self.left <= 0:
            self.u = self.rng.choice([U_MIN, 4.9686, 5.0, 5.0314, U_MAX,
                                      self.rng.uniform(U_MIN, U_MAX)])
            self.left = self.rng.integers(1, 80)
        self.left -= 1
        return float(self.u)


def test_stuck_preparation_stays_above_the_floor_and_does_not_beat_the_limit(limit):
    """Random commands before the edge that keep the slider stuck (from the balanced rest):
    the gas never goes below the floor, and the full-open edge after them is slower."""
    op = wb.operating_point(P, Y0)
    wa, wb_ = T._weights(P, wb.ModelOptions(), Y0)
    lowest = math.inf
    for seed in range(6):
        res = wb.simulate(PLANT, _StuckExplorer(seed), Y0, 3.0, x0=op.x)
        assert np.all(res.mode == STICK)                   # a stuck history
        H = (wa * res.pa + wb_ * res.pb) / (wa + wb_)
        lowest = min(lowest, H.min())
        assert H.min() >= limit.floor_pressure - 1.0        # [Pa]: the barrier holds
        for k in (res.t.size // 3, 2 * res.t.size // 3, res.t.size - 1):
            rise, arrival, _ = T.travel(P, None, res.x[k], Y1)
            assert rise >= limit.rise_time - TOL and arrival >= limit.arrival_time - TOL
    op_h = op.x[2]
    assert lowest < op_h - 10e3           # the explorer did lower the gas (by > 10 kPa)


def test_a_stop_short_of_the_ten_percent_level_shortens_the_rise_but_not_the_arrival(limit):
    """The documented limitation of the 10-90 % rise time as a bound."""
    x0 = np.array(limit.x0_rise)
    cmd = np.r_[np.full(41, U_MAX), np.full(159, 5.0), np.full(1100, U_MAX)]
    res = wb.simulate(PLANT, wb.OpenLoop(cmd), Y1, 1.3, x0=x0)
    rise, arrival = _times(res)
    assert rise < limit.rise_time - 1e-3                    # by 3 ms (0.8 %)
    assert arrival > limit.arrival_time + 0.1


def test_valve_limit_on_every_model_option_is_finite_and_near_the_base():
    base = T.valve_limit(P)
    for opts in ({"spool": True}, {"heat": "wall"}, {"lines": True}, {"centre": "continuous"},
                 {"friction": "stribeck"}, {"friction": "zeroband_stop"}):
        lim = T.valve_limit(P, opts)
        # the options change the travel by a few percent, not its order
        assert abs(lim.arrival_time / base.arrival_time - 1.0) < 0.15, opts


def test_rest_state_and_static_level():
    x = T.rest_state(P, {"friction": "lugre"}, 0.0, 5.2e5, 5.0e5)
    assert x[-1] == pytest.approx(P.A * 2e4 / P.sigma0, rel=1e-12)   # bristles carry Fp
    assert T.static_level(P, {"friction": "lugre"}) == P.Fs
    assert T.static_level(P.replace(Fsfmax=40.0)) == 40.0


def test_edge_targets_of_a_pulse_run():
    res = wb.simulate(PLANT, wb.ForceCascade.tuned(), wb.reference.pulse(), 22.0)
    rows = T.edge_targets(res)
    assert [r["r"] for r in rows] == [0.09, -0.09]
    for r in rows:
        assert r["within"] == max(1.0, r["arrival_limit"] + 0.5)
        assert r["rise_ok"] == (r["rise_time"] <= 1.1 * r["rise_limit"])
    s = T.relative_targets(res)
    assert s["ok"] and s["edges"] == 2
    cols = T.ensemble_columns(res)
    assert set(cols) == set(T.ENSEMBLE_COLUMNS) and cols["rel_ok"] == 1.0
    assert T.sine_target(wb.simulate(PLANT, wb.ForceCascade.tuned(), wb.reference.sine(),
                                     8 * math.pi + 0.1))["max_abs_error_p2"] > 0.0


@pytest.mark.bad_input
@pytest.mark.parametrize("kw, exc, match", [
    (dict(y_from=0.05, y_to=0.05), ValueError, "y_to must differ"),
    (dict(y_from=0.2), ValueError, "y_from must be inside the stroke"),
    (dict(y_to=-0.1), ValueError, "y_to must be inside the stroke"),
    (dict(Ts=0.0), ValueError, "Ts must be > 0"),
    (dict(nsub=0), ValueError, "nsub must be an integer >= 1"),
])
def test_valve_limit_bad_input(kw, exc, match):
    with pytest.raises(exc, match=match):
        T.valve_limit(P, **kw)


@pytest.mark.bad_input
@pytest.mark.parametrize("targets, exc, match", [
    ({"rise": 0.4}, TypeError, "unknown target"),
    ({"band": -1.0}, ValueError, "band"),
    ([1.1], TypeError, "targets must be a dict"),
])
def test_relative_targets_bad_input(targets, exc, match):
    res = wb.simulate(PLANT, wb.ForceCascade.tuned(), wb.reference.pulse(), 3.0)
    with pytest.raises(exc, match=match):
        T.relative_targets(res, targets=targets)


def test_benchmark_reports_the_relative_targets_beside_the_absolute_ones():
    from workbench.design.benchmark import benchmark, relative_targets_rows
    b = benchmark({"cascade": lambda p, ref: wb.ForceCascade.tuned(params=p)},
                  presets=("consistent",), references=("pulse",), sensors=("ideal",),
                  t_end=14.0, keep_runs=True)
    rows = {r["key"]: r for r in relative_targets_rows(b)}
    ratio, met = rows["rel_rise"]["cascade"]
    assert met and 1.0 < ratio < 1.1               # valve-limited, from a favourable start
    assert rows["rel_fine_ideal"]["cascade"][1]
    assert rows["rel_fine_noisy"]["cascade"][1] is None     # no noisy run
    with pytest.raises(ValueError, match="keep_runs=True"):
        relative_targets_rows(benchmark({"cascade": lambda p, ref: wb.ForceCascade.tuned()},
                                        presets=("consistent",), references=("pulse",),
                                        sensors=("ideal",), t_end=3.0))
