"""Result frames: tidy columns with units, attributes, the xarray view of a grid, CSV and
Parquet round trips (exact), TOML specifications and the `workbench sweep` command."""
from __future__ import annotations

import json
import os

import numpy as np
import pandas as pd
import pytest

import workbench as wb
from workbench.cli import main
from workbench.ensemble import Cases, Grid, MonteCarlo, Outputs, Uniform, load, save
from workbench.ensemble.config import example_text, spec_from_toml


@pytest.fixture(scope="module")
def grid_result():
    spec = Grid(wb.IncrementalPID, gains={"kp": [30.0, 8.0], "ki": [0.0, 1e-5, 1e-4]},  # "kp" sorts after "ki"
                controller_args={"kd": 1e-4}, params={"gap": [1e-5, 9e-4]},
                reference=wb.reference.step(0.01, t0=0.1), t_end=0.6,
                outputs=Outputs(bands=(1e-3, 5e-5)))
    return wb.run_ensemble(spec, engine="threads")


def test_frame_is_tidy_with_units_and_the_specification(grid_result):
    df = grid_result.frame
    assert len(df) == 12 and df["run"].tolist() == list(range(12))
    assert df.columns[:4].tolist() == ["run", "kp", "ki", "gap"]
    assert df.columns[-2:].tolist() == ["status", "message"]
    units = df.attrs["units"]
    assert units["iae_m_s"] == "m s" and units["gap"] == "m" and units["u_tv_V"] == "V"
    assert all(c in units for c in df.columns)
    assert df.attrs["version"] == wb.__version__
    assert df.attrs["spec"]["gains"]["kp"] == [30.0, 8.0]
    json.dumps(df.attrs)
    assert set(df["status"]) == {"ok", "no_rest_state"}


def test_grid_as_xarray_keeps_the_grids_order(grid_result):
    ds = grid_result.to_xarray()
    assert dict(ds.sizes) == {"kp": 2, "ki": 3, "gap": 2}
    assert ds["iae_m_s"].dims == ("kp", "ki", "gap")              # the grid's order, not sorted
    assert ds["kp"].values.tolist() == [30.0, 8.0]                # not sorted
    df = grid_result.frame
    row = df[(df.kp == 8.0) & (df.ki == 1e-4) & (df.gap == 1e-5)].iloc[0]
    assert ds["iae_m_s"].sel(kp=8.0, ki=1e-4, gap=1e-5).item() == row["iae_m_s"]
    assert ds["status"].sel(kp=30.0, ki=0.0, gap=9e-4).item() == "no_rest_state"
    assert ds["iae_m_s"].attrs["units"] == "m s"
    assert json.loads(ds.attrs["spec"])["kind"] == "grid"


def test_montecarlo_and_cases_as_xarray_have_a_run_dimension():
    mc = MonteCarlo(wb.IncrementalPID.table4, {"mass": Uniform(0.3, 1.0)}, n=3, t_end=0.2)
    ds = wb.run_ensemble(mc, engine="serial").to_xarray()
    assert dict(ds.sizes) == {"run": 3} and "mass" in ds.coords
    cs = Cases(wb.IncrementalPID.table4, [{}, {"C": 0.5}], labels=["nominal", "C low"],
               t_end=0.2)
    ds = wb.run_ensemble(cs, engine="serial").to_xarray()
    assert ds["case"].values.tolist() == ["nominal", "C low"]


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_files_round_trip_exactly(grid_result, tmp_path, suffix):
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    path = tmp_path / f"runs{suffix}"
    grid_result.save(path)
    back = load(path)
    pd.testing.assert_frame_equal(back, grid_result.frame, check_exact=True)
    assert back.attrs == grid_result.frame.attrs
    assert [p.name for p in tmp_path.iterdir()] == [path.name]         # no temporary left


def test_csv_has_the_metadata_as_comment_lines(grid_result, tmp_path):
    path = tmp_path / "runs.csv"
    save(grid_result.frame, path)
    lines = path.read_text().splitlines()
    assert lines[0] == "# workbench ensemble results"
    assert lines[1].startswith("# version: ") and lines[2].startswith("# spec: {")
    assert lines[4].startswith("run,kp,ki,gap,iae_m_s,")


@pytest.mark.bad_input
@pytest.mark.parametrize("text,message", [
    ("run,x\n0,1\n", r"not a workbench ensemble file"),
    ("# workbench ensemble results\n# spec: {oops\nrun\n0\n", r"line 2: bad metadata"),
])
def test_load_refuses_other_files(tmp_path, text, message):
    path = tmp_path / "other.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        load(path)


def test_an_existing_file_survives_a_failed_write(grid_result, tmp_path, monkeypatch):
    path = tmp_path / "runs.csv"
    path.write_text("precious")
    monkeypatch.setattr(pd.DataFrame, "to_csv", lambda *a, **k: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        save(grid_result.frame, path)
    assert path.read_text() == "precious"


# ------------------------------------------------------------------------------ TOML, CLI
def test_the_shipped_example_is_a_valid_specification():
    spec = spec_from_toml(example_text())
    assert spec.kind == "grid" and spec.n_runs == 24
    assert spec.dims == ("kp", "ki", "mass") and spec.outputs.bands == (1e-3, 5e-5)


def test_toml_montecarlo_and_cases():
    mc = spec_from_toml('kind = "montecarlo"\nn = 5\nseed = 2\n[controller]\n'
                        'type = "RBFTunedPID.table5"\n[draws]\n'
                        'C = {dist = "uniform", lo = 0.53, hi = 0.72}\n'
                        'Fdf = {dist = "uniform", lo = 0.7, hi = 0.95, per = "Fsfmax"}\n')
    assert mc.n_runs == 5 and mc.dims == ("Fdf_per_Fsfmax", "C", "Fdf")
    cs = spec_from_toml('kind = "cases"\nlabels = ["a", "b"]\n[controller]\n'
                        'type = "IncrementalPID.table4"\n[params]\npreset = "paper"\n'
                        '[[cases]]\n[[cases]]\nmass = 1.0\n')
    assert cs.n_runs == 2 and cs.base == wb.ServoParams.paper()


@pytest.fixture
def spec_file(tmp_path):
    text = example_text().replace("t_end = 40.0", "t_end = 0.3")
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


def test_sweep_writes_results(spec_file, tmp_path, capsys):
    out = tmp_path / "runs.csv"
    rc = main(["sweep", str(spec_file), "--out", str(out), "--workers", "2"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert cap.out.startswith(f"wrote {out} (24 runs: 24 ok; threads engine, 2 workers")
    df = load(out)
    assert len(df) == 24 and df.attrs["spec"]["t_end"] == 0.3


def test_sweep_example_prints_the_example(capsys):
    assert main(["sweep", "--example"]) == 0
    assert capsys.readouterr().out == example_text().rstrip("\n") + "\n"


@pytest.fixture
def no_runs(monkeypatch):
    import workbench.ensemble as ens
    monkeypatch.setattr(ens, "run_ensemble", lambda *a, **k: pytest.fail("ran"))


SWEEP_BAD = [
    (["--out", "{d}/r.csv"], "a specification file is required"),
    (["{spec}"], r"--out is required"),
    (["{spec}", "--out", "{d}/r.txt"], r"path must end in .csv or .parquet"),
    (["{spec}", "--out", "{d}/r.csv", "--engine", "gpu"], r"--engine must be one of local, "),
    (["{spec}", "--out", "{d}/r.csv", "--scheduler", "tcp://127.0.0.1:1"],
     r"--scheduler is for --engine dask"),
    (["{spec}", "--out", "{d}/r.csv", "--workers", "0"], r"--workers must be >= 1, got 0"),
    (["{d}/missing.toml", "--out", "{d}/r.csv"], r"spec .*missing.toml: no such file"),
    (["{d}/spec.csv", "--out", "{d}/spec.csv"], r"the same file"),
    (["{bad:mas = [0.5]}", "--out", "{d}/r.csv"], r"params\['mas'\]: not a ServoParams field"),
    (["{bad:mass = [0.5]\nC = [1.5]}", "--out", "{d}/r.csv"],
     r"params\['C'\]: 1.5 is outside the documented range of C"),
    (["{bad:mass = []}", "--out", "{d}/r.csv"], r"params\['mass'\]: empty list of values"),
    (["{mc:C = {dist = \"uniform\", lo = 0.7, hi = 0.6}}", "--out", "{d}/r.csv"],
     r"draws\['C'\]: Uniform needs lo < hi"),
    (["{mc:mass = {dist = \"normal\", mean = 0.5, std = -1.0}}", "--out", "{d}/r.csv"],
     r"draws\['mass'\]: Normal needs std > 0"),
    (["{mc:C = {dist = \"cauchy\"}}", "--out", "{d}/r.csv"], r"dist must be one of"),
    (["{raw:kind = \"lattice\"}", "--out", "{d}/r.csv"], r"kind must be one of"),
    (["{raw:kind = \"grid\"\n[controller]\ntype = \"Bang\"}", "--out", "{d}/r.csv"],
     r"\[controller\] type 'Bang': not found"),
    (["{raw:kind = \"grid\"\n[controller]\ntype = \"IncrementalPID\"\nkp = 1.0\n[grid.gains]\n"
      "kq = [1.0]}", "--out", "{d}/r.csv"], r"gains\['kq'\]: IncrementalPID takes no argument"),
    (["{raw:kind = \"grid\"\nt_end = -1.0\n[controller]\ntype = \"IncrementalPID.table4\"}",
      "--out", "{d}/r.csv"], r"t_end must be > 0 s"),
    (["{raw:kind = = 1}", "--out", "{d}/r.csv"], r"invalid TOML"),
]


def _sweep_args(args, d, spec):
    out = []
    for a in args:
        if a.startswith("{bad:"):
            p = d / "bad.toml"
            p.write_text(spec.read_text().replace("mass = [0.5, 1.0]", a[5:-1]))
            a = str(p)
        elif a.startswith("{mc:"):
            p = d / "mc.toml"
            p.write_text(f'kind = "montecarlo"\nn = 3\n[controller]\ntype = '
                         f'"IncrementalPID.table4"\n[draws]\n{a[4:-1]}\n')
            a = str(p)
        elif a.startswith("{raw:"):
            p = d / "raw.toml"
            p.write_text(a[5:-1] + "\n")
            a = str(p)
        out.append(a.format(d=d, spec=spec))
    return out


@pytest.mark.bad_input
@pytest.mark.parametrize("args,message", SWEEP_BAD, ids=[m[:40] for _, m in SWEEP_BAD])
def test_sweep_bad_input_exits_2_with_one_line_before_any_run(spec_file, tmp_path, capsys,
                                                              no_runs, args, message):
    import re
    (tmp_path / "spec.csv").write_text(spec_file.read_text())
    before = sorted(p.name for p in tmp_path.iterdir())
    rc = main(["sweep"] + _sweep_args(args, tmp_path, spec_file))
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("workbench: error: "), err
    assert re.search(message, err), err
    after = sorted(p.name for p in tmp_path.iterdir() if p.suffix not in (".toml",))
    assert after == [n for n in before if not n.endswith(".toml")]
    assert not os.path.exists(tmp_path / "r.csv")


# ------------------------------------------------------------------ damaged results files
@pytest.fixture(scope="module")
def saved_csv(grid_result, tmp_path_factory):
    path = tmp_path_factory.mktemp("saved") / "runs.csv"
    save(grid_result.frame, path)
    return path.read_bytes()


def _damage(data: bytes, how: str) -> bytes:
    lines = data.split(b"\n")
    head = next(i for i, ln in enumerate(lines) if ln.startswith(b"run,"))
    if how == "cut mid-row":
        return data[:-40]
    if how == "a row deleted":
        return b"\n".join(lines[:head + 3] + lines[head + 4:])
    if how == "status column removed":
        import csv
        import io
        rows = list(csv.reader(io.StringIO(b"\n".join(lines[head:]).decode())))
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows(r[:-2] + r[-1:] for r in rows if r)
        return b"\n".join(lines[:head]) + b"\n" + buf.getvalue().encode()
    if how == "a cell added":
        lines[head + 3] += b",1.0"
        return b"\n".join(lines)
    if how == "abc in a metric":
        cells = lines[head + 2].split(b",")
        cells[4] = b"abc"
        lines[head + 2] = b",".join(cells)
        return b"\n".join(lines)
    if how == "not UTF-8":
        return data.replace(b",ok,", b",\xff\xfe,", 1)
    if how == "rows swapped":
        lines[head + 1], lines[head + 2] = lines[head + 2], lines[head + 1]
        return b"\n".join(lines)
    if how == "status edited":
        return data.replace(b",ok,", b",okay,", 1)
    raise KeyError(how)


DAMAGES = [
    ("cut mid-row", r"runs\.csv: line 17: the file ends in the middle of a row \(cut off"),
    ("a row deleted", r"runs\.csv: 11 rows, but its specification has n_runs = 12"),
    ("status column removed", r"runs\.csv: no 'status' column \(found: "),
    ("abc in a metric", r"runs\.csv: line 7, column 'iae_m_s': 'abc' is not a number"),
    ("not UTF-8", r"runs\.csv: line 6: not UTF-8 text \(byte 0xff\)"),
    ("a cell added", r"runs\.csv: line 8: 33 cells, the header has 32 \(an edited or damaged"),
    ("rows swapped", r"runs\.csv: line 6: run 1, expected 0 \(the rows are the runs 0, 1, 2"),
    ("status edited", r"runs\.csv: line \d+: status 'okay' is not one of ok, failed, "),
]


@pytest.mark.bad_input
@pytest.mark.parametrize("how, message", DAMAGES, ids=[h for h, _ in DAMAGES])
def test_load_refuses_a_damaged_csv_naming_the_file_and_the_line(saved_csv, tmp_path, how,
                                                                 message):
    path = tmp_path / "runs.csv"
    path.write_bytes(_damage(saved_csv, how))
    with pytest.raises(ValueError, match=message):
        load(path)


@pytest.mark.bad_input
@pytest.mark.parametrize("how, message", [
    ("a row deleted", r"runs\.parquet: 11 rows, but its specification has n_runs = 12"),
    ("status column removed", r"runs\.parquet: no 'status' column"),
    ("abc in a metric", r"runs\.parquet: row 3, column 'iae_m_s': 'abc' is not a number"),
    ("rows swapped", r"runs\.parquet: row 0: run 1, expected 0"),
], ids=["a row deleted", "status column removed", "abc in a metric", "rows swapped"])
def test_load_refuses_a_damaged_parquet_file(grid_result, tmp_path, how, message):
    pq = pytest.importorskip("pyarrow.parquet")
    path = tmp_path / "runs.parquet"
    save(grid_result.frame, path)
    table = pq.read_table(path)
    df, md = table.to_pandas(), table.schema.metadata
    if how == "a row deleted":
        df = df.drop(index=5)
    elif how == "status column removed":
        df = df.drop(columns="status")
    elif how == "abc in a metric":
        df["iae_m_s"] = df["iae_m_s"].astype(str)
        df.loc[3, "iae_m_s"] = "abc"
    else:
        df = df.iloc[[1, 0] + list(range(2, len(df)))]
    import pyarrow as pa
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False).replace_schema_metadata(md),
                   path)
    with pytest.raises(ValueError, match=message):
        load(path)


@pytest.mark.bad_input
def test_save_refuses_a_frame_with_rows_missing(grid_result, tmp_path):
    with pytest.raises(ValueError, match=r"the frame: 4 rows, but its specification has "
                                         r"n_runs = 12"):
        save(grid_result.frame.iloc[:4], tmp_path / "runs.csv")
    assert list(tmp_path.iterdir()) == []
    save(grid_result.frame[["run", "kp", "iae_m_s", "status"]], tmp_path / "cols.csv")
    assert load(tmp_path / "cols.csv").columns.tolist() == ["run", "kp", "iae_m_s", "status"]


# ------------------------------------------------------------------ sweep: files and outcomes
@pytest.mark.bad_input
@pytest.mark.parametrize("where", ["same folder", "absolute"])
def test_sweep_out_cannot_replace_the_specifications_parameter_file(tmp_path, capsys,
                                                                     no_runs, where):
    rig = tmp_path / "rig.csv"                      # a parameter file (TOML) named .csv
    assert main(["params", "--out", str(rig)]) == 0
    before = rig.read_bytes()
    spec = tmp_path / "spec.toml"
    name = "rig.csv" if where == "same folder" else str(rig)
    spec.write_text(f'kind = "grid"\nt_end = 0.1\n[params]\nfile = "{name}"\n[controller]\n'
                    'type = "pid"\n')
    capsys.readouterr()
    assert main(["sweep", str(spec), "--out", str(rig)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out and [params] file are the same file" in err, err
    assert str(rig) in err and "the output would replace an input" in err
    assert rig.read_bytes() == before


def test_a_sweep_in_which_no_run_finishes_exits_1_and_still_writes_the_results(tmp_path,
                                                                              capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text('kind = "grid"\nt_end = 0.2\n[controller]\ntype = "pid"\n[reference]\n'
                    'type = "pulse"\namplitude = nan\n[grid.gains]\nkp = [4.0, 8.0]\n')
    out = tmp_path / "r.csv"
    assert main(["sweep", str(spec), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith("workbench: error: no run finished (2 bad_input); the first, run 0: "
                          "bad_input: amplitude must be finite [m], got nan; wrote "), err
    assert load(out)["status"].tolist() == ["bad_input", "bad_input"]


@pytest.mark.bad_input
def test_a_sweep_too_long_to_hold_is_refused_before_any_run_with_advice_it_can_follow(
        tmp_path, capsys, no_runs):
    spec = tmp_path / "spec.toml"
    spec.write_text('kind = "grid"\nt_end = 1e9\n[controller]\ntype = "pid"\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "r.csv")]) == 2
    err = capsys.readouterr().err
    assert "1e+12 samples per run" in err and "shorten t_end or lengthen Ts" in err, err
    assert "record_every" not in err and "max_memory" not in err


@pytest.mark.bad_input
def test_a_sweep_of_10_to_the_12_runs_advises_fewer_runs(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text('kind = "montecarlo"\nn = 1000000000000\n[controller]\n'
                    'type = "IncrementalPID.table4"\n[draws]\n'
                    'mass = {dist = "uniform", lo = 0.3, hi = 1.0}\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "r.csv")]) == 1
    err = capsys.readouterr().err
    assert err == ("workbench: error: out of memory: the results of 1000000000000 runs do not "
                   "fit (fewer runs need less: a smaller n, fewer grid values or cases)\n")
    assert not (tmp_path / "r.csv").exists()


def test_a_controller_factory_that_raises_is_a_row_and_the_sweep_says_so(tmp_path, capsys,
                                                                         monkeypatch):
    name = f"wb_failing_{tmp_path.name.replace('-', '_')}"
    (tmp_path / f"{name}.py").write_text("def make(kp):\n    raise RuntimeError('no gains "
                                        "for kp = %g' % kp)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    spec = tmp_path / "spec.toml"
    spec.write_text(f'kind = "grid"\nt_end = 0.2\n[controller]\ntype = "{name}:make"\n'
                    '[grid.gains]\nkp = [4.0, 8.0]\n')
    out = tmp_path / "r.csv"
    try:
        assert main(["sweep", str(spec), "--out", str(out), "--allow-module", name]) == 1
    finally:
        import sys
        sys.modules.pop(name, None)
    err = capsys.readouterr().err
    assert "internal error" not in err and err.count("\n") == 1, err
    assert ("no run finished (2 failed); the first, run 0: failed: the controller factory "
            "raised RuntimeError: no gains for kp = 4; wrote") in err, err
    assert load(out)["status"].tolist() == ["failed", "failed"]
