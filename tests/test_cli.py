"""The `workbench` command: a good run, one-line errors with exit status 2 checked before any
work, outputs that never replace inputs, signals, internal errors, and the run-size budget."""
from __future__ import annotations

import inspect
import os
import re
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import workbench as wb
import workbench.calibration as cal
from workbench import _io, cli
from workbench.cli import main
from workbench.errors import SimulationError

posix_only = pytest.mark.skipif(os.name != "posix", reason="POSIX files and signals")
linux_only = pytest.mark.skipif(sys.platform != "linux", reason="/proc/<pid>/status")


def _one_line(err: str, status_prefix="workbench: error: "):
    assert err.count("\n") == 1 and err.endswith("\n"), repr(err)
    assert err.startswith(status_prefix), repr(err)


def _tmp_files(folder: Path):
    return sorted(p.name for p in folder.rglob("*.tmp"))


def test_simulate_writes_csv_and_png(tmp_path, capsys):
    out, png = tmp_path / "run.csv", tmp_path / "run.png"
    rc = main(["simulate", "--preset", "consistent", "--controller", "pid", "--reference",
               "pulse", "--t-end", "3", "--out", str(out), "--plot", str(png)])
    assert rc == 0
    assert "wrote" in capsys.readouterr().out
    res = wb.read_csv(out)
    assert res.t.size == 3001 and res.meta["controller"]["kp"] == 8.0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    direct = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.pulse(), 3.0)
    np.testing.assert_allclose(res.y, direct.y, rtol=1e-9, atol=1e-15)   # 10-digit CSV


def test_simulate_plot_goes_through_the_librarys_figure_writer(tmp_path, monkeypatch, capsys):
    """--plot writes plotting.figure_bytes' bytes (no dates or versions in the file), through
    an atomic write; the summary's IAE is metrics.iae with every sample for one period."""
    from workbench import metrics, plotting
    calls = []
    real = plotting.figure_bytes

    def spy(fig, fmt="png"):
        calls.append(fmt)
        data = real(fig, fmt)
        calls.append(data)
        return data
    monkeypatch.setattr(plotting, "figure_bytes", spy)
    out, svg = tmp_path / "run.csv", tmp_path / "run.svg"
    assert main(["simulate", "--t-end", "0.5", "--out", str(out), "--plot", str(svg)]) == 0
    assert calls[0] == "svg" and svg.read_bytes() == calls[1]
    assert b"<dc:date>" not in calls[1]
    res = wb.read_csv(out)
    iae = metrics.iae(res.t, res.e, t_stop=res.t[-1] + (res.t[1] - res.t[0]))
    assert f"IAE {iae:.4g} m s" in capsys.readouterr().out
    assert _tmp_files(tmp_path) == []


def test_params_file_and_params_command(tmp_path):
    toml = tmp_path / "p.toml"
    assert main(["params", "--preset", "paper", "--out", str(toml)]) == 0
    assert wb.ServoParams.load(toml) == wb.ServoParams.paper()
    out = tmp_path / "run.csv"
    assert main(["simulate", "--params", str(toml), "--t-end", "0.2", "--reference", "step",
                 "--out", str(out)]) == 0
    assert wb.read_csv(out).meta["params"]["R"] == 8314.32


@pytest.fixture
def files(tmp_path):
    """A folder of inputs: good and bad parameter files, a rig record, links, a folder."""
    d = tmp_path
    (d / "p.toml").write_text(wb.ServoParams.consistent().to_toml())
    (d / "bad.toml").write_text("[cylinder]\nmass = -1.0\n")
    (d / "broken.toml").write_text("mass = = 1\n")
    (d / "wrongtable.toml").write_text("[gas]\nmass = 0.8\n")
    (d / "typo.toml").write_text("[cylindre]\nmass = 0.8\n")
    (d / "latin1.toml").write_bytes(b"# r\xe9glage\n[cylinder]\nmass = 0.8\n")
    (d / "leaky.toml").write_text("[valve]\ngap = 3.9e-3\n")
    (d / "short.toml").write_text("[cylinder]\nstroke = 0.1\n")
    (d / "d.csv").write_text(cal.example_path().read_text())
    (d / "notdata.csv").write_text("precious\n")
    (d / "latin1.csv").write_bytes(b"time [s],r\xe9f [m]\n")
    (d / "plain").write_text("x")
    (d / "folder").mkdir()
    (d / "folder" / "d_calibration.png").mkdir()
    (d / "folder" / "d.csv").write_text("time [s],reference [m],position [m],valve voltage [V]\n")
    if os.name == "posix":
        (d / "link.toml").symlink_to(d / "p.toml")
        os.link(d / "p.toml", d / "hard.toml")
        (d / "dlink.csv").symlink_to(d / "d.csv")
    return d


def _snapshot(folder: Path):
    return {p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))}


@pytest.fixture
def no_compute(monkeypatch):
    """Fail loudly if a run gets as far as computing anything."""
    def computed(*a, **k):
        raise AssertionError("computed before the arguments were checked")
    for name in ("operating_point", "simulate"):
        monkeypatch.setattr(wb, name, computed)
    monkeypatch.setattr(cal, "load_rig_csv", computed)


SIM = ["simulate", "--t-end", "0.1"]
LONG = "a" * 300

BAD = [
    # numbers and their ranges
    (SIM + ["--t-end", "-1", "--out", "{d}/a.csv"], "t_end must be > 0 s, got -1.0"),
    (SIM + ["--t-end", "0", "--out", "{d}/a.csv"], "t_end must be > 0 s, got 0.0"),
    (SIM + ["--t-end", "abc", "--out", "{d}/a.csv"], "invalid float value: 'abc'"),
    (SIM + ["--t-end", "nan", "--out", "{d}/a.csv"], r"t_end must be finite \[s\], got nan"),
    (SIM + ["--t-end", "inf", "--out", "{d}/a.csv"], "t_end must be finite"),
    (SIM + ["--t-end", "-inf", "--out", "{d}/a.csv"], "t_end must be finite"),
    (SIM + ["--t-end", "1e306", "--out", "{d}/a.csv"],
     r"t_end must be <= 86400 s \(one day of simulated time\), got 1e\+306"),
    (SIM + ["--t-end", "1e400", "--out", "{d}/a.csv"], "t_end must be finite"),
    (SIM + ["--t-end", "1e9", "--out", "{d}/a.csv"], "t_end must be <= 86400 s"),
    (SIM + ["--t-end", "86401", "--out", "{d}/a.csv"], "t_end must be <= 86400 s"),
    (SIM + ["--t-end", "7200", "--out", "{d}/a.csv"],
     r"the run would record 7200001 samples \(t_end 7200 s / Ts 0.001 s, about 3 GB of memory"
     r"\), more than the budget of 1000000: use a shorter --t-end \(at most 999.999 s"),
    (SIM + ["--t-end", "2000", "--out", "{d}/a.csv", "--plot", "{d}/a.png"],
     r"record 2000001 samples .* about 1.6 GB"),
    (SIM + ["--ts", "-1e-3", "--out", "{d}/a.csv"], "Ts must be > 0 s, got -0.001"),
    (SIM + ["--ts=-1e-3", "--out", "{d}/a.csv"], "Ts must be > 0 s, got -0.001"),
    (SIM + ["--ts", "-.5", "--out", "{d}/a.csv"], "Ts must be > 0 s, got -0.5"),
    (SIM + ["--ts", "-1E+2", "--out", "{d}/a.csv"], "Ts must be > 0 s, got -100.0"),
    (SIM + ["--ts", "0", "--out", "{d}/a.csv"], "Ts must be > 0 s, got 0.0"),
    (SIM + ["--ts", "0.5", "--out", "{d}/a.csv"], r"Ts must be <= 0.1 s, got 0.5"),
    (SIM + ["--ts", "nan", "--out", "{d}/a.csv"], "Ts must be finite"),
    (SIM + ["--ts", "-inf", "--out", "{d}/a.csv"], "Ts must be finite"),
    (SIM + ["--ts", "1e-12", "--out", "{d}/a.csv"],
     r"the run would simulate 100000000001 samples \(t_end 0.1 s / Ts 1e-12 s\), more than the "
     r"100000000 this command runs: use a shorter --t-end .* or a longer --ts"),
    (SIM + ["--y0", "0.3", "--out", "{d}/a.csv"], "y0 must be inside the stroke"),
    (SIM + ["--y0", "-0.1", "--out", "{d}/a.csv"],
     r"y0 must be inside the stroke \(-0.1, 0.1\) m, got -0.1"),
    (SIM + ["--y0", "-1e-1", "--out", "{d}/a.csv"], "y0 must be inside the stroke"),
    (SIM + ["--y0", "nan", "--out", "{d}/a.csv"], r"y0 must be finite \[m\]"),
    (SIM + ["--y0", "0,05", "--out", "{d}/a.csv"], "invalid float value: '0,05'"),
    (SIM + ["--reference", "step", "--step-size", "1.0", "--out", "{d}/a.csv"],
     r"the step target y0 \+ step_size = 1 m is outside the stroke \[-0.1, 0.1\] m"),
    (SIM + ["--reference", "step", "--step-size", "-0.5", "--y0", "0.05", "--out", "{d}/a.csv"],
     r"step target y0 \+ step_size = -0.45 m is outside the stroke"),
    (SIM + ["--reference", "step", "--step-size", "0.06", "--y0", "0.05", "--out", "{d}/a.csv"],
     r"step target y0 \+ step_size = 0.11 m"),
    (SIM + ["--step-size", "nan", "--out", "{d}/a.csv"], "step_size must be finite"),
    (SIM + ["--reference", "sine", "--omega", "0", "--out", "{d}/a.csv"], "omega must be > 0"),
    (SIM + ["--omega", "-1", "--out", "{d}/a.csv"], r"omega must be > 0 rad/s, got -1.0"),
    (SIM + ["--omega", "inf", "--out", "{d}/a.csv"], "omega must be finite"),
    (SIM + ["--omega", "1e6", "--out", "{d}/a.csv"],
     r"omega must be <= pi/Ts = 3141.59 rad/s \(the sampling's Nyquist frequency\)"),
    (SIM + ["--record-every", "0", "--out", "{d}/a.csv"],
     "record_every must be an integer >= 1, got 0"),
    (SIM + ["--record-every", "-3", "--out", "{d}/a.csv"], "record_every must be an integer >= 1"),
    (SIM + ["--record-every", "1.5", "--out", "{d}/a.csv"], "invalid int value: '1.5'"),
    (SIM + ["--record-every", "1" + "0" * 30, "--out", "{d}/a.csv"],
     r"record_every must be an integer <= 101 \(the run's sample count\)"),
    (SIM + ["--record-every", "5", "--out", "{d}/a.csv"],
     r"--record-every needs workbench.simulate\(record_every=...\)"),
    # choices and the parser
    (SIM + ["--preset", "nope", "--out", "{d}/a.csv"], "invalid choice: 'nope'"),
    (SIM + ["--controller", "lqrx", "--out", "{d}/a.csv"], "invalid choice: 'lqrx'"),
    (SIM + ["--reference", "ramp", "--out", "{d}/a.csv"], "invalid choice: 'ramp'"),
    (["simulate"], "required: --out"),
    (["simulate", "--out"], "argument --out: expected one argument"),
    (SIM + ["--out", "{d}/a.csv", "--bogus"], "unrecognized arguments: --bogus"),
    ([], "required: command"),
    (["simulte"], "invalid choice: 'simulte'"),
    # parameter files
    (SIM + ["--params", "{d}/missing.toml", "--out", "{d}/a.csv"],
     "--params .*missing.toml: no such file"),
    (SIM + ["--params", "{d}/folder", "--out", "{d}/a.csv"],
     "--params .*folder: is a folder, not a parameter file"),
    (SIM + ["--params", os.devnull, "--out", "{d}/a.csv"], "is not a regular file"),
    (SIM + ["--params", "{d}/bad.toml", "--out", "{d}/a.csv"],
     r"bad.toml: \[cylinder\] mass must be > 0 kg, got -1.0"),
    (SIM + ["--params", "{d}/broken.toml", "--out", "{d}/a.csv"], "broken.toml: invalid TOML"),
    (SIM + ["--params", "{d}/wrongtable.toml", "--out", "{d}/a.csv"],
     r"\[gas\] mass: mass belongs in table \[cylinder\]"),
    (SIM + ["--params", "{d}/typo.toml", "--out", "{d}/a.csv"],
     r"unknown table \[cylindre\] \(did you mean 'cylinder'\?\)"),
    (SIM + ["--params", "{d}/latin1.toml", "--out", "{d}/a.csv"],
     r"parameter file .*latin1.toml is not UTF-8 text"),
    (SIM + ["--params", "{d}/short.toml", "--out", "{d}/a.csv"],
     r"the pulse reference runs from -0.09 to 0.09 m, outside the stroke \[-0.05, 0.05\] m"),
    (SIM + ["--params", "{d}/short.toml", "--reference", "sine", "--out", "{d}/a.csv"],
     "the sine reference runs from -0.09 to 0.09 m"),
    # output destinations
    (SIM + ["--out", "{d}/nofolder/a.csv"], r"--out .*nofolder/a.csv: folder .*nofolder does not "
                                             r"exist"),
    (SIM + ["--out", "{d}/plain/a.csv"], r"plain is not a folder"),
    (SIM + ["--out", "{d}/folder"], r"--out .*folder: is a folder, not a regular file"),
    (SIM + ["--out", "{d}/folder/"], "is a folder"),
    (SIM + ["--out", "{d}/" + LONG + ".csv"], r"file name too long \(304 bytes; this file "
                                              r"system takes at most 255\)"),
    (SIM + ["--out", ""], "--out '': empty file name"),
    (SIM + ["--out", "/dev/zero"], "--out /dev/zero: is a character device, not a regular file"),
    (SIM + ["--out", "/proc/x.csv"], r"--out /proc/x.csv: cannot create a file in folder /proc"),
    (SIM + ["--out", "{d}/a.csv", "--plot", "{d}/folder"], "--plot .*folder: is a folder"),
    (SIM + ["--out", "{d}/a.csv", "--plot", "/proc/x.png"], "--plot /proc/x.png: cannot create"),
    # outputs that are inputs or each other
    (SIM + ["--params", "{d}/p.toml", "--out", "{d}/p.toml"],
     r"--out and --params are the same file \(.*p.toml\): the output would replace an input"),
    (SIM + ["--params", "{d}/p.toml", "--out", "{d}/a.csv", "--plot", "{d}/p.toml"],
     "--plot and --params are the same file"),
    (SIM + ["--params", "{d}/p.toml", "--out", "{d}/../{n}/p.toml"],
     "--out and --params are the same file"),
    (SIM + ["--params", "{d}/p.toml", "--out", "{d}/link.toml"],
     r"--out and --params are the same file \(.*link.toml and .*p.toml\)"),
    (SIM + ["--params", "{d}/link.toml", "--out", "{d}/p.toml"], "are the same file"),
    (SIM + ["--params", "{d}/p.toml", "--out", "{d}/hard.toml"], "are the same file"),
    (SIM + ["--out", "{d}/x.csv", "--plot", "{d}/x.csv"],
     r"--out and --plot are the same file \(.*x.csv\): the output would replace another output"),
    (SIM + ["--out", "{d}/x.csv", "--plot", "{d}/./x.csv"], "--out and --plot are the same"),
    (SIM + ["--out", "{d}/p.toml", "--plot", "{d}/link.toml"], "--out and --plot are the same"),
    # the params command
    (["params", "--out", "{d}/folder"], "--out .*folder: is a folder"),
    (["params", "--out", "/proc/p.toml"], "cannot create a file in folder /proc"),
    (["params", "--out", "{d}/nofolder/p.toml"], "does not exist"),
    (["params", "--preset", "Paper", "--out", "{d}/p2.toml"], "invalid choice: 'Paper'"),
    # calibrate
    (["calibrate", "{d}/missing.csv"], "data .*missing.csv: no such file"),
    (["calibrate", "{d}/folder"], "data .*folder: is a folder, not a measured-data file"),
    (["calibrate", os.devnull], "is not a regular file"),
    (["calibrate", "{d}/d.csv", "--plot", "{d}/d.csv"],
     r"--plot and data are the same file \(.*d.csv\): the output would replace an input"),
    (["calibrate", "{d}/d.csv", "--plot", "{d}/dlink.csv"], "--plot and data are the same"),
    (["calibrate", "{d}/dlink.csv", "--plot", "{d}/d.csv"], "--plot and data are the same"),
    (["calibrate", "{d}/d.csv", "--params", "{d}/p.toml", "--plot", "{d}/p.toml"],
     "--plot and --params are the same file"),
    (["calibrate", "{d}/folder/d.csv", "--plot", "{d}/folder/d_calibration.png"],
     r"--plot .*folder/d_calibration.png: is a folder, not a regular file"),
    (["calibrate", "{d}/nofolder/d.csv"], "no such file"),
    (["calibrate", "{d}/d.csv", "--plot", "{d}/nofolder/x.png"], "does not exist"),
    (["calibrate", "{d}/d.csv", "--plot", "{d}/folder"], "--plot .*folder: is a folder"),
    (["calibrate", "{d}/d.csv", "--tol", "-1"], "tol must be > 0, got -1.0"),
    (["calibrate", "{d}/d.csv", "--tol", "nan"], "tol must be finite"),
    (["calibrate", "{d}/d.csv", "--edge-skip", "-1"], r"edge_skip must be >= 0 s, got -1.0"),
    (["calibrate", "{d}/d.csv", "--bracket", "0.3", "nan"], "bracket must be finite"),
    (["calibrate", "{d}/d.csv", "--bracket", "0.3"], "argument --bracket: expected 2 arguments"),
    (["calibrate", "{d}/d.csv", "--bound", "mass", "a", "b", "--param", "mass", "--param", "C"],
     "--bound mass: LO and HI must be finite numbers, got 'a' 'b'"),
    (["calibrate", "{d}/d.csv", "--stable-from", "soon"],
     "--stable-from must be 'first_edge' or a time"),
    (["calibrate", "{d}/d.csv", "--stable-from", "-3"], r"stable_from must be >= 0 s"),
    (["calibrate", "{d}/d.csv", "--param", "masss"], "--param: unknown parameter 'masss'"),
    (["calibrate", "{d}/d.csv", "--param", "C", "--param", "mass", "--method", "signed"],
     r"--method signed calibrates one parameter, got 2: C, mass \(use --method lsq\)"),
    (["calibrate", "{d}/d.csv", "--param", "C", "--param", "mass", "--bracket", "0", "1"],
     "--bracket is for bisection"),
    (["calibrate", "{d}/d.csv", "--bound", "C", "0", "1"], "--bound is for --method lsq"),
    (["calibrate", "{d}/d.csv", "--param", "mass"], "--bracket LO HI is required to bisect mass"),
    (["calibrate", "{d}/d.csv", "--replay", "half"], "invalid choice: 'half'"),
]
# cases that legitimately compute before failing (loading the record, an operating point)
COMPUTES = ("notdata.csv", "latin1.csv", "leaky.toml")
BAD_COMPUTED = [
    (["calibrate", "{d}/notdata.csv"], r"notdata.csv, line 1, column 1"),
    (["calibrate", "{d}/latin1.csv"], r"latin1.csv: not a UTF-8 text file"),
    (SIM + ["--params", "{d}/leaky.toml", "--out", "{d}/a.csv"],
     r"no rest state on the forward side: the gap leak outweighs the valve's orifice flow at "
     r"every opening up to 5 V"),
]


def _args(args, d):
    return [a.format(d=d, n=d.name) for a in args]


@pytest.mark.bad_input
@pytest.mark.parametrize("args,message", BAD, ids=[" ".join(a)[:70] for a, _ in BAD])
def test_bad_input_exits_2_with_one_line_before_any_work(files, capsys, no_compute, args,
                                                         message):
    if any(a in ("/proc/x.csv", "/proc/x.png", "/proc/p.toml") for a in args) and \
            not os.path.isdir("/proc"):
        pytest.skip("no /proc")
    if any(k in " ".join(args) for k in ("link.toml", "hard.toml", "dlink.csv")) and \
            os.name != "posix":
        pytest.skip("links")
    before = _snapshot(files)
    rc = main(_args(args, files))
    err = capsys.readouterr().err
    assert rc == 2, err
    _one_line(err)
    assert re.search(message, err), err
    assert _snapshot(files) == before                 # nothing written, nothing replaced


@pytest.mark.bad_input
@pytest.mark.parametrize("args,message", BAD_COMPUTED, ids=[" ".join(a)[:60] for a, _ in
                                                            BAD_COMPUTED])
def test_bad_input_found_while_loading_exits_2_with_one_line(files, capsys, args, message):
    before = _snapshot(files)
    rc = main(_args(args, files))
    err = capsys.readouterr().err
    assert rc == 2, err
    _one_line(err)
    assert re.search(message, err), err
    assert _snapshot(files) == before


def test_failed_run_does_not_clobber_existing_output(tmp_path):
    out = tmp_path / "run.csv"
    out.write_text("precious")
    (tmp_path / "bad.toml").write_text("[cylinder]\nmass = -1.0\n")
    assert main(["simulate", "--params", str(tmp_path / "bad.toml"), "--out", str(out)]) == 2
    assert out.read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "run.csv"]


def test_console_script_exit_status(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "workbench.cli", "simulate", "--t-end", "-2",
                           "--out", str(tmp_path / "a.csv")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "workbench: error: t_end must be > 0 s, got -2.0"


# ------------------------------------------------------------------ outputs
def test_negative_numbers_are_values(tmp_path):
    out = tmp_path / "a.csv"
    assert main(["simulate", "--t-end", "0.05", "--y0", "-5e-2", "--reference", "step",
                 "--step-size", "-1e-2", "--out", str(out)]) == 0
    res = wb.read_csv(out)
    assert res.y[0] == pytest.approx(-0.05) and res.r[-1] == pytest.approx(-0.06)


@posix_only
def test_existing_output_keeps_its_permission_bits(tmp_path):
    out = tmp_path / "run.csv"
    out.write_text("old")
    os.chmod(out, 0o640)
    assert main(["simulate", "--t-end", "0.05", "--out", str(out)]) == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o640 and wb.read_csv(out).t.size == 51


@posix_only
def test_output_through_a_symbolic_link(tmp_path):
    (tmp_path / "results").mkdir()
    target = tmp_path / "results" / "run.csv"
    target.write_text("old")
    link = tmp_path / "latest.csv"
    link.symlink_to(target)
    assert main(["simulate", "--t-end", "0.05", "--out", str(link)]) == 0
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert wb.read_csv(target).t.size == 51
    assert _tmp_files(tmp_path) == []


@posix_only
def test_dev_null_is_an_accepted_output(tmp_path, capsys):
    png = tmp_path / "run.png"
    assert main(["simulate", "--t-end", "0.05", "--out", os.devnull, "--plot", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG" and stat.S_ISCHR(os.stat(os.devnull).st_mode)
    assert main(["params", "--out", os.devnull]) == 0
    assert main(["simulate", "--t-end", "0.05", "--out", os.devnull, "--plot", os.devnull]) == 0


def test_two_concurrent_runs_leave_one_complete_file(tmp_path):
    out = tmp_path / "same.csv"
    cmd = [sys.executable, "-m", "workbench.cli", "simulate", "--t-end", "1.5", "--out",
           str(out)]
    procs = [subprocess.Popen(cmd + ["--controller", c], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for c in ("pid", "rbf")]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    # the file is one run's complete output, byte for byte
    p = wb.ServoParams.consistent()
    op = wb.operating_point(p)
    texts = [wb.simulate(wb.Plant(p), ctrl, wb.reference.pulse(), 1.5, x0=op.x, Ts=1e-3)
             .to_csv_text() for ctrl in (wb.IncrementalPID.table4(), wb.RBFTunedPID.table5())]
    assert out.read_text() in texts
    assert sorted(p.name for p in tmp_path.iterdir()) == ["same.csv"]


# ------------------------------------------------------------------ errors
def test_internal_error_is_one_line_exit_1(tmp_path, capsys, monkeypatch):
    def broken(*a, **k):
        raise ZeroDivisionError("float division by zero\nsecond line")
    monkeypatch.setattr(wb, "simulate", broken)
    out = tmp_path / "a.csv"
    assert main(["simulate", "--t-end", "0.1", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err == ("workbench: internal error: ZeroDivisionError: float division by zero "
                   "(run with --debug for the traceback)\n")
    assert not out.exists()


def test_debug_shows_the_traceback(tmp_path, capsys, monkeypatch):
    def broken(*a, **k):
        raise KeyError("oops")
    monkeypatch.setattr(wb, "simulate", broken)
    assert main(["--debug", "simulate", "--t-end", "0.1", "--out", str(tmp_path / "a")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("Traceback (most recent call last):") and "KeyError: 'oops'" in err
    assert err.splitlines()[-1].startswith("workbench: internal error: KeyError")
    assert main(["simulate", "--t-end", "-1", "--out", str(tmp_path / "a"), "--debug"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.splitlines()[-1] == \
        "workbench: error: t_end must be > 0 s, got -1.0"


def test_simulation_error_exits_1_and_writes_nothing(tmp_path, capsys, monkeypatch):
    def blows_up(*a, **k):
        raise SimulationError("chamber A pressure -3.2 Pa at t = 0.0412 s: the sample time is "
                              "too long for this mass\nstate: ...", t=0.0412)
    monkeypatch.setattr(wb, "simulate", blows_up)
    out, png = tmp_path / "run.csv", tmp_path / "run.png"
    out.write_text("old")
    assert main(["simulate", "--t-end", "0.1", "--out", str(out), "--plot", str(png)]) == 1
    err = capsys.readouterr().err
    assert err == ("workbench: error: chamber A pressure -3.2 Pa at t = 0.0412 s: the sample "
                   "time is too long for this mass (no output written)\n")
    assert out.read_text() == "old" and not png.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]


def test_a_run_that_blows_up_exits_1_with_its_cause_and_writes_nothing(tmp_path, capsys):
    """The real loop, no stand-in: issue 11's TOML with mass = 1e-6 kg once wrote 305 rows of
    NaN and exited 0."""
    toml = tmp_path / "p.toml"
    toml.write_text("[cylinder]\nmass = 1e-6\n")
    out, png = tmp_path / "run.csv", tmp_path / "run.png"
    assert main(["simulate", "--params", str(toml), "--step-size", "0.05", "--out", str(out),
                 "--plot", str(png), "--nsub", "3"]) == 1
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1
    assert re.fullmatch(r"workbench: error: simulation stopped at t = [0-9.]+ s: the state left "
                        r"the physical range \(.*\); likely cause: .*mass 1e-06 kg.* \(no "
                        r"output written\)\n", err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml"]
    # with the default accuracy budget the rig is refused before the run: exit 2, one line
    assert main(["simulate", "--params", str(toml), "--step-size", "0.05", "--out",
                 str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "RK4 needs" in err and "mass 1e-06 kg" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml"]


def test_memory_error_is_one_line(tmp_path, capsys, monkeypatch):
    def no_memory(*a, **k):
        raise MemoryError
    monkeypatch.setattr(wb, "simulate", no_memory)
    assert main(["simulate", "--t-end", "0.1", "--out", str(tmp_path / "a.csv")]) == 1
    err = capsys.readouterr().err
    _one_line(err)
    assert "out of memory" in err


def test_write_error_names_the_users_path(tmp_path, capsys, monkeypatch):
    import errno

    def full(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device", str(src))
    monkeypatch.setattr(_io.os, "replace", full)
    out = tmp_path / "run.csv"
    assert main(["simulate", "--t-end", "0.05", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"workbench: error: {out}: No space left on device\n"
    assert _tmp_files(tmp_path) == []


# ------------------------------------------------------------------ record_every, budget
def _fake_simulate(calls):
    real = wb.simulate

    def simulate(plant, controller, reference, t_end, x0=None, Ts=1e-3, nsub=3, u0=None, *,
                 sensors=None, record_every=1, max_memory=2e9):     # wb.simulate's signature
        calls.append(record_every)
        return real(plant, controller, reference, min(t_end, 0.05), x0=x0, Ts=Ts)
    return simulate


def test_record_every_passed_only_when_not_one(tmp_path, monkeypatch, capsys):
    calls = []
    fake = _fake_simulate(calls)
    spy = []

    def recording(*a, **k):
        spy.append(sorted(k))
        return fake(*a, **k)
    recording.__signature__ = inspect.signature(fake)
    monkeypatch.setattr(wb, "simulate", recording)
    out = tmp_path / "a.csv"
    assert main(["simulate", "--t-end", "0.05", "--out", str(out)]) == 0
    assert main(["simulate", "--t-end", "0.05", "--record-every", "5", "--out", str(out)]) == 0
    assert spy == [["Ts", "x0"], ["Ts", "record_every", "x0"]] and calls == [1, 5]


def test_budget_suggests_record_every_when_the_simulator_has_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(wb, "simulate", _fake_simulate([]))
    assert main(["simulate", "--t-end", "7200", "--out", str(tmp_path / "a.csv")]) == 2
    err = capsys.readouterr().err
    _one_line(err)
    assert err.endswith("use a shorter --t-end (at most 999.999 s at this Ts) or "
                        "--record-every 8\n")
    assert main(["simulate", "--t-end", "7200", "--record-every", "8", "--out",
                 str(tmp_path / "a.csv")]) == 0


def test_help_and_version_exit_0_and_state_the_limits(capsys):
    assert cli.T_END_MAX == 86400.0 and cli.TS_MAX == 0.1
    assert cli.MAX_RECORDED == 1_000_000 and cli.MAX_STEPS == 100_000_000
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("workbench ")
    assert main(["simulate", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "symbolic link is written through" in text and "/dev/null" in text
    assert "at most 86400 (one day)" in text and "in (0, 0.1]" in text and "1000000" in text


# ------------------------------------------------------------------ signals
def _signal_during_write(monkeypatch, signum):
    real = os.replace

    def replace_with_signal(src, dst):
        os.kill(os.getpid(), signum)     # delivered now: the handler raises right here
        real(src, dst)
    monkeypatch.setattr(_io.os, "replace", replace_with_signal)


@posix_only
@pytest.mark.parametrize("signum,status,text", [(signal.SIGTERM, 143, "terminated"),
                                                (signal.SIGINT, 130, "interrupted")])
def test_signal_while_writing_in_process(tmp_path, capsys, monkeypatch, signum, status, text):
    out = tmp_path / "run.csv"
    out.write_text("old")
    _signal_during_write(monkeypatch, signum)
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    assert main(["simulate", "--t-end", "0.05", "--out", str(out)]) == status
    assert capsys.readouterr().err == f"workbench: {text}\n"
    assert out.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before


def _wait_for_handlers(proc, timeout=120.0):
    """Wait until the process catches SIGTERM (bit 15 of SigCgt): main() has started."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if proc.poll() is not None:
            return False
        try:
            status = Path(f"/proc/{proc.pid}/status").read_text()
        except OSError:
            return False
        cgt = int(next(ln.split()[1] for ln in status.splitlines() if ln.startswith("SigCgt")),
                  16)
        if cgt & (1 << (signal.SIGTERM - 1)):
            return True
        time.sleep(0.01)
    return False


@linux_only
@pytest.mark.parametrize("signum,status,text", [(signal.SIGTERM, 143, "terminated"),
                                                (signal.SIGINT, 130, "interrupted")])
def test_real_signal_during_a_run(tmp_path, signum, status, text):
    out = tmp_path / "run.csv"
    out.write_text("precious")
    exe = Path(sys.executable).with_name("workbench")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "workbench.cli"]
    proc = subprocess.Popen(cmd + ["simulate", "--t-end", "900", "--out", str(out), "--plot",
                                   str(tmp_path / "run.png")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert _wait_for_handlers(proc), proc.communicate()
        time.sleep(0.3)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == status and err == f"workbench: {text}\n", (proc.returncode, err)
    assert out.read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]


#: A console script as pip writes it for ``workbench = "workbench.cli:main"``.
_CONSOLE_SCRIPT = """import re
import sys
from workbench.cli import main
if __name__ == '__main__':
    sys.argv[0] = re.sub(r'(-script\\.pyw|\\.exe)?$', '', sys.argv[0])
    sys.exit(main())
"""
#: Sends this process a signal the moment the import of `workbench` asks for numpy, i.e. while
#: the package is still importing (deterministic, unlike a timer).
_SIGNAL_DURING_IMPORT = """import os, signal, sys
class _Hook:
    def find_spec(self, name, path=None, target=None):
        if name == "numpy" and "workbench" in sys.modules:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.{sig})
        return None
sys.meta_path.insert(0, _Hook())
"""


@posix_only
@pytest.mark.parametrize("signum, status, text", [("SIGINT", 130, "workbench: interrupted\n"),
                                                  ("SIGTERM", -signal.SIGTERM, "")])
def test_a_signal_while_the_command_imports_the_package_is_no_traceback(tmp_path, signum,
                                                                          status, text):
    """Ctrl-C in the first second, while Python still imports numpy, numba and the compiled
    model for `workbench.cli:main`: one line and exit status 130 (it was a 28-line traceback);
    SIGTERM kills quietly as it always did."""
    (tmp_path / "hook").mkdir()
    (tmp_path / "hook" / "sitecustomize.py").write_text(_SIGNAL_DURING_IMPORT.format(sig=signum))
    script = tmp_path / "workbench"
    script.write_text(_CONSOLE_SCRIPT)
    env = dict(os.environ, PYTHONPATH=str(tmp_path / "hook"))
    proc = subprocess.run([sys.executable, str(script), "params", "--out", "-"], env=env,
                          capture_output=True, text=True, timeout=300)
    assert (proc.returncode, proc.stderr, proc.stdout) == (status, text, "")
    # the same script, undisturbed, runs the command
    ok = subprocess.run([sys.executable, str(script), "params", "--out", "-"],
                        capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0 and ok.stdout.startswith("# workbench ServoParams"), ok.stderr


class _SignalsInAFinalizer:
    """An object whose finalizer receives the signal: Python runs the handler inside
    ``__del__``, where an exception is "ignored" (printed and dropped)."""

    def __init__(self, signum):
        self.signum = signum

    def __del__(self):
        os.kill(os.getpid(), self.signum)
        total = 0
        for i in range(1000):                  # bytecodes: the handler runs in here
            total += i


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("signum, exc", [(signal.SIGTERM, "_Terminated"),
                                         (signal.SIGINT, "KeyboardInterrupt")])
def test_a_signal_that_lands_in_a_finalizer_still_stops_the_run(signum, exc):
    """The garbage collector runs finalizers at any point of a run; a Ctrl-C or SIGTERM whose
    handler happens to run inside one was dropped, and the run went on to overwrite the
    output (a rare failure of test_real_signal_during_a_run). It is delivered again."""
    from workbench import cli
    expected = cli._Terminated if exc == "_Terminated" else KeyboardInterrupt
    hook = sys.unraisablehook
    with pytest.raises(expected):
        with cli._Signals():
            _SignalsInAFinalizer(signum)        # deleted at once: the finalizer runs now
            # bytecodes until the signal is delivered again (a thread sends it ~1 ms later;
            # on a loaded machine that thread may wait long for a core): 60 s is "never"
            deadline = time.monotonic() + 60.0
            while time.monotonic() < deadline:
                pass
    assert sys.unraisablehook is hook           # the previous hook is back


def test_other_unraisable_exceptions_still_reach_the_previous_hook(monkeypatch):
    from workbench import cli
    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(type(u.exc_value)))

    class Broken:
        def __del__(self):
            raise RuntimeError("a finalizer's own error")
    with cli._Signals():
        Broken()
    assert seen == [RuntimeError]


SLOW_WRITER = r"""
import os, sys, time
import workbench._io as io
real_fdopen = os.fdopen
class Slow:
    def __init__(self, fh): self.fh = fh
    def __enter__(self): return self
    def __exit__(self, *a): self.fh.close()
    def close(self): self.fh.close()
    def write(self, data):
        self.fh.write(data[: len(data) // 2]); self.fh.flush()
        time.sleep(60)                      # the test sends SIGTERM now
        self.fh.write(data[len(data) // 2:])
io.os.fdopen = lambda fd, mode, **kw: Slow(real_fdopen(fd, mode, **kw))
from workbench.cli import main
sys.exit(main(sys.argv[1:]))
"""


@linux_only
def test_sigterm_while_writing_leaves_no_temporary_file(tmp_path):
    out = tmp_path / "run.csv"
    out.write_text("precious")
    proc = subprocess.Popen([sys.executable, "-c", SLOW_WRITER, "simulate", "--t-end", "0.5",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        t0 = time.monotonic()
        while not any(p.stat().st_size > 0 for p in tmp_path.glob(".run.csv.*.tmp")):
            assert proc.poll() is None and time.monotonic() - t0 < 120, proc.communicate()
            time.sleep(0.01)
        proc.send_signal(signal.SIGTERM)                 # half the CSV is in the temporary
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 143 and err == "workbench: terminated\n", (proc.returncode, err)
    assert out.read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]


# ------------------------------------------------------------------ standard output, pipes
def test_simulate_out_dash_writes_the_csv_to_stdout_and_the_summary_to_stderr(capsys, tmp_path,
                                                                          monkeypatch):
    from workbench.simulate import read_csv
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--t-end", "0.2", "--out", "-"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("# workbench simulation") and "wrote standard output" in err
    (tmp_path / "run.csv").write_text(out)
    assert read_csv(tmp_path / "run.csv").t.size == 201
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]     # no file named '-'


def test_params_out_dash_prints_the_toml(capsys):
    import workbench as wb
    assert main(["params", "--preset", "paper", "--out", "-"]) == 0
    out, err = capsys.readouterr()
    assert wb.ServoParams.from_toml(out) == wb.ServoParams.paper()
    assert "standard output" in err


@linux_only
def test_a_closed_pipe_ends_the_command_quietly():
    """`workbench simulate --out - | head -1`: the reader stops early; the command exits with
    141 (128 + SIGPIPE) and prints no traceback."""
    exe = Path(sys.executable).with_name("workbench")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "workbench.cli"]
    proc = subprocess.Popen(cmd + ["simulate", "--t-end", "20", "--out", "-"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    with proc:
        first = proc.stdout.readline()
        proc.stdout.close()
        err = proc.stderr.read().decode()
        proc.wait(timeout=120)
    assert first.startswith(b"# workbench simulation")
    assert proc.returncode == 141 and "Traceback" not in err and "Error" not in err, err
