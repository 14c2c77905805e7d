"""RBF network and RBF-tuned PID (workbench.controllers.rbf): update laws against the symbolic
gradients, the classic variant against Liu's program on the book's plant, equality with the
incremental PID at zero learning rates, determinism, bad input."""
import json
import math

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose, assert_array_equal

import workbench as wb
from workbench.controllers.rbf import INTERNALS, RBFTunedPID
from workbench.controllers.rbf_network import RBFNetwork, default_network_init, net_gradients
from workbench.simulate.difference import book_plant, run_difference_plant
from workbench.symbolic.rbf import derive_rbf

N_IN, N_H = 3, 4
SEEDS = [0, 1, 2, 3, 4]


# ------------------------------------------------------------------------------------------
# network laws against sympy
# ------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def sym():
    """Lambdified derive_rbf(3, 4): f(x, c (row-major), b, w, y) -> dw, db, dc, ym, jacobian."""
    d = derive_rbf(N_IN, N_H)
    args = [list(d.x), list(d.c), list(d.b), list(d.w), d.y]
    exprs = [list(d.dw), list(d.db), d.dc.tolist(), d.ym, d.jacobian]
    f = sp.lambdify(args, exprs, "math")

    def ev(x, c, b, w, y):
        dw, db, dc, ym, jac = f(list(x), list(np.ravel(c)), list(b), list(w), y)
        return np.array(dw), np.array(db), np.array(dc), ym, jac
    return ev


def _point(seed):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, N_IN)
    c = rng.uniform(-1, 1, (N_H, N_IN))
    b = rng.uniform(0.5, 2.0, N_H)
    w = rng.uniform(-1, 1, N_H)
    y = rng.uniform(-1, 1)
    return x, c, b, w, y


# rtol 1e-12: the compiled and the lambdified expressions are the same formulas evaluated in
# a different order (a few dozen flops and one exp each), so they agree to ~1e-15 relative;
# atol 1e-15 covers entries that are themselves near 0.
RTOL, ATOL = 1e-12, 1e-15


@pytest.mark.parametrize("seed", SEEDS)
def test_compiled_gradients_equal_symbolic(sym, seed):
    x, c, b, w, y = _point(seed)
    dw, db, dc = np.empty(N_H), np.empty(N_H), np.empty((N_H, N_IN))
    ym = net_gradients(x, y, w, c, b, dw, db, dc)
    sdw, sdb, sdc, sym_ym, _ = sym(x, c, b, w, y)
    assert_allclose(ym, sym_ym, rtol=RTOL, atol=ATOL)
    assert_allclose(dw, sdw, rtol=RTOL, atol=ATOL)
    assert_allclose(db, sdb, rtol=RTOL, atol=ATOL)
    assert_allclose(dc, sdc, rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("seed", SEEDS)
def test_network_update_is_gradient_step_with_momentum(sym, seed):
    # simultaneous laws (paper): theta(k) = theta(k-1) + eta grad(theta(k-1))
    #                                        + alpha (theta(k-1) - theta(k-2))
    #                                        + alpha2 (theta(k-2) - theta(k-3))
    x, c, b, w, y = _point(seed)
    eta, alpha, alpha2 = 0.3, 0.2, 0.1
    net = RBFNetwork(N_IN, N_H, centres=c, widths=b, weights=w, lr=eta, momentum=alpha,
                     momentum2=alpha2)
    hist = [(w, b, c)] * 3
    rng = np.random.default_rng(seed + 100)
    for _ in range(3):
        xk, yk = x + rng.normal(0, 0.2, N_IN), y + rng.normal(0, 0.2)
        (w1, b1, c1), (w2, b2, c2), (w3, b3, c3) = hist
        dw, db, dc, ym, _ = sym(xk, c1, b1, w1, yk)
        expect = (w1 + eta * dw + alpha * (w1 - w2) + alpha2 * (w2 - w3),
                  b1 + eta * db + alpha * (b1 - b2) + alpha2 * (b2 - b3),
                  c1 + eta * dc + alpha * (c1 - c2) + alpha2 * (c2 - c3))
        out = net.update(xk, yk)
        assert_allclose(out["ym"], ym, rtol=RTOL, atol=ATOL)
        for got, want in zip((net.weights, net.widths, net.centres), expect):
            assert_allclose(got, want, rtol=RTOL, atol=ATOL)
        hist = [expect, hist[0], hist[1]]


@pytest.mark.parametrize("seed", SEEDS)
def test_sequential_update_is_gradient_with_new_w_then_new_b(sym, seed):
    # Liu's order: w first; b's law with the new w; c's law with the new w and b; h and the
    # distance from the old c, b. Each law is the symbolic one with those values put in:
    # db_j is proportional to w_j, dc_ji to w_j / b_j^2.
    x, c, b, w, y = _point(seed)
    eta = 0.4
    net = RBFNetwork(N_IN, N_H, centres=c, widths=b, weights=w, lr=eta, sequential=True)
    net.update(x, y)
    dw, db, dc, _, _ = sym(x, c, b, w, y)
    w_new = w + eta * dw
    b_new = b + eta * db * w_new / w
    c_new = c + eta * dc * (w_new / w * b ** 2 / b_new ** 2)[:, None]
    # rtol 1e-11: as above plus the rescaling by w_new / w (a division that can amplify the
    # rounding of w by |w_new / w|, at most ~10 at these points)
    assert_allclose(net.weights, w_new, rtol=1e-11, atol=ATOL)
    assert_allclose(net.widths, b_new, rtol=1e-11, atol=ATOL)
    assert_allclose(net.centres, c_new, rtol=1e-11, atol=ATOL)


@pytest.mark.parametrize("seed", SEEDS)
def test_jacobian_eq58_is_symbolic_derivative(sym, seed):
    x, c, b, w, y = _point(seed)
    net = RBFNetwork(N_IN, N_H, centres=c, widths=b, weights=w, lr=0.2)
    assert_allclose(net.jacobian(x), sym(x, c, b, w, y)[4], rtol=RTOL, atol=ATOL)
    h_old = net.hidden(x)
    net.update(x, y)
    # after learning, with h recomputed: the derivative of the updated network
    jac_new = sym(x, net.centres, net.widths, net.weights, y)[4]
    assert_allclose(net.jacobian(x), jac_new, rtol=RTOL, atol=ATOL)
    # with the forward pass's h (Liu's program): the formula with new w, b, c and old h
    mixed = np.sum(net.weights * h_old * (net.centres[:, 0] - x[0]) / net.widths ** 2)
    assert_allclose(net.jacobian(x, h=h_old), mixed, rtol=RTOL, atol=ATOL)


def test_network_output_and_hidden_are_eq40_eq41(sym):
    x, c, b, w, y = _point(7)
    net = RBFNetwork(N_IN, N_H, centres=c, widths=b, weights=w)
    h = np.exp(-np.sum((x - c) ** 2, axis=1) / (2 * b ** 2))
    assert_allclose(net.hidden(x), h, rtol=RTOL, atol=ATOL)
    assert_allclose(net.output(x), sym(x, c, b, w, y)[3], rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("seed", SEEDS)
def test_network_output_is_the_compiled_sum_bit_for_bit(seed):
    """output() sums w_j h_j in neuron order, as the compiled learning step does, so the two
    are equal to the last bit on every machine (a BLAS dot product sums in an order that
    depends on the kernel)."""
    x, c, b, w, y = _point(seed)
    net = RBFNetwork(N_IN, N_H, centres=c, widths=b, weights=w, lr=0.2)
    before = net.output(x)
    assert before == net.update(x, y)["ym"]        # ym: the output before this step's learning


def test_zero_learning_rate_network_is_frozen():
    x, c, b, w, y = _point(8)
    net = RBFNetwork(N_IN, N_H, centres=c, widths=b, weights=w, lr=0.0, momentum=0.5)
    for _ in range(5):
        net.update(x, y)
    assert_array_equal(net.weights, w)
    assert_array_equal(net.widths, b)
    assert_array_equal(net.centres, c)
    net.reset()
    assert_array_equal(net.weights, w)


# ------------------------------------------------------------------------------------------
# the classic variant on Liu's plant
# ------------------------------------------------------------------------------------------

def liu_program(n, rin, xite=0.25, alfa=0.05, kp0=0.03, ki0=0.01, kd0=0.03, xk=0.2, m=6):
    """Straight transcription of Liu's 'Adaptive PID control based on RBF identification'
    loop (centres 30, widths 40, weights 10, u limited to +/-10), plain Python."""
    x = [0.0, 0.0, 0.0]
    ci = [[30.0] * 3 for _ in range(m)]
    bi = [40.0] * m
    w = [10.0] * m
    ci_1, ci_2 = [r[:] for r in ci], [r[:] for r in ci]
    bi_1, bi_2, w_1, w_2 = bi[:], bi[:], w[:], w[:]
    u_1 = y_1 = 0.0
    xc = [0.0, 0.0, 0.0]
    error_1 = error_2 = 0.0
    kp_1, ki_1, kd_1 = kp0, ki0, kd0
    out = {k: [] for k in ("y", "u", "ym", "jacobian", "kp", "ki", "kd", "du")}
    for k in range(1, n + 1):
        yout = (-0.1 * y_1 + u_1) / (1 + y_1 ** 2)
        h = [math.exp(-sum((x[i] - ci[j][i]) ** 2 for i in range(3)) / (2 * bi[j] * bi[j]))
             for j in range(m)]
        ymout = sum(w[j] * h[j] for j in range(m))
        w = [w_1[j] + xite * (yout - ymout) * h[j] + alfa * (w_1[j] - w_2[j]) for j in range(m)]
        norm2 = [sum((x[i] - ci[j][i]) ** 2 for i in range(3)) for j in range(m)]
        bi = [bi_1[j] + xite * (yout - ymout) * w[j] * h[j] * bi[j] ** -3 * norm2[j]
              + alfa * (bi_1[j] - bi_2[j]) for j in range(m)]
        ci = [[ci_1[j][i] + xite * (yout - ymout) * w[j] * h[j] * (x[i] - ci[j][i]) * bi[j] ** -2
               + alfa * (ci_1[j][i] - ci_2[j][i]) for i in range(3)] for j in range(m)]
        yu = sum(w[j] * h[j] * (-x[0] + ci[j][0]) / bi[j] ** 2 for j in range(m))
        error = rin[k - 1] - yout
        kp = max(kp_1 + xk * error * yu * xc[0], 0.0)
        kd = max(kd_1 + xk * error * yu * xc[1], 0.0)
        ki = max(ki_1 + xk * error * yu * xc[2], 0.0)
        du = kp * xc[0] + kd * xc[1] + ki * xc[2]
        u = min(max(u_1 + du, -10.0), 10.0)
        x = [du, yout, y_1]
        u_1, y_1 = u, yout
        ci_2, ci_1 = ci_1, [r[:] for r in ci]
        bi_2, bi_1 = bi_1, bi[:]
        w_2, w_1 = w_1, w[:]
        xc = [error - error_1, error - 2 * error_1 + error_2, error]   # P, D, I (book order)
        error_2, error_1 = error_1, error
        kp_1, kd_1, ki_1 = kp, kd, ki
        for name, val in zip(out, (yout, u, ymout, yu, kp, ki, kd, du)):
            out[name].append(val)
    return {k: np.array(v) for k, v in out.items()}


def square(k):
    """Liu's reference rin(k) = sign(sin(2 pi k ts)), ts = 1 ms."""
    return np.sign(np.sin(2 * np.pi * k * 0.001))


@pytest.fixture(scope="module")
def book_run():
    return run_difference_plant(RBFTunedPID.book(), book_plant, square, 2000)


def test_classic_first_sample_by_hand(book_run):
    # k = 1: y = 0, x = [0, 0, 0]; every neuron: |x - c|^2 = 3 * 30^2 = 2700, 2 b^2 = 3200
    h = math.exp(-2700 / 3200)
    ym = 60 * h
    em = 0.0 - ym
    w = 10 + 0.25 * em * h                        # momentum 0 (no history yet)
    b = 40 + 0.25 * em * w * h * 2700 / 40 ** 3    # with the new w
    c1 = 30 + 0.25 * em * w * h * (0 - 30) / b ** 2   # with the new w and b
    jac = 6 * w * h * (c1 - 0) / b ** 2            # new w, b, c, old h
    I = book_run.internals
    # rtol 1e-13: the same formulas, evaluated in another order, a dozen operations
    assert_allclose(I["ym"][0], ym, rtol=1e-13)
    assert_allclose(I["jacobian"][0], jac, rtol=1e-13)
    # the increments used at k = 1 were formed before the start: all zero, so nothing moves
    assert (I["kp"][0], I["ki"][0], I["kd"][0]) == (0.03, 0.01, 0.03)
    assert book_run.u[0] == 0.0 and I["du"][0] == 0.0
    # k = 2: y(2) = (-0.1 * 0 + u(1)) / 1 = 0; increments from e(1) = 1: [1, 1, 1]
    assert book_run.y[1] == 0.0
    j2 = I["jacobian"][1]
    kp2, ki2, kd2 = 0.03 + 0.2 * 1 * j2 * 1, 0.01 + 0.2 * j2, 0.03 + 0.2 * j2
    assert_allclose([I["kp"][1], I["ki"][1], I["kd"][1]], [kp2, ki2, kd2], rtol=1e-15)
    assert_allclose(book_run.u[1], kp2 + ki2 + kd2, rtol=1e-15)
    # k = 3: y(3) = u(2) / 1
    assert_allclose(book_run.y[2], book_run.u[1], rtol=1e-15)


def test_classic_equals_liu_program_step_for_step(book_run):
    n = 2000
    ref = liu_program(n, square(np.arange(1, n + 1)))
    got = dict(y=book_run.y, u=book_run.u, **book_run.internals)
    # rtol 1e-10: the transcription computes b^-3 as a power and sums in another order, so
    # single steps differ in the last bits; over 2000 samples of a stable loop these
    # differences stay far below 1e-10 relative (atol for values crossing 0)
    for name in ref:
        assert_allclose(got[name], ref[name], rtol=1e-10, atol=1e-12, err_msg=name)
    # the loop works: it tracks the square wave (last 100 samples of a half period)
    assert np.max(np.abs(book_run.r[400:500] - book_run.y[400:500])) < 1e-3


def test_classic_identical_neurons_stay_identical(book_run):
    c = RBFTunedPID.book()
    c.reset(0.0)
    Y = [0.0]
    u = 0.0
    for k in range(1, 2001):
        y = book_plant(Y, [u])
        Y.append(y)
        u = c.step(float(square(k)), y)
    s = c.state
    # identical initial values and identical arithmetic per neuron: equal bit for bit
    assert np.all(s["weights"] == s["weights"][0])
    assert np.all(s["widths"] == s["widths"][0])
    assert np.all(s["centres"] == s["centres"][0])
    # ...and they did learn
    assert s["weights"][0] != 10.0 and s["centres"][0, 0] != 30.0
    assert_array_equal(u, book_run.u[-1])


def test_gains_never_negative_and_clipped_at_zero():
    # large gain learning rates drive the unclipped updates below 0 for hundreds of samples
    ctrl = RBFTunedPID.book(eta_p=2.0, eta_i=2.0, eta_d=2.0)
    run = run_difference_plant(ctrl, book_plant, square, 2000)
    I = run.internals
    for name, eta in (("kp", 2.0), ("ki", 2.0), ("kd", 2.0)):
        k = I[name]
        assert k.min() >= 0.0
        assert np.count_nonzero(k == 0.0) > 0          # the clip was active
        prev = np.concatenate([[getattr(ctrl, name)], k[:-1]])
        xc = I[{"kp": "xc1", "ki": "xc2", "kd": "xc3"}[name]]
        # Eqs. 55-57 then max(0, .): the kernel's own operation order, so exactly equal
        want = np.maximum(prev + eta * (I["e"] * I["jacobian"]) * xc, 0.0)
        assert_array_equal(k, want)


@pytest.mark.parametrize("variant", ["classic", "paper"])
def test_one_sample_lag(variant):
    rng = np.random.default_rng(11)
    ctrl = RBFTunedPID.book(variant=variant)
    run = run_difference_plant(ctrl, book_plant, rng.uniform(-1, 1, 300), 300)
    I = run.internals
    e = np.concatenate([[0.0, 0.0, 0.0], I["e"]])      # e(-2), e(-1), e(0) = 0
    now = np.column_stack([e[3:] - e[2:-1], e[3:], e[3:] - 2 * e[2:-1] + e[1:-2]])
    before = np.vstack([[0.0, 0.0, 0.0], now[:-1]])
    xc = np.column_stack([I["xc1"], I["xc2"], I["xc3"]])
    assert_array_equal(xc, before if variant == "classic" else now)
    # du(k) = Kp(k) xc1 + Ki(k) xc2 + Kd(k) xc3, with the gains of step k
    # (rtol 1e-15: recomputing the same three products in numpy, same order)
    du = I["kp"] * I["xc1"] + I["ki"] * I["xc2"] + I["kd"] * I["xc3"]
    assert_allclose(I["du"], du, rtol=1e-15, atol=1e-300)
    # the gain update multiplies the increments by the current e(k) (checked exactly above
    # for the clipped case; here: the sign of Kp's step follows e(k) J(k) xc1(k))
    step = np.diff(np.concatenate([[ctrl.kp], I["kp"]]))
    moving = I["kp"] > 0
    assert np.all(np.sign(step[moving]) == np.sign(I["e"] * I["jacobian"] * I["xc1"])[moving])
    if variant == "classic":
        assert run.u[0] == 0.0                        # u(1) = u(0): nothing known yet


# ------------------------------------------------------------------------------------------
# zero learning rates: the incremental PID
# ------------------------------------------------------------------------------------------

def _frozen(**kw):
    return RBFTunedPID(8.0, 1e-5, 1e-4, 0.0, 0.0, 0.0, lr=0.0, momentum=0.0, **kw)


@pytest.mark.parametrize("flags", [dict(), dict(sequential=True, jacobian_h="old"),
                                   dict(lr=0.3, momentum=0.5)])
def test_zero_learning_rates_equal_incremental_pid_standalone(flags):
    rng = np.random.default_rng(3)
    kw = dict(lr=0.0, momentum=0.0)
    kw.update(flags)
    rbf = RBFTunedPID(8.0, 1e-5, 1e-4, 0.0, 0.0, 0.0, **kw)
    pid = wb.IncrementalPID(8.0, 1e-5, 1e-4)
    rbf.reset(5.03)
    pid.reset(5.03)
    r = rng.uniform(-0.1, 0.1, 500)
    y = np.cumsum(rng.normal(0, 2e-3, 500))
    u_rbf = [rbf.step(a, b) for a, b in zip(r, y)]
    u_pid = [pid.step(a, b) for a, b in zip(r, y)]
    assert_array_equal(u_rbf, u_pid)                 # the same arithmetic: exactly equal


@pytest.mark.parametrize("ref", [wb.reference.step(0.01), wb.reference.step(-0.05)])
def test_zero_learning_rates_equal_incremental_pid_in_simulate(ref):
    plant = wb.Plant()
    a = wb.simulate(plant, wb.IncrementalPID.table4(), ref, 0.3)
    b = wb.simulate(plant, _frozen(), ref, 0.3)
    for name in ("y", "v", "pa", "pb", "u", "mode"):
        assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    assert_array_equal(b.internals["e"], a.internals["e"])
    assert_array_equal(b.internals["du"], a.internals["du"])
    assert np.all(b.internals["kp"] == 8.0)


def test_classic_with_zero_learning_rates_is_the_lagged_pid():
    # the classic variant is not Eq. 38: du(k) uses the increments of e(k-1)
    rng = np.random.default_rng(4)
    r = rng.uniform(-1, 1, 200)
    run = run_difference_plant(RBFTunedPID.book(eta_p=0.0, eta_i=0.0, eta_d=0.0),
                               book_plant, r, 200)
    pid = run_difference_plant(wb.IncrementalPID(0.03, 0.01, 0.03, u_min=-10, u_max=10),
                               book_plant, r, 200)
    assert run.u[0] == 0.0 and pid.u[0] != 0.0


# ------------------------------------------------------------------------------------------
# the compiled simulator, determinism, the Python interface
# ------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def servo_pulse():
    return wb.simulate(wb.Plant(), RBFTunedPID.table5(), wb.reference.pulse(), 3.0)


def test_simulate_records_every_internal(servo_pulse):
    res = servo_pulse
    assert tuple(res.internals) == INTERNALS + ("u_raw",)
    for name in INTERNALS:
        assert res.internals[name].shape == res.t.shape
        assert np.all(np.isfinite(res.internals[name]))
    assert res.meta["controller"]["type"] == "RBFTunedPID"
    json.dumps(res.meta)                              # settings are JSON-able
    assert np.all(res.internals["kp"] >= 0) and np.all(res.internals["ki"] >= 0)
    assert np.all((res.u >= 0) & (res.u <= 10))


def test_deterministic(servo_pulse):
    again = wb.simulate(wb.Plant(), RBFTunedPID.table5(), wb.reference.pulse(), 3.0)
    for name in ("y", "u", "pa"):
        assert_array_equal(getattr(again, name), getattr(servo_pulse, name))
    for name in INTERNALS:
        assert_array_equal(again.internals[name], servo_pulse.internals[name])
    a = run_difference_plant(RBFTunedPID.book(), book_plant, square, 500)
    b = run_difference_plant(RBFTunedPID.book(), book_plant, square, 500)
    assert_array_equal(a.u, b.u)
    assert_array_equal(a.internals["jacobian"], b.internals["jacobian"])


class _PythonOnly:
    """Hides the kernel so that wb.simulate runs the controller's Python step()."""

    def __init__(self, ctrl):
        self.ctrl = ctrl

    def reset(self, u0):
        self.ctrl.reset(u0)

    def step(self, r, y):
        return self.ctrl.step(r, y)


def test_python_step_equals_compiled_loop(servo_pulse):
    res = wb.simulate(wb.Plant(), _PythonOnly(RBFTunedPID.table5()), wb.reference.pulse(), 3.0)
    assert_array_equal(res.u, servo_pulse.u)
    assert_array_equal(res.y, servo_pulse.y)


def test_defaults_start_with_positive_jacobian():
    # the documented reason for the default centres: on the data diagonal (du ~ 0, y(k-1) =
    # y(k-2) within the stroke) the initial estimate of dy/du is positive
    c, b, w = default_network_init(6)
    net = RBFNetwork(3, 6, centres=c, widths=b, weights=w)
    for y in np.linspace(-0.1, 0.1, 21):
        for du in (-5e-3, 0.0, 5e-3):
            assert net.jacobian([du, y, y]) > 0
    cu, _, _ = default_network_init(6, first_input="u")
    assert_allclose(cu[:, 0] - 5.0, c[:, 0], rtol=0, atol=1e-15)   # same layout around 5 V


def test_presets_and_settings():
    t5, t6 = RBFTunedPID.table5(), RBFTunedPID.table6()
    assert (t5.kp, t5.ki, t5.kd, t5.eta_p, t5.eta_i, t5.eta_d) == (8.0, 1e-5, 1e-4, 0.08, 1e-5,
                                                                   1e-4)
    assert (t5.network.lr, t5.network.momentum, t5.network.n_neurons) == (0.1, 0.06, 6)
    assert (t6.kp, t6.ki, t6.kd, t6.eta_p, t6.eta_i, t6.eta_d) == (30.0, 1e-5, 1e-4, 0.4, 0.02,
                                                                   0.02)
    assert (t6.network.lr, t6.network.momentum, t6.network.n_neurons) == (0.2, 0.06, 6)
    assert (t5.lag, t5.sequential, t5.jacobian_h) == (False, False, "new")
    k = RBFTunedPID.table5(variant="classic")
    assert (k.lag, k.sequential, k.jacobian_h) == (True, True, "old")
    s = json.loads(json.dumps(t5.settings))
    assert s["network"]["centres"] == t5.network.initial["centres"].tolist()
    # every initial value is settable
    own = RBFTunedPID.table5(centres=np.ones((6, 3)), widths=2.0, weights=np.arange(6.0))
    assert_array_equal(own.network.centres, np.ones((6, 3)))
    assert_array_equal(own.network.widths, np.full(6, 2.0))


# ------------------------------------------------------------------------------------------
# bad input
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("make, match", [
    (lambda: RBFNetwork(3, 0), r"n_neurons must be an integer >= 1, got 0"),
    (lambda: RBFTunedPID.table5(n_neurons=0), r"n_neurons must be an integer >= 1, got 0"),
    (lambda: RBFNetwork(0, 2), r"n_inputs must be an integer >= 1, got 0"),
    (lambda: RBFNetwork(3, 2, widths=[1.0, -1.0]), r"widths must be >= 1e-100 \(> 0; .*got "
                                                   r"\[1.0, -1.0\]"),
    (lambda: RBFTunedPID.table5(widths=0.0), r"widths must be >= 1e-100 .*got \[0.0"),
    (lambda: RBFNetwork(3, 2, lr=-0.1), r"lr must be >= 0, got -0.1"),
    (lambda: RBFTunedPID.table5(lr=-1), r"lr must be >= 0, got -1.0"),
    (lambda: RBFTunedPID.table5(eta_p=-0.5), r"eta_p must be >= 0, got -0.5"),
    (lambda: RBFTunedPID.table5(eta_i=float("nan")), r"eta_i must be finite, got nan"),
    (lambda: RBFTunedPID.table5(momentum=1.0), r"momentum must be in \[0, 1\), got 1.0"),
    (lambda: RBFTunedPID.table5(momentum=-0.1), r"momentum must be in \[0, 1\), got -0.1"),
    (lambda: RBFTunedPID.table5(centres=np.zeros((6, 2))),
     r"centres must have shape \(6, 3\), got \(6, 2\)"),
    (lambda: RBFNetwork(3, 2, centres=np.zeros((3, 3))),
     r"centres must have shape \(2, 3\), got \(3, 3\)"),
    (lambda: RBFTunedPID.table5(weights=np.zeros(5)),
     r"weights must have shape \(6,\), got \(5,\)"),
    (lambda: RBFTunedPID.table5(kp=-8.0), r"kp must be >= 0 V/m, got -8.0"),
    (lambda: RBFTunedPID.table5(variant="book"), r"variant must be one of .*got 'book'"),
    (lambda: RBFTunedPID.table5(jacobian_h="mid"), r"jacobian_h must be one of 'new', 'old', got 'mid'"),
    (lambda: RBFTunedPID.table5(first_input="y"), r"first_input must be one of 'du', 'u', got 'y'"),
    (lambda: RBFTunedPID.table5(u_min=10.0, u_max=0.0), r"u_min < u_max required, got 10.0, 0.0 V"),
    (lambda: RBFTunedPID.table5().pack(float("inf")), r"u0 must be finite \[V\], got inf"),
    (lambda: RBFNetwork(3, 2).update(np.zeros(2), 1.0), r"x must have shape \(3,\), got \(2,\)"),
    (lambda: run_difference_plant(RBFTunedPID.book(), book_plant, np.zeros(3), 5),
     r"reference must have 5 values, got 3"),
    (lambda: run_difference_plant(RBFTunedPID.book(), book_plant, 1.0, 0), r"n must be an integer >= 1, got 0"),
])
def test_bad_input_value_error(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize("make, match", [
    (lambda: RBFNetwork(3, 2.5), r"n_neurons must be an integer, got float 2.5"),
    (lambda: RBFTunedPID.table5(n_neurons=True), r"n_neurons must be an integer, got bool True"),
    (lambda: RBFTunedPID.table5(bogus=1), r"unexpected keyword argument 'bogus'"),
])
def test_bad_input_type_error(make, match):
    with pytest.raises(TypeError, match=match):
        make()


def test_eq42_target_is_the_plant_output(book_run):
    """Eq. 42 calls y(k) 'the input to the network'; it is the plant output the network
    identifies: the network output ym(k) converges to y(k) on the book's plant."""
    err = np.abs(book_run.y - book_run.ym)
    assert err[:50].mean() > 0.1                # untrained: the network misses y
    assert err[-500:].mean() < 0.2 * err[:50].mean()


def test_book_settings_need_the_lag():
    """The documented failure: without the classic one-sample lag the book's settings drive
    every gain to 0 on the book's plant; with it they do not."""
    lagless = run_difference_plant(RBFTunedPID.book(variant="paper"), book_plant, square, 2000)
    assert lagless.kp[-1] == lagless.ki[-1] == lagless.kd[-1] == 0.0
    classic = run_difference_plant(RBFTunedPID.book(), book_plant, square, 2000)
    assert classic.kp[-1] > 0
    assert np.abs(classic.e[-500:]).mean() < np.abs(lagless.e[-500:]).mean()


@pytest.mark.bad_input
@pytest.mark.parametrize("kw, match", [
    (dict(widths=1e-300), r"widths must be >= 1e-100 \(> 0; the learning divides by b\^2 and "
                          r"b\^3, Eqs. 40-47\), got \[1e-300"),
    (dict(widths=5e-324), r"widths must be >= 1e-100"),
    (dict(widths=1e300), r"widths must be within \+/-1e\+100 \(their squares must stay finite\)"),
    (dict(centres=np.full((6, 3), 1e200)), r"centres must be within \+/-1e\+100"),
    (dict(weights=-1e150), r"weights must be within \+/-1e\+100"),
    (dict(widths="wide"), r"widths must be a number or an array of numbers, got str"),
    (dict(lr=float("inf")), r"lr must be finite"),
    (dict(eta_d=float("inf")), r"eta_d must be finite"),
], ids=["widths 1e-300", "widths subnormal", "widths 1e300", "centres 1e200", "weights -1e150",
        "widths text", "lr inf", "eta_d inf"])
def test_rbf_arguments_that_would_break_the_learning_are_refused_when_made(kw, match):
    """widths=1e-300 was accepted and then a bare ZeroDivisionError from the compiled loop
    (b^2 underflows to 0); now the constructor says which argument and why."""
    exc = TypeError if kw.get("widths") == "wide" else ValueError
    with pytest.raises(exc, match=match):
        RBFTunedPID.table5(**kw)


def test_the_smallest_accepted_width_runs_without_a_division_by_zero():
    c = RBFTunedPID.table5(widths=1e-100)
    res = wb.simulate(wb.Plant(), c, wb.reference.step(0.01), 0.05)
    assert np.all(np.isfinite(res.u))
