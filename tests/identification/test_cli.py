"""The `workbench calibrate` command on records with known truth.

The shipped example's hidden truth (C = 0.58, mass 0.55 kg, Fdf 24 N) is described in
tests/identification/test_synthetic.py.
"""
from __future__ import annotations

import pytest

import workbench as wb
import workbench.identification as ident
from workbench.cli import main

TRUTH = ident.EXAMPLE_TRUTH
GOOD_HEADER = "time [s],reference [m],position [m],valve voltage [V]"
GOOD_ROWS = ["0.000,0.0,-0.1,5.0", "0.001,0.0,-0.1,5.2", "0.002,0.01,-0.0995,5.4",
             "0.003,0.01,-0.099,5.6"]


def _text(rows, header=GOOD_HEADER):
    return header + "\n" + "\n".join(rows) + "\n"

def test_cli_calibrate_recovers_hidden_c(tmp_path, capsys):
    data = tmp_path / "rig.csv"
    data.write_bytes(ident.example_path().read_bytes())
    png = tmp_path / "rig_calibration.png"
    rc = main(["calibrate", str(data), "--param", "C", "--bracket", "0.3", "1.0", "--plot",
               str(png)])
    out = capsys.readouterr().out
    assert rc == 0
    first = out.splitlines()[0]
    assert first.startswith("C = ") and first.endswith(" (dimensionless)")
    c = float(first.split()[2])
    assert abs(c / TRUTH["C"] - 1) < 0.02
    assert "mean |e|" in out and "% of the 200 mm stroke" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"wrote {png}" in out

def test_cli_least_squares(tmp_path, capsys):
    data = tmp_path / "rig.csv"
    data.write_bytes(ident.example_path().read_bytes())
    png = tmp_path / "fit.png"
    rc = main(["calibrate", str(data), "--param", "C", "--param", "mass", "--param", "Fdf",
               "--bound", "mass", "0.2", "2", "--plot", str(png)])
    out = capsys.readouterr().out
    assert rc == 0 and png.exists()
    vals = {ln.split()[0]: float(ln.split()[2]) for ln in out.splitlines()[:3]}
    for n, tol in (("C", 0.005), ("mass", 0.05), ("Fdf", 0.03)):     # the stated tolerances
        assert abs(vals[n] / TRUTH[n] - 1) < tol, n

@pytest.fixture(scope="module")
def cli_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    (d / "bad.csv").write_text(_text(GOOD_ROWS[:1] + ["0.001,0,x,5"] + GOOD_ROWS[2:]))
    rig = ident.synthetic_rig_data(wb.ServoParams.consistent().replace(C=0.58), t_end=4.0,
                                 seed=0)
    rig.to_csv(d / "rig.csv")
    stop = ident.synthetic_rig_data(wb.ServoParams.consistent(),
                                    reference=wb.reference.constant(-0.1), t_end=3.0, y0=-0.1,
                                    seed=1)
    stop.to_csv(d / "stop.csv")                       # at the end stop, no reference edge
    (d / "slow.csv").write_text(_text(["0,0,0,5", "1000,0,0,5", "2000,0,0,5", "3000,0,0,5"]))
    (d / "semi.csv").write_text(_text([r.replace(",", ";") for r in GOOD_ROWS],
                                      GOOD_HEADER.replace(",", ";")))
    (d / "empty.csv").write_text("")
    (d / "binary.csv").write_bytes(b"PK\x03\x04" + bytes(100))
    (d / "huge.csv").write_text(_text(GOOD_ROWS[:1] + ["0.001,0," + "7" * 1_000_000 + "x,5"]
                                      + GOOD_ROWS[2:]))
    return d

@pytest.mark.parametrize("args,message", [
    (["calibrate", "{d}/missing.csv"], "no such file"),
    (["calibrate", "{d}/bad.csv"], "bad.csv, line 3, column 3 ('position [m]'): 'x' is not"),
    (["calibrate", "{d}/rig.csv", "--bracket", "0.3", "0.5"], "holds no minimum"),
    (["calibrate", "{d}/rig.csv", "--param", "colour"], "unknown parameter 'colour'"),
    (["calibrate", "{d}/rig.csv", "--param", "mass"], "--bracket LO HI is required"),
    (["calibrate", "{d}/rig.csv", "--param", "C", "--param", "mass", "--method", "signed"],
     "calibrates one parameter"),
    (["calibrate", "{d}/rig.csv", "--method", "lsq", "--bracket", "0.3", "1"],
     "--bracket is for bisection"),
    (["calibrate", "{d}/rig.csv", "--bound", "C", "0.3", "1"], "--bound is for --method lsq"),
    (["calibrate", "{d}/rig.csv", "--stable-from", "soon"], "--stable-from must be"),
    (["calibrate", "{d}/rig.csv", "--bracket", "0.3", "1.5"], "is not a valid parameter"),
    (["calibrate", "{d}/rig.csv", "--plot", "{d}/nofolder/x.png"], "does not exist"),
    (["calibrate", "{d}/rig.csv", "--bracket", "0.3"], "expected 2 arguments"),
    (["calibrate", "{d}/stop.csv"], "the record does not constrain C: the metric changes by 0 %"),
    (["calibrate", "{d}/stop.csv", "--method", "signed"], "the record does not constrain C"),
    (["calibrate", "{d}/stop.csv", "--param", "C", "--param", "mass"],
     "the record does not constrain C: a 2 % step of it changes the window residuals by 0 %"),
    (["calibrate", "{d}/slow.csv"], "the sample time 1000 s is too long for the replay"),
    (["calibrate", "{d}/semi.csv"], "line 1: the file looks semicolon-separated; the format is "
                                    "comma-separated (decimal point '.')"),
    (["calibrate", "{d}/empty.csv"], "empty.csv: the file is empty"),
    (["calibrate", "{d}/binary.csv"], "binary.csv: not a text file (it contains NUL bytes)"),
    (["calibrate", "{d}/huge.csv"], "huge.csv, line 3, column 3 ('position [m]'): '777777"),
    (["calibrate", "{d}/rig.csv", "--plot", "{d}/fit.jpg"],
     "fit.jpg: the extension names the figure format; use one of .png, .svg, .pdf"),
])
def test_cli_calibrate_errors_one_line(cli_dir, capsys, args, message):
    rc = main([a.format(d=cli_dir) for a in args])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("workbench: error: ")
    assert message in err
    assert len(err) < 500                             # values are cut in messages


def test_cli_writes_the_format_the_plot_names(cli_dir, capsys):
    svg = cli_dir / "fit.svg"
    assert main(["calibrate", str(cli_dir / "rig.csv"), "--plot", str(svg)]) == 0
    assert svg.read_bytes().startswith(b"<?xml") and f"wrote {svg}" in capsys.readouterr().out
