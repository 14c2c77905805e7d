"""The friction laws beyond Eq. 22 (model option ``friction``): their hybrid guards against
the symbolic laws (as tests/model/test_friction.py does for Eq. 22), breakaway, re-stick,
LuGre's pre-sliding, bristle mode and energy balance, the steady-state curve against Table 1,
and the RK4 step the bristles need."""
import math

import numpy as np
import pytest
import sympy as sp

import workbench as wb
import workbench.identification as ident
from workbench.model import BAND, ENDSTOP, SLIP, STICK
from workbench.model.friction.common import V_ZERO
from workbench.model.friction.lugre import lugre_nsub
from workbench.symbolic.friction_laws import (derive_lugre, stribeck_law, zeroband_stop_law)

P = wb.ServoParams.consistent()


@pytest.fixture(scope="module")
def plants():
    return {law: wb.Plant(P, model={"friction": law})
            for law in ("zeroband_stop", "stribeck", "lugre")}


def _branch_and_force(law_expr, symbols):
    conds = [sp.lambdify(symbols, c) for _, c in law_expr.args]
    force = sp.lambdify(symbols, law_expr, modules="math")

    def branch(*a):
        return next(i for i, c in enumerate(conds) if c(*a))
    return branch, force


def _random_states(rng, n, v_scale, f_scale):
    """States inside the stroke with speeds around 0 and v_scale (a fifth exactly at rest,
    none in the tolerance 0 < |v| <= V_ZERO) and pressure forces around f_scale."""
    for _ in range(n):
        y = rng.uniform(-0.09, 0.09)
        v = rng.choice([-1, 1]) * v_scale * rng.uniform(1e-6, 2.0)
        if rng.random() < 0.2:
            v = 0.0
        fp = rng.uniform(-2.0, 2.0) * f_scale
        pb = 3.0e5
        yield np.array([y, v, pb + fp / P.A, pb])


def _check_guard(plant, law, modes, seed, v_scale, f_scale):
    """At 2000 seeded random states the compiled guard assigns the mode of the Piecewise
    `law`'s branch (`modes`: branch index -> mode code) and the generated dynamics' friction
    in that mode is the law's force (Ff = Fp - m dv/dt: the rounding of m dv/dt on ~50 N,
    1e-9 N); every branch is seen."""
    v, Fp = sp.symbols("v F_p", real=True)
    branch, force = _branch_and_force(law(v, Fp), (v, Fp))
    seen = set()
    for x in _random_states(np.random.default_rng(seed), 2000, v_scale, f_scale):
        fp = P.A * (x[2] - x[3])
        b = branch(x[1], fp)
        mode, _, xr = plant.kernels.classify(plant.model.as_state(x), plant.p)
        assert mode == modes[b], (x, mode, b)
        seen.add(b)
        ff = fp - P.mass * plant.rhs(x, 6.0)[1]
        assert ff == pytest.approx(force(xr[1], fp), abs=1e-9)
    assert seen == set(modes)


def test_zeroband_stop_guard_is_the_piecewise(plants):
    """Speeds around the band edge, forces around Fsfmax: slip |v| > Dv; band while
    0 < |v| <= Dv, sliding at F_stop; stick at v = 0 below Fsfmax; breakaway at v = 0 from
    Fsfmax (zeroband_stop_law)."""
    _check_guard(plants["zeroband_stop"],
                 lambda v, Fp: zeroband_stop_law(v, Fp, P.Fdf, P.beta, P.Fsfmax, P.Dv,
                                                 P.F_stop),
                 {0: SLIP, 1: BAND, 2: STICK, 3: BAND}, 31, P.Dv, P.Fsfmax)


def test_stribeck_guard_is_the_piecewise(plants):
    """Speeds around vs, forces around Fs: sliding for v != 0 with the Stribeck curve, stick at
    v = 0 below Fs, breakaway at Fs with the force Fs sgn(Fp) (stribeck_law)."""
    _check_guard(plants["stribeck"],
                 lambda v, Fp: stribeck_law(v, Fp, P.Fc, P.Fs, P.vs, P.sigma2),
                 {0: SLIP, 1: STICK, 2: SLIP}, 32, P.vs, P.Fs)


def test_lugre_dynamics_are_the_textbook_law(plants):
    """The generated LuGre rates at random states are Canudas de Wit et al.'s (1995) law,
    evaluated here by hand: dz/dt = v - sigma0 |v| z / g(v), F = sigma0 z + sigma1 dz/dt +
    sigma2 v (rounding on ~1e2 N: 1e-9 N); the only modes are the law and the end stop."""
    plant = plants["lugre"]
    assert plant.state_names[4] == "zb" and plant.model.FRICTION_STATE == 4
    assert plant.model.FRICTION_MODES == ("slip", "endstop")
    rng = np.random.default_rng(33)
    for _ in range(300):
        v = rng.normal(0.0, 0.2)
        z = rng.uniform(-2.0, 2.0) * P.Fs / P.sigma0
        x = np.array([rng.uniform(-0.09, 0.09), v, 3.3e5, 3.0e5, z])
        g = P.Fc + (P.Fs - P.Fc) * math.exp(-(v / P.vs) ** 2)
        zdot = v - P.sigma0 * abs(v) * z / g
        F = P.sigma0 * z + P.sigma1 * zdot + P.sigma2 * v
        d = plant.rhs(x, 6.0)
        assert plant.mode(x) == "slip"
        assert d[4] == pytest.approx(zdot, rel=1e-12, abs=1e-15)
        assert P.A * (x[2] - x[3]) - P.mass * d[1] == pytest.approx(F, abs=1e-9)


def test_guards_keep_the_end_stops(plants):
    """Every law holds a slider at a stop (v := 0, y := the stop) until the inward force
    beats its static level (Fsfmax, Fs, or for LuGre the bristle force sigma0 zb)."""
    ym = P.y_max
    for law, plant in plants.items():
        x = np.array([ym + 1e-6, 0.01, 3.0e5 + 20.0 / P.A, 3.0e5] + [0.0] * (plant.nx - 4))
        mode, s, xr = plant.kernels.classify(plant.model.as_state(x), plant.p)
        assert mode == ENDSTOP and s == 1.0 and xr[0] == ym and xr[1] == 0.0, law
        pull = np.array([ym, 0.0, 3.0e5 - 40.0 / P.A, 3.0e5] + [0.0] * (plant.nx - 4))
        mode, s, _ = plant.kernels.classify(plant.model.as_state(pull), plant.p)
        assert mode != ENDSTOP and s == -1.0, law        # 40 N inward > 31.9 N


@pytest.mark.parametrize("law, level", [("stribeck", "Fs"), ("zeroband_stop", "Fsfmax")])
def test_breakaway_at_the_static_level(plants, law, level):
    """Chamber A charged slowly from rest (the creeping test's first breakaway, no leak
    through B): the slider stays put until A (Pa - Pb) reaches the law's static friction and
    moves in the first sample after (the located switch is within 0.1 % of the force's rise
    per sample, ~0.05 N at this charge rate)."""
    test = ident.creeping_test(du=0.1, t_end=1.5, model={"friction": law})
    k = int(np.flatnonzero(test.v != 0.0)[0])
    F = test.params.A * (test.pa - test.pb)
    Fs = getattr(P, level)
    assert F[k - 1] < Fs <= F[k] + 0.05
    assert np.all(test.y[:k] == test.y[0])


def test_zeroband_stop_re_sticks_only_at_zero_velocity(plants):
    """Inside the band the hysteresis law keeps sliding while |Fp| is between F_stop and
    Fsfmax (Eq. 22 would stick at once), and sticks when v reaches 0."""
    plant = plants["zeroband_stop"]
    fp = 0.5 * (P.F_stop + P.Fsfmax)                    # 27 N: between the two levels
    x = np.array([0.0, 0.02, 3.0e5 + fp / P.A, 3.0e5])
    assert plant.mode(x) == "band"
    assert wb.Plant(P).mode(x) == "stick"              # Eq. 22: instant re-stick
    assert plant.rhs(x, 5.0)[1] == pytest.approx((fp - P.F_stop) / P.mass, rel=1e-12)
    back = x.copy()
    back[1] = -0.02                                     # moving against the force: brakes
    assert plant.rhs(back, 5.0)[1] == pytest.approx((fp + P.F_stop) / P.mass, rel=1e-12)
    # below F_stop the slider decelerates and sticks at v = 0 exactly
    low = np.array([0.0, 0.02, 3.0e5 + 15.0 / P.A, 3.0e5])
    k = plant.kernels
    xs = plant.model.as_state(low)
    for _ in range(20):
        xs, _ = k.advance(xs, 5.0, plant.p, 1e-3, 3)
    assert xs[1] == 0.0 and plant.mode(np.array(xs)) == "stick"
    assert xs[0] > 0.0                                  # it slid before it stuck


def test_v_zero_is_far_below_the_located_crossings():
    """The tolerance reading "v = 0" is 1e-9 m/s, and the crossings the integrator locates
    land within about 1e-11 m/s (measured on a stribeck re-stick)."""
    plant = wb.Plant(P, model={"friction": "stribeck"})
    x = plant.model.as_state(np.array([0.0, 0.01, 3.0e5 + 10.0 / P.A, 3.0e5]))
    k = plant.kernels
    for _ in range(10):
        x, nev = k.advance(x, 5.0, plant.p, 1e-3, 3)
    assert x[1] == 0.0
    assert V_ZERO == 1e-9


def test_lugre_presliding_is_the_textbook_spring():
    """A slow monotone displacement x from rest (v = 1e-5 m/s << vs): the LuGre force follows
    Fs (1 - exp(-x / x_ps)), x_ps = Fs / sigma0 = 0.1 mm (the pre-sliding curve of Olsson et
    al. 1998), with the generated dz/dt integrated by RK4 over the displacement (steps of
    1 um, 1 % of x_ps: RK4's error ~1e-9 N); what remains is g(v) - Fs at v = 1e-5 m/s
    (4e-7 N)."""
    d = derive_lugre()
    F_pre = sp.lambdify(d.symbols.x, d.F_presliding.subs(
        {d.symbols.Fs: P.Fs, d.symbols.sigma0: P.sigma0}))
    plant = wb.Plant(P, model={"friction": "lugre"})
    assert P.Fs / P.sigma0 == pytest.approx(1e-4, rel=1e-5)
    v, h = 1e-5, 1e-6
    dt = h / v

    def zrate(zz):
        return plant.rhs(np.array([0.0, v, 3e5, 3e5, zz]), 5.0)[4]
    z, err = 0.0, 0.0
    for i in range(400):                                # to 0.4 mm: 4 x_ps, 98 % of Fs
        k1 = zrate(z)
        k2 = zrate(z + 0.5 * dt * k1)
        k3 = zrate(z + 0.5 * dt * k2)
        k4 = zrate(z + dt * k3)
        z += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        err = max(err, abs(P.sigma0 * z - F_pre((i + 1) * h)))
    assert err < 1e-6
    assert P.sigma0 * z == pytest.approx(P.Fs * (1 - math.exp(-4)), rel=1e-6)


def test_lugre_dissipates_in_its_passive_range():
    """The energy balance: v F - d/dt(sigma0 z^2 / 2) >= 0 at 20000 seeded random states with
    |v| up to the passive speed 4 Fc (sigma1 + sigma2) / sigma1^2 (0.887 m/s with the
    defaults) and |z| <= 2 Fs/sigma0; beyond it (at 3 m/s) some states gain energy, as the
    derivation's condition predicts. Evaluated with the generated rates; the bound -1e-9 W
    is the rounding of products of ~1e2 W."""
    d = derive_lugre()
    plant = wb.Plant(P, model={"friction": "lugre"})
    vp = 4 * P.Fc * (P.sigma1 + P.sigma2) / P.sigma1 ** 2
    assert vp == pytest.approx(0.887, abs=5e-4)
    assert float(d.passive_speed.subs({d.symbols.Fc: P.Fc, d.symbols.sigma1: P.sigma1,
                                       d.symbols.sigma2: P.sigma2})) == pytest.approx(vp)
    rng = np.random.default_rng(34)

    def dissipation(v, z):
        dx = plant.rhs(np.array([0.0, v, 3e5, 3e5, z]), 5.0)
        F = -P.mass * dx[1]                     # Fp = 0 here: m dv/dt = -F
        return v * F - P.sigma0 * z * dx[4]

    zmax = 2 * P.Fs / P.sigma0
    D = [dissipation(rng.uniform(-vp, vp), rng.uniform(-zmax, zmax)) for _ in range(20000)]
    assert min(D) >= -1e-9
    assert min(dissipation(3.0, z) for z in np.linspace(-zmax, zmax, 201)) < 0.0


def test_lugre_linearization_has_the_bristle_mode():
    """At rest the slider on its bristles adds a pair near sqrt(sigma0 / m) = 799 rad/s with
    damping (sigma1 + sigma2) / (2 sqrt(sigma0 m)) = 0.2 (coupled to the pneumatic spring,
    ~110 rad/s, so within 5 %), and a pole at 0 stays (y - zb is free: dy/dt = dzb/dt = v
    at rest)."""
    lin = wb.linearize(P, 0.0, model={"friction": "lugre"})
    assert lin.state_labels == ["y", "v", "Pa", "Pb", "zb"]
    poles = np.linalg.eigvals(np.asarray(lin.A))
    w_b = math.sqrt(P.sigma0 / P.mass)
    fast = poles[np.abs(poles) > 0.5 * w_b]
    assert fast.size == 2
    wn = math.sqrt(abs(fast[0] * fast[1]))
    zeta = -fast.real.sum() / (2 * wn)
    assert wn == pytest.approx(w_b, rel=0.05)
    assert zeta == pytest.approx(0.2, rel=0.05)
    assert np.min(np.abs(poles)) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("law", ["stribeck", "lugre"])
def test_steady_state_curve_matches_table1(law):
    """The constant-pressure test (Fig. 11) at Table 1's pressures above the static friction
    (0.0698-0.0957 MPa; 0.0536 and 0.0602 MPa do not break the slider away from rest): the
    speed reached before the far end solves the law's steady-state curve A dp = g(v) +
    sigma2 v within 0.1 % (the last acceleration and the few Pa the reservoir loses), and that
    curve is Table 1's fitted line within 0.01 N, so the speeds are the line's (0.355-0.638
    m/s; Table 1 scatters about the line by 1.01 N RMS, 22 mm/s). nsub = 5: the LuGre
    bristles at 0.64 m/s with simulate's 10 % margin (lugre_nsub(P, 0.64 / 0.9))."""
    fit = ident.dynamic_friction_fit()
    line = ident.table1_fit()
    for dp in ident.TABLE1_PRESSURE[2:]:
        run = ident.constant_pressure_test(P, dp=float(dp), t_end=1.5, nsub=5,
                                           model={"friction": law})
        k = int(np.argmax(run.y >= 0.09))
        assert k > 0
        v = run.v[k]
        assert fit.curve(v) == pytest.approx(P.A * dp, rel=1e-3)
        assert line.predict(v) == pytest.approx(P.A * dp, rel=1e-3)


def test_lugre_rk4_step_limit():
    """sigma0 |v| / g h and sqrt(sigma0 / m) h at the default 1/3 ms substep: 0.72 at the
    pulse run's peak speed (0.125 m/s), 3.54 at Table 1's 0.61 m/s (beyond RK4's real-axis
    limit 2.785, reached at 0.48 m/s); the bristle pair 0.27. A constant-pressure run at Table
    1's top pressure (the law's speed 0.638 m/s) then settles at a wrong speed with nsub = 3
    (0.52 m/s; where exactly moves with every parameter), no blow-up, and simulate warns
    (SubstepWarning, asking for 5 = lugre_nsub at the peak with its 10 % margin); with 5 it
    runs at 0.638 m/s without a warning."""
    from workbench.model.friction.lugre import SubstepWarning
    h = 1e-3 / 3
    g = P.Fc + (P.Fs - P.Fc) * math.exp(-(0.125 / P.vs) ** 2)
    assert P.sigma0 * 0.125 / g * h == pytest.approx(0.72, abs=0.01)
    assert P.sigma0 * 0.61 / P.Fc * h == pytest.approx(3.54, abs=0.01)
    assert 2.785293563405282 * P.Fc / (P.sigma0 * h) == pytest.approx(0.48, abs=0.005)
    assert math.sqrt(P.sigma0 / P.mass) * h == pytest.approx(0.27, abs=0.01)
    assert lugre_nsub(P, 0.125) == 1 and lugre_nsub(P, 0.47) == 3 and lugre_nsub(P, 0.61) == 4
    dp = float(ident.TABLE1_PRESSURE[-1])
    with pytest.warns(SubstepWarning, match=r"use nsub >= \d"):
        bad = ident.constant_pressure_test(P, dp=dp, t_end=1.0, nsub=3,
                                           model={"friction": "lugre"})
    good = ident.constant_pressure_test(P, dp=dp, t_end=1.0, nsub=5, model={"friction": "lugre"})
    speed = {n: float(r.v[int(np.argmax(r.y >= 0.09))]) for n, r in ((3, bad), (5, good))}
    assert speed[3] < 0.85 * speed[5]
    assert speed[5] == pytest.approx(0.638, abs=0.002)
