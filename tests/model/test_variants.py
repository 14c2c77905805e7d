"""Model options and their generated variants (workbench.options, workbench.model.variants),
with the valve spool dynamics as the first option: off is the base model bit for bit; on, it
adds its two states everywhere (plant, operating point, simulate, CSV, linearization,
python-control), its derivation matches the textbook lag, and the valve side follows the
spool."""
import math

import numpy as np
import pytest
import sympy as sp

import workbench as wb
from workbench import _generated
from workbench.model import variants
from workbench.model.compiled import BASE
from workbench.options import ModelOptions
from workbench.symbolic.spool import derive_spool

SPOOL = ModelOptions(spool=True)


@pytest.fixture(scope="module")
def spool_plant():
    return wb.Plant(model=SPOOL)


def test_all_off_is_the_base_model():
    for off in (None, ModelOptions(), ModelOptions(spool=False), {"spool": False}, {}):
        assert variants.module(off) is _generated
        assert wb.Plant(model=off).kernels is BASE
    res = wb.simulate(wb.Plant(model=ModelOptions()), wb.IncrementalPID.table4(),
                      wb.reference.pulse(), 3.0)
    base = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.pulse(), 3.0)
    np.testing.assert_array_equal(res.x, base.x)          # the same code: bit for bit


@pytest.mark.bad_input
@pytest.mark.parametrize("model, exc, match", [
    ({"spool": 1}, TypeError, "spool must be True or False, got int 1"),
    ({"spoool": True}, TypeError, "unknown model option.*spoool"),
    ("spool", TypeError, "model must be a ModelOptions, a dict of options or None, got str"),
])
def test_bad_options(model, exc, match):
    with pytest.raises(exc, match=match):
        wb.Plant(model=model)


def test_the_variant_module_is_generated_once_and_keyed(spool_plant):
    mod = spool_plant.model
    assert mod is variants.module({"spool": True})
    assert mod.MODEL_TAG == "spool" and len(mod.MODEL_KEY) == 16
    assert mod.STATE_NAMES == ("y", "v", "Pa", "Pb", "uv", "wv") and mod.NX == 6
    assert mod.SIDE_FROM_STATE and mod.SIDE_STATE == 4
    assert spool_plant.kernels.tag.startswith("spool_")


def test_derivation_is_the_textbook_second_order_lag():
    d = derive_spool()
    uv, wv, wn, zeta = d.symbols.uv, d.symbols.wv, d.symbols.wn, d.symbols.zeta
    u = sp.Symbol("u", real=True)
    assert d.rates[0] == wv
    assert sp.simplify(d.rates[1] - (wn ** 2 * (u - uv) - 2 * zeta * wn * wv)) == 0
    # a Butterworth pair (zeta = 1/sqrt 2) has its -3 dB point at wn exactly
    assert sp.simplify(d.bandwidth.subs(zeta, 1 / sp.sqrt(2)) - wn) == 0
    # the defaults: about 100 Hz, as the MPYE's published bandwidth
    p = wb.ServoParams.consistent()
    bw = float(d.bandwidth.subs({wn: p.spool_wn, zeta: p.spool_zeta})) / (2 * math.pi)
    assert 95 < bw < 105


def test_operating_point_has_the_spool_at_rest(spool_plant):
    op = spool_plant.operating_point(0.02)
    base = wb.operating_point(y0=0.02)
    np.testing.assert_array_equal(op.x[:4], base.x)
    assert op.x[4] == op.u and op.x[5] == 0.0 and op.options == SPOOL
    res = wb.simulate(spool_plant, wb.OpenLoop(op.u), 0.0, 0.5, x0=op.x)
    assert np.all(res.y == op.x[0]) and np.all(res.state("uv") == op.u)
    np.testing.assert_allclose(res.pa, op.x[2], atol=1e-3)   # the balance holds: < 1 mPa


def test_the_spool_lags_the_command(spool_plant):
    """A command step from rest: u_v follows the second-order lag (its closed-form step
    response), not the command; the integrator's RK4 (h = 1/3 ms, wn h = 0.21) tracks it
    within its global error, about (wn h)^4 / 100 of the 2 V step (measured 2.3e-5 V)."""
    op = spool_plant.operating_point()
    res = wb.simulate(spool_plant, wb.OpenLoop(7.0), 0.0, 0.02, x0=op.x, nsub=3)
    p = spool_plant.params
    wn, z = p.spool_wn, p.spool_zeta
    wd = wn * math.sqrt(1 - z * z)
    t = res.t[1:] - 0.0
    step = 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z * wn / wd * np.sin(wd * t))
    expect = op.u + (7.0 - op.u) * step
    np.testing.assert_allclose(res.state("uv")[1:], expect, rtol=0, atol=5e-5)


def test_the_side_follows_the_spool(spool_plant):
    """Forward at rest, then a reverse command: the leak paths swap when u_v crosses 5 V,
    inside a sample (one located switch more than the friction's), not at the command."""
    op = spool_plant.operating_point()
    res = wb.simulate(spool_plant, wb.OpenLoop(3.0), 0.0, 0.01, x0=op.x)
    uv = res.state("uv")
    k = int(np.flatnonzero(uv < 5.0)[0])
    assert k > 0                                           # the command switched at t = 0
    assert res.events[k - 1] >= 1                         # the side switch was located
    pl = wb.Plant()
    x4 = res.x[k - 1, :4]
    # while u_v >= 5 the chambers still see the forward paths
    d_var = spool_plant.rhs(res.x[k - 1], 3.0)
    assert d_var[2] != pl.rhs(x4, 3.0)[2]


def test_csv_round_trip_keeps_the_added_states(tmp_path, spool_plant):
    res = wb.simulate(spool_plant, wb.IncrementalPID.table4(), wb.reference.step(0.01), 0.05)
    path = tmp_path / "spool.csv"
    res.to_csv(path)
    back = wb.read_csv(path)
    assert back.state_names == res.state_names and back.state_units[4:] == ("V", "V/s")
    np.testing.assert_allclose(back.state("wv"), res.state("wv"), rtol=1e-9, atol=1e-12)
    assert ModelOptions.coerce(res.meta["model"]) == SPOOL     # every option is recorded


def test_linearization_has_the_spool_poles():
    p = wb.ServoParams.consistent()
    lin = wb.linearize(p, 0.0, model=SPOOL)
    assert lin.state_labels == ["y", "v", "Pa", "Pb", "uv", "wv"]
    poles = np.linalg.eigvals(np.asarray(lin.A))
    wn, z = p.spool_wn, p.spool_zeta
    want = -z * wn + 1j * wn * math.sqrt(1 - z * z)
    # the spool rows depend on the spool states only: its pair is exact (to rounding)
    assert np.min(np.abs(poles - want)) < 1e-6 * wn
    base = np.linalg.eigvals(np.asarray(wb.linearize(p, 0.0).A))
    for b in base:                                         # the plant's own poles are kept
        assert np.min(np.abs(poles - b)) <= 1e-6 * max(1.0, abs(b))


def test_to_nlsys_has_the_added_states(spool_plant):
    sys = spool_plant.to_nlsys(dt=1e-3)
    assert sys.nstates == 6 and sys.state_labels[4:] == ["uv", "wv"]


def test_a_fast_spool_approaches_the_static_valve():
    """As wn grows the lag vanishes: the pulse run approaches the base model's (the error
    falls by an order of magnitude from 100 Hz to 1 kHz)."""
    base = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.pulse(), 3.0,
                       nsub=3)                       # one step for all three: the lag alone
    errs = []
    for wn in (2 * math.pi * 100, 2 * math.pi * 1000):
        p = wb.ServoParams.consistent().replace(spool_wn=wn)
        res = wb.simulate(wb.Plant(p, model=SPOOL), wb.IncrementalPID.table4(),
                          wb.reference.pulse(), 3.0, nsub=3)
        errs.append(np.abs(res.y - base.y).max())
    assert errs[1] < 0.1 * errs[0]
