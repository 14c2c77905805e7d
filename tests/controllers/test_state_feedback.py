"""PVA + I state feedback: the law by hand, the designs (LQR, placement) against their
targets, saturation, a nonlinear run."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import workbench as wb
from workbench.design import loop_analysis, lqr, place

MEAS = [0.0, 5e5, 5e5, 6.01325e5]


def test_law_by_hand_with_force_feedback(params):
    c = wb.StateFeedback(4000.0, 20.0, 0.5, 0.0, params=params)
    c.reset(5.0)
    dp = 2e4                                              # Pa: Fp = A dp
    u = c.step(1e-3, [0.0, 5e5 + dp, 5e5, 6.01325e5])
    assert_allclose(u, 5.0 + 4000.0 * 1e-3 - 0.5 * params.A * dp, rtol=1e-12)


def test_integrator_clamps_while_saturated():
    c = wb.StateFeedback(4000.0, 20.0, 0.5, 9e4)
    c.reset(5.0)
    for _ in range(5):
        c.step(0.05, MEAS)                               # 200 V demanded: saturated
    assert c.state["x_i"] == 0.0


def test_placed_poles_are_the_targets_and_show_on_the_full_plant():
    target = [-60 + 110j, -60 - 110j, -50.0, -30.0]
    c = place(target)
    # 2e-8: the gains are rounded to 8 significant digits (workbench._precision), which
    # moves the placed poles by up to ~1e-8 relative (measured 3.9e-9)
    assert_allclose(np.sort_complex(c.design["poles_s"]), np.sort_complex(target), rtol=2e-8)
    # on the full 4-state plant with the observer the dominant poles move by < 3 %: the
    # reduced model drops the mean-pressure mode and the observer is ~8x faster
    s = loop_analysis(c, y0=0.0).s_poles(0)
    for p in target:
        assert np.min(np.abs(s - p)) < 0.03 * abs(p)


def test_lqr_meets_the_margins_and_positions_the_pulse():
    c = lqr()
    assert loop_analysis(c).meets()
    res = wb.simulate(wb.Plant(), c, wb.reference.pulse(), 14.0)
    rows = wb.metrics.edge_metrics(res, bands=(5e-5,))
    assert rows[0]["stays_0.05mm"] and rows[0]["overshoot"] < 1e-3


def test_bad_input():
    with pytest.raises(ValueError, match="y_s must be > 0 m"):
        lqr(y_s=0.0)
    with pytest.raises(ValueError, match="poles must be finite with negative real parts"):
        place([-1.0, -2.0, -3.0, 4.0])
