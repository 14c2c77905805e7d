"""The plant's plain C loop, built and timed: what the generated equations cost per RK4 substep
when compiled with the system compiler instead of numba.

:func:`plant_loop_timing` compiles the FMU's plant (:mod:`._plant`: the translated integrator
and friction guards, the right-hand side printed by sympy) with ``cc -O2 -ffp-contract=off``
into a loop over samples with the command held per sample, runs it in one call from the
operating point, and returns the time per substep. The same loop in numba is
``Plant.kernels.advance`` called per sample; the benchmark compares the two.
"""
from __future__ import annotations

import ctypes
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from .._checks import integer, number
from ..options import ModelOptions
from ..params import ServoParams

__all__ = ["plant_loop_timing", "plant_loop_library"]

_LOOP = """
#include <math.h>
{plant}

/* n samples from x (updated) with the command u[k] (the last one held past nu); returns the
 * switches located, or -(k + 1) when the state left the physical range at sample k */
long long wbloop_run(double *x, const double *u, long long nu, double *p, double Ts,
                     long long nsub, long long n)
{{
    {X} s;
    wb_a1 pv;
    long long k, events = 0;
    int i;
    pv.d = p;
    pv.n = {np};
    for (i = 0; i < {nx}; i++) s.a[i] = x[i];
    for (k = 0; k < n; k++) {{
        {R} r = {sample}(s, u[k < nu ? k : nu - 1], pv, Ts, nsub);
        s = r.f0;
        events += r.f2;
        if (!r.f3) {{
            events = -(k + 1);
            break;
        }}
    }}
    for (i = 0; i < {nx}; i++) x[i] = s.a[i];
    return events;
}}
"""

_MEMO: dict = {}


def plant_loop_library(model=None):
    """The compiled C loop of the model `model` (built once per process): a ctypes function
    ``wbloop_run(x, u, nu, p, Ts, nsub, n)`` (module notes)."""
    from ._compile import CFLAGS, compile_shared
    from ._plant import plant_program
    from ..model.variants import module
    options = ModelOptions.coerce(model)
    if options in _MEMO:
        return _MEMO[options]
    mod = module(options)
    prog = plant_program(mod, fmu=False)
    src = _LOOP.format(plant=prog.source, X=prog.state, R=prog.sample_ret, sample=prog.sample,
                       nx=mod.NX, np=len(ServoParams().vector()))
    tmp = Path(tempfile.mkdtemp(prefix="wbloop-"))
    try:
        (tmp / "loop.c").write_text(src, encoding="utf-8")
        lib_path = compile_shared([tmp / "loop.c"], tmp / "libloop.so", flags=CFLAGS)
        lib = ctypes.CDLL(str(lib_path))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)      # the loaded library stays mapped
    D = ctypes.POINTER(ctypes.c_double)
    fn = lib.wbloop_run
    fn.argtypes = [D, D, ctypes.c_longlong, D, ctypes.c_double, ctypes.c_longlong,
                   ctypes.c_longlong]
    fn.restype = ctypes.c_longlong
    _MEMO[options] = (lib, fn)
    return lib, fn


def plant_loop_timing(params=None, model=None, *, samples: int = 40_000, u=10.0,
                      Ts: float = 1e-3, nsub: int | None = None, y0: float = 0.0,
                      repeat: int = 5) -> dict:
    """Time the plant's plain C loop: `samples` samples of the open loop from the operating
    point at y0 [m] under the command `u` [V] (a number held throughout, default 10 V: the
    valve full open, a run into the end stop; or one command per sample).

    Parameters
    ----------
    params : ServoParams, optional
        Default: the consistent preset.
    model : ModelOptions or dict, optional
        The model options. Default: the paper's model.
    samples : int
        Samples per run. Default 40 000 (the 40 s pulse at 1 ms).
    u : float or array_like
        The command [V].
    Ts : float
        Sample time [s]. Default 1e-3.
    nsub : int, optional
        RK4 substeps per sample (default 3, as :func:`workbench.simulate`).
    y0 : float
        Start position [m].
    repeat : int
        Runs timed; the median is reported. Default 5.

    Returns
    -------
    dict
        ``ns_per_substep`` (median wall time of the loop per RK4 substep [ns], the located
        switches' extra evaluations included), ``ns_per_sample``, ``seconds_all``, ``samples``,
        ``nsub``, ``events`` (switches located per run), ``x_final`` (the state after the run,
        for comparison with the compiled loop), ``flags`` (the compiler flags).

    Examples
    --------
    >>> out = plant_loop_timing(samples=1000, repeat=1)         # doctest: +SKIP
    >>> out["ns_per_substep"] > 0                               # doctest: +SKIP
    True
    """
    from ..model.plant import DEFAULT_NSUB, Plant
    from ._compile import CFLAGS
    params = ServoParams.coerce(params)
    samples = integer("samples", samples, minimum=1)
    repeat = integer("repeat", repeat, minimum=1)
    Ts = number("Ts", Ts, "s", positive=True)
    nsub = DEFAULT_NSUB if nsub is None else integer("nsub", nsub, minimum=1)
    uu = np.atleast_1d(np.asarray(u, dtype=float)).copy()
    if uu.ndim != 1 or uu.size == 0 or not np.all(np.isfinite(uu)):
        raise ValueError(f"u must be a finite command [V] or one per sample, got shape "
                         f"{uu.shape}")
    plant = Plant(params, model)
    x0 = plant.operating_point(number("y0", y0, "m")).x
    p = params.vector()
    _, fn = plant_loop_library(plant.options)
    D = ctypes.POINTER(ctypes.c_double)
    times, events, x = [], 0, None
    for _ in range(repeat):
        x = x0.copy()
        t0 = time.perf_counter()
        events = fn(x.ctypes.data_as(D), uu.ctypes.data_as(D), uu.size, p.ctypes.data_as(D),
                    Ts, nsub, samples)
        times.append(time.perf_counter() - t0)
    if events < 0:
        raise ValueError(f"the state left the physical range at sample {-events - 1}")
    med = float(np.median(times))
    return dict(ns_per_substep=med / (samples * nsub) * 1e9, ns_per_sample=med / samples * 1e9,
                seconds_all=times, samples=samples, nsub=nsub, events=int(events),
                x_final=x.tolist(), flags=list(CFLAGS), model=plant.options.tag)
