"""The figures of the robust study (``analysis/robust.py``): share-meeting bars with their
intervals, the worst draws' traces, the limit cycles on the velocity-weakening friction laws,
and a map of the robustness targets per design."""
from __future__ import annotations

import math
import textwrap

import matplotlib.colors as mcolors
import numpy as np

import workbench as wb
from workbench import plotting
from workbench.controllers import registry
from workbench.design import robust
from workbench.plotting import PALETTE

from ._common import SIZES, plt, thin

__all__ = ["shares", "worst_cases", "limit_cycles", "goal_map", "rerun", "LIMIT_OPTIONS",
           "LIMIT_WINDOW"]

#: The options whose limit cycles are zoomed, and the window [s] (the end of the run's last
#: half period).
LIMIT_OPTIONS = ("stribeck", "zeroband_stop")
LIMIT_WINDOW = 1.0


def _bars():
    """The share bars: the flag of robust.judge's (a) and how the legend says it."""
    from workbench.design.benchmark import TARGETS
    from .robust import GOALS, WITHIN, mm
    return (("absolute", f"absolute targets ({mm(TARGETS['fine_ideal'])} from "
                         f"{TARGETS['within']:g} s, rise {TARGETS['rise']:g} s, ...)"),
            ("relative", "relative targets (against each draw's valve limit)"),
            ("fine", f"within {mm(GOALS['fine_band'])} from {WITHIN} after each edge"),
            ("end", f"every half period ends within {mm(GOALS['end_error'])}"))


def _dashed(name):
    return registry.entry(name).style.get("ls", "-")


def shares(fs, judged, cfg, label, color):
    """Bars: the share of the draws of (a) meeting each target set, with 95 % intervals."""
    names = list(judged)
    fig, ax = plt.subplots(figsize=(SIZES["single"][0] + 2.0, 1.0 + 0.75 * len(names)))
    y = np.arange(len(names))[::-1]
    bars = _bars()
    h = 0.8 / len(bars)
    for k, (key, text) in enumerate(bars):
        v = np.array([judged[n]["a"][key]["share"] for n in names]) * 100
        lo = np.array([judged[n]["a"][key]["lo"] for n in names]) * 100
        hi = np.array([judged[n]["a"][key]["hi"] for n in names]) * 100
        ax.barh(y + (1.5 - k) * h, v, h, color=PALETTE[[7, 0, 2, 1][k]], label=text,
                xerr=np.array([v - lo, hi - v]), error_kw=dict(lw=0.8, capsize=1.5,
                                                               ecolor="k"))
        for yy, vv in zip(y + (1.5 - k) * h, v):     # a zero bar is a measured 0, not a gap
            if vv == 0.0:
                ax.text(0.6, yy, "0 %", va="center", fontsize="xx-small")
    from .robust import GOALS, WITHIN, mm, spread_text
    goals = (100 * GOALS["rel_share"], 100 * GOALS["fine_share"])
    for goal, ls in zip(goals, ("--", ":")):
        ax.axvline(goal, color="k", lw=0.8, ls=ls)
    ax.set_yticks(y, [label(n) for n in names])
    ax.set(xlim=(0, 100.5), xlabel="draws meeting the target [%]",
           title=f"Share of the {cfg['n']} draws meeting each target set ({cfg['t_end']:g} s "
                 f"pulse)\nwhiskers: 95 % bootstrap intervals; the {goals[0]:g} % and "
                 f"{goals[1]:g} % goals dashed and dotted")
    plotting.legend_outside(fig, ax, ncol=2)
    fs.save(fig, "shares", f"The spread ({cfg['n']} draws: {spread_text()}): the share of the "
            "draws each design takes through the absolute targets, the relative ones, "
            f"{mm(GOALS['fine_band'])} from {WITHIN} after each edge and half periods ending "
            f"within {mm(GOALS['end_error'])}, with 95 % bootstrap intervals.")


def rerun(spec, i: int, controller=None):
    """Run `i` of an ensemble specification as one :func:`workbench.simulate` (its rig, model,
    substeps, reference and rest state at ``spec.y0``): the run the ensemble's row reduces."""
    run = spec.run(i)
    params, model = spec.make_params(run), spec.make_model(run)
    plant = wb.Plant(params, model)
    op = wb.operating_point(params, spec.y0, model=plant.options)
    nsub = spec.make_nsub(run)
    return wb.simulate(plant, spec.make_controller(run) if controller is None else controller,
                       spec.make_reference(run), spec.t_end, x0=op.x, u0=op.u, Ts=spec.Ts,
                       nsub=nsub, sensors=spec.make_sensors(run),
                       accuracy=spec.accuracy if nsub is None else None)


def _worst_index(df):
    v = df["rel_max_abs_error_after_m"].to_numpy(dtype=float)
    v = np.where((df["status"] != "ok").to_numpy() | np.isnan(v), math.inf, v)
    return int(np.argmax(v))


def worst_cases(fs, runs, head, cfg, label, color, spread_spec, n_worst):
    """The worst draw of (a) (the largest |e| from each edge's relative band delay on) of the
    best-ranked designs, re-simulated: error (log) and command."""
    names = head["ranked"][:n_worst]
    fig, axs = plt.subplots(2, 1, sharex=True, figsize=SIZES["tall"])
    for n in names:
        df = runs[n]["spread"]
        i = _worst_index(df)
        res = rerun(spread_spec(n, cfg["n"], cfg["t_end"]), i)
        r = df.iloc[i]
        text = (f"{label(n)}: draw {i} (friction {r['Fsfmax'] / robust._P0.Fsfmax:.2f} x, "
                f"mass {r['mass']:.2f} kg, Ps {(r['Ps'] - robust._P0.Pe) / 1e6:.3f} MPa gauge)")
        axs[0].semilogy(thin(res.t), np.maximum(thin(np.abs(res.e)), 1e-7) * 1e3, color=color(n),
                        ls=_dashed(n), lw=1, label=text)
        axs[1].plot(thin(res.t), thin(res.u), color=color(n), ls=_dashed(n), lw=0.7)
    for b in robust.OUTPUT_BANDS:
        axs[0].axhline(b * 1e3, color="k", lw=0.6, ls="--")
    axs[0].set(ylabel="|e| = |r - y| [mm]", ylim=(1e-4, 300),
               title="The worst draw of the spread of the best-ranked designs\n(the largest "
                     "abs(e) after each edge's band delay; bands "
                     + ", ".join(f"{b * 1e3:g}" for b in robust.OUTPUT_BANDS) + " mm dashed)")
    axs[1].set(ylabel="valve command u [V]", xlabel="time [s]")
    plotting.legend_outside(fig, axs[0], ncol=1)
    fs.save(fig, "worst_cases", "The worst draw of the spread for each of the "
            f"{len(names)} best-ranked designs, re-simulated: error (log) and valve command.")


def _limit_runs(judged, cfg):
    out = {}
    for opt in LIMIT_OPTIONS:
        if opt not in cfg["options"]:
            continue
        for n in judged:
            spec = robust.option_cases(registry.factory(n), labels=[opt], include_base=False,
                                       t_end=cfg["t_end"])
            out[(opt, n)] = rerun(spec, 0)
    return out


def _window(res):
    """The limit-cycle window [s]: the last LIMIT_WINDOW s of the run, from 1.5 s after its
    last edge at the earliest."""
    edges = wb.metrics.find_edges(res.r)
    last = float(res.t[edges[-1]]) if edges.size else 0.0
    return max(float(res.t[-1]) - LIMIT_WINDOW, last + 1.5), float(res.t[-1])


def limit_cycles(fs, judged, cfg, label, color):
    """The end of the pulse on the Stribeck and F_stop friction laws, one panel per design and
    law (small multiples: no design's hunting hides another's): the hunting, or its absence."""
    opts = [o for o in LIMIT_OPTIONS if o in cfg["options"]]
    if not opts:
        return
    runs = _limit_runs(judged, cfg)
    names = list(judged)
    fig, axs = plt.subplots(len(names), len(opts), sharex=True, squeeze=False,
                            figsize=(SIZES["wide"][0], 0.5 + 1.05 * len(names)))
    for j, opt in enumerate(opts):
        for i, n in enumerate(names):
            ax = axs[i, j]
            res = runs[(opt, n)]
            t0, t1 = _window(res)
            sel = res.t >= t0
            e = res.e[sel] * 1e3
            ax.axhspan(-5e-2, 5e-2, color=PALETTE[2], alpha=0.25, lw=0,
                       label="+/-0.05 mm band")
            ax.plot(res.t[sel] - t1, e, color=color(n), ls=_dashed(n), lw=0.9)
            peak = float(np.max(np.abs(e))) if e.size else math.nan
            lim = max(0.1, 1.15 * peak) if math.isfinite(peak) else 1.0
            ax.set_ylim(-lim, lim)
            ax.text(0.01, 0.95, f"{label(n)}: max abs(e) {peak:.3g} mm", transform=ax.transAxes,
                    ha="left", va="top", fontsize="x-small",
                    bbox=dict(fc="w", ec="none", alpha=0.8, pad=1))
            ax.tick_params(labelsize="x-small")
            ax.set_ylabel("e [mm]", fontsize="x-small")
            if i == 0:
                ax.set_title(f"{opt} friction, nominal rig", fontsize="medium")
        axs[-1, j].set_xlabel("time before the end of the pulse [s]")
    fig.suptitle(f"Hunting at the end of the pulse: the last {LIMIT_WINDOW:g} s, every design "
                 "on each velocity-weakening law\n(e = r - y; each panel its own scale)",
                 fontsize="medium")
    plotting.legend_outside(fig, axs[-1, 0], ncol=1)
    fs.save(fig, "limit_cycle", "Limit cycles on the velocity-weakening friction laws "
            f"({', '.join(opts)}): the error over the last {LIMIT_WINDOW:g} s of the pulse, "
            "one panel per design (each with its own scale and its largest error).")


def goal_map(fs, judged, label):
    """Designs x the robustness targets: met, missed, or not applicable, with what was measured."""
    names = list(judged)
    goals = list(next(iter(judged.values()))["goals"])
    val = np.array([[np.nan if judged[n]["goals"][g] is None else float(judged[n]["goals"][g])
                     for g in goals] for n in names])
    fig, ax = plt.subplots(figsize=(SIZES["wide"][0] + 3.0, 1.6 + 0.62 * len(names)))
    cmap = mcolors.ListedColormap([PALETTE[3], PALETTE[2]])
    ax.imshow(np.ma.masked_invalid(val), cmap=cmap, vmin=0, vmax=1, aspect="auto")
    ax.grid(False)
    for i, n in enumerate(names):
        for j, g in enumerate(goals):
            v = val[i, j]
            text = judged[n]["measured"][g].replace(" (", "\n(")
            ax.text(j, i, text, ha="center", va="center", fontsize="x-small",
                    color="k" if np.isnan(v) else "w")
    ax.set_xticks(range(len(goals)), [textwrap.fill(g, 18) for g in goals], fontsize="x-small")
    ax.xaxis.tick_top()
    ax.set_yticks(range(len(names)), [label(n) for n in names], fontsize="small")
    ax.set_title("The robustness targets per design: green met, vermillion missed, white no linear "
                 "analysis; in each cell what was measured", fontsize="medium")
    fs.save(fig, "targets_map", "Which of the robustness targets each design meets, and what was "
            "measured: (a) the spread, (b) the model options, (c) small steps and the sine, "
            "(d) the rig's sensors, and the linear margins.")
