"""The controller protocol: what :func:`workbench.simulate` runs, compiled or in Python.

At every sample k the loop reads the plant, passes the state through the sensors (ideal by
default, :mod:`workbench.simulate.sensors`) and hands the controller the reference r(k) [m] and
the **measurement vector** ``meas``, a float array in this order:

=====  =========  ======  =================================================
index  name       unit    what
=====  =========  ======  =================================================
``Y``  ``y``      m       slider position, 0 at mid-stroke
``PA`` ``pa``     Pa      chamber A pressure, absolute
``PB`` ``pb``     Pa      chamber B pressure, absolute
``PS`` ``ps``     Pa      supply pressure, absolute
=====  =========  ======  =================================================

The controller returns the valve command u(k) [V]; the loop holds it over the sample. The
valve saturates it to 0-10 V: ``SimulationResult.u`` is the applied (saturated) command, the
controller's raw value is recorded as the internal ``u_raw``.

Compiled controllers
--------------------
A compiled controller runs inside the compiled loop, so a 40 s run costs what the plant
costs. It is an object (usually a subclass of :class:`CompiledController`) with

* ``kernel``: a numba-compiled function ``kernel(cp, cs, r, meas, rec) -> u``. ``cp`` is its
  parameter array (read only), ``cs`` its state array (updated in place), ``rec`` an array it
  writes its internal signals into (one value per name of ``internals``), ``r`` the reference
  [m] and ``meas`` the measurement vector above;
* ``internals``: the names of the recorded signals (a tuple of str, possibly empty);
* ``param_layout()`` and ``state_layout()``: :class:`Layout` declarations of ``cp`` and ``cs``
  (names and sizes); the class attributes ``param_names`` and ``state_names`` are enough when
  every entry is one number;
* ``pack(u0, Ts) -> (cp, cs)``: the arrays for a run starting from the command u0 [V] (the
  operating point's voltage, for a bumpless start) with the sample time Ts [s] (controllers
  with continuous-time gains discretise them here);
* optionally ``param_units`` and ``state_units``: block name -> unit (a string, or for a block
  of several entries a tuple of units or of (entry name, unit) pairs), written beside each
  field of the exported C (:func:`workbench.export.controller_c`).

:func:`check_compiled` validates all of it before a run (a :class:`TypeError` naming what is
missing or wrong), so a malformed controller never reaches compiled code. The built-in
controllers are compiled into a loop that is cached on disk; a user's kernel gets a loop
compiled for it once per process (about 1-2 s on first use; see
:mod:`workbench.simulate.loop`).

A user-defined compiled controller needs no change to the library::

    import numba, numpy as np
    import workbench as wb
    from workbench.controllers.base import Y, PA, PB

    @numba.njit
    def pressure_pd(cp, cs, r, meas, rec):
        e = r - meas[Y]
        dp = meas[PA] - meas[PB]            # [Pa]: the force the slider feels / A
        u = cs[0] + cp[0] * e - cp[1] * dp  # P on position, damping from the pressures
        rec[0] = e
        return u

    class PressurePD(wb.CompiledController):
        kernel = staticmethod(pressure_pd)
        param_names = ("kp", "kdp")
        state_names = ("u0",)
        internals = ("e",)

        def __init__(self, kp, kdp):
            self.kp, self.kdp = kp, kdp

        def pack(self, u0, Ts):
            return np.array([self.kp, self.kdp]), np.array([u0])

Python controllers
------------------
Any other object with ``step(r, meas) -> u`` runs in a Python loop around the same compiled
plant (an optional ``reset(u0)`` or ``reset(u0, Ts)`` is called before the run; ``step`` may
return ``(u, {name: value})`` to record internals). :func:`position_only` adapts a controller or function that takes the
position only (``step(r, y)`` or ``f(r, y)``).
"""
from __future__ import annotations

import inspect
import math
import types
from dataclasses import dataclass

import numpy as np

from ..model.valve import U_CENTRE

__all__ = ["MEAS_NAMES", "MEAS_UNITS", "Y", "PA", "PB", "PS", "N_MEAS", "Layout",
           "CompiledController", "check_compiled", "is_compiled", "position_only",
           "as_measurement", "call_reset", "guard_kernel", "is_builtin_kernel",
           "kernel_index_error"]

#: The measurement vector: names, units, indices.
MEAS_NAMES = ("y", "pa", "pb", "ps")
MEAS_UNITS = ("m", "Pa", "Pa", "Pa")
Y, PA, PB, PS = 0, 1, 2, 3
N_MEAS = len(MEAS_NAMES)


@dataclass(frozen=True)
class Layout:
    """The declared layout of a controller's parameter or state array: named blocks.

    Parameters
    ----------
    blocks : tuple of (str, int)
        Name and length of each block, in array order.

    Examples
    --------
    >>> lay = Layout.of("kp", "ki", w=3)
    >>> lay.size, lay.slice("w")
    (5, slice(2, 5, None))
    >>> lay.unpack([1.0, 2.0, 3.0, 4.0, 5.0])["w"].tolist()
    [3.0, 4.0, 5.0]
    """

    blocks: tuple

    def __post_init__(self):
        seen = set()
        for blk in self.blocks:
            if (not isinstance(blk, tuple) or len(blk) != 2 or not isinstance(blk[0], str)
                    or isinstance(blk[1], bool) or not isinstance(blk[1], (int, np.integer))
                    or blk[1] < 0):
                raise TypeError(f"a layout block must be (name, size >= 0), got {blk!r}")
            if blk[0] in seen:
                raise TypeError(f"layout name {blk[0]!r} appears twice")
            seen.add(blk[0])

    @classmethod
    def of(cls, *names: str, **sized: int) -> "Layout":
        """One entry per name in `names`, then the `sized` blocks."""
        return cls(tuple((n, 1) for n in names) + tuple(sized.items()))

    @property
    def size(self) -> int:
        """Total length [entries]."""
        return int(sum(n for _, n in self.blocks))

    @property
    def names(self) -> tuple:
        return tuple(n for n, _ in self.blocks)

    def slice(self, name: str) -> slice:
        """Where block `name` lies in the array."""
        o = 0
        for n, k in self.blocks:
            if n == name:
                return slice(o, o + k)
            o += k
        raise KeyError(name)

    def unpack(self, arr) -> dict:
        """The blocks of `arr` by name (a float for one-entry blocks, else an array copy)."""
        arr = np.asarray(arr, dtype=float)
        out, o = {}, 0
        for n, k in self.blocks:
            out[n] = float(arr[o]) if k == 1 else arr[o:o + k].copy()
            o += k
        return out


def _finite(name: str, value, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number [{unit}], got "
                        f"{type(value).__name__}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite [{unit}], got {v!r}")
    return v


def as_measurement(meas) -> np.ndarray:
    """A measurement vector as a float array of length :data:`N_MEAS`. A single number is
    taken as the position, with the pressures unknown (nan): enough for position-only
    controllers called by hand.

    Examples
    --------
    >>> as_measurement(0.01).tolist()
    [0.01, nan, nan, nan]
    """
    if np.ndim(meas) == 0:
        out = np.full(N_MEAS, np.nan)
        out[Y] = float(meas)
        return out
    out = np.asarray(meas, dtype=float)
    if out.shape != (N_MEAS,):
        raise ValueError(f"meas must be a measurement vector [{', '.join(MEAS_NAMES)}] of shape "
                         f"({N_MEAS},), got shape {out.shape}")
    return out


class CompiledController:
    """Base of controllers that run inside the compiled loop (see the module's protocol).

    Subclasses set ``kernel`` (a ``staticmethod`` of a numba-compiled step), ``internals``,
    ``param_names``/``state_names`` (or override :meth:`param_layout`/:meth:`state_layout`)
    and implement :meth:`pack`. The base class gives them a Python interface running the same
    kernel (:meth:`reset`, :meth:`step`), a description (:attr:`settings`) and named views of
    their arrays (:meth:`unpack_state`).
    """

    kernel = None
    internals: tuple = ()
    param_names: tuple = ()
    state_names: tuple = ()
    #: Units of the blocks of ``cp`` and ``cs`` by name (module notes), for the exported C.
    param_units: dict = {}
    state_units: dict = {}

    def param_layout(self) -> Layout:
        """The layout of ``cp`` (default: one entry per name in ``param_names``)."""
        return Layout.of(*self.param_names)

    def state_layout(self) -> Layout:
        """The layout of ``cs`` (default: one entry per name in ``state_names``)."""
        return Layout.of(*self.state_names)

    def pack(self, u0: float, Ts: float):
        """(cp, cs) float arrays for a run starting from the command u0 [V] at the sample
        time Ts [s]."""
        raise NotImplementedError(f"{type(self).__name__} must implement pack(u0, Ts)")

    @property
    def settings(self) -> dict:
        """JSON-able description saved with results (default: the type and the parameter
        array by name, packed for Ts = 1 ms)."""
        cp, _ = self.pack(U_CENTRE, 1e-3)
        out = dict(type=type(self).__name__)
        for k, v in self.param_layout().unpack(cp).items():
            out[k] = v.tolist() if isinstance(v, np.ndarray) else v
        return out

    def unpack_state(self, cs) -> dict:
        """The named blocks of a state array ``cs``."""
        return self.state_layout().unpack(cs)

    # Python interface: the same kernel on the controller's own arrays
    def reset(self, u0: float = U_CENTRE, Ts: float = 1e-3) -> None:
        """Start over from the command u0 [V] at the sample time Ts [s] (for :meth:`step`
        called by hand)."""
        self._kernel, self._cp, self._cs, names = check_compiled(self, float(u0), float(Ts))
        self._rec = np.zeros(len(names))

    def step(self, r: float, meas) -> float:
        """One sample by hand: reference r [m] and the measurement vector (or a position [m])
        -> command u [V], unsaturated.

        Raises
        ------
        ValueError
            A reference or measurement that is not finite (a pressure left unknown, nan, is
            allowed: a position alone is given so), naming it; or a command or recorded
            internal that is not finite when pressures were left unknown (the controller
            uses them), or a command that is not finite (its state broke down). The compiled
            loop does not check: this is the hand interface.
        """
        r = _finite("r", r, "m")
        m = as_measurement(meas)
        for i, (nm, unit) in enumerate(zip(MEAS_NAMES, MEAS_UNITS)):
            if not math.isfinite(m[i]) and (i == Y or not math.isnan(m[i])):
                raise ValueError(f"meas[{nm}] must be finite [{unit}], got {float(m[i])!r}")
        if getattr(self, "_cp", None) is None:
            self.reset()
        before = self._cs.copy()
        try:
            u = float(self._kernel(self._cp, self._cs, r, m, self._rec))
        except IndexError as exc:       # a user's kernel, bounds-checked (guard_kernel)
            raise kernel_index_error(type(self).__name__, exc, self._cp, self._cs,
                                     self._rec) from None
        unknown = [nm for i, nm in enumerate(MEAS_NAMES) if math.isnan(m[i])]
        broken = not math.isfinite(u) or (unknown and not np.all(np.isfinite(self._rec)))
        if broken:
            self._cs[:] = before                  # the refused sample leaves no trace
            name = type(self).__name__
            if unknown:
                raise ValueError(f"{name}.step uses the measurements left unknown (nan: "
                                 f"{', '.join(unknown)}): pass meas as the vector "
                                 f"[{', '.join(MEAS_NAMES)}]")
            raise ValueError(f"{name}.step: the command is {u!r}: its state is no longer "
                             "finite (reset() starts it over)")
        return u

    @property
    def last(self) -> dict:
        """The internals written by the last :meth:`step`, by name."""
        rec = getattr(self, "_rec", None)
        return {} if rec is None else dict(zip(self.internals, rec.tolist()))

    @property
    def state(self) -> dict:
        """The current state array of the Python interface, by name."""
        if getattr(self, "_cs", None) is None:
            self.reset()
        return self.unpack_state(self._cs)


def is_compiled(controller) -> bool:
    """True if `controller` means to follow the compiled protocol (it has a ``kernel``)."""
    return getattr(controller, "kernel", None) is not None


def _array(what, arr, size, ctrl):
    if not isinstance(arr, np.ndarray):
        raise TypeError(f"{ctrl}.pack() must return numpy arrays, got {type(arr).__name__} "
                        f"for {what}")
    if arr.dtype != np.float64 or arr.ndim != 1:
        raise TypeError(f"{ctrl}.pack() must return 1-D float64 arrays, got {what} of dtype "
                        f"{arr.dtype} and shape {arr.shape}")
    if arr.size != size:
        raise TypeError(f"{ctrl}: {what} has {arr.size} entries but its layout declares "
                        f"{size}")
    return np.ascontiguousarray(arr)


# ------------------------------------------------------------------------------ user kernels
def is_builtin_kernel(kernel) -> bool:
    """True for a kernel defined in the package and cached on disk (trusted: it runs as
    compiled, without bounds checks)."""
    py = getattr(kernel, "py_func", None)
    cache = getattr(kernel, "_cache", None)
    return (py is not None and str(getattr(py, "__module__", "")).startswith("workbench.")
            and type(cache).__name__ != "NullCache")


def _is_dispatcher(obj) -> bool:
    return callable(getattr(obj, "py_func", None)) and hasattr(obj, "targetoptions") \
        and hasattr(obj, "compile")


def _names(code) -> set:
    """Global names a code object (and the code objects nested in it) refers to."""
    out = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            out |= _names(c)
    return out


def _bounds_checked(disp, memo: dict):
    """A copy of the numba dispatcher `disp` compiled with ``boundscheck=True``, its user
    (non-package) jitted helpers, reached as globals or closure cells, replaced the same way."""
    hit = memo.get(id(disp))
    if hit is not None:
        return hit[1]
    py = disp.py_func
    glob = dict(py.__globals__)
    for name in _names(py.__code__):
        obj = glob.get(name)
        if _is_dispatcher(obj) and not is_builtin_kernel(obj):
            glob[name] = _bounds_checked(obj, memo)
    cells = py.__closure__
    if cells:
        cells = tuple(types.CellType(_bounds_checked(c.cell_contents, memo))
                      if _is_dispatcher(c.cell_contents)
                      and not is_builtin_kernel(c.cell_contents) else c for c in cells)
    fn = types.FunctionType(py.__code__, glob, py.__name__, py.__defaults__, cells)
    fn.__qualname__, fn.__module__ = py.__qualname__, py.__module__
    opts = {k: v for k, v in disp.targetoptions.items()
            if k not in ("cache", "boundscheck", "nopython")}
    import numba
    checked = numba.njit(boundscheck=True, cache=False, **opts)(fn)
    memo[id(disp)] = (disp, checked)            # keep disp alive: its id stays unique
    return checked


#: id(user kernel) -> (kernel, its guarded copy): each user kernel is guarded once per process.
_GUARDED: dict = {}


def _loop_signature():
    from numba import types as nt
    arr = nt.float64[::1]
    return (arr, arr, nt.float64, arr, arr)


def guard_kernel(kernel, name: str):
    """The kernel the loop runs for a compiled controller named `name`: a package kernel as it
    is; a user's kernel recompiled with bounds checks on every array access (its own jitted
    helpers too) and compiled once for the loop's argument types, so that a kernel that
    indexes outside ``cp``, ``cs``, ``meas`` or ``rec`` raises instead of writing into memory
    it does not own, and one that does not type-check or does not return a number is a
    :class:`TypeError` naming it (never numba's message from inside the loop).

    Helpers reached as attributes of a module (``mymod.helper(...)``) are not re-checked;
    call them by name.
    """
    if is_builtin_kernel(kernel):
        return kernel
    hit = _GUARDED.get(id(kernel))
    if hit is not None:
        return hit[1]
    from numba.core import errors as nerr
    from numba.core import types as nt
    checked = _bounds_checked(kernel, {})
    sig = _loop_signature()
    try:
        checked.compile(sig)
    except (nerr.TypingError, nerr.UnsupportedError, nerr.NumbaError) as exc:
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        lines = [ln for ln in lines if not ln.startswith("Failed in ")] or lines
        where = next((ln for ln in lines if ln.startswith("File ")), "")
        head = lines[0] if lines else type(exc).__name__
        raise TypeError(f"{name}.kernel does not compile for the loop's arguments (cp, cs, "
                        f"meas, rec: 1-D float64 arrays; r: float): {head}"
                        f"{' (' + where + ')' if where else ''}") from None
    ret = checked.overloads[sig].signature.return_type
    if isinstance(ret, nt.Boolean) or not isinstance(ret, (nt.Float, nt.Integer)):
        raise TypeError(f"{name}.kernel must return the valve command u [V] as a number, "
                        f"returns {ret}")
    _GUARDED[id(kernel)] = (kernel, checked)
    return checked


def kernel_index_error(name: str, exc: IndexError, cp, cs, rec) -> TypeError:
    """The TypeError of a user's kernel that indexed outside its arrays (`exc`, raised by
    its bounds checks), naming the arrays' sizes."""
    return TypeError(f"{name}.kernel indexed outside its arrays ({exc}): cp has {cp.size} "
                     f"entries (its param_layout), cs {cs.size} (its state_layout), rec "
                     f"{rec.size} (one per name in internals), meas {N_MEAS}; declare every "
                     "entry the kernel reads or writes")


def check_compiled(controller, u0: float, Ts: float):
    """Validate a compiled controller against the protocol and pack it for a run.

    Returns
    -------
    (kernel, cp, cs, internals)
        The kernel to run (:func:`guard_kernel`: a user's with bounds checks), the parameter
        and state arrays, the names of the recorded internals.

    Raises
    ------
    TypeError
        Naming what is missing or inconsistent (nothing reaches compiled code before this
        check passes).
    """
    name = type(controller).__name__
    kernel = getattr(controller, "kernel", None)
    py = getattr(kernel, "py_func", None)
    if not (callable(kernel) and callable(py) and hasattr(kernel, "compile")):
        raise TypeError(f"{name}.kernel must be a numba-compiled function "
                        "kernel(cp, cs, r, meas, rec) -> u (decorate it with numba.njit), got "
                        f"{type(kernel).__name__}")
    try:
        n_args = len(inspect.signature(py).parameters)
    except (TypeError, ValueError):
        n_args = -1
    if n_args != 5:
        raise TypeError(f"{name}.kernel must take 5 arguments (cp, cs, r, meas, rec), "
                        f"takes {n_args}")
    for attr in ("pack", "param_layout", "state_layout"):
        if not callable(getattr(controller, attr, None)):
            raise TypeError(f"{name} follows the compiled protocol (it has a kernel) but has "
                            f"no {attr}() method")
    internals = getattr(controller, "internals", None)
    if not isinstance(internals, tuple) or not all(isinstance(s, str) for s in internals):
        raise TypeError(f"{name}.internals must be a tuple of str, got {internals!r}")
    if len(set(internals)) != len(internals):
        raise TypeError(f"{name}.internals has a repeated name: {internals}")
    lay_p, lay_s = controller.param_layout(), controller.state_layout()
    for what, lay in (("param_layout()", lay_p), ("state_layout()", lay_s)):
        if not isinstance(lay, Layout):
            raise TypeError(f"{name}.{what} must return a Layout, got {type(lay).__name__}")
    out = controller.pack(u0, Ts)
    if not (isinstance(out, tuple) and len(out) == 2):
        raise TypeError(f"{name}.pack(u0, Ts) must return (cp, cs), got {type(out).__name__}")
    cp = _array("cp", out[0], lay_p.size, name)
    cs = _array("cs", out[1], lay_s.size, name).copy()
    if not np.all(np.isfinite(cp)):
        raise ValueError(f"{name}: the parameter array cp is not finite: {cp.tolist()[:8]}")
    return guard_kernel(kernel, name), cp, cs, internals


def call_reset(controller, u0: float, Ts: float) -> None:
    """Call a Python controller's ``reset(u0, Ts)`` or ``reset(u0)``, if it has one."""
    reset = getattr(controller, "reset", None)
    if not callable(reset):
        return
    try:
        params = inspect.signature(reset).parameters.values()
        takes_ts = sum(p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) for p in params) >= 2 \
            or any(p.kind == p.VAR_POSITIONAL for p in params)
    except (TypeError, ValueError):
        takes_ts = False
    if takes_ts:
        reset(u0, Ts)
    else:
        reset(u0)


class _PositionOnly:
    """Adapter: a position-only controller seen through the measurement interface."""

    def __init__(self, inner):
        self.inner = inner
        self._call = inner.step if hasattr(inner, "step") else inner

    def reset(self, u0: float = U_CENTRE, Ts: float = 1e-3) -> None:
        call_reset(self.inner, u0, Ts)

    def step(self, r, meas):
        return self._call(r, float(meas[Y]))

    @property
    def settings(self) -> dict:
        inner = getattr(self.inner, "settings",
                        {"type": getattr(self.inner, "__name__", type(self.inner).__name__)})
        return dict(type="position_only", controller=inner)

    def __repr__(self):
        return f"position_only({self.inner!r})"


def position_only(controller):
    """Wrap a controller with ``step(r, y) -> u``, or a function ``f(r, y) -> u``, so that it
    takes the measurement vector (it sees the measured position ``meas[Y]`` only).

    Examples
    --------
    >>> import workbench as wb
    >>> ctrl = position_only(lambda r, y: 5.0 + 200.0 * (r - y))
    >>> res = wb.simulate(wb.Plant(), ctrl, wb.reference.step(0.01), 0.2)
    >>> round(float(res.y[-1]) * 1e3, 1)       # [mm], on its way to 10 mm
    7.9
    """
    if not (callable(controller) or callable(getattr(controller, "step", None))):
        raise TypeError(f"position_only needs a controller with step(r, y) or a function "
                        f"f(r, y), got {type(controller).__name__}")
    return _PositionOnly(controller)
