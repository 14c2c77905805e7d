"""Fixtures of the export tests: the C compiler, the built-in controllers compiled once per
session, their recorded closed-loop runs, and the FMU built once per session.

Without a C compiler every test that compiles skips and says why (``.ci/run`` installs one)."""
from __future__ import annotations

import numpy as np
import pytest

import workbench as wb
from workbench.controllers import registry
from workbench.export import find_compiler

#: The built-in compiled controllers (the registry's names) and the open-loop schedule.
BUILTIN = tuple(registry.NAMES)

requires_cc = pytest.mark.skipif(find_compiler() is None,
                                 reason="no C compiler found (set CC or install cc; .ci/run "
                                        "installs gcc)")


def cname(name: str) -> str:
    """The C prefix of a registry name."""
    return name.replace("-", "_")


@pytest.fixture(scope="session")
def compiled_controllers(tmp_path_factory):
    """Registry name -> (controller, CController), each exported and compiled once."""
    if find_compiler() is None:
        pytest.skip("no C compiler found (set CC or install cc)")
    out = {}
    for name in BUILTIN:
        ctrl = registry.make(name)
        folder = tmp_path_factory.mktemp(f"ctrl_{cname(name)}")
        out[name] = (ctrl, wb.export.compile_controller(ctrl, cname(name), directory=folder))
    return out


@pytest.fixture(scope="session")
def recorded_runs():
    """Registry name -> the 40 s pulse run of that controller on the consistent preset, with
    the measurement sequence it saw (ideal sensors: [y, Pa, Pb, Ps] of each sample)."""
    p = wb.ServoParams.consistent()
    plant = wb.Plant(p)
    out = {}
    for name in BUILTIN:
        res = wb.simulate(plant, registry.make(name), wb.reference.pulse(), 40.0)
        meas = np.column_stack([res.y, res.pa, res.pb, np.full(res.t.size, p.Ps)])
        out[name] = (res, meas)
    return out


@pytest.fixture(scope="session")
def servo_fmu(tmp_path_factory):
    """The consistent preset's FMU (base model), written once."""
    pytest.importorskip("fmpy")
    if find_compiler() is None:
        pytest.skip("no C compiler found (set CC or install cc)")
    return wb.export.fmu(path=tmp_path_factory.mktemp("fmu") / "servo.fmu")
