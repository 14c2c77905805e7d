"""python-control's own functions on the workbench's linear systems: the traps documented in
:mod:`workbench.linear` (module docstring, "python-control traps"), what the library does
about each, and the workarounds. Tests named ``test_trap_*`` check that a documented
python-control behaviour is still there: if one fails after a python-control upgrade, the
trap may be gone and the documentation (workbench.linear, README, notebook 5) needs updating.
"""
from __future__ import annotations

import cmath
import math
import warnings

import control as ct
import mpmath as mp
import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose

import workbench as wb
from workbench import _generated as g
from workbench import linear

TS = 1e-3
TABLE4 = (8.0, 1e-5, 1e-4)
TABLE6 = (30.0, 1e-5, 1e-4)


@pytest.fixture(scope="module")
def lin_mid():
    """Consistent preset, forward side, mid-stroke."""
    return linear.linearize(wb.ServoParams.consistent(), 0.0)


def _db(gm):
    return 20.0 * math.log10(gm)


# --------------------------------------------------------------------------- 1. margins
@pytest.mark.parametrize("preset", ["consistent", "paper"])
@pytest.mark.parametrize("y0", [-0.09, 0.0, 0.05])
@pytest.mark.parametrize("gains", [TABLE4, TABLE6, (8.0, 2e-3, 1.2e-4)])
def test_control_margin_on_loop_frd_is_right(preset, y0, gains):
    """python-control's own margin on loop_frd gives the numbers of linear.margins, and both
    agree with an independent estimate: python-control's state-space frequency response on a
    10x denser grid, crossings interpolated by margins_from_response."""
    lin = linear.linearize(wb.ServoParams.preset(preset), y0)
    m = linear.margins(lin, gains, TS)
    gm, pm, w_pc, w_gc = ct.margin(linear.loop_frd(lin, gains, TS))
    # the same FRD through the same stability_margins: identical
    assert (gm, pm, w_pc, w_gc) == (m.gm, m.pm, m.w_pc, m.w_gc)
    omega = np.logspace(-4, math.log10(math.pi / TS), 40000, endpoint=False)
    L = linear.loop_transfer(lin, gains, TS)
    ref = linear.margins_from_response(ct.frequency_response(L, omega).complex.reshape(1, -1),
                                       omega)
    # 0.01 dB, 0.01 deg, 1e-4 relative: the interpolation error of the 4000-point default grid
    # (log step 1.7e-3) against the 40000-point one; measured at most 2e-5 dB, 1e-4 deg, 2e-5
    assert _db(gm) == pytest.approx(_db(ref["gm"][0]), abs=1e-2)
    assert pm == pytest.approx(ref["pm"][0], abs=1e-2)
    assert w_pc == pytest.approx(ref["w_pc"][0], rel=1e-4)
    assert w_gc == pytest.approx(ref["w_gc"][0], rel=1e-4)


def test_loop_frd_is_the_state_space_response(lin_mid):
    """loop_frd evaluates C (zI - A)^-1 B + D like python-control without slycot, bit for
    bit; with slycot installed python-control's own evaluation differs (tb05ad), ~4e-5."""
    omega = np.logspace(-3, 3, 50)
    frd = linear.loop_frd(lin_mid, TABLE4, TS, omega)
    assert frd.input_labels == ["e"] and frd.output_labels == ["y"] and frd.dt == TS
    L = linear.loop_transfer(lin_mid, TABLE4, TS)
    own = ct.frequency_response(L, omega).complex.ravel()
    ours = frd.complex.ravel()
    # 1e-4: bit for bit without slycot, ~4e-5 with it (see workbench.linear)
    assert_allclose(ours, own, rtol=0 if not ct.slycot_check() else 1e-4, atol=0)
    # and the product of the separately computed plant and controller responses; 1e-9: the
    # plant's response near z = 1 loses ~1e-10 relative to the near-singular solve
    G = ct.frequency_response(linear.discretize(lin_mid, TS), omega).complex.ravel()
    C = ct.frequency_response(linear.pid_ss(TABLE4, TS), omega).complex.ravel()
    assert_allclose(ours, G * C, rtol=1e-9 if not ct.slycot_check() else 1e-4)


def _loop_response_40_digits(L, w):
    """L(e^{j w Ts}) of the state space L at 40 significant digits (mpmath, no BLAS or LAPACK):
    C (zI - A)^-1 B + D with the matrices as stored, so an evaluation independent of the
    library's LU solves and of the kernel that runs them."""
    with mp.workdps(40):
        A, B, C = (mp.matrix(np.asarray(M, dtype=float).tolist()) for M in (L.A, L.B, L.C))
        z = mp.exp(1j * mp.mpf(float(w)) * mp.mpf(float(L.dt)))
        x = mp.lu_solve(z * mp.eye(A.rows) - A, B)
        return complex((C * x)[0, 0] + float(np.asarray(L.D)[0, 0]))


@pytest.mark.parametrize("preset", ["consistent", "paper"])
@pytest.mark.parametrize("gains", [TABLE4, TABLE6])
def test_library_margins_agree_with_a_40_digit_evaluation(preset, gains):
    """What a user relies on: wb.linear.margins (python-control's margin on loop_frd) reads
    the right margins. At its crossover frequencies the loop, evaluated at 40 digits from the
    state space, has |L(w_gc)| = 1 and angle -180 deg at w_pc, and the margins are those of
    that evaluation, on any BLAS kernel."""
    lin = linear.linearize(wb.ServoParams.preset(preset), 0.0)
    m = linear.margins(lin, gains, TS)
    L = linear.loop_transfer(lin, gains, TS)
    at_gc = _loop_response_40_digits(L, m.w_gc)
    at_pc = _loop_response_40_digits(L, m.w_pc)
    # python-control finds the crossings on the FRD's interpolating spline (smooth=True) by
    # brentq: measured |L(w_gc)| = 1 within 2e-11 and PM within 1.4e-11 deg; at the phase
    # crossover, on the lightly damped resonance of the paper preset, the phase is off
    # -180 deg by 2.8e-5 deg and GM by 6e-5 dB. Tolerances: 100 times those, still far below
    # the 0.1 dB / 0.1 deg the studies quote
    assert abs(at_gc) == pytest.approx(1.0, rel=1e-9)
    assert m.pm == pytest.approx(180.0 + math.degrees(cmath.phase(at_gc)), abs=1e-9)
    assert abs(math.degrees(cmath.phase(-at_pc))) < 3e-3
    assert m.gm_db == pytest.approx(-_db(abs(at_pc)), abs=6e-3)
    # and the largest closed-loop pole is inside the unit circle
    assert m.stable and m.max_pole < 1.0


def test_trap_control_margin_on_the_state_space_loop_is_labelled_unreliable(lin_mid):
    """The documented trap: ct.margin on the state-space loop converts it to a transfer
    function, and python-control labels its own answer: it warns of "numerical inaccuracy"
    and falls back to sampling the same rounded polynomials. What it then returns is noise
    that depends on the machine's BLAS kernel (README: no number is quoted for it), so the
    test asserts the label, never the numbers. The label is not an accident of rounding:
    python-control warns when |num(z) num(1/z)| < 1e-4 |den(z) den(1/z)| (coefficient
    norms), and this loop is ten orders of magnitude below that threshold."""
    from control.margins import _poly_z_invz

    L = linear.loop_transfer(lin_mid, TABLE4, TS)
    with pytest.warns(UserWarning, match="chance of numerical inaccuracy in 'poly' method"):
        ct.margin(L)
    num, den, num_inv, den_inv, p_q, _ = _poly_z_invz(ct.tf(L))
    ratio = (np.linalg.norm(np.polymul(num, num_inv)) /
             np.linalg.norm(np.polymul(den, den_inv)))
    # measured 1.6e-14 on every kernel (the gain is what makes the numerator small): 1e-10
    # keeps four decades from the measured value and six from python-control's 1e-4
    assert ratio < 1e-10


def _monic(roots):
    """Coefficients [1, c1, ..., cn] (mpmath) of prod (z - r) over `roots`."""
    c = [mp.mpf(1)]
    for r in (mp.mpc(complex(r)) for r in roots):
        c = [a - r * b for a, b in zip(c + [0], [0] + c)]
    return [mp.re(a) for a in c]


def _roots(coeffs):
    return np.array([complex(z) for z in mp.polyroots(coeffs, maxsteps=400, extraprec=400)])


def test_trap_the_transfer_function_form_loses_the_poles_at_one(lin_mid):
    """The cause: the three poles within 3.5e-5 of z = 1 cannot be held by polynomial
    coefficients in double precision. The eigenvalues of the state-space loop are right (two
    exactly at 1); but storing the denominator's coefficients in double precision is a
    relative change of up to 2^-53 each, and every such change tried (20 seeded sign
    patterns, roots found at 40 digits by mpmath, so no kernel enters) moves the poles near
    1 by more than 1e-5 and puts one outside the unit circle. Whichever way a machine rounds
    ct.tf(L), its poles near 1 are not the loop's."""
    L = linear.loop_transfer(lin_mid, TABLE4, TS)
    eig = np.linalg.eigvals(np.asarray(L.A))
    near = np.sort_complex(eig[np.abs(eig - 1) < 1e-4])
    assert near.size == 3
    # the double pole at 1: both integrators are exact, up to eigenvalue rounding (1e-7 is
    # sqrt(eps) of a double root); the pressure pole exp(p Ts) at 3.5e-5 from 1
    assert_allclose(np.sort(np.abs(near - 1))[:2], 0.0, atol=1e-7)
    assert_allclose(near.real.min(), math.exp(linear.structure(lin_mid).pressure_pole * TS),
                    rtol=1e-9)
    rng = np.random.default_rng(19)
    u = mp.mpf(2) ** -53                        # the unit roundoff of double precision
    with mp.workdps(40):
        den = _monic(eig)
        for _ in range(20):
            signs = rng.choice([-1, 1], size=len(den))
            rounded = [den[0]] + [c + int(s) * u * abs(c) for c, s in zip(den[1:], signs[1:])]
            z = _roots(rounded)
            z_near = z[np.abs(z - 1) < 1e-3]
            assert z_near.size == 3
            moved = max(np.min(np.abs(near - zz)) for zz in z_near)
            # measured 1.3e-5 to 6.0e-5 over these 20 patterns: the roots of a double root
            # and a third one 3.5e-5 away move by ~sqrt(eps)-like amounts
            assert moved > 1e-5
            assert np.abs(z_near).max() > 1.0


def test_trap_root_locus_map_cannot_decide_stability(lin_mid):
    """root_locus_map works on the polynomials too: at Kp = 8 its closed-loop poles are the
    roots of the characteristic polynomial, whose largest root is 1.26e-6 inside the unit
    circle (closed_loop_poles: the eigenvalues of the state-space closed loop). A change of
    every coefficient by at most 2^-53 relative, what storing it in double precision does,
    moves that root to 1 + 2.4e-5, outside: the polynomial form cannot tell this loop's
    stability, and what root_locus_map returns (inside or outside, depending on the BLAS
    kernel) is not to be relied on. The library's poles are the eigenvalues."""
    z = linear.closed_loop_poles(lin_mid, TABLE4, TS)
    T = linear.closed_loop(lin_mid, TABLE4, TS)
    assert_allclose(np.sort(np.abs(z)), np.sort(np.abs(np.linalg.eigvals(np.asarray(T.A)))),
                    rtol=1e-14)
    i = int(np.argmax(np.abs(z)))
    # 1 - |z| = 1.2594e-6 (figures/frequency: 0.99999874); 1e-9: far above the eigenvalue
    # rounding of a simple pole (~1e-15 between kernels), far below the distance
    assert 1.0 - np.abs(z[i]) == pytest.approx(1.2594e-6, abs=1e-9)
    u = mp.mpf(2) ** -53
    with mp.workdps(40):
        c = _monic(z)
        n = len(c) - 1
        zi = mp.mpc(complex(z[i]))
        dp = mp.fprod(zi - mp.mpc(complex(r)) for j, r in enumerate(z) if j != i)
        # the coefficient change of at most u relative that pushes the root outward: the sign
        # of d(root)/d(c_k) = -zi^(n-k) / p'(zi)
        worst = [c[0]] + [ck - u * abs(ck) * mp.sign(mp.re(zi ** (n - k) / dp))
                          for k, ck in enumerate(c) if k > 0]
        moved = _roots(worst)
    # measured 1.0000238: a margin of 1e-5 on each side of it
    assert np.abs(moved).max() > 1.0 + 1e-5


# --------------------------------------------------------------------------- 2. names
def test_loop_and_closed_loop_are_named(lin_mid):
    L = linear.loop_transfer(lin_mid, TABLE4, TS)
    assert L.name == "loop_servo_forward_y0=+0um"
    assert L.input_labels == ["e"] and L.output_labels == ["y"]
    assert L.state_labels == ["pid_sum_e", "pid_sum_e_prev", "y", "v", "Pa", "Pb"]
    # the output is the plant state named y
    assert L.C.tolist() == [[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]
    assert (L.side, L.op, L.pid) == (lin_mid.side, lin_mid.op, TABLE4)
    assert L.servo_params is lin_mid.servo_params and L.params == {}
    T = linear.closed_loop(lin_mid, TABLE4, TS)
    assert T.name == "closed_servo_forward_y0=+0um"
    assert T.input_labels == ["r"] and T.output_labels == ["y"]
    assert T.state_labels == L.state_labels
    C = linear.pid_ss(TABLE4, TS)
    assert (C.input_labels, C.output_labels, C.state_labels) == (
        ["e"], ["u"], list(linear.PID_STATE_NAMES))
    assert linear.loop_frd(lin_mid, TABLE4, TS).name == L.name


def test_named_signals_connect(lin_mid):
    """With the names, control.interconnect builds the closed loop from its parts, and it is
    closed_loop (same eigenvalues, same response)."""
    Gz = linear.discretize(lin_mid, TS)
    C = linear.pid_ss(TABLE4, TS)
    err = ct.summing_junction(inputs=["r", "-y"], output="e")
    T_ic = ct.interconnect([C, Gz, err], inputs="r", outputs="y")
    T = linear.closed_loop(lin_mid, TABLE4, TS)
    t = np.arange(2000) * TS
    y_ic = ct.forced_response(T_ic, timepts=t, inputs=np.full(t.size, 1e-3)).outputs
    y = ct.forced_response(T, timepts=t, inputs=np.full(t.size, 1e-3)).outputs
    # 1e-12 of the 1 mm step: the same system, states ordered differently
    assert_allclose(y_ic, y, rtol=0, atol=1e-15)


def test_pid_ss_is_eq38(lin_mid):
    """pid_ss reproduces the incremental PID sample by sample, and its states are the error
    sums it documents."""
    rng = np.random.default_rng(7)
    e = rng.normal(scale=1e-3, size=300)
    pid = wb.IncrementalPID(*TABLE4, u_min=-1e9, u_max=1e9)
    pid.reset(0.0)
    u_eq38 = np.array([pid.step(ek, 0.0) for ek in e])
    res = ct.forced_response(linear.pid_ss(TABLE4, TS), timepts=np.arange(e.size) * TS,
                             inputs=e, return_x=True)
    # 1e-12 of the signal scale: the same sums in a different order
    assert_allclose(res.outputs, u_eq38, rtol=0, atol=1e-12 * np.abs(u_eq38).max())
    s = np.concatenate([[0.0], np.cumsum(e)[:-1]])          # sum_e(k) = e(0) + ... + e(k-1)
    assert_allclose(res.states[0], s, rtol=0, atol=1e-15)
    assert_allclose(res.states[1], np.concatenate([[0.0], s[:-1]]), rtol=0, atol=1e-15)


# --------------------------------------------------------------------------- 3. dcgain
def test_position_column_vanishes_at_rest():
    """The symbolic model says why linearize zeroes d(dPa/dt)/dy and d(dPb/dt)/dy: the
    position enters each chamber equation only through its volume (f V does not depend on
    y), so d f / dy = -(dV/dy / V) f, which is 0 wherever f = 0, i.e. at rest. The first two
    rows do not depend on y at all."""
    d = wb.symbolic.derive()
    y = d.states[0]
    for side in wb.symbolic.SIDES:
        J, _ = d.jacobian(side)
        f = d.f_all[side]["slip"]
        assert J[0, 0] == 0 and J[1, 0] == 0
        for i, V in ((2, d.Va), (3, d.Vb)):
            assert y not in (f[i] * V).free_symbols
            assert sp.simplify(J[i, 0] + sp.diff(V, y) / V * f[i]) == 0
    assert [tuple(map(int, ix)) for ix in zip(*linear.plant._ZERO_AT_REST)] == [(2, 0), (3, 0)]


@pytest.mark.parametrize("preset", ["consistent", "paper"])
@pytest.mark.parametrize("side", ["forward", "reverse"])
def test_zeroed_entries_were_the_flow_balance_residue(preset, side):
    """What linearize sets to 0 is -(dV/dy / V) dP/dt at the numerical rest point, and dP/dt
    there is the residue of the operating point's root solve: as a pressure error,
    |dP/dt| / |d(dP/dt)/dP|, it is within the solver's tolerance (brentq, rtol 1e-14)."""
    p = wb.ServoParams.preset(preset)
    op = wb.operating_point(p, 0.03, side)
    y0, _, pa, pb = op.x
    pv = p.vector()
    jac = g.jac_forward if side == "forward" else g.jac_reverse
    f = g.f_forward_slip if side == "forward" else g.f_reverse_slip
    J = np.array(jac((y0, 0.0, pa, pb), op.u, 0.0, pv))
    d = np.array(f((y0, 0.0, pa, pb), op.u, 0.0, pv))
    va, vb = g.volumes(y0, pv)
    slope = p.A / np.array([va, vb])                    # dV/dy / V [1/m]
    self_slope = np.abs(np.diag(J)[2:4])                # |d(dP/dt)/dP| [1/s]
    # 3e-14: brentq's rtol, twice over (the rest pressure is the mean of two solves), with
    # room; measured 2.6e-15 (consistent) and 1.3e-14 (paper)
    tol = 3e-14 * np.array([pa, pb]) * self_slope      # [Pa/s]
    assert np.all(np.abs(d[2:4]) <= tol)
    assert np.all(np.abs(J[2:4, 0]) <= slope * tol)     # ~1e-10 1/s: no physical slope
    # d f / dy = -(dV/dy / V) f, up to the rounding of two evaluations of a residue that is
    # itself rounding: they agree within the same bound (measured 1-15 % apart, which says
    # nothing more than that both are rounding)
    assert np.all(np.abs(J[2:4, 0] - [-slope[0] * d[2], slope[1] * d[3]]) <= slope * tol)
    lin = linear.linearize(p, op)
    assert np.all(np.asarray(lin.A)[:, 0] == 0.0)
    J[2:4, 0] = 0.0
    assert np.array_equal(np.hstack([lin.A, lin.B]), J)   # nothing else is touched


@pytest.mark.parametrize("preset", ["consistent", "paper"])
@pytest.mark.parametrize("y0", [-0.07, 0.0, 0.07])
def test_dcgain_of_the_plant_is_infinite(preset, y0):
    """With the exact integrator python-control's dcgain returns inf (no warning unless
    asked), for the plant, its ZOH sample and structure().tf; the finite DC gain is the
    velocity gain."""
    lin = linear.linearize(wb.ServoParams.preset(preset), y0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                 # the defaults do not warn
        assert ct.dcgain(lin) == math.inf
        assert ct.dcgain(linear.discretize(lin, TS)) == math.inf
        assert ct.dcgain(linear.structure(lin).tf) == math.inf
    with pytest.warns(RuntimeWarning, match="singular matrix"):
        assert lin.dcgain(warn_infinite=True) == math.inf
    st = linear.structure(lin)
    assert st.integrator == 0.0 and st.tf.den[0][0][-1] == 0.0
    # lim w->0 of |j w G(j w)|: 1e-4 rad/s is 350 times below the pressure pole, so the
    # response is at its DC value to (1e-4 / 0.035)^2 ~ 1e-5
    w = 1e-4
    G = complex(ct.frequency_response(lin, [w]).complex.ravel()[0])
    assert abs(1j * w * G) == pytest.approx(st.velocity_gain, rel=1e-4)


def test_structure_tf_is_the_state_space_plant(lin_mid):
    st = linear.structure(lin_mid)
    w = np.logspace(-3, 3, 60)
    # 1e-10: the transfer function of the well-scaled 3-state velocity part (the polynomial
    # form of the pressure pole/zero pair at 0.034 1/s costs ~1e-12 at 1e-3 rad/s)
    assert_allclose(ct.frequency_response(st.tf, w).complex,
                    ct.frequency_response(lin_mid, w).complex, rtol=1e-10)
    assert st.tf.input_labels == ["u"] and st.tf.output_labels == ["y"]


# --------------------------------------------------------------------------- 4. to_nlsys
@pytest.mark.parametrize("preset", ["consistent", "paper"])
@pytest.mark.parametrize("side", ["forward", "reverse"])
def test_friction_slope_of_control_linearize(preset, side):
    """control.linearize on to_nlsys(friction="viscous") has linearize's friction slope
    -beta/m; on the default tanh friction it is -(beta + Fdf / v_smooth)/m. (The whole
    Jacobian of the viscous system against linearize: test_linear,
    test_symbolic_jacobian_matches_control_linearize.)"""
    p = wb.ServoParams.preset(preset)
    op = wb.operating_point(p, 0.02, side)
    lin = linear.linearize(p, op)
    pl = wb.Plant(p)
    viscous = ct.linearize(pl.to_nlsys(friction="viscous"), op.x, [op.u])
    # 1e-9: dv/dt is linear in v, so the difference quotient is exact up to rounding
    assert_allclose(viscous.A[1, 1], lin.A[1, 1], rtol=1e-9)
    assert_allclose(lin.A[1, 1], -p.beta / p.mass, rtol=1e-12)
    for tanh in (ct.linearize(pl.to_nlsys(), op.x, [op.u]),
                 ct.linearize(pl.to_nlsys(friction="tanh"), op.x, [op.u])):
        # 1e-6: tanh curvature over python-control's eps = 1e-6 m/s, (eps / v_smooth)^2
        assert_allclose(tanh.A[1, 1], -(p.beta + p.Fdf / 1e-3) / p.mass, rtol=1e-6)
        assert tanh.A[1, 1] / lin.A[1, 1] > 100.0      # 587 (Fdf / beta is the same in both)


def test_friction_is_named_and_the_default_is_unchanged(params):
    pl = wb.Plant(params)
    x, u = np.array([0.01, 0.4, 4e5, 3e5]), 6.0
    default, tanh = pl.to_nlsys(), pl.to_nlsys(friction="tanh", v_smooth=1e-3)
    viscous = pl.to_nlsys(friction="viscous")
    sampled = pl.to_nlsys(dt=TS)
    assert (default.name, default.friction, default.v_smooth) == ("servo_tanh", "tanh", 1e-3)
    assert (viscous.name, viscous.friction, viscous.v_smooth) == ("servo_viscous", "viscous",
                                                                 None)
    assert (sampled.name, sampled.friction) == ("servo", "hybrid")
    assert pl.to_nlsys(friction="viscous", name="rig").name == "rig"
    # the default is the tanh friction of earlier versions, bit for bit
    assert np.array_equal(default._rhs(0.0, x, [u]), tanh._rhs(0.0, x, [u]))
    # the two differ by the Coulomb term: Fdf tanh(v / v_smooth) / m in dv/dt, nothing else
    dv = tanh._rhs(0.0, x, [u]) - viscous._rhs(0.0, x, [u])
    assert_allclose(dv, [0.0, -params.Fdf * math.tanh(0.4 / 1e-3) / params.mass, 0.0, 0.0],
                    rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("kwargs, match", [
    (dict(friction="coulomb"), "friction must be one of 'tanh', 'viscous', got 'coulomb'"),
    (dict(friction="viscous", v_smooth=1e-3), "v_smooth is for friction='tanh'"),
    (dict(dt=TS, friction="viscous"), r"friction='viscous' is for the continuous-time"),
    (dict(dt=TS, v_smooth=1e-3), r"v_smooth is for the continuous-time system"),
    (dict(friction="tanh", v_smooth=0.0), "v_smooth must be > 0"),
])
def test_to_nlsys_bad_friction_arguments(params, kwargs, match):
    with pytest.raises(ValueError, match=match):
        wb.Plant(params).to_nlsys(**kwargs)


# --------------------------------------------------------------------------- 5. step_info
def test_trap_step_info_without_a_horizon_raises(lin_mid):
    """python-control's default horizon of a discrete system is at most 5000 samples (5 s),
    shorter than the 5.8 s time constant: the step never reaches 90 % and step_info indexes
    an empty array."""
    T = linear.closed_loop(lin_mid, TABLE4, TS)
    r = ct.step_response(T)
    assert r.time[-1] < 5.0 + TS and r.outputs[-1] < 0.9
    with pytest.raises(IndexError):
        ct.step_info(T)
    with pytest.raises(IndexError):
        ct.step_info(ct.feedback(linear.loop_transfer(lin_mid, TABLE4, TS), 1))


def test_step_info_with_a_horizon(lin_mid):
    """The workaround: give the horizon, or use a simulated response. Both give the same
    characteristics, and they match the loop's first-order approximation."""
    T = linear.closed_loop(lin_mid, TABLE4, TS)
    info = ct.step_info(T, timepts=200.0)
    dy = 1e-3
    t, y, _ = linear.linear_step(lin_mid, TABLE4, dy, 200.0, TS)
    sim = ct.step_info(y - lin_mid.op.x[0], timepts=t, final_output=dy)
    for k in ("RiseTime", "SettlingTime", "PeakTime"):
        assert sim[k] == pytest.approx(info[k], abs=TS)    # same samples, 1 sample of rounding
    # 1e-9: the same linear response, scaled by dy and computed through another realization
    assert sim["Overshoot"] == pytest.approx(info["Overshoot"], rel=1e-9)
    assert info["SteadyStateValue"] == pytest.approx(1.0, rel=1e-12)
    # y / r ~ 1 / (1 + s tau) with tau from the dominant closed-loop pole (5.8 s): rise time
    # ln(9) tau, 2 % settling ln(50) tau. 3 % and 8 %: the slow creep of the integral action
    # adds to the main mode and settles it earlier (measured -1.5 % and -4.9 %)
    z = linear.closed_loop_poles(lin_mid, TABLE4, TS)
    z_dom = z[np.abs(z - 0.9998) < 1e-4]
    assert z_dom.size == 1
    tau = -TS / math.log(z_dom[0].real)
    assert info["RiseTime"] == pytest.approx(math.log(9.0) * tau, rel=3e-2)
    assert info["SettlingTime"] == pytest.approx(math.log(50.0) * tau, rel=8e-2)
    # the slow overshoot of the integral action (notebook 5): +0.65 % at 95 s
    assert info["Overshoot"] == pytest.approx(0.65, abs=0.01)
    assert info["PeakTime"] == pytest.approx(95.0, abs=1.0)


# ------------------------------------------------------------------ frequency_response
@pytest.mark.parametrize("model", [None, {"spool": True}, {"friction": "lugre"}],
                         ids=["base", "spool", "lugre"])
def test_frequency_response_is_python_controls_evaluation(model):
    """workbench.linear.frequency_response: the state space's own solve, continuous (the plant)
    and discrete (the Table 4 loop); python-control without slycot evaluates the same formula
    (tolerance 1e-9 relative: slycot's tb05ad, when installed, is ~4e-5 off on the loop)."""
    import control as ct

    from workbench import linear
    lin = wb.linearize(wb.ServoParams.consistent(), 0.0, model=model)
    w = np.array([1.0, 100.0, 1000.0])
    H = linear.frequency_response(lin, w)
    ref = ct.frequency_response(lin, w).complex.ravel()
    np.testing.assert_allclose(H, ref, rtol=1e-9)
    Lz = linear.loop_transfer(lin, wb.IncrementalPID.table4(), 1e-3)
    np.testing.assert_allclose(linear.frequency_response(Lz, w),
                               ct.frequency_response(Lz, w).complex.ravel(), rtol=1e-4)


def test_frequency_response_rejects_mimo_and_bad_frequencies():
    import control as ct

    from workbench import linear
    with pytest.raises(ValueError, match="one input and one output"):
        linear.frequency_response(ct.ss(np.eye(2), np.eye(2), np.eye(2), 0), [1.0])
    lin = wb.linearize(wb.ServoParams.consistent(), 0.0)
    with pytest.raises(ValueError, match="omega"):
        linear.frequency_response(lin, [[1.0, 2.0]])
    with pytest.raises(ValueError, match="omega"):
        linear.frequency_response(lin, [np.nan])


def test_frequency_response_refuses_what_is_not_a_state_space():
    from workbench import linear
    with pytest.raises(TypeError, match="sys must be a state space"):
        linear.frequency_response(None, [1.0])
