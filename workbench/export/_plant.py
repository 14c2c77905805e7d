"""The plant's C: the workbench's own integrator and friction guards, translated.

:func:`plant_program` binds the template :func:`sample` (one sample of the loop of
:func:`workbench.simulate` for a held command) to a generated model's compiled numerics
(:func:`workbench.model.compiled.kernels`) and translates it with
:class:`~workbench.export.translate.Program`: the hybrid integrator (RK4 substeps, the located
friction and end-stop switches of :mod:`workbench.model.hybrid`), the friction law's guards, the
valve's saturation and the model's state arithmetic come from their Python source; the
right-hand side itself from sympy's C printer (:mod:`._cmodel`). The FMU
(:mod:`workbench.export.fmu`) and the plain C loop of :func:`workbench.export.plant_loop_timing`
run this code.
"""
from __future__ import annotations

import sys
from types import SimpleNamespace

from .._jit import specialise, template
from ..params import valve_flow
from ._types import F64, I64, Arr, Tup, ctype

__all__ = ["sample", "plant_program", "TEMPLATES"]

#: Bound by specialisation: the generated model, its integrator, classification, state check.
model = None
advance = None
classify = None
state_ok = None

TEMPLATES = ("sample",)


@template
def sample(x, u, p, Ts, nsub):
    """One sample of the loop for the held command u [V]: the integrator over Ts [s] with nsub
    RK4 substeps, the loop's state check, and the friction mode of the new state with the reset
    it implies (as :func:`workbench.simulate` records the next sample). Returns (state, mode,
    switches located, state ok)."""
    ym = 0.5 * p[model.I_stroke] * (1.0 + 1e-9)       # as workbench.simulate.loop.run
    x, nev = advance(x, u, p, Ts, nsub)
    ok = state_ok(x, ym)
    mode, s, x = classify(x, p)
    return x, mode, nev, ok


def plant_program(module, prefix: str = "wbm_", fmu: bool = True) -> SimpleNamespace:
    """The translated plant of the generated model `module`: a namespace with the C ``source``
    (typedefs, helpers, functions, all ``static``), the C names ``sample``, ``classify`` and
    ``valve_flow`` (``valve_flow(q1, q2, q3, q4, a)``, Eq. 4's flow for the parameter check),
    the C types ``state`` (the state tuple) and ``sample_ret``/``classify_ret``, and ``nx``.
    Without `fmu` the source holds ``sample`` and what it calls only."""
    from ..model.compiled import kernels, model_tag
    from ..simulate import loop
    from ._cmodel import model_functions
    from .translate import Program
    kern = kernels(module)
    tag = f"export_{model_tag(module)}"
    ok = specialise(loop, ("state_ok",), {"model": module}, tag, cache=False).state_ok
    fns = specialise(sys.modules[__name__], TEMPLATES,
                     {"model": module, "advance": kern.advance, "classify": kern.classify,
                      "state_ok": ok}, tag, cache=False)
    prog = Program(prefix, model_functions(module, prefix))
    X, A = Tup((F64,) * module.NX), Arr(1)
    n_sample, r_sample = prog.function(fns.sample, (X, F64, A, F64, I64))
    n_class, r_class = prog.function(kern.classify, (X, A))
    n_q, _ = prog.function(valve_flow, (F64,) * 5)
    prog.use_type(X)
    src = prog.source([n_sample, n_class, n_q] if fmu else [n_sample])
    return SimpleNamespace(source=src, sample=n_sample, classify=n_class, valve_flow=n_q,
                           state=ctype(X), sample_ret=ctype(r_sample),
                           classify_ret=ctype(r_class), nx=module.NX,
                           sample_types=r_sample, classify_types=r_class)
