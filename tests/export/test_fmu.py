"""The servo model as an FMI 2.0 co-simulation FMU, checked by an independent importer (FMPy):
its validation reports no problem, ``simulate_fmu`` and a closed loop driven step by step from
Python equal ``wb.simulate``, parameters set through FMI change the run as
``ServoParams.replace`` does, and bad values get fmi2Error with a logged message naming the
field."""
from __future__ import annotations

import contextlib
import re
import zipfile

import numpy as np
import pytest

import workbench as wb
from workbench.export import fmu, fmu_sources
from workbench.export._fmucode import relations
from workbench.params import RELATIONS

from .conftest import requires_cc

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (FMU2Slave, defaultCallbacks, fmi2CallbackFunctions,  # noqa: E402
                       fmi2CallbackLoggerTYPE)

#: Positions equal to this [m] (the issue's bound); the FMU runs the workbench's own loop, so
#: the expectation is bit for bit.
Y_TOL = 1e-9
TS = 1e-3


@contextlib.contextmanager
def slave(path, init=True, start=None):
    """An FMU2Slave of `path` (instantiated; initialized unless not `init`, with the start
    values `start` set first), its value references by name, and the logged messages."""
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    messages = []

    def log(env, name, status, category, message):
        messages.append(message.decode())
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(log)
    cb.allocateMemory = defaultCallbacks.allocateMemory
    cb.freeMemory = defaultCallbacks.freeMemory
    s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="t")
    s.instantiate(callbacks=cb)
    try:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for k, v in (start or {}).items():
            (s.setInteger if k == "nsub" else s.setReal)([vr[k]], [v])
        if init:
            s.exitInitializationMode()
        yield s, vr, messages
    finally:
        s.freeInstance()


def closed_loop(path, controller, t_end, start=None, params=None):
    """The loop of wb.simulate driven from Python: outputs -> controller -> input -> doStep."""
    p = params or wb.ServoParams.consistent()
    t = np.arange(int(round(t_end / TS)) + 1) * TS
    r = wb.reference.pulse()(t)
    ys = np.empty(t.size)
    with slave(path, start=start) as (s, vr, _):
        controller.reset(wb.operating_point(p).u, TS)
        ps = s.getReal([vr["Ps"]])[0]
        for k in range(t.size):
            y, pa, pb = s.getReal([vr["y"], vr["Pa"], vr["Pb"]])
            ys[k] = y
            s.setReal([vr["u"]], [controller.step(r[k], [y, pa, pb, ps])])
            s.doStep(currentCommunicationPoint=k * TS, communicationStepSize=TS)
    return ys


def open_loop(path, t_end, seed=0, start=None):
    rng = np.random.default_rng(seed)
    n = int(round(t_end / TS)) + 1
    u = np.repeat(rng.uniform(3.5, 6.5, n // 400 + 1), 400)[:n]
    t = np.arange(n) * TS
    sig = np.array(list(zip(t, u)), dtype=[("time", float), ("u", float)])
    out = fmpy.simulate_fmu(str(path), stop_time=t_end, step_size=TS, output_interval=TS,
                            input=sig, output=["y", "v", "Pa", "Pb", "mode"],
                            start_values=start or {})
    return u, out


# ------------------------------------------------------------------ the importer's checks
@requires_cc
def test_fmpy_validation_and_dump_report_no_problem(servo_fmu, capsys):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(servo_fmu)) == []
    fmpy.dump(str(servo_fmu))
    text = capsys.readouterr().out
    assert "Co-Simulation" in text and "valve command" in text


@requires_cc
def test_every_servoparams_field_is_a_parameter_with_its_unit_and_range(servo_fmu):
    md = fmpy.read_model_description(str(servo_fmu), validate=True)
    by_name = {v.name: v for v in md.modelVariables}
    p = wb.ServoParams.consistent()
    for name, value in p.as_dict().items():
        v = by_name[name]
        meta = wb.ServoParams.describe(name)
        assert (v.causality, v.variability, v.unit) == ("parameter", "fixed", meta["unit"])
        assert float(v.start) == value
        if meta["lo"] is not None:
            assert float(v.min) == meta["lo"]
    assert by_name["u"].causality == "input"
    assert [n for n, v in by_name.items() if v.causality == "output"] == \
        ["y", "v", "Pa", "Pb", "mode", "events"]
    names = {f.filename for f in zipfile.ZipFile(servo_fmu).infolist()}
    assert {"modelDescription.xml", "sources/model.c", "sources/fmi2Functions.c",
            "sources/buildDescription.xml", "sources/all.c"} <= names
    assert any(n.startswith("binaries/") for n in names)


def test_sources_are_deterministic():
    assert fmu_sources() == fmu_sources()


@requires_cc
@pytest.mark.slow
def test_the_archive_is_byte_identical_when_built_again(servo_fmu, tmp_path):
    again = fmu(path=tmp_path / "servo.fmu")
    assert again.read_bytes() == servo_fmu.read_bytes()


# ------------------------------------------------------------------ runs
@requires_cc
def test_open_loop_simulate_fmu_equals_wb_simulate_over_five_seconds(servo_fmu):
    u, out = open_loop(servo_fmu, 5.0)
    res = wb.simulate(wb.Plant(), wb.OpenLoop(u), 0.0, 5.0)
    np.testing.assert_array_equal(out["y"], res.y)
    np.testing.assert_array_equal(out["Pa"], res.pa)
    np.testing.assert_array_equal(out["mode"], res.mode)


@requires_cc
@pytest.mark.slow
def test_open_loop_simulate_fmu_equals_wb_simulate_over_40_seconds(servo_fmu):
    u, out = open_loop(servo_fmu, 40.0, seed=1)
    res = wb.simulate(wb.Plant(), wb.OpenLoop(u), 0.0, 40.0)
    assert np.max(np.abs(out["y"] - res.y)) <= Y_TOL
    np.testing.assert_array_equal(out["y"], res.y)
    np.testing.assert_array_equal(out["v"], res.v)


@requires_cc
def test_closed_loop_fmu2slave_with_the_table4_pid_equals_wb_simulate(servo_fmu):
    ys = closed_loop(servo_fmu, wb.IncrementalPID.table4(), 3.0)
    res = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.pulse(), 3.0)
    np.testing.assert_array_equal(ys, res.y)


@requires_cc
@pytest.mark.slow
@pytest.mark.parametrize("name", ["pid", "cascade"])
def test_closed_loop_over_the_40_s_pulse_equals_wb_simulate(name, servo_fmu,
                                                            compiled_controllers):
    """With the Table 4 PID (its kernel from Python) and with the exported C force cascade."""
    ctrl, c = compiled_controllers[name]
    ys = closed_loop(servo_fmu, ctrl if name == "pid" else c, 40.0)
    res = wb.simulate(wb.Plant(), ctrl, wb.reference.pulse(), 40.0)
    assert np.max(np.abs(ys - res.y)) <= Y_TOL
    np.testing.assert_array_equal(ys, res.y)


@requires_cc
def test_parameters_set_through_fmi_change_the_run_as_replace_does(servo_fmu):
    changes = dict(mass=0.8, Fsfmax=35.0, C=0.55, Ps=5.5e5)
    p2 = wb.ServoParams.consistent().replace(**changes)
    op = wb.operating_point(p2)
    start = dict(changes, **dict(zip(("y0", "v0", "Pa0", "Pb0"), op.x)))
    ys = closed_loop(servo_fmu, wb.IncrementalPID.table4(), 3.0, start=start, params=p2)
    res = wb.simulate(wb.Plant(p2), wb.IncrementalPID.table4(), wb.reference.pulse(), 3.0)
    np.testing.assert_array_equal(ys, res.y)
    base = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.pulse(), 3.0)
    assert np.max(np.abs(res.y - base.y)) > 1e-4        # the change does change the run


@requires_cc
def test_the_fmu_state_can_be_saved_and_restored(servo_fmu):
    with slave(servo_fmu) as (s, vr, _):
        s.setReal([vr["u"]], [6.0])
        for k in range(50):
            s.doStep(k * TS, TS)
        saved = s.getFMUstate()
        for k in range(50, 100):
            s.doStep(k * TS, TS)
        first = s.getReal([vr["y"], vr["v"], vr["Pa"], vr["Pb"]])
        s.setFMUstate(saved)
        for k in range(50, 100):
            s.doStep(k * TS, TS)
        assert s.getReal([vr["y"], vr["v"], vr["Pa"], vr["Pb"]]) == first
        s.freeFMUstate(saved)


# ------------------------------------------------------------------ bad values
_AT_SET = [("R", 0.0, "R must be > 0 J/(kg K), got 0"), ("kappa", 3.0, "kappa must be <= 2 -"),
           ("C", 1.5, "C must be <= 1 -"), ("mass", -1.0, "mass must be > 0 kg, got -1"),
           ("Dv", float("nan"), "Dv must be finite, got nan"),
           ("Fdf", float("inf"), "Fdf must be finite, got inf"), ("beta", -1.0, "beta must be >= 0"),
           ("Ts", 0.0, "Ts must be > 0 s"), ("y", 0.01, "y is an output"),
           ("u", float("nan"), "u must be a finite valve command")]


@requires_cc
@pytest.mark.bad_input
@pytest.mark.parametrize("field, value, message", _AT_SET, ids=[c[0] for c in _AT_SET])
def test_a_bad_value_set_through_fmi_gets_fmi2error_naming_the_field(servo_fmu, field, value,
                                                                      message):
    with slave(servo_fmu, init=False) as (s, vr, messages):
        with pytest.raises(FMICallException) as exc:
            s.setReal([vr[field]], [value])
        assert exc.value.status == 3                     # fmi2Error
        assert any(m.startswith(message) for m in messages), messages
    if field in wb.ServoParams.consistent().as_dict():   # the same field refused in Python
        with pytest.raises(wb.ParameterError, match=field):
            wb.ServoParams.consistent().replace(**{field: value})


_AT_INIT = [(dict(Ps=9e4), "Ps must be above the atmosphere Pe = 101325 Pa, got 90000"),
            (dict(x_max=3e-3), "x_max must be < L0 = 0.002 m (Eqs. 20-21), got 0.003"),
            (dict(gap=5e-3), "gap must be < d_s = 0.004 m"),
            (dict(Fdf=40.0), "Fdf must be <= Fsfmax = 31.891 N (static friction is the larger)"),
            (dict(Fc=40.0), "Fc must be <= Fs = 31.891 N"),
            (dict(q1=-100.0), "q1..q4 must give a positive valve flow q(5 V)"),
            (dict(Pa0=-1.0), "Pa0 must be > 0 Pa (absolute)"),
            (dict(y0=0.15), "y0 must be within +/-0.1 m")]


@requires_cc
@pytest.mark.bad_input
@pytest.mark.parametrize("start, message", _AT_INIT, ids=[next(iter(c[0])) for c in _AT_INIT])
def test_inconsistent_parameters_get_fmi2error_at_initialization(servo_fmu, start, message):
    with slave(servo_fmu, init=False, start=start) as (s, vr, messages):
        with pytest.raises(FMICallException) as exc:
            s.exitInitializationMode()
        assert exc.value.status == 3
        assert any(m.startswith(message) for m in messages), messages
    name, value = next(iter(start.items()))
    if name in wb.ServoParams.consistent().as_dict():
        with pytest.raises(wb.ParameterError, match=re.escape(message.split(", got")[0])):
            wb.ServoParams.consistent().replace(**start)


@requires_cc
@pytest.mark.bad_input
def test_a_parameter_set_after_initialization_gets_fmi2error(servo_fmu):
    with slave(servo_fmu) as (s, vr, messages):
        with pytest.raises(FMICallException):
            s.setReal([vr["mass"]], [0.7])
        assert any("mass is a parameter: set it before fmi2ExitInitializationMode" in m
                   for m in messages)


@requires_cc
@pytest.mark.bad_input
def test_zero_substeps_get_fmi2error(servo_fmu):
    with slave(servo_fmu, init=False) as (s, vr, messages):
        with pytest.raises(FMICallException):
            s.setInteger([vr["nsub"]], [0])
        assert any("nsub must be >= 1, got 0" in m for m in messages)


def test_the_fmus_relations_are_the_python_checks():
    """Every relation the FMU checks words what ServoParams or the model option raises, and
    every relation of params.RELATIONS and of the options is in the FMU's list."""
    base = wb.ServoParams.consistent()
    for options in (wb.ModelOptions(), wb.ModelOptions(heat="polytropic"),
                    wb.ModelOptions(friction="zeroband_stop")):
        rels = relations(options)
        # the chamber law's n_poly <= kappa, the friction law's F_stop <= Fsfmax
        expected = len(RELATIONS) + {"base": 0, "polytropic": 1, "zeroband_stop": 1}[options.tag]
        assert len(rels) == expected
        for name, op, other, before, after in rels:
            w = getattr(base, other)
            bad = {"<=": w * 1.2, "<": w * 1.2, ">": w * 0.5}[op]      # inside its own range
            with pytest.raises(wb.ParameterError) as exc:
                wb.Plant(base.replace(**{name: bad}), model=options)
            text = str(exc.value)
            assert text.startswith(before + f"{w:g}" + after + ", got"), (text, before, after)


@pytest.mark.bad_input
def test_a_model_whose_law_leaves_the_subset_names_the_model_and_the_construct(monkeypatch):
    """A friction law's guard written outside the subset (here: an exception) is refused with
    the model options and the construct, the function and the line."""
    from workbench.model.friction import stribeck

    def gfun(x, mode, s, p):
        raise RuntimeError("not exportable")
    gfun._jit_options = {}
    monkeypatch.setattr(stribeck, "gfun", gfun)
    from workbench.model import compiled
    monkeypatch.setattr(compiled, "_MEMO", {})
    with pytest.raises(TypeError, match=r"the model 'stribeck' .* cannot be exported: cannot "
                                        r"export .*gfun .*line \d+: raise"):
        fmu_sources(model={"friction": "stribeck"})


@pytest.mark.bad_input
@pytest.mark.parametrize("kwargs, kind, message", [
    (dict(path="servo.zip"), ValueError, "path must end in .fmu"),
    (dict(path="x.fmu", name="1x"), ValueError, "name must be a C identifier"),
    (dict(path="x.fmu", Ts=0.0), ValueError, "Ts must be > 0"),
    (dict(path="x.fmu", nsub=0), ValueError, "nsub must be an integer >= 1"),
    (dict(path="x.fmu", params="consistent"), TypeError, "params must be a ServoParams"),
    (dict(path="x.fmu", model={"frictin": "lugre"}), TypeError, "unknown model option"),
    (dict(path="x.fmu", y0=0.2), ValueError, "y0"),
], ids=["suffix", "name", "Ts", "nsub", "params", "model", "y0"])
def test_bad_arguments_of_fmu_are_refused(kwargs, kind, message, tmp_path):
    kwargs = dict(kwargs, path=tmp_path / kwargs["path"])
    with pytest.raises(kind, match=message):
        fmu(binary=False, **kwargs)


# ------------------------------------------------------------------ model options, sources
@requires_cc
@pytest.mark.slow
@pytest.mark.parametrize("options", [
    dict(friction="lugre"),
    dict(spool=True, heat="wall", lines=True, centre="continuous", friction="lugre"),
], ids=["lugre", "all"])
def test_a_model_option_exports_and_runs_as_wb_simulate(options, tmp_path):
    path = fmu(model=options, path=tmp_path / "servo.fmu")
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(path)) == []
    plant = wb.Plant(model=options)
    rng = np.random.default_rng(2)
    n = 3001
    u = np.repeat(rng.uniform(4.0, 6.0, n // 400 + 1), 400)[:n]
    t = np.arange(n) * TS
    sig = np.array(list(zip(t, u)), dtype=[("time", float), ("u", float)])
    names = list(plant.state_names)
    out = fmpy.simulate_fmu(str(path), stop_time=3.0, step_size=TS, output_interval=TS,
                            input=sig, output=names)
    res = wb.simulate(plant, wb.OpenLoop(u), 0.0, 3.0)
    for i, name in enumerate(names):
        np.testing.assert_array_equal(out[name], res.x[:, i], err_msg=name)


@requires_cc
@pytest.mark.slow
@pytest.mark.bad_input
def test_an_options_relation_gets_fmi2error_at_initialization(tmp_path):
    path = fmu(model=dict(friction="zeroband_stop"), path=tmp_path / "stop.fmu")
    with slave(path, init=False, start=dict(F_stop=40.0)) as (s, vr, messages):
        with pytest.raises(FMICallException):
            s.exitInitializationMode()
        assert any(m.startswith("F_stop must be <= Fsfmax = 31.891 N for "
                                "friction='zeroband_stop', got 40") for m in messages)


@requires_cc
@pytest.mark.slow
def test_the_sources_build_with_fmpys_own_build(tmp_path):
    """The source-only FMU compiled by FMPy (CMake, its own FMI headers) runs as the binary."""
    import shutil
    if shutil.which("cmake") is None:
        pytest.skip("no cmake: FMPy builds sources with CMake")
    from fmpy.build import build_platform_binary
    src = fmu(path=tmp_path / "servo.fmu", binary=False)
    unzipped = fmpy.extract(str(src), str(tmp_path / "unzipped"))
    (tmp_path / "build").mkdir()
    build_platform_binary(unzipped, build_dir=tmp_path / "build")
    u, out = open_loop(unzipped, 2.0)
    res = wb.simulate(wb.Plant(), wb.OpenLoop(u), 0.0, 2.0)
    np.testing.assert_array_equal(out["y"], res.y)
