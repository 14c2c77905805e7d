"""Generate the numeric model from the symbolic one.

:func:`generate_source` prints the expressions of :func:`workbench.symbolic.derive` (after
common-subexpression elimination) as plain-``math`` Python functions compiled by numba, and
:func:`write` stores them in ``workbench/_generated.py``. That file is never edited by hand: the
test suite regenerates it and fails when it is out of date. Regenerate with::

    python -m workbench.codegen

Every generated function lists its arguments, in order, in its docstring; ``x`` is the state
tuple (``STATE_NAMES``), ``u`` the held command [V], ``s_v`` the sign the friction mode uses,
``c`` the per-sample constants (``consts``) and ``p`` the parameter vector of
:meth:`workbench.ServoParams.vector` (order :data:`PARAM_ORDER`), possibly followed by the
``N_DERIVED`` constants of the parameters alone (``derived``).

What the generated module provides to the rest of the package (its interface)
-----------------------------------------------------------------------------
* ``STATE_NAMES``, ``STATE_UNITS``, ``NX``: the state vector; the first four are always
  ``y, v, Pa, Pb`` (position, velocity, chamber pressures), model options append to it;
* ``X_<NAME>``: the index of every state in the state vector (``X_Y, X_V, X_PA, X_PB`` in every
  model, then e.g. ``X_UV``, ``X_ZB``; :func:`state_index_names`): the templates of the
  integrator and the friction guards index the state by these, never by a bare number;
* ``I_<param>``: the index of every parameter in ``p`` (e.g. ``I_A``, ``I_Fsfmax``);
* ``STICK, BAND, SLIP, ENDSTOP`` and ``MODE_NAMES``: the friction-mode codes (every law
  shares them); ``FRICTION`` (the law), ``FRICTION_MODES`` (the codes its guards assign),
  ``FRICTION_STATE`` (the index of its added state, -1 for none) and ``MODES`` (the modes
  whose dynamics are generated: an end stop moves like stick);
* ``consts(u, side, p)`` and ``rhs(x, side, mode, s_v, p, c)``: the hot path (the state ``x``
  is a tuple of ``NX`` floats; ``c`` the per-sample constants of the held command);
  ``derived(p)``: the parameters-alone constants (``N_DERIVED`` of them) that a
  :class:`~workbench.Plant` appends to its parameter vector after the ``N_PARAMS`` of
  :meth:`ServoParams.vector`, so that ``consts`` reads them instead of computing them every
  sample (it computes them, with the same arithmetic, from a plain vector);
* ``axpy``, ``rk4_sum``, ``set_yv``, ``as_state``: arithmetic on state tuples for the
  integrator, unrolled for ``NX``;
* per side: ``f_<side>_<mode>(x, u, s_v, p)``, ``flows_<side>``, ``paths_<side>``,
  ``jac_<side>``; primitives ``valve_area``, ``orifice_flow``, ``gap_flow``,
  ``pressure_force``, ``volumes``.
"""
from __future__ import annotations

from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from .params import PARAM_ORDER
from .symbolic import MODES, SIDES, derive
from .symbolic.gap import derive_gap
from .symbolic.model import PATH_KINDS, PATHS, gap_directed, orifice_directed
from .symbolic.orifice import derive_orifice
from .symbolic.motion import MODE_CODES
from .symbolic.symbols import P as P_SYM
from .symbolic.symbols import PARAMS, STATES, u

__all__ = ["generate_source", "write", "GENERATED_PATH", "PowDiff", "state_index_names",
           "N_CONSTS"]

GENERATED_PATH = Path(__file__).with_name("_generated.py")


class PowDiff(sp.Function):
    """``PowDiff(b, e)`` is ``b**(2 e) - b**(1 + e)``, printed as a call of the generated
    helper ``pow_diff`` that computes it with one power, ``q (q - b)`` with ``q = b**e``.
    The orifice law (Eqs. 5-6, ``e = 1/kappa``) needs this difference in every subsonic flow;
    the powers are most of the integrator's cost, so this makes the loop about 15 % faster
    (equal to the two-power form within about 1e-16 relative). A function call keeps the
    power inside the branch of the law that uses it (common-subexpression elimination would
    hoist a bare power out of the conditional)."""

    nargs = 2


def _one_power(expr):
    """`expr` with every ``b**(2/kappa) - b**((kappa+1)/kappa)`` written ``PowDiff(b, 1/kappa)``."""
    ik = 1 / P_SYM["kappa"]

    def match(e):
        if not (e.is_Add and len(e.args) == 2):
            return False
        pos = [a for a in e.args if a.is_Pow]
        neg = [a for a in e.args if a.is_Mul and len(a.args) == 2 and a.args[0] == -1
               and a.args[1].is_Pow]
        if len(pos) != 1 or len(neg) != 1:
            return False
        p2, p1 = pos[0], neg[0].args[1]
        return (p2.base == p1.base and sp.simplify(p2.exp - 2 * ik) == 0
                and sp.simplify(p1.exp - (1 + ik)) == 0)

    def rewrite(e):
        base = next(a for a in e.args if a.is_Pow).base
        return PowDiff(base, ik)

    return expr.replace(match, rewrite)


class _Printer(PythonCodePrinter):
    """Plain ``math`` code that numba compiles."""

    def __init__(self):
        super().__init__({"fully_qualified_modules": True, "standard": "python3"})

    def _print_PowDiff(self, e):
        return f"pow_diff({self._print(e.args[0])}, {self._print(e.args[1])})"


def _function(name, args, exprs, doc, shape=None, states=None):
    """Source of one njit function returning `exprs` (a tuple, or an array of `shape`). With
    `states` (the state symbols), the argument named ``x`` is the state tuple, unpacked into
    the state symbols the expressions use."""
    pr = _Printer()
    flat = list(exprs)
    repl, reduced = sp.cse(flat, symbols=sp.numbered_symbols("t"))
    used = set().union(*(e.free_symbols for e in flat)) if flat else set()
    lines = ["@jit(inline='always')" if shape is None else
             "@jit",
             f"def {name}({', '.join(args)}):",
             f'    """{doc}"""']
    if states is not None:
        lines += _unpack_lines(states, used)
    for i, s in enumerate(PARAMS):
        if s in used:
            lines.append(f"    {s.name} = p[{i}]  # {PARAM_ORDER[i]}")
    for sym, e in repl:
        lines.append(f"    {sym} = {pr.doprint(e)}")
    if shape is None:
        body = ", ".join(pr.doprint(e) for e in reduced)
        lines.append(f"    return ({body},)" if len(reduced) == 1 else f"    return ({body})")
    else:
        lines.append(f"    out = np.empty({shape!r})")
        rows, cols = shape
        for k, e in enumerate(reduced):
            lines.append(f"    out[{k // cols}, {k % cols}] = {pr.doprint(e)}")
        lines.append("    return out")
    return "\n".join(lines)


def _unpack_lines(states, used, indent="    "):
    """``y, P_a = x[0], x[2]``: the state symbols in `used`, from the state tuple x."""
    pick = [(i, str(st)) for i, st in enumerate(states) if st in used]
    if not pick:
        return []
    return [f"{indent}{', '.join(n for _, n in pick)}{',' if len(pick) == 1 else ''} = "
            f"{', '.join(f'x[{i}]' for i, _ in pick)}"]


def _param_lines(used, indent="    "):
    return [f"{indent}{s.name} = p[{i}]  # {PARAM_ORDER[i]}" for i, s in enumerate(PARAMS)
            if s in used]


def _side_parts(exprs_by_mode, states=STATES) -> dict:
    """The common-subexpression elimination of one valve side's rates, split for the hot
    path (what :func:`_side_functions` prints as Python and :mod:`workbench.export` prints
    as C, from the same expressions).

    Returns a dict: ``repl`` (the replacements, in order), ``is_const`` (replacement ->
    depends on (u, p) only), ``consts`` (the per-sample constants, in tuple order, the
    command ``u`` last when a rate uses it outside them), ``used_p`` (the parameters the
    constants use) and ``modes``: (mode, reduced rates, symbols the mode needs) per mode."""
    modes = list(exprs_by_mode)
    flat = [_one_power(e) for m in modes for e in exprs_by_mode[m]]
    repl, reduced = sp.cse(flat, symbols=sp.numbered_symbols("t"))
    const_syms = set(PARAMS) | {u}
    consts = []                       # replacement symbols that depend on (u, p) only
    is_const = {}
    for sym, e in repl:
        c = e.free_symbols <= (const_syms | {t for t in is_const if is_const[t]})
        is_const[sym] = c
        if c:
            consts.append(sym)
    deps = {sym: e.free_symbols for sym, e in repl}
    # the command itself, where a rate uses it outside the constants (a state-space input
    # such as the spool lag's wn^2 u): passed through the constants too
    loose = set().union(*(e.free_symbols for e in reduced)) | set().union(
        *(deps[t] for t in deps if not is_const[t]))
    if u in loose:
        consts.append(u)
    used_p = set().union(*(deps[t] for t in consts if t in deps)) if consts else set()
    n = len(exprs_by_mode[modes[0]])
    per_mode = []
    for j, mode in enumerate(modes):
        red = reduced[j * n:(j + 1) * n]
        need = set().union(*(e.free_symbols for e in red))
        # close over the non-constant replacements this mode needs
        changed = True
        while changed:
            changed = False
            for sym, e in repl:
                if sym in need and not is_const[sym]:
                    new = deps[sym] - need
                    if new:
                        need |= new
                        changed = True
        per_mode.append((mode, red, need))
    return dict(repl=repl, is_const=is_const, consts=consts, used_p=used_p, modes=per_mode)


def _side_functions(side, exprs_by_mode, doc_by_mode, states=STATES, offset=0):
    """The hot path of one valve side, split in two so the simulator pays for the parts that
    depend only on the held command and the parameters once per sample:

    * ``consts_<side>(u, p)``: those subexpressions, as a tuple of :data:`N_CONSTS` floats;
    * ``core_<side>_<mode>(x, s_v, p, c)``: dx/dt from the state tuple and the constants;
      its docstring lists exactly these arguments (`doc_by_mode`: mode -> (summary, the
      state's description, what s_v is, the returns), written into both signatures);
    * ``f_<side>_<mode>(x, u, s_v, p)``: the plain form, the two composed;
    * ``derived_<side>(p)``: the subexpressions that depend on the parameters alone (powers
      of kappa, the critical flow function, ...), which ``consts_<side>`` reads from
      ``p[N_PARAMS + offset + i]`` when the parameter vector carries them (a
      :class:`~workbench.Plant`'s does: :func:`derived`), else computes with the same
      arithmetic, so a plain ``ServoParams.vector()`` gives the same numbers.

    One common-subexpression elimination over the three modes of the side names the shared
    constants once (:func:`_side_parts`). Returns (sources, number of derived values)."""
    pr = _Printer()
    parts = _side_parts(exprs_by_mode, states)
    repl, is_const, consts = parts["repl"], parts["is_const"], parts["consts"]
    params = set(PARAMS)
    pconst = []                       # replacements of the parameters alone
    for sym, e in repl:
        if is_const[sym] and e.free_symbols <= (params | set(pconst)):
            pconst.append(sym)
    out = []
    used = set().union(*(dict(repl)[t].free_symbols for t in pconst)) & params if pconst \
        else set()
    out.append("\n".join(
        ["@jit(inline='always')", f"def derived_{side}(p):",
         f'    """The {side} side\'s subexpressions of the parameters alone (what '
         f'consts_{side} reads from\n    p[N_PARAMS + {offset}:]), a tuple."""']
        + _param_lines(used)
        + [f"    {sym} = {pr.doprint(e)}" for sym, e in repl if sym in pconst]
        + [f"    return ({', '.join(map(str, pconst))}{',' if len(pconst) == 1 else ''})"
           if pconst else "    return ()"]))
    # consts function: every constant used by any mode
    body = ["@jit(inline='always')",
            f"def consts_{side}(u, p):",
            f'    """Subexpressions of the {side}-side f that depend only on the command u [V]'
            f" and the parameters p;\n    computed once per sample (those of the parameters "
            f"alone read from p when it\n    carries them: derived_{side}). Returns a tuple of "
            f'N_CONSTS floats."""']
    body += _param_lines(parts["used_p"])
    if pconst:
        body.append("    if p.shape[0] > N_PARAMS:")
        body += [f"        {sym} = p[{len(PARAMS) + offset + i}]" for i, sym in enumerate(pconst)]
        body.append("    else:")
        body += [f"        {sym} = {pr.doprint(e)}" for sym, e in repl if sym in pconst]
    for sym, e in repl:
        if is_const[sym] and sym not in pconst:
            body.append(f"    {sym} = {pr.doprint(e)}")
    # padded to the module's length by _pad_consts once both sides are known
    items = [str(t) for t in consts] or ["0.0"]
    body.append(f"    return ({', '.join(items)}{_PAD.format(len(items))})")
    out.append("\n".join(body))
    for mode, red, need in parts["modes"]:
        lines = ["@jit(inline='always')",
                 f"def core_{side}_{mode}(x, s_v, p, c):",
                 f'    """{doc_by_mode[mode][0]}\n\n    Arguments: {doc_by_mode[mode][1]}, s_v '
                 f'({doc_by_mode[mode][2]}), p, c = consts_{side}(u, p)\n    (the per-sample '
                 f'constants of the held command u [V]).\n    {doc_by_mode[mode][3]}\n    """']
        lines += _unpack_lines(states, need)
        lines += _param_lines(need)
        for i, t in enumerate(consts):
            if t in need:
                lines.append(f"    {t} = c[{i}]")
        for sym, e in repl:
            if sym in need and not is_const[sym]:
                lines.append(f"    {sym} = {pr.doprint(e)}")
        lines.append(f"    return ({', '.join(pr.doprint(e) for e in red)})")
        out.append("\n".join(lines))
        out.append("\n".join([
            "@jit(inline='always')",
            f"def f_{side}_{mode}(x, u, s_v, p):",
            f'    """{doc_by_mode[mode][0]}\n\n    Arguments: {doc_by_mode[mode][1]}, u [V], '
            f's_v ({doc_by_mode[mode][2]}), p.\n    {doc_by_mode[mode][3]}\n    """',
            f"    return core_{side}_{mode}(x, s_v, p, consts_{side}(u, p))"]))
    return out, len(pconst)


def _derived_source(counts) -> str:
    """``derived(p)``: the parameters-alone subexpressions of both sides as one array, what
    a Plant appends to its parameter vector (``N_DERIVED`` values after ``N_PARAMS``)."""
    lines = ["@jit", "def derived(p):",
             '    """The values consts_<side> reads from a parameter vector that carries them: '
             "p = [ServoParams.vector(), derived(vector)]\n    (what workbench.Plant builds). "
             'An array of N_DERIVED floats."""',
             f"    out = np.empty({sum(counts)})"]
    k = 0
    for side, n in zip(SIDES, counts):
        if n:
            lines.append(f"    d = derived_{side}(p)")
            for i in range(n):
                lines.append(f"    out[{k}] = d[{i}]")
                k += 1
    lines.append("    return out")
    return "\n".join(lines)


#: Length of the tuple returned by consts_<side> (both sides padded to it), at least: a
#: model variant with more per-sample constants pads to its own count.
N_CONSTS = 24
_PAD = "@pad{}@"


def _pad_consts(text: str) -> tuple[str, int]:
    """`text` with the consts tuples padded to one length (N_CONSTS or the largest count)."""
    import re
    counts = [int(k) for k in re.findall(r"@pad(\d+)@", text)]
    n = max([N_CONSTS] + counts)
    out = re.sub(r"@pad(\d+)@", lambda m: ", 0.0" * (n - int(m.group(1))), text)
    return out, n


def _dispatch_source(modes=MODES) -> str:
    """``consts(u, side, p)`` and ``rhs(x, side, mode, s_v, p, c)``: the side (0 forward,
    1 reverse) and the mode code select the generated function (of the friction modes
    `modes` generated; stick last, the form every other mode code falls back to)."""
    lines = ["@jit(inline='always')", "def consts(u, side, p):",
             '    """Per-sample constants of side 0 (forward) or 1 (reverse) at command u [V]."""',
             "    if side == 0:", f"        return consts_{SIDES[0]}(u, p)",
             f"    return consts_{SIDES[1]}(u, p)", "", "", "@jit",
             "def rhs(x, side, mode, s_v, p, c):",
             '    """dx/dt (a tuple) on valve side 0/1 in friction mode `mode` (an end stop moves'
             ' like stick)."""']
    for i, side in enumerate(SIDES):
        ind = "    " if i == 0 else "    "
        if i == 0:
            lines.append("    if side == 0:")
            ind = "        "
        for j, mode in enumerate(m for m in ("slip", "band") if m in modes):
            kw = "if" if j == 0 else "elif"
            lines.append(f"{ind}{kw} mode == {mode.upper()}:")
            lines.append(f"{ind}    return core_{side}_{mode}(x, s_v, p, c)")
        lines.append(f"{ind}return core_{side}_stick(x, s_v, p, c)")
    return "\n".join(lines)


def _side_source(side_state) -> str:
    """``side_of(x, u)``: the valve side (0 forward, 1 reverse) from the held command or from
    the state that sets it; ``side_g(x, side)``: the event function of leaving `side` (> 0
    once left; never for a side set by the held command)."""
    if side_state is None:
        return "\n".join([
            "@jit(inline='always')", "def side_of(x, u):",
            '    """Valve side of the held command u [V]: 0 forward (u >= 5 V), 1 reverse."""',
            "    return 0 if u >= 5.0 else 1", "", "",
            "@jit(inline='always')", "def side_g(x, side):",
            '    """The side is the held command\'s: it cannot change within a sample."""',
            "    return -1.0"])
    k = side_state
    return "\n".join([
        "@jit(inline='always')", "def side_of(x, u):",
        f'    """Valve side of the state x[{k}] [V]: 0 forward (>= 5 V), 1 reverse."""',
        f"    return 0 if x[{k}] >= 5.0 else 1", "", "",
        "@jit(inline='always')", "def side_g(x, side):",
        f'    """Event function of leaving `side` (x[{k}] crossing 5 V), normalised."""',
        f"    return (5.0 - x[{k}]) / 5.0 if side == 0 else (x[{k}] - 5.0) / 5.0"])


def _rest_source(d) -> str:
    """``rest_state(y0, P, u, p)``: the state at rest at position y0 [m] with both chambers
    at P [Pa] under the held command u [V] (the added states at their rest values)."""
    pr = _Printer()
    P_r = sp.Symbol("P", positive=True)
    u_r = sp.Symbol("u", real=True)
    exprs = [sp.sympify(fn(u_r, P_r)) for fn in d.rest]
    extra = [pr.doprint(e) for e in exprs]
    items = ["y0", "0.0", "P", "P"] + [e if e != "0" else "0.0" for e in extra]
    used = set().union(*(e.free_symbols for e in exprs)) if exprs else set()
    return "\n".join([
        "@jit(inline='always')", "def rest_state(y0, P, u, p):",
        '    """The state at rest: position y0 [m], v = 0, both chambers at P [Pa], the added',
        '    states at rest under the held command u [V]."""'] + _param_lines(used) + [
        f"    return ({', '.join(items)})"])


def _state_helpers_source(nx: int) -> str:
    """Arithmetic on state tuples, unrolled for `nx` states (numba cannot add tuples)."""
    idx = range(nx)
    rest = "".join(f", x[{i}]" for i in range(2, nx))
    return "\n".join([
        "@jit(inline='always')", "def axpy(x, a, k):", '    """x + a k, elementwise."""',
        f"    return ({', '.join(f'x[{i}] + a * k[{i}]' for i in idx)})", "", "",
        "@jit(inline='always')", "def rk4_sum(x, h6, k1, k2, k3, k4):",
        '    """x + h6 (k1 + 2 k2 + 2 k3 + k4), elementwise (the RK4 update, h6 = h / 6)."""',
        "    return (" + ", ".join(f"x[{i}] + h6 * (k1[{i}] + 2.0 * k2[{i}] + 2.0 * k3[{i}] + "
                                   f"k4[{i}])" for i in idx) + ")", "", "",
        "@jit(inline='always')", "def set_yv(x, y, v):",
        '    """x with position y [m] and velocity v [m/s] replaced (the mode resets)."""',
        f"    return (y, v{rest})", "", "",
        "@jit(inline='always')", "def as_state(a):",
        '    """The state tuple of a float array of length NX."""',
        f"    return ({', '.join(f'a[{i}]' for i in idx)}{',' if nx == 1 else ''})"])


def state_index_names(names) -> tuple:
    """The names of the state indices the generated module defines: ``X_`` and the state's
    name in capitals (``X_Y, X_V, X_PA, X_PB``, then the options' states, e.g. ``X_ZB``).

    Examples
    --------
    >>> state_index_names(("y", "v", "Pa", "Pb", "zb"))
    ('X_Y', 'X_V', 'X_PA', 'X_PB', 'X_ZB')
    """
    out = tuple(f"X_{n.upper()}" for n in names)
    if len(set(out)) != len(out):
        raise ValueError(f"state names {names} give repeated indices {out}")
    return out


def _header_source(options, d, modes) -> list:
    """The module docstring, imports and constants (sides, modes, sizes, options, the state
    and parameter indices, mode codes, flow paths) of a generated model, as lines."""
    nx = len(d.states)
    porder = ", ".join(PARAM_ORDER)
    title = ("Numeric model generated from workbench.symbolic by workbench.codegen."
             if options.is_base else
             f"Numeric model variant {options.tag!r}, generated from workbench.symbolic by "
             "workbench.codegen.")
    parts = [
        f'"""{title}',
        "",
        "DO NOT EDIT: regenerate with ``python -m workbench.codegen``." if options.is_base
        else "DO NOT EDIT: written by workbench.model.variants from the symbolic model.",
        "",
        f"Parameter vector p (ServoParams.vector()): {porder}.",
        "",
        f"State x (a tuple of NX floats): {', '.join(d.state_names)}.",
        '"""',
        "import math",
        "",
        "import numpy as np",
        "",
        "from workbench._jit import jit",
        "",
        "",
        "@jit(inline='always')",
        "def pow_diff(b, e):",
        '    """b**(2 e) - b**(1 + e) with one power: q (q - b), q = b**e."""',
        "    q = b ** e",
        "    return q * (q - b)",
        "",
        "SIDES = " + repr(SIDES),
        "MODES = " + repr(modes),
        "N_CONSTS = @n_consts@",
        "#: Length of ServoParams.vector(), and of the parameters-alone values a Plant appends",
        "#: to it (derived).",
        f"N_PARAMS = {len(PARAM_ORDER)}",
        "N_DERIVED = @n_derived@",
        "",
        "#: The model options this module implements, and their short name.",
        f"OPTIONS = {options.as_dict()!r}",
        f"MODEL_TAG = {options.tag!r}",
        "#: The friction law (workbench.model.friction.get_law(FRICTION): its guards, checks, ...).",
        f"FRICTION = {options.friction!r}",
        "#: The friction-mode codes its guards assign, and the index of its state (-1: none).",
        f"FRICTION_MODES = {d.law.modes!r}",
        f"FRICTION_STATE = {d.friction_state if d.friction_state is not None else -1}",
        "",
        "#: The state vector: names, units, length.",
        f"STATE_NAMES = {tuple(d.state_names)!r}",
        f"STATE_UNITS = {tuple(d.state_units)!r}",
        f"NX = {nx}",
        "#: The index of each state in x (X_<NAME> for the state named <name>).",
    ] + [f"{n} = {i}" for i, n in enumerate(state_index_names(d.state_names))] + [
        "#: Whether a state (not the held command) sets the valve side, and which.",
        f"SIDE_FROM_STATE = {d.side_state is not None}",
        f"SIDE_STATE = {d.side_state if d.side_state is not None else -1}",
        "",
        "#: Index of each parameter in p.",
    ]
    parts += [f"I_{name} = {i}" for i, name in enumerate(PARAM_ORDER)]
    parts += ["", "#: Friction-mode codes (workbench.symbolic.motion.MODE_CODES)."]
    parts += [f"{m.upper()} = {c}" for m, c in MODE_CODES.items()]
    parts += [f"MODE_NAMES = {tuple(MODE_CODES)!r}", ""]
    parts += ["#: The four flow paths and, per side, which are orifices and which gap leaks.",
              f"PATHS = {PATHS!r}", f"PATH_KINDS = {d.path_kinds or PATH_KINDS!r}", ""]
    return parts


def _side_sources(d, modes, xdoc) -> tuple[list, list]:
    """Per valve side: the mode right-hand sides, flows, path flows and slip Jacobian, as
    source lines; and the number of derived values each side's functions take."""
    states = d.states
    nx = len(states)
    parts = []
    counts = []
    for side in SIDES:
        docs = {mode: (f"dx/dt on the {side} valve side in the {mode} friction mode.", xdoc,
                       f"sign of {'v' if mode == 'slip' else 'Fp'}; unused in stick",
                       "Returns dx/dt, a tuple in the units of x per second.")
                for mode in modes}
        srcs, n_derived = _side_functions(side, {m: list(d.f_all[side][m]) for m in modes},
                                          docs, states, offset=sum(counts))
        counts.append(n_derived)
        for src in srcs:
            parts += ["", src, ""]
        dMa, dMb = d.flows[side]
        parts += ["", _function(
            f"flows_{side}", ["x", "u", "p"], [dMa, dMb],
            f"Net mass inflows (dMa, dMb) [kg/s] on the {side} side.\n\n"
            f"    Arguments: {xdoc}, u [V], p.\n    ", states=states), ""]
        parts += ["", _function(
            f"paths_{side}", ["x", "u", "p"], list(d.paths[side]),
            f"The four path flows [kg/s] on the {side} side: supply->A, A->exhaust, "
            "supply->B, B->exhaust\n    (each signed by its pressure difference). "
            "Arguments: x, u, p.\n    ", states=states), ""]
        A, B = d.jacobian(side)
        J = A.row_join(B)
        parts += ["", _function(
            f"jac_{side}", ["x", "u", "s_v", "p"], list(J),
            f"Jacobian [df/dx | df/du] ({nx} x {nx + 1}) of the slip-mode f on the {side} side."
            "\n\n    Friction enters as its viscous part. Arguments: x, u, s_v, p.\n    ",
            shape=(nx, nx + 1), states=states), ""]
    return parts, counts


def _primitives_source(d) -> list:
    """The primitives (valve area, orifice and gap flows, pressure force, volumes) for plots
    and tests, as source lines."""
    parts = []
    a = sp.Symbol("a", nonnegative=True)
    from .symbolic.valve import a as a_sym
    parts += ["", _function("valve_area", ["a", "p"], [d.valve.area_si.subs(a_sym, a)],
                            "Effective area S [m^2] at opening a = |u - 5| [V] (Eq. 4).\n    "),
              ""]
    P1, P2, S_, rho, L = sp.symbols("P1 P2 S rho L", positive=True)
    parts += ["", _function("orifice_flow", ["P1", "P2", "S", "p"],
                            [orifice_directed(P1, P2, S_, derive_orifice())],
                            "Orifice mass flow [kg/s] from P1 [Pa] to P2 [Pa] through S [m^2]"
                            " (Eqs. 5-6); negative if P2 > P1.\n    "), ""]
    parts += ["", _function("gap_flow", ["P1", "P2", "rho", "L", "p"],
                            [gap_directed(P1, P2, rho, L, derive_gap())],
                            "Gap mass flow [kg/s] from P1 to P2 [Pa], density rho [kg/m^3], "
                            "overlap L [m] (Eq. 14).\n    "), ""]
    parts += ["", _function("pressure_force", ["P_a", "P_b", "p"], [d.Fp],
                            "Pressure force Fp = A (Pa - Pb) [N].\n    "), ""]
    parts += ["", _function("volumes", ["y", "p"], [d.Va, d.Vb],
                            "Chamber volumes (Va, Vb) [m^3] at position y [m] (Eq. 36).\n    "),
              ""]
    return parts


def generate_source(options=None) -> str:
    """The full text of the generated model module (deterministic): the base model
    (``_generated.py``) or a combination of model options (:class:`workbench.ModelOptions`;
    :mod:`workbench.model.variants` writes and imports those)."""
    from .options import ModelOptions
    options = ModelOptions.coerce(options)
    d = derive(options)
    modes = tuple(d.f_all[SIDES[0]])           # the friction law's generated modes
    parts = _header_source(options, d, modes)
    xdoc = (f"x = ({', '.join(f'{n} [{u}]' for n, u in zip(d.state_names, d.state_units))})"
            " a tuple")
    side_parts, counts = _side_sources(d, modes, xdoc)
    parts += side_parts
    parts += ["", _derived_source(counts), ""]
    parts += ["", _side_source(d.side_state), ""]
    parts += ["", _rest_source(d), ""]
    parts += ["", _dispatch_source(modes), ""]
    parts += ["", _state_helpers_source(len(d.states)), ""]
    parts += _primitives_source(d)
    text, n_consts = _pad_consts("\n".join(parts).rstrip() + "\n")
    text = text.replace("@n_consts@", str(n_consts), 1)
    text = text.replace("@n_derived@", str(sum(counts)), 1)
    # tidy: the printer writes math.sqrt etc.; nothing else to import
    return text


def write(path: Path = GENERATED_PATH) -> Path:
    """Regenerate and write the generated module (atomically)."""
    from ._io import atomic_write_text
    atomic_write_text(path, generate_source())
    return path


if __name__ == "__main__":  # pragma: no cover
    print(write())
