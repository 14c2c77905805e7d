"""The independent scipy integrator (workbench.model.scipy_check) agrees with the compiled
hybrid plant: the check of both integrators and of both copies of the friction guards."""
import numpy as np
import pytest

import workbench as wb
from workbench.model.scipy_check import run_scipy


@pytest.mark.parametrize("preset", ["consistent", "paper"])
def test_scipy_reference_agrees_with_the_compiled_loop(preset):
    """A 2.5 s pulse run (the first edge at 2 s, breakaway, band and slip) under the Table 4
    PID: DOP853 at rtol 1e-10 against RK4 with located switches agree to ~1e-9 m; 1e-7 m
    leaves room for the two event locations' different rounding."""
    p = wb.ServoParams.preset(preset)
    y_scipy = run_scipy(p, t_end=2.5)
    res = wb.simulate(wb.Plant(p), wb.IncrementalPID.table4(), wb.reference.pulse(), 2.5)
    assert np.max(np.abs(res.y - y_scipy)) < 1e-7
    assert np.ptp(res.y) > 1e-4                      # it moved: the check is not vacuous
