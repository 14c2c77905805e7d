"""Controllers by name, and from a specification (a dict or a TOML file): what the command line
and the sweep specifications use.

=====================  ======================================================================
name                   controller
=====================  ======================================================================
``pid``                incremental PID, Eq. 38, Table 4 gains (the paper's)
``pid-table6``         incremental PID with Table 6's initial gains
``rbf``                RBF-network-tuned PID, Table 5 (pulse)
``rbf-table6``         RBF-network-tuned PID, Table 6 (sine)
``positional``         positional PID with anti-windup, tuned on the nonlinear model
``positional-hand``    positional PID with the design study's hand gains
``cascade``            force cascade with centre inverse, friction feed-forward and hold, tuned
``sliding``            sliding mode over a model-inverting force loop
``lqr``                PVA + I state feedback, LQR design
``adrc``               active disturbance rejection: ESO + bandwidth-parametrised law
``cascade-adaptive``   force cascade with learned friction levels, ESO and band hold
``sliding-adaptive``   sliding mode with learned friction levels, ESO and band hold
=====================  ======================================================================

A specification names a controller (one of the names above, or a class name such as
``"PositionalPID"`` with its constructor's arguments) and overrides its preset's arguments::

    [controller]
    type = "positional"        # or "PositionalPID", with every argument given
    kp = 1200.0                # [V/m]
    ki = 100.0                 # [V/(m s)]

These names are the whole catalogue a specification file can reach (:func:`factory`): the
names of :data:`NAMES`, the classes of :data:`CLASSES` and their preset constructors listed in
:data:`PRESETS` (``"IncrementalPID.table4"``). Nothing else is looked up, so a file cannot
name an arbitrary function.

Examples
--------
>>> make("pid", kp=20.0)
IncrementalPID(kp=20, ki=1e-05, kd=0.0001)
>>> from_spec({"type": "IncrementalPID", "kp": 8.0, "ki": 0.0, "kd": 0.0})
IncrementalPID(kp=8, ki=0, kd=0)
>>> factory("pid")(kp=20.0), factory("IncrementalPID.table6")()
(IncrementalPID(kp=20, ki=1e-05, kd=0.0001), IncrementalPID(kp=30, ki=1e-05, kd=0.0001))
"""
from __future__ import annotations

import inspect
import tomllib
from pathlib import Path

from .._checks import show
from .adrc import ADRC
from .force_cascade import ForceCascade
from .openloop import OpenLoop
from .pid import IncrementalPID
from .positional_pid import PositionalPID
from .rbf import RBFTunedPID
from .sliding_mode import SlidingMode
from .state_feedback import StateFeedback

__all__ = ["NAMES", "CLASSES", "PRESETS", "make", "from_spec", "load", "describe", "factory",
           "catalogue"]

#: name -> (class, preset constructor, description)
NAMES = {
    "pid": (IncrementalPID, "table4", "incremental PID, Table 4 gains"),
    "pid-table6": (IncrementalPID, "table6", "incremental PID, Table 6's initial gains"),
    "rbf": (RBFTunedPID, "table5", "RBF-network-tuned PID, Table 5"),
    "rbf-table6": (RBFTunedPID, "table6", "RBF-network-tuned PID, Table 6"),
    "positional": (PositionalPID, "tuned", "positional PID with anti-windup, tuned"),
    "positional-hand": (PositionalPID, "reported", "positional PID, hand gains"),
    "cascade": (ForceCascade, "tuned", "force cascade, tuned"),
    "sliding": (SlidingMode, "design", "sliding mode with a boundary layer"),
    "lqr": (StateFeedback, "lqr", "PVA + I state feedback, LQR design"),
    "adrc": (ADRC, "design", "active disturbance rejection (ESO), bandwidth-parametrised"),
    "cascade-adaptive": (ForceCascade, "adaptive", "force cascade, learned friction"),
    "sliding-adaptive": (SlidingMode, "adaptive", "sliding mode, learned friction"),
}
#: Class name -> class, for specifications that give every argument.
CLASSES = {c.__name__: c for c in (IncrementalPID, RBFTunedPID, PositionalPID, ForceCascade,
                                   SlidingMode, StateFeedback, OpenLoop)}
#: Class name -> the preset constructors (classmethods) a specification may name as
#: ``"Class.preset"``: an explicit list, nothing else of a class is reachable by name.
PRESETS = {
    "IncrementalPID": ("table4", "table6"),
    "RBFTunedPID": ("table5", "table6", "book"),
    "PositionalPID": ("reported", "tuned"),
    "ForceCascade": ("hand", "tuned"),
    "SlidingMode": ("design",),
    "StateFeedback": ("lqr",),
}


def describe(name: str) -> str:
    """One line on controller `name`."""
    return NAMES[name][2]


def _accepts(fn, key: str) -> bool:
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False
    return key in params or any(p.kind == p.VAR_KEYWORD for p in params.values())


def _construct(cls, ctor, where: str, params, overrides: dict):
    """``ctor(**overrides)`` with the run's `params` passed when the controller takes them,
    errors naming the controller and the argument."""
    kw = dict(overrides)
    target = cls if ctor is cls else ctor
    init = cls.__init__
    if params is not None and "params" not in kw and _accepts(init, "params"):
        kw["params"] = params
    allowed = set(inspect.signature(init).parameters) - {"self"}
    if target is not cls:                 # a preset's own keywords (e.g. omega_o)
        allowed |= {n for n, p in inspect.signature(target).parameters.items()
                    if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)}
    unknown = sorted(k for k in kw if k not in allowed and k != "params")
    if unknown:
        names = ", ".join(sorted(allowed - {"params", "kw", "front_kw"}))
        raise TypeError(f"{where}: unknown argument(s) {', '.join(unknown)}; the "
                        f"arguments are {names}")
    try:
        return target(**kw)
    except TypeError as exc:
        raise TypeError(f"{where}: {exc}") from None


def make(name: str, params=None, **overrides):
    """The controller `name` (its preset), with some arguments replaced, e.g.
    ``make("pid", kp=20.0)``; `params` (ServoParams) are passed to controllers that use
    them (the friction feed-forward of the cascade and the sliding mode)."""
    if name not in NAMES:
        raise ValueError(f"controller must be one of {', '.join(NAMES)}, got {show(name)}")
    cls, preset, _ = NAMES[name]
    ctor = getattr(cls, preset)
    where = f"controller {name!r}"
    if overrides and not _accepts(ctor, next(iter(overrides))):
        # a preset without arguments (IncrementalPID.table4): its settings, replaced
        base = {k: v for k, v in ctor().settings.items() if k != "type"}
        return _construct(cls, cls, where, params, {**base, **overrides})
    return _construct(cls, ctor, where, params, overrides)


def from_spec(spec: dict, params=None):
    """A controller from a specification dict: ``type`` (a name of :data:`NAMES`, or a class
    name of :data:`CLASSES` with every required argument) and argument overrides."""
    if not isinstance(spec, dict):
        raise TypeError(f"a controller specification must be a table (dict), got "
                        f"{type(spec).__name__}")
    spec = dict(spec)
    kind = spec.pop("type", None)
    if kind is None:
        raise ValueError("a controller specification needs a type, e.g. type = \"pid\"")
    if kind in NAMES:
        return make(kind, params, **spec)
    if kind in CLASSES:
        cls = CLASSES[kind]
        return _construct(cls, cls, f"controller {kind!r}", params, spec)
    raise ValueError(f"controller type must be one of {', '.join(list(NAMES) + list(CLASSES))}, "
                     f"got {show(kind)}")


class _Preset:
    """``make(name, **overrides)`` as a factory: called with keywords (those of the class's
    constructor, each optional: the preset gives the rest), picklable by name."""

    def __init__(self, name: str):
        self.name = name
        self.__name__ = self.__qualname__ = name.replace("-", "_")

    def __call__(self, **overrides):
        return make(self.name, **overrides)

    @property
    def __signature__(self):
        init = inspect.signature(NAMES[self.name][0].__init__)
        return inspect.Signature([
            p.replace(kind=p.KEYWORD_ONLY, default=None)
            for n, p in init.parameters.items()
            if n not in ("self", "params") and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)])

    def __reduce__(self):
        return _Preset, (self.name,)

    def __repr__(self):
        return f"<controller {self.name!r}: {describe(self.name)}>"


def catalogue() -> list:
    """Every name :func:`factory` takes: the :data:`NAMES`, the :data:`CLASSES` and their
    :data:`PRESETS` as ``"Class.preset"``."""
    return (list(NAMES) + list(CLASSES)
            + [f"{c}.{p}" for c, presets in PRESETS.items() for p in presets])


def factory(name: str):
    """The controller factory a catalogue name stands for (what a sweep specification's
    ``[controller] type`` names): a name of :data:`NAMES` (its preset, arguments
    overridable), a class of :data:`CLASSES`, or ``"Class.preset"`` of :data:`PRESETS`.

    Raises
    ------
    ValueError
        Any other name, listing the catalogue (no attribute lookup beyond these lists).
    """
    if isinstance(name, str):
        if name in NAMES:
            return _Preset(name)
        if name in CLASSES:
            return CLASSES[name]
        cls_name, dot, preset = name.partition(".")
        if dot and preset in PRESETS.get(cls_name, ()):
            return getattr(CLASSES[cls_name], preset)
    raise ValueError(f"{show(name)}: not found; a controller is named from the catalogue: "
                     f"{', '.join(catalogue())}")


def load(path, params=None):
    """A controller from a TOML file with a ``[controller]`` table (see the module)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"cannot read controller file {path}: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"controller file {path}: invalid TOML ({exc})") from None
    if "controller" not in data:
        raise ValueError(f"controller file {path}: no [controller] table")
    extra = sorted(set(data) - {"controller"})
    if extra:
        raise ValueError(f"controller file {path}: unknown table(s) {', '.join(extra)}; only "
                         "[controller] belongs here")
    try:
        return from_spec(data["controller"], params)
    except (ValueError, TypeError) as exc:
        raise type(exc)(f"controller file {path}: {exc}") from None
