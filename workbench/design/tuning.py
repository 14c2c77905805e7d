"""Tuning on the nonlinear model: differential evolution over a controller's parameters.

:func:`tune` searches a box of parameter vectors x with ``scipy.optimize.differential_evolution``.
Each candidate is turned into a controller by ``factory(x, params)`` and scored by simulating it
(:func:`workbench.simulate`, compiled loop) on every parameter preset asked for. The default
objective (:func:`pulse_objective`) is the pulse's IAE [m s] with penalties::

    J = IAE + w_overshoot sum_edges max(0, overshoot - 1 mm) + w_endstop t_endstop
          + w_fine sum_edges max(0, max|e| from edge + 1 s - fine_band)

(w_overshoot = 100 s, w_endstop = 1 m, w_fine = 0 by default; the last term asks for the fine
positioning). **Margin constraint**: where the controller has a linear part
(:mod:`workbench.design.loop`), a candidate whose frozen-gain margins miss GM >= 6 dB or
PM >= 45 deg (or whose linear loop is unstable) at the rest points y0 = -90, 0, +90 mm is not
simulated; it costs ``10 + violation`` (worse than any simulated candidate).

Evaluation is pluggable: differential evolution runs vectorised (``updating="deferred"``), so
each generation is one batch; the constraint is checked here, and the candidates that pass are
simulated on ``engine``:

* the ensemble engines (:mod:`workbench.ensemble.engines`): ``"local"`` (the default: threads
  calling the compiled loop, which releases the GIL), ``"serial"``, ``"threads"``,
  ``"processes"``, ``"dask"`` (a new ``LocalCluster``, or the scheduler at ``scheduler=``), a
  ``concurrent.futures.Executor`` or a ``dask.distributed.Client`` (used as they are, not shut
  down). One engine is held open for the whole search
  (:class:`~workbench.ensemble.engines.Batches`): each generation's candidates go to it in
  chunks, the cost (:class:`Cost`: factory, presets, cases) is sent to the workers once.
  Process and Dask engines need the cost picklable: with cloudpickle (``workbench[cluster]``)
  lambdas work, else module-level functions;
* or a callable ``engine(cost, X) -> costs`` given the batch X (one row per candidate), e.g.
  :func:`serial`. It must return one cost per candidate, in order (anything else is a
  TypeError or ValueError naming the engine and the counts).

**Failures**: a candidate whose run leaves the physical state space, or whose cost (from the
objective or the engine) is not finite, costs :data:`FAILED`, the same marker either way. If no
candidate is admissible, the result would be meaningless: when the best cost is the failure
marker (every simulated candidate failed), :func:`tune` raises a ValueError saying so; when
every candidate missed the margins, it returns the one that misses them least and its
``message`` says that no candidate met them.

**Robust tuning** (``over=``, :mod:`workbench.design.robust`): with a specification of rigs (a
:class:`~workbench.MonteCarlo` or :class:`~workbench.Cases`: the rigs, reference, run length,
sensors and outputs) each candidate is scored by an ensemble objective of the frame of its runs
(``objective(frame) -> float``: a quantile, the worst case, the share missing the targets;
default :func:`~workbench.design.robust.default_objective`), and each generation is one
ensemble of candidates x rigs on ``engine`` (:func:`workbench.run_ensemble`). The controller is
``factory(x, presets[0])``, designed on the nominal model for every rig.

The result is the same, bit for bit, for a seed whatever the engine (each candidate's cost is a
deterministic function of its parameters; the order is restored). It says what the search
cost: ``evaluations`` (candidates scored), ``simulations`` (candidates simulated),
``rejected`` (by the margins, not simulated), ``runs`` (calls of :func:`workbench.simulate`:
every simulated candidate runs every case on every preset), ``wall_s`` and ``engine``;
:meth:`TuneResult.summary` puts it in a sentence.

Examples
--------
A small, fast run (3 gains of the positional PID, 12 s of the pulse):

>>> import numpy as np, workbench as wb
>>> def factory(x, params):
...     return wb.PositionalPID(10 ** x[0], 10 ** x[1], 10 ** x[2], 0.02)
>>> res = tune(factory, [(2.5, 3.3), (0.0, 2.0), (-1.0, 0.5)], seed=3, maxiter=2, popsize=3,
...            t_end=12.0)
>>> res.evaluations, res.simulations + res.rejected == res.evaluations
(27, True)
>>> res.runs == res.simulations, res.engine["engine"]        # one case, one preset; threads
(True, 'threads')
>>> bool(res.cost < 0.08)               # [m s]: the IAE of 12 s, the start and one edge
True
>>> res.summary()                        # doctest: +ELLIPSIS
'tune: 27 candidates in 2 generations, ... rejected by the margins; ... simulations of 12 s ...'
"""
from __future__ import annotations

import concurrent.futures as cf
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from .._checks import integer, number
from ..ensemble.engines import ENGINES, Batches, _is_dask_client, check_engine
from ..errors import SimulationError
from ..params import ServoParams
from .loop import GM_MIN_DB, PM_MIN_DEG, Y0_DEFAULT, MarginCheck

__all__ = ["tune", "TuneResult", "pulse_objective", "sine_objective", "serial", "Cost",
           "REJECTED", "FAILED"]

#: Cost of a candidate that misses the margin constraint (plus its violation).
REJECTED = 10.0
#: Cost of a candidate whose simulation leaves the physical state space.
FAILED = 100.0


def pulse_objective(res, *, w_overshoot: float = 100.0, w_endstop: float = 1.0,
                    w_fine: float = 0.0, overshoot_limit: float = 1e-3,
                    fine_band: float = 5e-5, within: float = 1.0) -> float:
    """The default objective [m s] of a pulse run (module formula).

    Parameters
    ----------
    res : SimulationResult
        A run with a piecewise-constant reference.
    w_overshoot : float
        Weight of the overshoot beyond `overshoot_limit` [s]. Default 100.
    w_endstop : float
        Weight of the end-stop contact time [m]. Default 1.
    w_fine : float
        Weight of the error left after `within` beyond `fine_band` [s]. Default 0 (off).
    overshoot_limit, fine_band : float
        [m]. Defaults 1 mm and 0.05 mm.
    within : float
        [s]. Default 1.
    """
    from .. import metrics

    rows = metrics.edge_metrics(res, within=within)
    J = metrics.iae(res.t, res.e) + w_endstop * metrics.endstop_time(res)
    for row in rows:
        J += w_overshoot * max(0.0, row["overshoot"] - overshoot_limit)
        if w_fine:
            J += w_fine * max(0.0, row["max_abs_error_after"] - fine_band)
    return float(J)


def serial(cost, X) -> list:
    """A callable engine: ``[cost(x) for x in X]`` (the same as ``engine="serial"``)."""
    return [cost(x) for x in X]


def _cost_chunk(cost, X, stop=None) -> list:
    """The ensemble engines' task: the costs of the rows of X, in order (stopping between
    candidates once `stop` is set)."""
    out = []
    for x in X:
        if stop is not None and stop.is_set():
            break
        out.append(float(cost(x)))
    return out


class _EngineFault(Exception):
    """Carries an engine's wrong answer out of differential_evolution (which turns a
    ValueError or TypeError raised inside into its own RuntimeError)."""

    def __init__(self, error):
        super().__init__(str(error))
        self.error = error


def _engine_costs(costs, n: int, engine) -> np.ndarray:
    """An engine's answer for n candidates as n floats, a non-finite cost taken as
    :data:`FAILED`; a wrong answer is a TypeError or ValueError naming the engine."""
    name = engine if isinstance(engine, str) else getattr(engine, "__name__",
                                                          type(engine).__name__)
    try:
        if isinstance(costs, (str, bytes)):
            raise TypeError
        if not isinstance(costs, np.ndarray) and hasattr(costs, "__iter__"):
            costs = list(costs)               # a generator, a map
        arr = np.asarray(costs, dtype=float)
    except (TypeError, ValueError):
        raise _EngineFault(TypeError(f"engine {name!r} must return a sequence of {n} costs "
                                     f"(numbers), got {type(costs).__name__}")) from None
    if arr.ndim != 1:
        shape = "" if arr.ndim == 0 else f" of shape {arr.shape}"
        raise _EngineFault(TypeError(f"engine {name!r} must return a sequence of {n} costs, "
                                     f"got {type(costs).__name__}{shape}"))
    if arr.size != n:
        raise _EngineFault(ValueError(f"engine {name!r} returned {arr.size} costs for {n} "
                                      f"candidates (one cost per candidate, in order)"))
    return np.where(np.isfinite(arr), arr, FAILED)


def sine_objective(res, *, window=(4 * math.pi, 8 * math.pi), limit: float = 1e-3,
                   weight: float = 100.0) -> float:
    """``weight max(0, max|e| over the window - limit)`` [m s]: a penalty on a sine run's
    tracking error beyond `limit` [m] over the window [s] (default the second period of
    the Table 6 sine, omega = 0.5 rad/s); `weight` [s]."""
    sel = (res.t >= window[0]) & (res.t <= window[1])
    if not np.any(sel):
        raise ValueError(f"the run ends at {res.t[-1]:g} s, before the window {window} s")
    return float(weight * max(0.0, float(np.max(np.abs(res.e[sel]))) - limit))


class Cost:
    """The simulated cost of one parameter vector: the sum of the objectives of the cases over
    the presets (picklable when the factory and the objectives are, for process engines).
    Every case runs on every preset (:attr:`runs` simulations), also after one failed: a run
    that leaves the physical state space makes the cost :data:`FAILED`.

    Parameters
    ----------
    factory : callable
        ``factory(x, params) -> controller``.
    presets : sequence of ServoParams
        Plants to simulate (the controller is made for each).
    cases : sequence of (Reference, float, callable)
        (reference, run length t_end [s], ``objective(res) -> float``) per run.
    Ts : float
        Sample time [s].
    sensors : Sensors, optional
        Default: ideal.
    """

    def __init__(self, factory, presets, cases, Ts=1e-3, sensors=None):
        self.factory, self.presets, self.cases = factory, tuple(presets), tuple(cases)
        self.Ts, self.sensors = Ts, sensors

    def __call__(self, x) -> float:
        from ..model.plant import Plant
        from ..simulate import simulate

        J, failed = 0.0, False
        for p in self.presets:
            for ref, t_end, objective in self.cases:
                try:
                    res = simulate(Plant(p), self.factory(np.asarray(x, dtype=float), p), ref,
                                   t_end, Ts=self.Ts, sensors=self.sensors)
                except SimulationError:
                    failed = True
                    continue
                J += float(objective(res))
        return J if math.isfinite(J) and not failed else FAILED

    @property
    def runs(self) -> int:
        """Simulations per parameter vector: cases x presets."""
        return len(self.presets) * len(self.cases)

    def seconds(self) -> float:
        """The expected wall time of one parameter vector [s] (for chunk sizes)."""
        from ..ensemble.engines import run_seconds
        return len(self.presets) * sum(run_seconds(t_end, self.Ts) for _, t_end, _ in self.cases)


@dataclass
class TuneResult:
    """What :func:`tune` found, and what it cost.

    Attributes
    ----------
    x : ndarray
        The best parameter vector.
    cost : float
        Its objective (summed over the presets) [the objective's unit, m s by default].
    controller : object
        ``factory(x, presets[0])``.
    evaluations : int
        Candidates scored.
    simulations : int
        Candidates simulated (each case on every preset), the rest rejected by the margins.
    rejected : int
        Candidates rejected by the margin constraint without a simulation.
    wall_s : float
        Wall time of the search [s] (engine start included).
    nit : int
        Generations.
    seed : int
        The seed.
    message : str
        differential_evolution's message.
    margins : LoopAnalysis or None
        The best controller's margins on the first preset (None without a linear part).
    settings : dict
        The settings of the run (bounds, maxiter, popsize, t_end, presets, ...).
    runs : int
        Calls of :func:`workbench.simulate`: ``simulations`` x cases x presets.
    engine : dict
        Where the candidates ran: ``engine`` (kind: serial, threads, processes, executor, dask,
        or callable), ``workers``, ``chunk_sizes`` (per generation; None for a callable).
    """

    x: np.ndarray
    cost: float
    controller: object
    evaluations: int
    simulations: int
    rejected: int
    wall_s: float
    nit: int
    seed: int
    message: str
    margins: object = None
    settings: dict = field(default_factory=dict)
    runs: int = 0
    engine: dict = field(default_factory=dict)

    def summary(self) -> str:
        """What the search did and cost, in one sentence."""
        case_s = sorted({c["t_end"] for c in self.settings.get("cases", [])})
        over = self.settings.get("over")
        if over is not None:
            case_s = [over["t_end"]]
        length = "/".join(f"{t:.3g}" for t in case_s) or "?"
        eng = self.engine.get("engine", "?")
        workers = self.engine.get("workers")
        on = f"{eng}" + (f", {workers} worker{'s' if workers != 1 else ''}" if workers else "")
        return (f"tune: {self.evaluations} candidates in {self.nit} generations, "
                f"{self.simulations} simulated and {self.rejected} rejected by the margins; "
                f"{self.runs} simulations of {length} s"
                + (f" ({over['n_runs']} rigs each)" if over is not None else "")
                + f" in {self.wall_s:.1f} s ({on}); best cost {self.cost:.6g}")

    def report(self) -> dict:
        """A JSON-able summary (numbers and settings, no objects; an infinite margin as
        None)."""
        out = dict(x=[float(v) for v in self.x], cost=self.cost, evaluations=self.evaluations,
                   simulations=self.simulations, rejected=self.rejected, wall_s=self.wall_s,
                   nit=self.nit, seed=self.seed, message=self.message, settings=self.settings,
                   runs=self.runs, engine=self.engine)
        if self.margins is not None:
            out["margins"] = dict(gm_db=_finite_or_none(self.margins.gm_db),
                                  pm_deg=_finite_or_none(self.margins.pm),
                                  y0=list(self.margins.y0))
        return out


def _callback(count: dict, progress):
    """differential_evolution's callback: counts the generations, reports the best cost."""
    def callback(intermediate_result):
        count["nit"] += 1
        if progress is not None:
            progress(count["nit"], float(intermediate_result.fun))
    return callback


def _counted(count: dict, n: int, simulated: int) -> None:
    """Add a batch of `n` candidates, `simulated` of them simulated, to the search's count."""
    count["evaluations"] += n
    count["simulations"] += simulated
    count["rejected"] += n - simulated


def _describe(fn) -> str:
    """A name for an objective: the function's, with the keywords of a functools.partial."""
    kw = getattr(fn, "keywords", None)
    name = getattr(getattr(fn, "func", fn), "__name__", type(fn).__name__)
    return name if not kw else f"{name}({', '.join(f'{k}={v!r}' for k, v in kw.items())})"


def _finite_or_none(values):
    return [float(v) if math.isfinite(v) else None for v in values]


def _presets(presets):
    if isinstance(presets, (str, ServoParams)):
        presets = (presets,)
    names, out = [], []
    for p in presets:
        names.append(p if isinstance(p, str) else "custom")
        out.append(ServoParams.preset(p) if isinstance(p, str) else ServoParams.coerce(p))
    if not out:
        raise ValueError("presets must name at least one parameter set, got none")
    return names, out


def _bounds(bounds):
    try:
        b = np.asarray(bounds, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"bounds must be a sequence of (low, high) pairs, got {bounds!r}") \
            from None
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 1:
        raise ValueError(f"bounds must be a sequence of (low, high) pairs, got shape {b.shape}")
    if not np.all(np.isfinite(b)) or np.any(b[:, 0] >= b[:, 1]):
        raise ValueError(f"bounds must be finite with low < high, got {b.tolist()}")
    return [tuple(r) for r in b]


def _engine(engine, workers, scheduler):
    """The checked engine of :func:`tune` without `over`, and whether it is a named one
    (a name, an Executor or a Dask client) rather than a callable ``engine(cost, X)``."""
    engine = "local" if engine is None else engine
    named = isinstance(engine, (str, cf.Executor)) or _is_dask_client(engine)
    if named:
        engine = check_engine(engine, scheduler)
    elif not callable(engine):
        raise TypeError(f"engine must be an engine name ({', '.join(ENGINES)}), a "
                        f"concurrent.futures.Executor, a dask.distributed.Client or a callable "
                        f"engine(cost, X), got {type(engine).__name__}")
    elif scheduler is not None or workers is not None:
        raise ValueError(f"workers and scheduler are for the named engines, got a callable "
                         f"engine with workers={workers!r}, scheduler={scheduler!r}")
    return engine, named


def _cases(cases, reference, t_end, objective):
    """The checked (reference, t_end, objective) triples every candidate runs."""
    from .. import reference as refs
    ref = refs.pulse() if reference is None else refs.as_reference(reference)
    if cases is None:
        cases = [(ref, t_end, objective)]
    else:
        cases = [(refs.as_reference(c[0]), number("t_end", c[1], "s", positive=True), c[2])
                 for c in cases]
        if not cases or not all(callable(c[2]) for c in cases):
            raise TypeError("cases must be (reference, t_end, objective) triples with a "
                            "callable objective")
    return cases


def _settings(bnds, maxiter, popsize, pnames, cases, linear, gm_min_db, pm_min, y0, Ts,
              tol) -> dict:
    """What :attr:`TuneResult.settings` records of a search."""
    settings = dict(bounds=[[float(lo), float(hi)] for lo, hi in bnds], maxiter=maxiter,
                    popsize=popsize, presets=pnames,
                    cases=[dict(reference=dict(name=c[0].name, **c[0].settings), t_end=c[1],
                                objective=_describe(c[2]))
                           for c in cases],
                    margins=bool(linear), gm_min_db=gm_min_db, pm_min=pm_min,
                    y0=[float(v) for v in np.atleast_1d(y0)], Ts=Ts, tol=tol)
    return settings


def tune(factory, bounds, objective=None, *, presets=("consistent",), seed: int = 0,
         maxiter: int = 25, popsize: int = 10, t_end: float = 22.0, reference=None,
         margins: bool = True, gm_min_db: float = GM_MIN_DB, pm_min: float = PM_MIN_DEG,
         y0=Y0_DEFAULT, Ts: float = 1e-3, sensors=None, engine="local", workers=None,
         scheduler=None, tol: float = 1e-4, cases=None, over=None,
         progress=None) -> TuneResult:
    """Tune a controller's parameters on the nonlinear model (module notes).

    Parameters
    ----------
    factory : callable
        ``factory(x, params) -> controller``: the controller for the parameter vector x
        (shape (n,)) designed on the parameter set ``params``.
    bounds : sequence of (float, float)
        The search box of x (one pair per entry).
    objective : callable, optional
        ``objective(res) -> float`` of one run. Default :func:`pulse_objective`. With
        `over`: ``objective(frame) -> float`` of a candidate's ensemble frame
        (:mod:`workbench.design.robust`), default its ``default_objective()``.
    presets : str, ServoParams or sequence of them
        Plants the candidates are simulated on (costs add up). Default the consistent preset.
        With `over`, the first is the design model of every candidate.
    seed : int
        Seed of the search (same seed, same result).
    maxiter : int
        Generations (differential_evolution's maxiter). Default 25.
    popsize : int
        Population size per parameter (differential_evolution's popsize). Default 10.
    t_end : float
        Simulated time per run [s]. Default 22 (the pulse's start and one up and one down edge).
    reference : Reference, optional
        Default ``wb.reference.pulse()``.
    margins : bool
        Apply the margin constraint where the controller has a linear part. Default True.
    gm_min_db, pm_min : float
        The constraint [dB], [deg]. Defaults 6 and 45.
    y0 : sequence of float
        Rest positions of the margin check [m]. Default -0.09, 0, +0.09.
    Ts : float
        Sample time [s].
    sensors : Sensors, optional
        Sensors of the runs. Default ideal.
    engine : str, concurrent.futures.Executor, dask.distributed.Client or callable
        Where the candidates are simulated (module notes): ``"local"`` (default), ``"serial"``,
        ``"threads"``, ``"processes"``, ``"dask"``, an Executor, a Dask client, or
        ``engine(cost, X) -> costs`` for a batch X of shape (m, n). The result does not depend
        on it.
    workers : int, optional
        Threads or processes of a named engine (default: the cores this process may use; for
        ``"dask"`` without a scheduler, the LocalCluster's worker processes).
    scheduler : str, optional
        Address of a Dask scheduler (``engine="dask"`` only).
    tol : float
        differential_evolution's relative convergence tolerance.
    cases : sequence of (reference, t_end, objective), optional
        Several runs per candidate and preset, their costs added (e.g. the pulse and a sine
        with :func:`sine_objective`); replaces `objective`, `reference` and `t_end`.
    over : MonteCarlo, Cases or Grid, or a sequence of them, optional
        Robust tuning (module notes): the rigs every candidate runs on; replaces `cases`,
        `reference`, `t_end` and `sensors` (the specification's own are used). Several
        specifications (e.g. the pulse's rigs and the sine's) take one objective each
        (`objective` a sequence of the same length) and their costs add up. Needs a named
        engine.
    progress : callable, optional
        Called as ``progress(generation, best_cost)`` after each generation.

    Returns
    -------
    TuneResult
        With what the search cost (``evaluations``, ``simulations``, ``runs``, ``wall_s``,
        ``engine``; :meth:`TuneResult.summary`).

    Raises
    ------
    ValueError
        No admissible candidate: every simulated candidate failed (module notes); or an engine
        returned the wrong number of costs.
    TypeError
        An engine returned something other than a sequence of numbers.
    """
    from scipy.optimize import differential_evolution

    from ..controllers.base import is_compiled

    if not callable(factory):
        raise TypeError(f"factory must be callable factory(x, params), got "
                        f"{type(factory).__name__}")
    bnds = _bounds(bounds)
    pnames, plist = _presets(presets)
    seed = integer("seed", seed, minimum=0)
    maxiter = integer("maxiter", maxiter, minimum=1)
    popsize = integer("popsize", popsize, minimum=1)
    t_end = number("t_end", t_end, "s", positive=True)
    Ts = number("Ts", Ts, "s", positive=True)
    if over is not None:
        return _tune_over(factory, bnds, objective, over, plist, pnames, seed, maxiter,
                          popsize, margins, gm_min_db, pm_min, y0, Ts, engine, workers,
                          scheduler, tol, cases, progress)
    objective = pulse_objective if objective is None else objective
    if not callable(objective):
        raise TypeError(f"objective must be callable objective(res), got "
                        f"{type(objective).__name__}")
    engine, named = _engine(engine, workers, scheduler)
    cases = _cases(cases, reference, t_end, objective)
    cost = Cost(factory, plist, cases, Ts, sensors)
    probe = factory(np.array([0.5 * (lo + hi) for lo, hi in bnds]), plist[0])
    if not (is_compiled(probe) or callable(getattr(probe, "step", None))):
        raise TypeError(f"factory must return a controller, got {type(probe).__name__}")
    linear = margins and callable(getattr(probe, "linear_part", None))
    checks = [MarginCheck(p, y0, Ts) for p in plist] if linear else []
    count = dict(evaluations=0, simulations=0, rejected=0, nit=0, admissible=0)

    def batch(X):                       # X: (n, S) from differential_evolution
        X = np.atleast_2d(X.T)
        out = np.empty(X.shape[0])
        todo = []
        for i, x in enumerate(X):
            viol = 0.0
            for chk in checks:
                la = chk(factory(x, chk.params).linear_part(Ts))
                viol += la.violation(gm_min_db, pm_min)
            if viol > 0.0:
                out[i] = REJECTED + viol
            else:
                todo.append(i)
        if todo:
            costs = _engine_costs(run_batch(X[todo]), len(todo), engine)
            out[todo] = costs
            count["admissible"] += int(np.sum(costs != FAILED))
        _counted(count, X.shape[0], len(todo))
        return out

    callback = _callback(count, progress)
    t0 = time.perf_counter()
    if named:
        pool = Batches(_cost_chunk, cost, engine, workers, scheduler,
                       item_seconds=cost.seconds(),
                       what="the cost (the factory, objectives and presets)")
        run_batch = pool.map
    else:
        pool = None

        def run_batch(X):
            return engine(cost, X)
    try:
        r = differential_evolution(batch, bnds, maxiter=maxiter, popsize=popsize, rng=seed,
                                   polish=False, tol=tol, updating="deferred", vectorized=True,
                                   callback=callback)
    except BaseException as exc:
        if pool is not None:
            pool.__exit__(*sys.exc_info())        # cancels what is in flight, stops the engine
        if isinstance(exc, _EngineFault):         # scipy would hide it behind its own message
            raise exc.error from None
        raise
    if pool is not None:
        pool.close()
        info = dict(pool.info, chunk_sizes=list(pool.chunks))
    else:
        info = dict(engine="callable", workers=None, chunk_sizes=None)
    wall = time.perf_counter() - t0
    message = str(r.message)
    if count["admissible"] == 0:
        if float(r.fun) >= FAILED:
            raise ValueError(
                f"tune found no admissible candidate: all {count['simulations']} simulated "
                f"candidates failed (a run left the physical state space, or the objective or "
                f"the engine gave a cost that is not finite) and {count['rejected']} missed "
                f"the margins; check the factory, the objective and the bounds")
        message = (f"no candidate met the margin constraint (GM >= {gm_min_db:g} dB, PM >= "
                   f"{pm_min:g} deg): x is the one that misses it least; {message}")
    best = factory(np.asarray(r.x), plist[0])
    la = checks[0].check(best) if checks else None
    settings = _settings(bnds, maxiter, popsize, pnames, cases, linear, gm_min_db, pm_min, y0, Ts,
                         tol)
    return TuneResult(x=np.asarray(r.x, dtype=float), cost=float(r.fun), controller=best,
                      evaluations=count["evaluations"], simulations=count["simulations"],
                      rejected=count["rejected"], wall_s=wall, nit=int(r.nit), seed=seed,
                      message=message, margins=la, settings=settings,
                      runs=count["simulations"] * cost.runs, engine=info)


def _tune_over(factory, bnds, objective, over, plist, pnames, seed, maxiter, popsize, margins,
               gm_min_db, pm_min, y0, Ts, engine, workers, scheduler, tol, cases, progress):
    """:func:`tune` with ``over=``: each generation one ensemble of candidates x rigs."""
    from scipy.optimize import differential_evolution

    from ..controllers.base import is_compiled
    from ..ensemble.spec import Specification
    from . import robust

    overs = [over] if isinstance(over, Specification) else list(over) \
        if isinstance(over, (list, tuple)) else [over]
    for o in overs:
        if not isinstance(o, Specification):
            raise TypeError(f"over must be a MonteCarlo, Cases or Grid specification (or a "
                            f"sequence of them), got {type(o).__name__}")
    if cases is not None:
        raise ValueError("give cases or over, not both (over's runs replace the cases)")
    if objective is None:
        objectives = [robust.default_objective()] * len(overs)
    elif isinstance(objective, (list, tuple)):
        objectives = list(objective)
    else:
        objectives = [objective]
    if len(objectives) != len(overs):
        raise ValueError(f"objective must be one per specification of over: {len(overs)}, "
                         f"got {len(objectives)}")
    for obj in objectives:
        if not callable(obj):
            raise TypeError(f"objective must be callable objective(frame), got "
                            f"{type(obj).__name__}")
    engine = "local" if engine is None else engine
    if not (isinstance(engine, (str, cf.Executor)) or _is_dask_client(engine)):
        raise TypeError(f"engine must be an engine name ({', '.join(ENGINES)}), a "
                        f"concurrent.futures.Executor or a dask.distributed.Client with over=, "
                        f"got {type(engine).__name__}")
    engine = check_engine(engine, scheduler)
    design = plist[0]
    probe = factory(np.array([0.5 * (lo + hi) for lo, hi in bnds]), design)
    if not (is_compiled(probe) or callable(getattr(probe, "step", None))):
        raise TypeError(f"factory must return a controller, got {type(probe).__name__}")
    linear = margins and callable(getattr(probe, "linear_part", None))
    check = MarginCheck(design, y0, Ts) if linear else None
    count = dict(evaluations=0, simulations=0, rejected=0, nit=0, generations=0)
    info = {}

    def batch(X):
        X = np.atleast_2d(X.T)
        out = np.empty(X.shape[0])
        todo = []
        for i, x in enumerate(X):
            viol = check(factory(x, design).linear_part(Ts)).violation(gm_min_db, pm_min) \
                if check is not None else 0.0
            if viol > 0.0:
                out[i] = REJECTED + viol
            else:
                todo.append(i)
        if todo:
            costs = np.sum([robust.evaluate(o, factory, X[todo], design, obj,
                                            engine=engine, workers=workers,
                                            scheduler=scheduler, info=info)
                            for o, obj in zip(overs, objectives)], axis=0)
            out[todo] = np.where(np.isfinite(costs), costs, FAILED)   # NaN is never "best"
            count["generations"] += 1
        _counted(count, X.shape[0], len(todo))
        return out

    t0 = time.perf_counter()
    r = differential_evolution(batch, bnds, maxiter=maxiter, popsize=popsize, rng=seed,
                               polish=False, tol=tol, updating="deferred", vectorized=True,
                               callback=_callback(count, progress))
    wall = time.perf_counter() - t0
    best = factory(np.asarray(r.x), design)
    la = check.check(best) if check is not None else None
    settings = dict(bounds=[[float(lo), float(hi)] for lo, hi in bnds], maxiter=maxiter,
                    popsize=popsize, presets=pnames[:1],
                    over=dict(kind="+".join(o.kind for o in overs),
                              n_runs=sum(o.n_runs for o in overs),
                              t_end=max(o.t_end for o in overs), seed=overs[0].seed,
                              parts=[dict(kind=o.kind, n_runs=o.n_runs, t_end=o.t_end,
                                          seed=o.seed, dims=list(o.dims)) for o in overs]),
                    objective=" + ".join(repr(obj) if isinstance(obj, robust._Objective)
                                         else _describe(obj) for obj in objectives),
                    margins=bool(linear), gm_min_db=gm_min_db, pm_min=pm_min,
                    y0=[float(v) for v in np.atleast_1d(y0)], Ts=Ts, tol=tol)
    eng = dict(engine=info.get("engine", engine if isinstance(engine, str) else "executor"),
               workers=info.get("workers"), chunk_sizes=None,
               ensembles=count["generations"])
    return TuneResult(x=np.asarray(r.x, dtype=float), cost=float(r.fun), controller=best,
                      evaluations=count["evaluations"], simulations=count["simulations"],
                      rejected=count["rejected"], wall_s=wall, nit=int(r.nit), seed=seed,
                      message=str(r.message), margins=la, settings=settings,
                      runs=count["simulations"] * sum(o.n_runs for o in overs), engine=eng)
