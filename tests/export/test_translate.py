"""The translator from the compiled kernels' Python subset to C99: every construct of the
documented subset gives the C the same numbers as numba, bit for bit, and every construct
outside it is a TypeError naming the construct, the function and the line."""
from __future__ import annotations

import inspect
import math

import numba
import numpy as np
import pytest

import workbench as wb
from workbench.export.translate import Program, UnsupportedError
from workbench.export._types import F64, Arr

from .conftest import requires_cc

FLAG_OFF = False
SCALE = 2.5
N_OUT = 40


@numba.njit
def _pair(a, b=3.0):
    """A helper with a default argument, returning a tuple."""
    return a + b, a * b


@numba.njit
def _fill(arr, v):
    """A helper without a return value, writing into an array."""
    for i in range(arr.shape[0]):
        arr[i] = v * i


@numba.njit
def _views(cs):
    return cs[0:2], cs[2:8].reshape((2, 3)), cs[-2:]


@numba.njit
def arithmetic_kernel(cp, cs, r, meas, rec):
    """Arithmetic of floats and ints with Python's semantics (rec receives the results)."""
    a, b = meas[0], meas[1]
    i = int(cp[0])
    j = int(cp[1])
    rec[0] = a / b + a // b + a % b
    rec[1] = float(i // j) + float(i % j) + i / j
    rec[2] = a ** 2 + a ** 3 + b ** -2 + a ** 5 + a ** i + abs(a) ** b
    rec[3] = max(a, b) - min(a, b, r) + max(i, j) + abs(i - j)
    rec[4] = math.sqrt(abs(a)) + math.exp(-abs(b)) + math.log(abs(a) + 1.0) + math.tanh(b)
    rec[5] = math.atan2(a, b) + math.hypot(a, b) + math.copysign(1.0, b) + math.floor(a)
    rec[6] = math.ceil(b) + math.trunc(a) + round(a) + SCALE * math.pi - math.inf * 0.0 * 0.0
    rec[7] = (1.0 if a < b < r else -1.0) + (2.0 if not (a > 0.0 and b > 0.0) else 0.5)
    rec[8] = (1.0 if bool(i) else 0.0) + (1.0 if (a == b or a != r) else 0.0) + (i << 2) \
        + (j >> 1) + (i & 6) + (i ^ j)
    rec[9] = -a + +b - (1 / 96) * 3.0 + 2 * i - i * 0.5
    x = a
    x += 1.0
    x *= b
    x -= r
    x /= 3.0
    rec[10] = x
    k = 7
    k //= 2
    k %= 3
    rec[11] = k
    return a + b


@numba.njit
def control_kernel(cp, cs, r, meas, rec):
    """Branches, loops, tuples, views and helpers."""
    acc = 0.0
    n = int(cp[0])
    for i in range(n):
        if i == 2:
            continue
        elif i > 6:
            break
        else:
            acc += i
    for i in range(10, 2, -3):
        acc += 0.5 * i
    for i in range(1, 4):
        acc -= i
    w = 0
    while w < 5:
        w += 1
        if w == 3:
            break
    rec[0] = acc + w
    s, p = _pair(meas[0])
    s2, p2 = _pair(meas[0], meas[1])
    s, p = p, s                                      # a swap through temporaries
    rec[1] = s - p + s2 * p2
    t = (meas[0], meas[1], meas[2])
    rec[2] = t[0] + t[-1] + t[n % 3]
    head, grid, tail = _views(cs)
    grid[1, 2] += head[0]
    rec[3] = grid[1, 2] + grid[0, 0] * tail[1] + cs[-1] + len(head) + grid.shape[1]
    m, q = grid.shape
    rec[4] = m * 10 + q + head.size
    _fill(cs[8:], r)
    rec[5] = cs[9] + cs[-1]
    row = grid[1]
    rec[6] = row[0] + row[-1]
    if FLAG_OFF:                                     # pruned: never translated
        z = np.empty(3)
        rec[7] = z[0]
    return rec[0] + rec[1]


def _protocol(kernel, n_cp, n_cs, n_rec):
    class C(wb.CompiledController):
        internals = tuple(f"o{i}" for i in range(n_rec))
        param_names = tuple(f"p{i}" for i in range(n_cp))
        state_names = tuple(f"s{i}" for i in range(n_cs))

        def __init__(self, cp, cs):
            self.cp, self.cs = np.asarray(cp, float), np.asarray(cs, float)

        def pack(self, u0, Ts):
            return self.cp.copy(), self.cs.copy()
    C.kernel = staticmethod(kernel)
    return C


def _compare(kernel, cp, cs, n_rec, rng, n=300, tmp_path=None):
    """Feed the kernel and its C the same random sequences; return the largest difference
    of the commands and of the recorded values (NaN where both are NaN counts as equal)."""
    ctrl = _protocol(kernel, len(cp), len(cs), n_rec)(cp, cs)
    c = wb.export.compile_controller(ctrl, "k", directory=tmp_path)
    r = rng.uniform(-2.0, 2.0, n)
    meas = rng.uniform(-3.0, 3.0, (n, 4))
    meas[::7, 1] = meas[::7, 0]                     # equal operands now and then
    u_c, rec_c = c.run(r, meas, 5.0)
    pc, ps = ctrl.pack(5.0, 1e-3)
    rec = np.zeros(n_rec)
    u_py, rec_py = np.empty(n), np.empty((n, n_rec))
    for k in range(n):
        u_py[k] = kernel(pc, ps, r[k], meas[k].copy(), rec)
        rec_py[k] = rec
    return u_py, u_c, rec_py, rec_c


@requires_cc
@pytest.mark.parametrize("kernel, cp, cs", [
    (arithmetic_kernel, [7.0, -3.0], [0.0]),
    (arithmetic_kernel, [-9.0, 4.0], [0.0]),
    (control_kernel, [9.0], np.arange(12.0)),
    (control_kernel, [4.0], np.arange(12.0) - 5.0),
], ids=["arith1", "arith2", "control1", "control2"])
def test_subset_constructs_give_numbas_numbers_bit_for_bit(kernel, cp, cs, tmp_path):
    rng = np.random.default_rng(20)
    u_py, u_c, rec_py, rec_c = _compare(kernel, cp, cs, 12, rng, tmp_path=tmp_path)
    # bit for bit: the C performs numba's operations in numba's order (no fused multiply-adds)
    np.testing.assert_array_equal(u_c, u_py)
    np.testing.assert_array_equal(rec_c, rec_py)


@numba.njit
def math_kernel(cp, cs, r, meas, rec):
    """Every math function of the subset at meas[0] (in (0, 1)) and meas[1] (in (-3, 3))."""
    a, b = meas[0], meas[1]
    rec[0] = math.sqrt(a) + math.exp(b) + math.log(a) + math.log10(a) + math.log2(a)
    rec[1] = math.log1p(a) + math.expm1(b) + math.sin(b) + math.cos(b) + math.tan(b)
    rec[2] = math.asin(a) + math.acos(a) + math.atan(b) + math.atan2(b, a) + math.sinh(b)
    rec[3] = math.cosh(b) + math.tanh(b) + math.asinh(b) + math.acosh(1.0 + a) + math.atanh(a)
    rec[4] = math.hypot(a, b) + math.fabs(b) + math.copysign(a, b) + math.pow(a, b)
    rec[5] = np.sqrt(a) + np.exp(b) + np.log(a) + np.tanh(b) + np.abs(b)
    rec[6] = np.floor(b) + np.ceil(b) + np.rint(b * 3.0) + np.sign(b) + np.hypot(a, b)
    rec[7] = (1.0 if math.isfinite(b) else 0.0) + (2.0 if math.isnan(b) else 0.0) + \
        (4.0 if np.isinf(b) else 0.0)
    rec[8] = a ** b + b ** 2 + (a + b) ** 7 + np.arctan2(a, b) + np.sin(b)
    # constant float exponents, which LLVM rewrites without pow (and so must the C)
    rec[9] = a ** 0.5 + b ** 2.0 + a ** -1.0 + math.pow(b, 2.0) + b ** 1.0 + b ** 0.0
    return rec[0]


@requires_cc
def test_every_math_function_equals_numbas_bit_for_bit(tmp_path):
    """numba calls the C library's functions for these (llvm intrinsics or libm), so the C
    gets the same bits; a function numba implements itself would fail here."""
    rng = np.random.default_rng(3)
    ctrl = _protocol(math_kernel, 1, 1, 10)([0.0], [0.0])
    c = wb.export.compile_controller(ctrl, "m", directory=tmp_path)
    n = 2000
    meas = np.column_stack([rng.uniform(1e-6, 1.0 - 1e-6, n), rng.uniform(-3, 3, n),
                            np.zeros(n), np.zeros(n)])
    r = np.zeros(n)
    _, rec_c = c.run(r, meas, 5.0)
    rec = np.zeros(10)
    for k in range(n):
        math_kernel(np.zeros(1), np.zeros(1), 0.0, meas[k].copy(), rec)
        np.testing.assert_array_equal(rec_c[k], rec)


def test_generated_c_is_deterministic():
    one = Program("x_")
    two = Program("x_")
    A = Arr(1)
    n1, _ = one.function(control_kernel, (A, A, F64, A, A))
    n2, _ = two.function(control_kernel, (A, A, F64, A, A))
    assert one.source([n1]) == two.source([n2])


# ------------------------------------------------------------------ outside the subset
@numba.njit
def k_alloc(cp, cs, r, meas, rec):
    tmp = np.empty(3)
    return tmp[0]


@numba.njit
def k_kwarg(cp, cs, r, meas, rec):
    a, b = _pair(r, b=2.0)
    return a


@numba.njit
def k_global_array(cp, cs, r, meas, rec):
    return _TABLE[0] * r


_TABLE = np.array([1.0, 2.0])


@numba.njit
def k_string(cp, cs, r, meas, rec):
    s = "a"
    return r


@numba.njit
def k_method(cp, cs, r, meas, rec):
    return cp.sum()


@numba.njit
def k_for_else(cp, cs, r, meas, rec):
    for i in range(3):
        r += i
    else:
        r -= 1.0
    return r


@numba.njit
def k_tuple_store(cp, cs, r, meas, rec):
    t = (r, r)
    t[0] = 1.0
    return t[1]


@numba.njit
def k_bool_value(cp, cs, r, meas, rec):
    x = r or cp[0]
    return x


@numba.njit
def k_builtin(cp, cs, r, meas, rec):
    return sum((r, r))


@numba.njit
def k_no_return(cp, cs, r, meas, rec):
    if r > 0.0:
        return r


@numba.njit
def k_slice_step(cp, cs, r, meas, rec):
    return cp[::2][0]


_CASES = [
    (k_alloc, "a call of 'empty'"),
    (k_kwarg, "keyword arguments"),
    (k_global_array, "the module-level array '_TABLE'"),
    (k_string, "the constant 'a'"),
    (k_method, r"the array method \.sum\(\)"),
    (k_for_else, r"for \.\.\. else"),
    (k_tuple_store, "assignment to a tuple element"),
    (k_bool_value, "and/or on a non-boolean value"),
    (k_builtin, "a call of 'sum'"),
    (k_no_return, "a function that can end without returning a value"),
    (k_slice_step, "a slice with a step"),
]


@pytest.mark.bad_input
@pytest.mark.parametrize("kernel, what", _CASES, ids=[k.__name__ for k, _ in _CASES])
def test_construct_outside_the_subset_names_construct_function_and_line(kernel, what):
    A = Arr(1)
    _, first = inspect.getsourcelines(kernel.py_func)
    with pytest.raises(UnsupportedError, match=rf"{kernel.__name__} .*line \d+: {what}") as exc:
        Program("t_").function(kernel, (A, A, F64, A, A))
    line = int(str(exc.value).split("line ")[1].split(":")[0])
    assert first < line <= first + 8                   # inside the kernel's own lines
    assert isinstance(exc.value, TypeError)


@pytest.mark.bad_input
def test_recursion_is_refused():
    @numba.njit
    def down(x):
        return x if x < 1.0 else down(x - 1.0)
    with pytest.raises(UnsupportedError, match="recursion"):
        Program("t_").function(down, (F64,))


@pytest.mark.bad_input
def test_a_python_object_that_is_not_a_function_is_refused():
    with pytest.raises(UnsupportedError, match="not a numba-compiled or Python function"):
        Program("t_").function(3.0, (F64,))
