"""Velocity estimation, the friction zero band, friction identification, and the closed loop
with a real sensor (issue 6).

1. Velocity estimators on the consistent preset's 40 s pulse run under Table 4's PID (default
   sensor, seed 0) against the simulator's true velocity: Kalman filter (CV), RTS smoother,
   backward difference, Butterworth-filtered difference (causal and zero phase).
2. The zero band: stick/slip labels from the KF estimate (point rule, k = 2) against the true
   friction mode, on that run and on the paper preset's.
3. Friction identification the paper's way on the simulator (``workbench.identification``):
   the creeping test (du = 0.1 V, plus a sweep of the charge rate) and six constant-pressure
   tests at 1.02..1.5 x the breakaway pressure found, fitted by F = Fdf + beta v; the same fit
   on the paper's Table 1; a robustness variant (sensor bow 0.05 %, pressure noise 500 Pa).
4. Closed loop with the noisy sensor (:class:`workbench.estimation.MeasuredController`): Table
   4's PID and Table 5's RBF-tuned PID on the pulse, Table 6's PID and RBF on the sine; 20 s
   each (one pulse period), noise-free against measured position and against the KF-filtered
   position.
"""
from __future__ import annotations

import functools

import numpy as np

import workbench as wb
from workbench import estimation as est
from workbench import identification as ident
from workbench import metrics
from workbench.model.plant import MODE_NAMES

from workbench import plotting

from ._common import SIZES, md_table as _md_table, plt, require

TITLE = "Velocity estimation, zero band, friction identification and the measured closed loop"

T_PULSE = 40.0      # estimator comparison run [s]
T_LOOP = 20.0       # closed-loop runs [s]: one pulse period (both edges)
SEED = 0
CREEP_DU = 0.1      # [V]
CREEP_SWEEP = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5)    # [V]
PRESSURE_STD = 500.0      # pressure-sensor noise of the robustness variant [Pa]
SHORT = {"pulse: PID (Table 4)": "pulse\nPID T4", "pulse: RBF-PID (Table 5)": "pulse\nRBF T5",
         "sine: PID (Table 6 initial gains)": "sine\nPID T6", "sine: RBF-PID (Table 6)":
         "sine\nRBF T6"}
COLORS = dict(kf="C0", rts="C1", bd="C7", bw="C2", bw0="C3", true="k")
#: The two windows of velocity_estimates.png [s] (a few cycles each: legible on a slide).
VELOCITY_WINDOWS = ((1.95, 2.30), (4.0, 4.15))
#: Legend names of the closed-loop variants.
FEEDS = {"measured": "measured position fed back", "kf": "KF-filtered position fed back"}
#: The study's check of a finding its prose states (:func:`analysis._common.require`).
_claim = functools.partial(require, "estimation study")


def _stick_dwells(mode, k0, k1) -> np.ndarray:
    """Lengths [samples] of the runs of true stick between samples k0 and k1."""
    st = np.concatenate([[0], (mode[k0:k1] == wb.model.STICK).astype(int), [0]])
    edges = np.flatnonzero(np.diff(st))
    return edges[1::2] - edges[::2]


# ------------------------------------------------------------------ 1. velocity estimators
def _velocity(fs):
    p = wb.ServoParams.consistent()
    res = wb.simulate(wb.Plant(p), wb.IncrementalPID.table4(), wb.reference.pulse(), T_PULSE)
    sensor = est.SensorModel()
    z = sensor.measure(res.y, SEED)
    kf = est.VelocityEstimator.from_sensor(sensor)
    f = kf.filter(z)
    s = kf.smooth(z)
    v = dict(kf=f.v, rts=s.v, bd=est.finite_difference(z, sensor.Ts),
             bw=est.filtered_difference(z, sensor.Ts),
             bw0=est.filtered_difference(z, sensor.Ts, zero_phase=True))
    names = dict(kf="Kalman filter, CV (causal)", rts="RTS smoother, CV (offline)",
                 bd="backward difference (causal)", bw="Butterworth 2nd order 100 Hz (causal)",
                 bw0="same, zero phase (offline)")
    rms = {k: float(np.sqrt(np.mean((x - res.v) ** 2))) for k, x in v.items()}
    cover = float(np.mean(np.abs(f.v - res.v) <= 2 * f.v_std))
    cover_s = float(np.mean(np.abs(s.v - res.v) <= 2 * s.v_std))
    fs.csv("velocity_errors", {"rms_mm_s": [rms[k] * 1e3 for k in v]},
           header="RMS velocity error [mm/s] against the true velocity, consistent preset, "
                  "Table 4 PID, pulse, 40 s, seed 0\nrows: " + ", ".join(names[k] for k in v))
    fs.numbers["velocity_rms_error_mm_s"] = {k: round(x * 1e3, 2) for k, x in rms.items()}
    fs.numbers["kf_2sigma_coverage"] = round(cover, 4)
    fs.sections.append(
        "## Velocity estimators\n\nConsistent preset, Table 4 PID, pulse reference, 40 s, "
        "default sensor (5 um noise, 16 bit), seed 0. RMS error against the simulator's true "
        "velocity:\n\n" + _md_table(["estimator", "RMS error [mm/s]"],
                                    [[names[k], f"{rms[k] * 1e3:.2f}"] for k in v])
        + f"\n\nThe filter's +/-2 sigma band holds the true velocity in {cover:.1%} of the "
          f"samples (smoother: {cover_s:.1%}).")

    t = res.t
    # for a slide: four rows of at most three lines each (the filters, the differences, the
    # filters' errors with their bands, the position), short windows, a legend per row
    fig, axs = plt.subplots(4, 2, figsize=(SIZES["grid"][0], 11.0), sharex="col")
    windows = VELOCITY_WINDOWS
    titles = ["after the reference edge at t = 2 s", "creeping approach to the target"]
    for j, (a, b) in enumerate(windows):
        m = (t >= a) & (t <= b)
        lo, hi = np.percentile(res.v[m] * 1e3, [0, 100])
        vlim = (lo - 0.1 * (hi - lo) - 5, hi + 0.1 * (hi - lo) + 5)
        ax = axs[0, j]
        ax.fill_between(t[m], (f.v - 2 * f.v_std)[m] * 1e3, (f.v + 2 * f.v_std)[m] * 1e3,
                        color=COLORS["kf"], alpha=0.2, lw=0, label="KF +/-2 sigma")
        for k in ("kf", "rts"):
            ax.plot(t[m], v[k][m] * 1e3, color=COLORS[k], lw=1.3, label=names[k])
        ax.plot(t[m], res.v[m] * 1e3, color="k", lw=1.6, label="true")
        ax.set_title(f"{titles[j]}\nthe Kalman filter and the RTS smoother")
        ax = axs[1, j]
        ax.plot(t[m], v["bd"][m] * 1e3, color=COLORS["bd"], lw=0.8, label=names["bd"])
        for k in ("bw", "bw0"):
            ax.plot(t[m], v[k][m] * 1e3, color=COLORS[k], lw=1.3, label=names[k])
        ax.plot(t[m], res.v[m] * 1e3, color="k", lw=1.6, label="true")
        ax.set_title("the differences of the measured position")
        for ax in axs[:2, j]:
            ax.set_ylabel("velocity [mm/s]")
            ax.set_ylim(*vlim)
        ax = axs[2, j]
        ax.fill_between(t[m], -2 * f.v_std[m] * 1e3, 2 * f.v_std[m] * 1e3, color=COLORS["kf"],
                        alpha=0.2, lw=0, label="KF +/-2 sigma")
        ax.fill_between(t[m], -2 * s.v_std[m] * 1e3, 2 * s.v_std[m] * 1e3, color=COLORS["rts"],
                        alpha=0.3, lw=0, label="RTS +/-2 sigma")
        for k in ("kf", "rts"):
            ax.plot(t[m], (v[k] - res.v)[m] * 1e3, color=COLORS[k], lw=1.1, label=names[k])
        ax.set_ylabel("estimate - true [mm/s]")
        ax.set_title("the filters' errors with their 2-sigma bands")
        ax.set_ylim(-40, 40)
        ax = axs[3, j]
        ax.plot(t[m], (z - res.y)[m] * 1e6, ".", ms=3, color=COLORS["bd"],
                label="measured - true")
        ax.plot(t[m], (f.y - res.y)[m] * 1e6, color=COLORS["kf"], lw=1.1, label="KF - true")
        ax.set_ylabel("position error [um]")
        ax.set_xlabel("time [s]")
        ax.set_title("position: sensor error and KF position error")
    for row in axs:                      # a legend per row, right of it, listing that row
        h, lab = row[0].get_legend_handles_labels()
        row[1].legend(h, lab, loc="center left", bbox_to_anchor=(1.02, 0.5),
                      fontsize="small")
    fs.save(fig, "velocity_estimates",
            "Velocity estimates against the true velocity (consistent preset, Table 4 PID, "
            "pulse): traces, errors with the 2-sigma bands, and the position error")

    fig, ax = plt.subplots(figsize=SIZES["single"])
    ks = list(v)
    ax.barh([names[k] for k in ks], [rms[k] * 1e3 for k in ks], color=[COLORS[k] for k in ks])
    for i, k in enumerate(ks):
        ax.text(rms[k] * 1e3 + 0.15, i, f"{rms[k] * 1e3:.2f}", va="center")
    ax.set_xlim(0, max(rms.values()) * 1e3 * 1.2)     # room for the value labels
    ax.invert_yaxis()
    ax.set_xlabel("RMS velocity error [mm/s]")
    ax.set_title("RMS velocity error, 40 s pulse run\n(consistent preset, Table 4 PID)")
    fs.save(fig, "velocity_rms", "RMS velocity error of each estimator over the 40 s pulse run")
    return res, f


# ------------------------------------------------------------------ 2. zero band
def _zero_band(fs, res_c, f_c):
    runs = {"consistent": (res_c, f_c)}
    p = wb.ServoParams.paper()
    res = wb.simulate(wb.Plant(p), wb.IncrementalPID.table4(), wb.reference.pulse(), T_PULSE)
    sensor = est.SensorModel()
    runs["paper"] = (res, est.VelocityEstimator.from_sensor(sensor).filter(
        sensor.measure(res.y, SEED)))
    rows, numbers = [], {}
    # per preset: a strip panel (true mode, KF label, misclassified samples) over the speeds
    fig, axs = plt.subplots(4, 1, figsize=SIZES["tall"], height_ratios=(1, 3, 1, 3))
    for i, (name, (r, f)) in enumerate(runs.items()):
        strip, ax = axs[2 * i], axs[2 * i + 1]
        strip.sharex(ax)
        lab = est.classify_zero_band(f.v, f.v_std)
        rep = est.compare_zero_band(lab, r.mode)
        truth = est.zero_band_truth(r.mode)
        always_stick = float(np.mean(truth == est.LABEL_STICK))
        numbers[name] = dict(accuracy=round(rep.accuracy, 5),
                             balanced_accuracy=round(rep.balanced_accuracy, 4),
                             always_stick_accuracy=round(always_stick, 5),
                             n_errors=int(rep.error_index.size), errors_near=rep.errors_near)
        c = rep.confusion
        rows.append([name, f"{rep.accuracy:.4f}", f"{rep.balanced_accuracy:.3f}",
                     f"{always_stick:.4f}", f"{c[0, 0]} / {c[0, 1]}", f"{c[1, 0]} / {c[1, 1]}",
                     ", ".join(f"{k}: {n}" for k, n in rep.errors_near.items())])
        # zoom on the first slip episode
        slip = np.flatnonzero(truth == est.LABEL_SLIP)
        k0 = int(slip[0]) if slip.size else 0
        m = slice(max(k0 - 150, 0), min(k0 + 350, r.t.size))
        t = r.t[m]
        ax.fill_between(t, (np.abs(f.v) - 2 * f.v_std)[m] * 1e3,
                        (np.abs(f.v) + 2 * f.v_std)[m] * 1e3, color=COLORS["kf"], alpha=0.25,
                        lw=0, label="|v_hat| +/- 2 sigma (KF)")
        ax.plot(t, np.abs(f.v[m]) * 1e3, color=COLORS["kf"], lw=1.0, label="|v_hat| (KF)")
        ax.plot(t, np.abs(r.v[m]) * 1e3, "k", lw=1.3, label="|v| true")
        dv = r.meta["params"]["Dv"] * 1e3
        ax.axhline(dv, color="C3", ls="--", lw=1.2, label=f"Dv = {dv:g} mm/s (band edge)")
        ax.set_ylim(0, max(np.abs(r.v[m]).max() * 1e3 * 1.1, 150))
        ax.set_xlim(t[0], t[-1])
        ax.set_xlabel("time [s]")
        ax.set_ylabel("speed [mm/s]")
        # strips: the true mode (row 0) and the KF label (row 1), in the friction-mode colours
        # (the label's "zero band" in the band's colour); misclassified samples marked above
        tr = r.mode[m]
        for code in range(len(MODE_NAMES)):
            sel = tr == code
            if sel.any():
                strip.fill_between(t, -0.4, 0.4, where=sel, color=plotting.MODE_COLORS[code],
                                   step="mid", lw=0, label=f"true mode: {MODE_NAMES[code]}")
        lb = lab.label[m]
        strip.fill_between(t, 0.6, 1.4, where=lb == est.LABEL_STICK,
                           color=plotting.MODE_COLORS[1], step="mid", lw=0,
                           label="KF label: zero band (stick or band)")
        strip.fill_between(t, 0.6, 1.4, where=lb == est.LABEL_SLIP,
                           color=plotting.MODE_COLORS[2], step="mid", lw=0,
                           label="KF label: slip")
        wrong = np.flatnonzero(lb != truth[m])
        strip.plot(t[wrong], np.full(wrong.size, 1.75), "x", color="k", ms=5, mew=1.2,
                   label="misclassified sample")
        strip.set_yticks([0, 1], ["true mode", "KF label"])
        strip.set_ylim(-0.6, 2.0)
        strip.grid(False)
        strip.tick_params(labelbottom=False)
        strip.set_title(f"{name} preset, pulse, Table 4 PID: KF zero-band label, accuracy "
                        f"{rep.accuracy:.4f}")
    plotting.legend_outside(fig, ncol=3)
    fs.save(fig, "zero_band_timeline",
            "Zero-band timeline: true friction mode against the KF-based stick/slip label, "
            "around the first slip episode of each preset's pulse run")
    fs.numbers["zero_band"] = numbers
    fs.sections.append(
        "## Zero band\n\nLabels from the KF (CV) estimate, point rule, k = 2, Dv = 0.12 m/s, "
        "on each preset's 40 s pulse run (Table 4 PID). 'Always stick' is the accuracy of "
        "labelling every sample in the zero band: with these slow loops it is already high, "
        "so the balanced accuracy (mean of the two recalls) is the informative number. "
        "Confusion rows: truth stick (zero band) / slip; columns: label stick / slip.\n\n"
        + _md_table(["preset", "accuracy", "balanced", "always stick", "stick: -> stick / slip",
                     "slip: -> stick / slip", "errors near (10 samples)"], rows))


# ------------------------------------------------------------------ 3. creeping test
def _creep_traces(fs, p, test, ca, true_starts):
    """Figure creep_traces: the main creeping run, whole and zoomed on a few crawls."""
    t = test.t
    fig, axs = plt.subplots(3, 2, figsize=SIZES["grid"], sharex="col")
    full = slice(0, ca.motion_end + 200)
    a, b = 5.0, 5.25
    zm = (t >= a) & (t <= b)
    ax = axs[0, 0]
    ax.plot(t[full], test.z[full] * 1e3, color="C7", lw=0.6, label="measured")
    ax.plot(t[full], test.y[full] * 1e3, "k", lw=1, label="true")
    ax.axvline(t[ca.first_motion], color="C3", ls=":", label="first motion (detected)")
    ax.set_ylabel("position [mm]")
    ax.set_title(f"Creeping test: u = 5 + {CREEP_DU} V held, A charged, B vented")
    ax.legend(loc="lower right")
    ax = axs[1, 0]
    ax.plot(t[full], test.pa[full] * 1e-3, label="Pa")
    ax.plot(t[full], test.pb[full] * 1e-3, label="Pb")
    ax.set_ylabel("absolute pressure [kPa]")
    ax.set_title("Chamber pressures")
    ax.legend(loc="center right")
    ax = axs[2, 0]
    ax.plot(t[full], test.dp[full] * 1e-3, "C0", lw=0.8, label="Pa - Pb")
    ax.axhline(p.Fsfmax / p.A * 1e-3, color="k", ls="--", lw=1, label="true Fsfmax / A")
    ax.axhline(ident.FIG10_PRESSURE["stop"] * 1e-3, color="C3", ls=":", lw=1,
               label="paper's stop pressure, 45 kPa")
    ax.set_ylabel("Pa - Pb [kPa]")
    ax.set_xlabel("time [s]")
    ax.set_title("Pressure difference: up to the breakaway value, then flat")
    ax.legend(loc="center right")
    ax = axs[0, 1]
    ax.plot(t[zm], (test.z[zm] - test.y[zm][0]) * 1e6, ".", ms=2, color="C7", label="measured")
    ax.plot(t[zm], (test.y[zm] - test.y[zm][0]) * 1e6, "k", lw=1, label="true")
    ax.set_ylabel(f"position - y({a:g} s) [um]")
    ax.set_title(f"Zoom {a:g}-{b:g} s: crawl after crawl")
    ax.legend(loc="upper left")
    ax = axs[1, 1]
    ax.fill_between(t[zm], (ca.v_hat - 2 * ca.v_std)[zm] * 1e3,
                    (ca.v_hat + 2 * ca.v_std)[zm] * 1e3, color="C1", alpha=0.25,
                    label="RTS +/- 2 sigma")
    ax.plot(t[zm], ca.v_hat[zm] * 1e3, "C1", lw=1, label="RTS estimate")
    ax.plot(t[zm], test.v[zm] * 1e3, "k", lw=1, label="true")
    ax.set_ylabel("velocity [mm/s]")
    ax.set_title("Velocity: humps ended by the instant re-stick")
    ax.set_ylim(top=ax.get_ylim()[1] + 8)      # room for the legend above the humps
    ax.legend(loc="upper center", ncol=3)
    ax = axs[2, 1]
    ax.plot(t[zm], test.dp[zm] * 1e-3, "C0", lw=1, label="Pa - Pb")
    ax.axhline(p.Fsfmax / p.A * 1e-3, color="k", ls="--", lw=1, label="true Fsfmax / A")
    bz = ca.starts[(t[ca.starts] >= a) & (t[ca.starts] <= b)]
    ax.plot(t[bz], test.dp[bz] * 1e-3, "v", color="C3", label="detected crawl start/end")
    tz = true_starts[(t[true_starts] >= a) & (t[true_starts] <= b)]
    ax.plot(t[tz], np.full(tz.size, p.Fsfmax / p.A * 1e-3 - 0.15), "^", color="k", ms=4,
            label="true re-stick (simulator)")
    for axx in axs[:, 1]:
        for k in bz:
            axx.axvline(t[k], color="C3", lw=0.5, alpha=0.5)
    ax.set_ylabel("Pa - Pb [kPa]")
    ax.set_xlabel("time [s]")
    ax.set_title("Pressure difference: arches with cusps at Fsfmax / A")
    ax.set_ylim(top=ax.get_ylim()[1] + 0.3)    # room for the legend above the arches
    ax.legend(loc="upper center", ncol=2)
    fs.save(fig, "creep_traces",
            "Creeping test on the model: position, pressures and, zoomed, the crawls (velocity "
            "humps, pressure arches) with the detected crawl boundaries")


def _creep_sweep(fs, p):
    """The creeping test at each charge rate of CREEP_SWEEP: the table rows, the columns of
    creep_rates.csv (written here), and the fastest run with its analysis."""
    rows, cols = [], {k: [] for k in ("du", "F_break", "F_first", "F_stop", "F_stop_min",
                                      "speed", "period", "slip_fraction")}
    for du in CREEP_SWEEP:
        tt = ident.creeping_test(p, du=du, t_end=6.0, rng=SEED)
        a_ = tt.analyse()
        if du == max(CREEP_SWEEP):
            fast, fast_a = tt, a_
        slip = float(np.mean(tt.mode[a_.first_motion:a_.motion_end] == wb.model.SLIP))
        vals = (du, a_.Fsfmax, a_.F_first, a_.F_stop, a_.F_stop_min, a_.creep_speed,
                a_.crawl_period, slip)
        for k, x in zip(cols, vals):
            cols[k].append(x)
        rows.append([f"{du:g}", f"{a_.Fsfmax:.3f}", f"{a_.F_first:.3f}", f"{a_.F_stop:.3f}",
                     f"{a_.F_stop_min:.3f}",
                     f"{a_.creep_speed * 1e3:.1f}", f"{a_.crawl_period * 1e3:.0f}",
                     f"{slip:.3f}", a_.n_crawls])
    fs.csv("creep_rates", cols, header="creeping test against the valve opening du [V]: "
           "breakaway (median of crawl starts), first-motion, median and smallest stop force "
           "[N], mean creep speed [m/s], median "
           "crawl duration [s], fraction of samples in slip")
    return rows, cols, fast, fast_a


def _creep_rates_figure(fs, p, cols):
    """Figure creep_rates: the creep forces, speed and crawl duration against du."""
    fig, axs = plt.subplots(1, 2, figsize=SIZES["wide"])
    du = np.array(cols["du"])
    ax = axs[0]
    ax.plot(du, cols["F_break"], "o-", label="breakaway (median of crawl starts)")
    ax.plot(du, cols["F_first"], "d-", color="C4", label="first motion")
    ax.plot(du, cols["F_stop"], "s--", label="stop (median of crawl ends)")
    ax.plot(du, cols["F_stop_min"], "v-", label="stop (smallest)")
    ax.axhline(p.Fsfmax, color="k", ls="--", lw=1, label=f"true Fsfmax {p.Fsfmax:g} N")
    ax.axhline(p.Fdf + p.beta * p.Dv, color="C3", ls=":", lw=1,
               label=f"Fdf + beta Dv = {p.Fdf + p.beta * p.Dv:.2f} N")
    ax.axhline(p.Fdf, color="C2", ls=":", lw=1, label=f"Fdf = {p.Fdf:g} N")
    ax.set_xlabel("valve opening du [V]")
    ax.set_ylabel("force A (Pa - Pb) [N]")
    ax.annotate("crawls leave the zero band:\nstops below Fsfmax, short dwells;\n"
                "starts read at the stops", xy=(0.5, cols["F_break"][-1]), xytext=(0.27, 29.0),
                arrowprops=dict(arrowstyle="->", lw=0.8))
    ax.set_title("Creep forces against the charge rate")
    plotting.legend_outside(fig, ax)
    ax = axs[1]
    ax.plot(du, np.array(cols["speed"]) * 1e3, "o-", color="C0", label="mean creep speed")
    ax.set_ylabel("mean creep speed [mm/s]", color="C0")
    ax2 = ax.twinx()
    ax2.plot(du, np.array(cols["period"]) * 1e3, "s-", color="C1", label="median crawl duration")
    ax2.set_ylabel("median crawl duration [ms]", color="C1")
    ax2.grid(False)
    ax.set_xlabel("valve opening du [V]")
    ax.set_title("Creep speed and crawl duration against the charge rate")
    fs.save(fig, "creep_rates",
            "Creeping test against the charge rate: breakaway and stop forces, creep speed "
            "and crawl duration")


def _creep_prose(fs, p, test, ca, rows, fast, fast_a):
    """The creeping-test section: its numbers from the runs, each checked by a claim."""
    hump = np.percentile((ca.ends - ca.starts) * test.sensor.Ts * 1e3, [25, 75])
    du_fast, v_fast = max(CREEP_SWEEP), float(np.abs(fast.v).max())
    f_stops = fast_a.dp_end * p.A
    dwell = _stick_dwells(fast.mode, fast_a.first_motion, fast_a.motion_end) \
        * fast.sensor.Ts * 1e3
    f_paper_stop = p.A * ident.FIG10_PRESSURE["stop"]
    _claim(np.abs(test.v).max() < p.Dv, f"the du = {CREEP_DU:g} V creep stays inside the "
                                        f"zero band")
    _claim(v_fast > p.Dv, f"du = {du_fast:g} V leaves the zero band")
    _claim(f_stops.max() < p.Fsfmax, f"du = {du_fast:g} V stops below Fsfmax")
    _claim(dwell.size > 0 and dwell.min() > 1, f"du = {du_fast:g} V dwells at the stops")
    _claim(fast_a.Fsfmax < p.Fsfmax, f"the 'breakaway' reading drops at du = {du_fast:g} V")
    _claim(f_paper_stop < p.Fdf, "the paper's stop force is below Fdf")
    fs.sections.append(
        "## Creeping test\n\n"
        "u = 5 + du V held from rest at y = -90 mm with both chambers at atmosphere; port B "
        "open to the atmosphere (main run 12 s, sweep 6 s each). Crawls are "
        f"separated at the minima of the RTS velocity ({ident.CREEP_ACCEL_STD:g} m/s^2 process "
        "noise) and snapped to "
        "the pressure trace's cusp within 6 samples; the force is A (Pa - Pb) there. In the "
        "model every crawl starts and ends at Fsfmax: the re-stick happens the instant "
        "A (Pa - Pb) falls through Fsfmax, which is also where the next breakaway happens, so "
        f"crawls follow without dwell (velocity humps of {hump[0]:.0f}-{hump[1]:.0f} ms, the "
        "interquartile range) and the 'minimum sliding "
        "friction' of the creeping test is Fsfmax again. This holds whatever Fdf and beta "
        f"are, because creep speeds stay far inside the zero band (Dv = {p.Dv:g} m/s), where "
        "the sliding law is never used. Only a charge fast enough to leave the zero band "
        f"(du = {du_fast:g} V: peaks of {v_fast:.2f} m/s) gives real stick-slip: stops at "
        f"{f_stops.min():.1f}-{f_stops.max():.1f} N after the "
        f"slip excursion, dwells of {dwell.min():.0f}-{dwell.max():.0f} ms, breakaway again "
        "at Fsfmax. The analysis assumes "
        "no dwell and then reads the crawl starts at the stops (the 'breakaway' column drops "
        f"to {fast_a.Fsfmax:.1f} N); the first-motion force stays a breakaway reading. The "
        f"paper's stop at {ident.FIG10_PRESSURE['stop'] / 1e6:g} MPa ({f_paper_stop:.1f} N, "
        "below its own Fdf) has no counterpart in this friction law: it "
        "needs sliding friction well below Fsfmax at creep speeds.\n\n"
        + _md_table(["du [V]", "breakaway [N]", "first motion [N]", "stop, median [N]",
                     "stop, min [N]",
                     "creep speed [mm/s]", "crawl [ms]", "slip fraction", "crawls"], rows))


def _creep(fs):
    p = wb.ServoParams.consistent()
    test = ident.creeping_test(p, du=CREEP_DU, t_end=12.0, rng=SEED)
    ca = test.analyse()
    t = test.t
    true_starts = test.true_crawl_starts()
    fs.csv("creep_crawls", {"t_start": t[ca.starts], "t_end": t[ca.ends],
                            "dp_start": ca.dp_start, "dp_end": ca.dp_end,
                            "distance": test.z[ca.ends] - test.z[ca.starts]},
           header=f"crawls found in the creeping test (consistent preset, u = 5 + {CREEP_DU} V)"
                  "\nt [s], dp = Pa - Pb [Pa] at the crawl start/end, distance (measured) [m]")
    _creep_traces(fs, p, test, ca, true_starts)
    numbers = dict(du_V=CREEP_DU, Fsfmax_N=round(ca.Fsfmax, 3), F_stop_N=round(ca.F_stop, 3),
                   F_stop_min_N=round(ca.F_stop_min, 3), F_first_motion_N=round(ca.F_first, 3),
                   n_crawls_detected=ca.n_crawls,
                   n_crawls_true=int(np.sum(true_starts <= ca.motion_end)),
                   crawl_period_ms=round(ca.crawl_period * 1e3, 1),
                   creep_speed_mm_s=round(ca.creep_speed * 1e3, 2),
                   first_motion_s=dict(detected=round(t[ca.first_motion], 3),
                                       true=round(float(t[np.argmax(test.v > 0)]), 3)))
    fs.numbers["creep"] = numbers

    # charge-rate sweep
    rows, cols, fast, fast_a = _creep_sweep(fs, p)
    _creep_rates_figure(fs, p, cols)
    fs.numbers["creep_sweep_F_stop_min_N"] = {f"{d:g}": round(x, 3)
                                              for d, x in zip(cols["du"], cols["F_stop_min"])}
    # the numbers the prose quotes, from the runs above
    _creep_prose(fs, p, test, ca, rows, fast, fast_a)


# ------------------------------------------------------------------ 4. friction fit
#: Top of the friction-force axes [N]: the laws reach 55 N, the legends sit above them.
F_TOP = 85.0


def _law(fdf, beta, nd=3):
    """A sliding-friction law F = Fdf + beta v as a legend text, with units."""
    return f"{fdf:.{nd}f} N + {beta:.{nd}f} N s/m x v"


def _friction_figure(fs, p, idf, t1):
    """Figure friction_fit: the constant-pressure tests, the fit on the simulator, and Table 1."""
    fig, axs = plt.subplots(1, 3, figsize=SIZES["wide"])
    ax = axs[0]
    for i, (run, sp) in enumerate(zip(idf.runs, idf.speeds)):
        m = slice(0, sp.window.stop + 60)
        ax.plot(run.t[m], sp.v_hat[m], color=f"C{i}", lw=0.7,
                label=f"dp = {run.dp_set * 1e-3:.1f} kPa")
        ax.plot(run.t[sp.window], np.full(sp.window.stop - sp.window.start, sp.v), "k", lw=1.5)
    ax.plot([], [], "k", lw=1.5, label="steady window, mean")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("KF velocity [m/s]")
    ax.set_title("Constant-pressure tests: KF velocity")
    ax.set_ylim(-0.05, 0.8)                    # room for the legend above the traces
    ax.legend(loc="upper center", ncol=2)
    ax = axs[1]
    vv = np.linspace(0, 0.55, 200)
    ax.plot([s.v for s in idf.speeds], [s.force for s in idf.speeds], "o", color="C0",
            label="tests (KF speed, A mean dp)")
    ax.plot(vv, idf.fit.predict(vv), "C0-", lw=1,
            label=f"fit: {_law(idf.fit.Fdf, idf.fit.beta)}")
    vs = vv[vv > p.Dv]
    ax.plot(vs, p.Fdf + p.beta * vs, "k--", lw=1, label="true slip law (|v| > Dv)")
    ax.plot([0, p.Dv, p.Dv], [p.Fsfmax, p.Fsfmax, 0], "k:", lw=1,
            label="zero band: static law up to Fsfmax")
    ax.plot([0], [idf.estimates["Fsfmax"]], "r^", label="Fsfmax from the creeping test")
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel("friction force [N]")
    ax.set_title("Friction fit on the simulator")
    ax.set_ylim(0, F_TOP)
    ax.legend(loc="upper left")
    ax = axs[2]
    vv = np.linspace(0, 0.65, 200)
    ax.plot(ident.TABLE1_SPEED, ident.TABLE1_AREA * ident.TABLE1_PRESSURE, "o", color="C1",
            label="Table 1 (490.87 mm^2 x p)")
    ax.plot(vv, t1.predict(vv), "C1-", lw=1,
            label=f"least squares: {_law(t1.Fdf, t1.beta, 2)}")
    ax.plot(vv, 26.298 + 44.898 * vv, "k--", lw=1, label=f"consistent: {_law(26.298, 44.898)}")
    ax.plot(vv, 2.6298 + 4.4898 * vv, "C3:", lw=1.5,
            label=f"Table 2 printed: {_law(2.6298, 4.4898, 4)}")
    ax.plot([0], [ident.TABLE1_AREA * ident.FIG10_PRESSURE["breakaway"]], "k^",
            label="Fig. 10 breakaway, 0.065 MPa")
    ax.plot([0], [ident.TABLE1_AREA * ident.FIG10_PRESSURE["stop"]], "kv",
            label="Fig. 10 stop, 0.045 MPa")
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel("friction force [N]")
    ax.set_title("Table 1 and what Table 2 makes of it")
    ax.set_ylim(0, F_TOP)
    ax.legend(loc="upper left")
    fs.save(fig, "friction_fit",
            "Constant-pressure tests and the friction fit: simulated (known truth) and the "
            "paper's Table 1")


def _friction(fs):
    p = wb.ServoParams.consistent()
    idf = ident.identify_friction(p, rng=SEED)
    robust = ident.identify_friction(
        p, sensor=est.SensorModel(linearity=5e-4), rng=SEED + 1)
    # the robustness variant with 500 Pa of pressure-sensor noise (crawls then not snapped)
    noisy = ident.identify_friction(p, rng=SEED + 2, du=CREEP_DU, pressure_std=PRESSURE_STD)
    est_n = {k: noisy.estimates[k] for k in ("Fsfmax", "Fdf", "beta")}

    truth = idf.truth
    fit_err = max(abs(idf.relative_error[k]) for k in ("Fdf", "beta"))
    fs_err = idf.relative_error["Fsfmax"]
    _claim(fs_err > 0, "the creep estimate of Fsfmax is high")
    rows = []
    for k in ("Fsfmax", "Fdf", "beta"):
        unit = "N s/m" if k == "beta" else "N"
        rows.append([k, unit, f"{truth[k]:.4g}", f"{idf.estimates[k]:.4f}",
                     f"{idf.relative_error[k]:+.2e}", f"{robust.estimates[k]:.4f}",
                     f"{robust.relative_error[k]:+.2e}", f"{est_n[k]:.4f}",
                     f"{(est_n[k] - truth[k]) / truth[k]:+.2e}"])
    fs.numbers["friction_identification"] = dict(
        truth=truth, estimates={k: round(v, 4) for k, v in idf.estimates.items()},
        relative_error={k: float(f"{v:.3g}") for k, v in idf.relative_error.items()},
        bow_0p05pct_relative_error={k: float(f"{v:.3g}")
                                    for k, v in robust.relative_error.items()},
        pressure_noise_500Pa_relative_error={
            k: float(f"{(est_n[k] - truth[k]) / truth[k]:.3g}") for k in est_n})
    pts = idf.as_dict()["points"]
    fs.csv("friction_points", {k: [q[k] for q in pts] for k in ("dp_set", "force", "v",
                                                                 "v_line", "v_sem", "v_true",
                                                                 "drift")},
           header="constant-pressure tests, consistent preset, seed 0: set pressure difference "
                  "[Pa], force A mean(Pa - Pb) [N], KF steady speed, line-fit speed, its "
                  "standard error, the simulator's steady speed [m/s], relative velocity drift "
                  "over the window [-]")

    t1 = ident.table1_fit()
    t1_pi = ident.table1_fit(ident.AREA_PI_314)
    t2 = ident.table2_from_table1()
    fs.csv("table1", {"pressure_Pa": ident.TABLE1_PRESSURE, "speed_m_s": ident.TABLE1_SPEED,
                      "force_N": ident.TABLE1_AREA * ident.TABLE1_PRESSURE,
                      "residual_N": ident.TABLE1_AREA * ident.TABLE1_PRESSURE
                      - t1.predict(ident.TABLE1_SPEED)},
           header="the paper's Table 1; force = 490.87 mm^2 x pressure; residual of the "
                  "least-squares line")
    fs.numbers["table1_fit"] = dict(Fdf_N=round(t1.Fdf, 3), beta_N_s_m=round(t1.beta, 3),
                                    Fdf_std=round(t1.Fdf_std, 3),
                                    beta_std=round(t1.beta_std, 3),
                                    rms_residual_N=round(t1.rms_residual, 3), r2=round(t1.r2, 4))
    fs.numbers["table2_reproduced_x0p1_with_pi_3p14"] = {k: round(v, 4) for k, v in t2.items()}

    _friction_figure(fs, p, idf, t1)
    fs.sections.append(
        "## Friction identification\n\n"
        "Creeping test (du = 0.1 V) for Fsfmax; six constant-pressure tests at 1.02..1.5 x the "
        "breakaway pressure found (regulator modelled by 1 m^3 buffer volumes, valve closed), "
        "steady speed = mean KF velocity over the second half of each run's motion, fitted by "
        "least squares. Default sensor, seed 0; then with the sensor's 0.05 % linearity bow "
        f"(seed 1), and with {PRESSURE_STD:g} Pa white noise on both pressure transducers "
        "(seed 2, one child generator per test as `identify_friction(pressure_std=...)` "
        "draws it; the crawl boundaries are then not snapped to the pressure cusp).\n\n"
        + _md_table(["parameter", "unit", "truth", "estimate", "rel. error", "with bow",
                     "rel. error", f"with {PRESSURE_STD:g} Pa p-noise", "rel. error"], rows)
        + "\n\nThe slip law of the model is exactly linear and the KF is unbiased at constant "
          f"speed, so the fit recovers Fdf and beta to {fit_err:.1g} (relative); the creep "
          f"estimate of Fsfmax is {100 * fs_err:.2g} % high (the pressure is read at the first "
          "sample after the re-stick).\n\n"
          "### Table 1\n\n"
        + _md_table(["", "Fdf [N]", "beta [N s/m]", "Fsfmax [N]"], [
            ["least squares, A = 490.87 mm^2", f"{t1.Fdf:.2f} +/- {t1.Fdf_std:.2f}",
             f"{t1.beta:.2f} +/- {t1.beta_std:.2f}", "-"],
            ["least squares, A = 3.14 x 12.5^2 mm^2", f"{t1_pi.Fdf:.2f}", f"{t1_pi.beta:.3f}",
             "-"],
            ["Table 2 as printed", "2.6298", "4.4898", "3.1891"],
            ["consistent preset (x10)", "26.298", "44.898", "31.891"],
            ["3.14 x 12.5^2 mm^2 x {p_1, LS slope, 0.065 MPa} / 10",
             f"{t2['Fdf']:.4f}", f"{t2['beta']:.4f}", f"{t2['Fsfmax']:.4f}"]])
        + f"\n\nThe fit's intercept is {t1.Fdf:.2f} N, not 26.3 N: Table 2's Fdf is the first "
          "row's force (A x 0.0536 MPa), not the intercept, and it is printed 10x small. All "
          "three printed values are reproduced to their last digit by the area 490.625 mm^2 "
          "(pi taken as 3.14) times the first pressure, the least-squares pressure slope and "
          "Fig. 10's breakaway pressure, divided by 10. Read as a law, Table 2's consistent "
          "values put the steady speed at 0.0536 MPa at 0 m/s, not at Table 1's 0.152 m/s: "
          "the consistent slip law lies 6.6-9.2 N above every Table 1 point (right panel). The "
          f"fit line has residuals of {t1.rms_residual:.2f} N RMS (r^2 = {t1.r2:.3f}).")


# ------------------------------------------------------------------ 5. closed loop
def _activity(t, r, y, u):
    """Tracking and valve-activity numbers; the RMS increment leaves out the three samples
    after each reference edge (whose Kp x step jumps would otherwise dominate it)."""
    du = np.diff(u)                       # du[i] = u[i+1] - u[i]: the action of sample i+1
    keep = np.ones(du.size, dtype=bool)
    for e in (metrics.find_edges(r) if metrics.is_piecewise_constant(r) else []):
        keep[max(e - 1, 0):e + 2] = False
    return dict(iae=metrics.iae(t, r - y), rms=metrics.rms_error(t, r - y),
                tv_u=metrics.total_variation(u),
                rms_du=float(np.sqrt(np.mean(du[keep] ** 2))),
                centre_crossings=int(np.sum(np.diff(np.sign(u - 5.0)) != 0)))


def _closed_loop_traces_figure(fs, traces):
    """Figure closed_loop_traces: the pulse runs with the noisy sensor against the noise-free."""
    fig, axs = plt.subplots(3, 2, figsize=SIZES["grid"], sharex=True)
    for j, key in enumerate(["pulse: PID (Table 4)", "pulse: RBF-PID (Table 5)"]):
        v = traces[key]
        clean = v["noise-free"][0]
        ax = axs[0, j]
        ax.plot(clean.t, clean.r * 1e3, "k:", lw=1, label="reference")
        ax.plot(clean.t, clean.y * 1e3, "k", lw=1.2, label="noise-free")
        for vname, col in (("measured", "C0"), ("kf", "C1")):
            ax.plot(v[vname][0].t, v[vname][0].y * 1e3, color=col, lw=0.8, ls="--")
        ax.set_ylabel("position [mm]")
        ax.set_title(f"{key}: position")
        # the change each sensor makes against the noise-free run: position, valve command
        for ax, sig, scale, lw, ylabel, what in (
                (axs[1, j], "y", 1e6, 0.8, "y - y(noise-free) [um]", "the position"),
                (axs[2, j], "u", 1e3, 0.5, "u - u(noise-free) [mV]", "the valve command")):
            for vname, col in (("measured", "C0"), ("kf", "C1")):
                ax.plot(clean.t, (getattr(v[vname][0], sig) - getattr(clean, sig)) * scale,
                        color=col, lw=lw, label=FEEDS[vname])
            ax.set_ylabel(ylabel)
            ax.set_title(f"Effect of the sensor on {what}")
        axs[2, j].set_xlabel("time [s]")
    plotting.legend_outside(fig, ncol=4)
    fs.save(fig, "closed_loop_traces",
            "Closed loop with the noisy sensor (pulse, Table 4 PID and Table 5 RBF-PID): "
            "position, its change against the noise-free run, and the valve command")


def _closed_loop_metrics_figure(fs, out):
    """Figure closed_loop_metrics: IAE, TV(u) and command deviation per controller and feed."""
    fig, axs = plt.subplots(1, 3, figsize=SIZES["wide"])
    keys = list(out)
    x = np.arange(len(keys))
    for ax, (metric, label) in zip(axs, (("d_iae_pct", "IAE change [%]"),
                                         ("d_tv_u_pct", "TV(u) change [%]"),
                                         ("rms_u_change_mV", "RMS(u - u noise-free) [mV]"))):
        for i, (vname, col) in enumerate((("measured", "C0"), ("kf", "C1"))):
            ax.bar(x + (i - 0.5) * 0.38, [out[k][vname][metric] for k in keys], 0.38,
                   color=col, label=FEEDS[vname])
        ax.set_xticks(x, [SHORT[k] for k in keys])
        ax.set_ylabel(label)
        ax.axhline(0, color="k", lw=0.6)
    plotting.legend_outside(fig, axs[0])
    axs[0].set_title("Tracking: IAE change from the noisy sensor")
    axs[1].set_title("Valve activity: total variation change")
    axs[2].set_title("Command deviation from the noise-free run")
    fs.save(fig, "closed_loop_metrics",
            "Closed-loop metrics with the noisy sensor against the noise-free run, per "
            "controller and variant")


def _closed_loop(fs):
    plant = wb.Plant()
    cases = [("pulse", "PID (Table 4)", wb.IncrementalPID.table4, wb.reference.pulse()),
             ("pulse", "RBF-PID (Table 5)", wb.RBFTunedPID.table5, wb.reference.pulse()),
             ("sine", "PID (Table 6 initial gains)", wb.IncrementalPID.table6,
              wb.reference.sine()),
             ("sine", "RBF-PID (Table 6)", wb.RBFTunedPID.table6, wb.reference.sine())]
    rows, out, traces = [], {}, {}
    cols = {k: [] for k in ("case", "variant", "iae", "rms", "tv_u", "rms_du",
                            "centre_crossings", "rms_u_change", "zero_band_accuracy")}
    for ci, (ref_name, cname, make, ref) in enumerate(cases):
        clean = wb.simulate(plant, make(), ref, T_LOOP)
        base = _activity(clean.t, clean.r, clean.y, clean.u)
        variants = {"noise-free": (clean, base, None)}
        for feed in ("measured", "kf"):
            mc = est.MeasuredController(make(), feed=feed)
            res = wb.simulate(plant, mc, ref, T_LOOP, sensors=wb.Sensors.noisy(seed=SEED))
            act = _activity(res.t, res.r, res.y, res.u)
            rep = est.compare_zero_band(mc.zero_band(res), res.mode)
            variants[feed] = (res, act, rep)
        # seed spread of the measured-position variant
        spread = []
        for seed in (1, 2):
            res = wb.simulate(plant, make(), ref, T_LOOP, sensors=wb.Sensors.noisy(seed=seed))
            spread.append(_activity(res.t, res.r, res.y, res.u))
        key = f"{ref_name}: {cname}"
        traces[key] = variants
        out[key] = {}
        for vname, (res, act, rep) in variants.items():
            du_u = float(np.sqrt(np.mean((res.u - clean.u) ** 2)))
            acc = rep.accuracy if rep is not None else np.nan
            out[key][vname] = dict(
                iae_m_s=float(f"{act['iae']:.6g}"), rms_mm=round(act["rms"] * 1e3, 4),
                tv_u_V=round(act["tv_u"], 4), rms_du_mV=round(act["rms_du"] * 1e3, 4),
                centre_crossings=act["centre_crossings"],
                rms_u_change_mV=round(du_u * 1e3, 4),
                d_iae_pct=round(100 * (act["iae"] / base["iae"] - 1), 3),
                d_tv_u_pct=round(100 * (act["tv_u"] / base["tv_u"] - 1), 2),
                zero_band_accuracy=None if rep is None else round(acc, 5))
            rows.append([key, vname, f"{act['iae']:.5f}", f"{act['rms'] * 1e3:.3f}",
                         f"{100 * (act['iae'] / base['iae'] - 1):+.3f}",
                         f"{act['tv_u']:.3f}", f"{100 * (act['tv_u'] / base['tv_u'] - 1):+.1f}",
                         f"{act['rms_du'] * 1e3:.3f}", act["centre_crossings"],
                         f"{du_u * 1e3:.3f}", "-" if rep is None else f"{acc:.4f}"])
            for k, x in (("case", ci), ("variant", ("noise-free", "measured", "kf").index(vname)),
                         ("iae", act["iae"]), ("rms", act["rms"]), ("tv_u", act["tv_u"]),
                         ("rms_du", act["rms_du"]), ("centre_crossings", act["centre_crossings"]),
                         ("rms_u_change", du_u), ("zero_band_accuracy", acc)):
                cols[k].append(x)
        out[key]["measured_seed_spread"] = dict(
            d_iae_pct=[round(100 * (s["iae"] / base["iae"] - 1), 3) for s in spread],
            d_tv_u_pct=[round(100 * (s["tv_u"] / base["tv_u"] - 1), 2) for s in spread])
    fs.numbers["closed_loop"] = out
    fs.csv("closed_loop", cols,
           header="closed loop, 20 s, consistent preset; case: 0 pulse PID T4, 1 pulse RBF T5, "
                  "2 sine PID T6, 3 sine RBF T6; variant: 0 noise-free, 1 measured position, "
                  "2 KF-filtered position\niae [m s], rms [m], tv_u = sum |du| [V], rms_du [V], "
                  "centre_crossings = sign changes of u - 5 V, rms_u_change = RMS(u - "
                  "u_noise-free) [V], zero_band_accuracy (online KF labels) [-]")
    fs.sections.append(
        "## Closed loop with the measured position\n\n"
        f"Consistent preset, {T_LOOP:g} s (one pulse period; the sine at 0.5 rad/s covers "
        "1.6 periods), default sensor, seed 0. 'measured': the controller gets the quantised, "
        "noisy position; 'kf': the online Kalman filter's position estimate. IAE and RMS are "
        "of r - y with the true y (workbench.metrics, left rectangle rule); valve activity as "
        "total variation sum |u(k+1) - u(k)|, RMS of the increment (without the three samples "
        "at each reference edge), the number of times the "
        "command crosses the 5 V centre, and the RMS difference from the noise-free command. "
        "Zero-band accuracy: the online KF labels against the true mode.\n\n"
        + _md_table(["case", "variant", "IAE [m s]", "RMS [mm]", "dIAE [%]", "TV(u) [V]",
                     "dTV [%]", "RMS du [mV]", "5 V crossings", "RMS(u - u0) [mV]",
                     "zero band acc."], rows))

    _closed_loop_traces_figure(fs, traces)

    _closed_loop_metrics_figure(fs, out)


def build(fs) -> None:
    """Build the estimation figure set into ``fs``."""
    res, f = _velocity(fs)
    _zero_band(fs, res, f)
    _creep(fs)
    _friction(fs)
    _closed_loop(fs)
