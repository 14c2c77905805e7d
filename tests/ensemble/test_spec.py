"""Ensemble specifications: grid expansion, Monte-Carlo draws and seeds, ranges, and every bad
specification refused with a ValueError naming the entry, before any run."""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import workbench as wb
from workbench.ensemble import Cases, Grid, LogNormal, MonteCarlo, Normal, Outputs, Uniform
from workbench.ensemble.spec import field_range


def pid(kp, ki):
    return wb.IncrementalPID(kp, ki, 1e-4)


# ------------------------------------------------------------------------------ grids
def test_grid_expands_in_c_order_with_every_group():
    g = Grid(pid, gains={"kp": [4.0, 8.0], "ki": [0.0, 1e-5, 1e-4]},
             params={"mass": [0.4, 0.6]}, reference=wb.reference.pulse,
             settings={"amplitude": [0.1, 0.18]})
    assert g.n_runs == 24 and g.shape == (2, 3, 2, 2)
    assert g.dims == ("kp", "ki", "mass", "amplitude")
    runs = g.runs()
    assert [r.index for r in runs] == list(range(24))
    assert runs[0].inputs == dict(kp=4.0, ki=0.0, mass=0.4, amplitude=0.1)
    assert runs[1].inputs["amplitude"] == 0.18                     # last name fastest
    assert runs[23].gains == dict(kp=8.0, ki=1e-4) and runs[23].params == dict(mass=0.6)
    assert runs[23].settings == dict(amplitude=0.18)
    # every combination once
    combos = {tuple(r.inputs.values()) for r in runs}
    assert len(combos) == 24


def test_grid_builds_the_runs_parameters_controller_and_reference():
    g = Grid(wb.IncrementalPID, gains={"kp": [8.0, 30.0]},
             controller_args={"ki": 1e-5, "kd": 1e-4}, params={"C": [0.5]},
             reference=wb.reference.pulse, reference_args={"period": 10.0})
    r = g.run(1)
    assert g.make_params(r) == wb.ServoParams().replace(C=0.5)
    c = g.make_controller(r)
    assert (c.kp, c.ki, c.kd) == (30.0, 1e-5, 1e-4)
    assert g.make_reference(r).settings["period"] == 10.0


def test_grid_without_dimensions_is_one_run():
    g = Grid(wb.IncrementalPID.table4)
    assert g.n_runs == 1 and g.dims == () and g.run(0).inputs == {}


def test_factory_forms_class_partial_lambda_classmethod():
    for f in (functools.partial(wb.IncrementalPID, ki=0.0, kd=0.0), lambda kp: pid(kp, 0.0)):
        assert Grid(f, gains={"kp": [1.0]}).make_controller(Grid(f, gains={"kp": [1.0]}).run(0)).kp == 1.0
    assert Grid(wb.RBFTunedPID.table5, params={"mass": [0.5]}).n_runs == 1


def test_specification_record_is_json_able():
    import json
    g = Grid(pid, gains={"kp": [4.0, 8.0], "ki": [0.0]}, params={"mass": [0.5]}, t_end=2.0,
             sensors=wb.Sensors.noisy())
    d = json.loads(json.dumps(g.as_dict()))
    assert d["kind"] == "grid" and d["gains"] == {"kp": [4.0, 8.0], "ki": [0.0]}
    assert d["controller"]["factory"].endswith(":pid") and d["base"]["mass"] == 0.5
    assert d["sensors"]["position"]["noise_std"] == 5e-6 and d["dims"] == ["kp", "ki", "mass"]


# ------------------------------------------------------------------------------ Monte-Carlo
DRAWS = {"C": Uniform.around(0.625, 0.15), "mass": Uniform(0.3, 1.0),
         "Ps": Normal(601325.0, 3e4), "beta": LogNormal(44.898, 0.2),
         "Fdf": Uniform(0.7, 0.95, per="Fsfmax"), "Fsfmax": Uniform.around(31.891, 0.3)}


def test_montecarlo_draws_come_from_each_runs_spawned_seed():
    mc = MonteCarlo(wb.IncrementalPID.table4, DRAWS, n=50, seed=11)
    children = np.random.SeedSequence(11).spawn(50)
    for i in (0, 7, 49):
        q = np.random.default_rng(children[i]).random(len(DRAWS))     # one number per field,
        names = sorted(DRAWS)                                         # fields in sorted order
        r = mc.run(i)
        assert r.params["mass"] == 0.3 + 0.7 * q[names.index("mass")]
        assert r.inputs["Fdf_per_Fsfmax"] == 0.7 + 0.25 * q[names.index("Fdf")]
        assert r.params["Fdf"] == r.inputs["Fdf_per_Fsfmax"] * r.params["Fsfmax"]
    assert mc.run(3) == MonteCarlo(wb.IncrementalPID.table4, dict(reversed(DRAWS.items())),
                                   n=50, seed=11).run(3)               # order of the dict
    assert mc.run(3) != MonteCarlo(wb.IncrementalPID.table4, DRAWS, n=50, seed=12).run(3)


def test_montecarlo_draws_stay_in_bounds_and_fields_ranges():
    mc = MonteCarlo(wb.IncrementalPID.table4,
                    {"C": Normal(0.95, 0.2), "mass": LogNormal(0.5, 1.0, hi=0.9),
                     "Ps": Uniform(4e5, 7e5)}, n=400, seed=0)
    rows = [mc.run(i).params for i in range(400)]
    c = np.array([r["C"] for r in rows])
    m = np.array([r["mass"] for r in rows])
    assert c.max() <= 1.0 and c.min() > 0.0 and (c > 0.95).mean() < 0.5   # cut at C <= 1
    assert m.max() <= 0.9 and m.min() > 0.0
    for r in rows:
        wb.ServoParams().replace(**r)                  # every draw is a valid parameter set


def test_truncated_normal_matches_its_distribution():
    # the truncated normal's median from 2000 draws against scipy's truncnorm (sampling
    # error of a median from 2000 draws: ~0.03 std)
    from scipy.stats import truncnorm
    mc = MonteCarlo(wb.IncrementalPID.table4, {"C": Normal(0.9, 0.2)}, n=2000, seed=3)
    c = np.array([mc.run(i).params["C"] for i in range(2000)])
    expect = truncnorm.median((-np.inf - 0.9) / 0.2, (1.0 - 0.9) / 0.2, loc=0.9, scale=0.2)
    assert abs(np.median(c) - expect) < 0.02


def test_sensor_noise_seed_is_the_runs_first_child():
    mc = MonteCarlo(wb.IncrementalPID.table4, {"mass": Uniform(0.3, 1.0)}, n=4, seed=5,
                    sensors=wb.Sensors.noisy(seed=99))
    s = mc.make_sensors(mc.run(2))
    assert s.seed.spawn_key == (2, 0) and s.seed.entropy == 5
    assert Grid(wb.IncrementalPID.table4).make_sensors(Grid(wb.IncrementalPID.table4).run(0)) \
        is None


def test_cases_split_names_and_fill_unchanged_values():
    cs = Cases(wb.IncrementalPID, [{"kp": 8.0}, {"kp": 30.0, "mass": 0.8}],
               controller_args={"ki": 1e-5, "kd": 1e-4}, labels=["a", "b"])
    assert cs.dims == ("case", "kp", "mass")
    assert cs.run(0).inputs == {"case": "a", "kp": 8.0, "mass": 0.5}
    assert cs.run(1).params == {"mass": 0.8} and cs.run(1).gains == {"kp": 30.0}


def test_field_range_text():
    assert field_range("C") == "(0, 1]"                    # dimensionless: no unit shown
    assert field_range("Fdf") == "[0, inf) N"


def test_outputs_band_labels():
    o = Outputs(bands=(1e-3, 5e-5))
    names = o.metric_names()
    assert "t_band_50um_max_s" in names and "edges_missed_1mm" in names
    assert "endstop_time_s" in names and "u_tv_V" in names


# ------------------------------------------------------------------------------ bad input
def _grid(**kw):
    return lambda: Grid(pid, **kw)


def _mc(draws, **kw):
    return lambda: MonteCarlo(wb.IncrementalPID.table4, draws, **{"n": 10, **kw})


BAD = [
    (_grid(gains={"kp": [1.0], "ki": [0.0]}, params={"mas": [0.4]}),
     r"params\['mas'\]: not a ServoParams field \(did you mean 'mass'\?\)"),
    (_grid(gains={"kp": [1.0], "ki": [0.0]}, params={"C": [0.5, 1.2]}),
     r"params\['C'\]: 1.2 is outside the documented range of C, \(0, 1\]$"),
    (_grid(gains={"kp": [1.0], "ki": [0.0]}, params={"mass": [-0.1]}),
     r"params\['mass'\]: -0.1 is outside the documented range of mass"),
    (_grid(gains={"kp": [], "ki": [0.0]}), r"gains\['kp'\]: empty list of values"),
    (_grid(gains={"kp": [1.0, 1.0], "ki": [0.0]}), r"gains\['kp'\]: 1.0 is repeated"),
    (_grid(gains={"kq": [1.0], "ki": [0.0]}),
     r"gains\['kq'\]: pid takes no argument 'kq'; it takes ki, kp"),
    (_grid(gains={"kp": [1.0]}), r"controller: pid needs ki, which neither gains nor"),
    (_grid(gains={"kp": [1.0], "ki": [0.0]}, params={"mass": [float("nan")]}),
     r"params\['mass'\]: values must be finite, got nan"),
    (_grid(gains={"kp": [1.0], "ki": [0.0]}, params={"mass": "0.5"}),
     r"params\['mass'\] must be a list of values"),
    (_grid(gains={"kp": [1.0], "ki": [0.0]}, settings={"amplitude": [0.1]},
           reference=wb.reference.pulse()), r"settings\['amplitude'\]: the reference is fixed"),
    (_grid(gains={"kp": [1.0], "ki": [0.0]}, settings={"amplitud": [0.1]},
           reference=wb.reference.pulse),
     r"settings\['amplitud'\]: pulse takes no argument 'amplitud' \(did you mean 'amplitude'"),
    (_mc({"C": Uniform(0.5, 1.2)}),
     r"draws\['C'\]: the upper bound 1.2 of uniform\(lo = 0.5, hi = 1.2\) is outside the "
     r"documented range of C"),
    (_mc({"C": {"dist": "uniform", "lo": 0.7, "hi": 0.6}}),
     r"draws\['C'\]: Uniform needs lo < hi, got lo = 0.7, hi = 0.6"),
    (_mc({"mass": {"dist": "normal", "mean": 0.5, "std": -0.1}}),
     r"draws\['mass'\]: Normal needs std > 0, got std = -0.1"),
    (_mc({"mass": {"dist": "lognormal", "median": 0.0, "sigma": 0.1}}),
     r"draws\['mass'\]: LogNormal needs median > 0"),
    (_mc({"mass": {"dist": "gauss", "mean": 0.5}}), r"draws\['mass'\]: dist must be one of"),
    (_mc({"mass": {"dist": "normal", "mean": 0.5, "sigma": 0.1}}),
     r"draws\['mass'\]: normal takes mean, std, lo, hi, per, got sigma"),
    (_mc({"C": Normal(1.5, 0.1)}), r"draws\['C'\]: the centre 1.5 of normal"),
    (_mc({"Fdf": Uniform(0.5, 0.9, per="Fdf")}), r"draws\['Fdf'\]: per='Fdf' must name another"),
    (_mc({"Fdf": Uniform(0.5, 0.9, per="Fsmax")}),
     r"draws\['Fdf'\].per\['Fsmax'\]: not a ServoParams field \(did you mean 'Fsfmax'\?\)"),
    (_mc({}), r"draws must be a non-empty dict"),
    (_mc({"mass": Uniform(0.3, 1.0)}, n=0), r"n must be an integer >= 1, got 0"),
    (lambda: Cases(wb.IncrementalPID.table4, []), r"cases must be a non-empty list of dicts"),
    (lambda: Cases(wb.IncrementalPID.table4, [{"mas": 0.4}]),
     r"cases\[0\]\['mas'\]: not a ServoParams field"),
    (lambda: Cases(wb.IncrementalPID.table4, [{}, {}], labels=["a", "a"]),
     r"labels must be distinct"),
    (lambda: Outputs(bands=(1e-3, 0.0)), r"bands must be > 0 m, got 0.0"),
    (lambda: Outputs(trace_window=(2.0, 1.0)), r"trace_window must have t0 < t1"),
    (_grid(gains={"kp": [1.0], "ki": [0.0]}, t_end=-1.0), r"t_end must be > 0 s, got -1.0"),
    (_grid(gains={"kp": [1.0], "ki": [0.0]}, y0=0.1), r"y0 must be inside the stroke"),
    (lambda: Grid(wb.IncrementalPID, gains={"kp": [1.0], "ki": [0.0], "kd": [0.0]},
                  params={"kp": [0.1]}), r"params\['kp'\]: not a ServoParams field"),
]


@pytest.mark.bad_input
@pytest.mark.parametrize("make,message", BAD, ids=[m[:50] for _, m in BAD])
def test_bad_specification_is_a_value_error_naming_the_entry(make, message):
    with pytest.raises(ValueError, match=message):
        make()


@pytest.mark.bad_input
@pytest.mark.parametrize("engine,message", [
    ("gpu", r"engine must be one of 'local', 'serial', 'threads', 'processes', 'dask'"),
    (3, r"engine must be a name"),
])
def test_bad_engine(engine, message):
    spec = Grid(wb.IncrementalPID.table4, t_end=0.01)
    with pytest.raises((ValueError, TypeError), match=message):
        wb.run_ensemble(spec, engine=engine)


@pytest.mark.bad_input
def test_bad_output_path_is_refused_before_any_run(tmp_path, monkeypatch):
    from workbench.ensemble import engines
    monkeypatch.setattr(engines, "execute", lambda *a, **k: pytest.fail("ran"))
    with pytest.raises(ValueError, match=r"path must end in .csv or .parquet"):
        wb.run_ensemble(Grid(wb.IncrementalPID.table4, t_end=0.01), out=tmp_path / "r.xlsx")
    assert math.isfinite(1.0) and not list(tmp_path.iterdir())
