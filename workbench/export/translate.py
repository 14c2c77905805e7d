"""Translate compiled (numba) functions of a restricted Python subset to C99.

The kernels of the controllers and the plant's integrator are written in a small part of
Python that numba compiles. :class:`Program` translates such a function, from its own source
(``inspect``/``ast`` on the kernel's ``py_func``), and every jitted helper it calls,
recursively, to C99 with the same operations in the same order: the C computes what the
compiled function computes, bit for bit when compiled without contraction of multiply-adds
(``-ffp-contract=off``; numba does not use fast-math). Each function is specialised to the
types of its arguments, as numba does.

The exportable subset
---------------------
* values: float, int and bool scalars; 1-D float64 arrays and their views (``a[i]``,
  ``a[lo:hi]``, ``a[n:]``, ``a.shape[0]``, ``len(a)``, ``a.reshape((m, n))`` to a 2-D view
  indexed ``c[j, i]``); tuples (built, returned, unpacked, indexed);
* statements: assignment (also to array elements, augmented, tuple unpacking), ``if``/``elif``/
  ``else``, ``for i in range(...)``, ``while``, ``break``, ``continue``, ``return``, ``pass``;
* expressions: arithmetic (``+ - * / // % **`` with Python's semantics), comparisons (also
  chained), ``and``/``or``/``not``, conditional expressions, ``abs``, ``min``, ``max``,
  ``int``, ``float``, ``bool``, ``round``, ``len``, the :mod:`math` functions of
  :data:`MATH_FUNCS` and constants, a few numpy scalar functions (:data:`NUMPY_FUNCS`);
* names: locals, module-level numeric constants (inlined), modules (``model.I_A``), other
  numba-jitted functions and :func:`workbench._jit.template` functions (translated too), and
  the globals a specialisation binds (:func:`workbench._jit.specialise`); an ``if`` on a
  constant keeps only the branch taken (as numba's branch pruning does).

Anything else (allocation such as ``np.empty``, other numpy calls, strings, exceptions,
``assert``, closures over arrays, keyword arguments, recursion, loops with ``else``, ...) is a
:class:`UnsupportedError` (a :class:`TypeError`) naming the construct, the function and the
line.

Differences from numba that remain: a division by zero raises ``ZeroDivisionError`` in numba
(its default error model) and gives IEEE inf/nan in C; out-of-range indices are undefined in
both (numba does not check bounds by default).
"""
from __future__ import annotations

import ast
import inspect
import math
import textwrap
import types
from dataclasses import dataclass, field

import numpy as np

from ._types import (BOOL, F64, HELPERS, I64, Arr, Scalar, Tup, ctype, helper_source, mangle,
                     typedefs, unify)

__all__ = ["Program", "UnsupportedError", "ProvidedC", "MATH_FUNCS", "NUMPY_FUNCS", "literal",
           "C_RESERVED"]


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
              math.copysign: "copysign", math.pow: "pow", math.fmod: "fmod"}
_MATH_NARGS = {"atan2": 2, "hypot": 2, "copysign": 2, "pow": 2, "fmod": 2}
#: math functions returning an int (Python 3 semantics, as numba).
_MATH_TO_INT = {math.floor: "floor", math.ceil: "ceil", math.trunc: "trunc"}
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


@dataclass
class _Spec:
    """One specialisation of a Python function to argument types."""
    func: object
    argtypes: tuple
    cname: str
    tree: ast.FunctionDef
    where: str
    firstline: int
    ret: object = None
    vars: dict = field(default_factory=dict)
    done: bool = False
    body: list = field(default_factory=list)


class Program:
    """A set of translated functions and what they need (types, helpers), emitted as one C
    translation unit.

    Parameters
    ----------
    prefix : str
        Prefix of every emitted function name (a C identifier).
    provided : dict, optional
        Python function -> :class:`ProvidedC`: C to use instead of translating it.

    Examples
    --------
    >>> import numba
    >>> @numba.njit
    ... def twice(x):
    ...     return 2.0 * x
    >>> prog = Program("ex_")
    >>> name, ret = prog.function(twice, (F64,))
    >>> name, ret
    ('ex_twice', float)
    >>> print(prog.source([name]).strip().splitlines()[-4:])
    ['static double ex_twice(double x)', '{', '    return (2.0 * x);', '}']
    """

    def __init__(self, prefix: str = "wb_", provided: dict | None = None):
        self.prefix = prefix
        self.provided = dict(provided or {})
        self._specs: dict = {}
        self._names: set = set()
        self._stack: list = []
        self.helpers: set = set()
        self.types: list = []
        self._convs: dict = {}
        self._emitted: list = []
        self._names.update(p.cname for p in self.provided.values())

    # -------------------------------------------------------------- specialisations
    def function(self, fn, argtypes) -> tuple:
        """Translate `fn` (a numba dispatcher, or a plain function of the subset) for the
        argument types `argtypes`; returns (C name, return type, None for no value)."""
        py = _resolve_py(fn)
        if py is None:
            raise UnsupportedError(f"{fn!r} is not a numba-compiled or Python function")
        prov = self.provided.get(py)
        if prov is not None and (prov.argtypes is None or prov.argtypes == tuple(argtypes)):
            return prov.cname, prov.ret
        key = (py, tuple(argtypes))
        spec = self._specs.get(key)
        if spec is None:
            spec = self._new_spec(py, tuple(argtypes))
            self._specs[key] = spec
        if not spec.done:
            if spec in self._stack:
                raise UnsupportedError(f"{spec.where}: recursion (through {py.__name__}) is "
                                       "not exportable")
            self._stack.append(spec)
            try:
                _Translator(self, spec).infer()
            finally:
                self._stack.pop()
            spec.done = True
        return spec.cname, spec.ret

    def _new_spec(self, py, argtypes) -> _Spec:
        try:
            src = textwrap.dedent(inspect.getsource(py))
            file = inspect.getsourcefile(py) or "<unknown>"
        except (OSError, TypeError):
            raise UnsupportedError(f"the source of {py.__qualname__} cannot be read (define it "
                                   "in a file or a notebook cell, not by exec)") from None
        tree = ast.parse(src)
        fdef = next((n for n in tree.body if isinstance(n, ast.FunctionDef)), None)
        if fdef is None:
            raise UnsupportedError(f"{py.__qualname__}: no function definition in its source")
        first = py.__code__.co_firstlineno
        where = f"{py.__module__}.{py.__name__} ({file})"
        base = self.prefix + _c_ident(py.__name__)
        name, k = base, 2
        while name in self._names:
            name, k = f"{base}_{k}", k + 1
        self._names.add(name)
        return _Spec(py, argtypes, name, fdef, where, first)

    def use_type(self, t) -> str:
        """Register a struct type; returns its C name."""
        if isinstance(t, (Arr, Tup)) and t not in self.types:
            self.types.append(t)
        return ctype(t)

    def conversion(self, src, dst) -> str:
        """The name of a C function converting a tuple of type `src` to `dst`."""
        name = f"wb_cv_{mangle(src)}__{mangle(dst)}"
        if name not in self._convs:
            self.use_type(src)
            self.use_type(dst)
            parts = []
            for i, (a, b) in enumerate(zip(src.items, dst.items)):
                item = f"v.a[{i}]" if src.homogeneous else f"v.f{i}"
                if a != b and isinstance(a, Tup):
                    item = f"{self.conversion(a, b)}({item})"
                elif a != b and b == F64:
                    item = f"(double)({item})"
                parts.append(item)
            inner = ", ".join(parts)
            body = f"{{{{{inner}}}}}" if dst.homogeneous else f"{{{inner}}}"
            self._convs[name] = (f"static {ctype(dst)} {name}({ctype(src)} v) "
                                 f"{{ return ({ctype(dst)}){body}; }}")
        return name

    # -------------------------------------------------------------- emission
    def source(self, entries) -> str:
        """The C source of the functions `entries` (C names returned by :meth:`function`)
        and everything they call: typedefs, helpers, prototypes, definitions (every function
        ``static``)."""
        order, seen = [], set()
        provided_used = []
        queue = list(entries)
        while queue:
            n = queue.pop(0)
            if n in seen:
                continue
            seen.add(n)
            prov = next((p for p in self.provided.values() if p.cname == n), None)
            if prov is not None:
                src = prov.source
                for t in prov.types + (prov.ret,):
                    self.use_type(t)
                self.helpers.update(h for h in HELPERS if h + "(" in src)
                for ph, (fn, argt) in prov.deps.items():
                    dep, _ = self.function(fn, argt)
                    src = src.replace("{" + ph + "}", dep)
                    queue.append(dep)
                provided_used.append((n, src))
                continue
            spec = next(s for s in self._specs.values() if s.cname == n)
            tr = _Translator(self, spec)
            lines, calls = tr.emit()
            order.append((spec, lines))
            queue.extend(calls)
        out = []
        tdefs = typedefs(self.types)
        if tdefs:
            out += tdefs + [""]
        helpers = helper_source(sorted(self.helpers))
        for h in helpers:
            out += [h, ""]
        for name in sorted(self._convs):
            out += [self._convs[name], ""]
        protos = [f"static {_signature(s)};" for s, _ in order]
        out += [_proto_of(src) for _, src in provided_used]
        out += protos + [""]
        for _, src in provided_used:
            out += [src.rstrip(), ""]
        for s, lines in order:
            out += lines + [""]
        return "\n".join(out)


def _proto_of(src: str) -> str:
    head = src.split("{", 1)[0].strip()
    return head + ";"


def _signature(spec) -> str:
    ret = "void" if spec.ret is None else ctype(spec.ret)
    args = spec.tree.args.args
    names = getattr(spec, "cparams", None) or [_c_ident(a.arg) for a in args]
    parts = [f"{ctype(t)} {n}" for t, n in zip(spec.argtypes, names)]
    return f"{ret} {spec.cname}({', '.join(parts) or 'void'})"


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


class _Translator:
    """Type inference and C emission of one specialisation (the same walk, run until the
    variable types settle, then once more to emit)."""

    def __init__(self, prog: Program, spec: _Spec):
        self.prog = prog
        self.spec = spec
        self.fn = spec.func
        self.glob = spec.func.__globals__
        self.closure = {}
        if spec.func.__closure__:
            for n, cell in zip(spec.func.__code__.co_freevars, spec.func.__closure__):
                self.closure[n] = cell.cell_contents
        self.params = [a.arg for a in spec.tree.args.args]
        a = spec.tree.args
        if a.vararg or a.kwarg or a.kwonlyargs or a.posonlyargs:
            self._fail(spec.tree, "*args, **kwargs or keyword-only parameters")
        if len(self.params) != len(spec.argtypes):
            self._fail(spec.tree, f"a call with {len(spec.argtypes)} arguments (it takes "
                                  f"{len(self.params)})")
        self.locals = _assigned_names(spec.tree) | set(self.params)
        self.vars = dict(spec.vars)
        for n, t in zip(self.params, spec.argtypes):
            self.vars[n] = unify(self.vars.get(n), t)
        self.emitting = False
        self.changed = False
        self.ret = spec.ret
        self.has_value_return = False
        self.nonneg = _nonneg_loop_vars(spec.tree, self.params)
        self.cnames = {}
        self.tmps: list = []
        self.calls: list = []
        self.read: set = set()
        self.written: set = set()

    # -------------------------------------------------------------- errors
    def _line(self, node) -> int:
        return self.spec.firstline + getattr(node, "lineno", 1) - 1

    def _fail(self, node, what: str, kind=UnsupportedError):
        raise kind(f"cannot export {self.spec.where}, line {self._line(node)}: {what} is not "
                   "in the exportable subset (see workbench.export.translate)")

    # -------------------------------------------------------------- driver
    def infer(self):
        for _ in range(30):
            self.changed = False
            self._block(self.spec.tree.body, 1)
            self.spec.vars = self.vars
            self.spec.ret = self.ret
            if not self.changed:
                break
        else:  # pragma: no cover - the lattice is finite
            self._fail(self.spec.tree, "a type that does not settle")
        if self.has_value_return and not _always_returns(self.spec.tree.body, self):
            self._fail(self.spec.tree, "a function that can end without returning a value")

    def emit(self):
        self.emitting = True
        self.vars = dict(self.spec.vars)
        self.ret = self.spec.ret
        if self.ret is not None:
            self.prog.use_type(self.ret)
        body = self._block(self.spec.tree.body, 1)
        widened = [n for n, t in zip(self.params, self.spec.argtypes) if self.vars[n] != t]
        cparams = []
        for n in self.params:
            c = self._cname(n)
            cparams.append(f"wb_p_{c}" if n in widened else c)
        self.spec.cparams = cparams
        for t in self.spec.argtypes:
            self.prog.use_type(t)
        head = []
        for n in widened:
            c = self._cname(n)
            head.append(f"    {ctype(self.vars[n])} {c} = wb_p_{c};")
        decl_names = [n for n in self.cnames if n not in self.params]
        for n in decl_names:
            t = self.vars.get(n)
            if t is None:
                continue
            self.prog.use_type(t)
            init = "0" if isinstance(t, Scalar) else "{0}"
            head.append(f"    {ctype(t)} {self.cnames[n]} = {init};")
        for name, t in self.tmps:
            self.prog.use_type(t)
            init = "0" if isinstance(t, Scalar) else "{0}"
            head.append(f"    {ctype(t)} {name} = {init};")
        for n in self.params:
            if n not in self.read:
                head.append(f"    (void){self._cname(n)};")
        for n in decl_names:
            if n not in self.read and self.vars.get(n) is not None:
                head.append(f"    (void){self.cnames[n]};")
        lines = [f"static {_signature(self.spec)}", "{"] + head + body + ["}"]
        return lines, self.calls

    def _cname(self, name: str) -> str:
        c = self.cnames.get(name)
        if c is None:
            c = _c_ident(name)
            used = set(self.cnames.values())
            while c in used:
                c += "_"
            self.cnames[name] = c
        return c

    def _tmp(self, t) -> str:
        name = f"wb_t{len(self.tmps) + 1}"
        self.tmps.append((name, t))
        return name

    def _setvar(self, name: str, t, node):
        if t is None:
            return
        old = self.vars.get(name)
        try:
            new = unify(old, t)
        except TypeError:
            self._fail(node, f"the variable {name!r} taking incompatible types ({old!r} and "
                             f"{t!r})")
        if new != old:
            if self.emitting:  # pragma: no cover - inference has settled
                self._fail(node, f"the variable {name!r} changing type late")
            self.vars[name] = new
            self.changed = True

    # -------------------------------------------------------------- statements
    def _block(self, stmts, depth) -> list:
        out = []
        for s in stmts:
            out += self._stmt(s, depth)
        return out

    def _stmt(self, s, depth) -> list:
        ind = "    " * depth
        for cls, what in _UNSUPPORTED_STMT.items():
            if isinstance(s, cls):
                self._fail(s, what)
        if isinstance(s, ast.Expr):
            if isinstance(s.value, ast.Constant) and isinstance(s.value.value, str):
                return []                       # docstring
            v = self._expr(s.value)
            if not isinstance(s.value, ast.Call):
                self._fail(s, "an expression statement other than a call")
            return [f"{ind}{v.code};" if v.void else f"{ind}(void){v.code};"]
        if isinstance(s, ast.Pass):
            return []
        if isinstance(s, ast.Return):
            return self._return(s, ind)
        if isinstance(s, ast.Assign):
            out = []
            for tgt in s.targets:
                out += self._assign(tgt, s.value, s, ind)
            return out
        if isinstance(s, ast.AugAssign):
            return self._augassign(s, ind)
        if isinstance(s, ast.If):
            return self._if(s, depth)
        if isinstance(s, ast.For):
            return self._for(s, depth)
        if isinstance(s, ast.While):
            if s.orelse:
                self._fail(s, "while ... else")
            c = self._truth(self._expr(s.test), s.test)
            return [f"{ind}while ({c}) {{"] + self._block(s.body, depth + 1) + [f"{ind}}}"]
        if isinstance(s, ast.Break):
            return [f"{ind}break;"]
        if isinstance(s, ast.Continue):
            return [f"{ind}continue;"]
        self._fail(s, f"the statement {type(s).__name__}")

    def _return(self, s, ind):
        if s.value is None or (isinstance(s.value, ast.Constant) and s.value.value is None):
            if self.has_value_return:
                self._fail(s, "a bare return in a function that returns a value")
            return [f"{ind}return;"]
        self.has_value_return = True
        v = self._expr(s.value)
        if v.type is not None:
            try:
                new = unify(self.ret, v.type)
            except TypeError:
                self._fail(s, f"returns of incompatible types ({self.ret!r} and {v.type!r})")
            if new != self.ret:
                if self.emitting:  # pragma: no cover
                    self._fail(s, "a return type changing late")
                self.ret = new
                self.changed = True
        if not self.emitting:
            return []
        return [f"{ind}return {self._convert(v, self.ret, s)};"]

    def _assign(self, tgt, value, s, ind) -> list:
        if isinstance(tgt, ast.Name):
            v = self._expr(value)
            if v.obj is not None:
                self._fail(s, f"assigning a module or function to {tgt.id!r}")
            self._setvar(tgt.id, v.type, s)
            if not self.emitting:
                return []
            self.written.add(tgt.id)
            return [f"{ind}{self._cname(tgt.id)} = {self._convert(v, self.vars[tgt.id], s)};"]
        if isinstance(tgt, ast.Subscript):
            v = self._expr(value)
            lhs = self._store_target(tgt, s)
            if not self.emitting:
                return []
            if v.type is not None and not isinstance(v.type, Scalar):
                self._fail(s, "storing a non-number into an array element")
            return [f"{ind}{lhs} = {self._convert(v, F64, s)};"]
        if isinstance(tgt, (ast.Tuple, ast.List)):
            return self._unpack(tgt, value, s, ind)
        self._fail(s, f"assignment to {type(tgt).__name__}")

    def _unpack(self, tgt, value, s, ind) -> list:
        names = tgt.elts
        if any(isinstance(e, ast.Starred) for e in names):
            self._fail(s, "starred unpacking")
        if isinstance(value, (ast.Tuple, ast.List)) and len(value.elts) == len(names):
            vals = [self._expr(e) for e in value.elts]
            out = []
            loaded = _loaded_names(value)
            direct = all(isinstance(e, ast.Name) for e in names) and not (
                {e.id for e in names} & loaded)
            if direct:
                for e, v in zip(names, vals):
                    out += self._assign_val(e, v, s, ind)
                return out
            tmps = []
            for v in vals:
                if v.type is None:
                    return []
                t = self._tmp(v.type) if self.emitting else None
                if self.emitting:
                    out.append(f"{ind}{t} = {self._convert(v, v.type, s)};")
                tmps.append(Val(t, v.type, lvalue=True))
            for e, v in zip(names, tmps):
                out += self._assign_val(e, v, s, ind)
            return out
        v = self._expr(value)
        if v.type is None:
            return []
        if not isinstance(v.type, Tup):
            self._fail(s, f"unpacking a {v.type!r}")
        if len(v.type.items) != len(names):
            self._fail(s, f"unpacking {len(v.type.items)} values into {len(names)} names")
        out = []
        if v.elts is not None:
            items = v.elts
        else:
            if not v.lvalue and self.emitting:
                t = self._tmp(v.type)
                out.append(f"{ind}{t} = {v.code};")
                v = Val(t, v.type, lvalue=True)
            items = [self._tuple_item(v, k) for k in range(len(names))]
        for e, item in zip(names, items):
            out += self._assign_val(e, item, s, ind)
        return out

    def _assign_val(self, tgt, v, s, ind) -> list:
        if isinstance(tgt, ast.Name):
            self._setvar(tgt.id, v.type, s)
            if not self.emitting:
                return []
            self.written.add(tgt.id)
            return [f"{ind}{self._cname(tgt.id)} = {self._convert(v, self.vars[tgt.id], s)};"]
        if isinstance(tgt, ast.Subscript):
            lhs = self._store_target(tgt, s)
            return [f"{ind}{lhs} = {self._convert(v, F64, s)};"] if self.emitting else []
        if isinstance(tgt, (ast.Tuple, ast.List)):
            self._fail(s, "nested tuple unpacking")
        self._fail(s, f"assignment to {type(tgt).__name__}")

    def _store_target(self, tgt, s) -> str:
        base = self._expr(tgt.value)
        if base.type is None:
            return ""
        if isinstance(base.type, Tup):
            self._fail(s, "assignment to a tuple element (tuples are immutable)")
        if not isinstance(base.type, Arr):
            self._fail(s, f"item assignment to a {base.type!r}")
        idx = tgt.slice
        if isinstance(idx, ast.Slice):
            self._fail(s, "assignment to a slice")
        return self._element(base, idx, s)

    def _augassign(self, s, ind) -> list:
        op = _BINOPS.get(type(s.op))
        if op is None:
            self._fail(s, f"the operator {type(s.op).__name__}")
        if isinstance(s.target, ast.Name):
            cur = self._name(s.target.id, s.target)
            rhs = self._expr(s.value)
            v = self._binop(op, cur, rhs, s)
            self._setvar(s.target.id, v.type, s)
            if not self.emitting:
                return []
            self.written.add(s.target.id)
            return [f"{ind}{self._cname(s.target.id)} = "
                    f"{self._convert(v, self.vars[s.target.id], s)};"]
        if isinstance(s.target, ast.Subscript):
            lhs = self._store_target(s.target, s)
            rhs = self._expr(s.value)
            if not self.emitting:
                return []
            if op in ("+", "-", "*", "/"):
                return [f"{ind}{lhs} {op}= {self._convert(rhs, F64, s)};"]
            cur = Val(lhs, F64, lvalue=True)
            return [f"{ind}{lhs} = {self._binop(op, cur, rhs, s).code};"]
        self._fail(s, "augmented assignment to this target")

    def _if(self, s, depth) -> list:
        ind = "    " * depth
        test = self._expr(s.test)
        if test.is_const:                         # branch pruning on a constant
            return self._block(s.body if test.const else s.orelse, depth)
        out = [f"{ind}if ({self._truth(test, s.test)}) {{"] + self._block(s.body, depth + 1)
        orelse = s.orelse
        while len(orelse) == 1 and isinstance(orelse[0], ast.If):
            t2 = self._expr(orelse[0].test)
            if t2.is_const:
                orelse = orelse[0].body if t2.const else orelse[0].orelse
                break
            out += [f"{ind}}} else if ({self._truth(t2, orelse[0].test)}) {{"]
            out += self._block(orelse[0].body, depth + 1)
            orelse = orelse[0].orelse
        if orelse:
            body = self._block(orelse, depth + 1)
            if body:
                out += [f"{ind}}} else {{"] + body
        return out + [f"{ind}}}"]

    def _for(self, s, depth) -> list:
        ind = "    " * depth
        if s.orelse:
            self._fail(s, "for ... else")
        it = s.iter
        if not (isinstance(it, ast.Call) and isinstance(it.func, ast.Name)
                and self._lookup(it.func.id, it.func) is range):
            self._fail(s, "a for loop over anything but range(...)")
        if it.keywords or not 1 <= len(it.args) <= 3:
            self._fail(s, "range() with these arguments")
        if not isinstance(s.target, ast.Name):
            self._fail(s, "a for loop target that is not a name")
        args = [self._expr(a) for a in it.args]
        for a, node in zip(args, it.args):
            if a.type is not None and a.type not in (I64, BOOL):
                self._fail(node, "range() of a non-integer")
        if len(args) == 1:
            start, stop, step = Val("0", I64, const=0), args[0], Val("1", I64, const=1)
        else:
            start, stop = args[0], args[1]
            step = args[2] if len(args) == 3 else Val("1", I64, const=1)
        if not step.is_const or step.const == 0:
            self._fail(s, "range() with a step that is not a non-zero constant")
        var = s.target.id
        self._setvar(var, I64, s)
        body = self._block(s.body, depth + 1)
        if not self.emitting:
            return []
        self.written.add(var)
        c = self._cname(var)
        k = self._tmp(I64)
        cmp = "<" if step.const > 0 else ">"
        out = []
        if stop.is_const:
            stop_code = stop.code
        else:
            n = self._tmp(I64)
            out.append(f"{ind}{n} = {stop.code};")
            stop_code = n
        out.append(f"{ind}for ({k} = {start.code}; {k} {cmp} {stop_code}; {k} += {step.code}) {{")
        out.append(f"{ind}    {c} = {k};")
        return out + body + [f"{ind}}}"]

    # -------------------------------------------------------------- expressions
    def _expr(self, e) -> Val:
        for cls, what in _UNSUPPORTED_EXPR.items():
            if isinstance(e, cls):
                self._fail(e, what)
        m = getattr(self, f"_e_{type(e).__name__}", None)
        if m is None:
            self._fail(e, f"the expression {type(e).__name__}")
        return m(e)

    def _e_Constant(self, e):
        v = e.value
        t = _const_type(v)
        if t is None:
            self._fail(e, f"the constant {v!r}")
        return Val(literal(v), t, const=v)

    def _e_Name(self, e):
        return self._name(e.id, e)

    def _name(self, name, node) -> Val:
        if name in self.locals:
            t = self.vars.get(name)
            if self.emitting:
                if t is None:
                    self._fail(node, f"the variable {name!r}, whose type cannot be inferred "
                                     "(is it assigned before use?)")
                self.read.add(name)
            return Val(self._cname(name), t, lvalue=True)
        return self._object(self._lookup(name, node), node, name)

    def _lookup(self, name, node):
        if name in self.closure:
            return self.closure[name]
        if name in self.glob:
            return self.glob[name]
        b = self.glob.get("__builtins__", __builtins__)
        b = b if isinstance(b, dict) else vars(b)
        if name in b:
            return b[name]
        self._fail(node, f"the unknown name {name!r}")

    def _object(self, obj, node, label) -> Val:
        t = _const_type(obj)
        if t is not None:
            return Val(literal(obj), t, const=obj.item() if hasattr(obj, "item") else obj)
        if isinstance(obj, types.ModuleType) or callable(obj):
            return Val(None, None, obj=obj)
        if isinstance(obj, np.ndarray):
            self._fail(node, f"the module-level array {label!r} (pass it in the parameter "
                             "array instead)")
        self._fail(node, f"the global {label!r} of type {type(obj).__name__}")

    def _e_Attribute(self, e):
        base = self._expr(e.value)
        if base.obj is not None:
            if not hasattr(base.obj, e.attr):
                self._fail(e, f"the attribute {e.attr!r} of {base.obj!r}")
            return self._object(getattr(base.obj, e.attr), e, e.attr)
        if isinstance(base.type, Arr):
            a = base.code
            if e.attr == "shape":
                dims = [f"{a}.n"] if base.type.ndim == 1 else [f"{a}.n0", f"{a}.n1"]
                t = Tup((I64,) * len(dims))
                return Val(None if not self.emitting else
                           f"(({self.prog.use_type(t)}){{{{{', '.join(dims)}}}}})", t,
                           elts=[Val(d, I64) for d in dims])
            if e.attr == "size":
                return Val(f"{a}.n" if base.type.ndim == 1 else f"({a}.n0 * {a}.n1)", I64)
            if e.attr == "ndim":
                return Val(str(base.type.ndim), I64, const=base.type.ndim)
        if base.type is None:
            return Val(None)
        self._fail(e, f"the attribute .{e.attr} of a {base.type!r}")

    def _e_Tuple(self, e):
        vals = [self._expr(x) for x in e.elts]
        if not vals:
            self._fail(e, "an empty tuple")
        if any(v.obj is not None for v in vals):
            self._fail(e, "a tuple holding a module or function")
        if any(v.type is None for v in vals):
            return Val(None)
        t = Tup(tuple(v.type for v in vals))
        code = None
        if self.emitting:
            code = self._tuple_literal(vals, t, e)
        return Val(code, t, elts=vals, lvalue=True)

    def _tuple_literal(self, vals, t, node) -> str:
        name = self.prog.use_type(t)
        items = ", ".join(self._convert(v, it, node) for v, it in zip(vals, t.items))
        return f"(({name}){{{{{items}}}}})" if t.homogeneous else f"(({name}){{{items}}})"

    def _convert(self, v, t, node) -> str:
        """C code of `v` as type `t` (a widening numba would do at a join)."""
        if v.type == t or t is None:
            return v.code
        if isinstance(t, Scalar) and isinstance(v.type, Scalar):
            if t == F64:
                return v.code if v.is_const else f"(double)({v.code})"
            if t == I64:
                return v.code
        if isinstance(t, Tup) and isinstance(v.type, Tup) and len(t.items) == len(v.type.items):
            if v.elts is not None:
                return self._tuple_literal(v.elts, t, node)
            return f"{self.prog.conversion(v.type, t)}({v.code})"
        self._fail(node, f"a {v.type!r} where a {t!r} is needed")

    def _truth(self, v, node) -> str:
        if v.type is None:
            return "0"
        if not isinstance(v.type, Scalar):
            self._fail(node, f"the truth value of a {v.type!r}")
        return v.code

    def _e_UnaryOp(self, e):
        v = self._expr(e.operand)
        if v.type is None:
            return v
        if isinstance(e.op, ast.Not):
            if v.is_const:
                return Val(literal(not v.const), BOOL, const=not v.const)
            return Val(f"(!{self._truth(v, e)})", BOOL)
        if not isinstance(v.type, Scalar):
            self._fail(e, f"a unary operator on a {v.type!r}")
        if isinstance(e.op, ast.USub):
            t = I64 if v.type == BOOL else v.type
            if v.is_const and not isinstance(v.const, bool):
                return Val(literal(-v.const), t, const=-v.const)
            return Val(f"(-{v.code})", t)
        if isinstance(e.op, ast.UAdd):
            return v
        if isinstance(e.op, ast.Invert) and v.type != F64:
            return Val(f"(~{v.code})", I64)
        self._fail(e, f"the operator {type(e.op).__name__}")

    def _e_BinOp(self, e):
        op = _BINOPS.get(type(e.op))
        if op is None:
            self._fail(e, f"the operator {type(e.op).__name__}")
        return self._binop(op, self._expr(e.left), self._expr(e.right), e)

    def _binop(self, op, a, b, node) -> Val:
        if a.type is None or b.type is None:
            return Val(None)
        if not (isinstance(a.type, Scalar) and isinstance(b.type, Scalar)):
            self._fail(node, f"the operator {op} on {a.type!r} and {b.type!r}")
        ints = a.type != F64 and b.type != F64
        if a.is_const and b.is_const and op in _FOLD and not (op == "/" and b.const == 0):
            r = _FOLD[op](a.const, b.const)
            return Val(literal(r), _const_type(r), const=r)
        if op in ("+", "-", "*"):
            return Val(f"({a.code} {op} {b.code})", I64 if ints else F64)
        if op == "/":
            if ints:
                return Val(f"((double)({a.code}) / (double)({b.code}))", F64)
            return Val(f"({a.code} / {b.code})", F64)
        if op == "//":
            if ints:
                return self._helper("wb_ifloordiv", [a.code, b.code], I64)
            return self._helper("wb_floordiv_py", [a.code, b.code], F64)
        if op == "%":
            if ints:
                return self._helper("wb_imod", [a.code, b.code], I64)
            return self._helper("wb_fmod_py", [a.code, b.code], F64)
        if op == "**":
            if b.type != F64:
                if a.type == F64:
                    return self._helper("wb_powi", [a.code, b.code], F64)
                if b.is_const and b.const < 0:
                    self._fail(node, "an integer to a negative integer power")
                return self._helper("wb_ipow", [a.code, b.code], I64)
            return Val(f"pow({a.code}, {b.code})", F64)
        if not ints:
            self._fail(node, f"the bitwise operator {op} on floats")
        return Val(f"({a.code} {op} {b.code})", I64)

    def _helper(self, name, args, t) -> Val:
        if self.emitting:
            self.prog.helpers.add(name)
            if name == "wb_slice":
                self.prog.use_type(Arr(1))
        return Val(f"{name}({', '.join(args)})", t)

    def _e_BoolOp(self, e):
        vals = [self._expr(v) for v in e.values]
        if any(v.type is None for v in vals):
            return Val(None)
        if all(v.is_const for v in vals):
            r = all(v.const for v in vals) if isinstance(e.op, ast.And) else \
                any(v.const for v in vals)
            return Val(literal(r), BOOL, const=bool(r))
        for v, node in zip(vals, e.values):
            if v.type != BOOL:
                self._fail(node, "and/or on a non-boolean value (Python returns the operand "
                                 "itself; compare it explicitly)")
        op = " && " if isinstance(e.op, ast.And) else " || "
        return Val("(" + op.join(v.code for v in vals) + ")", BOOL)

    def _e_Compare(self, e):
        ops = [_CMPOPS.get(type(o)) for o in e.ops]
        if None in ops:
            self._fail(e, "the comparison " + ", ".join(type(o).__name__ for o in e.ops))
        vals = [self._expr(e.left)] + [self._expr(c) for c in e.comparators]
        if any(v.type is None for v in vals):
            return Val(None, BOOL)
        for v, node in zip(vals, [e.left] + e.comparators):
            if not isinstance(v.type, Scalar):
                self._fail(node, f"a comparison of a {v.type!r}")
        if all(v.is_const for v in vals):
            r = all(_CMPFOLD[o](vals[i].const, vals[i + 1].const) for i, o in enumerate(ops))
            return Val(literal(r), BOOL, const=r)
        if len(ops) == 1:
            return Val(f"({vals[0].code} {ops[0]} {vals[1].code})", BOOL)
        parts, pre = [], []
        for i in range(1, len(vals) - 1):            # middle operands evaluated once
            if not (vals[i].lvalue or vals[i].is_const) and self.emitting:
                t = self._tmp(vals[i].type)
                pre.append(f"{t} = {vals[i].code}")
                vals[i] = Val(t, vals[i].type, lvalue=True)
        for i, o in enumerate(ops):
            parts.append(f"({vals[i].code} {o} {vals[i + 1].code})")
        code = " && ".join(parts)
        return Val(f"({', '.join(pre + [code])})" if pre else f"({code})", BOOL)

    def _e_IfExp(self, e):
        test = self._expr(e.test)
        if test.is_const:
            return self._expr(e.body if test.const else e.orelse)
        a, b = self._expr(e.body), self._expr(e.orelse)
        if a.type is None or b.type is None:
            return Val(None)
        try:
            t = unify(a.type, b.type)
        except TypeError:
            self._fail(e, f"a conditional expression of {a.type!r} and {b.type!r}")
        if not self.emitting:
            return Val(None, t)
        return Val(f"({self._truth(test, e.test)} ? {self._convert(a, t, e)} : "
                   f"{self._convert(b, t, e)})", t)

    def _e_Subscript(self, e):
        base = self._expr(e.value)
        if base.type is None:
            return Val(None)
        if isinstance(base.type, Tup):
            idx = self._expr(e.slice) if not isinstance(e.slice, ast.Slice) else None
            if idx is None:
                self._fail(e, "slicing a tuple")
            n = len(base.type.items)
            if idx.is_const:
                k = int(idx.const)
                k = k + n if k < 0 else k
                if not 0 <= k < n:
                    self._fail(e, f"the tuple index {idx.const} (out of range)")
                if base.elts is not None:
                    return base.elts[k]
                return self._tuple_item(base, k)
            if not base.type.homogeneous:
                self._fail(e, "a run-time index into a tuple of mixed types")
            if idx.type not in (I64, BOOL):
                self._fail(e, "a tuple index that is not an integer")
            if not base.lvalue and self.emitting:
                t = self._tmp(base.type)
                code = f"({t} = {base.code}, {t}.a[{self._index(idx, e.slice, str(n))}])"
                return Val(code, base.type.items[0])
            return Val(f"{base.code}.a[{self._index(idx, e.slice, str(n))}]",
                       base.type.items[0], lvalue=True)
        if isinstance(base.type, Arr):
            if isinstance(e.slice, ast.Slice):
                return self._slice(base, e.slice, e)
            if base.type.ndim == 2 and not isinstance(e.slice, ast.Tuple):
                i = self._expr(e.slice)
                if not self.emitting:
                    return Val(None, Arr(1))
                self.prog.use_type(Arr(1))
                j = self._index(i, e.slice, f"{base.code}.n0")
                return Val(f"((wb_a1){{{base.code}.d + ({j}) * {base.code}.n1, "
                           f"{base.code}.n1}})", Arr(1))
            return Val(self._element(base, e.slice, e), F64, lvalue=True)
        self._fail(e, f"indexing a {base.type!r}")

    def _tuple_item(self, v, k) -> Val:
        t = v.type.items[k]
        code = f"{v.code}.a[{k}]" if v.type.homogeneous else f"{v.code}.f{k}"
        if not v.lvalue and self.emitting:
            tmp = self._tmp(v.type)
            code = f"({tmp} = {v.code}, {tmp}{code[len(v.code):]})"
            return Val(code, t)
        return Val(code, t, lvalue=v.lvalue)

    def _index(self, idx: Val, node, n: str) -> str:
        if idx.type not in (I64, BOOL):
            self._fail(node, "an index that is not an integer")
        if idx.is_const and idx.const >= 0:
            return idx.code
        if _nonneg(node, self):
            return idx.code
        return self._helper("wb_wrap", [idx.code, n], I64).code

    def _element(self, base: Val, sl, node) -> str:
        a = base.code
        if base.type.ndim == 1:
            if isinstance(sl, ast.Tuple):
                self._fail(node, "two indices into a 1-D array")
            i = self._expr(sl)
            if i.type is None:
                return ""
            return f"{a}.d[{self._index(i, sl, f'{a}.n')}]"
        if not (isinstance(sl, ast.Tuple) and len(sl.elts) == 2):
            self._fail(node, "a 2-D array index other than [i, j]")
        if any(isinstance(x, ast.Slice) for x in sl.elts):
            self._fail(node, "slicing a 2-D array")
        i, j = (self._expr(x) for x in sl.elts)
        if i.type is None or j.type is None:
            return ""
        return (f"{a}.d[({self._index(i, sl.elts[0], f'{a}.n0')}) * {a}.n1 + "
                f"({self._index(j, sl.elts[1], f'{a}.n1')})]")

    def _slice(self, base: Val, sl, node) -> Val:
        if base.type.ndim != 1:
            self._fail(node, "slicing a 2-D array")
        if sl.step is not None:
            st = self._expr(sl.step)
            if not (st.is_const and st.const == 1):
                self._fail(node, "a slice with a step")
        if not base.lvalue and sl.upper is None and self.emitting:
            t = self._tmp(base.type)
            base = Val(f"({t} = {base.code}, {t})", base.type)
            hi = Val(f"{t}.n", I64)
        else:
            hi = self._expr(sl.upper) if sl.upper is not None else Val(f"{base.code}.n", I64)
        lo = self._expr(sl.lower) if sl.lower is not None else Val("0", I64, const=0)
        for v, n in ((lo, sl.lower), (hi, sl.upper)):
            if v.type is not None and v.type not in (I64, BOOL):
                self._fail(n or node, "a slice bound that is not an integer")
        if lo.type is None or hi.type is None:
            return Val(None, Arr(1))
        return self._helper("wb_slice", [base.code, lo.code, hi.code], Arr(1))

    # -------------------------------------------------------------- calls
    def _e_Call(self, e):
        if e.keywords:
            self._fail(e, "keyword arguments")
        if isinstance(e.func, ast.Attribute):
            base = self._expr(e.func.value)
            if isinstance(base.type, Arr):
                return self._method(base, e.func.attr, e)
            if base.obj is None and base.type is not None:
                self._fail(e, f"the method .{e.func.attr}() of a {base.type!r}")
        f = self._expr(e.func)
        if f.obj is None:
            if f.type is None and not self.emitting:
                return Val(None)
            self._fail(e, "a call of something that is not a function")
        obj = f.obj
        args = [self._expr(a) for a in e.args]
        for a, node in zip(args, e.args):
            if a.obj is not None:
                self._fail(node, "passing a module or function as an argument")
        if any(a.type is None for a in args) and not self.emitting:
            return Val(None)
        return self._call(obj, args, e)

    def _call(self, obj, args, e) -> Val:
        name = getattr(obj, "__name__", repr(obj))
        if obj in MATH_FUNCS or obj in NUMPY_FUNCS:
            cfun = MATH_FUNCS.get(obj) or NUMPY_FUNCS[obj]
            want = _MATH_NARGS.get(cfun, 1)
            if len(args) != want:
                self._fail(e, f"{name}() with {len(args)} arguments")
            self._scalars(args, e, name)
            if cfun == "wb_npsign":
                return self._helper(cfun, [self._convert(args[0], F64, e)], F64)
            return Val(f"{cfun}({', '.join(self._convert(a, F64, e) for a in args)})", F64)
        if obj in _MATH_TO_INT:
            self._one(args, e, name)
            if args[0].type != F64:
                return args[0]
            return Val(f"(long long){_MATH_TO_INT[obj]}({args[0].code})", I64)
        if obj in _MATH_PRED or obj in _NP_PRED:
            self._one(args, e, name)
            c = (_MATH_PRED.get(obj) or _NP_PRED[obj])
            return Val(f"({c}({self._convert(args[0], F64, e)}) != 0)", BOOL)
        if obj is abs:
            self._one(args, e, name)
            if args[0].type == F64:
                return Val(f"fabs({args[0].code})", F64)
            return self._helper("wb_iabs", [args[0].code], I64)
        if obj in (min, max):
            if len(args) < 2:
                self._fail(e, f"{name}() of fewer than two numbers")
            self._scalars(args, e, name)
            t = args[0].type
            for a in args[1:]:
                t = unify(t, a.type)
            t = I64 if t == BOOL else t
            h = ("wb_fmax" if obj is max else "wb_fmin") if t == F64 else \
                ("wb_imax" if obj is max else "wb_imin")
            acc = self._convert(args[0], t, e)
            for a in args[1:]:
                acc = self._helper(h, [acc, self._convert(a, t, e)], t).code
            return Val(acc, t)
        if obj is int:
            self._one(args, e, name)
            return Val(f"(long long)({args[0].code})", I64) if args[0].type == F64 else \
                Val(args[0].code, I64, const=args[0].const)
        if obj is float:
            self._one(args, e, name)
            return Val(self._convert(args[0], F64, e), F64)
        if obj is bool:
            self._one(args, e, name)
            return Val(f"({args[0].code} != 0)", BOOL)
        if obj is round:
            self._one(args, e, name)
            if args[0].type != F64:
                return args[0]
            return Val(f"(long long)rint({args[0].code})", I64)
        if obj is len:
            self._one(args, e, name, scalar=False)
            a = args[0]
            if isinstance(a.type, Arr):
                return Val(f"{a.code}.n" if a.type.ndim == 1 else f"{a.code}.n0", I64)
            if isinstance(a.type, Tup):
                return Val(str(len(a.type.items)), I64, const=len(a.type.items))
            self._fail(e, f"len() of a {a.type!r}")
        py = _resolve_py(obj)
        if py is None:
            self._fail(e, f"a call of {name!r}")
        return self._user_call(py, args, e)

    def _user_call(self, py, args, e) -> Val:
        params = inspect.signature(py).parameters
        defaults = list(py.__defaults__ or ())
        n = len(params)
        if len(args) > n:
            self._fail(e, f"{py.__name__}() with {len(args)} arguments (it takes {n})")
        missing = n - len(args)
        if missing > len(defaults):
            self._fail(e, f"{py.__name__}() with {len(args)} arguments (it takes {n})")
        for d in defaults[len(defaults) - missing:]:
            t = _const_type(d)
            if t is None:
                self._fail(e, f"the default argument {d!r} of {py.__name__}()")
            args = args + [Val(literal(d), t, const=d)]
        argtypes = tuple(a.type for a in args)
        try:
            cname, ret = self.prog.function(py, argtypes)
        except UnsupportedError:
            raise
        if self.emitting:
            self.calls.append(cname)
        code = f"{cname}({', '.join(a.code for a in args)})"
        return Val(code, ret, void=ret is None and not self._unknown_ret(py, argtypes))

    def _unknown_ret(self, py, argtypes) -> bool:
        """True while a callee's return type is still being inferred (it is on the stack)."""
        return any(sp.func is py and sp.argtypes == argtypes for sp in self.prog._stack)

    def _method(self, base, attr, e) -> Val:
        if attr == "reshape":
            args = e.args
            if len(args) == 1 and isinstance(args[0], ast.Tuple):
                args = args[0].elts
            dims = [self._expr(a) for a in args]
            if len(dims) != 2 or base.type.ndim != 1:
                self._fail(e, "reshape() other than of a 1-D array to 2-D")
            if any(d.type is None for d in dims):
                return Val(None, Arr(2))
            if self.emitting:
                self.prog.use_type(Arr(2))
            return Val(f"((wb_a2){{{base.code}.d, {dims[0].code}, {dims[1].code}}})", Arr(2))
        self._fail(e, f"the array method .{attr}() (allocation and array operations are not "
                      "exportable; write the loop)")

    def _one(self, args, e, name, scalar=True):
        if len(args) != 1:
            self._fail(e, f"{name}() with {len(args)} arguments")
        if scalar:
            self._scalars(args, e, name)

    def _scalars(self, args, e, name):
        for a in args:
            if not isinstance(a.type, Scalar):
                self._fail(e, f"{name}() of a {a.type!r}")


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
