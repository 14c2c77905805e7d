"""The closed loop with the exported C controller in place of the built-in one reproduces the
run: wb.simulate drives the C step (loaded with ctypes) around the workbench's own plant."""
from __future__ import annotations

import numpy as np
import pytest

import workbench as wb

from .conftest import BUILTIN, requires_cc

#: Positions equal to this [m] over the 40 s pulse (the issue's bound); the commands are
#: equal bit for bit, and so is the plant, so the expectation is exactly equal positions.
Y_TOL = 1e-9


@requires_cc
@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTIN)
def test_closed_loop_with_the_c_controller_reproduces_the_pulse_run(name, compiled_controllers,
                                                                    recorded_runs):
    _, c = compiled_controllers[name]
    res, _ = recorded_runs[name]
    run = wb.simulate(wb.Plant(), c, wb.reference.pulse(), 40.0)
    assert np.max(np.abs(run.y - res.y)) <= Y_TOL
    np.testing.assert_array_equal(run.y, res.y)
    np.testing.assert_array_equal(run.u, res.u)


@requires_cc
def test_closed_loop_with_the_c_controller_over_two_seconds(compiled_controllers,
                                                            recorded_runs):
    """The fast suite's version: the Table 4 PID and the force cascade, first 2 s."""
    for name in ("pid", "cascade"):
        _, c = compiled_controllers[name]
        res, _ = recorded_runs[name]
        run = wb.simulate(wb.Plant(), c, wb.reference.pulse(), 2.0)
        np.testing.assert_array_equal(run.y, res.y[:run.t.size])


@requires_cc
@pytest.mark.bad_input
def test_a_c_controller_run_at_another_sample_time_is_refused(compiled_controllers):
    _, c = compiled_controllers["pid"]
    with pytest.raises(ValueError, match="exported for Ts = 0.001 s"):
        wb.simulate(wb.Plant(), c, wb.reference.pulse(), 1.0, Ts=2e-3)
