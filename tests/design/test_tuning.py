"""tune: reproducible for a seed, the same result on every engine (the ensemble engines and a
callable), what it ran and how long it took, the margin constraint applied before any
simulation, bad input."""
from __future__ import annotations

import concurrent.futures as cf
import math
import sys
import threading
from functools import partial

import numpy as np
import pytest

import workbench as wb
from workbench.design import tune
from workbench.design.tuning import REJECTED, pulse_objective, serial, sine_objective

BOUNDS = [(2.5, 3.3), (0.0, 2.0), (-1.0, 0.5)]


def factory(x, params):
    return wb.PositionalPID(10 ** x[0], 10 ** x[1], 10 ** x[2], 0.02)


def _small(**kw):
    args = dict(seed=3, maxiter=2, popsize=3, t_end=12.0)
    args.update(kw)
    return tune(factory, BOUNDS, **args)


def test_reproducible_for_a_seed_and_independent_of_the_engine():
    a = _small()
    seen = []

    def engine(cost, X):                     # a batch engine: records its batch sizes
        seen.append(len(X))
        return list(map(cost, X))

    b = _small(engine=engine)
    assert np.array_equal(a.x, b.x) and a.cost == b.cost        # bit for bit
    assert sum(seen) == b.simulations and a.simulations == b.simulations
    assert a.evaluations == a.simulations + a.rejected == 3 * 3 * (2 + 1)
    assert b.engine == dict(engine="callable", workers=None, chunk_sizes=None)
    c = _small(seed=4)
    assert not np.array_equal(a.x, c.x)
    assert a.wall_s > 0 and a.margins.meets()


@pytest.fixture(scope="module")
def serial_run():
    return _small(engine="serial")


def _same(a, b):
    assert np.array_equal(a.x, b.x) and a.cost == b.cost          # bit for bit
    assert (a.evaluations, a.simulations, a.rejected, a.runs, a.nit) == \
        (b.evaluations, b.simulations, b.rejected, b.runs, b.nit)
    assert a.controller.settings == b.controller.settings


@pytest.mark.parametrize("engine, workers, kind", [
    ("local", 2, "threads"), ("threads", 2, "threads"), ("processes", 2, "processes")])
def test_the_ensemble_engines_give_the_same_result(serial_run, engine, workers, kind):
    res = _small(engine=engine, workers=workers)
    _same(res, serial_run)
    assert res.engine["engine"] == kind and res.engine["workers"] == workers
    assert len(res.engine["chunk_sizes"]) == res.nit + 1          # one batch per generation
    assert serial_run.engine == dict(engine="serial", workers=1,
                                     chunk_sizes=[1] * (serial_run.nit + 1))


def test_an_executor_is_used_as_it_is(serial_run):
    with cf.ThreadPoolExecutor(2) as ex:
        res = _small(engine=ex)
        assert ex.submit(int, 7).result() == 7     # the user's executor is left running
    _same(res, serial_run)
    assert res.engine["engine"] == "executor"


def test_a_dask_client(serial_run):
    """An in-process LocalCluster (1 worker, 2 threads: about a second)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = _small(engine=client)
    _same(res, serial_run)
    assert res.engine["engine"] == "dask"


def test_it_says_how_many_simulations_it_ran_and_how_long_it_took():
    """runs = simulated candidates x cases x presets; the summary states the counts and the
    wall time."""
    cases = [(wb.reference.pulse(), 3.0, pulse_objective),
             (wb.reference.step(0.01), 1.0, pulse_objective)]
    res = tune(factory, BOUNDS, cases=cases, seed=1, maxiter=1, popsize=2, engine="threads",
               presets=("consistent", wb.ServoParams.consistent().replace(mass=0.6)), workers=2)
    assert res.simulations > 0 and res.runs == res.simulations * 2 * 2
    rep = res.report()
    assert rep["runs"] == res.runs and rep["engine"]["engine"] == "threads"
    text = res.summary()
    assert text.startswith(f"tune: {res.evaluations} candidates in {res.nit} generations, "
                           f"{res.simulations} simulated and {res.rejected} rejected")
    assert f"{res.runs} simulations of 1/3 s in {res.wall_s:.1f} s (threads, 2 workers)" in text


def test_a_failing_case_costs_failed_and_every_case_still_runs(monkeypatch):
    tune_mod = sys.modules["workbench.design.tuning"]
    calls = []
    real = wb.simulate

    def simulate(plant, c, ref, t_end, **kw):
        calls.append(t_end)
        if t_end == 1.0:
            raise wb.SimulationError("left the state space")
        return real(plant, c, ref, t_end, **kw)
    monkeypatch.setattr(sys.modules["workbench.simulate"], "simulate", simulate)
    cost = tune_mod.Cost(factory, [wb.ServoParams()],
                         [(wb.reference.step(0.01), 1.0, pulse_objective),
                          (wb.reference.step(0.01), 0.5, pulse_objective)])
    assert cost(np.array([2.9, 1.0, -0.25])) == tune_mod.FAILED
    assert calls == [1.0, 0.5] and cost.runs == 2


def test_an_interrupted_tune_stops_its_engine():
    def progress(k, best):
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        _small(engine="threads", workers=2, progress=progress)
    assert not any(t.name.startswith("ensemble") for t in threading.enumerate())


def test_margin_constraint_rejects_without_simulating():
    calls = []

    def engine(cost, X):
        calls.append(len(X))
        return list(map(cost, X))

    # Kp 10^3.6 = 4000 V/m: every candidate misses GM >= 6 dB (the PID's GM is 9 dB at 1300)
    res = tune(factory, [(3.55, 3.65), (0.0, 1.0), (-1.0, 0.0)], seed=0, maxiter=1, popsize=2,
               t_end=4.0, engine=engine)
    assert res.simulations == 0 and sum(calls) == 0
    assert res.cost > REJECTED


def test_objectives_by_hand():
    res = wb.simulate(wb.Plant(), wb.PositionalPID.reported(), wb.reference.pulse(), 14.0)
    iae = wb.metrics.iae(res.t, res.e)
    assert pulse_objective(res) == pytest.approx(iae, rel=1e-12)   # no overshoot beyond 1 mm
    fine = pulse_objective(res, w_fine=1000.0) - iae
    after = [r["max_abs_error_after"] for r in wb.metrics.edge_metrics(res)]   # 2 edges
    assert fine == pytest.approx(1000.0 * sum(max(0.0, a - 5e-5) for a in after), rel=1e-9)
    sine = wb.simulate(wb.Plant(), wb.PositionalPID.reported(), wb.reference.sine(), 26.0)
    emax = np.max(np.abs(sine.e[(sine.t >= 4 * math.pi) & (sine.t <= 8 * math.pi)]))
    assert sine_objective(sine) == pytest.approx(100.0 * max(0.0, emax - 1e-3), rel=1e-12)


def test_cases_add_up():
    cases = [(wb.reference.pulse(), 6.0, pulse_objective),
             (wb.reference.pulse(), 6.0, partial(pulse_objective, w_endstop=2.0))]
    res = tune(factory, BOUNDS, cases=cases, seed=1, maxiter=1, popsize=2)
    assert res.settings["cases"][1]["objective"] == "pulse_objective(w_endstop=2.0)"


@pytest.mark.bad_input
@pytest.mark.parametrize("kw, exc, match", [
    (dict(bounds=[(1.0, 0.0)]), ValueError, "low < high"),
    (dict(bounds="ab"), TypeError, "bounds must be a sequence"),
    (dict(factory=3), TypeError, "factory must be callable"),
    (dict(engine="nonsense"), ValueError, "engine must be one of 'local', 'serial', .*got "
                                          "'nonsense'"),
    (dict(engine=3), TypeError, "engine must be an engine name .* or a callable "
                                "engine\\(cost, X\\), got int"),
    (dict(engine="threads", scheduler="tcp://x:8786"), ValueError,
     "scheduler is for engine 'dask', got engine 'threads'"),
    (dict(engine=serial, workers=2), ValueError,
     "workers and scheduler are for the named engines"),
    (dict(engine="threads", workers=0), ValueError, "workers must be"),
    (dict(maxiter=0), ValueError, "maxiter must be"),
    (dict(presets=()), ValueError, "presets must name at least one"),
])
def test_bad_input(kw, exc, match):
    args = dict(factory=factory, bounds=BOUNDS, maxiter=1, popsize=2, t_end=1.0)
    args.update(kw)
    with pytest.raises(exc, match=match):
        tune(args.pop("factory"), args.pop("bounds"), **args)


# ------------------------------------------------------------ engines and objectives that fail
def _tiny(**kw):
    args = dict(seed=3, maxiter=1, popsize=2, t_end=1.0, margins=False)
    args.update(kw)
    return tune(factory, BOUNDS, **args)


def fewer(cost, X):
    return [0.1] * (len(X) - 1)


def more(cost, X):
    return [0.1] * (len(X) + 1)


def one_number(cost, X):
    return 0.1


def words(cost, X):
    return ["good"] * len(X)


@pytest.mark.bad_input
@pytest.mark.parametrize("engine, exc, match", [
    (fewer, ValueError, r"engine 'fewer' returned 5 costs for 6 candidates \(one cost per "
                        r"candidate"),
    (more, ValueError, r"engine 'more' returned 7 costs for 6 candidates"),
    (one_number, TypeError, r"engine 'one_number' must return a sequence of 6 costs, got "
                            r"float$"),
    (words, TypeError, r"engine 'words' must return a sequence of 6 costs \(numbers\), got "
                       r"list"),
], ids=["fewer", "more", "one number", "words"])
def test_an_engine_returning_the_wrong_costs_is_named_with_the_counts(engine, exc, match):
    with pytest.raises(exc, match=match) as info:
        _tiny(engine=engine)
    assert "map-like callable" not in str(info.value)        # not scipy's internal message


def test_an_engines_nan_cost_counts_as_a_failed_candidate_not_as_the_best():
    def some_nan(cost, X):                  # the first candidate of every batch: NaN
        return [math.nan] + [cost(x) for x in X[1:]]
    res = _tiny(engine=some_nan)
    assert math.isfinite(res.cost) and res.cost < tune_module().FAILED


def tune_module():
    return sys.modules["workbench.design.tuning"]


@pytest.mark.bad_input
@pytest.mark.parametrize("how", ["nan objective", "nan engine", "every run fails"])
def test_a_search_without_an_admissible_candidate_raises_instead_of_reporting_success(
        how, monkeypatch):
    kw = {}
    if how == "nan objective":
        kw["objective"] = lambda res: math.nan
    elif how == "nan engine":
        kw["engine"] = lambda cost, X: [math.nan] * len(X)
    else:
        def simulate(*a, **k):
            raise wb.SimulationError("left the state space")
        monkeypatch.setattr(sys.modules["workbench.simulate"], "simulate", simulate)
    with pytest.raises(ValueError, match=r"tune found no admissible candidate: all 12 simulated "
                                         r"candidates failed \(a run left the physical state "
                                         r"space, or the objective or the engine gave a cost "
                                         r"that is not finite\) and 0 missed the margins"):
        _tiny(**kw)


def test_a_search_in_which_every_candidate_misses_the_margins_says_so():
    res = tune(factory, [(3.55, 3.65), (0.0, 1.0), (-1.0, 0.0)], seed=0, maxiter=1, popsize=2,
               t_end=4.0)
    assert res.simulations == 0 and res.cost > REJECTED
    assert res.message.startswith("no candidate met the margin constraint (GM >= 6 dB, PM >= "
                                  "45 deg): x is the one that misses it least; ")
