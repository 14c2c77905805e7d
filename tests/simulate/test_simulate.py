"""The sampled-data loop: result object, CSV, convergence, interop, determinism, bad input."""
from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np
import pytest

import workbench as wb


@pytest.fixture(scope="module")
def pulse_run():
    return wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.pulse(), 6.0)


def test_result_holds_every_signal(pulse_run):
    res = pulse_run
    n = 6001
    for name in ("t", "r", "y", "v", "pa", "pb", "u", "mode", "events"):
        assert getattr(res, name).shape == (n,), name
    assert res.t[1] - res.t[0] == pytest.approx(1e-3)
    assert set(res.internals) == {"e", "du", "u_raw"}
    np.testing.assert_allclose(res.internals["e"], res.r - res.y, atol=1e-15)
    assert res.meta["params"]["mass"] == 0.5 and res.meta["version"] == wb.__version__
    assert res.meta["controller"]["kp"] == 8.0 and res.meta["reference"]["name"] == "pulse"
    assert res.x.shape == (n, 4)


def test_starts_from_the_operating_point(pulse_run):
    op = wb.operating_point()
    np.testing.assert_array_equal(pulse_run.x[0], op.x)
    # the first command is the operating-point voltage plus the first PID increment
    e0 = pulse_run.r[0] - op.x[0]
    assert pulse_run.u[0] == pytest.approx(op.u + 8.0 * e0 + 1e-5 * e0 + 1e-4 * e0, rel=1e-12)


def test_csv_round_trip(tmp_path, pulse_run):
    path = tmp_path / "run.csv"
    pulse_run.to_csv(path)
    back = wb.read_csv(path)
    for name in ("t", "r", "y", "v", "pa", "pb", "u"):
        # written with 10 significant digits
        np.testing.assert_allclose(getattr(back, name), getattr(pulse_run, name), rtol=1e-9,
                                   atol=1e-15)
    np.testing.assert_array_equal(back.mode, pulse_run.mode)
    assert back.meta == pulse_run.meta
    text = path.read_text()
    assert text.startswith("# workbench simulation") and "y [m]" in text    # states line


def test_state_names_are_the_names_of_the_attributes(pulse_run):
    """res.state_names said Pa, Pb while the attributes are res.pa, res.pb (res.Pa raised)."""
    res = pulse_run
    assert res.state_names == ("y", "v", "pa", "pb")
    for name in res.state_names:
        np.testing.assert_array_equal(getattr(res, name), res.state(name))
    np.testing.assert_array_equal(res.state("Pa"), res.pa)        # the model's name still reads
    with pytest.raises(AttributeError, match=r"no attribute 'Pa' \(the states are y, v, pa, pb: "
                                             r"res\.pa\)"):
        res.Pa


def test_csv_columns_carry_their_units_like_the_sweep_files(tmp_path, pulse_run):
    path = tmp_path / "run.csv"
    pulse_run.to_csv(path)
    lines = path.read_text().splitlines()
    header = next(ln for ln in lines if not ln.startswith("#"))
    assert header == "t_s,r_m,y_m,v_m_s,pa_Pa,pb_Pa,u_V,mode,events,e_m,du_V,u_raw_V"
    assert "# mode: 0=stick, 1=band, 2=slip, 3=endstop" in lines
    back = wb.read_csv(path)
    assert back.state_names == ("y", "v", "pa", "pb") and set(back.internals) == {"e", "du",
                                                                                  "u_raw"}
    assert back.internal_units == {"e": "m", "du": "V", "u_raw": "V"}
    np.testing.assert_allclose(back.internals["du"], pulse_run.internals["du"], rtol=1e-9,
                               atol=1e-15)                 # 10 significant digits, as above


def test_csv_of_a_run_with_sensors_and_a_model_option_names_every_unit(tmp_path):
    res = wb.simulate(wb.Plant(model={"heat": "wall"}), wb.ForceCascade.tuned(),
                      wb.reference.step(0.01), 0.05, sensors=wb.Sensors.noisy())
    path = tmp_path / "run.csv"
    res.to_csv(path)
    header = next(ln for ln in path.read_text().splitlines() if not ln.startswith("#"))
    cols = header.split(",")
    assert cols[:11] == ["t_s", "r_m", "y_m", "v_m_s", "pa_Pa", "pb_Pa", "Ta_K", "Tb_K", "u_V",
                         "mode", "events"]
    assert cols[11:15] == ["meas_y_m", "meas_pa_Pa", "meas_pb_Pa", "meas_ps_Pa"]
    assert "v_hat_m_s" in cols and "fp_N" in cols and "holding" in cols
    back = wb.read_csv(path)
    assert back.state_names[4:] == ("Ta", "Tb") and set(back.internals) == set(res.internals)


def _old_format(res) -> str:
    """The CSV as workbench wrote it before the units went into the column names."""
    import json
    cols = dict(t=res.t, r=res.r, y=res.y, v=res.v, pa=res.pa, pb=res.pb, u=res.u,
                mode=res.mode, events=res.events, **res.internals)
    out = ["# workbench simulation", "# meta: " + json.dumps(res.meta, sort_keys=True),
           "# states: y [m], v [m/s], Pa [Pa], Pb [Pa]",
           "# units: t [s], r [m], y [m], v [m/s], pa [Pa], pb [Pa], u [V], mode [0=stick, "
           "1=band, 2=slip, 3=endstop]", ",".join(cols)]
    data = np.column_stack([np.asarray(c, dtype=float) for c in cols.values()])
    out += [",".join(f"{v:.10g}" for v in row) for row in data]
    return "\n".join(out) + "\n"


def test_read_csv_still_reads_files_written_before_the_units_were_in_the_names(tmp_path,
                                                                                pulse_run):
    path = tmp_path / "old.csv"
    path.write_text(_old_format(pulse_run))
    back = wb.read_csv(path)
    assert back.state_names == ("y", "v", "pa", "pb")
    for name in ("t", "r", "y", "v", "pa", "pb", "u"):
        np.testing.assert_allclose(getattr(back, name), getattr(pulse_run, name), rtol=1e-9,
                                   atol=1e-15)             # 10 significant digits
    assert set(back.internals) == {"e", "du", "u_raw"} and back.meta == pulse_run.meta


@pytest.mark.bad_input
def test_read_csv_refuses_a_columns_line_that_does_not_match_the_header(tmp_path, pulse_run):
    path = tmp_path / "run.csv"
    pulse_run.to_csv(path)
    path.write_text(path.read_text().replace("t_s,r_m,", "time,r_m,", 1))
    with pytest.raises(ValueError, match=r"run\.csv: the '# columns:' line does not describe "
                                         r"the header's columns"):
        wb.read_csv(path)


def test_plot_draws_four_panels(pulse_run):
    axs = pulse_run.plot()
    assert len(axs) == 4
    assert axs[0].get_ylabel() == "position [mm]"


@pytest.mark.parametrize("preset", ["consistent", "paper"])
def test_halving_the_step_converges(preset):
    """Halving the RK4 step (nsub 3 -> 6) changes y by less than 1e-8 m; the default (the
    1e-6 m budget) is within its budget of a run with ten times its substeps."""
    pl = wb.Plant(wb.ServoParams.preset(preset))
    a = wb.simulate(pl, wb.IncrementalPID.table4(), wb.reference.pulse(), 14.0, nsub=3)
    b = wb.simulate(pl, wb.IncrementalPID.table4(), wb.reference.pulse(), 14.0, nsub=6)
    assert np.max(np.abs(a.y - b.y)) < 1e-8
    assert np.max(np.abs(a.pa - b.pa)) < 0.1           # [Pa]
    d = wb.simulate(pl, wb.IncrementalPID.table4(), wb.reference.pulse(), 14.0)
    f = wb.simulate(pl, wb.IncrementalPID.table4(), wb.reference.pulse(), 14.0,
                    nsub=10 * d.meta["nsub"])
    assert d.meta["accuracy"] == 1e-6 and np.max(np.abs(d.y - f.y)) < 1e-6


def test_python_control_sampled_loop_equals_simulate():
    """The sampled plant and the PID as python-control systems, joined by interconnect, give
    the simulator's trajectory: same integrator, same arithmetic (1e-9 m)."""
    p = wb.ServoParams.consistent()
    pl, op, pid, Ts = wb.Plant(p), wb.operating_point(p), wb.IncrementalPID.table4(), 1e-3
    loop = ct.interconnect([pl.to_nlsys(dt=Ts), pid.to_nlsys(dt=Ts)], inputs=["r"],
                           outputs=["y", "u"])
    t = np.arange(1501) * Ts
    ref = wb.reference.pulse(period=1.0, delay=0.2)
    resp = ct.input_output_response(loop, t, ref(t), np.concatenate([op.x, [op.u, 0, 0]]))
    res = wb.simulate(pl, pid, ref, t[-1])                # both: the default substeps
    np.testing.assert_allclose(resp.outputs[0], res.y, atol=1e-9)
    np.testing.assert_allclose(resp.outputs[1], res.u, atol=1e-9)
    assert np.ptp(res.y) > 1e-3


def test_python_controller_path_equals_compiled_path(pulse_run):
    class MyPID:
        def __init__(self):
            self.inner = wb.IncrementalPID.table4()

        def reset(self, u0):
            self.inner.reset(u0)

        def step(self, r, y):
            return self.inner.step(r, y)

    res = wb.simulate(wb.Plant(), MyPID(), wb.reference.pulse(), 6.0)
    np.testing.assert_array_equal(res.y, pulse_run.y)
    np.testing.assert_array_equal(res.u, pulse_run.u)


def test_deterministic(pulse_run):
    again = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.pulse(), 6.0)
    for name in ("y", "v", "pa", "pb", "u", "mode", "events"):
        np.testing.assert_array_equal(getattr(again, name), getattr(pulse_run, name))


def test_incremental_pid_equals_positional_pid_with_summed_integral():
    """Without saturation u(k) = u0 + Kp e(k) + Ki sum e + Kd (e(k) - e(k-1))."""
    rng = np.random.default_rng(3)
    e = rng.normal(0, 0.01, 500)
    pid = wb.IncrementalPID(8.0, 0.3, 2.0)
    pid.reset(5.0)
    u_inc = np.array([pid.step(ek, 0.0) for ek in e])
    e_prev = np.concatenate([[0.0], e[:-1]])
    u_pos = 5.0 + 8.0 * e + 0.3 * np.cumsum(e) + 2.0 * (e - e_prev)
    assert u_pos.min() > 0 and u_pos.max() < 10           # nothing saturates
    np.testing.assert_allclose(u_inc, u_pos, atol=1e-12)  # summation-order rounding only


def test_pid_saturates_without_windup():
    pid = wb.IncrementalPID(100.0, 0.0, 0.0)
    pid.reset(5.0)
    assert pid.step(1.0, 0.0) == 10.0
    assert pid.step(1.0, 0.0) == 10.0
    assert pid.step(0.9, 0.0) == pytest.approx(0.0)      # 10 - 100 x 0.1: no stored windup


@pytest.mark.parametrize("kwargs,exc,match", [
    (dict(t_end=-1.0), ValueError, "t_end must be > 0 s, got -1.0"),
    (dict(t_end=math.nan), ValueError, r"t_end must be finite \[s\], got nan"),
    (dict(Ts=0.0), ValueError, "Ts must be > 0 s, got 0.0"),
    (dict(nsub=0), ValueError, "nsub must be an integer >= 1"),
    (dict(nsub=2.5), TypeError, "nsub must be an integer, got float 2.5"),
    (dict(x0=[0.2, 0.0, 3e5, 3e5]), ValueError, "x0 position must be within"),
    (dict(x0=[0.0, 0.0, 3e5]), ValueError, r"shape \(4,\)"),
    (dict(u0=math.inf), ValueError, "u0 must be finite"),
    (dict(reference="pulse"), TypeError, "reference must be"),
    (dict(plant="plant"), TypeError, "plant must be a Plant"),
    (dict(controller=object()), TypeError, "controller must follow the compiled protocol"),
])
def test_bad_input(kwargs, exc, match):
    args = dict(plant=wb.Plant(), controller=wb.IncrementalPID.table4(),
                reference=wb.reference.pulse(), t_end=0.1)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        wb.simulate(**args)


@pytest.mark.parametrize("kwargs,match", [
    (dict(kp=-1.0, ki=0.0, kd=0.0), "kp must be >= 0 V/m, got -1.0"),
    (dict(kp=1.0, ki=math.nan, kd=0.0), r"ki must be finite \[V/m\], got nan"),
    (dict(kp=1.0, ki=0.0, kd=0.0, u_min=5.0, u_max=5.0), "u_min < u_max"),
])
def test_pid_bad_gains(kwargs, match):
    with pytest.raises(ValueError, match=match):
        wb.IncrementalPID(**kwargs)


def test_controller_returning_nan_is_reported():
    class Bad:
        def step(self, r, meas):
            return math.nan
    with pytest.raises(wb.SimulationError, match="t = 0 s: the controller's command is not "
                                                 "finite"):
        wb.simulate(wb.Plant(), Bad(), 0.0, 0.01)


def test_a_microgram_slider_stops_with_the_cause_named():
    """Issue 11's case: mass = 1e-6 kg and a 0.05 m step. The pneumatic resonance moves to
    ~8e4 rad/s, far beyond what Ts/nsub = 1/3 ms integrates; the loop must stop at the first
    non-physical state and say why, never return NaN or -inf pressures."""
    p = dataclasses.replace(wb.ServoParams.consistent(), mass=1e-6)
    with pytest.raises(wb.SimulationError, match=r"left the physical range .*likely cause: the "
                       r"integration step Ts/nsub = 0\.000333 s is too long .*mass 1e-06 kg") as e:
        wb.simulate(wb.Plant(p), wb.IncrementalPID.table4(), wb.reference.pulse(), 2.0, nsub=3)
    part = e.value.result                      # the run up to the stop, every value finite
    assert part.t.size > 0 and np.isfinite(part.x).all() and (part.x[:, 2:4] > 0).all()
    assert e.value.t == pytest.approx(part.t[-1] + 1e-3)


def test_an_hour_long_sample_stops_with_the_cause_named():
    with pytest.raises(wb.SimulationError, match=r"t = 1000 s: the state left the physical "
                       r"range .*likely cause: the integration step Ts/nsub = 333 s is too long"):
        wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.step(0.05), 5000.0,
                    Ts=1000.0, nsub=3)


@pytest.mark.bad_input
@pytest.mark.parametrize("kw", [dict(Ts=1000.0), dict(plant=wb.ServoParams.consistent()
                                                          .replace(mass=1e-6))],
                         ids=["hour-long-sample", "microgram-slider"])
def test_with_the_default_budget_such_rigs_are_refused_before_the_run(kw):
    """The default accuracy budget asks RK4 to stay stable on the plant's fastest mode: a rig
    that needs more than MAX_NSUB substeps is a ValueError saying so, before any run."""
    plant = wb.Plant(kw.pop("plant", None))
    with pytest.raises(ValueError, match=r"accuracy = 1e-06 m cannot be met with up to 1000 "
                                         r"substeps .*RK4 needs \d+ substeps to stay stable"):
        wb.simulate(plant, wb.IncrementalPID.table4(), wb.reference.step(0.01), 5000.0, **kw)


def test_a_diverging_learning_rate_stops_at_the_first_bad_command():
    with pytest.raises(wb.SimulationError, match=r"the controller's command is not finite .*"
                       r"RBFTunedPID.*try a smaller learning rate"):
        wb.simulate(wb.Plant(), wb.RBFTunedPID.table5(lr=1e6), wb.reference.step(0.05), 5.0)


def test_record_every_keeps_every_nth_sample_of_the_same_run():
    """The loop still runs every sample: the decimated result is the full one's every N-th
    row, bit for bit (every signal, the internals too)."""
    args = (wb.Plant(), wb.IncrementalPID.table4(), wb.reference.pulse(), 1.0)
    full, every7 = wb.simulate(*args), wb.simulate(*args, record_every=7)
    assert every7.t.size == math.ceil(full.t.size / 7)
    for a, b in ((full.t, every7.t), (full.x, every7.x), (full.u, every7.u),
                 (full.mode, every7.mode), (full.r, every7.r)):
        np.testing.assert_array_equal(a[::7], b)
    for k, v in full.internals.items():
        np.testing.assert_array_equal(v[::7], every7.internals[k])
    assert every7.meta["record_every"] == 7


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(record_every=0), ValueError, "record_every must be an integer >= 1, got 0"),
    (dict(record_every=2.0), TypeError, "record_every must be an integer, got float 2.0"),
    (dict(max_memory=0.0), ValueError, "max_memory must be > 0 bytes, got 0.0"),
    (dict(max_memory="1e9"), TypeError, r"max_memory must be a number \[bytes\]"),
])
def test_record_every_and_max_memory_are_checked(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), 0.0, 0.01, **kwargs)


def test_a_run_beyond_max_memory_is_refused_before_it_starts():
    """Six minutes at 1 ms need ~32 MB (3.6e5 rows of every signal): refused under a 10 MB
    budget, with the way out named; recording every 100th sample fits and runs."""
    from workbench.simulate.run import estimate_memory
    args = (wb.Plant(), wb.IncrementalPID.table4(), 0.0, 360.0)
    assert estimate_memory(3.6e5, 100, 4, 0, False) < 1e7 < estimate_memory(3.6e5, 1, 4, 0,
                                                                             False)
    with pytest.raises(ValueError, match=r"than max_memory = 0\.01 GB: shorten t_end, record "
                                         r"every N-th sample \(record_every\), or raise"):
        wb.simulate(*args, max_memory=1e7)
    res = wb.simulate(*args, max_memory=1e7, record_every=100)
    assert res.t.size == 3601 and res.t[-1] == pytest.approx(360.0)


def test_python_controller_internals_are_recorded():
    class Logged:
        def step(self, r, meas):
            return 5.2, {"r_seen": r, "y_seen": meas[wb.controllers.Y]}
    res = wb.simulate(wb.Plant(), Logged(), wb.reference.step(0.01), 0.01)
    np.testing.assert_array_equal(res.internals["r_seen"], res.r)
    np.testing.assert_array_equal(res.internals["y_seen"], res.y)


def test_simulate_takes_model_as_the_readme_says():
    """Issue 19, item 12: ``simulate(params, ..., model=...)`` runs that model; a Plant with
    another model is refused naming both."""
    from workbench.options import ModelOptions
    p = wb.ServoParams.consistent()
    ctrl = wb.IncrementalPID.table4()
    res = wb.simulate(p, ctrl, wb.reference.step(0.01), 0.05, model={"centre": "continuous"})
    assert res.meta["model"] == ModelOptions(centre="continuous").as_dict()
    same = wb.simulate(wb.Plant(p, {"centre": "continuous"}), ctrl, wb.reference.step(0.01), 0.05,
                       model=ModelOptions(centre="continuous"))
    assert np.array_equal(res.y, same.y)
    with pytest.raises(ValueError, match="model 'continuous' differs from the plant's own "
                                         "model 'base'"):
        wb.simulate(wb.Plant(p), ctrl, 0.0, 0.05, model={"centre": "continuous"})
