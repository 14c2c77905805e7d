"""``simulate``: the sampled-data closed loop, with the controller every Ts and a zero-order hold.

At each sample k (t_k = k Ts) the plant state x(t_k) is read and measured through the sensors
(ideal by default), the controller turns r(t_k) and the measurement into u(k), the valve
saturates it to 0-10 V, and the held command drives the plant to t_(k+1) through
:mod:`workbench.model.hybrid` (RK4 with ``nsub`` substeps and located mode switches).

Accuracy: by default the number of RK4 substeps per sample is the fewest whose error estimate
meets a budget of 1e-6 m on the position (``accuracy=``; :mod:`workbench.model.accuracy`
chooses it per rig by step doubling on a full-valve probe): one substep on the nominal rig, whose
40 s pulse run then differs from a run with a 30x finer step by about 1e-8 m; ``nsub=3`` (the
default of earlier versions) gives about 2e-10 m. ``nsub=`` fixes the count instead. Mode
switches (breakaway, re-stick, band edge, end stop) are located inside the step, so the error
falls with the step instead of being set by the switching; a run that creeps in a stick-slip
cycle or flips a grazing switch is sensitive at any step (the accuracy module's notes).

Compiled controllers (:mod:`workbench.controllers.base`) run inside one compiled loop; any
other object with ``step(r, meas) -> u`` runs in a Python loop around the same compiled
integrator (:mod:`workbench.simulate.loop`).

A run that leaves the physical state space (a pressure that is not finite or not positive, a
position outside the stroke, a command that is not finite) stops there with a
:class:`~workbench.SimulationError` naming the time, the state and the likely cause; the
partial run is attached to it.
"""
from __future__ import annotations

import math

import numpy as np

from .._version import __version__
from .._checks import integer, is_number, number, show
from ..controllers.base import (N_MEAS, call_reset, check_compiled, is_compiled,
                                kernel_index_error)
from ..errors import SimulationError
from ..model.plant import X_PA, X_PB, X_Y, Plant
from ..options import ModelOptions
from ..params import ServoParams
from ..reference import as_reference
from .loop import BAD_COMMAND, OK, announce_plant, compiled_loop, run_python
from ..model.accuracy import DEFAULT_ACCURACY, substeps
from .result import SimulationResult
from .sensors import Sensors

__all__ = ["simulate", "prepare", "Job", "MAX_MEMORY", "estimate_memory", "check_after_run",
           "failure_text", "CHUNK"]

#: Default memory budget of a run's arrays [bytes]; ``simulate(max_memory=...)`` changes it.
MAX_MEMORY = 2e9
#: Samples per block of the reference, noise and the loop's calls.
CHUNK = 1 << 16
#: RK4's stability limit on the imaginary axis is |h lambda| < 2.83; above this the step is
#: named as the likely cause of a blow-up.
_RK4_LIMIT = 2.5


def estimate_memory(n_samples: float, record_every: int, nx: int, n_internals: int,
                    measured: bool) -> float:
    """Bytes of a run's arrays: the reference (every sample) and the recorded rows (t, r,
    the state, u, u_raw, mode, events, the internals and, with sensors, the measurement)."""
    rows = math.ceil(n_samples / record_every)
    per_row = 8 * (2 + nx + 2 + 2 + n_internals + (N_MEAS if measured else 0))
    return 8.0 * n_samples + rows * per_row


def _resonance(params: ServoParams, op_pressure: float) -> float:
    """The pneumatic resonance [rad/s] at mid-stroke: sqrt(kappa A^2 P (1/Va + 1/Vb) / m)."""
    half = 0.5 * params.stroke * params.A
    va, vb = params.Va0 + half, params.Vb0 + half
    return math.sqrt(params.kappa * params.A ** 2 * op_pressure * (1 / va + 1 / vb)
                     / params.mass)


def _cause(status, params, Ts, nsub, pressure, controller) -> str:
    if status == BAD_COMMAND:
        return (f"the controller ({type(controller).__name__}) returned a command that is not "
                "finite: its state diverged (for a learning controller, try a smaller "
                "learning rate)")
    w = _resonance(params, pressure)
    h = Ts / nsub
    if h * w > _RK4_LIMIT:
        return (f"the integration step Ts/nsub = {h:.3g} s is too long for this plant: its "
                f"pneumatic resonance near {w:.3g} rad/s (mass {params.mass:g} kg) needs a "
                f"step below {_RK4_LIMIT / w:.2g} s; use a shorter Ts or a larger nsub")
    return ("the state left the physical range (check the parameters: volumes, mass, "
            "friction, and the controller's gains)")


def _state_text(names, x) -> str:
    return ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, x))


def _command(name):
    """The check of a Python controller's output: u [V] as a float, or a TypeError naming
    the controller and what it returned."""
    def command(out, k):
        u = out[0] if isinstance(out, tuple) else out
        if isinstance(out, tuple) and not (len(out) == 2 and isinstance(out[1], dict)):
            raise TypeError(f"{name}.step returned a tuple {show(out)}; expected u [V] or "
                            "(u, {name: value})")
        if not is_number(u):
            hint = ""
            if isinstance(u, np.ndarray) and u.shape == (N_MEAS,):
                hint = (": step(r, meas) receives the measurement vector [y, pa, pb, ps]; "
                        "wrap a position-only controller with wb.position_only(...)")
            elif isinstance(u, np.ndarray) and u.size == 1:
                hint = ": return a number, e.g. float(u)"
            raise TypeError(f"{name}.step must return the valve command u [V] as a real "
                            f"number, got {type(u).__name__} {show(u)} at sample {k}{hint}")
        return float(u)
    return command


def simulate(plant, controller, reference, t_end: float, x0=None, Ts: float = 1e-3,
             nsub: int | None = None, u0: float | None = None, *, sensors=None,
             record_every: int = 1, max_memory: float = MAX_MEMORY, model=None,
             accuracy: float | None = None) -> SimulationResult:
    """Run the sampled closed loop.

    Parameters
    ----------
    plant : Plant or ServoParams
        The plant (a ServoParams is wrapped in a :class:`Plant` of the model `model`).
    controller : compiled controller or object with ``step(r, meas) -> u``
        The controller (:mod:`workbench.controllers.base`): compiled ones (the built-in
        controllers, or a user's following the protocol) run inside the compiled loop. A
        Python controller may return ``(u, {name: value})`` from ``step`` to have internals
        recorded per sample; wrap a position-only one with :func:`~workbench.position_only`.
    reference : Reference, number, callable or (t, r)
        Position reference [m] (see :mod:`workbench.reference`), inside the stroke.
    t_end : float
        Duration [s]; samples at 0, Ts, ..., up to t_end.
    x0 : array_like, optional
        Initial state [y [m], v [m/s], Pa [Pa], Pb [Pa], ...]. Default: the operating point at
        mid-stroke (:func:`operating_point`).
    Ts : float
        Sample time [s]. Default 1e-3.
    nsub : int, optional
        RK4 substeps per sample. Default: the fewest that meet `accuracy`.
    u0 : float, optional
        Command [V] the controller starts from. Default: the operating-point voltage.
    sensors : Sensors, optional
        What the controller measures (:class:`~workbench.Sensors`). Default: ideal sensors.
    record_every : int
        Keep every N-th sample (the first, N-th, 2N-th, ...) of every signal; the loop still
        runs every sample. Default 1. For long runs.
    max_memory : float
        Refuse a run whose arrays would need more than this [bytes]. Default 2e9.
    model : ModelOptions or dict, optional
        The model (:class:`workbench.ModelOptions`) when `plant` is a ServoParams; for a
        Plant, it must be the plant's own model (or None).
    accuracy : float, optional
        A budget on the position error [m] instead of a substep count: nsub is the fewest
        substeps whose error estimate is within it (:mod:`workbench.model.accuracy`).
        Default 1e-6 m (:data:`~workbench.model.accuracy.DEFAULT_ACCURACY`: enough for
        positioning to 0.05 mm; one substep on the nominal rig). Give nsub or accuracy, not
        both.

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationError
        The run left the physical state space (the message names the time, the state and
        the likely cause; ``.result`` holds the run up to there).

    Examples
    --------
    >>> import workbench as wb
    >>> res = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.step(0.01), 0.5)
    >>> res.y.shape, res.mode_name(0)
    ((501,), 'stick')
    >>> round(float(res.u[-1]), 3)   # 5.031 V + 8 V/m x 0.01 m: still stuck after 0.5 s
    5.111
    """
    job = prepare(plant, controller, reference, t_end, x0, Ts, nsub, u0, sensors=sensors,
                  record_every=record_every, max_memory=max_memory, model=model,
                  accuracy=accuracy)
    return job.execute()


class Job:
    """A run checked and packed, ready for the loop (:func:`prepare`); :meth:`execute` runs
    it. The batch path (:mod:`workbench.simulate.batch`) runs many jobs of one controller
    kernel in one compiled call."""

    __slots__ = ("plant", "params", "controller", "compiled", "ref", "t", "r", "n", "every",
                 "Ts", "nsub", "accuracy", "x0", "u0", "sensors", "kernel", "cp", "cs", "names",
                 "t_end")

    def meta(self) -> dict:
        """The settings saved with the result."""
        ctrl = getattr(self.controller, "settings", {"type": type(self.controller).__name__})
        out = dict(version=__version__, params=self.params.as_dict(), controller=ctrl,
                   reference=dict(name=self.ref.name, **self.ref.settings), Ts=self.Ts,
                   nsub=int(self.nsub), t_end=self.t_end,
                   x0=[float(v) for v in self.x0], u0=self.u0, record_every=self.every,
                   sensors=self.sensors.settings, model=self.plant.options.as_dict())
        if self.accuracy is not None:
            out["accuracy"] = self.accuracy
        return out

    def noise_blocks(self):
        """The sensor noise of the run, block by block as the loop draws it (None: ideal)."""
        if self.sensors.ideal:
            return None
        src = self.sensors.noise_source()
        return [src.block(min(self.n, k0 + CHUNK) - k0) for k0 in range(0, self.n, CHUNK)]

    def execute(self) -> SimulationResult:
        """Run the loop; the result, or the SimulationError of a run that left the physical
        range."""
        model, every, n = self.plant.model, self.every, self.n
        rows = -(-n // every)
        X = np.zeros((rows, model.NX))
        U = np.zeros(rows)
        UR = np.zeros(rows)
        M = np.zeros(rows, dtype=np.int64)
        E = np.zeros(rows, dtype=np.int64)
        Z = np.zeros((rows if not self.sensors.ideal else 0, N_MEAS))
        p, kern, Ts, nsub = self.plant.p, self.plant.kernels, self.Ts, self.nsub
        sp, ss = self.sensors.pack(Ts, self.x0[X_PA], self.x0[X_PB], self.params.Ps)
        blocks = self.noise_blocks()
        no_noise = np.zeros((0, N_MEAS))
        controller, r = self.controller, self.r
        if self.compiled:
            cp, cs = self.cp, self.cs.copy()
            loop = compiled_loop(kern, self.kernel, type(controller).__name__)
            rec = np.zeros(len(self.names))
            REC = np.zeros((rows, len(self.names)))
        else:
            call_reset(controller, self.u0, Ts)
            recorded = {}
            command = _command(type(controller).__name__)

            def record(j, o):
                if isinstance(o, tuple):
                    for nm, val in o[1].items():
                        recorded.setdefault(nm, np.full(rows, np.nan))[j] = val
        x = self.x0
        status, k_stop = OK, n
        for b, k0 in enumerate(range(0, n, CHUNK)):
            k1 = min(n, k0 + CHUNK)
            noise = no_noise if blocks is None else blocks[b]
            if self.compiled:
                try:
                    done, status, xs = loop(cp, cs, rec, x, p, r[k0:k1], k0, Ts, nsub, sp, ss,
                                            noise, every, X, U, UR, M, E, REC, Z)
                except IndexError as exc:       # only a user's kernel is bounds-checked
                    raise kernel_index_error(type(controller).__name__, exc, cp, cs, rec) \
                        from None
            else:
                done, status, xs = run_python(controller.step, kern, p, r[k0:k1], k0, x, Ts,
                                              nsub, sp, ss, noise, every, X, U, UR, M, E, Z,
                                              record, command)
            x = np.array(xs)
            if status != OK:
                k_stop = k0 + done
                break
        if self.compiled:
            internals = {nm: REC[:, i] for i, nm in enumerate(self.names)}
        else:
            internals = recorded
        internals["u_raw"] = UR
        res = SimulationResult(self.t[::every], r[::every], X, U, M, E, internals, self.meta(),
                               state_names=model.STATE_NAMES, state_units=model.STATE_UNITS,
                               meas=None if self.sensors.ideal else Z,
                               internal_units=getattr(controller, "internals_units", None))
        if status != OK:
            raise _failure(res, status, k_stop, every, x, self.params, Ts, nsub, controller,
                           self.plant)
        check_after_run(self.plant, float(np.max(np.abs(res.v))) if res.t.size else 0.0, Ts,
                        nsub)
        return res


def check_after_run(plant, v_peak: float, Ts: float, nsub: int) -> None:
    """What the model's friction law checks of a finished run, from its peak speed `v_peak`
    [m/s] (:meth:`FrictionLaw.after_run <workbench.model.friction.FrictionLaw.after_run>`;
    LuGre: the bristles' substep, a warning: the run is no error)."""
    plant.law.after_run(plant.params, v_peak, Ts, nsub)


def prepare(plant, controller, reference, t_end: float, x0=None, Ts: float = 1e-3,
            nsub: int | None = None, u0: float | None = None, *, sensors=None,
            record_every: int = 1, max_memory: float = MAX_MEMORY, model=None,
            accuracy: float | None = None, op=None, r=None) -> Job:
    """Check and pack a run of :func:`simulate` (same arguments) into a :class:`Job`, without
    running it. `op` (the plant's rest state at mid-stroke) and `r` (the reference at the
    samples) may be given when they are known already (the ensembles compute them once per
    rig and per reference)."""
    if isinstance(plant, ServoParams):
        plant = Plant(plant, model)
    elif not isinstance(plant, Plant):
        raise TypeError(f"plant must be a Plant or ServoParams, got {type(plant).__name__}")
    elif model is not None and ModelOptions.coerce(model) != plant.options:
        raise ValueError(f"model {ModelOptions.coerce(model).tag!r} differs from the plant's "
                         f"own model {plant.options.tag!r}: give the model to the Plant, or "
                         "pass ServoParams with model=")
    ref = as_reference(reference)
    t_end = number("t_end", t_end, "s", positive=True)
    Ts = number("Ts", Ts, "s", positive=True)
    if accuracy is not None and nsub is not None:
        raise ValueError(f"give nsub or accuracy, not both (got nsub = {show(nsub)} and "
                         f"accuracy = {show(accuracy)})")
    if nsub is None:
        accuracy = number("accuracy", DEFAULT_ACCURACY if accuracy is None else accuracy, "m",
                          positive=True)
    else:
        nsub = integer("nsub", nsub, minimum=1)
    every = integer("record_every", record_every, minimum=1)
    max_memory = number("max_memory", max_memory, "bytes", positive=True)
    if sensors is None:
        sensors = Sensors()
    elif not isinstance(sensors, Sensors):
        raise TypeError(f"sensors must be a Sensors, got {type(sensors).__name__}")
    compiled = is_compiled(controller)
    if not compiled and not callable(getattr(controller, "step", None)):
        raise TypeError(f"controller must follow the compiled protocol (a kernel) or have "
                        f"step(r, meas) -> u, got {type(controller).__name__}")
    params, mdl = plant.params, plant.model
    n_float = math.floor(t_end / Ts + 1e-9) + 1.0
    n_int_guess = len(getattr(controller, "internals", ())) + 1
    need = estimate_memory(n_float, every, mdl.NX, n_int_guess, not sensors.ideal)
    if need > max_memory:
        raise ValueError(f"the run would need about {need / 1e9:.3g} GB for "
                         f"{n_float:.4g} samples (t_end / Ts = {t_end:g} s / {Ts:g} s), more "
                         f"than max_memory = {max_memory / 1e9:.3g} GB: shorten t_end, "
                         f"record every N-th sample (record_every), or raise max_memory")
    n = int(n_float)
    announce_plant(plant.kernels, probe=accuracy is not None)
    if (x0 is None or u0 is None or accuracy is not None) and op is None:
        op = plant.operating_point(0.0)
    x0 = op.x.copy() if x0 is None else plant.check_state(x0).copy()
    if x0.shape != (mdl.NX,):
        x0 = plant.check_state(x0)
    if abs(x0[X_Y]) > params.y_max:
        raise ValueError(f"x0 position must be within +/-{params.y_max:g} m, got {x0[X_Y]}")
    u0 = op.u if u0 is None else number("u0", u0, "V")
    t = np.arange(n) * Ts
    if r is None or r.shape != t.shape:
        r = ref(t)
    out = np.flatnonzero(np.abs(r) > params.y_max)
    if out.size:
        k = int(out[0])
        raise ValueError(f"reference {ref.name!r} must stay inside the stroke "
                         f"[-{params.y_max:g}, {params.y_max:g}] m, got {r[k]:g} m at "
                         f"t = {t[k]:g} s")
    if accuracy is not None:
        nsub = substeps(plant, Ts, accuracy, op.x)
    job = Job()
    job.plant, job.params, job.controller, job.compiled = plant, params, controller, compiled
    job.ref, job.t, job.r, job.n, job.every, job.t_end = ref, t, r, n, every, t_end
    job.Ts, job.nsub, job.accuracy, job.x0, job.u0, job.sensors = Ts, nsub, accuracy, x0, u0, \
        sensors
    job.kernel = job.cp = job.cs = None
    job.names = ()
    if compiled:
        job.kernel, job.cp, job.cs, job.names = check_compiled(controller, u0, Ts)
    return job


def failure_text(status, k_stop, x, params, Ts, nsub, controller, plant, pressure):
    """(message, cause, t [s]) of a run stopped at sample k_stop in the state x; `pressure`
    [Pa] is the chamber pressure the resonance is taken at (the start's)."""
    t_bad = k_stop * Ts
    cause = _cause(status, params, Ts, nsub, pressure, controller)
    what = ("the controller's command is not finite" if status == BAD_COMMAND
            else "the state left the physical range")
    return (f"simulation stopped at t = {t_bad:.6g} s: {what} "
            f"({_state_text(plant.state_names, x)}); likely cause: {cause}", cause, t_bad)


def _failure(res, status, k_stop, every, x, params, Ts, nsub, controller, plant):
    """The SimulationError of a run stopped at sample k_stop (the partial run attached)."""
    good = min(res.t.size, (k_stop - 1) // every + 1 if status != BAD_COMMAND
               else k_stop // every + (1 if k_stop % every else 0))
    partial = SimulationResult(res.t[:good], res.r[:good], res.x[:good], res.u[:good],
                               res.mode[:good], res.events[:good],
                               {k: v[:good] for k, v in res.internals.items()}, res.meta,
                               state_names=res.state_names, state_units=res.state_units,
                               meas=None if res.meas is None else res.meas[:good],
                               internal_units=res.internal_units)
    pressure = float(res.x[0, X_PA]) if res.t.size else params.Ps
    text, cause, t_bad = failure_text(status, k_stop, x, params, Ts, nsub, controller, plant,
                                      pressure)
    state = dict(zip(plant.state_names, (float(v) for v in x)))
    return SimulationError(text, t=t_bad, state=state, cause=cause, result=partial)
