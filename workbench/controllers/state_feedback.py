"""State feedback with pressure feedback and integral action (PVA + I).

The state is [y, v, F = A (Pa - Pb), x_i]: position, velocity, the pressure force (the
"acceleration" of a PVA law: F = m a + friction) and the integral of the error. The pressures
are measured; the velocity comes from the compiled observer. After the front end
(:mod:`workbench.controllers._frontend`)::

    s    = k_y e + k_v (rdot - v_hat) - k_F (Fp - F_ff) - k_i x_i        [V]
    u    = sat(centre_inverse(s))     (or u0 + s without the centre inverse)
    x_i += Ts (z - r)   unless |e| < e_int_db, the command is saturated and the increment
                        pushes it further (clamping), or the hold is on
    while holding: s = k_F (F_hold - Fp), x_i frozen

Gains: k_y [V/m], k_v [V s/m], k_F [V/N], k_i [V/(m s)]. Set k_F = 0 for a PV + I law
(no pressure feedback). :func:`workbench.design.lqr` and :func:`workbench.design.place`
compute the gains from the linearized plant (python-control ``dlqr`` / ``place``).
"""
from __future__ import annotations

import numpy as np

from .._checks import number
from .._jit import jit
from ._frontend import (F_N, F_TS, F_UMAX, F_UMIN, FrontEnd, FrontEndController, S_HOLD,
                        front, output)
from ._linear import matrices

__all__ = ["StateFeedback", "state_feedback_step"]

_OWN = ("k_y", "k_v", "k_f", "k_i", "e_int_db")
KY, KV, KF, KI, EIDB = range(len(_OWN))
N_OWN = len(_OWN)
_STATES = ("x_i",)
S_XI = 0
N_SOWN = len(_STATES)


@jit
def state_feedback_step(cp, cs, r, meas, rec):
    """One sample of the PVA + I state feedback (compiled; module docstring). rec <- [e [m],
    v_hat [m/s], Fp [N], F_ff [N], x_i [m s], holding [-], s [V]]. Returns u [V]."""
    fc = cp[N_OWN:N_OWN + F_N]
    fs = cs[N_SOWN:]
    e, eh, vh, rdot, fp, fff, holding, stuck, gain = front(fc, fs, r, meas)
    if holding:
        s = cp[KF] * gain * (fs[S_HOLD + 1] - fp)
    else:
        s = cp[KY] * e + cp[KV] * (rdot - vh) - cp[KF] * (fp - fff) - cp[KI] * cs[S_XI]
    v, u = output(fc, s, rdot == 0.0)
    rec[0] = e
    rec[1] = vh
    rec[2] = fp
    rec[3] = fff
    rec[4] = cs[S_XI]
    rec[5] = 1.0 if holding else 0.0
    rec[6] = s
    if not holding and not stuck and abs(e) > cp[EIDB]:
        inc = -fc[F_TS] * e
        push = -cp[KI] * inc
        if not ((v > fc[F_UMAX] and push > 0.0) or (v < fc[F_UMIN] and push < 0.0)):
            cs[S_XI] += inc
    return u


class StateFeedback(FrontEndController):
    """PVA + I state feedback with pressure feedback (module docstring for the law).

    Parameters
    ----------
    k_y : float
        Position gain [V/m].
    k_v : float
        Velocity gain [V s/m].
    k_f : float
        Pressure-force gain [V/N] (0: PV + I, no pressure feedback).
    k_i : float
        Integral gain [V/(m s)].
    e_int_db : float
        Integrator dead band [m], >= 0. Default 20 um.
    params, observer, centre, friction, hold, v_ref_max, u_min, u_max
        The front end (:class:`~workbench.controllers._frontend.FrontEnd`). Default here: no
        centre inverse, no friction feed-forward, no hold (the plain linear law).

    Attributes
    ----------
    design : dict or None
        What :func:`workbench.design.lqr` / :func:`~workbench.design.place` designed it for
        (weights or target poles, and the design poles).

    Examples
    --------
    By hand: e = 1 mm, at rest, no force, x_i = 0: s = k_y e, u = u0 + s.

    >>> c = StateFeedback(5000.0, 20.0, 0.8, 9e4)
    >>> c.reset(5.0)
    >>> c.step(0.001, [0.0, 5e5, 5e5, 6.01325e5])      # 5 V + 5000 V/m x 1 mm
    10.0
    >>> StateFeedback(5000.0, 20.0, "0.8", 9e4)
    Traceback (most recent call last):
    ...
    TypeError: k_f must be a number [V/N], got str '0.8'
    """

    kernel = staticmethod(state_feedback_step)
    own_params = _OWN
    own_states = _STATES
    own_param_units = dict(k_y="V/m", k_v="V s/m", k_f="V/N", k_i="V/(m s)", e_int_db="m")
    own_state_units = dict(x_i="m s")
    internals = ("e", "v_hat", "fp", "f_ff", "x_i", "holding", "s")
    #: Units of the recorded internals.
    internals_units = dict(e="m", v_hat="m/s", fp="N", f_ff="N", x_i="m s", holding="-",
                           s="V")

    def __init__(self, k_y: float, k_v: float, k_f: float, k_i: float, *,
                 e_int_db: float = 2e-5, params=None, observer=None, centre=False,
                 friction=False, hold=False, design: dict | None = None, **front_kw):
        self.k_y = number("k_y", k_y, "V/m")
        self.k_v = number("k_v", k_v, "V s/m")
        self.k_f = number("k_f", k_f, "V/N")
        self.k_i = number("k_i", k_i, "V/(m s)")
        self.e_int_db = number("e_int_db", e_int_db, "m", nonneg=True)
        self.front = FrontEnd(params, observer, centre, friction, hold, **front_kw)
        self.design = design

    @classmethod
    def lqr(cls, params=None, **kw) -> "StateFeedback":
        """:func:`workbench.design.lqr` with its default Bryson weights (the design study's C3)."""
        from ..design.statefb import lqr
        return lqr(params, **kw)

    @property
    def gains(self):
        """(k_y, k_v, k_F, k_i)."""
        return self.k_y, self.k_v, self.k_f, self.k_i

    def __repr__(self):
        return (f"StateFeedback(k_y={self.k_y:.6g}, k_v={self.k_v:.6g}, k_f={self.k_f:.6g}, "
                f"k_i={self.k_i:.6g})")

    def linear_part(self, Ts: float = 1e-3):
        """(Ac, Bc, Cc, Dc) without FF, hold, limits: state [the observer's, x_i]."""
        Ts = number("Ts", Ts, "s", positive=True)
        obs = self.front.observer.linear(Ts)
        no = self.front.observer.n_states
        ky, kv, kf, ki = self.gains

        def f(xc, m):
            xo, yh, vh = obs(xc[:no], m[0], m[1])
            u = -ky * m[0] - kv * vh - kf * m[1] - ki * xc[no]
            return np.concatenate([xo, [xc[no] + Ts * m[0]]]), u
        return matrices(f, no + 1)
