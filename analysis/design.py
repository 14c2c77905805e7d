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
"""
from __future__ import annotations

import functools
import math

import numpy as np
from matplotlib.lines import Line2D

import workbench as wb
from workbench import metrics, plotting
from workbench.design import loop_analysis
from workbench.design.benchmark import BANDS, NOISY_BAND, SINE_WINDOW, TARGETS, benchmark, targets
from workbench.linear.loop import gm_cell
from workbench.model.valve import U_MAX
from workbench.plotting import PALETTE

from ._common import SIZES, md_table as _md, plt, require, thin

TITLE = "Designed controllers against the paper's: pulse and sine, both presets, ideal and noisy"

PRESETS = ("consistent", "paper")
T_END = 40.0
SEED = 0
#: The edge shown in the zooms [s].
ZOOM_EDGE = 22.0


@functools.lru_cache(maxsize=None)
def _lqr_gains():
    return wb.StateFeedback.lqr().gains          # designed once, on the consistent preset


CONTROLLERS = {
    "pid4": lambda p, ref: wb.IncrementalPID.table4(),
    "rbf": lambda p, ref: wb.RBFTunedPID.table5() if ref == "pulse" else wb.RBFTunedPID.table6(),
    "pid": lambda p, ref: wb.PositionalPID.tuned(),
    "lqr": lambda p, ref: wb.StateFeedback(*_lqr_gains(), params=p),
    "cascade": lambda p, ref: wb.ForceCascade.tuned(params=p),
    "smc": lambda p, ref: wb.SlidingMode(params=p),
}
LABELS = {
    "pid4": "incremental PID, Table 4",
    "rbf": "RBF-tuned PID, Table 5 / 6",
    "pid": "positional PID, tuned",
    "lqr": "PVA+I state feedback, LQR",
    "cascade": "force cascade, tuned",
    "smc": "sliding mode",
}
#: The house palette (Okabe-Ito): the paper's controllers grey and orange, the designs blue,
#: purple, vermillion, green.
COLORS = dict(pid4=PALETTE[7], rbf=PALETTE[1], pid=PALETTE[0], lqr=PALETTE[4],
              cascade=PALETTE[3], smc=PALETTE[2])
#: The designs the issue's targets are about (the research's best two).
BEST = ("cascade", "smc")
DESIGNED = ("pid", "lqr", "cascade", "smc")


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
    for n in CONTROLLERS:
        r = bench.row(n, preset, "pulse", sensor)
        rows.append([LABELS[n], _f(r["iae"], 1e3, 1),
                     _per_edge(bench, n, preset, sensor, "rise_time")]
                    + [_stays(bench, n, preset, sensor, b) for b in shown]
                    + ["yes" if r[f"stays_{lab}"] else "NO",
                       _f(r["max_abs_error_after"], 1e3, 4), _f(r["ss_error"], 1e3, 4),
                       _f(r["overshoot"], 1e3, 3), _f(r["endstop_time"], 1, 3),
                       "yes" if r["touches_stop"] else "no", f"{r['tv']:.0f}"])
    head = (["controller", "IAE [mm s]", "rise 10-90 % per edge [s]"]
            + [f"to {b * 1e3:g} mm per edge [s]" for b in shown]
            + [f"stays within {band * 1e3:g} mm from 1 s?", "worst abs(e) from 1 s [mm]",
               "ss error, worst [mm]", "overshoot, worst [mm]", "end-stop contact [s]",
               "touches a stop?", "valve TV [V]"])
    return _md(head, rows)


def _sine_table(bench, preset, sensor):
    rows = []
    for n in CONTROLLERS:
        r = bench.row(n, preset, "sine", sensor)
        rows.append([LABELS[n], _f(r["iae"], 1e3, 1), _f(r["max_abs_error_p2"], 1e3, 3),
                     _f(r["rms_p2"], 1e3, 3), _f(r["endstop_time"], 1, 3),
                     "yes" if r["touches_stop"] else "no", f"{r['tv']:.0f}"])
    head = ["controller", "IAE [mm s]", "max abs(e), 2nd period [mm]", "RMS, 2nd period [mm]",
            "end-stop contact [s]", "touches a stop?", "valve TV [V]"]
    return _md(head, rows)


_UNIT = dict(fine_ideal=(1e3, 4, "mm"), fine_noisy=(1e3, 4, "mm"), rise=(1.0, 3, "s"),
             overshoot=(1e3, 3, "mm"), endstop=(1e3, 3, "mm"), sine=(1e3, 3, "mm"),
             iae_ratio=(1.0, 1, "x"))


def _targets_table(rows):
    names = list(CONTROLLERS)
    out = []
    for row in rows:
        scale, nd, unit = _UNIT[row["key"]]
        cells = []
        for n in names:
            v, met = row[n]
            txt = f"{_f(v, scale, nd)} {unit}"
            cells.append(txt if met is None else f"{'met' if met else 'NOT met'} ({txt})")
        out.append([row["target"]] + cells)
    return _md(["target"] + [LABELS[n] for n in names], out)


def _margin_rows(preset):
    p = wb.ServoParams.preset(preset)
    out = {}
    for n in DESIGNED:
        la = loop_analysis(CONTROLLERS[n](p, "pulse"), p)
        out[n] = la
    return out


def _margins_table(ms):
    rows = []
    for n, la in ms.items():
        rows.append([LABELS[n], "/".join(gm_cell(g) for g in la.gm_db),
                     "/".join(_f(p, 1, 1) for p in la.pm),
                     "/".join(_f(w, 1, 0) for w in la.w_gc),
                     _f(max(la.max_pole), 1, 8), "yes" if la.meets() else "NO"])
    table = _md(["controller", "GM at -90/0/+90 mm [dB]", "PM [deg]", "crossover [rad/s]",
                 "largest closed-loop pole [-]", "GM >= 6 dB, PM >= 45 deg?"], rows)
    if any(g < 0 for la in ms.values() for g in la.gm_db):
        table += ("\n\n(lower): a lower gain margin, the gain *decrease* the loop tolerates "
                  "(the loop is conditionally stable there: |GM| >= 6 dB is the criterion "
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
    for n in ("pid", "cascade", "smc"):
        res = wb.simulate(plant, CONTROLLERS[n](nominal, "pulse"), wb.reference.pulse(), T_END)
        out[n] = max(r["max_abs_error_after"] for r in metrics.edge_metrics(res))
    return out


# ----------------------------------------------------------------------------- figures
def _fig_pulse(fs, bench, preset):
    runs = {n: bench.runs[(n, preset, "pulse", "ideal")] for n in CONTROLLERS}
    fig, axs = plt.subplots(4, 1, sharex=True, figsize=SIZES["tall"])
    r0 = runs["pid"]
    axs[0].plot(thin(r0.t), thin(r0.r) * 1e3, "k--", lw=1, label="reference")
    for n, res in runs.items():
        axs[0].plot(thin(res.t), thin(res.y) * 1e3, color=COLORS[n], lw=1.2, label=LABELS[n])
        axs[1].semilogy(thin(res.t), np.maximum(thin(np.abs(res.e)), 1e-7) * 1e3, color=COLORS[n],
                        lw=0.9)
        axs[2].plot(thin(res.t), thin(res.u), color=COLORS[n], lw=0.8)
    for n in BEST:
        res = runs[n]
        axs[3].plot(thin(res.t), thin(res.pa) / 1e6, color=COLORS[n], lw=1)
        axs[3].plot(thin(res.t), thin(res.pb) / 1e6, color=COLORS[n], lw=1, ls=":")
    for b in (1e-3, 5e-5):
        axs[1].axhline(b * 1e3, color="k", lw=0.7, ls="--")
    axs[0].set_ylabel("position y [mm]")
    axs[1].set_ylabel("|e| = |r - y| [mm]")
    axs[1].set_ylim(1e-4, 300)
    axs[2].set_ylabel("valve command u [V]")
    axs[3].set_ylabel("chamber pressure [MPa abs]")
    axs[3].set_xlabel("time [s]")
    axs[3].set_title(f"chamber pressures of two designs: {LABELS[BEST[0]]}; {LABELS[BEST[1]]}",
                     fontsize="medium")
    handles = axs[0].get_legend_handles_labels()[0] + [
        Line2D([], [], color="k", lw=1, label="Pa (bottom panel)"),
        Line2D([], [], color="k", lw=1, ls=":", label="Pb (bottom panel)")]
    fig.legend(handles=handles, loc="outside lower center", ncol=3)
    axs[0].set_title(f"Pulse, {preset} preset, ideal sensors (bands 1 mm and 0.05 mm dashed)")
    fs.save(fig, f"pulse_{preset}", f"Pulse, {preset} preset: position, error (log), valve "
            "command, pressures", svg=False)


def _fig_edge(fs, bench, preset):
    k0, k1 = int(round((ZOOM_EDGE - 0.2) / 1e-3)), int(round((ZOOM_EDGE + 2.5) / 1e-3))
    area = wb.ServoParams.preset(preset).A
    fig, axs = plt.subplots(3, 1, sharex=True, figsize=SIZES["tall"])
    for n in DESIGNED:
        for sensor, ls in (("ideal", "-"), ("noisy", ":")):
            res = bench.runs[(n, preset, "pulse", sensor)]
            t = res.t[k0:k1] - ZOOM_EDGE
            axs[0].semilogy(t, np.maximum(np.abs(res.e[k0:k1]), 1e-7) * 1e3, color=COLORS[n],
                            ls=ls, lw=1, label=f"{LABELS[n]}, {sensor}")
            if sensor == "ideal":
                axs[1].plot(t, res.u[k0:k1], color=COLORS[n], lw=1)
                axs[2].plot(t, area * (res.pa[k0:k1] - res.pb[k0:k1]), color=COLORS[n], lw=1)
    for b in (1e-3, NOISY_BAND, 5e-5):
        axs[0].axhline(b * 1e3, color="k", lw=0.7, ls="--")
    axs[0].axvline(TARGETS["within"], color="k", lw=0.7)
    axs[0].set_ylim(1e-4, 300)
    axs[0].set_ylabel("|e| [mm]")
    axs[1].set_ylabel("valve command u [V]")
    axs[2].set_ylabel("pressure force A (Pa - Pb) [N]")
    axs[2].set_xlabel(f"time after the edge at {ZOOM_EDGE:g} s [s]")
    plotting.legend_outside(fig, axs[0], ncol=2)
    axs[0].set_title(f"The {ZOOM_EDGE:g} s edge, {preset} preset: error of the true position\n"
                     "(ideal sensor solid, noisy sensor dotted), bands 1, 0.1, 0.05 mm")
    fs.save(fig, f"pulse_edge_{preset}", f"Pulse edge at {ZOOM_EDGE:g} s, {preset} preset: "
            "error (log) with ideal and noisy sensor, command, pressure force")


def _fig_sine(fs, bench, preset):
    fig, axs = plt.subplots(3, 1, sharex=True, figsize=SIZES["tall"])
    r0 = bench.runs[("pid", preset, "sine", "ideal")]
    axs[0].plot(thin(r0.t), thin(r0.r) * 1e3, "k--", lw=1, label="reference")
    for n in CONTROLLERS:
        res = bench.runs[(n, preset, "sine", "ideal")]
        axs[0].plot(thin(res.t), thin(res.y) * 1e3, color=COLORS[n], lw=1, label=LABELS[n])
        axs[1].semilogy(thin(res.t), np.maximum(thin(np.abs(res.e)), 1e-7) * 1e3, color=COLORS[n],
                        lw=0.9)
    for n in reversed(DESIGNED):        # the chattering sliding mode at the back
        res = bench.runs[(n, preset, "sine", "ideal")]
        axs[2].plot(thin(res.t), thin(res.u), color=COLORS[n], lw=0.7)
    for a in axs:
        for w in SINE_WINDOW:
            a.axvline(w, color="k", lw=0.6)
    axs[1].axhline(TARGETS["sine"] * 1e3, color="k", lw=0.7, ls="--")
    axs[1].set_ylim(1e-3, 300)
    axs[0].set_ylabel("position y [mm]")
    axs[1].set_ylabel("|e| [mm]")
    axs[2].set_ylabel("valve command u [V]")
    axs[2].set_title("valve command of the designed controllers", fontsize="medium")
    axs[2].set_xlabel("time [s]")
    plotting.legend_outside(fig, axs[0], ncol=4)
    axs[0].set_title(f"Sine (Table 6), {preset} preset, ideal sensors; the second period "
                     "between the vertical lines")
    fs.save(fig, f"sine_{preset}", f"Sine, {preset} preset: position, error (log), command")


def _fig_limit(fs, bench, open_loop):
    fig, ax = plt.subplots(figsize=SIZES["single"])
    ax.plot(open_loop.t, open_loop.y * 1e3, "k", lw=2, label=f"full valve ({U_MAX:g} V) from "
            "rest at -90 mm, open loop")
    k0 = int(round(ZOOM_EDGE / 1e-3))
    for n in DESIGNED:
        res = bench.runs[(n, "consistent", "pulse", "ideal")]
        ax.plot(res.t[k0:k0 + 1000] - ZOOM_EDGE, res.y[k0:k0 + 1000] * 1e3, color=COLORS[n],
                lw=1, label=f"{LABELS[n]}, edge at {ZOOM_EDGE:g} s")
    ax.set_xlabel("time after the edge [s]")
    ax.set_ylabel("position y [mm]")
    ax.set_xlim(0, 1.0)
    ax.legend(loc="lower right")
    ax.set_title("The rise time is set by the valve:\nevery design saturates it over the travel")
    fs.save(fig, "valve_limit", "Rise-time limit: full-valve travel against the designs' edges")


# ----------------------------------------------------------------------------- findings
def _require(cond, text):
    require("design study", cond, text)


def _findings(bench, tg, tg_paper, ms, limit, sens):
    T = TARGETS
    met = {n: all(r[n][1] for r in tg if r[n][1] is not None) for n in CONTROLLERS}
    met_paper = {n: all(r[n][1] for r in tg_paper if r[n][1] is not None) for n in CONTROLLERS}
    _require(met["cascade"] and met["smc"], "cascade and sliding mode meet every target on the "
             "consistent preset")
    prose = dict(pid="the tuned positional PID", lqr="the LQR state feedback",
                 cascade="the tuned force cascade", smc="the sliding mode")
    winners = [prose[n] for n in DESIGNED if met[n]]
    winners = ", ".join(winners[:-1]) + " and " + winners[-1] if len(winners) > 1 else winners[0]
    _require(met_paper["smc"], "the sliding mode meets every target on the paper preset")
    _require(ms["cascade"].meets() and not ms["smc"].meets(), "the cascade meets the margin "
             "criterion, the sliding mode does not")
    rise_l, vmax, _ = limit
    rises = [r["rise_time"] for n in DESIGNED
             for r in bench.edges(controller=n, preset="consistent", reference="pulse",
                                  sensor="ideal")]
    _require(min(rises) > 0.95 * rise_l, "no design rises more than 5 % faster than the valve")
    pid, pid4 = (bench.row(n, "consistent", "pulse", "ideal")["iae"] for n in ("pid", "pid4"))
    c_ideal = bench.row("cascade", "consistent", "pulse", "ideal")
    c_noisy = bench.row("cascade", "consistent", "pulse", "noisy")
    s_ideal = bench.row("smc", "consistent", "pulse", "ideal")
    s_noisy = bench.row("smc", "consistent", "pulse", "noisy")
    lqr_sine = bench.row("lqr", "consistent", "sine", "ideal")["max_abs_error_p2"]
    _require(lqr_sine > T["sine"], "the LQR without friction compensation misses the sine")
    cas_paper_os = bench.row("cascade", "paper", "pulse", "ideal")["overshoot"]
    _require(cas_paper_os > T["overshoot"], "the cascade overshoots on the paper preset")
    pid_os = max(bench.row("pid", "consistent", "pulse", s)["overshoot"]
                 for s in ("ideal", "noisy"))
    _require(min(sens["cascade"], sens["smc"]) > T["fine_noisy"] > sens["pid"],
             "an under-estimated static friction strands the FF designs, not the PID")
    pc, pp = wb.ServoParams.consistent(), wb.ServoParams.paper()
    sine = wb.reference.sine().settings
    v_sine = sine["amplitude"] * sine["omega"]
    _require(v_sine < pc.Dv, "the sine's peak speed lies inside the zero band")
    pid_paper = bench.row("pid", "paper", "pulse", "ideal")
    _require(pid_paper["touches_stop"], "the tuned PID rings into the stops on the paper preset")
    _require(min(rises) < rise_l, "the designs rise faster than the open-loop travel from rest")
    return f"""## Findings (numbers from this build)

* **Every target is met on the consistent preset by {winners}** (targets table below). The
  cascade (tuned under the margin constraint) stays within
  {c_ideal['max_abs_error_after'] * 1e3:.3f} mm of every pulse target from 1 s after each edge
  with ideal sensors and within {c_noisy['max_abs_error_after'] * 1e3:.3f} mm with the noisy
  sensor; the sliding mode within {s_ideal['max_abs_error_after'] * 1e3:.3f} /
  {s_noisy['max_abs_error_after'] * 1e3:.3f} mm. The cascade also meets the linear margin
  criterion (GM >= 6 dB, PM >= 45 deg; worst PM {ms['cascade'].worst_pm:.1f} deg); the sliding
  mode's linearisation at rest has PM {ms['smc'].worst_pm:.1f} deg only, but it is the design that
  **meets every target on the paper preset too**, where the cascade overshoots by
  {cas_paper_os * 1e3:.1f} mm (its low Kd was tuned against the consistent preset's viscous
  friction, {pc.beta / pp.beta:.0f} times the paper's).
* **The rise time is set by the valve.** Full valve from rest at -90 mm travels 10-90 % in
  {rise_l:.4f} s (peak speed {vmax:.3f} m/s, open loop). Every design saturates the valve over the
  travel and rises in {min(rises):.3f}-{max(rises):.3f} s: the {T['rise']:g} s target holds with
  a margin of {100 * (T['rise'] - max(rises)) / T['rise']:.1f} %, and no controller can do much
  better on this model (the best is {1e3 * (rise_l - min(rises)):.0f} ms below the open-loop
  number because its chambers are pre-loaded towards the next target when the edge comes). The
  IAE and the time to 1 mm are bounded the same way.
* **The tuned positional PID** has {pid4 / pid:.1f}x less IAE than the Table 4 PID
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
  {sens['smc'] * 1e3:.2f} mm from the target (worst edge), beyond the noisy target; the PID,
  which has no friction model, keeps {sens['pid'] * 1e3:.3f} mm. An adaptive or stuck-only
  friction correction would be the fix (not done here).
* The paper's two controllers miss the targets for the reasons of ``figures/controllers``: the
  Table 4 PID creeps (Kp = {wb.IncrementalPID.table4().kp:g} V/m is far too low for the
  consistent friction), the RBF-tuned PID's Ki drifts upward until it overshoots.
"""


# ----------------------------------------------------------------------------- build
def build(fs) -> None:
    bench = benchmark(CONTROLLERS, presets=PRESETS, seed=SEED, t_end=T_END, keep_runs=True)
    tg = targets(bench, "consistent", pid="pid", baseline="pid4")
    tg_paper = targets(bench, "paper", pid="pid", baseline="pid4")
    ms = _margin_rows("consistent")
    limit = _valve_limit(wb.ServoParams.consistent())
    sens = _friction_sensitivity()
    for preset in PRESETS:
        _fig_pulse(fs, bench, preset)
        _fig_edge(fs, bench, preset)
        _fig_sine(fs, bench, preset)
    _fig_limit(fs, bench, limit[2])
    fs.sections.append(_findings(bench, tg, tg_paper, ms, limit, sens))
    fs.sections.append("## Targets, consistent preset (Ts = 1 ms, the paper's pulse, "
                       "Table 6 sine)\n\n" + _targets_table(tg))
    fs.sections.append("## Targets, paper preset (for comparison; the issue's targets are "
                       "for the consistent preset)\n\n" + _targets_table(tg_paper))
    fs.sections.append("## Frozen-gain margins at the plant input, consistent preset\n\n"
                       "Plant linearized at y0 = -90, 0, +90 mm (viscous friction only), "
                       "loop broken at u; the sliding mode linearised at rest "
                       "(`SlidingMode.linear_part`).\n\n" + _margins_table(ms))
    for preset in PRESETS:
        for sensor in ("ideal", "noisy"):
            what = "ideal sensors" if sensor == "ideal" else \
                f"default noisy position sensor (Sensors.noisy({SEED}))"
            fs.sections.append(
                f"## Pulse, {preset} preset, {what}\n\nPer-edge values at the edges 2/12/22/32 s; "
                "'(late)' marks an edge whose error entered the band only after 1 s, '(left)' "
                "one whose error left it again after 1 s, 'never' one that never entered it. "
                "Errors are of the true position.\n\n" + _pulse_table(bench, preset, sensor))
            fs.sections.append(f"## Sine, {preset} preset, {what}\n\n"
                               + _sine_table(bench, preset, sensor))
    fs.sections.append("## Controllers\n\n" + _md(
        ["key", "controller", "settings"],
        [[n, LABELS[n], _settings_text(CONTROLLERS[n](wb.ServoParams.consistent(), "pulse"))]
         for n in CONTROLLERS]))
    _write_numbers(fs, bench, tg, tg_paper, ms, limit, sens)


def _settings_text(c):
    s = c.settings
    keys = [k for k in s if k not in ("type", "observer", "centre", "friction", "hold",
                                       "network", "u_min", "u_max", "v_ref_max")]
    return ", ".join(f"{k} {s[k]:.6g}" if isinstance(s[k], float) else f"{k} {s[k]}"
                     for k in keys[:10])


def _write_numbers(fs, bench, tg, tg_paper, ms, limit, sens):
    fs.rows_csv("runs.csv", bench.rows,
                "one row per run; SI units (m, s, V); see workbench.design.benchmark")
    fs.rows_csv("edges.csv", bench.edge_rows,
                "one row per pulse edge; SI units; workbench.metrics.edge_metrics")
    fs.json("targets", dict(consistent=tg, paper=tg_paper, thresholds=TARGETS))
    fs.json("margins", {n: dict(y0=la.y0, gm_db=la.gm_db, pm_deg=la.pm, w_gc=la.w_gc,
                                max_pole=la.max_pole, meets=la.meets()) for n, la in ms.items()})
    met = {n: all(r[n][1] for r in tg if r[n][1] is not None) for n in CONTROLLERS}
    fs.numbers = dict(
        targets_met_consistent=met,
        valve_limit_rise_s=limit[0],
        worst_after_1s_mm={f"{n}_{s}": bench.row(n, "consistent", "pulse", s)
                           ["max_abs_error_after"] * 1e3
                           for n in BEST for s in ("ideal", "noisy")},
        sine_max_mm={n: bench.row(n, "consistent", "sine", "ideal")["max_abs_error_p2"] * 1e3
                     for n in CONTROLLERS},
        iae_mm_s={n: bench.row(n, "consistent", "pulse", "ideal")["iae"] * 1e3
                  for n in CONTROLLERS},
        fsfmax_plus20_after_1s_mm={n: v * 1e3 for n, v in sens.items()})
