"""Symbolic derivation of the servo model (sympy), one module per law.

:func:`derive` assembles everything: states, inputs, parameters, the state equations on each
valve side and friction mode, their Jacobians, and the intermediate results a notebook shows
step by step.

Examples
--------
>>> import workbench as wb
>>> s = wb.symbolic.derive()
>>> s.f.shape
(4, 1)
>>> [str(x) for x in s.states]
['y', 'v', 'P_a', 'P_b']
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

from . import centre, chamber, friction_laws, gap, heat, lines, model, motion, orifice, rbf
from . import spool, symbols, valve
from .model import MODES, SIDES

__all__ = ["derive", "Derivation", "SIDES", "MODES", "orifice", "gap", "chamber", "motion",
           "valve", "rbf", "spool", "heat", "lines", "centre", "friction_laws", "symbols",
           "model"]


@dataclass(frozen=True)
class Derivation:
    """Result of :func:`derive`.

    Attributes
    ----------
    states, inputs, params : tuple of sympy.Symbol
        ``(y, v, P_a, P_b)``, ``(u,)`` and the parameters in ``PARAM_ORDER``.
    f : sympy.Matrix
        dx/dt on the forward side in slip (the mode of the linear models); ``f_all`` has
        every side and mode.
    f_all : dict
        ``f_all[side][mode]``, side in :data:`SIDES`, mode in :data:`MODES`.
    flows : dict
        ``flows[side] = (dMa, dMb)``, the net mass inflows [kg/s].
    paths : dict
        ``paths[side]``: the four path flows [kg/s] in the order of
        ``model.PATHS`` (supply->A, A->exhaust, supply->B, B->exhaust).
    orifice, gap, chamber, motion, valve : SimpleNamespace
        The intermediate derivations of each law.
    s_v : sympy.Symbol
        Sign of v (slip) or of Fp (breakaway) in ``f_all``.
    friction_state : int or None
        Index of the friction law's added state (LuGre's ``zb``), or None.
    law : SimpleNamespace or None
        The friction law's symbolic law (:func:`workbench.symbolic.friction_laws.law_namespace`,
        with its ``modes``; the law's ``derive()``, :mod:`workbench.model.friction`).
    path_kinds : dict
        ``path_kinds[side]``: which paths are orifices and which gap leaks.
    """

    states: tuple
    inputs: tuple
    params: tuple
    f: sp.Matrix
    f_all: dict
    flows: dict
    paths: dict
    Fp: sp.Expr
    Va: sp.Expr
    Vb: sp.Expr
    area: sp.Expr
    orifice: object
    gap: object
    chamber: object
    motion: object
    valve: object
    s_v: sp.Symbol
    _A: dict
    _B: dict
    state_names: tuple = ()
    state_units: tuple = ()
    side_state: int | None = None
    rest: tuple = ()
    options: object = None
    friction_state: int | None = None
    law: object = None
    path_kinds: dict | None = None

    def jacobian(self, side: str = "forward"):
        """Jacobians (df/dx, df/du) of the slip-mode f on `side` [sympy Matrices, n x n and
        n x 1 for the n states].

        Friction enters as its viscous part (sgn v held constant)."""
        if side not in SIDES:
            raise ValueError(f"side must be one of {SIDES}, got {side!r}")
        return self._A[side], self._B[side]


def derive(options=None) -> Derivation:
    """Derive the whole model symbolically: the base model, or a combination of model options
    (:class:`workbench.ModelOptions`; cached per combination; a few seconds the first time)."""
    from ..options import ModelOptions
    return _derive(ModelOptions.coerce(options))


@functools.lru_cache(maxsize=16)
def _derive(options) -> Derivation:
    m = model.assemble(options)
    return Derivation(states=m.states, inputs=m.inputs, params=m.params,
                      f=m.f["forward"]["slip"], f_all=m.f, flows=m.flows, paths=m.paths,
                      Fp=m.Fp, Va=m.Va,
                      Vb=m.Vb, area=m.area, orifice=m.orifice, gap=m.gap, chamber=m.chamber,
                      motion=m.motion, valve=m.valve, s_v=m.s, _A=m.A_jac, _B=m.B_jac,
                      state_names=m.state_names, state_units=m.state_units,
                      side_state=m.side_state, rest=m.rest, options=m.options,
                      friction_state=m.friction_state, law=m.law, path_kinds=m.path_kinds)
