"""Sliding-mode position control with a boundary layer, over an inner force loop that inverts
the model's chamber pressure dynamics.

Outer loop, after the front end (:mod:`workbench.controllers._frontend`)::

    sigma = (rdot - v_hat) + lam e                                         [m/s]
    F*    = sat(F_ff + m lam (rdot - v_hat) + K sat(sigma / phi), -Fmax, Fmax)   [N]

``m lam (rdot - v_hat)`` is the equivalent force that keeps sigma constant on
``m dv/dt = F - Ff`` (r'' neglected), ``K sat(sigma / phi)`` the reaching term: a constant-rate
reaching law of gain K [N] outside the boundary layer |sigma| <= phi [m/s], linear inside it
(no chattering at the sample rate). While holding (in-position), F* is the held force.

Inner loop: the effective opening s [V] is chosen so that the model's pressure-force rate equals
a first-order reaching law of the force, ``dFp/dt = lam_F (F* - Fp)``. The rate is Eq. 35 of
the model (the same generated functions the simulator integrates,
``workbench._generated.f_forward_slip`` / ``f_reverse_slip``, rows dPa/dt, dPb/dt) at the
measured Pa, Pb, the measured position and v_hat (0 while holding)::

    A (dPa/dt - dPb/dt)(u = centre_inverse(s)) = lam_F (F* - Fp)

It is increasing in s on each valve side, so ``n_bisect`` bisection steps on the opening range
solve it; a rate beyond the valve's reach gives the end of the range (saturation). The inner
loop is therefore only as good as the model: it carries the base model's parameter vector.

Linearised at rest the inner inversion is ``s = (lam_F (F* - F) + 6079 v_hat) / 130.65`` on the
consistent preset, i.e. a force cascade with Kp = K lam / phi, Kd = m lam + K / phi,
Kf = lam_F / 130.65 V/N and Kv = 6079 / 130.65 V s/m (:meth:`SlidingMode.linear_part`).
Parameters: lam [1/s], K [N], phi [m/s], Fmax [N], lam_F [1/s].
"""
from __future__ import annotations

import numpy as np

from .. import _generated as g
from .._checks import integer, number
from .._jit import jit
from ..params import PARAM_ORDER, ServoParams
from ..model.valve import U_CENTRE
from .base import Y
from ._frontend import (F_DF, F_DR, F_N, S_AD, S_N, FrontEnd, FrontEndController, S_HOLD,
                        front, output)
from ._linear import matrices
from .adaptive import ADAPT_INTERNALS, ADAPT_UNITS, AdaptiveFriction, record_levels
from .compensators import centre_inverse, clip

__all__ = ["SlidingMode", "sliding_mode_step", "force_rate"]

_OWN = ("lam", "k", "phi", "fmax", "lam_f", "mass", "n_bisect")
LAM, K, PHI, FMAX, LAMF, MASS, NB = range(len(_OWN))
N_OWN = len(_OWN)
_STATES = ()
N_SOWN = 0


@jit(inline="always")
def force_rate(s, z, pa, pb, vh, fc, pv):
    """The model's pressure-force rate [N/s] at the effective opening s [V], position z [m],
    pressures pa, pb [Pa], velocity vh [m/s]; pv the model's parameter vector."""
    u = centre_inverse(s, fc[F_DF], fc[F_DR])
    sv = 1.0 if vh > 0.0 else (-1.0 if vh < 0.0 else 0.0)
    x = (z, vh, pa, pb)
    if u >= U_CENTRE:
        d = g.f_forward_slip(x, u, sv, pv)
    else:
        d = g.f_reverse_slip(x, u, sv, pv)
    return pv[g.I_A] * (d[2] - d[3])


@jit
def sliding_mode_step(cp, cs, r, meas, rec):
    """One sample of the sliding-mode controller (compiled; module docstring). rec <- [e [m],
    v_hat [m/s], sigma [m/s], F* [N], Fp [N], holding [-], s [V]]. Returns u [V]."""
    fc = cp[N_OWN:N_OWN + F_N]
    pv = cp[N_OWN + F_N:]
    fs = cs[N_SOWN:]
    e, eh, vh, rdot, fp, fff, holding, stuck, gain = front(fc, fs, r, meas)
    edot = rdot - vh
    sig = edot + cp[LAM] * e
    if holding:
        fstar = fs[S_HOLD + 1]
        vh = 0.0            # the slider is stuck: keep the estimate's noise out of the inner loop
    else:
        fstar = clip(fff + cp[MASS] * cp[LAM] * edot + cp[K] * clip(sig / cp[PHI], -1.0, 1.0),
                     -cp[FMAX], cp[FMAX])
    target = cp[LAMF] * gain * (fstar - fp)
    z, pa, pb = meas[Y], meas[1], meas[2]
    lo = -(U_CENTRE - fc[F_DR])
    hi = U_CENTRE - fc[F_DF]
    if force_rate(hi, z, pa, pb, vh, fc, pv) <= target:
        s = hi
    elif force_rate(lo, z, pa, pb, vh, fc, pv) >= target:
        s = lo
    else:
        for _ in range(int(cp[NB])):
            mid = 0.5 * (lo + hi)
            if force_rate(mid, z, pa, pb, vh, fc, pv) < target:
                lo = mid
            else:
                hi = mid
        s = 0.5 * (lo + hi)
    v, u = output(fc, s, False)       # s is the model's opening: never read as a flow
    rec[0] = e
    rec[1] = vh
    rec[2] = sig
    rec[3] = fstar
    rec[4] = fp
    rec[5] = 1.0 if holding else 0.0
    rec[6] = s
    record_levels(fs[S_AD:S_N], rec, 7)
    return u


class SlidingMode(FrontEndController):
    """Boundary-layer sliding mode over a model-inverting force loop (module docstring).

    Parameters
    ----------
    lam : float
        Slope of the sliding surface [1/s], > 0. Default 150.
    k : float
        Reaching gain [N], >= 0. Default 60.
    phi : float
        Boundary-layer width [m/s], > 0. Default 0.3.
    lam_f : float
        Rate of the inner force reaching law [1/s], > 0. Default 150.
    fmax : float
        Limit of the demanded force [N]. Default 240.
    n_bisect : int
        Bisection steps of the inner inversion (24: 0.6 uV resolution). Default 24.
    params, observer, centre, friction, hold, v_ref_max, u_min, u_max
        The front end (:class:`~workbench.controllers._frontend.FrontEnd`); the centre inverse
        is always on here (the inner loop's search runs over effective openings).

    Examples
    --------
    >>> import workbench as wb
    >>> op = wb.operating_point()                # rest at mid-stroke: 5.0314 V, 508.7 kPa
    >>> c = SlidingMode()
    >>> c.reset(op.u)
    >>> u = c.step(0.0, [0.0, op.pressure, op.pressure, 6.01325e5])   # on target, balanced
    >>> round(abs(u - 5.0), 4)               # s = 0: one of the two rest voltages [V]
    0.0314
    >>> SlidingMode(phi=0.0)
    Traceback (most recent call last):
    ...
    ValueError: phi must be > 0 m/s, got 0.0
    """

    kernel = staticmethod(sliding_mode_step)
    own_params = _OWN
    own_states = _STATES
    own_param_units = dict(lam="1/s", k="N", phi="m/s", fmax="N", lam_f="1/s", mass="kg",
                           n_bisect="steps")
    #: The model's parameter vector (ServoParams.vector()), field by field.
    extra_param_units = dict(model=tuple((f, ServoParams.describe(f)["unit"])
                                         for f in PARAM_ORDER))
    internals = ("e", "v_hat", "sigma", "f_star", "fp", "holding", "s")
    #: Units of the recorded internals.
    internals_units = dict(e="m", v_hat="m/s", sigma="m/s", f_star="N", fp="N", holding="-",
                           s="V")

    def __init__(self, lam: float = 150.0, k: float = 60.0, phi: float = 0.3,
                 lam_f: float = 150.0, *, fmax: float = 240.0, n_bisect: int = 24,
                 params=None, observer=None, friction=True, hold=True, **front_kw):
        self.lam = number("lam", lam, "1/s", positive=True)
        self.k = number("k", k, "N", nonneg=True)
        self.phi = number("phi", phi, "m/s", positive=True)
        self.lam_f = number("lam_f", lam_f, "1/s", positive=True)
        self.fmax = number("fmax", fmax, "N", positive=True)
        self.n_bisect = integer("n_bisect", n_bisect, minimum=1, maximum=60)
        if "centre" in front_kw:
            raise TypeError("SlidingMode always uses the centre inverse; no centre= argument")
        self.front = FrontEnd(params, observer, True, friction, hold, **front_kw)
        if isinstance(self.front.friction, AdaptiveFriction):     # record the learned levels
            self.internals = type(self).internals + ADAPT_INTERNALS
            self.internals_units = {**type(self).internals_units, **ADAPT_UNITS}

    @classmethod
    def design(cls, **kw) -> "SlidingMode":
        """The design study's C4b (the defaults): lam 150 1/s, K 60 N, phi 0.3 m/s,
        lam_F 150 1/s, Fmax 240 N, friction feed-forward and hold on. Chosen by hand sweeps
        on the consistent preset (phi 0.1-1 m/s, lam 80-250 1/s, lam_F 150-300 1/s all position
        within 0.031 mm); it meets the positioning targets on both presets."""
        return cls(**kw)

    @classmethod
    def adaptive(cls, params=None, *, omega_o: float | None = None, **kw) -> "SlidingMode":
        """The sliding mode that learns its friction (:mod:`workbench.controllers.adaptive`):
        the design's gains with an extended-state observer (omega_o 300 rad/s), adaptive
        friction levels with the stick supervisor and the breakaway boost, and the band hold
        (its gain scales lam_F while holding). `params` is the design model (its friction
        values are the adaptation's prior only)."""
        from .adaptive import learning_pieces
        return cls(**learning_pieces(params, "sliding_adaptive", {}, omega_o, kw))

    def __repr__(self):
        return (f"SlidingMode(lam={self.lam:g}, k={self.k:g}, phi={self.phi:g}, "
                f"lam_f={self.lam_f:g})")

    @property
    def mass(self) -> float:
        """The design model's moving mass [kg]."""
        return self.front.params.mass

    def extra_params(self) -> np.ndarray:
        """The design model's parameter vector (:meth:`ServoParams.vector`), for the inner
        loop's force rate."""
        return self.front.params.vector()

    def rate_gains(self):
        """(b_u [N/(s V)], c_v [N/m]): the force rate's slope in s and in -v at the rest point
        (mid-stroke, forward side) of the design model: dF/dt = b_u s - c_v v + ..."""
        from ..design.statefb import design_model
        Ar, Br = design_model(self.front.params)
        return float(Br[2]), float(-Ar[2, 1])

    def linear_part(self, Ts: float = 1e-3):
        """The linearisation at rest (module docstring): a force cascade with the gains the
        boundary layer and the inner inversion give; state: the observer's."""
        Ts = number("Ts", Ts, "s", positive=True)
        obs = self.front.observer.linear(Ts)
        no = self.front.observer.n_states
        bu, cv = self.rate_gains()
        kp = self.k * self.lam / self.phi
        kd = self.front.params.mass * self.lam + self.k / self.phi
        kf, kv = self.lam_f / bu, cv / bu

        def f(xc, m):
            xo, yh, vh = obs(xc[:no], m[0], m[1])
            return xo, kf * (-kp * m[0] - kd * vh - m[1]) + kv * vh
        return matrices(f, no)
