"""The example C main loop (examples/rig_loop.c) builds with the exported controller and the
FMU's sources, runs against the model, and reproduces wb.simulate."""
from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

import workbench as wb
from workbench.export._compile import CFLAGS, compile_program, fmi_include_dir

from .conftest import requires_cc

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "rig_loop.c"


@requires_cc
@pytest.mark.parametrize("name", ["pid", "cascade"])
def test_the_example_loop_runs_the_controller_against_the_fmu_as_wb_simulate(name, tmp_path):
    pytest.importorskip("fmpy")
    ctrl = wb.controllers.registry.make(name)
    wb.export.controller_c(ctrl, "ctrl", tmp_path)
    path = wb.export.fmu(path=tmp_path / "servo.fmu", binary=False)
    zipfile.ZipFile(path).extractall(tmp_path / "servo")
    exe = compile_program([EXAMPLE, tmp_path / "ctrl.c", tmp_path / "servo/sources/all.c"],
                          tmp_path / "rig_loop",
                          include=[tmp_path, tmp_path / "servo/sources", fmi_include_dir()],
                          flags=CFLAGS)
    out = subprocess.run([str(exe), "40"], capture_output=True, text=True, check=True)
    data = np.array([[float(v) for v in line.split(",")]
                     for line in out.stdout.splitlines()[1:]])
    res = wb.simulate(wb.Plant(), ctrl, wb.reference.pulse(), 40.0)
    np.testing.assert_array_equal(data[:, 1], res.r)
    np.testing.assert_array_equal(data[:, 2], res.y)            # printed with 17 digits
    np.testing.assert_array_equal(data[:, 3], res.internals["u_raw"])
