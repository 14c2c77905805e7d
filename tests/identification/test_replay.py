"""Replay of a record on the model (workbench.identification.replay).

The shipped example's hidden truth (C = 0.58, mass 0.55 kg, Fdf 24 N) is described in
tests/identification/test_synthetic.py.
"""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import workbench as wb
import workbench.identification as ident

TRUTH = ident.EXAMPLE_TRUTH


def test_open_loop_replay_equals_the_python_loop(rig_example):
    p = wb.ServoParams.consistent()
    short = ident.RigData(t=rig_example.t[:3000], r=rig_example.r[:3000], y=rig_example.y[:3000],
                        u=rig_example.u[:3000])
    fast = ident.replay_open_loop(short, p)
    slow = wb.simulate(wb.Plant(p), ident.VoltageReplay(short.u), 0.0, short.duration,
                       x0=ident.initial_state(short, p), nsub=wb.model.DEFAULT_NSUB)
    # the same compiled integrator in the same order: identical numbers
    assert_allclose(fast.y, slow.y, rtol=0, atol=0)
    assert_allclose(fast.pa, slow.pa, rtol=0, atol=0)
    assert (fast.mode == slow.mode).all()

@pytest.mark.parametrize("mode", ["open", "closed"])
def test_replay_at_the_truth_reproduces_noise_free_data(rig_noise_free, mode):
    data, res = rig_noise_free
    p = wb.ServoParams.consistent().replace(C=0.58)
    sim = ident.replay(data, p, mode=mode)
    # same initial state, same inputs, same integrator: identical
    assert_allclose(sim.y, res.y, rtol=0, atol=0)
    assert ident.compare(data, sim).whole.max_abs == 0.0

def test_initial_state_from_data():
    p = wb.ServoParams.consistent()
    data = ident.synthetic_rig_data(p, t_end=0.05, seed=3, pressures=True)
    x = ident.initial_state(data, p)
    assert x[0] == pytest.approx(-0.1, abs=2 * 6.2e-6 + 5 * 5e-6)   # sensor lsb and noise
    assert abs(x[0]) <= p.y_max                                      # clipped to the stop
    assert x[1] == 0.0 and (x[2], x[3]) == (data.pa[0], data.pb[0])
    no_p = ident.RigData(t=data.t, r=data.r, y=data.y, u=data.u)
    op = wb.operating_point(p, 0.0)
    assert_allclose(ident.initial_state(no_p, p)[2:], op.x[2:], rtol=0, atol=0)

def test_measured_supply(rig_example):
    with pytest.raises(ValueError, match="needs a supply-pressure column"):
        ident.replay_open_loop(rig_example, supply="measured")
    with pytest.raises(ValueError, match="mode must be one of 'closed', 'open', got 'sideways'"):
        ident.replay(rig_example, mode="sideways")

def test_start_position_matters(rig_example):
    """The paper: its simulation started mid-stroke, the rig at the end. Replayed from
    mid-stroke the example's stable-part error grows from ~0.06 mm to several mm."""
    p = wb.ServoParams.consistent().replace(**TRUTH)
    measured = ident.compare(rig_example, ident.replay_closed_loop(rig_example, p))
    mid = ident.compare(rig_example, ident.replay_closed_loop(rig_example, p,
                                                      x0=wb.operating_point(p, 0.0).x))
    assert measured.stable.mean_abs < 2e-4 < 2e-3 < mid.stable.mean_abs


# ---------------------------------------------------------------- the record's sample time
def _record(t, source="rec.csv"):
    n = t.size
    return ident.RigData(t=t, r=np.full(n, -0.09), y=np.full(n, -0.1), u=np.full(n, 5.0),
                         source=source)


@pytest.mark.parametrize("Ts,nsub,message", [
    (1000.0, 3, r"rec.csv: the sample time 1000 s is too long for the replay: .* nsub = 3 RK4 "
                r"steps, accurate up to 10 ms per sample"),
    (0.02, 3, r"the sample time 0.02 s is too long"),
    (0.02, 1, r"the sample time 0.02 s is too long .* nsub = 1 RK4 steps, accurate up to "
              r"3.33 ms per sample"),
])
@pytest.mark.parametrize("mode", ["open", "closed"])
def test_a_sample_time_the_simulator_cannot_run_is_refused(Ts, nsub, message, mode):
    with pytest.raises(ident.RigDataError, match=message):
        ident.replay(_record(np.arange(5) * Ts), mode=mode, nsub=nsub)


def test_the_longest_sample_time_runs():
    # 10 ms at nsub = 3, 20 ms at nsub = 6: the same 3.33 ms RK4 step
    for Ts, nsub in ((0.01, 3), (0.02, 6)):
        sim = ident.replay(_record(np.arange(50) * Ts), nsub=nsub)
        assert np.isfinite(sim.y).all() and sim.t.size == 50


def test_a_non_uniform_time_column_is_refused():
    t = np.arange(10) * 1e-3
    t[6:] += 0.5e-3                                   # one step of 1.5 ms
    with pytest.raises(ident.RigDataError, match=r"rec.csv: the time column is not uniform: "
                                                 r"step 0.0015 s before sample 6"):
        ident.replay_open_loop(_record(t))


def test_calibration_checks_the_sample_time_before_any_replay(tmp_path):
    """A 1000 s step used to reach the simulator and fail as 'y_sim must be finite'."""
    path = tmp_path / "slow.csv"
    path.write_text("time [s],reference [m],position [m],valve voltage [V]\n0,0,0,5\n"
                    "1000,0,0,5\n2000,0,0,5\n3000,0,0.001,5\n")
    data = ident.load_rig_csv(path)
    for call in (lambda: ident.bisect(data), lambda: ident.fit_parameters(data, ("C",))):
        with pytest.raises(ident.RigDataError, match=r"slow.csv: the sample time 1000 s is "
                                                     r"too long for the replay"):
            call()


# ---------------------------------------------------------------------------- model options
WALL = wb.ModelOptions(heat="wall")


@pytest.fixture(scope="module")
def wall_record():
    """A noise-free 6 s closed-loop record of the model with chamber heat transfer (C = 0.58),
    from the end stop, with its chamber pressures."""
    p = wb.ServoParams.consistent().replace(C=0.58)
    x0 = wb.operating_point(p, 0.0, model=WALL).x.copy()
    x0[0] = -0.1
    res = wb.simulate(wb.Plant(p, model=WALL), wb.IncrementalPID.table4(), wb.reference.pulse(),
                      6.0, x0=x0, nsub=wb.model.DEFAULT_NSUB)      # the replay's integrator
    return ident.RigData.from_result(res), res, p


@pytest.mark.parametrize("mode", ["open", "closed"])
def test_replay_with_the_records_model_reproduces_it(wall_record, mode):
    """The replay runs the model it is given: with the record's own model (heat="wall") it
    is the record to the last bit, with the paper's model it is not."""
    data, res, p = wall_record
    sim = ident.replay(data, p, mode=mode, model=WALL)
    assert sim.meta["model"] == WALL.as_dict()
    assert_allclose(sim.y, res.y, rtol=0, atol=0)
    assert_allclose(sim.state("Ta"), res.state("Ta"), rtol=0, atol=0)
    assert ident.compare(data, sim).whole.max_abs == 0.0
    base = ident.replay(data, p, mode=mode)
    assert ident.compare(data, base).whole.max_abs > 1e-6


def test_the_paper_model_given_explicitly_is_the_default(rig_example):
    p = wb.ServoParams.consistent()
    a = ident.replay_closed_loop(rig_example, p, model=wb.ModelOptions())
    b = ident.replay_closed_loop(rig_example, p)
    assert_allclose(a.y, b.y, rtol=0, atol=0)


def test_initial_state_of_a_model_with_added_states():
    """The added states at rest (T for the temperatures, 0 line flow), the lines' pressures
    the recorded chambers', the continuous centre's start command 5 V."""
    p = wb.ServoParams.consistent()
    data = ident.synthetic_rig_data(p, t_end=0.05, seed=3, pressures=True)
    model = wb.ModelOptions(heat="wall", lines=True)
    names = wb.Plant(p, model=model).state_names
    x = dict(zip(names, ident.initial_state(data, p, model)))
    assert (x["Pa"], x["Pb"]) == (x["Pla"], x["Plb"]) == (data.pa[0], data.pb[0])
    assert (x["Ta"], x["Tb"], x["qa"], x["qb"], x["v"]) == (p.T, p.T, 0.0, 0.0, 0.0)
    sim = ident.replay_closed_loop(data, p, model={"centre": "continuous"})
    assert sim.meta["u0"] == 5.0


def test_calibration_replays_the_specs_model(wall_record):
    """ReplaySpec(model=...) reaches every replay of a calibration: the bisection of C on the
    wall model's record with the wall model lands on its C = 0.58 (within tol / 2)."""
    data, _, p = wall_record
    spec = ident.ReplaySpec(params=wb.ServoParams.consistent(), model={"heat": "wall"})
    assert spec.model == WALL
    res = ident.bisect(data, "C", (0.5, 0.7), spec, tol=4e-3)
    assert abs(res.value - 0.58) <= 2e-3


@pytest.mark.bad_input
def test_model_is_a_spec_field_not_a_keyword_of_the_calibrations(rig_noise_free):
    with pytest.raises(TypeError, match=r"bisect\(\) got an unexpected keyword argument "
                                        r"'model'"):
        ident.bisect(rig_noise_free[0], model={"heat": "wall"})
    with pytest.raises(TypeError, match=r"unknown model option\(s\): colour"):
        ident.ReplaySpec(model={"colour": "red"})
