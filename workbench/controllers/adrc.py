"""Active disturbance rejection control (ADRC): an extended-state observer estimates the lumped
force on the slider, friction included, and the controller cancels it.

The slider's motion is taken as ``d2y/dt2 = b0 Fp + d`` with ``b0 = 1 / m0`` and a total
disturbance d [m/s^2] (friction, a mass error, what the model leaves out). The
:class:`~workbench.controllers.observer.ExtendedStateObserver` (bandwidth omega_o) estimates
y, v and d from the measured position and pressure force. The outer law places the error
dynamics at the controller bandwidth omega_c (Gao's bandwidth parametrisation, a double pole
at -omega_c for zeta = 1) and cancels the estimated disturbance; an inner force loop of
bandwidth omega_f makes the chambers deliver it::

    F*  = sat(m0 [omega_c^2 e + 2 zeta omega_c (kr rdot - v_hat)] + F_d, -Fmax, Fmax)  [N]
    F_d = -m0 d_hat                      while the slider moves (the ESO's estimate)
        = F_s sat(e_f / e_db)            while it is stuck (the supervisor's static level)
    s   = g (omega_f / b_u) (F* - Fp)    [V],   u = sat(centre_inverse(s))

b_u [N/(s V)] is the pressure-force rate per volt of effective opening at rest (130.65 on the
consistent preset at mid-stroke, :func:`workbench.design.design_model`), so that the force
loop's crossover is omega_f. While the slider is stuck the ESO is told so (its disturbance is
then the friction that holds the slider, ``-Fp / m0``), so its estimate never drifts and a
stall short of the target is resolved by the static level the supervisor learns
(:mod:`workbench.controllers.adaptive`); the in-band hold, the breakaway boost (g) and the flow
inverse at rest come from the shared front end. Nothing here assumes a friction value: the
ESO estimates the sliding friction, the supervisor the static one.

Linear analysis: at rest, without the stick logic, the law is linear: the ESO, the PD on its
estimates, the cancellation ``-m0 d_hat`` and the inner loop (:meth:`ADRC.linear_part`), so
the frozen-gain margins of :mod:`workbench.design.loop` apply.

Parameters: omega_c, omega_o, omega_f [rad/s], zeta [-], m0 [kg], Fmax [N], kr [-].
"""
from __future__ import annotations

import numpy as np

from .._checks import number
from .._jit import jit
from ._frontend import F_N, S_AD, S_N, FrontEnd, FrontEndController, S_HOLD, S_OBS, front, output
from ._linear import matrices
from .adaptive import AdaptiveFriction, BandHold, record_levels
from .compensators import clip
from .observer import OBS_STATES, ExtendedStateObserver

__all__ = ["ADRC", "adrc_step"]

_OWN = ("kp", "kd", "m0", "kf", "kv", "fmax", "kr", "kd_track", "kf_track")
KP, KD, M0, KF, KV, FMAX, KR, KDT, KFT = range(len(_OWN))
N_OWN = len(_OWN)
N_SOWN = 0
_DH = OBS_STATES.index("d_hat")


@jit
def adrc_step(cp, cs, r, meas, rec):
    """One sample of the ADRC (compiled; module docstring). rec <- [e [m], v_hat [m/s],
    d_hat [m/s^2], F* [N], Fp [N], F_d [N], holding [-], s [V], the learned levels F_s, F_k,
    F_c [N], stuck [-]]. Returns u [V]."""
    fc = cp[N_OWN:N_OWN + F_N]
    fs = cs[N_SOWN:]
    e, eh, vh, rdot, fp, fff, holding, stuck, gain = front(fc, fs, r, meas)
    at_rest = rdot == 0.0
    dh = fs[S_OBS + _DH]
    fd = fff if stuck else -cp[M0] * dh
    if holding:
        fstar = fs[S_HOLD + 1]
    else:
        kd = cp[KD] if at_rest else cp[KDT]
        fstar = clip(cp[KP] * e + kd * (cp[KR] * rdot - vh) + fd, -cp[FMAX], cp[FMAX])
    kf = cp[KF] if at_rest else cp[KFT]
    s = gain * kf * (fstar - fp) + cp[KV] * vh
    v, u = output(fc, s, at_rest)
    rec[0] = e
    rec[1] = vh
    rec[2] = dh
    rec[3] = fstar
    rec[4] = fp
    rec[5] = fd
    rec[6] = 1.0 if holding else 0.0
    rec[7] = s
    record_levels(fs[S_AD:S_N], rec, 8)
    return u


class ADRC(FrontEndController):
    """Active disturbance rejection control with the bandwidth parametrisation (module
    docstring for the law).

    Parameters
    ----------
    omega_c : float
        Controller bandwidth [rad/s], > 0: the closed loop's double pole. Default 60.
    omega_o : float
        Observer bandwidth [rad/s], > 0: the ESO's triple pole. Default 300.
    omega_f : float
        Force-loop bandwidth [rad/s], > 0, at rest. Default 65.
    zeta : float
        Damping ratio of the error dynamics [-], > 0. Default 1.
    omega_f_track : float, optional
        Force-loop bandwidth while the reference moves [rad/s]. Default: 2 omega_f.
    zeta_track : float, optional
        Damping ratio while the reference moves [-]. Default: zeta.
    mass : float, optional
        m0 [kg], the model's mass (b0 = 1/m0). Default ``params.mass``.
    fmax : float
        Limit of the demanded force [N]. Default 240.
    kr : float
        Reference-velocity feed-forward [-], in [0, 1]. Default 1.
    params : ServoParams, optional
        The design model (mass, the valve's rest gain b_u and its centre). Default: the
        consistent preset.
    observer : ExtendedStateObserver, optional
        Default ``ExtendedStateObserver(params, omega_o)``.
    friction : AdaptiveFriction, optional
        The stick supervisor (its static level is the only friction level used). Default
        ``AdaptiveFriction.from_params(params)``.
    hold : BandHold or None
        Default ``BandHold()``.
    flow_inverse : bool
        Read the opening as a flow at rest. Default True.
    centre, v_ref_max, u_min, u_max
        The front end (:class:`~workbench.controllers._frontend.FrontEnd`).

    Examples
    --------
    By hand: at rest on target, balanced pressures, the ESO primed with d = -Fp/m0 = 0 and
    the slider stuck: F* = 0 and s = 0, the forward rest voltage.

    >>> c = ADRC()
    >>> c.reset(5.0314)
    >>> round(c.step(0.0, [0.0, 5e5, 5e5, 6.01325e5]), 4)
    5.0314
    >>> c.last["f_star"], c.last["stuck"]
    (0.0, 1.0)
    >>> round(c.kp, 1), round(c.kd, 1)             # m0 omega_c^2 [N/m], 2 zeta omega_c m0 [N s/m]
    (1800.0, 60.0)
    >>> ADRC(omega_c=-1.0)
    Traceback (most recent call last):
    ...
    ValueError: omega_c must be > 0 rad/s, got -1.0
    """

    kernel = staticmethod(adrc_step)
    own_params = _OWN
    own_states = ()
    own_param_units = dict(kp="N/m", kd="N s/m", m0="kg", kf="V/N", kv="V s/m", fmax="N",
                           kr="-", kd_track="N s/m", kf_track="V/N")
    internals = ("e", "v_hat", "d_hat", "f_star", "fp", "f_d", "holding", "s", "f_s", "f_k",
                 "f_c", "stuck")
    #: Units of the recorded internals.
    internals_units = dict(e="m", v_hat="m/s", d_hat="m/s^2", f_star="N", fp="N", f_d="N",
                           holding="-", s="V", f_s="N", f_k="N", f_c="N", stuck="-")

    def __init__(self, omega_c: float = 60.0, omega_o: float = 300.0, omega_f: float = 65.0,
                 zeta: float = 1.0, *, omega_f_track: float | None = None,
                 zeta_track: float | None = None, mass: float | None = None,
                 fmax: float = 240.0, kr: float = 1.0, params=None, observer=None,
                 friction=None, hold=True, flow_inverse: bool = True, **front_kw):
        from ..params import ServoParams
        p = ServoParams.coerce(params)
        self.omega_c = number("omega_c", omega_c, "rad/s", positive=True)
        self.omega_o = number("omega_o", omega_o, "rad/s", positive=True)
        self.omega_f = number("omega_f", omega_f, "rad/s", positive=True)
        self.zeta = number("zeta", zeta, "-", positive=True)
        self.omega_f_track = 2.0 * self.omega_f if omega_f_track is None else number(
            "omega_f_track", omega_f_track, "rad/s", positive=True)
        self.zeta_track = self.zeta if zeta_track is None else number(
            "zeta_track", zeta_track, "-", positive=True)
        self.m0 = p.mass if mass is None else number("mass", mass, "kg", positive=True)
        self.fmax = number("fmax", fmax, "N", positive=True)
        self.kr = number("kr", kr, "-", lo=0.0, hi=1.0)
        self.kv = 0.0
        if observer is None:
            observer = ExtendedStateObserver(p, self.omega_o, mass=self.m0)
        if not isinstance(observer, ExtendedStateObserver):
            raise TypeError(f"observer must be an ExtendedStateObserver, got "
                            f"{type(observer).__name__}")
        if friction is None:
            friction = AdaptiveFriction.from_params(p)
        if not isinstance(friction, AdaptiveFriction):
            raise TypeError(f"friction must be an AdaptiveFriction (the stick supervisor), got "
                            f"{type(friction).__name__}")
        if hold is True:
            hold = BandHold()
        self.front = FrontEnd(p, observer, front_kw.pop("centre", True), friction, hold,
                              flow_inverse=flow_inverse, **front_kw)
        self.b_u = _rest_gain(p)

    @property
    def kp(self) -> float:
        """Position gain m0 omega_c^2 [N/m]."""
        return self.m0 * self.omega_c ** 2

    @property
    def kd(self) -> float:
        """Velocity gain 2 zeta omega_c m0 [N s/m]."""
        return 2.0 * self.zeta * self.omega_c * self.m0

    @property
    def kf(self) -> float:
        """Force-loop gain omega_f / b_u [V/N]."""
        return self.omega_f / self.b_u

    @property
    def kd_track(self) -> float:
        """Velocity gain while the reference moves, 2 zeta_track omega_c m0 [N s/m]."""
        return 2.0 * self.zeta_track * self.omega_c * self.m0

    @property
    def kf_track(self) -> float:
        """Force-loop gain while the reference moves, omega_f_track / b_u [V/N]."""
        return self.omega_f_track / self.b_u

    @classmethod
    def design(cls, **kw) -> "ADRC":
        """The bandwidths the robust tuning found (:data:`workbench.design.presets.TUNED`
        ``["adrc"]``, with the command that made it); the defaults where there is none."""
        from ..design.presets import TUNED
        return cls(**{**TUNED.get("adrc", {}).get("params", {}), **kw})

    def __repr__(self):
        return (f"ADRC(omega_c={self.omega_c:g}, omega_o={self.omega_o:g}, "
                f"omega_f={self.omega_f:g}, zeta={self.zeta:g})")

    def linear_part(self, Ts: float = 1e-3):
        """(Ac, Bc, Cc, Dc) at rest without the stick logic, hold and limits: the ESO, the PD on
        its estimates, the cancellation -m0 d_hat and the force loop; state [y_hat, v_hat,
        F_prev, d_hat]."""
        Ts = number("Ts", Ts, "s", positive=True)
        obs = self.front.observer.linear(Ts)
        kp, kd, kf, m0 = self.kp, self.kd, self.kf, self.m0

        def f(xc, mm):
            xo, yh, vh = obs(xc, mm[0], mm[1])
            fstar = -kp * mm[0] - kd * vh - m0 * xo[3]
            return xo, kf * (fstar - mm[1])
        return matrices(f, 4)


def _rest_gain(params) -> float:
    """b_u [N/(s V)]: the pressure-force rate per volt of opening at the mid-stroke rest of
    the design model."""
    from ..design.statefb import design_model
    _, Br = design_model(params)
    return float(Br[2])

