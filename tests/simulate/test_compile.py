"""What a run compiles (issue 19, item 13): a plain simulate compiles its loop and the plant's
pieces it needs, not the batch loop; a second controller compiles only its own loop and
reuses the plant's pieces; the line printed before a first compile counts only what is not
compiled yet. Checked on numba's dispatchers (their signatures and cache counters), never on
wall time (the benchmark times it: ``analysis._bench_batch.cold_compile``)."""
from __future__ import annotations

import numba
import numpy as np
import workbench as wb
from workbench.controllers.base import guard_kernel
from workbench.simulate import loop

PLANT_PIECES = ("side_consts", "rk4", "advance", "march", "classify", "triggered", "gfun")


def _compiles(kern):
    """(signatures, numba's count of compiles by signature) of each plant piece of the model
    numerics `kern`. A piece whose caller was loaded from the disk cache may never have been
    touched (no signature): the caller's machine code contains it."""
    out = {}
    for name in PLANT_PIECES:
        d = getattr(kern, name)
        out[name] = (list(d.signatures), dict(d.stats.cache_misses))
    out["rhs"] = (list(kern.model.rhs.signatures), dict(kern.model.rhs.stats.cache_misses))
    return out


@numba.njit
def _p_kernel(cp, cs, r, meas, rec):
    rec[0] = r - meas[0]
    return cs[0] + cp[0] * rec[0]


class _P(wb.CompiledController):
    kernel = staticmethod(_p_kernel)
    param_names = ("kp",)
    state_names = ("u0",)
    internals = ("e",)

    def pack(self, u0, Ts):
        return np.array([300.0]), np.array([u0])


def test_a_second_controller_compiles_only_its_loop_on_the_plants_pieces():
    plant = wb.Plant()
    kern = plant.kernels
    wb.simulate(plant, wb.IncrementalPID.table4(), wb.reference.step(0.01), 0.05)
    before = _compiles(kern)
    second = wb.PositionalPID(kp=200.0, ki=0.0, kd=5.0, tf=0.005)
    wb.simulate(plant, second, wb.reference.step(0.01), 0.05)
    wb.simulate(plant, _P(), wb.reference.step(0.01), 0.05)    # a user's: always compiled
    after = _compiles(kern)
    for name, (sigs, misses) in after.items():
        assert misses == before[name][1], name     # no piece of the plant compiled again
        assert len(sigs) <= 1, name                # one specialisation of each piece
    assert len(loop.compiled_loop(kern, second.kernel).signatures) == 1
    assert len(loop._specialised(kern, guard_kernel(_P.kernel, "_P")).run.signatures) == 1


@numba.njit
def _q_kernel(cp, cs, r, meas, rec):
    rec[0] = r - meas[0]
    return cs[0] + cp[0] * rec[0]


class _Q(_P):
    """A user's controller of its own (its loop is this test's alone: no other test has
    compiled it in this process)."""
    kernel = staticmethod(_q_kernel)


def test_a_simulate_after_a_batch_reuses_the_loop_the_batch_compiled():
    """The batch loop calls the simulator loop with the argument types a plain simulate
    passes (k0 and every as int64 values: with the literals 0 and 1 numba compiled the loop
    a second time for the first simulate after a batch)."""
    from workbench.ensemble import Cases
    from workbench.ensemble.outputs import run_chunk
    plant = wb.Plant()
    spec = Cases(_Q, [{}, {}], reference=wb.reference.step(0.01), t_end=0.05)
    assert [r[1] for r in run_chunk(spec, range(2), batch=True)] == ["ok", "ok"]
    wb.simulate(plant, _Q(), wb.reference.step(0.01), 0.05)
    ns = loop._specialised(plant.kernels, guard_kernel(_Q.kernel, "_Q"))
    assert len(ns.run_batch.signatures) == 1
    assert len(ns.run.signatures) == 1, ns.run.signatures


def test_a_plain_simulate_does_not_compile_the_batch_loop():
    plant = wb.Plant()
    wb.simulate(plant, _P(), wb.reference.step(0.01), 0.05)
    ns = loop._specialised(plant.kernels, guard_kernel(_P.kernel, "_P"))
    assert len(ns.run.signatures) == 1
    assert ns.run_batch.signatures == []        # compiled only when a batch runs


def test_the_compile_notice_counts_what_is_not_compiled(monkeypatch, capsys):
    kern = wb.Plant().kernels
    wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.step(0.01), 0.05)
    assert loop.plant_compile_s(kern, probe=True) == 0.0
    monkeypatch.delenv("WORKBENCH_QUIET", raising=False)
    loop.announce_plant(kern, probe=True)             # all compiled: silent
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(loop, "_ready", lambda fn: False)
    cs = loop.COMPILE_S
    assert loop.plant_compile_s(kern) == cs["plant"]
    assert loop.plant_compile_s(kern, probe=True) == cs["plant"] + cs["probe"]
    from workbench import _jit
    monkeypatch.setattr(_jit, "_ANNOUNCED", set())
    loop.announce_plant(kern, probe=True)
    loop.announce_plant(kern, probe=True)             # once per process
    err = capsys.readouterr().err
    assert err.count("workbench: compiling the numerics of the base model (first use on this "
                     f"machine: about {cs['plant'] + cs['probe']:.0f} s on 2 cores") == 1
