"""The shared front and back end of the observer-based designs (state feedback, force cascade,
sliding mode).

Front end, every sample: the pressure force ``Fp = A (Pa - Pb)`` [N] from the measured
pressures, the observer's y_hat [m] and v_hat [m/s] (:mod:`workbench.controllers.observer`: the
velocity observer or the extended-state observer), the reference velocity rdot [m/s] (backward
difference, clipped to ``+/- v_ref_max``; a pulse edge gives one clipped sample), the errors
``e = r - z`` and ``e_hat = r - y_hat`` [m], the friction feed-forward force [N] and the
in-position hold (:mod:`~.compensators`). With adaptive friction
(:class:`~workbench.controllers.adaptive.AdaptiveFriction`) the stick supervisor runs as well:
``e_hat`` is then the position filter's ``r - y_c``, the feed-forward uses the learned levels,
v_hat is 0 while the slider is stuck (and an ESO is told so), and the front end reports
``stuck`` and the force-loop ``gain`` factor (the breakaway boost, or the band hold's gain).

Back end: the controller's effective opening s [V] becomes the command through the
valve-centre inverse (or ``u_rest + s`` without it, u_rest = the start command u0), saturated to
[u_min, u_max]; with ``flow_inverse`` and when the controller asks for it, s is first read as a
flow (:func:`~workbench.controllers.compensators.flow_opening`), so that the loop gain through
the valve is the same at every opening.

The blocks sit at the end of the controller's ``cp`` and ``cs`` (:data:`FRONT_PARAMS`,
:data:`FRONT_STATES`); a kernel passes the slices ``cp[n_own:]`` and ``cs[n_own:]``.
"""
from __future__ import annotations

import math

import numpy as np

from .._checks import flag, number
from .._jit import jit
from ..model.valve import U_MAX, U_MIN
from ..params import ServoParams
from ._linear import LinearPart
from .base import PA, PB, Y, CompiledController, Layout
from .adaptive import (ADAPT_PARAMS, ADAPT_STATES, ADAPT_PARAM_UNITS, ADAPT_STATE_UNITS, AS_BOOST,
                       A_BOOST, A_TS, HOLD_KIND_BAND, AdaptiveFriction, BandHold, adaptive_ff,
                       band_hold_update, supervise)
from .compensators import (HOLD_PARAMS, HOLD_STATES, CentreInverse, FrictionFeedForward,
                           InPositionHold, centre_inverse, clip, flow_opening, friction_ff,
                           hold_update, reference_rate)
from .observer import (MODEL_ESO, OBS_PARAM_UNITS, OBS_PARAMS, OBS_STATE_UNITS, OBS_STATES,
                       VelocityObserver, observe)

__all__ = ["FrontEnd", "FrontEndController", "front", "output", "FRONT_PARAMS", "FRONT_STATES",
           "FRONT_PARAM_UNITS", "FRONT_STATE_UNITS", "S_AD", "F_AD"]

_SCALARS = ("Ts", "v_ref_max", "area", "centre", "d_f", "d_r", "u_rest", "u_min", "u_max",
            "flow", "q1", "q2", "q3", "q4")
(F_TS, F_VMAX, F_AREA, F_CENTRE, F_DF, F_DR, F_UREST, F_UMIN, F_UMAX, F_FLOW, F_Q1, F_Q2, F_Q3,
 F_Q4) = range(len(_SCALARS))
F_OBS = len(_SCALARS)
F_FF = F_OBS + len(OBS_PARAMS)
F_HOLD = F_FF + 6
F_AD = F_HOLD + len(HOLD_PARAMS)
F_N = F_AD + len(ADAPT_PARAMS)
#: The front end's parameter block: scalars, observer, friction FF, hold, stick supervisor.
FRONT_PARAMS = Layout(tuple((n, 1) for n in _SCALARS)
                      + (("observer", len(OBS_PARAMS)), ("friction", 6),
                         ("hold", len(HOLD_PARAMS)), ("adapt", len(ADAPT_PARAMS))))
S_RPREV = 0                 # r_prev, r_primed
S_OBS = 2
S_HOLD = S_OBS + len(OBS_STATES)
S_AD = S_HOLD + len(HOLD_STATES)
S_N = S_AD + len(ADAPT_STATES)
#: The front end's state block.
FRONT_STATES = Layout((("r_prev", 1), ("r_primed", 1), ("observer", len(OBS_STATES)),
                       ("hold", len(HOLD_STATES)), ("adapt", len(ADAPT_STATES))))
_O_M, _O_MODEL = OBS_PARAMS.index("mass"), OBS_PARAMS.index("model")
_O_VH, _O_DH = OBS_STATES.index("v_hat"), OBS_STATES.index("d_hat")
#: Units of the front end's blocks (for the exported C).
FRONT_PARAM_UNITS = dict(Ts="s", v_ref_max="m/s", area="m^2", centre="flag 0/1", d_f="V",
                         d_r="V", u_rest="V", u_min="V", u_max="V", flow="flag 0/1: flow inverse",
                         q1="L/min/V", q2="L/min/V^2", q3="L/min/V^3", q4="L/min/V^4",
                         observer=OBS_PARAM_UNITS, friction=FrictionFeedForward.UNITS,
                         hold=InPositionHold.UNITS, adapt=ADAPT_PARAM_UNITS)
FRONT_STATE_UNITS = dict(r_prev="m", r_primed="flag 0/1", observer=OBS_STATE_UNITS,
                         hold=InPositionHold.STATE_UNITS, adapt=ADAPT_STATE_UNITS)


@jit(inline="always")
def front(fc, fs, r, meas):
    """The front end (module notes); fc, fs: the blocks. Returns (e, e_hat, v_hat, rdot, fp,
    f_ff, holding, stuck, gain): errors [m], velocity estimate and reference velocity [m/s],
    pressure force and friction feed-forward [N], the hold flag, the stuck flag (the
    supervisor's; without it, False), the force-loop gain factor [-]; while holding,
    fs[S_HOLD + 1] is the held force [N]."""
    fp = fc[F_AREA] * (meas[PA] - meas[PB])
    z = meas[Y]
    yh, vh = observe(fc[F_OBS:F_FF], fs[S_OBS:S_HOLD], z, fp)
    rdot = reference_rate(fs, S_RPREV, r, fc[F_TS], fc[F_VMAX])
    at_rest = rdot == 0.0
    e_hat = r - yh
    stuck = False
    gain = 1.0
    ap = fc[F_AD:F_N]
    if ap[A_TS] > 0.0:
        eso = fc[F_OBS + _O_MODEL] == MODEL_ESO
        m0 = fc[F_OBS + _O_M]
        fric = -m0 * fs[S_OBS + _O_DH] if eso else math.nan
        stuck, e_hat, brk = supervise(ap, fs[S_AD:S_N], r, z, fp, vh, fric)
        if stuck:
            vh = 0.0
            fs[S_OBS + _O_VH] = 0.0
            if eso:
                fs[S_OBS + _O_DH] = -fp / m0
        fff = adaptive_ff(ap, fs[S_AD:S_N], stuck, e_hat, vh)
        if fs[S_AD + AS_BOOST] > 0.0:
            gain = ap[A_BOOST]
            fs[S_AD + AS_BOOST] -= 1.0
    else:
        fff = friction_ff(fc[F_FF:F_HOLD], e_hat, vh)
    hp = fc[F_HOLD:F_AD]
    if hp[4] == HOLD_KIND_BAND:
        st = stuck if ap[A_TS] > 0.0 else abs(vh) < hp[2]
        holding = band_hold_update(hp, fs[S_HOLD:S_AD], e_hat, st, at_rest, fp)
        if holding:
            gain = hp[5]
    else:
        holding = hold_update(hp, fs[S_HOLD:S_AD], e_hat, vh, at_rest, fp)
    return r - z, e_hat, vh, rdot, fp, fff, holding, stuck, gain


@jit(inline="always")
def output(fc, s, linear):
    """(v, u): the command before and after saturation [V] for the effective opening s [V];
    with ``linear`` and the flow inverse on, s is read as a flow (module notes)."""
    if linear and fc[F_FLOW] != 0.0:
        s = flow_opening(s, fc[F_Q1], fc[F_Q2], fc[F_Q3], fc[F_Q4])
    if fc[F_CENTRE] != 0.0:
        v = centre_inverse(s, fc[F_DF], fc[F_DR])
    else:
        v = fc[F_UREST] + s
    return v, clip(v, fc[F_UMIN], fc[F_UMAX])


class FrontEnd:
    """Settings of the front and back end shared by the observer-based designs.

    Parameters
    ----------
    params : ServoParams, optional
        The model the controller is designed on (piston area, friction, observer model,
        rest voltages). Default: the consistent preset.
    observer : VelocityObserver, optional
        Default ``VelocityObserver(params)`` (model-aided).
    centre : CentreInverse, bool or None
        The valve-centre inverse; True: from `params`; None/False: ``u = u0 + s``.
    friction : FrictionFeedForward, AdaptiveFriction, bool or None
        Friction feed-forward; True: from `params` (ramp 20 um); an
        :class:`~workbench.controllers.adaptive.AdaptiveFriction`: learned levels with the
        stick supervisor; None/False: off.
    hold : InPositionHold, BandHold, bool or None
        In-position hold; True: the defaults; None/False: off.
    flow_inverse : bool
        Read the effective opening as a flow where the controller asks for it (module
        notes). Default False.
    v_ref_max : float
        Clip of the reference velocity [m/s]. Default 0.5.
    u_min, u_max : float
        Command limits [V].
    """

    def __init__(self, params=None, observer=None, centre=True, friction=True, hold=True,
                 v_ref_max: float = 0.5, u_min: float = U_MIN, u_max: float = U_MAX,
                 flow_inverse: bool = False):
        from .pid import _limits

        self.params = ServoParams.coerce(params)
        self.observer = VelocityObserver(self.params) if observer is None else observer
        if not isinstance(self.observer, VelocityObserver):
            raise TypeError(f"observer must be a VelocityObserver, got "
                            f"{type(observer).__name__}")
        self.centre = _piece("centre", centre, CentreInverse,
                             lambda: CentreInverse.from_params(self.params))
        self.friction = _piece("friction", friction, (FrictionFeedForward, AdaptiveFriction),
                               lambda: FrictionFeedForward.from_params(self.params))
        self.hold = _piece("hold", hold, (InPositionHold, BandHold), InPositionHold)
        self.flow_inverse = flag("flow_inverse", flow_inverse)
        self.v_ref_max = number("v_ref_max", v_ref_max, "m/s", positive=True)
        self.u_min, self.u_max = _limits(u_min, u_max)

    def pack(self, u0: float, Ts: float):
        """(fc, fs): the parameter and state blocks for a run from u0 [V] at Ts [s]."""
        u0 = number("u0", u0, "V")
        Ts = number("Ts", Ts, "s", positive=True)
        op, os = self.observer.pack(Ts)
        c = self.centre
        p = self.params
        fr = self.friction
        adaptive = isinstance(fr, AdaptiveFriction)
        fc = np.concatenate([
            [Ts, self.v_ref_max, p.A, 0.0 if c is None else 1.0,
             0.0 if c is None else c.d_forward, 0.0 if c is None else c.d_reverse, u0,
             self.u_min, self.u_max, 1.0 if self.flow_inverse else 0.0, p.q1, p.q2, p.q3,
             p.q4], op,
            FrictionFeedForward.off() if fr is None or adaptive else fr.pack(),
            InPositionHold.off() if self.hold is None else self.hold.pack(p.Fsfmax),
            fr.pack(Ts) if adaptive else AdaptiveFriction.off()])
        fs = np.concatenate([[0.0, 0.0], os, np.zeros(len(HOLD_STATES)),
                             np.zeros(len(ADAPT_STATES))])
        return fc, fs

    @property
    def settings(self) -> dict:
        fr = self.friction
        if fr is None:
            fric = None
        elif isinstance(fr, AdaptiveFriction):
            from dataclasses import asdict
            fric = dict(adaptive=asdict(fr))
        else:
            fric = fr.pack().tolist()
        out = dict(observer=self.observer.settings,
                   centre=None if self.centre is None else self.centre.pack().tolist(),
                   friction=fric,
                   hold=None if self.hold is None else self.hold.pack(self.params.Fsfmax)
                   .tolist(), v_ref_max=self.v_ref_max, u_min=self.u_min, u_max=self.u_max)
        if self.flow_inverse:
            out["flow_inverse"] = True
        return out


def _piece(name, value, cls, default):
    if value is True:
        return default()
    if value is None or value is False:
        return None
    if not isinstance(value, cls):
        kinds = " or ".join(c.__name__ for c in (cls if isinstance(cls, tuple) else (cls,)))
        raise TypeError(f"{name} must be a {kinds}, True, False or None, got "
                        f"{type(value).__name__}")
    return value


class FrontEndController(CompiledController, LinearPart):
    """Base of the observer-based designs: ``cp`` holds the attributes named in
    ``own_params``, then the front end's block (:data:`FRONT_PARAMS`), then
    :meth:`extra_params`; ``cs`` holds ``own_states`` (starting at 0), then the front end's."""

    own_params: tuple = ()
    own_states: tuple = ()
    #: Units of the own parameters and states, and of the block after the front end's.
    own_param_units: dict = {}
    own_state_units: dict = {}
    extra_param_units: dict = {}
    front: FrontEnd

    @property
    def param_units(self) -> dict:
        """Units of the blocks of ``cp``: own, the front end's, the extra block's."""
        return {**self.own_param_units, **FRONT_PARAM_UNITS, **self.extra_param_units}

    @property
    def state_units(self) -> dict:
        """Units of the blocks of ``cs``."""
        return {**self.own_state_units, **FRONT_STATE_UNITS}

    def extra_params(self) -> np.ndarray:
        """Parameters after the front end's block (none by default)."""
        return np.zeros(0)

    def param_layout(self) -> Layout:
        extra = self.extra_params().size
        return Layout(tuple((n, 1) for n in self.own_params) + FRONT_PARAMS.blocks
                      + ((("model", extra),) if extra else ()))

    def state_layout(self) -> Layout:
        return Layout(tuple((n, 1) for n in self.own_states) + FRONT_STATES.blocks)

    @property
    def settings(self) -> dict:
        out = dict(type=type(self).__name__)
        out.update({n: float(getattr(self, n)) for n in self.own_params})
        out.update(self.front.settings)
        return out

    def pack(self, u0: float, Ts: float = 1e-3):
        """(cp, cs) for the kernel, from the command u0 [V] at the sample time Ts [s]."""
        fc, fs = self.front.pack(u0, Ts)
        own = [float(getattr(self, n)) for n in self.own_params]
        return (np.concatenate([own, fc, self.extra_params()]),
                np.concatenate([np.zeros(len(self.own_states)), fs]))
