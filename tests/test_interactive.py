"""The interactive lessons: the plain functions behind the sliders, and the slider wiring.

Everything runs headless (matplotlib's Agg backend, set in conftest.py; ipywidgets without a
kernel). The browser end is tests/browser/test_interactive_notebook.py.
"""
from __future__ import annotations

import base64
import math

import numpy as np
import pytest
from matplotlib.figure import Figure

import workbench as wb
from workbench import interactive as ia

TABLE4 = (8.0, 1e-5, 1e-4)


@pytest.fixture(scope="module")
def table4_loop():
    return ia.loop_analysis(*TABLE4)


@pytest.fixture(scope="module")
def table4_run():
    return ia.closed_loop_response(*TABLE4, t_end=20.0)


# ------------------------------------------------------------------ loop_analysis
def test_table4_loop_has_the_table4_margins(table4_loop):
    m = table4_loop.margins
    # The discrete Table 4 loop at mid-stroke on the consistent preset: 54.0 dB and 89.7 deg
    # (README, figures/frequency). Printed to 0.1, so half a unit of the last digit.
    assert m.gm_db == pytest.approx(54.0, abs=0.05)
    assert m.pm == pytest.approx(89.7, abs=0.05)
    # the gain margin is read at the pneumatic resonance (~108 rad/s), the phase margin at the
    # integrator crossover Kp Kv = 8 V/m x 0.0211 (m/s)/V = 0.17 rad/s; 1 % is far below the
    # distance to any other crossing
    assert m.w_pc == pytest.approx(107.9, rel=0.01)
    assert m.w_gc == pytest.approx(0.1718, rel=0.01)
    assert table4_loop.stable


def test_loop_analysis_is_linear_margins_on_the_public_api(table4_loop):
    # wb.linear.margins on its default 4000-point grid: loop_analysis reads them on a coarser
    # grid (ia.MARGIN_POINTS) for speed; the crossings are interpolated, so they agree far
    # below the printed digits (measured: 1e-6 dB, 1e-8 deg; bounds 1e-4)
    p = wb.ServoParams.consistent()
    direct = wb.linear.margins(wb.linearize(p, wb.operating_point(p, 0.0)),
                               wb.IncrementalPID(*TABLE4))
    got = table4_loop.margins
    assert got.gm_db == pytest.approx(direct.gm_db, abs=1e-4)
    assert got.pm == pytest.approx(direct.pm, abs=1e-4)
    assert got.w_pc == pytest.approx(direct.w_pc, rel=1e-6)
    assert got.w_gc == pytest.approx(direct.w_gc, rel=1e-6)
    assert got.max_pole == direct.max_pole          # eigenvalues, no grid involved


def test_bode_arrays_agree_with_the_margins(table4_loop):
    a, m = table4_loop, table4_loop.margins
    assert a.omega.shape == a.magnitude_db.shape == a.phase_deg.shape == (1000,)
    assert np.all(np.diff(a.omega) > 0) and a.omega[-1] < math.pi / a.Ts
    lw = np.log(a.omega)
    # |L| at the phase crossover is -GM; at the gain crossover it is 0 dB. The returned grid
    # (1000 points) is coarser than margins' own (4000), so linear interpolation in log w
    # leaves up to ~0.1 dB; 0.3 dB is the bound.
    assert np.interp(math.log(m.w_pc), lw, a.magnitude_db) == pytest.approx(-m.gm_db, abs=0.3)
    assert np.interp(math.log(m.w_gc), lw, a.magnitude_db) == pytest.approx(0.0, abs=0.3)
    # the phase at the gain crossover is -180 deg + PM, modulo 360 (unwrapping); 0.5 deg bound
    ph = np.interp(math.log(m.w_gc), lw, a.phase_deg)
    assert (ph - (-180.0 + m.pm) + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=0.5)


def test_heavier_mass_lowers_the_resonance_and_the_gain_margin(table4_loop):
    heavy = ia.loop_analysis(*TABLE4, mass=2.0)
    assert heavy.params.mass == 2.0
    # omega_n ~ 1/sqrt(m) for the pneumatic spring: 4x the mass halves it. The valve slopes
    # and viscous damping shift it a little, so 3 %.
    assert heavy.omega_n / table4_loop.omega_n == pytest.approx(0.5, rel=0.03)
    # the resonance sets the phase crossover, and with a heavier mass |L| there is larger
    # (lower frequency, less damping): a smaller gain margin. The phase margin at 0.17 rad/s
    # is set by the integrator and does not care about the mass (0.1 deg).
    assert heavy.margins.w_pc < 0.6 * table4_loop.margins.w_pc
    assert heavy.margins.gm_db < table4_loop.margins.gm_db - 6.0
    assert heavy.margins.pm == pytest.approx(table4_loop.margins.pm, abs=0.1)


def test_more_gain_lowers_the_gain_margin_by_its_ratio_and_can_destabilize(table4_loop):
    # Kp enters L nearly proportionally at the resonance (Ki, Kd tiny): 10x Kp takes 20 dB off
    # the gain margin (0.1 dB for the Ki/Kd parts of C)
    ten = ia.loop_analysis(80.0, 1e-5, 1e-4)
    assert ten.margins.gm_db == pytest.approx(table4_loop.margins.gm_db - 20.0, abs=0.1)
    # beyond the stable range (0, 4009) V/m at mid-stroke (README) the loop is unstable
    over = ia.loop_analysis(5000.0, 1e-5, 1e-4)
    assert not over.stable and over.margins.gm_db < 0


def test_supply_pressure_and_position_take_effect(table4_loop):
    # a stiffer air spring (higher pressure) or a smaller chamber (off-centre) raises omega_n
    assert ia.loop_analysis(*TABLE4, Ps=801325.0).omega_n > table4_loop.omega_n * 1.05
    off = ia.loop_analysis(*TABLE4, y0=0.09)
    assert off.op.y0 == 0.09 and off.omega_n > table4_loop.omega_n * 1.5
    assert ia.loop_analysis(*TABLE4, C=1.0).params.C == 1.0


# ------------------------------------------------------------------ closed_loop_response
def test_closed_loop_response_is_simulate_with_the_changed_params(table4_run):
    res = wb.simulate(wb.Plant(wb.ServoParams.consistent()), wb.IncrementalPID(*TABLE4),
                      wb.reference.pulse(), 20.0)
    # same call underneath: identical arrays
    np.testing.assert_array_equal(table4_run.result.y, res.y)
    np.testing.assert_array_equal(table4_run.result.u, res.u)
    assert table4_run.iae == wb.metrics.tracking_metrics(res).overall["iae"]
    assert table4_run.final_error == float(res.r[-1] - res.y[-1])
    assert table4_run.result.t[-1] == pytest.approx(20.0, abs=1e-9)


def test_less_friction_tracks_better(table4_run):
    p = wb.ServoParams.paper()
    printed = ia.closed_loop_response(*TABLE4, Fsfmax=p.Fsfmax, Fdf=p.Fdf, beta=p.beta)
    assert (printed.params.Fsfmax, printed.params.Fdf, printed.params.beta) == \
        (p.Fsfmax, p.Fdf, p.beta)
    assert printed.params.R == wb.ServoParams.consistent().R      # only the friction changed
    # With the printed (10x smaller) friction the slider breaks away more easily: the IAE
    # falls (by 6 % on this 20 s run; 3 % is the bound) and so does the final error.
    assert printed.iae < 0.97 * table4_run.iae
    assert abs(printed.final_error) < abs(table4_run.final_error)
    # and more of the run is spent sliding (slip), not creeping in the zero band
    slip = table4_run.result.mode_names.index("slip")
    assert np.mean(printed.result.mode == slip) > np.mean(table4_run.result.mode == slip)


def test_mass_C_and_supply_take_effect(table4_run):
    for kw in (dict(mass=2.0), dict(C=0.3), dict(Ps=401325.0)):
        resp = ia.closed_loop_response(*TABLE4, t_end=20.0, **kw)
        (name, value), = kw.items()
        assert getattr(resp.params, name) == value
        # each changes the plant, so the run differs (by far more than rounding: 0.1 mm)
        assert np.max(np.abs(resp.result.y - table4_run.result.y)) > 1e-4, kw


def test_reference_by_name_or_object():
    sine = ia.closed_loop_response(*TABLE4, reference="sine", t_end=1.0)
    np.testing.assert_allclose(sine.result.r, wb.reference.sine()(sine.result.t))
    const = ia.closed_loop_response(*TABLE4, reference=wb.reference.constant(0.01), t_end=1.0)
    assert np.all(const.result.r == 0.01)


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(mass=-1.0), wb.ParameterError, r"mass must be > 0 kg, got -1\.0"),
    (dict(mass=0.0), wb.ParameterError, r"mass must be > 0 kg, got 0\.0"),
    (dict(C=1.5), wb.ParameterError, r"C must be <= 1, got 1\.5"),
    (dict(Ps=9e4), wb.ParameterError, r"Ps must be above the atmosphere Pe = 101325 Pa, got 90000"),
    (dict(Fdf=40.0), wb.ParameterError, r"Fdf must be <= Fsfmax = 31\.891 N"),
    (dict(Fsfmax=-1.0), wb.ParameterError, r"Fsfmax must be >= 0 N, got -1\.0"),
    (dict(beta=float("nan")), wb.ParameterError, r"beta must be finite, got nan"),
    (dict(mass="heavy"), TypeError, r"mass must be a number \[kg\], got str"),
    (dict(kp=-8.0), ValueError, r"kp must be >= 0 V/m, got -8\.0"),
    (dict(t_end=0.0), ValueError, r"t_end must be > 0 s, got 0\.0"),
    (dict(reference="ramp"), ValueError, r"reference must be one of \['pulse', 'sine', 'step'\]"),
    (dict(preset="printed"), wb.ParameterError, r"preset must be one of"),
])
def test_closed_loop_response_bad_input(kwargs, error, match):
    args = dict(kp=8.0, ki=1e-5, kd=1e-4, t_end=0.5) | kwargs
    with pytest.raises(error, match=match):
        ia.closed_loop_response(**args)


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(y0=0.2), ValueError, r"y0 must be inside the stroke \(-0\.1, 0\.1\) m, got 0\.2"),
    (dict(mass=-2.0), wb.ParameterError, r"mass must be > 0 kg, got -2\.0"),
    (dict(C=0.0), wb.ParameterError, r"C must be > 0, got 0\.0"),
    (dict(ki=-1e-5), ValueError, r"ki must be >= 0 V/m"),
    (dict(Ts=0.0), ValueError, r"Ts must be > 0 s, got 0\.0"),
    (dict(n_omega=3), ValueError, r"n_omega must be an integer >= 10, got 3"),
    (dict(omega_min=5000.0), ValueError, r"omega_min must be below the Nyquist frequency"),
])
def test_loop_analysis_bad_input(kwargs, error, match):
    with pytest.raises(error, match=match):
        ia.loop_analysis(**(dict(kp=8.0, ki=1e-5, kd=1e-4) | kwargs))


# ------------------------------------------------------------------ drawing and text
def test_draw_response_labels_and_data(table4_run):
    fig = Figure()
    ax_y, ax_u = ia.draw_response(fig, table4_run)
    assert [ax_y.get_ylabel(), ax_u.get_ylabel(), ax_u.get_xlabel()] == \
        ["position y [mm]", "valve command u [V]", "time t [s]"]
    lines = {ln.get_label(): ln for ln in ax_y.get_lines()}
    np.testing.assert_allclose(lines["position y"].get_ydata(), table4_run.result.y * 1e3)
    np.testing.assert_allclose(lines["reference r"].get_ydata(), table4_run.result.r * 1e3)
    np.testing.assert_allclose(ax_u.get_lines()[0].get_ydata(), table4_run.result.u)
    # a figure is reused: drawing again clears it (still two panels)
    ia.draw_response(fig, table4_run)
    assert len(fig.axes) == 2


def test_draw_bode_marks_the_margins(table4_loop):
    fig = Figure()
    ax_m, ax_p = ia.draw_bode(fig, table4_loop)
    assert [ax_m.get_ylabel(), ax_p.get_ylabel(), ax_p.get_xlabel()] == \
        ["magnitude |L| [dB]", "phase of L [deg]", "frequency ω [rad/s]"]
    assert ax_m.get_xscale() == "log"
    m = table4_loop.margins
    gm = [ln for ln in ax_m.get_lines() if ln.get_label().startswith("gain margin")]
    pm = [ln for ln in ax_p.get_lines() if ln.get_label().startswith("phase margin")]
    assert len(gm) == 1 and len(pm) == 1
    np.testing.assert_allclose(gm[0].get_xdata(), [m.w_pc, m.w_pc])
    np.testing.assert_allclose(gm[0].get_ydata(), [-m.gm_db, 0.0])
    y0, y1 = pm[0].get_ydata()
    assert y1 - y0 == pytest.approx(m.pm, abs=1e-9)
    assert f"{m.gm_db:.1f} dB" in gm[0].get_label() and f"{m.pm:.1f} deg" in pm[0].get_label()


def test_draw_on_given_axes_and_bad_target(table4_loop):
    fig = Figure()
    axs = fig.subplots(2, 1)
    assert tuple(ia.draw_bode(axs, table4_loop)) == tuple(axs)
    with pytest.raises(TypeError, match="fig must be a matplotlib Figure or a pair of Axes"):
        ia.draw_bode(object(), table4_loop)


def test_texts_carry_the_numbers(table4_loop, table4_run):
    m = table4_loop.margins
    text = ia.margins_text(table4_loop)
    for piece in (f"gain margin {m.gm_db:.1f} dB", f"phase margin {m.pm:.1f} deg", "stable",
                  f"resonance {table4_loop.omega_n:.1f} rad/s"):
        assert piece in text
    text = ia.response_text(table4_run)
    assert f"IAE = {table4_run.iae:.3f} m s" in text
    assert f"final error {table4_run.final_error * 1e3:+.1f} mm" in text
    assert "UNSTABLE" in ia.margins_text(ia.loop_analysis(5000.0, 1e-5, 1e-4))


# ------------------------------------------------------------------ widgets
def _png_of(lesson):
    (out,) = lesson.output.outputs
    assert out["output_type"] == "display_data"
    return base64.b64decode(out["data"]["image/png"])


def test_closed_loop_lesson_builds_and_redraws_on_slider_change():
    lesson = ia.closed_loop_lesson(t_end=2.0)
    p = wb.ServoParams.consistent()
    assert set(lesson.sliders) == {"kp", "ki", "kd", "Fsfmax", "Fdf", "beta", "mass", "C", "Ps"}
    assert lesson.values() == dict(kp=8.0, ki=1e-5, kd=1e-4, Fsfmax=p.Fsfmax, Fdf=p.Fdf,
                                   beta=p.beta, mass=p.mass, C=p.C, Ps=p.Ps)
    # log sliders for the gains, units in every description, ranges inside the valid ranges
    assert type(lesson.sliders["kp"]).__name__ == "FloatLogSlider"
    assert all("[" in s.description for s in lesson.sliders.values())
    assert lesson.sliders["mass"].min > 0 and lesson.sliders["C"].max <= 1
    assert lesson.sliders["Ps"].min > p.Pe
    assert lesson.redraws == 1 and lesson.error is None
    first = _png_of(lesson)
    assert first[:8] == b"\x89PNG\r\n\x1a\n" and first == lesson.png
    text0 = lesson.text.value

    lesson.sliders["kp"].value = 30.0
    assert lesson.redraws == 2
    assert lesson.last.pid.kp == 30.0 and lesson.last.result.t[-1] == pytest.approx(2.0)
    assert _png_of(lesson) != first and lesson.text.value != text0

    lesson.sliders["mass"].value = 2.0
    assert lesson.redraws == 3 and lesson.last.params.mass == 2.0


def test_friction_sliders_keep_coulomb_below_static():
    lesson = ia.closed_loop_lesson(t_end=0.5)
    n = lesson.redraws
    lesson.sliders["Fsfmax"].value = 10.0          # below Fdf = 26.3 N: drags Fdf down
    assert lesson.sliders["Fdf"].value == 10.0
    assert lesson.redraws == n + 1 and lesson.error is None    # one redraw for the pair
    assert (lesson.last.params.Fsfmax, lesson.last.params.Fdf) == (10.0, 10.0)
    lesson.sliders["Fdf"].value = 20.0             # above Fsfmax: pushes it up
    assert lesson.sliders["Fsfmax"].value == 20.0 and lesson.redraws == n + 2
    lesson.sliders["Fdf"].value = 5.0              # below: the static friction stays
    assert lesson.values()["Fsfmax"] == 20.0 and lesson.last.params.Fdf == 5.0


def test_lesson_shows_the_error_of_a_bad_value():
    lesson = ia.closed_loop_lesson(t_end=0.5)
    n = lesson.redraws
    lesson.sliders["mass"].min = 0.0               # the slider itself never goes there
    lesson.sliders["mass"].value = 0.0
    assert lesson.redraws == n and lesson.output.outputs == ()
    assert lesson.error == "mass must be > 0 kg, got 0.0"
    assert "mass must be &gt; 0 kg" in lesson.text.value
    lesson.sliders["mass"].value = 1.0             # recovers
    assert lesson.error is None and lesson.redraws == n + 1 and _png_of(lesson)


def test_linear_lesson_builds_and_redraws_on_slider_change():
    lesson = ia.linear_lesson()
    assert set(lesson.sliders) == {"kp", "ki", "kd", "beta", "mass", "C", "Ps", "y0"}
    assert lesson.last.margins.gm_db == pytest.approx(54.0, abs=0.05)   # as above
    assert ia.margins_text(lesson.last) == lesson.text.value
    first = _png_of(lesson)
    lesson.sliders["mass"].value = 2.0
    assert lesson.redraws == 2 and lesson.last.params.mass == 2.0
    assert lesson.last.margins.gm_db < 54.0 - 6.0       # as in the mass test above
    assert _png_of(lesson) != first
    lesson.sliders["y0"].value = 0.05
    assert lesson.redraws == 3 and lesson.last.op.y0 == 0.05


def test_lessons_start_from_a_preset_and_gains():
    pp = wb.ServoParams.paper()
    lesson = ia.closed_loop_lesson("paper", gains=(30.0, 1e-5, 1e-4), t_end=0.5)
    assert lesson.values()["Fsfmax"] == pp.Fsfmax and lesson.values()["kp"] == 30.0
    assert lesson.last.params == pp                 # R as printed too
    heavy = wb.ServoParams.consistent().replace(mass=8.0)   # outside the slider's range
    lesson = ia.linear_lesson(heavy)
    assert lesson.sliders["mass"].value == 8.0 and lesson.sliders["mass"].max >= 8.0
    with pytest.raises(ValueError, match=r"kd must be > 0 V/m, got 0\.0"):
        ia.closed_loop_lesson(gains=(8.0, 1e-5, 0.0))
    with pytest.raises(TypeError, match=r"gains must be \(kp, ki, kd\)"):
        ia.linear_lesson(gains=8.0)


def test_lesson_displays_as_its_widget():
    lesson = ia.linear_lesson()
    bundle = lesson._repr_mimebundle_()
    assert "application/vnd.jupyter.widget-view+json" in bundle
    assert bundle["application/vnd.jupyter.widget-view+json"]["model_id"] == \
        lesson.widget.model_id


def test_lesson_redraws_whatever_the_layout_rcparams():
    # analysis/_common.py turns constrained layout on globally; the lesson's fixed layout must
    # not warn then (warnings are errors in this suite)
    import matplotlib

    with matplotlib.rc_context({"figure.constrained_layout.use": True}):
        lesson = ia.closed_loop_lesson(t_end=0.5)
        lesson.sliders["kp"].value = 9.0
    assert lesson.redraws == 2 and lesson.error is None


# ------------------------------------------------------------------ the design lesson (notebook 9)
@pytest.fixture(scope="module")
def tuned_design():
    return ia.design_response()


def test_design_response_is_simulate_and_loop_analysis_of_the_tuned_pid(tuned_design):
    pid = wb.PositionalPID.tuned()
    assert tuned_design.pid.settings == pid.settings        # the preset, b and clamping too
    res = wb.simulate(wb.Plant(wb.ServoParams.consistent()), pid, wb.reference.pulse(), 14.0)
    np.testing.assert_array_equal(tuned_design.result.y, res.y)
    np.testing.assert_array_equal(tuned_design.result.u, res.u)
    la = wb.design.loop_analysis(pid)
    assert tuned_design.analysis.gm_db == la.gm_db and tuned_design.analysis.pm == la.pm
    assert tuned_design.analysis.y0 == (-0.09, 0.0, 0.09)
    # the numbers notebook 9 prints for the tuned PID (0.1 dB, 0.1 deg as printed there)
    assert [round(g, 1) for g in la.gm_db] == [9.1, 8.8, 8.2]
    assert [round(p, 1) for p in la.pm] == [84.6, 74.4, 83.9]
    assert tuned_design.meets
    # two edges (2 s up, 12 s down); the worst error from 1 s after an edge is the
    # benchmark's 0.0285 mm (notebook 9's table), the rise at the valve's limit (< 0.4 s)
    assert len(tuned_design.edges) == 2
    assert tuned_design.error_after == pytest.approx(2.85e-5, abs=1e-6)
    assert 0.35 < tuned_design.rise_time < 0.4
    assert tuned_design.overshoot < 1e-3
    assert tuned_design.iae == wb.metrics.iae(res.t, res.e)


def test_design_gains_replace_only_what_is_given(tuned_design):
    d = ia.design_response(kp=500.0, tf=5e-3, t_end=3.0)
    tuned = wb.PositionalPID.tuned()
    assert (d.pid.kp, d.pid.ki, d.pid.kd, d.pid.tf, d.pid.b) == \
        (500.0, tuned.ki, tuned.kd, 5e-3, tuned.b)
    assert d.pid.antiwindup == "clamp"
    # a softer Kp: more phase margin at mid-stroke, a lower crossover
    assert d.analysis.pm[1] > tuned_design.analysis.pm[1]
    assert d.analysis.w_gc[1] < tuned_design.analysis.w_gc[1]


def test_design_static_friction_changes_the_run_not_the_margins(tuned_design):
    # the linear model keeps only the viscous friction: Fsfmax and Fdf leave the margins
    # alone (to the bit), but they change the run
    d = ia.design_response(Fsfmax=40.0, Fdf=30.0)
    assert (d.params.Fsfmax, d.params.Fdf) == (40.0, 30.0)
    assert d.analysis.gm_db == tuned_design.analysis.gm_db
    assert d.analysis.pm == tuned_design.analysis.pm
    assert np.max(np.abs(d.result.y - tuned_design.result.y)) > 1e-5


def test_design_mass_beta_C_and_supply_change_the_margins(tuned_design):
    # the gain margin of the position-only PID is set at the pneumatic resonance: a heavier
    # mass lowers it and lightens its damping, so |L| there rises and the margin falls
    heavy = ia.design_response(mass=2.0, t_end=1.0)
    assert heavy.params.mass == 2.0
    assert max(heavy.analysis.gm_db) < min(tuned_design.analysis.gm_db)
    for kw in (dict(beta=10.0), dict(C=0.3), dict(Ps=401325.0)):
        d = ia.design_response(t_end=1.0, **kw)
        (name, value), = kw.items()
        assert getattr(d.params, name) == value
        assert d.analysis.gm_db != tuned_design.analysis.gm_db, kw


def test_design_too_much_gain_misses_the_criterion_and_says_so():
    d = ia.design_response(kp=6000.0)
    assert not d.meets and not d.analysis.stable
    text = ia.design_text(d)
    assert "MISSES GM >= 6 dB, PM >= 45 deg (UNSTABLE)" in text
    # the linear loop's instability shows on the nonlinear run: the valve is driven to its
    # limits long after the edges (a limit cycle), where the tuned PID holds 5 V
    late = d.result.t > 4.0
    assert d.result.u[late].min() < 1.0 and d.result.u[late].max() > 9.0


def test_design_text_and_no_edge():
    d = ia.design_response(t_end=1.0)             # before the first edge at 2 s
    assert d.edges == [] and math.isnan(d.rise_time) and math.isnan(d.error_after)
    text = ia.design_text(d)
    assert "rise none s" in text and "meets" in text
    one = ia.design_response(y0=0.0, t_end=1.0)
    assert one.analysis.y0 == (0.0,)
    assert "at 0 mm: meets" in ia.design_text(one)


@pytest.mark.bad_input
@pytest.mark.parametrize("kwargs, error, match", [
    (dict(kp=-1.0), ValueError, r"kp must be >= 0 V/m, got -1\.0"),
    (dict(tf=-1e-3), ValueError, r"tf must be >= 0 s, got -0\.001"),
    (dict(ki=float("inf")), ValueError, r"ki must be finite \[V/\(m s\)\], got inf"),
    (dict(kd="big"), TypeError, r"kd must be a number \[V s/m\], got str"),
    (dict(mass=0.0), wb.ParameterError, r"mass must be > 0 kg, got 0\.0"),
    (dict(Fdf=40.0), wb.ParameterError, r"Fdf must be <= Fsfmax = 31\.891 N"),
    (dict(t_end=-1.0), ValueError, r"t_end must be > 0 s, got -1\.0"),
    (dict(y0=(0.0, 0.15)), ValueError, r"y0 must be inside the stroke \(-0\.1, 0\.1\) m, got 0\.15"),
    (dict(reference="ramp"), ValueError, r"reference must be one of"),
])
def test_design_response_bad_input(kwargs, error, match):
    with pytest.raises(error, match=match):
        ia.design_response(**(dict(t_end=0.5) | kwargs))


def test_draw_design_labels_and_bars(tuned_design):
    fig = Figure()
    ax_y, ax_u, ax_gm, ax_pm = ia.draw_design(fig, tuned_design)
    assert [ax_y.get_ylabel(), ax_u.get_ylabel(), ax_u.get_xlabel()] == \
        ["position y [mm]", "valve command u [V]", "time t [s]"]
    assert [ax_gm.get_ylabel(), ax_pm.get_ylabel(), ax_pm.get_xlabel()] == \
        ["gain margin |GM| [dB]", "phase margin [deg]", "rest position y0 [mm]"]
    lines = {ln.get_label(): ln for ln in ax_y.get_lines()}
    np.testing.assert_allclose(lines["position y"].get_ydata(), tuned_design.result.y * 1e3)
    la = tuned_design.analysis
    np.testing.assert_allclose([b.get_height() for b in ax_gm.patches], np.abs(la.gm_db))
    np.testing.assert_allclose([b.get_height() for b in ax_pm.patches], la.pm)
    assert [t.get_text() for t in ax_gm.get_xticklabels()] == ["-90", "0", "+90"]
    # the criterion lines
    assert [ln.get_ydata()[0] for ln in ax_gm.get_lines()] == [6.0]
    assert [ln.get_ydata()[0] for ln in ax_pm.get_lines()] == [45.0]
    ia.draw_design(fig, tuned_design)               # reused: cleared, still four panels
    assert len(fig.axes) == 4
    with pytest.raises(TypeError, match="fig must be a matplotlib Figure or four Axes"):
        ia.draw_design(fig.axes[:2], tuned_design)


def test_draw_design_marks_a_missing_crossover(tuned_design):
    # a position-only PID always has a phase crossover on this plant; a loop without one
    # (pressure feedback, notebook 9's LQR law) has an infinite gain margin, and a loop without
    # a gain crossover a nan phase margin: a text instead of the bar, which counts as met
    # (inf) and missed (nan)
    import dataclasses

    la = dataclasses.replace(tuned_design.analysis, gm_db=(math.inf, 8.8, 8.2),
                             pm=(84.6, math.nan, 83.9))
    d = dataclasses.replace(tuned_design, analysis=la)
    _, _, ax_gm, ax_pm = ia.draw_design(Figure(), d)
    assert [t.get_text() for t in ax_gm.texts] == ["∞ (no phase\ncrossover)"]
    assert [t.get_text() for t in ax_pm.texts] == ["no gain\ncrossover"]
    assert [b.get_height() for b in ax_gm.patches] == [0.0, 8.8, 8.2]
    assert [b.get_facecolor() for b in ax_gm.patches][0] == ax_gm.patches[1].get_facecolor()
    assert ax_pm.patches[1].get_facecolor() != ax_pm.patches[0].get_facecolor()
    assert "GM inf / 8.8 / 8.2 dB, PM 84.6 / none / 83.9 deg" in ia.design_text(d)


def test_design_lesson_builds_and_redraws_on_slider_change():
    lesson = ia.design_lesson(t_end=3.0)
    p, tuned = wb.ServoParams.consistent(), wb.PositionalPID.tuned()
    assert list(lesson.sliders) == ["kp", "ki", "kd", "tf", "Fsfmax", "Fdf", "beta", "mass",
                                    "C", "Ps"]
    assert lesson.values() == dict(kp=tuned.kp, ki=tuned.ki, kd=tuned.kd, tf=tuned.tf,
                                   Fsfmax=p.Fsfmax, Fdf=p.Fdf, beta=p.beta, mass=p.mass,
                                   C=p.C, Ps=p.Ps)
    for name in ("kp", "ki", "kd", "tf"):
        assert type(lesson.sliders[name]).__name__ == "FloatLogSlider"
    assert lesson.sliders["ki"].description == "Ki [V/(m s)]"
    assert all("[" in s.description for s in lesson.sliders.values())
    assert lesson.redraws == 1 and lesson.error is None and lesson.last.meets
    assert lesson.text.value == __import__("html").escape(ia.design_text(lesson.last))
    first = _png_of(lesson)
    lesson.sliders["kp"].value = 6000.0
    assert lesson.redraws == 2 and lesson.last.pid.kp == 6000.0 and not lesson.last.meets
    assert "MISSES" in lesson.text.value and _png_of(lesson) != first
    lesson.sliders["mass"].value = 2.0
    assert lesson.redraws == 3 and lesson.last.params.mass == 2.0
    lesson.sliders["Fsfmax"].value = 10.0           # drags the Coulomb friction down
    assert lesson.sliders["Fdf"].value == 10.0 and lesson.redraws == 4


def test_design_lesson_start_and_bad_gains():
    pp = wb.ServoParams.paper()
    lesson = ia.design_lesson("paper", gains=(300.0, 50.0, 1.0, 5e-3), t_end=0.5)
    assert lesson.last.params == pp and lesson.values()["kp"] == 300.0
    assert lesson.last.pid.tf == 5e-3
    with pytest.raises(ValueError, match=r"ki must be > 0 V/\(m s\), got 0\.0"):
        ia.design_lesson(gains=(300.0, 0.0, 1.0, 5e-3))
    with pytest.raises(TypeError, match=r"gains must be \(kp, ki, kd, tf\)"):
        ia.design_lesson(gains=(300.0, 1.0, 1.0))
