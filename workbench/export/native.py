"""Exported C, compiled and loaded: an exported controller as a controller of
:func:`workbench.simulate` (:class:`CController`), for tests, benchmarks and the lessons.

:func:`compile_controller` exports a controller (:func:`workbench.export.controller_c`),
compiles it with the system C compiler and the flags of :data:`~._compile.CFLAGS`, and loads it
with ctypes. The loaded controller has the interface of a Python controller (``reset(u0, Ts)``,
``step(r, meas) -> u``), so ``wb.simulate(plant, c_controller, ...)`` runs the C step in the
loop around the workbench's own plant; :meth:`CController.run` feeds it a whole measurement
sequence in one call (the loop in C).
"""
from __future__ import annotations

import ctypes
import time
from pathlib import Path

import numpy as np

from .._checks import integer, number
from ..controllers.base import N_MEAS, as_measurement
from ._compile import CFLAGS, build_dir, compile_shared
from .controller import controller_c

__all__ = ["CController", "compile_controller"]

_SHIM = """\
/* ctypes entry points of the exported controller {name} (not part of the export) */
#include <stddef.h>
#include "{name}.h"

size_t wbshim_size(void) {{ return sizeof({name}_state); }}
void wbshim_init(void *s, double u0) {{ {name}_init(({name}_state *)s, u0); }}
double wbshim_step(void *s, double r, const double *meas)
{{
    return {name}_step(({name}_state *)s, r, meas);
}}
const double *wbshim_rec(void *s) {{ return (({name}_state *)s)->rec; }}
void wbshim_run(void *s, long long n, const double *r, const double *meas, double *u,
                double *rec)
{{
    long long k;
    int i;
    for (k = 0; k < n; k++) {{
        u[k] = {name}_step(({name}_state *)s, r[k], meas + {nmeas} * k);
        for (i = 0; i < {nrec}; i++) rec[k * {nrec} + i] = (({name}_state *)s)->rec[i];
    }}
}}
void wbshim_loop(void *s, long long n, const double *r, const double *meas, double *u)
{{
    long long k;
    for (k = 0; k < n; k++) u[k] = {name}_step(({name}_state *)s, r[k], meas + {nmeas} * k);
}}
"""

_D = ctypes.POINTER(ctypes.c_double)


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_D)


class CController:
    """An exported controller, compiled and loaded.

    Parameters
    ----------
    library : path
        The shared library built by :func:`compile_controller`.
    name : str
        The export's C prefix.
    Ts : float
        Sample time [s] it was exported for.
    internals : tuple of str
        Names of its recorded internals (``s->rec``).
    settings : dict
        The exported controller's settings (saved with a run's results).
    """

    def __init__(self, library, name: str, Ts: float, internals=(), settings=None):
        self.library = Path(library)
        self.name = name
        self.Ts = float(Ts)
        self.internals = tuple(internals)
        self.settings = dict(type=f"CController({name})", exported=settings or {})
        lib = ctypes.CDLL(str(self.library))
        lib.wbshim_size.restype = ctypes.c_size_t
        lib.wbshim_init.argtypes = [ctypes.c_void_p, ctypes.c_double]
        lib.wbshim_step.argtypes = [ctypes.c_void_p, ctypes.c_double, _D]
        lib.wbshim_step.restype = ctypes.c_double
        lib.wbshim_rec.argtypes = [ctypes.c_void_p]
        lib.wbshim_rec.restype = _D
        for fn in (lib.wbshim_run, lib.wbshim_loop):
            fn.restype = None
        lib.wbshim_run.argtypes = [ctypes.c_void_p, ctypes.c_longlong, _D, _D, _D, _D]
        lib.wbshim_loop.argtypes = [ctypes.c_void_p, ctypes.c_longlong, _D, _D, _D]
        self._lib = lib
        self._state = ctypes.create_string_buffer(lib.wbshim_size())
        self._meas = np.zeros(N_MEAS)
        self._started = False

    def __repr__(self):
        return f"CController({self.name!r}, {self.library})"

    def reset(self, u0: float = 5.0, Ts: float | None = None) -> None:
        """``<name>_init(s, u0)``: the exported parameters and the start state for the
        command u0 [V]. `Ts` [s], if given, must be the exported sample time."""
        if Ts is not None and abs(float(Ts) - self.Ts) > 1e-12 * self.Ts:
            raise ValueError(f"{self.name} was exported for Ts = {self.Ts:g} s, the run has "
                             f"Ts = {Ts:g} s: export it again for this sample time")
        self._lib.wbshim_init(self._state, number("u0", u0, "V"))
        self._started = True

    def step(self, r: float, meas) -> float:
        """One sample of the C step: reference r [m], the measurement vector (or a position
        [m]) -> command u [V]."""
        if not self._started:
            self.reset()
        self._meas[:] = as_measurement(meas)
        return self._lib.wbshim_step(self._state, float(r), _ptr(self._meas))

    @property
    def last(self) -> dict:
        """The internals written by the last step, by name."""
        rec = self._lib.wbshim_rec(self._state)
        return {n: rec[i] for i, n in enumerate(self.internals)}

    def run(self, r, meas, u0: float):
        """The C step over a whole sequence from ``init(u0)``: references r [m] (n,) and
        measurements (n, 4) -> (u [V] (n,), internals (n, n_internals))."""
        r = np.ascontiguousarray(r, dtype=float)
        meas = np.ascontiguousarray(meas, dtype=float)
        if meas.shape != (r.size, N_MEAS):
            raise ValueError(f"meas must have shape ({r.size}, {N_MEAS}), got {meas.shape}")
        self.reset(u0)
        u = np.empty(r.size)
        rec = np.empty((r.size, max(len(self.internals), 1)))
        self._lib.wbshim_run(self._state, r.size, _ptr(r), _ptr(meas), _ptr(u), _ptr(rec))
        return u, rec[:, :len(self.internals)]

    def time_per_step(self, r, meas, u0: float, repeat: int = 5) -> float:
        """Median wall time [s] of one C step over the sequence (r, meas), the loop in C
        (one ctypes call per pass, so the call overhead is spread over len(r) steps)."""
        r = np.ascontiguousarray(r, dtype=float)
        meas = np.ascontiguousarray(meas, dtype=float)
        u = np.empty(r.size)
        repeat = integer("repeat", repeat, minimum=1)
        times = []
        for _ in range(repeat):
            self.reset(u0)
            t0 = time.perf_counter()
            self._lib.wbshim_loop(self._state, r.size, _ptr(r), _ptr(meas), _ptr(u))
            times.append((time.perf_counter() - t0) / r.size)
        return float(np.median(times))


def compile_controller(controller, name: str = "controller", Ts: float = 1e-3,
                       directory=None, flags=CFLAGS) -> CController:
    """Export `controller` as C, compile it into a shared library and load it.

    Parameters
    ----------
    controller : compiled controller
        What :func:`workbench.export.controller_c` exports.
    name : str
        The C prefix. Default ``"controller"``.
    Ts : float
        Sample time [s] of the export. Default 1e-3.
    directory : path, optional
        Existing folder for the files and the library. Default: a new temporary folder.
    flags : sequence of str
        Compiler flags. Default :data:`workbench.export.CFLAGS` (``-std=c99 -O2 -Wall
        -Wextra -Werror -ffp-contract=off``).

    Returns
    -------
    CController

    Raises
    ------
    workbench.export.NoCompilerError
        No C compiler on the machine.

    Examples
    --------
    >>> import workbench as wb
    >>> c = compile_controller(wb.IncrementalPID.table4(), "pid")   # doctest: +SKIP
    >>> res = wb.simulate(wb.Plant(), c, wb.reference.step(0.01), 0.5)   # doctest: +SKIP
    """
    folder = build_dir("wbexport-") if directory is None else Path(directory)
    h, c = controller_c(controller, name, folder, Ts)
    shim = folder / f"wbshim_{name}.c"
    shim.write_text(_SHIM.format(name=name, nmeas=N_MEAS,
                                 nrec=max(len(controller.internals), 1)), encoding="utf-8")
    lib = compile_shared([c, shim], folder / f"lib{name}.so", include=[folder], flags=flags)
    return CController(lib, name, Ts, controller.internals, controller.settings)
