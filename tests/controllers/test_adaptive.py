"""Adaptive friction, the stick supervisor, the band hold and the extended-state observer:
cases worked by hand, the ESO's estimate of a known constant force, the adaptive levels
converging and staying bounded, the hold never freezing outside the band, and the adaptive
cascade and sliding mode on rigs whose friction is not the nominal."""
from __future__ import annotations

import math

import numpy as np
import pytest

import workbench as wb
from workbench import metrics
from workbench.controllers import adaptive as A
from workbench.controllers.compensators import flow_opening, hold_update
from workbench.controllers.observer import ExtendedStateObserver, eso_gains, observe

P = wb.ServoParams.consistent()
BAND = 5e-5


def _friction(p, k):
    return p.replace(Fsfmax=k * p.Fsfmax, Fdf=k * p.Fdf, beta=k * p.beta)


# ------------------------------------------------------------------ extended-state observer
def test_eso_estimate_converges_to_a_known_constant_force():
    """A mass m under a measured pressure force Fp(t) and an unknown constant force F_d: the
    ESO's -m0 d_hat converges to F_d (the trajectory integrated exactly per sample)."""
    m, Fd, Ts = P.mass, -12.5, 1e-3
    eso = ExtendedStateObserver(P, omega_o=300.0)
    op, os = eso.pack(Ts)
    y, v = 0.0, 0.0
    est = []
    for k in range(400):
        fp = 20.0 * math.sin(2 * math.pi * 3.0 * k * Ts)       # held over the sample
        observe(op, os, y, fp)
        est.append(-m * os[4])
        a = (fp + Fd) / m                                         # F_d pushes like a friction
        y, v = y + v * Ts + 0.5 * a * Ts * Ts, v + a * Ts
    # the error decays with a triple pole at exp(-300 Ts): after 0.1 s (30 time constants)
    # it is at rounding level; 1e-6 N is far below any force that matters here
    np.testing.assert_allclose(est[-100:], -Fd, atol=1e-6)
    assert abs(est[5] + Fd) > 1.0                                 # it did have to learn it


def test_eso_gains_give_the_triple_pole_for_every_bandwidth():
    for wo in (50.0, 300.0, 900.0):
        L = eso_gains(1e-3, wo)
        Phi = np.array([[1, 1e-3, 5e-7], [0, 1, 1e-3], [0, 0, 1]])
        M = (np.eye(3) - np.outer(L, [1.0, 0.0, 0.0])) @ Phi
        # the characteristic polynomial is (z - exp(-wo Ts))^3 to the gains' rounding: 8
        # significant digits (workbench._precision, the same gains on every BLAS kernel) move
        # its coefficients by up to 1e-8; the triple pole itself by about the cube root of
        # that (< 1e-3 at |z| ~ 0.74, a 0.1 % change of the observer's bandwidth)
        np.testing.assert_allclose(np.poly(M), np.poly([math.exp(-wo * 1e-3)] * 3),
                                   rtol=0, atol=1.5e-8)
        z = np.linalg.eigvals(M)
        assert np.abs(z - math.exp(-wo * 1e-3)).max() < 1e-3


# ------------------------------------------------------------------ supervisor by hand
def _sup(**kw):
    af = A.AdaptiveFriction.from_params(P, **kw)
    return af, af.pack(1e-3), np.zeros(len(A.ADAPT_STATES))


def test_supervisor_by_hand():
    af, ap, st = _sup()
    nan = math.nan
    # first sample: primed stuck at z, the prior levels, the static feed-forward towards r
    stuck, e_f, brk = A.supervise(ap, st, 1e-3, 0.0, 10.0, 0.0, nan)
    assert stuck and not brk and e_f == 1e-3
    assert A.adaptive_ff(ap, st, stuck, e_f, 0.0) == P.Fsfmax      # sat(1 mm / 20 um) = 1
    # while stuck the friction holds the measured force: F_s >= |Fp|
    A.supervise(ap, st, 1e-3, 0.0, 40.0, 0.0, nan)
    assert st[A.AS_FS] == 40.0
    # moving 0.5 um is a creep, not a breakaway (d_move 1 um); 5 um at 5 um/sample is one
    stuck, _, brk = A.supervise(ap, st, 1e-3, 0.5e-6, 41.0, 0.0, nan)
    assert stuck and not brk
    stuck, _, brk = A.supervise(ap, st, 1e-3, 5.5e-6, 41.0, 0.01, nan)
    assert not stuck and brk and st[A.AS_BOOST] == af.n_boost
    assert st[A.AS_FBRK] == 41.0                               # the last stuck force
    # in the band, moving: the in-band kinetic level in the direction of motion
    assert A.adaptive_ff(ap, st, False, 1e-3, 0.01) == st[A.AS_FK]
    # sliding: Coulomb + viscous
    assert A.adaptive_ff(ap, st, False, 1e-3, 0.2) == pytest.approx(st[A.AS_FC] + P.beta * 0.2)


def test_lurch_outcomes_teach_the_in_band_level():
    af, ap, st = _sup(fk0=20.0)
    nan = math.nan

    def lurch(e0, e1, fp=30.0):
        """Stuck at error e0, break away (to 30 um), stick again at error e1 (r = 0)."""
        st[A.AS_STUCK] = 1.0
        st[A.AS_ANCHOR] = -e0
        st[A.AS_ZLAST] = -e0
        st[A.AS_YC] = -e0
        st[A.AS_VC] = 0.0
        A.supervise(ap, st, 0.0, -e0 + 3e-5, fp, 0.05, nan)      # breakaway, confirmed
        for _ in range(60):                                        # stuck again at -e1
            A.supervise(ap, st, 0.0, -e1, fp, 0.0, nan)
    lurch(2e-4, 1e-4)                          # stopped short by half: push more
    fk1 = st[A.AS_FK]
    assert fk1 > 20.0 and fk1 <= st[A.AS_FS]
    lurch(2e-4, -1e-4)                         # past the target by half: push less
    assert st[A.AS_FK] < fk1
    f = st[A.AS_FK]
    lurch(2e-4, 1e-5)                          # within e_tol (20 um): nothing to learn
    assert st[A.AS_FK] == f


def test_adaptive_levels_stay_in_their_box_whatever_they_measure():
    """The projection: random positions, forces and speeds (any sensor garbage) never take a
    level out of its box, nor the kinetic levels above the static one."""
    rng = np.random.default_rng(12)
    af, ap, st = _sup(fs_lo=5.0, fs_hi=80.0)
    for k in range(20000):
        z = rng.normal(0.0, 1e-4) if k % 50 else rng.uniform(-0.1, 0.1)
        fp = rng.normal(0.0, 200.0)
        A.supervise(ap, st, 0.0, z, fp, rng.normal(0.0, 0.3), rng.normal(0.0, 100.0))
        assert 5.0 <= st[A.AS_FS] <= 80.0
        assert 0.0 <= st[A.AS_FK] <= st[A.AS_FS] and 0.0 <= st[A.AS_FC] <= st[A.AS_FS]


@pytest.mark.slow
@pytest.mark.parametrize("k", [0.7, 1.5])
def test_adaptive_static_level_converges_to_the_rig_s(k):
    """In closed loop on the pulse, the learned static level ends within 10 % of the rig's
    static friction (0.7x and 1.5x nominal; the prior is the nominal), bounded all along."""
    rig = _friction(P, k)
    res = wb.simulate(wb.Plant(rig), wb.ForceCascade.adaptive(P), wb.reference.pulse(), 40.0)
    fs = res.internals["f_s"]
    assert np.all((fs >= 5.0) & (fs <= 150.0))
    # the static level is read from the breakaway force, one sample late and a boosted
    # force loop early: within 10 % of the truth
    assert abs(fs[-1] / rig.Fsfmax - 1.0) < 0.10, fs[-1]


# ------------------------------------------------------------------ holds
def test_the_classic_hold_freezes_outside_a_50um_band_and_the_band_hold_does_not():
    hp_old = wb.InPositionHold().pack(P.Fsfmax)                  # e_in 30 um, e_out 60 um
    hp_new = A.BandHold().pack()
    hs_old, hs_new = np.zeros(2), np.zeros(2)
    frozen_outside = {"old": False, "new": False}
    for e in np.r_[np.full(5, 2e-5), np.linspace(2e-5, 5.8e-5, 50)]:
        if hold_update(hp_old, hs_old, e, 0.0, True, 10.0) and e > BAND:
            frozen_outside["old"] = True
        if A.band_hold_update(hp_new, hs_new, e, True, True, 10.0) and e > BAND:
            frozen_outside["new"] = True
    assert frozen_outside == {"old": True, "new": False}


@pytest.mark.slow
@pytest.mark.parametrize("make", [lambda: wb.ForceCascade.adaptive(P),
                                  lambda: wb.ADRC(params=P),
                                  lambda: wb.SlidingMode.adaptive(P)],
                         ids=["cascade-adaptive", "adrc", "sliding-adaptive"])
def test_the_hold_never_freezes_outside_the_band_with_friction_1p5x(make):
    res = wb.simulate(wb.Plant(_friction(P, 1.5)), make(), wb.reference.pulse(), 40.0)
    holding = res.internals["holding"] > 0.5
    assert holding.any()
    # the true error while the hold is on: inside the 0.05 mm band at every sample
    assert np.max(np.abs(res.e[holding])) < BAND


@pytest.mark.bad_input
@pytest.mark.parametrize("kw, match", [
    (dict(e_out=6e-5), "e_out must be < band"),
    (dict(e_in=5e-5, e_out=4e-5), "e_out must be >= 5e-05"),
    (dict(gain=1.5), "gain must be"),
])
def test_band_hold_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        A.BandHold(**kw)


@pytest.mark.bad_input
@pytest.mark.parametrize("kw, match", [
    (dict(fs_lo=0.0), "fs_lo must be > 0"),
    (dict(fs_lo=50.0, fs_hi=40.0), "fs_hi must be >= 50"),
    (dict(blend=1.5), "blend must be"),
    (dict(d_move=1e-5, d_confirm=5e-6), "d_confirm must be >= 1e-05"),
    (dict(boost=0.5), "boost must be >= 1"),
    (dict(n_boost=-1), "n_boost must be an integer >= 0"),
])
def test_adaptive_friction_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        A.AdaptiveFriction.from_params(P, **kw)


# ------------------------------------------------------------------ controllers by hand
def _opening(s):
    """The opening [V] with q(a) = q1 s, from the valve polynomial by numpy's roots (5 V
    beyond the full flow)."""
    if P.q1 * s >= np.polyval([P.q4, P.q3, P.q2, P.q1, 0.0], 5.0):
        return 5.0
    q = [P.q4, P.q3, P.q2, P.q1, -P.q1 * s]
    r = [x.real for x in np.roots(q) if abs(x.imag) < 1e-9 and 0.0 <= x.real <= 5.0]
    return min(r)


def test_flow_opening_inverts_the_valve_curve():
    for s in (0.0, 0.3, 4.0, 12.0):
        a = flow_opening(s, P.q1, P.q2, P.q3, P.q4)
        assert a == pytest.approx(_opening(s), abs=1e-9)        # bisection to 5 / 2^40 V
        assert flow_opening(-s, P.q1, P.q2, P.q3, P.q4) == -a
    assert flow_opening(1e3, P.q1, P.q2, P.q3, P.q4) == 5.0      # beyond the full flow


def test_adaptive_cascade_by_hand():
    """At rest, balanced, r = 40 um (outside the hold's 25 um, beyond the 20 um ramp):
    F* = Kp e + F_s (stuck: the static level towards r), s = Kf F*, read as a flow, then the
    centre inverse; r = 10 um: the band hold holds the force it found (0 N)."""
    c = wb.ForceCascade.adaptive(P)
    op = wb.operating_point(P)
    c.reset(op.u)
    u = c.step(4e-5, [0.0, op.pressure, op.pressure, P.Ps])
    fstar = c.kp * 4e-5 + P.Fsfmax
    assert c.last["f_star"] == pytest.approx(fstar, rel=1e-12)
    assert c.last["stuck"] == 1.0 and c.last["f_ff"] == P.Fsfmax and c.last["holding"] == 0
    ci = wb.CentreInverse.from_params(P)
    assert u == pytest.approx(ci(_opening(c.kf * fstar)), abs=1e-9)
    c.reset(op.u)
    assert c.step(1e-5, [0.0, op.pressure, op.pressure, P.Ps]) == ci(0.0)   # s = 0: at rest
    assert c.last["holding"] == 1.0 and c.last["f_star"] == 0.0


def test_adrc_by_hand():
    """At rest, balanced, r = 40 um: F* = m0 omega_c^2 e + F_s; Kf = omega_f / b_u."""
    c = wb.ADRC(params=P)
    op = wb.operating_point(P)
    c.reset(op.u)
    u = c.step(4e-5, [0.0, op.pressure, op.pressure, P.Ps])
    fstar = P.mass * c.omega_c ** 2 * 4e-5 + P.Fsfmax
    assert c.last["f_star"] == pytest.approx(fstar, rel=1e-12)
    b_u = float(wb.design.design_model(P)[1][2])
    assert c.kf == pytest.approx(c.omega_f / b_u, rel=1e-12)
    ci = wb.CentreInverse.from_params(P)
    assert u == pytest.approx(ci(_opening(c.kf * fstar)), abs=1e-9)


def test_adaptive_sliding_mode_by_hand():
    """At rest, r = 1 mm: sigma = lam e, F* = F_s + K sat(sigma / phi)."""
    c = wb.SlidingMode.adaptive(P)
    op = wb.operating_point(P)
    c.reset(op.u)
    c.step(1e-3, [0.0, op.pressure, op.pressure, P.Ps])
    sigma = c.lam * 1e-3
    assert c.last["sigma"] == pytest.approx(sigma, rel=1e-12)
    assert c.last["f_star"] == pytest.approx(P.Fsfmax + c.k * min(1.0, sigma / c.phi),
                                             rel=1e-12)


def test_the_adaptive_designs_do_not_change_the_others():
    """The front end's new pieces are off by default: the cascade's tuned preset records the
    same internals as before (no learned levels) and keeps its own hold and friction."""
    c = wb.ForceCascade.tuned()
    assert c.internals == ("e", "v_hat", "f_star", "fp", "f_ff", "holding", "s")
    assert isinstance(c.front.friction, wb.FrictionFeedForward)
    assert wb.ForceCascade.adaptive(P).internals[-4:] == A.ADAPT_INTERNALS


@pytest.mark.slow
def test_adaptive_designs_hold_the_band_when_friction_is_0p7_to_1p5x():
    """What the nominal designs cannot (the issue: 0.5 mm stalls at 1.3x): every edge of the
    pulse within 0.05 mm from 1 s on, friction 0.7x, 1.3x and 1.5x nominal."""
    for k in (0.7, 1.3, 1.5):
        for make in (lambda: wb.ForceCascade.adaptive(P), lambda: wb.SlidingMode.adaptive(P)):
            res = wb.simulate(wb.Plant(_friction(P, k)), make(), wb.reference.pulse(), 40.0)
            worst = max(r["max_abs_error_after"] for r in metrics.edge_metrics(res))
            assert worst < BAND, (k, worst)


def test_adrc_linear_part_and_margins():
    c = wb.ADRC(params=P)
    Ac, Bc, Cc, Dc = c.linear_part()
    assert Ac.shape == (4, 4) and Bc.shape == (4, 2)
    la = c.loop_analysis()
    assert la.stable
    assert all(math.isfinite(g) or g == math.inf for g in la.gm_db)


def test_stribeck_slope_is_the_steepest_fall_of_the_curve():
    v = np.linspace(1e-5, 0.3, 200001)
    g = (P.Fs - P.Fc) * np.exp(-(v / P.vs) ** 2)
    # the analytic maximum of -dg/dv, against a fine finite difference (grid 1.5 um/s)
    assert A.stribeck_slope(P) == pytest.approx(np.max(-np.gradient(g, v)), rel=1e-6)
