"""Shared machinery of the figure studies: deterministic, atomic output into figures/<set>/.

Numbers: one formatting rule
----------------------------
A figure set is rebuilt byte for byte on any machine only if every number it writes carries
the digits it deserves and no more. Simulated quantities do not depend on the machine (the
designs that drive them are rounded in the library, :mod:`workbench._precision`), but what
comes out of LAPACK does, in its last digits: OpenBLAS picks its kernel by CPU
(``OPENBLAS_CORETYPE``), and the kernels sum in different orders. So every float a study
writes (JSON, CSV, the index's key numbers) is rounded by its kind:

* **value** (the default, :data:`VALUE_DIGITS` = 9 significant digits): simulated quantities,
  and the results of small well-conditioned linear algebra (margins, crossover frequencies,
  pole magnitudes; measured within 1e-15 relative between kernels). FigureSet's writers apply
  it to every float, so a study only names the kinds below.
* **poles** (:func:`poles`): eigenvalues of a model, to :data:`POLE_RESOLUTION` = 1e-9 of the
  model's largest pole magnitude, absolute. An eigenvalue is computed to about eps ||A||, so a
  slow pole beside fast ones has fewer good digits than its size suggests (the 0.03 1/s
  pressure pole beside the 720 rad/s line modes: 1e-12 relative between kernels).
* **located** (:data:`LOCATED_DIGITS` = 3 significant digits): a number an iteration locates
  where the function it reads barely moves, so that rounding in that function moves the
  answer: the frequency of a flat minimum (the stability margin's, by scipy's
  ``minimize_scalar``: 4e-8 relative between kernels), an edge of a stable gain range where
  a pole near z = 1 crosses the unit circle slowly (3e-5 relative).
* **std** (:data:`STD_DIGITS` = 2 significant digits): a fitted parameter's standard
  deviation and what is made from it. It is itself an estimate, good to about 10 % from a
  record's few dozen windows, and its last digits follow the optimiser's path (4e-6 relative
  between kernels). The fitted values are rounded in the library (below their std).
* **residual** (:func:`upper_decade`): the disagreement of two computations of the same
  number that is rounding itself: its decade, rounded up (1.7e-14 and 4.6e-14 both read
  1e-13, "agree within 1e-13").
* **plotted** (:data:`PLOT_DIGITS` = 6 significant digits): curves from LAPACK that are drawn,
  rounded before drawing (a figure resolves ~1e-4 of an axis), so the PNG keeps its bytes.

Prose and ``require()`` checks use the unrounded numbers; rounding happens where a number is
written. A value that lies within its kernel spread of a rounding boundary can still round
both ways (the chance is the spread over the rounding step: ~1e-6 for a value, less for the
others); ``tests/test_precision.py`` builds the pieces under two kernels and compares them.
"""
from __future__ import annotations

import csv
import io
import json
import math
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from workbench import metrics, plotting  # noqa: E402
from workbench._io import atomic_write_bytes, atomic_write_text  # noqa: E402
from workbench._precision import significant  # noqa: E402

__all__ = ["FIGURES", "FORMATS", "FigureSet", "FigureLayoutWarning", "plt", "SIZES",
           "VALUE_DIGITS", "LOCATED_DIGITS", "STD_DIGITS", "PLOT_DIGITS", "POLE_RESOLUTION",
           "rounded",
           "poles", "upper_decade"]

#: Root of the generated figure sets.
FIGURES = Path(__file__).resolve().parent.parent / "figures"
#: Figure formats a build can write (PNG always: the indexes show PNGs).
FORMATS = ("png", "svg", "pdf")
#: The named figure sizes of the house style [in].
SIZES = plotting.SIZES
#: Decimation of full-length 40 s traces in the studies' panels (every 10th sample: 10 ms is
#: far below what a panel resolves; zooms use every sample).
DECIMATE = 10


#: The formatting rule (module notes): significant digits of a written value, of a number
#: located by an iteration, of a standard deviation, of LAPACK curves before drawing; poles'
#: absolute resolution as a fraction of their model's largest pole magnitude.
VALUE_DIGITS, LOCATED_DIGITS, STD_DIGITS, PLOT_DIGITS = 9, 3, 2, 6
POLE_RESOLUTION = 1e-9


def rounded(x, digits: int = VALUE_DIGITS):
    """`x` rounded to `digits` significant digits: a float, a numpy array (returned as a
    float array of its shape; complex parts rounded apart), or dicts and lists of them."""
    if isinstance(x, dict):
        return {k: rounded(v, digits) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return type(x)(rounded(v, digits) for v in x)
    if isinstance(x, np.ndarray):
        if np.iscomplexobj(x):
            return rounded(x.real, digits) + 1j * rounded(x.imag, digits)
        return np.array(significant(x.astype(float), digits), dtype=float).reshape(x.shape)
    if isinstance(x, (bool, np.bool_, int, np.integer)) or x is None:
        return x
    if isinstance(x, (complex, np.complexfloating)):
        return complex(significant(x.real, digits), significant(x.imag, digits))
    return significant(float(x), digits)


def poles(z, scale: float | None = None) -> np.ndarray:
    """Eigenvalues `z` rounded to :data:`POLE_RESOLUTION` x `scale` (default: their largest
    magnitude), real and imaginary parts apart (the **poles** kind of the module notes)."""
    z = np.asarray(z, dtype=complex)
    scale = float(np.abs(z).max()) if scale is None and z.size else scale
    if not scale:
        return z
    step = 10.0 ** math.floor(math.log10(POLE_RESOLUTION * scale))
    return np.round(z.real / step) * step + 1j * (np.round(z.imag / step) * step)


def upper_decade(x: float) -> float:
    """The decade at or above abs(x) (0 stays 0): how a rounding residue is written."""
    x = abs(float(x))
    return 0.0 if x == 0.0 else float(f"1e{math.ceil(math.log10(x) - 1e-9)}")


def end_samples(res) -> list:
    """The samples at which a pulse run's end errors are read, from its reference's edges: the
    last sample before each edge after the first (12, 22, 32 s of the paper's pulse) and the
    run's last sample (40 s)."""
    edges = metrics.find_edges(res.r)
    return [int(k) - 1 for k in edges[1:]] + [int(res.t.size) - 1]


def end_times(res) -> str:
    """The times [s] of :func:`end_samples` as the tables head them, "12/22/32/40": the ends of
    the half periods (a sample before an edge ends at the edge)."""
    dt = float(res.t[1] - res.t[0])
    ks = end_samples(res)
    ts = [res.t[k] + dt for k in ks[:-1]] + [res.t[ks[-1]]]
    return "/".join(f"{t:.6g}" for t in ts)


def end_errors(res) -> list:
    """The error r - y [m] of a pulse run at :func:`end_samples` (the ends of the half
    periods)."""
    return [float(res.e[k]) for k in end_samples(res)]


def run_iae(res) -> float:
    """The IAE [m s] of a whole run as the figure sets write it: every sample, the last one
    too, stands for one sample period (:func:`workbench.metrics.iae` with ``t_stop = t[-1] +
    Ts``; the integral over ``[t_0, t_end + Ts)``)."""
    return metrics.iae(res.t, res.e, t_stop=float(res.t[-1] + (res.t[1] - res.t[0])))


def thin(x) -> np.ndarray:
    """Every DECIMATE-th sample of `x` (full-length panels only)."""
    return np.asarray(x)[::DECIMATE]


def md_table(header, rows) -> str:
    """A markdown table: `header` (column names) and `rows` (sequences of cells, str()-ed)."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def sci(x: float) -> str:
    """A number as the prose and titles write it: ``%g`` from 0.01 to 1e4 (8, 0.625, 30),
    else a short power of ten (1e-3, 1e-5, 5e-4, 2.5e-6)."""
    x = float(x)
    if x == 0.0 or 1e-2 <= abs(x) < 1e4:
        return f"{x:g}"
    m, e = f"{x:.6e}".split("e")
    return f"{float(m):g}e{int(e)}"


def require(study: str, cond, text: str) -> None:
    """Stop a build whose prose states a finding its own results no longer show."""
    if not cond:
        raise AssertionError(f"{study}: the finding no longer holds: {text}")

# every study draws in the house style (workbench.plotting.style); the library itself leaves
# the process-wide rcParams alone
plt.rcParams.update(plotting.rc())


class FigureLayoutWarning(UserWarning):
    """A saved figure has text cut off, overlapping tick labels or an axis without units
    (:func:`workbench.plotting.layout_problems`)."""


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (float, np.floating)):             # strict JSON has no NaN/inf
        return significant(float(obj), VALUE_DIGITS) if np.isfinite(obj) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


class FigureSet:
    """One figure set: PNG/SVG figures plus the numbers behind them, and an index.

    Everything is written to a temporary name and renamed, and carries no timestamps, so
    rebuilding unchanged figures changes no bytes.
    """

    def __init__(self, name: str, title: str, command: str | None = None, root: Path = FIGURES,
                 local: bool = False, formats=("png",), quick: bool = False):
        self.name = name
        self.title = title
        self.command = command or f"python -m analysis {name}"
        self.dir = Path(root) / name / ("local" if local else "")
        self.dir.mkdir(parents=True, exist_ok=True)
        self.formats = tuple(formats)
        #: A quick build (shorter timed runs) for checking the build itself, not for results.
        self.quick = bool(quick)
        self.prefix = f"{name}/local" if local else name
        self.items: list[tuple[str, str]] = []     # (file, caption)
        self.numbers: dict = {}                    # key numbers for the summary
        self.sections: list[str] = []              # extra markdown for the index

    def save(self, fig, stem: str, caption: str, svg: bool = False) -> Path:
        """Save a matplotlib figure as PNG (plus SVG when `svg` or asked for, and the build's
        other formats), without timestamps, and close it. A figure with layout problems
        (text cut off, overlapping tick labels, an axis without units) is saved with a
        :class:`FigureLayoutWarning` naming them."""
        problems = plotting.layout_problems(fig)
        if problems:
            warnings.warn(FigureLayoutWarning(f"{self.name}/{stem}: " + "; ".join(problems)),
                          stacklevel=2)
        formats = ["png"] + [f for f in FORMATS[1:] if f in self.formats or (svg and f == "svg")]
        for fmt in formats:
            atomic_write_bytes(self.dir / f"{stem}.{fmt}", plotting.figure_bytes(fig, fmt))
        path = self.dir / f"{stem}.png"
        plt.close(fig)
        self.items.append((path.name, caption))
        return path

    def csv(self, stem: str, columns: dict, header: str = "") -> Path:
        """Write columns (name -> 1-D array) as CSV; `header` becomes ``#`` lines."""
        names = list(columns)
        data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
        buf = io.StringIO()
        for line in header.splitlines():
            buf.write(f"# {line}\n")
        buf.write(",".join(names) + "\n")
        np.savetxt(buf, data, delimiter=",", fmt=f"%.{VALUE_DIGITS}g")
        path = self.dir / f"{stem}.csv"
        atomic_write_text(path, buf.getvalue())
        return path

    def rows_csv(self, name: str, rows, header: str = "", digits: int = VALUE_DIGITS) -> Path:
        """Write a table of rows (dicts of numbers and strings) as CSV: the columns are every
        key in first-seen order, a missing value is empty, floats get `digits` significant
        digits; `header` becomes ``#`` lines."""
        cols = list(dict.fromkeys(k for r in rows for k in r))
        buf = io.StringIO()
        for line in header.splitlines():
            buf.write(f"# {line}\n")
        out = csv.writer(buf, lineterminator="\n")    # a field with a comma is quoted
        out.writerow(cols)
        for r in rows:
            out.writerow("" if c not in r else f"{r[c]:.{digits}g}"
                         if isinstance(r[c], float) else str(r[c]) for c in cols)
        return self.text(name, buf.getvalue())

    def json(self, stem: str, obj) -> Path:
        """Write `obj` as sorted, indented JSON."""
        path = self.dir / f"{stem}.json"
        atomic_write_text(path, json.dumps(_jsonable(obj), indent=2, sort_keys=True) + "\n")
        return path

    def text(self, name: str, text: str) -> Path:
        path = self.dir / name
        atomic_write_text(path, text)
        return path

    def index_markdown(self) -> str:
        lines = [f"# {self.title}", "", f"Built by `{self.command}`.", ""]
        for sec in self.sections:
            lines += [sec.rstrip(), ""]
        for fname, cap in self.items:
            lines += [f"## {cap}", "", f"![{cap}]({fname})", ""]
        return "\n".join(lines)

    def finish(self) -> dict:
        """Write the set's README.md index; return the summary for the top-level index."""
        self.text("README.md", self.index_markdown())
        return dict(name=self.name, title=self.title, command=self.command,
                    figures=[dict(file=f"{self.prefix}/{f}", caption=c) for f, c in self.items],
                    numbers=_jsonable(self.numbers))
