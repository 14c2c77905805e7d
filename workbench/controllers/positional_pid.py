"""Positional PID with anti-windup, a filtered derivative on the measurement, setpoint weighting
and a bumpless start; optionally the valve-centre inverse and a friction feed-forward
(:mod:`workbench.controllers.compensators`).

The law, at sample k with the measured position z [m] and the reference r [m]::

    e(k)  = r(k) - z(k)                                                 [m]
    vf(k) = a vf(k-1) + (1 - a) (z(k) - z(k-1)) / Ts,  a = Tf / (Tf + Ts)   [m/s]
    s(k)  = Kp (b r(k) - z(k)) + I(k) - Kd vf(k) + Kfv F_ff(e(k), vf(k))    [V]
    u(k)  = sat(s(k))                         (no centre compensation; I(0) = u0)
          = sat(centre_inverse(s(k)))         (with it; s is an effective opening, I(0) is
                                               the opening of u0, 0 at the rest voltage)
    I(k+1) = I(k) + Ki Ts e(k)   (0 while |e(k)| < e_int_db), with the anti-windup:
      "clamp":    the increment is dropped while the command is saturated and e pushes it
                  further (conditional integration);
      "backcalc": I(k+1) += Kt Ts (u(k) - v(k)), v(k) the unsaturated command (tracking);
      "none":     no protection.

``sat`` limits to [u_min, u_max]. The derivative acts on the (filtered) measurement, so a
reference edge kicks only the proportional term, weighted by b. Gains are continuous-time:
Kp [V/m], Ki [V/(m s)], Kd [V s/m], Tf [s]; ``pack(u0, Ts)`` discretises them (forward Euler
for the integral, backward Euler for the derivative filter).

**Bumpless start**: I(0) = u0 and z(-1) = z(0), vf(-1) = 0, so at rest on the target
(b r - z = 0) the first command is exactly u0, the operating-point voltage.

Which anti-windup (the design study's measurement, consistent preset, pulse, 200/100/2 gains):
clamping is right here. Back-calculation with Kt = 50 1/s tracks I towards u_max - Kp e during
the saturated 180 mm travel (tens of volts negative), so the valve reverses near the target and
the slider stops far short for seconds; without anti-windup the integrator winds up into the
end stop. ``notebooks/09_designing_a_controller.ipynb`` and ``python -m analysis design`` show it.
"""
from __future__ import annotations

import numpy as np

from .._checks import choice, number
from .._jit import jit
from ..model.valve import U_MAX, U_MIN
from .base import Y, CompiledController, Layout
from .linear_part import LinearPart, matrices
from .compensators import CentreInverse, FrictionFeedForward, centre_inverse, friction_ff
from .pid import _limits

__all__ = ["PositionalPID", "positional_pid_step", "ANTIWINDUP"]

#: Anti-windup choices and their codes in cp.
ANTIWINDUP = ("none", "backcalc", "clamp")

_OWN = ("kp", "ki", "kd", "tf", "b", "kt", "aw", "u_min", "u_max", "e_int_db", "Ts", "centre",
        "d_f", "d_r", "kfv")
(KP, KI, KD, TF, B, KT, AW, UMIN, UMAX, EIDB, TS, CENTRE, DF, DR, KFV) = range(len(_OWN))
FF = len(_OWN)
_NFF = 6
_STATES = ("i", "vf", "y_prev", "primed")
S_I, S_VF, S_Y1, S_PRIMED = range(len(_STATES))


@jit
def positional_pid_step(cp, cs, r, meas, rec):
    """One sample of the positional PID (compiled; module docstring). rec <- [e [m],
    I [V], vf [m/s], s [V]]. Returns u [V], saturated to [u_min, u_max]."""
    y = meas[Y]
    Ts = cp[TS]
    if cs[S_PRIMED] == 0.0:
        cs[S_Y1] = y
        cs[S_PRIMED] = 1.0
    e = r - y
    a = cp[TF] / (cp[TF] + Ts)
    vf = a * cs[S_VF] + (1.0 - a) * (y - cs[S_Y1]) / Ts
    s = cp[KP] * (cp[B] * r - y) + cs[S_I] - cp[KD] * vf
    if cp[KFV] != 0.0:
        s += cp[KFV] * friction_ff(cp[FF:FF + _NFF], e, vf)
    v = centre_inverse(s, cp[DF], cp[DR]) if cp[CENTRE] != 0.0 else s
    u = v
    if u < cp[UMIN]:
        u = cp[UMIN]
    elif u > cp[UMAX]:
        u = cp[UMAX]
    inc = cp[KI] * Ts * e
    if abs(e) < cp[EIDB]:
        inc = 0.0
    if cp[AW] == 1.0:
        inc += cp[KT] * Ts * (u - v)
    elif cp[AW] == 2.0:
        if (v > cp[UMAX] and inc > 0.0) or (v < cp[UMIN] and inc < 0.0):
            inc = 0.0
    rec[0] = e
    rec[1] = cs[S_I]
    rec[2] = vf
    rec[3] = s
    cs[S_I] += inc
    cs[S_VF] = vf
    cs[S_Y1] = y
    return u


class PositionalPID(CompiledController, LinearPart):
    """Positional PID with anti-windup (module docstring for the law).

    Parameters
    ----------
    kp : float
        Proportional gain [V/m], >= 0.
    ki : float
        Integral gain [V/(m s)], >= 0.
    kd : float
        Derivative gain [V s/m], >= 0 (on the filtered measurement).
    tf : float
        Time constant of the derivative filter [s], >= 0 (0: plain backward difference).
    b : float
        Setpoint weight of the proportional term [-], in [0, 1]. Default 1.
    antiwindup : {"clamp", "backcalc", "none"}
        Anti-windup. Default "clamp".
    kt : float
        Back-calculation (tracking) gain [1/s], >= 0, for ``antiwindup="backcalc"``.
        Default 1.
    e_int_db : float
        Integrator dead band [m], >= 0 (0: off).
    centre : CentreInverse, optional
        Valve-centre inverse on the output (the command is then an effective opening).
    friction : FrictionFeedForward, optional
        Friction feed-forward, added through `kfv`.
    kfv : float
        Gain of the friction feed-forward [V/N] (used with `friction`). Default 0.01.
    u_min, u_max : float
        Command limits [V]. Default the valve's range.

    Examples
    --------
    A known case by hand: Kp = 200 V/m, e = 10 mm, at rest (vf = 0), I(0) = u0 = 5 V:

    >>> pid = PositionalPID(200.0, 100.0, 2.0, 2e-3)
    >>> pid.reset(5.0, 1e-3)
    >>> pid.step(0.01, 0.0)                 # 5 V + 200 V/m x 0.01 m
    7.0
    >>> round(pid.state["i"], 6)            # + Ki Ts e = 100 x 1e-3 x 0.01 V
    5.001
    >>> PositionalPID(200.0, 100.0, 2.0, 2e-3, antiwindup="conditional")
    Traceback (most recent call last):
    ...
    ValueError: antiwindup must be one of 'none', 'backcalc', 'clamp', got 'conditional'
    """

    kernel = staticmethod(positional_pid_step)
    internals = ("e", "i", "vf", "s")
    #: Units of the recorded internals.
    internals_units = dict(e="m", i="V", vf="m/s", s="V")
    param_units = dict(kp="V/m", ki="V/(m s)", kd="V s/m", tf="s", b="-", kt="1/s",
                       aw="code: 0 none, 1 backcalc, 2 clamp", u_min="V", u_max="V",
                       e_int_db="m", Ts="s", centre="flag 0/1", d_f="V", d_r="V", kfv="V/N",
                       friction=FrictionFeedForward.UNITS)
    state_units = dict(i="V", vf="m/s", y_prev="m", primed="flag 0/1")
    state_names = _STATES

    def __init__(self, kp: float, ki: float, kd: float, tf: float, b: float = 1.0, *,
                 antiwindup: str = "clamp", kt: float = 1.0, e_int_db: float = 0.0,
                 centre: CentreInverse | None = None,
                 friction: FrictionFeedForward | None = None, kfv: float = 0.01,
                 u_min: float = U_MIN, u_max: float = U_MAX):
        self.kp = number("kp", kp, "V/m", nonneg=True)
        self.ki = number("ki", ki, "V/(m s)", nonneg=True)
        self.kd = number("kd", kd, "V s/m", nonneg=True)
        self.tf = number("tf", tf, "s", nonneg=True)
        self.b = number("b", b, "-", lo=0.0, hi=1.0)
        self.antiwindup = choice("antiwindup", antiwindup, ANTIWINDUP)
        self.kt = number("kt", kt, "1/s", nonneg=True)
        self.e_int_db = number("e_int_db", e_int_db, "m", nonneg=True)
        if centre is not None and not isinstance(centre, CentreInverse):
            raise TypeError(f"centre must be a CentreInverse or None, got "
                            f"{type(centre).__name__}")
        if friction is not None and not isinstance(friction, FrictionFeedForward):
            raise TypeError(f"friction must be a FrictionFeedForward or None, got "
                            f"{type(friction).__name__}")
        self.centre, self.friction = centre, friction
        self.kfv = number("kfv", kfv, "V/N", nonneg=True)
        self.u_min, self.u_max = _limits(u_min, u_max)

    # presets ---------------------------------------------------------------------------
    @classmethod
    def reported(cls, **kw) -> "PositionalPID":
        """Kp 200 V/m, Ki 100 V/(m s), Kd 2 V s/m, Tf 2 ms, clamping: hand gains of the
        design study (a first loop that does not saturate the valve on small errors)."""
        return cls(**{**dict(kp=200.0, ki=100.0, kd=2.0, tf=2e-3), **kw})

    @classmethod
    def tuned(cls, **kw) -> "PositionalPID":
        """Tuned on the nonlinear model, consistent preset, by :func:`workbench.design.tune`
        (differential evolution, pulse IAE with the overshoot and end-stop penalties, linear
        margins GM >= 6 dB, PM >= 45 deg at y0 = -90, 0, +90 mm); the command and its
        report are in :data:`workbench.design.presets.TUNED` (read from
        :mod:`workbench.controllers.tuned`)."""
        from .tuned import tuned_params
        return cls(**{**tuned_params("positional_pid"), **kw})

    def __repr__(self):
        return (f"PositionalPID(kp={self.kp:g}, ki={self.ki:g}, kd={self.kd:g}, tf={self.tf:g}, "
                f"b={self.b:g}, antiwindup={self.antiwindup!r})")

    # protocol ----------------------------------------------------------------------------
    def param_layout(self) -> Layout:
        return Layout(tuple((n, 1) for n in _OWN) + (("friction", _NFF),))

    @property
    def settings(self) -> dict:
        return dict(type="PositionalPID", kp=self.kp, ki=self.ki, kd=self.kd, tf=self.tf,
                    b=self.b, antiwindup=self.antiwindup, kt=self.kt, e_int_db=self.e_int_db,
                    centre=None if self.centre is None else self.centre.pack().tolist(),
                    friction=None if self.friction is None else self.friction.pack().tolist(),
                    kfv=self.kfv, u_min=self.u_min, u_max=self.u_max)

    def pack(self, u0: float, Ts: float = 1e-3):
        """(cp, cs) for :func:`positional_pid_step`: start from the command u0 [V] (bumpless)
        at the sample time Ts [s]."""
        u0 = number("u0", u0, "V")
        Ts = number("Ts", Ts, "s", positive=True)
        c = self.centre
        d_f, d_r = (0.0, 0.0) if c is None else (c.d_forward, c.d_reverse)
        i0 = u0 if c is None else c.opening(u0)
        ff = FrictionFeedForward.off() if self.friction is None else self.friction.pack()
        kfv = self.kfv if self.friction is not None else 0.0
        cp = np.concatenate([[self.kp, self.ki, self.kd, self.tf, self.b, self.kt,
                              float(ANTIWINDUP.index(self.antiwindup)), self.u_min, self.u_max,
                              self.e_int_db, Ts, 0.0 if c is None else 1.0, d_f, d_r, kfv], ff])
        return cp, np.array([i0, 0.0, 0.0, 0.0])

    def linear_part(self, Ts: float = 1e-3):
        """(Ac, Bc, Cc, Dc) from m = [y, F] to u, state [I, vf(k-1), y(k-1)] (r = 0)."""
        Ts = number("Ts", Ts, "s", positive=True)
        a = self.tf / (self.tf + Ts)
        kp, ki, kd = self.kp, self.ki, self.kd

        def f(xc, m):
            i, vf1, y1 = xc
            vf = a * vf1 + (1.0 - a) * (m[0] - y1) / Ts
            return np.array([i - ki * Ts * m[0], vf, m[0]]), -kp * m[0] + i - kd * vf
        return matrices(f, 3)

