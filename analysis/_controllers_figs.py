"""Figures of the controllers study (:mod:`analysis.controllers`): responses, gains, errors,
frozen-gain margins, long runs, robustness and noise.
"""
from __future__ import annotations

import math

import numpy as np

from workbench import metrics
from workbench.model.plant import ENDSTOP
from workbench.params import ServoParams
from workbench.plotting import OKABE_ITO, SIZES

from ._common import DECIMATE, plt, thin  # noqa: F401 (DECIMATE: re-exported)
from ._controllers_runs import (BAND, COLORS, GAIN_DT, KP4, KP6, LABELS, NOISE, PRESETS, PULSE_HIGH,
                                SINE, SINE_COLORS, T_END, T_LONG, VARIANTS, WINDOW, _intervals,
                                pulse_edges)

#: The fixed PIDs' labels in the long-run and robustness figures.
PID4 = "PID, Table 4"
PID6 = f"PID, Kp {KP6:g} (Table 6 start)"


def _moves():
    """The robustness moves as text ("-20 % and +20 %")."""
    return " and ".join(sorted({label.split(" ", 1)[1] for label, field, _ in VARIANTS
                                if field is not None}, key=lambda m: float(m[:-2])))



def _shade_endstop(ax, res, color=OKABE_ITO["vermillion"], alpha=0.12, label=None):
    for a, b in _intervals(res.t, res.mode == ENDSTOP):
        ax.axvspan(a, b, color=color, alpha=alpha, lw=0, label=label)
        label = None


def _fig_pulse_response(fs, allruns):
    fig, axs = plt.subplots(2, 2, figsize=(12, 7.5), width_ratios=(2.2, 1))
    t_a, t_b = pulse_edges()[2:4]               # the zoom: the second rise to the upper level
    y_hi, band_mm = PULSE_HIGH * 1e3, BAND * 1e3    # its target and the band [mm]
    for i, preset in enumerate(PRESETS):
        runs = allruns[preset]["pulse"]
        ax, az = axs[i, 0], axs[i, 1]
        r = runs["pid4"]
        y_stop = ServoParams.preset(preset).y_max * 1e3          # the end stop [mm]
        for a in (ax, az):
            a.plot(thin(r.t), thin(r.r) * 1e3, "k--", lw=1, label="reference")
            a.axhline(y_stop, color="k", lw=2, alpha=0.5)
        for key in ("pid4", "rbf5", "pid_rbf5_end"):
            res = runs[key]
            kw = dict(color=COLORS[key], lw=1.4 if key != "pid_rbf5_end" else 1.0,
                      ls="-" if key != "pid_rbf5_end" else ":")
            ax.plot(thin(res.t), thin(res.y) * 1e3, label=LABELS[key], **kw)
            w = (res.t >= t_a) & (res.t <= t_b)
            az.plot(res.t[w], res.y[w] * 1e3, **kw)
        _shade_endstop(ax, runs["rbf5"], label="RBF-tuned PID at the end stop")
        _shade_endstop(az, runs["rbf5"])
        ax.set(xlabel="time [s]", ylabel="position y [mm]", xlim=(0, T_END),
               title=f"{preset} preset: pulse response (cf. Fig. 22)")
        ax.set_ylim(top=112.0)
        ax.text(0.3, y_stop + 1.5, f"end stop +{y_stop:.0f} mm", fontsize="small", va="bottom")
        if i == 0:
            handles, labels = ax.get_legend_handles_labels()
        # zoom: the approach to the upper level after the edge at t_a, around the target
        k_b = int(metrics.find_edges(r.r)[3]) - 1         # the sample before the edge at t_b
        ys = np.array([runs[k].y[k_b] for k in ("pid4", "rbf5", "pid_rbf5_end")]) * 1e3
        lo = min(ys.min(), y_hi - band_mm) - 4.0
        hi = min(max(ys.max(), y_hi + band_mm) + 1.5, 102.0)
        band = az.fill_between([t_a, t_b], y_hi - band_mm, y_hi + band_mm,
                               color=OKABE_ITO["bluish green"], alpha=0.2, lw=0,
                               label=f"target +/- {band_mm:g} mm")
        az.set(xlim=(t_a, t_b), ylim=(lo, hi), xlabel="time [s]", ylabel="position y [mm]",
               title=f"{preset}: zoom, approach to +{PULSE_HIGH * 1e3:g} mm")
    handles.append(band)
    labels.append(f"target +/- {band_mm:g} mm")
    fig.legend(handles, labels, loc="outside upper center", ncol=6, fontsize="small")
    fs.save(fig, "pulse_response",
            "Pulse response, PID (Table 4) against the RBF-tuned PID (Table 5), both presets, "
            f"with a zoom on the approach to +{PULSE_HIGH * 1e3:g} mm after the edge at "
            f"{pulse_edges()[2]:g} s (cf. Fig. 22). "
            "Dotted: the fixed PID at the RBF's final gains. Shaded: RBF loop at the end stop.")


def _fig_gains(fs, allruns, ref_name, key, stem, caption, fig_no):
    """Kp moves by parts per thousand, Kd by up to a fifth of its tiny start value: both drawn as
    their change from the start, in mV/m; Ki on a log scale."""
    fig, axs = plt.subplots(3, 1, figsize=SIZES["tall"], sharex=True)
    start = {}
    for preset, ls in zip(PRESETS, ("-", "--")):
        rec = allruns[preset][ref_name][key].internals
        t = allruns[preset][ref_name][key].t
        start[preset] = (rec["kp"][0], rec["kd"][0])
        axs[0].plot(thin(t), thin(rec["kp"] - rec["kp"][0]) * 1e3, ls=ls, label=f"{preset} preset")
        axs[1].plot(thin(t), thin(rec["ki"]), ls=ls, label=f"{preset} preset")
        axs[2].plot(thin(t), thin(rec["kd"] - rec["kd"][0]) * 1e3, ls=ls, label=f"{preset} preset")
    kp0 = ", ".join(f"{p} {v[0]:.4g}" for p, v in start.items())
    kd0 = ", ".join(f"{p} {v[1]:.3g}" for p, v in start.items())
    axs[0].set_ylabel("Kp - Kp(0) [mV/m]")
    axs[0].text(0.99, 0.04, f"Kp(0) [V/m]: {kp0}", transform=axs[0].transAxes,
                fontsize="small", ha="right")
    axs[1].set_ylabel("Ki [V/m per sample]")
    axs[1].set_yscale("log")
    axs[2].set_ylabel("Kd - Kd(0) [mV/m]")
    axs[2].text(0.99, 0.04, f"Kd(0) [V/m]: {kd0}", transform=axs[2].transAxes,
                fontsize="small", ha="right")
    axs[2].set_xlabel("time [s]")
    for a in axs:
        a.legend(fontsize="small")
    axs[0].set_title(f"{LABELS[key]}: gains over time, {ref_name} reference (cf. Fig. {fig_no})")
    fs.save(fig, stem, caption)


def _fig_errors(fs, allruns, ref_name, keys, stem, caption, fig_no, colors):
    fig, axs = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    for ax, preset in zip(axs, PRESETS):
        for key in keys:
            res = allruns[preset][ref_name][key]
            ax.plot(thin(res.t), thin(res.e) * 1e3, color=colors[key],
                    lw=1.2 if "end" not in key else 0.9, ls=":" if "end" in key else "-",
                    label=LABELS[key])
        ax.axhline(0, color="k", lw=0.6)
        cf = f" (cf. Fig. {fig_no})" if fig_no else ""
        ax.set(ylabel="error r - y [mm]",
               title=f"{preset} preset: tracking error, {ref_name}{cf}")
    axs[-1].set_xlabel("time [s]")
    handles, labels = axs[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper center", ncol=len(keys), fontsize="small")
    fs.save(fig, stem, caption)


def _fig_sine_response(fs, allruns):
    fig, axs = plt.subplots(2, 2, figsize=(12, 7.5), width_ratios=(2.2, 1))
    keys = ("pid6", "pid4", "rbf6", "pid_rbf6_end")
    t_tr = 11.0 * math.pi          # sin(0.5 t) = -1 at 0.5 t = 5.5 pi
    for i, preset in enumerate(PRESETS):
        runs = allruns[preset]["sine"]
        ax, az = axs[i, 0], axs[i, 1]
        r = runs["pid6"]
        for a in (ax, az):
            a.plot(thin(r.t), thin(r.r) * 1e3, "k--", lw=1, label="reference")
        for key in keys:
            res = runs[key]
            kw = dict(color=SINE_COLORS[key], lw=1.3 if "end" not in key else 1.0,
                      ls=":" if "end" in key else "-")
            ax.plot(thin(res.t), thin(res.y) * 1e3, label=LABELS[key], **kw)
            w = (res.t >= t_tr - 3.0) & (res.t <= t_tr + 3.0)
            az.plot(res.t[w], res.y[w] * 1e3, **kw)
        ax.set(xlabel="time [s]", ylabel="position y [mm]", xlim=(0, T_END),
               title=f"{preset} preset: sine response, {SINE.settings['amplitude'] * 1e3:g} mm, "
                     f"{SINE.settings['omega']:g} rad/s (cf. Fig. 25)")
        if i == 0:
            handles, labels = ax.get_legend_handles_labels()
        az.set(xlim=(t_tr - 3.0, t_tr + 3.0), ylim=(-100, -70), xlabel="time [s]",
               ylabel="position y [mm]", title=f"{preset}: zoom, trough at {t_tr:.2f} s")
    fig.legend(handles, labels, loc="outside upper center", ncol=5, fontsize="small")
    fs.save(fig, "sine_response",
            "Sine response (Table 6): RBF-tuned PID against the PID with the same initial gains "
            f"(Kp {KP6:g}, the fair comparison) and against Table 4's PID (Kp {KP4:g}), both "
            "presets; "
            "dotted: the fixed PID at the RBF's final gains (cf. Fig. 25).")


FROZEN_BAND_ALPHA = 0.15


def frozen_key(fig) -> list:
    """The handles of frozen_margins.png's one legend: the two runs' colours, the line styles,
    the fixed PIDs and every shaded band the axes hold (one entry per label)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    key = [Line2D([], [], color=OKABE_ITO["vermillion"], label="pulse run"),
           Line2D([], [], color=OKABE_ITO["reddish purple"], label="sine run"),
           Line2D([], [], color="0.3", label="margins at mid-stroke; Ki"),
           Line2D([], [], color="0.3", ls=":", lw=1.2, label="margins at the current position")]
    seen = set()
    for ax in fig.axes:
        for ln in ax.get_lines():
            lab = ln.get_label()
            if lab.startswith("fixed PID") and lab not in seen:
                seen.add(lab)
                key.append(Line2D([], [], color="k", ls=ln.get_linestyle(), lw=0.8, label=lab))
    for ax in fig.axes:
        for p in ax.patches:
            lab = p.get_label()
            if lab and not lab.startswith("_") and lab not in seen:
                seen.add(lab)
                key.append(Patch(color=p.get_facecolor(), lw=0, label=lab))
    return key


def _fig_frozen(fs, frozen, pid_refs):
    fig, axs = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    for j, preset in enumerate(PRESETS):
        for ref_name, color in (("pulse", OKABE_ITO["vermillion"]),
                                ("sine", OKABE_ITO["reddish purple"])):
            f = frozen[preset][ref_name]
            axs[0, j].plot(f["t"], f["mid_pm"], color=color, label=f"{ref_name}, mid-stroke")
            axs[0, j].plot(f["t"], f["cur_pm"], color=color, ls=":", lw=1.2,
                           label=f"{ref_name}, current position")
            axs[1, j].plot(f["t"], 20 * np.log10(f["mid_gm"]), color=color,
                           label=f"{ref_name}, mid-stroke")
            axs[1, j].plot(f["t"], 20 * np.log10(f["cur_gm"]), color=color, ls=":", lw=1.2,
                           label=f"{ref_name}, current position")
            axs[2, j].semilogy(f["t"], f["ki"], color=color, label=f"{ref_name}: Ki")
            for n, (a, b) in enumerate(_intervals(f["t"], f["endstop"])):
                for ax in axs[:, j]:
                    ax.axvspan(a, b, color=color, alpha=FROZEN_BAND_ALPHA, lw=0,
                               label=f"{ref_name} run at the end stop" if n == 0 else None)
        for ref_name, ls in (("pulse", "--"), ("sine", "-.")):
            m = pid_refs[preset][ref_name]
            axs[0, j].axhline(m.pm, color="k", ls=ls, lw=0.8,
                              label=f"fixed PID ({'Table 4' if ref_name == 'pulse' else f'Kp {KP6:g}'})")
            axs[1, j].axhline(m.gm_db, color="k", ls=ls, lw=0.8)
        axs[0, j].set(ylabel="phase margin [deg]",
                      title=f"{preset} preset: margins with the RBF gains frozen every "
                            f"{GAIN_DT:g} s")
        axs[1, j].set(ylabel="gain margin [dB]")
        axs[2, j].set(ylabel="Ki [V/m per sample]", xlabel="time [s]")
        axs[0, j].set_ylim(bottom=0)
    # one key below the panels (it covered the lines in each): the colours are the runs, the
    # line styles the linearization point and the fixed PIDs, the bands the end stop
    fig.legend(handles=frozen_key(fig), loc="outside lower center", ncol=4, fontsize="small")
    fs.save(fig, "frozen_margins",
            f"Frozen-gain stability of the RBF-tuned PID: every {GAIN_DT * 1e3:g} ms its gains "
            "are frozen into "
            "an incremental PID around the linearized plant (mid-stroke: solid; nearest rest "
            "point to the current position and valve side: dotted). Phase margin (top), gain "
            "margin (middle), Ki (bottom); black lines: the fixed PIDs; shaded: end stop.")


def _fig_long(fs, long):
    fig, axs = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    for j, preset in enumerate(PRESETS):
        for i, (ref_name, pid_label) in enumerate((("pulse", PID4), ("sine", PID6))):
            d = long[preset][ref_name]
            ax = axs[i, j]
            tc = d["t_end"] - WINDOW / 2
            ax.plot(tc, d["iae_pid"] * 1e3, "o-", color=OKABE_ITO["blue"], label=pid_label)
            ax.plot(tc, d["iae_rbf"] * 1e3, "s-", color=COLORS["rbf5"], label="RBF-tuned PID")
            if ref_name == "pulse":
                ax2 = ax.twinx()
                ax2.bar(tc, d["endstop_rbf_pct"], width=WINDOW * 0.5, color=COLORS["rbf5"],
                        alpha=0.15, label="RBF loop at the end stop")
                ax2.set_ylabel("at end stop [% of window]")
                ax2.set_ylim(0, 100)
                ax2.grid(False)
                ax2.legend(fontsize="small", loc="upper right", bbox_to_anchor=(1.0, 0.88))
            ax.set(ylabel=f"IAE per {WINDOW:g} s window [mm s]", ylim=(0, None),
                   title=f"{preset} preset, {ref_name}: IAE per {WINDOW:g} s over "
                         f"{T_LONG:.0f} s")
            top = max(d["iae_pid"].max(), d["iae_rbf"].max()) * 1e3
            ax.set_ylim(0, 1.45 * top)
            ax.legend(fontsize="small", loc="upper left", ncol=2)
            axs[2, j].plot(d["t_end"], d["pm"], "o-", label=f"{ref_name} (Ki at 400 s: "
                                                              f"{d['ki'][-1]:.3g})")
        axs[2, j].set(xlabel="time [s]", ylabel="phase margin [deg]", ylim=(0, 95),
                      title=f"{preset}: phase margin of the frozen-gain loop (mid-stroke)")
        axs[2, j].legend(fontsize="small")
    fs.save(fig, "long_run",
            f"Long runs ({T_LONG:.0f} s): the RBF-tuned PID's IAE per {WINDOW:g} s window "
            "against the "
            "fixed PID's, the share of each window the RBF loop spends at the end stop (pulse), "
            "and the phase margin of its frozen-gain loop at the end of each window.")



def _fig_robust(fs, robust):
    fig, axs = plt.subplots(2, 2, figsize=(12, 7.5))
    labels = [v[0] for v in VARIANTS]
    x = np.arange(len(labels))
    for j, preset in enumerate(PRESETS):
        rows = [r for r in robust if r["preset"] == preset]
        for i, (ref_name, pid_label, rbf_label) in enumerate(
                (("pulse", PID4, "RBF-tuned PID, Table 5"),
                 ("sine", PID6, "RBF-tuned PID, Table 6"))):
            ax = axs[i, j]
            ax.bar(x - 0.2, [r[f"{ref_name}_pid_iae_mm_s"] for r in rows], 0.4,
                   color=OKABE_ITO["blue"], label=pid_label)
            ax.bar(x + 0.2, [r[f"{ref_name}_rbf_iae_mm_s"] for r in rows], 0.4,
                   color=OKABE_ITO["vermillion"], label=rbf_label)
            ax.set_xticks(x, labels, rotation=30, ha="right", fontsize="small")
            ax.set(ylabel=f"IAE over {T_END:g} s [mm s]",
                   title=f"{preset} preset, {ref_name}: IAE under parameter changes")
            ax.legend(fontsize="small")
    fs.save(fig, "robustness",
            "Robustness: IAE of the PID and the RBF-tuned PID with mass, C and Ps each moved "
            f"by {_moves()} (operating point recomputed), pulse (top) and sine (bottom), "
            "both presets.")


def _fig_noise(fs, clean, noisy):
    fig, axs = plt.subplots(2, 2, figsize=(12, 7))
    for j, preset in enumerate(PRESETS):
        res_c = clean[preset]["sine"]["rbf6"]
        res_n, gains = noisy[preset][("sine", "rbf6", NOISE)]
        sel = (res_c.t >= 20.0) & (res_c.t <= 21.0)
        ax = axs[0, j]
        ax.plot(res_n.t[sel], res_n.u[sel], color=OKABE_ITO["orange"], lw=0.8,
                label=f"with noise {NOISE} on y")
        ax.plot(res_c.t[sel], res_c.u[sel], color=COLORS["rbf5"], lw=1.4, label="noise-free")
        ax.set(xlabel="time [s]", ylabel="valve command u [V]",
               title=f"{preset}: RBF-tuned PID (Table 6) on the sine, command over 1 s")
        ax.legend(fontsize="small")
        ax = axs[1, j]
        ax.plot(thin(res_c.t), thin(res_c.internals["ki"]), color=OKABE_ITO["vermillion"],
                    label="Ki, sine, noise-free")
        ax.plot(thin(res_n.t), thin(gains[:, 1]), color=OKABE_ITO["orange"], ls="--",
                    label="Ki, sine, with noise")
        rc = clean[preset]["pulse"]["rbf5"]
        rn, gn = noisy[preset][("pulse", "rbf5", NOISE)]
        ax.plot(thin(rc.t), thin(rc.internals["ki"]), color=OKABE_ITO["black"],
                    label="Ki, pulse, noise-free")
        ax.plot(thin(rn.t), thin(gn[:, 1]), color=OKABE_ITO["sky blue"], ls="--",
                    label="Ki, pulse, with noise")
        ax.set_yscale("symlog", linthresh=1e-5, linscale=0.3)
        ax.set_ylim(bottom=0)
        ax.set(xlabel="time [s]", ylabel="Ki [V/m per sample]",
               title=f"{preset}: Ki of the RBF-tuned PID with and without noise")
        ax.legend(fontsize="small")
    fs.save(fig, "noise",
            f"Measurement noise {NOISE} on the fed-back position: the RBF-tuned PID's "
            "command (top, 1 s of the sine run) and its Ki with and without noise (bottom; "
            "symmetric log scale: logarithmic above 1e-5, linear down to 0, where Ki is "
            "clipped).")
