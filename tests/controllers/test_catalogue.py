"""The controller catalogue (workbench.controllers.registry): one entry per controller carries
its name, label, plot style, the studies' preset factory and its studies; the command line,
the studies and the lessons read it, and a controller registered in a test reaches them all."""
from __future__ import annotations

import ast
import copy
from pathlib import Path

import numba
import numpy as np
import pytest

import workbench as wb
from workbench.controllers import registry
from workbench.controllers.base import Y
from workbench.plotting import PALETTE

ROOT = Path(__file__).resolve().parents[2]


# ------------------------------------------------------------------ a user's controller
@numba.njit
def _toy_kernel(cp, cs, r, meas, rec):
    """u = u0 + kp e: a P law around the start voltage; cp = [kp V/m], cs = [u0 V]."""
    e = r - meas[Y]
    rec[0] = e
    return cs[0] + cp[0] * e


class ToyP(wb.CompiledController):
    kernel = staticmethod(_toy_kernel)
    param_names = ("kp",)
    state_names = ("u0",)
    internals = ("e",)

    def __init__(self, kp=300.0):
        self.kp = kp

    @classmethod
    def preset(cls):
        return cls()

    def pack(self, u0, Ts):
        return np.array([float(self.kp)]), np.array([float(u0)])


def _toy_factory(params, reference):
    return ToyP(400.0 if reference == "sine" else 300.0)


TOY = registry.Entry("toy-p", ToyP, "preset", "a test's P controller", "toy P law",
                     dict(color="k", ls="-."), _toy_factory, registry.STUDIES)


@pytest.fixture
def toy():
    registry.register(TOY)
    try:
        yield TOY
    finally:
        registry.unregister(TOY.name)


# ------------------------------------------------------------------ the built-in entries
#: The labels and colours the figure sets drew before the catalogue (the design study's
#: LABELS/COLORS, the ensembles study's CONTROLLERS/COLORS, the robust study's label()/color()),
#: under the catalogue's names: the catalogue must keep every pixel.
BEFORE = {
    "pid": ("incremental PID, Table 4", "incremental PID, Table 4", PALETTE[7]),
    "rbf": ("RBF-tuned PID, Table 5 / 6", "RBF-tuned PID, Table 5", PALETTE[1]),
    "positional": ("positional PID, tuned", "positional PID, tuned", PALETTE[0]),
    "lqr": ("PVA+I state feedback, LQR", "PVA+I state feedback, LQR", PALETTE[4]),
    "cascade": ("force cascade, tuned", "force cascade, tuned", PALETTE[3]),
    "sliding": ("sliding mode", "sliding mode", PALETTE[2]),
}
ROBUST_BEFORE = {
    "adrc": ("active disturbance rejection (ESO), bandwidth-parametrised", PALETTE[5], "-"),
    "cascade-adaptive": ("force cascade, learned friction", PALETTE[3], "--"),
    "sliding-adaptive": ("sliding mode, learned friction", PALETTE[2], "--"),
}


def test_the_studies_keep_their_labels_colours_and_order():
    assert [e.name for e in registry.study("design")] == list(BEFORE)
    assert [e.name for e in registry.study("ensembles")] == list(BEFORE)
    assert [e.name for e in registry.study("robust")] == list(BEFORE) + list(ROBUST_BEFORE)
    for name, (design, other, colour) in BEFORE.items():
        e = registry.entry(name)
        assert e.label_in("design") == design
        assert e.label_in("ensembles") == e.label_in("robust") == other
        assert e.color == colour and e.style.get("ls", "-") == "-"
    for name, (label, colour, ls) in ROBUST_BEFORE.items():
        e = registry.entry(name)
        assert (e.label_in("robust"), e.color, e.style.get("ls", "-")) == (label, colour, ls)


def test_the_studies_factories_are_the_presets_they_ran():
    """The factories moved from the studies make the controllers the studies made: the paper's
    gains, Table 6 for the RBF's sine, the LQR gains designed on the consistent preset."""
    pc, pp = wb.ServoParams.consistent(), wb.ServoParams.paper()
    f = {e.name: e.factory for e in registry.entries()}
    assert f["pid"](pp, "sine").settings == wb.IncrementalPID.table4().settings
    assert f["rbf"](pc, "pulse").settings == wb.RBFTunedPID.table5().settings
    assert f["rbf"](pc, "sine").settings == wb.RBFTunedPID.table6().settings
    assert f["positional"](pp, "pulse").settings == wb.PositionalPID.tuned().settings
    lqr = f["lqr"](pp, "pulse")
    assert np.array_equal(lqr.gains[0], wb.design.lqr(pc).gains[0])
    assert lqr.settings == wb.StateFeedback(*wb.design.lqr(pc).gains, params=pp).settings
    assert f["cascade"](pp, "pulse").settings == wb.ForceCascade.tuned(params=pp).settings
    assert f["sliding"](pp, "pulse").settings == wb.SlidingMode.design(params=pp).settings
    # an entry without its own factory: make(name, params)
    assert f["adrc"](pc, "pulse").settings == registry.make("adrc", pc).settings


def test_names_is_a_live_view_of_the_entries():
    assert dict(registry.NAMES) == {e.name: (e.cls, e.preset, e.description)
                                    for e in registry.entries()}
    assert registry.catalogue()[:len(registry.NAMES)] == [e.name for e in registry.entries()]
    with pytest.raises(ValueError, match="not found"):
        registry.factory("os.system")
    with pytest.raises(ValueError, match="must be one of"):
        registry.entry("nope")


def test_register_rejects_a_taken_name_and_bad_entries():
    with pytest.raises(ValueError, match="already"):
        registry.register(registry.Entry("pid", ToyP, "preset", "again"))
    with pytest.raises(ValueError, match="already"):
        registry.register(registry.Entry("IncrementalPID", ToyP, "preset", "a class name"))
    with pytest.raises(TypeError, match="Entry"):
        registry.register(("toy", ToyP, "preset", "a tuple"))
    with pytest.raises(TypeError, match="studies"):
        registry.Entry("x", ToyP, "preset", "x", studies="design")
    with pytest.raises(ValueError, match="name"):
        registry.Entry("", ToyP, "preset", "x")
    e = registry.Entry("x", ToyP, "preset", "described")
    assert e.label == "described" and e.color is None and e.studies == ()
    with pytest.raises(AttributeError):
        e.label = "y"                                 # frozen
    assert copy.copy(e).factory is e.factory             # make(name, params) once registered


def test_a_registered_toy_reaches_the_cli_the_specs_and_every_study(toy, tmp_path, capsys):
    from analysis import design, ensembles, robust
    from workbench.cli import _build_parser, main

    assert registry.entries()[-1] is toy and registry.NAMES[toy.name][0] is ToyP
    assert toy.name in registry.catalogue()
    args = _build_parser().parse_args(["simulate", "--controller", toy.name, "--out", "x"])
    assert args.controller == toy.name
    out = tmp_path / "run.csv"
    assert main(["simulate", "--controller", toy.name, "--kp", "250", "--t-end", "0.3",
                 "--out", str(out)]) == 0, capsys.readouterr().err
    meta = wb.read_csv(out).meta["controller"]
    assert (meta["type"], meta["kp"]) == ("ToyP", 250.0)
    assert registry.from_spec({"type": toy.name, "kp": 5.0}).kp == 5.0
    # the studies' lists are the catalogue's
    assert list(design.controllers())[-1] == toy.name and toy.name in design.designed()
    assert design.controllers()[toy.name] is _toy_factory
    assert list(ensembles.controllers())[-1] == toy.name
    assert ensembles.controllers()[toy.name]().kp == 300.0
    assert robust.designs()[-1] == toy.name
    assert (robust.label(toy.name), robust.color(toy.name), robust.linestyle(toy.name)) == \
        ("toy P law", "k", "-.")


def test_an_unregistered_toy_is_gone_everywhere(toy):
    from analysis import design, ensembles, robust
    from workbench.cli import CLIError, _build_parser
    registry.unregister(toy.name)
    try:
        assert toy.name not in registry.NAMES and toy.name not in registry.catalogue()
        assert toy.name not in design.controllers() and toy.name not in ensembles.controllers()
        assert toy.name not in robust.designs()
        with pytest.raises(CLIError, match="invalid choice"):
            _build_parser().parse_args(["simulate", "--controller", toy.name, "--out", "x"])
    finally:
        registry.register(toy)                    # for the fixture's teardown


#: The studies that list controllers, and the only mapping of catalogue names one of them may
#: keep (the design findings' wording of the controllers they are about).
STUDY_FILES = ("design.py", "ensembles.py", "robust.py", "_robust_figs.py")
ALLOWED = {("design.py", "_PROSE")}


def _module_mappings(path):
    """(name, keys) of every module-level dict literal or dict(...) call with str keys."""
    out = []
    for node in ast.parse(path.read_text()).body:
        if not isinstance(node, ast.Assign) or not isinstance(node.targets[0], ast.Name):
            continue
        v, keys = node.value, []
        if isinstance(v, ast.Dict):
            keys = [k.value for k in v.keys if isinstance(k, ast.Constant)]
        elif isinstance(v, ast.Call) and getattr(v.func, "id", None) == "dict":
            keys = [k.arg for k in v.keywords if k.arg]
        elif isinstance(v, ast.Tuple):
            keys = [k.value for k in v.elts if isinstance(k, ast.Constant)]
        out.append((node.targets[0].id, keys))
    return out


def test_no_study_keeps_its_own_controller_list():
    """The studies' controllers are exactly the catalogue's entries of each study, and no
    study module keeps a table (a dict or a tuple) of the catalogue's controllers besides the
    design findings' prose and its named subjects (BEST, PAPER)."""
    from analysis import design, ensembles, robust
    assert list(design.controllers()) == [e.name for e in registry.study("design")]
    assert list(ensembles.controllers()) == [e.name for e in registry.study("ensembles")]
    assert list(robust.designs()) == [e.name for e in registry.study("robust")]
    names = set(registry.NAMES) | {"pid4", "rbf5", "smc"}       # and the studies' old keys
    for mod in (design, ensembles, robust):
        for old in ("CONTROLLERS", "LABELS", "COLORS", "DESIGNS", "DESIGNED", "_ENS_KEY"):
            assert not hasattr(mod, old), (mod.__name__, old)
    for file in STUDY_FILES:
        for var, keys in _module_mappings(ROOT / "analysis" / file):
            hits = names & set(keys)
            if len(hits) > 2 and (file, var) not in ALLOWED:
                pytest.fail(f"analysis/{file}: {var} lists controllers {sorted(hits)}; "
                            "they belong in the catalogue (workbench.controllers.registry)")


@pytest.mark.slow
def test_a_toy_controller_appears_in_a_quick_ensembles_build(toy, tmp_path):
    """One catalogue entry puts a controller through the ensembles study: the quick build's
    targets table, its Monte-Carlo file and its README have the toy."""
    import csv

    from analysis import load
    from analysis._common import FigureSet
    mod = load("ensembles")
    fs = FigureSet("ensembles", mod.TITLE, root=tmp_path, quick=True)
    mod.build(fs)
    fs.finish()
    rows = list(csv.DictReader(line for line in (fs.dir / "targets.csv").read_text()
                               .splitlines() if not line.startswith("#")))
    assert {r["controller"] for r in rows} == {e.name for e in registry.study("ensembles")}
    assert any(r["controller"] == toy.name for r in rows)
    assert (fs.dir / f"mc_{toy.name}.csv").exists()
    assert toy.label in (fs.dir / "README.md").read_text()
