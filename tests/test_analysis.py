"""The figure build: the index lists only figures that exist, builds are deterministic, and the
command line rejects unknown sets."""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from analysis import STUDIES, load
from analysis._common import FIGURES, FigureLayoutWarning, FigureSet, plt
from workbench import plotting

ROOT = Path(__file__).resolve().parent.parent


def test_every_figure_the_index_lists_exists():
    text = (FIGURES / "README.md").read_text()
    links = re.findall(r"\]\(([^)]+)\)", text)
    assert links
    missing = [ln for ln in links if not (FIGURES / ln).exists()]
    assert not missing, f"listed but missing: {missing}"


def test_every_study_is_in_the_index_and_its_figures_exist():
    summary = json.loads((FIGURES / "summary.json").read_text())
    assert set(summary) == set(STUDIES)
    for name in STUDIES:
        idx = json.loads((FIGURES / name / "index.json").read_text())
        assert idx["figures"], name
        for f in idx["figures"]:
            assert (FIGURES / f["file"]).exists(), f["file"]
            assert f["caption"]


@pytest.mark.slow
def test_a_build_produces_exactly_what_it_lists_and_is_deterministic(tmp_path):
    """The simulation set, built twice into a fresh folder: every listed PNG is written, and
    the second build changes no bytes (no timestamps in the files)."""
    mod = load("simulation")
    outs = []
    for run in range(2):
        fs = FigureSet("simulation", mod.TITLE, root=tmp_path / str(run))
        mod.build(fs)
        s = fs.finish()
        files = sorted(p.name for p in fs.dir.iterdir())
        for f in s["figures"]:
            assert Path(f["file"]).name in files
        outs.append({p.name: p.read_bytes() for p in fs.dir.iterdir()})
    assert outs[0] == outs[1]


def test_rows_csv_writes_every_column_in_first_seen_order(tmp_path):
    """The one writer of the studies' row tables: numbers and strings, a missing value empty,
    floats to the asked digits, the header as # lines."""
    from analysis._common import FigureSet
    fs = FigureSet("t", "test", root=tmp_path)
    rows = [dict(name="pid", iae=0.123456789012, n=3), dict(name="rbf", extra=float("nan"))]
    path = fs.rows_csv("r.csv", rows, header="one\ntwo", digits=4)
    assert path.read_text() == ("# one\n# two\nname,iae,n,extra\npid,0.1235,3,\n"
                                "rbf,,,nan\n")


def test_studies_print_nothing_to_standard_output():
    """`python -m analysis` prints only its short summary on stdout; the studies' tables stay in
    their files. A print in a study module outside its ``__main__`` block must go to stderr
    (progress) - checked on the source, since a build takes minutes."""
    import ast
    bad = []
    for path in sorted((ROOT / "analysis").glob("*.py")):
        if path.name == "__main__.py":
            continue
        tree = ast.parse(path.read_text())
        main_blocks = [n for n in tree.body if isinstance(n, ast.If)
                       and "__main__" in ast.unparse(n.test)]
        inside = {id(x) for b in main_blocks for x in ast.walk(b)}
        for node in ast.walk(tree):
            if (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print"
                    and id(node) not in inside
                    and not any(k.arg == "file" for k in node.keywords)):
                bad.append(f"{path.name}:{node.lineno}")
    assert not bad, bad


def test_every_study_draws_in_the_house_style():
    """analysis._common applies workbench.plotting's style for the build."""
    for key, value in plotting.rc().items():
        assert plt.rcParams[key] == value, key


def test_a_figure_with_layout_problems_is_saved_with_a_warning(tmp_path):
    fs = FigureSet("check", "check", root=tmp_path)
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    ax.set(xlabel="time", ylabel="position [mm]")
    with pytest.warns(FigureLayoutWarning, match=r"check/bad: the x axis 'time' of the axes "
                                                 r"titled '' has no unit in brackets"):
        fs.save(fig, "bad", "a figure without a unit on its x axis")
    assert (fs.dir / "bad.png").exists()


def test_unknown_set_exits_2_with_the_names():
    proc = subprocess.run([sys.executable, "-m", "analysis", "nonsense"], cwd=ROOT,
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "unknown figure set 'nonsense'" in proc.stderr
    for name in STUDIES:
        assert name in proc.stderr


@pytest.mark.parametrize("name", list(STUDIES))
def test_each_study_has_a_title_and_build(name):
    mod = load(name)
    assert isinstance(mod.TITLE, str) and callable(mod.build)


def test_readme_images_and_links_exist():
    text = (ROOT / "README.md").read_text()
    targets = [t for t in re.findall(r"\]\(([^)#]+)\)", text) if not t.startswith("http")]
    assert targets
    missing = [t for t in targets if not (ROOT / t).exists()]
    assert not missing, missing


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to -."""
    return re.sub(r"\s", "-", re.sub(r"[^\w\s-]", "", heading.strip().lower()))


def _without_code(text: str) -> str:
    """Markdown text with its fenced code blocks removed (a '# comment' in a bash block is no
    heading)."""
    return re.sub(r"^```.*?^```[ \t]*$", "", text, flags=re.M | re.S)


def test_readme_code_fences_are_balanced():
    """Every ``` opens a block with a language and is closed by a bare ``` (an unclosed block
    swallows the rest of the page on GitHub)."""
    opened = None
    for n, line in enumerate((ROOT / "README.md").read_text().splitlines(), 1):
        if line.startswith("```"):
            if opened is None:
                assert line != "```", f"README.md:{n}: a code block without a language"
                opened = n
            else:
                assert line == "```", f"README.md:{n}: block opened at line {opened} not closed"
                opened = None
    assert opened is None, f"README.md:{opened}: code block never closed"


def test_readme_anchors_exist():
    text = _without_code((ROOT / "README.md").read_text())
    anchors = set(re.findall(r"\]\(#([^)]+)\)", text))
    assert anchors
    headings = {_slug(h) for h in re.findall(r"^#+ (.+)$", text, re.M)}
    assert not anchors - headings, sorted(anchors - headings)


def test_numbers_are_strict_json():
    """No NaN or Infinity (not JSON; other tools reject them)."""
    def reject(name):
        raise ValueError(f"non-JSON constant {name}")
    for path in [FIGURES / "summary.json", *FIGURES.glob("*/index.json")]:
        json.loads(path.read_text(), parse_constant=reject)


def test_the_committed_bench_figures_are_drawn_from_the_committed_bench_json(tmp_path):
    """The recorded benchmark: redrawn from figures/bench/bench.json (no measuring, as
    `python -m analysis.bench --rewrite` does), every committed file of the set comes out
    as it is, so the README and index show the recorded numbers (the PNGs are drawn too, but
    compared only for existence: their bytes depend on the matplotlib and font versions)."""
    from analysis import bench
    fs = FigureSet("bench", bench.TITLE, root=tmp_path)
    bench.write(fs, json.loads((FIGURES / "bench" / "bench.json").read_text()))
    fs.json("index", fs.finish())
    made = sorted(p.name for p in fs.dir.iterdir() if p.is_file())
    assert "bench.json" in made and "scaling.png" in made
    for name in made:
        committed = FIGURES / "bench" / name
        assert committed.exists(), name
        if not name.endswith(".png"):
            assert (fs.dir / name).read_bytes() == committed.read_bytes(), name


@pytest.mark.slow
def test_a_timed_build_changes_no_tracked_file(tmp_path):
    """The benchmark (quick) built into a copy of figures/: its measurements go to the ignored
    bench/local/, and every file git tracks under figures/ keeps its bytes (the first README
    command leaves the checkout clean)."""
    import shutil
    tracked = subprocess.run(["git", "ls-files", "figures"], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout.split()
    assert tracked
    copy = tmp_path / "figures"
    shutil.copytree(FIGURES, copy)
    before = {f: (copy / Path(f).relative_to("figures")).read_bytes() for f in tracked}
    out = subprocess.run([sys.executable, "-m", "analysis", "bench", "--quick", "--out",
                          str(copy)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    changed = [f for f, b in before.items()
               if (copy / Path(f).relative_to("figures")).read_bytes() != b]
    assert changed == []
    assert (copy / "bench" / "local" / "bench.json").exists()
    assert "bench/local/" in out.stdout           # the summary says where the results went
    ignored = subprocess.run(["git", "check-ignore", "-q", "figures/bench/local/bench.json"],
                             cwd=ROOT)
    assert ignored.returncode == 0                # git ignores the local results


# ------------------------------------------------------------------ the model-options set
def test_model_set_asks_the_library():
    """The model-options study keeps no library logic of its own (issue 23, item 3): the static
    friction, the fixed substeps and the frequency response are the library's
    (tests/model/test_steady.py, tests/linear/test_python_control.py)."""
    import numpy as np

    import analysis.model as study
    import workbench as wb
    from workbench import linear, model
    assert study.static_friction is model.static_friction
    assert study.law_substeps is model.law_substeps
    assert not hasattr(study, "nsub_for")
    lin = wb.linearize(wb.ServoParams.consistent(), 0.0, model={"lines": True})
    w = np.logspace(-2, 4, 50)
    assert np.array_equal(study.bode(lin, w)[0], np.abs(linear.frequency_response(lin, w)))


def test_model_set_bode_and_end_errors():
    """analysis.model.bode draws workbench.linear.frequency_response (tests/linear); end_errors
    reads the half-period ends."""
    from types import SimpleNamespace

    import control as ct
    import numpy as np

    import workbench as wb
    from analysis._common import end_errors, end_samples, end_times
    from analysis.model import bode
    lin = wb.linearize(wb.ServoParams.consistent(), 0.0, model={"spool": True})
    w = np.array([1.0, 100.0, 1000.0])
    mag, _ = bode(lin, w)
    ref = np.abs(ct.frequency_response(lin, w).complex.ravel())
    assert mag == pytest.approx(ref, rel=1e-6)
    t = np.arange(40001) * 1e-3
    run = SimpleNamespace(t=t, e=t.copy(), r=wb.reference.pulse()(t))
    assert end_samples(run) == [11999, 21999, 31999, 40000]     # from the reference's edges
    assert end_errors(run) == pytest.approx([11.999, 21.999, 31.999, 40.0])
    assert end_times(run) == "12/22/32/40"


@pytest.mark.slow
def test_model_set_builds_deterministically_without_layout_warnings(tmp_path):
    """The model-options set, built twice: no FigureLayoutWarning, the same bytes."""
    import warnings
    mod = load("model")
    outs = []
    for run in range(2):
        fs = FigureSet("model", mod.TITLE, root=tmp_path / str(run))
        with warnings.catch_warnings():
            warnings.simplefilter("error", FigureLayoutWarning)
            mod.build(fs)
        s = fs.finish()
        assert len(s["figures"]) == 6
        outs.append({p.name: p.read_bytes() for p in fs.dir.iterdir()})
    assert outs[0] == outs[1]


# ------------------------------------------------------------------ the relative targets
def test_design_relative_verdict_is_relative_targets_of_a_direct_simulate():
    """analysis.design reports, beside each absolute verdict, the relative one (issue 22 item
    1): its rise ratio and band verdict are wb.design.relative_targets of the same run made
    directly with wb.simulate, and its "every relative target" verdict is that with the
    noisy band, the overshoot, the end stops and the sine; one design meets the set, the
    Table 4 PID does not."""
    import numpy as np

    import workbench as wb
    from analysis import design as D
    from workbench.design.targets import sine_target
    t_end = 26.0                       # 3 pulse edges; the sine's second period ends at 8 pi
    ctrl = {n: D.controllers()[n] for n in ("pid", "cascade")}
    b = D.benchmark(ctrl, presets=("consistent",), t_end=t_end, keep_runs=True)
    tg = D.targets(b, "consistent")
    rel = D.relative_targets_rows(b, "consistent")
    rows = {r["key"]: r for r in rel}
    absolute, relative = D.verdicts(tg, rel)
    p = wb.ServoParams.consistent()
    plant = wb.Plant(p)
    for n in ctrl:
        def run(ref, sensors=None):
            return wb.simulate(plant, ctrl[n](p, ref), wb.reference.pulse() if ref == "pulse"
                               else wb.reference.sine(), t_end, sensors=sensors)
        ideal, noisy = run("pulse"), run("pulse", wb.Sensors.noisy(0))
        s = wb.design.relative_targets(ideal)
        sn = wb.design.relative_targets(noisy, targets=dict(band=D.NOISY_BAND))
        # the same run, simulated twice: equal to rounding of the metric's interpolation
        assert rows["rel_rise"][n][0] == pytest.approx(s["rise_ratio"], rel=1e-12)
        assert rows["rel_rise"][n][1] == s["rise_ok"]
        assert rows["rel_fine_ideal"][n][1] == s["band_ok"]
        assert rows["rel_fine_noisy"][n][1] == sn["band_ok"]
        sine_runs = [run("sine", sens) for sens in (None, wb.Sensors.noisy(0))]
        sines = [sine_target(r) for r in sine_runs]
        stops = not any(float(np.max(np.abs(r.y))) >= p.y_max * (1 - 1e-9)
                        or wb.metrics.endstop_time(r) > 0
                        for r in [ideal, noisy] + sine_runs)
        direct = (s["ok"] and sn["band_ok"] and sn["overshoot_ok"]
                  and all(x["sine_ok"] for x in sines) and stops)
        assert relative[n] == direct
    assert relative["cascade"] and absolute["cascade"]
    assert not relative["pid"] and not absolute["pid"]
    # an edge of the Table 4 PID never rises 90 %: its worst ratio is inf, not the largest
    # of the other edges' (a regression: max() over a NaN kept whichever came first)
    assert rows["rel_rise"]["pid"][0] == math.inf


def test_ensembles_relative_columns_are_the_librarys_relative_targets_of_each_run():
    """analysis.ensembles.relative_columns, read from the per-edge columns against each
    draw's valve limit (rig_valve_limits), gives per run what
    wb.design.targets.ensemble_columns computes from the whole run; on these draws some
    runs meet the relative targets and some do not."""
    import numpy as np

    from analysis import ensembles as E
    from workbench.design.targets import ensemble_columns
    from workbench.ensemble import MonteCarlo, Outputs
    import workbench as wb
    base = E.mc_spec(E.Nominal("cascade"), 4, 14.0)
    spec = MonteCarlo(E.Nominal("cascade"), base.draws, n=4, seed=E.SEED, t_end=14.0,
                      outputs=Outputs(bands=E.OUTPUTS.bands, per_edge=True,
                                      extra=ensemble_columns))
    df = wb.run_ensemble(spec).frame
    edges = E.reference_edges(spec)
    assert edges == [(-0.09, 0.09), (0.09, -0.09)]
    limits = E.rig_valve_limits(spec, edges)
    rel = E.relative_columns(df, limits, edges)
    for mine, lib in (("rel_ok", "rel_ok"), ("rel_rise_ok", "rel_rise_ok"),
                      ("rel_band_ok", "rel_band_ok")):
        assert rel[mine].tolist() == (df[lib] == 1.0).tolist(), mine
    # the same numbers from two readings of one run: equal to the last bits
    assert rel["rel_rise_ratio_max"].to_numpy() == pytest.approx(
        df["rel_rise_ratio"].to_numpy(), rel=1e-12)
    assert rel["rel_within_max_s"].to_numpy() == pytest.approx(df["rel_within_s"].to_numpy(),
                                                               rel=1e-12)
    assert limits["limit_rise_s"].to_numpy() == pytest.approx(df["valve_rise_s"].to_numpy(),
                                                              rel=1e-12)
    assert 0 < int(rel["rel_ok"].sum()) < len(rel)
    assert np.all(limits["limit_rise_s"] >= limits["limit_rise_up_s"])


# ------------------------------------------------------------------ the robust set
def test_robust_share_interval_is_scipys_percentile_bootstrap():
    """analysis.robust.share_interval: a constant sample has the interval of its value; a mixed
    one is scipy's percentile bootstrap around its share, inside [0, 1]."""
    from analysis.robust import share_interval
    assert share_interval([True] * 5) == (1.0, 1.0, 1.0)
    assert share_interval([False, False]) == (0.0, 0.0, 0.0)
    share, lo, hi = share_interval([True] * 90 + [False] * 10)
    assert share == pytest.approx(0.9, abs=1e-12)         # exact: 90 of 100
    # the binomial standard error is 0.03: a 95 % interval is about +/-0.06 wide (0.04-0.08
    # allows for the resampling's own spread at 2000 resamples)
    assert 0.0 <= lo < share < hi <= 1.0
    assert 0.04 < share - lo < 0.08 and 0.04 < hi - share < 0.08


def test_robust_small_steps_go_towards_mid_stroke():
    from analysis.robust import STEP_T0, small_step
    import numpy as np
    t = np.array([0.0, STEP_T0])
    assert small_step(2e-3, 0.04)(t).tolist() == pytest.approx([0.04, 0.038], abs=1e-15)
    assert small_step(2e-3, -0.04)(t).tolist() == pytest.approx([-0.04, -0.038], abs=1e-15)
    assert small_step(1e-4)(t).tolist() == pytest.approx([0.0, 1e-4], abs=1e-15)


@pytest.mark.slow
def test_robust_small_build_tables_agree_with_direct_simulations(tmp_path):
    """The robust set built small (two designs, four draws of a 14 s pulse, one option, one
    step, one noise seed): every table and figure is written, and the spread table's shares
    are the shares of direct simulations of the draws (wb.simulate and
    wb.design.relative_targets, not the ensemble)."""
    import csv

    import numpy as np

    import workbench as wb
    from analysis import robust
    from analysis._robust_figs import rerun
    mod = load("robust")
    fs = FigureSet("robust", mod.TITLE, root=tmp_path)
    cfg = dict(designs=("lqr", "cascade-adaptive"), n=4, t_end=14.0, options=("stribeck",),
               steps=(5e-4,), starts=(0.04,), n_sensor=1)
    mod.build(fs, cfg)
    s = fs.finish()
    files = {p.name for p in fs.dir.iterdir()}
    for name in ("table_a.csv", "table_b.csv", "table_c_steps.csv", "table_c_sine.csv",
                 "table_d.csv", "table_goals.csv", "robust.json", "README.md",
                 "spread_lqr.csv", "spread_cascade-adaptive.csv"):
        assert name in files, name
    assert {Path(f["file"]).name for f in s["figures"]} == {
        "shares.png", "worst_cases.png", "limit_cycle.png", "targets_map.png"}
    out = json.loads((fs.dir / "robust.json").read_text())
    assert out["headline"]["design"] in cfg["designs"]
    assert set(out["designs"]) == set(cfg["designs"])
    rows = {r["design"]: r for r in csv.DictReader(
        line for line in (fs.dir / "table_a.csv").read_text().splitlines()
        if not line.startswith("#"))}
    for name in cfg["designs"]:
        spec = robust.spread_spec(name, cfg["n"], cfg["t_end"])
        direct = [wb.design.relative_targets(rerun(spec, i))["ok"] for i in range(cfg["n"])]
        assert float(rows[name]["relative_share"]) == pytest.approx(np.mean(direct), abs=1e-12)
        assert out["designs"][name]["a"]["relative"]["share"] == pytest.approx(
            np.mean(direct), abs=1e-12)
    assert "## Headline" in (fs.dir / "README.md").read_text()


def test_readme_recommendation_follows_the_robust_set():
    """The README's "Designing for the rig you have" quotes the robust set's headline: the
    design and each number as figures/robust/robust.json writes it."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Designing for the rig you have", 1)[1].split("\n## ", 1)[0]
    quoted = json.loads((FIGURES / "robust" / "robust.json").read_text())["readme"]
    missing = {k: v for k, v in quoted.items() if str(v) not in section}
    assert not missing, missing


def test_rows_csv_quotes_a_field_with_a_comma_and_every_committed_csv_reads_back(tmp_path):
    """FigureSet.rows_csv writes a field holding a comma quoted (a target named "within 0.05 mm
    from max(1 s, ...)" made the ensembles' targets.csv unreadable), and every committed CSV of
    figures/ is a rectangle that pandas reads."""
    import csv

    import pandas as pd
    fs = FigureSet("t", "t", root=tmp_path)
    path = fs.rows_csv("x.csv", [dict(name="a, b", value=1.5), dict(name="c", value=2.0)],
                       header="units: none")
    back = pd.read_csv(path, comment="#")
    assert back["name"].tolist() == ["a, b", "c"] and back["value"].tolist() == [1.5, 2.0]
    assert path.read_text().splitlines()[1:] == ["name,value", '"a, b",1.5', "c,2"]
    for f in sorted(FIGURES.glob("*/*.csv")):
        rows = list(csv.reader(line for line in f.read_text().splitlines()
                               if not line.startswith("#")))
        assert len({len(r) for r in rows}) == 1, f
        pd.read_csv(f, comment="#")
