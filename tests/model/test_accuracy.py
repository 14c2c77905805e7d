"""The accuracy budget (workbench.model.accuracy): the substeps it picks keep a run within
the budget of the same run with ten times as many substeps, over random parameter sets within
the documented ranges and over the ensembles study's spread (issue 21, item 2)."""
import math

import numpy as np
import pytest

import workbench as wb
from workbench.errors import OperatingPointError, SimulationError
from workbench.model.accuracy import MAX_NSUB, SAFETY, probe_error, substeps

from .test_operating import draw_params


def test_the_nominal_rig_needs_one_substep_at_a_micrometre_and_more_for_tighter_budgets():
    plant = wb.Plant()
    ks = [substeps(plant, 1e-3, a) for a in (1e-6, 1e-8, 1e-10)]
    assert ks[0] == 1 and ks[0] <= ks[1] <= ks[2] and ks[2] > 1
    est, vmax = probe_error(plant, 1e-3, ks[1])
    assert SAFETY * est <= 1e-8 and 0.1 < vmax < 1.0          # [m], [m/s]: a real motion


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_each_budget_holds_against_a_ten_times_finer_run_on_random_parameter_sets(seed):
    """Seeded sets drawn within the documented ranges (tests/model/test_operating.py), a 0.5 s
    step under a P controller scaled to the stroke: |y - y_fine| <= budget at every sample,
    with y_fine the run with 10x the substeps, except where the two runs locate different
    numbers of friction-mode switches: there a grazing switch (a re-stick or a stop reached
    or not by a hair) went the other way: the runs then part by a macroscopic amount at any
    step (seed 2 has one such set), which the budget cannot bound; those are counted and must
    stay rare. Rigs whose probe cannot meet a budget within MAX_NSUB are refused."""
    rng = np.random.default_rng(seed)
    checked, flipped = 0, 0
    for _ in range(20):
        p = draw_params(rng)
        try:
            op = wb.operating_point(p, 0.0)
        except OperatingPointError:
            continue
        plant = wb.Plant(p)
        ref = wb.reference.step(0.1 * p.y_max, t0=0.1)
        ctrl = wb.IncrementalPID(1.0 / p.y_max, 0.0, 0.0)
        for acc in (1e-6, 1e-8):
            try:
                k = substeps(plant, 1e-3, acc, op.x)
            except ValueError as exc:
                assert f"cannot be met with up to {MAX_NSUB} substeps" in str(exc)
                continue
            try:
                a = wb.simulate(plant, ctrl, ref, 0.5, x0=op.x, u0=op.u, nsub=k)
                b = wb.simulate(plant, ctrl, ref, 0.5, x0=op.x, u0=op.u, nsub=10 * k)
            except SimulationError:
                continue
            checked += 1
            if float(np.max(np.abs(a.y - b.y))) > acc:
                assert a.events.sum() != b.events.sum(), (p, acc, k)   # a switch flipped
                flipped += 1
    assert checked >= 16 and flipped <= 0.1 * checked, (checked, flipped)


@pytest.mark.bad_input
def test_a_rig_no_substep_count_can_meet_is_refused_saying_what_the_probe_found():
    """A microgram slider: its pneumatic resonance needs a step far below Ts / MAX_NSUB."""
    plant = wb.Plant(wb.ServoParams.consistent().replace(mass=1e-6))
    with pytest.raises(ValueError, match=r"accuracy = 1e-06 m cannot be met with up to 1000 "
                                         r"substeps per sample at Ts = 0.001 s"):
        substeps(plant, 1e-3, 1e-6)


#: Located friction-mode switches of a 40 s run above which it creeps in a stick-slip cycle.
CHATTER = 5000


@pytest.mark.slow
def test_the_micrometre_budget_holds_over_the_ensembles_spread_except_in_a_stick_slip_cycle():
    """The 40 s pulse under the Table 4 PID on draws of the ensembles study's spread (C,
    friction, mass, supply): within 1e-6 m of the run with 10x the substeps, unless the run
    creeps in a stick-slip cycle (thousands of located switches: the instant re-stick of the
    zero band chatters while the pressure force hovers at Fsfmax). Such a run is sensitive to
    any change, and no step converges it: 5 and 40 substeps still differ by more than the
    budget there, while a run that does not chatter agrees to 1e-9 m (the module notes)."""
    p0 = wb.ServoParams.consistent()
    rng = np.random.default_rng(7)
    smooth, chatter = 0, 0
    for _ in range(6):
        fs = p0.Fsfmax * rng.uniform(0.7, 1.5)
        p = p0.replace(C=p0.C * rng.uniform(0.85, 1.15), Fsfmax=fs,
                       Fdf=fs * rng.uniform(0.7, 0.95), mass=rng.uniform(0.3, 1.5),
                       Ps=p0.Pe + rng.uniform(0.4e6, 0.55e6))
        plant = wb.Plant(p)
        k = substeps(plant, 1e-3, 1e-6)

        def run(nsub):
            return wb.simulate(plant, wb.IncrementalPID.table4(), wb.reference.pulse(), 40.0,
                               nsub=nsub)
        fine = run(10 * k)
        if int(fine.events.sum()) > CHATTER:
            chatter += 1
            assert np.max(np.abs(run(5 * k).y - run(40 * k).y)) > 1e-6
            continue
        smooth += 1
        assert float(np.max(np.abs(run(k).y - fine.y))) <= 1e-6
        assert float(np.max(np.abs(run(5 * k).y - run(40 * k).y))) <= 1e-9
    assert smooth >= 3 and chatter >= 1, (smooth, chatter)


def test_simulate_with_a_budget_records_it_and_the_substeps_it_chose():
    res = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.step(0.01), 0.2,
                      accuracy=1e-8)
    assert res.meta["accuracy"] == 1e-8 and res.meta["nsub"] == substeps(wb.Plant(), 1e-3, 1e-8)
    same = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.step(0.01), 0.2,
                       nsub=res.meta["nsub"])
    assert np.array_equal(res.y, same.y)


def test_a_model_option_takes_its_friction_laws_advice():
    """LuGre's bristles need more substeps for stability than the probe's error asks for."""
    plant = wb.Plant(model={"friction": "lugre"})
    _, vmax = probe_error(plant, 1e-3, 4)
    assert substeps(plant, 1e-3, 1e-6) >= plant.law.nsub_advice(plant.params, vmax, 1e-3) > 1


@pytest.mark.bad_input
@pytest.mark.parametrize("kw, exc, match", [
    (dict(accuracy=0.0), ValueError, r"accuracy must be > 0 m, got 0"),
    (dict(accuracy=-1e-6), ValueError, r"accuracy must be > 0 m"),
    (dict(accuracy="1e-6"), TypeError, r"accuracy"),
    (dict(accuracy=math.nan), ValueError, r"accuracy"),
    (dict(accuracy=1e-6, nsub=3), ValueError, r"give nsub or accuracy, not both"),
])
def test_bad_budgets_are_refused_naming_the_argument(kw, exc, match):
    with pytest.raises(exc, match=match):
        wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), 0.0, 0.01, **kw)


@pytest.mark.bad_input
def test_an_ensemble_refuses_nsub_with_a_budget():
    with pytest.raises(ValueError, match="give nsub or accuracy, not both"):
        wb.Grid(wb.IncrementalPID.table4, params={"mass": [0.5]}, nsub=3, accuracy=1e-6)
