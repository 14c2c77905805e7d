"""How the lessons show a result (:mod:`workbench.interactive`): on a matplotlib figure,
and in one line.

:func:`draw_response`, :func:`draw_bode` and :func:`draw_design` draw the results of
:func:`~workbench.interactive.responses.closed_loop_response`,
:func:`~workbench.interactive.responses.loop_analysis` and
:func:`~workbench.interactive.responses.design_response` on a figure (or its axes);
:func:`response_text`, :func:`margins_text` and :func:`design_text` say them in one line.
matplotlib is imported only when something is drawn.
"""
from __future__ import annotations

import math

import numpy as np

from workbench.linear.loop import gm_cell, gm_phrase
from workbench.model.valve import U_CENTRE
from workbench.plotting import PALETTE, style

from .responses import ClosedLoopResponse, DesignResponse, LoopAnalysis

#: Colours of the margin bars in :func:`draw_bode` (the house palette's vermillion and
#: bluish green: told apart with every common colour-vision deficiency).
GM_COLOR, PM_COLOR = PALETTE[3], PALETTE[2]

__all__ = ["draw_response", "draw_bode", "draw_design", "response_text", "margins_text",
           "design_text", "GM_COLOR", "PM_COLOR"]


def _two_axes(target, sharex=True):
    """Two stacked axes: from a Figure (cleared) or a pair of Axes."""
    from matplotlib.figure import Figure

    if isinstance(target, Figure):
        target.clear()
        return target.subplots(2, 1, sharex=sharex)
    try:
        ax0, ax1 = target
    except (TypeError, ValueError):
        raise TypeError("fig must be a matplotlib Figure or a pair of Axes, got "
                        f"{type(target).__name__}") from None
    return ax0, ax1


def _gains_label(pid) -> str:
    return f"Kp = {pid.kp:.3g}, Ki = {pid.ki:.2g}, Kd = {pid.kd:.2g} V/m"


def draw_response(fig, response: ClosedLoopResponse):
    """Position (with the reference) and valve command against time, in the house style
    (:func:`workbench.plotting.style`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure or (Axes, Axes)
        A figure (cleared, then two stacked panels are made on it) or the two axes to draw on.
    response : ClosedLoopResponse
        From :func:`closed_loop_response`.

    Returns
    -------
    (Axes, Axes)
        Position [mm] and command [V] panels, time [s] on the x axes.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from workbench import interactive
    >>> ax_y, ax_u = interactive.draw_response(Figure(),
    ...                                        interactive.closed_loop_response(t_end=1.0))
    >>> ax_y.get_ylabel(), ax_u.get_ylabel(), ax_u.get_xlabel()
    ('position y [mm]', 'valve command u [V]', 'time t [s]')
    """
    res = response.result
    with style():
        ax_y, ax_u = _two_axes(fig)
        ax_y.plot(res.t, res.r * 1e3, "k--", lw=1, label="reference r")
        ax_y.plot(res.t, res.y * 1e3, color=PALETTE[0], label="position y")
        ax_y.set_ylabel("position y [mm]")
        ax_y.set_title(f"{_gains_label(response.pid)}: IAE = {response.iae:.3f} m s, "
                       f"final error {response.final_error * 1e3:+.1f} mm", fontsize="medium")
        ax_y.legend(loc="best")
        ax_u.plot(res.t, res.u, color=PALETTE[1], label="command u")
        ax_u.axhline(U_CENTRE, color="k", lw=0.6, ls=":", label="valve centre 5 V")
        ax_u.set_ylabel("valve command u [V]")
        ax_u.set_xlabel("time t [s]")
        ax_u.legend(loc="best")
    return ax_y, ax_u


def draw_bode(fig, analysis: LoopAnalysis):
    """Bode diagram of the discrete loop with the margins marked.

    The gain margin is drawn as a vermillion bar at the phase crossover (from |L| to 0 dB),
    the phase margin as a blue-green bar at the gain crossover (from the -180 deg line to the
    phase), and the pneumatic resonance omega_n as a dotted line; in the house style
    (:func:`workbench.plotting.style`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure or (Axes, Axes)
        A figure (cleared, then two stacked panels are made on it) or the two axes to draw on.
    analysis : LoopAnalysis
        From :func:`loop_analysis`.

    Returns
    -------
    (Axes, Axes)
        Magnitude [dB] and phase [deg] panels, frequency [rad/s] on a log x axis.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from workbench import interactive
    >>> ax_m, ax_p = interactive.draw_bode(Figure(), interactive.loop_analysis())
    >>> ax_m.get_ylabel(), ax_p.get_ylabel(), ax_p.get_xlabel()
    ('magnitude |L| [dB]', 'phase of L [deg]', 'frequency ω [rad/s]')
    """
    a, m = analysis, analysis.margins
    with style():
        ax_m, ax_p = _two_axes(fig)
        ax_m.semilogx(a.omega, a.magnitude_db, color=PALETTE[0], label=r"$|L(e^{j\omega T_s})|$")
        ax_m.axhline(0.0, color="k", lw=0.6)
        ax_p.semilogx(a.omega, a.phase_deg, color=PALETTE[0])
        if math.isfinite(m.gm_db) and math.isfinite(m.w_pc):
            ax_m.plot([m.w_pc, m.w_pc], [-m.gm_db, 0.0], color=GM_COLOR, lw=3,
                      label=gm_phrase(m.gm_db, m.w_pc))
        if math.isfinite(m.pm) and math.isfinite(m.w_gc):
            ph_gc = float(np.interp(math.log(m.w_gc), np.log(a.omega), a.phase_deg))
            ref = ph_gc - m.pm                  # the -180 deg line (mod 360) of the unwrapping
            ax_p.axhline(ref, color="k", lw=0.6)
            ax_p.plot([m.w_gc, m.w_gc], [ref, ph_gc], color=PM_COLOR, lw=3,
                      label=f"phase margin {m.pm:.1f} deg at {m.w_gc:.3g} rad/s")
            ax_m.plot([m.w_gc], [0.0], "o", color=PM_COLOR, mec="k", mew=0.6, ms=6,
                      label=f"gain crossover {m.w_gc:.3g} rad/s")
        if math.isfinite(a.omega_n):
            for ax in (ax_m, ax_p):
                ax.axvline(a.omega_n, color="0.35", lw=1, ls=":")
            ax_m.plot([], [], color="0.35", lw=1, ls=":",
                      label=f"pneumatic resonance ω_n = {a.omega_n:.1f} rad/s")
        verdict = "stable" if a.stable else "UNSTABLE"
        ax_m.set_title(f"Loop L(z) = G(z) C(z) at y0 = {a.op.y0 * 1e3:+.0f} mm, "
                       f"{_gains_label(a.pid)}: {verdict}", fontsize="medium")
        ax_m.set_ylabel("magnitude |L| [dB]")
        ax_p.set_ylabel("phase of L [deg]")
        ax_p.set_xlabel("frequency ω [rad/s]")
        ax_m.legend(loc="lower left")
        if ax_p.get_legend_handles_labels()[0]:
            ax_p.legend(loc="lower left")
    return ax_m, ax_p


def _design_axes(target):
    """Four axes: position and command (left, stacked), GM and PM (right), from a Figure
    (cleared) or a sequence of four Axes."""
    from matplotlib.figure import Figure

    if isinstance(target, Figure):
        target.clear()
        gs = target.add_gridspec(2, 2, width_ratios=(3.0, 1.25), wspace=0.32, hspace=0.15)
        ax_y = target.add_subplot(gs[0, 0])
        ax_u = target.add_subplot(gs[1, 0], sharex=ax_y)
        ax_gm = target.add_subplot(gs[0, 1])
        ax_pm = target.add_subplot(gs[1, 1], sharex=ax_gm)
        return ax_y, ax_u, ax_gm, ax_pm
    try:
        ax_y, ax_u, ax_gm, ax_pm = target
    except (TypeError, ValueError):
        raise TypeError("fig must be a matplotlib Figure or four Axes, got "
                        f"{type(target).__name__}") from None
    return ax_y, ax_u, ax_gm, ax_pm


def _pid_label(pid) -> str:
    return (f"Kp = {pid.kp:.4g} V/m, Ki = {pid.ki:.3g} V/(m s), Kd = {pid.kd:.3g} V s/m, "
            f"Tf = {pid.tf * 1e3:.2g} ms")


def draw_design(fig, response: DesignResponse):
    """The run (position with the reference, valve command) and the frozen-gain margins.

    The margins are bars, one per rest position: the gain margin |GM| [dB] against the 6 dB
    line and the phase margin [deg] against the 45 deg line (dashed); a bar is green where it
    meets the line and red where it misses it. A loop without a phase crossover (infinite gain
    margin) or without a gain crossover is marked by a text in place of its bar.

    Parameters
    ----------
    fig : matplotlib.figure.Figure or (Axes, Axes, Axes, Axes)
        A figure (cleared, then the four panels are made on it) or the four axes to draw on:
        position, command, gain margin, phase margin.
    response : DesignResponse
        From :func:`design_response`.

    Returns
    -------
    (Axes, Axes, Axes, Axes)
        Position [mm] and command [V] against time [s]; gain margin [dB] and phase margin
        [deg] against the rest position [mm].

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> from workbench import interactive
    >>> axs = interactive.draw_design(Figure(), interactive.design_response(t_end=3.0))
    >>> [ax.get_ylabel() for ax in axs]
    ['position y [mm]', 'valve command u [V]', 'gain margin |GM| [dB]', 'phase margin [deg]']
    """
    from workbench.design.loop import GM_MIN_DB, PM_MIN_DEG

    res, la = response.result, response.analysis
    ax_y, ax_u, ax_gm, ax_pm = _design_axes(fig)
    ax_y.plot(res.t, res.r * 1e3, "k--", lw=1, label="reference r")
    ax_y.plot(res.t, res.y * 1e3, color="C0", label="position y")
    ax_y.set_ylabel("position y [mm]")
    ax_y.set_title(_pid_label(response.pid), fontsize="medium")
    ax_y.legend(loc="best", fontsize="small")
    ax_u.plot(res.t, res.u, color="C1", label="command u")
    ax_u.axhline(U_CENTRE, color="k", lw=0.6, ls=":", label="valve centre 5 V")
    ax_u.set_ylabel("valve command u [V]")
    ax_u.set_xlabel("time t [s]")
    ax_u.legend(loc="best", fontsize="small")
    x = np.arange(len(la.y0))
    labels = [f"{y * 1e3:+.0f}" if y else "0" for y in la.y0]
    for ax, values, line, what in ((ax_gm, [abs(g) for g in la.gm_db], GM_MIN_DB, "GM"),
                                   (ax_pm, list(la.pm), PM_MIN_DEG, "PM")):
        finite = [v if math.isfinite(v) else 0.0 for v in values]
        colors = ["C2" if v >= line else "C3" for v in values]     # inf meets, nan misses
        ax.bar(x, finite, width=0.6, color=colors)
        ax.axhline(line, color="k", lw=0.8, ls="--")
        top = max([line * 1.5] + [v * 1.15 for v in finite])
        ax.set_ylim(min([0.0] + [v * 1.15 for v in finite]), top)
        for xi, v in zip(x, values):
            if not math.isfinite(v):
                text = "∞ (no phase\ncrossover)" if what == "GM" else "no gain\ncrossover"
                ax.text(xi, top * 0.5, text, ha="center", va="center", fontsize="x-small")
        ax.set_xticks(x, labels)
    ax_gm.set_ylabel("gain margin |GM| [dB]")
    ax_gm.set_title(f"frozen-gain margins (dashed: {GM_MIN_DB:g} dB, {PM_MIN_DEG:g} deg)",
                    fontsize="small")
    ax_pm.set_ylabel("phase margin [deg]")
    ax_pm.set_xlabel("rest position y0 [mm]")
    for ax in (ax_y, ax_u, ax_gm, ax_pm):
        ax.grid(True, alpha=0.3)
    return ax_y, ax_u, ax_gm, ax_pm


def response_text(response: ClosedLoopResponse) -> str:
    """One line on a run: IAE [m s], final and largest error [mm], command range [V].

    Examples
    --------
    >>> from workbench import interactive
    >>> interactive.response_text(interactive.closed_loop_response(t_end=4.0)).split(", ")[:2]
    ['IAE = 0.331 m s', 'final error +64.0 mm']
    """
    u = response.result.u
    return (f"IAE = {response.iae:.3f} m s, final error {response.final_error * 1e3:+.1f} mm, "
            f"largest error {response.max_abs_error * 1e3:.1f} mm, command "
            f"{float(u.min()):.2f} to {float(u.max()):.2f} V")


def margins_text(analysis: LoopAnalysis) -> str:
    """One line on the loop: gain margin [dB], phase margin [deg], crossovers [rad/s],
    resonance [rad/s], stability (largest closed-loop pole magnitude [-]).

    Examples
    --------
    >>> from workbench import interactive
    >>> interactive.margins_text(interactive.loop_analysis())[:55]
    'gain margin 54.0 dB at 107.9 rad/s, phase margin 89.7 d'
    """
    m = analysis.margins
    gm = gm_phrase(m.gm_db, m.w_pc)
    pm = (f"phase margin {m.pm:.1f} deg at {m.w_gc:.3g} rad/s" if math.isfinite(m.w_gc)
          else "no gain crossover")
    verdict = "stable" if analysis.stable else "UNSTABLE"
    return (f"{gm}, {pm}; pneumatic resonance {analysis.omega_n:.1f} rad/s; closed loop "
            f"{verdict} (largest |z| = {m.max_pole:.10g})")


def design_text(response: DesignResponse) -> str:
    """One line on a designed loop: IAE [mm s], the worst rise time [s], overshoot [mm] and
    error from 1 s after an edge [mm], and the frozen-gain margins [dB], [deg] per rest
    position with the verdict of the criterion GM >= 6 dB, PM >= 45 deg.

    Examples
    --------
    >>> from workbench import interactive
    >>> interactive.design_text(interactive.design_response()).split("; ")[1][:38]
    'GM 9.1 / 8.8 / 8.2 dB, PM 84.6 / 74.4 '
    """
    la = response.analysis

    def fmt(x, scale=1.0, nd=3):
        return "none" if math.isnan(x) else ("never" if math.isinf(x) else
                                              f"{x * scale:.{nd}f}")

    run = (f"IAE = {response.iae * 1e3:.1f} mm s, rise {fmt(response.rise_time)} s, "
           f"overshoot {fmt(response.overshoot, 1e3, 2)} mm, |e| from 1 s after an edge "
           f"{fmt(response.error_after, 1e3, 3)} mm")
    gm = " / ".join(gm_cell(g) for g in la.gm_db)
    pm = " / ".join("none" if math.isnan(p) else f"{p:.1f}" for p in la.pm)
    where = " / ".join(f"{y * 1e3:+.0f}" if y else "0" for y in la.y0)
    verdict = "meets" if response.meets else "MISSES"
    return (f"{run}; GM {gm} dB, PM {pm} deg at {where} mm: {verdict} GM >= 6 dB, "
            f"PM >= 45 deg{'' if la.stable else ' (UNSTABLE)'}")

