"""Results of an ensemble: a tidy DataFrame, an xarray view of a grid, CSV and Parquet files.

The frame has one row per run: ``run`` (its index), the run's inputs (a grid's dimensions, the
drawn fields of a Monte-Carlo, ``case`` and the changed values of a list of cases), the metric
columns (:mod:`workbench.ensemble.outputs`, units in the names), ``status`` and ``message``.
``df.attrs`` holds ``spec`` (the specification as a JSON-able dict), ``version`` (of the
workbench) and ``units`` (column -> unit).

Files: ``.csv`` carries the attributes as ``# key: JSON`` lines above the header, ``.parquet``
(needs pyarrow) in the file's key-value metadata (key ``workbench.ensemble``); both are written
atomically (:mod:`workbench._io`) and read back, attributes included, by :func:`load`. Floats
survive a CSV round trip exactly.
"""
from __future__ import annotations

import io
import json
import math
import os

import numpy as np

from .._checks import show
from .._io import atomic_write_bytes, atomic_write_text
from .._version import __version__
from .outputs import UNITS, metric_columns

__all__ = ["EnsembleResult", "Collector", "build_frame", "to_xarray", "save", "load",
           "METADATA_KEY", "build_traces", "check_path"]

#: Key of the attributes in a Parquet file's metadata.
METADATA_KEY = b"workbench.ensemble"
_CSV_MAGIC = "# workbench ensemble results"


def _json_default(obj):
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)


def _dumps(obj) -> str:
    return json.dumps(obj, default=_json_default, allow_nan=True)     # keeps the grid's order


class EnsembleResult:
    """The outcome of :func:`~workbench.ensemble.run_ensemble`.

    Attributes
    ----------
    frame : pandas.DataFrame
        One row per run (see the module docstring).
    traces : xarray.Dataset or None
        The kept traces: one variable per signal with dimensions (``run``, ``time``), ``time``
        [s] the kept sample times; NaN after the end of a failed run.
    spec : Specification
        What was run.
    engine : dict
        Engine name, workers, chunk size and wall time [s] (not part of the frame, which is the
        same on every engine).
    """

    def __init__(self, frame, traces, spec, engine):
        self.frame = frame
        self.traces = traces
        self.spec = spec
        self.engine = engine

    def __repr__(self):
        ok = int((self.frame["status"] == "ok").sum())
        return (f"<EnsembleResult: {len(self.frame)} runs ({ok} ok) of a {self.spec.kind}, "
                f"{self.engine.get('engine')} engine>")

    def to_xarray(self):
        """The frame as an :class:`xarray.Dataset` (:func:`to_xarray`)."""
        return to_xarray(self.frame)

    def save(self, path) -> None:
        """Write the frame to `path` (:func:`save`)."""
        save(self.frame, path)

    @property
    def ok(self):
        """The rows of the runs that finished (status ``ok``)."""
        return self.frame[self.frame["status"] == "ok"]


class Collector:
    """Where the runs' results go as they arrive, in any order: straight into the frame's
    column arrays (and the traces' arrays), so that the memory held is what the frame and the
    kept traces need, whatever the number of runs."""

    def __init__(self, spec):
        self.spec = spec
        n = spec.n_runs
        self.base = metric_columns(spec.outputs)
        self.cols = {k: np.full(n, np.nan) for k in self.base}
        self.extra = {}                   # per-edge and the user's columns, made on first sight
        self.first = {}                   # column -> lowest run index that has it
        self.status = np.empty(n, dtype=object)
        self.message = np.empty(n, dtype=object)
        self.done = np.zeros(n, dtype=bool)
        self.t_trace = _trace_times(spec) if spec.outputs.traces else None
        self.traces = None if self.t_trace is None else {
            s: np.full((n, self.t_trace.size), np.nan) for s in spec.outputs.signals}

    def add(self, result) -> None:
        i, status, message, m, tr = result
        n = self.spec.n_runs
        for k, v in m.items():
            col = self.cols.get(k)
            if col is None:
                col = self.cols[k] = np.full(n, np.nan)
                self.extra[k] = None
            col[i] = v
            if k in self.extra and i < self.first.get(k, n):
                self.first[k] = i
        self.status[i] = status
        self.message[i] = message
        self.done[i] = True
        if tr is not None and self.traces is not None:
            m_ = tr[0].size
            for s, arr in tr[1].items():
                self.traces[s][i, :m_] = arr


def build_frame(spec, coll: Collector):
    """The tidy frame of the collected results of `spec`."""
    import pandas as pd
    n = spec.n_runs
    if not coll.done.all():
        raise RuntimeError(f"{int((~coll.done).sum())} of {n} runs have no result")
    inputs = [spec.inputs(i) for i in range(n)]
    extra = sorted(coll.extra, key=lambda k: (coll.first[k], k))
    edge_cols = sorted((k for k in extra if _edge_key(k)), key=_edge_key)
    other = [k for k in extra if not _edge_key(k)]
    cols = {"run": np.arange(n, dtype=np.int64)}
    for d in spec.dims:
        cols[d] = [row[d] for row in inputs]
    for k in list(coll.base) + edge_cols + other:
        cols[k] = coll.cols[k]
    cols["status"] = coll.status.tolist()
    cols["message"] = coll.message.tolist()
    df = pd.DataFrame(cols)
    units = dict(UNITS)
    units.update(coll.base)
    for k in edge_cols:
        units[k] = _edge_key(k)[2]
    for d in spec.dims:
        units[d] = _input_unit(spec, d)
    df.attrs.update(spec=json.loads(_dumps(spec.as_dict())), version=__version__, units=units)
    return df


def _edge_key(col):
    """(edge, stem, unit) of a per-edge column name ``<stem>_e<k>_<suffix>``, else None."""
    parts = col.rsplit("_", 2)
    if len(parts) != 3 or not parts[1].startswith("e") or not parts[1][1:].isdigit():
        return None
    unit = {"s": "s", "m": "m", "pct": "%"}.get(parts[2])
    return None if unit is None else (int(parts[1][1:]), parts[0], unit)


def _input_unit(spec, name):
    from ..params import ServoParams
    if name == "case" or "_per_" in name:
        return "-"
    try:
        return ServoParams.describe(name)["unit"]
    except TypeError:
        return "-"


def _trace_times(spec):
    t_full = np.arange(int(math.floor(spec.t_end / spec.Ts + 1e-9)) + 1) * spec.Ts
    sel = np.arange(t_full.size)
    if spec.outputs.trace_window is not None:
        t0, t1 = spec.outputs.trace_window
        sel = sel[(t_full >= t0 - 1e-12) & (t_full <= t1 + 1e-12)]
    if spec.outputs.trace_every is not None:
        sel = sel[::spec.outputs.trace_every]
    return t_full[sel]


def build_traces(spec, coll: Collector):
    """The kept traces as an xarray Dataset (None when the outputs keep none)."""
    if coll.traces is None:
        return None
    import xarray as xr
    units = dict(r="m", y="m", v="m/s", pa="Pa", pb="Pa", u="V", e="m", mode="-")
    ds = xr.Dataset({s: (("run", "time"), v, {"units": units[s]})
                     for s, v in coll.traces.items()},
                    coords={"run": np.arange(spec.n_runs),
                            "time": ("time", coll.t_trace, {"units": "s"})})
    for d in spec.dims:
        ds = ds.assign_coords({d: ("run", [spec.inputs(i)[d] for i in range(spec.n_runs)])})
    return ds


def to_xarray(df):
    """A results frame as an :class:`xarray.Dataset`.

    A grid's frame gets the grid's dimensions (values in the specification's order), every
    other column a variable over them; a Monte-Carlo's or a list of cases' gets the dimension
    ``run``, the inputs as coordinates. The attributes hold the specification as JSON text.

    Examples
    --------
    >>> import workbench as wb
    >>> spec = wb.Grid(wb.IncrementalPID, gains={"kp": [4.0, 8.0]},
    ...                controller_args={"ki": 1e-5, "kd": 1e-4}, params={"mass": [0.4, 0.6]},
    ...                t_end=0.5)
    >>> ds = wb.run_ensemble(spec, engine="serial").to_xarray()
    >>> dict(ds.sizes), ds["iae_m_s"].dims
    ({'kp': 2, 'mass': 2}, ('kp', 'mass'))
    """
    import xarray as xr
    spec = df.attrs.get("spec")
    if not isinstance(spec, dict) or "kind" not in spec:
        raise ValueError("the frame has no ensemble specification in df.attrs['spec'] (made "
                         "by run_ensemble or load?)")
    attrs = dict(spec=_dumps(spec), version=str(df.attrs.get("version")))
    units = df.attrs.get("units", {})
    if spec["kind"] == "grid":
        values = {k: v for g in ("gains", "params", "settings") for k, v in spec[g].items()}
        axes = [(k, values[k]) for k in spec["dims"]]
        dims = tuple(k for k, _ in axes)
        shape = tuple(len(v) for _, v in axes)
        order = np.argsort(df["run"].to_numpy())
        ds = xr.Dataset(coords={k: (k, list(v), {"units": units.get(k, "-")}) for k, v in axes},
                        attrs=attrs)
        for c in df.columns:
            if c in dims or c == "run":
                continue
            vals = df[c].to_numpy()[order]
            if vals.dtype == object or str(df[c].dtype) in ("str", "string"):
                vals = np.asarray(vals, dtype=object)
            ds[c] = (dims, vals.reshape(shape), {"units": units.get(c, "-")})
        return ds
    ds = df.set_index("run").to_xarray()
    ds.attrs.update(attrs)
    for c in ds.variables:
        ds[c].attrs["units"] = units.get(c, "-")
    return ds.set_coords([c for c in spec.get("dims", ()) if c in ds.variables])


# ------------------------------------------------------------------------------ files
def _format(path) -> str:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a file path (str or os.PathLike), got "
                        f"{type(path).__name__}")
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext not in (".csv", ".parquet"):
        raise ValueError(f"path must end in .csv or .parquet, got {show(os.fspath(path))}")
    return ext[1:]


def check_path(path) -> str:
    """The format of a results file ('csv' or 'parquet'), or a ValueError; Parquet needs
    pyarrow."""
    fmt = _format(path)
    if fmt == "parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise ValueError("writing Parquet needs pyarrow: pip install pyarrow, or write "
                             ".csv") from None
    return fmt


def _meta(df) -> dict:
    return dict(spec=df.attrs.get("spec"), version=df.attrs.get("version"),
                units=df.attrs.get("units"))


def save(df, path) -> None:
    """Write a results frame to `path` (``.csv`` or ``.parquet``), atomically.

    Any columns may be left out, but not rows: :func:`load` checks that a file holds every
    run of its specification, so a frame with rows missing or reordered is refused here (a
    ValueError; filter after loading).

    Examples
    --------
    >>> import os, tempfile, workbench as wb
    >>> spec = wb.Cases(wb.IncrementalPID.table4, [{}, {"mass": 0.8}], t_end=0.5)
    >>> df = wb.run_ensemble(spec, engine="serial").frame
    >>> path = os.path.join(tempfile.mkdtemp(), "runs.csv")
    >>> wb.ensemble.save(df, path)
    >>> back = wb.ensemble.load(path)
    >>> back.equals(df), back.attrs["spec"]["kind"]
    (True, 'cases')
    """
    fmt = check_path(path)
    meta = _meta(df)
    _check_rows(df, meta["spec"], "the frame", lambda i: f"row {i}")
    if fmt == "csv":
        buf = io.StringIO()
        buf.write(_CSV_MAGIC + "\n")
        for k in ("version", "spec", "units"):
            buf.write(f"# {k}: {_dumps(meta[k])}\n")
        df.to_csv(buf, index=False, lineterminator="\n")
        atomic_write_text(path, buf.getvalue())
        return
    import pyarrow as pa
    import pyarrow.parquet as pq
    table = pa.Table.from_pandas(df, preserve_index=False)
    md = {k: v for k, v in (table.schema.metadata or {}).items() if k != b"pandas"}
    md[METADATA_KEY] = _dumps(meta).encode()
    table = table.replace_schema_metadata(md)
    buf = io.BytesIO()
    pq.write_table(table, buf)
    atomic_write_bytes(path, buf.getvalue())


def _decode(raw: bytes, where: str) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise ValueError(f"{where}: line {line}: not UTF-8 text (byte 0x{raw[exc.start]:02x}); "
                         "not a workbench ensemble file, or a damaged one") from None


def _read_csv(path, where: str):
    """(frame, attributes, line number of the first data row) of a results CSV."""
    import pandas as pd
    with open(path, "rb") as fh:
        text = _decode(fh.read(), where)
    lines = text.split("\n")
    if lines[0].rstrip("\r") != _CSV_MAGIC:
        raise ValueError(f"{where}: not a workbench ensemble file (its first line is "
                         f"{show(lines[0].rstrip())})")
    meta, skip = {}, 1
    for line in lines[1:]:
        if not line.startswith("# "):
            break
        key, _, value = line[2:].partition(": ")
        try:
            meta[key] = json.loads(value)
        except ValueError:
            raise ValueError(f"{where}: line {skip + 1}: bad metadata "
                             f"{show(line.strip())}") from None
        skip += 1
    if text and not text.endswith("\n"):
        raise ValueError(f"{where}: line {len(lines)}: the file ends in the middle of a row "
                         f"(cut off: {show(lines[-1], 60)}); a file written by save() ends "
                         "with a complete row")
    # exact round trip of the floats (pandas 3's default; pandas 2 asks for it)
    kw = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    body = "\n".join(lines[skip:])
    if not body.strip():
        raise ValueError(f"{where}: no header row after the metadata lines")
    try:
        df = pd.read_csv(io.StringIO(body), **kw)
    except pd.errors.ParserError as exc:        # a row with more cells than the header
        import re
        m = re.search(r"Expected (\d+) fields in line (\d+), saw (\d+)", str(exc))
        if m is None:
            raise ValueError(f"{where}: {str(exc).strip()}") from None
        raise ValueError(f"{where}: line {skip + int(m.group(2))}: {m.group(3)} cells, the "
                         f"header has {m.group(1)} (an edited or damaged row)") from None
    return df, meta, skip + 2


def _text_columns(spec) -> set:
    """Columns that hold text: status, message, case, and controller values given as text."""
    out = {"status", "message", "case"}
    if not isinstance(spec, dict):
        return out
    for k, vals in (spec.get("gains") or {}).items():
        if any(isinstance(v, str) for v in vals):
            out.add(k)
    for case in spec.get("cases") or ():
        out.update(k for k, v in case.items() if isinstance(v, str))
    return out


def _check_rows(df, spec, where: str, at) -> None:
    """One row per run of `spec` (its ``n_runs``), the ``run`` column 0, 1, 2, ... in order."""
    n = spec.get("n_runs") if isinstance(spec, dict) else None
    if isinstance(n, int) and len(df) != n:
        raise ValueError(f"{where}: {len(df)} rows, but its specification has n_runs = {n} "
                         f"(rows deleted, or the file cut off?)")
    if "run" not in df.columns:
        return
    run = df["run"].to_numpy()
    expect = np.arange(len(df))
    if run.dtype.kind not in "iu" or not np.array_equal(run, expect):
        i = int(np.flatnonzero(run != expect)[0]) if run.dtype.kind in "iuf" and \
            np.any(run != expect) else 0
        raise ValueError(f"{where}: {at(i)}: run {show(run[i].item())}, expected {i} (the rows are "
                         "the runs 0, 1, 2, ... in order; a row deleted or moved?)")


def _check_loaded(df, meta, where: str, first_line) -> None:
    """The frame of a results file is complete: a run and a status column, one row per run of
    its specification in run order, a known status in every row, numbers in the numeric
    columns; a ValueError names the file and the line (CSV) or row (Parquet)."""
    from pandas.api.types import is_bool_dtype, is_numeric_dtype

    from .outputs import STATUSES

    def at(i):
        return f"line {first_line + i}" if first_line is not None else f"row {i}"

    import pandas as pd

    for col in ("run", "status"):
        if col not in df.columns:
            raise ValueError(f"{where}: no {col!r} column (found: {show(list(df.columns), 200)});"
                             f" a results file has one row per run with its run index and "
                             "status")
    spec = meta.get("spec")
    text = _text_columns(spec)
    for c in df.columns:
        col = df[c]
        if c in text or is_numeric_dtype(col) or is_bool_dtype(col):
            continue
        bad = pd.to_numeric(col, errors="coerce").isna() & col.notna()
        i = int(np.flatnonzero(bad.to_numpy())[0]) if bad.any() else 0
        raise ValueError(f"{where}: {at(i)}, column {c!r}: {show(col.iloc[i])} is not a "
                         "number")
    _check_rows(df, spec, where, at)
    status = df["status"]
    ok = status.isin(STATUSES).to_numpy()
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise ValueError(f"{where}: {at(i)}: status {show(status.iloc[i])} is not one of "
                         f"{', '.join(STATUSES)} (the row cut off or edited?)")


def load(path):
    """A results frame from a file written by :func:`save` (attributes restored).

    The file is checked to be complete and unedited where it matters (one clear ValueError
    naming the file and the line or column): UTF-8 text, not cut off in the middle of a row,
    one row per run of its specification (``n_runs``) in run order, a ``run`` and a ``status``
    column with a known status in every row, numbers in the numeric columns.
    """
    fmt = _format(path)
    where = os.fspath(path)
    if fmt == "csv":
        df, meta, first_line = _read_csv(path, where)
    else:
        import pyarrow.parquet as pq
        table = pq.read_table(path)
        raw = (table.schema.metadata or {}).get(METADATA_KEY)
        if raw is None:
            raise ValueError(f"{where}: not a workbench ensemble file (no "
                             f"{METADATA_KEY.decode()} metadata)")
        meta = json.loads(raw)
        df = table.to_pandas()
        first_line = None
    for c in ("status", "message", "case"):
        if c in df.columns:
            col = df[c].astype(object)
            df[c] = col.where(col.notna(), "").astype(str)
    _check_loaded(df, meta, where, first_line)
    df.attrs.update(meta)
    return df
