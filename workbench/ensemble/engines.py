"""Engines: where the runs of an ensemble are computed.

* ``"serial"``: one after the other, in this process;
* ``"threads"``: a thread per core calling the compiled loop, which releases the GIL
  (:mod:`workbench.simulate.loop` compiles it with ``nogil=True``); the threads share the
  compiled code and the cache of operating points, and nothing is pickled;
* ``"processes"``: a worker process per core (:class:`concurrent.futures.ProcessPoolExecutor`,
  ``spawn`` start method, so a script that uses it needs the ``if __name__ == "__main__":``
  guard) fed with chunks of run indices; the specification is pickled with cloudpickle when it
  is installed, so lambdas work;
* ``"local"`` (the default): :data:`LOCAL`, the faster of the two on one machine
  (``python -m analysis bench`` measures both: see ``figures/bench/README.md``);
* ``"dask"``: a :class:`dask.distributed.Client` on ``scheduler`` (an address), or on a new
  :class:`~dask.distributed.LocalCluster` with one single-threaded worker process per core;
* any :class:`concurrent.futures.Executor`, or a ``dask.distributed.Client`` object: used as
  it is (not shut down afterwards).

Every engine gets the same chunks of run indices (:func:`chunk_size`), each chunk computed by
:func:`workbench.ensemble.outputs.run_chunk`; the results are put back in run order, so the
frame is the same, bit for bit, on every engine and for every chunking. At most a few chunks
per worker are in flight at once, so the memory held by pending work stays bounded.

A ``KeyboardInterrupt`` (or any exception that escapes a run) while the ensemble runs cancels
the chunks not yet started, stops the engine's workers (threads finish the run they are in;
worker processes are terminated; Dask futures are cancelled) and is raised again; nothing is
written. An error of the specification's controller or reference factory does not escape: it is
the run's row (:func:`~workbench.ensemble.outputs.run_one`: status ``bad_input`` for a
ValueError or TypeError, ``failed`` otherwise, with its message).

The same machinery runs other batch work: :class:`Batches` holds an engine open and maps a
task ``task(payload, chunk, stop=None) -> list`` over chunks of items, several batches in a row,
results in the items' order (:func:`workbench.design.tune` scores each generation's candidates
with it). The payload is sent to the workers once (pickled once for processes, scattered once
to a Dask cluster).
"""
from __future__ import annotations

import concurrent.futures as cf
import hashlib
import math
import os
import pickle
import threading

from .._checks import integer, show
from .outputs import run_chunk

__all__ = ["LOCAL", "ENGINES", "chunk_size", "execute", "per_run_chunk", "default_workers", "DASK_TASK_S",
           "Batches", "check_engine"]

#: What ``engine="local"`` means (see ``python -m analysis bench``).
LOCAL = "threads"
#: Engine names.
ENGINES = ("local", "serial", "threads", "processes", "dask")
#: Target duration of one task [s]: long enough that the per-task overhead stays small
#: (threads ~0.1 ms, processes ~1 ms, Dask ~2-5 ms measured: ``python -m analysis bench``).
TASK_S = dict(serial=0.0, threads=0.05, processes=0.25, executor=0.25, dask=0.5)
#: Chunks in flight per worker.
IN_FLIGHT = 4
#: Wall time of one simulated sample [s] (40 s pulse run: ~35 ms at Ts = 1 ms, nsub = 3),
#: for choosing the chunk size before anything ran.
SAMPLE_S = 0.9e-6
#: Kept for the Dask overhead discussion: target task duration on a cluster [s].
DASK_TASK_S = TASK_S["dask"]


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def chunk_size(spec, workers: int, kind: str) -> int:
    """Runs per task: enough that a task lasts about :data:`TASK_S` of the engine `kind`, few
    enough that every worker gets :data:`IN_FLIGHT` tasks.

    Examples
    --------
    >>> import workbench as wb
    >>> masses = [0.3 + 0.001 * i for i in range(1000)]
    >>> spec = wb.Grid(wb.IncrementalPID.table4, params={"mass": masses})
    >>> chunk_size(spec, 2, "dask"), chunk_size(spec, 2, "threads")
    (42, 5)
    """
    return _size(spec.n_runs, run_seconds(spec.t_end, spec.Ts, spec.nsub), workers, kind)


def run_seconds(t_end: float, Ts: float, nsub: int | None = 3) -> float:
    """The expected wall time of one run of `t_end` [s] at `Ts` [s] with `nsub` substeps (None:
    an accuracy budget, mostly 1 substep) [s], from :data:`SAMPLE_S` (for choosing chunk sizes
    before anything ran)."""
    return SAMPLE_S * (t_end / Ts) * (1 if nsub is None else nsub) / 3


def _size(n: int, per_item: float, workers: int, kind: str) -> int:
    """Items per task for `n` items of `per_item` [s] each on engine `kind` (chunk_size)."""
    if kind == "serial":
        return 1
    size = max(1, math.ceil(TASK_S[kind] / max(per_item, 1e-9)))
    cap = max(1, math.ceil(n / (IN_FLIGHT * max(1, workers))))
    return int(min(size, cap))


def _chunks(n, size):
    return [range(i, min(n, i + size)) for i in range(0, n, size)]


# ------------------------------------------------------------------------------ payloads
def _dumps(obj, what: str = "the specification") -> bytes:
    try:
        import cloudpickle
        return cloudpickle.dumps(obj)
    except ImportError:
        pass
    try:
        return pickle.dumps(obj)
    except Exception as exc:
        raise TypeError(f"engine 'processes' sends {what} to other processes, but it cannot be "
                        f"pickled ({exc}); use module-level functions instead of lambdas, "
                        "install cloudpickle (workbench[cluster]), or use engine='threads'") \
            from None


_PAYLOADS: dict = {}


def _chunk_from_blob(blob: bytes, chunk) -> list:
    """A chunk in a worker process: the (task, payload) pair unpickled once per process."""
    key = hashlib.sha1(blob).digest()
    hit = _PAYLOADS.get(key)
    if hit is None:
        if len(_PAYLOADS) >= 8:                  # a long-lived pool: keep the recent few
            _PAYLOADS.pop(next(iter(_PAYLOADS)))
        hit = _PAYLOADS[key] = pickle.loads(blob)
    task, payload = hit
    return task(payload, chunk)


def _is_dask_client(obj) -> bool:
    return type(obj).__module__.split(".")[0] == "distributed" and hasattr(obj, "submit") \
        and hasattr(obj, "scatter")


# ------------------------------------------------------------------------------ engines
def check_engine(engine, scheduler=None):
    """`engine` if it names an engine or is an Executor or a Dask client (``"local"`` resolved
    to :data:`LOCAL`), else the ValueError or TypeError every engine user raises."""
    if isinstance(engine, str):
        if engine == "local":
            engine = LOCAL
        if engine not in ENGINES:
            raise ValueError(f"engine must be one of {', '.join(map(repr, ENGINES))}, an "
                             f"Executor or a dask.distributed.Client, got {show(engine)}")
    elif not (isinstance(engine, cf.Executor) or _is_dask_client(engine)):
        raise TypeError(f"engine must be a name ({', '.join(ENGINES)}), a "
                        f"concurrent.futures.Executor or a dask.distributed.Client, got "
                        f"{type(engine).__name__}")
    if scheduler is not None and engine != "dask":
        raise ValueError(f"scheduler is for engine 'dask', got engine {show(engine)}")
    return engine


class _Pool:
    """An engine as submit / wait-for-one / cancel, over a bounded window of chunks.

    `task(payload, chunk, stop=None) -> list` is the unit of work (default
    :func:`~workbench.ensemble.outputs.run_chunk`, the payload a specification); threads pass
    `stop`, an event set on cancel, so that a chunk stops between its items.
    """

    def __init__(self, payload, engine, workers, scheduler, task=run_chunk,
                 what="the specification"):
        self.owned = None           # what we started and must stop
        self.stop = None
        self.kind = None
        self.task = task
        engine = check_engine(engine, scheduler)
        self.workers = default_workers() if workers is None else integer("workers", workers,
                                                                         minimum=1)
        if engine == "serial":
            self.kind = "serial"
            self.workers = 1
        elif engine == "threads":
            self.kind = "threads"
            self.stop = threading.Event()
            self.ex = self.owned = cf.ThreadPoolExecutor(self.workers,
                                                         thread_name_prefix="ensemble")
        elif engine == "processes":
            import multiprocessing as mp
            self.kind = "processes"
            self.blob = _dumps((task, payload), what)
            self.ex = self.owned = cf.ProcessPoolExecutor(self.workers,
                                                          mp_context=mp.get_context("spawn"))
        elif engine == "dask" or _is_dask_client(engine):
            self.kind = "dask"
            self._dask(payload, engine, scheduler)
        else:                                   # an Executor (check_engine)
            self.kind = "executor"
            self.ex = engine
            # the Executor API has no public worker count: the standard pools keep it in
            # _max_workers; any other executor gets `workers` or the default
            if isinstance(engine, cf.ThreadPoolExecutor):
                self.stop = threading.Event()
            else:
                self.blob = _dumps((task, payload), what)
            self.workers = workers or getattr(engine, "_max_workers", self.workers)
        self.spec = self.payload = payload

    def _dask(self, payload, engine, scheduler):
        try:
            import distributed
        except ImportError:
            raise ValueError("engine 'dask' needs dask.distributed: pip install "
                             "'workbench[cluster]'") from None
        if isinstance(engine, str):
            if scheduler is None:
                cluster = distributed.LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                                   processes=True, dashboard_address=None)
                self.client = distributed.Client(cluster)
                self.owned = (self.client, cluster)
            else:
                self.client = distributed.Client(scheduler)
                self.owned = (self.client,)
        else:
            self.client = engine
        n = len(self.client.scheduler_info().get("workers", {}))
        self.workers = n or self.workers
        self.spec_future = self.client.scatter(payload, broadcast=True, hash=False)
        self.as_completed = distributed.as_completed

    # -------------------------------------------------------------- run
    def results(self, chunks):
        """Yield (position of the chunk in `chunks`, its list of results) as each finishes."""
        if self.kind == "serial":
            for k, c in enumerate(chunks):
                yield k, self.task(self.payload, c)
            return
        limit = IN_FLIGHT * self.workers
        todo = enumerate(chunks)
        if self.kind == "dask":
            yield from self._dask_results(todo, limit)
            return
        self.pending = {}

        def submit(k, c):
            if self.stop is not None:
                f = self.ex.submit(self.task, self.payload, c, self.stop)
            else:
                f = self.ex.submit(_chunk_from_blob, self.blob, c)
            self.pending[f] = k

        for k, c in todo:
            submit(k, c)
            if len(self.pending) >= limit:
                break
        while self.pending:
            done, _ = cf.wait(self.pending, return_when=cf.FIRST_COMPLETED)
            for f in done:
                k = self.pending.pop(f)
                yield k, f.result()
                nxt = next(todo, None)
                if nxt is not None:
                    submit(*nxt)

    def _dask_results(self, todo, limit):
        sub = self.client.submit
        where = {}

        def submit(k, c):
            f = sub(self.task, self.spec_future, c, pure=False)
            where[f.key] = k
            self.pending.append(f)
            return f

        self.pending = []
        first = [submit(k, c) for _, (k, c) in zip(range(limit), todo)]   # range first: no
        ac = self.as_completed(first)                                     # chunk lost
        for f in ac:
            out = f.result()
            k = where.pop(f.key)
            f.release()
            nxt = next(todo, None)
            if nxt is not None:
                ac.add(submit(*nxt))
            yield k, out
        self.pending = []

    def cancel(self):
        """Stop everything not done (after an exception in the main thread)."""
        if self.stop is not None:
            self.stop.set()
        if self.kind == "dask":
            try:
                self.client.cancel([f for f in getattr(self, "pending", []) if not f.done()])
            except Exception:      # the cluster may already be gone
                pass
        elif self.kind in ("threads", "processes", "executor"):
            for f in getattr(self, "pending", ()):
                f.cancel()
            if self.kind == "processes":
                _terminate(self.ex)

    def close(self):
        if self.kind == "threads":
            self.ex.shutdown(wait=True, cancel_futures=True)
        elif self.kind == "processes":
            self.ex.shutdown(wait=True, cancel_futures=True)
        elif self.kind == "dask" and self.owned:
            for obj in self.owned:
                obj.close()


def _terminate(ex):
    """Terminate the worker processes of a ProcessPoolExecutor (which has no public way to
    before Python 3.14's terminate_workers), then shut it down: its manager thread sees the
    workers gone and reaps them (joining them here as well would race with it)."""
    for p in list((getattr(ex, "_processes", None) or {}).values()):
        if p.is_alive():
            p.terminate()
    ex.shutdown(wait=True, cancel_futures=True)


def per_run_chunk(spec, indices, stop=None) -> list:
    """:func:`~workbench.ensemble.outputs.run_chunk` with one :func:`workbench.simulate` per
    run (no batch): the same rows, the way earlier versions computed them."""
    return run_chunk(spec, indices, stop, batch=False)


def execute(spec, sink, engine="local", workers=None, chunk=None, scheduler=None,
            on_chunk=None, batch: bool = True) -> dict:
    """Run every run of `spec` on `engine`, handing each result to `sink` as it arrives;
    returns the engine's name, workers and chunk size.

    `on_chunk(n_done)` is called in this thread after each chunk (the progress bar); an
    exception from it (a KeyboardInterrupt) cancels the ensemble like Ctrl-C does. `batch`
    False computes each run with its own :func:`workbench.simulate` (the same frame).
    """
    pool = _Pool(spec, engine, workers, scheduler, task=run_chunk if batch else per_run_chunk)
    try:
        size = chunk_size(spec, pool.workers, pool.kind) if chunk is None else \
            integer("chunk_size", chunk, minimum=1)
        done = 0
        for _, results in pool.results(_chunks(spec.n_runs, size)):
            for r in results:
                sink(r)
            done += len(results)
            if on_chunk is not None:
                on_chunk(done)
    except BaseException:
        pool.cancel()
        pool.close()
        raise
    pool.close()
    return dict(engine=pool.kind, workers=pool.workers, chunk_size=size)


class Batches:
    """An engine held open for several batches of work: the ensemble engines' machinery
    (chunks, bounded window, cancel, order restored) for a task other than an ensemble's runs.

    Parameters
    ----------
    task : callable
        ``task(payload, items, stop=None) -> list``: one result per item of the list `items`,
        in order (stopping early, between items, once the event `stop` is set). A module-level
        function (process and Dask engines import it by name).
    payload : object
        What every call gets (sent to the workers once: pickled with cloudpickle when it is
        installed for processes, scattered for Dask).
    engine, workers, scheduler
        As for :func:`~workbench.ensemble.run_ensemble`: ``"local"``, ``"serial"``,
        ``"threads"``, ``"processes"``, ``"dask"``, an Executor or a Dask client (used as it is,
        not shut down).
    item_seconds : float
        The expected wall time of one item [s], for the chunk size (:func:`chunk_size`'s rule).
    what : str
        What the payload is, for the error when it cannot be pickled.

    Use it as a context manager (``close`` stops what it started; an exception cancels the
    work in flight). ``info`` says the engine's kind and workers, ``chunks`` the chunk sizes
    used, ``items`` the items mapped.

    Examples
    --------
    >>> from workbench.ensemble.engines import Batches
    >>> with Batches(_demo_task, 10, engine="threads", workers=2) as b:
    ...     b.map([1, 2, 3]), b.map(range(5)), b.items
    ([11, 12, 13], [10, 11, 12, 13, 14], 8)
    """

    def __init__(self, task, payload, engine="local", workers=None, scheduler=None,
                 item_seconds: float = 0.05, what: str = "the payload"):
        if not callable(task):
            raise TypeError(f"task must be callable task(payload, items, stop=None), got "
                            f"{type(task).__name__}")
        self.item_seconds = float(item_seconds)
        self.pool = _Pool(payload, engine, workers, scheduler, task=task, what=what)
        self.info = dict(engine=self.pool.kind, workers=self.pool.workers)
        self.chunks: list = []
        self.items = 0
        self.closed = False

    def map(self, items) -> list:
        """``task`` over `items` in chunks on the engine; the results in the items' order."""
        if self.closed:
            raise ValueError("this Batches is closed")
        items = list(items)
        if not items:
            return []
        size = _size(len(items), self.item_seconds, self.pool.workers, self.pool.kind)
        chunks = [items[i:i + size] for i in range(0, len(items), size)]
        out = [None] * len(chunks)
        try:
            for k, res in self.pool.results(chunks):
                if len(res) != len(chunks[k]):
                    raise RuntimeError(f"the task returned {len(res)} results for "
                                       f"{len(chunks[k])} items")
                out[k] = res
        except BaseException:
            self.pool.cancel()
            self.close()
            raise
        self.chunks.append(size)
        self.items += len(items)
        return [r for res in out for r in res]

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.pool.close()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None and not self.closed:
            self.pool.cancel()
        self.close()
        return False


def _demo_task(payload, items, stop=None):
    """The doctest's task: payload + item."""
    return [payload + i for i in items]
