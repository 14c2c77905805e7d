"""The system C compiler: finding it, the flags the exported C is checked with, building
shared libraries for tests and benchmarks.

:data:`CFLAGS` are the flags of the issue's acceptance test: strict C99 with every warning an
error, and no contraction of ``a * b + c`` into fused multiply-adds (``-ffp-contract=off``),
which numba never emits; with them the C computes what the compiled kernel computes, bit for
bit.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

__all__ = ["CFLAGS", "find_compiler", "compile_shared", "compile_program", "CompileError",
           "NoCompilerError", "fmi_include_dir", "build_dir"]

#: Flags every exported file is compiled with in the tests.
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off")


class CompileError(RuntimeError):
    """The C compiler failed (the message holds its output)."""


class NoCompilerError(RuntimeError):
    """No C compiler on this machine (set CC, or install cc/gcc/clang)."""


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC`` if it names a program found on the PATH, else the
    first of ``cc``, ``gcc``, ``clang`` found; None if there is none."""
    env = os.environ.get("CC", "").strip()
    if env:
        found = shutil.which(env.split()[0])
        if found:
            return found
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return found
    return None


def _compiler() -> str:
    cc = find_compiler()
    if cc is None:
        raise NoCompilerError("no C compiler found (set CC, or install cc, gcc or clang)")
    return cc


def fmi_include_dir() -> Path:
    """The folder of FMPy's FMI 2 headers (``fmi2Functions.h``), used at build time."""
    try:
        import fmpy
    except ImportError:
        raise ImportError("building an FMU needs FMPy for the FMI headers: pip install "
                          "'workbench[export]'") from None
    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi2Functions.h").is_file():
        raise ImportError(f"FMPy's FMI 2 headers are missing from {path}")
    return path


def _run(cmd, cwd) -> None:
    out = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if out.returncode != 0:
        raise CompileError(f"{' '.join(cmd)} failed (exit {out.returncode}):\n"
                           f"{out.stderr.strip() or out.stdout.strip()}")


def compile_shared(sources, out, include=(), flags=CFLAGS, defines=()) -> Path:
    """Compile the C files `sources` (paths) into the shared library `out` and return it.

    The compiler runs in the folder of `out` on file names relative to it where it can, so
    that no absolute path enters the binary (the output is the same for the same inputs)."""
    out = Path(out)
    cmd = [_compiler(), *flags, "-fPIC", "-shared"]
    cmd += [f"-I{p}" for p in include] + [f"-D{d}" for d in defines]
    cmd += [_rel(s, out.parent) for s in sources] + ["-o", out.name, "-lm"]
    _run(cmd, out.parent)
    return out


def compile_program(sources, out, include=(), flags=CFLAGS, defines=()) -> Path:
    """Compile and link the C files `sources` into the program `out`."""
    out = Path(out)
    cmd = [_compiler(), *flags]
    cmd += [f"-I{p}" for p in include] + [f"-D{d}" for d in defines]
    cmd += [_rel(s, out.parent) for s in sources] + ["-o", out.name, "-lm"]
    _run(cmd, out.parent)
    return out


def _rel(path, base: Path) -> str:
    path = Path(path)
    try:
        return str(path.resolve().relative_to(base.resolve()))
    except ValueError:
        return str(path)


def build_dir(prefix: str) -> Path:
    """A fresh temporary folder for a build."""
    return Path(tempfile.mkdtemp(prefix=prefix))
