"""The text of the controllers study (:mod:`analysis.controllers`): the facts read off the
runs, the headline, the verdict per preset and the robustness paragraph.
"""
from __future__ import annotations

import math

import numpy as np

import workbench as wb
from workbench import metrics
from workbench.model.plant import ENDSTOP
from workbench.simulate.sensors import SensorModel

from ._common import require

from ._controllers_runs import (BAND, MOVE, NOISE, NOISE_STD, PRESETS, T_END, T_LONG, TS,
                                WINDOW, _final_gains, _intervals, _sine_windows)

_WORDS = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven",
          8: "eight", 9: "nine", 10: "ten"}


def _sci(v):
    """A gain as the paper's tables write it: 1e-5, not 1e-05."""
    m, e = f"{v:.0e}".split("e")
    return f"{m}e{int(e)}"


def _mm_band():
    """The band of the edge metrics as the prose writes it ('1 mm')."""
    return f"{BAND * 1e3:g} mm"


def _range(vals, nd):
    lo, hi = f"{min(vals):.{nd}f}", f"{max(vals):.{nd}f}"
    return lo if lo == hi else f"{lo}-{hi}"


def _robust_text(robust, frozen, sens):
    """Which parameter matters, and whether the RBF/PID ordering survives every variant."""
    parts = []
    for preset in PRESETS:
        rows = {r["variant"]: r for r in robust if r["preset"] == preset}
        nom = rows["nominal"]
        eff = []
        for name in ("mass", "C", "Ps"):
            for ref_name in ("pulse", "sine"):
                ch = [100 * abs(rows[f"{name} {sg}{100 * MOVE:.0f} %"][f"{ref_name}_{tag}_iae_mm_s"]
                                / nom[f"{ref_name}_{tag}_iae_mm_s"] - 1)
                      for sg in ("-", "+") for tag in ("pid", "rbf")]
                eff.append((name, ref_name, max(ch)))
        by = {n: max(e for nn, _, e in eff if nn == n) for n in ("mass", "C", "Ps")}
        ratios = [r[f"{ref_name}_ratio"] for r in rows.values() for ref_name in ("pulse", "sine")]
        parts.append(
            f"{preset}: the largest IAE change from a {100 * MOVE:g} % move is {by['mass']:.2f} % for the "
            f"mass, {by['C']:.1f} % for C and {by['Ps']:.1f} % for Ps; the RBF/PID IAE ratio "
            f"stays between {min(ratios):.2f} and {max(ratios):.2f} over all variants "
            f"({'the RBF loop is ahead in every one' if max(ratios) < 1 else 'not always < 1'}).")
    wgc = np.concatenate([frozen[p][r]["mid_w_gc"] for p in PRESETS for r in ("pulse", "sine")])
    wn = [sens[p]["omega_n"] for p in PRESETS]
    return (f"The mass hardly matters: the loops cross over at {np.nanmin(wgc):.2f}-"
            f"{np.nanmax(wgc):.1f} rad/s (frozen-gain loops at mid-stroke), far below the "
            f"pneumatic resonance ({_range(wn, 0)} rad/s at mid-stroke), where the "
            "plant is a flow-limited integrator whose gain the valve's C sets. "
            + " ".join(parts))



def _missed(res, m):
    """[(|e| at the segment's end [m], "short" or "past")] for the edges never within the band."""
    out = []
    ends = [sg["index"] for sg in m.segments[1:]] + [res.t.size]
    for sg, end in zip(m.segments, ends):
        if sg["kind"] != "edge" or not math.isnan(sg["t_band"]):
            continue
        e_end = float(res.e[end - 1])
        out.append((abs(e_end), "short of" if np.sign(e_end) == np.sign(sg["step"]) else "past"))
    return out


def _missed_text(missed):
    words = {w for _, w in missed}
    if len(words) == 1:
        return f"{' and '.join(f'{v * 1e3:.1f}' for v, _ in missed)} mm {words.pop()} the target"
    return ", ".join(f"{v * 1e3:.1f} mm {w} the target" for v, w in missed)


def _max_change_pct(gain) -> float:
    """Largest relative change of a gain from its first sample over the run [%]."""
    gain = np.asarray(gain, dtype=float)
    return 100.0 * float(np.max(np.abs(gain / gain[0] - 1.0)))


def _pulse_facts(runs, params):
    pid, rbf, hind = runs["pid4"], runs["rbf5"], runs["pid_rbf5_end"]
    mp, mr, mh = (metrics.tracking_metrics(r, band=BAND) for r in (pid, rbf, hind))
    rec = rbf.internals
    edges_p = [s for s in mp.segments if s["kind"] == "edge"]
    edges_r = [s for s in mr.segments if s["kind"] == "edge"]
    both = [(a["rise_time"], b["rise_time"]) for a, b in zip(edges_p, edges_r)
            if not (math.isnan(a["rise_time"]) or math.isnan(b["rise_time"]))]
    es = rbf.mode == ENDSTOP
    first_hit = float(rbf.t[np.argmax(es)]) if np.any(es) else math.nan
    dki = np.diff(rec["ki"])
    target = float(np.max(np.abs(rbf.r)))                 # the pulse's levels are +/- it [m]
    return dict(
        edge_times=[float(pid.t[k]) for k in mp.edges], t_end=float(pid.t[-1]),
        half_period=float(np.min(np.diff(pid.t[mp.edges]))),
        y_stop=params.y_max, past_target=params.y_max - target,
        iae_pid=mp.overall["iae"], iae_rbf=mr.overall["iae"], iae_hind=mh.overall["iae"],
        band_pid=sum(not math.isnan(s["t_band"]) for s in edges_p),
        band_rbf=sum(not math.isnan(s["t_band"]) for s in edges_r),
        settle_pid=sum(not math.isnan(s["settling_time"]) for s in edges_p),
        settle_rbf=sum(not math.isnan(s["settling_time"]) for s in edges_r),
        t_band_rbf=[s["t_band"] for s in edges_r], t_band_pid=[s["t_band"] for s in edges_p],
        rise_pid=[s["rise_time"] for s in edges_p], rise_rbf=[s["rise_time"] for s in edges_r],
        rise_pairs=both, n_edges=len(edges_p),
        ss_pid=[s["ss_error"] for s in edges_p], ss_rbf=[s["ss_error"] for s in edges_r],
        over_rbf=[s["overshoot"] for s in edges_r], over_pid=[s["overshoot"] for s in edges_p],
        endstop_pct=100.0 * float(np.mean(es)), first_endstop=first_hit,
        endstop_pid_pct=100.0 * float(np.mean(pid.mode == ENDSTOP)),
        kp0=float(rec["kp"][0]), kp1=float(rec["kp"][-1]), ki0=float(rec["ki"][0]),
        ki1=float(rec["ki"][-1]), kd0=float(rec["kd"][0]), kd1=float(rec["kd"][-1]),
        kp_change_pct=_max_change_pct(rec["kp"]), kd_change_pct=_max_change_pct(rec["kd"]),
        ki_monotone_pct=100.0 * float(np.mean(dki >= 0)),
        jac_pos_pct=100.0 * float(np.mean(rec["jacobian"] > 0)),
        jac_median=float(np.median(rec["jacobian"])),
        missed_pid=_missed(pid, mp), missed_rbf=_missed(rbf, mr),
        final=_final_gains(rbf))


def _sine_facts(runs):
    m = {k: metrics.tracking_metrics(r, band=BAND) for k, r in runs.items()}
    w = {k: metrics.tracking_metrics(r, edges=_sine_windows(), band=BAND) for k, r in runs.items()}
    rec = runs["rbf6"].internals
    return dict(iae={k: v.overall["iae"] for k, v in m.items()},
                rms3={k: v.segments[2]["rms"] for k, v in w.items()},
                rms1={k: v.segments[0]["rms"] for k, v in w.items()},
                ki0=float(rec["ki"][0]), ki1=float(rec["ki"][-1]), kp1=float(rec["kp"][-1]),
                jac_median=float(np.median(rec["jacobian"])),
                jac_pos_pct=100.0 * float(np.mean(rec["jacobian"] > 0)),
                kd1=float(rec["kd"][-1]), kp_change_pct=_max_change_pct(rec["kp"]),
                kd_change_pct=_max_change_pct(rec["kd"]), final=_final_gains(runs["rbf6"]))


def _mm(v):
    return "never" if math.isnan(v) else f"{v * 1e3:.1f} mm"


def _s(v):
    return "never" if math.isnan(v) else f"{v:.2f} s"


def _verdict(preset, pf, sf, fz):
    n = pf["n_edges"]
    study = "controllers"
    t4, t6 = wb.IncrementalPID.table4(), wb.IncrementalPID.table6()
    # the gain margin's phase crossover at mid-stroke over both runs, to the nearest 100 rad/s
    w_pc = np.concatenate([fz[r]["mid_w_pc"] for r in ("pulse", "sine")])
    w_pc_near = float(np.round(np.nanmedian(w_pc), -2))
    require(study, np.nanmin(w_pc) > 0.8 * w_pc_near and np.nanmax(w_pc) < 1.2 * w_pc_near,
            f"{preset}: the frozen loops' phase crossover at mid-stroke is near "
            f"{w_pc_near:.0f} rad/s")
    kd_drift = max(pf["kd_change_pct"], sf["kd_change_pct"]) / 100.0
    kd_drift_words = "a fifth"
    require(study, 0.15 <= kd_drift < 0.25, f"{preset}: Kd drifts by up to {kd_drift_words} "
            f"(largest change {100 * kd_drift:.1f} %)")
    require(study, max(pf["kp_change_pct"], sf["kp_change_pct"]) < 1.0,
            f"{preset}: Kp barely moves (< 1 %)")
    kd_orders = min(float(np.nanmin(np.log10(np.asarray(fz[r]["kp"]) / np.asarray(fz[r]["kd"]))))
                    for r in ("pulse", "sine"))
    kd_orders_near = int(math.ceil(kd_orders))
    require(study, kd_orders_near - kd_orders < 0.25, f"{preset}: Kd stays nearly "
            f"{kd_orders_near} orders of magnitude below Kp (least {kd_orders:.2f})")
    lines = [f"### Verdict, {preset} preset"]
    ratio = pf["iae_rbf"] / pf["iae_pid"]
    lines.append(
        f"**Pulse (Table 5 vs Table 4).** IAE {pf['iae_rbf']:.3f} m s for the RBF-tuned PID "
        f"against {pf['iae_pid']:.3f} m s for the PID ({100 * (1 - ratio):.1f} % less). Rise "
        f"times per edge (10-90 % of the step from where the slider was): PID "
        f"{', '.join(_s(v) for v in pf['rise_pid'])}; RBF "
        f"{', '.join(_s(v) for v in pf['rise_rbf'])}. Within {_mm_band()} of the target: the PID on "
        f"{pf['band_pid']} of {n} edges, the RBF loop on {pf['band_rbf']} of {n} "
        f"(after {', '.join(_s(v) for v in pf['t_band_rbf'])}); staying within {_mm_band()} to the "
        f"next edge: PID {pf['settle_pid']}, RBF {pf['settle_rbf']} of {n}.")
    if pf["endstop_pct"] > 0:
        lines.append(
            f"The RBF loop overshoots (by {', '.join(_mm(v) for v in pf['over_rbf'])} per edge) "
            f"and is pinned at the end stop {pf['endstop_pct']:.1f} % of the run, first at "
            f"t = {pf['first_endstop']:.2f} s; the end stop at {pf['y_stop'] * 1e3:.0f} mm is "
            f"{pf['past_target'] * 1e3:.0f} mm past the target, so its steady-state error there "
            f"is {pf['past_target'] * 1e3:.0f} mm (PID: "
            f"{', '.join(_mm(v) for v in pf['ss_pid'])}; RBF: "
            f"{', '.join(_mm(v) for v in pf['ss_rbf'])}).")
    else:
        lines.append(
            f"No end-stop hits. Overshoot per edge: RBF {', '.join(_mm(v) for v in pf['over_rbf'])}"
            f"; steady-state error PID {', '.join(_mm(v) for v in pf['ss_pid'])}, RBF "
            f"{', '.join(_mm(v) for v in pf['ss_rbf'])}.")
    lines.append(
        f"Mechanism: over the {pf['t_end']:g} s Kp moves {pf['kp0']:.4f} -> {pf['kp1']:.4f} V/m "
        f"({100 * (pf['kp1'] / pf['kp0'] - 1):+.2f} %), Kd {pf['kd0']:.3g} -> {pf['kd1']:.3g} "
        f"({100 * (pf['kd1'] / pf['kd0'] - 1):+.0f} %, negligible next to Kp at this size), and Ki {pf['ki0']:.3g} -> {pf['ki1']:.3g} per sample "
        f"(x{pf['ki1'] / pf['ki0']:.0f}; an integral gain of {pf['ki1'] / TS:.2f} V/(m s)). "
        f"Eq. 56 adds eta_i J e^2 to Ki, which is >= 0 whenever the Jacobian estimate J > 0 "
        f"(here on {pf['jac_pos_pct']:.1f} % of the samples): Ki grew or stayed on "
        f"{pf['ki_monotone_pct']:.1f} % of the samples. The fixed PID at the RBF's final gains "
        f"has IAE {pf['iae_hind']:.3f} m s: the improvement is the larger integral gain the "
        f"tuning drifts to, not the adaptation.")
    s_ratio = sf["iae"]["rbf6"] / sf["iae"]["pid6"]
    lines.append(
        f"**Sine (Table 6).** Fair comparison (same initial gains, Kp {t6.kp:g}): IAE "
        f"{sf['iae']['rbf6']:.3f} against {sf['iae']['pid6']:.3f} m s "
        f"({100 * (1 - s_ratio):.0f} % less); RMS error over the third period "
        f"{sf['rms3']['rbf6'] * 1e3:.2f} mm against {sf['rms3']['pid6'] * 1e3:.2f} mm (first "
        f"period {sf['rms1']['rbf6'] * 1e3:.2f} against {sf['rms1']['pid6'] * 1e3:.2f} mm: the "
        f"RBF loop improves as Ki grows). Against Table 4's PID (Kp {t4.kp:g}; not a fair "
        f"comparison, it is a {t6.kp / t4.kp:.0f}x smaller proportional gain) the IAE is {sf['iae']['pid4']:.3f} m s. Ki "
        f"grows {sf['ki0']:.3g} -> {sf['ki1']:.3g} per sample while Kp ends at "
        f"{sf['kp1']:.4f}; the fixed PID at those final gains has IAE "
        f"{sf['iae']['pid_rbf6_end']:.3f} m s, better than the RBF loop itself.")
    lines.append(
        f"**Frozen gains.** Margins at mid-stroke: pulse run, phase margin from "
        f"{fz['pulse']['mid_pm'][0]:.1f} to a minimum of {np.nanmin(fz['pulse']['mid_pm']):.1f} "
        f"deg, gain margin >= {20 * np.log10(np.nanmin(fz['pulse']['mid_gm'])):.1f} dB; sine "
        f"run, phase margin down to {np.nanmin(fz['sine']['mid_pm']):.1f} deg, gain margin >= "
        f"{20 * np.log10(np.nanmin(fz['sine']['mid_gm'])):.1f} dB. At the current position: "
        f"minimum phase margin {np.nanmin(fz['pulse']['cur_pm']):.1f} (pulse) and "
        f"{np.nanmin(fz['sine']['cur_pm']):.1f} deg (sine). Unstable frozen loops: "
        + ("none" if not any(np.any(fz[r][f'{w}_rho'] >= 1) for r in ('pulse', 'sine')
                             for w in ('mid', 'cur'))
           else ", ".join(f"{r} {w}: {_intervals(fz[r]['t'], fz[r][f'{w}_rho'] >= 1)}"
                          for r in ('pulse', 'sine') for w in ('mid', 'cur')))
        + ". The margin that shrinks is the phase margin at the low-frequency crossover, "
        "where the growing integral action adds phase lag; the gain margin (set by the "
        f"pneumatic resonance near {w_pc_near:.0f} rad/s) hardly changes, since Kp barely "
        f"moves and Kd, although it drifts by up to {kd_drift_words}, stays nearly "
        f"{_WORDS[kd_orders_near]} orders of magnitude below Kp.")
    return "\n\n".join(lines)

def _pct_less(a, b):
    """'x % less' of a against b (negative: more)."""
    return 100.0 * (1.0 - a / b)


def _headline(facts, noise_rows, sens, long):
    pc, sc = facts["consistent"]
    pp, sp = facts["paper"]
    nz = {(r["preset"], r["reference"], r["controller"], r["noise"]): r for r in noise_rows}

    def rises(pf, who):
        return ", ".join(_s(v) for v in pf[f"rise_{who}"])

    def hind(pf, sf):
        return max(pf["iae_hind"] / pf["iae_rbf"], sf["iae"]["pid_rbf6_end"] / sf["iae"]["rbf6"])

    worst_hind = max(hind(pc, sc), hind(pp, sp))
    n_better = sum(h < r for h, r in ((pc["iae_hind"], pc["iae_rbf"]),
                                      (pp["iae_hind"], pp["iae_rbf"]),
                                      (sc["iae"]["pid_rbf6_end"], sc["iae"]["rbf6"]),
                                      (sp["iae"]["pid_rbf6_end"], sp["iae"]["rbf6"])))
    d_c = [a - b for a, b in pc["rise_pairs"]]
    lc, lp = long["consistent"], long["paper"]
    paper_rbf_worse = lp["pulse"]["iae_rbf"][-1] > lp["pulse"]["iae_pid"][-1]
    never_c = [f"{t:.0f} s" for t, v in zip(pc["edge_times"], pc["rise_pid"]) if math.isnan(v)]
    n_c, n_p = nz[("consistent", "sine", "rbf6", NOISE)], nz[("paper", "sine", "rbf6", NOISE)]
    q_c, q_p = nz[("consistent", "sine", "pid6", NOISE)], nz[("paper", "sine", "pid6", NOISE)]
    s_c = nz[("consistent", "sine", "rbf6", "sensor model")]
    pn_c = nz[("consistent", "pulse", "rbf5", NOISE)]
    sm = SensorModel()                       # the "sensor model" noise rows' sensor chain
    t4, t6 = wb.IncrementalPID.table4(), wb.IncrementalPID.table6()
    text = [
        "## Does the RBF-tuned PID approach faster?",
        f"**Consistent preset (the default), pulse: yes, by "
        f"{min(d_c):.1f}-{max(d_c):.1f} s in rise time where both loops complete the rise, "
        f"but only by overshooting into the end stop.** Rise times (10-90 % of the step from "
        f"where the slider was) of the {_WORDS[pc['n_edges']]} edges: RBF {rises(pc, 'rbf')} against PID "
        f"{rises(pc, 'pid')} (the PID does not complete 90 % of the steps at "
        f"{' and '.join(never_c)} within the {pc['half_period']:g} s half-period at all). IAE "
        f"{pc['iae_rbf']:.3f} against "
        f"{pc['iae_pid']:.3f} m s ({_pct_less(pc['iae_rbf'], pc['iae_pid']):.0f} % less). The "
        f"RBF loop comes within {_mm_band()} of the target on {pc['band_rbf']} of {pc['n_edges']} "
        "edges (PID "
        f"{pc['band_pid']}), but by passing through it: from t = {pc['first_endstop']:.1f} s it "
        f"runs into the end stop {pc['past_target'] * 1e3:.0f} mm past the target and stays "
        "there until the next edge "
        f"({pc['endstop_pct']:.0f} % of the run), so it stays within {_mm_band()} on {pc['settle_rbf']} "
        f"of {pc['n_edges']} edges (PID {pc['settle_pid']}).",
        f"**Paper preset, pulse: hardly.** Rise times RBF {rises(pp, 'rbf')} against PID "
        f"{rises(pp, 'pid')}; IAE {pp['iae_rbf']:.3f} against {pp['iae_pid']:.3f} m s "
        f"({_pct_less(pp['iae_rbf'], pp['iae_pid']):.0f} % less). The RBF loop enters the "
        f"{_mm_band()} band on {pp['band_rbf']} of {pp['n_edges']} edges (PID {pp['band_pid']}: on the others it "
        f"stops {_missed_text(pp['missed_pid'])}), and stays in it on {pp['settle_rbf']} (PID "
        f"{pp['settle_pid']}); on the others it sticks "
        f"{', '.join(_mm(v) for v in pp['over_rbf'] if v > BAND)} past the target.",
        f"**Sine: yes, against the fair baseline.** Against the PID with the same initial gains "
        f"(Kp {t6.kp:g}, Ki {_sci(t6.ki)}, Kd {_sci(t6.kd)}) the RBF loop has "
        f"{_pct_less(sc['iae']['rbf6'], sc['iae']['pid6']):.0f} % (consistent) and "
        f"{_pct_less(sp['iae']['rbf6'], sp['iae']['pid6']):.0f} % (paper) less IAE, and its RMS "
        f"error in the third period is {sc['rms3']['rbf6'] * 1e3:.1f} against "
        f"{sc['rms3']['pid6'] * 1e3:.1f} mm (consistent). Comparing with Table 4's PID (Kp {t4.kp:g}) "
        f"instead mixes a {t6.kp / t4.kp:.0f}x smaller proportional gain into the result and is not fair.",
        f"**Mechanism: a monotone Ki drift.** In {T_END:g} s on the consistent preset Kp moves at "
        f"most {pc['kp_change_pct']:.2g} % (pulse) and {sc['kp_change_pct']:.2g} % (sine) from "
        f"its start and Kd at most {pc['kd_change_pct']:.2g} % and {sc['kd_change_pct']:.2g} % "
        f"(pulse: {pc['kd0']:.3g} -> {pc['kd1']:.3g}), while Ki grows "
        f"x{pc['ki1'] / pc['ki0']:.0f} (pulse) and x{sc['ki1'] / sc['ki0']:.0f} (sine), "
        f"because Eq. 56 adds eta_i J e^2 and the "
        f"Jacobian estimate J is positive on {pc['jac_pos_pct']:.0f} % of the samples. J is "
        f"used only as a positive factor: its median is {pc['jac_median']:.2f} (pulse) and "
        f"{sc['jac_median']:.2f} m/V (sine), whereas the plant's own dy(k)/du(k-1) from the "
        f"linear model is {sens['consistent']['one_sample']:.2g} m/V (and in steady flow 1 V "
        f"moves the slider {sens['consistent']['kv'] * TS * 1e6:.0f} um per sample). A fixed "
        f"PID at the RBF loop's final gains does as well (at most "
        f"{100 * max(worst_hind - 1, 0):.1f} % more IAE, and less in {n_better} of the four "
        f"cases): "
        f"pulse IAE {pc['iae_hind']:.3f}/{pp['iae_hind']:.3f} m s, sine "
        f"{sc['iae']['pid_rbf6_end']:.3f}/{sp['iae']['pid_rbf6_end']:.3f} m s "
        f"(consistent/paper). The gain that helps is a larger integral gain, which the tuning "
        f"reaches by a drift that does not stop. Over {T_LONG:.0f} s (consistent preset) Ki "
        f"reaches {lc['pulse']['ki'][-1]:.3g} on the pulse and {lc['sine']['ki'][-1]:.3g} on "
        f"the sine, the frozen loop's phase margin falls to {lc['pulse']['pm'][-1]:.0f} and "
        f"{lc['sine']['pm'][-1]:.0f} deg, and on the pulse the RBF loop spends "
        f"{lc['pulse']['endstop_rbf_pct'][-1]:.0f} % of the last {WINDOW:g} s at the end stop (paper "
        f"preset: {lp['pulse']['endstop_rbf_pct'][-1]:.0f} %, with an IAE per {WINDOW:g} s of "
        f"{lp['pulse']['iae_rbf'][-1]:.3f} against the PID's {lp['pulse']['iae_pid'][-1]:.3f} "
        f"m s: {'worse' if paper_rbf_worse else 'still better'} "
        f"than the PID by then). On the sine the error keeps shrinking (IAE in the "
        f"last {WINDOW:g} s {lc['sine']['iae_rbf'][-1]:.3f} m s, consistent).",
        f"**With measurement noise the advantage goes.** With N(0, {NOISE_STD * 1e3:g} mm) on the fed-back "
        f"position the Jacobian estimate becomes noise (on the sine, consistent preset: J > 0 "
        f"on {n_c['jac_pos_pct']:.0f} % of the samples, median {n_c['jac_median']:.2g} m/V), "
        f"Ki ends at {n_c['ki_end']:.2g} instead of {sc['ki1']:.2g}, and the sine IAE is "
        f"{n_c['iae_mm_s'] / 1e3:.3f} m s against the noisy PID's {q_c['iae_mm_s'] / 1e3:.3f} "
        f"(paper preset: {n_p['iae_mm_s'] / 1e3:.3f} against {q_p['iae_mm_s'] / 1e3:.3f}). On "
        f"the pulse the RBF loop then reaches {_mm_band()} on {pn_c['edges_1mm']} edges and "
        f"never hits the end stop (J stays positive there but its median falls to "
        f"{pn_c['jac_median']:.2f} m/V, Ki ends at {pn_c['ki_end']:.2g} instead of "
        f"{pc['ki1']:.2g}). With the rig's estimated sensor chain ({sm.noise_std * 1e6:.0f} um noise, "
        f"{sm.lsb * 1e6:.1f} um quantisation) the effect is smaller but visible: sine IAE "
        f"{s_c['iae_mm_s'] / 1e3:.3f} m s (noise-free {sc['iae']['rbf6']:.3f}), J > 0 on "
        f"{s_c['jac_pos_pct']:.0f} % of the samples.",
    ]
    return "\n\n".join(text)
