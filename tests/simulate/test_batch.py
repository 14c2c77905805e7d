"""The batch path (workbench.simulate.batch, the ensembles' run_chunk): many runs in one compiled
call give the same rows, bit for bit, as one wb.simulate per run reduced the same way (issue 21,
item 1)."""
import copy
import math

import numba
import numpy as np
import pytest

import workbench as wb
from workbench.ensemble import Cases, MonteCarlo, Outputs, Uniform
from workbench.ensemble.outputs import run_chunk

P0 = wb.ServoParams.consistent()
CASCADE = wb.ForceCascade.tuned(params=P0)


def cascade():
    return copy.copy(CASCADE)


@numba.njit
def _user_p(cp, cs, r, meas, rec):
    e = r - meas[0]
    rec[0] = e
    return cs[0] + cp[0] * e


class UserP(wb.CompiledController):
    kernel = staticmethod(_user_p)
    param_names = ("kp",)
    state_names = ("u0",)
    internals = ("e",)

    def pack(self, u0, Ts):
        return np.array([300.0]), np.array([u0])


def _same_rows(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x[:3] == y[:3], (x[:3], y[:3])
        assert x[3].keys() == y[3].keys()
        for k in x[3]:
            v, w = x[3][k], y[3][k]
            assert (math.isnan(v) and math.isnan(w)) or v == w, (k, v, w)   # bit for bit


DRAWS = {"mass": Uniform(0.3, 1.5), "Fsfmax": Uniform(0.7 * P0.Fsfmax, 1.5 * P0.Fsfmax),
         "C": Uniform(0.85 * P0.C, 1.15 * P0.C)}


@pytest.mark.parametrize("factory, ref, kw", [
    (cascade, wb.reference.pulse, dict(t_end=14.0)),
    (wb.IncrementalPID.table4, wb.reference.pulse, dict(t_end=14.0, nsub=2)),
    (wb.RBFTunedPID.table5, wb.reference.pulse, dict(t_end=6.0)),
    pytest.param(UserP, wb.reference.sine, dict(t_end=6.0), marks=pytest.mark.slow),
    (cascade, wb.reference.pulse, dict(t_end=4.0, sensors=wb.Sensors.rig(seed=0))),
    pytest.param(cascade, wb.reference.pulse, dict(t_end=4.0, model={"friction": "stribeck"}),
                 marks=pytest.mark.slow),
], ids=["cascade", "pid-nsub2", "rbf", "user-kernel-sine", "rig-sensors", "stribeck"])
def test_a_batch_gives_the_rows_of_one_simulate_per_run(factory, ref, kw):
    spec = MonteCarlo(factory, DRAWS, n=6, seed=3, reference=ref,
                      outputs=Outputs(bands=(1e-3, 5e-5), per_edge=True), **kw)
    batched = run_chunk(spec, range(6), batch=True)
    _same_rows(batched, run_chunk(spec, range(6), batch=False))
    assert {r[1] for r in batched} <= {"ok", "bad_input"} and batched[0][1] == "ok"


def test_a_failed_run_in_a_batch_reports_what_simulate_says():
    """A command that diverges (a learning rate far too large) stops the run with the same
    one-line message on both paths; the other runs of the batch are unaffected."""
    def rbf(**kw):
        return wb.RBFTunedPID.table5(**kw)
    spec = Cases(rbf, [{}, {"lr": 1e6}, {}], reference=wb.reference.step(0.05), t_end=5.0)
    batched = run_chunk(spec, range(3), batch=True)
    _same_rows(batched, run_chunk(spec, range(3), batch=False))
    assert [r[1] for r in batched] == ["ok", "failed", "ok"]
    assert batched[1][2].startswith("simulation stopped at t = ")


def test_an_ensemble_on_every_local_engine_equals_the_per_run_path():
    spec = MonteCarlo(cascade, DRAWS, n=8, seed=5, t_end=8.0)
    per_run = wb.run_ensemble(spec, engine="serial").frame
    for engine in ("threads", "processes"):
        frame = wb.run_ensemble(spec, engine=engine, chunk_size=3).frame
        assert frame.equals(per_run), engine
    ref = run_chunk(spec, range(8), batch=False)
    for i, row in enumerate(ref):
        assert per_run.iloc[i]["status"] == row[1]
        if row[1] == "ok":
            assert per_run.iloc[i]["iae_m_s"] == row[3]["iae_m_s"]


def test_equal_reference_samples_share_one_compiled_call():
    """Jobs whose reference arrays are equal but distinct objects (each run prepared its own
    copy) are grouped into one call; a different reference starts another group."""
    from workbench.simulate import batch
    from workbench.simulate.run import prepare
    calls = []
    real = batch._run_group

    def spy(group, *a):
        calls.append(len(group))
        return real(group, *a)

    plant = wb.Plant(P0)
    jobs = [prepare(plant, cascade(), wb.reference.step(s), t_end=1.0)
            for s in (0.05, 0.05, 0.05, 0.02)]
    assert jobs[0].r is not jobs[1].r
    outs = Outputs(bands=(1e-3,))
    try:
        batch._run_group = spy
        got = batch.run_jobs(jobs, outs)
    finally:
        batch._run_group = real
    assert sorted(calls) == [1, 3]
    assert len(got) == 4 and all(o is not None for o in got)
