"""Ensemble specifications written as TOML (``workbench sweep``); the format is described in
:mod:`workbench.ensemble` and shown by ``workbench sweep --example``.

Names resolve from catalogues only, never by importing or looking up what the file says:
``[controller] type`` is a name of the controller catalogue
(:func:`workbench.controllers.registry.factory`: ``"pid"``, ``"rbf"``, ``"positional"``, ...,
a class such as ``"IncrementalPID"`` or ``"RBFTunedPID"`` with its arguments, or a preset
such as ``"IncrementalPID.table4"``); ``[reference] type`` is one of ``"pulse"``, ``"sine"``,
``"step"``, ``"constant"`` (:mod:`workbench.reference`). Every other key of those tables is a
fixed argument, passed to that controller or reference and checked by it.

Your own controller factory
---------------------------
``type = "mypkg.factories:make_controller"`` names a function or class of your own module.
**Importing a module runs its code**, so a specification may only do it when the one who runs
it says so: ``workbench sweep spec.toml --allow-module mypkg.factories`` (repeatable), or
``load_spec(path, allow_modules=("mypkg.factories",))``. Only the modules named there are
imported; the name after the colon must be a function or class defined in that module (or a
classmethod of such a class, ``"mod:Class.preset"``), never a module, a builtin or something
the module imported from elsewhere. Standard-library modules (``os``, ``subprocess``,
``builtins``, ``sys``, ``importlib``, ``shutil``, ...) and the workbench itself (use the
catalogue names) are refused even when named.

Examples
--------
>>> spec = spec_from_toml('''
... kind = "grid"
... t_end = 1.0
... [controller]
... type = "IncrementalPID"
... ki = 1e-5
... kd = 1e-4
... [grid.gains]
... kp = [4.0, 8.0]
... [grid.params]
... mass = [0.4, 0.8]
... ''')
>>> spec.n_runs, spec.dims
(4, ('kp', 'mass'))
>>> spec_from_toml('kind = "grid"\\n[controller]\\ntype = "IncrementalPID.table4"\\n'
...                '[grid.params]\\nmas = [0.4]\\n')
Traceback (most recent call last):
...
ValueError: params['mas']: not a ServoParams field (did you mean 'mass'?)
>>> spec_from_toml('kind = "grid"\\n[controller]\\ntype = "os:system"\\n')
Traceback (most recent call last):
...
ValueError: [controller] type 'os:system': 'os' is a standard-library module; ...
"""
from __future__ import annotations

import importlib
import inspect
import os
import sys
import tomllib
from importlib import resources

from .._checks import show

__all__ = ["spec_from_toml", "load_spec", "spec_from_dict", "example_text", "EXAMPLE",
           "check_allow_modules", "spec_inputs"]

#: The shipped example (package data).
EXAMPLE = "sweep_example.toml"

_TOP = {"kind", "t_end", "Ts", "nsub", "y0", "seed", "n", "labels", "params", "controller",
        "reference", "grid", "draws", "cases", "outputs"}


def example_text() -> str:
    """The text of the shipped example specification."""
    return resources.files("workbench").joinpath("data", EXAMPLE).read_text(encoding="utf-8")


def _table(d, name):
    v = d.get(name, {})
    if not isinstance(v, dict):
        raise ValueError(f"[{name}] must be a table, got {show(v)}")
    return dict(v)


def check_allow_modules(allow_modules) -> tuple:
    """The modules a specification may import (``allow_modules`` of :func:`load_spec`, the
    ``--allow-module`` options), checked: dotted names of modules outside the standard library
    and the workbench."""
    if allow_modules is None:
        return ()
    if isinstance(allow_modules, str):
        allow_modules = (allow_modules,)
    out = []
    for m in allow_modules:
        if not isinstance(m, str) or not all(p.isidentifier() for p in m.split(".")):
            raise ValueError(f"allow_modules: a module name is a dotted name such as "
                             f"'mypkg.factories', got {show(m)}")
        _refuse_module(m, "allow_modules")
        out.append(m)
    return tuple(out)


def _refuse_module(mod: str, where: str) -> None:
    top = mod.partition(".")[0]
    if top in sys.stdlib_module_names or top in sys.builtin_module_names:
        raise ValueError(f"{where}: {mod!r} is a standard-library module; a specification "
                         "never imports one (name your own factory module)")
    if top == "workbench":
        raise ValueError(f"{where}: {mod!r} is part of the workbench; name its controllers "
                         "by catalogue names instead (e.g. type = \"pid\" or "
                         "\"IncrementalPID.table4\")")


def _user_factory(name: str, allow: tuple):
    """``module:attr`` from a module the user allowed: a function or class defined there."""
    where = f"[controller] type {name!r}"
    mod, _, attr = name.partition(":")
    _refuse_module(mod, where)
    if mod not in allow:
        hint = (f"--allow-module {mod} (load_spec(..., allow_modules=({mod!r},)))"
                if all(p.isidentifier() for p in mod.split(".")) else "--allow-module")
        raise ValueError(f"{where} would import module {mod!r}, which runs code; a "
                         f"specification imports only modules its user names with {hint}; "
                         "workbench controllers are named by catalogue names (e.g. "
                         "\"pid\", \"IncrementalPID.table4\")")
    parts = attr.split(".")
    if not 1 <= len(parts) <= 2 or not all(p.isidentifier() and not p.startswith("__")
                                            for p in parts):
        raise ValueError(f"{where}: after the colon comes a function or class of {mod!r} "
                         f"(or Class.classmethod), got {show(attr)}")
    try:
        module = importlib.import_module(mod)
    except ImportError as exc:
        raise ValueError(f"{where}: cannot import {mod!r} ({exc})") from None
    obj = vars(module).get(parts[0])
    if not ((inspect.isfunction(obj) or inspect.isclass(obj))
            and getattr(obj, "__module__", None) == mod):
        what = ("not defined in it" if obj is not None else "not found")
        raise ValueError(f"{where}: {parts[0]!r} of module {mod!r} is {what}; it must be a "
                         f"function or class defined in {mod!r} (not a module, a builtin or "
                         "a name imported from elsewhere)")
    if len(parts) == 2:
        raw = vars(obj).get(parts[1]) if inspect.isclass(obj) else None
        fn = getattr(raw, "__func__", raw)
        if not (isinstance(raw, (classmethod, staticmethod)) and inspect.isfunction(fn)
                and fn.__module__ == mod):
            raise ValueError(f"{where}: {parts[1]!r} must be a classmethod or staticmethod "
                             f"defined on class {parts[0]} of {mod!r}")
        obj = getattr(obj, parts[1])
    return obj


def _controller(t, allow=()):
    from ..controllers import registry
    name = t.pop("type", None)
    if not isinstance(name, str) or not name:
        raise ValueError("[controller] type must name a controller, e.g. \"pid\", "
                         "\"IncrementalPID\" or \"IncrementalPID.table4\"")
    if ":" in name:
        return _user_factory(name, allow), t
    try:
        return registry.factory(name), t
    except ValueError as exc:
        raise ValueError(f"[controller] type {exc} (or \"module:factory\" with "
                         "--allow-module)") from None


def _reference(t):
    from .. import reference as ref
    name = t.pop("type", "pulse")
    allowed = ("pulse", "sine", "step", "constant")
    if name not in allowed:
        raise ValueError(f"[reference] type must be one of {', '.join(map(repr, allowed))}, "
                         f"got {show(name)}")
    return getattr(ref, name), t


def _params(t, base_dir):
    from ..params import ServoParams
    preset = t.pop("preset", None)
    file = t.pop("file", None)
    if preset is not None and file is not None:
        raise ValueError("[params]: give preset or file, not both")
    if file is not None:
        path = file if os.path.isabs(file) or base_dir is None else os.path.join(base_dir, file)
        base = ServoParams.load(path)
    else:
        base = ServoParams.preset(preset or "consistent")
    return base.replace(**t) if t else base


def spec_from_dict(d: dict, base_dir=None, allow_modules=()):
    """A specification from the parsed TOML `d` (`base_dir`: where relative files are;
    `allow_modules`: the modules it may import, see the module notes)."""
    from .spec import Cases, Grid, MonteCarlo
    if not isinstance(d, dict):
        raise ValueError(f"a specification must be a table, got {show(d)}")
    unknown = sorted(set(d) - _TOP)
    if unknown:
        raise ValueError(f"unknown key {unknown[0]!r} at the top level (allowed: "
                         f"{', '.join(sorted(_TOP))})")
    kind = d.get("kind")
    kinds = ("grid", "montecarlo", "cases")
    if kind not in kinds:
        raise ValueError(f"kind must be one of {', '.join(map(repr, kinds))}, got {show(kind)}")
    factory, cargs = _controller(_table(d, "controller"), check_allow_modules(allow_modules))
    rfactory, rargs = _reference(_table(d, "reference"))
    try:
        base = _params(_table(d, "params"), base_dir)
    except TypeError as exc:          # unknown field in [params]
        raise ValueError(f"[params]: {exc}") from None
    common = dict(controller_args=cargs, reference=rfactory, reference_args=rargs, base=base,
                  outputs=_table(d, "outputs") or None)
    for k in ("t_end", "Ts", "nsub", "y0", "seed"):
        if k in d:
            common[k] = d[k]
    extra = {"grid": {"n", "draws", "cases", "labels"}, "montecarlo": {"grid", "cases", "labels"},
             "cases": {"grid", "draws", "n"}}[kind]
    wrong = sorted(extra & set(d))
    if wrong:
        raise ValueError(f"{wrong[0]!r} does not belong in a {kind} specification")
    try:
        if kind == "grid":
            g = _table(d, "grid")
            bad = sorted(set(g) - {"gains", "params", "settings"})
            if bad:
                raise ValueError(f"[grid.{bad[0]}]: the grid's tables are [grid.gains], "
                                 "[grid.params] and [grid.settings]")
            return Grid(factory, gains=_table(g, "gains"), params=_table(g, "params"),
                        settings=_table(g, "settings"), **common)
        if kind == "montecarlo":
            if "n" not in d:
                raise ValueError("a montecarlo specification needs n (the number of draws)")
            return MonteCarlo(factory, _table(d, "draws"), d["n"], **common)
        cases = d.get("cases", [])
        if not isinstance(cases, list):
            raise ValueError("cases must be an array of tables ([[cases]])")
        return Cases(factory, cases, labels=d.get("labels"), **common)
    except TypeError as exc:          # a number of the wrong kind (integer() and number())
        raise ValueError(str(exc)) from None


def _parse(text: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"invalid TOML: {exc}") from None


def spec_from_toml(text: str, base_dir=None, allow_modules=()):
    """A specification from TOML text (format: :mod:`workbench.ensemble`; `allow_modules`:
    the modules it may import, see the module notes)."""
    return spec_from_dict(_parse(text), base_dir, allow_modules)


def _read(path) -> str:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a file path, got {type(path).__name__}")
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise ValueError(f"{os.fspath(path)}: {exc.strerror}") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ValueError(f"{os.fspath(path)}: not UTF-8 text") from None


def load_spec(path, allow_modules=()):
    """A specification from a TOML file; errors name the file.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file.
    allow_modules : sequence of str
        Modules the specification may import for a ``"module:factory"`` controller (default
        none: catalogue names only). **Importing runs the module's code**: name only modules
        you trust (module notes).
    """
    allow = check_allow_modules(allow_modules)
    text = _read(path)
    try:
        return spec_from_toml(text, os.path.dirname(os.path.abspath(path)), allow)
    except ValueError as exc:
        raise ValueError(f"{os.fspath(path)}: {exc}") from None


def spec_inputs(path) -> list:
    """The files a specification file reads besides itself, as ``(what, path)`` pairs (its
    ``[params] file``, resolved against the specification's folder), for checking that an
    output does not replace one of them; nothing is imported or run."""
    text = _read(path)
    try:
        d = _parse(text)
    except ValueError as exc:
        raise ValueError(f"{os.fspath(path)}: {exc}") from None
    params = d.get("params") if isinstance(d, dict) else None
    file = params.get("file") if isinstance(params, dict) else None
    if not isinstance(file, str) or not file:
        return []
    base = os.path.dirname(os.path.abspath(path))
    return [("[params] file", file if os.path.isabs(file) else os.path.join(base, file))]
