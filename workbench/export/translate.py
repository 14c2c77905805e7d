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
both (numba does not check bounds by default). LLVM, numba's compiler, computes a float power
with the constant exponent 0, 1, -1, 2 or 0.5 without calling ``pow`` (whose last bit can differ
from ``x * x``, ``1 / x`` and ``sqrt``); the translator does the same for an exponent that is a
constant in the source (a literal, a module constant), but not for one that LLVM finds constant
only after propagating a local variable (``e = 0.5; x ** e``): write such exponents as
constants.
"""
from __future__ import annotations

import ast
import inspect
import textwrap
from dataclasses import dataclass, field

from ._types import F64, HELPERS, Arr, Tup, ctype, helper_source, mangle, typedefs

__all__ = ["Program", "UnsupportedError", "ProvidedC", "MATH_FUNCS", "NUMPY_FUNCS", "literal",
           "C_RESERVED"]


from ._base import (C_RESERVED, MATH_FUNCS, NUMPY_FUNCS, ProvidedC,  # noqa: F401
                    UnsupportedError, _c_ident, _resolve_py, literal)
from ._translator import _signature, _Translator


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
    ['static double ex_twice(double x)', '{', '    return 2.0 * x;', '}']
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
