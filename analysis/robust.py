"""Robust positioning: every design on the rig a user has.

Every design of the controller catalogue (:mod:`workbench.controllers.registry`) that
positions the slider (:func:`designs`: the entries of its robust study, today
the paper's incremental PID, Table 4, and RBF-tuned PID, Table 5; the tuned positional PID,
the LQR state feedback, the force cascade and the sliding mode; the ADRC, the adaptive cascade
and the adaptive sliding mode), each made by the registry's preset on the nominal consistent
preset (none knows the rig it runs), runs

* **(a) the spread** (:func:`workbench.design.robust.spread`: friction 0.7-1.5 x nominal,
  mass 0.3-1.5 kg, supply -20..+10 % of its gauge pressure, C +/-15 %), the same draws for
  every design, the 40 s pulse; scored against the absolute targets (the design study's:
  :func:`analysis.ensembles.meets_targets`) and the relative ones
  (:data:`workbench.design.targets.RELATIVE_TARGETS`, each draw against its own valve limit),
  plus the share within 0.1 mm from 1 s after each edge and the worst end error (the error at
  the end of each half period), each share with a 95 % bootstrap interval
  (``scipy.stats.bootstrap``, percentile method);
* **(b) the model options** alone and all on (:func:`workbench.design.robust.option_cases`,
  LuGre with the substeps the library advises), nominal rig;
* **(c) small steps** of :data:`STEP_SIZES` from rest at :data:`STEP_STARTS` (towards
  mid-stroke), and the Table 6 sine nominal and with friction 1.3x
  (:func:`workbench.design.robust.sine_cases`; the RBF PID with its Table 6 preset);
* **(d) the rig-like sensors** (:meth:`workbench.Sensors.rig`: position, both chambers and the
  supply measured), nominal rig, :data:`N_SENSOR` noise seeds of the pulse.

The robustness targets (:data:`GOALS`) are checked per design, the headline (the design to use,
what it costs in rise time, command activity and margins) is computed from the runs, and a
finding that stops holding raises (:func:`analysis._common.require`). Every ensemble runs on
the threads engine with the batch path of :func:`workbench.run_ensemble`.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
import pandas as pd
from scipy import stats

import workbench as wb
from workbench import metrics
from workbench.controllers import registry
from workbench.design import robust
from workbench.design.targets import RELATIVE_TARGETS, ensemble_columns
from workbench.ensemble import Cases, Outputs
from workbench.linear.controller_loop import GM_MIN_DB, PM_MIN_DEG, Y0_DEFAULT
from workbench.linear.loop import gm_cell

from . import _robust_figs as figs
from ._common import md_table, require
from .ensembles import meets_targets

__all__ = ["TITLE", "designs", "GOALS", "build", "run_all", "write", "headline", "tables",
           "readme_numbers", "failure_drivers", "spread_spec", "label", "color", "linestyle",
           "pulse_columns", "step_columns", "small_step", "share_interval", "judge", "QUICK"]

TITLE = ("Robust positioning: every design across the spread, the model options, small steps, "
         "the sine and the rig's sensors")

P0 = wb.ServoParams.consistent()


def designs() -> tuple:
    """The designs, by their catalogue names: ``registry.study("robust")``, its order."""
    return tuple(e.name for e in registry.study("robust"))


#: The registry preset a design runs the sine with (the paper tunes its RBF PID per reference).
SINE_PRESET = {"rbf": "rbf-table6"}
#: The paper's designs (the rest are designed here).
PAPER = ("pid", "rbf")
ENGINE = "threads"
SEED = 20251
N_DRAWS = 1000
T_END = 40.0
#: Small steps [m], their start positions [m] (each towards mid-stroke; upwards from 0), the
#: time of the step [s] and the run length [s].
STEP_SIZES = (1e-4, 5e-4, 2e-3, 1e-2)
STEP_STARTS = (-0.08, -0.04, 0.0, 0.04, 0.08)
STEP_T0, STEP_T_END = 0.5, 3.0
#: Noise seeds of the rig-sensor runs (d), and the specification seed they are spawned from.
N_SENSOR, SENSOR_SEED = 8, 1
#: Bootstrap resamples and seed of every interval.
N_BOOT, BOOT_SEED = 2000, 7
#: The robustness targets: (a) the relative targets on >= 95 % of the draws, within 0.1 mm from
#: 1 s after each edge on >= 99 %, no half period ending more than 0.2 mm from target; (b)
#: within 0.05 mm from 1 s after every edge on every option; (d) 0.1 mm with the rig's sensors;
#: (c) every small step within 0.05 mm within 1 s, the sine within 1 mm; GM >= 6 dB and
#: PM >= 45 deg where a linear analysis applies.
GOALS = dict(rel_share=0.95, fine_share=0.99, fine_band=1e-4, end_error=2e-4, band=5e-5,
             within=1.0, sensor_band=1e-4, sine=RELATIVE_TARGETS["sine"])
OUTPUT_BANDS = robust.OUTPUT_BANDS


def mm(x: float) -> str:
    """A length [m] as the prose writes it in mm ("0.05 mm")."""
    return f"{x * 1e3:g} mm"


def spread_text(long: bool = False) -> str:
    """The spread (:data:`workbench.design.robust.SPREAD`) as the prose states it (`long`:
    saying what the factors and shares are of)."""
    S, p0 = robust.SPREAD, robust._P0
    fric = [S[k][i] / getattr(p0, k) for k in ("Fsfmax", "beta") for i in (0, 1)]
    require("robust", math.isclose(fric[0], fric[2]) and math.isclose(fric[1], fric[3]),
            "Fsfmax and beta are spread alike (the prose says 'friction')")
    sup = [(S["Ps"][i] - p0.Pe) / (p0.Ps - p0.Pe) - 1 for i in (0, 1)]
    c = S["C"][1] / p0.C - 1
    require("robust", math.isclose(c, 1 - S["C"][0] / p0.C), "the C spread is symmetric")
    nominal, gauge = (" nominal", " gauge") if long else ("", "")
    return (f"friction {fric[0]:g}-{fric[1]:g} x{nominal}, mass {S['mass'][0]:g}-"
            f"{S['mass'][1]:g} kg, supply {100 * sup[0]:+.0f}..{100 * sup[1]:+.0f} %{gauge}, "
            f"C +/-{100 * c:.0f} %")


def y0_text(sep: str = "/") -> str:
    """The linearization positions of the margins [mm] ("-90/0/+90")."""
    return sep.join(f"{y * 1e3:+.0f}" if y else "0" for y in Y0_DEFAULT)


WITHIN = f"{GOALS['within']:g} s"
#: A quick build (``--quick``): a few draws of a short pulse, to check the build.
QUICK = dict(n=8, t_end=14.0, n_sensor=2)
#: The figures' worst-case panel: the worst draw of these many designs (the headline first).
N_WORST = 3


def label(name: str) -> str:
    """The design's label (its catalogue entry's, ``Entry.label_in("robust")``)."""
    return registry.entry(name).label_in("robust")


def color(name: str) -> str:
    """The design's colour (its catalogue entry's: the house palette; the adaptive variants
    take their base design's colour, drawn dashed or hatched)."""
    return registry.entry(name).color


def linestyle(name: str) -> str:
    """The design's line style (its catalogue entry's; solid unless it says otherwise)."""
    return registry.entry(name).style.get("ls", "-")


# ------------------------------------------------------------------------------ per run
def _half_period_ends(res) -> list:
    """|e| [m] at the last sample before each edge after the first, and at the run's end."""
    edges = metrics.find_edges(res.r)
    idx = [int(k) - 1 for k in edges[1:]] + [res.t.size - 1]
    return [abs(float(res.e[k])) for k in idx]


def _after(res, within: float) -> float:
    """The largest |e| [m] from `within` [s] after each edge to the next edge (inf when an
    edge is followed by less than `within`)."""
    rows = metrics.edge_metrics(res, bands=(GOALS["band"],), within=within)
    vals = [r["max_abs_error_after"] for r in rows]
    return max(vals) if vals and not any(math.isnan(v) for v in vals) else math.inf


def pulse_columns(res) -> dict:
    """``Outputs.extra`` of a pulse run: the relative targets
    (:func:`workbench.design.targets.ensemble_columns`), the largest |e| from 1 s after each
    edge ``after_1s_m`` [m] and the largest error at the end of a half period
    ``end_error_max_m`` [m]."""
    out = ensemble_columns(res)
    out["after_1s_m"] = _after(res, GOALS["within"])
    out["end_error_max_m"] = max(_half_period_ends(res))
    return out


def step_columns(res) -> dict:
    """``Outputs.extra`` of a small step: the largest |e| from 1 s after the step [m]."""
    return {"after_1s_m": _after(res, GOALS["within"])}


def small_step(size: float, start: float = 0.0):
    """A step of `size` [m] at :data:`STEP_T0` from `start` [m], towards mid-stroke (upwards
    from 0)."""
    sign = 1.0 if start <= 0.0 else -1.0
    return wb.reference.step(start + sign * size, STEP_T0, start)


def _outputs(extra=pulse_columns):
    return Outputs(bands=OUTPUT_BANDS, extra=extra)


def _run(spec) -> pd.DataFrame:
    return wb.run_ensemble(spec, engine=ENGINE, progress=False).frame


# ------------------------------------------------------------------------------ the runs
def spread_spec(name: str, n: int, t_end: float = T_END):
    """(a): design `name` on the first `n` draws of the spread."""
    return robust.spread(registry.factory(name), n=n, seed=SEED, t_end=t_end,
                         outputs=_outputs())


def _run_design(name: str, cfg: dict) -> dict:
    fac = registry.factory(name)
    out = dict(spread=_run(spread_spec(name, cfg["n"], cfg["t_end"])))
    out["options"] = _run(robust.option_cases(fac, labels=cfg["options"], t_end=cfg["t_end"],
                                              outputs=_outputs()))
    steps = []
    for y0 in cfg["starts"]:
        df = _run(Cases(fac, [{"size": s} for s in cfg["steps"]],
                        labels=[f"{s * 1e3:g} mm" for s in cfg["steps"]], y0=y0,
                        reference=small_step, reference_args={"start": y0},
                        t_end=STEP_T_END, outputs=_outputs(step_columns)))
        df.insert(1, "start_m", y0)
        steps.append(df)
    out["steps"] = pd.concat(steps, ignore_index=True)
    out["sine"] = _run(robust.sine_cases(registry.factory(SINE_PRESET.get(name, name))))
    out["sensors"] = _run(Cases(fac, [{}] * cfg["n_sensor"],
                                labels=[f"noise {i}" for i in range(cfg["n_sensor"])],
                                t_end=cfg["t_end"], sensors=wb.Sensors.rig(SENSOR_SEED),
                                seed=SENSOR_SEED, outputs=_outputs()))
    return out


# ------------------------------------------------------------------------------ judging
def share_interval(flags) -> tuple:
    """(share, lo, hi): the share of True in `flags` and its 95 % percentile bootstrap
    interval (``scipy.stats.bootstrap``, :data:`N_BOOT` resamples, seeded); a sample of one
    value has the interval of that value."""
    x = np.asarray(flags, dtype=float)
    if x.size == 0:
        return math.nan, math.nan, math.nan
    share = float(x.mean())
    if np.all(x == x[0]):
        return share, share, share
    ci = stats.bootstrap((x,), np.mean, n_resamples=N_BOOT, confidence_level=0.95,
                         method="percentile", rng=np.random.default_rng(BOOT_SEED)
                         ).confidence_interval
    return share, float(ci.low), float(ci.high)


def _flags_a(df) -> dict:
    ok = df["status"] == "ok"
    absolute = meets_targets(df)[-1]
    return {"absolute": absolute,
            "relative": ok & (df["rel_ok"] == 1.0),
            "fine": ok & (df["settling_100um_max_s"] <= GOALS["within"]),
            "end": ok & (df["end_error_max_m"] <= GOALS["end_error"])}


#: The model options whose friction law is velocity-weakening (a breakaway above sliding).
_WEAKENING = ("stribeck", "zeroband_stop", "lugre", "all")
#: The drawn columns of the spread's frame, and how the prose names them.
_DRAWN = dict(Fsfmax="static friction Fsfmax [N]", beta="viscous slope beta [N s/m]",
              Fdf_per_Fsfmax="Coulomb ratio Fdf/Fsfmax [-]", mass="mass [kg]",
              Ps="supply Ps [Pa abs]", C="discharge coefficient C")


def failure_drivers(df, flags) -> dict:
    """Per drawn parameter, the share of the draws failing (not `flags`) in its lowest and
    highest quarter of the draws: where in the spread a design's misses are."""
    fail = ~np.asarray(flags, dtype=bool)
    out = {}
    for col in _DRAWN:
        if col not in df.columns or len(df) < 4:
            continue
        x = df[col].to_numpy(dtype=float)
        lo, hi = np.quantile(x, [0.25, 0.75])
        out[col] = dict(low=float(fail[x <= lo].mean()), high=float(fail[x >= hi].mean()),
                        q1=float(lo), q3=float(hi))
    return out


def _worst(series) -> float:
    v = series.to_numpy(dtype=float)
    return float(np.max(np.where(np.isnan(v), math.inf, v))) if v.size else math.nan


def judge(res: dict, margins) -> dict:
    """The numbers of one design: its rows of (a)-(d) and the robustness targets it meets."""
    sp = res["spread"]
    a = {k: dict(zip(("share", "lo", "hi"), share_interval(f.to_numpy())))
         for k, f in _flags_a(sp).items()}
    ok = sp[sp["status"] == "ok"]
    a.update(draws=len(sp), runs_ok=len(ok),
             rise_median_s=float(np.median(ok["rise_time_max_s"])) if len(ok) else math.nan,
             rise_ratio_median=float(np.median(ok["rel_rise_ratio"])) if len(ok) else math.nan,
             tv_median_V=float(np.median(ok["u_tv_V"])) if len(ok) else math.nan,
             end_error_worst_m=_worst(sp["end_error_max_m"]),
             after_1s_p99_m=float(np.quantile(np.where(np.isnan(sp["after_1s_m"]), math.inf,
                                                       sp["after_1s_m"]), 0.99,
                                              method="higher")),
             iae_median_m_s=float(np.median(ok["iae_m_s"])) if len(ok) else math.nan)
    rel_parts = {k: float(((sp["status"] == "ok") & (sp[f"rel_{k}_ok"] == 1.0)).mean())
                 for k in ("rise", "band", "overshoot", "endstop")}
    a["relative_parts"] = rel_parts
    a["drivers"] = failure_drivers(sp, _flags_a(sp)["relative"])
    op = res["options"]
    b = {c: dict(after_1s_m=float(r["after_1s_m"]), settle_s=float(r["settling_50um_max_s"]),
                 ok=bool(r["status"] == "ok" and r["settling_50um_max_s"] <= GOALS["within"]),
                 rel_ok=bool(r["rel_ok"] == 1.0))
         for c, r in op.set_index("case").iterrows()}
    st = res["steps"]
    st_ok = (st["status"] == "ok") & (st["settling_50um_max_s"] <= GOALS["within"])
    c_steps = {lab: dict(passed=int(st_ok[st["case"] == lab].sum()),
                         of=int((st["case"] == lab).sum()),
                         settle_worst_s=_worst(st.loc[st["case"] == lab, "settling_50um_max_s"]),
                         after_worst_m=_worst(st.loc[st["case"] == lab, "after_1s_m"]))
               for lab in dict.fromkeys(st["case"])}
    sine = {r["case"]: float(r["sine_max_abs_error_p2_m"]) for _, r in res["sine"].iterrows()}
    se = res["sensors"]
    d = dict(after_1s_worst_m=_worst(se["after_1s_m"]),
             settle_100um_worst_s=_worst(se["settling_100um_max_s"]),
             passed=int(((se["status"] == "ok")
                         & (se["settling_100um_max_s"] <= GOALS["within"])).sum()),
             of=len(se))
    goals = {
        f"a: relative targets on >= {100 * GOALS['rel_share']:g} %":
            a["relative"]["share"] >= GOALS["rel_share"],
        f"a: within {mm(GOALS['fine_band'])} from {WITHIN} on >= "
        f"{100 * GOALS['fine_share']:g} %": a["fine"]["share"] >= GOALS["fine_share"],
        f"a: no half period ends > {mm(GOALS['end_error'])} off": a["end"]["share"] == 1.0,
        f"b: {mm(GOALS['band'])} from {WITHIN} on every option": all(v["ok"] for v in b.values()),
        f"c: every small step {mm(GOALS['band'])} within {WITHIN}": bool(st_ok.all()),
        f"c: sine within {mm(GOALS['sine'])} (nominal, "
        + ", ".join(f"{k:g}x" for k in robust.SINE_FRICTIONS if k != 1.0) + ")":
            all(v <= GOALS["sine"] for v in sine.values()),
        f"d: {mm(GOALS['sensor_band'])} from {WITHIN}, rig sensors": d["passed"] == d["of"],
        f"margins GM >= {GM_MIN_DB:g} dB, PM >= {PM_MIN_DEG:g} deg":
            None if margins is None else bool(margins.meets()),
    }
    worst_b = max(b, key=lambda c: b[c]["after_1s_m"]) if b else None
    measured = [_pc(a["relative"]["share"]) + " %", _pc(a["fine"]["share"]) + " %",
                "worst " + _mm(a["end_error_worst_m"]) + " mm",
                "n/a" if worst_b is None else f"worst {_mm(b[worst_b]['after_1s_m'])} mm "
                                              f"({worst_b})",
                f"{int(st_ok.sum())} of {len(st)}",
                f"worst {_mm(max(sine.values()))} mm",
                f"worst {_mm(d['after_1s_worst_m'])} mm",
                "n/a" if margins is None else
                f"GM {gm_cell(min(margins.gm_db, key=abs))} dB, PM {min(margins.pm):.1f} deg"]
    return dict(a=a, b=b, c_steps=c_steps, sine=sine, d=d, goals=goals,
                measured=dict(zip(goals, measured)),
                margins=None if margins is None else dict(
                    gm_db=list(margins.gm_db), pm_deg=list(margins.pm), meets=margins.meets()))


def _margins(name: str):
    c = registry.make(name)
    if not hasattr(c, "linear_part"):
        return None
    return wb.design.loop_analysis(c, P0)


def headline(judged: dict) -> dict:
    """The design to use: the one meeting the most of the robustness targets, ties broken by the
    share meeting the relative targets on (a), then by the share within 0.1 mm; and what it
    costs against the others (median worst-edge rise time, median command total variation)."""
    def score(n):
        g = judged[n]["goals"]
        return (sum(1 for v in g.values() if v), judged[n]["a"]["relative"]["share"],
                judged[n]["a"]["fine"]["share"])
    ranked = sorted(judged, key=score, reverse=True)
    best = ranked[0]
    a = judged[best]["a"]
    def finite(x):
        return x if math.isfinite(x) else math.inf
    fastest = min(judged, key=lambda n: finite(judged[n]["a"]["rise_median_s"]))
    calmest = min(judged, key=lambda n: finite(judged[n]["a"]["tv_median_V"]))
    return dict(design=best, label=label(best), ranked=ranked,
                goals_met=score(best)[0], goals=judged[best]["goals"],
                missed=[k for k, v in judged[best]["goals"].items() if v is False],
                fastest=fastest, calmest=calmest,
                rise_cost_s=a["rise_median_s"] - judged[fastest]["a"]["rise_median_s"],
                tv_ratio=a["tv_median_V"] / judged[calmest]["a"]["tv_median_V"])


# ------------------------------------------------------------------------------ tables
def _pc(x):
    return "n/a" if not math.isfinite(x) else f"{100 * x:.1f}"


def _mm(x, nd=3):
    return "never" if x == math.inf else "n/a" if not math.isfinite(x) else f"{x * 1e3:.{nd}f}"


def _s(x):
    return "never" if x == math.inf else "n/a" if not math.isfinite(x) else f"{x:.2f}"


def _ci(v):
    return f"{_pc(v['share'])} ({_pc(v['lo'])}-{_pc(v['hi'])})"


def tables(judged: dict) -> dict:
    """name -> (rows for the CSV, markdown) of each case."""
    out = {}
    rows, md = [], []
    for n, j in judged.items():
        a = j["a"]
        rows.append(dict(design=n, draws=float(a["draws"]), runs_ok=float(a["runs_ok"]),
                         **{f"{k}_{q}": a[k][q] for k in ("absolute", "relative", "fine", "end")
                            for q in ("share", "lo", "hi")},
                         **{f"relative_{k}_share": v for k, v in a["relative_parts"].items()},
                         end_error_worst_m=a["end_error_worst_m"],
                         after_1s_p99_m=a["after_1s_p99_m"], rise_median_s=a["rise_median_s"],
                         rise_ratio_median=a["rise_ratio_median"], tv_median_V=a["tv_median_V"],
                         iae_median_m_s=a["iae_median_m_s"]))
        md.append([label(n), f"{a['draws']} ({a['runs_ok']})", _ci(a["absolute"]),
                   _ci(a["relative"]),
                   "/".join(_pc(a["relative_parts"][k]) for k in ("rise", "band", "overshoot",
                                                                  "endstop")),
                   _ci(a["fine"]), _ci(a["end"]), _mm(a["end_error_worst_m"]),
                   _mm(a["after_1s_p99_m"]), _s(a["rise_median_s"]),
                   f"{a['rise_ratio_median']:.3f}", f"{a['tv_median_V']:.0f}"])
    out["a"] = (rows, md_table(
        ["design", "draws (ok)", "absolute targets [%] (95 %)", "relative targets [%] (95 %)",
         "relative: rise/band/overshoot/end stop [%]",
         f"within {mm(GOALS['fine_band'])} from {WITHIN} [%] (95 %)",
         f"half periods end within {mm(GOALS['end_error'])} [%] (95 %)", "worst end error [mm]",
         f"99 % quantile of abs(e) from {WITHIN} [mm]",
         "median worst rise [s]",
         "median rise / valve limit [-]", "median command TV [V]"], md))
    cases = list(next(iter(judged.values()))["b"])
    rows = [dict(design=n, case=c, **{k: float(v) for k, v in j["b"][c].items()})
            for n, j in judged.items() for c in cases]
    md = [[label(n)] + [("" if j["b"][c]["ok"] else "**NO** ") + _mm(j["b"][c]["after_1s_m"])
                        for c in cases] for n, j in judged.items()]
    out["b"] = (rows, md_table(["design"] + cases, md))
    sizes = list(next(iter(judged.values()))["c_steps"])
    rows = [dict(design=n, step=s, **{k: float(v) for k, v in j["c_steps"][s].items()})
            for n, j in judged.items() for s in sizes]
    md = [[label(n)] + [f"{v['passed']}/{v['of']} ({_s(v['settle_worst_s'])})"
                        for v in (j["c_steps"][s] for s in sizes)] for n, j in judged.items()]
    out["c_steps"] = (rows, md_table(["design"] + [f"{s} step: met (worst settle [s])"
                                                   for s in sizes], md))
    sines = list(next(iter(judged.values()))["sine"])
    rows = [dict(design=n, case=c, max_abs_error_p2_m=v) for n, j in judged.items()
            for c, v in j["sine"].items()]
    md = [[label(n)] + [("" if j["sine"][c] <= GOALS["sine"] else "**NO** ") + _mm(j["sine"][c])
                        for c in sines] for n, j in judged.items()]
    out["c_sine"] = (rows, md_table(["design"] + [f"{c}: max abs(e), 2nd period [mm]"
                                                  for c in sines], md))
    rows = [dict(design=n, **{k: float(v) for k, v in j["d"].items()}) for n, j in
            judged.items()]
    md = [[label(n), f"{j['d']['passed']}/{j['d']['of']}", _s(j["d"]["settle_100um_worst_s"]),
           _mm(j["d"]["after_1s_worst_m"])] for n, j in judged.items()]
    out["d"] = (rows, md_table(["design", f"seeds within {mm(GOALS['sensor_band'])} from "
                                f"{WITHIN}", f"worst settle into {mm(GOALS['sensor_band'])} [s]",
                                f"worst abs(e) from {WITHIN} [mm]"], md))
    goal_names = list(next(iter(judged.values()))["goals"])
    rows, md = [], []
    for n, j in judged.items():
        m = j["margins"]
        rows.append(dict(design=n, **{g: ("n/a" if v is None else "yes" if v else "no")
                                      for g, v in j["goals"].items()}))
        md.append([label(n)] + ["n/a" if v is None else "yes" if v else "NO"
                                for v in j["goals"].values()]
                  + ["n/a" if m is None else "/".join(gm_cell(g) for g in m["gm_db"]),
                     "n/a" if m is None else "/".join(f"{p:.1f}" for p in m["pm_deg"])])
    out["goals"] = (rows, md_table(["design"] + goal_names + [f"GM at {y0_text()} mm [dB]",
                                                              "PM [deg]"], md))
    return out


# ------------------------------------------------------------------------------ build
def _cfg(fs, cfg):
    out = dict(n=N_DRAWS, t_end=T_END, designs=designs(), options=tuple(robust.OPTIONS),
               steps=STEP_SIZES, starts=STEP_STARTS, n_sensor=N_SENSOR)
    if fs.quick:
        out.update(QUICK)
    out.update(cfg or {})
    return out


def build(fs, cfg: dict | None = None) -> None:
    """Build the set into `fs`; `cfg` replaces settings (n, t_end, designs, options, steps,
    starts, n_sensor) for a smaller build (the tests')."""
    cfg = _cfg(fs, cfg)
    t0 = time.perf_counter()
    runs = run_all(cfg)
    write(fs, runs, cfg)
    print(f"robust: built in {time.perf_counter() - t0:.1f} s", file=sys.stderr)


def run_all(cfg: dict) -> dict:
    """Every run of the set: design -> its frames (spread, options, steps, sine, sensors)."""
    runs = {}
    for name in cfg["designs"]:
        t1 = time.perf_counter()
        runs[name] = _run_design(name, cfg)
        print(f"robust: {name} in {time.perf_counter() - t1:.1f} s", file=sys.stderr,
              flush=True)
    return runs


def write(fs, runs: dict, cfg: dict) -> None:
    """The tables, figures, prose and numbers of the set from its runs (:func:`run_all`)."""
    judged = {name: judge(r, _margins(name)) for name, r in runs.items()}
    head = headline(judged)
    tabs = tables(judged)
    for key, (rows, _) in tabs.items():
        fs.rows_csv(f"table_{key}.csv", rows, header=_CSV_HEADERS[key])
    keep = ["run", "C", "Fsfmax", "beta", "Fdf_per_Fsfmax", "Fdf", "mass", "Ps", "status",
            "iae_m_s", "rise_time_max_s", "overshoot_max_m", "endstop_time_s", "u_tv_V",
            "settling_100um_max_s", "settling_50um_max_s", "after_1s_m", "end_error_max_m",
            "rel_rise_ratio", "rel_within_s", "rel_max_abs_error_after_m", "valve_rise_s",
            "valve_arrival_s", "rel_ok"]
    for name, r in runs.items():
        wb.ensemble.save(r["spread"][keep], fs.dir / f"spread_{name}.csv")
    figs.shares(fs, judged, cfg, label, color)
    figs.worst_cases(fs, runs, head, cfg, label, color, spread_spec, N_WORST)
    figs.limit_cycles(fs, judged, cfg, label, color)
    figs.goal_map(fs, judged, label)
    _findings(judged, head, cfg)
    text = _prose(judged, head, cfg)
    fs.sections.append(text)
    for key, title in _SECTION_TITLES.items():
        fs.sections.append(f"## {title}\n\n{tabs[key][1]}")
    fs.json("robust", dict(cfg={k: list(v) if isinstance(v, tuple) else v
                                for k, v in cfg.items()},
                           goals=GOALS, designs=judged, headline=head,
                           readme=readme_numbers(judged, head),
                           version=wb.__version__))
    fs.numbers = dict(design=head["design"], goals_met=head["goals_met"],
                      share_relative={n: j["a"]["relative"]["share"] for n, j in judged.items()},
                      share_absolute={n: j["a"]["absolute"]["share"] for n, j in judged.items()})


_CSV_HEADERS = dict(
    a="(a) the spread: shares [0-1] with 95 % bootstrap intervals; errors [m], times [s], TV [V]",
    b=f"(b) model options, nominal rig: worst abs(e) from {WITHIN} after each edge [m], "
      f"settling into {mm(GOALS['band'])} [s], ok = within {mm(GOALS['band'])} from {WITHIN} on",
    c_steps="(c) small steps from rest: starts passed of those run, worst settling into "
            f"{mm(GOALS['band'])} [s], worst abs(e) from {WITHIN} [m]",
    c_sine="(c) Table 6 sine: max abs(e) over the second period [m]",
    d=f"(d) rig sensors, nominal rig: seeds within {mm(GOALS['sensor_band'])} from {WITHIN}, "
      f"worst settling [s] and abs(e) of the true position from {WITHIN} [m]",
    goals="the robustness targets per design (n/a: no linear analysis)")
_SECTION_TITLES = dict(
    goals="The robustness targets, per design",
    a="(a) The spread: shares meeting the targets",
    b=f"(b) Model options alone and all on, nominal rig: worst abs(e) from {WITHIN} after each "
      f"edge [mm] (**NO**: not within {mm(GOALS['band'])} from {WITHIN} on)",
    c_steps="(c) Small steps from rest, towards mid-stroke",
    c_sine="(c) The Table 6 sine",
    d="(d) The rig's sensors (position, chamber and supply pressures), nominal rig")


def readme_numbers(judged: dict, head: dict) -> dict:
    """The phrases the project README quotes from the headline, as it writes them (a test
    checks that the README holds each)."""
    best = judged[head["design"]]
    a = best["a"]
    return {"design": head["label"],
            "goals": f"{head['goals_met']} of the {len(best['goals'])} robustness targets",
            "relative": f"{_pc(a['relative']['share'])} % of the {a['draws']} draws (95 % "
                        f"interval {_pc(a['relative']['lo'])}-{_pc(a['relative']['hi'])} %)",
            "absolute": f"{_pc(a['absolute']['share'])} %",
            "fine": f"{_pc(a['fine']['share'])} %",
            "rise": f"{_s(a['rise_median_s'])} s",
            "rise_ratio": f"{a['rise_ratio_median']:.3f}",
            "tv": f"{a['tv_median_V']:.0f} V",
            "missed": "; ".join(head["missed"]) if head["missed"] else "none"}


def _findings(judged, head, cfg):
    best = head["design"]
    require("robust", head["goals_met"] >= max(
        sum(1 for v in j["goals"].values() if v) for j in judged.values()),
        "the headline design meets the most of the robustness targets")
    if set(PAPER) <= set(judged) and cfg["n"] >= 100:
        require("robust", all(judged[p]["a"]["relative"]["share"]
                              <= judged[best]["a"]["relative"]["share"] for p in PAPER),
                "the paper's controllers meet the relative targets no more often than the "
                "headline design")


def _prose(judged, head, cfg) -> str:
    best, a = head["design"], judged[head["design"]]["a"]
    n_goals = len(judged[best]["goals"])
    lines = [
        f"Every design of `workbench.controllers.registry` ({', '.join(cfg['designs'])}), each "
        "the registry's preset designed on the nominal consistent preset; (a) the first "
        f"{cfg['n']} draws (seed {SEED}) of `workbench.design.robust.spread` "
        f"({spread_text(long=True)}), the "
        f"{cfg['t_end']:g} s pulse; (b) the model options on the nominal rig; (c) steps of "
        f"{', '.join(f'{s * 1e3:g}' for s in cfg['steps'])} mm from rest at "
        f"{', '.join(f'{y * 1e3:+g}' for y in cfg['starts'])} mm towards mid-stroke and the "
        f"Table 6 sine; (d) `Sensors.rig`, {cfg['n_sensor']} noise seeds. Intervals: 95 % "
        f"percentile bootstrap (scipy.stats.bootstrap, {N_BOOT} resamples). Threads engine, "
        "batch path.", "",
        "## Headline", "",
        f"**Use the {head['label']}**: it meets {head['goals_met']} of the "
        f"{n_goals} robustness targets (`GOALS`, the table below), the most of any design. On the spread it meets the relative "
        f"targets on {_ci(a['relative'])} % of the draws and the absolute ones on "
        f"{_ci(a['absolute'])} %; it is within {mm(GOALS['fine_band'])} from {WITHIN} after "
        "each edge on "
        f"{_ci(a['fine'])} %."]
    if head["missed"]:
        lines.append(f"It misses: {'; '.join(head['missed'])} (below, and the tables).")
    else:
        lines.append("It meets every one of them.")
    f, c = head["fastest"], head["calmest"]
    lines += ["", f"What it costs: its median worst-edge rise time over the draws is "
              f"{_s(a['rise_median_s'])} s ({a['rise_ratio_median']:.3f} x each draw's valve "
              f"limit), {head['rise_cost_s'] * 1e3:.0f} ms more than the fastest design's "
              f"(the {label(f)}, {_s(judged[f]['a']['rise_median_s'])} s); its median command "
              f"total variation is {a['tv_median_V']:.0f} V, {head['tv_ratio']:.2f} x the "
              f"calmest design's (the {label(c)}, {judged[c]['a']['tv_median_V']:.0f} V)."]
    m = judged[best]["margins"]
    if m is not None:
        lines[-1] += (f" Its frozen-gain margins at {y0_text()} mm: GM "
                      f"{'/'.join(gm_cell(g) for g in m['gm_db'])} dB, PM "
                      f"{'/'.join(f'{p:.1f}' for p in m['pm_deg'])} deg.")
    lines += ["", "Ranking (the most targets met, then the share meeting the relative ones): "
              + ", ".join(f"{label(n)} ({sum(1 for v in judged[n]['goals'].values() if v)})"
                          for n in head["ranked"]) + "."]
    lines += ["", _why(judged, head)]
    return "\n".join(lines)


def _why(judged, head) -> str:
    """What the misses are, from the numbers: which part of the relative targets fails, which
    option hunts and how far."""
    best = head["design"]
    j = judged[best]
    parts = j["a"]["relative_parts"]
    weakest = min(parts, key=parts.get)
    out = [f"Of the relative targets the {label(best)} misses most often the "
           f"{weakest} target ({_pc(parts[weakest])} % of the draws meet it)."
           if parts[weakest] < 1.0 else ""]
    drv = j["a"]["drivers"]
    if drv and j["a"]["relative"]["share"] < 1.0:
        k = max(drv, key=lambda c: abs(drv[c]["high"] - drv[c]["low"]))
        out.append(f"Its misses concentrate along {_DRAWN[k]}: {_pc(drv[k]['low'])} % of the "
                   f"draws in its lowest quarter (<= {drv[k]['q1']:.4g}) fail the relative "
                   f"targets, {_pc(drv[k]['high'])} % in its highest (>= {drv[k]['q3']:.4g}).")
    bad = {c: v for c, v in j["b"].items() if not v["ok"]}
    if bad:
        out.append(f"On the model options it does not hold {mm(GOALS['band'])} from {WITHIN} on "
                   + ", ".join(f"{c} (worst abs(e) {_mm(v['after_1s_m'])} mm)"
                               for c, v in bad.items()) + ".")
        weak = [c for c in bad if c in _WEAKENING]
        if weak:
            out.append(f"On {', '.join(weak)} the friction is velocity-weakening: a stuck "
                       "slider breaks away at a higher force than it slides at, so a correction "
                       "that breaks it free overshoots by the drop and the loop hunts in a "
                       "stick-slip limit cycle (the figure `limit_cycle`).")
    return " ".join(o for o in out if o)
