"""From the workbench to the rig: controllers as portable C99, the servo model as an FMU.

* :func:`controller_c` writes ``<name>.h`` and ``<name>.c`` of any compiled controller (the
  built-in ones and a user's), generated from the same source as its compiled kernel by the
  translator of :mod:`workbench.export.translate`; :func:`compile_controller` builds and loads
  one (:class:`CController`, a controller :func:`workbench.simulate` runs).
* :func:`fmu` writes the servo model as an FMI 2.0 co-simulation FMU with its C sources and a
  binary for this platform: the workbench's own loop inside ``fmi2DoStep``, the right-hand side
  printed by sympy from the symbolic model (:mod:`workbench.export.fmu`).
* :func:`plant_loop_timing` times the plant's plain C loop (the FMU's, without FMI).

The C is checked with :data:`CFLAGS` (strict C99, every warning an error, no fused
multiply-adds) and equals the compiled workbench bit for bit; ``tests/export`` shows it.
"""
from ._compile import CFLAGS, CompileError, NoCompilerError, find_compiler
from .controller import controller_c, controller_source
from .fmu import fmu, fmu_sources
from .native import CController, compile_controller
from .timing import plant_loop_timing
from .translate import Program, UnsupportedError

__all__ = ["controller_c", "controller_source", "compile_controller", "CController", "fmu",
           "fmu_sources", "plant_loop_timing", "find_compiler", "CFLAGS", "CompileError",
           "NoCompilerError", "UnsupportedError", "Program"]
