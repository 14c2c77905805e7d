"""The controller protocol (workbench.controllers.base): a user's compiled controller defined
here, outside the library, runs compiled and equals its pure-Python twin; a controller using
the chamber pressures; malformed controllers are TypeErrors before any compiled code runs."""
import math
import sys

import numba
import numpy as np
import pytest

import workbench as wb
from workbench.controllers.base import PA, PB, PS, Y, Layout, check_compiled, position_only
from workbench.simulate.loop import compiled_loop, kernel_is_builtin


# ------------------------------------------------------------------ a user's controller
@numba.njit
def pressure_pd(cp, cs, r, meas, rec):
    """P on the position error plus damping from the measured pressure difference, around the
    start voltage: u = u0 + kp e - kf (A (Pa - Pb)) [V]; cp = [kp V/m, kf V/N, A m^2]."""
    e = r - meas[Y]
    force = cp[2] * (meas[PA] - meas[PB])
    u = cs[0] + cp[0] * e - cp[1] * force
    rec[0] = e
    rec[1] = force
    return u


class PressurePD(wb.CompiledController):
    kernel = staticmethod(pressure_pd)
    param_names = ("kp", "kf", "A")
    state_names = ("u0",)
    internals = ("e", "force")

    def __init__(self, kp=300.0, kf=0.05, A=490.87e-6):
        self.kp, self.kf, self.A = kp, kf, A

    def pack(self, u0, Ts):
        return np.array([self.kp, self.kf, self.A]), np.array([u0])


class PressurePDPython:
    """The same arithmetic in plain Python: the twin."""

    def __init__(self, kp=300.0, kf=0.05, A=490.87e-6):
        self.kp, self.kf, self.A = kp, kf, A

    def reset(self, u0):
        self.u0 = u0

    def step(self, r, meas):
        e = r - meas[Y]
        force = self.A * (meas[PA] - meas[PB])
        return self.u0 + self.kp * e - self.kf * force, {"e": e, "force": force}


def test_user_compiled_controller_equals_its_python_twin():
    """10 s of the pulse on the consistent preset: the compiled loop specialised on a kernel
    defined in this test module, against the Python loop; the same floating-point operations
    in the same order (tolerance 1e-12 m as the protocol promises; in practice identical)."""
    ref = wb.reference.pulse()
    a = wb.simulate(wb.Plant(), PressurePD(), ref, 10.0)
    b = wb.simulate(wb.Plant(), PressurePDPython(), ref, 10.0)
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.internals["force"], b.internals["force"], rtol=0, atol=1e-9)
    assert np.ptp(a.y) > 0.05                     # it moved through the edge at 2 s
    assert not kernel_is_builtin(pressure_pd)     # compiled per process, not cached on disk


def test_the_pressure_measurements_reach_the_kernel():
    res = wb.simulate(wb.Plant(), PressurePD(), wb.reference.step(0.02), 1.0)
    p = wb.ServoParams.consistent()
    np.testing.assert_allclose(res.internals["force"], p.A * (res.pa - res.pb), rtol=1e-12)


def test_noisy_pressure_sensors_feed_the_kernel():
    sensors = wb.Sensors(pressure=wb.PressureSensor(noise_std=1e3), seed=5)
    res = wb.simulate(wb.Plant(), PressurePD(), wb.reference.step(0.02), 0.5, sensors=sensors)
    p = wb.ServoParams.consistent()
    # the kernel saw the measured pressures, not the true ones
    seen = res.internals["force"] / p.A
    np.testing.assert_allclose(seen, res.meas[:, PA] - res.meas[:, PB], rtol=0, atol=1e-6)
    assert np.std(seen - (res.pa - res.pb)) > 500.0       # ~1.4 kPa of noise on the difference


def test_the_supply_pressure_is_measured():
    @numba.njit
    def supply_echo(cp, cs, r, meas, rec):
        rec[0] = meas[PS]
        return cs[0]

    class Echo(wb.CompiledController):
        kernel = staticmethod(supply_echo)
        state_names = ("u0",)
        internals = ("ps",)

        def pack(self, u0, Ts):
            return np.zeros(0), np.array([u0])

    res = wb.simulate(wb.Plant(), Echo(), 0.0, 0.01)
    np.testing.assert_array_equal(res.internals["ps"], wb.ServoParams.consistent().Ps)


def test_compiled_loops_are_made_once_per_kernel():
    kern = wb.Plant().kernels
    assert compiled_loop(kern, pressure_pd) is compiled_loop(kern, pressure_pd)
    assert kernel_is_builtin(wb.IncrementalPID.kernel)


def test_the_python_interface_of_a_compiled_controller():
    c = PressurePD(kp=100.0, kf=0.0)
    c.reset(5.0)
    assert c.step(0.01, [0.0, 3e5, 3e5, 6e5]) == pytest.approx(6.0)
    assert c.last == {"e": 0.01, "force": 0.0}
    assert c.state == {"u0": 5.0}


def test_position_only_adapter():
    ctrl = position_only(lambda r, y: 5.0 + 100.0 * (r - y))
    res = wb.simulate(wb.Plant(), ctrl, wb.reference.step(0.01), 0.01)
    np.testing.assert_allclose(res.u_raw if hasattr(res, "u_raw") else res.internals["u_raw"],
                               5.0 + 100.0 * (res.r - res.y))
    with pytest.raises(TypeError, match="position_only needs a controller"):
        position_only(3.0)


def test_a_position_only_controller_unwrapped_gets_a_hint():
    class Old:
        def step(self, r, y):
            return 5.0 + 100.0 * (r - y)
    with pytest.raises(TypeError, match=r"wrap a position-only controller with "
                                        r"wb.position_only"):
        wb.simulate(wb.Plant(), Old(), 0.0, 0.01)


# ------------------------------------------------------------------ malformed controllers
@numba.njit
def three_args(cp, cs, r):
    return 5.0


class Good(wb.CompiledController):
    kernel = staticmethod(pressure_pd)
    param_names = ("kp", "kf", "A")
    state_names = ("u0",)
    internals = ("e", "force")

    def pack(self, u0, Ts):
        return np.array([1.0, 0.0, 1e-4]), np.array([u0])


def _variant(**attrs):
    return type("Bad", (Good,), attrs)()


MALFORMED = [
    (type("IntKernel", (), {"kernel": 1})(), r"IntKernel.kernel must be a numba-compiled function"),
    (_variant(kernel=staticmethod(lambda cp, cs, r, meas, rec: 5.0)),
     r"kernel must be a numba-compiled function"),
    (_variant(kernel=staticmethod(three_args)), r"kernel must take 5 arguments .*takes 3"),
    (type("NoPack", (), {"kernel": staticmethod(pressure_pd), "internals": ()})(),
     r"NoPack follows the compiled protocol .* has no pack\(\) method"),
    (_variant(internals=["e", "force"]), r"internals must be a tuple of str"),
    (_variant(internals=("e", "e")), r"internals has a repeated name"),
    (_variant(param_layout=lambda self: ("kp", 3)), r"param_layout\(\) must return a Layout"),
    (_variant(pack=lambda self, u0, Ts: [1.0, 2.0]), r"pack\(u0, Ts\) must return \(cp, cs\)"),
    (_variant(pack=lambda self, u0, Ts: ([1.0, 0.0, 1e-4], np.array([u0]))),
     r"must return numpy arrays, got list for cp"),
    (_variant(pack=lambda self, u0, Ts: (np.array([1, 0, 1]), np.array([u0]))),
     r"must return 1-D float64 arrays, got cp of dtype int64"),
    (_variant(pack=lambda self, u0, Ts: (np.zeros((3, 1)), np.array([u0]))),
     r"got cp of dtype float64 and shape \(3, 1\)"),
    (_variant(pack=lambda self, u0, Ts: (np.zeros(2), np.array([u0]))),
     r"cp has 2 entries but its layout declares 3"),
    (_variant(pack=lambda self, u0, Ts: (np.zeros(3), np.zeros(4))),
     r"cs has 4 entries but its layout declares 1"),
]


@pytest.mark.bad_input
@pytest.mark.parametrize("ctrl, match", MALFORMED)
def test_malformed_controllers_are_type_errors_before_any_compiled_code(ctrl, match,
                                                                         monkeypatch):
    calls = []
    run = sys.modules["workbench.simulate.run"]
    monkeypatch.setattr(run, "compiled_loop", lambda *a: calls.append(a))
    with pytest.raises(TypeError, match=match):
        wb.simulate(wb.Plant(), ctrl, 0.0, 0.01)
    assert calls == []                                   # the loop was never built or run


@pytest.mark.bad_input
def test_a_non_finite_parameter_array_is_refused():
    bad = _variant(pack=lambda self, u0, Ts: (np.array([math.nan, 0.0, 1e-4]), np.array([u0])))
    with pytest.raises(ValueError, match="the parameter array cp is not finite"):
        check_compiled(bad, 5.0, 1e-3)


@pytest.mark.bad_input
@pytest.mark.parametrize("blocks, match", [
    ((("a", -1),), r"a layout block must be \(name, size >= 0\)"),
    ((("a", 1), ("a", 2)), r"layout name 'a' appears twice"),
    ((("a", 1.5),), r"a layout block must be"),
    (("a",), r"a layout block must be"),
])
def test_bad_layouts(blocks, match):
    with pytest.raises(TypeError, match=match):
        Layout(blocks)


# ------------------------------------------------------------------ a user's kernel is guarded
@numba.njit
def _writes_past_rec(cp, cs, r, meas, rec):
    rec[0] = 1.0                 # declares no internals: rec has no entry
    rec[1] = 2.0
    return cs[0]


@numba.njit
def _helper_writes_past(rec):
    rec[3] = 1.0


@numba.njit
def _calls_a_bad_helper(cp, cs, r, meas, rec):
    _helper_writes_past(rec)
    return cs[0]


@numba.njit
def _reads_past_cp(cp, cs, r, meas, rec):
    return cs[0] + cp[5]


@numba.njit
def _returns_a_tuple(cp, cs, r, meas, rec):
    return cs[0], 1.0


@numba.njit
def _does_not_type_check(cp, cs, r, meas, rec):
    return cp + "volts"


def _user(kernel, internals=()):
    return type("UserCtrl", (Good,), {"kernel": staticmethod(kernel), "internals": internals})()


@pytest.mark.bad_input
@pytest.mark.parametrize("kernel", [_writes_past_rec, _calls_a_bad_helper, _reads_past_cp],
                         ids=["writes-past-rec", "helper-writes-past", "reads-past-cp"])
def test_a_user_kernel_indexing_outside_its_arrays_is_a_type_error_naming_the_sizes(kernel):
    """Issue 19, item 3: the kernel's accesses are bounds-checked (and its own jitted helpers'),
    so an under-declared layout is a TypeError naming the field counts, never a write into
    memory the kernel does not own."""
    with pytest.raises(TypeError, match=r"UserCtrl.kernel indexed outside its arrays .*cp has 3 "
                                        r"entries .*cs 1 .*rec 0 \(one per name in internals\)"):
        wb.simulate(wb.Plant(), _user(kernel), 0.0, 0.01)
    with pytest.raises(TypeError, match="indexed outside its arrays"):   # the Python interface
        _user(kernel).step(0.0, 0.0)


@pytest.mark.bad_input
def test_a_user_kernel_returning_a_tuple_is_a_type_error():
    """Issue 19, item 9: not numba's TypingError from inside workbench/simulate/loop.py."""
    with pytest.raises(TypeError, match=r"UserCtrl.kernel must return the valve command u \[V\] "
                                        r"as a number, returns UniTuple\(float64 x 2\)"):
        wb.simulate(wb.Plant(), _user(_returns_a_tuple), 0.0, 0.01)


@pytest.mark.bad_input
def test_a_user_kernel_that_does_not_type_check_is_a_type_error_naming_its_line():
    with pytest.raises(TypeError, match=r"UserCtrl.kernel does not compile for the loop's "
                                        r"arguments .*test_protocol.py\", line \d+") as info:
        wb.simulate(wb.Plant(), _user(_does_not_type_check), 0.0, 0.01)
    assert "loop.py" not in str(info.value)


def test_a_guarded_user_kernel_runs_the_same_numbers():
    """The bounds checks change no arithmetic: the guarded user kernel equals the same
    arithmetic as a package-style unchecked call of its py_func."""
    from workbench.controllers.base import guard_kernel
    guarded = guard_kernel(pressure_pd, "PressurePD")
    assert guarded is not pressure_pd and guard_kernel(pressure_pd, "PressurePD") is guarded
    assert guard_kernel(wb.IncrementalPID.kernel, "pid") is wb.IncrementalPID.kernel
    rng = np.random.default_rng(3)
    cp = np.array([300.0, 0.05, 490.87e-6])
    for _ in range(20):
        meas = np.array([rng.uniform(-0.1, 0.1), *rng.uniform(2e5, 6e5, 2), 6.01325e5])
        cs1, cs2, rec1, rec2 = np.array([5.0]), np.array([5.0]), np.zeros(2), np.zeros(2)
        r = rng.uniform(-0.1, 0.1)
        assert guarded(cp, cs1, r, meas, rec1) == pressure_pd(cp, cs2, r, meas, rec2)
        assert np.array_equal(rec1, rec2)


# ------------------------------------------------------------------ the hand interface
def _catalogue():
    from workbench.controllers import registry
    return [(n, registry.make(n)) for n in registry.NAMES]


_MEAS = [0.0, 5e5, 5e5, 6.01325e5]


@pytest.mark.bad_input
@pytest.mark.parametrize("name, ctrl", _catalogue(), ids=[n for n, _ in _catalogue()])
@pytest.mark.parametrize("r, meas, match", [
    (math.nan, _MEAS, r"r must be finite \[m\], got nan"),
    (math.inf, _MEAS, r"r must be finite \[m\], got inf"),
    (0.0, [math.nan, 5e5, 5e5, 6.01325e5], r"meas\[y\] must be finite \[m\], got nan"),
    (0.0, math.nan, r"meas\[y\] must be finite \[m\], got nan"),
    (0.0, [0.0, 5e5, -math.inf, 6.01325e5], r"meas\[pb\] must be finite \[Pa\], got -inf"),
], ids=["r nan", "r inf", "y nan", "position nan", "pb -inf"])
def test_step_by_hand_refuses_a_reference_or_measurement_that_is_not_finite(name, ctrl, r, meas,
                                                                           match):
    """IncrementalPID.step(nan, 0) returned nan; every controller of the catalogue refuses it
    in the Python interface (the compiled loop itself is not checked: its inputs are the
    plant's state)."""
    with pytest.raises(ValueError, match=match):
        ctrl.step(r, meas)
    assert math.isfinite(ctrl.step(0.001, _MEAS))          # the controller is still usable


@pytest.mark.bad_input
@pytest.mark.parametrize("make", [wb.ForceCascade.tuned, wb.SlidingMode.design,
                                  wb.design.lqr], ids=["cascade", "sliding", "lqr"])
def test_a_pressure_controller_given_only_a_position_says_what_it_needs(make):
    c = make()
    with pytest.raises(ValueError, match=r"\.step uses the measurements left unknown \(nan: pa, "
                                         r"pb, ps\): pass meas as the vector \[y, pa, pb, ps\]"):
        c.step(0.01, 0.0)
    assert math.isfinite(c.step(0.01, _MEAS))             # the refused sample left no trace


def test_a_position_controller_given_only_a_position_still_works():
    assert wb.IncrementalPID.table4().step(0.01, 0.0) == pytest.approx(5.0 + 8.0 * 0.01 + 1e-5 *
                                                                       0.01 + 1e-4 * 0.01,
                                                                       rel=1e-12)
