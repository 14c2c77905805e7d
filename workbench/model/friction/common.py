"""Pieces the hybrid guards of every friction law share (templates).

The laws' guard modules (:mod:`.zeroband`, :mod:`.zeroband_stop`, :mod:`.stribeck`,
:mod:`.lugre`) list these in their ``TEMPLATES``, so each specialisation binds them to its
generated model (``model``):

* :func:`sign` - +1 for x >= 0, else -1;
* :func:`held_at` - the end stop a state is held at (the plant's end stops are the same in
  every law: arrival is perfectly inelastic, ``y`` clamped and ``v := 0``);
* :func:`stop_gap` - the normalised distance past a stop (> 0 once through it);
* :func:`pressure_force` - ``Fp = A (Pa - Pb)`` [N];
* :func:`norm` - a static level as the scale of an event function (1 N for a level of 0);
* :func:`stop_mode`, :func:`rest_mode` - the mode of a state held at a stop or at rest, for a
  law with a static level (released or broken away into a given moving mode);
* :func:`held_g` - the event function of the held modes (STICK, ENDSTOP) at a static level;
* :func:`classify_static` - the mode of a state under a law with a static level that
  re-sticks at v = 0 (``"zeroband_stop"``, ``"stribeck"``).

:data:`V_ZERO` is the speed [m/s] below which the laws that re-stick at a zero crossing of the
velocity (``"zeroband_stop"``, ``"stribeck"``) take a state as at rest: the integrator locates
a crossing to a velocity of about 1e-11 m/s (its bracket of 1e-10 of a substep times the
slider's largest accelerations, a few hundred m/s^2), and no motion of the plant is slower
than 1e-9 m/s for longer than that bracket.
"""
from __future__ import annotations

from ..._jit import template

__all__ = ["V_ZERO", "held_at", "stop_gap", "pressure_force", "sign", "norm", "stop_mode",
           "rest_mode", "held_g", "classify_static", "TEMPLATES"]

#: Bound by specialisation: the generated model module.
model = None

#: Speed [m/s] at or below which a located zero crossing counts as v = 0 (module notes).
V_ZERO = 1e-9

#: The templates of this module, in dependency order (a law module lists them first).
TEMPLATES = ("sign", "pressure_force", "norm", "held_at", "stop_gap", "stop_mode", "rest_mode",
             "held_g", "classify_static")


@template(inline="always")
def sign(x):
    """+1.0 for x >= 0, else -1.0."""
    return 1.0 if x >= 0.0 else -1.0


@template(inline="always")
def pressure_force(x, p):
    """``Fp = A (Pa - Pb)`` [N] of state x."""
    return p[model.I_A] * (x[model.X_PA] - x[model.X_PB])


@template(inline="always")
def norm(fs):
    """The static level `fs` [N] as the scale of an event function: 1 N when it is 0 (a
    static level of 0 is allowed)."""
    return fs if fs > 0.0 else 1.0


@template(inline="always")
def held_at(x, p):
    """+1.0 or -1.0: the end stop (+/- stroke/2) that holds state x (at or past it, not
    moving inward); 0.0 inside the stroke or moving inward."""
    y = x[model.X_Y]
    v = x[model.X_V]
    if abs(y) >= 0.5 * p[model.I_stroke] and (v == 0.0 or v * y > 0.0):
        return sign(y)
    return 0.0


@template(inline="always")
def stop_gap(x, p):
    """``(|y| - stroke/2) / (stroke/2)`` [-]: > 0 once the slider is through a stop."""
    ym = 0.5 * p[model.I_stroke]
    return (abs(x[model.X_Y]) - ym) / ym


@template(inline="always")
def stop_mode(x, p, w, released, moving):
    """(mode, s, x at the stop with v := 0) of a state held at the stop `w` (+/-1): released
    into the mode `moving` (moving away from the stop) when `released`, else ENDSTOP."""
    xs = model.set_yv(x, w * 0.5 * p[model.I_stroke], 0.0)
    if released:
        return moving, -w, xs
    return model.ENDSTOP, w, xs


@template(inline="always")
def rest_mode(x, fp, fs, moving):
    """(mode, s, x with v := 0) of a state at rest under the pressure force `fp` [N]: broken
    away into the mode `moving` (s = sgn fp) once ``|fp| >= fs`` [N], else STICK."""
    x0 = model.set_yv(x, x[model.X_Y], 0.0)
    if abs(fp) >= fs:
        return moving, sign(fp), x0
    return model.STICK, 0.0, x0


@template(inline="always")
def held_g(fp, mode, s, fs):
    """Event function of the held modes at the static level `fs` [N], normalised by it:
    >= 0 once a stuck slider breaks away (STICK) or a slider at the stop `s` is pushed back
    into the stroke (ENDSTOP)."""
    fsn = norm(fs)
    if mode == model.STICK:
        return (abs(fp) - fs) / fsn
    return (-s * fp - fs) / fsn


@template(inline="always")
def classify_static(x, p, fs, moving, dv):
    """(mode, s, x) of state `x` under a law with the static level `fs` [N] that re-sticks
    only at v = 0: held at a stop until pushed back with ``fs``; SLIP (s = sgn v) beyond the
    speed `dv` [m/s]; the mode `moving` (s = sgn v) while moving slower; at rest (|v| <=
    V_ZERO, v := 0) broken away into `moving` from ``|Fp| >= fs``, else STICK."""
    v = x[model.X_V]
    fp = pressure_force(x, p)
    w = held_at(x, p)
    if w != 0.0:
        return stop_mode(x, p, w, -w * fp >= fs, moving)
    if abs(v) > dv:
        return model.SLIP, sign(v), x
    if abs(v) > V_ZERO:
        return moving, sign(v), x
    return rest_mode(x, fp, fs, moving)
