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

Examples
--------
>>> make("pid", kp=20.0)
IncrementalPID(kp=20, ki=1e-05, kd=0.0001)
>>> from_spec({"type": "IncrementalPID", "kp": 8.0, "ki": 0.0, "kd": 0.0})
IncrementalPID(kp=8, ki=0, kd=0)
"""
from __future__ import annotations

import inspect
import tomllib
from pathlib import Path

from .._checks import show
from .adrc import ADRC
from .force_cascade import ForceCascade
from .pid import IncrementalPID
from .positional_pid import PositionalPID
from .rbf import RBFTunedPID
from .sliding_mode import SlidingMode
from .state_feedback import StateFeedback

__all__ = ["NAMES", "CLASSES", "make", "from_spec", "load", "describe"]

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
CLASSES = {c.__name__: c for c, _, _ in NAMES.values()}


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
