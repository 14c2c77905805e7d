"""Bisection and least squares on records with known truth (workbench.identification.calibrate).

The shipped example's hidden truth (C = 0.58, mass 0.55 kg, Fdf 24 N) is described in
tests/identification/test_synthetic.py.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import workbench as wb
import workbench.identification as ident

TRUTH = ident.EXAMPLE_TRUTH


@pytest.mark.parametrize("method", ["dichotomous", "signed"])
@pytest.mark.parametrize("tol", [1e-3, 1e-4])
def test_bisection_recovers_c_from_noise_free_data(rig_noise_free, method, tol):
    data, _ = rig_noise_free
    b = ident.bisect(data, "C", (0.3, 1.0), tol=tol, method=method)
    # the truth stays in the bracket at every step; the midpoint is within tol / 2
    assert abs(b.value - 0.58) <= tol / 2
    assert b.bracket[1] - b.bracket[0] <= tol
    assert b.params.C == b.value and b.metric.stable.mean_abs < 1e-4
    assert b.nfev == len({h["value"] for h in b.history})        # each value replayed once

@pytest.mark.parametrize("method", ["dichotomous", "signed"])
def test_bisection_recovers_c_from_noisy_example_within_2_percent(rig_example, method):
    # every other parameter at the preset's (wrong) values: mass 0.5 kg, Fdf 26.298 N
    b = ident.bisect(rig_example, "C", (0.3, 1.0), method=method)
    assert abs(b.value / TRUTH["C"] - 1) < 0.02
    assert abs(b.value / TRUTH["C"] - 1) < 0.002       # what it actually achieves (0.03 %)

def test_bisection_open_loop_replay(rig_example):
    b = ident.bisect(rig_example, "C", (0.3, 1.0), ident.ReplaySpec(replay="open"), tol=1e-4)
    assert abs(b.value / TRUTH["C"] - 1) < 0.02

@pytest.mark.parametrize("kw,message", [
    (dict(bracket=(0.3, 0.5)), r"holds no minimum .* at or above 0.5"),
    (dict(bracket=(0.7, 1.0)), r"holds no minimum .* at or below 0.7"),
    (dict(bracket=(0.3, 0.5), method="signed"), r"holds no sign change of the lead"),
])
def test_bisection_fails_clearly(rig_noise_free, kw, message):
    with pytest.raises(ident.CalibrationError, match=message):
        ident.bisect(rig_noise_free[0], "C", **kw)

@pytest.mark.parametrize("kw,message", [
    (dict(bracket=(0.8, 0.3)), r"lo < hi"),
    (dict(bracket=(0.3,)), r"bracket must be two numbers"),
    (dict(bracket=(0.3, 1.5)), r"bracket end C = 1.5 is not a valid parameter"),
    (dict(tol=0.0), r"tol must be > 0"),
    (dict(tol=2.0), r"smaller than the bracket width"),
    (dict(name="colour"), r"name must be a ServoParams field"),
    (dict(method="golden"), r"method must be 'dichotomous' or 'signed'"),
    (dict(bracket=("a", 1.0)), r"bracket must be two numbers"),
    (dict(bracket=(float("nan"), 1.0)), r"bracket lo must be finite"),
    (dict(max_iter=0), r"max_iter must be an integer >= 1"),
])
def test_bisection_bad_input(rig_noise_free, kw, message):
    with pytest.raises(ValueError, match=message):
        ident.bisect(rig_noise_free[0], **kw)

def test_least_squares_recovers_hidden_parameters(rig_example):
    fit = ident.fit_parameters(rig_example, ("C", "mass", "Fdf"))
    v = fit.values
    # stated tolerances: C 0.5 %, mass 5 %, Fdf 3 % (achieved: 1e-4 %, 0.4 %, 0.1 %)
    assert abs(v["C"] / TRUTH["C"] - 1) < 0.005
    assert abs(v["mass"] / TRUTH["mass"] - 1) < 0.05
    assert abs(v["Fdf"] / TRUTH["Fdf"] - 1) < 0.03
    for n in fit.names:
        assert 0 < fit.std[n] <= fit.std_ar1[n] and math.isfinite(fit.std_ar1[n])
    assert fit.success and fit.correlation.shape == (3, 3)
    assert_allclose(np.diag(fit.correlation), 1.0, rtol=1e-12)
    assert fit.metric.stable.mean_abs < 1e-4

@pytest.mark.parametrize("kw,message", [
    (dict(names=("C", "colour")), r"'colour' is not a ServoParams field"),
    (dict(names=("C", "C")), r"names must be distinct"),
    (dict(names=("C",), bounds=dict(mass=(0.1, 1))), r"bounds given for \['mass'\]"),
    (dict(names=("C",), bounds=dict(C=(0.7, 0.9))), r"start value C = 0.625 is outside"),
    (dict(names=("C",), bounds=dict(C=(0.9, 0.7))), r"lo < hi"),
    (dict(names=("Fdf", "Fsfmax")), r"needs Fdf's upper bound"),
    (dict(names=("L0",)), r"no default for 'L0'"),
    (dict(names=("C",), window=-1), r"window must be >= 0 s"),
    (dict(names=("C",), diff_step=0.9), r"diff_step must be in"),
    (dict(names=("C",), x0=dict(mass=0.5)), r"x0 names \['mass'\]"),
    (dict(names=("C",), bounds=dict(C=0.7)), r"bounds for C must be \(lo, hi\), got 0.7"),
    (dict(names=("C",), bounds=dict(C=(0.1, float("inf")))), r"bounds\['C'\] hi must be finite"),
    (dict(names=("C",), max_nfev=0), r"max_nfev must be an integer >= 1"),
])
def test_least_squares_bad_input(rig_noise_free, kw, message):
    with pytest.raises(ValueError, match=message):
        ident.fit_parameters(rig_noise_free[0], **kw)

def test_fitting_a_subset_biases_it(rig_example):
    """Fit C and mass but leave Fdf at the preset's 26.3 N (truth 24 N): C still comes out
    right, the mass absorbs the friction error (0.354 kg for 0.55, figures/validation). A fit
    is only as good as the parameters it is not fitting."""
    fit = ident.fit_parameters(rig_example, ("C", "mass"))
    assert abs(fit.values["C"] / TRUTH["C"] - 1) < 0.005
    assert fit.values["mass"] < 0.9 * TRUTH["mass"]


# ============================================================================ the specification
@pytest.mark.parametrize("kw,exc,message", [
    (dict(replay="half"), ValueError, r"replay must be one of 'closed', 'open', got 'half'"),
    (dict(supply="tank"), ValueError, r"supply must be one of 'params', 'measured'"),
    (dict(stable_from="later"), ValueError, r"stable_from must be 'first_edge' or a time"),
    (dict(stable_from=-1.0), ValueError, r"stable_from must be >= 0 s"),
    (dict(stable_from=None), TypeError, r"stable_from must be 'first_edge' or a time"),
    (dict(edge_skip=-0.1), ValueError, r"edge_skip must be >= 0 s"),
    (dict(u0="5"), TypeError, r"u0 must be a number \[V\]"),
    (dict(nsub=0), ValueError, r"nsub must be an integer >= 1"),
    (dict(controller="pid"), TypeError, r"controller must have step"),
    (dict(params=dict(C=0.5)), TypeError, r"params must be a ServoParams"),
])
def test_replay_spec_rejects_bad_fields(kw, exc, message):
    with pytest.raises(exc, match=message):
        ident.ReplaySpec(**kw)


def test_replay_spec_shorthands_and_wrong_types(rig_noise_free):
    p = wb.ServoParams.consistent().replace(C=0.58)
    assert ident.ReplaySpec.coerce(p).params is p
    assert ident.ReplaySpec.coerce(None) == ident.ReplaySpec()
    with pytest.raises(TypeError, match=r"spec must be a ReplaySpec \(or ServoParams\), got str"):
        ident.bisect(rig_noise_free[0], "C", (0.3, 1.0), "closed")
    with pytest.raises(TypeError, match=r"bisect\(\) got an unexpected keyword argument "
                                        r"'colour'"):
        ident.bisect(rig_noise_free[0], colour="red")
    with pytest.raises(TypeError, match=r"fit_parameters\(\) got an unexpected keyword"):
        ident.fit_parameters(rig_noise_free[0], ("C",), windw=1.0)


def test_the_old_keyword_arguments_still_work_for_one_release(rig_noise_free):
    data, _ = rig_noise_free
    spec = ident.ReplaySpec(replay="open", stable_from=2.0)
    new = ident.bisect(data, "C", (0.5, 0.7), spec, tol=1e-2)
    with pytest.warns(DeprecationWarning, match=r"bisect\(\.\.\., replay=, stable_from=\) "
                                                r"is deprecated.*spec=ReplaySpec"):
        old = ident.bisect(data, "C", (0.5, 0.7), tol=1e-2, replay="open", stable_from=2.0)
    assert old.value == new.value and old.history == new.history and old.spec == spec
    with pytest.warns(DeprecationWarning, match=r"fit_parameters\(\.\.\., params=\)"):
        fit = ident.fit_parameters(data, ("C",), params=data_params(), max_nfev=3)
    assert fit.spec.params.C == 0.6


def data_params():
    return wb.ServoParams.consistent().replace(C=0.6)


# ============================================================================ unconstrained
@pytest.fixture(scope="module")
def at_the_stop():
    """5 s at the end stop, reference on the stop: nothing moves, no edge."""
    return ident.synthetic_rig_data(wb.ServoParams.consistent(),
                                    reference=wb.reference.constant(-0.1), t_end=5.0, y0=-0.1,
                                    seed=1, source="stop.csv")


@pytest.mark.parametrize("method", ["dichotomous", "signed"])
def test_bisection_refuses_a_record_that_does_not_constrain_the_parameter(at_the_stop, method):
    with pytest.raises(ident.CalibrationError,
                       match=r"the record does not constrain C: the metric changes by 0 % "
                             r"across the bracket \[0.3, 1\] .*; a record needs reference "
                             r"edges / motion"):
        ident.bisect(at_the_stop, "C", (0.3, 1.0), method=method)
    with pytest.raises(ident.CalibrationError, match=r"does not constrain mass"):
        ident.bisect(at_the_stop, "mass", (0.2, 2.0), method=method)


def test_least_squares_refuses_a_parameter_with_a_zero_jacobian_column(at_the_stop):
    with pytest.raises(ident.CalibrationError,
                       match=r"the record does not constrain C: a 2 % step of it changes the "
                             r"window residuals by 0 % .*Jacobian column is ~0"):
        ident.fit_parameters(at_the_stop, ("C", "mass"))


def test_least_squares_reports_the_sensitivity(rig_example):
    fit = ident.fit_parameters(rig_example, ("C",), max_nfev=5)
    assert fit.sensitivity["C"] > 10           # measured 17 after 5 replays (1000 at the fit)


def _search(f, method="dichotomous", lo=0.3, hi=1.0, tol=1e-3):
    """The bisection core on a function of C (no replays): history of evaluations."""
    from workbench.identification.calibrate import _search as search
    return search(lambda x, step: (f(x), f(x) * np.sign(x - 0.567)), "C", lo, hi, tol, method,
                  60)


@pytest.mark.parametrize("method", ["dichotomous", "signed"])
def test_noise_level_changes_do_not_pass_as_a_calibration(method):
    """The metric changes at noise level only (1e-5 relative, minimum at 0.567): refused."""
    def f(x):
        return 4e-6 * (1.0 + 1e-5 * (x - 0.567) ** 2)
    with pytest.raises(ident.CalibrationError, match=r"does not constrain C: the metric changes "
                                                     r"by 0.00018 %"):
        _search(f, method)


@pytest.mark.parametrize("method", ["dichotomous", "signed"])
def test_a_metric_that_changes_by_more_than_the_threshold_is_bisected(method):
    def f(x):                                     # 0.2 % across the bracket: constrained
        return 4e-6 * (1.0 + 0.01 * (x - 0.567) ** 2)
    a, b, steps, _ = _search(f, method)
    assert abs(0.5 * (a + b) - 0.567) <= 5e-4 and b - a <= 1e-3


# ============================================================================ records that mislead
def _still_reference(data):
    """The record with its reference held at its first value: the slider still moves (from
    the stop to -90 mm at the start), the reference never does."""
    import dataclasses
    return dataclasses.replace(data, r=np.full_like(data.r, data.r[0]), source="still.csv")


@pytest.mark.bad_input
@pytest.mark.parametrize("method", ["dichotomous", "signed"])
def test_a_record_whose_reference_never_moves_does_not_advise_widening_past_c_1(rig_example,
                                                                                 method):
    with pytest.raises(ident.CalibrationError) as info:
        ident.bisect(_still_reference(rig_example), "C", (0.3, 1.0), method=method)
    text = str(info.value)
    assert "widen the bracket" not in text, text
    assert ("the record's reference never moves (r = -90 mm throughout), so it does not excite "
            "C: calibrate on a record whose reference moves") in text, text
    assert "still.csv is 20 s long (20001 samples at 0.001 s)" in text, text


def test_a_bracket_at_the_end_of_the_documented_range_is_not_to_be_widened():
    from workbench.identification.calibrate import _widen
    assert _widen("C", "upper", 1.0) == (
        "C cannot go above 1, the end of its documented range (0, 1], so no wider bracket "
        "helps: the record does not excite C enough to place its minimum inside")
    assert _widen("C", "upper", 0.9) == "widen the bracket"
    assert _widen("C", "lower", 0.3) == "widen the bracket"
    assert _widen("mass", "upper", 2.0) == "widen the bracket"          # no upper limit


@pytest.mark.bad_input
@pytest.mark.parametrize("call", ["bisect", "fit"])
def test_a_record_in_milliseconds_labelled_seconds_is_refused_saying_how_long_it_is(
        rig_example, call):
    """The shipped 20 s record with its times divided by 1000 (ms numbers under a [s] label the
    other way round give 20 000 s): 20 ms long, and the message says so."""
    import dataclasses
    short = dataclasses.replace(rig_example, t=rig_example.t / 1000.0, source="ms.csv")
    with pytest.raises(ident.CalibrationError,
                       match=r"does not constrain C: .*\(ms\.csv is 20 ms long \(20001 samples "
                             r"at 1e-06 s\), shorter than one edge of the loop \(rise ~0\.4 s\): "
                             r"is its time column in milliseconds but labelled \[s\]\? \(label "
                             r"it 'time \[ms\]'\)\)"):
        if call == "bisect":
            ident.bisect(short, "C", (0.3, 1.0))
        else:
            ident.fit_parameters(short, ("C", "mass"))
