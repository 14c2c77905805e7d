"""Controllers as C: every built-in compiled controller exports, compiles with the issue's
flags, and its C step gives the compiled kernel's commands bit for bit over the measurement
sequence of a recorded closed-loop run and over random inputs; a user's protocol controller
exports too; bad input is refused with a clear error."""
from __future__ import annotations

import numba
import numpy as np
import pytest

import workbench as wb
from analysis._user_controller import PressurePD
from workbench.controllers import registry
from workbench.export import controller_c, controller_source

from .conftest import BUILTIN, cname, requires_cc

#: Commands equal to this [V]: the C repeats the kernel's operations in its order (no fused
#: multiply-adds), so the expectation is bit for bit; the issue's bound is 1e-12 V.
U_TOL = 1e-12


@requires_cc
@pytest.mark.parametrize("name", BUILTIN)
def test_c_step_repeats_the_recorded_run_bit_for_bit(name, compiled_controllers,
                                                     recorded_runs):
    _, c = compiled_controllers[name]
    res, meas = recorded_runs[name]
    u, rec = c.run(res.r, meas, res.meta["u0"])
    assert np.max(np.abs(u - res.internals["u_raw"])) <= U_TOL
    np.testing.assert_array_equal(u, res.internals["u_raw"])
    for i, n in enumerate(c.internals):
        np.testing.assert_array_equal(rec[:, i], res.internals[n], err_msg=n)


def _random_inputs(rng, n, p):
    """References jumping between random targets, positions and pressures around them."""
    r = np.repeat(rng.uniform(-0.09, 0.09, n // 200 + 1), 200)[:n]
    y = np.clip(r + rng.normal(0.0, 0.02, n).cumsum() * 0.05, -0.1, 0.1)
    pa = rng.uniform(2.0e5, 6.0e5, n)
    pb = rng.uniform(2.0e5, 6.0e5, n)
    return r, np.column_stack([y, pa, pb, np.full(n, p.Ps)])


@requires_cc
@pytest.mark.parametrize("name", BUILTIN)
def test_c_step_equals_the_kernel_on_random_inputs(name, compiled_controllers):
    ctrl, c = compiled_controllers[name]
    rng = np.random.default_rng(abs(hash(name)) % 2 ** 32)
    r, meas = _random_inputs(rng, 3000, wb.ServoParams.consistent())
    u0 = 5.2
    u_c, rec_c = c.run(r, meas, u0)
    cp, cs = ctrl.pack(u0, 1e-3)
    rec = np.zeros(len(ctrl.internals))
    for k in range(r.size):
        u = ctrl.kernel(cp, cs, r[k], meas[k].copy(), rec)
        assert u_c[k] == u or (np.isnan(u) and np.isnan(u_c[k])), (k, u, u_c[k])
        np.testing.assert_array_equal(rec_c[k], rec)


@requires_cc
@pytest.mark.parametrize("name", ["lqr", "cascade", "sliding", "positional"])
def test_c_step_repeats_a_run_with_noisy_sensors(name, compiled_controllers):
    """The observers and filters on a rig-like measurement (noise, quantisation, lag)."""
    _, c = compiled_controllers[name]
    sensors = wb.Sensors.rig(seed=4)
    res = wb.simulate(wb.Plant(), registry.make(name), wb.reference.pulse(), 12.0,
                      sensors=sensors)
    u, _ = c.run(res.r, res.meas, res.meta["u0"])
    np.testing.assert_array_equal(u, res.internals["u_raw"])


@pytest.mark.parametrize("name", BUILTIN)
def test_header_carries_units_values_version_and_the_interface(name):
    ctrl = registry.make(name)
    files = controller_source(ctrl, cname(name))
    h = files[f"{cname(name)}.h"]
    assert "unit not declared" not in h
    assert f"workbench {wb.__version__}" in h and "Designed on:" in h
    assert f"void {cname(name)}_init({cname(name)}_state *s, double u0);" in h
    assert f"double {cname(name)}_step({cname(name)}_state *s, double r, " \
           "const double meas[4]);" in h
    c = files[f"{cname(name)}.c"]
    assert "#include <math.h>" in c and "malloc" not in c and "static double" in c
    # the same inputs give the same bytes
    assert controller_source(registry.make(name), cname(name)) == files


@requires_cc
def test_init_writes_the_start_command_where_pack_puts_it(compiled_controllers):
    """A bumpless start from another command than the probes of the export."""
    for name in ("pid", "cascade", "positional", "rbf"):
        ctrl, c = compiled_controllers[name]
        r = np.full(50, 0.01)
        meas = np.tile([0.0, 4e5, 4e5, 6.01325e5], (50, 1))
        u_c, _ = c.run(r, meas, 4.71)
        cp, cs = ctrl.pack(4.71, 1e-3)
        rec = np.zeros(len(ctrl.internals))
        u_py = [ctrl.kernel(cp, cs, r[k], meas[k].copy(), rec) for k in range(50)]
        np.testing.assert_array_equal(u_c, u_py)


@requires_cc
def test_an_open_loop_schedule_exports_and_plays_the_same_commands(tmp_path):
    """OpenLoop, the compiled schedule of voltages, played at another sample time."""
    rng = np.random.default_rng(7)
    ctrl = wb.OpenLoop(rng.uniform(4.0, 6.0, 300), Ts=2e-3)
    c = wb.export.compile_controller(ctrl, "schedule", directory=tmp_path)
    a = wb.simulate(wb.Plant(), ctrl, 0.0, 0.7)
    b = wb.simulate(wb.Plant(), c, 0.0, 0.7)
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.y, b.y)


# ------------------------------------------------------------------ a user's controller
@requires_cc
def test_a_users_controller_exports_and_runs_the_same_closed_loop(tmp_path):
    """The README's pressure PD, defined outside the library without units."""
    ctrl = PressurePD()
    c = wb.export.compile_controller(ctrl, "pressure_pd", directory=tmp_path)
    header = (tmp_path / "pressure_pd.h").read_text()
    assert "double kf;" in header and "[unit not declared] = 0.05" in header
    a = wb.simulate(wb.Plant(), ctrl, wb.reference.step(0.02), 2.0)
    b = wb.simulate(wb.Plant(), c, wb.reference.step(0.02), 2.0)
    np.testing.assert_array_equal(a.y, b.y)          # the same commands, the same plant
    np.testing.assert_array_equal(a.u, b.u)


def test_controller_c_writes_the_two_files_atomically(tmp_path):
    h, c = controller_c(wb.IncrementalPID.table4(), "pid", tmp_path)
    assert h.name == "pid.h" and c.name == "pid.c"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pid.c", "pid.h"]


# ------------------------------------------------------------------ bad input
class _BadPack(PressurePD):
    def pack(self, u0, Ts):
        cp, cs = super().pack(u0, Ts)
        return cp, 2.0 * cs


@numba.njit
def _tuple_kernel(cp, cs, r, meas, rec):
    return r, r


class _TupleOut(PressurePD):
    kernel = staticmethod(_tuple_kernel)


@pytest.mark.bad_input
@pytest.mark.parametrize("name", ["1pid", "pid-x", "", "double", "wb_pid", "p" * 49])
def test_bad_name_is_refused(name):
    with pytest.raises(ValueError, match="name must be a C identifier"):
        controller_source(wb.IncrementalPID.table4(), name)


@pytest.mark.bad_input
def test_name_of_the_wrong_type_is_refused():
    with pytest.raises(TypeError, match="name must be a str"):
        controller_source(wb.IncrementalPID.table4(), 3)


@pytest.mark.bad_input
@pytest.mark.parametrize("Ts", [0.0, -1e-3, float("nan")])
def test_bad_sample_time_is_refused(Ts):
    with pytest.raises(ValueError, match="Ts must be"):
        controller_source(wb.IncrementalPID.table4(), "pid", Ts)


@pytest.mark.bad_input
def test_a_python_controller_is_refused():
    ctrl = wb.position_only(lambda r, y: 5.0)
    with pytest.raises(TypeError, match="exports compiled controllers"):
        controller_source(ctrl, "p")


@pytest.mark.bad_input
def test_a_pack_that_uses_u0_otherwise_is_refused():
    with pytest.raises(ValueError, match=r"state entries \[0\] depend on u0 other than by "
                                         "copying it"):
        controller_source(_BadPack(), "bad")


@pytest.mark.bad_input
def test_a_kernel_that_returns_no_number_is_refused():
    with pytest.raises(TypeError, match="must return the (valve )?command u"):
        controller_source(_TupleOut(), "bad")


@pytest.mark.bad_input
@pytest.mark.parametrize("directory", ["/nonexistent/folder", 3])
def test_a_missing_folder_is_refused(directory):
    kind = ValueError if isinstance(directory, str) else TypeError
    with pytest.raises(kind, match="directory must be"):
        controller_c(wb.IncrementalPID.table4(), "pid", directory)
