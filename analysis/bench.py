"""Benchmark: the paper's 40 s pulse run under the Table 4 PID, three ways on the same model.

(a) ``wb.simulate`` (one compiled loop);
(b) python-control: the sampled plant ``Plant.to_nlsys(dt=Ts)`` and the PID as a discrete
    ``NonlinearIOSystem``, joined by ``control.interconnect`` and run by
    ``control.input_output_response``;
(c) scipy: ``solve_ivp`` (DOP853, rtol 1e-10) once per sample on a plain-Python right-hand
    side (the symbolic model lambdified to ``math``), with the friction-mode switches and end
    stops as terminal events. An independent integrator of the same hybrid model.

Prints the median wall time of each after a warm-up, the ratios (b)/(a) and (c)/(a), the
largest |y| differences, (a)'s error against a 10x finer step, and the first-call time in a
new process (compilation included, numba cache warm). Writes figures/bench/bench.json.

Scaling (:func:`scaling`): throughput of ensembles of 10, 100 and 1000 runs of the 40 s pulse
(a Monte-Carlo of the Table 4 PID over C, mass and Ps, metrics only) on the engines of
:mod:`workbench.ensemble`: serial, threads, processes and a Dask ``LocalCluster`` of 2 worker
processes; runs per second, speed-up over serial, peak memory, the per-task overhead of Dask,
and a projection to 10^6 runs. Each measurement runs in a fresh process, so that its peak
memory is its own. ``python -m analysis.bench --scaling-only`` runs that part alone.

Model options (:func:`model_variants`): the same 40 s pulse run under the Table 4 PID on each
model option alone and on all of them at once (:data:`analysis.model.VARIANTS`), median wall
time and the ratio to the base model (target: all on <= 3x), and the first call in a new
process with the numba cache warm (import, the variant's compiled model loaded from the cache,
the 40 s run; target < 2 s).

Export (:mod:`analysis._bench_export`): every built-in controller exported as C against its
compiled kernel (the commands over a recorded run, the closed loop, the C step's time per call;
target <= 1 us for the PIDs and the state feedback), the FMU against ``wb.simulate`` through
FMPy, its 1 ms step from C against the compiled loop per sample (target <= 2x), and the
plant's plain C loop per RK4 substep.

Run alone with ``python -m analysis bench`` (or ``python analysis/bench.py --repeat 5``).
"""
from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import time

import numpy as np

from workbench.model.scipy_check import run_scipy     # (c): the independent scipy integrator

TITLE = "Benchmark: wb.simulate against python-control and scipy"

T_END = 40.0
TS = 1e-3


def run_control(params, t_end=T_END, Ts=TS):
    """(b): the same run with python-control's interconnect and input_output_response."""
    import control as ct

    import workbench as wb
    plant = wb.Plant(params)
    op = wb.operating_point(params)
    pid = wb.IncrementalPID.table4()
    loop = ct.interconnect([plant.to_nlsys(dt=Ts), pid.to_nlsys(dt=Ts)], inputs=["r"],
                           outputs=["y", "u"])
    t = np.arange(int(round(t_end / Ts)) + 1) * Ts
    resp = ct.input_output_response(loop, t, wb.reference.pulse()(t),
                                    np.concatenate([op.x, [op.u, 0.0, 0.0]]))
    return resp.outputs[0]


def run_wb(params, t_end=T_END, Ts=TS, nsub=None):
    """(a): ``wb.simulate``; returns y [m]."""
    import workbench as wb
    kw = {} if nsub is None else dict(nsub=nsub)
    return wb.simulate(wb.Plant(params), wb.IncrementalPID.table4(), wb.reference.pulse(),
                       t_end, Ts=Ts, **kw).y


def _median_time(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), times, out


def first_call_seconds() -> float:
    """Wall time of a new process that imports workbench and runs a 40 s pulse simulation."""
    code = ("import time; t=time.perf_counter(); import workbench as wb; "
            "wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.pulse(), 40.0); "
            "print(time.perf_counter()-t)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


USER_CODE = ("import time; t=time.perf_counter(); import workbench as wb; "
             "from analysis._user_controller import PressurePD; t1=time.perf_counter(); "
             "wb.simulate(wb.Plant(), PressurePD(), wb.reference.pulse(), 40.0); "
             "t2=time.perf_counter(); print(t1-t, t2-t1)")


def user_controller_seconds(repeat_fast=5, t_end=T_END) -> dict:
    """A user's compiled controller (``analysis/_user_controller.py``, outside the library):
    its first call in a new process (import, then compiling the loop for its kernel and the
    40 s run) and its run time afterwards, against the built-in PID's in this process."""
    import workbench as wb

    from ._user_controller import PressurePD
    first = []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", USER_CODE], capture_output=True, text=True,
                             check=True, cwd=os.path.dirname(os.path.dirname(__file__)))
        first.append(float(out.stdout.split()[-1]))
    plant, ref = wb.Plant(), wb.reference.pulse()
    wb.simulate(plant, PressurePD(), ref, 1.0)
    t_user, _, _ = _median_time(lambda: wb.simulate(plant, PressurePD(), ref, t_end),
                                repeat_fast)
    t_pid, _, _ = _median_time(lambda: wb.simulate(plant, wb.IncrementalPID.table4(), ref,
                                                   t_end), repeat_fast)
    return {"first_call_compile_and_run_s_median": float(np.median(first)),
            "run_s_median": t_user, "builtin_pid_run_s_median": t_pid,
            "ratio_user_over_builtin": t_user / t_pid}


#: Targets of the model-options section: all options on at most this many times the base
#: model's run time, and the first call in a new process (cache warm) within this [s].
MODEL_RATIO_TARGET = 3.0
MODEL_FIRST_CALL_TARGET = 2.0

MODEL_FIRST_CODE = ("import sys, time; t=time.perf_counter(); import workbench as wb; "
                    "m = wb.ModelOptions(**eval(sys.argv[1])); "
                    "wb.simulate(wb.Plant(model=m), wb.IncrementalPID.table4(), "
                    "wb.reference.pulse(), {t_end!r}); print(time.perf_counter()-t)")


def model_first_call_seconds(options, t_end=T_END) -> float:
    """Wall time of a new process that imports workbench and runs the 40 s pulse on the model
    `options` (a :class:`workbench.ModelOptions`), its compiled model in the warm cache."""
    out = subprocess.run([sys.executable, "-c", MODEL_FIRST_CODE.format(t_end=t_end),
                          repr(options.as_dict())], capture_output=True, text=True,
                         check=True, cwd=os.path.dirname(os.path.dirname(__file__)))
    return float(out.stdout.strip().splitlines()[-1])


def model_variants(repeat=5, t_end=T_END, first_repeat=3, first_all=True) -> dict:
    """The Table 4 pulse run on each model option alone and all on: median wall time [s],
    the ratio to the base model, and the first call in a new process with a warm cache
    (every variant once, the all-on model `first_repeat` times; only the all-on model when
    not `first_all`)."""
    import workbench as wb

    from .model import VARIANTS
    params = wb.ServoParams.consistent()
    out = {}
    for key, opt in VARIANTS.items():
        plant = wb.Plant(params, model=opt)

        def run():
            return wb.simulate(plant, wb.IncrementalPID.table4(), wb.reference.pulse(), t_end)
        run()                                  # warm-up: compile or load the cache
        med, times, _ = _median_time(run, repeat)
        out[key] = dict(tag=opt.tag, seconds_median=med, seconds_all=times)
    for row in out.values():
        row["ratio_to_base"] = row["seconds_median"] / out["base"]["seconds_median"]
    for key, opt in VARIANTS.items():
        if key == "all":
            first = [model_first_call_seconds(opt, t_end) for _ in range(first_repeat)]
            out[key]["first_call_new_process_s_all"] = first
            out[key]["first_call_new_process_s"] = float(np.median(first))
        elif first_all:
            out[key]["first_call_new_process_s"] = model_first_call_seconds(opt, t_end)
    all_on = out["all"]
    return dict(run=f"{t_end:g} s pulse, Table 4 PID, consistent preset, default nsub",
                repeats=repeat, variants=out,
                all_on_ratio=all_on["ratio_to_base"],
                all_on_ratio_meets=all_on["ratio_to_base"] <= MODEL_RATIO_TARGET,
                first_call_all_on_s=all_on["first_call_new_process_s"],
                first_call_meets=all(r.get("first_call_new_process_s", 0.0)
                                     < MODEL_FIRST_CALL_TARGET for r in out.values()),
                targets=dict(ratio=MODEL_RATIO_TARGET, first_call_s=MODEL_FIRST_CALL_TARGET))


def _variant_keys(mv) -> list:
    """The measured variants in :data:`analysis.model.VARIANTS` order (bench.json stores them
    with sorted keys, so a redraw from the file must not take the file's order)."""
    from .model import VARIANTS
    return [k for k in VARIANTS if k in mv["variants"]]


def model_report(mv) -> str:
    lines = [f"model options: {mv['run']}, median of {mv['repeats']}",
             "  model               run [s]   ratio to base   first call, new process [s]"]
    for key in _variant_keys(mv):
        r = mv["variants"][key]
        first = r.get("first_call_new_process_s")
        lines.append(f"  {key:<16} {r['seconds_median']:9.4f} {r['ratio_to_base']:10.2f}x"
                     + (f"   {first:10.2f}" if first is not None else ""))
    t = mv["targets"]
    lines.append(f"  all on: {mv['all_on_ratio']:.2f}x the base model (target <= "
                 f"{t['ratio']:g}x: {'met' if mv['all_on_ratio_meets'] else 'NOT met'}); "
                 f"first call {mv['first_call_all_on_s']:.2f} s (target < {t['first_call_s']:g} "
                 f"s for every model: {'met' if mv['first_call_meets'] else 'NOT met'})")
    return "\n".join(lines)


def _fig_models(fs, mv):
    from workbench.plotting import PALETTE, SIZES as FIG_SIZES

    from ._common import plt
    from .model import LABELS
    rows = mv["variants"]
    keys = _variant_keys(mv)
    fig, axs = plt.subplots(1, 2, figsize=FIG_SIZES["wide"], sharey=True)
    ys = np.arange(len(keys))
    axs[0].plot([rows[k]["ratio_to_base"] for k in keys], ys, "o", color=PALETTE[0], ms=8)
    axs[0].axvline(1.0, color="k", lw=0.8)
    axs[0].axvline(mv["targets"]["ratio"], color=PALETTE[3], lw=1, ls="--",
                   label=f"target for all on: {mv['targets']['ratio']:g}x")
    axs[0].set_xlim(0, max(mv["targets"]["ratio"], max(rows[k]["ratio_to_base"]
                                                          for k in keys)) * 1.15)
    axs[0].set_xlabel("run time relative to the base model [-]")
    axs[0].set_yticks(ys, [LABELS[k] for k in keys])
    axs[0].invert_yaxis()
    axs[0].legend(loc="upper right")       # the lowest row (all on) sits at the right
    axs[0].set_title(f"{mv['run']}:\nmedian of {mv['repeats']}", fontsize="medium")
    firsts = [(y, rows[k]["first_call_new_process_s"]) for y, k in zip(ys, keys)
              if "first_call_new_process_s" in rows[k]]
    axs[1].plot([f for _, f in firsts], [y for y, _ in firsts], "s", color=PALETTE[2], ms=8)
    axs[1].axvline(mv["targets"]["first_call_s"], color=PALETTE[3], lw=1, ls="--",
                   label=f"target: {mv['targets']['first_call_s']:g} s")
    axs[1].set_xlim(0, max(mv["targets"]["first_call_s"], max(f for _, f in firsts)) * 1.15)
    axs[1].set_xlabel("first call in a new process [s]")
    axs[1].legend(loc="lower right")
    axs[1].set_title("import + cached compiled model + the run", fontsize="medium")
    fs.save(fig, "models", "Run time of the pulse run on each model option and all on, "
                           "relative to the base model, and the first call in a new process "
                           "(numba cache warm)")


def measure(repeat_fast=5, repeat_slow=1, preset="consistent", t_end=T_END):
    """Run the benchmark; returns a JSON-able dict."""
    import workbench as wb
    params = wb.ServoParams.preset(preset)
    run_wb(params, 1.0)                          # warm-up (compilation / cache load)
    run_control(params, 0.05)
    run_scipy(params, 0.05)
    ta, ta_all, ya = _median_time(lambda: run_wb(params, t_end), repeat_fast)
    rbf = lambda: wb.simulate(wb.Plant(params), wb.RBFTunedPID.table5(),  # noqa: E731
                              wb.reference.pulse(), t_end)
    rbf()
    t_rbf, t_rbf_all, _ = _median_time(rbf, repeat_fast)
    tb, tb_all, yb = _median_time(lambda: run_control(params, t_end), max(repeat_slow, 3))
    tc, tc_all, yc = _median_time(lambda: run_scipy(params, t_end), repeat_slow)
    from workbench.model.plant import DEFAULT_NSUB as _ns
    fine = run_wb(params, t_end, nsub=10 * _ns)
    first = [first_call_seconds() for _ in range(3 if repeat_fast > 1 else 1)]
    user = user_controller_seconds(repeat_fast, t_end)
    from workbench.model.plant import DEFAULT_NSUB
    return {
        "run": f"{t_end:g} s pulse, Table 4 PID, Ts = {TS * 1e3:g} ms, preset {preset}",
        "seconds_median": {"a_wb_simulate": ta, "b_python_control": tb, "c_scipy_solve_ivp": tc,
                           "a_rbf_tuned_pid_table5": t_rbf},
        "seconds_all": {"a": ta_all, "b": tb_all, "c": tc_all},
        "repeats": {"a": repeat_fast, "b": max(repeat_slow, 3), "c": repeat_slow},
        "ratio_b_over_a": tb / ta, "ratio_c_over_a": tc / ta,
        "max_abs_dy_m": {"a_vs_b": float(np.max(np.abs(ya - yb))),
                         "a_vs_c": float(np.max(np.abs(ya - yc))),
                         "b_vs_c": float(np.max(np.abs(yb - yc)))},
        "a_error_vs_10x_finer_step_m": float(np.max(np.abs(ya - fine))),
        "a_nsub": DEFAULT_NSUB,
        "first_call_new_process_s_median": float(np.median(first)),
        "user_compiled_controller": user,
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                    "numpy": np.__version__, "numba": __import__("numba").__version__,
                    "control": __import__("control").__version__,
                    "scipy": __import__("scipy").__version__, "workbench": wb.__version__},
    }


def report(res) -> str:
    s = res["seconds_median"]
    d = res["max_abs_dy_m"]
    return "\n".join([
        f"benchmark: {res['run']}",
        f"  (a) wb.simulate            {s['a_wb_simulate']:8.3f} s  (median of {res['repeats']['a']})",
        f"  (b) python-control         {s['b_python_control']:8.3f} s  (median of {res['repeats']['b']})",
        f"  (c) scipy solve_ivp/sample {s['c_scipy_solve_ivp']:8.3f} s  (median of {res['repeats']['c']})",
        f"  ratio (b)/(a) = {res['ratio_b_over_a']:.0f}x, (c)/(a) = {res['ratio_c_over_a']:.0f}x",
        f"  max |y| difference: a-b {d['a_vs_b']:.2e} m, a-c {d['a_vs_c']:.2e} m, "
        f"b-c {d['b_vs_c']:.2e} m",
        f"  (a) error against a 10x finer step: {res['a_error_vs_10x_finer_step_m']:.2e} m",
        f"  (a) with the RBF-tuned PID (Table 5) instead: {s['a_rbf_tuned_pid_table5']:.3f} s",
        f"  first call in a new process (import + 40 s run, cache warm): "
        f"{res['first_call_new_process_s_median']:.2f} s",
        f"  a user's compiled controller: loop compiled and 40 s run in a new process "
        f"{res['user_compiled_controller']['first_call_compile_and_run_s_median']:.2f} s; "
        f"then {res['user_compiled_controller']['run_s_median']:.3f} s per run, "
        f"{res['user_compiled_controller']['ratio_user_over_builtin']:.2f}x the built-in PID",
    ])


# ------------------------------------------------------------------------------ scaling
#: Ensemble sizes and engines of the scaling section.
SIZES = (10, 100, 1000)
ENGINES = ("serial", "threads", "processes", "dask")
#: Runs of the projection.
PROJECT_RUNS = 10 ** 6


def scaling_spec(n: int):
    """The benchmark ensemble: n draws of C (+/-15 %), mass (0.3-1.0 kg) and Ps (0.4-0.6 MPa
    gauge) under the Table 4 PID on the 40 s pulse, metrics only."""
    import workbench as wb
    from workbench.ensemble import Uniform
    p = wb.ServoParams()
    return wb.MonteCarlo(wb.IncrementalPID.table4, n=n, seed=2026, t_end=T_END,
                         draws={"C": Uniform.around(p.C, 0.15), "mass": Uniform(0.3, 1.0),
                                "Ps": Uniform(p.Pe + 4e5, p.Pe + 6e5)})


def _peak_mb():
    import resource
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return own, kids


def _digest(df) -> str:
    import hashlib
    cols = [c for c in df.columns if c not in ("message",)]
    return hashlib.sha256(df[cols].to_csv(index=False).encode()).hexdigest()[:16]


def scaling_one(engine: str, n: int) -> dict:
    """One measurement (in its own process): wall time of run_ensemble after a warm-up."""
    import workbench as wb
    wb.run_ensemble(scaling_spec(2).__class__(wb.IncrementalPID.table4, n=2, t_end=1.0,
                                              draws=scaling_spec(2).draws), engine="serial")
    out = dict(engine=engine, n=n)
    if engine == "dask":
        import distributed
        t0 = time.perf_counter()
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                           dashboard_address=None)
        client = distributed.Client(cluster)
        out["cluster_start_s"] = time.perf_counter() - t0
        wb.run_ensemble(scaling_spec(4), engine=client, progress=False)     # warm the workers
        out.update(_dask_overhead(client))
        engine_arg = client
    else:
        engine_arg = engine
    t0 = time.perf_counter()
    cpu0 = os.times()
    res = wb.run_ensemble(scaling_spec(n), engine=engine_arg, workers=2, progress=False)
    wall = time.perf_counter() - t0
    cpu1 = os.times()
    if engine == "dask":
        client.close()
        cluster.close()
    own, kids = _peak_mb()
    out.update(seconds=wall, runs_per_s=n / wall, chunk_size=res.engine["chunk_size"],
               cpu_s_main=(cpu1.user - cpu0.user) + (cpu1.system - cpu0.system),
               peak_rss_main_mb=own, peak_rss_worker_mb=kids,
               ok=int((res.frame["status"] == "ok").sum()), digest=_digest(res.frame))
    return out


def _dask_overhead(client, n_tasks=2000):
    """Per-task overhead of the cluster: wall time per no-op task over `n_tasks` mapped at
    once, and the median round trip of one task."""
    def noop(x):
        return x
    client.gather(client.map(noop, range(50), pure=False))
    t0 = time.perf_counter()
    client.gather(client.map(noop, range(n_tasks), pure=False))
    per_task = (time.perf_counter() - t0) / n_tasks
    trips = []
    for i in range(50):
        t0 = time.perf_counter()
        client.submit(noop, i, pure=False).result()
        trips.append(time.perf_counter() - t0)
    return dict(dask_per_task_s=per_task, dask_round_trip_s=float(np.median(trips)))


def _loop_share(n: int = 20) -> dict:
    """Of a chunk's wall time (n runs through the batch path, in this process), the share
    spent inside the compiled batch call (which releases the GIL): what bounds the threads'
    speed-up."""
    from workbench.ensemble import outputs
    from workbench.simulate import batch as batch_mod
    spec = scaling_spec(n)
    outputs.run_chunk(spec, range(2))
    orig, inside = batch_mod.compiled_batch, [0.0]

    def timed(kern, kernel, label=None):
        fn = orig(kern, kernel, label)

        def call(*a):
            t0 = time.perf_counter()
            r = fn(*a)
            inside[0] += time.perf_counter() - t0
            return r
        return call
    batch_mod.compiled_batch = timed
    try:
        reps, t0 = 3, time.perf_counter()
        for _ in range(reps):
            outputs._CACHE = outputs._Cache()
            outputs.run_chunk(spec, range(n))
        total = (time.perf_counter() - t0) / reps / n
    finally:
        batch_mod.compiled_batch = orig
    loop = inside[0] / reps / n
    return dict(run_s=total, loop_s=loop, gil_share=1 - loop / total)


def _load() -> float:
    try:
        return os.getloadavg()[0]
    except OSError:          # pragma: no cover
        return float("nan")


def scaling(sizes=SIZES, engines=ENGINES) -> dict:
    """Every (engine, size) measured in a fresh process; speed-ups, the Dask overhead and the
    projection to 10^6 runs."""
    load0 = _load()
    rows = []
    for n in sizes:
        for eng in engines:
            proc = subprocess.run([sys.executable, "-m", "analysis.bench", "--scaling-one", eng,
                                   str(n)], capture_output=True, text=True, check=True)
            rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    serial = {r["n"]: r["seconds"] for r in rows if r["engine"] == "serial"}
    for r in rows:
        r["speedup"] = serial[r["n"]] / r["seconds"]
    big = {r["engine"]: r for r in rows if r["n"] == max(sizes)}
    digests = {r["digest"] for r in big.values()}
    if len(digests) != 1:
        raise RuntimeError(f"the engines disagree at {max(sizes)} runs: "
                           f"{ {e: r['digest'] for e, r in big.items()} }")
    share = _loop_share()
    dask = big["dask"]
    per_run_worker = dask["seconds"] * 2 / max(sizes)     # [s] of one worker per run
    chunk = dask["chunk_size"]
    projection = {}
    for w in (2, 16, 64, 256):
        compute = PROJECT_RUNS * per_run_worker / w
        sched = PROJECT_RUNS / chunk * dask["dask_per_task_s"]
        projection[str(w)] = dict(hours=max(compute, sched) / 3600, compute_s=compute,
                                  scheduler_s=sched)
    return dict(rows=rows, load_before=load0, load_after=_load(), loop=share,
                identical=True, digest=digests.pop(), projection=projection,
                projection_assumes=(
                    f"{PROJECT_RUNS} runs like these; each Dask worker a core like this "
                    f"machine's, computing {per_run_worker * 1e3:.1f} ms per run (measured: 2 "
                    f"workers, {max(sizes)} runs); chunks of {chunk} runs; the scheduler "
                    f"handles tasks one after the other at the measured "
                    f"{dask['dask_per_task_s'] * 1e3:.2f} ms per task; result rows (~0.3 kB "
                    "each) cost no transfer time; no worker failures"))


def scaling_report(sc) -> str:
    lines = ["scaling: Monte-Carlo of the Table 4 PID on the 40 s pulse, metrics only "
             f"(load average {sc['load_before']:.1f} before, {sc['load_after']:.1f} after; "
             "2 cores)",
             "  engine      runs    wall [s]   runs/s   speed-up   peak RSS main/worker [MB]"]
    for r in sc["rows"]:
        lines.append(f"  {r['engine']:10s} {r['n']:5d} {r['seconds']:10.2f} {r['runs_per_s']:8.1f}"
                     f" {r['speedup']:9.2f}x   {r['peak_rss_main_mb']:6.0f} / "
                     f"{r['peak_rss_worker_mb']:4.0f}")
    # the Dask overhead measured beside the largest ensemble, as the projection uses it
    d = max((r for r in sc["rows"] if r["engine"] == "dask"), key=lambda r: r["n"])
    lo = sc["loop"]
    lines += [f"  one run: {lo['run_s'] * 1e3:.1f} ms, of which {lo['loop_s'] * 1e3:.1f} ms in "
              f"the compiled batch call (GIL released); {100 * lo['gil_share']:.0f} % holds the "
              "GIL",
              f"  Dask: {d['dask_per_task_s'] * 1e3:.2f} ms per task (2000 no-op tasks), round "
              f"trip {d['dask_round_trip_s'] * 1e3:.1f} ms; cluster start "
              f"{d['cluster_start_s']:.1f} s (not in the times above)",
              f"  identical frames on every engine at {max(r['n'] for r in sc['rows'])} runs: "
              f"{sc['identical']} (digest {sc['digest']})",
              f"  projected {PROJECT_RUNS:.0e} runs: " + ", ".join(
                  f"{w} workers {p['hours']:.2g} h"
                  for w, p in sorted(sc["projection"].items(), key=lambda kv: int(kv[0])))]
    return "\n".join(lines)


#: scaling.png: each engine a house-palette colour and a marker of its own (serial grey).
ENGINE_STYLES = dict(serial=dict(color="#7F7F7F", marker="o"),
                     threads=dict(color="#009E73", marker="s"),
                     processes=dict(color="#0072B2", marker="^"),
                     dask=dict(color="#E69F00", marker="D"))


def _handles(axs):
    hs, ls = [], []
    for ax in axs:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in ls:
                hs.append(h)
                ls.append(lab)
    return hs, ls


def _fig_scaling(fs, sc):
    from workbench.plotting import SIZES as FIG_SIZES

    from ._common import plt
    fig, axs = plt.subplots(1, 2, figsize=FIG_SIZES["wide"])
    for eng in ENGINES:
        rows = [r for r in sc["rows"] if r["engine"] == eng]
        n = [r["n"] for r in rows]
        axs[0].plot(n, [r["runs_per_s"] for r in rows], "-", label=eng, **ENGINE_STYLES[eng])
        axs[1].plot(n, [r["speedup"] for r in rows], "-", **ENGINE_STYLES[eng])
    for ax in axs:
        ax.set_xscale("log")
        ax.set_xlabel("ensemble size [runs]")
    axs[0].set_ylabel("throughput [runs/s]")
    axs[1].set_ylabel("speed-up over serial [-]")
    axs[1].axhline(2.0, color="k", lw=0.8, ls=":", label="2x: both cores busy")
    axs[0].set_title("throughput")
    axs[1].set_title("speed-up over the serial loop")
    fig.legend(*_handles(axs), loc="outside lower center", ncol=5)
    fig.suptitle(f"Ensembles of {T_END:g} s pulse runs (metrics only) on the 2-core build "
                 "machine: "
                 "threads, worker processes and Dask\n(medians of one build; load average "
                 f"{sc['load_before']:.1f} at the start)")
    fs.save(fig, "scaling", "Ensemble throughput and speed-up over serial on this 2-core "
                            "machine: threads, worker processes and a Dask LocalCluster of 2 "
                            "workers (medians of one build; the machine is shared)")


def build(fs) -> None:
    """The figure-set entry: measure, print, and write figures/bench/bench.json."""
    from ._bench_batch import before_after, cold_compile, per_substep
    from ._bench_export import measure_export
    from ._bench_large import dask_large, robust_tune
    if fs.quick:          # checks the build, not the speed: a fraction of the runs
        res = measure(repeat_fast=1, t_end=2.0)
        res["models"] = model_variants(repeat=1, t_end=2.0, first_repeat=1, first_all=False)
        res["scaling"] = scaling(sizes=(4,))     # every engine, few runs
        res["export"] = measure_export(t_end=2.0, repeat=1)
        res["batch"] = dict(before_after=before_after(n=8), per_substep=per_substep(1))
        res["large"] = dict(robust_tune=robust_tune(n_rigs=2, t_end=2.0),
                            dask=dask_large(n=200, t_end=0.5))
    else:
        res = measure()
        res["models"] = model_variants()
        res["scaling"] = scaling()
        res["export"] = measure_export()
        res["batch"] = dict(before_after=before_after(), per_substep=per_substep(),
                            cold_compile=cold_compile())
        res["large"] = dict(robust_tune=robust_tune(), dask=dask_large())
    write(fs, res)


def write(fs, res) -> None:
    """The figure set of measured numbers `res` (``bench.json``'s content): the JSON, the
    figures and the index (``--rewrite`` redraws them from a stored bench.json)."""
    sc = res["scaling"]
    fs.json("bench", res)
    from workbench.plotting import PALETTE, SIZES as FIG_SIZES

    from ._common import plt
    sec = res["seconds_median"]
    labels = ["(a) wb.simulate", "(b) python-control\ninterconnect + io_response",
              "(c) scipy solve_ivp\nper sample"]
    vals = [sec["a_wb_simulate"], sec["b_python_control"], sec["c_scipy_solve_ivp"]]
    fig, ax = plt.subplots(figsize=FIG_SIZES["single"])
    ys = np.arange(len(vals))
    for y, v, c in zip(ys, vals, PALETTE[:3]):
        ax.plot([v], [y], "o", ms=10, color=c)
    ax.set_yticks(ys, labels)
    ax.set_xscale("log")
    ax.set_ylim(len(vals) - 0.5, -0.5)        # top to bottom, room for two-line labels
    ratios = [1.0, res["ratio_b_over_a"], res["ratio_c_over_a"]]
    d = res["max_abs_dy_m"]
    diffs = [None, d["a_vs_b"], d["a_vs_c"]]
    for y, v, ratio, dy in zip(ys, vals, ratios, diffs):
        text = f"{v:.3g} s" + ("" if ratio == 1.0 else f"  ({ratio:.0f}x (a))")
        if dy is not None:
            text += f"\nmax |y - y(a)| = {dy:.1e} m"
        right = dy is None             # the slow ones labelled on their left: room there
        ax.annotate(text, (v, y), xytext=(10 if right else -12, 0), textcoords="offset points",
                    va="center", ha="left" if right else "right")
    ax.set_xlim(min(vals) / 3, max(vals) * 30)
    ax.set_xlabel("wall time, median [s] (log scale)")
    top = ax.secondary_xaxis("top", functions=(lambda x: x / vals[0], lambda r: r * vals[0]))
    top.set_xlabel("time relative to (a) [-]")
    # the run in the figure's title, the differences beside their points (the axes title
    # held four lines)
    fig.suptitle(f"Wall time of one run, three ways: {res['run']}", fontsize="medium")
    fs.save(fig, "bench", f"Wall time of the {T_END:g} s pulse run, three ways (medians; this "
                          "build's machine load)")
    fs.numbers.update({"ratio_b_over_a": round(res["ratio_b_over_a"], 1),
                       "ratio_c_over_a": round(res["ratio_c_over_a"], 1),
                       "a_seconds": round(res["seconds_median"]["a_wb_simulate"], 4),
                       "a_rbf_seconds": round(res["seconds_median"]["a_rbf_tuned_pid_table5"], 4),
                       "max_abs_dy_m": res["max_abs_dy_m"],
                       "a_error_vs_10x_finer_step_m": res["a_error_vs_10x_finer_step_m"]})
    fs.sections.append("```\n" + report(res) + "\n```\n\nTimes are medians on a shared 2-core "
                       "machine and vary from build to build; the ratios are what to read. "
                       "`bench.json` holds every number.")
    mv = res.get("models")        # (a stored bench.json from before the section has none)
    if mv is not None:
        _fig_models(fs, mv)
        fs.numbers["models_all_on_ratio"] = round(mv["all_on_ratio"], 2)
        fs.numbers["models_first_call_all_on_s"] = round(mv["first_call_all_on_s"], 2)
        fs.numbers["models_ratio"] = {k: round(r["ratio_to_base"], 2)
                                      for k, r in mv["variants"].items()}
        fs.sections.append("## Model options (`workbench.ModelOptions`)\n\n```\n"
                           + model_report(mv) + "\n```\n\nEach option alone and all of them "
                           "at once (spool, wall heat exchange, lines, continuous centre, "
                           "LuGre), the run compiled and warm; the first call starts a new "
                           "interpreter, imports workbench, loads the variant's compiled model "
                           f"from the numba cache and runs the {T_END:g} s pulse.")
    ex = res.get("export")        # (a stored bench.json from before the section has none)
    if ex is not None:
        from ._bench_export import export_report, fig_export
        fig_export(fs, ex)
        if "skipped" not in ex:
            fs.numbers["export_fmu_ratio"] = round(ex["fmu"]["ratio_fmu_over_loop"], 2)
            fs.numbers["export_step_ns"] = {k: round(r["step_ns"]) for k, r in
                                            ex["controllers"].items()}
        fs.sections.append("## Export: controllers as C, the model as an FMU "
                           "(`workbench.export`)\n\n" + export_report(ex) + "\n\nThe C is "
                           "compiled with `cc -std=c99 -O2 -ffp-contract=off` and loaded with "
                           "ctypes; its step time is the loop in C over the run's "
                           "measurements. The FMU's step is set-input, `fmi2DoStep`, "
                           "get-outputs called from C; the compiled loop's time per sample is "
                           "`wb.simulate` with the same commands.")
    bt = res.get("batch")        # (a stored bench.json from before the section has none)
    if bt is not None:
        from ._bench_batch import batch_report
        ba, ps = bt["before_after"], bt["per_substep"]
        fs.numbers["batch_speedup_1000"] = round(ba["speedup"], 2)
        fs.numbers["batch_seconds_1000"] = round(ba["seconds_after"], 2)
        fs.numbers["loop_over_c_per_substep"] = round(ps["ratio_loop_over_c"], 2)
        fs.sections.append(
            "## Many rigs per compiled call (`workbench.simulate.batch`)\n\n```\n"
            + batch_report(bt) + "\n```\n\nBefore: the path and default of earlier versions "
            "(one `wb.simulate` per run, reduced in Python, 3 RK4 substeps per sample); after: "
            "the batch path (many runs in one compiled call, metrics reduced inside it) at "
            "the default accuracy budget (1e-6 m: one substep per sample on these rigs). "
            "The loop's cost per substep is the slope between 1 and 3 substeps, so it "
            "leaves out what a sample costs once (the controller, the sensors, the "
            "metrics); the C loop runs the same generated equations in open loop.")
    lg = res.get("large")        # (a stored bench.json from before the section has none)
    if lg is not None:
        from ._bench_large import large_report
        fs.numbers["robust_tune_projected_min"] = round(lg["robust_tune"]["projected_s"] / 60, 1)
        fs.numbers["dask_large_runs_per_s"] = round(lg["dask"]["runs_per_s"], 1)
        dk = lg["dask"]
        n_large = f"10^{math.log10(dk['n']):.0f}" if math.log10(dk["n"]).is_integer() \
            else f"{dk['n']}"
        fs.sections.append(
            f"## Large work: robust tuning and {n_large} runs on Dask\n\n```\n" + large_report(lg)
            + "\n```\n\nThe robust tune measures the initial population and one generation "
            "of the differential evolution and projects the rest at the measured time per "
            "generation (candidates that miss the margin constraint are rejected before "
            f"they run, so a generation's cost depends on where the search is). The {n_large} "
            f"runs are short (a {dk['t_end']:g} s step) so that the measurement fits in a "
            f"build; the projection to the {dk['pulse_t_end']:g} s pulse adds the compiled "
            "loop's time of that run (measured above) to "
            "the per-run Python share, which does not grow with the run's length.")
    _fig_scaling(fs, sc)
    fs.numbers["scaling_speedup_1000"] = {r["engine"]: round(r["speedup"], 2)
                                          for r in sc["rows"] if r["n"] == max(SIZES)}
    fs.sections.append(
        "## Scaling: ensembles of runs (`workbench.ensemble`)\n\n```\n" + scaling_report(sc)
        + "\n```\n\n" + _engine_text(sc)
        + f" Projection to 10^{math.log10(PROJECT_RUNS):.0f} runs: "
        + sc["projection_assumes"] + ".")


def _engine_text(sc) -> str:
    """Why the default local engine is threads, from the measured numbers."""
    at = {(r["engine"], r["n"]): r["seconds"] for r in sc["rows"]}
    n0 = min(r["n"] for r in sc["rows"])
    start = at[("processes", n0)] - at[("serial", n0)] / 2
    lo = sc["loop"]
    return (f"The default local engine is threads: a run of the batch path spends "
            f"{100 * (1 - lo['gil_share']):.0f} % of its time in the compiled call, which "
            "releases the GIL (the runs of a chunk and their metrics), so two threads can "
            f"overlap all but the {100 * lo['gil_share']:.0f} % that holds it (each run's "
            "parameters, operating point and packing in Python); the threads share the "
            "compiled code and the cached operating points, and nothing is pickled or started. "
            f"Worker processes pay their start ({start:.1f} s for 2 spawned interpreters at "
            f"{n0} runs, included above) and the pickling of every chunk; a numba prange over "
            "the runs of a chunk would leave the same Python share. On a machine shared with "
            "other work "
            f"(load average {sc['load_before']:.1f}-{sc['load_after']:.1f} on 2 cores) the "
            "speed-ups above measure the share of the cores this build got, not the engines.")


if __name__ == "__main__":  # pragma: no cover
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--repeat-slow", type=int, default=1)
    ap.add_argument("--scaling-one", nargs=2, metavar=("ENGINE", "N"),
                    help="one scaling measurement in this process; prints JSON")
    ap.add_argument("--scaling-only", action="store_true", help="only the scaling section")
    ap.add_argument("--large-only", action="store_true",
                    help="measure only the large-work section (robust tune, 10^5 runs on "
                         "Dask) into the stored bench.json and redraw figures/bench")
    ap.add_argument("--rewrite", action="store_true",
                    help="redraw figures/bench from its stored bench.json (no measuring)")
    a = ap.parse_args()
    if a.rewrite or a.large_only:
        from ._common import FIGURES, FigureSet
        fs = FigureSet("bench", TITLE)
        stored = json.loads((FIGURES / "bench" / "bench.json").read_text())
        if a.large_only:
            from ._bench_large import dask_large, large_report, robust_tune
            stored["large"] = dict(robust_tune=robust_tune(), dask=dask_large())
            print(large_report(stored["large"]))
        write(fs, stored)
        fs.json("index", fs.finish())
        sys.exit(0)
    if a.scaling_one:
        print(json.dumps(scaling_one(a.scaling_one[0], int(a.scaling_one[1]))))
        sys.exit(0)
    if a.scaling_only:
        sc = scaling()
        print(scaling_report(sc))
        print(json.dumps(sc, indent=1))
        sys.exit(0)
    from analysis._bench_export import export_report, measure_export
    out = measure(a.repeat, a.repeat_slow)
    out["models"] = model_variants(a.repeat)
    out["export"] = measure_export(repeat=a.repeat)
    print(report(out))
    print(model_report(out["models"]))
    print(export_report(out["export"]))
    print(json.dumps(out, indent=1))
