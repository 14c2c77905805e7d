"""Ctrl-C while the ``workbench`` command is still starting.

The command's entry point is :func:`workbench.cli.main`, which handles Ctrl-C and SIGTERM
itself (one line, exit status 130 or 143). But Python imports the whole package first, which
takes a second or more (numpy, scipy, numba and the compiled model load), and a Ctrl-C in that
time would print a traceback of the import machinery. :func:`guard` runs first thing in
``workbench/__init__.py``: when this process is the ``workbench`` command (its ``__main__`` is
the console script), a Ctrl-C until :func:`workbench.cli.main` takes over prints
``workbench: interrupted`` and exits with status 130 at once (nothing has been written yet).
Imported as a library, nothing changes.
"""
from __future__ import annotations

import os
import signal
import sys
import threading

__all__ = ["guard", "is_command"]

#: File names of the console script that runs :func:`workbench.cli.main`.
SCRIPT_NAMES = ("workbench", "workbench.exe", "workbench-script.py")


def is_command() -> bool:
    """True when the running program is the ``workbench`` console script."""
    main = sys.modules.get("__main__")
    if main is None or getattr(main, "__spec__", None) is not None:   # python -m, a REPL
        return False
    return os.path.basename(getattr(main, "__file__", None) or "") in SCRIPT_NAMES


def _interrupted(signum, frame):          # pragma: no cover - runs in a subprocess test
    try:
        os.write(2, b"workbench: interrupted\n")
    finally:
        os._exit(130)


def guard() -> None:
    """In the ``workbench`` command, make a Ctrl-C before :func:`workbench.cli.main` runs one
    line and exit status 130 (module notes); elsewhere do nothing."""
    if not is_command() or threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _interrupted)
