"""Ensembles: how the paper's controllers and the designed ones do across the spread of a real
rig, and where in the gain plane the nonlinear loop behaves (``workbench.ensemble``).

* **Monte-Carlo** over the rig's spread: the discharge coefficient C, the friction (Fsfmax, beta,
  and Fdf as a fraction of Fsfmax so that Fdf <= Fsfmax holds by construction), the moving mass
  and the supply pressure, uniform over :data:`RANGES`; the pulse (Section 5.1), 40 s. Every
  controller of :data:`CONTROLLERS` runs the same draws (run i has the same parameters for
  every controller: the draws depend on the seed and the index only): the paper's two on
  :data:`N_DRAWS`, the designed four on the first :data:`N_DESIGN` of them (:func:`draws_for`).
  The designed controllers are the design study's presets (``analysis/design.py``,
  :mod:`workbench.design.presets`), designed once on the nominal consistent preset: they do
  not know the drawn rig, which is the robustness question.
  Distributions of the IAE, of the worst edge's time to within 1 mm and of its time to stay
  within 0.05 mm, and the share of the draws that meet each design target of the design issue
  (:data:`TARGETS`, :func:`meets_targets`) with 95 % bootstrap intervals (:func:`bootstrap`)
  and the shares on each half of the draws (:func:`halves`), which say how stable the numbers
  are.
* **Gain map**: the pulse IAE of the incremental PID (Kd = 1e-4) on a Kp x Ki grid of the
  nonlinear model, with the linear loop's stability boundary (``workbench.linear``) over it.
* **Sensitivity**: one parameter at a time to the ends of its range (tornado), against the
  Spearman rank correlations of the Monte-Carlo.

The controllers compared are :data:`CONTROLLERS`: add a line there to put another controller
through every part of the study. ``fs.quick`` (the build's ``--quick``) runs a few draws of
14 s and a small map, to check the build, not for results.
"""
from __future__ import annotations

import copy
import functools
import math
import sys
import time

import matplotlib.colors as mcolors
import matplotlib.patheffects as pe
import matplotlib.ticker as mticker
import numpy as np

import workbench as wb
from workbench import linear, plotting
from workbench.ensemble import Cases, Grid, MonteCarlo, Outputs, Uniform
from workbench.ensemble.outputs import band_label
from workbench.design.benchmark import TARGETS as DESIGN_TARGETS
from workbench.model.valve import U_MAX, U_MIN
from workbench.plotting import PALETTE

from ._common import LOCATED_DIGITS, SIZES, plt, rounded

TITLE = ("Ensembles: the paper's and the designed controllers across the spread of a rig, and "
         "the PID's gain plane")

P0 = wb.ServoParams.consistent()


@functools.lru_cache(maxsize=None)
def _prototype(name):
    """The design study's preset `name`, designed on the nominal consistent preset (made once:
    the designs solve for rest voltages, observers and LQR gains)."""
    make = dict(pid=wb.PositionalPID.tuned, lqr=lambda: wb.StateFeedback.lqr(P0),
                cascade=lambda: wb.ForceCascade.tuned(params=P0),
                smc=lambda: wb.SlidingMode.design(params=P0))
    return make[name]()


def positional_pid():
    """The tuned positional PID (``PositionalPID.tuned()``)."""
    return copy.copy(_prototype("pid"))


def state_feedback():
    """The PVA+I state feedback by LQR (``StateFeedback.lqr``), designed on the nominal
    consistent preset."""
    return copy.copy(_prototype("lqr"))


def force_cascade():
    """The tuned force cascade (``ForceCascade.tuned``), compensators from the nominal
    consistent preset."""
    return copy.copy(_prototype("cascade"))


def sliding_mode():
    """The sliding mode (``SlidingMode.design``), its model the nominal consistent preset."""
    return copy.copy(_prototype("smc"))


#: The controllers of the study: key -> (label, factory). One line adds one.
CONTROLLERS = {
    "pid4": ("incremental PID, Table 4", wb.IncrementalPID.table4),
    "rbf5": ("RBF-tuned PID, Table 5", wb.RBFTunedPID.table5),
    "pid": ("positional PID, tuned", positional_pid),
    "lqr": ("PVA+I state feedback, LQR", state_feedback),
    "cascade": ("force cascade, tuned", force_cascade),
    "smc": ("sliding mode", sliding_mode),
}
#: The house palette as in the design study: the paper's controllers grey and orange, the
#: designs blue, purple, vermillion, green.
COLORS = dict(pid4=PALETTE[7], rbf5=PALETTE[1], pid=PALETTE[0], lqr=PALETTE[4],
              cascade=PALETTE[3], smc=PALETTE[2])
#: The paper's controllers (the rest are the designs).
PAPER = ("pid4", "rbf5")

T_END = 40.0
#: Draws of the paper's controllers (the issue's 1000).
N_DRAWS = 1000
#: Draws of each designed controller: the first N_DESIGN of the same draws (all of them at
#: N_DESIGN = N_DRAWS, as now). The build's time decides it: with all 1000 draws for the six
#: controllers it took 586 s and 334 s on a 2-core machine shared with other jobs (a designed
#: controller's 40 s run 60-210 ms on the threads engine, the sliding mode's the most).
N_DESIGN = 1000
#: Why the designed controllers run fewer draws than the paper's (when N_DESIGN < N_DRAWS).
REDUCED = "to keep the build's time within about 15 minutes"
SEED = 20251
#: Bootstrap resamples of the interval of each share, and their seed.
N_BOOT, BOOT_SEED = 2000, 7
#: Monte-Carlo ranges (uniform): field -> (lo, hi) [SI], and how the study states them.
RANGES = {
    "C": (P0.C * 0.85, P0.C * 1.15),
    "Fsfmax": (P0.Fsfmax * 0.7, P0.Fsfmax * 1.3),
    "beta": (P0.beta * 0.7, P0.beta * 1.3),
    "Fdf": (0.70, 0.95),                  # as a fraction of Fsfmax (nominal 0.825)
    "mass": (0.3, 1.0),
    "Ps": (P0.Pe + 0.4e6, P0.Pe + 0.6e6),
}
RANGE_TEXT = {"C": "C +/-15 %", "Fsfmax": "Fsfmax +/-30 %", "beta": "beta +/-30 %",
              "Fdf": "Fdf = 0.70-0.95 x Fsfmax (nominal 0.825)", "mass": "mass 0.3-1.0 kg",
              "Ps": "Ps 0.4-0.6 MPa gauge"}
#: Design targets of the design issue (workbench.design.benchmark.TARGETS): within 0.05 mm of
#: each target from 1 s after each edge on (reached and kept), 10-90 % rise time <= 0.4 s,
#: overshoot <= 1 mm, no end-stop contact.
TARGETS = dict(band=DESIGN_TARGETS["fine_ideal"], within=DESIGN_TARGETS["within"],
               rise=DESIGN_TARGETS["rise"], overshoot=DESIGN_TARGETS["overshoot"])
#: The targets' names, in the order of :func:`meets_targets`.
TARGET_NAMES = (f"within {TARGETS['band'] * 1e3:g} mm from {TARGETS['within']:g} s",
                f"rise <= {TARGETS['rise']:g} s", f"overshoot <= {TARGETS['overshoot'] * 1e3:g} mm",
                "no end stop", "all targets")
OUTPUTS = Outputs(bands=(1e-3, TARGETS["band"]))
#: The gain map: Kp [V/m] and Ki [V/m per sample], log-spaced.
# grid values to 6 significant digits: numpy's power differs in its last bit between CPUs
# (its AVX-512 code), and a grid value is a choice, not a result
MAP_KP = rounded(np.geomspace(1.0, 1e4, 16), 6)
MAP_KI = rounded(np.concatenate([[0.0], np.geomspace(1e-6, 1e-1, 9)]), 6)
MAP_KD = 1e-4
#: Length of the full-open travels of the valve limit [s].
VALVE_T_END = 1.5
#: A quick build (fs.quick): draws, designed draws, run length [s], map size.
QUICK = dict(n=8, n_design=4, why="a quick build, to check the build", t_end=14.0,
             map_kp=rounded(np.geomspace(1.0, 1e4, 3), 6), map_ki=np.array([0.0, 1e-5, 1e-2]))


def valve_up():
    """The valve fully open towards +y (open loop)."""
    return wb.OpenLoop(U_MAX)


def valve_down():
    """The valve fully open towards -y (open loop)."""
    return wb.OpenLoop(U_MIN)


def valve_rise(res):
    """``outputs.extra`` of a full-open travel: its 10-90 % rise time [s] from the start
    position to the reference, the overtravel past the reference (to the end stop) cut off."""
    start, target = float(res.y[0]), float(res.r[-1])
    y = np.minimum(res.y, target) if target > start else np.maximum(res.y, target)
    return {"valve_rise_s": wb.metrics.rise_time(res.t, y, target, start)}


def valve_limit_specs(n, t_end=VALVE_T_END):
    """The fastest edge each draw allows: the first `n` draws, from rest at one pulse target
    with the valve fully open towards the other (open loop), up and down."""
    out = {}
    for name, factory, y0 in (("up", valve_up, -0.09), ("down", valve_down, 0.09)):
        spec = mc_spec(factory, n, t_end)
        out[name] = MonteCarlo(factory, spec.draws, n=n, seed=SEED, t_end=t_end, y0=y0,
                               reference=wb.reference.constant(-y0),
                               outputs=Outputs(extra=valve_rise))
    return out


def _draws_text(cfg, long=False):
    """How many draws the controllers run, as the figure caption and the text say it."""
    n_paper = draws_for(PAPER[0], cfg["n"], cfg["n_design"])
    n_design = draws_for("design", cfg["n"], cfg["n_design"])
    if n_design == n_paper:
        return (f"Every controller runs the same {n_paper} draws" if long else
                f"{n_paper} draws each")
    text = f"the paper's on {n_paper}, the designs on the first {n_design}"
    return (f"The paper's controllers run {n_paper} draws, the designed ones the first "
            f"{n_design} of the same draws ({cfg.get('why', REDUCED)})") if long else text


def _first(n, cfg):
    """'first n ' when n is a part of the draws, 'n ' when it is all of them."""
    return f"{n} " if n >= draws_for(PAPER[0], cfg["n"], cfg["n_design"]) else f"first {n} "


def draws_for(key, n=None, n_design=None):
    """How many of the draws controller `key` runs."""
    n = N_DRAWS if n is None else n
    n_design = N_DESIGN if n_design is None else n_design
    return n if key in PAPER else min(n, n_design)


def mc_spec(factory, n=None, t_end=T_END, seed=SEED):
    """The Monte-Carlo of `factory` over :data:`RANGES`: the first `n` draws (default
    :data:`N_DRAWS`) of the seed."""
    n = N_DRAWS if n is None else n
    draws = {k: Uniform(lo, hi, per="Fsfmax" if k == "Fdf" else None)
             for k, (lo, hi) in RANGES.items()}
    return MonteCarlo(factory, draws, n=n, seed=seed, t_end=t_end, outputs=OUTPUTS)


def _pid(kp, ki):
    return wb.IncrementalPID(kp, ki, MAP_KD)


def map_spec(kp=MAP_KP, ki=MAP_KI, t_end=T_END):
    return Grid(_pid, gains={"kp": list(map(float, kp)), "ki": list(map(float, ki))},
                t_end=t_end, outputs=Outputs())


def oat_cases():
    """(labels, cases): nominal, then each parameter at the low and high end of its range.
    As in the Monte-Carlo, Fdf moves as its fraction of Fsfmax, and Fsfmax moves Fdf along
    (the fraction kept at its nominal 0.825), so that Fdf <= Fsfmax holds."""
    labels, cases = ["nominal"], [{}]
    ratio = P0.Fdf / P0.Fsfmax
    for k, (lo, hi) in RANGES.items():
        for end, v in (("low", lo), ("high", hi)):
            labels.append(f"{k} {end}")
            cases.append({"Fdf": v * P0.Fsfmax} if k == "Fdf" else
                         {"Fsfmax": v, "Fdf": v * ratio} if k == "Fsfmax" else {k: v})
    return labels, cases


def meets_targets(df):
    """Per run, one boolean Series per target of :data:`TARGET_NAMES`: every edge within 0.05 mm
    of its target from 1 s after the edge to the next edge (the worst edge's settling time into
    the band, ``settling_50um_max_s``, <= 1 s), every edge's 10-90 % rise time <= 0.4 s,
    every overshoot <= 1 mm, no sample at an end stop; and all four. An edge that never gets
    there (NaN) and a run that failed meet none."""
    lab = band_label(TARGETS["band"])
    ok = df["status"] == "ok"
    band = df[f"settling_{lab}_max_s"] <= TARGETS["within"]
    rise = df["rise_time_max_s"] <= TARGETS["rise"]
    over = df["overshoot_max_m"] <= TARGETS["overshoot"]
    stop = df["endstop_time_s"] == 0.0
    return band & ok, rise & ok, over & ok, stop & ok, band & rise & over & stop & ok


def bootstrap(flags, n_boot=N_BOOT, seed=BOOT_SEED):
    """(share, lo, hi): the share of True in `flags` and its 95 % percentile bootstrap
    interval over `n_boot` resamples of the draws (seeded)."""
    x = np.asarray(flags, dtype=float)
    if x.size == 0:
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, size=(n_boot, x.size))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(x.mean()), float(lo), float(hi)


def halves(flags):
    """(share on the first half of the draws, share on the second half): two independent
    samples of the same size."""
    x = np.asarray(flags, dtype=float)
    h = x.size // 2
    return float(x[:h].mean()) if h else math.nan, float(x[h:].mean()) if x.size else math.nan


# ------------------------------------------------------------------------------ runs
def _run_all(cfg):
    times = {}
    mc = {}
    for key, (_, factory) in CONTROLLERS.items():
        t0 = time.perf_counter()
        n = draws_for(key, cfg["n"], cfg["n_design"])
        mc[key] = wb.run_ensemble(mc_spec(factory, n, cfg["t_end"])).frame
        times[f"mc_{key}"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    gmap = wb.run_ensemble(map_spec(cfg["map_kp"], cfg["map_ki"], cfg["t_end"]))
    times["map"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    lim = {k: wb.run_ensemble(sp).frame for k, sp in valve_limit_specs(cfg["n_design"]).items()}
    valve = lim["up"][["run", "status"]].copy()
    valve["valve_rise_up_s"] = lim["up"]["valve_rise_s"]
    valve["valve_rise_down_s"] = lim["down"]["valve_rise_s"]
    valve["valve_rise_s"] = np.maximum(valve["valve_rise_up_s"].fillna(math.inf),   # never:
                                       valve["valve_rise_down_s"].fillna(math.inf))  # inf
    valve.loc[(lim["up"]["status"] != "ok") | (lim["down"]["status"] != "ok"),
              "valve_rise_s"] = math.nan
    times["valve_limit"] = time.perf_counter() - t0
    labels, cases = oat_cases()
    oat = {}
    t0 = time.perf_counter()
    for key, (_, factory) in CONTROLLERS.items():
        oat[key] = wb.run_ensemble(Cases(factory, cases, labels=labels, t_end=cfg["t_end"],
                                         outputs=OUTPUTS)).frame
    times["oat"] = time.perf_counter() - t0
    return mc, gmap, oat, valve, times


def stability_boundary(ki_values):
    """The linear loop's stable Kp interval [V/m] at mid-stroke for each Ki > 0 (Kd = MAP_KD);
    NaN for Ki = 0 (the velocity-form PID then has a mode on the unit circle, z = 1, and the
    pole-magnitude bisection reads noise) and where Kp = 8 is unstable."""
    lin = linear.linearize(P0, wb.operating_point(P0, 0.0))
    out = []
    for ki in ki_values:
        if not ki > 0:
            out.append((math.nan, math.nan))
            continue
        try:
            lo, hi = linear.stable_kp_range(lin, ki=float(ki), kd=MAP_KD, kp_ref=8.0)
        except ValueError:
            lo, hi = math.nan, math.nan
        out.append((lo, hi))
    return np.array(out)


# ------------------------------------------------------------------------------ figures
def _ecdf(ax, x, color, label):
    """The share of draws with a value <= x; a draw without a value (never) keeps the curve
    below 1."""
    x = np.sort(np.asarray(x, dtype=float))
    fin = x[np.isfinite(x)]
    if fin.size:
        ax.step(np.concatenate([[fin[0]], fin]),
                np.concatenate([[0], np.arange(1, fin.size + 1)]) / x.size,
                where="post", color=color, label=label)
    else:                                  # never: a flat line at 0 keeps the legend entry
        ax.plot([], [], color=color, label=label)


def _fig_mc(fs, mc, stats, vstat, cfg):
    lab = band_label(TARGETS["band"])
    fig, axs = plt.subplots(2, 2, figsize=SIZES["grid"])
    for key, df in mc.items():
        label = f"{CONTROLLERS[key][0]} ({len(df)} draws)"
        _ecdf(axs[0, 0], df["iae_m_s"] * 1e3, COLORS[key], label)
        _ecdf(axs[0, 1], df["t_band_1mm_max_s"], COLORS[key], label)
        _ecdf(axs[1, 0], df[f"settling_{lab}_max_s"], COLORS[key], label)
    axs[0, 0].set(xscale="log", xlabel=f"IAE over the {cfg['t_end']:g} s pulse [mm s]",
                  ylabel="share of draws [-]", title="IAE (log scale)", ylim=(0, 1.02))
    axs[0, 1].set(xscale="log", xlabel="worst edge's time to within 1 mm [s]",
                  ylabel="share of draws [-]",
                  title="time to within 1 mm, log scale (below 1: draws that never get there)",
                  ylim=(0, 1.02))
    for ax in axs[0]:
        ax.xaxis.set_major_locator(mticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(mticker.NullFormatter())
    axs[1, 0].axvline(TARGETS["within"], color="k", lw=0.8, ls="--")
    axs[1, 0].set(xlabel=f"worst edge's time from which it stays within "
                         f"{TARGETS['band'] * 1e3:g} mm [s]", ylabel="share of draws [-]",
                  title=f"staying within {TARGETS['band'] * 1e3:g} mm (target: from "
                        f"{TARGETS['within']:g} s, dashed)", ylim=(0, 1.02))
    ax = axs[1, 1]
    x = np.arange(len(TARGET_NAMES))
    w = 0.8 / max(1, len(mc))
    for j, key in enumerate(mc):
        st = stats[key]["targets"]
        val = np.array([100 * st[n]["share"] for n in TARGET_NAMES])
        err = np.array([[100 * (st[n]["share"] - st[n]["lo"]) for n in TARGET_NAMES],
                        [100 * (st[n]["hi"] - st[n]["share"]) for n in TARGET_NAMES]])
        ax.bar(x + (j - (len(mc) - 1) / 2) * w, val, w, color=COLORS[key],
               yerr=err, error_kw=dict(lw=0.8, capsize=1.5, ecolor="k"))
    j = TARGET_NAMES.index(f"rise <= {TARGETS['rise']:g} s")
    ax.hlines(100 * vstat["share"], j - 0.45, j + 0.45, color="k", lw=2,
              label=f"full-open valve: draws that allow a {TARGETS['rise']:g} s rise")
    ax.legend(fontsize="small", loc="upper left")
    ax.set_xticks(x, [n.replace(" from", "\nfrom").replace(" <=", "\n<=").replace("no end ",
                      "no end\n").replace("all ", "all\n") for n in TARGET_NAMES],
                  fontsize="small")
    ax.set(ylabel="draws meeting it [%]", ylim=(0, 119),
           title="design targets (bars: 95 % bootstrap intervals)")
    plotting.legend_outside(fig, axs[0, 0], ncol=3)
    fs.save(fig, "mc_distributions",
            f"Monte-Carlo over {', '.join(RANGE_TEXT.values())} (the same draws for each "
            f"controller: {_draws_text(cfg)}), {cfg['t_end']:g} s pulse: IAE, the worst "
            "edge's time to within 1 mm and to stay within 0.05 mm, and the share of draws "
            "that meet each design target, with the share whose valve, fully open, allows the "
            "rise time at all.")


def _fig_map(fs, gmap, boundary, cfg):
    kp, ki = cfg["map_kp"], cfg["map_ki"]
    ds = gmap.to_xarray()
    iae = ds["iae_m_s"].values * 1e3                 # (kp, ki) [mm s]
    ok = ds["status"].values == "ok"
    fig, ax = plt.subplots(figsize=SIZES["single"])
    ki_plot = np.where(ki > 0, ki, ki[ki > 0].min() / 10)      # Ki = 0 drawn one decade down
    data = np.where(ok, iae, np.nan).T
    mesh = ax.pcolormesh(kp, ki_plot, data, shading="nearest", cmap="viridis",
                         norm=mcolors.LogNorm())
    bad = np.argwhere(~ok.T)
    if bad.size:
        ax.plot(kp[bad[:, 1]], ki_plot[bad[:, 0]], "x", color=PALETTE[3], ms=7,
                label="run failed (left the state space)")
    bar = fig.colorbar(mesh, ax=ax, label="IAE (log scale) [mm s]")
    bar.ax.yaxis.set_major_locator(mticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    bar.ax.yaxis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v:g}"))
    bar.ax.yaxis.set_minor_formatter(mticker.NullFormatter())
    ax.plot(boundary[:, 1], ki_plot, "w--", lw=2.5,
            path_effects=[pe.Stroke(linewidth=4.5, foreground="k"), pe.Normal()],
            label="linear loop at mid-stroke: largest stable Kp")
    ax.plot([8.0], [1e-5], "*", color="white", ms=14, mec="k", label="Table 4")
    ax.set(xscale="log", yscale="log", xlabel="Kp [V/m]",
           ylabel="Ki [V/m per sample] (Ki = 0: bottom row)",
           title=f"Incremental PID (Kd = {MAP_KD:g}), pulse IAE over {cfg['t_end']:g} s")
    plotting.legend_outside(fig, ax, ncol=3)
    fs.save(fig, "gain_map",
            "Kp x Ki map of the pulse IAE on the nonlinear model (incremental PID, Kd = 1e-4, "
            "consistent preset), with the linear loop's stability boundary at mid-stroke "
            "(workbench.linear.stable_kp_range) and the runs that failed.")


def _fig_tornado(fs, tor, rank):
    keys = list(tor)
    ncol = 3 if len(keys) > 4 else min(2, len(keys))
    nrow = math.ceil(len(keys) / ncol)
    fig, axs = plt.subplots(nrow, ncol, figsize=SIZES["grid"], squeeze=False)
    for ax in axs.ravel()[len(keys):]:
        ax.set_visible(False)
    for ax, key in zip(axs.ravel(), keys):
        rows = sorted(tor[key], key=lambda r: max(abs(r["low_pct"]), abs(r["high_pct"])))
        y = np.arange(len(rows))
        ax.barh(y, [r["low_pct"] for r in rows], color=PALETTE[5], label="parameter at the "
                "low end of its range")
        ax.barh(y, [r["high_pct"] for r in rows], color=PALETTE[4], alpha=0.7,
                label="parameter at the high end")
        ax.set_yticks(y, [f"{r['param']} ({rank[key][r['param']]:+.2f})" for r in rows],
                      fontsize="small")
        ax.axvline(0, color="k", lw=0.8)
        ax.set(xlabel="IAE change from nominal [%]",
               title=f"{CONTROLLERS[key][0]}\n(nominal {tor[key][0]['nominal_iae_m_s'] * 1e3:.0f}"
                     " mm s)")
    fig.suptitle("IAE with each parameter alone at the ends of its range; in brackets, its "
                 "rank correlation with the IAE over the Monte-Carlo")
    plotting.legend_outside(fig, axs[0, 0], ncol=2)
    fs.save(fig, "tornado",
            "Sensitivity of the pulse IAE: each parameter alone at the ends of its Monte-Carlo "
            f"range ({'; '.join(RANGE_TEXT.values())}; bars), with the Spearman rank "
            "correlation of the IAE with that parameter over the Monte-Carlo draws (in "
            "brackets).")


# ------------------------------------------------------------------------------ numbers
def _tornado_rows(oat):
    out = {}
    for key, df in oat.items():
        nom = df.loc[df["case"] == "nominal", "iae_m_s"].item()
        rows = []
        for k in RANGES:
            lo = df.loc[df["case"] == f"{k} low", "iae_m_s"].item()
            hi = df.loc[df["case"] == f"{k} high", "iae_m_s"].item()
            rows.append(dict(param=k, low_pct=100 * (lo / nom - 1), high_pct=100 * (hi / nom - 1),
                             nominal_iae_m_s=nom))
        out[key] = rows
    return out


def _rank(mc):
    out = {}
    for key, df in mc.items():
        ok = df[df["status"] == "ok"]
        cols = ["C", "Fsfmax", "beta", "Fdf_per_Fsfmax", "mass", "Ps"]
        r = ok[cols + ["iae_m_s"]].rank().corr()["iae_m_s"]
        out[key] = {("Fdf" if c == "Fdf_per_Fsfmax" else c): float(r[c]) for c in cols}
    return out


def _stats(df):
    """The numbers of one controller's Monte-Carlo (the table's row)."""
    ok = df[df["status"] == "ok"]
    iae = ok["iae_m_s"].to_numpy()
    q = np.percentile(iae, [5, 50, 95]) if iae.size else [math.nan] * 3
    rng = np.random.default_rng(BOOT_SEED)
    med = np.median(iae[rng.integers(0, iae.size, size=(N_BOOT, iae.size))], axis=1) \
        if iae.size else np.array([math.nan])
    t1 = df["t_band_1mm_max_s"].fillna(math.inf).to_numpy()      # never: after every draw
    targets = {}
    for name, flags in zip(TARGET_NAMES, meets_targets(df)):
        share, lo, hi = bootstrap(flags.to_numpy())
        h1, h2 = halves(flags.to_numpy())
        targets[name] = dict(share=share, lo=lo, hi=hi, first_half=h1, second_half=h2)
    return dict(draws=len(df), runs_ok=len(ok), iae_p5_m_s=float(q[0]),
                iae_median_m_s=float(q[1]), iae_p95_m_s=float(q[2]),
                iae_median_lo_m_s=float(np.percentile(med, 2.5)),
                iae_median_hi_m_s=float(np.percentile(med, 97.5)),
                t_1mm_median_s=float(np.median(t1)),
                never_1mm=float((ok["edges_missed_1mm"] > 0).mean()) if len(ok) else math.nan,
                targets=targets)


def _pct(v):
    return "n/a" if not math.isfinite(v) else f"{100 * v:.1f}"


def _secs(v):
    return "never" if v == math.inf else "n/a" if not math.isfinite(v) else f"{v:.2f}"


def build(fs) -> None:
    t0 = time.perf_counter()
    cfg = dict(n=N_DRAWS, n_design=N_DESIGN, t_end=T_END, map_kp=MAP_KP, map_ki=MAP_KI)
    if fs.quick:
        cfg.update(QUICK)
    mc, gmap, oat, valve, times = _run_all(cfg)
    boundary = stability_boundary(cfg["map_ki"])
    stats = {k: _stats(df) for k, df in mc.items()}
    tor, rank = _tornado_rows(oat), _rank(mc)
    lab = band_label(TARGETS["band"])
    keep = ["run", "C", "Fsfmax", "beta", "Fdf_per_Fsfmax", "Fdf", "mass", "Ps", "iae_m_s",
            "t_band_1mm_max_s", f"t_band_{lab}_max_s", f"settling_{lab}_max_s",
            "rise_time_max_s", "overshoot_max_m", "endstop_time_s", "u_tv_V", "status",
            "message"]
    for key, df in mc.items():
        wb.ensemble.save(df[keep], fs.dir / f"mc_{key}.csv")
    wb.ensemble.save(gmap.frame[["run", "kp", "ki", "iae_m_s", "t_band_1mm_max_s",
                                 "endstop_time_s", "status", "message"]], fs.dir / "gain_map.csv")
    # the lower edge is where a pole near z = 1 crosses the unit circle so slowly that its
    # magnitude's rounding moves the edge by ~3e-5 relative: the located kind of
    # analysis._common; the upper edge is a fast crossing, a value
    fs.csv("stability_boundary", {"ki": cfg["map_ki"],
                                  "kp_lo": rounded(boundary[:, 0], LOCATED_DIGITS),
                                  "kp_hi": boundary[:, 1]},
           header=f"linear loop at mid-stroke (consistent preset), Kd = {MAP_KD:g}: stable for "
                  "kp_lo < Kp < kp_hi [V/m]; Ki [V/m per sample]")
    fs.rows_csv("tornado.csv", [dict(controller=k, **r) for k, rows in tor.items() for r in rows])
    fs.rows_csv("targets.csv", [dict(controller=k, target=n, draws=float(st["draws"]), **v)
                                for k, st in stats.items() for n, v in st["targets"].items()])
    vflags = (valve["valve_rise_s"] <= TARGETS["rise"]).to_numpy()
    vshare, vlo, vhi = bootstrap(vflags)
    vstat = dict(share=vshare, lo=vlo, hi=vhi, median_s=float(np.median(valve["valve_rise_s"])),
                 draws=len(valve))
    wb.ensemble.save(valve, fs.dir / "mc_valve_limit.csv")
    _fig_mc(fs, mc, stats, vstat, cfg)
    _fig_map(fs, gmap, boundary, cfg)
    _fig_tornado(fs, tor, rank)

    # ---- prose from the numbers
    lines = [f"Monte-Carlo: {', '.join(RANGE_TEXT.values())}, uniform, seed {SEED}; "
             f"{cfg['t_end']:g} s pulse. {_draws_text(cfg, long=True)}; the designs are the "
             "design study's presets, designed once on the nominal consistent preset. Targets "
             "(the design issue's): "
             f"within {TARGETS['band'] * 1e3:g} mm of each target from {TARGETS['within']:g} s "
             f"after each edge on, 10-90 % rise time <= {TARGETS['rise']:g} s, overshoot <= "
             f"{TARGETS['overshoot'] * 1e3:g} mm, no end-stop contact. Intervals: 95 % "
             f"percentile bootstrap over the draws ({N_BOOT} resamples).", ""]
    head = (["controller", "draws (ok)", "median IAE [mm s] (95 %)", "IAE 5-95 % [mm s]",
             "worst edge to 1 mm, median [s]", "an edge never within 1 mm [%]"]
            + [f"{n} [%]" for n in TARGET_NAMES[:-1]] + ["all targets [%] (95 %)"])
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    order = [k for k in stats if k not in PAPER] + [k for k in stats if k in PAPER]
    fs.numbers["share_all_targets"] = {k: stats[k]["targets"][TARGET_NAMES[-1]]["share"]
                                       for k in order}
    for key, st in stats.items():
        tg = st["targets"]
        al = tg[TARGET_NAMES[-1]]
        lines.append(
            f"| {CONTROLLERS[key][0]} | {st['draws']} ({st['runs_ok']}) | "
            f"{st['iae_median_m_s'] * 1e3:.1f} ({st['iae_median_lo_m_s'] * 1e3:.1f}-"
            f"{st['iae_median_hi_m_s'] * 1e3:.1f}) | {st['iae_p5_m_s'] * 1e3:.1f}-"
            f"{st['iae_p95_m_s'] * 1e3:.1f} | {_secs(st['t_1mm_median_s'])} | "
            f"{_pct(st['never_1mm'])} | "
            + " | ".join(_pct(tg[n]["share"]) for n in TARGET_NAMES[:-1])
            + f" | {_pct(al['share'])} ({_pct(al['lo'])}-{_pct(al['hi'])}) |")
        fs.numbers[key] = dict(
            draws=st["draws"], runs_ok=st["runs_ok"], iae_median_m_s=st["iae_median_m_s"],
            iae_p5_m_s=st["iae_p5_m_s"], iae_p95_m_s=st["iae_p95_m_s"],
            share_all_targets=al["share"], share_all_targets_lo=al["lo"],
            share_all_targets_hi=al["hi"],
            share_band_50um_1s=tg[TARGET_NAMES[0]]["share"],
            share_rise_0p4s=tg[TARGET_NAMES[1]]["share"],
            share_overshoot_1mm=tg[TARGET_NAMES[2]]["share"],
            share_no_endstop=tg[TARGET_NAMES[3]]["share"],
            top_sensitivity=max(rank[key], key=lambda c: abs(rank[key][c])))
    lines += ["", "How stable the shares are: each share with its 95 % bootstrap interval, and "
              "on each half of the draws (two independent samples of half the size; "
              "`targets.csv` has every target).", "",
              "| controller | target | share [%] | 95 % interval [%] | first half [%] | "
              "second half [%] |", "|---|---|---|---|---|---|"]
    for key, st in stats.items():
        for n in TARGET_NAMES:
            v = st["targets"][n]
            if key in PAPER and n != TARGET_NAMES[-1]:
                continue
            lines.append(f"| {CONTROLLERS[key][0]} | {n} | {_pct(v['share'])} | "
                         f"{_pct(v['lo'])}-{_pct(v['hi'])} | {_pct(v['first_half'])} | "
                         f"{_pct(v['second_half'])} |")
    best_key = max((k for k in stats if k not in PAPER),
                   key=lambda k: stats[k]["targets"][TARGET_NAMES[-1]]["share"])
    bst = stats[best_key]["targets"]
    worst_target = min(TARGET_NAMES[:-1], key=lambda n: bst[n]["share"])
    rise_name = TARGET_NAMES[1]
    vr = valve.set_index("run")["valve_rise_s"]
    ratio_min = min(float(np.nanmin(df.set_index("run")["rise_time_max_s"].reindex(vr.index)
                                    / vr)) for k, df in mc.items() if k not in PAPER)
    best_rise = max((k for k in stats if k not in PAPER),
                    key=lambda k: stats[k]["targets"][rise_name]["share"])
    lines += ["", f"Across the spread the design that meets all targets most often is the "
              f"{CONTROLLERS[best_key][0]} ({_pct(bst[TARGET_NAMES[-1]]['share'])} % of its "
              f"draws, 95 % interval {_pct(bst[TARGET_NAMES[-1]]['lo'])}-"
              f"{_pct(bst[TARGET_NAMES[-1]]['hi'])} %); the target it misses most is "
              f"\"{worst_target}\" ({_pct(bst[worst_target]['share'])} % meet it).",
              "", f"The rise target is at the valve's limit. From rest at one pulse target with "
              f"the valve fully open towards the other (open loop, `mc_valve_limit.csv`), the "
              f"slider rises 10-90 % within {TARGETS['rise']:g} s in both directions on "
              f"{_pct(vshare)} % of the {_first(vstat['draws'], cfg)}draws (95 % interval "
              f"{_pct(vlo)}-{_pct(vhi)} %; median of the slower direction "
              f"{_secs(vstat['median_s'])} s). A closed loop starts its edges from its own "
              f"pressures, not the rest state, but gains little on that: over the designs and "
              f"these draws its worst edge's rise time is at least {ratio_min:.3f} times the "
              f"full-open travel's. The best design on this target, the "
              f"{CONTROLLERS[best_rise][0]}, meets it on "
              f"{_pct(stats[best_rise]['targets'][rise_name]['share'])} % of its draws."]
    fs.numbers["valve_limit"] = dict(share_rise_possible=vshare, share_lo=vlo, share_hi=vhi,
                                     median_rise_s=vstat["median_s"], draws=vstat["draws"],
                                     closed_over_open_rise_min=ratio_min)
    ds = gmap.to_xarray()
    kp, ki = cfg["map_kp"], cfg["map_ki"]
    iae = np.where(ds["status"].values == "ok", ds["iae_m_s"].values, np.nan)
    i, j = np.unravel_index(np.nanargmin(iae), iae.shape)
    best = dict(kp=float(kp[i]), ki=float(ki[j]), iae_m_s=float(iae[i, j]))
    n_failed = int((ds["status"].values != "ok").sum())
    unstable_ok = int(sum(1 for a in range(len(kp)) for b in range(len(ki))
                          if np.isfinite(boundary[b, 1]) and kp[a] > boundary[b, 1]
                          and ds["status"].values[a, b] == "ok"))
    pos = ki > 0
    fs.numbers["gain_map"] = dict(best=best, failed_runs=n_failed,
                                  runs_beyond_linear_boundary_that_finished=unstable_ok,
                                  kp_hi_at_table4_ki=float(np.interp(
                                      1e-5, ki[pos], boundary[pos, 1])))
    top = {k: sorted(rank[k], key=lambda c: -abs(rank[k][c]))[:2] for k in rank}
    lines += ["", f"Gain map: {len(kp)} x {len(ki)} runs; the smallest pulse IAE is "
              f"{best['iae_m_s'] * 1e3:.1f} mm s at Kp = {best['kp']:.3g} V/m, "
              f"Ki = {best['ki']:.3g}; "
              f"{n_failed} runs failed (left the state space). The linear loop at mid-stroke is "
              f"stable up to Kp = {np.nanmin(boundary[:, 1]):.0f}-{np.nanmax(boundary[:, 1]):.0f}"
              " V/m for every Ki > 0 of the map; "
              f"{unstable_ok} runs beyond that boundary still finished (the valve's saturation "
              "and the friction bound them: the linear boundary is about small motions at "
              "mid-stroke).",
              "", "Sensitivity: the parameters with the largest rank correlation with the IAE: "
              + "; ".join(f"{CONTROLLERS[k][0]}: "
                          + ", ".join(f"{c} ({rank[k][c]:+.2f})" for c in top[k])
                          for k in top) + "."]
    elapsed = time.perf_counter() - t0
    n_runs = sum(len(d) for d in mc.values()) + len(gmap.frame) + sum(len(d) for d in oat.values())
    n_valve = 2 * len(valve)
    fs.numbers["runs"] = n_runs
    lines += ["", f"Controllers: {', '.join(v[0] for v in CONTROLLERS.values())} "
              "(`analysis/ensembles.py`, `CONTROLLERS`: one line adds one). "
              f"{n_runs} runs of {cfg['t_end']:g} s and {n_valve} full-open travels of "
              f"{VALVE_T_END:g} s on the local engine (`{wb.ensemble.LOCAL}`)."]
    fs.sections.append("\n".join(lines))       # the tables stay in the files (README.md)
    parts = ", ".join(f"{k} {v:.1f} s" for k, v in times.items())
    print(f"ensembles: {n_runs} runs in {elapsed:.1f} s ({parts})", file=sys.stderr)
