"""Controllers as portable C99: ``<name>.h`` and ``<name>.c`` from a compiled controller.

:func:`controller_c` translates the controller's compiled kernel (``kernel.py_func``, and every
jitted helper it calls) with :mod:`workbench.export.translate`, so the C is generated from the
same source as the kernel that :func:`workbench.simulate` runs: every controller following the
compiled protocol exports, built-in or a user's, as long as its kernel stays within the
documented subset. The parameter and state arrays of ``pack(u0, Ts)`` become two structs with
one field per block of ``param_layout()`` / ``state_layout()``, their values and units in
comments (``param_units`` / ``state_units`` of the controller class, see below).

The C interface (``<name>.h``)::

    typedef struct { <name>_params params; <name>_vars vars; double rec[...]; } <name>_state;
    void   <name>_init(<name>_state *s, double u0);    /* the exported values, from u0 [V] */
    double <name>_step(<name>_state *s, double r, const double meas[4]);   /* -> u [V] */

with ``meas = {y [m], pa [Pa], pb [Pa], ps [Pa]}`` (the protocol's measurement vector) and the
recorded internals in ``s->rec`` (index macros ``<NAME>_REC_<internal>``). Dependency-free C99
(math.h only, link with ``-lm``), no allocation, no globals, one state per loop.

How ``u0`` enters: :meth:`pack` is probed at three start commands; every entry of ``cp`` and
``cs`` must be either the same at all three or the start command itself (a bumpless start
copies u0 into the state or, for the front-end designs, into ``u_rest``). ``<name>_init``
writes u0 into exactly those entries. A ``pack`` that uses u0 otherwise is refused.

Units: a controller class may declare ``param_units`` and ``state_units``: block name -> a
unit string, or for a block of several entries a tuple of units or of (entry name, unit)
pairs. Undeclared units are written as "unit not declared".
"""
from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .._version import __version__
from .._checks import number, show
from ..controllers.base import MEAS_NAMES, MEAS_UNITS, N_MEAS, check_compiled, is_compiled
from ..model.valve import U_CENTRE
from ..params import ServoParams
from ._types import BOOL, F64, I64, Arr
from .translate import C_RESERVED, Program

#: C keywords (a struct field may take any other name, also a math.h function's).
_C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum
extern float for goto if inline int long register restrict return short signed sizeof static
struct switch typedef union unsigned void volatile while _Bool _Complex _Imaginary""".split())

__all__ = ["controller_source", "controller_c", "check_name", "u0_slots", "params_text",
           "PROBE_U0"]

#: The start commands [V] at which ``pack`` is probed for its use of u0.
PROBE_U0 = (U_CENTRE, 5.4375, 4.3125)
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,47}")
_A1 = Arr(1)


def check_name(name) -> str:
    """`name` checked as the C prefix of an export (a C identifier of at most 48 characters,
    starting with a letter, not a C keyword)."""
    if not isinstance(name, str):
        raise TypeError(f"name must be a str (a C identifier), got {type(name).__name__}")
    if not _NAME.fullmatch(name) or name in C_RESERVED or name.startswith("wb_"):
        raise ValueError(f"name must be a C identifier (a letter, then letters, digits or _, "
                         f"at most 48 characters, not a C keyword), got {show(name)}")
    return name


def u0_slots(controller, Ts: float):
    """Where ``pack(u0, Ts)`` puts the start command: (cp, cs at U_CENTRE, indices of cp
    equal to u0, indices of cs equal to u0). ValueError if an entry depends on u0 otherwise."""
    packs = [check_compiled(controller, u0, Ts)[1:3] for u0 in PROBE_U0]
    out = []
    for which, k in (("parameter", 0), ("state", 1)):
        arrs = [p[k] for p in packs]
        same = np.all([a == arrs[0] for a in arrs[1:]], axis=0) | \
            np.all([np.isnan(a) & np.isnan(arrs[0]) for a in arrs[1:]], axis=0)
        is_u0 = np.all([a == u for a, u in zip(arrs, PROBE_U0)], axis=0)
        bad = np.flatnonzero(~same & ~is_u0)
        if bad.size:
            raise ValueError(f"{type(controller).__name__}.pack(u0, Ts) makes {which} entries "
                             f"{bad.tolist()[:8]} depend on u0 other than by copying it: the "
                             "C init can only write u0 into entries; export a controller "
                             "whose pack copies u0")
        out.append(np.flatnonzero(is_u0 & ~same))
    return packs[0][0], packs[0][1], out[0], out[1]


def _num(v) -> str:
    return repr(float(v))


def _fields(layout, units: dict, values) -> list:
    """(C field name, size, offset, block name, unit text) per non-empty block."""
    out, used, off = [], set(), 0
    for bname, size in layout.blocks:
        c = re.sub(r"[^0-9A-Za-z_]", "_", bname) or "block"
        if c[0].isdigit() or c in _C_KEYWORDS:
            c = c + "_"
        while c in used:
            c += "_"
        used.add(c)
        if size:
            out.append((c, size, off, bname, _unit_text(units.get(bname), size, values,
                                                          off)))
        off += size
    return out


def _unit_text(spec, size, values, off) -> str:
    if spec is None:
        spec = "unit not declared"
    if size == 1:
        return f"[{spec}] = {_num(values[off])}" if isinstance(spec, str) else \
            f"[{spec!r}] = {_num(values[off])}"
    if isinstance(spec, str):
        return f"{size} entries [{spec}]"
    parts = []
    for j, s in enumerate(spec):
        parts.append(f"{s[0]} [{s[1]}]" if isinstance(s, tuple) else f"[{s}]")
    return f"{size} entries: " + ", ".join(parts)


def _struct(tname, fields, empty_note) -> list:
    lines = ["typedef struct {"]
    if not fields:
        lines.append(f"    double unused_;   /* {empty_note} */")
    for c, size, _, bname, unit in fields:
        decl = f"    double {c};" if size == 1 else f"    double {c}[{size}];"
        label = "" if c == bname else f"{bname}: "
        lines += _comment_lines(decl, label + unit)
    lines.append(f"}} {tname};")
    return lines


def _comment_lines(decl, text, width=96) -> list:
    head = f"{decl:<28} /* "
    wrapped = textwrap.wrap(text, width - len(head) - 3) or [""]
    lines = [head + wrapped[0]]
    lines += [" " * len(head) + w for w in wrapped[1:]]
    lines[-1] += " */"
    return lines


def _initializer(fields, values) -> str:
    """The struct's initializer, one field per line (long blocks wrapped)."""
    if not fields:
        return "{0.0}"
    items = []
    for c, size, off, _, _ in fields:
        vals = [_num(v) for v in values[off:off + size]]
        if size == 1:
            items.append(f"        {vals[0]},   /* {c} */")
        else:
            body = textwrap.wrap(", ".join(vals), 84)
            items.append(f"        /* {c} */ {{" + ("\n            ".join(body)) + "},")
    items[-1] = items[-1].replace(",   /*", "    /*", 1) if items[-1].endswith("*/") else \
        items[-1].rstrip(",")
    return "{\n" + "\n".join(items) + "\n    }"


def _assign_u0(var, fields, slots) -> list:
    out = []
    for k in slots:
        for c, size, off, _, _ in fields:
            if off <= k < off + size:
                out.append(f"    s->{var}.{c} = u0;" if size == 1 else
                           f"    s->{var}.{c}[{k - off}] = u0;")
    return out


def _design_params(controller) -> str:
    params = getattr(controller, "params", None)
    front = getattr(controller, "front", None)
    if not isinstance(params, ServoParams) and front is not None:
        params = getattr(front, "params", None)
    if not isinstance(params, ServoParams):
        return "none (the controller carries no model parameters)"
    return params_text(params)


def params_text(params: ServoParams) -> str:
    """A parameter set as the shortest expression that builds it from a preset."""
    for preset in ("consistent", "paper"):
        base = ServoParams.preset(preset)
        diff = params.differences(base)
        if not diff:
            return f"ServoParams.{preset}()"
    base = ServoParams.consistent()
    diff = params.differences(base)
    return "ServoParams.consistent().replace(" + ", ".join(
        f"{k}={v[0]!r}" for k, v in sorted(diff.items())) + ")"


def _banner(lines) -> str:
    body = [" * " + ln if ln else " *" for ln in lines]
    return "\n".join(["/*"] + [b.replace("*/", "* /") for b in body] + [" */"])


def controller_source(controller, name: str, Ts: float = 1e-3) -> dict:
    """The exported files of `controller` as text: ``{"<name>.h": ..., "<name>.c": ...}``.

    Parameters
    ----------
    controller : compiled controller
        Any controller following the compiled protocol (:mod:`workbench.controllers.base`).
    name : str
        The C prefix of every exported name (a C identifier, e.g. ``"pid"``).
    Ts : float
        Sample time [s] the parameters are packed for (controllers with continuous-time gains
        discretise them in ``pack``). Default 1e-3.

    Returns
    -------
    dict
        File name -> text (deterministic: the same inputs give the same bytes).

    Raises
    ------
    TypeError
        The controller does not follow the compiled protocol, or its kernel leaves the
        exportable subset (:mod:`workbench.export.translate`; the message names the
        construct, the function and the line).
    ValueError
        A bad name or Ts, or a ``pack`` that uses u0 other than by copying it.

    Examples
    --------
    >>> import workbench as wb
    >>> files = controller_source(wb.IncrementalPID.table4(), "pid")
    >>> sorted(files)
    ['pid.c', 'pid.h']
    >>> "double pid_step(pid_state *s, double r, const double meas[4]);" in files["pid.h"]
    True
    """
    name = check_name(name)
    Ts = number("Ts", Ts, "s", positive=True)
    if not is_compiled(controller):
        raise TypeError(f"controller_c exports compiled controllers (with a kernel, "
                        f"workbench.controllers.base); {type(controller).__name__} has none")
    kernel = controller.kernel
    cp, cs, cp_u0, cs_u0 = u0_slots(controller, Ts)
    prog = Program(f"{name}__")
    cname, ret = prog.function(kernel, (_A1, _A1, F64, _A1, _A1))
    if ret not in (F64, I64, BOOL):
        raise TypeError(f"{kernel.py_func.__qualname__} must return the command u [V] (a "
                        f"number), returns {ret!r}")
    ex = SimpleNamespace(
        name=name, up=name.upper(), Ts=Ts, cp=cp, cs=cs, cp_u0=cp_u0, cs_u0=cs_u0,
        internals=tuple(controller.internals), py=kernel.py_func, cls=type(controller).__name__,
        pf=_fields(controller.param_layout(), getattr(controller, "param_units", {}), cp),
        sf=_fields(controller.state_layout(), getattr(controller, "state_units", {}), cs),
        iu=getattr(controller, "internals_units", {}))
    banner = _banner_of(controller, ex)
    return {f"{name}.h": _header(ex, banner),
            f"{name}.c": _source(ex, banner, prog.source([cname]), cname, ret)}


def _banner_of(controller, ex) -> str:
    """The comment that opens both files: what, from where, how to use, the settings."""
    name, py = ex.name, ex.py
    settings = json.dumps(controller.settings, sort_keys=True, default=float)
    head = [f"{name}: {ex.cls}, exported as C99 by workbench {__version__} "
            f"(workbench.export.controller_c)",
            f"from its compiled kernel {py.__module__}.{py.__qualname__} and the helpers it "
            "calls. Generated: do not edit, export it again.", "",
            f"Use: {name}_state s; {name}_init(&s, u0); then every Ts = {_num(ex.Ts)} s",
            f"     u = {name}_step(&s, r, meas);",
            "r: reference position [m]; meas = {" + ", ".join(
                f"{n} [{u}]" for n, u in zip(MEAS_NAMES, MEAS_UNITS)) + "} (absolute "
            "pressures); u: the valve command [V], not saturated (the valve limits it to "
            "0-10 V); u0: the command [V] the loop starts from (the rest voltage, for a "
            "bumpless start).",
            "Dependency-free C99 (math.h; link with -lm), no allocation, no globals, one state "
            "per loop.", "",
            f"Designed on: {_design_params(controller)}", "Settings:"]
    lines = []
    for ln in head:
        lines += textwrap.wrap(ln, 92, subsequent_indent="  ") if ln else [""]
    lines += textwrap.wrap(settings, 92, break_on_hyphens=False)
    return _banner(lines)


def _header(ex, banner) -> str:
    """``<name>.h``: sizes, index macros of the internals, the structs, the two functions."""
    name, up, n_rec = ex.name, ex.up, len(ex.internals)
    guard = f"{up}_H"
    h = [banner, f"#ifndef {guard}", f"#define {guard}", "", "#ifdef __cplusplus",
         'extern "C" {', "#endif", "",
         f"#define {up}_NP {ex.cp.size}        /* parameters */",
         f"#define {up}_NS {ex.cs.size}        /* state entries */",
         f"#define {up}_NREC {n_rec}      /* recorded internals (s->rec) */",
         f"#define {up}_NMEAS {N_MEAS}     /* measurement vector */",
         f"#define {up}_TS {_num(ex.Ts)}   /* sample time [s] the parameters are for */", ""]
    for i, n in enumerate(ex.internals):
        macro = f"#define {up}_REC_{re.sub(r'[^0-9A-Za-z_]', '_', n).upper()} {i}"
        h.append(f"{macro:<40} /* {n} [{ex.iu.get(n, 'unit not declared')}] */")
    if ex.internals:
        h.append("")
    h += [f"/* Parameters: {ex.cls}.param_layout(), the values packed at Ts = {_num(ex.Ts)} "
          "s. */"]
    h += _struct(f"{name}_params", ex.pf, "no parameters") + [""]
    h += [f"/* State: {ex.cls}.state_layout(); <name>_init sets it. */"]
    h += _struct(f"{name}_vars", ex.sf, "no state") + [""]
    h += ["typedef struct {", f"    {name}_params params;", f"    {name}_vars vars;",
          f"    double rec[{max(n_rec, 1)}];    /* internals of the last step */",
          f"}} {name}_state;", "",
          "/* Fill s with the exported parameters and the start state for the command u0 [V]. */",
          f"void {name}_init({name}_state *s, double u0);",
          "/* One sample: reference r [m], measurements meas -> valve command u [V]. */",
          f"double {name}_step({name}_state *s, double r, const double meas[{N_MEAS}]);", "",
          "#ifdef __cplusplus", "}", "#endif", "", f"#endif /* {guard} */", ""]
    return "\n".join(h)


def _source(ex, banner, translated, cname, ret) -> str:
    """``<name>.c``: the translated kernel, ``<name>_init`` and ``<name>_step``."""
    name, n_rec = ex.name, len(ex.internals)
    c = [banner, "#include <math.h>", "", f'#include "{name}.h"', "",
         "/* the structs hold their doubles without padding, as the kernel's arrays */",
         f"typedef char {name}_params_packed[(sizeof({name}_params) == "
         f"{max(ex.cp.size, 1)} * sizeof(double)) ? 1 : -1];",
         f"typedef char {name}_vars_packed[(sizeof({name}_vars) == "
         f"{max(ex.cs.size, 1)} * sizeof(double)) ? 1 : -1];", "",
         f"/* the kernel {ex.py.__qualname__} and its helpers, translated */",
         translated.rstrip(), "",
         f"void {name}_init({name}_state *s, double u0)", "{",
         f"    const {name}_params p = {_initializer(ex.pf, ex.cp)};",
         f"    const {name}_vars v = {_initializer(ex.sf, ex.cs)};", "    int i;",
         "    s->params = p;", "    s->vars = v;",
         f"    for (i = 0; i < {max(n_rec, 1)}; i++) s->rec[i] = 0.0;"]
    c += _assign_u0("params", ex.pf, ex.cp_u0) + _assign_u0("vars", ex.sf, ex.cs_u0)
    if not (ex.cp_u0.size or ex.cs_u0.size):
        c.append("    (void)u0;")
    call = f"{cname}(cp, cs, r, mv, rec)"
    c += ["}", "",
          f"double {name}_step({name}_state *s, double r, const double meas[{N_MEAS}])", "{",
          f"    double m[{N_MEAS}];", "    wb_a1 cp, cs, mv, rec;", "    int i;",
          f"    for (i = 0; i < {N_MEAS}; i++) m[i] = meas[i];",
          "    cp.d = (double *)&s->params;", f"    cp.n = {ex.cp.size};",
          "    cs.d = (double *)&s->vars;", f"    cs.n = {ex.cs.size};",
          "    mv.d = m;", f"    mv.n = {N_MEAS};",
          "    rec.d = s->rec;", f"    rec.n = {n_rec};",
          f"    return {call};" if ret == F64 else f"    return (double){call};", "}", ""]
    return "\n".join(c)


def controller_c(controller, name: str, directory, Ts: float = 1e-3) -> tuple:
    """Write ``<name>.h`` and ``<name>.c`` of `controller` into the existing folder
    `directory` (each atomically: written to a temporary name, then renamed).

    Parameters and errors as :func:`controller_source`; `directory` must be an existing
    folder. Returns the paths (header, source).

    Examples
    --------
    >>> import tempfile, workbench as wb
    >>> d = tempfile.mkdtemp()
    >>> [p.name for p in wb.export.controller_c(wb.IncrementalPID.table4(), "pid", d)]
    ['pid.h', 'pid.c']
    """
    from .._io import atomic_write_text
    folder = _folder(directory)
    files = controller_source(controller, name, Ts)
    paths = []
    for fname in (f"{name}.h", f"{name}.c"):
        path = folder / fname
        atomic_write_text(path, files[fname])
        paths.append(path)
    return tuple(paths)


def _folder(directory) -> Path:
    if not isinstance(directory, (str, Path)):
        raise TypeError(f"directory must be a folder path (str or Path), got "
                        f"{type(directory).__name__}")
    folder = Path(directory)
    if not folder.is_dir():
        raise ValueError(f"directory must be an existing folder, got {show(str(directory))}")
    return folder
