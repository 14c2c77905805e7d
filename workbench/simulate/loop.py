"""The sampled closed loop, compiled: one template specialised per (model, controller).

At each sample k the state is classified (its friction mode), measured through the sensors,
the controller's kernel turns r(k) and the measurement into u(k), the valve saturates it, and
the integrator advances the plant over the sample with u(k) held. :func:`compiled_loop` binds
the template :func:`run` to a model's compiled numerics and to a controller's kernel
(:mod:`workbench._jit`), so the controller's step is inlined into the loop: there is no
dispatch per sample. Built-in controllers (kernels defined in the package) get loops cached on
disk; a user's kernel gets its loop compiled once per process (about 1-2 s on a 2-core machine,
import and a 40 s run included; ``python -m analysis bench`` measures it).

:func:`run_python` is the same loop in Python for controllers written in Python: it calls the
same compiled classification, sensors and integrator, so a Python twin of a compiled
controller gives the same numbers.

Both stop at the first sample whose command is not finite or whose state has left the
physical range (a non-finite value, a pressure <= 0, a position outside the stroke) and report
where (status codes :data:`OK`, :data:`BAD_COMMAND`, :data:`BAD_STATE`).
"""
from __future__ import annotations

import math
import sys

import numpy as np

from .._jit import announce, announced, is_cached, specialise, template
from .._metrics_compiled import reduce_run
from ..controllers.base import N_MEAS, is_builtin_kernel
from ..model.valve import U_MAX, U_MIN, saturate
from .sensors import measure

__all__ = ["run", "run_batch", "compiled_loop", "compiled_batch", "run_python", "OK",
           "BAD_COMMAND", "BAD_STATE", "kernel_is_builtin", "COMPILE_S", "TEMPLATES", "state_ok",
           "announce_plant", "plant_compile_s"]

#: Bound by specialisation: the generated model, its classify and advance, the controller.
model = None
classify = None
advance = None
step = None

TEMPLATES = ("state_ok", "run", "run_batch")

OK, BAD_COMMAND, BAD_STATE = 0, 1, 2


@template(inline="always")
def state_ok(x, ym):
    """True while the state is finite, the pressures positive and y inside the stroke."""
    for i in range(model.NX):
        if not math.isfinite(x[i]):
            return False
    return x[model.X_PA] > 0.0 and x[model.X_PB] > 0.0 and abs(x[model.X_Y]) <= ym


@template(nogil=True)
def run(cp, cs, rec, x0, p, r, k0, Ts, nsub, sp, ss, noise, every, X, U, UR, M, E, REC, Z):
    """Samples k0, k0 + 1, ... of a run, one per entry of `r` [m].

    Rows ``k // every`` of the output arrays receive samples k with ``k % every == 0``: the
    state X, the applied command U and the raw one UR [V], the mode M, the internals REC and
    (if Z has rows) the measurement Z; E counts the switches of every sample. `cs`, `rec` and
    the sensor lags `ss` are updated in place. Returns (samples done, status, last state);
    the status is OK, BAD_COMMAND (at sample k0 + done) or BAD_STATE (reached by sample
    k0 + done)."""
    x = model.as_state(x0)
    meas = np.empty(N_MEAS)
    n = r.shape[0]
    ym = 0.5 * p[model.I_stroke] * (1.0 + 1e-9)
    ps = p[model.I_Ps]
    keep_z = Z.shape[0] > 0
    for i in range(n):
        k = k0 + i
        mode, s, x = classify(x, p)
        measure(sp, ss, x, noise, i, ps, meas)
        uraw = step(cp, cs, r[i], meas, rec)
        u = saturate(uraw)
        j = k // every
        if k % every == 0:
            for q in range(model.NX):
                X[j, q] = x[q]
            U[j] = u
            UR[j] = uraw
            M[j] = mode
            for q in range(rec.shape[0]):
                REC[j, q] = rec[q]
            if keep_z:
                for q in range(N_MEAS):
                    Z[j, q] = meas[q]
        if not math.isfinite(uraw):
            return i, BAD_COMMAND, x
        x, nev = advance(x, u, p, Ts, nsub)
        E[j] += nev
        if not state_ok(x, ym):
            return i + 1, BAD_STATE, x
    return n, OK, x


@template(nogil=True)
def run_batch(CP, CS, P, X0, NSUB, SP, SS, NOISE, r, t, Ts, bounds, bands, ss_fraction,
              endstop, X, U, UR, M, E, REC, Z, e, STATUS, DONE, XEND, VMAX, OVERALL, SEG,
              SEGB):
    """Runs i = 0, 1, ... of one controller kernel on one reference, each reduced to its
    metrics where it ran: row i of CP, CS (updated in place), P, X0, NSUB, SP, SS and NOISE
    are run i's controller parameters and state, plant parameters, start state, substeps,
    sensor parameters and lags and sensor noise; X, U, UR, M, E, REC, Z, e are scratch of the
    run's length, reused by every run. Each run is :func:`run` over every sample of `r` (the
    same arithmetic as one :func:`workbench.simulate`); a run that ends OK is reduced by
    :func:`workbench._metrics_compiled.reduce_run` into OVERALL[i], SEG[i], SEGB[i], and
    every run leaves its status, samples done, last state and peak |v| [m/s] in STATUS,
    DONE, XEND and VMAX."""
    nrec = REC.shape[1]
    for i in range(CP.shape[0]):
        rec = np.zeros(nrec)
        for q in range(E.shape[0]):
            E[q] = 0
        # k0 = 0 and every = 1 as int64 values, not literals: the loop compiled for a plain
        # simulate serves here (a literal would make numba compile `run` once more)
        done, status, x = run(CP[i], CS[i], rec, X0[i], P[i], r, np.int64(0), Ts, NSUB[i],
                              SP[i], SS[i], NOISE[i], np.int64(1), X, U, UR, M, E, REC, Z)
        STATUS[i] = status
        DONE[i] = done
        for q in range(model.NX):
            XEND[i, q] = x[q]
        vm = 0.0
        for k in range(min(done, X.shape[0])):
            vm = max(vm, abs(X[k, model.X_V]))
        VMAX[i] = vm
        if status == OK:
            reduce_run(t, r, X[:, model.X_Y], U, M, bounds, bands, ss_fraction, endstop, e,
                       OVERALL[i], SEG[i], SEGB[i])


def kernel_is_builtin(kernel) -> bool:
    """True for a kernel defined in the package and cached on disk (its loop can be too)."""
    return is_builtin_kernel(kernel)


_LOOPS: dict = {}


def _specialised(kern, kernel):
    """The templates of this module specialised to the model numerics `kern` and the
    controller kernel `kernel` (memoised)."""
    builtin = kernel_is_builtin(kernel)
    key = (kern.tag, kernel if not builtin else
           f"{kernel.py_func.__module__}.{kernel.py_func.__qualname__}")
    ns = _LOOPS.get(key)
    if ns is None:
        if builtin:
            tag = f"{kern.tag}__{kernel.py_func.__module__.rsplit('.', 1)[-1]}_" \
                  f"{kernel.py_func.__qualname__}"
        else:
            tag = f"{kern.tag}__user{id(kernel)}"
        ns = specialise(sys.modules[__name__], TEMPLATES,
                        {"model": kern.model, "classify": kern.classify,
                         "advance": kern.advance, "step": kernel}, tag,
                        cache=builtin and kern.cacheable)
        _LOOPS[key] = ns
    return ns


#: Cold-compile times on a 2-core machine [s], as measured by ``python -m analysis bench``
#: (:func:`analysis._bench_batch.cold_compile`, an empty cache, per piece): ``plant`` the
#: integrator of a model (:func:`workbench.model.hybrid.advance` with the model's right-hand
#: side and friction guards, and its operating point), ``probe`` what the accuracy budget adds
#: (the open-loop probe and the slip-mode Jacobians of
#: :func:`workbench.model.accuracy.stable_substeps`), ``loop`` the simulator loop of one
#: built-in controller on top of them (its kernel and the sensors included), ``user`` a user's
#: kernel and its loop (compiled once per process), ``batch`` the batch loop of one controller
#: (:func:`run_batch`) and ``metrics`` the compiled metrics it reduces runs with (once for all
#: controllers). ``plant``, ``probe`` and ``loop`` are the recorded benchmark's
#: (figures/bench/bench.json, ``batch.cold_compile.first_run_pieces_s``, to 0.1 s; a test keeps
#: them equal); the others were measured the same way once.
COMPILE_S = dict(plant=6.2, probe=1.8, loop=1.2, user=1.5, batch=2.5, metrics=3.5)


def _ready(fn) -> bool:
    """True when calling the dispatcher `fn` compiles nothing: it is compiled in this process
    or has an entry in the on-disk cache."""
    return bool(fn.signatures) or is_cached(fn)


def _model_name(kern) -> str:
    return "the base model" if kern.tag == "base" else f"the model {kern.tag.split('_')[0]!r}"


def plant_compile_s(kern, probe: bool = False) -> float:
    """Seconds (:data:`COMPILE_S`) of compiling what a run on the model numerics `kern` needs
    before its loop and that is not compiled yet: the integrator, and with `probe` (a run that
    chooses its substeps from an accuracy budget) the accuracy probe; 0 when all is ready."""
    secs = 0.0 if _ready(kern.advance) else COMPILE_S["plant"]
    if probe and not (_ready(kern.march) and _ready(kern.model.jac_forward)
                      and _ready(kern.model.jac_reverse)):
        secs += COMPILE_S["probe"]
    return secs


def announce_plant(kern, probe: bool = False) -> None:
    """One line on stderr before a run compiles the numerics of its model (integrator and, with
    `probe`, the accuracy probe): what and roughly how long; nothing when they are ready."""
    secs = plant_compile_s(kern, probe)
    if secs <= 0.0:
        return
    if kern.cacheable:
        when = f"first use on this machine: about {secs:.0f} s on 2 cores; cached afterwards"
    else:                              # a friction law from outside the package
        when = f"with the friction law {kern.law.name!r}: about {secs:.0f} s, once per process"
    announce((kern.tag, "plant"), f"compiling the numerics of {_model_name(kern)} ({when})")


def _announce_compile(kern, kernel, fn, what: str, label=None) -> None:
    """One line on stderr before the first call of `fn` compiles it (what, roughly how long:
    the loop, and the integrator if that is neither compiled nor announced yet)."""
    if _ready(fn):
        return
    name = label or kernel.py_func.__qualname__
    model = _model_name(kern)
    builtin = kernel_is_builtin(kernel)
    secs = COMPILE_S["loop" if builtin else "user"]
    if what == "batch loop":
        secs += COMPILE_S["batch"] - COMPILE_S["loop"]
        secs += 0.0 if _ready(reduce_run) else COMPILE_S["metrics"]
    secs += 0.0 if announced((kern.tag, "plant")) else plant_compile_s(kern)
    if not builtin:
        announce((kern.tag, id(kernel), what), f"compiling the {what} for your controller "
                 f"{name} on {model} (about {secs:.0f} s, once per process)")
    elif not kern.cacheable:           # a friction law from outside the package
        announce((kern.tag, name, what), f"compiling the {what} for {name} on {model} with "
                 f"the friction law {kern.law.name!r} (about {secs:.0f} s, once per process)")
    else:
        announce((kern.tag, name, what), f"compiling the {what} for {name} on {model} "
                 f"(first use on this machine: about {secs:.0f} s on 2 cores; cached "
                 "afterwards)")


def compiled_loop(kern, kernel, label=None):
    """The loop :func:`run` specialised to the model numerics `kern`
    (:func:`workbench.model.compiled.kernels`) and the controller kernel `kernel` (`label`:
    the controller's name, for the line printed before a first compile)."""
    fn = _specialised(kern, kernel).run
    _announce_compile(kern, kernel, fn, "simulator loop", label)
    return fn


def compiled_batch(kern, kernel, label=None):
    """:func:`run_batch` specialised like :func:`compiled_loop`."""
    fn = _specialised(kern, kernel).run_batch
    _announce_compile(kern, kernel, fn, "batch loop", label)
    return fn


def run_python(ctrl_step, kern, p, r, k0, x0, Ts, nsub, sp, ss, noise, every, X, U, UR, M, E,
               Z, record, command):
    """:func:`run` in Python for a Python controller: ``ctrl_step(r, meas)`` returns its
    output, ``command(out, k)`` turns that into u [V] (raising for a malformed one) and
    ``record(j, out)`` stores its internals in row j. Same return value as :func:`run`."""
    x = kern.model.as_state(x0)
    meas = np.empty(N_MEAS)
    ym = 0.5 * p[kern.model.I_stroke] * (1.0 + 1e-9)
    ps = p[kern.model.I_Ps]
    keep_z = Z.shape[0] > 0
    nx = kern.model.NX
    i_y, i_pa, i_pb = kern.model.X_Y, kern.model.X_PA, kern.model.X_PB
    classify, advance = kern.classify, kern.advance
    for i in range(r.shape[0]):
        k = k0 + i
        mode, s, x = classify(x, p)
        measure(sp, ss, x, noise, i, ps, meas)
        out = ctrl_step(float(r[i]), meas.copy())
        uraw = command(out, k)
        u = U_MIN if uraw < U_MIN else (U_MAX if uraw > U_MAX else uraw)
        j = k // every
        if k % every == 0:
            X[j, :nx] = x
            U[j] = u
            UR[j] = uraw
            M[j] = mode
            record(j, out)
            if keep_z:
                Z[j] = meas
        if not math.isfinite(uraw):
            return i, BAD_COMMAND, x
        x, nev = advance(x, u, p, Ts, nsub)
        E[j] += nev
        if not (all(math.isfinite(q) for q in x) and x[i_pa] > 0 and x[i_pb] > 0
                and abs(x[i_y]) <= ym):
            return i + 1, BAD_STATE, x
    return r.shape[0], OK, x
