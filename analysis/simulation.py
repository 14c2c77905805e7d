"""The paper's pulse run (Section 5.1, Fig. 18's simulation side) under the Table 4 PID.

Both presets: ``consistent`` (docs/model.md's reading, the default) and ``paper`` (every value as
printed). Position against reference, valve command, chamber pressures and friction mode, plus
a close look at the creeping inside the zero-velocity band. Two more runs say which of the
paper preset's printed values makes it reach the targets: the consistent preset with only the
printed gas constant, and with only the printed (10x smaller) friction (:func:`erratum_runs`).
"""
from __future__ import annotations

import math

import numpy as np

import workbench as wb
from workbench import plotting

from matplotlib.ticker import MaxNLocator

from ._common import SIZES, end_errors, plt, require, run_iae, sci

TITLE = "Nonlinear closed loop: the paper's pulse run under the Table 4 PID"
T_END = 40.0
#: The paper preset's printed values, in two groups: the gas constant and the friction.
ERRATUM_GROUPS = {"R": ("R",), "friction": ("Fdf", "beta", "Fsfmax")}


def _numbers(res):
    e = res.e
    frac = {n: float(np.mean(res.mode == i)) for i, n in enumerate(res.mode_names)}
    return {
        "IAE_m_s": run_iae(res),
        "RMS_error_mm": float(np.sqrt(np.mean(e ** 2)) * 1e3),
        "final_error_mm": float(e[-1] * 1e3),
        "y_range_mm": [float(res.y.min() * 1e3), float(res.y.max() * 1e3)],
        "max_speed_m_s": float(np.abs(res.v).max()),
        "mode_fraction": frac,
        "mode_switches_inside_samples": int(res.events.sum()),
    }


def pulse_run(params):
    """The 40 s pulse run of `params` under the Table 4 PID."""
    return wb.simulate(wb.Plant(params), wb.IncrementalPID.table4(), wb.reference.pulse(), T_END)


def erratum_runs(runs=None) -> dict:
    """Which printed value makes the paper preset reach the targets: the pulse runs of the
    consistent preset, the paper preset, and the consistent preset with only one group of
    :data:`ERRATUM_GROUPS` set to its printed value. Per run: ``end_errors_mm`` (r - y at
    the end of each half period [mm]), ``worst_end_error_mm`` (the largest abs of those
    [mm]) and ``share`` (the part of the consistent-to-paper change of the worst end error
    that the run makes [-]; 1 for the paper preset). `runs` (name -> result) reuses runs
    already made."""
    pc, pp = wb.ServoParams.consistent(), wb.ServoParams.paper()
    params = {"consistent": pc, "paper": pp}
    params.update({f"{g}_only": pc.replace(**{n: getattr(pp, n) for n in names})
                   for g, names in ERRATUM_GROUPS.items()})
    runs = dict(runs or {})
    out = {}
    for name, p in params.items():
        res = runs[name] if name in runs else pulse_run(p)
        e = np.array(end_errors(res)) * 1e3
        out[name] = dict(end_errors_mm=e.tolist(), worst_end_error_mm=float(np.abs(e).max()))
    w0, w1 = out["consistent"]["worst_end_error_mm"], out["paper"]["worst_end_error_mm"]
    for name in out:
        out[name]["share"] = (w0 - out[name]["worst_end_error_mm"]) / (w0 - w1)
    return out


def _erratum_text(er) -> tuple:
    """(title, paragraph) saying which printed value matters, from erratum_runs' numbers."""
    groups = sorted(ERRATUM_GROUPS, key=lambda g: -er[f"{g}_only"]["share"])
    big, small = groups
    names = {"R": "gas constant R", "friction": "friction (Fdf, beta, Fsfmax)"}
    # the statement below is only made while one group does nearly all of it
    require("simulation", er[f"{big}_only"]["share"] > 0.9 > 0.2 > er[f"{small}_only"]["share"],
            f"the printed {names[big]} alone makes the paper preset reach the targets")
    cons, paper = er["consistent"], er["paper"]
    title = (f"Pulse run under the Table 4 PID: the printed {names[big].split(' (')[0]} "
             f"makes the paper preset reach the targets, not its {names[small].split(' (')[0]}")
    rng = [abs(v) for v in cons["end_errors_mm"]]
    text = (f"With every printed value (paper preset) the same loop reaches them (worst end "
            f"error {paper['worst_end_error_mm']:.1f} mm against {min(rng):.1f}-{max(rng):.1f}"
            f" mm on the consistent preset), and that is the printed {names[big]}: with only "
            f"it changed the worst end error is {er[big + '_only']['worst_end_error_mm']:.1f} "
            f"mm ({100 * er[big + '_only']['share']:.0f} % of the change), with only the "
            f"printed {names[small]} "
            f"{er[small + '_only']['worst_end_error_mm']:.1f} mm "
            f"({100 * er[small + '_only']['share']:.0f} %). The printed R (per kmol, used per "
            f"kg) makes the valve's pressure rates about "
            f"{math.sqrt(wb.ServoParams.paper().R / wb.ServoParams().R):.1f} times larger: "
            f"the orifice mass flow falls as 1/sqrt(R) and Eq. 35 multiplies it by R.")
    return title, text


def _require(cond, text):
    require("simulation", cond, text)


def build(fs) -> None:
    runs = {}
    for preset in ("consistent", "paper"):
        p = wb.ServoParams.preset(preset)
        res = pulse_run(p)
        runs[preset] = res
        axs = res.plot()
        pid = wb.IncrementalPID.table4()
        axs[0].set_title(f"{preset} preset: pulse reference, Table 4 PID (Kp {sci(pid.kp)}, "
                         f"Ki {sci(pid.ki)}, Kd {sci(pid.kd)})")
        fs.save(axs[0].figure, f"pulse_{preset}",
                f"Pulse run, {preset} preset: position, valve command, chamber pressures, "
                "friction mode")
        keep = slice(None, None, 10)          # 10 ms resolution for the CSV
        fs.csv(f"pulse_{preset}", {"t_s": res.t[keep], "r_m": res.r[keep], "y_m": res.y[keep],
                                   "v_m_s": res.v[keep], "pa_Pa": res.pa[keep],
                                   "pb_Pa": res.pb[keep], "u_V": res.u[keep],
                                   "mode": res.mode[keep]},
               header=f"workbench {wb.__version__}: pulse run, Table 4 PID, preset {preset}, "
                      f"every 10th sample (Ts = {res.Ts * 1e3:g} ms)\nmode: "
                      + ", ".join(f"{i} {n}" for i, n in enumerate(res.mode_names)))
        fs.numbers[preset] = _numbers(res)

    # which printed value matters: the consistent preset with one group printed
    singles = {g: pulse_run(wb.ServoParams.consistent().replace(
        **{n: getattr(wb.ServoParams.paper(), n) for n in names}))
        for g, names in ERRATUM_GROUPS.items()}
    er = erratum_runs({**runs, **{f"{g}_only": r for g, r in singles.items()}})
    fs.numbers["erratum_runs"] = er
    title, erratum_text = _erratum_text(er)

    # both presets and the two single changes on one axes
    fig, ax = plt.subplots(figsize=SIZES["wide"])
    c = runs["consistent"]
    ax.plot(c.t, c.r * 1e3, "k--", lw=1, label="reference r")
    for preset, res in runs.items():
        ax.plot(res.t, res.y * 1e3, label=f"{preset} preset")
    labels = {"R": "consistent, printed R only", "friction": "consistent, printed friction only"}
    for (g, res), ls in zip(singles.items(), (":", "-.")):
        ax.plot(res.t, res.y * 1e3, ls, lw=1.2, label=labels[g])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position y [mm]")
    ax.set_title(title.replace(": ", ":\n", 1))
    plotting.legend_outside(fig, ax, ncol=3)
    fs.save(fig, "presets_compared", "Position under the Table 4 PID: both presets, and the "
            "consistent preset with only the printed R or only the printed friction")

    # creeping in the band: a 0.3 s window of the consistent run
    res = runs["consistent"]
    p = wb.ServoParams.consistent()
    k0 = int(np.argmax((res.t > 0.8)))
    sl = slice(k0, k0 + 300)
    fig, axs = plt.subplots(3, 1, sharex=True, figsize=SIZES["tall"],
                            height_ratios=(3, 3, 1.6))
    axs[0].plot(res.t[sl], res.v[sl] * 1e3, ".-", ms=2, label="velocity v")
    # the zero band's edge (-Dv = -120 mm/s) is far below the sawtooth: named, not drawn
    vmin = float(res.v[sl].min()) * 1e3
    axs[0].set_ylim(vmin * 1.3, -0.08 * vmin)
    axs[0].text(0.01, 0.04, f"all inside the zero band |v| <= Dv = {p.Dv * 1e3:.0f} mm/s "
                f"(its edge -Dv is off this scale)", transform=axs[0].transAxes)
    axs[0].set_ylabel("velocity [mm/s]")
    axs[0].set_title("Creeping inside the zero-velocity band (consistent preset, t = "
                     f"{res.t[sl.start]:.1f}-{res.t[sl.stop]:.1f} s):"
                     "\nbreakaway, slide at Ff = Fsfmax, instant re-stick when |Fp| < Fsfmax")
    fp = p.A * (res.pa - res.pb)
    axs[1].plot(res.t[sl], np.abs(fp[sl]), label="|Fp| = A |Pa - Pb| [N]")
    axs[1].axhline(p.Fsfmax, color="k", ls=":", lw=1, label=f"Fsfmax = {p.Fsfmax:g} N")
    axs[1].set_ylabel("force [N]")
    axs[1].set_ylim(top=np.abs(fp[sl]).max() + 0.35)
    axs[1].legend(loc="upper right", ncol=2)
    ev = res.events[sl]
    axs[2].vlines(res.t[sl][ev > 0], 0, ev[ev > 0], color="C3", lw=2)
    axs[2].set_ylim(0, ev.max() + 0.5)
    axs[2].yaxis.set_major_locator(MaxNLocator(integer=True))
    axs[2].set_ylabel("mode switches\nin the sample [-]")
    axs[2].set_xlabel("time [s]")
    fs.save(fig, "creep_zoom", "Creeping: velocity sawtooth and mode switches inside samples")

    ref = wb.reference.pulse().settings
    target = ref["bias"] + ref["amplitude"]                  # the upper level [m]
    half = ref["period"] * ref["width"] / 100.0              # [s]
    _require(abs(ref["bias"] + target) < 1e-12, "the pulse's levels are +/- one target")
    stuck = fs.numbers["consistent"]["mode_fraction"]
    _require(stuck["stick"] + stuck["band"] > 0.95, "the slider is inside the zero band almost "
             "all the time")
    _require(min(abs(e) for e in end_errors(res)) > 1e-3, "the Table 4 PID does not reach the "
             "targets within a half period")
    fs.sections.append(
        f"The consistent preset's friction (static {p.Fsfmax:.1f} N, band |v| <= {p.Dv:g} m/s) "
        "keeps the slider inside the zero-velocity band almost all the time: it creeps in short "
        "breakaway-and-stick cycles (see `creep_zoom.png`) and, with Kp = "
        f"{wb.IncrementalPID.table4().kp:g} V/m, does not reach the +/-{target * 1e3:.0f} mm "
        f"targets within a {half:g} s half period. " + erratum_text + " Numbers in "
        "`index.json` (`erratum_runs`); every 10th sample of the two presets' runs in the "
        "CSV files.")


if __name__ == "__main__":  # pragma: no cover
    from ._common import FigureSet
    fs = FigureSet("simulation", TITLE)
    build(fs)
    fs.finish()
