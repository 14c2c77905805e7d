"""The frozen-gain loop analysis and the benchmark table."""
from __future__ import annotations

import math

import pytest

import workbench as wb
from workbench.design import loop_analysis
from workbench.design.benchmark import benchmark, targets


def test_pressure_feedback_raises_the_crossover_at_a_good_phase_margin():
    """The notebook's point: the tuned PID crosses over near 30 rad/s with a 9 dB gain margin
    (the pneumatic resonance at 110 rad/s limits it); the LQR with pressure feedback crosses
    at ~150 rad/s with no phase crossover at mid-stroke."""
    pid, pva = loop_analysis(wb.PositionalPID.tuned()), loop_analysis(wb.design.lqr())
    assert pid.meets() and pva.meets()
    assert max(pva.w_gc) > 3 * max(pid.w_gc)
    assert math.isinf(pva.gm_db[1])


def test_violation_is_zero_iff_met():
    la = loop_analysis(wb.ForceCascade.hand())
    assert not la.meets() and la.violation() > 0
    assert loop_analysis(wb.ForceCascade.tuned()).violation() == 0.0


def test_controllers_without_a_linear_part_are_refused():
    with pytest.raises(TypeError, match="RBFTunedPID has no linear part"):
        loop_analysis(wb.RBFTunedPID.table5())      # adaptive gains: no frozen linear law
    with pytest.raises(TypeError, match="OpenLoop has no linear part"):
        loop_analysis(wb.OpenLoop(5.0))


def test_benchmark_rows_and_targets():
    ctrls = {"pid4": lambda p, ref: wb.IncrementalPID.table4(),
             "pid": lambda p, ref: wb.PositionalPID.tuned()}
    b = benchmark(ctrls, presets=("consistent",), t_end=26.0)
    assert len(b.rows) == 2 * 2 * 2
    assert len(b.edges(controller="pid", sensor="noisy")) == 3       # edges at 2, 12, 22 s
    rows = {r["key"]: r for r in targets(b, pid="pid", baseline="pid4")}
    assert rows["fine_ideal"]["pid"][1] and not rows["fine_ideal"]["pid4"][1]
    assert rows["iae_ratio"]["pid"][1] and rows["iae_ratio"]["pid4"][1] is None
    with pytest.raises(KeyError, match="no run"):
        b.row("rbf", "consistent", "pulse", "ideal")
    with pytest.raises(ValueError, match="references must be one of"):
        benchmark(ctrls, references=("step",))


@pytest.fixture(scope="module")
def lqr_analysis():
    return wb.design.lqr().loop_analysis()


def test_a_negative_gain_margin_is_labelled_as_the_lower_gain_margin(lqr_analysis):
    """lqr().loop_analysis() has GM about -100 dB at -90 mm (the number moves with the BLAS
    kernel: -97.9 dB was seen too): a lower gain margin, the loop tolerates a gain decrease
    by that much. It was printed as a bare negative number."""
    la = lqr_analysis
    assert la.gm_db[0] < -6.0 and la.meets()                 # |GM| >= 6 dB both ways
    text = repr(la)
    assert text.startswith("<LoopAnalysis at y0 = -90/0/+90 mm: GM -")
    assert f"{la.gm_db[0]:.1f} (lower)/inf/inf dB" in text
    assert "a lower gain margin (negative) is the gain decrease the loop tolerates" in text
    assert [r["gm_side"] for r in la.rows()] == ["lower", "none", "none"]
    assert [r["gm_side"] for r in wb.PositionalPID.reported().loop_analysis().rows()] == \
        ["upper"] * 3


def test_the_printed_tables_and_labels_say_lower(lqr_analysis):
    from analysis.design import _margins_table
    from workbench.interactive import draw
    from workbench.linear import gm_cell, gm_phrase
    table = _margins_table({"lqr": lqr_analysis})
    assert f"| {gm_cell(lqr_analysis.gm_db[0])}/inf/inf |" in table and "(lower)" in table
    assert "(lower): a lower gain margin, the gain *decrease* the loop tolerates" in table
    assert gm_phrase(-97.94, 0.14) == ("lower gain margin -97.9 dB at 0.1 rad/s (tolerates a "
                                       "gain decrease of 97.9 dB)")
    assert gm_phrase(9.1) == "gain margin 9.1 dB" and gm_cell(math.inf) == "inf"

    class Fake:                  # a loop analysis of the interactive lessons, margins only
        margins = wb.linear.LoopMargins(gm=10 ** (-97.94 / 20), gm_db=-97.94, pm=70.0, sm=0.5,
                                        w_pc=0.14, w_gc=300.0, w_sm=300.0, max_pole=0.9999)
        omega_n, stable = 100.0, True
    assert draw.margins_text(Fake()).startswith("lower gain margin -97.9 dB at 0.1 rad/s "
                                                "(tolerates a gain decrease of 97.9 dB)")
