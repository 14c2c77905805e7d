"""The positional PID with anti-windup: the law by hand, saturation, bumpless start, the linear
part against workbench.linear, the tuned preset."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import workbench as wb
from workbench import linear
from workbench.design import loop_analysis
from workbench.model.valve import U_MAX

MEAS = [0.0, 5e5, 5e5, 6.01325e5]


def test_derivative_on_the_filtered_measurement_by_hand():
    Ts, tf = 1e-3, 2e-3
    pid = wb.PositionalPID(0.0, 0.0, 2.0, tf)
    pid.reset(5.0, Ts)
    assert pid.step(0.0, 0.0) == 5.0                       # z(-1) = z(0): no kick
    a = tf / (tf + Ts)
    vf = (1 - a) * 1e-3 / Ts                               # the measurement moves 1 mm
    assert_allclose(pid.step(0.0, 1e-3), 5.0 - 2.0 * vf, rtol=1e-15)
    assert_allclose(pid.step(0.05, 1e-3), 5.0 - 2.0 * a * vf, rtol=1e-15)  # r: no kick


def test_setpoint_weight_on_the_proportional_term():
    pid = wb.PositionalPID(100.0, 0.0, 0.0, 0.0, b=0.5)
    pid.reset(5.0)
    assert_allclose(pid.step(0.01, 0.0), 5.0 + 100.0 * 0.5 * 0.01, rtol=1e-15)


@pytest.mark.parametrize("aw", ["clamp", "none", "backcalc"])
def test_integrator_under_saturation(aw):
    pid = wb.PositionalPID(1000.0, 100.0, 0.0, 0.0, antiwindup=aw, kt=50.0)
    pid.reset(5.0)
    e = 0.05                                   # 5 V + 50 V: saturated
    for _ in range(10):
        u = pid.step(e, 0.0)
    assert u == U_MAX
    i = pid.state["i"]
    if aw == "clamp":
        assert i == 5.0                                       # no increment while saturated
    elif aw == "none":
        assert_allclose(i, 5.0 + 10 * 100.0 * 1e-3 * e, rtol=1e-12)
    else:                                                     # tracking towards u_max - Kp e
        assert i < 5.0


def test_bumpless_start_and_reset():
    pid = wb.PositionalPID.reported(centre=wb.CentreInverse.from_params())
    op = wb.operating_point()
    pid.reset(op.u)
    assert_allclose(pid.step(0.0, 0.0), op.u, atol=1e-15)      # s = 0 is the rest voltage
    run1 = wb.simulate(wb.Plant(), pid, wb.reference.step(0.01), 0.3)
    run2 = wb.simulate(wb.Plant(), pid, wb.reference.step(0.01), 0.3)
    assert np.array_equal(run1.u, run2.u)                       # the run starts afresh


def test_linear_part_against_workbench_linear():
    """With Ki = 0 and no filter the positional law is Eq. 38's incremental PID with
    Kd_inc = Kd / Ts: the margins of design.loop_analysis and linear.margins agree (the two
    grids differ: 2000 and 4000 points; interpolated crossings agree to 1e-4)."""
    kp, kd = 300.0, 1.5
    la = loop_analysis(wb.PositionalPID(kp, 0.0, kd, 0.0), y0=0.0)
    ref = linear.margins(linear.linearize(wb.ServoParams.consistent(), 0.0), (kp, 0.0, kd / 1e-3))
    assert_allclose(la.gm_db[0], ref.gm_db, rtol=1e-4)
    assert_allclose(la.pm[0], ref.pm, rtol=1e-4)


def test_tuned_preset_meets_its_margins_and_positions():
    pid = wb.PositionalPID.tuned()
    assert loop_analysis(pid).meets()
    res = wb.simulate(wb.Plant(), pid, wb.reference.pulse(), 22.0)
    rows = wb.metrics.edge_metrics(res, bands=(5e-5,))
    assert all(r["stays_0.05mm"] for r in rows)


@pytest.mark.parametrize("kw, exc, match", [
    (dict(kp=-1.0), ValueError, "kp must be >= 0 V/m, got -1.0"),
    (dict(ki="1"), TypeError, r"ki must be a number \[V/\(m s\)\]"),
    (dict(b=1.5), ValueError, r"b must be in \[0, 1\], got 1.5"),
    (dict(antiwindup="conditional"), ValueError, "antiwindup must be one of"),
    (dict(centre=0.03), TypeError, "centre must be a CentreInverse or None"),
])
def test_bad_input(kw, exc, match):
    args = dict(kp=200.0, ki=100.0, kd=2.0, tf=2e-3)
    args.update(kw)
    with pytest.raises(exc, match=match):
        wb.PositionalPID(**args)
