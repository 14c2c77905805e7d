"""Force cascade: an outer position loop demands a pressure force, an inner loop makes the
chambers deliver it (the PVA law of a state feedback with a force limit).

Per sample, after the front end (:mod:`workbench.controllers._frontend`: observer, reference
velocity, errors, friction feed-forward F_ff, in-position hold; with adaptive friction the
stick supervisor, :mod:`workbench.controllers.adaptive`)::

    F*  = sat(Kp e + Kd' (kr rdot - v_hat) + I + F_ff, -Fmax, Fmax)     [N]
    I  += Ki Ts e   while e_int_db < |e_hat| < e_izone, F* not saturated in the direction of
                    e, not holding and the slider not stuck (integration zone and clamping)
    while holding: F* = the held force, I frozen
    s   = g Kf' (F* - Fp) + Kv v_hat                                    [V]
    u   = sat(centre_inverse(s))    (or u0 + s without the centre inverse)

with ``Kd' = Kd`` and ``Kf' = Kf`` while the reference is at rest (positioning), ``Kd_track``
and ``Kf_track`` while it moves (tracking; both default to the positioning gains), and g the
front end's force-loop gain factor (1; the band hold's gain while holding; the breakaway boost
just after a breakaway). With the front end's flow inverse, s is read as a flow while the
reference is at rest (a constant loop gain through the valve at every opening: no limit cycle
of the force loop through the spool and line lags), as the valve's own opening while it moves
(its gain rising with the opening gives the quick pushes that tracking through stick-slip
needs).

The inner loop is proportional: near the rest voltage the valve acts on the force as an
integrator (dF/dt = 130.65 N/(s V) per volt on the consistent preset at mid-stroke), so
``Kf (F* - Fp)`` is a first-order force loop with a time constant of about 1 / (130.65 Kf) s.
Units: Kp [N/m], Kd, Kd_track [N s/m], Ki [N/(m s)], Fmax [N], Kf, Kf_track [V/N], Kv [V s/m],
kr [-], e_int_db, e_izone [m].
"""
from __future__ import annotations

import numpy as np

from .._checks import number
from .._jit import jit
from ._frontend import F_N, S_AD, S_N, FrontEnd, FrontEndController, S_HOLD, front, output
from ._linear import matrices
from .adaptive import ADAPT_INTERNALS, ADAPT_UNITS, AdaptiveFriction, record_levels
from .compensators import clip

__all__ = ["ForceCascade", "force_cascade_step"]

_OWN = ("kp", "kd", "ki", "fmax", "kf", "kv", "kr", "e_int_db", "e_izone", "kd_track",
        "kf_track")
KP, KD, KI, FMAX, KF, KV, KR, EIDB, EIZONE, KDT, KFT = range(len(_OWN))
N_OWN = len(_OWN)
_STATES = ("i",)
S_I = 0
N_SOWN = len(_STATES)


@jit
def force_cascade_step(cp, cs, r, meas, rec):
    """One sample of the force cascade (compiled; module docstring). rec <- [e [m], v_hat
    [m/s], F* [N], Fp [N], F_ff [N], holding [-], s [V]] and, with adaptive friction, the
    learned levels [N] and the stuck flag. Returns u [V]."""
    fc = cp[N_OWN:N_OWN + F_N]
    fs = cs[N_SOWN:]
    e, eh, vh, rdot, fp, fff, holding, stuck, gain = front(fc, fs, r, meas)
    at_rest = rdot == 0.0
    if holding:
        fsat = fs[S_HOLD + 1]
    else:
        fmax = cp[FMAX]
        kd = cp[KD] if at_rest else cp[KDT]
        fstar = cp[KP] * e + kd * (cp[KR] * rdot - vh) + cs[S_I] + fff
        fsat = clip(fstar, -fmax, fmax)
        if abs(eh) > cp[EIDB] and abs(eh) < cp[EIZONE] and not stuck:
            if not ((fstar > fmax and e > 0.0) or (fstar < -fmax and e < 0.0)):
                cs[S_I] += cp[KI] * fc[0] * e
    kf = cp[KF] if at_rest else cp[KFT]
    s = gain * kf * (fsat - fp) + cp[KV] * vh
    v, u = output(fc, s, at_rest)
    rec[0] = e
    rec[1] = vh
    rec[2] = fsat
    rec[3] = fp
    rec[4] = fff
    rec[5] = 1.0 if holding else 0.0
    rec[6] = s
    record_levels(fs[S_AD:S_N], rec, 7)
    return u


class ForceCascade(FrontEndController):
    """Force cascade with the valve-centre inverse, friction feed-forward and the hold
    (module docstring for the law).

    Parameters
    ----------
    kp : float
        Position gain [N/m], >= 0.
    kd : float
        Velocity gain [N s/m], >= 0.
    ki : float
        Integral gain [N/(m s)], >= 0. Default 0.
    kf : float
        Inner force-loop gain [V/N], > 0.
    fmax : float
        Limit of the demanded force [N], > 0. Default 240 (about the force the supply can
        build against the exhaust on the 490.87 mm^2 piston, 245 N).
    kv : float
        Velocity feedback of the inner loop [V s/m]. Default 0.
    kr : float
        Reference-velocity feed-forward [-], in [0, 1]. Default 1.
    e_int_db, e_izone : float
        The integrator acts while e_int_db < |e_hat| < e_izone [m]. Default 20 um and 1 m.
    kd_track, kf_track : float, optional
        Kd [N s/m] and Kf [V/N] while the reference moves. Default: Kd and Kf.
    params, observer, centre, friction, hold, v_ref_max, u_min, u_max, flow_inverse
        The front end (:class:`~workbench.controllers._frontend.FrontEnd`); by default all
        three compensators on, designed from `params` (the consistent preset).

    Examples
    --------
    >>> c = ForceCascade(kp=2e4, kd=150.0, kf=0.5)
    >>> c.reset(5.0314)                       # at rest, on target, balanced pressures
    >>> round(c.step(0.0, [0.0, 5e5, 5e5, 6.01325e5]), 4)   # s = 0: the rest voltage
    5.0314
    >>> round(c.step(0.01, [0.0, 5e5, 5e5, 6.01325e5]), 3)  # F* = sat(200 N + 31.9 N)
    10.0
    >>> ForceCascade(kp=2e4, kd=150.0, kf=0.0)
    Traceback (most recent call last):
    ...
    ValueError: kf must be > 0 V/N, got 0.0
    """

    kernel = staticmethod(force_cascade_step)
    own_params = _OWN
    own_states = _STATES
    own_param_units = dict(kp="N/m", kd="N s/m", ki="N/(m s)", fmax="N", kf="V/N", kv="V s/m",
                           kr="-", e_int_db="m", e_izone="m", kd_track="N s/m",
                           kf_track="V/N")
    own_state_units = dict(i="N")
    internals = ("e", "v_hat", "f_star", "fp", "f_ff", "holding", "s")
    #: Units of the recorded internals.
    internals_units = dict(e="m", v_hat="m/s", f_star="N", fp="N", f_ff="N", holding="-",
                           s="V")

    def __init__(self, kp: float, kd: float, kf: float, ki: float = 0.0, *,
                 fmax: float = 240.0, kv: float = 0.0, kr: float = 1.0,
                 e_int_db: float = 2e-5, e_izone: float = 1.0, kd_track: float | None = None,
                 kf_track: float | None = None, params=None, observer=None, centre=True,
                 friction=True, hold=True, **front_kw):
        self.kp = number("kp", kp, "N/m", nonneg=True)
        self.kd = number("kd", kd, "N s/m", nonneg=True)
        self.kf = number("kf", kf, "V/N", positive=True)
        self.ki = number("ki", ki, "N/(m s)", nonneg=True)
        self.fmax = number("fmax", fmax, "N", positive=True)
        self.kv = number("kv", kv, "V s/m")
        self.kr = number("kr", kr, "-", lo=0.0, hi=1.0)
        self.e_int_db = number("e_int_db", e_int_db, "m", nonneg=True)
        self.e_izone = number("e_izone", e_izone, "m", positive=True)
        self.kd_track = self.kd if kd_track is None else number("kd_track", kd_track, "N s/m",
                                                                 nonneg=True)
        self.kf_track = self.kf if kf_track is None else number("kf_track", kf_track, "V/N",
                                                                 positive=True)
        self.front = FrontEnd(params, observer, centre, friction, hold, **front_kw)
        if isinstance(self.front.friction, AdaptiveFriction):     # record the learned levels
            self.internals = type(self).internals + ADAPT_INTERNALS
            self.internals_units = {**type(self).internals_units, **ADAPT_UNITS}

    @classmethod
    def hand(cls, **kw) -> "ForceCascade":
        """Hand-tuned (the design study's C4a): Kp 2e4 N/m, Kd 150 N s/m, Kf 0.5 V/N, Ki 0.
        Meets the positioning targets but its phase margin at the plant input is below 45 deg."""
        return cls(**{**dict(kp=2e4, kd=150.0, kf=0.5), **kw})

    @classmethod
    def tuned(cls, **kw) -> "ForceCascade":
        """(Kp, Kd, Kf, Ki) tuned by :func:`workbench.design.tune` on the consistent preset under
        the margin constraint; the command and report are in
        :data:`workbench.design.presets.TUNED`."""
        from ..design.presets import TUNED
        return cls(**{**TUNED["force_cascade"]["params"], **kw})

    @classmethod
    def adaptive(cls, params=None, *, omega_o: float | None = None, **kw) -> "ForceCascade":
        """The cascade that learns its friction (:mod:`workbench.controllers.adaptive`): an
        extended-state observer instead of the friction-model-aided one, adaptive friction
        levels with the stick supervisor and the breakaway boost, the band hold and the flow
        inverse at rest. Its gains (Kp, Kd, Kf, omega_o and the tracking Kd, Kf) are the robust
        tuning's (:data:`workbench.design.presets.TUNED` ``["cascade_adaptive"]``, made by
        ``python -m workbench.design.presets cascade_adaptive``: the corners of the spread,
        the model options and the sine, under GM >= 6 dB and PM >= 45 deg); without that
        entry, the hand values Kp 2e4 N/m, Kd 200 N s/m, Kf 0.5 V/N, omega_o 300 rad/s, Kd 73
        N s/m and Kf 1 V/N while tracking. `params` is the design model: its friction values
        are the adaptation's prior only. Keywords replace any of them."""
        from .adaptive import learning_pieces
        return cls(**learning_pieces(params, "cascade_adaptive", dict(
            kp=2e4, kd=200.0, kf=0.5, kd_track=73.0, kf_track=1.0, flow_inverse=True),
            omega_o, kw))

    def __repr__(self):
        return (f"ForceCascade(kp={self.kp:g}, kd={self.kd:g}, kf={self.kf:g}, "
                f"ki={self.ki:g}, fmax={self.fmax:g})")

    def linear_part(self, Ts: float = 1e-3):
        """(Ac, Bc, Cc, Dc) without FF, hold, limits, at rest (the positioning gains): state
        [the observer's, I]."""
        Ts = number("Ts", Ts, "s", positive=True)
        obs = self.front.observer.linear(Ts)
        no = self.front.observer.n_states
        kp, kd, ki, kf, kv = self.kp, self.kd, self.ki, self.kf, self.kv

        def f(xc, m):
            xo, yh, vh = obs(xc[:no], m[0], m[1])
            fs = -kp * m[0] - kd * vh + xc[no]
            return np.concatenate([xo, [xc[no] - ki * Ts * m[0]]]), kf * (fs - m[1]) + kv * vh
        return matrices(f, no + 1)
