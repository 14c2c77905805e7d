"""The result of a closed-loop run, and its CSV form.

The CSV columns carry their units in their names, as the ensemble files do: ``t_s``, ``r_m``,
``y_m``, ``v_m_s``, ``pa_Pa``, ``pb_Pa`` (further states likewise, e.g. ``Ta_K``), ``u_V``,
``mode``, ``events``, the measurements ``meas_y_m``, ... and the controller's internals with
the units it declares (``e_m``, ``du_V``, ``u_raw_V``; a name without a declared unit stays
bare). A ``# columns:`` line maps every column to its signal and unit (JSON), so
:func:`read_csv` gives the signals back by name; files written before the units were in the
names (columns ``t, r, y, v, pa, pb, u, ...``) are read as well.

Examples
--------
>>> import workbench as wb
>>> res = wb.simulate(wb.Plant(), wb.IncrementalPID.table4(), wb.reference.step(0.01), 0.01)
>>> res.state_names, res.state_units
(('y', 'v', 'pa', 'pb'), ('m', 'm/s', 'Pa', 'Pa'))
>>> list(res.columns())
['t_s', 'r_m', 'y_m', 'v_m_s', 'pa_Pa', 'pb_Pa', 'u_V', 'mode', 'events', 'e_m', 'du_V', 'u_raw_V']
"""
from __future__ import annotations

import json
import math

import numpy as np

from .._checks import show
from .._io import atomic_open
from ..controllers.base import MEAS_NAMES, MEAS_UNITS
from ..model.plant import MODE_NAMES, STATE_NAMES
from ..model.compiled import BASE

__all__ = ["SimulationResult", "read_csv", "state_keys", "column_name"]

#: Rows written per block when a CSV is streamed.
_BLOCK = 20000
_BASE_UNITS = BASE.model.STATE_UNITS


def state_keys(names) -> tuple:
    """Identifiers of the states in results and CSV columns: the state names, with the two
    chamber pressures ``Pa``, ``Pb`` written ``pa``, ``pb`` (``res.pa``)."""
    return tuple(n.lower() if n in ("Pa", "Pb") else n for n in names)



def column_name(name: str, unit: str | None) -> str:
    """The CSV column of signal `name` in `unit`: ``name_unit`` with the unit written as an
    identifier (``m/s`` -> ``m_s``, ``m s^2`` -> ``m_s2``, ``%`` -> ``pct``); a dimensionless
    or unknown unit (``-``, ``""``, None) adds nothing.

    Examples
    --------
    >>> column_name("v", "m/s"), column_name("pa", "Pa"), column_name("mode", "-")
    ('v_m_s', 'pa_Pa', 'mode')
    """
    if not unit or unit == "-":
        return name
    text = unit.replace("%", "pct").replace("^", "")
    for ch in "/ *()":
        text = text.replace(ch, "_")
    text = "_".join(part for part in text.split("_") if part)
    return f"{name}_{text}"


class SimulationResult:
    """Every signal of a closed-loop run, one value per recorded sample.

    Attributes
    ----------
    t : ndarray
        Sample times [s].
    r : ndarray
        Reference [m].
    x : ndarray, shape (n, nx)
        The state [y [m], v [m/s], pa [Pa], pb [Pa], ...] at each sample (``state_names``).
    state_names, state_units : tuple of str
        The states' names, the same as their attributes (``res.pa``; the model's ``Pa`` and
        ``Pb`` written in lower case), and their units.
    y, v, pa, pb : ndarray
        Position [m], velocity [m/s] and absolute chamber pressures [Pa] (columns of ``x``);
        any further state by its key as an attribute too (:meth:`state`).
    u : ndarray
        The valve command applied over [t_k, t_(k+1)) [V], saturated to the valve's 0-10 V
        (the controller's raw command is the internal ``u_raw``).
    mode : ndarray of int
        Friction mode code at t_k (names in ``mode_names``).
    events : ndarray of int
        Friction-mode switches located inside [t_k, t_(k+1)) (micro stick-slip inside the zero
        band shows here even when the sampled mode does not change); with ``record_every`` N,
        the switches of the N samples a row stands for.
    internals : dict of ndarray
        The controller's internal signals per sample (e.g. ``e``, ``du``, ``u_raw``).
    internal_units : dict of str
        The units of the internals the controller declares (``internals_units``).
    meas : ndarray, shape (n, 4), or None
        What the controller measured [y m, Pa, Pb, Ps Pa] (``MEAS_NAMES``), when the sensors
        were not ideal; None with ideal sensors (the measurement was the true state).
    meta : dict
        Parameters, controller, sensors and reference settings, Ts, nsub, version.
    """

    def __init__(self, t, r, x=None, u=None, mode=None, events=None, internals=None,
                 meta=None, *, state_names=STATE_NAMES, state_units=None, meas=None,
                 mode_names=MODE_NAMES, y=None, v=None, pa=None, pb=None,
                 internal_units=None):
        self.t = np.asarray(t, dtype=float)
        self.r = np.asarray(r, dtype=float)
        if x is None:
            if any(c is None for c in (y, v, pa, pb)):
                raise TypeError("SimulationResult needs x or all of y, v, pa, pb")
            x = np.column_stack([np.asarray(c, dtype=float) for c in (y, v, pa, pb)])
        self.x = np.asarray(x, dtype=float)
        self.state_names = state_keys(state_names)
        self.state_units = tuple(state_units) if state_units is not None else \
            _BASE_UNITS[:len(self.state_names)]
        self.state_keys = self.state_names           # the attribute names (kept: an alias)
        if self.x.ndim != 2 or self.x.shape[1] != len(self.state_names):
            raise ValueError(f"x must have one column per state {self.state_names}, got shape "
                             f"{self.x.shape}")
        self.u = np.asarray(u, dtype=float)
        self.mode = np.asarray(mode, dtype=np.int64)
        self.events = None if events is None else np.asarray(events, dtype=np.int64)
        self.internals = dict(internals or {})
        self.internal_units = {k: str(v) for k, v in dict(internal_units or {}).items()}
        self.meta = dict(meta or {})
        self.meas = None if meas is None else np.asarray(meas, dtype=float)
        self.mode_names = tuple(mode_names)

    def __repr__(self):
        return (f"SimulationResult({self.t.size} samples, t = {self.t[0]:g}..{self.t[-1]:g} s, "
                f"states {', '.join(self.state_names)})")

    def __getattr__(self, name):
        keys = self.__dict__.get("state_names", ())
        if name in keys:
            return self.__dict__["x"][:, keys.index(name)]
        hint = ""
        if state_keys((name,))[0] in keys:
            hint = f" (the states are {', '.join(keys)}: res.{state_keys((name,))[0]})"
        raise AttributeError(f"'SimulationResult' object has no attribute {name!r}{hint}")

    def state(self, name: str) -> np.ndarray:
        """The state column `name` (``"pa"``, or the model's name ``"Pa"``)."""
        key = state_keys((name,))[0]
        if key in self.state_names:
            return self.x[:, self.state_names.index(key)]
        raise KeyError(f"no state {name!r}; the states are {', '.join(self.state_names)}")

    @property
    def e(self) -> np.ndarray:
        """Tracking error r - y [m]."""
        return self.r - self.y

    @property
    def z(self) -> np.ndarray:
        """The measured position [m] (the true one with an ideal position sensor)."""
        return self.y if self.meas is None else self.meas[:, 0]

    @property
    def Ts(self) -> float:
        """Sample time of the rows [s]."""
        return float(self.t[1] - self.t[0]) if self.t.size > 1 else float(self.meta.get("Ts",
                                                                                        1e-3))

    def mode_name(self, k: int) -> str:
        """Friction mode name at sample k."""
        return self.mode_names[int(self.mode[k])]

    def _signals(self):
        """(signal, unit, values) of every recorded signal, in the CSV's order."""
        out = [("t", "s", self.t), ("r", "m", self.r)]
        out += [(k, u, self.x[:, i]) for i, (k, u) in enumerate(zip(self.state_names,
                                                                    self.state_units))]
        out += [("u", "V", self.u), ("mode", "-", self.mode)]
        if self.events is not None:
            out.append(("events", "-", self.events))
        if self.meas is not None:
            out += [(f"meas_{nm}", u, self.meas[:, i])
                    for i, (nm, u) in enumerate(zip(MEAS_NAMES, MEAS_UNITS))]
        for k, val in self.internals.items():
            out.append((k, self.internal_units.get(k, "V" if k == "u_raw" else None), val))
        return out

    def _column_map(self) -> dict:
        """CSV column -> (signal, unit), in order (:func:`column_name`; unique)."""
        out = {}
        for name, unit, _ in self._signals():
            col = column_name(name, unit)
            while col in out:                 # an internal named like a signal: kept apart
                col = f"internal_{col}"
            out[col] = (name, unit or "")
        return out

    def columns(self) -> dict:
        """Every signal by its CSV column name, units included (as :meth:`to_csv` writes
        them: ``t_s``, ``y_m``, ``pa_Pa``, ``u_V``, ``e_m``, ...)."""
        return dict(zip(self._column_map(), (v for _, _, v in self._signals())))

    def _write(self, fh) -> None:
        cols = self.columns()
        fh.write("# workbench simulation\n")
        fh.write("# meta: " + json.dumps(self.meta, sort_keys=True) + "\n")
        fh.write("# states: " + ", ".join(f"{n} [{u}]" for n, u in zip(self.state_names,
                                                                       self.state_units))
                 + "\n")
        fh.write("# mode: " + ", ".join(f"{i}={n}" for i, n in enumerate(self.mode_names))
                 + "\n")
        fh.write("# columns: " + json.dumps(self._column_map()) + "\n")
        fh.write(",".join(cols) + "\n")
        arrays = [np.asarray(c) for c in cols.values()]
        n = self.t.size
        for a in range(0, n, _BLOCK):
            b = min(n, a + _BLOCK)
            data = np.column_stack([c[a:b].astype(float) for c in arrays])
            np.savetxt(fh, data, delimiter=",", fmt="%.10g")

    def to_csv(self, path) -> None:
        """Write the run as CSV; ``#`` header lines hold the metadata (JSON), the state names
        and the units.

        The file is streamed block by block to a temporary name and renamed, so writing does
        not double the run's memory and an existing file is replaced only by a complete one."""
        with atomic_open(path) as fh:
            self._write(fh)

    def to_csv_text(self) -> str:
        """The CSV text of :meth:`to_csv`."""
        import io
        buf = io.StringIO()
        self._write(buf)
        return buf.getvalue()

    def plot(self, ax=None):
        """Position and reference [mm] against time [s]; returns the matplotlib Axes.

        With ``ax=None`` a new figure with four panels (position, command, pressures, mode) is
        made and the array of Axes returned."""
        from ..plotting import plot_run
        return plot_run(self, ax=ax)


def read_csv(path) -> SimulationResult:
    """Load a CSV written by :meth:`SimulationResult.to_csv`.

    Raises
    ------
    ValueError
        The file is not a workbench simulation CSV (empty, no header, binary, missing
        columns, rows of the wrong length), naming the file and the problem.
    """
    try:
        with open(path, encoding="utf-8") as fh:
            lines = fh.readlines()
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text (UTF-8) file; expected a workbench simulation "
                         "CSV") from None
    meta, names, units, colmap = {}, None, None, None
    body = []
    for ln in lines:
        if ln.startswith("# meta: "):
            try:
                meta = json.loads(ln[len("# meta: "):])
            except ValueError:
                raise ValueError(f"{path}: the '# meta:' line is not valid JSON") from None
        elif ln.startswith("# columns: "):
            try:
                colmap = json.loads(ln[len("# columns: "):])
            except ValueError:
                raise ValueError(f"{path}: the '# columns:' line is not valid JSON") from None
        elif ln.startswith("# states: "):
            entries = [s.strip() for s in ln[len("# states: "):].split(",")]
            names = tuple(s.split(" [")[0] for s in entries)
            units = tuple(s.split(" [")[1].rstrip("]") if " [" in s else "" for s in entries)
        elif not ln.startswith("#") and ln.strip():
            body.append(ln)
    if not body:
        raise ValueError(f"{path}: no header line; expected a workbench simulation CSV")
    header = body[0].strip().split(",")
    if len(body) < 2:
        raise ValueError(f"{path}: header only, no data rows")
    try:
        data = np.loadtxt(body[1:], delimiter=",", ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: malformed data rows ({show(str(exc), 120)})") from None
    if data.shape[1] != len(header):
        raise ValueError(f"{path}: {len(header)} column names but {data.shape[1]} values per "
                         "row")
    internal_units = {}
    if colmap is not None:                 # units in the names: back to the signal names
        try:
            signals = [colmap[c][0] for c in header]
        except (KeyError, TypeError, IndexError):
            raise ValueError(f"{path}: the '# columns:' line does not describe the header's "
                             "columns") from None
        internal_units = {colmap[c][0]: colmap[c][1] for c in header if colmap[c][1]}
        header = signals
    cols = {n: data[:, i] for i, n in enumerate(header)}
    names = names or STATE_NAMES
    keys = state_keys(names)
    missing = [b for b in ("t", "r", *keys, "u", "mode") if b not in cols]
    if missing:
        raise ValueError(f"{path}: missing column(s) {missing}")
    x = np.column_stack([cols.pop(k) for k in keys])
    t, r, u = cols.pop("t"), cols.pop("r"), cols.pop("u")
    mode = cols.pop("mode").astype(int)
    ev = cols.pop("events", None)
    meas = None
    if all(f"meas_{n}" in cols for n in MEAS_NAMES):
        meas = np.column_stack([cols.pop(f"meas_{n}") for n in MEAS_NAMES])
    if not all(math.isfinite(v) for v in (t[0], t[-1])):
        raise ValueError(f"{path}: the time column is not finite")
    return SimulationResult(t, r, x, u, mode, None if ev is None else ev.astype(int),
                            internals=cols, meta=meta, state_names=names, state_units=units,
                            meas=meas, internal_units={k: v for k, v in internal_units.items()
                                                       if k in cols})
