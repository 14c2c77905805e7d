"""``workbench export controller`` and ``workbench export fmu``: the files written, and one-line
errors with exit status 2 for bad input, checked before any work."""
from __future__ import annotations

import zipfile

import pytest

import workbench as wb
from workbench.cli import main

from .conftest import requires_cc


def _one_line(err: str):
    assert err.count("\n") == 1 and err.startswith("workbench: error: "), repr(err)


def test_export_controller_writes_the_header_and_the_source(tmp_path, capsys):
    assert main(["export", "controller", "--controller", "cascade", "--out",
                 str(tmp_path)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cascade.c", "cascade.h"]
    assert (tmp_path / "cascade.c").read_text() == \
        wb.export.controller_source(wb.controllers.registry.make("cascade"),
                                    "cascade")["cascade.c"]


def test_export_controller_with_gains_a_name_and_a_sample_time(tmp_path):
    assert main(["export", "controller", "--controller", "positional", "--kp", "900",
                 "--name", "rig_pid", "--ts", "2e-3", "--out", str(tmp_path)]) == 0
    h = (tmp_path / "rig_pid.h").read_text()
    assert "double kp;" in h and "[V/m] = 900.0" in h and "RIG_PID_TS 0.002" in h


@pytest.mark.bad_input
@pytest.mark.parametrize("args, message", [
    (["--controller", "pid", "--out", "{tmp}/missing"], "not an existing folder"),
    (["--controller", "pid", "--name", "9x", "--out", "{tmp}"], "--name: name must be a C"),
    (["--controller", "pid", "--ts", "-1", "--out", "{tmp}"], "Ts must be > 0"),
    (["--controller", "nope", "--out", "{tmp}"], "invalid choice"),
    (["--controller", "pid", "--params", "{tmp}/none.toml", "--out", "{tmp}"], "no such file"),
], ids=["folder", "name", "ts", "controller", "params"])
def test_export_controller_bad_input_is_one_line_and_status_2(args, message, tmp_path, capsys):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert main(["export", "controller", *args]) == 2
    err = capsys.readouterr().err
    _one_line(err)
    assert message in err
    assert not list(tmp_path.glob("*.c"))                 # nothing written


@requires_cc
def test_export_fmu_writes_an_fmu_with_a_binary(tmp_path, capsys):
    pytest.importorskip("fmpy")
    out = tmp_path / "servo.fmu"
    assert main(["export", "fmu", "--preset", "consistent", "--out", str(out)]) == 0
    assert "with a binary" in capsys.readouterr().out
    names = zipfile.ZipFile(out).namelist()
    assert "modelDescription.xml" in names and any(n.startswith("binaries/") for n in names)


def test_export_fmu_without_a_binary(tmp_path):
    pytest.importorskip("fmpy")
    out = tmp_path / "paper.fmu"
    assert main(["export", "fmu", "--preset", "paper", "--no-binary", "--out", str(out)]) == 0
    names = zipfile.ZipFile(out).namelist()
    assert not any(n.startswith("binaries/") for n in names)
    md = zipfile.ZipFile(out).read("modelDescription.xml").decode()
    assert 'name="R"' in md and "8314.32" in md             # the paper preset's R


@pytest.mark.bad_input
@pytest.mark.parametrize("args, message", [
    (["--out", "{tmp}/servo.zip"], "an FMU file ends in .fmu"),
    (["--model-option", "frict=lugre", "--out", "{tmp}/s.fmu"], "give NAME=VALUE"),
    (["--model-option", "friction=dry", "--out", "{tmp}/s.fmu"], "friction must be one of"),
    (["--model-option", "spool=yes", "--out", "{tmp}/s.fmu"], "spool must be true or false"),
    (["--model-option", "spool=true", "--model-option", "spool=false", "--out",
      "{tmp}/s.fmu"], "given twice"),
    (["--nsub", "0", "--out", "{tmp}/s.fmu"], "nsub must be an integer >= 1"),
    (["--y0", "nan", "--out", "{tmp}/s.fmu"], "y0 must be"),
    (["--out", "{tmp}/no/dir/s.fmu"], "--out"),
], ids=["suffix", "option-name", "option-value", "bool", "twice", "nsub", "y0", "dir"])
def test_export_fmu_bad_input_is_one_line_and_status_2(args, message, tmp_path, capsys):
    pytest.importorskip("fmpy")
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert main(["export", "fmu", *args]) == 2
    err = capsys.readouterr().err
    _one_line(err)
    assert message in err
    assert not list(tmp_path.glob("*.fmu"))
