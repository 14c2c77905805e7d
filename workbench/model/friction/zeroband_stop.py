"""The hybrid guards of the friction law ``"zeroband_stop"``: Eq. 22 with a stop force.

Templates bound to a generated model (see :mod:`.zeroband`, Eq. 22's guards, whose modes
these share). With ``Fp = A (Pa - Pb)``:

========  ==========================================================================
mode      meaning
========  ==========================================================================
stick     v = 0, |Fp| < Fsfmax: the slider is held
band      inside the zero band and broken away: Ff = F_stop s, with s = sgn v while
          moving (sgn Fp at the breakaway, v = 0); left when |v| > Dv or when v
          crosses 0 (then stick, or a new breakaway if |Fp| >= Fsfmax)
slip      |v| > Dv: Ff = Fdf sgn(v) + beta v (Eq. 22); left at |v| = Dv, into the band
          (not stuck: the slider keeps sliding at F_stop)
endstop   as Eq. 22's: held until the inward pressure force reaches Fsfmax
========  ==========================================================================

The conditions are those of the symbolic Piecewise
(:func:`workbench.symbolic.friction_laws.zeroband_stop_law`), with "v = 0" read as
``|v| <= V_ZERO`` (:mod:`.common`); a test checks :func:`classify` against it. :data:`LAW`
is the law's :class:`~workbench.model.friction.base.FrictionLaw`.
"""
from __future__ import annotations

import sys

from ..._jit import template
from . import common
from .base import FrictionLaw
# every template of common by name: specialise() compiles the law's TEMPLATES from this
# module's namespace
from .common import (V_ZERO, classify_static, held_at, held_g, norm,  # noqa: F401
                     pressure_force, rest_mode, sign, stop_gap, stop_mode)

__all__ = ["classify", "triggered", "gfun", "TEMPLATES", "ZeroBandStop", "LAW"]

#: Bound by specialisation: the generated model module.
model = None

#: The template functions of this module, in dependency order.
TEMPLATES = common.TEMPLATES + ("classify", "triggered", "gfun")


@template
def classify(x, p):
    """Mode of state `x` with the reset it implies: (mode, s, x)."""
    return classify_static(x, p, p[model.I_Fsfmax], model.BAND, p[model.I_Dv])


@template
def triggered(x, mode, s, p):
    """True when the state has left its mode."""
    if mode == model.STICK or mode == model.ENDSTOP:
        return held_g(pressure_force(x, p), mode, s, p[model.I_Fsfmax]) >= 0.0
    if stop_gap(x, p) > 0.0:
        return True
    if mode == model.BAND:
        return abs(x[model.X_V]) > p[model.I_Dv] or s * x[model.X_V] < 0.0
    return abs(x[model.X_V]) <= p[model.I_Dv]  # SLIP


@template
def gfun(x, mode, s, p):
    """Event function of a mode, normalised: >= 0 (STICK, ENDSTOP) or > 0 (BAND, SLIP) once
    the state has left the mode."""
    if mode == model.STICK or mode == model.ENDSTOP:
        return held_g(pressure_force(x, p), mode, s, p[model.I_Fsfmax])
    dv = p[model.I_Dv]
    gy = stop_gap(x, p)
    if mode == model.BAND:
        return max((abs(x[model.X_V]) - dv) / dv, -s * x[model.X_V] / dv, gy)
    return max((dv - abs(x[model.X_V])) / dv, gy)


class ZeroBandStop(FrictionLaw):
    """Eq. 22 with the sliding force ``F_stop`` inside the band (module notes).

    Its parameters must have ``F_stop <= Fsfmax``: the law's sliding force inside the band is
    the lower one (a stop force above the breakaway force would brake every breakaway at
    once). The paper preset's Fsfmax (3.19 N) is below the default F_stop (22.089 N): set
    F_stop with it.

    Examples
    --------
    >>> import workbench as wb
    >>> wb.Plant(wb.ServoParams.paper(), model={"friction": "zeroband_stop"})
    Traceback (most recent call last):
    ...
    workbench.params.ParameterError: F_stop must be <= Fsfmax = 3.1891 N for friction='zeroband_stop', got 22.089
    """

    name = "zeroband_stop"
    title = "Eq. 22 with a stop force"
    guards = sys.modules[__name__]
    modes = ("stick", "band", "slip", "endstop")
    relations = (("F_stop", "<=", "Fsfmax"),)

    def derive(self):
        """The symbolic law (:func:`workbench.symbolic.friction_laws.zeroband_stop_model`)."""
        from ...symbolic.friction_laws import zeroband_stop_model   # sympy: on first use
        return zeroband_stop_model()


#: The law (registered by :mod:`workbench.model.friction`).
LAW = ZeroBandStop()
