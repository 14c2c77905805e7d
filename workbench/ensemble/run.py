"""``run_ensemble``: run a specification on an engine, with a progress bar, into a frame."""
from __future__ import annotations

import time

from .._checks import flag
from .engines import execute
from .results import Collector, EnsembleResult, build_frame, build_traces, check_path, save
from .spec import Specification

__all__ = ["run_ensemble"]


def _progress(progress, total):
    """(callback, close) for `progress`: None/True/False or a callable(done, total)."""
    if callable(progress) and not isinstance(progress, bool):
        return (lambda done: progress(done, total)), (lambda: None)
    if progress is not None and not isinstance(progress, bool):
        raise TypeError(f"progress must be None, True, False or a callable(done, total), got "
                        f"{type(progress).__name__}")
    if progress is False or total < 2:
        return None, (lambda: None)
    from tqdm.auto import tqdm
    bar = tqdm(total=total, unit="run", desc="ensemble", disable=None if progress is None
               else False, leave=False)
    state = {"n": 0}

    def update(done):
        bar.update(done - state["n"])
        state["n"] = done
    return update, bar.close


def run_ensemble(spec, *, engine="local", workers=None, chunk_size=None, scheduler=None,
                 progress=None, out=None, batch: bool = True) -> EnsembleResult:
    """Run every run of a specification and reduce each to its metrics.

    Parameters
    ----------
    spec : Grid, MonteCarlo or Cases
        What to run (:mod:`workbench.ensemble.spec`).
    engine : str, concurrent.futures.Executor or dask.distributed.Client
        ``"local"`` (default: parallel on this machine), ``"serial"``, ``"threads"``,
        ``"processes"``, ``"dask"``, or an executor or Dask client to use as it is
        (:mod:`workbench.ensemble.engines`).
    workers : int, optional
        Threads or processes (default: the cores this process may use); for ``"dask"`` without
        a scheduler, the LocalCluster's worker processes.
    chunk_size : int, optional
        Runs per task (default: chosen from the runs' length and the engine's per-task
        overhead, :func:`~workbench.ensemble.engines.chunk_size`). The results do not depend
        on it.
    scheduler : str, optional
        Address of a Dask scheduler (``engine="dask"`` only).
    progress : None, bool or callable
        A tqdm bar: None shows it when stderr is a terminal, True always, False never; a
        callable ``progress(done, total)`` is called after each chunk instead (raising
        KeyboardInterrupt from it cancels the ensemble).
    out : str or path, optional
        Also write the frame there (``.csv`` or ``.parquet``, atomically) when every run is done;
        the destination is checked before any run.
    batch : bool
        Compute the compiled runs of each chunk in one compiled call
        (:mod:`workbench.simulate.batch`; default). False: one :func:`workbench.simulate` per
        run; the frame is the same bit for bit (what the benchmark compares).

    Returns
    -------
    EnsembleResult
        ``.frame`` (one row per run), ``.traces``, ``.to_xarray()``, ``.save(path)``.

    Raises
    ------
    KeyboardInterrupt
        Cancelled: the workers are stopped and nothing is written.

    Examples
    --------
    >>> import workbench as wb
    >>> spec = wb.Grid(lambda kp: wb.IncrementalPID(kp, 1e-5, 1e-4), gains={"kp": [8.0, 30.0]},
    ...                reference=wb.reference.step(0.01), t_end=2.0)
    >>> res = wb.run_ensemble(spec, engine="serial")
    >>> res.frame[["kp", "status"]].values.tolist()
    [[8.0, 'ok'], [30.0, 'ok']]
    >>> (res.frame["iae_m_s"].diff().iloc[1] < 0).item()      # the stiffer loop tracks better
    True
    """
    if not isinstance(spec, Specification):
        raise TypeError(f"spec must be a Grid, MonteCarlo or Cases, got {type(spec).__name__}")
    flag("batch", batch)
    if out is not None:
        from .._io import probe_destination
        check_path(out)
        probe_destination(out)
    update, close = _progress(progress, spec.n_runs)
    t0 = time.perf_counter()
    coll = Collector(spec)
    try:
        info = execute(spec, coll.add, engine, workers, chunk_size, scheduler, update,
                       batch=batch)
    finally:
        close()
    info["seconds"] = time.perf_counter() - t0
    frame = build_frame(spec, coll)
    traces = build_traces(spec, coll)
    if out is not None:
        save(frame, out)
    return EnsembleResult(frame, traces, spec, info)
