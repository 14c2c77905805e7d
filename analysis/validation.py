"""Model against "rig": calibration of C by bisection and least squares on known truth.

The paper (Section 5.1, Figs. 17-18) compares its model with its rig under the Table 4 PID and
the pulse reference, finds C = 0.6250 by bisection and reports a mean position error of
0.005175054 m = 2.588 % of the stroke. There is no rig data here, so the "measured" record is
the shipped synthetic example (``workbench/data/synthetic_rig.csv``, made by
``workbench.identification.write_example``): the model with hidden parameters
(``EXAMPLE_TRUTH``: C = 0.58, mass 0.55 kg, Fdf 24 N), the position sensor's noise in the loop,
and a start at the end stop, as the paper's rig. Every calibration below starts from the
consistent preset (C = 0.625, mass 0.5 kg, Fdf 26.298 N) and sees only the file.

Figures: measured against simulated position and voltage (like Figs. 17-18), the error over
time, the metric against C with the bisection's evaluations, and the least-squares estimates
over several noise seeds against their reported uncertainty.
"""
from __future__ import annotations

import inspect
import math
from types import SimpleNamespace

import numpy as np

import workbench as wb
import workbench.identification as ident
from workbench import plotting
from workbench.plotting import PALETTE

from ._common import STD_DIGITS, SIZES, plt, require, rounded, sci

ORANGE, GREEN, PURPLE = PALETTE[1], PALETTE[2], PALETTE[4]
GREY = PALETTE[7]

TITLE = "Validation: calibration of C (bisection) and least squares against a synthetic rig record"
SEEDS = (11, 12)        # extra noise realisations for the least-squares spread
FIT_NAMES = ("C", "mass", "Fdf")
#: The bisections' bracket and tolerance on C [-].
BRACKET, TOL = (0.3, 1.0), 1e-3
#: The subset fit of the prose: Fdf left at the preset.
SUBSET = ("C", "mass")



def _std(x) -> float:
    """A fit's standard deviation (or a number made from it) as written: STD_DIGITS."""
    return rounded(float(x), STD_DIGITS)

def _pct(x, truth):
    return 100.0 * (x / truth - 1.0)


def _fig_bisection(fs, grid, gm, fine, fm, bis, sgn):
    """bisection.png: the metric on a grid (gm [m] at grid, fm at fine) with the dichotomous
    bisection's evaluations coloured by step, and both methods' bracket widths."""
    from matplotlib.ticker import MaxNLocator
    hist = bis.history
    fig, axs = plt.subplots(1, 3, figsize=SIZES["wide"])
    hv = np.array([h["value"] for h in hist])
    hm = np.array([h["mean_abs"] for h in hist])
    hs = np.array([h["step"] for h in hist])
    for ax, zoom in ((axs[0], False), (axs[1], True)):
        gx, gy = (fine, fm) if zoom else (grid, gm)
        ax.plot(gx, gy * 1e3, color="0.6", lw=1, marker=".", label="metric on a grid")
        sc = ax.scatter(hv, hm * 1e3, c=hs, cmap="viridis", s=26, zorder=3,
                        label="bisection evaluations")
        ax.axvline(ident.EXAMPLE_TRUTH["C"], color="k", lw=1, ls="--",
                   label=f"hidden truth C = {ident.EXAMPLE_TRUTH['C']:g}")
        ax.set_xlabel("C [-]")
        ax.set_ylabel("stable mean |y_sim - y_exp| [mm]")
        if zoom:
            ax.set_xlim(0.55, 0.61)
            ax.set_ylim(0, 2.2)
            ax.set_title("zoom near the minimum")
        else:
            ax.set_title("the paper's metric against C")
            ax.legend(loc="upper center")
    # the colour bar below its panel: beside it, its label ran into the next panel's
    cb = fig.colorbar(sc, ax=axs[1], location="bottom", shrink=0.9, aspect=30,
                      label="bisection step [-] (-1: the end checks)")
    cb.ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax = axs[2]
    for res, lab in ((bis, "dichotomous"), (sgn, "signed")):
        widths = [hi - lo for lo, hi in res.brackets]
        ax.semilogy(np.arange(len(widths)), widths, marker="o", ms=3,
                    label=f"{lab}: C = {res.value:.4f}, {res.nfev} replays")
    ax.axhline(TOL, color="k", lw=0.7, ls=":", label=f"tol = {sci(TOL)}")
    ax.set_xlabel("bisection step [-]")
    ax.set_ylabel("bracket width [-]")
    ax.set_title("convergence")
    ax.set_ylim(top=8.0)           # room for the legend above the lines
    ax.legend(loc="upper right")
    fs.save(fig, "bisection", "The metric against C and the bisection's evaluations; "
                              "bracket width per step for both methods")


def _require(cond, text):
    require("validation", cond, text)


# ----------------------------------------------------------------------------- build
def _calibrations(data, preset, truth):
    """The bisections (dichotomous and signed), the least-squares fit and the replays of the
    preset, the bisection's C started mid-stroke, the truth and the open loop, with their
    metrics."""
    bis = ident.bisect(data, "C", BRACKET, tol=TOL, method="dichotomous")
    sgn = ident.bisect(data, "C", BRACKET, tol=TOL, method="signed")
    fit = ident.fit_parameters(data, FIT_NAMES)
    sim_preset = ident.replay_closed_loop(data, preset)
    m_preset = ident.compare(data, sim_preset)
    sim_mid = ident.replay_closed_loop(data, bis.params, x0=wb.operating_point(bis.params, 0.0).x)
    m_mid = ident.compare(data, sim_mid)
    sim_truth = ident.replay_closed_loop(data, truth)
    m_truth = ident.compare(data, sim_truth)
    sim_open = ident.replay_open_loop(data, bis.params)
    m_open = ident.compare(data, sim_open)
    return SimpleNamespace(bis=bis, sgn=sgn, fit=fit, sim_preset=sim_preset, m_preset=m_preset,
                           sim_mid=sim_mid, m_mid=m_mid, m_truth=m_truth, m_open=m_open)


def _fig_replays(fs, data, preset, cal):
    """position_voltage.png (the Figs. 17-18 analogue) and error.png (the error over time)."""
    bis, fit = cal.bis, cal.fit
    # ---- Figs. 17-18 analogue
    axs = ident.plot_comparison(
        data, {f"simulated, preset C = {preset.C:.4g}": cal.sim_preset,
               f"simulated, bisection C = {bis.value:.4f}": bis.sim},
        error=False, colors=(GREY, ORANGE))
    axs[0].set_title("Synthetic rig record against the closed-loop replay (Table 4 PID, "
                     "measured reference and start)")
    fs.save(axs[0].figure, "position_voltage",
            "Measured against simulated position and valve voltage, before and after the "
            "bisection (like Figs. 17-18)")

    # ---- error over time
    fig, axs = plt.subplots(2, 1, sharex=True, figsize=SIZES["tall"])
    ident.plot_errors(axs[0], data,
                      {f"preset C = {preset.C:.4g}": cal.sim_preset,
                       f"C = {bis.value:.4f}, started mid-stroke (the paper's simulation)":
                       cal.sim_mid}, [cal.m_preset, cal.m_mid], (GREY, PURPLE))
    axs[0].set_xlabel("")
    axs[0].set_title("Error over time; shaded: the stable part (from the first reference edge)")
    ident.plot_errors(axs[1], data, {f"bisection C = {bis.value:.4f}": bis.sim,
                                     "least squares C, mass, Fdf": fit.sim},
                      [bis.metric, fit.metric], (ORANGE, GREEN), lw=0.8)
    fs.save(fig, "error",
            "Position error over time: preset and mid-stroke start (top), calibrated (bottom)")


def _metric_against_c(fs, data, preset, bis, sgn):
    """The metric on a grid of C and the bisection's evaluations (metric_vs_C and
    bisection_history CSVs written), and bisection.png."""
    grid = np.round(np.linspace(0.3, 1.0, 29), 4)
    gm, gl = [], []
    for c in grid:
        met = ident.compare(data, ident.replay_closed_loop(data, preset.replace(C=float(c))))
        gm.append(met.stable.mean_abs)
        gl.append(met.lead)
    gm, gl = np.array(gm), np.array(gl)
    fine = np.round(np.arange(0.55, 0.6101, 0.005), 4)      # the zoom panel's own grid
    fm = np.array([ident.compare(data, ident.replay_closed_loop(
        data, preset.replace(C=float(c)))).stable.mean_abs for c in fine])
    fs.csv("metric_vs_C", {"C": grid, "stable_mean_abs_m": gm, "lead_m": gl},
           header="closed-loop replay of the shipped example, consistent preset with C varied"
                  "\nstable part: from the first reference edge (t >= 2 s)")
    hist = bis.history
    fs.csv("bisection_history",
           {"eval": np.arange(len(hist)), "step": [h["step"] for h in hist],
            "C": [h["value"] for h in hist], "stable_mean_abs_m": [h["mean_abs"] for h in hist],
            "lead_m": [h["lead"] for h in hist]},
           header="dichotomous bisection of C on the stable mean |y_sim - y_exp|, bracket "
                  f"[{BRACKET[0]:g}, {BRACKET[1]:g}], tol {sci(TOL)}\nstep -1: the end checks "
                  "(metric falls into the bracket)")

    _fig_bisection(fs, grid, gm, fine, fm, bis, sgn)


def _seed_fits(fs, truth, fit, bis):
    """The least-squares fit and the bisection over the extra noise seeds (the shipped record
    first) and on a noise-free record of the truth; least_squares_seeds.csv written. Returns
    the rows, their columns and the noise-free fit."""
    rows = [dict(seed=ident.EXAMPLE_SETTINGS["seed"], **{f"{n}": fit.values[n] for n in FIT_NAMES},
                 **{f"{n}_std": fit.std[n] for n in FIT_NAMES},
                 **{f"{n}_std_ar1": fit.std_ar1[n] for n in FIT_NAMES},
                 C_bisection=bis.value)]
    for seed in SEEDS:
        d = ident.synthetic_rig_data(truth, t_end=ident.EXAMPLE_SETTINGS["t_end"],
                                   y0=ident.EXAMPLE_SETTINGS["y0"], seed=seed)
        f = ident.fit_parameters(d, FIT_NAMES)
        b = ident.bisect(d, "C", (0.3, 1.0))
        rows.append(dict(seed=seed, **{n: f.values[n] for n in FIT_NAMES},
                         **{f"{n}_std": f.std[n] for n in FIT_NAMES},
                         **{f"{n}_std_ar1": f.std_ar1[n] for n in FIT_NAMES},
                         C_bisection=b.value))
    cols = {k: [r[k] for r in rows] for k in rows[0]}
    # the same truth without any noise: what the optimiser itself leaves
    x0 = wb.operating_point(truth, 0.0).x.copy()
    x0[0] = ident.EXAMPLE_SETTINGS["y0"]
    clean = ident.RigData.from_result(wb.simulate(wb.Plant(truth), wb.IncrementalPID.table4(),
                                                wb.reference.pulse(),
                                                ident.EXAMPLE_SETTINGS["t_end"], x0=x0))
    fit_clean = ident.fit_parameters(clean, FIT_NAMES)
    # a standard deviation is written with STD_DIGITS (analysis._common); prose and the
    # numbers below are made from the unrounded ones
    fs.csv("least_squares_seeds", {k: [_std(x) for x in v] if "_std" in k else v
                                   for k, v in cols.items()},
           header="least-squares fits of C [-], mass [kg], Fdf [N] from the consistent preset, "
                  "one synthetic record per noise seed\n(first row: the shipped example); "
                  f"truth {ident.EXAMPLE_TRUTH}; std: Jacobian, std_ar1: inflated for lag-1 "
                  "autocorrelation")
    return rows, cols, fit_clean


def _fig_least_squares(fs, preset, cols):
    """least_squares.png: the estimates per seed against the truth, with std_ar1 as written."""
    fig, axs = plt.subplots(1, 3, figsize=SIZES["wide"])
    for ax, n in zip(axs, FIT_NAMES):
        tv = ident.EXAMPLE_TRUTH[n]
        est = np.array(cols[n])
        err = np.array([_std(x) for x in cols[f"{n}_std_ar1"]])     # as written
        x = np.arange(len(est))
        ax.errorbar(x, _pct(est, tv), yerr=100 * err / tv, fmt="o", capsize=3,
                    label="least squares +/- std_ar1")
        if n == "C":
            ax.plot(x + 0.15, _pct(np.array(cols["C_bisection"]), tv), "s", color=ORANGE,
                    label="bisection")
        ax.axhline(0, color="k", lw=1, ls="--", label="truth")
        ax.set_xticks(x, [f"seed {s}" + (" (shipped)" if i == 0 else "")
                          for i, s in enumerate(cols["seed"])])
        ax.set_xlabel("noise realisation of the record")
        unit = wb.ServoParams.describe(n)["unit"]
        unit = "" if unit == "-" else " " + unit
        ax.set_ylabel(f"{n} error [% of the true {tv:g}{unit}]")
        ax.set_title(f"{n}: start (preset) {getattr(preset, n):g}{unit}")
    plotting.legend_outside(fig, ncol=3)
    fs.save(fig, "least_squares", "Least-squares estimates over noise seeds against the truth, "
                                  "with the reported (AR(1)-inflated) uncertainty")


def _metric_numbers(m):
    """One comparison's metric as written to validation.json [mm, %, V]."""
    return dict(stable_mean_abs_mm=m.stable.mean_abs * 1e3, stable_pct=m.stable.pct,
                stable_rms_mm=m.stable.rms * 1e3, stable_max_mm=m.stable.max_abs * 1e3,
                whole_mean_abs_mm=m.whole.mean_abs * 1e3, whole_pct=m.whole.pct,
                u_rms_V=m.u_rms)


def _numbers(fs, cal, cols, fit_clean):
    """validation.json and the set's numbers written; returns the spread over the seeds."""
    bis, sgn, fit = cal.bis, cal.sgn, cal.fit
    spread = {n: dict(mean_error_pct=float(np.mean(_pct(np.array(cols[n]),
                                                        ident.EXAMPLE_TRUTH[n]))),
                      max_abs_error_pct=float(np.max(np.abs(_pct(np.array(cols[n]),
                                                                 ident.EXAMPLE_TRUTH[n])))),
                      median_std_ar1_pct=float(np.median(100 * np.array(cols[f"{n}_std_ar1"])
                                                         / ident.EXAMPLE_TRUTH[n])),
                      rms_error_over_std_ar1=float(np.sqrt(np.mean(
                          ((np.array(cols[n]) - ident.EXAMPLE_TRUTH[n])
                           / np.array(cols[f"{n}_std_ar1"])) ** 2))))
              for n in FIT_NAMES}
    numbers = dict(
        truth=ident.EXAMPLE_TRUTH,
        bisection_dichotomous=dict(C=bis.value, replays=bis.nfev, steps=bis.iterations,
                                   error_pct=_pct(bis.value, ident.EXAMPLE_TRUTH["C"])),
        bisection_signed=dict(C=sgn.value, replays=sgn.nfev, steps=sgn.iterations,
                              error_pct=_pct(sgn.value, ident.EXAMPLE_TRUTH["C"])),
        least_squares={n: dict(value=fit.values[n], std=_std(fit.std[n]),
                               std_ar1=_std(fit.std_ar1[n]),
                               error_pct=_pct(fit.values[n], ident.EXAMPLE_TRUTH[n]))
                       for n in FIT_NAMES},
        least_squares_seeds={n: {k: _std(v) if "std" in k else v for k, v in d.items()}
                             for n, d in spread.items()},
        least_squares_noise_free={n: dict(value=fit_clean.values[n],
                                          error_pct=_pct(fit_clean.values[n],
                                                         ident.EXAMPLE_TRUTH[n]))
                                  for n in FIT_NAMES},
        metric={k: _metric_numbers(m) for k, m in (
            ("preset", cal.m_preset), ("bisection", bis.metric), ("least_squares", fit.metric),
            ("truth", cal.m_truth), ("bisection_mid_stroke_start", cal.m_mid),
            ("bisection_open_loop", cal.m_open))},
        paper=dict(mean_abs_m=ident.PAPER_MEAN_ERROR, pct=ident.PAPER_PCT, C=ident.PAPER_C))
    fs.json("validation", numbers)
    fs.numbers.update(
        C_truth=ident.EXAMPLE_TRUTH["C"], C_bisection=round(bis.value, 5),
        C_signed=round(sgn.value, 5),
        C_least_squares=round(fit.values["C"], 5), mass_least_squares=round(fit.values["mass"], 4),
        Fdf_least_squares=round(fit.values["Fdf"], 3),
        stable_pct_preset=round(cal.m_preset.stable.pct, 3),
        stable_pct_bisection=round(bis.metric.stable.pct, 4),
        stable_pct_mid_stroke_start=round(cal.m_mid.stable.pct, 3))
    return spread


def _prose(fs, data, preset, cal, rows, cols, fit_clean, spread):
    """The claims checked (the subset fit run for them) and the set's text: the calibration
    table, the metrics and the reading of the least-squares spread."""
    bis, fit = cal.bis, cal.fit
    m_preset, m_mid, m_truth = cal.m_preset, cal.m_mid, cal.m_truth
    lsq_rows = "\n".join(
        f"| {n} | {ident.EXAMPLE_TRUTH[n]:g} | {getattr(preset, n):g} | "
        + (f"{bis.value:.5f} | " if n == "C" else "- | ")
        + f"{fit.values[n]:.5g} +/- {fit.std_ar1[n]:.2g} | "
        f"{_pct(fit.values[n], ident.EXAMPLE_TRUTH[n]):+.2g} % | "
        f"{spread[n]['max_abs_error_pct']:.2g} % | "
        f"{_pct(fit_clean.values[n], ident.EXAMPLE_TRUTH[n]):+.2g} % |"
        for n in FIT_NAMES)
    T = ident.EXAMPLE_TRUTH
    sigma = wb.SensorModel().sigma                     # the record's position noise [m]
    mean_n = math.sqrt(2.0 / math.pi)                  # mean |n| / sigma of white noise
    _require(abs(m_truth.stable.mean_abs / (mean_n * sigma) - 1) < 0.25,
             "the generating parameters reproduce the record to its sensor noise")
    _require(m_mid.stable.pct > 0.5 * ident.PAPER_PCT, "a start-position mismatch alone gives "
             "an error of the size the paper reports")
    sub = ident.fit_parameters(data, SUBSET)
    sub_mass = _pct(sub.values["mass"], T["mass"])
    _require(sub_mass < -20.0 and abs(_pct(sub.values["C"], T["C"])) < 0.5,
             "fitting C and mass alone returns C right and biases the mass low")
    _require(all(abs(b - T["C"]) <= TOL / 2 for b in cols["C_bisection"]),
             "every seed's bisection lands within tol / 2 of the truth")
    diff_step = inspect.signature(ident.fit_parameters).parameters["diff_step"].default
    fs.sections.append(
        "The \"measured\" record is the shipped synthetic example (hidden C = "
        f"{T['C']:g}, mass {T['mass']:g} kg, Fdf {T['Fdf']:g} N; sensor noise in the loop; "
        "start at the end stop). Every "
        "calibration starts from the consistent preset and sees only the file.\n\n"
        "| parameter | truth | preset | bisection | least squares +/- std_ar1 | error | "
        f"max error over {len(rows)} seeds | error, noise-free record |\n"
        "|---|---|---|---|---|---|---|---|\n" + lsq_rows +
        "\n\n"
        f"Metric (stable part, from the first reference edge at {m_preset.t_stable:g} s; mean "
        f"|y_sim - y_exp| in % of the {preset.stroke * 1e3:g} mm stroke): preset C = "
        f"{preset.C:g}: {m_preset.stable.pct:.3f} %; after the "
        f"bisection: {bis.metric.stable.pct:.4f} %; least squares: "
        f"{fit.metric.stable.pct:.4f} %; the generating parameters themselves: "
        f"{m_truth.stable.pct:.4f} % ({m_truth.stable.mean_abs * 1e6:.2g} um: the sensor noise "
        f"itself, mean |n| = {mean_n:.1f} sigma = {mean_n:.1f} x {sigma * 1e6:.1f} um). "
        "Replayed from mid-stroke, as the paper's "
        f"simulation was, with the calibrated C: {m_mid.stable.pct:.2f} % - a start-position "
        f"mismatch alone gives an error of the size the paper reports ({ident.PAPER_PCT:g} "
        "%).\n\n"
        "The Jacobian's standard deviations describe the curvature of the fitted well only. "
        "Over the noise seeds the RMS of (estimate - truth) / std_ar1 is "
        + ", ".join(f"{spread[n]['rms_error_over_std_ar1']:.1f} for {n}" for n in FIT_NAMES)
        + " (1 would mean honest error bars): read `std_ar1` as a lower bound, not as a "
        "confidence interval (`least_squares.png`, `least_squares_seeds.csv`). The mass errors "
        "over the seeds are "
        + ", ".join(f"{_pct(m, ident.EXAMPLE_TRUTH['mass']):+.2f}" for m in cols["mass"])
        + " %; the noise-free record's fit is off by "
        + ", ".join(f"{_pct(fit_clean.values[n], ident.EXAMPLE_TRUTH[n]):+.2g} % ({n})"
                    for n in FIT_NAMES)
        + "; the noisy fits miss by more"
        + (", the mass always high" if min(cols["mass"]) > ident.EXAMPLE_TRUTH["mass"] else "")
        + ": the sensor noise, though "
        "averaged over the windows, moves the optimiser on the rugged, stick-slip-shaped cost "
        "(the module notes of `workbench.identification.calibrate` explain the window means and "
        f"the {100 * diff_step:g} % difference step). Fitting a subset (C and mass with Fdf "
        "left at the preset) biases the mass by about "
        f"{sub_mass:+.0f} %: the fit absorbs the friction error "
        "(`tests/identification/test_calibrate.py`). "
        + ("The bisection's result is the same on every seed: its comparisons are far above "
           "the noise, so it lands on the same final bracket, "
           if len(set(cols["C_bisection"])) == 1 else
           f"The bisection's results span {min(cols['C_bisection']):.5f} to "
           f"{max(cols['C_bisection']):.5f}, ")
        + f"within tol / 2 = {sci(TOL / 2)} of the truth as the method promises.")


def build(fs) -> None:
    data = ident.load_example()
    preset = wb.ServoParams.consistent()
    truth = preset.replace(**ident.EXAMPLE_TRUTH)
    cal = _calibrations(data, preset, truth)
    _fig_replays(fs, data, preset, cal)
    _metric_against_c(fs, data, preset, cal.bis, cal.sgn)
    rows, cols, fit_clean = _seed_fits(fs, truth, cal.fit, cal.bis)
    _fig_least_squares(fs, preset, cols)
    spread = _numbers(fs, cal, cols, fit_clean)
    _prose(fs, data, preset, cal, rows, cols, fit_clean, spread)


if __name__ == "__main__":  # pragma: no cover
    from ._common import FigureSet
    fs = FigureSet("validation", TITLE)
    build(fs)
    fs.finish()
