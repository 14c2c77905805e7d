"""The plant's C: the right-hand side printed by sympy's C printer (from the same
common-subexpression elimination as ``_generated.py``) equals the compiled one bit for bit at
random states, for the base model and every model option; the plain C loop (the FMU's
integrator) equals the compiled integrator."""
from __future__ import annotations

import ctypes

import numpy as np
import pytest

import workbench as wb
from workbench.export import plant_loop_timing
from workbench.export._cmodel import model_functions
from workbench.export._compile import compile_shared
from workbench.export._types import F64, I64, Arr, Tup, ctype
from workbench.export.translate import Program
from workbench.model import variants

from .conftest import requires_cc

D = ctypes.POINTER(ctypes.c_double)
L = ctypes.POINTER(ctypes.c_longlong)

OPTIONS = [dict(spool=True), dict(heat="wall"), dict(heat="polytropic"), dict(lines=True),
           dict(centre="continuous"), dict(friction="zeroband_stop"),
           dict(friction="stribeck"), dict(friction="lugre"),
           dict(spool=True, heat="wall", lines=True, centre="continuous", friction="lugre")]


def _rhs_library(mod, folder):
    """rhs(x, side, mode, s, p, consts(u, side, p)) of the model `mod` in C, over a batch."""
    prog = Program("wbm_", model_functions(mod))
    X, A = Tup((F64,) * mod.NX), Arr(1)
    n_rhs, _ = prog.function(mod.rhs, (X, I64, I64, F64, A, Tup((F64,) * mod.N_CONSTS)))
    n_c, _ = prog.function(mod.consts, (F64, I64, A))
    nx = mod.NX
    src = "#include <math.h>\n" + prog.source([n_rhs, n_c]) + f"""
void batch(long long n, const double *x, const long long *side, const long long *mode,
           const double *s, double *p, const double *u, double *out)
{{
    wb_a1 pp;
    long long k;
    int i;
    pp.d = p;
    pp.n = 39;
    for (k = 0; k < n; k++) {{
        {ctype(X)} xx, d;
        for (i = 0; i < {nx}; i++) xx.a[i] = x[k * {nx} + i];
        d = {n_rhs}(xx, side[k], mode[k], s[k], pp, {n_c}(u[k], side[k], pp));
        for (i = 0; i < {nx}; i++) out[k * {nx} + i] = d.a[i];
    }}
}}
"""
    (folder / "rhs.c").write_text(src)
    lib = ctypes.CDLL(str(compile_shared([folder / "rhs.c"], folder / "librhs.so")))
    lib.batch.argtypes = [ctypes.c_longlong, D, L, L, D, D, D, D]
    return lib


def _check(options, folder, n=20000, seed=0):
    mod = variants.module(options)
    lib = _rhs_library(mod, folder)
    rng = np.random.default_rng(seed)
    plant = wb.Plant(model=options)
    op = plant.operating_point()
    x = np.tile(op.x, (n, 1))
    x[:, 0] = rng.uniform(-0.1, 0.1, n)
    x[:, 1] = rng.uniform(-1.0, 1.0, n)
    x[:, 2:4] = rng.uniform(1.0e5, 6.5e5, (n, 2))
    x[:, 4:] *= rng.uniform(0.9, 1.1, (n, mod.NX - 4))
    u = np.where(rng.random(n) < 0.3, 5.0 + rng.normal(0.0, 0.05, n), rng.uniform(0, 10, n))
    side = np.where(u >= 5.0, 0, 1).astype(np.int64)
    mode = rng.integers(0, 4, n).astype(np.int64)
    s = rng.choice([-1.0, 0.0, 1.0], n)
    p = wb.ServoParams.consistent().vector()
    out = np.zeros((n, mod.NX))
    lib.batch(n, x.ctypes.data_as(D), side.ctypes.data_as(L), mode.ctypes.data_as(L),
              s.ctypes.data_as(D), p.ctypes.data_as(D), u.ctypes.data_as(D),
              out.ctypes.data_as(D))
    for k in range(n):
        ref = mod.rhs(mod.as_state(x[k]), side[k], mode[k], s[k], p,
                      mod.consts(u[k], side[k], p))
        np.testing.assert_array_equal(out[k], ref, err_msg=f"sample {k}")


@requires_cc
def test_printed_rhs_equals_the_compiled_one_bit_for_bit(tmp_path):
    _check(None, tmp_path)


@requires_cc
@pytest.mark.slow
@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: wb.ModelOptions(**o).tag)
def test_printed_rhs_of_every_model_option_equals_the_compiled_one(options, tmp_path):
    _check(options, tmp_path, n=5000, seed=1)


@requires_cc
@pytest.mark.parametrize("u", [10.0, 5.2, 0.0])
def test_the_plain_c_loop_ends_where_the_compiled_integrator_ends(u):
    out = plant_loop_timing(samples=3000, u=u, repeat=1)
    plant = wb.Plant()
    kern = plant.kernels
    x = kern.model.as_state(plant.operating_point().x)
    events = 0
    for _ in range(3000):
        x, nev = kern.advance(x, u, plant.p, 1e-3, 3)
        events += nev
    np.testing.assert_array_equal(out["x_final"], np.array(x))
    assert out["events"] == events and out["ns_per_substep"] > 0.0


@pytest.mark.bad_input
@pytest.mark.parametrize("kwargs, message", [
    (dict(samples=0), "samples must be an integer >= 1"),
    (dict(u=[np.nan]), "u must be a finite command"),
    (dict(Ts=-1.0), "Ts must be > 0"),
], ids=["samples", "u", "Ts"])
def test_bad_arguments_of_plant_loop_timing_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        plant_loop_timing(**kwargs)
