"""The controller catalogue: every controller by name, with its label, plot style, the preset
factory the studies run and the studies it belongs to; and controllers from a specification (a
dict or a TOML file), what the command line and the sweep specifications use.

=====================  ======================================================================
name                   controller
=====================  ======================================================================
``pid``                incremental PID, Eq. 38, Table 4 gains (the paper's)
``pid-table6``         incremental PID with Table 6's initial gains
``rbf``                RBF-network-tuned PID, Table 5 (pulse)
``rbf-table6``         RBF-network-tuned PID, Table 6 (sine)
``positional``         positional PID with anti-windup, tuned on the nonlinear model
``positional-hand``    positional PID with the design study's hand gains
``lqr``                PVA + I state feedback, LQR design
``cascade``            force cascade with centre inverse, friction feed-forward and hold, tuned
``sliding``            sliding mode over a model-inverting force loop
``adrc``               active disturbance rejection: ESO + bandwidth-parametrised law
``cascade-adaptive``   force cascade with learned friction levels, ESO and band hold
``sliding-adaptive``   sliding mode with learned friction levels, ESO and band hold
=====================  ======================================================================

Each name is an :class:`Entry` (as scipy's ``integrate/_ivp/ivp.py`` keeps its ``METHODS``:
one registry, and no caller keeps its own list): its class and preset, a one-line
description, the label and line style of the figures, the factory ``factory(params,
reference)`` the studies run, and the studies it belongs to (:data:`STUDIES`). The command
line's ``--controller``, the design, ensembles and robust studies (``python -m analysis``) and
the lessons read the catalogue (:func:`entries`, :func:`study`), so one :func:`register`
puts a controller into all of them::

    from workbench.controllers import registry
    registry.register(registry.Entry("mine", MyController, "preset", "my controller",
                                     style=dict(color="k"), studies=registry.STUDIES))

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

import functools
import importlib
import inspect
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from .._checks import show
from .adrc import ADRC
from .force_cascade import ForceCascade
from .openloop import OpenLoop
from .pid import IncrementalPID
from .positional_pid import PositionalPID
from .rbf import RBFTunedPID
from .sliding_mode import SlidingMode
from .state_feedback import StateFeedback

__all__ = ["Entry", "STUDIES", "register", "unregister", "entry", "entries", "study", "NAMES",
           "CLASSES", "PRESETS", "DESIGNED", "preset_constructor", "make", "from_spec", "load",
           "describe", "factory", "catalogue"]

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
#: Presets made by a design function rather than a classmethod: (class name, preset) ->
#: (module, function), imported when used (the design package builds on the controllers).
DESIGNED = {("StateFeedback", "lqr"): ("workbench.design.statefb", "lqr")}


#: The studies (``python -m analysis NAME``) that take their controllers from the catalogue
#: (:func:`study`); an entry may name others of its own.
STUDIES = ("design", "ensembles", "robust")


@dataclass(frozen=True, eq=False)
class Entry:
    """One controller of the catalogue: everything a caller needs to run, name and draw it.

    Parameters
    ----------
    name : str
        The catalogue name (``--controller NAME``, a specification's ``type``), the key of
        every study's tables and files.
    cls : type
        Its class.
    preset : str or None
        The preset constructor :func:`make` calls: a classmethod of `cls` or a
        :data:`DESIGNED` design function; None: `cls` itself, with its defaults.
    description : str
        One line (the command line's help).
    label : str, optional
        The figures' and tables' name (default: `description`).
    style : mapping, optional
        Matplotlib line keywords of its curves (``color``, ``ls``).
    factory : callable, optional
        ``factory(params, reference) -> controller``: the controller the studies run on the
        preset `params` (ServoParams) for the reference named `reference` (``"pulse"``,
        ``"sine"``); default :func:`make` of `name` with `params`, whatever the reference.
    studies : tuple of str
        The studies it belongs to (:data:`STUDIES`).
    labels : mapping, optional
        Study name -> the label that study shows instead of `label` (:meth:`label_in`).
    """
    name: str
    cls: type
    preset: str | None
    description: str
    label: str = ""
    style: Mapping = field(default_factory=dict)
    factory: Callable | None = None
    studies: tuple = ()
    labels: Mapping = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or self.name != self.name.strip():
            raise ValueError(f"an entry's name must be a non-empty string, got {show(self.name)}")
        if not isinstance(self.cls, type):
            raise TypeError(f"entry {self.name!r}: cls must be a class, got {show(self.cls)}")
        if self.preset is not None and not (isinstance(self.preset, str) and (
                (self.cls.__name__, self.preset) in DESIGNED
                or callable(getattr(self.cls, self.preset, None)))):
            raise ValueError(f"entry {self.name!r}: {show(self.preset)} is no preset "
                             f"constructor of {self.cls.__name__}")
        if not isinstance(self.studies, tuple) or not all(isinstance(s, str)
                                                          for s in self.studies):
            raise TypeError(f"entry {self.name!r}: studies must be a tuple of str, got "
                            f"{show(self.studies)}")
        if self.factory is not None and not callable(self.factory):
            raise TypeError(f"entry {self.name!r}: factory must be callable, got "
                            f"{show(self.factory)}")
        set_ = object.__setattr__
        set_(self, "label", self.label or self.description)
        set_(self, "style", MappingProxyType(dict(self.style)))
        set_(self, "labels", MappingProxyType(dict(self.labels)))
        if self.factory is None:
            set_(self, "factory", _Made(self.name))

    @property
    def color(self):
        """The colour of its curves (``style["color"]``, None if it has none)."""
        return self.style.get("color")

    def label_in(self, study: str) -> str:
        """The label study `study` shows (:attr:`labels`, else :attr:`label`)."""
        return self.labels.get(study, self.label)

    def __repr__(self):
        return f"<catalogue entry {self.name!r}: {self.description}>"


class _Made:
    """The default entry factory: ``make(name, params)`` for any reference (picklable)."""

    def __init__(self, name: str):
        self.name = name

    def __call__(self, params=None, reference: str = "pulse"):
        return make(self.name, params)

    def __reduce__(self):
        return _Made, (self.name,)


# ----------------------------------------------------------------- the built-in presets
# The studies' factories (params, reference): module functions, so that they pickle.
def _pid_table4(params, reference):
    return IncrementalPID.table4()


def _rbf_per_reference(params, reference):
    """Table 5 for the pulse, Table 6 for the sine (the paper tunes it per reference)."""
    return RBFTunedPID.table5() if reference == "pulse" else RBFTunedPID.table6()


def _positional_tuned(params, reference):
    return PositionalPID.tuned()


@functools.lru_cache(maxsize=None)
def _lqr_gains():
    return preset_constructor(StateFeedback, "lqr")().gains   # designed once, consistent preset


def _lqr_consistent_gains(params, reference):
    """The LQR gains designed once on the consistent preset, the front end on `params`."""
    return StateFeedback(*_lqr_gains(), params=params)


def _cascade_tuned(params, reference):
    return ForceCascade.tuned(params=params)


def _sliding_design(params, reference):
    return SlidingMode(params=params)


#: The house palette (:data:`workbench.plotting.PALETTE`, Okabe-Ito): the paper's controllers
#: grey and orange, the designs blue, purple, vermillion, green, the ADRC sky blue; a variant
#: takes its family's colour, the adaptive ones dashed.
_GREY, _ORANGE, _BLUE, _PURPLE = "#7F7F7F", "#E69F00", "#0072B2", "#CC79A7"
_VERMILLION, _GREEN, _SKY = "#D55E00", "#009E73", "#56B4E9"
_STUDIED = ("design", "ensembles", "robust")
_BUILTIN = (
    Entry("pid", IncrementalPID, "table4", "incremental PID, Table 4 gains",
          "incremental PID, Table 4", dict(color=_GREY), _pid_table4, _STUDIED),
    Entry("pid-table6", IncrementalPID, "table6", "incremental PID, Table 6's initial gains",
          style=dict(color=_GREY, ls=":")),
    Entry("rbf", RBFTunedPID, "table5", "RBF-network-tuned PID, Table 5",
          "RBF-tuned PID, Table 5", dict(color=_ORANGE), _rbf_per_reference, _STUDIED,
          labels={"design": "RBF-tuned PID, Table 5 / 6"}),
    Entry("rbf-table6", RBFTunedPID, "table6", "RBF-network-tuned PID, Table 6",
          style=dict(color=_ORANGE, ls=":")),
    Entry("positional", PositionalPID, "tuned", "positional PID with anti-windup, tuned",
          "positional PID, tuned", dict(color=_BLUE), _positional_tuned, _STUDIED),
    Entry("positional-hand", PositionalPID, "reported", "positional PID, hand gains",
          style=dict(color=_BLUE, ls=":")),
    Entry("lqr", StateFeedback, "lqr", "PVA + I state feedback, LQR design",
          "PVA+I state feedback, LQR", dict(color=_PURPLE), _lqr_consistent_gains,
          _STUDIED),
    Entry("cascade", ForceCascade, "tuned", "force cascade, tuned", "force cascade, tuned",
          dict(color=_VERMILLION), _cascade_tuned, _STUDIED),
    Entry("sliding", SlidingMode, "design", "sliding mode with a boundary layer",
          "sliding mode", dict(color=_GREEN), _sliding_design, _STUDIED),
    Entry("adrc", ADRC, "design", "active disturbance rejection (ESO), bandwidth-parametrised",
          style=dict(color=_SKY), studies=("robust",)),
    Entry("cascade-adaptive", ForceCascade, "adaptive", "force cascade, learned friction",
          style=dict(color=_VERMILLION, ls="--"), studies=("robust",)),
    Entry("sliding-adaptive", SlidingMode, "adaptive", "sliding mode, learned friction",
          style=dict(color=_GREEN, ls="--"), studies=("robust",)),
)
#: name -> :class:`Entry`, in catalogue order (:func:`register` appends).
_ENTRIES: dict = {e.name: e for e in _BUILTIN}


def register(item: Entry, *, replace: bool = False) -> Entry:
    """Add `item` (an :class:`Entry`) to the catalogue, after the others: the command line,
    the specifications and every study it names (:func:`study`) then have it.

    Raises
    ------
    ValueError
        A name the catalogue has already (unless `replace`), or a class name of
        :data:`CLASSES`.
    """
    if not isinstance(item, Entry):
        raise TypeError(f"register takes a catalogue Entry, got {type(item).__name__}")
    if item.name in CLASSES or (item.name in _ENTRIES and not replace):
        raise ValueError(f"controller {item.name!r} is in the catalogue already")
    _ENTRIES[item.name] = item
    return item


def unregister(name: str) -> Entry:
    """Remove entry `name` from the catalogue (a test's own controller); returns it."""
    return _ENTRIES.pop(entry(name).name)


def entry(name: str) -> Entry:
    """The catalogue entry `name`.

    Raises
    ------
    ValueError
        A name the catalogue does not have, listing the names.
    """
    try:
        return _ENTRIES[name]
    except (KeyError, TypeError):
        raise ValueError(f"controller must be one of {', '.join(_ENTRIES)}, got "
                         f"{show(name)}") from None


def entries() -> tuple:
    """Every entry, in catalogue order: the built-in ones as the module's table lists them,
    then the registered ones in the order of :func:`register`."""
    return tuple(_ENTRIES.values())


def study(name: str) -> tuple:
    """The entries of study `name` (those whose :attr:`Entry.studies` name it), in catalogue
    order (:func:`entries`): the order of every table, figure row and legend of the study.

    Examples
    --------
    >>> [e.name for e in study("design")]
    ['pid', 'rbf', 'positional', 'lqr', 'cascade', 'sliding']
    """
    return tuple(e for e in _ENTRIES.values() if name in e.studies)


class _Names(Mapping):
    """The catalogue as name -> (class, preset constructor, description): a live, read-only
    view (what the command line and older callers read)."""

    def __getitem__(self, name):
        e = _ENTRIES[name]
        return e.cls, e.preset, e.description

    def __iter__(self):
        return iter(list(_ENTRIES))

    def __len__(self):
        return len(_ENTRIES)

    def __repr__(self):
        return repr(dict(self))


#: name -> (class, preset constructor, description): a live view of the catalogue's entries.
NAMES = _Names()
def preset_constructor(cls, preset: str):
    """The constructor of `cls`'s preset `preset`: its classmethod, or the design function of
    :data:`DESIGNED` (``StateFeedback`` ``"lqr"``: :func:`workbench.design.lqr`)."""
    where = DESIGNED.get((cls.__name__, preset))
    if where is not None:
        return getattr(importlib.import_module(where[0]), where[1])
    return getattr(cls, preset)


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
    ctor = cls if preset is None else preset_constructor(cls, preset)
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
            return preset_constructor(CLASSES[cls_name], preset)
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
