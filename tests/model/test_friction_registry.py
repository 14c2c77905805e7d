"""A friction law is one object (workbench.model.friction): the registry every caller asks, the
protocol's checker, and a law added from this file alone (the Dahl law with a viscous term: its
symbolic law, its guards' templates and its FrictionLaw below, no library edit) running in
simulate, linearize, the accuracy budget, the continuous-time plant and the after-run hook."""
import sys

import numpy as np
import pytest
import sympy as sp

import workbench as wb
from workbench import options as options_module
from workbench.model import friction
from workbench.model.accuracy import probe_error
from workbench.model.friction.common import (held_at, pressure_force, sign,  # noqa: F401
                                             stop_gap, stop_mode)
# the Dahl law holds at the end stops as LuGre does (released once Fp - sigma0 z points back
# into the stroke): its guards are LuGre's templates, compiled from this module (specialise
# takes the TEMPLATES of the law's guards module from its namespace)
from workbench.model.friction.lugre import (SUBSTEP_MARGIN, classify, gfun,  # noqa: F401
                                            lugre_nsub, net_force, triggered)
from workbench.options import ModelOptions
from workbench.symbolic.friction_laws import law_namespace
from workbench.symbolic.motion import derive_motion
from workbench.symbolic.symbols import P as PSYM
from workbench.symbolic.symbols import v as v_sym

P = wb.ServoParams.consistent()


# ---------------------------------------------------------------- the Dahl law, in this file
#: Bound by specialisation: the generated model module (the guards' templates below).
model = None
#: The guards' templates, in dependency order: the shared pieces, then the law's own.
TEMPLATES = ("sign", "pressure_force", "held_at", "stop_gap", "stop_mode", "net_force",
             "classify", "triggered", "gfun")

#: The Dahl law's bristle deflection [m]: its state.
z_d = sp.Symbol("z_d", real=True)


def dahl_model():
    """Dahl's law with a viscous term: ``dz/dt = v - sigma0 |v| z / Fc``, ``Ff = sigma0 z +
    sigma2 v`` (LuGre with sigma1 = 0 and Fs = Fc)."""
    mo = derive_motion()
    zdot = v_sym - PSYM["sigma0"] * sp.Abs(v_sym) * z_d / PSYM["Fc"]
    F = PSYM["sigma0"] * z_d + PSYM["sigma2"] * v_sym
    return law_namespace("dahl", (("slip", (mo.Fp - F) / PSYM["mass"]),
                                  ("stick", sp.Integer(0))), F,
                         states=((z_d, "zd", "m"),),
                         rates={"slip": [zdot], "stick": [zdot.subs(v_sym, 0)]},
                         rest=(lambda u_r, P_r: sp.Integer(0),))


class Dahl(friction.FrictionLaw):
    """The toy law: everything the package asks of a law, declared here."""

    name = "dahl"
    title = "the Dahl law"
    guards = sys.modules[__name__]
    modes = ("slip", "endstop")
    relations = (("Fc", "<=", "Fsfmax"),)
    continuous = ("dahl",)
    coulomb = ()
    slider_states = ("zd",)
    substep_margin = SUBSTEP_MARGIN
    static = "Fc"                   # no stiction: the bristles give way at the Coulomb level

    def __init__(self):
        self.peaks = []

    def derive(self):
        return dahl_model()

    def stable_substeps(self, params, v_max, Ts=1e-3):
        return lugre_nsub(params, v_max, Ts)        # the same bristle relaxation

    def after_run(self, params, v_peak, Ts, nsub):
        self.peaks.append((v_peak, nsub))

    def rest_stiffness(self, params):
        return params.sigma0

    def held_states(self, params, fp):
        return (fp / params.sigma0,)                # the bristles carry the force at rest


DAHL = Dahl()
#: The LuGre law's parameters under which it is this Dahl law.
LUGRE_AS_DAHL = P.replace(sigma1=0.0, Fs=P.Fc)


@pytest.fixture(scope="module", autouse=True)
def registered():
    """The Dahl law registered for this module's tests (and removed after them)."""
    friction.register(DAHL)
    yield DAHL
    friction.unregister("dahl")


# ---------------------------------------------------------------- the registry and checker
def test_every_caller_reads_one_registry():
    """The model options' values, the registry and the generated models' FRICTION_MODES are
    one list: the package's four laws in order, then the one registered here."""
    assert tuple(friction.LAWS) == options_module.FRICTIONS == (
        "zeroband", "zeroband_stop", "stribeck", "lugre", "dahl")
    assert ModelOptions(friction="dahl").law is DAHL
    for name, law in friction.LAWS.items():
        assert friction.get_law(name) is law and friction.check_law(law) is law
    assert wb.Plant().law is friction.get_law("zeroband")


@pytest.mark.bad_input
def test_a_second_law_under_a_registered_name_is_refused():
    with pytest.raises(ValueError, match=r"friction law 'dahl' is registered already"):
        friction.register(Dahl())
    assert friction.register(DAHL) is DAHL                  # the same object: a no-op
    with pytest.raises(ValueError, match=r"friction law 'lugre' is the package's own"):
        friction.unregister("lugre")


@pytest.mark.bad_input
@pytest.mark.parametrize("attrs, match", [
    (dict(name="not a name"), r"name must be a Python identifier, got 'not a name'"),
    (dict(title=""), r"'dahl' \(Broken\): title must name the law"),
    (dict(guards=np), r"guards numpy must list its templates in a tuple TEMPLATES"),
    (dict(modes=("slip",)), r"modes must be a tuple of stick, band, slip, endstop with "
                            r"'endstop'"),
    (dict(modes=("glide", "endstop")), r"modes must be a tuple of"),
    (dict(relations=(("Fc", "=", "Fs"),)), r"relations must be \(field, operator, other"),
    (dict(relations=(("Fcc", "<", "Fs"),)), r"relations must be .* got \('Fcc'"),
    (dict(continuous=("smooth",)), r"continuous must be a non-empty tuple of 'tanh', "
                                   r"'viscous' or the law's own name 'dahl'"),
    (dict(continuous=()), r"continuous must be a non-empty tuple"),
    (dict(coulomb=("Fq",)), r"coulomb must be a tuple of ServoParams fields"),
    (dict(slider_states="zd"), r"slider_states must be a tuple of state names"),
    (dict(static="F_s"), r"static must be the ServoParams field of its static level"),
    (dict(held_states=None), r"has no held_states\(\) method"),
    (dict(derive=None), r"has no derive\(\) method"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_the_checker_names_the_law_and_what_is_wrong(attrs, match):
    Broken = type("Broken", (Dahl,), attrs)
    with pytest.raises(TypeError, match=match):
        friction.register(Broken())


@pytest.mark.bad_input
def test_guards_that_are_not_templates_are_refused(monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "gfun", lambda x, mode, s, p: 0.0)
    with pytest.raises(TypeError, match=r"guards .*\.gfun must be a template"):
        friction.check_law(DAHL)


@pytest.mark.bad_input
def test_an_unknown_law_lists_the_registered_ones():
    with pytest.raises(ValueError, match=r"friction must be one of 'zeroband', .*'dahl', got "
                                         r"'coulomb'"):
        ModelOptions(friction="coulomb")


@pytest.mark.bad_input
def test_the_laws_relations_are_checked_with_the_law_named():
    with pytest.raises(wb.ParameterError, match=r"^Fc must be <= Fsfmax = 10 N for "
                                                r"friction='dahl', got 18.303$"):
        wb.Plant(P.replace(Fsfmax=10.0, Fdf=10.0), model={"friction": "dahl"})
    assert ModelOptions(friction="dahl").relations() == (
        ("Fc", "<=", "Fsfmax", " N for friction='dahl'"),)


def test_the_studies_ask_the_law():
    """The design targets' static level and the robust study's substeps come from the law:
    the Dahl law breaks away at its Fc and, having dynamics of its own (its stable_substeps),
    gets the substeps it asks for; a law without them is left to the accuracy budget."""
    from workbench.design import robust, targets
    from workbench.model.plant import DEFAULT_NSUB
    assert targets.static_level(P, {"friction": "dahl"}) == P.Fc
    assert targets.static_level(P, {"friction": "stribeck"}) == P.Fs
    assert DAHL.stiff and not friction.get_law("stribeck").stiff
    want = max(DEFAULT_NSUB, lugre_nsub(P, robust.LUGRE_V_MAX))
    assert robust._option_case(P, {"friction": "dahl"}) == {"model": {"friction": "dahl"},
                                                           "nsub": want}
    assert robust._option_case(P, {"friction": "stribeck"}) == {
        "model": {"friction": "stribeck"}}


@pytest.mark.bad_input
def test_a_symbolic_law_without_its_modes_is_refused():
    with pytest.raises(TypeError, match=r"friction law 'x': accels must give dv/dt once for "
                                        r"'slip' and 'stick'"):
        law_namespace("x", (("slip", sp.Integer(0)),), sp.Integer(0))
    with pytest.raises(TypeError, match=r"its 1 added state\(s\) need a rest value each"):
        law_namespace("x", (("slip", sp.Integer(0)), ("stick", sp.Integer(0))),
                      sp.Integer(0), states=((z_d, "zd", "m"),), rates={"slip": [z_d]})


# ---------------------------------------------------------------- the Dahl law at work
@pytest.fixture(scope="module")
def dahl():
    return wb.Plant(LUGRE_AS_DAHL, model={"friction": "dahl"})


def test_a_law_from_a_test_file_runs_in_simulate(dahl):
    """The Dahl law, registered above, runs in wb.simulate: its generated model has its state,
    the accuracy budget takes its substep advice, the loop calls its after-run hook with the
    run's peak speed, and it is LuGre with sigma1 = 0 and Fs = Fc (the same law through
    other sympy expressions: the runs agree to rounding, 1e-12 m)."""
    assert dahl.state_names == ("y", "v", "Pa", "Pb", "zd") and dahl.model.X_ZD == 4
    assert dahl.model.FRICTION_MODES == ("slip", "endstop")
    assert dahl.law is DAHL
    DAHL.peaks.clear()
    res = wb.simulate(dahl, wb.IncrementalPID.table4(), wb.reference.pulse(), t_end=3.0)
    (v_peak, nsub), = DAHL.peaks
    assert v_peak == pytest.approx(np.max(np.abs(res.v)), rel=0) and nsub == res.meta["nsub"]
    assert res.meta["model"]["friction"] == "dahl"
    _, vmax = probe_error(dahl, 1e-3, res.meta["nsub"])
    assert res.meta["nsub"] >= DAHL.nsub_advice(dahl.params, vmax, 1e-3) > 1
    lugre = wb.simulate(wb.Plant(LUGRE_AS_DAHL, model={"friction": "lugre"}),
                        wb.IncrementalPID.table4(), wb.reference.pulse(), t_end=3.0,
                        nsub=res.meta["nsub"])
    np.testing.assert_allclose(res.y, lugre.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.x[:, 4], lugre.x[:, 4], rtol=0, atol=1e-12)
    from workbench.design import targets              # the bristles carry Fp at rest
    x = targets.rest_state(LUGRE_AS_DAHL, {"friction": "dahl"}, 0.0, 5.1e5, 5e5)
    assert x[dahl.model.X_ZD] == LUGRE_AS_DAHL.A * 1e4 / LUGRE_AS_DAHL.sigma0


def test_a_law_from_a_test_file_runs_in_linearize(dahl):
    """wb.linearize of the Dahl model: the bristle pair (named by the law's slider_states),
    its stiffness in the natural-frequency estimate (rest_stiffness), the same matrices as
    LuGre with sigma1 = 0 and Fs = Fc (to rounding: 1e-9 relative), and the law's own
    continuous-time system."""
    lin = wb.linearize(LUGRE_AS_DAHL, 0.0, model={"friction": "dahl"})
    ref = wb.linearize(LUGRE_AS_DAHL, 0.0, model={"friction": "lugre"})
    np.testing.assert_allclose(lin.A, ref.A, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(lin.B, ref.B, rtol=1e-9, atol=0)
    st = wb.linear.structure(lin)
    assert [m.kind for m in st.modes] == [m.kind for m in wb.linear.modes(ref)]
    assert "bristle" in [m.kind for m in st.modes]
    assert st.omega_n_estimate == pytest.approx(
        wb.linear.natural_frequency_estimate(LUGRE_AS_DAHL, ref.op), rel=1e-12)
    nl = dahl.to_nlsys(friction="dahl")
    assert nl.friction == "dahl" and nl.name == "servo_dahl"
    with pytest.raises(ValueError, match=r"the Dahl law has no smoothing scale"):
        dahl.to_nlsys(friction="dahl", v_smooth=1e-3)
    with pytest.raises(ValueError, match=r"friction must be one of 'dahl', got 'tanh'"):
        dahl.to_nlsys(friction="tanh")
