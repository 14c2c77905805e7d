"""TOML specifications name controllers from the catalogue only: a file is not code. A user's
own factory module is imported only when its user names it (``allow_modules``,
``--allow-module``), never a standard-library module, never anything the module did not
define itself."""
from __future__ import annotations

import pickle
import sys
import textwrap

import pytest

import workbench as wb
from workbench.cli import main
from workbench.controllers import registry
from workbench.ensemble.config import load_spec, spec_from_toml


def _spec(ctrl: str, extra: str = "") -> str:
    return f'kind = "grid"\nt_end = 0.05\n[controller]\n{ctrl}\n{extra}'


@pytest.fixture
def no_runs(monkeypatch):
    import workbench.ensemble as ens
    monkeypatch.setattr(ens, "run_ensemble", lambda *a, **k: pytest.fail("ran"))


# ------------------------------------------------------------------ what a file may not name
DANGEROUS = [
    ('type = "os:system"\ncommand = "touch {pwned}"', "'os' is a standard-library module"),
    ('type = "subprocess:run"\nargs = ["touch", "{pwned}"]',
     "'subprocess' is a standard-library module"),
    ('type = "builtins:eval"\nsource = "open(\'{pwned}\', \'w\')"',
     "'builtins' is a standard-library module"),
    ('type = "posix:system"\ncommand = "touch {pwned}"', "'posix' is a standard-library module"),
    ('type = "importlib:import_module"\nname = "os"',
     "'importlib' is a standard-library module"),
    ('type = "shutil:rmtree"\npath = "{pwned}"', "'shutil' is a standard-library module"),
    ('type = "sys:exit"', "'sys' is a standard-library module"),
    ('type = "os.path:exists"', "'os.path' is a standard-library module"),
]


@pytest.mark.bad_input
@pytest.mark.parametrize("ctrl, match", DANGEROUS, ids=[c.split('"')[1] for c, _ in DANGEROUS])
def test_a_sweep_file_cannot_name_a_standard_library_function(tmp_path, ctrl, match):
    pwned = tmp_path / "pwned"
    text = _spec(ctrl.format(pwned=pwned))
    with pytest.raises(ValueError, match=match):
        spec_from_toml(text)
    with pytest.raises(ValueError, match="is a standard-library module"):   # not even allowed
        spec_from_toml(text, allow_modules=(ctrl.split('"')[1].split(":")[0],))
    assert not pwned.exists()


@pytest.mark.bad_input
def test_a_sweep_file_cannot_name_os_system_on_the_command_line(tmp_path, capsys, no_runs):
    pwned = tmp_path / "pwned"
    spec = tmp_path / "spec.toml"
    spec.write_text(_spec(f'type = "os:system"\ncommand = "touch {pwned}"'))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "r.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'os' is a standard-library module" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml"]


WALKS = [
    ("workbench:_io.atomic_write_text", "'workbench' is part of the workbench"),
    ("workbench.ensemble.config:importlib.import_module", "is part of the workbench"),
    ("IncrementalPID.__init__.__globals__", "not found"),
    ("IncrementalPID.mro", "not found"),
    ("IncrementalPID.reset", "not found"),
    ("reference.os.system", "not found"),
    ("_io.atomic_write_text", "not found"),
    ("simulate", "not found"),
    ("ensemble.config.importlib.import_module", "not found"),
    ("design.tune", "not found"),
    ("controllers.registry.load", "not found"),
]


@pytest.mark.bad_input
@pytest.mark.parametrize("name, match", WALKS, ids=[n for n, _ in WALKS])
def test_a_sweep_file_cannot_walk_the_attributes_of_the_workbench(name, match):
    with pytest.raises(ValueError, match=match):
        spec_from_toml(_spec(f'type = "{name}"'))


def test_the_refusal_lists_the_catalogue():
    with pytest.raises(ValueError, match=r"\[controller\] type 'Bang': not found; a controller "
                                         r"is named from the catalogue: pid, pid-table6, .*"
                                         r"IncrementalPID, .*IncrementalPID\.table4, .*"
                                         r"--allow-module"):
        spec_from_toml(_spec('type = "Bang"'))


@pytest.mark.bad_input
def test_a_grid_gains_list_of_commands_runs_no_command(tmp_path, capsys):
    pwned = [tmp_path / f"pwned{i}" for i in range(2)]
    cmds = ", ".join(f'"touch {p}"' for p in pwned)
    spec = tmp_path / "spec.toml"
    spec.write_text(_spec('type = "os:system"', f"[grid.gains]\ncommand = [{cmds}]\n"))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "r.csv")]) == 2
    # the same commands as the values of a catalogue controller: refused by it, run by nobody
    spec.write_text(_spec('type = "pid"', f"[grid.gains]\nkp = [{cmds}]\n"))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "r.csv")]) == 1
    err = capsys.readouterr().err
    assert "kp must be a number [V/m], got str 'touch" in err, err
    assert not any(p.exists() for p in pwned)


# ------------------------------------------------------------------ the catalogue
@pytest.mark.parametrize("name", registry.catalogue())
def test_every_catalogue_name_resolves_to_a_controller_factory(name):
    factory = registry.factory(name)
    if name in ("OpenLoop",):
        ctrl = factory(command=5.0)
    elif name in registry.CLASSES:
        ctrl = registry.make(next(n for n, (c, _, _) in registry.NAMES.items()
                                  if c.__name__ == name))
        assert isinstance(ctrl, factory)
        return
    else:
        ctrl = factory()
    assert callable(getattr(ctrl, "step", None)), name


def test_a_catalogue_name_takes_its_presets_arguments_and_is_picklable():
    spec = spec_from_toml(_spec('type = "pid"\nkd = 2e-4', "[grid.gains]\nkp = [4.0, 8.0]\n"))
    assert spec.make_controller(spec.run(1)).kp == 8.0
    assert spec.make_controller(spec.run(1)).kd == 2e-4
    assert spec.make_controller(spec.run(1)).ki == wb.IncrementalPID.table4().ki
    back = pickle.loads(pickle.dumps(spec.controller))       # the processes engine sends it
    assert back(kp=3.0).kp == 3.0
    assert spec.as_dict()["controller"]["factory"] == "workbench.controllers.registry:pid"
    with pytest.raises(ValueError, match=r"gains\['kq'\]: pid takes no argument 'kq'"):
        spec_from_toml(_spec('type = "pid"', "[grid.gains]\nkq = [4.0]\n"))


def test_existing_specifications_still_load():
    for ctrl in ('type = "IncrementalPID"\nkp = 8.0\nki = 1e-5\nkd = 1e-4',
                 'type = "IncrementalPID.table4"', 'type = "RBFTunedPID.table5"',
                 'type = "PositionalPID.tuned"', 'type = "OpenLoop"\ncommand = 5.0'):
        spec = spec_from_toml(_spec(ctrl, "[grid.params]\nmass = [0.5]\n"))
        assert callable(getattr(spec.make_controller(spec.run(0)), "step", None)), ctrl


# ------------------------------------------------------------------ the user's own module
@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """A module of the user's: importing it leaves a mark (so a test sees whether it ran)."""
    name = f"wb_user_{tmp_path.name.replace('-', '_')}"
    mark = tmp_path / "imported"
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(f"""
        import os
        import subprocess
        from os import system
        from pathlib import Path
        import workbench as wb

        Path({str(mark)!r}).write_text("imported")
        run = subprocess.run

        def make_pid(kp, ki=0.0):
            return wb.IncrementalPID(kp, ki, 1e-4)

        class Maker:
            @classmethod
            def pid(cls, kp):
                return wb.IncrementalPID(kp, 0.0, 0.0)
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield name, mark
    sys.modules.pop(name, None)


@pytest.mark.bad_input
def test_a_user_module_is_not_imported_without_opt_in(tmp_path, user_module, capsys, no_runs):
    name, mark = user_module
    spec = tmp_path / "spec.toml"
    spec.write_text(_spec(f'type = "{name}:make_pid"', "[grid.gains]\nkp = [4.0]\n"))
    with pytest.raises(ValueError, match=f"would import module '{name}', which runs code; a "
                                         f"specification imports only modules its user names "
                                         f"with --allow-module {name}"):
        load_spec(spec)
    with pytest.raises(ValueError, match="imports only modules its user names"):
        load_spec(spec, allow_modules=(name + "_other",))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "r.csv")]) == 2
    assert "--allow-module" in capsys.readouterr().err
    assert not mark.exists() and name not in sys.modules


def test_a_user_module_named_by_the_user_is_imported_and_runs(tmp_path, user_module, capsys):
    name, mark = user_module
    spec = tmp_path / "spec.toml"
    spec.write_text(_spec(f'type = "{name}:make_pid"\nki = 1e-5',
                          "[grid.gains]\nkp = [4.0, 8.0]\n"))
    s = load_spec(spec, allow_modules=(name,))
    assert mark.exists() and s.make_controller(s.run(1)).kp == 8.0
    out = tmp_path / "r.csv"
    assert main(["sweep", str(spec), "--out", str(out), "--allow-module", name]) == 0, \
        capsys.readouterr().err
    assert wb.ensemble.load(out)["status"].tolist() == ["ok", "ok"]
    s = spec_from_toml(_spec(f'type = "{name}:Maker.pid"', "[grid.gains]\nkp = [3.0]\n"),
                       allow_modules=[name])
    assert s.make_controller(s.run(0)).kp == 3.0


@pytest.mark.bad_input
@pytest.mark.parametrize("attr, match", [
    ("os.system", "'os' of module .* is not defined in it"),
    ("os", "'os' of module .* is not defined in it"),
    ("system", "'system' of module .* is not defined in it"),
    ("run", "'run' of module .* is not defined in it"),
    ("subprocess.run", "'subprocess' of module .* is not defined in it"),
    ("wb.simulate", "'wb' of module .* is not defined in it"),
    ("Path", "'Path' of module .* is not defined in it"),
    ("make_pid.__globals__", r"got 'make_pid.__globals__'"),
    ("Maker.__init__", r"got 'Maker.__init__'"),
    ("Maker.mro", "'mro' must be a classmethod or staticmethod defined on class Maker"),
    ("missing", "'missing' of module .* is not found"),
    ("Maker.pid.x", "a function or class of"),
])
def test_a_named_module_that_imports_os_cannot_be_walked_out_of(user_module, attr, match):
    name, _ = user_module
    with pytest.raises(ValueError, match=match):
        spec_from_toml(_spec(f'type = "{name}:{attr}"\ncommand = "true"'),
                       allow_modules=(name,))


@pytest.mark.bad_input
@pytest.mark.parametrize("allow, match", [
    (("os",), "'os' is a standard-library module"),
    (("subprocess",), "'subprocess' is a standard-library module"),
    (("builtins",), "'builtins' is a standard-library module"),
    (("workbench",), "'workbench' is part of the workbench"),
    (("../evil",), "a module name is a dotted name"),
    ((3,), "a module name is a dotted name"),
])
def test_allow_modules_refuses_what_a_specification_may_never_import(allow, match):
    with pytest.raises(ValueError, match=match):
        spec_from_toml(_spec('type = "pid"'), allow_modules=allow)


@pytest.mark.bad_input
def test_allow_module_os_on_the_command_line_exits_2(tmp_path, capsys, no_runs):
    spec = tmp_path / "spec.toml"
    spec.write_text(_spec('type = "os:system"\ncommand = "true"'))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "r.csv"),
                 "--allow-module", "os"]) == 2
    assert capsys.readouterr().err == ("workbench: error: --allow-module 'os' is a "
                                       "standard-library module; a specification never imports "
                                       "one (name your own factory module)\n")


def test_the_help_and_the_example_say_that_allow_module_runs_code(capsys):
    assert main(["sweep", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "RUNS ITS CODE" in text and "--allow-module MODULE" in text
    assert "RUNS THE MODULE'S CODE" in text
    assert main(["sweep", "--example"]) == 0
    assert "RUNS ITS CODE" in capsys.readouterr().out
