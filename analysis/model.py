"""Beyond the paper's model: what each model option changes (``python -m analysis model``).

Every extension of :class:`workbench.ModelOptions` alone, and all of them at once, against the
paper's model (the base), on the consistent preset:

(a) the 40 s pulse run under the Table 4 incremental PID and under the best designed
    controller (the tuned force cascade of :mod:`workbench.design.presets`, designed on the
    base model and run unchanged on each model): IAE and end errors, traces against the base;
(b) the plant linearized at mid-stroke (:func:`workbench.linear.linearize` with ``model=``):
    every mode named by :func:`workbench.linear.modes` (the spool pair at ``spool_wn``, the
    line pairs, the thermal poles, the LuGre bristle pair), the pole map and the Bode plot of
    the position response;
(c) the static friction curves of the friction laws, read from the generated models' own
    right-hand sides at constant speed (LuGre at its bristles' steady state), against the
    Table 1 fit;
(d) the continuous valve centre against the paper's: the wrong-way band and the small steps
    of ``figures/frequency/kink.png`` (:func:`workbench.linear.centre_comparison`);
(e) the paper's model-versus-rig metric (mean |y_sim - y_exp| over the stable part,
    :class:`workbench.identification.ReplaySpec`, as ``workbench calibrate`` scores) on the
    shipped synthetic record, replayed on each model.

Every number in the prose comes from this build.
"""
from __future__ import annotations

import math

import numpy as np

import workbench as wb
from workbench import linear, metrics
import workbench.identification as ident
from workbench.model import DEFAULT_NSUB, ENDSTOP, LAW_V_MAX, law_substeps, static_friction
from workbench.options import ModelOptions
from workbench.plotting import PALETTE

from ._common import (SIZES, end_errors, end_times, md_table as _md, plt, poles, require,
                      run_iae, thin)

TITLE = "Beyond the paper's model: each model option on the pulse runs, the linear plant, " \
    "friction, valve centre and the rig metric"

T_END = 40.0
#: The edge shown in the cascade's zoom [s].
ZOOM_EDGE = 22.0
#: The models compared, by key: the base, each extension alone, and all of them.
VARIANTS = {
    "base": ModelOptions(),
    "spool": ModelOptions(spool=True),
    "wall": ModelOptions(heat="wall"),
    "polytropic": ModelOptions(heat="polytropic"),
    "lines": ModelOptions(lines=True),
    "continuous": ModelOptions(centre="continuous"),
    "stribeck": ModelOptions(friction="stribeck"),
    "lugre": ModelOptions(friction="lugre"),
    "zeroband_stop": ModelOptions(friction="zeroband_stop"),
    "all": ModelOptions(spool=True, heat="wall", lines=True, centre="continuous",
                        friction="lugre"),
}
LABELS = {
    "base": "paper's model (base)",
    "spool": "spool dynamics",
    "wall": "wall heat exchange",
    "polytropic": "polytropic n",
    "lines": "connecting lines",
    "continuous": "continuous centre",
    "stribeck": "Stribeck friction",
    "lugre": "LuGre friction",
    "zeroband_stop": "zero band + F_stop",
    "all": "all on (LuGre)",
}
#: (colour, line style) per model: Okabe-Ito, grouped by what the option changes (valve blue,
#: chambers orange, lines purple, friction green/vermillion); the base grey (drawn wide,
#: underneath), all options at once black.
STYLES = {
    "base": ("#9A9A9A", "-"),
    "spool": (PALETTE[0], "-"),
    "continuous": (PALETTE[5], "-"),
    "wall": (PALETTE[1], "-"),
    "polytropic": (PALETTE[1], "--"),
    "lines": (PALETTE[4], "-"),
    "stribeck": (PALETTE[2], "-"),
    "zeroband_stop": (PALETTE[2], "--"),
    "lugre": (PALETTE[3], "-"),
    "all": ("#000000", "-"),
}
MARKERS = dict(base="o", spool="s", wall="^", polytropic="v", lines="D", continuous="P",
               stribeck="<", lugre="X", zeroband_stop=">", all="*")
EXTENSIONS = tuple(k for k in VARIANTS if k != "base")
BASE = STYLES["base"][0]
#: Speed up to which the LuGre bristles must stay stable in the cascade's runs [m/s] (its
#: full-valve edges reach about 0.5 m/s, beyond the 0.48 m/s of 3 substeps).
LUGRE_V_MAX = LAW_V_MAX


def _edge_sample(res, t_edge: float) -> int:
    """The sample of the reference's edge at `t_edge` [s] (of :func:`metrics.find_edges`)."""
    edges = metrics.find_edges(res.r)
    k = int(edges[np.argmin(np.abs(res.t[edges] - t_edge))])
    if abs(res.t[k] - t_edge) > 0.5 * res.Ts:
        raise ValueError(f"the run's reference has no edge at {t_edge:g} s")
    return k


def _or(items) -> str:
    """'1, 2, 4 or 6'."""
    items = [str(i) for i in items]
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " or " + items[-1]


def _pct(v, base):
    return 100.0 * (v / base - 1.0)


# ----------------------------------------------------------------------------- helpers
def _modes_json(modes) -> list:
    """The modes of one model as written: poles and natural frequencies to 1e-9 of the
    model's largest pole magnitude (the poles kind of analysis._common), zeta from those."""
    scale = float(max(np.abs(m.poles).max() for m in modes))
    out = []
    for m in modes:
        z = poles(m.poles, scale)
        wn = float(poles([m.omega_n], scale)[0].real)
        zeta = float(-z[0].real / abs(z[0])) if abs(z[0]) else m.zeta      # nan at 0
        out.append(dict(kind=m.kind, omega_n=wn, zeta=zeta,
                        poles=[[p.real, p.imag] for p in z]))
    return out


def bode(lin, omega) -> tuple:
    """Magnitude [m/V] and phase [deg] of the linear plant u -> y at `omega` [rad/s]
    (:func:`workbench.linear.frequency_response`); the phase unwrapped."""
    H = linear.frequency_response(lin, omega)
    return np.abs(H), np.degrees(np.unwrap(np.angle(H)))


# ----------------------------------------------------------------------------- runs
def _runs(p):
    cascade = wb.ForceCascade.tuned(params=p)
    out = {}
    for key, opt in VARIANTS.items():
        plant = wb.Plant(p, model=opt)
        pid = wb.simulate(plant, wb.IncrementalPID.table4(), wb.reference.pulse(), T_END)
        cas = wb.simulate(plant, cascade, wb.reference.pulse(), T_END,
                          nsub=law_substeps(p, opt, LUGRE_V_MAX))
        out[key] = dict(pid=pid, cascade=cas)
    return out


def _run_rows(runs):
    rows = {}
    for key, r in runs.items():
        pid, cas = r["pid"], r["cascade"]
        em = metrics.edge_metrics(cas, bands=(1e-3, 5e-5))
        rows[key] = dict(
            pid_iae=run_iae(pid),
            pid_end=end_errors(pid),
            cas_iae=run_iae(cas),
            cas_worst=max(e["max_abs_error_after"] for e in em),
            cas_stays=all(e["stays_0.05mm"] for e in em),
            cas_end=end_errors(cas),
            cas_rise=max(e["rise_time"] for e in em),
            cas_stop=bool(np.any(cas.mode == ENDSTOP)))
    return rows


def _runs_table(rows, ends):
    b = rows["base"]
    out = []
    for key, r in rows.items():
        out.append([LABELS[key], f"{r['pid_iae'] * 1e3:.1f}",
                    "" if key == "base" else f"{_pct(r['pid_iae'], b['pid_iae']):+.2f}",
                    "/".join(f"{e * 1e3:+.2f}" for e in r["pid_end"]),
                    f"{r['cas_iae'] * 1e3:.2f}",
                    "" if key == "base" else f"{_pct(r['cas_iae'], b['cas_iae']):+.2f}",
                    f"{r['cas_worst'] * 1e3:.4f}", "yes" if r["cas_stays"] else "NO",
                    "/".join(f"{e * 1e3:+.4f}" for e in r["cas_end"]),
                    f"{r['cas_rise']:.3f}"])
    head = ["model", "PID: IAE [mm s]", "PID: IAE change [%]",
            f"PID: e at {ends} s [mm]", "cascade: IAE [mm s]", "cascade: IAE change [%]",
            "cascade: worst abs(e) from 1 s [mm]", "cascade: stays within 0.05 mm?",
            f"cascade: e at {ends} s [mm]", "cascade: rise 10-90 %, worst [s]"]
    return _md(head, out)


def _fig_pid(fs, runs, rows):
    fig, axs = plt.subplots(3, 3, sharex=True, sharey=True, figsize=SIZES["grid"])
    base = runs["base"]["pid"]
    for ax, key in zip(axs.flat, EXTENSIONS):
        res = runs[key]["pid"]
        col, ls = STYLES[key]
        ax.semilogy(thin(base.t), np.maximum(thin(np.abs(base.e)), 1e-4) * 1e3, color=BASE, lw=2.6,
                    label="base")
        ax.semilogy(thin(res.t), np.maximum(thin(np.abs(res.e)), 1e-4) * 1e3, color=col, ls=ls,
                    lw=1.1, label=LABELS[key])
        ax.set_title(f"{LABELS[key]}: end e {rows[key]['pid_end'][-1] * 1e3:+.1f} mm "
                     f"(base {rows['base']['pid_end'][-1] * 1e3:+.1f})", fontsize="medium")
        ax.set_ylim(5, 300)
        ax.legend(loc="lower left", fontsize="small")
    for ax in axs[:, 0]:
        ax.set_ylabel("|e| = |r - y| [mm]")
    for ax in axs[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"Table 4 PID, {T_END:g} s pulse, consistent preset: each extension (colour) "
                 "against "
                 "the paper's model (grey)")
    fs.save(fig, "pid_traces", "Table 4 PID pulse run: the error of each extended model "
            "against the base model's")


def _fig_cascade(fs, runs, rows):
    fig, axs = plt.subplots(3, 3, sharex=True, sharey=True, figsize=SIZES["grid"])
    base = runs["base"]["cascade"]
    k_edge = _edge_sample(base, ZOOM_EDGE)
    k0 = k_edge - int(round(0.2 / base.Ts))
    k1 = k_edge + int(round(3.0 / base.Ts))
    tb = base.t[k0:k1] - ZOOM_EDGE
    for ax, key in zip(axs.flat, EXTENSIONS):
        res = runs[key]["cascade"]
        col, ls = STYLES[key]
        ax.semilogy(tb, np.maximum(np.abs(base.e[k0:k1]), 1e-6) * 1e3, color=BASE, lw=2.6,
                    label="base")
        ax.semilogy(res.t[k0:k1] - ZOOM_EDGE, np.maximum(np.abs(res.e[k0:k1]), 1e-6) * 1e3,
                    color=col, ls=ls, lw=1.1, label=LABELS[key])
        ax.axhline(0.05, color="k", lw=0.7, ls=":")
        ax.axvline(1.0, color="k", lw=0.6)
        ax.set_title(f"{LABELS[key]}: worst {rows[key]['cas_worst'] * 1e3:.3f} mm "
                     f"(base {rows['base']['cas_worst'] * 1e3:.3f})", fontsize="medium")
        ax.set_ylim(1e-3, 300)
        ax.legend(loc="upper right", fontsize="small")
    for ax in axs[:, 0]:
        ax.set_ylabel("|e| [mm]")
    for ax in axs[-1]:
        ax.set_xlabel(f"time after the {ZOOM_EDGE:g} s edge [s]")
    fig.suptitle(f"Force cascade (tuned on the base model), the {ZOOM_EDGE:g} s edge: each "
                 "extension "
                 "(colour) against the base (grey);\nworst |e| from 1 s after any edge; "
                 "dotted: the 0.05 mm target band")
    fs.save(fig, "cascade_traces", f"Force cascade pulse run, the {ZOOM_EDGE:g} s edge: the "
            "error of each "
            "extended model against the base model's")


# ----------------------------------------------------------------------------- linear
def _linear(p):
    out = {}
    for key, opt in VARIANTS.items():
        lin = linear.linearize(p, 0.0, model=opt)
        out[key] = dict(lin=lin, modes=linear.modes(lin))
    return out


def _modes_table(lins):
    rows = []
    for key, d in lins.items():
        cells = []
        for m in d["modes"]:
            if m.kind == "integrator":
                continue
            z = "" if not m.is_pair else f", zeta {m.zeta:.3f}"
            cells.append(f"{m.kind} {m.omega_n:.4g} rad/s ({m.omega_n / (2 * math.pi):.4g} Hz"
                         f"{z})")
        rows.append([LABELS[key], "; ".join(cells)])
    return _md(["model", "modes at mid-stroke besides the integrator (abs(pole), damping)"],
               rows)


def _pole_marker(key):
    """Scatter keywords of a model's poles: open markers, the base large and grey underneath,
    "all on" a small filled black star on top (it shares its poles with spool, lines and
    LuGre: the star sits inside their open markers instead of covering them)."""
    col, _ = STYLES[key]
    if key == "all":
        return dict(marker="*", s=45, color=col, linewidths=0, zorder=5)
    return dict(marker=MARKERS[key], s=150 if key == "base" else 75, facecolors="none",
                edgecolors=col, linewidths=1.4, zorder=3 if key == "base" else 4)


def _fig_poles(fs, lins, p):
    fig, axs = plt.subplots(1, 3, figsize=SIZES["wide"], width_ratios=(4, 3, 3))
    keys = list(lins)
    for i, key in enumerate(keys):
        modes = lins[key]["modes"]
        # upper half plane: the pairs other than the pneumatic one (that one is drawn per
        # model in the middle panel: nine models put it within 1 rad/s of each other)
        pairs = np.array([z for m in modes if m.is_pair and m.kind != "pneumatic"
                          for z in m.poles if z.imag > 0])
        if pairs.size:
            axs[0].scatter(pairs.real, pairs.imag, label=LABELS[key], **_pole_marker(key))
        else:
            axs[0].scatter([], [], label=LABELS[key], **_pole_marker(key))
        pn = [m for m in modes if m.kind == "pneumatic"]
        if pn:
            axs[1].scatter([pn[0].omega_n], [i], **_pole_marker(key))
        else:
            axs[1].text(0.5, i, "none (slider on the bristles)", ha="center", va="center",
                        fontsize="small", transform=axs[1].get_yaxis_transform())
        real = np.array([m.omega_n for m in modes if not m.is_pair and m.kind != "integrator"])
        axs[2].scatter(real, np.full(real.size, i), **_pole_marker(key))
    ax = axs[0]
    ax.set_xlim(-520, 60)
    ax.set_ylim(300, 900)
    ax.set_xlabel("real part [rad/s]")
    ax.set_ylabel("imaginary part [rad/s]")
    ax.set_title("upper half plane: the fast pairs", fontsize="medium")

    def first(key, kind):
        return next(m for m in lins[key]["modes"] if m.kind == kind)
    spool, line, bristle = first("spool", "spool"), first("lines", "line"), \
        first("lugre", "bristle")
    notes = {f"spool pair, |s| = spool_wn = {spool.omega_n:.0f} rad/s "
             f"({spool.omega_n / (2 * math.pi):.0f} Hz)": (spool, 12, -18),
             f"line pairs ({line.omega_n:.0f} rad/s)": (line, -150, -22),
             f"LuGre bristle pair\n({bristle.omega_n:.0f} rad/s)": (bristle, 12, -4)}
    for text, (m, dx, dy) in notes.items():
        ax.annotate(text, (m.poles[0].real, m.poles[0].imag), xytext=(dx, dy),
                    textcoords="offset points", fontsize="small", ha="left")
    ax.text(-500, 320, "the pneumatic pairs: middle; the integrator at 0\nand the slow real "
            "poles: right", fontsize="small")
    pn = [m.omega_n for d in lins.values() for m in d["modes"] if m.kind == "pneumatic"]
    ax = axs[1]
    ax.set_xlim(math.floor(min(pn) / 5) * 5 - 2, math.ceil(max(pn) / 5) * 5 + 2)
    ax.set_xlabel("|s| of the pneumatic pair [rad/s]")
    ax.set_title(f"pneumatic pair, each model\n({min(pn):.0f}-{max(pn):.0f} rad/s)",
                 fontsize="medium")
    ax = axs[2]
    ax.set_xscale("log")
    ax.set_xlim(0.01, 2.0)
    ax.set_xlabel("|real pole| [1/s]")
    ax.set_title("real poles (integrator left out):\nmean pressure < 0.05 1/s\n"
                 "(LuGre: Pa - Pb), thermal > 0.5 1/s", fontsize="medium")
    for ax in axs[1:]:
        ax.set_ylim(len(keys) - 0.5, -0.5)
        ax.set_yticks(range(len(keys)), [LABELS[k] for k in keys] if ax is axs[1] else [])
    handles, labels = axs[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=5)
    fig.suptitle("Poles of the plant u -> y linearized at mid-stroke, consistent preset, "
                 "each model (open markers; base large; all on: small black star)")
    fs.save(fig, "poles", "Pole map of the plant linearized at mid-stroke, every model: the "
            "spool pair at 100 Hz, the line pairs, the bristle pair, the thermal poles")


def _fig_bode(fs, lins):
    omega = np.logspace(-2, 4, 600)
    fig, axs = plt.subplots(2, 1, sharex=True, figsize=SIZES["tall"])
    for key, d in lins.items():
        col, ls = STYLES[key]
        mag, ph = bode(d["lin"], omega)
        lw = 3.0 if key == "base" else 1.2
        axs[0].loglog(omega, mag * 1e3, color=col, ls=ls, lw=lw, label=LABELS[key],
                      zorder=1 if key == "base" else 2)
        axs[1].semilogx(omega, ph, color=col, ls=ls, lw=lw, zorder=1 if key == "base" else 2)
    axs[0].set_ylabel("|Y/U| [mm/V]")
    axs[1].set_ylabel("phase [deg]")
    axs[1].set_xlabel("angular frequency [rad/s]")
    axs[0].set_ylim(1e-5, 1e4)
    axs[0].legend(loc="lower left", ncol=2, fontsize="small")
    axs[0].set_title("Bode plot of the position response u -> y at mid-stroke, every model\n"
                     "(LuGre: the slider rests on its bristle spring, y follows the force, "
                     "not its integral)")
    fs.save(fig, "bode", "Bode plot of the linear position response at mid-stroke, every model")
    return omega


# ----------------------------------------------------------------------------- friction
FRICTION_LAWS = ("base", "zeroband_stop", "stribeck", "lugre")
#: How friction_curves.png draws each law: a colour of its own (the laws lie on each other:
#: F_stop on the base above the band, LuGre's steady state on Stribeck, Stribeck on the fit),
#: the ones underneath wide, the ones on top dashed and thin, so that both show.
FRICTION_STYLES = {
    "base": dict(color="#9A9A9A", ls="-", lw=4.0, zorder=1),
    "zeroband_stop": dict(color=PALETTE[0], ls=(0, (4, 2)), lw=1.6, zorder=3),
    "stribeck": dict(color=PALETTE[2], ls="-", lw=4.0, alpha=0.7, zorder=2),
    "lugre": dict(color=PALETTE[3], ls=(0, (3, 2)), lw=1.6, zorder=4),
}


def _fig_friction(fs, p):
    v = np.concatenate([np.linspace(1e-4, 0.2, 400), np.linspace(0.2, 0.7, 101)[1:]])
    curves = {k: static_friction(v, p, VARIANTS[k]) for k in FRICTION_LAWS}
    fit = ident.table1_fit()
    f1 = ident.TABLE1_AREA * ident.TABLE1_PRESSURE
    fig, axs = plt.subplots(1, 2, figsize=SIZES["wide"])
    names = dict(base="zero band, Eq. 22 (base)",
                 zeroband_stop="zero band + F_stop (above Dv: on the base)",
                 stribeck="Stribeck (above Dv: on the Table 1 fit)",
                 lugre="LuGre, steady state (dz/dt = 0; on Stribeck)")
    for ax, vmax in zip(axs, (0.7, 0.2)):
        for k in FRICTION_LAWS:
            ax.plot(v, curves[k], label=names[k], **FRICTION_STYLES[k])
        ax.plot(v, fit.predict(v), color="k", lw=1, ls="-.", zorder=3,
                label=f"Table 1 fit {fit.Fdf:.2f} N + {fit.beta:.2f} N s/m v")
        ax.plot(ident.TABLE1_SPEED, f1, "ko", ms=5, label="Table 1 (A x pressure)")
        ax.axvline(p.Dv, color="k", lw=0.6, ls=":")
        ax.set_xlim(0, vmax)
        ax.set_xlabel("sliding speed v [m/s]")
        ax.set_ylabel("friction force [N]")
    axs[0].set_ylim(0, 55)
    axs[1].set_ylim(15, 40)
    axs[0].set_title("the whole Table 1 range (dotted: the zero band Dv)", fontsize="medium")
    axs[1].set_title("inside and just above the zero band", fontsize="medium")
    handles, labels = axs[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3)
    fig.suptitle("Static friction curves of the friction laws, read from each generated model "
                 "at constant speed, against Table 1")
    fs.save(fig, "friction_curves", "Static friction curves: zero band, zero band + F_stop, "
            "Stribeck and LuGre's steady state, against the Table 1 fit")
    dev = {k: float(np.max(np.abs(curves[k] - fit.predict(v))[v >= ident.TABLE1_SPEED[0]]))
           for k in FRICTION_LAWS}
    return dict(v=v, curves=curves, dev_from_fit=dev,
                lugre_vs_stribeck=float(np.max(np.abs(curves["lugre"] - curves["stribeck"]))))


# ----------------------------------------------------------------------------- centre
def _fig_centre(fs, p):
    cmp = linear.centre_comparison(p)
    fig, axes = plt.subplots(3, 1, figsize=SIZES["tall"])
    linear.plot_centre_comparison(cmp, axes=axes)
    fin = cmp.final_positions()
    end = fin["paper"][-0.005][0]
    axes[1].set_title(axes[1].get_title() + f"\nthe paper centre's -5 mm step ends at "
                      f"{end * 1e3:+.2f} mm: the wrong way", fontsize=9)
    fig.suptitle(f"Paper's valve centre (wrong-way band {cmp.band_width('paper') * 1e3:.1f} mV) "
                 "against the continuous centre (none):\nTable 4 PID, viscous friction only, "
                 "steps from the forward rest point at mid-stroke")
    fs.save(fig, "centre", "Continuous against paper's valve centre: the rate of Pa - Pb around "
            "5 V and the small steps of kink.png")
    return cmp, fin


# ----------------------------------------------------------------------------- replay
def _replays(p):
    data = ident.load_example()
    truth = p.replace(**ident.EXAMPLE_TRUTH)
    out = {}
    for key, opt in VARIANTS.items():
        row = {}
        for which, params in (("preset", p), ("truth", truth)):
            spec = ident.ReplaySpec(params=params, model=opt)
            sim = spec.run(data)
            met = spec.score(data, sim)
            row[which] = dict(mean_abs=met.stable.mean_abs, pct=met.stable.pct,
                              rms=met.stable.rms, lead=met.lead)
        out[key] = row
    return out


def _replay_table(rep):
    b = rep["base"]
    rows = []
    for key, r in rep.items():
        cells = [LABELS[key]]
        for which in ("preset", "truth"):
            m = r[which]
            d = m["mean_abs"] - b[which]["mean_abs"]
            cells += [f"{m['mean_abs'] * 1e3:.4f}", f"{m['pct']:.4f}",
                      "" if key == "base" else f"{d * 1e3:+.4f}"]
            if which == "preset":
                cells.append("" if key == "base" else
                             f"{_pct(m['mean_abs'], b[which]['mean_abs']):+.1f}")
        rows.append(cells)
    head = ["model"]
    for which in ("consistent preset", "hidden truth"):
        head += [f"{which}: mean abs(e) [mm]", f"{which}: % of stroke",
                 f"{which}: change [mm]"] + ([f"{which}: change [%]"] if which[0] == "c" else [])
    return _md(head, rows)


# ----------------------------------------------------------------------------- build
def _require(cond, text):
    require("model study", cond, text)


def _named_modes(p, lins, fric, fin):
    """The modes the prose names (the spool pair, the line pairs, the thermal poles, the
    bristle pair and each model's pneumatic pair); checked with the friction curves and the
    valve centre's steps."""
    spool = next(m for m in lins["spool"]["modes"] if m.kind == "spool")
    lines_ = [m for m in lins["lines"]["modes"] if m.kind == "line"]
    thermal = [m for m in lins["wall"]["modes"] if m.kind == "thermal"]
    bristle = next(m for m in lins["lugre"]["modes"] if m.kind == "bristle")
    pneu = {k: next((m for m in d["modes"] if m.kind == "pneumatic"), None)
            for k, d in lins.items()}
    _require(abs(spool.omega_n / p.spool_wn - 1) < 1e-6, "the spool pair sits at spool_wn")
    _require(len(lines_) == 2 and len(thermal) == 2, "two line pairs and two thermal poles")
    _require(fric["lugre_vs_stribeck"] < 1e-6, "LuGre's steady state is the Stribeck curve")
    _require(fin["paper"][-0.005][0] > 0 > fin["continuous"][-0.005][0],
             "the -5 mm step runs the wrong way on the paper's centre only")
    return spool, lines_, thermal, bristle, pneu


def _moves(rows, rep):
    """What the extensions move against the base: the cascade's worst and the models it stays
    on, the PID's IAE and the rig metric (with the preset and with the truth), each with the
    extension that moves it most."""
    b = rows["base"]
    worst = max(EXTENSIONS, key=lambda k: rows[k]["cas_worst"])
    stays = [k for k in EXTENSIONS if rows[k]["cas_stays"]]
    pid_moves = {k: _pct(rows[k]["pid_iae"], b["pid_iae"]) for k in EXTENSIONS}
    biggest_pid = max(pid_moves, key=lambda k: abs(pid_moves[k]))
    rb = rep["base"]
    rep_moves = {k: rep[k]["preset"]["mean_abs"] - rb["preset"]["mean_abs"] for k in EXTENSIONS}
    tr_moves = {k: rep[k]["truth"]["mean_abs"] - rb["truth"]["mean_abs"] for k in EXTENSIONS}
    biggest_rep = max(rep_moves, key=lambda k: abs(rep_moves[k]))
    biggest_tr = max(tr_moves, key=lambda k: abs(tr_moves[k]))
    return dict(worst=worst, stays=stays, pid_moves=pid_moves, biggest_pid=biggest_pid,
                rep_moves=rep_moves, tr_moves=tr_moves, biggest_rep=biggest_rep,
                biggest_tr=biggest_tr)


def _findings(p, rows, rep, fric, cmp, fin, modes, mv):
    """The findings section: every claim with its number from this build."""
    spool, lines_, thermal, bristle, pneu = modes
    worst, stays, pid_moves, biggest_pid = (mv["worst"], mv["stays"], mv["pid_moves"],
                                            mv["biggest_pid"])
    rep_moves, tr_moves, biggest_rep, biggest_tr = (mv["rep_moves"], mv["tr_moves"],
                                                    mv["biggest_rep"], mv["biggest_tr"])
    b = rows["base"]
    rb = rep["base"]
    return f"""## Findings (numbers from this build)

* **The Table 4 PID barely notices the extensions.** Its {T_END:g} s pulse run creeps on every model
  (it ends {-b['pid_end'][-1] * 1e3:.1f} mm short on the base model); the IAE moves by at most
  {abs(pid_moves[biggest_pid]):.1f} % ({LABELS[biggest_pid]}). The end errors move most with
  the continuous centre ({rows['continuous']['pid_end'][-1] * 1e3:+.1f} mm at {T_END:g} s against
  {b['pid_end'][-1] * 1e3:+.1f} mm) and with all options on
  ({rows['all']['pid_end'][-1] * 1e3:+.1f} mm); why the continuous centre creeps faster is not
  analysed here.
* **The force cascade, tuned on the base model, is what the extensions test.** It stays within
  {b['cas_worst'] * 1e3:.4f} mm of every target from 1 s after each edge on the base model;
  the models on which it still stays within 0.05 mm: {', '.join(LABELS[k] for k in stays) or
  'none'}. The worst is {LABELS[worst]} ({rows[worst]['cas_worst'] * 1e3:.3f} mm). The
  friction laws hurt it most ({', '.join(f"{LABELS[k]} {rows[k]['cas_worst'] * 1e3:.3f} mm"
  for k in ('stribeck', 'zeroband_stop', 'lugre'))}): its friction feed-forward is Eq. 22's,
  and where the sliding force in the band is lower than Fsfmax the slider hunts around the
  target instead of settling (`cascade_traces.png`). The rise time stays at the valve's
  limit on every model (worst {max(r['cas_rise'] for r in rows.values()):.3f} s).
* **Linear plant at mid-stroke.** The spool adds its pair at exactly spool_wn =
  {spool.omega_n:.1f} rad/s ({spool.omega_n / (2 * math.pi):.0f} Hz, zeta {spool.zeta:.2f});
  the lines add two lightly damped pairs at {lines_[0].omega_n:.1f} and
  {lines_[1].omega_n:.1f} rad/s (zeta {lines_[0].zeta:.4f}, {lines_[1].zeta:.4f}) and lower
  the pneumatic pair to {pneu['lines'].omega_n:.1f} rad/s (base {pneu['base'].omega_n:.1f});
  the wall exchange adds the thermal poles {-thermal[0].poles[0].real:.3f} and
  {-thermal[1].poles[0].real:.3f} 1/s; polytropic n = {p.n_poly:g} lowers the pneumatic pair to
  {pneu['polytropic'].omega_n:.1f} rad/s; the continuous centre moves it to
  {pneu['continuous'].omega_n:.1f} rad/s. Stribeck and the F_stop variant linearize to the base
  model (their viscous parts). LuGre holds the slider on its bristles at rest: the slider's
  pair is the bristle mode at {bristle.omega_n:.1f} rad/s (zeta {bristle.zeta:.3f}), and u -> y
  has a finite gain at low frequency (the slider's velocity has a zero at s = 0 that cancels
  the integrator; the Bode plot's phase goes to 0 deg) instead of the base model's integrator.
* **Friction curves.** LuGre's steady state is the Stribeck curve (largest difference
  {fric['lugre_vs_stribeck']:.1e} N), within {fric['dev_from_fit']['stribeck']:.3f} N of the
  Table 1 fit from Table 1's first speed on. Eq. 22 above the band runs parallel to the fit
  (beta = {p.beta:g} N s/m is its slope) but {fric['dev_from_fit']['base']:.2f} N above it: the
  consistent preset's Fdf = {p.Fdf:g} N is Table 1's first point, not the fit's intercept
  (`table2_from_table1`). Inside the band Eq. 22 slides at Fsfmax = {p.Fsfmax:g} N, the
  F_stop variant at {p.F_stop:g} N, Stribeck and LuGre on the curve down from Fs.
* **Valve centre.** The paper's centre has a wrong-way band of
  {cmp.band_width('paper') * 1e3:.1f} mV; under Table 4 with viscous friction the -5 mm step
  ends at {fin['paper'][-0.005][0] * 1e3:+.2f} mm on it and at
  {fin['continuous'][-0.005][0] * 1e3:+.2f} mm on the continuous centre (linear model
  {fin['continuous'][-0.005][1] * 1e3:+.2f} mm).
* **The rig metric.** On the shipped synthetic record (made by the base model with hidden
  parameters), replayed with the consistent preset as `workbench calibrate` starts, the mean
  |y_sim - y_exp| over the stable part is {rb['preset']['mean_abs'] * 1e3:.3f} mm on the base
  model; the extension that moves it most is {LABELS[biggest_rep]}
  ({rep_moves[biggest_rep] * 1e3:+.3f} mm). With the hidden true parameters the base model
  reproduces its own record to {rb['truth']['mean_abs'] * 1e3:.4f} mm (the sensor noise), and
  every extension's difference is its structural error on that record (largest:
  {LABELS[biggest_tr]}, {tr_moves[biggest_tr] * 1e3:+.3f} mm): a calibration on a real rig
  record would have to tell these apart.
"""


def _tables(fs, p, runs, rows, lins, rep):
    """The sections of the pulse runs (with the substeps checked), the modes and the rig
    metric."""
    base_pid = runs["base"]["pid"]
    pid_nsub = sorted({int(r["pid"].meta["nsub"]) for r in runs.values()})
    cas_nsub = {k: int(r["cascade"].meta["nsub"]) for k, r in runs.items()}
    _require(cas_nsub["lugre"] == law_substeps(p, VARIANTS["lugre"], LUGRE_V_MAX)
             and all(n == DEFAULT_NSUB for k, n in cas_nsub.items()
                     if not VARIANTS[k].law.stiff), "the cascade's substeps as stated")
    fs.sections.append(f"## The pulse runs (consistent preset, {T_END:g} s, Ts = "
                       f"{base_pid.Ts * 1e3:g} ms)\n\n"
                       "The Table 4 PID and the tuned force cascade (`ForceCascade.tuned`, "
                       "designed on the base model, run unchanged); e = r - y. The LuGre runs of "
                       f"the cascade use {cas_nsub['lugre']} substeps (`law_substeps`: "
                       f"`lugre_nsub` up to {LUGRE_V_MAX:g} m/s), the other cascade runs the "
                       f"fixed default {DEFAULT_NSUB}; the PID runs take theirs from the "
                       f"accuracy budget ({_or(pid_nsub)} substeps by model)."
                       "\n\n" + _runs_table(rows, end_times(base_pid)))
    fs.sections.append("## Modes of the linear plant at mid-stroke\n\n"
                       "`workbench.linear.modes` names each pole by its participation "
                       "factors.\n\n" + _modes_table(lins))
    fs.sections.append(
        "## The model-versus-rig metric on the shipped synthetic record\n\n"
        "`workbench/data/synthetic_rig.csv` (`workbench.identification.load_example`), "
        "closed-loop replay under the Table 4 PID (`ReplaySpec(params=..., model=...)`), the "
        "paper's metric: mean |y_sim - y_exp| over the stable part (from the first reference "
        "edge), in mm and in % of the 200 mm stroke; change against the base model. "
        "'consistent preset': the parameters a calibration starts from; 'hidden truth': "
        "`EXAMPLE_TRUTH` applied to it (the record's own parameters).\n\n"
        + _replay_table(rep))


def _files_and_numbers(fs, rows, lins, omega, fric, rep, cmp, fin, modes, mv):
    """The runs, modes and replay JSON, the Bode magnitude and friction CSVs, and the set's
    numbers."""
    spool, lines_, thermal, _, pneu = modes
    fs.json("runs", {k: dict(pid_iae_m_s=r["pid_iae"], pid_end_error_m=r["pid_end"],
                             cascade_iae_m_s=r["cas_iae"], cascade_worst_after_1s_m=r["cas_worst"],
                             cascade_stays_005mm=r["cas_stays"], cascade_end_error_m=r["cas_end"],
                             cascade_rise_s=r["cas_rise"], cascade_touches_stop=r["cas_stop"],
                             model=VARIANTS[k].as_dict()) for k, r in rows.items()})
    fs.json("modes", {k: _modes_json(d["modes"]) for k, d in lins.items()})
    fs.json("replay_metric", rep)
    mags = {k: bode(d["lin"], omega[::20])[0] for k, d in lins.items()}
    fs.csv("bode_magnitude", {"omega_rad_s": omega[::20],
                              **{f"{k}_m_per_V": mags[k] for k in lins}},
           header="|Y/U| of the plant linearized at mid-stroke, consistent preset, per model")
    fs.csv("friction_curves", {"v_m_s": fric["v"][::5],
                               **{f"{k}_N": fric["curves"][k][::5] for k in FRICTION_LAWS}},
           header="static friction at constant speed from each model's right-hand side")
    fs.numbers = dict(
        rig_metric_mm={k: r["preset"]["mean_abs"] * 1e3 for k, r in rep.items()},
        rig_metric_change_mm={k: v * 1e3 for k, v in mv["rep_moves"].items()},
        rig_metric_truth_mm={k: r["truth"]["mean_abs"] * 1e3 for k, r in rep.items()},
        pid_iae_change_pct=mv["pid_moves"],
        cascade_worst_after_1s_mm={k: r["cas_worst"] * 1e3 for k, r in rows.items()},
        spool_pair_hz=spool.omega_n / (2 * math.pi),
        line_pairs_rad_s=[m.omega_n for m in lines_],
        thermal_poles_1_s=[-m.poles[0].real for m in thermal],
        pneumatic_rad_s={k: m.omega_n for k, m in pneu.items() if m is not None},
        wrong_way_band_mV=cmp.band_width("paper") * 1e3,
        minus5mm_step_end_mm={k: v[-0.005][0] * 1e3 for k, v in fin.items()})


def build(fs) -> None:
    p = wb.ServoParams.consistent()
    runs = _runs(p)
    rows = _run_rows(runs)
    _fig_pid(fs, runs, rows)
    _fig_cascade(fs, runs, rows)
    lins = _linear(p)
    _fig_poles(fs, lins, p)
    omega = _fig_bode(fs, lins)
    fric = _fig_friction(fs, p)
    cmp, fin = _fig_centre(fs, p)
    rep = _replays(p)

    modes = _named_modes(p, lins, fric, fin)
    mv = _moves(rows, rep)
    fs.sections.append(_findings(p, rows, rep, fric, cmp, fin, modes, mv))
    _tables(fs, p, runs, rows, lins, rep)
    _files_and_numbers(fs, rows, lins, omega, fric, rep, cmp, fin, modes, mv)


if __name__ == "__main__":  # pragma: no cover
    from ._common import FigureSet
    fs = FigureSet("model", TITLE)
    build(fs)
    fs.finish()
