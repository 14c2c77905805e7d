"""Engines give the same frame bit for bit; failing runs are rows; a cancelled ensemble stops
its workers and writes nothing; each row equals a direct simulate + metrics call."""
from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import threading

import numpy as np
import pandas as pd
import pytest

import workbench as wb
from workbench import metrics
from workbench.ensemble import Grid, MonteCarlo, Outputs, Uniform


def small_grid(**kw):
    """8 runs of 1 s: a Kp x Ki grid on a 10 mm step, noisy position sensor."""
    return Grid(wb.IncrementalPID, gains={"kp": [8.0, 16.0, 30.0, 60.0], "ki": [0.0, 1e-4]},
                controller_args={"kd": 1e-4}, reference=wb.reference.step,
                reference_args={"final": 0.01, "t0": 0.1}, t_end=1.0,
                sensors=wb.Sensors.noisy(), seed=3,
                outputs=Outputs(bands=(1e-3, 2e-4), trace_every=50), **kw)


def small_mc():
    return MonteCarlo(wb.IncrementalPID.table4, n=8, seed=4, t_end=1.0,
                      reference=wb.reference.step(0.01, t0=0.1),
                      draws={"C": Uniform.around(0.625, 0.15), "mass": Uniform(0.3, 1.0),
                             "Fdf": Uniform(0.7, 0.95, per="Fsfmax")},
                      sensors=wb.Sensors.noisy())


@pytest.fixture(scope="module")
def reference_results():
    return {name: wb.run_ensemble(make(), engine="serial")
            for name, make in (("grid", small_grid), ("mc", small_mc))}


def same(a, b):
    pd.testing.assert_frame_equal(a.frame, b.frame, check_exact=True)
    assert a.frame.attrs == b.frame.attrs
    if a.traces is not None:
        assert a.traces.identical(b.traces)


@pytest.mark.parametrize("kind", ["grid", "mc"])
@pytest.mark.parametrize("engine,chunk", [("local", None), ("threads", 3), ("serial", 5)])
def test_local_engines_and_chunkings_give_the_same_frame(reference_results, kind, engine,
                                                         chunk):
    make = small_grid if kind == "grid" else small_mc
    same(wb.run_ensemble(make(), engine=engine, chunk_size=chunk, workers=2),
         reference_results[kind])


def test_a_thread_pool_executor(reference_results):
    with cf.ThreadPoolExecutor(3) as ex:
        same(wb.run_ensemble(small_mc(), engine=ex), reference_results["mc"])
        assert ex.submit(int, 7).result() == 7      # the user's executor is left running


@pytest.mark.slow
def test_processes_and_a_process_pool_executor(reference_results):
    same(wb.run_ensemble(small_grid(), engine="processes", workers=2, chunk_size=3),
         reference_results["grid"])
    with cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        same(wb.run_ensemble(small_mc(), engine=ex), reference_results["mc"])


@pytest.mark.slow
@pytest.mark.parametrize("processes", [False, True])
def test_dask_local_cluster(reference_results, processes):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2 if processes else 1, threads_per_worker=1,
                                  processes=processes, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        for kind, make in (("grid", small_grid), ("mc", small_mc)):
            # chunks of 1: more chunks than are kept in flight
            res = wb.run_ensemble(make(), engine=client, chunk_size=3 if processes else 1)
            same(res, reference_results[kind])
            assert res.engine["engine"] == "dask"


def test_row_equals_a_direct_simulate_and_metrics_call(reference_results):
    spec = small_grid()
    df = reference_results["grid"].frame
    for i in (0, 5):
        run = spec.run(i)
        op = wb.operating_point(spec.base, 0.0)
        res = wb.simulate(wb.Plant(spec.base), wb.IncrementalPID(**run.gains, kd=1e-4),
                          wb.reference.step(0.01, t0=0.1), 1.0, accuracy=spec.accuracy,
                          sensors=wb.Sensors.noisy(seed=np.random.SeedSequence(3).spawn(8)[i]
                                                   .spawn(1)[0]))
        m = metrics.tracking_metrics(res, band=1e-3)
        m2 = metrics.tracking_metrics(res, band=2e-4)
        row = df.iloc[i]
        assert row["iae_m_s"] == m.overall["iae"] and row["itae_m_s2"] == m.overall["itae"]
        assert row["ss_error_m"] == m.overall["ss_error"]
        edge = m.segments[1]
        assert row["rise_time_mean_s"] == edge["rise_time"] or (
            math.isnan(row["rise_time_mean_s"]) and math.isnan(edge["rise_time"]))
        assert row["overshoot_max_m"] == edge["overshoot"]
        assert row["t_band_1mm_max_s"] == edge["t_band"] or math.isnan(edge["t_band"])
        assert row["t_band_200um_mean_s"] == m2.segments[1]["t_band"] or \
            math.isnan(m2.segments[1]["t_band"])
        assert row["endstop_time_s"] == metrics.endstop_time(res.t, res.mode)
        assert row["u_tv_V"] == metrics.total_variation(res.u)
        assert np.array_equal(reference_results["grid"].traces["y"][i].values, res.y[::50])
        assert op.u == res.meta["u0"]


def test_pulse_edges_are_aggregated_and_kept_per_edge():
    spec = Grid(wb.IncrementalPID.table4, params={"mass": [0.5]}, t_end=25.0,
                outputs=Outputs(per_edge=True))
    row = wb.run_ensemble(spec, engine="serial").frame.iloc[0]
    res = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.pulse(), 25.0,
                      accuracy=spec.accuracy)
    segs = [s for s in metrics.tracking_metrics(res).segments if s["kind"] != "start"]
    assert row["edges"] == len(segs) == 3
    iae = [s["overshoot"] for s in segs]
    assert row["overshoot_mean_m"] == np.mean(iae) and row["overshoot_max_m"] == max(iae)
    for k, s in enumerate(segs, start=1):
        assert row[f"t_band_1mm_e{k}_s"] == s["t_band"] or math.isnan(s["t_band"])
        assert row[f"rise_time_e{k}_s"] == s["rise_time"] or math.isnan(s["rise_time"])


class Diverging:
    """A Python controller whose command stops being finite after 0.1 s."""

    def step(self, r, meas):
        self.k = getattr(self, "k", 0) + 1
        return 5.0 if self.k < 100 else math.nan


def controller(kind):
    return wb.IncrementalPID.table4() if kind == "pid" else Diverging()


def test_failing_runs_are_recorded_not_raised():
    spec = Grid(controller, gains={"kind": ["pid", "diverging"]},
                params={"gap": [1e-5, 9e-4], "Fdf": [20.0, 40.0]}, t_end=0.5,
                outputs=Outputs(trace_every=10))
    res = wb.run_ensemble(spec, engine="threads", workers=2)
    df = res.frame.set_index(["kind", "gap", "Fdf"])
    assert df.loc[("pid", 1e-5, 20.0), "status"] == "ok"
    assert df.loc[("pid", 1e-5, 40.0), "status"] == "bad_input"         # Fdf > Fsfmax
    assert "Fdf must be <= Fsfmax" in df.loc[("pid", 1e-5, 40.0), "message"]
    assert df.loc[("pid", 9e-4, 20.0), "status"] == "no_rest_state"
    assert df.loc[("diverging", 1e-5, 20.0), "status"] == "failed"
    assert "simulation stopped at t = 0.099 s" in df.loc[("diverging", 1e-5, 20.0), "message"]
    assert df.loc[df["status"] != "ok", "iae_m_s"].isna().all()
    failed = int(np.flatnonzero(res.frame["status"] == "failed")[0])
    y = res.traces["y"][failed].values
    assert np.isfinite(y[:9]).all() and np.isnan(y[-1])       # the trace up to the failure


class Stop(Exception):
    pass


@pytest.mark.parametrize("engine", ["threads", "serial"])
def test_cancelled_ensemble_stops_its_workers_and_writes_nothing(tmp_path, engine):
    spec = Grid(wb.IncrementalPID, gains={"kp": list(np.linspace(4.0, 12.0, 40))},
                controller_args={"ki": 1e-5, "kd": 1e-4}, t_end=2.0)
    out = tmp_path / "runs.csv"
    seen = []

    def progress(done, total):
        seen.append(done)
        if done >= 4:
            raise KeyboardInterrupt

    before = threading.active_count()
    with pytest.raises(KeyboardInterrupt):
        wb.run_ensemble(spec, engine=engine, workers=2, chunk_size=1, progress=progress,
                        out=out)
    assert seen[-1] < spec.n_runs
    assert list(tmp_path.iterdir()) == []                  # no partial file, no temporary
    assert threading.active_count() <= before              # the pool's threads are gone
    assert not any(t.name.startswith("ensemble") for t in threading.enumerate())


@pytest.mark.slow
def test_cancelled_process_ensemble_terminates_its_processes(tmp_path):
    spec = Grid(wb.IncrementalPID, gains={"kp": list(np.linspace(4.0, 12.0, 60))},
                controller_args={"ki": 1e-5, "kd": 1e-4}, t_end=2.0)

    def progress(done, total):
        raise KeyboardInterrupt

    before = set(multiprocessing.active_children())     # other tests' Dask processes may linger
    with pytest.raises(KeyboardInterrupt):
        wb.run_ensemble(spec, engine="processes", workers=2, chunk_size=1, progress=progress,
                        out=tmp_path / "r.parquet")
    assert set(multiprocessing.active_children()) <= before
    assert list(tmp_path.iterdir()) == []


def test_an_error_in_the_users_factory_is_a_row_with_its_message_not_an_aborted_ensemble():
    def broken(kp):
        if kp > 1.5:
            raise RuntimeError("broken factory")
        raise TypeError("kp of the wrong kind")
    res = wb.run_ensemble(Grid(broken, gains={"kp": [1.0, 2.0]}, t_end=0.1), engine="threads")
    assert res.frame["status"].tolist() == ["bad_input", "failed"]
    assert res.frame["message"].tolist() == [
        "kp of the wrong kind", "the controller factory raised RuntimeError: broken factory"]


def test_operating_points_are_cached_per_parameter_set(monkeypatch):
    from workbench.ensemble import outputs
    calls = []
    real = wb.model.operating_point

    def counting(p, y0=0.0, side="forward", model=None):
        calls.append(p)
        return real(p, y0, side, model)
    monkeypatch.setattr(wb.model, "operating_point", counting)
    monkeypatch.setattr(outputs, "_CACHE", outputs._Cache())
    spec = Grid(wb.IncrementalPID, gains={"kp": [4.0, 8.0, 16.0]},
                controller_args={"ki": 0.0, "kd": 0.0}, params={"mass": [0.4, 0.6]},
                t_end=0.05)
    wb.run_ensemble(spec, engine="serial")
    assert len(calls) == 2


# ------------------------------------------------------------------ Batches (tune's engine)
def _offset(payload, items, stop=None):
    if "boom" in items:
        raise ValueError("boom in the task")
    return [payload + i for i in items]


@pytest.mark.parametrize("engine", ["serial", "threads"])
def test_batches_keep_the_order_over_several_batches(engine):
    from workbench.ensemble.engines import Batches
    with Batches(_offset, 100, engine=engine, workers=2, item_seconds=1e-3) as b:
        assert b.map(range(37)) == [100 + i for i in range(37)]
        assert b.map([]) == []
        assert b.map([5, 1]) == [105, 101]
        assert b.items == 39 and len(b.chunks) == 2
        if engine == "threads":
            assert b.chunks[0] > 1                      # chunked: more items than tasks
    with pytest.raises(ValueError, match="closed"):
        b.map([1])


def test_an_error_in_a_batch_task_stops_the_engine():
    from workbench.ensemble.engines import Batches
    b = Batches(_offset, 0, engine="threads", workers=2, item_seconds=1e-3)
    with pytest.raises(ValueError, match="boom in the task"):
        b.map([1, 2, "boom", 4])
    assert b.closed
    assert not any(t.name.startswith("ensemble") for t in threading.enumerate())


@pytest.mark.bad_input
@pytest.mark.parametrize("kw, exc, match", [
    (dict(task=3), TypeError, "task must be callable"),
    (dict(engine="gpu"), ValueError, "engine must be one of .* got 'gpu'"),
    (dict(engine=[1]), TypeError, "engine must be a name .* got list"),
])
def test_batches_bad_input(kw, exc, match):
    from workbench.ensemble.engines import Batches
    args = dict(task=_offset, payload=0, engine="serial")
    args.update(kw)
    with pytest.raises(exc, match=match):
        Batches(args.pop("task"), args.pop("payload"), **args)


@pytest.mark.parametrize("progress, shown", [(True, True), (False, False), (None, False)])
def test_the_progress_bar_is_shown_when_asked_and_never_into_a_pipe(capsys, progress, shown):
    """tqdm on stderr: True always shows it, False never, None only on a terminal (capsys's
    stderr is not one, as in CI or a pipe). The results do not depend on it."""
    res = wb.run_ensemble(small_grid(), engine="serial", progress=progress)
    err = capsys.readouterr().err
    # the bar redraws at most every 0.1 s and clears itself at the end: look for its total
    assert ("ensemble" in err and f"/{res.frame.shape[0]} [" in err) == shown
    if not shown:
        assert err == ""
    assert (res.frame["status"] == "ok").all()
