"""The package itself (workbench/__init__.py): its namespace, and what importing it does."""
from __future__ import annotations

import subprocess
import sys

import workbench as wb


def test_dir_of_the_package_shows_no_future_import():
    """`from __future__ import annotations` in workbench/__init__.py put `wb.annotations` (a
    __future__ feature object) into dir(wb) and tab completion."""
    assert "annotations" not in dir(wb)
    assert not hasattr(wb, "annotations")
    public = [n for n in dir(wb) if not n.startswith("_")]
    assert set(wb.__all__) - {"__version__"} <= set(public)


def test_importing_the_library_leaves_ctrl_c_alone():
    """The start-up guard (workbench._startup) is for the `workbench` command only: a program
    that imports workbench keeps Python's KeyboardInterrupt."""
    code = ("import signal, workbench; "
            "print(signal.getsignal(signal.SIGINT) is signal.default_int_handler)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert out.stdout == "True\n", out.stderr
    from workbench import _startup
    assert not _startup.is_command()                  # pytest is not the console script
