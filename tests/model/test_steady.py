"""Library pieces the model-options study used to keep (issue 23, item 3): the static friction
curve read from each generated model (workbench.model.steady) and the substeps of a run that
fixes them (workbench.model.accuracy.law_substeps)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import workbench as wb
from workbench.model import DEFAULT_NSUB, LAW_V_MAX, law_substeps, static_friction
from workbench.model.friction.lugre import lugre_nsub

P = wb.ServoParams.consistent()


def test_static_friction_is_read_from_each_model():
    """Eq. 22 slides at Fsfmax in the band and on its line above; the F_stop variant at F_stop;
    Stribeck on its curve plus the viscous part; LuGre's steady state is the Stribeck curve
    (tolerances: the right-hand side's rounding, 1e-9 N; LuGre's bisection of the bristle
    state, 1e-6 N)."""
    v = [0.05, 0.3]
    base = static_friction(v, P)
    assert base == pytest.approx([P.Fsfmax, P.Fdf + P.beta * 0.3], abs=1e-9)
    assert np.array_equal(base, static_friction(v, P, {"friction": "zeroband"}))
    stop = static_friction(v, P, {"friction": "zeroband_stop"})
    assert stop[0] == pytest.approx(P.F_stop, abs=1e-9)
    g = P.Fc + (P.Fs - P.Fc) * math.exp(-(0.3 / P.vs) ** 2)
    assert static_friction([0.3], P, {"friction": "stribeck"})[0] == pytest.approx(
        g + P.sigma2 * 0.3, abs=1e-9)
    assert static_friction(v, P, {"friction": "lugre"}) == pytest.approx(
        static_friction(v, P, {"friction": "stribeck"}), abs=1e-6)


def test_static_friction_opposes_the_motion_and_ignores_the_pressure_level():
    """Friction is odd in v on Eq. 22; the mean chamber pressure about which the pushing force
    is set does not change it (the friction law depends on v only)."""
    f = static_friction([-0.3, 0.3], P)
    assert f[0] == pytest.approx(-f[1], abs=1e-9)
    assert static_friction([0.3], P, pressure=4e5) == pytest.approx(f[1:], abs=1e-9)


def test_law_substeps_is_the_default_or_what_the_law_needs():
    """The base model and the laws without dynamics of their own fix DEFAULT_NSUB; LuGre's
    bristles need lugre_nsub up to v_max when that is more."""
    for law in ("zeroband", "zeroband_stop", "stribeck"):
        assert law_substeps(P, {"friction": law}) == DEFAULT_NSUB
    assert law_substeps(P) == DEFAULT_NSUB
    want = max(DEFAULT_NSUB, lugre_nsub(P, LAW_V_MAX))
    assert law_substeps(P, {"friction": "lugre"}) == want > DEFAULT_NSUB
    assert law_substeps(P, {"friction": "lugre"}, v_max=0.1) == DEFAULT_NSUB
    assert law_substeps(P, {"friction": "lugre"}, v_max=2.0) == lugre_nsub(P, 2.0)


@pytest.mark.parametrize("kw, match", [(dict(v_max=0.0), "v_max"), (dict(v_max=-1.0), "v_max"),
                                       (dict(Ts=0.0), "Ts")])
def test_law_substeps_rejects_bad_inputs(kw, match):
    with pytest.raises(ValueError, match=match):
        law_substeps(P, **kw)


def test_law_substeps_rejects_a_wrong_params_type():
    with pytest.raises(TypeError, match="params"):
        law_substeps({"mass": 1.0})


@pytest.mark.parametrize("pressure", [-1.0, 0.0, float("nan")])
def test_static_friction_names_a_bad_pressure(pressure):
    with pytest.raises(ValueError, match=r"pressure must be"):
        static_friction([0.1], P, pressure=pressure)
