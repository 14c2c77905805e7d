"""The friction law ``"zeroband"`` (the paper's, the default): Eq. 22 as a hybrid system.

Its hybrid guards are templates (see :mod:`workbench._jit`) bound to a generated model
(``model``, for the parameter and state indices and the mode codes), built from the pieces
every law shares (:mod:`.common`: the pressure force, the end stop, the normalisation). The
modes:

========  ==========================================================================
mode      meaning
========  ==========================================================================
stick     v = 0, |Fp| < Fsfmax: the slider is held; pressures evolve at constant volume
band      breakaway, |v| <= Dv and |Fp| >= Fsfmax: Ff = Fsfmax sgn(Fp)
slip      |v| > Dv: Ff = Fdf sgn(v) + beta v
endstop   held at y = +/- stroke/2 until the pressure force points back into the stroke
          and reaches Fsfmax
========  ==========================================================================

with ``Fp = A (Pa - Pb)``. Inside the zero band a state whose |Fp| is below Fsfmax is stuck, so
v is reset to 0 (``docs/model.md``: the instant re-stick). The conditions are those of the
symbolic Piecewise (:func:`workbench.symbolic.motion.friction_law`); a test checks
:func:`classify` against it at random states.

* :func:`classify`: the mode of a state, with the reset it implies (v := 0 when stuck; y := the
  stop and v := 0 at a stop);
* :func:`triggered`: True once a state integrated in a mode has left it;
* :func:`gfun`: the mode's event function, normalised, for locating the switch in time.

:data:`LAW` is the law's :class:`~workbench.model.friction.base.FrictionLaw` (its symbolic
law: :func:`workbench.symbolic.friction_laws.zeroband_model`).
"""
from __future__ import annotations

import sys

from ..._jit import template
from .base import FrictionLaw
# every template of common by name: specialise() compiles the law's TEMPLATES from this
# module's namespace
from .common import (held_at, held_g, norm, pressure_force, sign, stop_gap,  # noqa: F401
                     stop_mode)

__all__ = ["classify", "triggered", "gfun", "TEMPLATES", "ZeroBand", "LAW"]

#: Bound by specialisation: the generated model module.
model = None

#: The template functions of this module, in dependency order (the shared ones it uses first).
TEMPLATES = ("sign", "pressure_force", "norm", "held_at", "stop_gap", "stop_mode", "held_g",
             "classify", "triggered", "gfun")


@template
def classify(x, p):
    """Mode of state `x`, with the state reset it implies: (mode, s, x). `s` is the sign the
    mode's friction uses (of v in slip, of Fp in the band, of y at a stop; 0 in stick)."""
    fp = pressure_force(x, p)
    fs = p[model.I_Fsfmax]
    w = held_at(x, p)
    if w != 0.0:
        return stop_mode(x, p, w, -w * fp >= fs, model.BAND)
    v = x[model.X_V]
    if abs(v) > p[model.I_Dv]:
        return model.SLIP, sign(v), x
    if abs(fp) >= fs:
        return model.BAND, sign(fp), x
    return model.STICK, 0.0, model.set_yv(x, x[model.X_Y], 0.0)


@template
def triggered(x, mode, s, p):
    """True when the state has left its mode (an event happened)."""
    fp = pressure_force(x, p)
    fs = p[model.I_Fsfmax]
    if mode == model.STICK or mode == model.ENDSTOP:
        return held_g(fp, mode, s, fs) >= 0.0
    if stop_gap(x, p) > 0.0:
        return True
    if mode == model.BAND:
        return abs(x[model.X_V]) > p[model.I_Dv] or abs(fp) < fs
    return abs(x[model.X_V]) <= p[model.I_Dv]  # SLIP


@template
def gfun(x, mode, s, p):
    """Event function of a mode, normalised: >= 0 (STICK, ENDSTOP) or > 0 (BAND, SLIP) once
    the state has left the mode; used to interpolate the switching time."""
    fp = pressure_force(x, p)
    fs = p[model.I_Fsfmax]
    if mode == model.STICK or mode == model.ENDSTOP:
        return held_g(fp, mode, s, fs)
    dv = p[model.I_Dv]
    gy = stop_gap(x, p)
    if mode == model.BAND:
        return max((abs(x[model.X_V]) - dv) / dv, (fs - abs(fp)) / norm(fs), gy)
    return max((dv - abs(x[model.X_V])) / dv, gy)


class ZeroBand(FrictionLaw):
    """Eq. 22 with the instant re-stick (the paper's law, module notes)."""

    name = "zeroband"
    title = "Eq. 22 (the zero band)"
    guards = sys.modules[__name__]
    modes = ("stick", "band", "slip", "endstop")

    def derive(self):
        """Eq. 22 (:func:`workbench.symbolic.friction_laws.zeroband_model`)."""
        from ...symbolic.friction_laws import zeroband_model    # sympy: on first use
        return zeroband_model()


#: The law (registered by :mod:`workbench.model.friction`).
LAW = ZeroBand()
