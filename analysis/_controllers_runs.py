"""Settings, runs and tables of the controllers study (:mod:`analysis.controllers`).

The study's settings (presets, run length, sample time, band, long runs, noise, robustness
variants, labels and colours), the comparison runs of the PID and the RBF-tuned PID, the
metrics tables (CSV and Markdown), the long runs, the robustness ensembles and the noise runs.
"""
from __future__ import annotations

import math

import numpy as np

import workbench as wb
from workbench import linear, metrics
from workbench.model.plant import ENDSTOP
from workbench.plotting import OKABE_ITO, PALETTE

PRESETS = ("consistent", "paper")
T_END = 40.0
TS = 1e-3
BAND = 1e-3
#: Sine period [s] (omega = 0.5 rad/s).
SINE_PERIOD = 4.0 * math.pi
#: Frozen-gain sampling interval [s].
GAIN_DT = linear.GAIN_DT
#: Positions of the rest points for the "current position" linearization [m].
Y_GRID = linear.Y_GRID
#: Length of the long runs [s] and their window [s] (two pulse periods).
T_LONG = 400.0
WINDOW = 40.0
#: Measurement noise std [m] and its seed.
NOISE_STD = 1e-4
NOISE_SEED = 20240505
#: The Gaussian noise case's label (its key among the noise runs).
NOISE = f"N(0, {NOISE_STD * 1e3:g} mm)"
#: Robustness: each parameter moved by -MOVE and +MOVE (a fraction); the variants as
#: (label, field, factor).
MOVE = 0.2
VARIANTS = (("nominal", None, 1.0),) + tuple(
    (f"{name} {100 * (k - 1):+.0f} %", name, k) for name in ("mass", "C", "Ps")
    for k in (1.0 - MOVE, 1.0 + MOVE))
#: The references of the two comparisons (Sections 5.1 and 5.2 of the paper), whose settings
#: the captions and headers quote.
PULSE = wb.reference.pulse()
SINE = wb.reference.sine()
#: The pulse's upper level [m].
PULSE_HIGH = PULSE.settings["amplitude"] + PULSE.settings["bias"]
#: Kp of Table 4's and Table 6's PIDs [V/m], which the labels quote.
KP4 = wb.IncrementalPID.table4().kp
KP6 = wb.IncrementalPID.table6().kp
#: The share of a segment (or run) over which the steady-state error is taken (the default of
#: workbench.metrics).
SS_FRACTION = metrics.TrackingMetrics.ss_fraction


def pulse_edges():
    """The times [s] of the pulse's edges over a run of T_END."""
    t = np.arange(round(T_END / TS)) * TS
    return t[metrics.find_edges(PULSE(t))]


LABELS = {
    "pid4": f"PID, Table 4 (Kp {KP4:g})",
    "rbf5": "RBF-tuned PID, Table 5",
    "pid_rbf5_end": "PID at the RBF's final gains",
    "pid6": f"PID, Table 6 gains (Kp {KP6:g})",
    "rbf6": "RBF-tuned PID, Table 6",
    "pid_rbf6_end": "PID at the RBF's final gains",
}
GREY = PALETTE[7]
#: Colours (Okabe-Ito, workbench.plotting): the PID blue, the RBF-tuned PID vermillion, the fixed
#: PID at the RBF's final gains grey; on the sine the PID is green.
COLORS = {"pid4": OKABE_ITO["blue"], "rbf5": OKABE_ITO["vermillion"], "pid_rbf5_end": GREY,
          "pid6": OKABE_ITO["blue"], "rbf6": OKABE_ITO["vermillion"], "pid_rbf6_end": GREY}
SINE_COLORS = dict(COLORS, pid4=OKABE_ITO["bluish green"])


# ----------------------------------------------------------------------------- runs
def _pulse_controllers():
    return {"pid4": wb.IncrementalPID.table4(), "rbf5": wb.RBFTunedPID.table5()}


def _sine_controllers():
    return {"pid6": wb.IncrementalPID.table6(), "pid4": wb.IncrementalPID.table4(),
            "rbf6": wb.RBFTunedPID.table6()}


def _final_gains(res):
    rec = res.internals
    return float(rec["kp"][-1]), float(rec["ki"][-1]), float(rec["kd"][-1])


def _run_all(params):
    """The comparison runs of one preset: {"pulse": {key: res}, "sine": {key: res}}."""
    plant = wb.Plant(params)
    out = {"pulse": {}, "sine": {}}
    for key, c in _pulse_controllers().items():
        out["pulse"][key] = wb.simulate(plant, c, wb.reference.pulse(), T_END, Ts=TS)
    out["pulse"]["pid_rbf5_end"] = wb.simulate(
        plant, wb.IncrementalPID(*_final_gains(out["pulse"]["rbf5"])), wb.reference.pulse(),
        T_END, Ts=TS)
    for key, c in _sine_controllers().items():
        out["sine"][key] = wb.simulate(plant, c, wb.reference.sine(), T_END, Ts=TS)
    out["sine"]["pid_rbf6_end"] = wb.simulate(
        plant, wb.IncrementalPID(*_final_gains(out["sine"]["rbf6"])), wb.reference.sine(),
        T_END, Ts=TS)
    return out


def _sine_windows():
    return [k * SINE_PERIOD for k in range(1, int(T_END / SINE_PERIOD) + 1)
            if k * SINE_PERIOD < T_END]


# ----------------------------------------------------------------------------- tables
PULSE_COLS = [("controller", None, None), ("edge_t_s", "t_start", 1.0),
              ("y_edge_mm", "y_start", 1e3),
              ("target_mm", "r", 1e3), ("rise_time_s", "rise_time", 1.0),
              ("t_1mm_s", "t_band", 1.0), ("settling_1mm_s", "settling_time", 1.0),
              ("overshoot_mm", "overshoot", 1e3), ("ss_error_mm", "ss_error", 1e3),
              ("iae_mm_s", "iae", 1e3), ("itae_mm_s2", "itae", 1e3), ("rms_mm", "rms", 1e3)]


def _pulse_rows(preset, runs):
    rows = []
    for key in ("pid4", "rbf5", "pid_rbf5_end"):
        m = metrics.tracking_metrics(runs[key], band=BAND)
        for seg in m.segments:
            row = dict(preset=preset, controller=key, segment=seg["kind"])
            for col, k, s in PULSE_COLS[1:]:
                row[col] = seg[k] * s
            rows.append(row)
        row = dict(preset=preset, controller=key, segment="overall", edge_t_s=math.nan,
                   y_edge_mm=math.nan, target_mm=math.nan)
        sm = m.summary()
        row.update(rise_time_s=sm["mean_rise_time"], t_1mm_s=sm["mean_t_band"],
                   settling_1mm_s=sm["mean_settling_time"], overshoot_mm=sm["mean_overshoot"] * 1e3,
                   ss_error_mm=m.overall["ss_error"] * 1e3, iae_mm_s=m.overall["iae"] * 1e3,
                   itae_mm_s2=m.overall["itae"] * 1e3, rms_mm=m.overall["rms"] * 1e3)
        rows.append(row)
    return rows


SINE_COLS = ["iae_mm_s", "itae_mm_s2", "rms_mm", "max_abs_error_mm", "ss_error_mm",
             "rms_period1_mm", "rms_period2_mm", "rms_period3_mm", "max_period3_mm"]


def _sine_rows(preset, runs):
    rows = []
    for key in ("pid6", "pid4", "rbf6", "pid_rbf6_end"):
        res = runs[key]
        m = metrics.tracking_metrics(res, band=BAND)
        w = metrics.tracking_metrics(res, edges=_sine_windows(), band=BAND)
        row = dict(preset=preset, controller=key, iae_mm_s=m.overall["iae"] * 1e3,
                   itae_mm_s2=m.overall["itae"] * 1e3, rms_mm=m.overall["rms"] * 1e3,
                   max_abs_error_mm=m.overall["max_abs_error"] * 1e3,
                   ss_error_mm=m.overall["ss_error"] * 1e3)
        for i in range(3):
            row[f"rms_period{i + 1}_mm"] = w.segments[i]["rms"] * 1e3
        row["max_period3_mm"] = w.segments[2]["max_abs_error"] * 1e3
        rows.append(row)
    return rows


def _md_table(rows, cols, names=None, nd=2):
    names = names or cols
    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = []
        for c in cols:
            v = r[c]
            if isinstance(v, float):
                if math.isnan(v):
                    cells.append("n/a")
                elif v != 0 and abs(v) < 10.0 ** -nd:
                    cells.append(f"{v:.3g}")
                else:
                    cells.append(f"{v:.{nd}f}")
            else:
                cells.append(LABELS.get(v, str(v)) if c == "controller" else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- frozen gains
def _intervals(t, mask):
    """[(t_start, t_end)] of the runs of True in mask (sampled at t)."""
    out, start = [], None
    for ti, m in zip(t, mask):
        if m and start is None:
            start = ti
        if not m and start is not None:
            out.append((float(start), float(ti)))
            start = None
    if start is not None:
        out.append((float(start), float(t[-1])))
    return out


# ----------------------------------------------------------------------------- long runs
def _long_runs(params, models):
    """400 s runs of both RBF-tuned PIDs and their fixed PIDs: IAE and end-stop time per 40 s
    window, and Ki and the frozen loop's margins (mid-stroke) at each window's end."""
    plant = wb.Plant(params)
    out = {}
    for ref_name, ref, pid, rbf in (("pulse", wb.reference.pulse(), wb.IncrementalPID.table4(),
                                     wb.RBFTunedPID.table5()),
                                    ("sine", wb.reference.sine(), wb.IncrementalPID.table6(),
                                     wb.RBFTunedPID.table6())):
        rp = wb.simulate(plant, pid, ref, T_LONG, Ts=TS)
        rr = wb.simulate(plant, rbf, ref, T_LONG, Ts=TS)
        nw = int(round(T_LONG / WINDOW))
        per = int(round(WINDOW / TS))
        ends = np.arange(1, nw + 1) * per
        gains = np.column_stack([rr.internals[k][ends] for k in ("kp", "ki", "kd")])
        mm = models.margins(gains)
        d = dict(t_end=rr.t[ends], ki=gains[:, 1], pm=mm["pm"], gm_db=20 * np.log10(mm["gm"]),
                 rho=mm["rho"])
        for tag, res in (("pid", rp), ("rbf", rr)):
            ae = np.abs(res.e)
            d[f"iae_{tag}"] = np.array([np.sum(ae[i * per:(i + 1) * per]) * TS
                                        for i in range(nw)])
            d[f"endstop_{tag}_pct"] = np.array([100.0 * np.mean(res.mode[i * per:(i + 1) * per]
                                                               == ENDSTOP) for i in range(nw)])
        out[ref_name] = d
    return out


# ----------------------------------------------------------------------------- robustness
def _endstop_pct(res):
    """Share of the samples at an end stop [%] (an ensemble's extra number per run)."""
    return {"endstop_pct": 100.0 * float(np.mean(res.mode == ENDSTOP))}


def _rms_period3(res):
    """RMS error over the sine's third whole period [m] (an ensemble's extra number)."""
    return {"rms_p3": metrics.tracking_metrics(res, edges=_sine_windows(), band=BAND)
            .segments[2]["rms"]}


def _robust_rows(preset):
    """The robustness variants as ensembles (workbench.ensemble.Cases), one per reference and
    controller: IAE, edges within 1 mm and end-stop share (pulse), RMS of period 3 (sine)."""
    from workbench.ensemble import Cases, Outputs
    base = wb.ServoParams.preset(preset)
    labels = [v[0] for v in VARIANTS]
    cases = [{} if name is None else {name: getattr(base, name) * factor}
             for _, name, factor in VARIANTS]
    rows = [dict(preset=preset, variant=label) for label in labels]
    for ref_name, ref, pair, extra in (
            ("pulse", wb.reference.pulse(), (wb.IncrementalPID.table4, wb.RBFTunedPID.table5),
             _endstop_pct),
            ("sine", wb.reference.sine(), (wb.IncrementalPID.table6, wb.RBFTunedPID.table6),
             _rms_period3)):
        for tag, factory in zip(("pid", "rbf"), pair):
            spec = Cases(factory, cases, labels=labels, base=base, reference=ref, t_end=T_END,
                         Ts=TS, outputs=Outputs(bands=(BAND,), extra=extra))
            df = wb.run_ensemble(spec, progress=False).frame
            bad = df[df["status"] != "ok"]
            if len(bad):
                raise RuntimeError(f"robustness run failed: {bad.iloc[0]['message']}")
            for row, (_, r) in zip(rows, df.iterrows()):
                row[f"{ref_name}_{tag}_iae_mm_s"] = r["iae_m_s"] * 1e3
                if ref_name == "pulse":
                    row[f"pulse_{tag}_edges_1mm"] = int(r["edges"] - r["edges_missed_1mm"])
                    row[f"pulse_{tag}_endstop_pct"] = r["endstop_pct"]
                else:
                    row[f"sine_{tag}_rms_p3_mm"] = r["rms_p3"] * 1e3
        for row in rows:
            row[f"{ref_name}_ratio"] = (row[f"{ref_name}_rbf_iae_mm_s"]
                                        / row[f"{ref_name}_pid_iae_mm_s"])
    return rows


def _noise_rows(preset):
    """Noise runs of one preset: N(0, NOISE_STD) for all four controllers, and the rig's sensor
    chain (:class:`workbench.estimation.SensorModel` defaults) for the two RBF-tuned PIDs."""
    from workbench.estimation import SensorModel

    p = wb.ServoParams.preset(preset)
    plant = wb.Plant(p)
    rows, runs = [], {}
    sensor = SensorModel()
    # white noise alone: the sensor model with a code width of 5e-12 m (32 bits), no bow
    gauss = SensorModel(noise_std=NOISE_STD, bits=32)
    cases = [("pulse", "pid4", NOISE), ("pulse", "rbf5", NOISE),
             ("pulse", "rbf5", "sensor model"), ("sine", "pid6", NOISE),
             ("sine", "rbf6", NOISE), ("sine", "rbf6", "sensor model")]
    ctrl = dict(pid4=wb.IncrementalPID.table4, rbf5=wb.RBFTunedPID.table5,
                pid6=wb.IncrementalPID.table6, rbf6=wb.RBFTunedPID.table6)
    for ref_name, key, noise in cases:
        ref = wb.reference.pulse() if ref_name == "pulse" else wb.reference.sine()
        sensors = wb.Sensors(position=sensor if noise == "sensor model" else gauss,
                             seed=NOISE_SEED)
        res = wb.simulate(plant, ctrl[key](), ref, T_END, Ts=TS, sensors=sensors)
        h = res.internals
        gains = np.column_stack([h["kp"], h["ki"], h["kd"]]) if "kp" in h else None
        jac = h["jacobian"] if "jacobian" in h else None
        runs[(ref_name, key, noise)] = (res, gains)
        m = metrics.tracking_metrics(res, band=BAND)
        du = np.diff(res.u)
        row = dict(preset=preset, reference=ref_name, controller=key, noise=noise,
                   iae_mm_s=m.overall["iae"] * 1e3, rms_mm=m.overall["rms"] * 1e3,
                   du_rms_mV=float(np.sqrt(np.mean(du * du))) * 1e3,
                   endstop_pct=100.0 * float(np.mean(res.mode == ENDSTOP)),
                   ki_end=float(gains[-1, 1]) if gains is not None else math.nan,
                   jac_pos_pct=100.0 * float(np.mean(jac > 0)) if jac is not None else math.nan,
                   jac_median=float(np.median(jac)) if jac is not None else math.nan)
        if ref_name == "pulse":
            sm = m.summary()
            row["edges_1mm"] = f"{sm['n_edges'] - sm['n_band_missed']} of {sm['n_edges']}"
        else:
            row["edges_1mm"] = "n/a"
        rows.append(row)
    return rows, runs
