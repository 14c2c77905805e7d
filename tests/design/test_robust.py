"""Robust tuning over an ensemble of rigs: the objectives, the candidates x rigs ensemble,
reproducible for a seed on two engines, and bad input."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import workbench as wb
from workbench.design import robust, tune
from workbench.ensemble import Cases

BOUNDS = [(2.5, 3.3), (0.0, 2.0), (-1.0, 0.5)]


def factory(x, params):
    return wb.PositionalPID(10 ** x[0], 10 ** x[1], 10 ** x[2], 0.02)


def _rigs(n=3, **kw):
    return robust.spread(n=n, t_end=4.0, **kw)


def test_objectives_by_hand():
    df = pd.DataFrame({"status": ["ok", "ok", "ok", "failed"],
                       "rel_ok": [1.0, 0.0, 1.0, 1.0],
                       "x": [1.0, 3.0, 2.0, 0.5]})
    assert robust.share_failing("rel_ok")(df) == 0.5         # one 0, one failed run
    assert robust.worst("x")(df) == math.inf                 # a failed run is the worst
    ok = df[df.status == "ok"]
    assert robust.quantile("x", 0.5)(ok) == 2.0               # 'higher': a sample, not a mean
    assert robust.worst("x")(ok) == 3.0
    both = robust.combined((1.0, robust.share_failing("rel_ok")), (0.1, robust.worst("x")))
    assert both(ok) == pytest.approx(1 / 3 + 0.3)
    with pytest.raises(ValueError, match="needs the column 'rel_max_abs_error_after_m'"):
        robust.default_objective()(df)


def test_sine_and_corner_cases():
    sc = robust.sine_cases()
    assert sc.labels == ["sine, friction 1x", "sine, friction 1.3x"]
    assert sc.run(1).params["Fsfmax"] == pytest.approx(1.3 * wb.ServoParams().Fsfmax)
    cc = robust.corner_cases()
    assert cc.n_runs == 15 and cc.labels[:3] == ["nominal", "friction 0.7x", "friction 1.5x"]
    assert cc.run(cc.labels.index("all")).model.friction == "lugre"
    with pytest.raises(ValueError, match="options must be among"):
        robust.corner_cases(options=["lugr"])


def test_spread_and_option_cases():
    mc = robust.spread(n=50, seed=3)
    p = wb.ServoParams.consistent()
    runs = [mc.run(i).params for i in range(50)]
    for k in ("Fsfmax", "beta", "mass", "Ps", "C"):
        lo, hi = robust.SPREAD[k]
        assert all(lo <= r[k] <= hi for r in runs)
    assert robust.SPREAD["Ps"][0] == pytest.approx(p.Pe + 0.8 * (p.Ps - p.Pe))
    assert all(0.70 * r["Fsfmax"] <= r["Fdf"] <= 0.95 * r["Fsfmax"] for r in runs)
    cs = robust.option_cases()
    assert cs.labels[0] == "base" and set(cs.labels[1:]) == set(robust.OPTIONS)
    lugre = cs.run(cs.labels.index("lugre"))
    assert lugre.model.friction == "lugre" and lugre.nsub > 3
    with pytest.raises(ValueError, match="labels must be among"):
        robust.option_cases(labels=["spoool"])


def test_candidate_runs_share_each_rig_s_seed():
    over = _rigs(sensors=wb.Sensors.noisy())
    X = np.array([[2.8, 1.0, -0.5], [3.0, 1.5, 0.0]])
    spec = robust.CandidateRuns(over, factory, X, wb.ServoParams.consistent())
    assert spec.n_runs == 6 and spec.dims[0] == "candidate"
    run = spec.run(4)                                  # candidate 1, rig 1
    assert run.inputs["candidate"] == 1 and run.params == over.run(1).params
    assert spec.seed_sequence(4).spawn_key == over.seed_sequence(1).spawn_key
    c = spec.make_controller(run)
    assert c.kp == pytest.approx(10 ** 3.0)


@pytest.fixture(scope="module")
def serial_result():
    return tune(factory, BOUNDS, over=_rigs(), seed=3, maxiter=2, popsize=3,
                objective=robust.combined((1.0, robust.share_failing("rel_ok")),
                                          (1.0, robust.quantile("iae_m_s", 0.9))),
                engine="serial")


def test_robust_tune_is_reproducible_on_two_engines(serial_result):
    a = serial_result
    b = tune(factory, BOUNDS, over=_rigs(), seed=3, maxiter=2, popsize=3,
             objective=robust.combined((1.0, robust.share_failing("rel_ok")),
                                       (1.0, robust.quantile("iae_m_s", 0.9))),
             engine="threads", workers=2)
    assert np.array_equal(a.x, b.x) and a.cost == b.cost          # bit for bit
    assert (a.evaluations, a.simulations, a.rejected) == (b.evaluations, b.simulations,
                                                          b.rejected)
    assert a.engine["engine"] == "serial" and b.engine["engine"] == "threads"
    assert a.runs == a.simulations * 3                             # every candidate, 3 rigs
    assert a.settings["over"]["n_runs"] == 3 and "combined" in a.settings["objective"]
    assert "(3 rigs each)" in a.summary()
    c = tune(factory, BOUNDS, over=_rigs(), seed=4, maxiter=2, popsize=3, engine="serial",
             objective=robust.quantile("iae_m_s", 0.9))
    assert not np.array_equal(a.x, c.x)


def test_robust_tune_cost_is_the_objective_of_the_best_candidate_s_ensemble(serial_result):
    """Re-running the best candidate on the rigs gives its cost again."""
    over = _rigs()
    obj = robust.combined((1.0, robust.share_failing("rel_ok")),
                          (1.0, robust.quantile("iae_m_s", 0.9)))
    cost = robust.evaluate(over, factory, serial_result.x[None, :],
                           wb.ServoParams.consistent(), obj, engine="serial")
    assert cost == [serial_result.cost]


def test_several_specifications_add_their_objectives():
    """over= a pulse's rigs and a sine's, one objective each: the cost is the sum of the
    two ensembles' objectives of the best candidate."""
    pulse, sine = _rigs(n=2), robust.sine_cases(frictions=(1.0,))
    obj = [robust.quantile("iae_m_s", 1.0), robust.worst("sine_max_abs_error_p2_m")]
    r = tune(factory, BOUNDS, over=[pulse, sine], objective=obj, seed=2, maxiter=1, popsize=2,
             engine="serial")
    parts = [robust.evaluate(o, factory, r.x[None, :], wb.ServoParams.consistent(), f,
                             engine="serial")[0] for o, f in zip((pulse, sine), obj)]
    assert r.cost == pytest.approx(sum(parts), rel=1e-12)
    assert r.settings["over"]["n_runs"] == 3 and "cases" in r.settings["over"]["kind"]
    with pytest.raises(ValueError, match="one per specification"):
        tune(factory, BOUNDS, over=[pulse, sine], objective=obj[:1], maxiter=1, popsize=1)


@pytest.mark.slow
def test_robust_tune_is_reproducible_on_processes(serial_result):
    b = tune(factory, BOUNDS, over=_rigs(), seed=3, maxiter=2, popsize=3,
             objective=robust.combined((1.0, robust.share_failing("rel_ok")),
                                       (1.0, robust.quantile("iae_m_s", 0.9))),
             engine="processes", workers=2)
    assert np.array_equal(serial_result.x, b.x) and serial_result.cost == b.cost


RIG = Cases(wb.IncrementalPID.table4, [{}], t_end=1.0)        # one rig, for bad input


@pytest.mark.bad_input
@pytest.mark.parametrize("kw, exc, match", [
    (dict(over="rigs"), TypeError, "over must be a MonteCarlo, Cases or Grid"),
    (dict(over=RIG, cases=[]), ValueError, "give cases or over, not both"),
    (dict(over=RIG, engine=lambda cost, X: [0.0] * len(X)), TypeError,
     "engine must be an engine name"),
    (dict(over=RIG, objective=3), TypeError, "objective must be callable"),
])
def test_robust_tune_bad_input(kw, exc, match):
    with pytest.raises(exc, match=match):
        tune(factory, BOUNDS, maxiter=1, popsize=1, **kw)


def test_quantile_bad_input():
    with pytest.raises(ValueError, match="q must be"):
        robust.quantile("x", 1.5)
    with pytest.raises(TypeError, match="combined takes"):
        robust.combined((1.0, 2.0))
