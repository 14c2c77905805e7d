"""The friction-law protocol, its checker and the registry every caller asks.

A friction law (the model option ``friction``, :class:`workbench.ModelOptions`) is one object,
an instance of a :class:`FrictionLaw` subclass, which declares everything the package needs of
it, so that no caller names a law:

================  ======================================================================
what              declared by
================  ======================================================================
symbolic law      :meth:`FrictionLaw.derive`: the accelerations per friction mode, the
                  law's added states with their rates and rest values (sympy; the symbolic
                  model :func:`workbench.symbolic.derive` and the code generator read it)
mode codes        :attr:`FrictionLaw.modes`: the friction modes its guards can assign
hybrid guards     :attr:`FrictionLaw.guards`: a module of templates ``classify(x, p)``,
                  ``triggered(x, mode, s, p)``, ``gfun(x, mode, s, p)`` bound to a generated
                  model (:mod:`workbench.model.compiled`; the C export translates them)
parameter checks  :attr:`FrictionLaw.relations` (what the FMU checks too) and
                  :meth:`FrictionLaw.check_params`
substep advice    :meth:`FrictionLaw.stable_substeps`, :meth:`FrictionLaw.nsub_advice` (the
                  accuracy budget, :mod:`workbench.model.accuracy`)
linearisation     :meth:`FrictionLaw.rest_stiffness` (the natural-frequency estimate) and
                  :attr:`FrictionLaw.slider_states` (naming the modes,
                  :func:`workbench.linear.modes`)
continuous time   :attr:`FrictionLaw.continuous` and :attr:`FrictionLaw.coulomb`: the
                  frictions of :meth:`workbench.Plant.to_nlsys` with ``dt=None``
after a run       :meth:`FrictionLaw.after_run` (:func:`workbench.simulate` calls it)
steady sliding    :meth:`FrictionLaw.settle`: the law's own states at their steady state
held at rest      :attr:`FrictionLaw.static` (the parameter of its breakaway level) and
                  :meth:`FrictionLaw.held_states` (its own states carrying a pressure
                  force at rest; :mod:`workbench.design.targets`)
================  ======================================================================

The protocol and its checker follow the project's controllers
(:mod:`workbench.controllers.base`: what a compiled controller declares, and
:func:`~workbench.controllers.base.check_compiled`, which refuses a malformed one with a
:class:`TypeError` naming what is wrong before any compiled code sees it); the registry
follows pydy's code generators (``pydy.codegen.ode_function_generators``: a base class
``ODEFunctionGenerator`` whose subclasses are kept in a dict by name, and a
``generator=`` option that takes a name from it). :data:`LAWS` maps every name to its law,
:func:`register` adds one after :func:`check_law` has checked it, and :func:`get_law` is what
every caller asks. A new law is one module (its guards and its :class:`FrictionLaw`) plus its
symbolic law; a law defined outside the package (a test, a user's module) is registered the
same way, and its compiled code is then built per process (numba's disk cache keys on the
package's own sources only).

Adding a law (Dahl's, GMS, ...)
-------------------------------
1. Its symbolic law: a function returning
   :func:`workbench.symbolic.friction_laws.law_namespace` (the accelerations per generated
   mode, its force, its added states with their rates per mode and rest values).
2. Its guards: templates ``classify``, ``triggered``, ``gfun`` (:data:`GUARD_TEMPLATES`,
   decorated with :func:`workbench._jit.template`) in a module with the global ``model`` and
   a tuple ``TEMPLATES`` listing them after the shared pieces they call
   (:mod:`workbench.model.friction.common`: the pressure force, the end stop, the
   normalisation), imported into that module by name.
3. A :class:`FrictionLaw` subclass naming both, with what differs from the defaults (its
   modes, relations, continuous-time frictions, substep advice, ...), and :func:`register`
   of an instance. ``ModelOptions(friction=name)`` then selects it in every caller: the
   generated model, :func:`workbench.simulate` (and its batch path), the accuracy budget,
   :func:`workbench.linearize`, ``Plant.to_nlsys``, the studies and the C/FMU export.

``tests/model/test_friction_registry.py`` does exactly this for the Dahl law, from the test
file alone, and runs it in :func:`workbench.simulate` and :func:`workbench.linearize`.

Examples
--------
>>> from workbench.model.friction import LAWS, get_law
>>> list(LAWS)
['zeroband', 'zeroband_stop', 'stribeck', 'lugre']
>>> get_law("lugre").modes, get_law("lugre").continuous
(('slip', 'endstop'), ('lugre',))
>>> get_law("coulomb")
Traceback (most recent call last):
...
ValueError: friction must be one of 'zeroband', 'zeroband_stop', 'stribeck', 'lugre', got 'coulomb'
"""
from __future__ import annotations

import types

from ... import _generated
from ...params import PARAM_ORDER, ParameterError, ServoParams
from ..._checks import unit_after

__all__ = ["FrictionLaw", "check_law", "register", "unregister", "get_law", "LAWS",
           "CONTINUOUS", "GUARD_TEMPLATES", "is_builtin"]

#: The templates every law's guards module provides (:mod:`workbench.model.hybrid` calls them).
GUARD_TEMPLATES = ("classify", "triggered", "gfun")
#: The continuous-time frictions a hybrid law may offer (:meth:`workbench.Plant.to_nlsys`):
#: its sign smoothed by tanh, or its viscous part alone; a continuous law offers its own name.
CONTINUOUS = ("tanh", "viscous")
_OPS = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b,
        ">=": lambda a, b: a >= b}
_METHODS = ("derive", "check_params", "stable_substeps", "nsub_advice", "after_run",
            "rest_stiffness", "held_states", "settle")


class FrictionLaw:
    """Base of the friction laws: defaults for what a law may leave out (module notes).

    A subclass sets :attr:`name`, :attr:`title`, :attr:`guards` and :attr:`modes` and
    implements :meth:`derive`; the rest has defaults that fit a law without states of its own
    whose Coulomb level is ``Fdf`` (Eq. 22).

    Attributes
    ----------
    name : str
        The value of the model option ``friction`` (a Python identifier).
    title : str
        How messages name it ("the LuGre law").
    guards : module
        Its hybrid guards: the templates of :data:`GUARD_TEMPLATES` (and the helpers they
        call) listed in the module's ``TEMPLATES``, in dependency order, written against the
        global ``model`` (the generated model module, bound by specialisation).
    modes : tuple of str
        The friction modes (``"stick"``, ``"band"``, ``"slip"``, ``"endstop"``) its guards
        can assign; the end stop is the plant's, in every law.
    relations : tuple of (str, str, str)
        ``(field, operator, other field)``: what the law needs of the parameters beyond
        :data:`workbench.params.RELATIONS` (checked by :meth:`check_params` and by an
        exported FMU), e.g. ``("F_stop", "<=", "Fsfmax")``.
    continuous : tuple of str
        The frictions of the continuous-time system (``Plant.to_nlsys(dt=None,
        friction=...)``), the default first: ``"tanh"`` and ``"viscous"``
        (:data:`CONTINUOUS`) for a hybrid law; its own name for a continuous law.
    coulomb : tuple of str
        The parameters set to 0 for the ``"viscous"`` continuous system (its Coulomb and
        static levels), leaving the viscous part of its sliding law.
    slider_states : tuple of str
        Its added states that move with the slider (LuGre's ``zb``): a mode they lead is
        named ``"bristle"`` (:func:`workbench.linear.modes`).
    substep_margin : float
        The fraction of its stability limit up to which the accuracy budget lets a run go
        (:meth:`nsub_advice`) [-].
    static : str
        The parameter of its static level [N]: the pressure force at which a slider at rest
        breaks away (``"Fsfmax"`` for Eq. 22, ``"Fs"`` for the Stribeck and LuGre laws).
    """

    name: str = ""
    title: str = ""
    guards = None
    modes: tuple = ()
    relations: tuple = ()
    continuous: tuple = CONTINUOUS
    coulomb: tuple = ("Fdf",)
    slider_states: tuple = ()
    substep_margin: float = 1.0
    static: str = "Fsfmax"

    def __repr__(self):
        return f"<friction law {self.name!r}: {self.title}>"

    def derive(self):
        """The symbolic law (:func:`workbench.symbolic.friction_laws.law_namespace`): a
        namespace with ``accels`` (``(mode, dv/dt)`` pairs for the generated modes, among
        ``"slip"``, ``"band"``, ``"stick"``; slip and stick at least), ``states`` (added
        ``(symbol, name, unit)``), ``rates`` (mode -> the added states' rates), ``rest``
        (their rest values as functions of the rest command and pressure) and ``friction``
        (the law's force)."""
        raise NotImplementedError(f"{type(self).__name__} must implement derive()")

    def check_params(self, params) -> None:
        """Raise :class:`~workbench.params.ParameterError` unless `params` satisfy
        :attr:`relations` (the message names the field, the bound and the law)."""
        for field, op, other in self.relations:
            v, w = getattr(params, field), getattr(params, other)
            if not _OPS[op](v, w):
                raise ParameterError(f"{field} must be {op} {other} = {w:g}"
                                     f"{self.relation_note(other)}, got {v!r}")

    def relation_note(self, other: str) -> str:
        """What follows the bound in a relation's message: its unit and the law."""
        return f"{unit_after(ServoParams.describe(other)['unit'])} for friction={self.name!r}"

    def stable_substeps(self, params, v_max: float, Ts: float = 1e-3) -> int:
        """The fewest RK4 substeps per sample of Ts [s] that keep the law's own dynamics
        stable up to the speed `v_max` [m/s] (1: a law without fast dynamics of its own)."""
        return 1

    @property
    def stiff(self) -> bool:
        """Whether the law has fast dynamics of its own (it overrides
        :meth:`stable_substeps`, as LuGre's bristles do): a study that fixes the substeps of
        its runs (:func:`workbench.design.robust.option_cases`) gives such a law as many as
        :meth:`stable_substeps` asks, and leaves the others to the accuracy budget."""
        return type(self).stable_substeps is not FrictionLaw.stable_substeps

    def nsub_advice(self, params, v_max: float, Ts: float) -> int:
        """The law's advice to the accuracy budget (:mod:`workbench.model.accuracy`): the
        substeps it needs up to the probe's top speed `v_max` [m/s] with its margin,
        ``stable_substeps(max(v_max, 1e-6 m/s) / substep_margin)``."""
        return self.stable_substeps(params, max(v_max, 1e-6) / self.substep_margin, Ts)

    def after_run(self, params, v_peak: float, Ts: float, nsub: int) -> None:
        """What the law checks of a finished run of :func:`workbench.simulate` from its peak
        speed `v_peak` [m/s] (a warning, never an error: the run is kept). Nothing by
        default."""

    def rest_stiffness(self, params) -> float:
        """The stiffness [N/m] the law adds to the slider at rest (its linearisation about
        v = 0), for :func:`workbench.linear.natural_frequency_estimate`: 0 by default."""
        return 0.0

    def held_states(self, params, fp: float) -> tuple:
        """The values of the law's own states (in the model's order, from
        ``model.FRICTION_STATE``) of a slider held at rest by the pressure force `fp` [N]:
        () for a law without states."""
        return ()

    def settle(self, plant, x, u: float):
        """The state `x` (a float array) with the law's own states at their steady state for
        the speed ``x[X_V]`` under the command u [V] (for the steady sliding friction): `x`
        itself for a law without states."""
        return x


def _fail(law, what: str):
    return TypeError(f"friction law {getattr(law, 'name', None)!r} "
                     f"({type(law).__name__}): {what}")


def _check_guards(law) -> None:
    mod = getattr(law, "guards", None)
    if not isinstance(mod, types.ModuleType):
        raise _fail(law, "guards must be the module of its hybrid guards, got "
                         f"{type(mod).__name__}")
    names = getattr(mod, "TEMPLATES", None)
    if not isinstance(names, tuple) or not all(isinstance(n, str) for n in names):
        raise _fail(law, f"guards {mod.__name__} must list its templates in a tuple TEMPLATES")
    for need in GUARD_TEMPLATES:
        if need not in names:
            raise _fail(law, f"guards {mod.__name__}.TEMPLATES must contain {need!r}")
    for n in names:
        if getattr(getattr(mod, n, None), "_jit_options", None) is None:
            raise _fail(law, f"guards {mod.__name__}.{n} must be a template "
                             "(decorate it with workbench._jit.template)")
    if "model" not in vars(mod):
        raise _fail(law, f"guards {mod.__name__} must have the global 'model' (bound by "
                         "specialisation to the generated model)")


def _check_names(law) -> None:
    modes = getattr(law, "modes", None)
    if (not isinstance(modes, tuple) or not modes
            or not set(modes) <= set(_generated.MODE_NAMES) or "endstop" not in modes):
        raise _fail(law, f"modes must be a tuple of {', '.join(_generated.MODE_NAMES)} with "
                         f"'endstop' (the plant's end stop), got {modes!r}")
    for rel in getattr(law, "relations", None) or ():
        if (not isinstance(rel, tuple) or len(rel) != 3 or rel[1] not in _OPS
                or rel[0] not in PARAM_ORDER or rel[2] not in PARAM_ORDER):
            raise _fail(law, "relations must be (field, operator, other field) with "
                             f"ServoParams fields and one of {', '.join(_OPS)}, got {rel!r}")
    cont = getattr(law, "continuous", None)
    if (not isinstance(cont, tuple) or not cont
            or not set(cont) <= set(CONTINUOUS) | {law.name}):
        raise _fail(law, "continuous must be a non-empty tuple of 'tanh', 'viscous' or the "
                         f"law's own name {law.name!r}, got {cont!r}")
    coulomb = getattr(law, "coulomb", None)
    if not isinstance(coulomb, tuple) or not set(coulomb) <= set(PARAM_ORDER):
        raise _fail(law, f"coulomb must be a tuple of ServoParams fields, got {coulomb!r}")
    static = getattr(law, "static", None)
    if static not in PARAM_ORDER:
        raise _fail(law, f"static must be the ServoParams field of its static level, got "
                         f"{static!r}")
    sl = getattr(law, "slider_states", None)
    if not isinstance(sl, tuple) or not all(isinstance(s, str) for s in sl):
        raise _fail(law, f"slider_states must be a tuple of state names, got {sl!r}")


def check_law(law):
    """Check `law` against the protocol (module notes) and return it.

    Raises
    ------
    TypeError
        Naming the law and what is missing or malformed.

    Examples
    --------
    >>> class Broken(FrictionLaw):
    ...     name, title = "broken", "a law without guards"
    >>> check_law(Broken())
    Traceback (most recent call last):
    ...
    TypeError: friction law 'broken' (Broken): guards must be the module of its hybrid guards, got NoneType
    """
    name = getattr(law, "name", None)
    if not isinstance(name, str) or not name.isidentifier():
        raise _fail(law, f"name must be a Python identifier, got {name!r}")
    if not isinstance(getattr(law, "title", None), str) or not law.title:
        raise _fail(law, "title must name the law in a message (e.g. 'the LuGre law')")
    _check_guards(law)
    _check_names(law)
    for m in _METHODS:
        if not callable(getattr(law, m, None)):
            raise _fail(law, f"has no {m}() method (subclass FrictionLaw for the defaults)")
    return law


_LAWS: dict = {}
#: The registered friction laws by name (read only; :func:`register` adds one), in the order
#: they were registered: the package's four first.
LAWS = types.MappingProxyType(_LAWS)


def register(law):
    """Register the friction law `law` (checked by :func:`check_law`) under ``law.name``, so
    that ``ModelOptions(friction=law.name)`` selects it everywhere; returns it.

    Raises
    ------
    TypeError
        If `law` does not follow the protocol.
    ValueError
        If another law has that name already.
    """
    check_law(law)
    old = _LAWS.get(law.name)
    if old is not None and old is not law:
        raise ValueError(f"friction law {law.name!r} is registered already ({old!r}); "
                         "give the new law another name")
    _LAWS[law.name] = law
    return law


def unregister(name: str) -> None:
    """Remove the law `name` registered from outside the package (a test's, a user's); the
    package's own laws stay (a :class:`ValueError`)."""
    law = get_law(name)
    if is_builtin(law):
        raise ValueError(f"friction law {name!r} is the package's own: it stays registered")
    del _LAWS[name]


def get_law(name: str):
    """The registered friction law of that name (a :class:`ValueError` listing the names
    otherwise)."""
    law = _LAWS.get(name) if isinstance(name, str) else None
    if law is None:
        raise ValueError(f"friction must be one of {', '.join(map(repr, _LAWS))}, got "
                         f"{name!r}")
    return law


def is_builtin(law) -> bool:
    """True for a law whose class and guards are package code (its generated model and
    compiled code may be cached on disk: the cache folder is keyed by the package's sources);
    a law of a user's or a test's, even one reusing the package's guards, is not."""
    pkg = "workbench.model.friction."
    return law.guards.__name__.startswith(pkg) and type(law).__module__.startswith(pkg)
