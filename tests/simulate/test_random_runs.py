"""No silent non-finite result: over parameter sets drawn within the documented ranges, a run
either stays finite and physical or raises SimulationError (never returns a NaN)."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import workbench as wb
from workbench.errors import OperatingPointError, SimulationError

from ..model.test_operating import draw_params


def _run_checked(p: wb.ServoParams, t_end: float) -> str:
    """'ok', 'no rest state' or 'stopped'; fails the test on a silent non-finite result."""
    try:
        op = wb.operating_point(p, 0.0)
    except OperatingPointError:
        return "no rest state"
    ref = wb.reference.step(0.1 * p.y_max, t0=0.1)
    kp = 1.0 / p.y_max                   # 1 V per half stroke: a gain of the right scale
    try:
        res = wb.simulate(wb.Plant(p), wb.IncrementalPID(kp, 0.0, 0.0), ref, t_end, x0=op.x,
                          u0=op.u, nsub=3)        # a fixed step: the runs that blow up too
    except SimulationError as exc:
        # it says when and why, and the partial run it carries is physical up to there
        assert exc.cause and math.isfinite(exc.t) and exc.result is not None
        part = exc.result
        assert np.all(np.isfinite(part.x)) and np.all(part.x[:, 2:4] > 0)
        return "stopped"
    assert np.all(np.isfinite(res.x)), "a run returned non-finite states"
    assert np.all(res.x[:, 2:4] > 0), "a run returned non-positive pressures"
    assert np.all(np.abs(res.y) <= p.y_max * (1 + 1e-9))
    assert np.all(np.isfinite(res.u)) and np.all((res.u >= 0) & (res.u <= 10))
    return "ok"


def test_one_thousand_seeded_parameter_sets():
    """1000 seeded draws (the operating-point test's ranges, draw_params), a 1 s step run
    each: every run is ok, has no rest state (reported as such) or stops with a
    SimulationError; the counts show each outcome occurs, so the check is not vacuous."""
    rng = np.random.default_rng(99)
    counts = {"ok": 0, "no rest state": 0, "stopped": 0}
    for _ in range(1000):
        counts[_run_checked(draw_params(rng), 1.0)] += 1
    assert sum(counts.values()) == 1000
    assert counts["ok"] > 300 and counts["stopped"] > 0 and counts["no rest state"] > 0, counts


def _lu(lo, hi):
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: float(10.0 ** e))


@st.composite
def params_within_ranges(draw):
    """ServoParams with every field within its documented range (log-uniform for the scale
    fields; finite ranges as in tests/model/test_operating.py::draw_params where a field is
    unbounded), redrawing the rare set that breaks q(5 V) > 0."""
    Pe = draw(_lu(1e3, 1e6))
    L0, d_s, Fsf = draw(_lu(1e-4, 1e-2)), draw(_lu(5e-4, 5e-2)), draw(_lu(1e-2, 1e3))
    kw = dict(R=draw(_lu(50.0, 1e4)), kappa=draw(st.floats(1.01, 2.0)),
              T=draw(_lu(100.0, 1000.0)), Pe=Pe, Ps=Pe * (1.0 + draw(_lu(1e-6, 1e3))),
              mu=draw(_lu(1e-6, 1e-3)), C=draw(_lu(1e-3, 1.0)), L0=L0,
              x_max=L0 * draw(_lu(1e-3, 0.999)), d_s=d_s, gap=d_s * draw(_lu(1e-10, 0.999)),
              area_k=draw(_lu(1e-2, 1e2)), q1=draw(st.floats(0.1, 50.0)),
              q2=draw(st.floats(-20.0, 50.0)), q3=draw(st.floats(-10.0, 10.0)),
              q4=draw(st.floats(-1.0, 1.0)), p_flow_test=draw(_lu(1e4, 1e7)),
              A=draw(_lu(1e-6, 1e-2)), Va0=draw(_lu(1e-8, 1e-3)), Vb0=draw(_lu(1e-8, 1e-3)),
              stroke=draw(_lu(1e-2, 5.0)), mass=draw(_lu(1e-2, 1e2)), Fsfmax=Fsf,
              Fdf=Fsf * draw(st.floats(0.0, 1.0)), beta=draw(_lu(1e-2, 1e3)),
              Dv=draw(_lu(1e-3, 1.0)))
    q5 = kw["q1"] * 5 + kw["q2"] * 25 + kw["q3"] * 125 + kw["q4"] * 625
    if q5 <= 0:
        kw["q2"] = abs(kw["q2"]) + 1.0
        kw["q3"], kw["q4"] = abs(kw["q3"]), abs(kw["q4"])
    return wb.ServoParams(**kw)


@pytest.mark.slow
@settings(max_examples=1000, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(p=params_within_ranges())
def test_no_silent_non_finite_result_over_the_documented_ranges(p):
    """Hypothesis over the documented ranges, 1000 examples (derandomized: the same ones on
    every run), a 0.5 s step each."""
    _run_checked(p, 0.5)
