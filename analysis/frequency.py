"""Linearized plant and the discrete PID loop: Bode, poles, margins, root locus, Nyquist, and
the linear model against the nonlinear closed loop (issue 4).

Built by ``python -m analysis frequency``; every number comes from :mod:`workbench.linear`.
"""
from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np

import workbench as wb
from workbench import linear
from workbench.linear.loop import gm_cell

from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from workbench import plotting
from workbench.model.valve import U_CENTRE
from workbench.plotting import PALETTE

from ._common import (LOCATED_DIGITS, PLOT_DIGITS, SIZES, md_table, plt, poles, require,
                      rounded)

__all__ = ["TITLE", "build", "margins_rows"]

TITLE = "Linearized plant and discrete PID loop: frequency analysis and validation"

TS = 1e-3
GAINS = {"Table 4": (8.0, 1e-5, 1e-4), "Table 6": (30.0, 1e-5, 1e-4)}
POSITIONS = (-0.09, -0.045, 0.0, 0.045, 0.09)
PRESETS = ("consistent", "paper")
W_PLANT = np.logspace(-2, 3, 600)
W_LOOP = np.logspace(-3, math.log10(math.pi / TS), 1500, endpoint=False)


def _p(name):
    return wb.ServoParams.preset(name)


_MARGINS: dict = {}


def _margins(preset, y0, gname):
    """linear.margins of a preset / position / gain set, computed once per build."""
    key = (preset, y0, gname)
    if key not in _MARGINS:
        _MARGINS[key] = linear.margins(linear.linearize(_p(preset), y0), GAINS[gname], TS)
    return _MARGINS[key]


# --------------------------------------------------------------------------- numbers
def margins_rows():
    """One row per preset, gain set and position: margins, closed-loop poles, Kp range."""
    rows = []
    for preset in PRESETS:
        p = _p(preset)
        for y0 in POSITIONS:
            lin = linear.linearize(p, y0)
            kp_hi = linear.stable_kp_range(lin, 1e-5, 1e-4, TS, rtol=1e-8)[1]
            for gname, gains in GAINS.items():
                m = _margins(preset, y0, gname)
                rows.append(dict(preset=preset, gains=gname, kp=gains[0], ki=gains[1],
                                 kd=gains[2], y0=y0, kp_max=kp_hi, **m.as_dict()))
    return rows


def _markdown_table(rows):
    head = ["preset", "gains", "y0 [mm]", "GM [dB]", "w_pc [rad/s]", "PM [deg]", "w_gc [rad/s]",
            "max abs(z)", "stable Kp [V/m]"]
    cells = [[r["preset"], f"{r['gains']} (Kp {r['kp']:g})", f"{r['y0'] * 1e3:+.0f}",
              gm_cell(r["gm_db"], 2), f"{r['w_pc']:.2f}", f"{r['pm']:.2f}", f"{r['w_gc']:.4f}",
              f"{r['max_pole']:.8f}", f"(0, {r['kp_max']:.1f})"] for r in rows]
    return md_table(head, cells)


# --------------------------------------------------------------------------- figures
def _plant_bode(fs):
    fig, axes = plt.subplots(2, 2, figsize=SIZES["grid"], sharex=True)
    # one colour per distance from mid-stroke; y0 < 0 dashed (the mirror of y0 > 0)
    colors = {0.0: PALETTE[0], 0.045: PALETTE[1], 0.09: PALETTE[2]}
    for j, preset in enumerate(PRESETS):
        p = _p(preset)
        for y0 in POSITIONS:
            lin = linear.linearize(p, y0)
            st = linear.structure(lin)
            fr = ct.frequency_response(lin, W_PLANT)
            c = colors[round(abs(y0), 3)]
            ls = (0, (4, 3)) if y0 < 0 else "-"
            axes[0, j].semilogx(W_PLANT, 20 * np.log10(np.abs(fr.complex)), color=c, ls=ls,
                                lw=2.2 if y0 > 0 else 1.5,
                                label=f"y0 = {y0 * 1e3:+.0f} mm: wn = {st.omega_n:.0f} rad/s, "
                                      f"zeta = {st.zeta:.3f}")
            axes[1, j].semilogx(W_PLANT, np.degrees(np.unwrap(np.angle(fr.complex))), color=c,
                                ls=ls, lw=2.2 if y0 > 0 else 1.5)
        axes[0, j].set_title(f"{preset} preset: plant u -> y at five positions")
        axes[0, j].set_ylabel("|G(jw)| [dB re 1 m/V]")
        axes[1, j].set_ylabel("phase of G [deg]")
        axes[1, j].set_xlabel("frequency w [rad/s]")
        axes[1, j].set_yticks([-90, -180, -270])
        axes[0, j].legend(loc="lower left")
    fig.suptitle("Bode diagrams of the linearized plant (forward side, at rest): an integrator "
                 "and the pneumatic resonance,\nwhich moves with y0 (dashed: y0 < 0, the mirror "
                 "image of y0 > 0)")
    fs.save(fig, "plant_bode", "Plant Bode diagrams u [V] -> y [m] at five slider positions, "
                              "both presets")


#: How sweeps.png draws each quantity: one colour per quantity (no colour twice), the closed
#: form of wn a thin line on the wide numeric one (they agree to the line width).
SWEEP_STYLES = {
    "omega_n": dict(color=PALETTE[0], lw=3.0, alpha=0.6),
    "omega_n_estimate": dict(color=PALETTE[3], lw=0.9),
    "zeta": dict(color=PALETTE[4]),
    "velocity_gain": dict(color=PALETTE[2]),
}
SWEEP_LABELS = {
    "omega_n": "wn, numeric (eigenvalues)",
    "omega_n_estimate": "wn, closed form sqrt(kappa A^2 (Pa/Va + Pb/Vb) / m)",
    "zeta": "damping ratio zeta",
    "velocity_gain": "DC flow gain Kv",
}


def _sweeps(fs):
    p0 = _p("consistent")
    specs = [("y0", np.linspace(-0.09, 0.09, 37), 1e3, "slider position y0 [mm]"),
             ("Ps", np.linspace(3e5, 8e5, 11) + p0.Pe, None, "supply pressure Ps [MPa gauge]"),
             ("mass", np.geomspace(0.1, 5.0, 12), 1.0, "moving mass m [kg]")]
    fig, axes = plt.subplots(3, 3, figsize=SIZES["grid"], sharex="col")
    out = {}
    for j, (name, vals, scale, label) in enumerate(specs):
        for preset, ls in zip(PRESETS, ("-", "--")):
            p = _p(preset)
            s = linear.sweep(p, name, vals)
            x = (vals - p.Pe) / 1e6 if name == "Ps" else vals * scale
            axes[0, j].plot(x, s["omega_n"], ls, **SWEEP_STYLES["omega_n"])
            axes[0, j].plot(x, s["omega_n_estimate"], ls, **SWEEP_STYLES["omega_n_estimate"])
            axes[1, j].plot(x, s["zeta"], ls, **SWEEP_STYLES["zeta"])
            axes[2, j].plot(x, s["velocity_gain"] * 1e3, ls, **SWEEP_STYLES["velocity_gain"])
            out[(preset, name)] = s
        axes[2, j].set_xlabel(label)
        if name == "mass":
            for a in axes[:, j]:
                a.set_xscale("log")
    for j in range(3):
        axes[0, j].set_ylabel("natural frequency wn [rad/s]")
        axes[1, j].set_ylabel("damping ratio zeta [-]")
        axes[2, j].set_ylabel("DC flow gain Kv [(mm/s)/V]")
    for a in axes[1, :]:
        a.set_yscale("log")
    # one legend below: what the colours are, and what the line styles are
    key = [Line2D([], [], label=SWEEP_LABELS[k], **SWEEP_STYLES[k]) for k in SWEEP_STYLES]
    key += [Line2D([], [], color="k", label="consistent preset"),
            Line2D([], [], color="k", ls="--", label="paper preset")]
    fig.legend(handles=key, loc="outside lower center", ncol=3)
    axes[0, 0].set_title("against position")
    axes[0, 1].set_title("against supply pressure (y0 = 0)")
    axes[0, 2].set_title("against mass (y0 = 0)")
    fig.suptitle("Natural frequency, damping and DC flow gain of the linear plant")
    fs.save(fig, "sweeps", "Natural frequency, damping and DC flow gain against y0, Ps and mass")
    return out


def _poles(p, y0):
    """Plant poles (s-plane) and closed-loop poles (Table 4, as ln(z)/Ts) at y0 [1/s]."""
    lin = linear.linearize(p, y0)
    z = linear.closed_loop_poles(lin, GAINS["Table 4"], TS)
    z = z[np.abs(z) > 1e-6]
    return np.linalg.eigvals(lin.A), np.log(z.astype(complex)) / TS


def _pole_map(fs):
    ys = np.linspace(-0.09, 0.09, 19)
    fig, axes = plt.subplots(1, 3, figsize=SIZES["wide"], width_ratios=(1, 1, 1.2))
    norm = plt.Normalize(0.0, ys[-1] * 1e3)
    cmap = plt.get_cmap("viridis")
    for preset, marker in zip(PRESETS, ("o", "^")):
        p = _p(preset)
        for y0 in ys:
            s_pl, s_cl = _poles(p, y0)
            kw = dict(marker=marker, s=40, c=[cmap(norm(abs(y0) * 1e3))], edgecolors="k",
                      linewidths=0.5, zorder=3)
            # conjugate pairs: y0 > 0 in the upper half plane, y0 < 0 in the lower one
            sign = -1.0 if y0 < 0 else 1.0
            for a, sp in ((axes[0], s_pl), (axes[1], s_cl)):
                keep = (sp.imag * sign >= 0) if y0 != 0 else np.ones(sp.size, bool)
                a.scatter(sp.real[keep], sp.imag[keep], **kw)
            slow = s_cl[np.abs(s_cl) < 2.0]
            axes[2].scatter(slow.real, np.full(slow.size, y0 * 1e3), **kw)
    for preset, marker in zip(PRESETS, ("o", "^")):
        axes[2].scatter([], [], marker=marker, s=40, c="w", edgecolors="k",
                        label=f"{preset} preset")
    axes[2].legend(loc="center")
    axes[0].set_title("plant poles (s-plane)")
    axes[1].set_title("closed loop, Table 4 gains: ln(z)/Ts")
    axes[2].set_title("closed loop, Table 4: the slow (real) poles")
    for a in axes[:2]:
        a.set_xlabel("real part [1/s]")
        a.set_ylabel("imaginary part [rad/s]")
        a.axhline(0, color="k", lw=0.6)
        a.text(0.5, 0.97, "upper half: y0 > 0", transform=a.transAxes, va="top", ha="center")
        a.text(0.5, 0.03, "lower half: y0 < 0", transform=a.transAxes, va="bottom",
               ha="center")
    axes[2].set_xlabel("real part [1/s]")
    axes[2].set_ylabel("slider position y0 [mm]")
    for a in axes:
        a.axvline(0, color="k", lw=0.6)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=axes, label="distance from mid-stroke |y0| [mm]", pad=0.01, aspect=30)
    fig.suptitle("Pole map against slider position: the resonant pair speeds up towards the "
                 "stroke ends; the slow poles are not symmetric in y0")
    fs.save(fig, "pole_map", "Plant and closed-loop (Table 4) poles against y0")


def _loop_bode(fs):
    fig, axes = plt.subplots(2, 2, figsize=SIZES["grid"], sharex=True)
    for j, preset in enumerate(PRESETS):
        lin = linear.linearize(_p(preset), 0.0)
        for k, (gname, gains) in enumerate(GAINS.items()):
            Lz = linear.loop_transfer(lin, gains, TS)
            fr = ct.frequency_response(Lz, W_LOOP)
            mag_db = 20 * np.log10(np.abs(fr.complex))
            ph = np.degrees(np.unwrap(np.angle(fr.complex)))
            m = _margins(preset, 0.0, gname)
            c = f"C{k}"
            axes[0, j].semilogx(W_LOOP, mag_db, color=c,
                                label=f"{gname}: GM {gm_cell(m.gm_db)} dB at {m.w_pc:.1f} "
                                      f"rad/s,\n"
                                      f"PM {m.pm:.1f} deg at {m.w_gc:.3f} rad/s")
            axes[1, j].semilogx(W_LOOP, ph, color=c)
            # margins: GM at the phase crossover (from |L| up to 0 dB), PM at the gain
            # crossover (from -180 deg up to the phase)
            w_bar = m.w_pc * (0.93 if k == 0 else 1.07)        # side by side
            axes[0, j].plot([w_bar, w_bar], [-m.gm_db, 0.0], color=c, lw=4,
                            solid_capstyle="butt")
            axes[0, j].plot(m.w_gc, 0.0, "o", color=c, mec="k", mew=0.6)
            ph_gc = np.interp(math.log(m.w_gc), np.log(W_LOOP), ph)
            axes[1, j].plot([m.w_gc, m.w_gc], [-180.0, ph_gc], color=c, lw=2.5)
            axes[1, j].plot(m.w_pc, -180.0, "o", color=c, mec="k", mew=0.6)
        axes[0, j].axhline(0.0, color="k", lw=0.6)
        axes[1, j].axhline(-180.0, color="k", lw=0.6)
        axes[0, j].set_ylim(-120, 100)
        axes[1, j].set_ylim(-300, -60)
        axes[0, j].legend(loc="upper right")
        axes[0, j].set_title(f"{preset} preset, y0 = 0: L(z) = G(z) C(z)")
        axes[0, j].set_ylabel("|L| [dB]")
        axes[1, j].set_ylabel("phase of L [deg]")
        axes[1, j].set_xlabel("frequency w [rad/s] (up to pi/Ts)")
    fig.suptitle("Loop Bode diagrams with the margins marked (bars: GM at the phase crossover, "
                 "PM at the gain crossover)")
    fs.save(fig, "loop_bode", "Discrete loop L(z) Bode diagrams with gain and phase margins, "
                             "Table 4 and Table 6 gains, mid-stroke")


def _root_locus(fs):
    fig, axes = plt.subplots(1, 3, figsize=SIZES["wide"])
    kps = np.geomspace(0.1, 3e4, 400)
    lin = linear.linearize(_p("consistent"), 0.0)
    z = linear.kp_locus(lin, kps, 1e-5, 1e-4, TS)
    kp_hi = linear.stable_kp_range(lin, 1e-5, 1e-4, TS)[1]
    lk = np.repeat(np.log10(kps)[:, None], z.shape[1], axis=1)
    th = np.linspace(0, 2 * np.pi, 400)
    for a in axes:
        sc = a.scatter(z.real.ravel(), z.imag.ravel(), c=lk.ravel(), s=4, cmap="viridis")
        a.plot(np.cos(th), np.sin(th), "k", lw=0.6)
        a.set_xlabel("Re z [-]")
        a.set_ylabel("Im z [-]")
    # the gain sets' poles: large markers, each its own shape and fill, black edges (they sit
    # on the coloured locus)
    marks = {"Table 4": dict(marker="o", mfc="w"), "Table 6": dict(marker="s", mfc=PALETTE[1])}
    for gname, gains in GAINS.items():
        zz = linear.closed_loop_poles(lin, gains, TS)
        for a in axes:
            a.plot(zz.real, zz.imag, ls="none", ms=10, mec="k", mew=1.2, zorder=4,
                   label=f"{gname} (Kp {gains[0]:g} V/m)", **marks[gname])
    ze = linear.closed_loop_poles(lin, (kp_hi, 1e-5, 1e-4), TS)
    for a in axes:
        a.plot(ze.real, ze.imag, "P", ms=12, mfc=PALETTE[3], mec="k", mew=1.0, zorder=5,
               ls="none", label=f"stability edge Kp = {kp_hi:.0f} V/m")
    axes[0].set_aspect("equal", adjustable="box")
    axes[0].set_title("root locus in Kp (Ki, Kd of Table 4)")
    axes[1].set_xlim(0.85, 1.05)
    axes[1].set_ylim(-0.12, 0.12)
    axes[1].set_title("zoom: the resonant pair leaves the circle")
    axes[2].set_xlim(0.9990, 1.0002)
    axes[2].set_ylim(-6e-4, 6e-4)
    axes[2].xaxis.set_major_locator(MaxNLocator(4))
    axes[2].set_title("zoom at z = 1: the slow loop poles")
    plotting.legend_outside(fig, axes[0], ncol=3)
    fig.colorbar(sc, ax=axes, label="log10 Kp [log10 V/m]", pad=0.01, aspect=30)
    fig.suptitle("Closed-loop poles against Kp, consistent preset, y0 = 0, Ts = 1 ms")
    fs.save(fig, "root_locus", "Root locus in Kp (z-plane), consistent preset, mid-stroke")


def _kp_range(fs):
    ys = np.linspace(-0.09, 0.09, 19)
    fig, ax = plt.subplots(figsize=SIZES["single"])
    out = {}
    for preset, ls in zip(PRESETS, ("-", "--")):
        p = _p(preset)
        hi = np.array([linear.stable_kp_range(linear.linearize(p, y0), 1e-5, 1e-4, TS,
                                              rtol=1e-6)[1] for y0 in ys])
        ax.semilogy(ys * 1e3, hi, ls, marker="o", ms=3, label=f"{preset}: upper edge Kp_max")
        out[preset] = hi
    for gname, gains in GAINS.items():
        ax.axhline(gains[0], color="gray", lw=0.8, ls=":")
        ax.text(-90, gains[0] * 1.1, f"{gname} Kp = {gains[0]:g} V/m")
    ax.set_xlabel("slider position y0 [mm]")
    ax.set_ylabel("Kp [V/m]")
    ax.set_title("Stable Kp range (0, Kp_max) against y0 (Ki = 1e-5, Kd = 1e-4)")
    ax.legend(loc="center right")
    fs.save(fig, "kp_range", "Upper edge of the stable Kp range against y0, both presets")
    return ys, out


#: The line styles of nyquist.png: python-control's (nyquist.primary_style and mirror_style:
#: solid/dashed, and dash-dot/dotted where it scales |L| > max_curve_magnitude = 15 down),
#: the zooms' mirror curves dashed like python-control's.
NYQUIST_STYLES = {
    "w > 0": ct.config.defaults["nyquist.primary_style"][0],
    "w < 0": ct.config.defaults["nyquist.mirror_style"][0],
    f"w > 0, |L| > {ct.config.defaults['nyquist.max_curve_magnitude']:g} scaled":
        ct.config.defaults["nyquist.primary_style"][1],
    f"w < 0, |L| > {ct.config.defaults['nyquist.max_curve_magnitude']:g} scaled":
        ct.config.defaults["nyquist.mirror_style"][1],
}


def _nyquist(fs):
    fig, axes = plt.subplots(1, 3, figsize=SIZES["wide"])
    lin = linear.linearize(_p("consistent"), 0.0)
    counts = {}
    for k, (gname, gains) in enumerate(GAINS.items()):
        Lz = linear.loop_transfer(lin, gains, TS)
        # python-control's contour, indented around the two poles at z = 1 (plant integrator
        # and PID). Its check warns that the slow closed-loop pole near the PID zero (1.3e-3
        # rad/s) is inside the indentation; the count is checked against the closed-loop poles
        # below instead.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            resp = ct.nyquist_response(Lz, indent_radius=1e-2, warn_encirclements=False)
        # the contour near the poles at z = 1 is ill-conditioned: the drawn curves are rounded
        # (the plotted kind of analysis._common), so the PNG is the same on every BLAS kernel
        resp.response = rounded(np.asarray(resp.response), PLOT_DIGITS)
        z_cl = linear.closed_loop_poles(lin, gains, TS)
        unstable_cl = int(np.sum(np.abs(z_cl) >= 1))
        counts[gname] = (resp.count, unstable_cl)
        resp.plot(ax=axes[0], color=f"C{k}", label=f"{gname}: N = {resp.count}, "
                                                   f"Z = {unstable_cl}")
        if axes[0].get_legend() is not None:      # python-control's own: the figure has one
            axes[0].get_legend().remove()
        fr = ct.frequency_response(Lz, W_LOOP)
        Lc = rounded(fr.complex, PLOT_DIGITS)
        m = _margins("consistent", 0.0, gname)
        Lgc = rounded(complex(ct.frequency_response(Lz, [m.w_gc]).complex.ravel()[0]),
                      PLOT_DIGITS)
        axes[1].plot(Lc.real, Lc.imag, color=f"C{k}")
        axes[1].plot([-1, 0, Lgc.real], [0, 0, Lgc.imag], "o-", color=f"C{k}", lw=1.0, ms=5,
                     mec="k", mew=0.5,
                     label=f"{gname}: |L| = 1 at {m.w_gc:.3f} rad/s, PM = {m.pm:.1f} deg")
        axes[1].plot(Lc.real, -Lc.imag, color=f"C{k}", ls=NYQUIST_STYLES["w < 0"])
        axes[2].plot(Lc.real, Lc.imag, color=f"C{k}")
        axes[2].plot(Lc.real, -Lc.imag, color=f"C{k}", ls=NYQUIST_STYLES["w < 0"])
        axes[2].plot(-1.0 / m.gm, 0.0, "o", color=f"C{k}", ms=7, mec="k", mew=0.5,
                     label=f"{gname}: -1/GM = {-1 / m.gm:.4f}")
    axes[0].set_title("python-control Nyquist (large arcs scaled)")
    axes[0].set_xlabel("Re L [-]")
    axes[0].set_ylabel("Im L [-]")
    th = np.linspace(0, 2 * np.pi, 300)
    axes[1].plot(np.cos(th), np.sin(th), "k", lw=0.5)
    axes[1].plot(-1, 0, "r+", ms=12, mew=2)
    axes[1].set_xlim(-2.5, 1.5)
    axes[1].set_ylim(-2, 2)
    axes[1].set_title("near -1 (unit circle): phase margin")
    axes[2].set_xlim(-0.012, 0.004)
    axes[2].set_ylim(-0.008, 0.008)
    axes[2].xaxis.set_major_locator(MaxNLocator(4))
    axes[2].set_title("near the origin: gain margin")
    for a in axes[1:]:
        a.set_xlabel("Re L [-]")
        a.set_ylabel("Im L [-]")
    # one legend below: a row per gain set (the count, the phase margin, the gain margin)
    plotting.legend_outside(fig, ncol=3)
    # and the line styles inside the left panel's loop (python-control's: the arcs beyond
    # |L| = 15 drawn scaled; the zooms draw only unscaled curves)
    axes[0].legend(handles=[Line2D([], [], color="k", ls=ls, lw=1.2, label=lab)
                            for lab, ls in NYQUIST_STYLES.items()],
                   loc="center", fontsize="small", title="line styles",
                   title_fontsize="small")
    fig.suptitle("Nyquist diagram of L(z) at mid-stroke, consistent preset "
                 "(solid: w > 0, dashed: w < 0)")
    fs.save(fig, "nyquist", "Nyquist diagrams of the Table 4 and Table 6 loops, consistent "
                           "preset, mid-stroke, with zooms at -1 and at the origin")
    return counts


def _linear_steps(fs):
    fig, axes = plt.subplots(1, 2, figsize=SIZES["wide"])
    for j, preset in enumerate(PRESETS):
        lin = linear.linearize(_p(preset), 0.0)
        for k, (gname, gains) in enumerate(GAINS.items()):
            t, y, _ = linear.linear_step(lin, gains, 0.001, 30.0, TS)
            axes[j].plot(t, y * 1e3, color=f"C{k}", label=f"{gname} (Kp {gains[0]:g})")
        axes[j].axhline(1.0, color="k", lw=0.6, ls=":")
        axes[j].set_title(f"{preset} preset, y0 = 0: linear closed loop, 1 mm step")
        axes[j].set_xlabel("time t [s]")
        axes[j].set_ylabel("position y [mm]")
        axes[j].legend(loc="lower right")
    fig.suptitle("Linear closed-loop step responses (ZOH plant, incremental PID, Ts = 1 ms)")
    fs.save(fig, "linear_step", "Linear closed-loop 1 mm step responses, Table 4 and Table 6 "
                               "gains, both presets")


VALIDATION = (("consistent", lambda: _p("consistent")),
              ("paper", lambda: _p("paper")),
              ("consistent, viscous friction only", lambda: linear.viscous_only(_p("consistent"))))


def stick_holds(t, stuck):
    """The holds of a stuck mask after the start (the rest before the step left out):
    (count, mean length [s], first start [s])."""
    st = np.asarray(stuck, dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], st.astype(np.int8), [0]))))
    starts, ends = edges[::2], edges[1::2]
    if len(starts) > 1 and starts[0] == 0:      # the rest before the step: not a hold
        starts, ends = starts[1:], ends[1:]
    dt = float(t[1] - t[0])
    return len(starts), float(np.mean(ends - starts)) * dt, float(t[starts[0]])


def stick_holds_text(t, stuck, dev, fs_max) -> str:
    n, mean, first = stick_holds(t, stuck)
    return (f"stick: {n} holds of {mean * 1e3:.0f} ms on average from {first:.1f} s\n"
            f"(static friction {fs_max * 1e3:g} mN), within "
            f"{np.max(np.abs(dev[np.asarray(stuck, bool)])) * 1e6:.1f} um of the linear model")


def _validation(fs):
    steps = (0.001, 0.005)
    fig, axes = plt.subplots(len(VALIDATION), 2, figsize=SIZES["grid"], sharex=True)
    table = []
    for i, (label, make) in enumerate(VALIDATION):
        p = make()
        for j, dy in enumerate(steps):
            c = linear.compare_step(p, 0.0, dy, GAINS["Table 4"], t_end=30.0, Ts=TS)
            ax = axes[i, j]
            ax.plot(c.t, c.r * 1e3, "k:", lw=0.8, label="reference")
            ax.plot(c.t, c.y_linear * 1e3, "C0", label="linear")
            ax.plot(c.t, c.y_nonlinear * 1e3, "C3", label="nonlinear")
            stuck = c.mode == wb.model.STICK
            if stuck.any():
                ax.fill_between(c.t, 0, dy * 1e3 * 1.05, where=stuck, color="0.85", lw=0,
                                label="nonlinear model in the stick mode")
            if stuck.any() and p.Fsfmax < 0.01:
                # viscous only: the stick mode is real (the slider slows through the tiny
                # band Dv and holds until its 1 mN static friction breaks), but short
                ax.text(0.98, 0.18, stick_holds_text(c.t, stuck, c.y_linear - c.y_nonlinear,
                                                     p.Fsfmax),
                        transform=ax.transAxes, ha="right", fontsize="small")
            fr = c.mode_fractions()
            ax.set_title(f"{label}: {dy * 1e3:g} mm step, NRMS = {c.nrms:.3f}",
                         fontsize="medium")
            ax.text(0.98, 0.05, f"stick {fr['stick']:.0%}, band {fr['band']:.0%}, "
                    f"slip {fr['slip']:.0%}", transform=ax.transAxes, ha="right")
            ax.set_ylabel("position y [mm]")
            table.append(dict(case=label, dy=dy, nrms=c.nrms, **fr))
    for a in axes[-1]:
        a.set_xlabel("time t [s]")
    plotting.legend_outside(fig, axes[0, 0])
    fig.suptitle("Small steps from rest at y0 = 0 (Table 4 PID): nonlinear model against the "
                 "linear model")
    fs.save(fig, "validation_steps", "Nonlinear vs linear closed loop, 1 mm and 5 mm steps, with "
                                    "stiction (consistent, paper) and with viscous friction only")
    return table


def _kink(fs):
    p = linear.viscous_only(_p("consistent"))
    op = wb.operating_point(p, 0.0)
    op_r = wb.operating_point(p, 0.0, "reverse")
    fig, axes = plt.subplots(2, 1, figsize=SIZES["tall"], sharex=True)
    out = {}
    for k, dy in enumerate((-0.003, -0.005)):
        c = linear.compare_step(p, 0.0, dy, GAINS["Table 4"], t_end=30.0, Ts=TS)
        lin_label = f"linear, {dy * 1e3:g} mm step"
        nl_label = f"nonlinear, {dy * 1e3:g} mm step (NRMS {c.nrms:.2f})"
        axes[0].plot(c.t, c.y_linear * 1e3, f"C{k}", ls="--", label=lin_label)
        axes[0].plot(c.t, c.y_nonlinear * 1e3, f"C{k}", label=nl_label)
        axes[1].plot(c.t, c.u_linear, f"C{k}", ls="--", label=lin_label)
        axes[1].plot(c.t, c.u_nonlinear, f"C{k}", label=nl_label)
        out[dy] = c.nrms
    axes[1].axhline(U_CENTRE, color="k", lw=0.8, label="valve centre 5 V")
    axes[1].axhline(op.u, color="C2", lw=1.2, ls=":", label=f"forward rest {op.u:.4f} V")
    axes[1].axhline(op_r.u, color="C4", lw=1.2, ls=":", label=f"reverse rest {op_r.u:.4f} V")
    axes[0].set_ylabel("position y [mm]")
    axes[1].set_ylabel("command u [V]")
    axes[1].set_xlabel("time t [s]")
    plotting.legend_outside(fig, ncol=2)
    fig.suptitle(f"The kink at 5 V: negative steps from the forward rest point (Table 4, "
                 f"viscous friction only);\nbeyond {linear.kink_error(op, 8) * 1e3:.1f} mm the "
                 f"valve crosses to the reverse side and the slider runs the wrong way")
    fs.save(fig, "kink", "The kink at u = 5 V: negative steps from the forward rest point, "
                        "nonlinear vs linear")
    return out


def write_structure(fs) -> dict:
    """The plant's structure at mid-stroke, both presets, into ``structure.json``; returns
    it. Poles and zeros by the poles kind of analysis._common (1e-9 of the largest)."""
    structure = {}
    for preset in PRESETS:
        st = linear.structure(linear.linearize(_p(preset), 0.0))
        scale = float(np.abs(st.poles).max())
        pz = {k: poles(np.atleast_1d(v), scale) for k, v in (
            ("poles", st.poles), ("zeros", st.zeros), ("pressure_pole", st.pressure_pole),
            ("pressure_zero", st.pressure_zero))}
        structure[preset] = dict(omega_n=st.omega_n, omega_n_estimate=st.omega_n_estimate,
                                 omega_n_error=st.omega_n_error, zeta=st.zeta,
                                 velocity_gain=st.velocity_gain,
                                 pressure_pole=pz["pressure_pole"][0].real,
                                 pressure_zero=pz["pressure_zero"][0].real,
                                 poles=[[z.real, z.imag] for z in pz["poles"]],
                                 zeros=[[z.real, z.imag] for z in pz["zeros"]])
    fs.json("structure", structure)
    return structure


def write_margins(fs, rows) -> None:
    """The rows of :func:`margins_rows` into ``margins.csv``."""
    cols = {k: [r[k] for r in rows] for k in ("kp", "ki", "kd", "y0", "gm", "gm_db", "w_pc",
                                               "pm", "w_gc", "sm", "w_sm", "max_pole",
                                               "kp_max")}
    cols = {"paper_preset": [1.0 if r["preset"] == "paper" else 0.0 for r in rows], **cols}
    # the frequency of the flat minimum of |1 + L| (scipy's minimize_scalar inside
    # python-control) is located, not computed: the located kind of analysis._common
    cols["w_sm"] = rounded(np.array(cols["w_sm"]), LOCATED_DIGITS)
    fs.csv("margins", cols, header="Margins of L(z) = G(z) C(z), Ts = 1 ms, forward side at rest\n"
           "paper_preset: 0 consistent, 1 paper; kp, ki, kd [V/m]; y0 [m]; gm [-], gm_db [dB]; "
           "w_pc, w_gc, w_sm [rad/s]; pm [deg]; sm [-]; max_pole = largest closed-loop |z| [-];\n"
           "kp_max [V/m] = upper edge of the stable Kp range (Ki, Kd held; lower edge 0)")


def build(fs) -> None:
    """Build the frequency-analysis figure set into ``fs``."""
    _MARGINS.clear()
    structure = write_structure(fs)
    rows = margins_rows()
    write_margins(fs, rows)
    table_md = _markdown_table(rows)

    _plant_bode(fs)
    _sweeps(fs)
    _pole_map(fs)
    _loop_bode(fs)
    _root_locus(fs)
    ys, kp_hi = _kp_range(fs)
    fs.csv("kp_range", {"y0": ys, **{f"kp_max_{k}": v for k, v in kp_hi.items()}},
           header="upper edge of the stable Kp range [V/m] against y0 [m] (Ki 1e-5, Kd 1e-4)")
    counts = _nyquist(fs)
    _linear_steps(fs)
    val = _validation(fs)
    kink = _kink(fs)

    mid = {(r["preset"], r["gains"]): r for r in rows if r["y0"] == 0.0}
    for preset in PRESETS:
        for gname in GAINS:
            r = mid[(preset, gname)]
            key = f"{preset}_{gname.replace(' ', '').lower()}_mid"
            fs.numbers[key] = dict(gm_db=round(r["gm_db"], 2), w_pc=round(r["w_pc"], 2),
                                   pm_deg=round(r["pm"], 2), w_gc=round(r["w_gc"], 4),
                                   max_pole=r["max_pole"])
        fs.numbers[f"{preset}_stable_kp_mid"] = [0.0, round(mid[(preset, 'Table 4')]["kp_max"], 1)]
        fs.numbers[f"{preset}_stable_kp_max_range_over_y0"] = [
            round(float(kp_hi[preset].min()), 1), round(float(kp_hi[preset].max()), 1)]
        s = structure[preset]
        fs.numbers[f"{preset}_omega_n_mid"] = dict(
            numeric=round(s["omega_n"], 3), estimate=round(s["omega_n_estimate"], 3),
            rel_diff=float(f"{s['omega_n_error']:.3g}"), zeta=round(s["zeta"], 4),
            velocity_gain_mm_s_per_V=round(s["velocity_gain"] * 1e3, 3))
    fs.numbers["validation_nrms"] = {f"{v['case']}, {v['dy'] * 1e3:g} mm": round(v["nrms"], 4)
                                     for v in val}
    fs.numbers["kink_nrms"] = {f"{dy * 1e3:g} mm": round(n, 3) for dy, n in kink.items()}
    fs.numbers["nyquist_counts"] = {g: dict(N=n, Z=z) for g, (n, z) in counts.items()}

    c4 = mid[("consistent", "Table 4")]
    pc = _p("consistent")
    y_end = max(POSITIONS)
    wn_end = linear.structure(linear.linearize(pc, y_end)).omega_n
    dp_break = pc.Fsfmax / pc.A                         # [Pa] to break away from rest
    require("frequency", fs.numbers["validation_nrms"]["consistent, 1 mm"] > 0.5,
            "a 1 mm step never breaks away: the linear model is wrong by the whole step")
    fs.sections += [
        f"## Margins table\n\nForward side at rest, Ts = {TS * 1e3:g} ms; `margins.csv` holds "
        "the same "
        "numbers. The lower edge of the stable Kp range is 0 everywhere: with Ki and Kd held the "
        "loop is (barely) stable at Kp = 0, its slowest mode then having a time constant of "
        "hours.\n\n" + table_md,
        "## What the numbers say\n\n"
        f"- Table 4 at mid-stroke (consistent preset): gain margin {c4['gm_db']:.1f} dB at "
        f"{c4['w_pc']:.1f} rad/s (the pneumatic resonance), phase margin {c4['pm']:.1f} deg at "
        f"{c4['w_gc']:.3f} rad/s; stable for 0 < Kp < {c4['kp_max']:.0f} V/m. The loop is "
        "Kp Kv / s around crossover, so it is very slow (time constant 1/(Kp Kv) = "
        f"{1 / (GAINS['Table 4'][0] * structure['consistent']['velocity_gain']):.1f} s) and "
        "very robust.\n"
        "- The plant is an integrator, a pneumatic spring-mass pair and a slow mean-pressure "
        "pole that a zero nearly cancels. The pair is slowest at mid-stroke (wn = "
        f"{structure['consistent']['omega_n']:.1f} rad/s, {wn_end:.0f} rad/s at "
        f"+/-{y_end * 1e3:.0f} mm) and least "
        "damped at the stroke ends; heavier loads make it slower and less damped "
        "(wn ~ 1/sqrt(m), zeta ~ 1/sqrt(m)); a higher supply makes it faster and less damped. "
        f"Damping: zeta = {structure['consistent']['zeta']:.2f} (consistent: friction 10x the "
        f"printed) against {structure['paper']['zeta']:.3f} (paper, lightly damped). The "
        "DC flow gain is independent of y0 (the valve flows are). The closed-form "
        "wn = sqrt(kappa A^2 (Pa/Va + Pb/Vb) / m) is within "
        f"{abs(structure['consistent']['omega_n_error']) * 100:.3f} % of the numeric value; "
        "the rest is the valve's pressure-flow slopes ca, cb (dPa'/dPa = -ca) coupling with the "
        "viscous friction and the slow pressure pole p: wn^2 = est^2 + (beta/m)(ca + cb) + "
        "ca cb - 2 zeta wn |p|, exactly.\n"
        "- Friction decides whether the linear model means anything: with the consistent "
        f"preset a 1 mm step never breaks away ({pc.Fsfmax:.1f} N of static friction needs "
        f"{dp_break / 1e3:.0f} kPa of pressure difference) and the linear model is wrong by "
        "the whole step (NRMS "
        f"{fs.numbers['validation_nrms']['consistent, 1 mm']:.2f}); with viscous friction "
        "only, nonlinear and linear agree to "
        f"{fs.numbers['validation_nrms']['consistent, viscous friction only, 1 mm']:.4f} "
        "(1 mm) and "
        f"{fs.numbers['validation_nrms']['consistent, viscous friction only, 5 mm']:.4f} (5 mm).\n"
        "- The valve kink at 5 V bounds the linear model too: from the forward rest point a "
        f"negative step beyond {abs(linear.kink_error(wb.operating_point(), 8)) * 1e3:.1f} mm "
        "(Table 4) puts the valve on the reverse side, where just below 5 V the slider moves "
        "*forward*; the loop then settles at the reverse rest command, on the wrong side.",
    ]
