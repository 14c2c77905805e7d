"""The export section of the benchmark (:mod:`analysis.bench`): the exported C against the
compiled workbench, per built-in controller and for the FMU.

Per controller (the registry's presets, consistent preset, the 40 s pulse):

* ``du_max``: max |u_C - u_workbench| [V] over the measurement sequence of the recorded
  closed-loop run, the C step fed the run's measurements (:meth:`CController.run`);
* ``dy_closed_max``: max |y_C - y_workbench| [m] of the closed loop with the C controller in
  place of the built-in one (``wb.simulate`` around the workbench's plant);
* ``step_ns``: the C step's median time per call [ns] over that sequence, the loop in C
  (target <= 1 us for the PIDs and the state feedback).

The FMU: its open-loop run through FMPy's ``simulate_fmu`` (the recorded PID run's commands as
a voltage schedule) and the closed loop of the Table 4 PID driven step by step through FMPy's
``FMU2Slave``, each against ``wb.simulate``; the cost of a 1 ms ``fmi2DoStep`` called from C
(set the input, step, read the outputs) against the compiled loop's time per sample
(``wb.simulate`` with the same commands; target <= 2x), and through FMPy from Python for
reference; and the plain C loop of the plant (no FMI) per RK4 substep.
"""
from __future__ import annotations

import ctypes
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["measure_export", "export_report", "fig_export", "STEP_TARGET_NS",
           "FMU_RATIO_TARGET", "FAST_CONTROLLERS"]

#: Targets: the C step of the PIDs and the state feedback within 1 us; an FMU step of 1 ms
#: within twice the compiled loop's time per sample.
STEP_TARGET_NS = 1000.0
FMU_RATIO_TARGET = 2.0
#: The controllers the 1 us target is for.
FAST_CONTROLLERS = ("pid", "pid-table6", "positional", "positional-hand", "lqr")

_DRIVER = """
#include <stdlib.h>
#include "config.h"
#include "fmi2Functions.h"

static void quiet(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c,
                  fmi2String m, ...)
{
    (void)e; (void)n; (void)s; (void)c; (void)m;
}

/* n steps of Ts: read y, Pa, Pb, set u[k], fmi2DoStep; y[k] receives the position */
long long fmubench_run(long long n, const double *u, double Ts, double *y)
{
    static const fmi2CallbackFunctions cb = {quiet, calloc, free, NULL, NULL};
    const fmi2ValueReference vy[3] = {1, 3, 4}, vu = 0;
    double out[3];
    long long k;
    fmi2Component c = fmi2Instantiate("b", fmi2CoSimulation, INSTANTIATION_TOKEN, "", &cb,
                                      fmi2False, fmi2False);
    if (c == NULL) return -1;
    fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    fmi2EnterInitializationMode(c);
    fmi2ExitInitializationMode(c);
    for (k = 0; k < n; k++) {
        fmi2GetReal(c, vy, 3, out);
        y[k] = out[0];
        fmi2SetReal(c, &vu, 1, &u[k]);
        if (fmi2DoStep(c, (double)k * Ts, Ts, fmi2True) != fmi2OK) return -(k + 2);
    }
    fmi2FreeInstance(c);
    return 0;
}
"""


def _median(fn, repeat):
    """Median wall time [s] of `repeat` calls of fn (the benchmark's timer)."""
    from .bench import _median_time
    return _median_time(fn, repeat)[0]


def _controllers(t_end, repeat, folder) -> dict:
    import workbench as wb
    from workbench.controllers import registry
    p = wb.ServoParams.consistent()
    plant = wb.Plant(p)
    rows = {}
    for name in registry.NAMES:
        ctrl = registry.make(name)
        c = wb.export.compile_controller(ctrl, name.replace("-", "_"),
                                         directory=_mk(folder, name))
        res = wb.simulate(plant, ctrl, wb.reference.pulse(), t_end)
        meas = np.column_stack([res.y, res.pa, res.pb, np.full(res.t.size, p.Ps)])
        u, _ = c.run(res.r, meas, res.meta["u0"])
        closed = wb.simulate(plant, c, wb.reference.pulse(), t_end)
        rows[name] = dict(type=type(ctrl).__name__,
                          du_max=float(np.max(np.abs(u - res.internals["u_raw"]))),
                          dy_closed_max=float(np.max(np.abs(closed.y - res.y))),
                          step_ns=c.time_per_step(res.r, meas, res.meta["u0"],
                                                  max(repeat, 7)) * 1e9)
    return rows


def _mk(folder: Path, name: str) -> Path:
    d = folder / name
    d.mkdir()
    return d


def _fmu_driver(folder: Path):
    import workbench as wb
    from workbench.export._compile import compile_shared, fmi_include_dir
    files = wb.export.fmu_sources()
    src = folder / "fmu"
    (src / "sources").mkdir(parents=True)
    for path, data in files.items():
        (src / path).parent.mkdir(parents=True, exist_ok=True)
        (src / path).write_bytes(data)
    (src / "sources" / "driver.c").write_text(_DRIVER, encoding="utf-8")
    lib = compile_shared([src / "sources" / "all.c", src / "sources" / "driver.c"],
                         src / "libfmubench.so", include=[src / "sources", fmi_include_dir()])
    lib = ctypes.CDLL(str(lib))
    D = ctypes.POINTER(ctypes.c_double)
    lib.fmubench_run.argtypes = [ctypes.c_longlong, D, ctypes.c_double, D]
    lib.fmubench_run.restype = ctypes.c_longlong
    return lib, D


def _fmu(t_end, repeat, folder) -> dict:
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    import workbench as wb
    Ts = 1e-3
    plant = wb.Plant()
    pid_run = wb.simulate(plant, wb.IncrementalPID.table4(), wb.reference.pulse(), t_end)
    u = np.ascontiguousarray(pid_run.u)
    n = u.size
    t = np.arange(n) * Ts
    path = wb.export.fmu(path=folder / "servo.fmu")
    sig = np.array(list(zip(t, u)), dtype=[("time", float), ("u", float)])
    out = fmpy.simulate_fmu(str(path), stop_time=t[-1], step_size=Ts, output_interval=Ts,
                            input=sig, output=["y"])
    open_res = wb.simulate(plant, wb.OpenLoop(u), 0.0, t[-1])
    # closed loop, the Table 4 PID stepped from Python through FMU2Slave
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    pid = wb.IncrementalPID.table4()
    pid.reset(wb.operating_point().u, Ts)
    ps = s.getReal([vr["Ps"]])[0]
    ys = np.empty(n)
    r = pid_run.r
    t0 = time.perf_counter()
    for k in range(n):
        y, pa, pb = s.getReal([vr["y"], vr["Pa"], vr["Pb"]])
        ys[k] = y
        s.setReal([vr["u"]], [pid.step(r[k], [y, pa, pb, ps])])
        s.doStep(currentCommunicationPoint=k * Ts, communicationStepSize=Ts)
    fmpy_step_us = (time.perf_counter() - t0) / n * 1e6
    s.terminate()
    s.freeInstance()
    # fmi2DoStep from C against the compiled loop, the same commands
    lib, D = _fmu_driver(folder)
    yc = np.empty(n)
    status = lib.fmubench_run(n, u.ctypes.data_as(D), Ts, yc.ctypes.data_as(D))
    if status != 0:
        raise RuntimeError(f"the FMU driver failed ({status})")
    fmu_s = _median(lambda: lib.fmubench_run(n, u.ctypes.data_as(D), Ts, yc.ctypes.data_as(D)),
                    repeat)
    ol = wb.OpenLoop(u)
    wb.simulate(plant, ol, 0.0, t[-1])                     # warm
    loop_s = _median(lambda: wb.simulate(plant, ol, 0.0, t[-1]), repeat)
    c_loop = wb.export.plant_loop_timing(samples=n, u=u, repeat=repeat)
    return dict(open_dy_max=float(np.max(np.abs(out["y"] - open_res.y))),
                closed_dy_max=float(np.max(np.abs(ys - pid_run.y))),
                driver_dy_max=float(np.max(np.abs(yc - open_res.y))),
                fmu_step_us=fmu_s / n * 1e6, loop_sample_us=loop_s / n * 1e6,
                ratio_fmu_over_loop=fmu_s / loop_s, fmpy_step_us=fmpy_step_us,
                c_loop_ns_per_substep=c_loop["ns_per_substep"], samples=n)


def measure_export(t_end: float = 40.0, repeat: int = 5) -> dict:
    """The export section's numbers (module notes); None when there is no C compiler or no
    FMPy (the section then says so)."""
    from workbench.export import find_compiler
    if find_compiler() is None:
        return dict(skipped="no C compiler found")
    try:
        import fmpy  # noqa: F401
    except ImportError:
        return dict(skipped="FMPy is not installed (pip install 'workbench[export]')")
    folder = Path(tempfile.mkdtemp(prefix="wbbench-export-"))
    try:
        ctrl = _controllers(t_end, repeat, folder)
        fm = _fmu(t_end, repeat, folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    fast = [ctrl[n]["step_ns"] for n in FAST_CONTROLLERS if n in ctrl]
    return dict(run=f"{t_end:g} s pulse, consistent preset, Ts = 1 ms", repeats=repeat,
                controllers=ctrl, fmu=fm,
                fast_step_meets=bool(fast) and max(fast) <= STEP_TARGET_NS,
                fmu_ratio_meets=fm["ratio_fmu_over_loop"] <= FMU_RATIO_TARGET,
                targets=dict(step_ns=STEP_TARGET_NS, fmu_ratio=FMU_RATIO_TARGET))


def _names(ex) -> list:
    """The measured controllers in the registry's order (a stored bench.json has its keys
    sorted), names the registry no longer has last."""
    from workbench.controllers.registry import NAMES
    order = list(NAMES)
    return sorted(ex["controllers"], key=lambda n: (order.index(n) if n in order
                                                    else len(order), n))


def export_report(ex) -> str:
    """The section's text: the table of every controller, the FMU's lines."""
    if "skipped" in ex:
        return f"export: skipped ({ex['skipped']})"
    lines = [f"export to C and FMU: {ex['run']}, medians of {ex['repeats']} (C steps: of 7 or "
             "more)", "",
             "| controller | type | max \\|u_C - u_wb\\| [V] | closed loop max \\|y_C - y_wb\\| "
             "[m] | C step [ns] |", "|---|---|---|---|---|"]
    for name in _names(ex):
        r = ex["controllers"][name]
        lines.append(f"| {name} | {r['type']} | {r['du_max']:.3g} | {r['dy_closed_max']:.3g} | "
                     f"{r['step_ns']:.0f} |")
    f, t = ex["fmu"], ex["targets"]
    lines += ["",
              f"FMU: open loop (FMPy simulate_fmu) max |y_FMU - y_wb| = {f['open_dy_max']:.3g} m;"
              f" closed loop (FMU2Slave, Table 4 PID) {f['closed_dy_max']:.3g} m",
              f"FMU step of 1 ms from C: {f['fmu_step_us']:.2f} us against the compiled loop's "
              f"{f['loop_sample_us']:.2f} us per sample: {f['ratio_fmu_over_loop']:.2f}x "
              f"(target <= {t['fmu_ratio']:g}x: {'met' if ex['fmu_ratio_meets'] else 'NOT met'})",
              f"through FMPy from Python: {f['fmpy_step_us']:.1f} us per step (ctypes calls)",
              f"the plant's plain C loop (cc -O2): {f['c_loop_ns_per_substep']:.0f} ns per RK4 "
              "substep",
              f"C step of the PIDs and the state feedback within {t['step_ns']:g} ns: "
              f"{'met' if ex['fast_step_meets'] else 'NOT met'}"]
    return "\n".join(lines)


def fig_export(fs, ex) -> None:
    """C step time per controller against the 1 us target."""
    if "skipped" in ex:
        return
    from workbench.plotting import PALETTE, SIZES as FIG_SIZES

    from ._common import plt
    names = _names(ex)
    vals = [ex["controllers"][n]["step_ns"] for n in names]
    fig, ax = plt.subplots(figsize=FIG_SIZES["single"])
    ys = np.arange(len(names))
    ax.plot(vals, ys, "o", ms=8, color=PALETTE[0])
    ax.axvline(ex["targets"]["step_ns"], color=PALETTE[3], lw=1, ls="--",
               label=f"target for the PIDs and the state feedback: {ex['targets']['step_ns']:g} ns")
    ax.set_xscale("log")
    ax.set_yticks(ys, names)
    ax.invert_yaxis()
    ax.set_xlabel("exported C step, median time per call [ns] (log scale)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), frameon=False)  # below: no point hidden
    f = ex["fmu"]
    ax.set_title(f"{ex['run']}\nFMU step {f['fmu_step_us']:.2f} us = "
                 f"{f['ratio_fmu_over_loop']:.2f}x the compiled loop per sample",
                 fontsize="medium")
    fs.save(fig, "export", "Time per call of every built-in controller exported as C, and the "
                           "FMU's step against the compiled loop")
