"""Incremental PID controller, Eq. 38, with Table 4's gains.

``du(k) = Kp (e(k) - e(k-1)) + Ki e(k) + Kd (e(k) - 2 e(k-1) + e(k-2))`` and
``u(k) = sat(u(k-1) + du(k))`` with ``e = r - y`` [m] and u [V] saturated to [0, 10] V; it
starts at the operating-point voltage with e(-1) = e(-2) = 0.

What clipping does to it
------------------------
The held u(k-1) is the clipped one, so the controller keeps no integrator that could wind up:
that much is true. But clipping breaks the velocity form's bookkeeping. Unclipped, the sum of
the increments makes u(k) = u(0) + Kp (e(k) - e(0)) + Ki sum e + Kd (...): a positional PID.
While the command sits at a limit the increments ``Kp (e(k) - e(k-1))`` are thrown away, and
when the error shrinks afterwards the same increments, now negative, are applied in full. The
proportional action is therefore lost at every saturation: after an edge that clips, the
command comes off the limit as soon as the error starts to fall and reaches the centre (5 V)
when the error has fallen by about (u_max - 5 V) / Kp, wherever the target is. With the
paper's pulse and Kp = 200 V/m (Table 4's Ki and Kd) the command leaves the limit
within 30 ms of the edge, as soon as the slider starts to move; the pressure force then falls
below the friction and the slider sticks about 16 mm further on, with the command still some
1.8 V from the centre (it would reach the centre after 5 V / Kp = 25 mm). Only the small
integral increments Ki e(k) move it on, and at the end of each 10 s half period it is still
65-90 mm short of the target (``tests/controllers/test_pid.py`` measures it; notebook 09 and
:class:`~workbench.controllers.positional_pid.PositionalPID` show the positional PID with
anti-windup that does not have this defect). Eq. 38 is kept exactly as the
paper's default; it behaves well only while it does not saturate.
"""
from __future__ import annotations

import numpy as np

from .._checks import number
from .._jit import jit
from ..model.valve import U_MAX, U_MIN
from .base import Y, CompiledController, as_measurement
from .linear_part import LinearPart, matrices

__all__ = ["IncrementalPID", "pid_step"]


@jit
def pid_step(cp, cs, r, meas, rec):
    """One sample of the incremental PID (compiled).

    cp = [Kp, Ki, Kd, u_min, u_max]; cs = [u(k-1), e(k-1), e(k-2)] (updated in place);
    rec <- [e(k) [m], du(k) [V]]. Returns u(k) [V].
    """
    e = r - meas[Y]
    du = cp[0] * (e - cs[1]) + cp[1] * e + cp[2] * (e - 2.0 * cs[1] + cs[2])
    u = cs[0] + du
    if u < cp[3]:
        u = cp[3]
    elif u > cp[4]:
        u = cp[4]
    cs[2] = cs[1]
    cs[1] = e
    cs[0] = u
    rec[0] = e
    rec[1] = du
    return u


def _limits(u_min, u_max):
    u_min, u_max = number("u_min", u_min, "V"), number("u_max", u_max, "V")
    if not u_min < u_max:
        raise ValueError(f"u_min < u_max required, got {u_min}, {u_max} V")
    return u_min, u_max


class IncrementalPID(CompiledController, LinearPart):
    """Incremental (velocity-form) PID, Eq. 38.

    Parameters
    ----------
    kp : float
        Proportional gain [V/m].
    ki : float
        Integral gain [V/m] per sample (the increment Ki e(k) is added every Ts).
    kd : float
        Derivative gain [V/m] (on the second difference of e).
    u_min, u_max : float
        Command limits [V]. Default 0 and 10 (the valve's range).

    Examples
    --------
    >>> pid = IncrementalPID.table4()
    >>> pid.kp, pid.ki, pid.kd
    (8.0, 1e-05, 0.0001)
    >>> pid.reset(5.0); pid.step(0.01, 0.0)    # 5 V + 8 V/m * 0.01 m + ...
    5.0800011
    """

    kernel = staticmethod(pid_step)
    internals = ("e", "du")
    param_names = ("kp", "ki", "kd", "u_min", "u_max")
    state_names = ("u_prev", "e1", "e2")
    #: Units of the recorded internals.
    internals_units = dict(e="m", du="V")
    param_units = dict(kp="V/m", ki="V/m", kd="V/m", u_min="V", u_max="V")
    state_units = dict(u_prev="V", e1="m", e2="m")

    def __init__(self, kp: float, ki: float, kd: float, u_min: float = U_MIN,
                 u_max: float = U_MAX):
        self.kp, self.ki, self.kd = (number(n, g, "V/m", nonneg=True)
                                     for n, g in (("kp", kp), ("ki", ki), ("kd", kd)))
        self.u_min, self.u_max = _limits(u_min, u_max)

    @classmethod
    def table4(cls) -> "IncrementalPID":
        """Table 4: Kp = 8, Ki = 1e-5, Kd = 1e-4."""
        return cls(8.0, 1e-5, 1e-4)

    @classmethod
    def table6(cls) -> "IncrementalPID":
        """Table 6's initial gains: Kp = 30, Ki = 1e-5, Kd = 1e-4."""
        return cls(30.0, 1e-5, 1e-4)

    def __repr__(self):
        return f"IncrementalPID(kp={self.kp:g}, ki={self.ki:g}, kd={self.kd:g})"

    @property
    def settings(self) -> dict:
        return dict(type="IncrementalPID", kp=self.kp, ki=self.ki, kd=self.kd,
                    u_min=self.u_min, u_max=self.u_max)

    def pack(self, u0: float, Ts: float = 1e-3):
        """(cp, cs) for :func:`pid_step`, starting at u0 [V] (Ts is not used: the gains are
        per sample)."""
        cp = np.array([self.kp, self.ki, self.kd, self.u_min, self.u_max])
        cs = np.array([float(u0), 0.0, 0.0])
        return cp, cs

    def coefficients(self):
        """(b0, b1, b2) of C(z) = (b0 z^2 + b1 z + b2) / (z^2 - z) [V/m]: Kp + Ki + Kd,
        -(Kp + 2 Kd), Kd (:func:`workbench.linear.pid_tf`)."""
        kp, ki, kd = self.kp, self.ki, self.kd
        return kp + ki + kd, -(kp + 2.0 * kd), kd

    def linear_part(self, Ts: float = 1e-3):
        """(Ac, Bc, Cc, Dc) from m = [y [m], F [N]] to u [V] at r = 0 (e = -y), without the
        limits; state [sum_e, sum_e_prev] [m] (:func:`workbench.linear.pid_ss` is the same
        realization with e as its input). The gains are per sample: Ts only checked.

        Examples
        --------
        >>> Ac, Bc, Cc, Dc = IncrementalPID.table4().linear_part()
        >>> Ac.tolist(), Bc.tolist(), Dc.tolist()
        ([[1.0, 0.0], [1.0, 0.0]], [[-1.0, 0.0], [0.0, 0.0]], [-8.00011, 0.0])
        """
        number("Ts", Ts, "s", positive=True)
        b0, b1, b2 = self.coefficients()

        def f(xc, m):
            e = -m[0]
            return np.array([xc[0] + e, xc[0]]), (b0 + b1) * xc[0] + b2 * xc[1] + b0 * e
        return matrices(f, 2)

    def to_nlsys(self, dt: float = 1e-3, name: str = "pid"):
        """The controller as a discrete python-control :class:`~control.NonlinearIOSystem`.

        Inputs ``r``, ``y`` [m]; output ``u`` [V]; states ``u_prev`` [V], ``e1``, ``e2`` [m]
        (u(k-1), e(k-1), e(k-2)); start it from ``[u0, 0, 0]``. Same arithmetic as the compiled
        kernel, so a loop built with :func:`control.interconnect` and the sampled plant
        (:meth:`workbench.Plant.to_nlsys` with ``dt``) reproduces :func:`workbench.simulate`.
        """
        import control as ct
        dt = number("dt", dt, "s", positive=True)
        cp = self.pack(0.0)[0]

        def _u(x, inp):
            cs = np.array(x, dtype=float)
            u = pid_step(cp, cs, float(inp[0]), as_measurement(float(inp[1])), np.zeros(2))
            return u, cs

        def upd(t, x, inp, params):
            return _u(x, inp)[1]

        def out(t, x, inp, params):
            return np.array([_u(x, inp)[0]])

        return ct.nlsys(upd, out, inputs=["r", "y"], outputs=["u"],
                        states=list(self.state_names), dt=dt, name=name)
