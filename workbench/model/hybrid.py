"""The hybrid integrator: RK4 within a friction mode, mode switches located inside the step.

Templates (:mod:`workbench._jit`) bound to a generated model (``model``) and a friction law's
guards (``classify``, ``triggered``, ``gfun``, see :mod:`workbench.model.friction`); the state
is a tuple of ``model.NX`` floats indexed by the model's named indices (``model.X_Y``, ...), so
a model variant with more states runs through the same code.

Within a mode the dynamics are smooth and are integrated by the classic fourth-order
Runge-Kutta method with a fixed step h = Ts / nsub. A mode change (breakaway, re-stick,
reaching the band edge, hitting a stop) is located inside the step by the Illinois method
(regula falsi with halving of the retained end's weight) on the mode's event function, to a
bracket of 1e-10 h or an event-function value of 1e-13; the state is reset (v := 0 on stick,
y := +/- stroke/2 on a stop), the mode is re-classified from the state, and the rest of the
step is integrated in the new mode. The result therefore converges as the step shrinks. At most
16 switches are located per substep; a substep with more is finished in its last mode.

The mode is a function of the state (:func:`classify`), so the sampled plant is a pure map
``x(k+1) = F(x(k), u(k))``. The valve side (forward or reverse, which swaps the leak paths) is
the held command's, fixed over the sample, in a model where the command drives the valve
directly; with the option ``spool`` it is the spool state's (``model.SIDE_FROM_STATE``), which
can cross 5 V within a sample: that crossing is located like a mode switch (:func:`left`,
:func:`g_event`) and the rest of the step runs on the new side with its constants.
"""
from __future__ import annotations

import math

from .._jit import template
from .valve import saturate

__all__ = ["advance", "march", "rhs_at", "rhs_smooth", "TEMPLATES", "MAX_EVENTS", "ROOT_ITER",
           "ROOT_TOL", "G_TOL", "rk4", "left", "g_event", "side_consts"]

#: Bound by specialisation: the generated model module and the friction law's guards.
model = None
classify = None
triggered = None
gfun = None

#: The template functions of this module, in dependency order.
TEMPLATES = ("side_consts", "rk4", "left", "g_event", "advance", "march", "rhs_at", "rhs_smooth")

#: Switches located per substep at most.
MAX_EVENTS = 16
#: Illinois iterations per switch at most.
ROOT_ITER = 60
#: Bracket width at which a switch counts as located, relative to the substep.
ROOT_TOL = 1e-10
#: Event-function value (normalised) taken as on the switch.
G_TOL = 1e-13


@template
def side_consts(u, side, p):
    """The model's per-sample constants of valve side `side` at the command u [V]
    (``model.consts``), compiled once as a function of its own. The generated ``consts`` is
    inlined (both sides) wherever it is called, and :func:`advance` calls it at three places
    (the sample's start, a change of side within it): called through this one it is compiled
    once, which takes 1-2 s off the first compile of a model's integrator (the
    arithmetic, and so every number, is the same)."""
    return model.consts(u, side, p)


@template
def rk4(x, side, mode, s, p, c, h):
    """One classic RK4 step of length h [s] in a fixed side and mode."""
    k1 = model.rhs(x, side, mode, s, p, c)
    h2 = 0.5 * h
    k2 = model.rhs(model.axpy(x, h2, k1), side, mode, s, p, c)
    k3 = model.rhs(model.axpy(x, h2, k2), side, mode, s, p, c)
    k4 = model.rhs(model.axpy(x, h, k3), side, mode, s, p, c)
    return model.rk4_sum(x, h / 6.0, k1, k2, k3, k4)


@template(inline="always")
def left(x, side, mode, s, p):
    """True once the state has left its friction mode or (for a model whose valve side is
    a state's) its valve side."""
    if triggered(x, mode, s, p):
        return True
    if model.SIDE_FROM_STATE:
        return model.side_g(x, side) > 0.0
    return False


@template(inline="always")
def g_event(x, side, mode, s, p):
    """The event function of :func:`left` (the friction guard's, or the side's if larger)."""
    g = gfun(x, mode, s, p)
    if model.SIDE_FROM_STATE:
        return max(g, model.side_g(x, side))
    return g


@template
def advance(x, u, p, Ts, nsub):
    """Integrate one sample of length Ts [s] with the command u [V] held (saturated to the
    valve's range); returns (state, number of mode switches located)."""
    u = saturate(u)
    side = model.side_of(x, u)
    c = side_consts(u, side, p)
    mode, s, x = classify(x, p)
    h = Ts / nsub
    nev = 0
    for _ in range(nsub):
        rem = h
        for _ev in range(MAX_EVENTS):
            x1 = rk4(x, side, mode, s, p, c, rem)
            if not left(x1, side, mode, s, p):
                x = x1
                rem = 0.0
                break
            # locate the switch: Illinois (regula falsi) on the event function, keeping the
            # bracket [lo, hi] with the mode's own state at lo and the switched state at hi
            lo = 0.0
            g_lo = g_event(x, side, mode, s, p)
            hi = rem
            xh = x1
            g_hi = g_event(x1, side, mode, s, p)
            g_at_hi = g_hi        # true value; g_lo, g_hi are Illinois-weighted
            side_kept = 0
            for _it in range(ROOT_ITER):
                if hi - lo <= ROOT_TOL * h or g_at_hi <= G_TOL:
                    break
                if g_hi > g_lo:
                    mid = hi - g_hi * (hi - lo) / (g_hi - g_lo)
                else:
                    mid = 0.5 * (lo + hi)
                if not (lo < mid < hi):
                    mid = 0.5 * (lo + hi)
                xm = rk4(x, side, mode, s, p, c, mid)
                g_m = g_event(xm, side, mode, s, p)
                if left(xm, side, mode, s, p):
                    hi, xh, g_hi = mid, xm, max(g_m, 0.0)
                    g_at_hi = g_hi
                    if side_kept == -1:
                        g_lo *= 0.5
                    side_kept = -1
                else:
                    lo, g_lo = mid, min(g_m, 0.0)
                    if side_kept == 1:
                        g_hi *= 0.5
                    side_kept = 1
            mode, s, x = classify(xh, p)
            if model.SIDE_FROM_STATE:
                side_new = model.side_of(x, u)
                if side_new != side:
                    side = side_new
                    c = side_consts(u, side, p)
            nev += 1
            rem -= hi
            if rem <= 0.0:
                break
        if rem > 0.0:  # too many events in one substep: finish it in the current mode
            x = rk4(x, side, mode, s, p, c, rem)
            mode, s, x = classify(x, p)
            if model.SIDE_FROM_STATE and model.side_of(x, u) != side:
                side = model.side_of(x, u)
                c = side_consts(u, side, p)
    return x, nev


@template(nogil=True)
def march(x0, U, p, Ts, nsub, X):
    """The sampled plant in open loop: ``x(k+1) = advance(x(k), U[k])`` from the state array
    x0, each state after sample k into row k of X. Returns the samples done: fewer than
    U.size when a state leaves the physical range (not finite, a pressure <= 0, past a
    stop), whose row is then the last written."""
    x = model.as_state(x0)
    ym = 0.5 * p[model.I_stroke] * (1.0 + 1e-9)
    for k in range(U.shape[0]):
        x, _ = advance(x, U[k], p, Ts, nsub)
        for q in range(model.NX):
            X[k, q] = x[q]
        for q in range(model.NX):
            if not math.isfinite(x[q]):
                return k
        if not (x[model.X_PA] > 0.0 and x[model.X_PB] > 0.0 and abs(x[model.X_Y]) <= ym):
            return k
    return U.shape[0]


@template
def rhs_at(x, u, p):
    """dx/dt at state x and command u [V] in the mode classify assigns (v taken 0 when
    stuck); returns (dx/dt, mode)."""
    u = saturate(u)
    side = model.side_of(x, u)
    mode, s, x = classify(x, p)
    return model.rhs(x, side, mode, s, p, side_consts(u, side, p)), mode


@template
def rhs_smooth(x, u, p, v_smooth):
    """dx/dt with the friction smoothed to ``Fdf tanh(v / v_smooth) + beta v`` (no stiction,
    no end stops): an approximation for continuous-time tools."""
    u = saturate(u)
    side = model.side_of(x, u)
    return model.rhs(x, side, model.SLIP, math.tanh(x[model.X_V] / v_smooth), p,
                     side_consts(u, side, p))
