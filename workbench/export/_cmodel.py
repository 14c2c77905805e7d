"""The plant's right-hand side as C, through sympy's C printer, from the same symbolic source
and the same common-subexpression elimination as the generated module.

:func:`model_functions` derives the model of a combination of options
(:func:`workbench.symbolic.derive`), splits each valve side's rates exactly as
:mod:`workbench.codegen` does for ``_generated.py`` (:func:`workbench.codegen._side_parts`), and
prints ``consts_<side>`` and ``core_<side>_<mode>`` with :class:`CPrinter`: sympy's
``C99CodePrinter`` with the few printing rules that differ from the Python printer set to
compute what numba computes (integer powers as numba's multiplication, ``max``/``min`` and
``sign`` in Python's order, pi as its double, no math.h macros). The results are
:class:`~workbench.export.translate.ProvidedC` for the translator, which translates everything
else of the model (the dispatch ``rhs``, the state arithmetic, the integrator) from Python. A
test checks the printed functions against the compiled ones bit for bit at random states.

Deriving a model takes seconds (sympy); the printed text is cached on disk beside numba's cache,
keyed by the sources it depends on.
"""
from __future__ import annotations

import hashlib
import math
import tempfile
import threading
from pathlib import Path

import sympy as sp
from sympy.core.numbers import equal_valued
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import precedence

from ._types import F64, Arr, Tup, ctype
from .translate import ProvidedC, _c_ident

__all__ = ["CPrinter", "model_functions", "model_text"]

_LOCK = threading.Lock()
_MEMO: dict = {}


class CPrinter(C99CodePrinter):
    """sympy's C99 printer with the Python printer's arithmetic (module notes)."""

    def __init__(self):
        super().__init__({"math_macros": {}})

    def _print_Pow(self, expr):
        b, e = expr.base, expr.exp
        PREC = precedence(expr)
        if e == sp.S.Half:
            return f"sqrt({self._print(b)})"
        if expr.is_commutative and -e == sp.S.Half:
            return f"1.0/sqrt({self._print(b)})"
        if equal_valued(e, -1):
            return f"1.0/{self.parenthesize(b, PREC)}"
        if e.is_Integer:
            return f"wb_powi({self._print(b)}, {int(e)})"
        return f"pow({self._print(b)}, {self._print(e)})"

    def _print_PowDiff(self, expr):
        return f"{{pow_diff}}({self._print(expr.args[0])}, {self._print(expr.args[1])})"

    def _print_Pi(self, expr):
        return repr(math.pi)

    def _print_Exp1(self, expr):
        return repr(math.e)

    def _print_Max(self, expr):
        out = self._print(expr.args[0])
        for a in expr.args[1:]:
            out = f"wb_fmax({out}, {self._print(a)})"
        return out

    def _print_Min(self, expr):
        out = self._print(expr.args[0])
        for a in expr.args[1:]:
            out = f"wb_fmin({out}, {self._print(a)})"
        return out

    def _print_sign(self, expr):
        a = self._print(expr.args[0])
        return f"(({a}) == 0 ? 0.0 : copysign(1, {a}))"

    def _print_Symbol(self, expr):
        return _c_ident(str(expr))

    def _print_not_supported(self, expr):
        raise TypeError(f"the C printer cannot print {type(expr).__name__}: {expr}")


def _sources_key() -> str:
    from ..model.variants import _sources_key as base
    h = hashlib.sha256(base().encode())
    here = Path(__file__).resolve().parent
    for f in ("_cmodel.py", "_types.py"):
        h.update((here / f).read_bytes())
    return h.hexdigest()[:16]


def _cache_file(options) -> Path:
    from .. import _numba_cache
    base = _numba_cache.cache_dir()
    root = Path(base).parent / "export" if base else Path(tempfile.gettempdir()) / \
        "workbench-export"
    from ..model.variants import file_stem
    return root / _sources_key() / f"{file_stem(options)}.c"


_SEP = "\n/* ---- */\n"


def model_text(options, prefix: str = "wbm_") -> dict:
    """The printed functions of the model `options`: name -> C source (with ``{pow_diff}``
    placeholders), and ``"N_CONSTS"`` -> the length of the constants tuple (cached)."""
    from ..options import ModelOptions
    options = ModelOptions.coerce(options)
    key = (options, prefix)
    with _LOCK:
        if key in _MEMO:
            return _MEMO[key]
        path = _cache_file(options)
        if path.is_file():
            parts = path.read_text(encoding="utf-8").split(_SEP)
            out = {}
            for part in parts:
                name, _, src = part.partition("\n")
                out[name] = src
            out["N_CONSTS"] = int(out["N_CONSTS"])
        else:
            out = _derive(options, prefix)
            from .._io import atomic_write_text
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(path, _SEP.join(f"{k}\n{v}" for k, v in out.items()))
        _MEMO[key] = out
        return out


def _derive(options, prefix) -> dict:
    from ..codegen import N_CONSTS, _side_parts
    from ..params import PARAM_ORDER
    from ..symbolic import SIDES, derive
    from ..symbolic.symbols import PARAMS, u
    d = derive(options)
    states = d.states
    nx = len(states)
    modes = tuple(d.f_all[SIDES[0]])
    parts = {side: _side_parts({m: list(d.f_all[side][m]) for m in modes}, states)
             for side in SIDES}
    nc = max([N_CONSTS] + [len(p["consts"]) or 1 for p in parts.values()])
    pr = CPrinter()
    X, C = Tup((F64,) * nx), Tup((F64,) * nc)
    tx, tc = ctype(X), ctype(C)
    out = {}

    def params(used):
        return [f"    const double {_c_ident(str(s))} = p.d[{i}];  /* {PARAM_ORDER[i]} */"
                for i, s in enumerate(PARAMS) if s in used]

    for side in SIDES:
        pt = parts[side]
        repl, is_const, consts = pt["repl"], pt["is_const"], pt["consts"]
        name = f"{prefix}consts_{side}"
        lines = [f"static {tc} {name}(double u, wb_a1 p)", "{",
                 f"    /* {side} side: the subexpressions of the rates that depend only on "
                 "the held command u [V] and the parameters */",
                 "    (void)u;", "    (void)p;"] + params(pt["used_p"])
        for sym, e in repl:
            if is_const[sym]:
                lines.append(f"    const double {sym} = {pr.doprint(e)};")
        items = [pr.doprint(t) if t != u else "u" for t in consts] or ["0.0"]
        items += ["0.0"] * (nc - len(items))
        lines += [f"    return ({tc}){{{{{', '.join(items)}}}}};", "}"]
        out[name] = "\n".join(lines)
        for mode, red, need in pt["modes"]:
            name = f"{prefix}core_{side}_{mode}"
            lines = [f"static {tx} {name}({tx} x, double s_v, wb_a1 p, {tc} c)", "{",
                     f"    /* dx/dt on the {side} valve side in the {mode} friction mode */",
                     "    (void)x;", "    (void)s_v;", "    (void)p;", "    (void)c;"]
            lines += [f"    const double {_c_ident(str(st))} = x.a[{i}];"
                      for i, st in enumerate(states) if st in need]
            lines += params(need)
            lines += [f"    const double {t} = c.a[{i}];" for i, t in enumerate(consts)
                      if t in need and t != u]
            if u in need:
                lines.append(f"    const double u = c.a[{consts.index(u)}];")
            for sym, e in repl:
                if sym in need and not is_const[sym]:
                    lines.append(f"    const double {sym} = {pr.doprint(e)};")
            lines += [f"    return ({tx}){{{{{', '.join(pr.doprint(e) for e in red)}}}}};",
                      "}"]
            out[name] = "\n".join(lines)
    out["N_CONSTS"] = str(nc)
    out["NX"] = str(nx)
    return out


def model_functions(module, prefix: str = "wbm_") -> dict:
    """:class:`~workbench.export.translate.ProvidedC` for the generated model module `module`
    (``workbench._generated`` or a variant): Python function -> the printed C of its
    ``consts_<side>`` and ``core_<side>_<mode>``, for :class:`~.translate.Program`."""
    from ..options import ModelOptions
    from ..symbolic import SIDES
    options = ModelOptions.coerce(getattr(module, "OPTIONS", None))
    text = model_text(options, prefix)
    nc, nx = int(text["N_CONSTS"]), int(text["NX"])
    if nc != module.N_CONSTS or nx != module.NX:
        raise RuntimeError(f"the printed model ({nx} states, {nc} constants) does not match "
                           f"{module.__name__} ({module.NX}, {module.N_CONSTS}): regenerate")
    X, C, A = Tup((F64,) * nx), Tup((F64,) * nc), Arr(1)
    pow_diff = {"pow_diff": (module.pow_diff, (F64, F64))}
    out = {}
    for side in SIDES:
        fn = getattr(module, f"consts_{side}").py_func
        out[fn] = ProvidedC(f"{prefix}consts_{side}", C, text[f"{prefix}consts_{side}"],
                            pow_diff, argtypes=(F64, A), types=(A, C))
        for mode in module.MODES:
            fn = getattr(module, f"core_{side}_{mode}").py_func
            name = f"{prefix}core_{side}_{mode}"
            out[fn] = ProvidedC(name, X, text[name], pow_diff, argtypes=(X, F64, A, C),
                                types=(A, X, C))
    return out
