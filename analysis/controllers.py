"""PID against the RBF-tuned PID on the nonlinear model: the paper's Figs. 22-26, re-run.

What it does (issue 5, items 4-7):

* **Pulse** (Section 5.1, Table 5 against Table 4; Figs. 22-24): responses with a zoom on an
  approach, gain trajectories, errors, and metrics per edge of the pulse
  (:mod:`workbench.metrics`).
* **Sine** (Table 6; Figs. 25-26): the RBF-tuned PID against the incremental PID with the
  *same initial gains* (Kp 30, the fair comparison: only the tuning differs) and against
  Table 4's PID (Kp 8, the gains the paper's PID has elsewhere: a different controller, so
  the difference mixes gain choice and tuning).
* A hindsight baseline in both: the fixed incremental PID with the gains the RBF-tuned PID
  ends with. If it does as well, the benefit is the gain level the tuning drifts to, not the
  adaptation itself.
* **Frozen-gain stability**: every 100 ms the RBF-tuned PID's gains are frozen and the
  discrete loop of the linearized plant (``workbench.linear``) with an incremental PID of
  those gains is analysed: gain and phase margins and the largest closed-loop pole. The plant
  is linearized at mid-stroke and at the current position (the nearest of 5 rest points from
  -90 to +90 mm, on the valve side of the current command). The margins are computed here in
  one vectorized pass from the plant's frequency response (``control.frequency_response`` of
  the ZOH plant, once per linear model) times the PID's, with python-control's crossing rules
  (``stability_margins``: the gain margin nearest 1, the phase margin nearest 0) and linear
  interpolation between grid points; python-control's own ``stability_margins`` on an FRD
  takes ~0.1 s per call, 400 calls per run. A check against ``workbench.linear.margins`` and
  ``closed_loop_poles`` at a few samples is part of the output (``frozen_check``).
* **Robustness**: mass, C and Ps (the stored absolute supply pressure) each x0.8 and x1.2, for
  both presets, with the operating point recomputed for each variant (the simulator's default
  start); and Gaussian measurement noise N(0, 0.1 mm) on the y fed to the controller (seeded).

Both parameter presets are run (``consistent``, the default, and ``paper``).

The study is split over four modules: this one (``TITLE`` and ``build``), its settings, runs
and tables (``analysis/_controllers_runs.py``), its figures (``analysis/_controllers_figs.py``)
and its text (``analysis/_controllers_text.py``).
"""
from __future__ import annotations

import numpy as np

import workbench as wb
from workbench import linear
from workbench.simulate.sensors import SensorModel

from ._controllers_figs import (DECIMATE, thin, _fig_errors, _fig_frozen, _fig_gains, _fig_long,
                                _fig_noise, _fig_pulse_response, _fig_robust, _fig_sine_response)
from ._controllers_runs import (BAND, COLORS, GAIN_DT, GREY, KP4, KP6, LABELS, MOVE,
                                NOISE_SEED, NOISE_STD, PRESETS, PULSE, PULSE_COLS, SINE,
                                SINE_COLORS, SINE_COLS, SINE_PERIOD, SS_FRACTION, T_END,
                                T_LONG, TS, VARIANTS, WINDOW, Y_GRID, _long_runs, pulse_edges,
                                _md_table, _noise_rows, _pulse_rows, _robust_rows, _run_all,
                                _sine_rows)
from ._common import require, rounded, upper_decade
from ._controllers_text import _headline, _pulse_facts, _robust_text, _sine_facts, _verdict

#: The settling band as the column names write it ("1 mm").
_BD = f"{BAND * 1e3:g} mm"

TITLE = "PID against the RBF-tuned PID on the nonlinear model (the paper's Figs. 22-26)"

# TITLE, build and the study's settings (importable from here, as before the split)
__all__ = ["TITLE", "build", "PRESETS", "T_END", "TS", "BAND", "SINE_PERIOD", "GAIN_DT", "Y_GRID",
           "T_LONG", "WINDOW", "NOISE_STD", "NOISE_SEED", "VARIANTS", "LABELS", "GREY", "COLORS",
           "SINE_COLORS", "PULSE_COLS", "SINE_COLS", "DECIMATE", "thin"]


# ----------------------------------------------------------------------------- build
def _metrics_tables(fs, allruns):
    """The pulse (per edge) and sine metrics: their CSVs written, their Markdown tables."""
    pulse_rows = [r for p in PRESETS for r in _pulse_rows(p, allruns[p]["pulse"])]
    sine_rows = [r for p in PRESETS for r in _sine_rows(p, allruns[p]["sine"])]
    edges = pulse_edges()
    seg = PULSE.settings["period"] * PULSE.settings["width"] / 100.0   # a level's length [s]
    fs.rows_csv("metrics_pulse.csv", pulse_rows, digits=6, header=(
        f"Pulse (Section 5.1), per edge and overall (mean over the {len(edges)} edges for the "
        f"step metrics; 'start' is t = 0-{edges[0]:g} s from y = 0)\nband {BAND * 1e3:g} mm; "
        f"ss_error = mean |e| over the last {100 * SS_FRACTION:g} % ({SS_FRACTION * seg:g} s) "
        "of the segment; NaN = never reached"))
    fs.rows_csv("metrics_sine.csv", sine_rows, digits=6, header=(
        f"Sine {SINE.settings['amplitude'] * 1e3:g} mm, omega {SINE.settings['omega']:g} rad/s "
        f"(period {SINE_PERIOD:.4f} s), {T_END:g} s\n"
        "rms_periodN: RMS error over the N-th whole period; ss_error = mean |e| over "
        f"the last {SS_FRACTION * T_END:g} s"))
    pcols = ["preset", "controller", "segment"] + [c for c, _, _ in PULSE_COLS[1:]]
    pnames = ["preset", "controller", "segment", "edge [s]", "y at edge [mm]", "target [mm]",
              "rise 10-90 % [s]", f"to {_BD} [s]", f"settled {_BD} [s]", "overshoot [mm]",
              "ss error [mm]", "IAE [mm s]", "ITAE [mm s^2]", "RMS [mm]"]
    scols = ["preset", "controller"] + SINE_COLS
    snames = ["preset", "controller", "IAE [mm s]", "ITAE [mm s^2]", "RMS [mm]", "max |e| [mm]",
              "ss error [mm]", "RMS period 1 [mm]", "RMS period 2 [mm]", "RMS period 3 [mm]",
              "max |e| period 3 [mm]"]
    md_pulse = _md_table(pulse_rows, pcols, pnames)
    md_sine = _md_table(sine_rows, scols, snames)
    return md_pulse, md_sine


def _frozen_and_long(fs, allruns):
    """Per preset: the frozen-gain margins of the RBF-tuned runs (with their check against
    workbench.linear), the plant's own sensitivities, the Table 4/6 PID margins and the long
    runs; the frozen_* and long_* CSVs written."""
    frozen, checks, pid_refs, sens, long = {}, {}, {}, {}, {}
    for p in PRESETS:
        models = linear.RestModels(wb.ServoParams.preset(p), TS)
        lin0, Gz0, _ = models.get(0.0, "forward")
        # the plant's own sensitivity of y(k) to u(k-1) (what Eq. 58 estimates), and of y(k)
        # to a command held for 1 s, per volt
        sens[p] = dict(one_sample=float((np.asarray(Gz0.C) @ np.asarray(Gz0.B))[0, 0]),
                       kv=linear.structure(lin0).velocity_gain,
                       omega_n=linear.structure(lin0).omega_n)
        frozen[p] = {"pulse": linear.frozen_gain_margins(allruns[p]["pulse"]["rbf5"], models,
                                                          GAIN_DT, Y_GRID),
                     "sine": linear.frozen_gain_margins(allruns[p]["sine"]["rbf6"], models,
                                                         GAIN_DT, Y_GRID)}
        c = linear.check_frozen(allruns[p]["sine"]["rbf6"], models)
        # two interpolations of the same margins: 2 digits; the pole magnitudes agree to
        # rounding, written as its decade (the residual kind of analysis._common)
        checks[p] = dict(pm_deg=rounded(c["pm_deg"], 2), gm_rel=rounded(c["gm_rel"], 2),
                         rho_abs=upper_decade(c["rho_abs"]))
        long[p] = _long_runs(wb.ServoParams.preset(p), models)
        pid_refs[p] = {"pulse": linear.margins(lin0, wb.IncrementalPID.table4()),
                       "sine": linear.margins(lin0, wb.IncrementalPID.table6())}
    for p in PRESETS:
        for ref_name in ("pulse", "sine"):
            f = frozen[p][ref_name]
            fs.csv(f"frozen_{p}_{ref_name}",
                   {k: np.asarray(v, dtype=float) for k, v in f.items()},
                   header=f"{p} preset, {ref_name}: RBF-tuned PID gains frozen every "
                          f"{GAIN_DT:g} s; margins of the linear loop at mid-stroke (mid_) and at "
                          "the nearest rest point to the current position (cur_)\nunits: t [s], "
                          "kp/ki/kd [V/m], pm [deg], gm [-], w [rad/s], rho [-], y [m]")

    for p in PRESETS:
        for ref_name in ("pulse", "sine"):
            fs.csv(f"long_{p}_{ref_name}", long[p][ref_name],
                   header=f"{p} preset, {ref_name}, {T_LONG:g} s: per {WINDOW:g} s window "
                          "ending at "
                          "t_end [s]: IAE [m s] and end-stop time [%] of the PID and the RBF-tuned "
                          "PID; the RBF's Ki [V/m] and its frozen loop's pm [deg], gm_db [dB], "
                          "rho [-] (mid-stroke) at t_end")
    return frozen, checks, pid_refs, sens, long


def _robustness_table(fs):
    """One parameter moved by MOVE: the rows (robustness.csv written) and the Markdown
    table."""
    robust = [r for p in PRESETS for r in _robust_rows(p)]
    ps = sorted({wb.ServoParams.preset(p).Ps for p in PRESETS})
    require("controllers", len(ps) == 1, "the presets' supply pressures differ: say both in the header")
    moved = ", ".join(f"x{k:g} = {ps[0] * k / 1e3:.0f} kPa abs"
                      for _, field, k in VARIANTS if field == "Ps")
    fs.rows_csv("robustness.csv", robust, digits=6, header=(
        f"PID vs RBF-tuned PID with one parameter moved; IAE over {T_END:g} s [mm s]; "
        "pulse: Table 4 vs Table 5, sine: Table 6 gains vs Table 6 RBF\nPs is the "
        f"absolute supply pressure as stored ({moved})"))
    rcols = ["preset", "variant", "pulse_pid_iae_mm_s", "pulse_rbf_iae_mm_s", "pulse_ratio",
             "pulse_pid_edges_1mm", "pulse_rbf_edges_1mm", "pulse_rbf_endstop_pct",
             "sine_pid_iae_mm_s", "sine_rbf_iae_mm_s", "sine_ratio", "sine_pid_rms_p3_mm",
             "sine_rbf_rms_p3_mm"]
    rnames = ["preset", "variant", "pulse IAE PID", "pulse IAE RBF", "RBF/PID",
              f"PID edges to {_BD}", f"RBF edges to {_BD}", "RBF at end stop [%]", "sine IAE PID",
              "sine IAE RBF", "RBF/PID", "sine RMS p3 PID [mm]", "sine RMS p3 RBF [mm]"]
    md_robust = _md_table(robust, rcols, rnames)
    return robust, md_robust


def _noise_table(fs):
    """Measurement noise on the fed-back position: the rows (noise.csv written), the runs for
    the figure and the Markdown table."""
    noise_rows, noise_runs = [], {}
    for p in PRESETS:
        rows, runs = _noise_rows(p)
        noise_rows += rows
        noise_runs[p] = runs
    fs.rows_csv("noise.csv", noise_rows, digits=6, header=(
        f"measurement noise N(0, {NOISE_STD * 1e3:g} mm), seed {NOISE_SEED}, on the "
        "y fed to the controller\ndu_rms_mV: RMS of the per-sample change of u"))
    ncols = ["preset", "reference", "controller", "noise", "iae_mm_s", "rms_mm", "du_rms_mV",
             "edges_1mm", "endstop_pct", "ki_end", "jac_pos_pct", "jac_median"]
    nnames = ["preset", "reference", "controller", "noise on y", "IAE [mm s]", "RMS [mm]",
              "RMS du per sample [mV]", f"edges to {_BD}", "end stop [%]", "final Ki",
              "J > 0 [% of samples]", "median J [m/V]"]
    md_noise = _md_table(noise_rows, ncols, nnames, nd=3)
    return noise_rows, noise_runs, md_noise


def _figures(fs, allruns, frozen, pid_refs, long, robust, noise_runs):
    """Every figure of the set, in the order the index lists them."""
    _fig_pulse_response(fs, allruns)
    _fig_gains(fs, allruns, "pulse", "rbf5", "pulse_gains",
               "Gains of the RBF-tuned PID on the pulse, both presets (cf. Fig. 23): Kp and Kd "
               "as their change from the start, Ki (log scale) grows monotonically.", 23)
    _fig_errors(fs, allruns, "pulse", ("pid4", "rbf5", "pid_rbf5_end"), "pulse_error",
                "Tracking error on the pulse, PID (Table 4) against the RBF-tuned PID "
                "(Table 5), both presets (cf. Fig. 24).", 24, COLORS)
    _fig_sine_response(fs, allruns)
    _fig_errors(fs, allruns, "sine", ("pid6", "pid4", "rbf6", "pid_rbf6_end"), "sine_error",
                "Tracking error on the sine: RBF-tuned PID (Table 6) against the PID with the "
                f"same initial gains (Kp {KP6:g}) and Table 4's PID (Kp {KP4:g}), both presets "
                "(the paper "
                "shows no sine error figure).", None, SINE_COLORS)
    _fig_gains(fs, allruns, "sine", "rbf6", "sine_gains",
               "Gains of the RBF-tuned PID on the sine, both presets (cf. Fig. 26): Ki grows by "
               "three to four orders of magnitude; Kp and Kd as their change from the start.", 26)
    _fig_frozen(fs, frozen, pid_refs)
    _fig_long(fs, long)
    _fig_robust(fs, robust)
    _fig_noise(fs, allruns, noise_runs)


def _facts_and_numbers(fs, allruns, frozen, checks, long, noise_rows):
    """Per preset: the pulse and sine facts the text states, and the numbers written to the
    set's numbers file."""
    facts = {}
    for p in PRESETS:
        pf = _pulse_facts(allruns[p]["pulse"], wb.ServoParams.preset(p))
        sf = _sine_facts(allruns[p]["sine"])
        facts[p] = (pf, sf)
        fz = frozen[p]
        fs.numbers[p] = dict(
            pulse_iae_pid=pf["iae_pid"], pulse_iae_rbf=pf["iae_rbf"],
            pulse_iae_pid_at_rbf_final_gains=pf["iae_hind"],
            pulse_edges_within_1mm_pid=pf["band_pid"], pulse_edges_within_1mm_rbf=pf["band_rbf"],
            pulse_rbf_endstop_pct=pf["endstop_pct"], pulse_rbf_first_endstop_s=pf["first_endstop"],
            pulse_ki_start=pf["ki0"], pulse_ki_end=pf["ki1"], pulse_kp_end=pf["kp1"],
            pulse_kp_max_change_pct=pf["kp_change_pct"],
            pulse_kd_max_change_pct=pf["kd_change_pct"],
            sine_iae_pid_kp30=sf["iae"]["pid6"], sine_iae_pid_table4=sf["iae"]["pid4"],
            sine_iae_rbf=sf["iae"]["rbf6"],
            sine_iae_pid_at_rbf_final_gains=sf["iae"]["pid_rbf6_end"],
            sine_ki_end=sf["ki1"], sine_kp_max_change_pct=sf["kp_change_pct"],
            sine_kd_max_change_pct=sf["kd_change_pct"],
            frozen_min_pm_pulse_mid=float(np.nanmin(fz["pulse"]["mid_pm"])),
            frozen_min_pm_sine_mid=float(np.nanmin(fz["sine"]["mid_pm"])),
            frozen_min_pm_pulse_cur=float(np.nanmin(fz["pulse"]["cur_pm"])),
            frozen_min_pm_sine_cur=float(np.nanmin(fz["sine"]["cur_pm"])),
            frozen_min_gm_db_sine_mid=float(20 * np.log10(np.nanmin(fz["sine"]["mid_gm"]))),
            frozen_unstable_samples=int(sum(np.sum(fz[r][f"{w}_rho"] >= 1)
                                            for r in ("pulse", "sine") for w in ("mid", "cur"))),
            frozen_check_vs_linear_margins=checks[p],
            long_run_s=T_LONG, long_pulse_ki_end=float(long[p]["pulse"]["ki"][-1]),
            long_pulse_pm_end=float(long[p]["pulse"]["pm"][-1]),
            long_pulse_rbf_endstop_pct_last_window=float(long[p]["pulse"]["endstop_rbf_pct"][-1]),
            long_pulse_iae_last_window_pid=float(long[p]["pulse"]["iae_pid"][-1]),
            long_pulse_iae_last_window_rbf=float(long[p]["pulse"]["iae_rbf"][-1]),
            long_sine_ki_end=float(long[p]["sine"]["ki"][-1]),
            long_sine_pm_end=float(long[p]["sine"]["pm"][-1]),
            noise={f"{r['reference']}_{r['controller']}_"
                   f"{'gauss' if r['noise'][0] == 'N' else 'sensor'}":
                   dict(iae=r["iae_mm_s"] / 1e3, ki_end=r["ki_end"], jac_pos_pct=r["jac_pos_pct"])
                   for r in noise_rows if r["preset"] == p})
    return facts


def build(fs) -> None:
    allruns = {p: _run_all(wb.ServoParams.preset(p)) for p in PRESETS}

    # ---- metrics tables
    md_pulse, md_sine = _metrics_tables(fs, allruns)

    # ---- frozen gains
    frozen, checks, pid_refs, sens, long = _frozen_and_long(fs, allruns)

    # ---- robustness
    robust, md_robust = _robustness_table(fs)
    noise_rows, noise_runs, md_noise = _noise_table(fs)

    # ---- figures
    _figures(fs, allruns, frozen, pid_refs, long, robust, noise_runs)

    # ---- verdict, numbers
    facts = _facts_and_numbers(fs, allruns, frozen, checks, long, noise_rows)
    verdicts = [_verdict(p, *facts[p], frozen[p]) for p in PRESETS]
    headline = _headline(facts, noise_rows, sens, long)
    fs.sections += [headline] + verdicts
    fs.sections.append("## Metrics, pulse (per edge)\n\n" + md_pulse)
    fs.sections.append("## Metrics, sine\n\n" + md_sine)
    fs.sections.append(f"## Robustness: one parameter moved by {100 * MOVE:g} %\n\n"
                       f"IAE over {T_END:g} s [mm s]; "
                       "the operating point is recomputed for each variant. "
                       + _robust_text(robust, frozen, sens) + "\n\n" + md_robust)
    fs.sections.append(
        f"## Measurement noise on the fed-back position\n\nN(0, {NOISE_STD * 1e3:g} mm) white "
        "noise, seeded, for all four controllers; 'sensor model': "
        "`workbench.estimation.SensorModel()` defaults "
        f"({SensorModel().noise_std * 1e6:.0f} um white noise, {SensorModel().lsb * 1e6:.1f} um "
        "quantisation), RBF-tuned PIDs only. J: the "
        "network's Jacobian estimate (Eq. 58).\n\n" + md_noise)
    fs.sections.append(
        "## Frozen-gain check\n\nThe vectorized margins agree with "
        "`workbench.linear.margins` / `closed_loop_poles` at 3 samples (start, middle, end) of "
        "the sine run to: "
        + "; ".join(f"{p}: phase margin {c['pm_deg']:.2g} deg, gain margin {100 * c['gm_rel']:.2g} "
                    f"%, pole magnitude within {c['rho_abs']:.0e}" for p, c in checks.items()))
    fs.text("metrics.md", "\n\n".join(["# Metrics", md_pulse, md_sine, md_robust, md_noise]) + "\n")
