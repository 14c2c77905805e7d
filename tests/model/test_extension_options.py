"""The options centre and friction through the mechanism: off is the base model, each variant
module declares its law and modes and equals its symbolic model, combinations with the spool
work, and the added state reaches the operating point, CSV, linearization and python-control."""
import numpy as np
import pytest
import sympy as sp

import workbench as wb
from workbench import _generated
from workbench.model import variants
from workbench.model.compiled import BASE
from workbench.model.friction import LAWS
from workbench.options import ModelOptions
from workbench.params import ParameterError
from workbench.symbolic.symbols import PARAMS, u

P = wb.ServoParams.consistent()
VARIANTS = [ModelOptions(centre="continuous"), ModelOptions(friction="zeroband_stop"),
            ModelOptions(friction="stribeck"), ModelOptions(friction="lugre")]


def test_defaults_are_the_paper_model():
    """centre="paper", friction="zeroband" are the defaults and the base model: the same
    module, the same compiled kernels, the same pulse run bit for bit."""
    o = ModelOptions()
    assert (o.centre, o.friction, o.tag) == ("paper", "zeroband", "base")
    for off in ({"centre": "paper"}, {"friction": "zeroband"},
                ModelOptions(spool=False, centre="paper", friction="zeroband")):
        assert variants.module(off) is _generated
        assert wb.Plant(model=off).kernels is BASE
    a = wb.simulate(wb.Plant(model={"centre": "paper", "friction": "zeroband"}),
                    wb.IncrementalPID.table4(), wb.reference.pulse(), 3.0)
    b = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.pulse(), 3.0)
    np.testing.assert_array_equal(a.x, b.x)
    assert _generated.FRICTION == "zeroband" and _generated.FRICTION_STATE == -1


@pytest.mark.bad_input
@pytest.mark.parametrize("model, exc, match", [
    ({"centre": 1}, TypeError, "centre must be one of 'paper', 'continuous', got int 1"),
    ({"centre": "middle"}, ValueError, "centre must be one of 'paper', 'continuous', got"),
    ({"friction": None}, TypeError, "friction must be one of .*got NoneType None"),
    ({"friction": "coulomb"}, ValueError, "friction must be one of 'zeroband', "
                                          "'zeroband_stop', 'stribeck', 'lugre', got"),
])
def test_bad_options(model, exc, match):
    with pytest.raises(exc, match=match):
        wb.Plant(model=model)


@pytest.mark.bad_input
def test_zeroband_stop_needs_f_stop_below_fsfmax():
    """The paper preset's Fsfmax (3.19 N) is below the default F_stop (22.1 N)."""
    with pytest.raises(ParameterError, match="F_stop must be <= Fsfmax = 3.1891 N"):
        wb.Plant(wb.ServoParams.paper(), model={"friction": "zeroband_stop"})
    wb.Plant(wb.ServoParams.paper().replace(F_stop=2.2), model={"friction": "zeroband_stop"})
    with pytest.raises(ParameterError, match="Fc must be <= Fs"):
        P.replace(Fc=40.0)


def test_tags():
    assert ModelOptions(centre="continuous").tag == "continuous"
    assert ModelOptions(spool=True, friction="zeroband_stop").tag == "spool-zeroband_stop"


@pytest.mark.parametrize("opts", VARIANTS, ids=lambda o: o.tag)
def test_variant_declares_its_law_and_modes(opts):
    """The generated module names its friction law (which the registry maps to its guards),
    the friction-mode codes its guards assign, and generates only the modes it has."""
    mod = variants.module(opts)
    assert mod.FRICTION == opts.friction and mod.FRICTION in LAWS
    want = {"zeroband": ("slip", "band", "stick"), "zeroband_stop": ("slip", "band", "stick"),
            "stribeck": ("slip", "stick"), "lugre": ("slip", "stick")}[opts.friction]
    assert mod.MODES == want
    assert hasattr(mod, "core_forward_band") == ("band" in want)
    assert mod.MODE_NAMES == _generated.MODE_NAMES            # the codes are shared
    if opts.centre == "continuous":
        assert mod.PATH_KINDS["forward"] == ("orifice+gap", "gap", "gap", "orifice+gap")


@pytest.mark.parametrize("opts", VARIANTS, ids=lambda o: o.tag)
def test_variant_rhs_equals_its_symbolic_model(opts):
    """Each generated mode's dx/dt at seeded random states equals the lambdified symbolic f
    (the same expressions in another order of floating-point operations: rtol 1e-10)."""
    d = wb.symbolic.derive(opts)
    mod = variants.module(opts)
    pv = P.vector()
    rng = np.random.default_rng(41)
    for side in ("forward", "reverse"):
        for mode in mod.MODES:
            fn = sp.lambdify([*d.states, u, d.s_v, *PARAMS], list(d.f_all[side][mode]),
                             modules="math")
            gen = getattr(mod, f"f_{side}_{mode}")
            for _ in range(6):
                x = [rng.uniform(-0.09, 0.09), rng.choice([-1, 1]) * rng.uniform(0.01, 0.5),
                     *rng.uniform(1.1e5, 5.9e5, 2)]
                x += list(rng.uniform(-2e-4, 2e-4, len(d.states) - 4))
                uu = 5 + rng.uniform(0.0, 4.0) * (1 if side == "forward" else -1)
                sv = float(np.sign(x[1]))
                want = np.array(fn(*x, uu, sv, *pv))
                got = np.array(gen(tuple(x), uu, sv, pv))
                np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)


def test_combination_with_the_spool():
    """spool + continuous centre + LuGre: seven states in order (the base four, the spool's,
    the bristles'), the rest state at the centre with the spool at 5 V and zb = 0, the first
    pulse (12 s) run through, and a linear model with both added pairs (the spool's exactly,
    the bristles' near sqrt(sigma0 / m))."""
    opts = ModelOptions(spool=True, centre="continuous", friction="lugre")
    plant = wb.Plant(P, model=opts)
    assert plant.state_names == ("y", "v", "Pa", "Pb", "uv", "wv", "zb")
    assert plant.model.FRICTION_STATE == 6 and plant.model.SIDE_STATE == 4
    op = plant.operating_point(0.0)
    assert op.u == 5.0 and op.x[4] == 5.0 and op.x[5] == 0.0 and op.x[6] == 0.0
    res = wb.simulate(plant, wb.IncrementalPID.table4(), wb.reference.pulse(), 12.0)
    assert np.all(np.isfinite(res.x))
    assert res.y[-1] == pytest.approx(0.0782, abs=1e-3)   # on its way to +90 mm (measured)
    lin = wb.linearize(P, op)
    poles = np.linalg.eigvals(np.asarray(lin.A))
    wn, z = P.spool_wn, P.spool_zeta
    assert np.min(np.abs(poles - (-z * wn + 1j * wn * np.sqrt(1 - z * z)))) < 1e-6 * wn
    w_b = np.sqrt(P.sigma0 / P.mass)
    assert np.any(np.abs(np.abs(poles) - w_b) < 0.05 * w_b)


def test_csv_and_nlsys_carry_the_bristle_state(tmp_path):
    plant = wb.Plant(P, model={"friction": "lugre"})
    res = wb.simulate(plant, wb.IncrementalPID.table4(), wb.reference.step(0.01), 0.3)
    path = tmp_path / "lugre.csv"
    res.to_csv(path)
    back = wb.read_csv(path)
    assert back.state_names[4] == "zb" and back.state_units[4] == "m"
    np.testing.assert_allclose(back.state("zb"), res.state("zb"), rtol=1e-9, atol=1e-15)
    assert ModelOptions.coerce(res.meta["model"]).friction == "lugre"
    sampled = plant.to_nlsys(dt=1e-3)
    assert sampled.nstates == 5 and sampled.state_labels[4] == "zb"
    cont = plant.to_nlsys()
    assert cont.friction == "lugre" and cont.nstates == 5
    with pytest.raises(ValueError, match="friction must be one of 'lugre'"):
        plant.to_nlsys(friction="tanh")


def test_stribeck_nlsys_viscous_is_the_linear_model():
    """control.linearize of the Stribeck model's viscous continuous system at rest gives
    -sigma2/m in d(dv/dt)/dv, as workbench.linearize does (the Stribeck slope vanishes at
    v = 0)."""
    import control as ct
    plant = wb.Plant(P, model={"friction": "stribeck"})
    op = plant.operating_point()
    nl = plant.to_nlsys(friction="viscous")
    a = float(ct.linearize(nl, op.x, [op.u]).A[1, 1])
    assert a == pytest.approx(-P.sigma2 / P.mass, rel=1e-6)
    assert float(wb.linearize(P, op).A[1, 1]) == pytest.approx(-P.sigma2 / P.mass, rel=1e-12)


def test_model_options_is_exported_from_the_package():
    """``wb.ModelOptions`` is :class:`workbench.options.ModelOptions` (a lazy name of the
    package, listed in ``wb.__all__``), and the plant takes it."""
    assert wb.ModelOptions is ModelOptions
    assert "ModelOptions" in wb.__all__ and "ModelOptions" in dir(wb)
    assert wb.Plant(model=wb.ModelOptions(spool=True)).options.tag == "spool"
