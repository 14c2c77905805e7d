"""Many runs in one compiled call: the ensembles' batch path.

:func:`run_jobs` takes runs checked and packed by :func:`workbench.simulate.prepare` and runs
those of one compiled controller kernel, one model, one reference and one length together in
:func:`workbench.simulate.loop.run_batch`: each run is the loop of :func:`workbench.simulate`
(the same template, the same arithmetic), reduced to its metrics inside the compiled call by
:func:`workbench._metrics_compiled.reduce_run`, with no trace kept and the GIL released. A
run made with :func:`workbench.simulate` and reduced with
:func:`workbench.ensemble.outputs.reduce` gives the same numbers bit for bit
(``tests/simulate/test_batch.py``).

Examples
--------
>>> import workbench as wb
>>> from workbench.ensemble.outputs import Outputs, reduce, row_from
>>> p = wb.ServoParams.consistent()
>>> jobs = [prepare(p.replace(mass=m), wb.IncrementalPID.table4(), wb.reference.step(0.01),
...                 2.0) for m in (0.4, 0.6)]
>>> out = run_jobs(jobs, Outputs())
>>> [o.status for o in out]
['ok', 'ok']
>>> one = reduce(wb.simulate(p.replace(mass=0.6), wb.IncrementalPID.table4(),
...                          wb.reference.step(0.01), 2.0), Outputs())
>>> row_from(*out[1].arrays, Outputs()) == one
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._metrics_compiled import N_OVERALL, N_SEG
from ..controllers.base import N_MEAS, kernel_index_error
from ..metrics import segment_bounds
from ..model.plant import X_PA, X_PB
from .loop import OK, compiled_batch
from .run import Job, check_after_run, failure_text, prepare

__all__ = ["run_jobs", "Outcome", "prepare"]


@dataclass
class Outcome:
    """What one run of :func:`run_jobs` gave: ``status`` ("ok" or "failed"), the failure's
    ``message`` (one line, as :class:`~workbench.SimulationError` says it), the compiled
    reduction ``arrays`` (overall, seg, seg_bands) of an OK run, and the peak speed
    ``v_peak`` [m/s]."""

    status: str
    message: str = ""
    arrays: tuple | None = None
    v_peak: float = 0.0


def _key(job: Job, refs: dict):
    """What the jobs of one compiled call share: the model's numerics, the kernel, the array
    sizes, the run's length and sample time, ideal or noisy sensors, and the reference samples
    (the same array, or an equal one: `refs` numbers each distinct sample sequence once)."""
    r = np.ascontiguousarray(job.r)
    k = refs.setdefault((r.shape, r.dtype.str, r.tobytes()), len(refs))
    return (id(job.plant.kernels), id(job.kernel), job.cp.size, job.cs.size, len(job.names),
            job.n, job.Ts, job.sensors.ideal, k)


def run_jobs(jobs, outputs, bounds=None) -> list:
    """Run compiled jobs in batches (module notes): one :class:`Outcome` per job, in order.

    Parameters
    ----------
    jobs : list of Job
        Runs from :func:`prepare` with compiled controllers (``record_every`` 1).
    outputs : workbench.ensemble.Outputs
        The bands and steady-state fraction of the reduction.
    bounds : dict, optional
        ``id(r) -> segment bounds`` of the references, when known.
    """
    groups: dict = {}
    refs: dict = {}
    for i, job in enumerate(jobs):
        if not job.compiled or job.every != 1:
            raise ValueError("run_jobs runs compiled controllers with record_every = 1; "
                             f"job {i} is not one")
        groups.setdefault(_key(job, refs), []).append(i)
    out = [None] * len(jobs)
    bands = np.asarray(outputs.bands, dtype=float)
    for idx in groups.values():
        group = [jobs[i] for i in idx]
        r = group[0].r
        b = (bounds or {}).get(id(r))
        b = segment_bounds(r) if b is None else b
        for i, o in zip(idx, _run_group(group, b, bands, outputs.ss_fraction)):
            out[i] = o
    return out


def _run_group(group, bounds, bands, ss_fraction) -> list:
    j0 = group[0]
    kern, n, m = j0.plant.kernels, j0.n, len(group)
    nx, nrec, nseg = kern.model.NX, len(j0.names), bounds.size - 1
    CP = np.stack([j.cp for j in group])
    CS = np.stack([j.cs for j in group])
    P = np.stack([j.plant.p for j in group])
    X0 = np.stack([j.x0 for j in group])
    NSUB = np.array([j.nsub for j in group], dtype=np.int64)
    packs = [j.sensors.pack(j.Ts, j.x0[X_PA], j.x0[X_PB], j.params.Ps) for j in group]
    SP = np.stack([sp for sp, _ in packs])
    SS = np.stack([ss for _, ss in packs])
    if j0.sensors.ideal:
        NOISE = np.zeros((m, 0, N_MEAS))
    else:
        NOISE = np.stack([np.concatenate(j.noise_blocks()) for j in group])
    X, U, UR = np.zeros((n, nx)), np.zeros(n), np.zeros(n)
    M, E = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    REC, Z, e = np.zeros((n, nrec)), np.zeros((0, N_MEAS)), np.zeros(n)
    STATUS, DONE = np.zeros(m, dtype=np.int64), np.zeros(m, dtype=np.int64)
    XEND, VMAX = np.zeros((m, nx)), np.zeros(m)
    OVERALL, SEG = np.zeros((m, N_OVERALL)), np.zeros((m, nseg, N_SEG))
    SEGB = np.zeros((m, nseg, bands.size, 2))
    endstop = kern.model.MODE_NAMES.index("endstop")
    batch = compiled_batch(kern, j0.kernel, type(j0.controller).__name__)
    try:
        batch(CP, CS, P, X0, NSUB, SP, SS, NOISE, j0.r, j0.t, j0.Ts, bounds, bands, ss_fraction,
              endstop, X, U, UR, M, E, REC, Z, e, STATUS, DONE, XEND, VMAX, OVERALL, SEG, SEGB)
    except IndexError as exc:                  # only a user's kernel is bounds-checked
        raise kernel_index_error(type(j0.controller).__name__, exc, j0.cp, j0.cs,
                                 np.zeros(nrec)) from None
    out = []
    for i, j in enumerate(group):
        if STATUS[i] != OK:
            text, _, _ = failure_text(int(STATUS[i]), int(DONE[i]), XEND[i], j.params, j.Ts,
                                      j.nsub, j.controller, j.plant, float(j.x0[X_PA]))
            out.append(Outcome("failed", text, None, float(VMAX[i])))
            continue
        check_after_run(j.plant, float(VMAX[i]), j.Ts, j.nsub)
        out.append(Outcome("ok", "", (OVERALL[i].copy(), SEG[i].copy(), SEGB[i].copy()),
                           float(VMAX[i])))
    return out
