"""The model option ``heat`` (workbench.symbolic.heat), numerically: "adiabatic" is the base
model, "polytropic" with n = kappa reproduces it bit for bit and with n = 1 keeps the
isothermal state equation, "wall" has the chamber temperatures at rest at T, keeps the mass
and the first law along a run, tends to Eq. 35's rates at h = 0 (and differs from it through
the temperature) and to the isothermal chamber as h grows; its linearization adds the two
thermal poles the time constant M c / (h A_w) predicts."""
import math

import numpy as np
import pytest
import sympy as sp

import workbench as wb
from workbench import _generated
from workbench.model import variants
from workbench.options import ModelOptions
from workbench.params import ParameterError
from workbench.symbolic.heat import wall_area

from ._runs import integrate, path_flows, piston_work, run

WALL = ModelOptions(heat="wall")
POLY = ModelOptions(heat="polytropic")
P = wb.ServoParams.consistent()
_V, _A = sp.symbols("V A", positive=True)
AREA = sp.lambdify((_V, _A), wall_area(_V, _A))        # A_w [m^2] of a volume [m^3]


@pytest.fixture(scope="module")
def wall_plant():
    return wb.Plant(model=WALL)


def test_adiabatic_is_the_base_model():
    for off in ({"heat": "adiabatic"}, ModelOptions(heat="adiabatic", lines=False)):
        assert variants.module(off) is _generated and ModelOptions.coerce(off).is_base


def test_polytropic_with_kappa_is_the_base_model_bit_for_bit():
    """n_poly = kappa: the generated polytropic model is Eq. 35 with the symbol n in place of
    kappa, the same expressions in the same order, so the 40 s pulse run is the base model's
    to the last bit (not only to rounding)."""
    args = (wb.IncrementalPID.table4(), wb.reference.pulse(), 40.0)
    base = wb.simulate(wb.Plant(P), *args)
    poly = wb.simulate(wb.Plant(P.replace(n_poly=P.kappa), model=POLY), *args)
    np.testing.assert_array_equal(poly.x, base.x)
    np.testing.assert_array_equal(poly.u, base.u)


def _mass_gap(plant, res, T_a, T_b):
    """|P V / (R T_c) - M(0) - integral of the net inflow| per chamber, relative to M(0)."""
    p = plant.params
    flows = integrate(res, lambda x, u: np.array(plant.flows(x, u)))
    out = []
    for k, (Pc, Tc) in enumerate(((res.pa, T_a), (res.pb, T_b))):
        V0, V1 = (plant.model.volumes(res.y[i], plant.p)[k] for i in (0, -1))
        M0, M1 = Pc[0] * V0 / (p.R * Tc[0]), Pc[-1] * V1 / (p.R * Tc[-1])
        out.append(abs(M1 - M0 - flows[k]) / M0)
    return out


def test_polytropic_n1_keeps_the_isothermal_state_equation():
    """n = 1: the chamber mass P V / (R T) changes by exactly the net inflow along the run
    (to the trapezoid's 1e-9, bound 1e-7). The base model (Eq. 35) misses it by 1.2 % (A) and
    2.3 % (B) of the chamber mass on the same run: Eq. 35 with the gas held at T gains kappa
    kg per kg let in and loses mass when compressed (tests/symbolic/test_heat.py)."""
    iso = wb.Plant(P.replace(n_poly=1.0), model=POLY)
    res = run(iso)
    T = np.full(res.t.size, P.T)
    assert max(_mass_gap(iso, res, T, T)) < 1e-7
    base = wb.Plant(P)
    gap_a, gap_b = _mass_gap(base, run(base), T, T)
    assert 0.010 < gap_a < 0.014 and 0.020 < gap_b < 0.026


@pytest.mark.parametrize("n", [1.0, 1.2])
def test_polytropic_frequency_scales_with_root_n(n):
    """The pneumatic pair's |lambda| is sqrt(n A^2 (Pa/Va + Pb/Vb) / m), the closed form of
    linear.natural_frequency_estimate with n for kappa, within 0.1 % (the valve's flow slopes
    and the friction shift it; the base model's pair is within 0.01 % of its closed form)."""
    p = P.replace(n_poly=n)
    ev = np.linalg.eigvals(np.asarray(wb.linearize(p, 0.0, model=POLY).A))
    w = np.abs(ev[np.argmax(np.abs(ev.imag))])
    op = wb.operating_point(p)
    va, vb = _generated.volumes(0.0, p.vector())
    want = math.sqrt(n * p.A ** 2 * (op.x[2] / va + op.x[3] / vb) / p.mass)
    assert abs(w - want) < 1e-3 * want


def test_wall_rest_state_is_at_the_wall_temperature(wall_plant):
    op = wall_plant.operating_point(0.03)
    base = wb.operating_point(y0=0.03)
    np.testing.assert_array_equal(op.x[:4], base.x)
    assert op.x[4] == P.T and op.x[5] == P.T and op.options == WALL
    res = wb.simulate(wall_plant, wb.OpenLoop(op.u), 0.0, 0.5, x0=op.x)
    assert np.all(res.y == op.x[0])
    # the balance's residue (1e-10 Pa/s) moves nothing visible: < 1 mPa, < 1 nK
    np.testing.assert_allclose(res.pa, op.x[2], rtol=0, atol=1e-3)
    np.testing.assert_allclose(res.state("Ta"), P.T, rtol=0, atol=1e-9)


def _states(rng, n=12):
    """Physical states in slip: position, speed above the band, pressures in (1.05, 6) bar."""
    for _ in range(n):
        y = rng.uniform(-0.095, 0.095)
        v = rng.choice([-1, 1]) * rng.uniform(0.13, 1.0)
        pa, pb = rng.uniform(1.05e5, 6.0e5, 2)
        yield [y, v, pa, pb], rng.uniform(0.0, 10.0)


def test_h0_has_eq35s_pressure_rates_at_the_supply_temperature():
    """h = 0 and both chambers at T: the pressure rates are the base model's (Eq. 35) at any
    state and command, to rounding (1e-12 relative): inflow at T, outflow at T_c = T, the
    orifices at T. What differs is the temperature's own rate, which Eq. 35 omits."""
    wall = wb.Plant(P.replace(h_wall=0.0), model=WALL)
    base = wb.Plant(P)
    rng = np.random.default_rng(5)
    for x, u in _states(rng):
        d_w = wall.rhs(x + [P.T, P.T], u)
        d_b = base.rhs(x, u)
        np.testing.assert_allclose(d_w[:4], d_b, rtol=1e-12, atol=1e-9)
        assert np.all(d_w[4:] != 0.0)


def test_h0_differs_from_eq35_through_the_temperature():
    """On the open-loop run the adiabatic chamber's gas (h = 0) cools by up to 6.8 K when it
    vents and warms by up to 5 K when charged, which Eq. 35 (the gas held at T) does not
    follow. The pressures differ much less, by up to 0.33 kPa (0.07 %): the pressure rate
    sees T_c only through the gas let out, kappa R mdot_out T_c / V with mdot_out ~ 1 /
    sqrt(T_c) through an orifice, i.e. as sqrt(T_c); the positions differ by 37 um. Its mass
    P V / (R T_c) is the integral of the inflow (gap < 1e-7, the trapezoid's error), which
    Eq. 35's misses by 1-2 % (test_polytropic_n1_keeps_the_isothermal_state_equation)."""
    p0 = P.replace(h_wall=0.0)
    wall = wb.Plant(p0, model=WALL)
    res = run(wall)
    base = run(wb.Plant(P))
    dT = np.abs(res.x[:, 4:6] - P.T).max()
    assert 6.0 < dT < 7.5
    assert 2e-5 < np.abs(res.y - base.y).max() < 6e-5
    assert 100.0 < max(np.abs(res.pa - base.pa).max(), np.abs(res.pb - base.pb).max()) < 500.0
    assert max(_mass_gap(wall, res, res.state("Ta"), res.state("Tb"))) < 1e-7


def test_first_law_holds_along_a_run(wall_plant):
    """U = cv P V / R per chamber: its change over the run equals the enthalpy let in minus
    the enthalpy let out (cp T per kg in at T, out at T_c), minus the work P dV on the piston,
    plus the heat from the walls, within 1e-6 of the energy throughput (measured 2e-8: the
    trapezoid's error). The heat is a real part of it: 1.7 % (A) and 3 % (B) of the enthalpy
    let in (bound 0.5-5 %)."""
    p = wall_plant.params
    res = run(wall_plant)
    cv = p.R / (p.kappa - 1)
    cp = p.kappa * cv

    def rates(x, u):
        sa, ae, sb, be = path_flows(wall_plant, x, u)
        va, vb = wall_plant.model.volumes(x[0], wall_plant.p)
        out = []
        for streams, Tc, V in (((sa, -ae), x[4], va), ((sb, -be), x[5], vb)):
            H = sum(F * (p.T if F >= 0 else Tc) for F in streams)
            out += [cp * H, p.h_wall * AREA(V, p.A) * (p.T - Tc)]
        return np.array(out)
    H_a, Q_a, H_b, Q_b = integrate(res, rates)
    W_a, W_b = piston_work(res, p.A)
    for k, (Pc, H, W, Q) in enumerate(((res.pa, H_a, W_a, Q_a), (res.pb, H_b, W_b, Q_b))):
        V0, V1 = (wall_plant.model.volumes(res.y[i], wall_plant.p)[k] for i in (0, -1))
        dU = cv * (Pc[-1] * V1 - Pc[0] * V0) / p.R
        scale = abs(H) + abs(W) + abs(Q)
        assert abs(dU - (H - W + Q)) < 1e-6 * scale
        assert 0.005 * abs(H) < abs(Q) < 0.05 * abs(H)


def test_mass_balance_holds_along_a_run(wall_plant):
    """P V / (R T_c) changes by the integral of the net inflow, within 1e-7 of the mass
    (measured 8e-10)."""
    res = run(wall_plant)
    assert max(_mass_gap(wall_plant, res, res.state("Ta"), res.state("Tb"))) < 1e-7


def test_large_h_tends_to_the_isothermal_chamber():
    """h -> infinity holds T_c at the wall temperature: the isothermal chamber, the
    polytropic model with n = 1. On the open-loop run the largest pressure difference to it
    falls as 1/h (3.5 kPa, 319 Pa, 35 Pa at h = 1e3, 1e4, 1e5 W/(m^2 K); each decade 9-11x)
    and the temperature stays within 0.02 K of T at 1e5. The largest h is stiff: its thermal
    rate h A_w (kappa - 1) T / (P V) reaches 0.34 h [1/s] (dead volume, 1 atm), so RK4 at the
    default 3 substeps (h_step = 1/3 ms, stable for rate x h_step < 2.78) is stable only up to
    h = 24000; the run uses 24 substeps (stable to h = 2e5). The default h = 20 needs none."""
    iso = run(wb.Plant(P.replace(n_poly=1.0), model=POLY), Ts=1e-3, nsub=24)
    diffs = []
    for h in (1e3, 1e4, 1e5):
        res = run(wb.Plant(P.replace(h_wall=h), model=WALL), Ts=1e-3, nsub=24)
        diffs.append(max(np.abs(res.pa - iso.pa).max(), np.abs(res.pb - iso.pb).max()))
        dT = np.abs(res.x[:, 4:6] - P.T).max()
    assert 8.0 < diffs[0] / diffs[1] < 12.0 and 8.0 < diffs[1] / diffs[2] < 12.0
    assert diffs[2] < 50.0 and dT < 0.02
    # the stability numbers quoted: worst thermal rate per W/(m^2 K), and the default's
    rate_per_h = AREA(P.Va0, P.A) * (P.kappa - 1) * P.T / (P.Pe * P.Va0)
    assert 0.33 < rate_per_h < 0.35
    assert 23000 < 2.78 / (rate_per_h * 1e-3 / 3) < 25000
    assert rate_per_h * P.h_wall * 1e-3 / 3 < 3e-3


def test_linearization_adds_the_thermal_poles():
    """Two real poles near 1 / tau: the chambers' temperatures relax together at constant
    volume (h A_w / (M cv) = 0.818 1/s at mid-stroke) and against each other at about
    constant pressure, the piston following (h A_w / (M cp) = 0.584 1/s); the valve's flow
    slopes move them by up to 2.1 % (bound 3 %). The pneumatic pair stays the base model's
    within 0.5 %."""
    lin = wb.linearize(P, 0.0, model=WALL)
    assert lin.state_labels == ["y", "v", "Pa", "Pb", "Ta", "Tb"]
    np.testing.assert_array_equal(np.asarray(lin.A)[:, 0], 0.0)    # exact zero column
    ev = np.linalg.eigvals(np.asarray(lin.A))
    base = np.linalg.eigvals(np.asarray(wb.linearize(P, 0.0).A))
    op = wb.operating_point(P)
    va = _generated.volumes(0.0, P.vector())[0]
    M = op.pressure * va / (P.R * P.T)
    cv = P.R / (P.kappa - 1)
    rate_v = P.h_wall * AREA(va, P.A) / (M * cv)
    real = np.sort(-ev[(ev.imag == 0) & (np.abs(ev) > 0.3)].real)
    np.testing.assert_allclose(real, [rate_v / P.kappa, rate_v], rtol=0.03)
    pair = ev[np.argmax(ev.imag)]
    assert abs(pair - base[np.argmax(base.imag)]) < 5e-3 * abs(pair)


def test_y_column_vanishes_at_rest_before_it_is_zeroed(wall_plant):
    """What linearize sets to 0 in the temperatures' rows is the flow balance's residue: at
    the rest point d(dT/dt)/dy times the half stroke is below 1e-9 K/s."""
    op = wall_plant.operating_point(0.02)
    J = np.array(wall_plant.model.jac_forward(wall_plant.model.as_state(op.x), op.u, 0.0,
                                              wall_plant.p))
    assert np.all(np.abs(J[4:6, 0]) * P.stroke / 2 < 1e-9)


def test_csv_and_nlsys_carry_the_temperatures(tmp_path, wall_plant):
    res = wb.simulate(wall_plant, wb.IncrementalPID.table4(), wb.reference.step(0.01), 0.05)
    path = tmp_path / "wall.csv"
    res.to_csv(path)
    back = wb.read_csv(path)
    assert back.state_names[4:] == ("Ta", "Tb") and back.state_units[4:] == ("K", "K")
    # the CSV keeps 10 significant digits
    np.testing.assert_allclose(back.state("Ta"), res.state("Ta"), rtol=1e-9)
    sys = wall_plant.to_nlsys(dt=1e-3)
    assert sys.nstates == 6 and sys.state_labels[4:] == ["Ta", "Tb"]
    cont = wall_plant.to_nlsys(friction="viscous")
    op = wall_plant.operating_point()
    assert np.all(np.abs(cont.updfcn(0.0, op.x, [op.u], {})[4:]) < 1e-9)


@pytest.mark.bad_input
@pytest.mark.parametrize("model, params, exc, match", [
    ({"heat": "isothermal"}, {}, ValueError,
     "heat must be one of 'adiabatic', 'polytropic', 'wall', got 'isothermal'"),
    ({"heat": "polytropic"}, {"n_poly": 1.5}, ParameterError,
     r"n_poly must be <= kappa = 1.4 for heat='polytropic'"),
    ({"heat": "wall"}, {"h_wall": -1.0}, ParameterError, r"h_wall must be >= 0 W/\(m\^2 K\)"),
    ({"heat": "polytropic"}, {"n_poly": 0.9}, ParameterError,
         r"^n_poly must be >= 1, got 0\.9$"),
])
def test_bad_heat_inputs(model, params, exc, match):
    with pytest.raises(exc, match=match):
        wb.Plant(P.replace(**params), model=model)


@pytest.mark.bad_input
@pytest.mark.parametrize("x, match", [
    ([0.0, 0.0, 5e5, 5e5, -1.0, 293.15], r"Ta must be > 0 K \(absolute\), got -1.0"),
    ([0.0, 0.0, 5e5, 5e5, 293.15, 0.0], r"Tb must be > 0 K \(absolute\), got 0.0"),
])
def test_bad_temperature_states(wall_plant, x, match):
    with pytest.raises(ValueError, match=match):
        wall_plant.rhs(x, 5.0)


def test_n_poly_above_kappa_is_fine_where_unused():
    """kappa below the default index (kappa sweeps go down to 1.1) stays valid for the
    models that do not read n_poly; the polytropic model refuses it, by name."""
    p = P.replace(kappa=1.1)
    wb.Plant(p)
    wb.Plant(p, model=WALL)
    with pytest.raises(ParameterError, match="n_poly"):
        wb.operating_point(p, model=POLY)
