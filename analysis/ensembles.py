"""Ensembles: how the paper's controllers and the designed ones do across the spread of a real
rig, and where in the gain plane the nonlinear loop behaves (``workbench.ensemble``).

* **Monte-Carlo** over the rig's spread: the discharge coefficient C, the friction (Fsfmax, beta,
  and Fdf as a fraction of Fsfmax so that Fdf <= Fsfmax holds by construction), the moving mass
  and the supply pressure, uniform over :data:`RANGES`; the pulse (Section 5.1), 40 s. Every
  controller of :func:`controllers` runs the same draws (run i has the same parameters for
  every controller: the draws depend on the seed and the index only): the paper's two on
  :data:`N_DRAWS`, the designed four on the first :data:`N_DESIGN` of them (:func:`draws_for`).
  The controllers are the catalogue's ensembles study (``registry.study("ensembles")``),
  each its entry's preset for the pulse designed once on the nominal consistent preset
  (:class:`Nominal`): they do not know the drawn rig, which is the robustness question.
  Distributions of the IAE, of the worst edge's time to within 1 mm and of its time to stay
  within 0.05 mm, and the share of the draws that meet each design target of the design issue
  (:data:`TARGETS`, :func:`meets_targets`) with 95 % bootstrap intervals (:func:`bootstrap`)
  and the shares on each half of the draws (:func:`halves`), which say how stable the numbers
  are.
* **Gain map**: the pulse IAE of the incremental PID (Kd = 1e-4) on a Kp x Ki grid of the
  nonlinear model, with the linear loop's stability boundary (``workbench.linear``) over it.
* **Sensitivity**: one parameter at a time to the ends of its range (tornado), against the
  Spearman rank correlations of the Monte-Carlo.

The controllers compared are :func:`controllers`: a catalogue entry
(:func:`workbench.controllers.registry.register`) that names the study puts another controller
through every part of it. ``fs.quick`` (the build's ``--quick``) runs a few draws of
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
from workbench.controllers import registry
from workbench.plotting import PALETTE

from ._common import LOCATED_DIGITS, SIZES, plt, rounded

TITLE = ("Ensembles: the paper's and the designed controllers across the spread of a rig, and "
         "the PID's gain plane")

P0 = wb.ServoParams.consistent()


#: The paper's controllers (the rest are the designs).
PAPER = ("pid", "rbf")


@functools.lru_cache(maxsize=None)
def _prototype(item):
    """Catalogue entry `item`'s controller for the pulse on the nominal consistent preset
    (made once: the designs solve for rest voltages, observers and LQR gains)."""
    return item.factory(P0, "pulse")


class Nominal:
    """The factory of the study's controller `name`: the catalogue entry's preset for the
    pulse, designed on the nominal consistent preset (``entry.factory(P0, "pulse")``, made
    once and copied for every run: the designs do not know the drawn rig)."""

    def __init__(self, name: str):
        self.name = name

    def __call__(self):
        return copy.copy(_prototype(registry.entry(self.name)))

    def __reduce__(self):
        return Nominal, (self.name,)

    def __repr__(self):
        return f"Nominal({self.name!r})"


def controllers() -> dict:
    """The controllers of the study, from the catalogue (``registry.study("ensembles")``, its
    order): name -> a factory without arguments (:class:`Nominal`). One entry adds one."""
    return {e.name: Nominal(e.name) for e in registry.study("ensembles")}


def _label(key: str) -> str:
    return registry.entry(key).label_in("ensembles")


def _color(key: str):
    return registry.entry(key).color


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


def _range_text(name, lo, hi):
    """How the study states the range [lo, hi] of field `name` (from RANGES)."""
    if name == "Fdf":
        return (f"Fdf = {lo:.2f}-{hi:.2f} x Fsfmax (nominal {P0.Fdf / P0.Fsfmax:.3g})")
    if name == "mass":
        return f"mass {lo:g}-{hi:.1f} kg"
    if name == "Ps":
        return f"Ps {(lo - P0.Pe) / 1e6:g}-{(hi - P0.Pe) / 1e6:g} MPa gauge"
    nominal = getattr(P0, name)
    if not math.isclose(hi / nominal - 1, 1 - lo / nominal):
        raise ValueError(f"RANGES[{name!r}] is not symmetric about the nominal {nominal:g}")
    return f"{name} +/-{100 * (hi / nominal - 1):.0f} %"


RANGE_TEXT = {name: _range_text(name, *lims) for name, lims in RANGES.items()}
#: Design targets of the design issue (workbench.design.benchmark.TARGETS): within 0.05 mm of
#: each target from 1 s after each edge on (reached and kept), 10-90 % rise time <= 0.4 s,
#: overshoot <= 1 mm, no end-stop contact.
TARGETS = dict(band=DESIGN_TARGETS["fine_ideal"], within=DESIGN_TARGETS["within"],
               rise=DESIGN_TARGETS["rise"], overshoot=DESIGN_TARGETS["overshoot"])
#: The targets' names, in the order of :func:`meets_targets`.
TARGET_NAMES = (f"within {TARGETS['band'] * 1e3:g} mm from {TARGETS['within']:g} s",
                f"rise <= {TARGETS['rise']:g} s", f"overshoot <= {TARGETS['overshoot'] * 1e3:g} mm",
                "no end stop", "all targets")
#: The relative targets (issue 22 item 1, :data:`workbench.design.targets.RELATIVE_TARGETS`):
#: each draw is judged against its own rig's valve limit (:func:`workbench.design.valve_limit`).
REL = wb.design.RELATIVE_TARGETS
#: Their names, in the order of :func:`meets_relative` (overshoot and end stops are the same in
#: both sets).
REL_NAMES = (f"within {REL['band'] * 1e3:g} mm from max({REL['within']:g} s, valve arrival + "
             f"{REL['after_arrival']:g} s)", f"rise <= {REL['rise_factor']:g} x valve limit",
             "all relative targets")
#: Every target the study reports: the absolute set, then the relative one.
ALL_NAMES = TARGET_NAMES + REL_NAMES
#: per_edge: the relative targets are read edge by edge against each edge's valve limit.
#: The coarse band [m] of the time-to-band columns (t_band_1mm_*), and how the text names it.
COARSE = 1e-3
COARSE_TEXT = f"{COARSE * 1e3:g} mm"
T_COARSE = f"t_band_{band_label(COARSE)}_max_s"
OUTPUTS = Outputs(bands=(COARSE, TARGETS["band"]), per_edge=True)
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


def reference_edges(spec):
    """The edges of the specification's reference: a list of (y_from, y_to) [m], one per edge
    after the start (the order of the per-edge columns ``..._e1_...``)."""
    ref = spec.make_reference(spec.run(0))
    r = np.asarray(ref(np.arange(int(round(spec.t_end / spec.Ts)) + 1) * spec.Ts), dtype=float)
    return [(float(r[k - 1]), float(r[k])) for k in wb.metrics.find_edges(r)]


def rig_valve_limits(spec, edges=None):
    """Each draw's valve limit (:func:`workbench.design.valve_limit`: the fastest full-open
    travel from the most favourable admissible rest, a bound no controller beats) of every
    distinct edge of the reference: a frame with ``run`` and, per direction (``up``,
    ``down``), ``limit_rise_<dir>_s`` and ``limit_arrival_<dir>_s`` [s], and
    ``limit_rise_s``, the slower direction's rise."""
    import pandas as pd
    edges = reference_edges(spec) if edges is None else edges
    pairs = list(dict.fromkeys(edges))
    rows = []
    for run in spec.runs():
        p, model = spec.make_params(run), spec.make_model(run)
        row = dict(run=run.index)
        for a, b in pairs:
            lim = wb.design.valve_limit(p, model, a, b, Ts=spec.Ts)
            d = "up" if b > a else "down"
            row[f"limit_rise_{d}_s"], row[f"limit_arrival_{d}_s"] = lim.rise_time, \
                lim.arrival_time
        row["limit_rise_s"] = max(v for k, v in row.items() if k.startswith("limit_rise_"))
        rows.append(row)
    return pd.DataFrame(rows)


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


def relative_columns(df, limits, edges):
    """The relative targets (:data:`REL_NAMES`) of each run of an ensemble frame `df` (with
    the per-edge columns), against its draw's valve limits `limits`
    (:func:`rig_valve_limits`) for the reference's `edges` (:func:`reference_edges`): a frame
    with ``run``, ``rel_rise_ratio_max`` (worst rise over its edge's limit [-]),
    ``rel_within_max_s`` (the longest delay from which the band must hold [s]) and the flags
    ``rel_rise_ok``, ``rel_band_ok``, ``rel_ok`` (bool), which are
    :func:`workbench.design.relative_targets` of the run. Overshoot and end stops are the
    absolute set's (the same in both; the end stop over the whole run)."""
    import pandas as pd
    lab = band_label(REL["band"])
    lim = limits.set_index("run").reindex(df["run"].to_numpy())
    n = len(df)
    ratio_max, within_max = np.full(n, -math.inf), np.full(n, -math.inf)
    rise_ok, band_ok = np.ones(n, bool), np.ones(n, bool)
    for k, (a, b) in enumerate(edges, start=1):
        d = "up" if b > a else "down"
        lr = lim[f"limit_rise_{d}_s"].to_numpy(dtype=float)
        la = lim[f"limit_arrival_{d}_s"].to_numpy(dtype=float)
        ratio = np.where(np.isfinite(lr), df[f"rise_time_e{k}_s"].to_numpy(dtype=float) / lr,
                         math.nan)
        within = np.maximum(REL["within"], la + REL["after_arrival"])
        rise_ok &= ratio <= REL["rise_factor"]                      # NaN: not met
        band_ok &= df[f"settling_{lab}_e{k}_s"].to_numpy(dtype=float) <= within
        ratio_max = np.where(np.isnan(ratio), math.inf, np.maximum(ratio_max, ratio))
        within_max = np.maximum(within_max, within)
    ok = (df["status"] == "ok").to_numpy()
    over = (df["overshoot_max_m"] <= REL["overshoot"]).to_numpy()
    stop = (df["endstop_time_s"] == 0.0).to_numpy()
    return pd.DataFrame(dict(run=df["run"].to_numpy(), rel_rise_ratio_max=ratio_max,
                             rel_within_max_s=within_max, rel_rise_ok=rise_ok & ok,
                             rel_band_ok=band_ok & ok,
                             rel_ok=rise_ok & band_ok & over & stop & ok))


def meets_relative(rel):
    """Per run, one boolean Series per relative target of :data:`REL_NAMES` (from
    :func:`relative_columns`)."""
    return rel["rel_band_ok"], rel["rel_rise_ok"], rel["rel_ok"]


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
    for key, factory in controllers().items():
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
    t0 = time.perf_counter()
    spec = mc_spec(Nominal(PAPER[0]), cfg["n"], cfg["t_end"])
    edges = reference_edges(spec)
    limits = rig_valve_limits(spec, edges)
    rel = {k: relative_columns(df, limits, edges) for k, df in mc.items()}
    times["rig_valve_limits"] = time.perf_counter() - t0
    labels, cases = oat_cases()
    oat = {}
    t0 = time.perf_counter()
    for key, factory in controllers().items():
        oat[key] = wb.run_ensemble(Cases(factory, cases, labels=labels, t_end=cfg["t_end"],
                                         outputs=OUTPUTS)).frame
    times["oat"] = time.perf_counter() - t0
    return mc, gmap, oat, valve, limits, edges, rel, times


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


def _never_note(ax, mc, column, what, top=False):
    """Name, in the panel, the controllers whose curve is short of 1 or absent because some
    draws never get there (a controller with no curve is not missing data)."""
    notes = []
    for key, df in mc.items():
        never = float(np.mean(~np.isfinite(df[column].to_numpy(dtype=float))))
        if never > 0:
            notes.append(f"{_label(key)}: {100 * never:.1f} %"
                         + (" (no curve)" if never == 1 else ""))
    if notes:
        ax.text(0.98, 0.96 if top else 0.04, f"draws never {what}:\n" + "\n".join(notes),
                transform=ax.transAxes, ha="right", va="top" if top else "bottom",
                fontsize="small",
                bbox=dict(boxstyle="round", fc="white", ec="0.6"))


#: The groups of the targets panel: (target name, tick label), the absolute and the relative
#: version side by side.
_BAR_GROUPS = ((TARGET_NAMES[0], f"within {TARGETS['band'] * 1e3:g} mm\n"
                                  f"from {TARGETS['within']:g} s"),
               (REL_NAMES[0], f"within {REL['band'] * 1e3:g} mm from\n"
                              f"arrival + {REL['after_arrival']:g} s\n(relative)"),
               (TARGET_NAMES[1], f"rise\n<= {TARGETS['rise']:g} s"),
               (REL_NAMES[1], f"rise <= {REL['rise_factor']:g} x\nvalve limit\n(relative)"),
               (TARGET_NAMES[2], f"overshoot\n<= {TARGETS['overshoot'] * 1e3:g} mm\n(both)"),
               (TARGET_NAMES[3], "no end\nstop\n(both)"),
               (TARGET_NAMES[4], "all absolute\ntargets"),
               (REL_NAMES[2], "all relative\ntargets"))


def _fig_mc(fs, mc, stats, lstat, cfg):
    lab = band_label(TARGETS["band"])
    fig = plt.figure(figsize=SIZES["grid"])
    gs = fig.add_gridspec(2, 3)
    axs = [fig.add_subplot(gs[0, i]) for i in range(3)]
    for key, df in mc.items():
        label = f"{_label(key)} ({len(df)} draws)"
        _ecdf(axs[0], df["iae_m_s"] * 1e3, _color(key), label)
        _ecdf(axs[1], df[T_COARSE], _color(key), label)
        _ecdf(axs[2], df[f"settling_{lab}_max_s"], _color(key), label)
    axs[0].set(xscale="log", xlabel=f"IAE over the {cfg['t_end']:g} s pulse [mm s]",
               ylabel="share of draws [-]", title="IAE (log scale)", ylim=(0, 1.02))
    axs[1].set(xscale="log", xlabel=f"worst edge's time to within {COARSE_TEXT} [s]",
               ylabel="share of draws [-]", title=f"time to within {COARSE_TEXT} (log scale)",
               ylim=(0, 1.02))
    for ax in axs[:2]:
        ax.xaxis.set_major_locator(mticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(mticker.NullFormatter())
    _never_note(axs[1], mc, T_COARSE, f"within {COARSE_TEXT}", top=True)
    _never_note(axs[2], mc, f"settling_{lab}_max_s", f"staying within {TARGETS['band'] * 1e3:g} mm")
    axs[2].axvline(TARGETS["within"], color="k", lw=0.8, ls="--")
    axs[2].set(xlabel=f"worst edge's time to stay within {TARGETS['band'] * 1e3:g} mm [s]",
               ylabel="share of draws [-]",
               title=f"staying within {TARGETS['band'] * 1e3:g} mm (dashed: {TARGETS['within']:g} "
                     "s)", ylim=(0, 1.02))
    ax = fig.add_subplot(gs[1, :])
    x = np.arange(len(_BAR_GROUPS))
    w = 0.8 / max(1, len(mc))
    for j, key in enumerate(mc):
        st = stats[key]["targets"]
        val = np.array([100 * st[n]["share"] for n, _ in _BAR_GROUPS])
        err = np.array([[100 * (st[n]["share"] - st[n]["lo"]) for n, _ in _BAR_GROUPS],
                        [100 * (st[n]["hi"] - st[n]["share"]) for n, _ in _BAR_GROUPS]])
        xj = x + (j - (len(mc) - 1) / 2) * w
        ax.bar(xj, val, w, color=_color(key), yerr=err,
               error_kw=dict(lw=0.8, capsize=1.5, ecolor="k"))
        for xx, v in zip(xj, val):
            if v == 0.0:                  # a bar of height 0 is a result, not missing data
                ax.text(xx, 1.0, "0", color=_color(key), ha="center", va="bottom",
                        fontsize="x-small", fontweight="bold")
    j = [n for n, _ in _BAR_GROUPS].index(TARGET_NAMES[1])
    ax.hlines(100 * lstat["share"], j - 0.45, j + 0.45, color="k", lw=2,
              label=f"draws whose valve limit allows a {TARGETS['rise']:g} s rise at all")
    for b in (1.5, 3.5, 5.5):
        ax.axvline(b, color="0.6", lw=0.8)
    ax.legend(fontsize="small", loc="upper right")
    ax.set_xticks(x, [t for _, t in _BAR_GROUPS], fontsize="small")
    ax.set(ylabel="draws meeting it [%]", ylim=(0, 119), xlim=(-0.5, len(_BAR_GROUPS) - 0.5),
           title="design targets, absolute and relative to each draw's valve limit "
                 "(bars: 95 % bootstrap intervals; 0: no draw meets it)")
    plotting.legend_outside(fig, axs[0], ncol=3)
    fs.save(fig, "mc_distributions",
            f"Monte-Carlo over {', '.join(RANGE_TEXT.values())} (the same draws for each "
            f"controller: {_draws_text(cfg)}), {cfg['t_end']:g} s pulse: IAE, the worst "
            f"edge's time to within {COARSE_TEXT} and to stay within "
            f"{TARGETS['band'] * 1e3:g} mm, and the share of draws "
            "that meet each design target, absolute and relative to the draw's own valve "
            "limit, with the share whose valve limit allows the absolute rise time at all.")


def _bar_ticks(lo, hi):
    """Colour-bar ticks [mm s] of a log scale from lo to hi: the ends themselves and the
    1-2-5 values between that are not crowding them (the bar's ends are labelled)."""
    inner = [m * 10.0 ** d for d in range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
             for m in (1.0, 2.0, 5.0)]
    inner = [v for v in inner if lo * 1.25 < v < hi / 1.25]
    return [lo] + inner + [hi]


def _fig_map(fs, gmap, boundary, cfg):
    """The gain map: Ki > 0 on a log axis; Ki = 0 (no place on a log axis) in a strip of its
    own below, on the same colour scale."""
    kp, ki = cfg["map_kp"], cfg["map_ki"]
    ds = gmap.to_xarray()
    iae = ds["iae_m_s"].values * 1e3                 # (kp, ki) [mm s]
    ok = ds["status"].values == "ok"
    data = np.where(ok, iae, np.nan).T               # (ki, kp)
    pos, zero = ki > 0, ki == 0
    fin = data[np.isfinite(data)]
    norm = mcolors.LogNorm(vmin=float(fin.min()), vmax=float(fin.max()))
    fig = plt.figure(figsize=SIZES["single"])
    gs = fig.add_gridspec(2, 2, height_ratios=(9, 1), width_ratios=(30, 1), hspace=0.08,
                          wspace=0.05)
    ax, ax0, cax = fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[1, 0]), \
        fig.add_subplot(gs[:, 1])
    ax0.sharex(ax)
    mesh = ax.pcolormesh(kp, ki[pos], data[pos], shading="nearest", cmap="viridis", norm=norm)
    if zero.any():
        ax0.pcolormesh(kp, [0.0, 1.0], np.repeat(data[zero][:1], 2, axis=0), shading="nearest",
                       cmap="viridis", norm=norm)
    ax0.set_yticks([0.5], ["Ki = 0"])
    ax0.set_ylim(0.0, 1.0)
    bad = np.argwhere(~ok.T)
    for a, row in ((ax, pos), (ax0, zero)):
        b = bad[row[bad[:, 0]]] if bad.size else bad
        if b.size:
            yy = ki[b[:, 0]] if a is ax else np.full(len(b), 0.5)
            a.plot(kp[b[:, 1]], yy, "x", color=PALETTE[3], ms=7,
                   label="run failed (left the state space)" if a is ax else None)
    ticks = _bar_ticks(norm.vmin, norm.vmax)
    bar = fig.colorbar(mesh, cax=cax, label="IAE (log scale) [mm s]", ticks=ticks)
    bar.ax.yaxis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v:.0f}"))
    bar.ax.yaxis.set_minor_formatter(mticker.NullFormatter())
    ax.plot(boundary[pos, 1], ki[pos], "w--", lw=2.5,
            path_effects=[pe.Stroke(linewidth=4.5, foreground="k"), pe.Normal()],
            label="linear loop at mid-stroke: largest stable Kp (Ki > 0)")
    ax.plot([8.0], [1e-5], "*", color="white", ms=14, mec="k", label="Table 4")
    ax.set(xscale="log", yscale="log", ylabel="Ki [V/m per sample]",
           title=f"Incremental PID (Kd = {MAP_KD:g}), pulse IAE over {cfg['t_end']:g} s")
    ax.tick_params(labelbottom=False)
    ax0.set_xlabel("Kp [V/m]")
    plotting.legend_outside(fig, ax, ncol=2)
    fs.save(fig, "gain_map",
            "Kp x Ki map of the pulse IAE on the nonlinear model (incremental PID, Kd = 1e-4, "
            "consistent preset; Ki = 0 in the strip below the log axis), with the linear "
            "loop's stability boundary at mid-stroke (workbench.linear.stable_kp_range) and "
            "the runs that failed.")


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
        # side by side, opaque: overlapping translucent bars would mix a colour the legend
        # does not have
        ax.barh(y + 0.19, [r["low_pct"] for r in rows], height=0.38, color=PALETTE[5],
                label="parameter at the low end of its range")
        ax.barh(y - 0.19, [r["high_pct"] for r in rows], height=0.38, color=PALETTE[4],
                label="parameter at the high end")
        ax.set_yticks(y, [f"{r['param']} ({rank[key][r['param']]:+.2f})" for r in rows],
                      fontsize="small")
        ax.axvline(0, color="k", lw=0.8)
        ax.set(xlabel="IAE change from nominal [%]",
               title=f"{_label(key)}\n(nominal {tor[key][0]['nominal_iae_m_s'] * 1e3:.0f}"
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


def _stats(df, rel, limits):
    """The numbers of one controller's Monte-Carlo (the table's row): `rel` its relative
    targets (:func:`relative_columns`), `limits` the draws' valve limits
    (:func:`rig_valve_limits`)."""
    ok = df[df["status"] == "ok"]
    iae = ok["iae_m_s"].to_numpy()
    q = np.percentile(iae, [5, 50, 95]) if iae.size else [math.nan] * 3
    rng = np.random.default_rng(BOOT_SEED)
    med = np.median(iae[rng.integers(0, iae.size, size=(N_BOOT, iae.size))], axis=1) \
        if iae.size else np.array([math.nan])
    t1 = df[T_COARSE].fillna(math.inf).to_numpy()      # never: after every draw
    targets = {}
    flags_all = meets_targets(df) + meets_relative(rel)
    for name, flags in zip(ALL_NAMES, flags_all):
        share, lo, hi = bootstrap(np.asarray(flags))
        h1, h2 = halves(np.asarray(flags))
        targets[name] = dict(share=share, lo=lo, hi=hi, first_half=h1, second_half=h2)
    # the valve itself: draws on which no controller can rise within 0.4 s (the rig's valve
    # limit misses it), and the controller's rise share on the draws where it can
    allows = (limits.set_index("run")["limit_rise_s"].reindex(df["run"].to_numpy())
              <= TARGETS["rise"]).to_numpy()
    rise = np.asarray(flags_all[1])
    valve_stats = dict(
        share_valve_allows=float(allows.mean()) if allows.size else math.nan,
        rise_where_valve_allows=float(rise[allows].mean()) if allows.any() else math.nan,
        misses_valve_forces=float((~allows[~rise]).mean()) if (~rise).any() else math.nan)
    return dict(valve=valve_stats, draws=len(df), runs_ok=len(ok), iae_p5_m_s=float(q[0]),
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


def _min_ratio(df, limits, edges):
    """The least rise time over its draw's valve-limited rise, over the edges and draws [-]
    (below 1: a run that beat the bound)."""
    lim = limits.set_index("run").reindex(df["run"].to_numpy())
    out = math.inf
    for k, (a, b) in enumerate(edges, start=1):
        d = "up" if b > a else "down"
        r = df[f"rise_time_e{k}_s"].to_numpy(dtype=float) / lim[f"limit_rise_{d}_s"].to_numpy()
        if np.any(np.isfinite(r)):
            out = min(out, float(np.nanmin(r[np.isfinite(r)])))
    return out


def _summary_table(stats):
    """The first table: per controller the IAE, the times, and every target's share."""
    head = (["controller", "draws (ok)", "median IAE [mm s] (95 %)", "IAE 5-95 % [mm s]",
             f"worst edge to {COARSE_TEXT}, median [s]",
             f"an edge never within {COARSE_TEXT} [%]"]
            + [f"{n} [%]" for n in TARGET_NAMES[:-1]] + ["all targets [%] (95 %)"]
            + [f"{n} [%]" for n in REL_NAMES[:-1]] + ["all relative targets [%] (95 %)"])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, st in stats.items():
        tg = st["targets"]
        al, ar = tg[TARGET_NAMES[-1]], tg[REL_NAMES[-1]]
        lines.append(
            f"| {_label(key)} | {st['draws']} ({st['runs_ok']}) | "
            f"{st['iae_median_m_s'] * 1e3:.1f} ({st['iae_median_lo_m_s'] * 1e3:.1f}-"
            f"{st['iae_median_hi_m_s'] * 1e3:.1f}) | {st['iae_p5_m_s'] * 1e3:.1f}-"
            f"{st['iae_p95_m_s'] * 1e3:.1f} | {_secs(st['t_1mm_median_s'])} | "
            f"{_pct(st['never_1mm'])} | "
            + " | ".join(_pct(tg[n]["share"]) for n in TARGET_NAMES[:-1])
            + f" | {_pct(al['share'])} ({_pct(al['lo'])}-{_pct(al['hi'])}) | "
            + " | ".join(_pct(tg[n]["share"]) for n in REL_NAMES[:-1])
            + f" | {_pct(ar['share'])} ({_pct(ar['lo'])}-{_pct(ar['hi'])}) |")
    return lines


def _stability_table(stats):
    lines = ["How stable the shares are: each share with its 95 % bootstrap interval, and on "
             "each half of the draws (two independent samples of half the size; `targets.csv` "
             "has every target).", "",
             "| controller | target | share [%] | 95 % interval [%] | first half [%] | "
             "second half [%] |", "|---|---|---|---|---|---|"]
    for key, st in stats.items():
        for n in ALL_NAMES:
            v = st["targets"][n]
            if key in PAPER and n not in (TARGET_NAMES[-1], REL_NAMES[-1]):
                continue
            lines.append(f"| {_label(key)} | {n} | {_pct(v['share'])} | "
                         f"{_pct(v['lo'])}-{_pct(v['hi'])} | {_pct(v['first_half'])} | "
                         f"{_pct(v['second_half'])} |")
    return lines


def _valve_table(stats):
    """The valve's share and the controller's, apart."""
    rise = TARGET_NAMES[1]
    lines = ["The valve and the controller apart: on a draw whose own valve limit (the fastest "
             "full-open travel from an admissible rest, `wb.design.valve_limit`, a bound no "
             f"controller beats) is slower than {TARGETS['rise']:g} s, the absolute rise "
             "target is out of any controller's reach; the relative rise target asks for "
             f"{REL['rise_factor']:g} x that limit instead.", "",
             f"| controller | {rise} [%] | the valve allows a {TARGETS['rise']:g} s rise [%] "
             f"| {rise} where the valve allows it [%] | misses of {rise} the valve forces "
             f"[% of the misses] | {REL_NAMES[1]} [%] | {REL_NAMES[0]} [%] |",
             "|---|---|---|---|---|---|---|"]
    for key, st in stats.items():
        tg, v = st["targets"], st["valve"]
        lines.append(f"| {_label(key)} | {_pct(tg[rise]['share'])} | "
                     f"{_pct(v['share_valve_allows'])} | {_pct(v['rise_where_valve_allows'])} | "
                     f"{_pct(v['misses_valve_forces'])} | {_pct(tg[REL_NAMES[1]]['share'])} | "
                     f"{_pct(tg[REL_NAMES[0]]['share'])} |")
    return lines


def _key_numbers(st, rank_key):
    tg = st["targets"]
    al, ar = tg[TARGET_NAMES[-1]], tg[REL_NAMES[-1]]
    return dict(
        draws=st["draws"], runs_ok=st["runs_ok"], iae_median_m_s=st["iae_median_m_s"],
        iae_p5_m_s=st["iae_p5_m_s"], iae_p95_m_s=st["iae_p95_m_s"],
        share_all_targets=al["share"], share_all_targets_lo=al["lo"],
        share_all_targets_hi=al["hi"],
        share_band_50um_1s=tg[TARGET_NAMES[0]]["share"],
        share_rise_0p4s=tg[TARGET_NAMES[1]]["share"],
        share_overshoot_1mm=tg[TARGET_NAMES[2]]["share"],
        share_no_endstop=tg[TARGET_NAMES[3]]["share"],
        share_all_relative=ar["share"], share_all_relative_lo=ar["lo"],
        share_all_relative_hi=ar["hi"],
        share_rel_band=tg[REL_NAMES[0]]["share"], share_rel_rise=tg[REL_NAMES[1]]["share"],
        share_rise_0p4s_where_valve_allows=st["valve"]["rise_where_valve_allows"],
        top_sensitivity=max(rank_key, key=lambda c: abs(rank_key[c])))


def _headline(stats, vstat, lstat, ratio_min, lim_ratio_min, cfg):
    """The computed headline: the best design by each target set, and the valve's part."""
    designs = [k for k in stats if k not in PAPER]

    def best(name):
        return max(designs, key=lambda k: stats[k]["targets"][name]["share"])
    b_abs, b_rel = best(TARGET_NAMES[-1]), best(REL_NAMES[-1])
    bst = stats[b_abs]["targets"]
    worst = min(TARGET_NAMES[:-1], key=lambda n: bst[n]["share"])
    rst = stats[b_rel]["targets"]
    worst_rel = min(REL_NAMES[:-1] + TARGET_NAMES[2:4], key=lambda n: rst[n]["share"])
    rise = TARGET_NAMES[1]
    b_rise = best(rise)
    cond = {k: stats[k]["valve"]["rise_where_valve_allows"] for k in designs}
    forced = {k: stats[k]["valve"]["misses_valve_forces"] for k in designs}
    a, r = bst[TARGET_NAMES[-1]], rst[REL_NAMES[-1]]
    return [
        f"**By the absolute targets** the design that meets all of them most often is the "
        f"{_label(b_abs)} ({_pct(a['share'])} % of its draws, 95 % interval "
        f"{_pct(a['lo'])}-{_pct(a['hi'])} %); the target it misses most is \"{worst}\" "
        f"({_pct(bst[worst]['share'])} % meet it). **By the relative targets** (each draw "
        f"against its own valve limit) it is the {_label(b_rel)} ({_pct(r['share'])} "
        f"%, {_pct(r['lo'])}-{_pct(r['hi'])} %); its weakest relative target is \"{worst_rel}\""
        f" ({_pct(rst[worst_rel]['share'])} %).", "",
        ("**Most of the absolute rise target's misses are the valve's, not the controller's."
         "** " if min(forced.values()) > 0.5 else "**The valve's part in the absolute rise "
         "target's misses.** ")
        + f"The rig's "
        f"valve limit (`mc_valve_limit.csv`, `limit_rise_s`: the slower direction) allows a "
        f"{TARGETS['rise']:g} s rise on only {_pct(lstat['share'])} % of the "
        f"{_first(lstat['draws'], cfg)}draws (95 % interval {_pct(lstat['lo'])}-"
        f"{_pct(lstat['hi'])} %; median limit {lstat['median_s']:.3f} s); on the others no "
        f"controller can meet it. Of the designs' misses of \"{rise}\", "
        f"{_pct(min(forced.values()))}-{_pct(max(forced.values()))} % are on such draws; where "
        f"the valve allows it the designs meet it on {_pct(min(cond.values()))}-"
        f"{_pct(max(cond.values()))} % of the draws (the best, the {_label(b_rise)}, on "
        f"{_pct(stats[b_rise]['targets'][rise]['share'])} % of all its draws). Over the "
        f"designs' edges and draws the least rise over its draw's limit is "
        f"{lim_ratio_min:.3f} (below 1: a run beat the bound; `wb.design.valve_limit` states "
        f"where it can, by up to 0.8 % for the rise). The earlier estimate, the full-open travel "
        f"from the balanced rest (`valve_rise_s`), allows {TARGETS['rise']:g} s on "
        f"{_pct(vstat['share'])} % of the {_first(vstat['draws'], cfg)}draws (median "
        f"{_secs(vstat['median_s'])} s); the designs' edges are down to {ratio_min:.3f} times "
        "it" + (", since they start from other pressures than the balanced rest: it is no "
                "bound." if ratio_min < 1 else ".")]


def build(fs) -> None:
    t0 = time.perf_counter()
    cfg = dict(n=N_DRAWS, n_design=N_DESIGN, t_end=T_END, map_kp=MAP_KP, map_ki=MAP_KI)
    if fs.quick:
        cfg.update(QUICK)
    mc, gmap, oat, valve, limits, edges, rel, times = _run_all(cfg)
    boundary = stability_boundary(cfg["map_ki"])
    stats = {k: _stats(df, rel[k], limits) for k, df in mc.items()}
    tor, rank = _tornado_rows(oat), _rank(mc)
    lab = band_label(TARGETS["band"])
    keep = ["run", "C", "Fsfmax", "beta", "Fdf_per_Fsfmax", "Fdf", "mass", "Ps", "iae_m_s",
            T_COARSE, f"t_band_{lab}_max_s", f"settling_{lab}_max_s",
            "rise_time_max_s", "overshoot_max_m", "endstop_time_s", "u_tv_V", "status",
            "message"]
    for key, df in mc.items():
        out = df[keep].merge(rel[key].astype({c: float for c in ("rel_rise_ok", "rel_band_ok",
                                                                  "rel_ok")}), on="run")
        wb.ensemble.save(out, fs.dir / f"mc_{key}.csv")
    wb.ensemble.save(gmap.frame[["run", "kp", "ki", "iae_m_s", T_COARSE,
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
    vshare, vlo, vhi = bootstrap((valve["valve_rise_s"] <= TARGETS["rise"]).to_numpy())
    vstat = dict(share=vshare, lo=vlo, hi=vhi, median_s=float(np.median(valve["valve_rise_s"])),
                 draws=len(valve))
    lshare, llo, lhi = bootstrap((limits["limit_rise_s"] <= TARGETS["rise"]).to_numpy())
    lstat = dict(share=lshare, lo=llo, hi=lhi, median_s=float(np.median(limits["limit_rise_s"])),
                 draws=len(limits))
    wb.ensemble.save(limits.merge(valve, on="run", how="left"), fs.dir / "mc_valve_limit.csv")
    _fig_mc(fs, mc, stats, lstat, cfg)
    _fig_map(fs, gmap, boundary, cfg)
    _fig_tornado(fs, tor, rank)

    # ---- prose from the numbers
    lines = [f"Monte-Carlo: {', '.join(RANGE_TEXT.values())}, uniform, seed {SEED}; "
             f"{cfg['t_end']:g} s pulse. {_draws_text(cfg, long=True)}; the designs are the "
             "design study's presets, designed once on the nominal consistent preset. "
             "Absolute targets (the design issue's): "
             f"within {TARGETS['band'] * 1e3:g} mm of each target from {TARGETS['within']:g} s "
             f"after each edge on, 10-90 % rise time <= {TARGETS['rise']:g} s, overshoot <= "
             f"{TARGETS['overshoot'] * 1e3:g} mm, no end-stop contact. Relative targets "
             "(`wb.design.RELATIVE_TARGETS`, against each draw's own valve limit): rise <= "
             f"{REL['rise_factor']:g} x the valve-limited rise of the edge, within "
             f"{REL['band'] * 1e3:g} mm from max({REL['within']:g} s, the valve-limited 90 % "
             f"arrival + {REL['after_arrival']:g} s), the same overshoot and end stops. "
             f"Intervals: 95 % percentile bootstrap over the draws ({N_BOOT} resamples).", ""]
    lines += _summary_table(stats)
    lines += [""] + _stability_table(stats) + [""] + _valve_table(stats)
    order = [k for k in stats if k not in PAPER] + [k for k in stats if k in PAPER]
    fs.numbers["share_all_targets"] = {k: stats[k]["targets"][TARGET_NAMES[-1]]["share"]
                                       for k in order}
    fs.numbers["share_all_relative_targets"] = {
        k: stats[k]["targets"][REL_NAMES[-1]]["share"] for k in order}
    for key, st in stats.items():
        fs.numbers[key] = _key_numbers(st, rank[key])
    vr = valve.set_index("run")["valve_rise_s"]
    ratio_min = min(float(np.nanmin(df.set_index("run")["rise_time_max_s"].reindex(vr.index)
                                    / vr)) for k, df in mc.items() if k not in PAPER)
    lim_ratio_min = min(_min_ratio(df, limits, edges) for k, df in mc.items() if k not in PAPER)
    lines += [""] + _headline(stats, vstat, lstat, ratio_min, lim_ratio_min, cfg)
    fs.numbers["valve_limit"] = dict(share_rise_possible=lshare, share_lo=llo, share_hi=lhi,
                                     median_rise_s=lstat["median_s"], draws=lstat["draws"],
                                     closed_over_limit_rise_min=lim_ratio_min,
                                     balanced_rest_share_rise_possible=vshare,
                                     balanced_rest_median_rise_s=vstat["median_s"],
                                     closed_over_balanced_rest_rise_min=ratio_min)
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
              + "; ".join(f"{_label(k)}: "
                          + ", ".join(f"{c} ({rank[k][c]:+.2f})" for c in top[k])
                          for k in top) + "."]
    elapsed = time.perf_counter() - t0
    n_runs = sum(len(d) for d in mc.values()) + len(gmap.frame) + sum(len(d) for d in oat.values())
    n_valve = 2 * len(valve)
    fs.numbers["runs"] = n_runs
    lines += ["", f"Controllers: {', '.join(_label(k) for k in mc)} "
              "(the catalogue's, `workbench.controllers.registry.study(\"ensembles\")`: one "
              "entry adds one). "
              f"{n_runs} runs of {cfg['t_end']:g} s and {n_valve} full-open travels of "
              f"{VALVE_T_END:g} s on the local engine (`{wb.ensemble.LOCAL}`)."]
    fs.sections.append("\n".join(lines))       # the tables stay in the files (README.md)
    parts = ", ".join(f"{k} {v:.1f} s" for k, v in times.items())
    print(f"ensembles: {n_runs} runs in {elapsed:.1f} s ({parts})", file=sys.stderr)
