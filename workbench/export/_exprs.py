"""Expressions of the subset, and calls, in C (a mixin of the translator of
:mod:`workbench.export.translate`)."""
from __future__ import annotations

import ast
import inspect
import types

import numpy as np

from ._base import (_BINOPS, _CMPFOLD, _CMPOPS, _FOLD, _MATH_NARGS, _MATH_PRED, _MATH_TO_INT,
                    _NP_PRED, _UNSUPPORTED_EXPR, MATH_FUNCS, NUMPY_FUNCS, UnsupportedError, Val,
                    _const_type, _nonneg, _resolve_py, literal)
from ._types import BOOL, F64, I64, Arr, Scalar, Tup, unify

__all__: list = []


class _Expressions:
    """The expression half of :class:`~._translator._Translator`."""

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
            return self._fpow(a, b)
        if not ints:
            self._fail(node, f"the bitwise operator {op} on floats")
        return Val(f"({a.code} {op} {b.code})", I64)

    def _fpow(self, a: Val, b: Val) -> Val:
        """A float power. With a constant exponent LLVM (numba's compiler) rewrites 0, 1, -1, 2
        and 0.5 without calling pow (libm's pow differs from x*x, 1/x and sqrt in the last bit
        now and then): the same forms here."""
        x = self._convert(a, F64, None)
        if b.is_const:
            e = float(b.const)
            if e == 0.0:
                return Val("1.0", F64)
            if e == 1.0:
                return Val(x, F64)
            if e == 2.0:
                return Val(f"({x} * {x})", F64) if a.lvalue or a.is_const else \
                    self._helper("wb_square", [x], F64)
            if e == -1.0:
                return Val(f"(1.0 / {x})", F64)
            if e == 0.5:
                return self._helper("wb_pow_half", [x], F64)
        return Val(f"pow({x}, {self._convert(b, F64, None)})", F64)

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
            if cfun == "pow":
                return self._fpow(args[0], args[1])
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
