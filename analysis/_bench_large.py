"""The large-work section of the benchmark (:mod:`analysis.bench`): robust tuning and a
10^5-run Monte-Carlo on a Dask cluster.

* **Robust tune** (:func:`robust_tune`): :func:`workbench.design.tune` of the force cascade
  (four parameters, 20 candidates per generation) with ``over=`` the issue's spread of 100
  rigs (:func:`workbench.design.robust.spread`, the 40 s pulse), on the threads engine: the
  initial population and ``maxiter`` generations measured, each generation one ensemble of
  candidates x rigs; the wall time per generation projected to 30 generations.
* **10^5 runs on Dask** (:func:`dask_large`): a Monte-Carlo of 10^5 runs (the scaling section's
  draws, the Table 4 PID, a 2 s step so that the measurement fits in a build) on a
  ``LocalCluster`` of 2 worker processes: wall time, runs per second, tasks and the measured
  per-task overhead, and the projection to 64 workers of 10^5 runs of the 40 s pulse (compute
  per run from this measurement scaled by the run length, the scheduler's per-task cost from
  the no-op tasks).
"""
from __future__ import annotations

import os
import time

import numpy as np

__all__ = ["robust_tune", "dask_large", "large_report", "TUNE_TARGET_S"]

#: The issue's target for 30 generations of 20 candidates on 100 rigs [s].
TUNE_TARGET_S = 600.0


def _load() -> float:
    try:
        return os.getloadavg()[0]
    except OSError:          # pragma: no cover
        return float("nan")


def robust_tune(n_rigs: int = 100, maxiter: int = 1, popsize: int = 5, t_end: float = 40.0,
                generations: int = 30) -> dict:
    """Wall time of a robust tune of the force cascade over `n_rigs` rigs of the spread
    (``popsize`` x 4 candidates per generation, ``maxiter`` generations after the initial
    population), and its projection to `generations` generations."""
    import workbench as wb
    from workbench.design import presets, robust

    s = presets.STRUCTURES["force_cascade"]
    over = robust.spread(n=n_rigs, t_end=t_end)
    load0 = _load()
    t0 = time.perf_counter()
    res = wb.design.tune(s["factory"], s["bounds"], over=over, seed=1, maxiter=maxiter,
                         popsize=popsize, engine="threads", workers=2)
    wall = time.perf_counter() - t0
    ens = res.engine["ensembles"]
    per_gen = wall / max(ens, 1)
    per_run = wall / max(res.runs, 1)
    cand = popsize * len(s["bounds"])
    return dict(n_rigs=n_rigs, t_end=t_end, candidates_per_generation=cand, ensembles=ens, runs=res.runs,
                simulated_candidates=res.simulations, rejected=res.rejected, wall_s=wall,
                seconds_per_generation=per_gen, seconds_per_run=per_run,
                projected_generations=generations,
                projected_s=per_gen * (generations + 1),
                projected_all_simulated_s=per_run * n_rigs * cand * (generations + 1),
                load_before=load0, load_after=_load(), x=[float(v) for v in res.x],
                cost=float(res.cost))


def dask_large(n: int = 10 ** 5, t_end: float = 2.0, pulse_t_end: float = 40.0,
               workers=(2, 64)) -> dict:
    """`n` runs on a LocalCluster of 2 worker processes (module notes)."""
    import distributed

    import workbench as wb
    from workbench.ensemble import Uniform

    from .bench import _dask_overhead
    p = wb.ServoParams()
    spec = wb.MonteCarlo(wb.IncrementalPID.table4, n=n, seed=2026, t_end=t_end,
                         reference=wb.reference.step(0.05),
                         draws={"C": Uniform.around(p.C, 0.15), "mass": Uniform(0.3, 1.0),
                                "Ps": Uniform(p.Pe + 4e5, p.Pe + 6e5)})
    load0 = _load()
    t0 = time.perf_counter()
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    client = distributed.Client(cluster)
    start = time.perf_counter() - t0
    try:
        wb.run_ensemble(wb.MonteCarlo(spec.controller, spec.draws, n=4, t_end=t_end,
                                      reference=spec.reference), engine=client, progress=False)
        over = _dask_overhead(client)
        t0 = time.perf_counter()
        res = wb.run_ensemble(spec, engine=client, progress=False)
        wall = time.perf_counter() - t0
    finally:
        client.close()
        cluster.close()
    chunk = res.engine["chunk_size"]
    tasks = int(np.ceil(n / chunk))
    ok = int((res.frame["status"] == "ok").sum())
    per_run_worker = wall * 2 / n                     # [s] of one worker per run
    sched = tasks * over["dask_per_task_s"]
    # the 40 s pulse: the compiled part grows with the run length, the per-run Python part
    # (parameters, rest state, packing) does not; split with the measured share of one run
    from .bench import _loop_share
    share = _loop_share()
    py_s = share["run_s"] - share["loop_s"]           # [s] per run outside the compiled call
    loop_pulse = share["loop_s"]                      # [s] compiled, 40 s pulse (bench spec)
    compiled_short = max(per_run_worker - py_s, 0.0)
    pulse_run = py_s + loop_pulse
    projection = {}
    for w in workers:
        compute = n * pulse_run / w
        sched_p = n / max(1, chunk) * over["dask_per_task_s"]
        projection[str(w)] = dict(seconds=max(compute, sched_p), compute_s=compute,
                                  scheduler_s=sched_p)
    return dict(n=n, t_end=t_end, wall_s=wall, runs_per_s=n / wall, ok=ok, chunk_size=chunk,
                tasks=tasks, cluster_start_s=start, per_run_worker_s=per_run_worker,
                scheduler_s=sched, scheduler_share=sched / wall, compiled_short_s=compiled_short,
                pulse_run_s=pulse_run, pulse_t_end=pulse_t_end, projection=projection,
                load_before=load0, load_after=_load(), **over,
                frame_mb=float(res.frame.memory_usage(deep=True).sum() / 1e6))


def large_report(lg: dict) -> str:
    lines = []
    rt = lg.get("robust_tune")
    if rt is not None:
        ok = "met" if rt["projected_s"] <= TUNE_TARGET_S else "not met"
        lines += [
            f"robust tune: force cascade, {rt['candidates_per_generation']} candidates per "
            f"generation, each on {rt['n_rigs']} rigs of the spread ({rt['t_end']:g} s pulse), "
            "threads, "
            f"2 workers (load average {rt['load_before']:.1f} before, {rt['load_after']:.1f} "
            "after)",
            f"  {rt['ensembles']} generations (the initial population included) in "
            f"{rt['wall_s']:.0f} s: {rt['seconds_per_generation']:.0f} s per generation, "
            f"{rt['runs']} runs ({rt['seconds_per_run'] * 1e3:.1f} ms per run), "
            f"{rt['rejected']} of {rt['rejected'] + rt['simulated_candidates']} candidates "
            "rejected by the margins before any run",
            f"  projected {rt['projected_generations']} generations: "
            f"{rt['projected_s'] / 60:.1f} min at this rejection rate, "
            f"{rt['projected_all_simulated_s'] / 60:.1f} min if every candidate ran "
            f"(target <= {TUNE_TARGET_S / 60:.0f} min: {ok})"]
    dk = lg.get("dask")
    if dk is not None:
        lines += [
            f"{dk['n']:,} runs on a Dask LocalCluster (2 worker "
            f"processes): the Table 4 PID, a {dk['t_end']:g} s step, metrics only (load "
            f"average {dk['load_before']:.1f} before, {dk['load_after']:.1f} after)",
            f"  {dk['wall_s']:.0f} s, {dk['runs_per_s']:.0f} runs/s, {dk['ok']} ok; "
            f"{dk['tasks']} tasks of {dk['chunk_size']} runs; cluster start "
            f"{dk['cluster_start_s']:.1f} s (not included); result frame "
            f"{dk['frame_mb']:.0f} MB",
            f"  per-task overhead {dk['dask_per_task_s'] * 1e3:.2f} ms (2000 no-op tasks), "
            f"round trip {dk['dask_round_trip_s'] * 1e3:.1f} ms: the scheduler's share of "
            f"the run {100 * dk['scheduler_share']:.2f} %",
            f"  projected, {dk['n']:,} runs of the "
            f"{dk['pulse_t_end']:g} s pulse ({dk['pulse_run_s'] * 1e3:.1f} ms per run and "
            "worker): " + ", ".join(
                f"{w} workers {v['seconds'] / 60:.1f} min" for w, v in
                dk["projection"].items())]
    return "\n".join(lines)
