"""The translator of one specialisation: type inference and C emission of its statements
(the driver of :mod:`workbench.export.translate`; expressions in :mod:`._exprs`)."""
from __future__ import annotations

import ast

from ._base import (_BINOPS, _UNSUPPORTED_STMT, UnsupportedError, Val, _always_returns,
                    _assigned_names, _c_ident, _loaded_names, _nonneg_loop_vars)
from ._exprs import _Expressions
from ._types import BOOL, F64, I64, Arr, Scalar, Tup, ctype, unify

__all__: list = []


class _Translator(_Expressions):
    """Type inference and C emission of one specialisation (the same walk, run until the
    variable types settle, then once more to emit)."""

    def __init__(self, prog, spec):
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
            c = _bare(self._truth(self._expr(s.test), s.test))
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
        return [f"{ind}return {_bare(self._convert(v, self.ret, s))};"]

    def _assign(self, tgt, value, s, ind) -> list:
        if isinstance(tgt, ast.Name):
            v = self._expr(value)
            if v.obj is not None:
                self._fail(s, f"assigning a module or function to {tgt.id!r}")
            self._setvar(tgt.id, v.type, s)
            if not self.emitting:
                return []
            self.written.add(tgt.id)
            return [f"{ind}{self._cname(tgt.id)} = "
                    f"{_bare(self._convert(v, self.vars[tgt.id], s))};"]
        if isinstance(tgt, ast.Subscript):
            v = self._expr(value)
            lhs = self._store_target(tgt, s)
            if not self.emitting:
                return []
            if v.type is not None and not isinstance(v.type, Scalar):
                self._fail(s, "storing a non-number into an array element")
            return [f"{ind}{lhs} = {_bare(self._convert(v, F64, s))};"]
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
        out = [f"{ind}if ({_bare(self._truth(test, s.test))}) {{"] + self._block(s.body, depth + 1)
        orelse = s.orelse
        while len(orelse) == 1 and isinstance(orelse[0], ast.If):
            t2 = self._expr(orelse[0].test)
            if t2.is_const:
                orelse = orelse[0].body if t2.const else orelse[0].orelse
                break
            out += [f"{ind}}} else if ({_bare(self._truth(t2, orelse[0].test))}) {{"]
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


def _signature(spec) -> str:
    ret = "void" if spec.ret is None else ctype(spec.ret)
    args = spec.tree.args.args
    names = getattr(spec, "cparams", None) or [_c_ident(a.arg) for a in args]
    parts = [f"{ctype(t)} {n}" for t, n in zip(spec.argtypes, names)]
    return f"{ret} {spec.cname}({', '.join(parts) or 'void'})"


def _bare(code: str) -> str:
    """`code` without one pair of parentheses around all of it (``if ((a < b))`` reads badly)."""
    if not (code.startswith("(") and code.endswith(")")):
        return code
    depth = 0
    for i, ch in enumerate(code):
        depth += ch == "("
        depth -= ch == ")"
        if depth == 0 and i < len(code) - 1:
            return code
    return code[1:-1]
