"""The throughput section of the benchmark (:mod:`analysis.bench`): many rigs per compiled call.

* **Before and after** (:func:`before_after`): the 1000-run Monte-Carlo of the scaling section
  (the Table 4 PID on the 40 s pulse over C, mass and Ps, metrics only) on the threads engine
  two ways in the same build: one ``wb.simulate`` per run at the earlier fixed ``nsub = 3``
  (``run_ensemble(batch=False)``: the path and default of earlier versions), and the default
  now, the batch path at the 1e-6 m accuracy budget. The same spec at one ``nsub`` gives the
  same frame both ways (compared).
* **Against the limit** (:func:`per_substep`): ns per RK4 substep of the generated right-hand
  side alone (four evaluations per substep, in a compiled loop), of the whole closed loop (the
  slope of the 40 s pulse's time between 1 and 3 substeps, the controller and metrics
  included), and of the plant's plain C loop of the same generated equations compiled with
  ``cc -O2`` (:func:`workbench.export.plant_loop_timing`, the same commands; the same slope),
  their ratio (target: the loop within 1.5x of C).
* **Cold compile** (:func:`cold_compile`): a new process with an empty compiled-code cache
  imports workbench and runs the 40 s pulse once (every compile included, and per piece),
  then a second controller; a new process on that cache runs a model option.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile


__all__ = ["before_after", "per_substep", "cold_compile", "batch_report", "LOOP_C_TARGET"]

#: The whole loop per substep within this factor of the plain C loop.
LOOP_C_TARGET = 1.5


def _median(fn, repeat):
    """Median wall time [s] of `repeat` calls of fn (the benchmark's timer)."""
    from .bench import _median_time
    return _median_time(fn, repeat)[0]


def before_after(n: int = 1000, repeat: int = 1) -> dict:
    """The n-run Monte-Carlo of the scaling section on threads, the per-run path at nsub = 3
    against the batch path at the default budget; and both paths at one nsub, compared."""
    import workbench as wb

    from .bench import scaling_spec
    spec = scaling_spec(n)
    old = wb.MonteCarlo(spec.controller, spec.draws, n=n, seed=spec.seed, t_end=spec.t_end,
                        nsub=3)
    wb.run_ensemble(scaling_spec(4), engine="threads", progress=False)      # warm
    wb.run_ensemble(scaling_spec(4), engine="threads", progress=False, batch=False)
    t_old = _median(lambda: wb.run_ensemble(old, engine="threads", workers=2, progress=False,
                                            batch=False), repeat)
    t_new = _median(lambda: wb.run_ensemble(spec, engine="threads", workers=2, progress=False),
                    repeat)
    check = scaling_spec(min(n, 40))
    a = wb.run_ensemble(check, engine="threads", progress=False).frame
    b = wb.run_ensemble(check, engine="threads", progress=False, batch=False).frame
    return dict(n=n, seconds_before=t_old, seconds_after=t_new, speedup=t_old / t_new,
                before="one wb.simulate per run, nsub = 3, threads, 2 workers",
                after="batch path, accuracy 1e-6 m, threads, 2 workers",
                same_frame_both_paths=bool(a.equals(b)), checked_runs=int(len(a)))


def _rhs_ns(repeat: int = 5, n: int = 1_000_000) -> float:
    """ns per evaluation of the generated right-hand side (slip, forward side), compiled."""
    import numba

    import workbench as wb
    from workbench import _generated as g
    p = wb.Plant().p

    @numba.njit
    def loop(p, n):
        c = g.consts_forward(7.5, p)
        s = 0.0
        for i in range(n):
            d = g.rhs((0.0, 0.2, 4.0e5 + 1e-3 * i, 2.5e5), 0, g.SLIP, 1.0, p, c)
            s += d[1]
        return s
    loop(p, 10)
    return _median(lambda: loop(p, n), repeat) / n * 1e9


def per_substep(repeat: int = 5) -> dict:
    """ns per RK4 substep: the right-hand side alone (x4), the whole closed loop, the C loop."""
    import workbench as wb
    from workbench.export import plant_loop_timing
    plant, op = wb.Plant(), wb.operating_point(wb.ServoParams.consistent())
    pid, ref = wb.IncrementalPID.table4(), wb.reference.pulse()
    runs = {k: wb.simulate(plant, pid, ref, 40.0, nsub=k) for k in (1, 3)}
    t = {k: _median(lambda k=k: wb.simulate(plant, pid, ref, 40.0, nsub=k), repeat)
         for k in (1, 3)}
    n = runs[1].t.size
    loop_sub = (t[3] - t[1]) / (2 * n) * 1e9
    c = {k: plant_loop_timing(u=runs[k].u, samples=n, nsub=k, repeat=repeat) for k in (1, 3)}
    c_sub = (c[3]["ns_per_sample"] - c[1]["ns_per_sample"]) / 2
    rhs = _rhs_ns(repeat)
    return dict(rhs_ns=rhs, rhs_x4_ns=4 * rhs, loop_ns_per_substep=loop_sub,
                loop_ns_per_sample_1=t[1] / n * 1e9, loop_ns_per_sample_3=t[3] / n * 1e9,
                c_ns_per_substep=c_sub, c_ns_per_sample_1=c[1]["ns_per_sample"],
                c_ns_per_sample_3=c[3]["ns_per_sample"],
                ratio_loop_over_c=loop_sub / c_sub, c_flags=c[1].get("flags"),
                run="40 s pulse, Table 4 PID, consistent preset (C: the same commands, open "
                    "loop)")


#: The cold-compile measurement, run in a new process: import, then each step of argv[1]
#: (``base``: the 40 s pulse under the Table 4 PID on the base model; ``second``: the same under
#: a second built-in controller; ``option``: the Table 4 PID on the LuGre model option, its
#: generation timed apart), with numba's compile events summed per piece (self time).
_COLD = r"""
import json, sys, time
from numba.core import event
stack, pieces = [], {}
def piece(name):
    if name.startswith(("march", "jac_")):
        return "probe"
    if name.startswith(("run", "measure")) or name.endswith("_step"):
        return "loop"
    return "plant"
class Timer(event.Listener):
    def on_start(self, ev):
        stack.append([time.perf_counter(), 0.0])
    def on_end(self, ev):
        t, inner = stack.pop()
        dt = time.perf_counter() - t
        if stack:
            stack[-1][1] += dt
        k = piece(ev.data["dispatcher"].py_func.__qualname__)
        pieces[k] = pieces.get(k, 0.0) + dt - inner
event.register("numba:compile", Timer())
t0 = time.perf_counter()
import workbench as wb
out = dict(import_s=time.perf_counter() - t0)
for step in sys.argv[1].split(","):
    pieces.clear()
    t = time.perf_counter()
    ctrl = (wb.PositionalPID(kp=200.0, ki=0.0, kd=5.0, tf=0.005) if step == "second"
            else wb.IncrementalPID.table4())
    plant = wb.Plant(model={"friction": "lugre"}) if step == "option" else wb.Plant()
    if step == "option":
        out["option_generate_s"] = time.perf_counter() - t
        t = time.perf_counter()
    wb.simulate(plant, ctrl, wb.reference.pulse(), 40.0)
    out[step + "_s"] = time.perf_counter() - t
    out[step + "_pieces_s"] = {k: round(v, 3) for k, v in sorted(pieces.items())}
print(json.dumps(out))
"""


def _cold(steps: str, cache: str) -> dict:
    import json
    env = dict(os.environ, WORKBENCH_CACHE_DIR=cache, WORKBENCH_QUIET="1")
    out = subprocess.run([sys.executable, "-c", _COLD, steps], capture_output=True, text=True,
                         check=True, env=env, cwd=cache)
    return json.loads(out.stdout.strip().splitlines()[-1])


def cold_compile(option: bool = True) -> dict:
    """A new process, an empty compiled-code cache: import workbench, run the 40 s pulse
    (``import_s``, ``first_run_s``, ``total_s``), its compile per piece
    (``first_run_pieces_s``: ``plant`` the integrator, ``probe`` the accuracy probe, ``loop``
    the loop with its kernel and the sensors; numba's compile events, self time), then a
    second built-in controller in the same process (``second_controller_s``: only its loop
    compiles); with `option`, a new process on that cache runs the LuGre model option
    (``option_generate_s`` its sympy generation and Plant, ``option_first_run_s`` its first run)."""
    with tempfile.TemporaryDirectory() as tmp:
        a = _cold("base,second", tmp)
        b = _cold("option", tmp) if option else {}
    out = dict(import_s=a["import_s"], first_run_s=a["base_s"],
               total_s=a["import_s"] + a["base_s"],
               first_run_pieces_s=a["base_pieces_s"], second_controller_s=a["second_s"],
               second_controller_pieces_s=a["second_pieces_s"])
    if b:
        out.update(option="friction=lugre", option_generate_s=b["option_generate_s"],
                   option_first_run_s=b["option_s"], option_pieces_s=b["option_pieces_s"])
    return out


def batch_report(b: dict) -> str:
    ba, ps = b["before_after"], b["per_substep"]
    lines = [f"before/after: {ba['n']} runs of the 40 s pulse, metrics only, 2 cores",
             f"  before ({ba['before']}): {ba['seconds_before']:.2f} s",
             f"  after  ({ba['after']}): {ba['seconds_after']:.2f} s",
             f"  speed-up {ba['speedup']:.2f}x; the two paths give the same frame at one nsub: "
             f"{ba['same_frame_both_paths']} ({ba['checked_runs']} runs compared)",
             f"per RK4 substep ({ps['run']}):",
             f"  generated right-hand side alone: {ps['rhs_ns']:.0f} ns per evaluation, "
             f"{ps['rhs_x4_ns']:.0f} ns per substep (4 evaluations)",
             f"  the whole compiled loop: {ps['loop_ns_per_substep']:.0f} ns per substep "
             f"({ps['loop_ns_per_sample_1']:.0f} ns per sample at 1 substep, "
             f"{ps['loop_ns_per_sample_3']:.0f} at 3)",
             f"  the plain C loop (cc -O2): {ps['c_ns_per_substep']:.0f} ns per substep "
             f"({ps['c_ns_per_sample_1']:.0f} ns per sample at 1, "
             f"{ps['c_ns_per_sample_3']:.0f} at 3)",
             f"  loop / C = {ps['ratio_loop_over_c']:.2f} (target <= {LOOP_C_TARGET:g})"]
    cc = b.get("cold_compile")
    if cc is not None:
        lines.append(f"cold compile (empty cache, new process): import {cc['import_s']:.1f} s, "
                     f"first 40 s run {cc['first_run_s']:.1f} s")
        pieces = cc.get("first_run_pieces_s")
        if pieces:
            lines.append("  of which compiling " + ", ".join(
                f"{k} {v:.1f} s" for k, v in pieces.items()) + "; a second controller then "
                f"{cc['second_controller_s']:.1f} s")
        if "option_first_run_s" in cc:
            lines.append(f"  the model option {cc['option']} (base cached): generated in "
                         f"{cc['option_generate_s']:.1f} s, first run "
                         f"{cc['option_first_run_s']:.1f} s")
    return "\n".join(lines)
