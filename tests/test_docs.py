"""docs/model.md stays true to the code.

* every ``tests/<file>.py::<name>`` it cites is a test function of that file (found with
  ``ast``, so nothing is run; a parametrized test is cited without its bracket part);
* every ``workbench.<module>.<name>`` it cites imports and resolves by getattr (and every
  short ``ServoParams.<name>`` is an attribute of the class), and every ``workbench/...``,
  ``tests/...`` file and ``figures/...`` path it cites exists;
* the numbers of its "Checked numbers" table, and the rest-voltage bands wherever they appear,
  agree with the code within the tolerances below.

Fast (no simulation, no sympy derivation) and deterministic.
"""
from __future__ import annotations

import ast
import importlib
import math
import re
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

import workbench as wb

ROOT = Path(__file__).resolve().parents[1]
DOC_PATH = ROOT / "docs" / "model.md"
DOC = DOC_PATH.read_text(encoding="utf-8")

TEST_REF = re.compile(r"\btests/([\w/]+\.py)::(\w+)")
PY_REF = re.compile(r"(?<![\w/.])workbench(?:\.[A-Za-z_]\w*)+")
FILE_REF = re.compile(r"(?<![\w/.])((?:workbench|tests|analysis|notebooks|docs)/[\w/.-]*\w)")
FIG_REF = re.compile(r"(?<![\w/.])(figures/[\w/.-]*\w)")


def _unique(pattern, group=0):
    return sorted({m.group(group) for m in pattern.finditer(DOC)})


# ------------------------------------------------------------------ references to tests
@lru_cache(maxsize=None)
def _test_functions(relpath: str) -> frozenset:
    tree = ast.parse((ROOT / "tests" / relpath).read_text(encoding="utf-8"))
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            names.add(node.name)
        elif isinstance(node, ast.ClassDef) and node.name.startswith("Test"):
            names.update(n.name for n in node.body
                         if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)))
    return frozenset(n for n in names if n.startswith("test"))


TEST_REFS = sorted({(m.group(1), m.group(2)) for m in TEST_REF.finditer(DOC)})


def test_the_document_cites_tests():
    assert len(TEST_REFS) > 40


@pytest.mark.parametrize("relpath, name", TEST_REFS, ids=[f"{f}::{n}" for f, n in TEST_REFS])
def test_cited_test_exists(relpath, name):
    assert (ROOT / "tests" / relpath).is_file(), f"tests/{relpath} does not exist"
    assert name in _test_functions(relpath), f"tests/{relpath} has no test function {name}"


# ------------------------------------------------------------------ references to the code
def _resolve(dotted: str):
    """Import the longest module prefix of `dotted`, then getattr the rest."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        name = ".".join(parts[:i])
        try:
            obj = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if not (name == exc.name or name.startswith(exc.name + ".")):
                raise                   # a real import error inside an existing module
            continue
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                raise AttributeError(f"{'.'.join(parts[:parts.index(attr)])} has no {attr!r}")
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(dotted)


PY_REFS = _unique(PY_REF)


def test_the_document_cites_the_code():
    assert len(PY_REFS) > 60


@pytest.mark.parametrize("dotted", PY_REFS)
def test_cited_python_name_exists(dotted):
    _resolve(dotted)


SP_REFS = sorted({m.group(1) for m in re.finditer(r"`ServoParams\.(\w+)`", DOC)})


@pytest.mark.parametrize("name", SP_REFS)
def test_cited_parameter_field_exists(name):
    """The short form `ServoParams.<name>` of the assumptions table."""
    assert hasattr(wb.ServoParams, name), f"ServoParams has no {name!r}"


PATH_REFS = sorted(set(_unique(FILE_REF, 1)) | set(_unique(FIG_REF, 1)))


@pytest.mark.parametrize("relpath", PATH_REFS)
def test_cited_path_exists(relpath):
    assert (ROOT / relpath).exists(), f"{relpath} does not exist"


# ------------------------------------------------------------------ numbers
@lru_cache(maxsize=None)
def _ops():
    pc, pp = wb.ServoParams.consistent(), wb.ServoParams.paper()
    return dict(
        fwd=wb.operating_point(pc, 0.0, "forward"), rev=wb.operating_point(pc, 0.0, "reverse"),
        fwd_paper=wb.operating_point(pp, 0.0, "forward"),
        rev_paper=wb.operating_point(pp, 0.0, "reverse"))


def _critical_ratio_of_the_generated_law(quoted: float, tol: float) -> float:
    """The quoted b if the generated orifice law is choked just below it and subsonic just
    above it (within tol), else nan."""
    from workbench import _generated as g
    p = wb.ServoParams.consistent()
    pv, S, Pu = p.vector(), 1e-6, p.Ps
    choked = g.orifice_flow(Pu, 0.1 * Pu, S, pv)[0]
    below = g.orifice_flow(Pu, (quoted - tol) * Pu, S, pv)[0]
    above = g.orifice_flow(Pu, (quoted + tol) * Pu, S, pv)[0]
    return quoted if (below == choked and above < choked) else math.nan


def _natural_frequency():
    from workbench import linear
    p = wb.ServoParams.consistent()
    return linear.natural_frequency_estimate(p, _ops()["fwd"])


def _kink_mm():
    from workbench import linear
    return -linear.kink_error(_ops()["fwd"], 8.0) * 1e3


def _table1(attr):
    from workbench import identification
    return getattr(identification.table1_fit(), attr)


def _spool_bandwidth_hz():
    """The -3 dB frequency of the default spool lag, from its symbolic derivation [Hz]."""
    from workbench.symbolic.spool import derive_spool
    d = derive_spool()
    bw = d.bandwidth.subs({d.symbols.wn: P.spool_wn, d.symbols.zeta: P.spool_zeta})
    return float(bw) / (2 * math.pi)


P = wb.ServoParams.consistent()

#: key of the "Checked numbers" table -> (value from the code, unit in the table, tolerance).
#: Tolerances are half a unit of the last quoted digit unless said otherwise.
CHECKS = {
    "R": (lambda: P.R, "J/(kg K)", 5e-3),
    "b": (lambda: (2 / (P.kappa + 1)) ** (P.kappa / (P.kappa - 1)), "", 5e-5),
    "Ps": (lambda: P.Ps / 1e3, "kPa", 5e-4),
    "q5": (lambda: P.q(5.0), "L/min", 0.05),
    "S_max": (lambda: float(wb.Plant(P).valve_area(10.0)) * 1e6, "mm^2", 5e-4),
    "u_op": (lambda: _ops()["fwd"].u, "V", 5e-5),
    "u_op_rev": (lambda: _ops()["rev"].u, "V", 5e-5),
    "P_op": (lambda: _ops()["fwd"].pressure / 1e3, "kPa", 0.05),
    "u_op_paper": (lambda: _ops()["fwd_paper"].u, "V", 5e-5),
    "u_op_rev_paper": (lambda: _ops()["rev_paper"].u, "V", 5e-5),
    "kink": (_kink_mm, "mm", 5e-3),
    "omega_n": (_natural_frequency, "rad/s", 5e-3),
    "F_band_edge": (lambda: P.Fdf + P.beta * P.Dv, "N", 5e-3),
    "F_fig10_stop": (lambda: P.A * 0.045e6, "N", 5e-3),
    "F_fig10_breakaway": (lambda: P.A * 0.065e6, "N", 5e-3),
    "table1_Fdf": (lambda: _table1("Fdf"), "N", 5e-3),
    "table1_beta": (lambda: _table1("beta"), "N s/m", 5e-3),
    "spool_bw": (lambda: _spool_bandwidth_hz(), "Hz", 0.05),
}


def _checked_table() -> dict:
    """key -> value cell of the "Checked numbers" table."""
    section = DOC.split("## Checked numbers", 1)[1]
    rows = {}
    for line in section.splitlines():
        m = re.match(r"\|\s*`(\w+)`\s*\|[^|]*\|\s*([^|]+?)\s*\|\s*$", line)
        if m:
            assert m.group(1) not in rows, f"key {m.group(1)} appears twice"
            rows[m.group(1)] = m.group(2)
    return rows


def test_checked_table_has_exactly_the_checked_keys():
    assert sorted(_checked_table()) == sorted(CHECKS)


@pytest.mark.parametrize("key", sorted(CHECKS))
def test_checked_number(key):
    fn, unit, tol = CHECKS[key]
    cell = _checked_table()[key]
    m = re.fullmatch(r"(-?\d+(?:\.\d+)?)\s*(.*)", cell)
    assert m, f"{key}: cannot read {cell!r}"
    quoted, quoted_unit = float(m.group(1)), m.group(2)
    assert quoted_unit == unit, f"{key}: unit {quoted_unit!r}, expected {unit!r}"
    computed = fn()
    assert abs(computed - quoted) <= tol, f"{key}: the page says {quoted}, the code gives {computed}"


def test_critical_ratio_is_where_the_generated_orifice_law_switches():
    quoted = float(_checked_table()["b"])
    assert _critical_ratio_of_the_generated_law(quoted, 5e-5) == quoted


def test_gas_constant_is_per_kg_of_air():
    assert float(_checked_table()["R"].split()[0]) == pytest.approx(8314.32 / 28.9647, abs=5e-3)


BAND = re.compile(r"\b(4\.9\d+)-(5\.0\d+) V\b")


def test_rest_voltage_bands_wherever_quoted():
    """Every "4.9xx-5.0xx V" on the page is the reverse-forward rest band of a preset, to the
    quoted digits (half a unit of the last one)."""
    ops = _ops()
    bands = {"consistent": (ops["rev"].u, ops["fwd"].u),
             "paper": (ops["rev_paper"].u, ops["fwd_paper"].u)}
    found = {name: 0 for name in bands}
    matches = list(BAND.finditer(DOC))
    assert matches
    for m in matches:
        lo, hi = m.group(1), m.group(2)
        tol_lo = 0.5 * 10.0 ** -len(lo.split(".")[1])
        tol_hi = 0.5 * 10.0 ** -len(hi.split(".")[1])
        hits = [name for name, (r, f) in bands.items()
                if abs(float(lo) - r) <= tol_lo and abs(float(hi) - f) <= tol_hi]
        assert hits, f"band {m.group(0)!r} is neither preset's rest band {bands}"
        found[hits[0]] += 1
    assert all(found.values()), f"a preset's band is never quoted: {found}"


def test_rest_pressure_does_not_depend_on_the_valve_or_leak_parameters():
    """The page says P_op depends only on Ps, Pe and kappa (section 2.9)."""
    base = _ops()["fwd"].pressure
    for change in (dict(C=0.3), dict(R=8314.32), dict(d_s=3e-3), dict(gap=2e-5),
                   dict(mu=3e-5), dict(mass=2.0)):
        op = wb.operating_point(P.replace(**change))
        assert op.pressure == pytest.approx(base, rel=1e-9), change


def test_wrong_way_band_signs():
    """Section 6.1: at the rest pressure, d(Pa - Pb)/dt is positive just below 5 V and negative
    just above it, and changes sign at each rest voltage."""
    ops = _ops()
    plant = wb.Plant(P)
    x = ops["fwd"].x
    rate = lambda u: float(np.subtract(*plant.rhs(x, u)[2:]))   # noqa: E731
    assert rate(4.999) > 0 > rate(5.0)
    assert rate(ops["rev"].u - 1e-3) < 0 < rate(ops["rev"].u + 1e-3)
    assert rate(ops["fwd"].u - 1e-3) < 0 < rate(ops["fwd"].u + 1e-3)


# ------------------------------------------------------------------ the README's gallery claims
def test_readme_says_which_erratum_makes_the_paper_preset_track():
    """README, "What the figures show", against the simulation study's own runs
    (analysis.simulation.erratum_runs, which also writes figures/simulation's statement): the
    Table 4 PID ends 10-23 mm short on the consistent preset and within 2 mm on the printed
    values, nearly all of that is the gas constant (R alone: within 2 mm, over 90 % of the
    change), while the printed friction alone moves the end errors by about 1.5 mm. The
    simulation set and the model page say the same (their sentences are made from, or
    checked against, these numbers)."""
    from analysis.simulation import erratum_runs

    er = erratum_runs()
    cons = np.abs(er["consistent"]["end_errors_mm"])
    fric = np.abs(er["friction_only"]["end_errors_mm"])
    readme = (ROOT / "README.md").read_text()
    assert f"ends {cons.min():.0f}-{cons.max():.0f} mm short" in readme
    assert er["paper"]["worst_end_error_mm"] < 2.0 and "it does" in readme
    assert er["R_only"]["worst_end_error_mm"] < 2.0 and "with only R printed the loop ends " \
        "within 2 mm" in readme.replace("\n  ", " ")
    assert er["R_only"]["share"] > 0.9 and er["friction_only"]["share"] < 0.2
    # "about 1.5 mm": every end error moves by 1.4-1.7 mm, 1.5 on average
    assert np.all(np.abs(cons - fric) > 1.0) and np.all(np.abs(cons - fric) < 2.0)
    assert f"{np.mean(cons - fric):.1f}" == "1.5" and "about 1.5 mm" in readme
    # the committed simulation set was built from the same numbers and names the gas constant
    sim = (ROOT / "figures" / "simulation" / "README.md").read_text()
    assert "that is the printed gas constant R" in sim
    page = DOC_PATH.read_text()
    assert (f"only the printed R ends {er['R_only']['worst_end_error_mm']:.1f} mm short"
            in page.replace("\n", " "))
    assert (f"only the printed friction {er['friction_only']['worst_end_error_mm']:.1f} mm"
            in page.replace("\n", " "))


def _section(title: str) -> str:
    """The text of the page's section `title` (a ### heading) up to the next heading."""
    body = DOC.split(f"\n### {title}\n", 1)[1]
    return re.split(r"\n#{2,3} |\n---\n", body, maxsplit=1)[0]


def test_run_times_are_the_recorded_benchmark():
    """"Run time" quotes one measurement, figures/bench/bench.json's model runs: every
    variant the benchmark recorded is a row, with its median [ms] (to 0.05) and ratio to the
    base model (to 0.005) as printed, and no other run time is quoted for the base model."""
    import json

    recorded = json.loads((ROOT / "figures" / "bench" / "bench.json").read_text())
    rows = {}
    for line in _section("Run time").splitlines():
        m = re.match(r"\|\s*`(\w+)`\s*\|[^|]*\|\s*([\d.]+)\s*\|\s*([\d.]+)\s*\|$", line)
        if m:
            rows[m.group(1)] = (float(m.group(2)), float(m.group(3)))
    variants = recorded["models"]["variants"]
    assert sorted(rows) == sorted(variants)
    for key, (ms, ratio) in rows.items():
        assert abs(ms - 1e3 * variants[key]["seconds_median"]) <= 0.05, key
        assert abs(ratio - variants[key]["ratio_to_base"]) <= 0.005, key
    assert f"median of {recorded['models']['repeats']} runs" in _section("Run time")
    # the run time of the base model is quoted once, in that table
    assert not re.search(r"base( model)? \(?\d+(\.\d+)?(-\d+)? ms", DOC)


def test_the_readmes_compile_times_are_the_measured_ones():
    """The README's compile times quote workbench.simulate.loop.COMPILE_S (the cold-compile
    measurement of the benchmark, the same numbers the line on stderr says): the first run, the
    model's numerics (plant and accuracy probe) and a controller's loop."""
    from workbench.simulate.loop import COMPILE_S as c
    text = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    numerics, loop_s = c["plant"] + c["probe"], c["loop"]
    assert (f"compiles the simulator: about {numerics + loop_s:.0f} s on a 2-core machine (the "
            f"model's numerics {numerics:.0f} s, the loop of the controller {loop_s:.1f} s;"
            in text)
    assert f"another controller compiles only its own loop (about {loop_s:.1f} s)" in text


def test_the_compile_times_the_notice_says_are_the_recorded_benchmark():
    """COMPILE_S's plant, probe and loop are figures/bench/bench.json's cold-compile pieces (to
    the 0.1 s they are written with): re-recording the benchmark means updating them."""
    import json

    from workbench.simulate.loop import COMPILE_S
    pieces = json.loads((ROOT / "figures" / "bench" / "bench.json").read_text())["batch"][
        "cold_compile"]["first_run_pieces_s"]
    assert {k: COMPILE_S[k] for k in pieces} == {k: round(v, 1) for k, v in pieces.items()}


def test_the_readmes_model_option_compile_time_is_the_recorded_benchmark():
    """The README's first use of a model option (LuGre) quotes figures/bench/bench.json's cold
    compile: the sympy generation and the first run after it (re-recording the benchmark
    means updating the sentence)."""
    import json

    cold = json.loads((ROOT / "figures" / "bench" / "bench.json").read_text())["batch"][
        "cold_compile"]
    assert cold["option"] == "friction=lugre"
    gen, run = cold["option_generate_s"], cold["option_first_run_s"]
    text = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    assert (f"(about {gen + run:.0f} s on a 2-core machine for LuGre: {gen:.0f} s of sympy, "
            "then its numba compile;" in text)


def test_parameter_table_is_generated_from_the_metadata():
    """docs/model.md's table of every ServoParams field is workbench.params.parameter_table()
    (unit, value in each preset, range and source from the fields' metadata), between its
    markers; regenerate it with that function when a field changes."""
    from workbench.params import parameter_table

    begin, end = "<!-- parameter_table: begin -->", "<!-- parameter_table: end -->"
    assert DOC.count(begin) == 1 and DOC.count(end) == 1
    table = DOC.split(begin, 1)[1].split(end, 1)[0].strip()
    assert table == parameter_table()
    assert len(table.splitlines()) == 2 + len(wb.ServoParams.consistent().as_dict())


def test_nothing_shipped_points_at_the_private_model_page():
    """The model document users get is docs/model.md; ``MODEL.md`` (the design notes outside
    the repository) must not be cited by the README, the package, the studies, the figure
    indexes or the docs, since a reader cannot open it."""
    files = [ROOT / "README.md", *(ROOT / "docs").rglob("*.md"),
             *(ROOT / "workbench").rglob("*.py"), *(ROOT / "analysis").rglob("*.py"),
             *(ROOT / "figures").rglob("*.md")]
    assert len(files) > 50
    bad = [str(f.relative_to(ROOT)) for f in files if "MODEL.md" in f.read_text("utf-8")]
    assert not bad, bad
