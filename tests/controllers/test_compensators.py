"""Valve-centre inverse, friction feed-forward, in-position hold and the compiled observer."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import workbench as wb
from workbench.controllers.compensators import (CentreInverse, FrictionFeedForward,
                                                InPositionHold, hold_update)
from workbench.controllers.observer import VelocityObserver, kalman_gain, observe
from workbench.model.valve import U_CENTRE


def test_centre_inverse_jumps_over_the_wrong_way_band(preset):
    c = CentreInverse.from_params(preset)
    uf = wb.operating_point(preset, 0.0, "forward").u
    ur = wb.operating_point(preset, 0.0, "reverse").u
    assert c(0.0) == uf and c(-1e-12) == pytest.approx(ur, abs=1e-11)
    s = np.linspace(-5.0, 5.0, 2001)
    u = c(s)
    assert not np.any((u > ur) & (u < uf))          # never inside the band
    assert np.all(np.diff(u) > 0)                   # increasing
    for si in (-1.0, -0.01, 0.0, 0.2, 3.0):
        assert_allclose(c.opening(c(si)), si, atol=1e-12)   # round trip, to rounding
    assert c.opening(U_CENTRE) == 0.0               # inside the band: no opening
    lo, hi = c.s_range
    assert_allclose(c([lo, hi]), [0.0, 10.0], atol=1e-12)


def test_friction_feed_forward_rule_by_hand(params):
    f = FrictionFeedForward.from_params(params, e_db=2e-5)
    assert f(0.0, 0.0) == 0.0
    assert_allclose(f(1e-5, 0.05), 0.5 * params.Fsfmax)      # in the band: the ramp
    assert f(-1.0, 0.0) == -params.Fsfmax                    # saturated ramp
    assert_allclose(f(1.0, -0.2), -params.Fdf - 0.2 * params.beta)   # slip: by v, not e
    assert FrictionFeedForward(1.0, 0.5, 0.0, 0.1, e_db=0.0)(-1e-9, 0.0) == -1.0  # sign rule
    g = FrictionFeedForward.from_params(params, scale=1.2)
    assert_allclose(g.Fsfmax, 1.2 * params.Fsfmax)


def test_hold_enters_holds_and_leaves():
    hp = InPositionHold().pack(31.891)
    hs = np.zeros(2)
    assert not hold_update(hp, hs, 1e-4, 0.0, True, 10.0)          # too far
    assert not hold_update(hp, hs, 1e-5, 0.01, True, 10.0)         # too fast
    assert not hold_update(hp, hs, 1e-5, 0.0, False, 10.0)         # reference moving
    assert hold_update(hp, hs, 1e-5, 0.0, True, 50.0)              # in
    assert_allclose(hs[1], 0.9 * 31.891)                           # held force clipped
    assert hold_update(hp, hs, 5e-5, 0.5, True, 0.0)               # stays up to e_out
    assert not hold_update(hp, hs, 7e-5, 0.0, True, 0.0)           # out
    assert not hold_update(InPositionHold.off(), hs, 0.0, 0.0, True, 0.0)


def test_kalman_gain_is_the_limit_of_the_filter_iteration():
    Ts, q, r = 1e-3, 2.0, 5.3e-6
    F = np.array([[1.0, Ts], [0.0, 1.0]])
    G = np.array([[0.5 * Ts ** 2], [Ts]])
    Q, R = G @ G.T * q ** 2, r ** 2
    P = np.eye(2) * 1e-6
    for _ in range(20000):
        P = F @ P @ F.T + Q
        K = P[:, :1] / (P[0, 0] + R)
        P = (np.eye(2) - K @ np.array([[1.0, 0.0]])) @ P
    # 20000 iterations converge far below the 1e-9 relative tolerance
    assert_allclose(kalman_gain(Ts, q, r), K.ravel(), rtol=1e-9)


def _riccati_limit_50_digits(Ts, q, r):
    """The steady-state gain of the same filter, by its Riccati recursion at 50 digits
    (mpmath: no BLAS, no LAPACK), run until P stops changing in its 45th digit."""
    import mpmath as mp

    with mp.workdps(50):
        Ts, q, r = mp.mpf(Ts), mp.mpf(q), mp.mpf(r)
        F = mp.matrix([[1, Ts], [0, 1]])
        G = mp.matrix([[Ts * Ts / 2], [Ts]])
        Q = G * G.T * q * q
        P = mp.eye(2) * r * r
        for _ in range(100000):
            K = mp.matrix([[P[0, 0]], [P[1, 0]]]) / (P[0, 0] + r * r)
            new = F * (P - K * mp.matrix([[P[0, 0], P[0, 1]]])) * F.T + Q
            done = mp.norm(new - P) < mp.mpf(10) ** -45 * mp.norm(P)
            P = new
            if done:
                break
        return float(P[0, 0] / (P[0, 0] + r * r)), float(P[1, 0] / (P[0, 0] + r * r))


@pytest.mark.parametrize("Ts, q, r", [(1e-3, 2.0, 5.3e-6), (1e-2, 2.0, 5e-6),
                                      (1e-4, 1.0, 1e-5)])
def test_kalman_gain_is_exact_and_needs_no_lapack(Ts, q, r):
    """The closed form (Kalata's tracking index) is the filter's steady state to the last
    bits, with no LAPACK call, so the observer's gain is the same on every BLAS kernel."""
    # 4e-16: two units in the last place of the closed form's few operations
    assert_allclose(kalman_gain(Ts, q, r), _riccati_limit_50_digits(Ts, q, r), rtol=4e-16)


def test_observer_tracks_a_ramp_and_predicts_with_the_force(params):
    obs = VelocityObserver(params, model="cv")
    op, os = obs.pack(1e-3)
    for k in range(3000):
        yh, vh = observe(op, os, 0.05 * k * 1e-3, 0.0)
    assert_allclose(vh, 0.05, rtol=1e-9)             # a CV filter has no bias on a ramp
    # model-aided: a free slider (slip) under 100 N accelerates at (100 - Fdf - beta v) / m
    obs = VelocityObserver(params)
    op, os = obs.pack(1e-3)
    observe(op, os, 0.0, 100.0)
    os[1] = 0.2
    acc = (100.0 - params.Fdf - params.beta * 0.2) / params.mass
    _, vh = observe(op, os, 1e-3 * 0.2 + 0.5e-6 * acc, 100.0)   # z = the prediction
    assert_allclose(vh, 0.2 + 1e-3 * acc, rtol=1e-12)


@pytest.mark.parametrize("call, exc, match", [
    (lambda: CentreInverse(0.03, 6.0), ValueError, r"d_reverse must be in \[0, 5\] V"),
    (lambda: FrictionFeedForward(-1.0, 0.0, 0.0, 0.1), ValueError, "Fsfmax must be >= 0 N"),
    (lambda: InPositionHold(e_in=3e-5, e_out=1e-5), ValueError, "e_out must be >= 3e-05 m"),
    (lambda: VelocityObserver(accel_std=0.0), ValueError, "accel_std must be > 0 m/s"),
    (lambda: wb.ForceCascade(1e4, 100.0, 0.2, centre="yes"), TypeError,
     "centre must be a CentreInverse, True, False or None"),
])
def test_bad_input(call, exc, match):
    with pytest.raises(exc, match=match):
        call()
