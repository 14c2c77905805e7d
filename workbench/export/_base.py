"""Shared pieces of the translator (:mod:`workbench.export.translate`): the error, the
tables of the subset, literals, translated values, and the static analyses of a
function's syntax tree."""
from __future__ import annotations

import ast
import math
import types
from dataclasses import dataclass, field

import numpy as np

from ._types import BOOL, F64, I64

__all__ = ["UnsupportedError", "MATH_FUNCS", "NUMPY_FUNCS", "C_RESERVED", "literal", "Val",
           "ProvidedC"]


class UnsupportedError(TypeError):
    """A construct outside the exportable subset (the message names it, the function and the
    line)."""


#: math functions with the same C99 name, the number of arguments (libm computes both).
MATH_FUNCS = {math.sqrt: "sqrt", math.exp: "exp", math.log: "log", math.log10: "log10",
              math.log2: "log2", math.log1p: "log1p", math.expm1: "expm1", math.sin: "sin",
              math.cos: "cos", math.tan: "tan", math.asin: "asin", math.acos: "acos",
              math.atan: "atan", math.atan2: "atan2", math.sinh: "sinh", math.cosh: "cosh",
              math.tanh: "tanh", math.asinh: "asinh", math.acosh: "acosh",
              math.atanh: "atanh", math.hypot: "hypot", math.fabs: "fabs",
              math.copysign: "copysign", math.pow: "pow"}
_MATH_NARGS = {"atan2": 2, "hypot": 2, "copysign": 2, "pow": 2}
#: functions of a float returning an int (Python 3 semantics, as numba): the C function whose
#: result is converted (``round`` rounds half to even, as rint in the default rounding mode).
_MATH_TO_INT = {math.floor: "floor", math.ceil: "ceil", math.trunc: "trunc", round: "rint"}
_MATH_PRED = {math.isfinite: "isfinite", math.isnan: "isnan", math.isinf: "isinf"}
#: numpy scalar functions: object -> C function (float in, float out).
NUMPY_FUNCS = {np.sqrt: "sqrt", np.exp: "exp", np.log: "log", np.sin: "sin", np.cos: "cos",
               np.tan: "tan", np.tanh: "tanh", np.abs: "fabs", np.fabs: "fabs",
               np.floor: "floor", np.ceil: "ceil", np.rint: "rint", np.arctan2: "atan2",
               np.hypot: "hypot", np.sign: "wb_npsign"}
_NP_PRED = {np.isfinite: "isfinite", np.isnan: "isnan", np.isinf: "isinf"}

#: Names a translated identifier must not take (C keywords, math.h, our prefix).
C_RESERVED = frozenset("""auto break case char const continue default do double else enum
extern float for goto if inline int long register restrict return short signed sizeof static
struct switch typedef union unsigned void volatile while _Bool _Complex _Imaginary bool true false
NULL main errno abs fabs sqrt exp log log10 log2 log1p expm1 sin cos tan asin acos atan atan2
sinh cosh tanh asinh acosh atanh hypot copysign pow fmod floor ceil trunc rint round isfinite
isnan isinf fmax fmin INFINITY NAN HUGE_VAL y0 y1 yn j0 j1 jn gamma lgamma tgamma erf erfc
cbrt exp2 nan signbit""".split())

_NOTCONST = object()


def literal(value) -> str:
    """A C literal of the Python number `value` (exact: floats by their round-trip repr)."""
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (int, np.integer)):
        v = int(value)
        if abs(v) >= 2 ** 31:
            return f"{v}LL" if v >= 0 else f"({v}LL)"
        return str(v) if v >= 0 else f"({v})"
    v = float(value)
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "(-INFINITY)"
    text = repr(v)
    return text if v >= 0 and not text.startswith("-") else f"({text})"


def _const_type(value):
    if isinstance(value, (bool, np.bool_)):
        return BOOL
    if isinstance(value, (int, np.integer)):
        return I64
    if isinstance(value, (float, np.floating)):
        return F64
    return None


@dataclass
class Val:
    """A translated expression: C code and type; `const` for compile-time numbers, `obj` for
    compile-time objects (modules, functions), `elts` for a tuple whose items are known."""
    code: str | None
    type: object = None
    const: object = _NOTCONST
    obj: object = None
    elts: list | None = None
    lvalue: bool = False
    void: bool = False

    @property
    def is_const(self) -> bool:
        return self.const is not _NOTCONST


@dataclass
class ProvidedC:
    """A C implementation supplied for a Python function (e.g. sympy's C printer's right-hand
    side): its C name, return type and source; `deps` maps placeholders ``{name}`` in the
    source to (Python function, argument types) translated with the program."""
    cname: str
    ret: object
    source: str
    deps: dict = field(default_factory=dict)
    argtypes: tuple | None = None
    types: tuple = ()


def _resolve_py(obj):
    """The Python function behind a numba dispatcher or template, or None."""
    py = getattr(obj, "py_func", None)
    if isinstance(py, types.FunctionType):
        return py
    if isinstance(obj, types.FunctionType):
        return obj
    return None


def _c_ident(name: str) -> str:
    if not name.isascii():
        raise UnsupportedError(f"the name {name!r} is not ASCII (C identifiers are)")
    out = name
    while out in C_RESERVED or out.startswith("wb_") or out.startswith("__"):
        out = out + "_"
    return out


_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.FloorDiv: "//",
           ast.Mod: "%", ast.Pow: "**", ast.BitAnd: "&", ast.BitOr: "|", ast.BitXor: "^",
           ast.LShift: "<<", ast.RShift: ">>"}
_CMPOPS = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==",
           ast.NotEq: "!="}
_FOLD = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
         "/": lambda a, b: a / b}
_CMPFOLD = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b,
            ">=": lambda a, b: a >= b, "==": lambda a, b: a == b, "!=": lambda a, b: a != b}

_UNSUPPORTED_STMT = {ast.With: "a with statement", ast.Try: "try/except",
                     ast.Raise: "raise", ast.Assert: "assert", ast.Delete: "del",
                     ast.Global: "global", ast.Nonlocal: "nonlocal",
                     ast.FunctionDef: "a nested function", ast.ClassDef: "a class",
                     ast.Import: "import", ast.ImportFrom: "import",
                     ast.AsyncFunctionDef: "async", ast.AnnAssign: "an annotated assignment"}
_UNSUPPORTED_EXPR = {ast.Lambda: "lambda", ast.ListComp: "a list comprehension",
                     ast.SetComp: "a set comprehension", ast.DictComp: "a dict comprehension",
                     ast.GeneratorExp: "a generator expression", ast.List: "a list",
                     ast.Dict: "a dict", ast.Set: "a set", ast.JoinedStr: "an f-string",
                     ast.NamedExpr: "an assignment expression (:=)", ast.Starred: "*args",
                     ast.Await: "await", ast.Yield: "yield", ast.YieldFrom: "yield"}


# ------------------------------------------------------------------ static analysis helpers
def _assigned_names(fdef) -> set:
    out = set()

    def targets(t):
        if isinstance(t, ast.Name):
            out.add(t.id)
        elif isinstance(t, (ast.Tuple, ast.List)):
            for x in t.elts:
                targets(x)

    for node in ast.walk(fdef):
        if isinstance(node, ast.Assign):
            for t in node.targets:
                targets(t)
        elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
            targets(node.target)
        elif isinstance(node, ast.For):
            targets(node.target)
    return out


def _loaded_names(node) -> set:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}


def _nonneg_loop_vars(fdef, params) -> set:
    """Loop variables of ``range`` loops counting up from a non-negative constant start that
    are assigned nowhere else: never negative."""
    counts: dict = {}
    for node in ast.walk(fdef):
        if isinstance(node, (ast.Assign, ast.AugAssign)):
            for t in (node.targets if isinstance(node, ast.Assign) else [node.target]):
                for n in ast.walk(t):
                    if isinstance(n, ast.Name):
                        counts[n.id] = counts.get(n.id, 0) + 1
    out = set()
    for node in ast.walk(fdef):
        if (isinstance(node, ast.For) and isinstance(node.target, ast.Name)
                and isinstance(node.iter, ast.Call) and isinstance(node.iter.func, ast.Name)
                and node.iter.func.id == "range"):
            args = node.iter.args
            ok = len(args) == 1 or (isinstance(args[0], ast.Constant)
                                    and isinstance(args[0].value, int) and args[0].value >= 0)
            if len(args) == 3:
                ok = ok and isinstance(args[2], ast.Constant) and isinstance(args[2].value, int) \
                    and args[2].value > 0
            if ok and counts.get(node.target.id, 0) == 0 and node.target.id not in params:
                out.add(node.target.id)
    for node in ast.walk(fdef):               # a second for loop over the same name: unsure
        if isinstance(node, ast.For) and isinstance(node.target, ast.Name):
            counts[node.target.id] = counts.get(node.target.id, 0) + 1
    return {n for n in out if counts.get(n, 0) == 1}


def _nonneg(node, tr) -> bool:
    """True if the index expression `node` is never negative (constants >= 0, the loop
    variables of :func:`_nonneg_loop_vars`, sums and products of those, sizes)."""
    if isinstance(node, ast.Constant):
        return isinstance(node.value, int) and node.value >= 0
    if isinstance(node, ast.Name):
        if node.id in tr.nonneg:
            return True
        if node.id not in tr.locals:
            v = tr._lookup(node.id, node)
            return isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 0
        return False
    if isinstance(node, ast.Attribute):
        try:
            v = tr._expr(node)
        except UnsupportedError:
            return False
        return v.is_const and isinstance(v.const, int) and v.const >= 0
    if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Mult)):
        return _nonneg(node.left, tr) and _nonneg(node.right, tr)
    return False


def _always_returns(stmts, tr) -> bool:
    """True if the statement list cannot fall off its end (constant ``if`` pruned)."""
    for s in stmts:
        if isinstance(s, ast.Return):
            return True
        if isinstance(s, ast.If):
            try:
                test = tr._expr(s.test)
            except UnsupportedError:
                test = Val(None)
            if test.is_const:
                if _always_returns(s.body if test.const else s.orelse, tr):
                    return True
                continue
            if s.orelse and _always_returns(s.body, tr) and _always_returns(s.orelse, tr):
                return True
    return False
