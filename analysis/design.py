"""Designing controllers that position the servo to a twentieth of a millimetre: the benchmark.

Every controller, the paper's (Table 4's incremental PID, the RBF-tuned PID of Tables 5/6) and
the designed ones with their presets (:mod:`workbench.design.presets`: the tuned positional PID
and force cascade; the LQR state feedback; the sliding mode), runs the paper's pulse and the
Table 6 sine, 40 s, on both presets, with ideal sensors and with the default noisy position
sensor (``Sensors.noisy(0)``), through :func:`workbench.design.benchmark.benchmark`. Gains are
the same on both presets; compensators and observers are designed on the preset they run on.
The tables, the targets table and the frozen-gain margins are computed here, and every number
in the prose comes from these runs; a finding that stops holding raises instead of being
printed. Tuning is not part of the build (the presets carry the tuned values).

The controllers, their labels and colours are the catalogue's (:func:`controllers`:
``workbench.controllers.registry.study("design")``): one entry there adds one here.
"""
from __future__ import annotations

import math

import numpy as np
from matplotlib.lines import Line2D

import workbench as wb
from workbench import metrics, plotting
from workbench.controllers import registry
from workbench.design import loop_analysis
from workbench.design.loop import GM_MIN_DB, PM_MIN_DEG, Y0_DEFAULT
from workbench.design.benchmark import (BANDS, NOISY_BAND, SINE_WINDOW, TARGETS, benchmark,
                                        relative_targets_rows, targets)
from workbench.linear.loop import gm_cell
from workbench.model.valve import U_MAX

from ._common import SIZES, md_table as _md, plt, require, thin

TITLE = "Designed controllers against the paper's: pulse and sine, both presets, ideal and noisy"

PRESETS = ("consistent", "paper")
T_END = 40.0
SEED = 0
#: The edge shown in the zooms [s].
ZOOM_EDGE = 22.0


#: The paper's controllers of the catalogue (the others of the study are the designs).
PAPER = ("pid", "rbf")
#: The designs the issue's targets are about (the research's best two).
BEST = ("cascade", "sliding")


def controllers() -> dict:
    """The study's controllers, from the catalogue (``registry.study("design")``, its order):
    name -> ``factory(params, reference)``."""
    return {e.name: e.factory for e in registry.study("design")}


def designed() -> tuple:
    """The designs among the study's controllers (all but the paper's), in catalogue order."""
    return tuple(n for n in controllers() if n not in PAPER)


def _label(name: str) -> str:
    return registry.entry(name).label_in("design")


def _color(name: str):
    return registry.entry(name).color


# ----------------------------------------------------------------------------- formatting
def _f(v, scale=1.0, nd=3):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a" if v is None or math.isnan(v) else "inf"
    return f"{v * scale:.{nd}f}"


def _per_edge(bench, name, preset, sensor, key, scale=1.0, nd=3):
    return "/".join(_f(r[key], scale, nd)
                    for r in bench.edges(controller=name, preset=preset, reference="pulse",
                                         sensor=sensor))


def _stays(bench, name, preset, sensor, band):
    lab = metrics.band_label(band)
    rows = bench.edges(controller=name, preset=preset, reference="pulse", sensor=sensor)
    within = bench.settings["within"]

    def cell(r):
        t = r[f"t_{lab}"]
        if math.isnan(t):
            return "never"
        note = "" if r[f"stays_{lab}"] else (" (late)" if t > within else " (left)")
        return f"{_f(t)}{note}"
    return "/".join(cell(r) for r in rows)


def _pulse_table(bench, preset, sensor):
    band = BANDS[-1] if sensor == "ideal" else NOISY_BAND
    lab = metrics.band_label(band)
    shown = (1e-3, BANDS[-1]) + ((NOISY_BAND,) if sensor == "noisy" else ())
    rows = []
    for n in controllers():
        r = bench.row(n, preset, "pulse", sensor)
        rows.append([_label(n), _f(r["iae"], 1e3, 1),
                     _per_edge(bench, n, preset, sensor, "rise_time")]
                    + [_stays(bench, n, preset, sensor, b) for b in shown]
                    + ["yes" if r[f"stays_{lab}"] else "NO",
                       _f(r["max_abs_error_after"], 1e3, 4), _f(r["ss_error"], 1e3, 4),
                       _f(r["overshoot"], 1e3, 3), _f(r["endstop_time"], 1, 3),
                       "yes" if r["touches_stop"] else "no", f"{r['tv']:.0f}"])
    head = (["controller", "IAE [mm s]", "rise 10-90 % per edge [s]"]
            + [f"to {b * 1e3:g} mm per edge [s]" for b in shown]
            + [f"stays within {band * 1e3:g} mm from {TARGETS['within']:g} s?",
               f"worst abs(e) from {TARGETS['within']:g} s [mm]",
               "ss error, worst [mm]", "overshoot, worst [mm]", "end-stop contact [s]",
               "touches a stop?", "valve TV [V]"])
    return _md(head, rows)


def _sine_table(bench, preset, sensor):
    rows = []
    for n in controllers():
        r = bench.row(n, preset, "sine", sensor)
        rows.append([_label(n), _f(r["iae"], 1e3, 1), _f(r["max_abs_error_p2"], 1e3, 3),
                     _f(r["rms_p2"], 1e3, 3), _f(r["endstop_time"], 1, 3),
                     "yes" if r["touches_stop"] else "no", f"{r['tv']:.0f}"])
    head = ["controller", "IAE [mm s]", "max abs(e), 2nd period [mm]", "RMS, 2nd period [mm]",
            "end-stop contact [s]", "touches a stop?", "valve TV [V]"]
    return _md(head, rows)


_UNIT = dict(fine_ideal=(1e3, 4, "mm"), fine_noisy=(1e3, 4, "mm"), rise=(1.0, 3, "s"),
             overshoot=(1e3, 3, "mm"), endstop=(1e3, 3, "mm"), sine=(1e3, 3, "mm"),
             iae_ratio=(1.0, 1, "x"), rel_rise=(1.0, 3, "x"), rel_fine_ideal=(1e3, 4, "mm"),
             rel_fine_noisy=(1e3, 4, "mm"))
#: The targets both sets share (workbench.design.targets.RELATIVE_TARGETS: overshoot, end
#: stops and the sine are stated the same way).
SHARED = ("overshoot", "endstop", "sine")
#: Which set each row of the targets table belongs to, in the table's order (an absolute
#: target and its relative version side by side).
ORDER = (("fine_ideal", "absolute"), ("rel_fine_ideal", "relative"), ("fine_noisy", "absolute"),
         ("rel_fine_noisy", "relative"), ("rise", "absolute"), ("rel_rise", "relative"),
         ("overshoot", "both"), ("endstop", "both"), ("sine", "both"), ("iae_ratio", "absolute"))


def verdicts(tg, rel):
    """(absolute, relative): per controller, whether it meets every target of the absolute
    set (:func:`workbench.design.benchmark.targets`, the rows `tg`) and of the relative set
    (the rows `rel` of :func:`workbench.design.benchmark.relative_targets_rows` and the
    shared rows of `tg`). A row whose verdict is None (not checked for that controller) is
    left out."""
    def ok(rows, n):
        return all(r[n][1] for r in rows if r[n][1] is not None)
    shared = [r for r in tg if r["key"] in SHARED]
    names = [k for k in tg[0] if k not in ("key", "target")]
    return {n: ok(tg, n) for n in names}, {n: ok(rel + shared, n) for n in names}


def _targets_table(rows, rel):
    names = list(controllers())
    by_key = {r["key"]: r for r in rows + rel}
    out = []
    for key, which in ORDER:
        if key not in by_key:
            continue
        row = by_key[key]
        scale, nd, unit = _UNIT[key]
        cells = []
        for n in names:
            v, met = row[n]
            txt = f"{_f(v, scale, nd)} {unit}"
            cells.append(txt if met is None else f"{'met' if met else 'NOT met'} ({txt})")
        out.append([f"[{which}] {row['target']}"] + cells)
    va, vr = verdicts(rows, rel)
    out.append(["**every absolute target**"] + ["**yes**" if va[n] else "no" for n in names])
    out.append(["**every relative target** (against the rig's own valve limit)"]
               + ["**yes**" if vr[n] else "no" for n in names])
    return _md(["target"] + [_label(n) for n in names], out)


def _margin_rows(preset):
    p = wb.ServoParams.preset(preset)
    out = {}
    make = controllers()
    for n in designed():
        c = make[n](p, "pulse")
        if hasattr(c, "linear_part"):         # a design without a linear part has no row
            out[n] = loop_analysis(c, p)
    return out


def _margins_table(ms):
    rows = []
    for n, la in ms.items():
        rows.append([_label(n), "/".join(gm_cell(g) for g in la.gm_db),
                     "/".join(_f(p, 1, 1) for p in la.pm),
                     "/".join(_f(w, 1, 0) for w in la.w_gc),
                     _f(max(la.max_pole), 1, 8), "yes" if la.meets() else "NO"])
    table = _md(["controller", f"GM at {_y0s('/')} mm [dB]", "PM [deg]", "crossover [rad/s]",
                 "largest closed-loop pole [-]",
                 f"GM >= {GM_MIN_DB:g} dB, PM >= {PM_MIN_DEG:g} deg?"], rows)
    if any(g < 0 for la in ms.values() for g in la.gm_db):
        table += ("\n\n(lower): a lower gain margin, the gain *decrease* the loop tolerates "
                  f"(the loop is conditionally stable there: |GM| >= {GM_MIN_DB:g} dB is the "
                  "criterion "
                  "both ways).")
    return table


# ----------------------------------------------------------------------------- analyses
def _valve_limit(params):
    """10-90 % rise time [s] of a full-valve travel from rest at -90 mm towards +90 mm (the
    fastest an edge can be), and the peak speed [m/s]."""
    op = wb.operating_point(params, -0.09)
    res = wb.simulate(wb.Plant(params), wb.OpenLoop(U_MAX), 0.09, 1.0, x0=op.x)
    y = np.minimum(res.y, 0.09)
    return metrics.rise_time(res.t, y, 0.09, -0.09), float(np.max(res.v)), res


def _friction_sensitivity():
    """Worst |e| from 1 s after each edge [m] with the plant's static friction 20 % above the
    controllers' (which keep the nominal consistent preset)."""
    nominal = wb.ServoParams.consistent()
    plant = wb.Plant(nominal.replace(Fsfmax=1.2 * nominal.Fsfmax))
    out = {}
    make = controllers()
    for n in ("positional", "cascade", "sliding"):
        res = wb.simulate(plant, make[n](nominal, "pulse"), wb.reference.pulse(), T_END)
        out[n] = max(r["max_abs_error_after"] for r in metrics.edge_metrics(res))
    return out


# ----------------------------------------------------------------------------- figures
#: Size of the small-multiples figures [in]: one row per controller.
MULTIPLES_SIZE = (13.0, 12.0)


def _multiples(names, columns, size=MULTIPLES_SIZE):
    """A figure of small multiples: one row per controller of `names` (its name over the row),
    one column per entry of `columns` (y labels), x shared by all, y by each column. One
    controller's limit cycle or chatter then hides no other's."""
    fig, axs = plt.subplots(len(names), len(columns), sharex=True, sharey="col", figsize=size,
                            squeeze=False)
    for i, n in enumerate(names):
        axs[i, 0].set_title(_label(n), loc="left", fontsize="medium", color=_color(n),
                            fontweight="bold")
        for j, lab in enumerate(columns):
            axs[i, j].set_ylabel(lab)
    return fig, axs


#: The bands of the edge figure [m]: the coarse one, the noisy sensor's and the fine one.
EDGE_BANDS = (BANDS[0], NOISY_BAND, TARGETS["fine_ideal"])


def _y0s(sep):
    """The linearization positions of the margins [mm] as text ("-90/0/+90")."""
    return sep.join(f"{y * 1e3:+.0f}" if y else "0" for y in Y0_DEFAULT)


def _bands(ax, bands):
    """The bands [m] as dashed lines, each labelled inside the axes at its right end [mm]
    (the smallest under its line, the others over theirs)."""
    for b in bands:
        ax.axhline(b * 1e3, color="k", lw=0.6, ls="--")
        low = b == min(bands) and len(bands) > 1
        ax.text(0.995, b * 1e3, f"{b * 1e3:g} mm", transform=ax.get_yaxis_transform(),
                ha="right", va="top" if low else "bottom", fontsize="x-small",
                bbox=dict(boxstyle="square,pad=0.1", fc="white", ec="none", alpha=0.8))


def _error_floor(traces, lo=1e-6):
    """The lower limit [mm] of a log |e| axis: the decade below the 1st percentile of the
    nonzero |e| samples of every trace [mm] (so that no trace sits on the axis), at least
    `lo`."""
    q = [np.percentile(a[a > 0], 1) for a in traces if np.any(a > 0)]
    return max(lo, 10.0 ** math.floor(math.log10(min(q)))) if q else lo


def _fig_pulse(fs, bench, preset):
    names = list(controllers())
    fig, axs = _multiples(names, ["y [mm]", "|e| [mm]", "u [V]", "Pa, Pb [MPa abs]"])
    errs = []
    for i, n in enumerate(names):
        res = bench.runs[(n, preset, "pulse", "ideal")]
        t, c = thin(res.t), _color(n)
        axs[i, 0].plot(t, thin(res.r) * 1e3, "k--", lw=0.8)
        axs[i, 0].plot(t, thin(res.y) * 1e3, color=c, lw=1)
        e = np.abs(thin(res.e)) * 1e3
        errs.append(e)
        axs[i, 1].semilogy(t, np.maximum(e, 1e-9), color=c, lw=0.8)
        _bands(axs[i, 1], (1e-3, BANDS[-1]))
        axs[i, 2].plot(t, thin(res.u), color=c, lw=0.6)
        axs[i, 3].plot(t, thin(res.pa) / 1e6, color=c, lw=0.8)
        axs[i, 3].plot(t, thin(res.pb) / 1e6, color=c, lw=0.8, ls=":")
    axs[0, 1].set_ylim(_error_floor(errs, 1e-4), 300)
    axs[0, 2].set_ylim(-0.3, U_MAX + 0.3)
    for a in axs[-1]:
        a.set_xlabel("time [s]")
    handles = [Line2D([], [], color="k", ls="--", lw=0.8, label="reference (y column)"),
               Line2D([], [], color="0.3", lw=0.8, label="Pa (solid, pressure column)"),
               Line2D([], [], color="0.3", lw=0.8, ls=":", label="Pb (dotted)")]
    fig.legend(handles=handles, loc="outside lower center", ncol=3)
    fig.suptitle(f"Pulse, {preset} preset, ideal sensors: one row per controller (bands "
                 f"{BANDS[0] * 1e3:g} mm and {BANDS[-1] * 1e3:g} mm dashed)")
    fs.save(fig, f"pulse_{preset}", f"Pulse, {preset} preset: position, error (log), valve "
            "command, chamber pressures, one row per controller", svg=False)


def _sample(res, t: float) -> int:
    """The index of run `res`'s sample at time `t` [s] (its sample time ``res.Ts``)."""
    return int(round(t / res.Ts))


def _fig_edge(fs, bench, preset):
    p = wb.ServoParams.preset(preset)
    area = p.A
    # the 22 s edge goes from -90 to +90 mm: the relative set's band holds from max(1 s, the
    # valve-limited arrival + 0.5 s)
    lim = wb.design.valve_limit(p, None, -0.09, 0.09)
    R = wb.design.RELATIVE_TARGETS
    t_rel = max(R["within"], lim.arrival_time + R["after_arrival"])
    names = list(designed())
    fig, axs = _multiples(names, ["|e| [mm]", "u [V]", "A (Pa - Pb) [N]"])
    errs = []
    for i, n in enumerate(names):
        c = _color(n)
        for sensor, ls in (("ideal", "-"), ("noisy", ":")):
            res = bench.runs[(n, preset, "pulse", sensor)]
            k0, k1 = _sample(res, ZOOM_EDGE - 0.2), _sample(res, ZOOM_EDGE + 2.5)
            t = res.t[k0:k1] - ZOOM_EDGE
            e = np.abs(res.e[k0:k1]) * 1e3
            errs.append(e)
            axs[i, 0].semilogy(t, np.maximum(e, 1e-9), color=c, ls=ls, lw=0.9)
            if sensor == "ideal":
                axs[i, 1].plot(t, res.u[k0:k1], color=c, lw=0.8)
                axs[i, 2].plot(t, area * (res.pa[k0:k1] - res.pb[k0:k1]), color=c, lw=0.9)
        _bands(axs[i, 0], EDGE_BANDS)
        for a in axs[i]:
            a.axvline(TARGETS["within"], color="k", lw=0.8)
            if abs(t_rel - TARGETS["within"]) > 1e-3:
                a.axvline(t_rel, color="k", lw=0.8, ls="-.")
    axs[0, 0].set_ylim(_error_floor(errs), 300)
    axs[0, 1].set_ylim(-0.3, U_MAX + 0.3)
    for a in axs[-1]:
        a.set_xlabel(f"time after the edge at {ZOOM_EDGE:g} s [s]")
    same = abs(t_rel - TARGETS["within"]) <= 1e-3
    handles = [Line2D([], [], color="0.3", lw=0.9, label="ideal sensor"),
               Line2D([], [], color="0.3", lw=0.9, ls=":", label="noisy sensor (|e| only)"),
               Line2D([], [], color="k", lw=0.8,
                      label=f"{TARGETS['within']:g} s after the edge: the band must hold from "
                            "here" + (f" (both target sets: the relative set's "
                                      f"max({R['within']:g} s, valve arrival "
                                      f"{lim.arrival_time:.3f} s + {R['after_arrival']:g} s) "
                                      f"is {TARGETS['within']:g} s here)"
                                      if same else " (absolute set)"))]
    if not same:
        handles.append(Line2D([], [], color="k", lw=0.8, ls="-.",
                              label=f"{t_rel:.3f} s: the relative set's start (valve arrival "
                                    f"+ {R['after_arrival']:g} s)"))
    fig.legend(handles=handles, loc="outside lower center", ncol=2)
    fig.suptitle(f"The {ZOOM_EDGE:g} s edge, {preset} preset: error of the true position, "
                 "command, pressure force; one row per design (bands "
                 + ", ".join(f"{b * 1e3:g}" for b in EDGE_BANDS) + " mm dashed)")
    fs.save(fig, f"pulse_edge_{preset}", f"Pulse edge at {ZOOM_EDGE:g} s, {preset} preset: "
            "error (log) with ideal and noisy sensor, command, pressure force, one row per "
            "design")


def _fig_sine(fs, bench, preset):
    names = list(controllers())
    fig, axs = _multiples(names, ["y [mm]", "|e| [mm]", "u [V]"])
    errs = []
    for i, n in enumerate(names):
        res = bench.runs[(n, preset, "sine", "ideal")]
        t, c = thin(res.t), _color(n)
        axs[i, 0].plot(t, thin(res.r) * 1e3, "k--", lw=0.8)
        axs[i, 0].plot(t, thin(res.y) * 1e3, color=c, lw=1)
        e = np.abs(thin(res.e)) * 1e3
        errs.append(e)
        axs[i, 1].semilogy(t, np.maximum(e, 1e-9), color=c, lw=0.7)
        _bands(axs[i, 1], (TARGETS["sine"],))
        axs[i, 2].plot(t, thin(res.u), color=c, lw=0.5)
        for a in axs[i]:
            for w in SINE_WINDOW:
                a.axvline(w, color="k", lw=0.6)
    axs[0, 1].set_ylim(_error_floor(errs, 1e-3), 300)
    axs[0, 2].set_ylim(-0.3, U_MAX + 0.3)
    for a in axs[-1]:
        a.set_xlabel("time [s]")
    fig.legend(handles=[Line2D([], [], color="k", ls="--", lw=0.8, label="reference"),
                        Line2D([], [], color="k", lw=0.6, label="the second period (the sine "
                               "target's window)")], loc="outside lower center", ncol=2)
    fig.suptitle(f"Sine (Table 6), {preset} preset, ideal sensors: one row per controller "
                 f"(the {TARGETS['sine'] * 1e3:g} mm target dashed)")
    fs.save(fig, f"sine_{preset}", f"Sine, {preset} preset: position, error (log), command, "
            "one row per controller")


def _fig_limit(fs, bench, open_loop):
    fig, ax = plt.subplots(figsize=SIZES["single"])
    ax.plot(open_loop.t, open_loop.y * 1e3, "k", lw=2, label=f"full valve ({U_MAX:g} V) from "
            f"rest at {open_loop.y[0] * 1e3:+.0f} mm, open loop")
    for n in designed():
        res = bench.runs[(n, "consistent", "pulse", "ideal")]
        k0, k1 = _sample(res, ZOOM_EDGE), _sample(res, ZOOM_EDGE + 1.0)
        ax.plot(res.t[k0:k1] - ZOOM_EDGE, res.y[k0:k1] * 1e3, color=_color(n),
                lw=1, label=f"{_label(n)}, edge at {ZOOM_EDGE:g} s")
    ax.set_xlabel("time after the edge [s]")
    ax.set_ylabel("position y [mm]")
    ax.set_xlim(0, 1.0)
    ax.legend(loc="lower right")
    ax.set_title("The rise time is set by the valve:\nevery design saturates it over the travel")
    fs.save(fig, "valve_limit", "Rise-time limit: full-valve travel against the designs' edges")


# ----------------------------------------------------------------------------- findings
def _require(cond, text):
    require("design study", cond, text)


#: How the findings name the controllers they are about (another design: "the <label>").
_PROSE = dict(pid="the Table 4 PID", rbf="the RBF-tuned PID", positional="the tuned positional PID",
              lqr="the LQR state feedback", cascade="the tuned force cascade",
              sliding="the sliding mode")


def _names(keys):
    w = [_PROSE.get(n, f"the {_label(n)}") for n in keys]
    return "none" if not w else w[0] if len(w) == 1 else ", ".join(w[:-1]) + " and " + w[-1]


def _relative_finding(tg, tg_paper, rel, bound):
    """The bullet on the relative targets (the rig's own valve limit), from the tables."""
    R = wb.design.RELATIVE_TARGETS
    _, vr = verdicts(tg, rel["consistent"])
    va_p, vr_p = verdicts(tg_paper, rel["paper"])
    designs = designed()
    ratios = [rel["consistent"][0][n][0] for n in designs]
    _require(min(ratios) >= 1.0, "no design rises faster than the valve limit on the consistent "
             "preset (it is a bound)")
    lost = [n for n in designs if va_p[n] and not vr_p[n]]
    t_rel = max(R["within"], bound.arrival_time + R["after_arrival"])
    beat = [n for n in designs if rel["paper"][0][n][0] < 1.0]
    text = (f"* **Against the rig's own valve limit** (the relative targets, "
            f"`wb.design.relative_targets`: rise <= {R['rise_factor']:g} x the valve-limited "
            f"rise, the band from max({R['within']:g} s, the valve-limited 90 % arrival + "
            f"{R['after_arrival']:g} s), the rest as before): the fastest full-open travel from "
            f"an admissible rest (`wb.design.valve_limit`, a bound no controller beats) rises "
            f"in {bound.rise_time:.4f} s and arrives at 90 % in {bound.arrival_time:.4f} s on "
            f"the consistent preset, so the designs' edges are {min(ratios):.3f}-"
            f"{max(ratios):.3f} x the limit, and the band is asked from "
            + (f"{R['within']:g} s, as in the absolute set" if t_rel <= R["within"] else
               f"{t_rel:.3f} s") + ". Every "
            f"relative target is met by {_names([n for n in designs if vr[n]])} on the "
            f"consistent preset, and by {_names([n for n in designs if vr_p[n]])} on the paper "
            f"preset")
    if lost:
        rr = rel["paper"][0]
        text += (", where " + "; ".join(
            f"{_names([n])}, which meets every absolute target there, rises "
            f"{rr[n][0]:.2f} x slower than its valve allows (the {TARGETS['rise']:g} s target hid "
            "that)"
            for n in lost if not rr[n][1]) + ".")
    else:
        text += "."
    if beat:
        text += (" On the paper preset " + "; ".join(
            f"{_names([n])} rises in {rel['paper'][0][n][0]:.3f} x the limit" for n in beat)
            + ": the 10-90 % rise alone is no strict bound (`wb.design.valve_limit` says how a "
            "start short of the 10 % level shortens it); the 90 % arrival is the robust "
            "measure.")
    return text + "\n"


def _findings(bench, tg, tg_paper, ms, limit, sens, rel, bound):
    T = TARGETS
    designs = designed()
    met = {n: all(r[n][1] for r in tg if r[n][1] is not None) for n in controllers()}
    met_paper = {n: all(r[n][1] for r in tg_paper if r[n][1] is not None)
                 for n in controllers()}
    _require(met["cascade"] and met["sliding"], "cascade and sliding mode meet every target on "
             "the consistent preset")
    winners = [_names([n]) for n in designs if met[n]]
    winners = ", ".join(winners[:-1]) + " and " + winners[-1] if len(winners) > 1 else winners[0]
    _require(met_paper["sliding"], "the sliding mode meets every target on the paper preset")
    _require(ms["cascade"].meets() and not ms["sliding"].meets(), "the cascade meets the margin "
             "criterion, the sliding mode does not")
    rise_l, vmax, _ = limit
    rises = [r["rise_time"] for n in designs
             for r in bench.edges(controller=n, preset="consistent", reference="pulse",
                                  sensor="ideal")]
    _require(min(rises) > 0.95 * rise_l, "no design rises more than 5 % faster than the valve")
    pid, pid4 = (bench.row(n, "consistent", "pulse", "ideal")["iae"]
                 for n in ("positional", "pid"))
    c_ideal = bench.row("cascade", "consistent", "pulse", "ideal")
    c_noisy = bench.row("cascade", "consistent", "pulse", "noisy")
    s_ideal = bench.row("sliding", "consistent", "pulse", "ideal")
    s_noisy = bench.row("sliding", "consistent", "pulse", "noisy")
    lqr_sine = bench.row("lqr", "consistent", "sine", "ideal")["max_abs_error_p2"]
    _require(lqr_sine > T["sine"], "the LQR without friction compensation misses the sine")
    cas_paper_os = bench.row("cascade", "paper", "pulse", "ideal")["overshoot"]
    _require(cas_paper_os > T["overshoot"], "the cascade overshoots on the paper preset")
    pid_os = max(bench.row("positional", "consistent", "pulse", s)["overshoot"]
                 for s in ("ideal", "noisy"))
    _require(min(sens["cascade"], sens["sliding"]) > T["fine_noisy"] > sens["positional"],
             "an under-estimated static friction strands the FF designs, not the PID")
    pc, pp = wb.ServoParams.consistent(), wb.ServoParams.paper()
    sine = wb.reference.sine().settings
    v_sine = sine["amplitude"] * sine["omega"]
    _require(v_sine < pc.Dv, "the sine's peak speed lies inside the zero band")
    pid_paper = bench.row("positional", "paper", "pulse", "ideal")
    # rings into the stops: touches one in a paper-preset run, or comes within 0.01 mm of
    # the stroke end (a run can stop 1e-10 m short of the stop sample by sample)
    _require(any(bench.row("positional", "paper", r, s)["touches_stop"] or
                 bench.row("positional", "paper", r, s)["peak_abs_y"] > pp.y_max - 1e-5
                 for r in ("pulse", "sine") for s in ("ideal", "noisy")),
             "the tuned PID rings into the stops on the paper preset")
    _require(min(rises) < rise_l, "the designs rise faster than the open-loop travel from rest")
    return f"""## Findings (numbers from this build)

* **Every target is met on the consistent preset by {winners}** (targets table below). The
  cascade (tuned under the margin constraint) stays within
  {c_ideal['max_abs_error_after'] * 1e3:.3f} mm of every pulse target from 1 s after each edge
  with ideal sensors and within {c_noisy['max_abs_error_after'] * 1e3:.3f} mm with the noisy
  sensor; the sliding mode within {s_ideal['max_abs_error_after'] * 1e3:.3f} /
  {s_noisy['max_abs_error_after'] * 1e3:.3f} mm. The cascade also meets the linear margin
  criterion (GM >= 6 dB, PM >= 45 deg; worst PM {ms['cascade'].worst_pm:.1f} deg); the sliding
  mode's linearisation at rest has PM {ms['sliding'].worst_pm:.1f} deg only, but it is the design that
  **meets every absolute target on the paper preset too**, where the cascade overshoots by
  {cas_paper_os * 1e3:.1f} mm (its low Kd was tuned against the consistent preset's viscous
  friction, {pc.beta / pp.beta:.0f} times the paper's).
* **The rise time is set by the valve.** Full valve from the balanced rest at -90 mm travels 10-90 % in
  {rise_l:.4f} s (peak speed {vmax:.3f} m/s, open loop). Every design saturates the valve over the
  travel and rises in {min(rises):.3f}-{max(rises):.3f} s: the {T['rise']:g} s target holds with
  a margin of {100 * (T['rise'] - max(rises)) / T['rise']:.1f} %, and no controller can do much
  better on this model (the best is {1e3 * (rise_l - min(rises)):.0f} ms below the open-loop
  number because its chambers are pre-loaded towards the next target when the edge comes). The
  IAE and the time to 1 mm are bounded the same way.
{_relative_finding(tg, tg_paper, rel, bound)}* **The tuned positional PID** has {pid4 / pid:.1f}x less IAE than the Table 4 PID
  ({pid * 1e3:.1f} against {pid4 * 1e3:.1f} mm s). It reaches the fine band by overshooting
  (worst {pid_os * 1e3:.3f} mm, close to the 1 mm limit: the tuning's overshoot penalty starts
  there) and letting the proportional force drive it back through the stick band; it has no
  friction model, and on the paper preset ({pc.beta / pp.beta:.0f} times less viscous friction) its gains ring
  into the end stops (overshoot {pid_paper['overshoot'] * 1e3:.1f} mm).
* **The LQR state feedback** (PVA + I, no friction compensation) positions the pulse but misses
  the sine ({lqr_sine * 1e3:.2f} mm): the whole sine (peak speed 45 mm/s) lies inside the
  friction's zero band (0.12 m/s), so tracking is stick-slip, and at every reversal the slider
  sticks until the integrator has rebuilt the 2 x Fsfmax force swing. The friction feed-forward
  is what buys the sine for the cascade and the sliding mode.
* **The friction feed-forward's weak point**: with the plant's static friction 20 % above the
  controller's value the cascade stops {sens['cascade'] * 1e3:.2f} mm and the sliding mode
  {sens['sliding'] * 1e3:.2f} mm from the target (worst edge), beyond the noisy target; the PID,
  which has no friction model, keeps {sens['positional'] * 1e3:.3f} mm. An adaptive or stuck-only
  friction correction would be the fix (not done here).
* The paper's two controllers miss the targets for the reasons of ``figures/controllers``: the
  Table 4 PID creeps (Kp = {wb.IncrementalPID.table4().kp:g} V/m is far too low for the
  consistent friction), the RBF-tuned PID's Ki drifts upward until it overshoots.
"""


# ----------------------------------------------------------------------------- build
def build(fs) -> None:
    make = controllers()
    bench = benchmark(make, presets=PRESETS, seed=SEED, t_end=T_END, keep_runs=True)
    tg = targets(bench, "consistent", pid="positional", baseline="pid")
    tg_paper = targets(bench, "paper", pid="positional", baseline="pid")
    ms = _margin_rows("consistent")
    limit = _valve_limit(wb.ServoParams.consistent())
    sens = _friction_sensitivity()
    rel = {pr: relative_targets_rows(bench, pr) for pr in PRESETS}
    bound = wb.design.valve_limit(wb.ServoParams.consistent(), None, -0.09, 0.09)
    for preset in PRESETS:
        _fig_pulse(fs, bench, preset)
        _fig_edge(fs, bench, preset)
        _fig_sine(fs, bench, preset)
    _fig_limit(fs, bench, limit[2])
    fs.sections.append(_findings(bench, tg, tg_paper, ms, limit, sens, rel, bound))
    sets = ("Both target sets: **absolute** (the design issue's fixed numbers) and **relative** "
            "(issue 22: against the rig's own valve limit, `wb.design.relative_targets`); "
            "overshoot, end stops and the sine are the same in both.\n\n")
    fs.sections.append("## Targets, consistent preset (Ts = 1 ms, the paper's pulse, "
                       "Table 6 sine)\n\n" + sets + _targets_table(tg, rel["consistent"]))
    fs.sections.append("## Targets, paper preset (for comparison; the issue's targets are "
                       "for the consistent preset)\n\n" + sets
                       + _targets_table(tg_paper, rel["paper"]))
    fs.sections.append("## Frozen-gain margins at the plant input, consistent preset\n\n"
                       f"Plant linearized at y0 = {_y0s(', ')} mm (viscous friction only), "
                       "loop broken at u; the sliding mode linearised at rest "
                       "(`SlidingMode.linear_part`).\n\n" + _margins_table(ms))
    within = f"{TARGETS['within']:g}"
    for preset in PRESETS:
        res = bench.runs[(next(iter(designed())), preset, "pulse", "ideal")]
        edges = "/".join(f"{t:g}" for t in res.t[metrics.find_edges(res.r)])
        for sensor in ("ideal", "noisy"):
            what = "ideal sensors" if sensor == "ideal" else \
                f"default noisy position sensor (Sensors.noisy({SEED}))"
            fs.sections.append(
                f"## Pulse, {preset} preset, {what}\n\nPer-edge values at the edges "
                f"{edges} s; '(late)' marks an edge whose error entered the band only after "
                f"{within} s, '(left)' one whose error left it again after {within} s, 'never' "
                "one that never entered it. "
                "Errors are of the true position.\n\n" + _pulse_table(bench, preset, sensor))
            fs.sections.append(f"## Sine, {preset} preset, {what}\n\n"
                               + _sine_table(bench, preset, sensor))
    fs.sections.append("## Controllers\n\n" + _md(
        ["key", "controller", "settings"],
        [[n, _label(n), _settings_text(f(wb.ServoParams.consistent(), "pulse"))]
         for n, f in make.items()]))
    _write_numbers(fs, bench, tg, tg_paper, ms, limit, sens, rel, bound)


def _settings_text(c):
    s = c.settings
    keys = [k for k in s if k not in ("type", "observer", "centre", "friction", "hold",
                                       "network", "u_min", "u_max", "v_ref_max")]
    return ", ".join(f"{k} {s[k]:.6g}" if isinstance(s[k], float) else f"{k} {s[k]}"
                     for k in keys[:10])


def _write_numbers(fs, bench, tg, tg_paper, ms, limit, sens, rel, bound):
    fs.rows_csv("runs.csv", bench.rows,
                "one row per run; SI units (m, s, V); see workbench.design.benchmark")
    fs.rows_csv("edges.csv", bench.edge_rows,
                "one row per pulse edge; SI units; workbench.metrics.edge_metrics")
    fs.json("targets", dict(consistent=tg, paper=tg_paper, thresholds=TARGETS,
                            relative_consistent=rel["consistent"], relative_paper=rel["paper"],
                            relative_thresholds=wb.design.RELATIVE_TARGETS,
                            valve_limit_consistent=bound.as_dict()))
    fs.json("margins", {n: dict(y0=la.y0, gm_db=la.gm_db, pm_deg=la.pm, w_gc=la.w_gc,
                                max_pole=la.max_pole, meets=la.meets()) for n, la in ms.items()})
    met, met_rel = verdicts(tg, rel["consistent"])
    fs.numbers = dict(
        targets_met_consistent=met,
        relative_targets_met_consistent=met_rel,
        relative_targets_met_paper=verdicts(tg_paper, rel["paper"])[1],
        valve_limit_rise_s=limit[0],
        valve_limit_bound_rise_s=bound.rise_time,
        valve_limit_bound_arrival_s=bound.arrival_time,
        worst_after_1s_mm={f"{n}_{s}": bench.row(n, "consistent", "pulse", s)
                           ["max_abs_error_after"] * 1e3
                           for n in BEST for s in ("ideal", "noisy")},
        sine_max_mm={n: bench.row(n, "consistent", "sine", "ideal")["max_abs_error_p2"] * 1e3
                     for n in controllers()},
        iae_mm_s={n: bench.row(n, "consistent", "pulse", "ideal")["iae"] * 1e3
                  for n in controllers()},
        fsfmax_plus20_after_1s_mm={n: v * 1e3 for n, v in sens.items()})
