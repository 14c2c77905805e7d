"""Shared fixtures: presets, operating points, and matplotlib cleanup."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

import workbench as wb  # noqa: E402

PRESETS = ("consistent", "paper")


@pytest.fixture(params=PRESETS)
def preset(request):
    """Each parameter preset in turn."""
    return wb.ServoParams.preset(request.param)


@pytest.fixture
def params():
    return wb.ServoParams.consistent()


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


# ------------------------------------------------------------------ bad inputs
# Convention: a test that tries bad inputs is marked ``@pytest.mark.bad_input`` and
# parametrized with one distinct bad input per case, so that the collected ``bad_input`` items
# count the bad inputs the suite tries: ``python tests/count_bad_inputs.py`` (or
# ``pytest --collect-only -q -m bad_input tests``); the terminal summary shows the count too.
def pytest_configure(config):
    config.addinivalue_line("markers", "bad_input: a test case that tries one bad input "
                                       "(counted by tests/count_bad_inputs.py)")


def pytest_collection_modifyitems(session, config, items):
    config._bad_inputs = sum(1 for item in items if item.get_closest_marker("bad_input"))
    # the notebooks (run by nbmake) are slow: `pytest -m "not slow"` is the fast suite
    for item in items:
        if str(getattr(item, "path", "")).endswith(".ipynb"):
            item.add_marker(pytest.mark.slow)


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    n = getattr(config, "_bad_inputs", None)
    if n:
        terminalreporter.write_line(f"bad inputs tried (bad_input cases collected): {n}")


# ------------------------------------------------------------------ rig records (identification)
@pytest.fixture(scope="session")
def rig_example():
    """The shipped synthetic example record (hidden C = 0.58, mass 0.55 kg, Fdf 24 N)."""
    return wb.identification.load_example()


@pytest.fixture(scope="session")
def rig_noise_free():
    """A noise-free 20 s closed-loop record with C = 0.58 (rest as the preset), from the end
    stop: the model itself, so the truth is the exact minimum of the metric. Returns the record
    and the simulation it holds."""
    p = wb.ServoParams.consistent().replace(C=0.58)
    x0 = wb.operating_point(p, 0.0).x.copy()
    x0[0] = -0.1
    res = wb.simulate(wb.Plant(p), wb.IncrementalPID.table4(), wb.reference.pulse(), 20.0,
                      x0=x0, nsub=wb.model.DEFAULT_NSUB)       # the replay's integrator
    return wb.identification.RigData.from_result(res), res
