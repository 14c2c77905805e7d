"""The hybrid guards of the friction law ``"stribeck"``: a Stribeck curve with a stick mode.

Templates bound to a generated model (see :mod:`.zeroband`). With
``Fp = A (Pa - Pb)`` and the Stribeck magnitude ``g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)``:

========  ==========================================================================
mode      meaning
========  ==========================================================================
stick     v = 0, |Fp| < Fs: the slider is held (Karnopp's stick)
slip      sliding: Ff = g(v) s + sigma2 v with s = sgn v (sgn Fp at the breakaway,
          where v = 0 and Ff = Fs s); left when v crosses 0: stuck if |Fp| < Fs there,
          else a new breakaway
endstop   held at a stop until the inward pressure force reaches Fs
========  ==========================================================================

No band mode: the law has no zero band (its velocity scale is the Stribeck velocity vs).
The conditions are those of the symbolic Piecewise
(:func:`workbench.symbolic.friction_laws.stribeck_law`), "v = 0" read as ``|v| <= V_ZERO``
(:mod:`.common`); a test checks :func:`classify` against it. :data:`LAW` is the law's
:class:`~workbench.model.friction.base.FrictionLaw`.
"""
from __future__ import annotations

import math
import sys

from ..._jit import template
from . import common
from .base import FrictionLaw
# every template of common by name: specialise() compiles the law's TEMPLATES from this
# module's namespace
from .common import (V_ZERO, classify_static, held_at, held_g, norm,  # noqa: F401
                     pressure_force, rest_mode, sign, stop_gap, stop_mode)

__all__ = ["classify", "triggered", "gfun", "TEMPLATES", "Stribeck", "LAW"]

#: Bound by specialisation: the generated model module.
model = None

#: The template functions of this module, in dependency order.
TEMPLATES = common.TEMPLATES + ("classify", "triggered", "gfun")


@template
def classify(x, p):
    """Mode of state `x` with the reset it implies: (mode, s, x)."""
    return classify_static(x, p, p[model.I_Fs], model.SLIP, math.inf)


@template
def triggered(x, mode, s, p):
    """True when the state has left its mode."""
    if mode == model.STICK or mode == model.ENDSTOP:
        return held_g(pressure_force(x, p), mode, s, p[model.I_Fs]) >= 0.0
    return stop_gap(x, p) > 0.0 or s * x[model.X_V] < 0.0   # SLIP


@template
def gfun(x, mode, s, p):
    """Event function of a mode, normalised: >= 0 (STICK, ENDSTOP) or > 0 (SLIP) once the
    state has left the mode."""
    if mode == model.STICK or mode == model.ENDSTOP:
        return held_g(pressure_force(x, p), mode, s, p[model.I_Fs])
    return max(-s * x[model.X_V] / p[model.I_vs], stop_gap(x, p))


class Stribeck(FrictionLaw):
    """The Stribeck curve with a stick mode (module notes). Its continuous-time frictions
    smooth its sign (``"tanh"``: ``g(v) tanh(v / v_smooth) + sigma2 v``) or keep its viscous
    part (``"viscous"``: ``sigma2 v``, with ``Fc`` and ``Fs`` set to 0)."""

    name = "stribeck"
    title = "the Stribeck law"
    guards = sys.modules[__name__]
    modes = ("stick", "slip", "endstop")
    coulomb = ("Fc", "Fs")
    static = "Fs"

    def derive(self):
        """The symbolic law (:func:`workbench.symbolic.friction_laws.stribeck_model`)."""
        from ...symbolic.friction_laws import stribeck_model     # sympy: on first use
        return stribeck_model()


#: The law (registered by :mod:`workbench.model.friction`).
LAW = Stribeck()
