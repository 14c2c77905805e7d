"""Model options in an ensemble: one for every run (``model=``) or one per case (the reserved
names ``model`` and ``nsub`` of a Cases entry), each run the same as a direct simulate."""
from __future__ import annotations

import numpy as np
import pytest

import workbench as wb
from workbench.ensemble import Cases, MonteCarlo, Uniform


def _pid():
    return wb.IncrementalPID(30.0, 1e-5, 1e-4)


def test_cases_carry_their_model_and_substeps():
    ref = wb.reference.step(0.01)
    spec = Cases(_pid, [{}, {"model": {"spool": True}}, {"model": wb.ModelOptions(
        friction="lugre"), "nsub": 5}], labels=["base", "spool", "lugre"], reference=ref,
        t_end=0.3)
    df = wb.run_ensemble(spec, engine="serial").frame
    assert df["model"].tolist() == ["base", "spool", "lugre"]
    assert np.isnan(df["nsub"][0]) and np.isnan(df["nsub"][1]) and df["nsub"][2] == 5
    for i, (opts, nsub) in enumerate([(None, None), ({"spool": True}, None),
                                      ({"friction": "lugre"}, 5)]):
        plant = wb.Plant(wb.ServoParams(), opts)
        op = plant.operating_point(0.0)
        res = wb.simulate(plant, _pid(), ref, 0.3, x0=op.x, u0=op.u, nsub=nsub)
        # the ensemble runs exactly what simulate runs (None: both take the accuracy
        # budget's substeps): the same numbers, bit for bit
        assert df["iae_m_s"][i] == wb.metrics.iae(res.t, res.e)
    assert spec.as_dict()["cases"][2] == {"model": wb.ModelOptions(friction="lugre").as_dict(),
                                          "nsub": 5}


def test_a_model_for_every_run_is_recorded_and_runs():
    draws = {"mass": Uniform(0.4, 0.6)}
    base = MonteCarlo(_pid, draws, n=2, t_end=0.1)
    spool = MonteCarlo(_pid, draws, n=2, t_end=0.1, model={"spool": True})
    assert base.as_dict()["model"] == wb.ModelOptions().as_dict()   # the paper's model
    assert spool.as_dict()["model"]["spool"] is True
    a = wb.run_ensemble(base, engine="serial").frame
    b = wb.run_ensemble(spool, engine="serial").frame
    assert not np.array_equal(a["iae_m_s"].to_numpy(), b["iae_m_s"].to_numpy())


@pytest.mark.bad_input
@pytest.mark.parametrize("case, exc, match", [
    ({"model": {"spoool": True}}, TypeError, r"cases\[0\]\['model'\]: unknown model option"),
    ({"model": 3}, TypeError, r"cases\[0\]\['model'\]: model must be a ModelOptions"),
    ({"nsub": 0}, ValueError, r"cases\[0\]\['nsub'\] must be an integer >= 1"),
])
def test_bad_case_model_or_nsub(case, exc, match):
    with pytest.raises(exc, match=match):
        Cases(_pid, [case])
