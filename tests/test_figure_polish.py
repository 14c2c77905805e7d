"""Issue 19 item 15 (figure polish): what can be checked without pixels. One meaning per
colour within a figure, every shaded band in a legend, no marker drawn over another's."""
from __future__ import annotations

import matplotlib
import pytest

matplotlib.use("Agg")

from matplotlib.colors import to_hex  # noqa: E402

from analysis._common import plt  # noqa: E402
from workbench import plotting  # noqa: E402


# ------------------------------------------------------------------------- model/centre.png
def test_centre_comparison_keeps_colour_for_the_steps_and_style_for_the_centres():
    """The rate panel draws the two centres in black (told apart by line style, as in the step
    panels); the colours below are the step sizes, one each, from the house palette."""
    import workbench as wb
    from workbench.linear.centre import CENTRE_STYLES, step_colors
    c = wb.linear.centre_comparison(steps=(-0.003, 0.003), t_end=1.0, n=11)
    with plotting.style():
        axes = wb.linear.plot_centre_comparison(c)
    try:
        top = {to_hex(ln.get_color()) for ln in axes[0].get_lines()}
        steps = {to_hex(ln.get_color()) for ln in axes[1].get_lines()}
        cols = step_colors(c.steps["paper"])
        assert len(set(cols.values())) == len(cols) == 2
        assert set(cols.values()) <= set(plotting.PALETTE)
        assert steps == {to_hex(x) for x in cols.values()}
        assert not top & steps, "a colour means a centre on top and a step below"
        styles = {ln.get_label(): ln.get_linestyle() for ln in axes[0].get_lines()}
        assert styles["paper centre"] == "-." and styles["continuous centre"] == "-"
        assert set(CENTRE_STYLES) == set(c.steps)
    finally:
        plt.close("all")


# ------------------------------------------------------------------ model/friction_curves.png
def test_friction_curves_give_each_law_its_own_colour():
    from analysis.model import FRICTION_LAWS, FRICTION_STYLES
    cols = [to_hex(FRICTION_STYLES[k]["color"]) for k in FRICTION_LAWS]
    assert len(set(cols)) == len(cols)
    assert "#000000" not in cols           # black is the Table 1 fit


# --------------------------------------------------------------------------- model/poles.png
def test_pole_markers_are_distinct_and_all_on_sits_inside_the_others():
    """Each model has its own (marker, colour); 'all on' shares poles with spool, lines and
    LuGre, so it is drawn smaller and on top of their open markers."""
    from analysis.model import VARIANTS, _pole_marker
    kws = {k: _pole_marker(k) for k in VARIANTS}
    pairs = {(kw["marker"], to_hex(kw.get("edgecolors", kw.get("color")))) for kw in kws.values()}
    assert len(pairs) == len(kws)
    others = [kw for k, kw in kws.items() if k != "all"]
    assert all(kws["all"]["s"] < kw["s"] for kw in others)
    assert all(kws["all"]["zorder"] > kw["zorder"] for kw in others)
    assert all(kw["facecolors"] == "none" for kw in others)


class _Capture:
    """A figure set that keeps the figures instead of writing them."""

    def __init__(self):
        self.figs = {}

    def save(self, fig, stem, caption, svg=False):
        self.figs[stem] = fig


def _legend_labels(fig):
    """The labels of the figure's legends and of its axes' legends."""
    legs = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    return [t.get_text() for leg in legs for t in leg.get_texts()]


# ------------------------------------------------------------------------ frequency/sweeps.png
def test_sweeps_use_each_colour_for_one_quantity_and_key_them_all():
    from analysis import frequency as F
    cols = [to_hex(F.SWEEP_STYLES[k]["color"]) for k in F.SWEEP_STYLES]
    assert len(set(cols)) == len(cols)
    fs = _Capture()
    with plotting.style():
        F._sweeps(fs)
    fig = fs.figs["sweeps"]
    try:
        for k, lab in F.SWEEP_LABELS.items():
            assert lab in _legend_labels(fig), k
        # each colour on the axes is one quantity's
        by_colour = {}
        for ax, row in zip(fig.axes, [0, 0, 0, 1, 1, 1, 2, 2, 2]):
            for ln in ax.get_lines():
                by_colour.setdefault(to_hex(ln.get_color()), set()).add(row)
        assert all(len(rows) == 1 for rows in by_colour.values())
    finally:
        plt.close("all")


# ----------------------------------------------------------------------- frequency/nyquist.png
def test_nyquist_keys_python_controls_line_styles():
    """python-control draws w < 0 dashed and the scaled arcs dash-dot / dotted: the figure's
    key says so (it said dotted was w < 0), and the zooms draw w < 0 dashed too."""
    import control as ct

    from analysis import frequency as F
    fs = _Capture()
    with plotting.style():
        F._nyquist(fs)
    fig = fs.figs["nyquist"]
    try:
        labels = _legend_labels(fig)
        d = ct.config.defaults
        assert set(F.NYQUIST_STYLES.values()) == set(d["nyquist.primary_style"]
                                                     + d["nyquist.mirror_style"])
        for lab in F.NYQUIST_STYLES:
            assert lab in labels
        styles = {ln.get_linestyle() for ax in fig.axes[1:] for ln in ax.get_lines()}
        assert ":" not in styles and "--" in styles
    finally:
        plt.close("all")


# -------------------------------------------------------------- frequency/validation_steps.png
def test_stick_holds_count_the_holds_after_the_start():
    import numpy as np

    from analysis.frequency import stick_holds
    t = np.arange(10) * 0.1
    stuck = np.array([1, 1, 0, 0, 1, 0, 1, 1, 1, 0], bool)
    n, mean, first = stick_holds(t, stuck)
    assert (n, first) == (2, pytest.approx(0.4)) and mean == pytest.approx(0.2)


# ------------------------------------------------------------------- bench/scaling.png, bench.png
def test_scaling_draws_each_engine_in_a_house_colour_and_marker_of_its_own():
    from analysis.bench import ENGINE_STYLES, ENGINES
    assert set(ENGINE_STYLES) == set(ENGINES)
    cols = [ENGINE_STYLES[e]["color"].upper() for e in ENGINES]
    assert len(set(cols)) == len(cols) and set(cols) <= {c.upper() for c in plotting.PALETTE}
    assert len({ENGINE_STYLES[e]["marker"] for e in ENGINES}) == len(ENGINES)


def test_bench_figures_redraw_from_the_stored_json_with_a_one_line_axes_title(tmp_path):
    import json

    from analysis import bench
    from analysis._common import FIGURES, FigureSet
    fs = FigureSet("bench", bench.TITLE, root=tmp_path)
    figs = {}
    fs.save = lambda fig, stem, caption, svg=False: figs.setdefault(stem, fig)
    with plotting.style():
        bench.write(fs, json.loads((FIGURES / "bench" / "bench.json").read_text()))
    try:
        ax = figs["bench"].axes[0]
        assert "\n" not in ax.get_title() and figs["bench"]._suptitle is not None
        assert plotting.layout_problems(figs["bench"]) == []
        assert plotting.layout_problems(figs["scaling"]) == []
        title = figs["scaling"]._suptitle.get_text()
        assert "threads" in title and "Dask" in title
    finally:
        plt.close("all")


# ------------------------------------------------------------- controllers/frozen_margins.png
def test_frozen_margins_legend_lists_the_end_stop_bands():
    """The shaded end-stop intervals are in the figure's one legend (they were in none)."""
    from types import SimpleNamespace

    import numpy as np

    from analysis import _controllers_figs as CF
    from analysis._controllers_runs import PRESETS
    t = np.linspace(0.0, 40.0, 401)
    def run(stop):
        return dict(t=t, mid_pm=np.full_like(t, 60.0), cur_pm=np.full_like(t, 58.0),
                    mid_gm=np.full_like(t, 100.0), cur_gm=np.full_like(t, 90.0),
                    ki=np.full_like(t, 1e-3), endstop=(t > 30) & (t < 32) if stop else t < 0)
    frozen = {p: {"pulse": run(p == "consistent"), "sine": run(False)} for p in PRESETS}
    ref = SimpleNamespace(pm=89.0, gm_db=50.0)
    pid_refs = {p: {"pulse": ref, "sine": ref} for p in PRESETS}
    fs = _Capture()
    with plotting.style():
        CF._fig_frozen(fs, frozen, pid_refs)
    fig = fs.figs["frozen_margins"]
    try:
        labels = _legend_labels(fig)
        assert "pulse run at the end stop" in labels
        assert "sine run at the end stop" not in labels        # that run never got there
        assert {"pulse run", "sine run", "fixed PID (Table 4)", "fixed PID (Kp 30)"} <= set(labels)
        assert all(ax.get_legend() is None for ax in fig.axes)  # one legend, below
    finally:
        plt.close("all")


# -------------------------------------------------------------------- validation/bisection.png
def test_bisection_colour_bar_label_is_clear_of_the_next_panel():
    from types import SimpleNamespace

    import numpy as np

    from analysis import validation as V
    grid = np.linspace(0.3, 1.0, 29)
    fine = np.linspace(0.55, 0.61, 13)
    metric = lambda c: np.abs(c - 0.58) * 0.04        # noqa: E731
    hist = [dict(step=s, value=v, mean_abs=metric(v)) for s, v in
            [(-1, 0.3), (-1, 1.0), (0, 0.65), (1, 0.475), (2, 0.5625), (3, 0.6)]]
    bis = SimpleNamespace(history=hist, brackets=[(0.3, 1.0), (0.475, 0.65), (0.5625, 0.6)],
                          value=0.58, nfev=6)
    sgn = SimpleNamespace(brackets=[(0.3, 1.0), (0.5625, 0.65)], value=0.58, nfev=3)
    fs = _Capture()
    with plotting.style():
        V._fig_bisection(fs, grid, metric(grid), fine, metric(fine), bis, sgn)
    fig = fs.figs["bisection"]
    try:
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        cbar = next(ax for ax in fig.axes if ax.get_label() == "<colorbar>")
        label = (cbar.xaxis.label if cbar.xaxis.label.get_text() else cbar.yaxis.label)
        other = fig.axes[2].yaxis.label
        assert "bisection step" in label.get_text()
        assert not label.get_window_extent(r).overlaps(other.get_window_extent(r))
        assert plotting.layout_problems(fig) == []
    finally:
        plt.close("all")


# ------------------------------------------------------------ estimation/velocity_estimates.png
def test_velocity_estimates_show_at_most_three_estimates_a_panel(tmp_path):
    """For a slide: no panel draws more than three estimators (besides the truth), each row
    has its legend, and the windows are short (a few creep cycles)."""
    from analysis import estimation as E
    from analysis._common import FigureSet
    fs = FigureSet("estimation", E.TITLE, root=tmp_path)
    figs = {}
    fs.save = lambda fig, stem, caption, svg=False: figs.setdefault(stem, fig)
    with plotting.style():
        E._velocity(fs)
    fig = figs["velocity_estimates"]
    try:
        assert all(b - a <= 0.35 for a, b in E.VELOCITY_WINDOWS)
        rows = fig.axes[0].get_gridspec().nrows
        for ax in fig.axes:
            labels = [ln.get_label() for ln in ax.get_lines() if ln.get_label() != "true"
                      and not ln.get_label().startswith("_")]
            assert len(labels) <= 3, labels
        assert sum(ax.get_legend() is not None for ax in fig.axes) == rows
        assert plotting.layout_problems(fig) == []
    finally:
        plt.close("all")
