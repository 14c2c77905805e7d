"""The public surface of the package: every keyword catch-all refuses an unknown keyword with
a TypeError (as python-control's ``kwargs_test.py`` checks for its own), and every module's
``__all__`` lists exactly its public names.

Both tests enumerate what they check (with :mod:`inspect` and :mod:`ast`), so a new function
with ``**kw`` or a new public name fails here until it is covered or excluded with a reason.
"""
from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import workbench as wb

ROOT = Path(wb.__file__).resolve().parent


def _public_module_names():
    """``workbench`` and every module below it with no private component (``_x``)."""
    yield "workbench"
    for m in pkgutil.walk_packages(wb.__path__, "workbench."):
        if not any(part.startswith("_") for part in m.name.split(".")):
            yield m.name


MODULES = sorted(_public_module_names())


def _has_var_keyword(fn) -> bool:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return False
    return any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())


def _ours(fn) -> bool:
    return inspect.isfunction(fn) and fn.__module__.startswith("workbench")


def _var_keyword_callables() -> dict:
    """Qualified name -> callable, for every public function, class (its __init__) and public
    method reachable through a public module's ``__all__`` that takes ``**kw``."""
    out = {}
    for name in MODULES:
        mod = importlib.import_module(name)
        for attr in getattr(mod, "__all__", ()):
            obj = getattr(mod, attr, None)
            if _ours(obj) and _has_var_keyword(obj):
                out.setdefault(f"{obj.__module__}.{obj.__qualname__}", obj)
            elif inspect.isclass(obj) and obj.__module__.startswith("workbench"):
                init = obj.__dict__.get("__init__")
                if _ours(init) and _has_var_keyword(init):
                    out.setdefault(f"{obj.__module__}.{obj.__qualname__}", obj)
                for mname, member in inspect.getmembers(obj):
                    fn = getattr(member, "__func__", member)
                    if not mname.startswith("_") and _ours(fn) and _has_var_keyword(fn):
                        out.setdefault(f"{fn.__module__}.{fn.__qualname__}", fn)
    return out


# ------------------------------------------------------------------ (a) unknown keywords
def _rig():
    return wb.identification.load_example()


def _result():
    return wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.step(0.01), 0.02)


def _lqr_alias(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return wb.StateFeedback.lqr(None, **kw)


def _benchmark():
    return wb.design.benchmark.benchmark({"pid": lambda p, ref: wb.PositionalPID.reported()},
                                         presets=("consistent",), references=("pulse",),
                                         t_end=0.05)


_C = "workbench.controllers."
#: Qualified name -> a call with the given keywords (the other arguments valid).
CALLS = {
    _C + "adaptive.AdaptiveFriction.from_params":
        lambda **kw: wb.AdaptiveFriction.from_params(None, **kw),
    _C + "adrc.ADRC": lambda **kw: wb.ADRC(**kw),
    _C + "adrc.ADRC.design": lambda **kw: wb.ADRC.design(**kw),
    _C + "force_cascade.ForceCascade": lambda **kw: wb.ForceCascade(2e4, 150.0, 0.5, **kw),
    _C + "force_cascade.ForceCascade.adaptive": lambda **kw: wb.ForceCascade.adaptive(**kw),
    _C + "force_cascade.ForceCascade.hand": lambda **kw: wb.ForceCascade.hand(**kw),
    _C + "force_cascade.ForceCascade.tuned": lambda **kw: wb.ForceCascade.tuned(**kw),
    _C + "positional_pid.PositionalPID.reported": lambda **kw: wb.PositionalPID.reported(**kw),
    _C + "positional_pid.PositionalPID.tuned": lambda **kw: wb.PositionalPID.tuned(**kw),
    _C + "rbf.RBFTunedPID.book": lambda **kw: wb.RBFTunedPID.book(**kw),
    _C + "rbf.RBFTunedPID.table5": lambda **kw: wb.RBFTunedPID.table5(**kw),
    _C + "rbf.RBFTunedPID.table6": lambda **kw: wb.RBFTunedPID.table6(**kw),
    _C + "registry.make": lambda **kw: wb.controllers.registry.make("pid", **kw),
    _C + "sliding_mode.SlidingMode": lambda **kw: wb.SlidingMode(**kw),
    _C + "sliding_mode.SlidingMode.adaptive": lambda **kw: wb.SlidingMode.adaptive(**kw),
    _C + "sliding_mode.SlidingMode.design": lambda **kw: wb.SlidingMode.design(**kw),
    _C + "state_feedback.StateFeedback":
        lambda **kw: wb.StateFeedback(5000.0, 20.0, 0.8, 9e4, **kw),
    _C + "state_feedback.StateFeedback.lqr": _lqr_alias,
    "workbench.design.robust.corner_cases": lambda **kw: wb.design.robust.corner_cases(**kw),
    "workbench.design.robust.option_cases": lambda **kw: wb.design.robust.option_cases(**kw),
    "workbench.design.robust.sine_cases": lambda **kw: wb.design.robust.sine_cases(**kw),
    "workbench.design.robust.spread": lambda **kw: wb.design.robust.spread(n=2, **kw),
    "workbench.design.statefb.lqr": lambda **kw: wb.design.lqr(**kw),
    "workbench.design.statefb.place":
        lambda **kw: wb.design.place([-60 + 110j, -60 - 110j, -50, -30], **kw),
    "workbench.ensemble.spec.Cases":
        lambda **kw: wb.Cases(wb.IncrementalPID.table4(), [{}], **kw),
    "workbench.ensemble.spec.Grid": lambda **kw: wb.Grid(wb.IncrementalPID.table4(), **kw),
    "workbench.ensemble.spec.MonteCarlo":
        lambda **kw: wb.MonteCarlo(wb.IncrementalPID.table4(), {}, 2, **kw),
    "workbench.estimation.kalman.VelocityEstimator.from_sensor":
        lambda **kw: wb.VelocityEstimator.from_sensor(wb.SensorModel(), **kw),
    "workbench.identification.calibrate.ReplaySpec.replace":
        lambda **kw: wb.identification.ReplaySpec().replace(**kw),
    "workbench.identification.calibrate.bisect":
        lambda **kw: wb.identification.bisect(_rig(), **kw),
    "workbench.identification.calibrate.fit_parameters":
        lambda **kw: wb.identification.fit_parameters(_rig(), **kw),
    "workbench.identification.constant_pressure.ConstantPressureRun.steady_speed":
        lambda **kw: wb.identification.constant_pressure_test(t_end=0.2).steady_speed(**kw),
    "workbench.identification.creep.CreepTest.analyse":
        lambda **kw: wb.identification.creeping_test(t_end=0.2).analyse(**kw),
    "workbench.identification.friction.identify_friction":
        lambda **kw: wb.identification.identify_friction(**kw),
    "workbench.identification.plotting.save_comparison":
        lambda **kw: wb.identification.save_comparison("/nonexistent/x.png", _rig(),
                                                        wb.identification.replay(_rig()), **kw),
    "workbench.identification.replay.replay":
        lambda **kw: wb.identification.replay(_rig(), **kw),
    "workbench.identification.rigdata.RigData.to_csv":
        lambda **kw: _rig().to_csv("/nonexistent/x.csv", **kw),
    "workbench.params.ServoParams.replace":
        lambda **kw: wb.ServoParams.consistent().replace(**kw),
    "workbench.plotting.legend_outside":
        lambda **kw: wb.plotting.legend_outside(wb.plotting.subplots()[0], **kw),
    "workbench.plotting.plot_command": lambda **kw: wb.plotting.plot_command(_result(), **kw),
    "workbench.plotting.plot_position":
        lambda **kw: wb.plotting.plot_position(_result(), **kw),
    "workbench.plotting.style": lambda **kw: wb.plotting.style(**kw),
    "workbench.plotting.subplots": lambda **kw: wb.plotting.subplots(**kw),
    "workbench.simulate.sensors.Sensors.noisy": lambda **kw: wb.Sensors.noisy(**kw),
}

#: Catch-alls whose keywords are data, not options: any name is valid.
KEYWORDS_ARE_DATA = {
    _C + "base.Layout.of": "the keywords are the sized entries' names",
    "workbench.design.benchmark.Benchmark.edges": "the keywords are column = value filters",
    "workbench.design.benchmark.Benchmark.select": "the keywords are column = value filters",
}


def test_every_keyword_catch_all_is_covered():
    """A new public function or method with ``**kw`` must be added to CALLS (or, when its
    keywords are data, to KEYWORDS_ARE_DATA)."""
    found = set(_var_keyword_callables())
    covered = set(CALLS) | set(KEYWORDS_ARE_DATA)
    assert sorted(found - covered) == [], "not covered by tests/test_api.py"
    assert sorted(covered - found) == [], "covered but gone (remove from tests/test_api.py)"


@pytest.mark.bad_input
@pytest.mark.parametrize("name", sorted(CALLS))
def test_an_unknown_keyword_is_a_type_error(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(TypeError, match="no_such_keyword"):
        CALLS[name](no_such_keyword=1.0)


def test_the_lqr_alias_warns_and_is_the_design():
    with pytest.warns(DeprecationWarning, match="workbench.design.lqr"):
        c = wb.StateFeedback.lqr()
    assert c.gains == wb.design.lqr().gains


# ------------------------------------------------------------------ (b) __all__
def _defined_names(path: Path) -> list:
    """The public names a module binds at its top level by def, class or assignment (not by
    import), in order."""
    tree = ast.parse(path.read_text())
    out = []
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.append(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            for t in (node.targets if isinstance(node, ast.Assign) else [node.target]):
                out += [n.id for n in ast.walk(t) if isinstance(n, ast.Name)]
    return [n for n in dict.fromkeys(out) if not n.startswith("_")]


def _module_path(name: str) -> Path:
    mod = importlib.import_module(name)
    return Path(mod.__file__)


#: Modules without ``__all__``, with the reason.
NO_ALL: dict = {}

#: Module -> {name: reason}: public-looking names deliberately not in ``__all__``.
EXCLUDED = {
    "workbench.model.friction.lugre": {"net_force": "an inline helper template of the guards"},
}


def _excluded_by_rule(modname: str, name: str, value) -> str | None:
    """Why a public-looking name need not be in ``__all__``, or None."""
    mod = importlib.import_module(modname)
    if value is None and hasattr(mod, "TEMPLATES"):
        return "a placeholder of a numba template module, bound by specialisation"
    if (modname.startswith("workbench.controllers.") and name.isupper()
            and isinstance(value, int)):
        return "an index into a controller's packed parameter or state vector (its Layout)"
    if modname.startswith("workbench.symbolic."):
        import sympy as sp
        if isinstance(value, sp.Basic):
            return "a working symbol of the derivation"
    return None


@pytest.mark.parametrize("modname", MODULES)
def test_all_lists_exactly_the_public_names(modname):
    mod = importlib.import_module(modname)
    if modname in NO_ALL:
        assert not hasattr(mod, "__all__"), f"{modname} has __all__ now: drop it from NO_ALL"
        return
    assert hasattr(mod, "__all__"), f"{modname} has no __all__"
    names = list(mod.__all__)
    assert len(names) == len(set(names)), f"duplicates in {modname}.__all__"
    missing = [n for n in names if not hasattr(mod, n)]
    assert missing == [], f"{modname}.__all__ names what it does not have"
    excluded = EXCLUDED.get(modname, {})
    unlisted = [n for n in _defined_names(_module_path(modname))
                if n not in names and n not in excluded
                and _excluded_by_rule(modname, n, getattr(mod, n, None)) is None]
    assert unlisted == [], f"public names of {modname} missing from its __all__"
    stale = [n for n in excluded if n in names or not hasattr(mod, n)]
    assert stale == [], f"stale exclusions for {modname}"


def test_the_renamed_modules_keep_their_old_paths_working():
    """workbench.design.tune is the function; its module is workbench.design.tuning (the old
    from-import path still resolves to it)."""
    import workbench.design.tuning as tuning
    from workbench.design.tune import sine_objective
    assert wb.design.tune is tuning.tune and callable(wb.design.tune)
    assert sine_objective is tuning.sine_objective
    import workbench.model.scipy_check as sc
    assert callable(sc.run_scipy)


def test_the_studies_are_not_installed_as_a_package():
    """pyproject installs workbench only: analysis/ runs from the repository."""
    import tomllib
    cfg = tomllib.loads((ROOT.parent / "pyproject.toml").read_text())
    include = cfg["tool"]["setuptools"]["packages"]["find"]["include"]
    assert include == ["workbench*"]


def test_the_result_names_its_states_as_its_attributes():
    res = _result()
    assert res.state_names[:4] == ("y", "v", "pa", "pb")
    for n in res.state_names:
        assert np.array_equal(getattr(res, n), res.state(n))


def test_the_tuned_presets_do_not_import_the_design_package():
    """The controllers read their tuned presets themselves (workbench.controllers.tuned):
    making them imports nothing of workbench.design, which builds on the controllers."""
    import subprocess
    import sys
    code = ("import sys, workbench as wb; wb.PositionalPID.tuned(); wb.ForceCascade.tuned(); "
            "wb.ForceCascade.adaptive(); print('workbench.design' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=600, cwd=ROOT.parent)
    assert out.stdout == "False\n", out.stderr
