"""One loop analysis: the incremental PID has a linear part, and the PID loop functions of
workbench.linear and the frozen-gain analysis of every controller agree on it."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import workbench as wb
from workbench import linear
from workbench.controllers import LinearPart


def test_the_incremental_pid_is_a_linear_part():
    pid = wb.IncrementalPID.table4()
    assert isinstance(pid, LinearPart)
    Ac, Bc, Cc, Dc = pid.linear_part()
    C = linear.pid_ss(pid)
    assert np.array_equal(Ac, C.A) and np.array_equal(Cc, C.C[0])
    assert np.array_equal(-Bc[:, 0], C.B[:, 0]) and Dc[0] == -C.D[0, 0]


@pytest.mark.parametrize("gains", [wb.IncrementalPID.table4(), wb.IncrementalPID.table6(),
                                   wb.IncrementalPID(300.0, 0.0, 1500.0)],
                         ids=["table4", "table6", "pd"])
def test_the_pid_loop_functions_and_the_frozen_gain_analysis_agree(gains):
    """Margins of linear.margins (4000-point grid from 1e-4 rad/s, python-control's
    stability_margins) and of loop_analysis (2000 points from 1e-3 rad/s) agree to their
    grids' interpolation; the closed-loop poles are the same eigenvalues."""
    p = wb.ServoParams.consistent()
    lin = linear.linearize(p, wb.operating_point(p, 0.0))
    ref = linear.margins(lin, gains)
    la = gains.loop_analysis(y0=0.0)
    assert la.y0 == (0.0,)
    assert_allclose(la.gm_db[0], ref.gm_db, rtol=1e-3)
    assert_allclose(la.pm[0], ref.pm, rtol=1e-3)
    if gains.ki > 0:            # with Ki = 0 the PID's pole at z = 1 stays (left out by la)
        assert_allclose(la.max_pole[0], ref.max_pole, rtol=0, atol=1e-9)
    z_ref = np.sort_complex(linear.closed_loop_poles(lin, gains))
    z = np.sort_complex(la.poles[0])
    assert_allclose(z, z_ref, rtol=0, atol=1e-7)


def test_design_loop_is_the_linear_loop_analysis():
    import workbench.design.loop as dl
    import workbench.linear.loop as ll
    for name in dl.__all__:
        assert getattr(dl, name) is getattr(ll, name)
    assert wb.design.loop_analysis is linear.loop_analysis


def test_the_names_moved_to_controller_loop_stay_importable_from_linear_loop():
    """Issue 23: the analysis of any controller with a linear part moved from linear.loop to
    linear.controller_loop; the old import path gives the same objects."""
    import workbench.linear.controller_loop as cl
    from workbench.linear.loop import LoopAnalysis, loop_analysis
    assert loop_analysis is cl.loop_analysis and LoopAnalysis is cl.LoopAnalysis
    import workbench.linear.loop as ll
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        ll.nothing
