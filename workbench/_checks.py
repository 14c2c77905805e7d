"""Input checks shared by the whole library: one rule, one message style.

The rule: a *number* is a real number, a Python ``int``/``float`` or a numpy integer or
floating scalar (``np.float32(0.5)``, ``np.int64(3)``). Strings, bools, complex numbers, None
and arrays are not numbers, even when ``float()`` would accept them (``"8"``, ``True``). A value
of the wrong kind is a :class:`TypeError`, a number out of range a :class:`ValueError`, and
both name the argument, the expected unit and the value::

    kp must be a number [V/m], got str '8'
    Ts must be > 0 s, got -0.001

Long values are cut in messages (:func:`show`), so a 10 MB cell never becomes a 10 MB line.

Examples
--------
>>> number("Ts", 1e-3, "s", positive=True)
0.001
>>> number("Ts", 0.0, "s", positive=True)
Traceback (most recent call last):
...
ValueError: Ts must be > 0 s, got 0.0
>>> integer("nsub", 3, minimum=1)
3
>>> choice("side", "forward", ("forward", "reverse"))
'forward'
"""
from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["is_number", "number", "integer", "fraction", "choice", "flag", "series", "show",
           "in_range", "unit_label", "unit_after", "keywords_of", "callable_name"]

#: Longest repr of a value quoted in an error message [characters].
MAX_SHOW = 60


def show(value, limit: int = MAX_SHOW) -> str:
    """``repr(value)`` cut to `limit` characters (with the length when cut).

    Examples
    --------
    >>> show("x" * 1000)
    "'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx... (1002 characters)"
    """
    try:
        text = repr(value)
    except Exception:                  # a broken __repr__ must not hide the real error
        text = f"<{type(value).__name__}>"
    if len(text) <= limit:
        return text
    return f"{text[:limit - 2]}... ({len(text)} characters)"


def _kind(value) -> str:
    """Type name and a short repr, for 'got ...' in type errors."""
    if value is None:
        return "None"
    return f"{type(value).__name__} {show(value)}"


def unit_label(unit: str) -> str:
    """A unit after a noun ("a number [m]"); a dimensionless one ("-") said in words.

    Examples
    --------
    >>> "C must be a number" + unit_label("-"), "mass must be a number" + unit_label("kg")
    ('C must be a number (dimensionless)', 'mass must be a number [kg]')
    """
    if not unit:
        return ""
    return " (dimensionless)" if unit == "-" else f" [{unit}]"


_unit = unit_label


def unit_after(unit: str) -> str:
    """A unit after a number ("<= 1 kg"): nothing for a dimensionless quantity ("-").

    Examples
    --------
    >>> "C must be <= 1" + unit_after("-"), "mass must be > 0" + unit_after("kg")
    ('C must be <= 1', 'mass must be > 0 kg')
    """
    return f" {unit}" if unit and unit != "-" else ""


def is_number(value) -> bool:
    """True for a real number: int, float or numpy integer/floating scalar, not bool or str."""
    if isinstance(value, (bool, np.bool_)):
        return False
    return isinstance(value, (numbers.Integral, numbers.Real, np.integer, np.floating)) \
        and not isinstance(value, (complex, np.complexfloating))


def number(name: str, value, unit: str = "", *, positive: bool = False,
           nonneg: bool = False, lo: float | None = None, hi: float | None = None,
           finite: bool = True) -> float:
    """`value` as a float, checked.

    Parameters
    ----------
    name : str
        Argument name for the message.
    value : object
        The value to check.
    unit : str
        Its unit, quoted in the message (e.g. ``"s"``).
    positive, nonneg : bool
        Require ``> 0`` / ``>= 0``.
    lo, hi : float, optional
        Inclusive bounds.
    finite : bool
        Reject nan and inf (default True).

    Raises
    ------
    TypeError
        Not a real number (see the module's rule).
    ValueError
        Not finite or out of range.
    """
    if not is_number(value):
        raise TypeError(f"{name} must be a number{_unit(unit)}, got {_kind(value)}")
    try:
        value = float(value)
    except OverflowError:           # an int beyond the float range (10**400)
        raise ValueError(f"{name} must be finite{_unit(unit)}, got {show(value)}") from None
    u = unit_after(unit)
    if finite and not math.isfinite(value):
        raise ValueError(f"{name} must be finite{_unit(unit)}, got {value}")
    if positive and not value > 0:
        raise ValueError(f"{name} must be > 0{u}, got {value}")
    if nonneg and not value >= 0:
        raise ValueError(f"{name} must be >= 0{u}, got {value}")
    if lo is not None and hi is not None and not lo <= value <= hi:
        raise ValueError(f"{name} must be in [{lo:g}, {hi:g}]{u}, got {value}")
    if lo is not None and not value >= lo:
        raise ValueError(f"{name} must be >= {lo:g}{u}, got {value}")
    if hi is not None and not value <= hi:
        raise ValueError(f"{name} must be <= {hi:g}{u}, got {value}")
    return value


def in_range(name: str, value, lo: float, hi: float, unit: str = "", *,
             lo_open: bool = False, hi_open: bool = False) -> float:
    """A number in the interval from `lo` to `hi` (ends closed unless `lo_open`/`hi_open`).

    Examples
    --------
    >>> in_range("momentum", 1.0, 0.0, 1.0, hi_open=True)
    Traceback (most recent call last):
    ...
    ValueError: momentum must be in [0, 1), got 1.0
    """
    value = number(name, value, unit)
    ok_lo = value > lo if lo_open else value >= lo
    ok_hi = value < hi if hi_open else value <= hi
    if not (ok_lo and ok_hi):
        u = unit_after(unit)
        raise ValueError(f"{name} must be in {'(' if lo_open else '['}{lo:g}, {hi:g}"
                         f"{')' if hi_open else ']'}{u}, got {value}")
    return value


def fraction(name: str, value, *, open_low: bool = True) -> float:
    """A number in (0, 1] (or [0, 1] with ``open_low=False``).

    Examples
    --------
    >>> fraction("ss_fraction", 0.2)
    0.2
    """
    return in_range(name, value, 0.0, 1.0, lo_open=open_low)


def integer(name: str, value, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """An integer (Python or numpy; not bool, not a float even if whole).

    Examples
    --------
    >>> integer("nsub", 0, minimum=1)
    Traceback (most recent call last):
    ...
    ValueError: nsub must be an integer >= 1, got 0
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Integral,
                                                                     np.integer)):
        raise TypeError(f"{name} must be an integer, got {_kind(value)}")
    value = int(value)
    if minimum is not None and maximum is not None and not minimum <= value <= maximum:
        raise ValueError(f"{name} must be an integer in [{minimum}, {maximum}], got {value}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise ValueError(f"{name} must be an integer <= {maximum}, got {value}")
    return value


def flag(name: str, value) -> bool:
    """A bool (Python or numpy).

    Examples
    --------
    >>> flag("lag", 1)
    Traceback (most recent call last):
    ...
    TypeError: lag must be True or False, got int 1
    """
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {_kind(value)}")
    return bool(value)


def choice(name: str, value, options) -> str:
    """One of `options` (compared with ``==``); the message lists them.

    Examples
    --------
    >>> choice("feed", "raw", ("measured", "kf"))
    Traceback (most recent call last):
    ...
    ValueError: feed must be one of 'measured', 'kf', got 'raw'
    """
    options = tuple(options)
    try:
        ok = value in options
    except TypeError:               # unhashable or odd types
        ok = False
    if not ok:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, options))}, "
                         f"got {show(value)}")
    return value


def series(name: str, value, unit: str = "", *, length: int | None = None,
           min_length: int = 1, finite: bool = True) -> np.ndarray:
    """A 1-D float array (a copy-free view where possible), checked.

    Parameters
    ----------
    name, unit : str
        For the message.
    value : array_like
        Numbers; strings, bools and complex values are rejected.
    length : int, optional
        Required length.
    min_length : int
        Shortest allowed length.
    finite : bool
        Reject nan and inf, naming the first bad index.

    Examples
    --------
    >>> series("r", [0.0, 1.0]).tolist()
    [0.0, 1.0]
    >>> series("r", [0.0, float("nan")])
    Traceback (most recent call last):
    ...
    ValueError: r must be finite, got nan at index 1
    """
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be an array of numbers{_unit(unit)}, got {_kind(value)}")
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf":
        if arr.dtype.kind == "O":
            try:
                arr = arr.astype(float)
            except (TypeError, ValueError):
                raise TypeError(f"{name} must be an array of numbers{_unit(unit)}, got "
                                f"{_kind(value)}") from None
        else:
            raise TypeError(f"{name} must be an array of real numbers{_unit(unit)}, got dtype "
                            f"{arr.dtype}")
    arr = arr.astype(float, copy=False)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {arr.shape}")
    if length is not None and arr.size != length:
        raise ValueError(f"{name} must have {length} values, got {arr.size}")
    if arr.size < min_length:
        raise ValueError(f"{name} needs at least {min_length} samples, got {arr.size}")
    if finite:
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ValueError(f"{name} must be finite, got {arr[bad[0]]} at index {bad[0]}")
    return arr


def keywords_of(fn, kw: dict, where: str) -> dict:
    """`kw`, checked against the keyword parameters of `fn` before the work that passes them
    on: an unknown keyword is a TypeError naming it (as the call itself would raise, but
    up front).

    Examples
    --------
    >>> keywords_of(lambda a, b=1: None, {"b": 2}, "f()")
    {'b': 2}
    >>> keywords_of(lambda a, b=1: None, {"c": 2}, "f()")
    Traceback (most recent call last):
    ...
    TypeError: f() got an unexpected keyword argument 'c'
    """
    import inspect

    params = inspect.signature(fn).parameters
    if any(p.kind is p.VAR_KEYWORD for p in params.values()):
        return kw
    ok = {n for n, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    for name in kw:
        if name not in ok:
            raise TypeError(f"{where} got an unexpected keyword argument {name!r}")
    return kw


def callable_name(fn) -> str:
    """``module:qualname`` of a factory (``<lambda>`` and ``<locals>`` included), for the
    specification's record; ``functools.partial`` shows its function."""
    import functools
    import inspect
    if isinstance(fn, functools.partial):
        return callable_name(fn.func)
    if inspect.ismethod(fn):
        return f"{callable_name(fn.__self__)}.{fn.__func__.__name__}"
    mod = getattr(fn, "__module__", None) or type(fn).__module__
    qual = getattr(fn, "__qualname__", None) or type(fn).__qualname__
    return f"{mod}:{qual}"
