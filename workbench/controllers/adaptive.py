"""Friction that the controller learns instead of assumes, and the stick-slip remedies.

Three composable pieces for the observer-based designs (``friction=``, ``hold=`` of
:class:`~workbench.controllers._frontend.FrontEnd`): a stick supervisor with adaptive friction
levels (:class:`AdaptiveFriction`), an in-position hold that never freezes outside the band
(:class:`BandHold`), and, inside the first, a breakaway boost of the force loop.

Stick supervisor
----------------
Whether the slider is stuck is read from the measured position alone (a model-aided velocity
estimate would need the friction law, an extended-state observer sees a velocity whenever the
pressure force changes): a constant-velocity Kalman filter gives y_c [m] and v_c [m/s]; the
slider is taken as stuck once ``|v_c| < v_stick``, and as moving again (a *breakaway*) once the
position has left the point where it stuck by more than ``d_move`` [m] (1 um by default: with
an ideal sensor a breakaway is seen within a fraction of a millisecond) **and** moves by more
than ``v_move Ts`` in the sample (3 mm/s: a slow creep, such as the pre-sliding of the LuGre
bristles under a changing force, does not count; with the rig-like sensors the same settings
hold the band, the robust study measures it). While
stuck, an extended-state observer is told so (its velocity set to 0 and its disturbance to
``-Fp / m0``, the friction that holds the slider), and the controllers freeze their
integrators (the static level below does the work of an integrator there, without winding).

Adaptive friction levels
------------------------
Three levels [N], each learned from what the slider does, with a projection on a box:

* the **static level** ``F_s`` (breakaway): while stuck, the friction holds the measured
  pressure force, so ``F_s >= |Fp|``: ``F_s <- max(F_s, |Fp|)``; at a breakaway the force of
  the last stuck sample is the breakaway force F_b: ``F_s <- F_s + blend (F_b - F_s)``,
  applied once the slider has moved ``d_confirm`` from where it stuck (a creep that sticks
  again before teaches nothing). Projected on ``[fs_lo, fs_hi]``;
* the **in-band kinetic level** ``F_k`` (the friction while the slider moves slowly: Eq. 22's
  ``Fsfmax``, the ``F_stop`` law's ``F_stop``, Stribeck's curve near rest): learned from the
  outcome of each *lurch* (a breakaway from rest that ends stuck again, at the error e1 after
  the error e0): stopped short (``e0 e1 > 0``, ``|e1| > e_tol``) means too little push while
  moving, ``F_k <- F_k + g q (F_s - F_k)``; past the target, too much,
  ``F_k <- F_k - g q F_k``, with ``q = min(1, |e1| / |e0|)``; projected on ``[0, F_s]``;
* the **sliding level** ``F_c`` (Coulomb, above the band): from the extended-state observer's
  disturbance, the friction ``-m0 d_hat`` minus the viscous ``beta v_hat``, averaged
  (``F_c <- F_c + g_slip (.. - F_c)``), projected on ``[0, F_s]``; kept at its initial value
  without an ESO.

Why the estimates converge and stay bounded (the Lyapunov argument of a projection law).
Each update of a level theta with the true value theta* is ``theta+ = Proj(theta + g (m -
theta))`` with a step ``g`` in [0, 1] and a measurement m of theta* (the breakaway force, the
force balance of the ESO), Proj the projection on a box that contains theta*. Projection on a
convex set is non-expansive, so with ``V = (theta - theta*)^2``::

    V+ <= (theta + g (m - theta) - theta*)^2 = ((1 - g)(theta - theta*) + g (m - theta*))^2

which is ``(1 - g)^2 V <= V`` for an exact measurement (m = theta*): V never grows and falls
geometrically while the slider gives measurements; a biased or noisy m moves the estimate
into the range of the measurements, never out of the box. The lower-bound rule
``max(F_s, |Fp|)`` with ``|Fp| < F_s*`` while stuck only moves ``F_s`` towards ``F_s*`` from
below, so V does not grow either; and since the static level cannot fall below what the slider
was seen to hold, a stall short of the target cannot persist (the demand keeps rising to the
largest force held, and the slider breaks away). The lurch rule is a sign update: the outcome
tells on which side of the right in-band level the estimate is, and the step shrinks with the
relative outcome ``q``. Every level stays in its box whatever the measurements (bounded by
construction; the tests feed random garbage to check it).

The feed-forward then uses the level of the regime the slider is in::

    stuck:                 F_ff = F_s sat(e_f / e_db)          (e_f = r - y_c)
    moving, |v_hat| <= Dv: F_ff = F_k sgn(v_hat)
    sliding, |v_hat| > Dv: F_ff = F_c sgn(v_hat) + beta v_hat

Breakaway boost
---------------
A friction law that drops at breakaway (``F_stop``, Stribeck) leaves a force excess
``F_s - F_k`` on the slider the moment it moves: to keep the lurch inside the band the
pressure force must follow within about 2 ms. For ``n_boost`` samples after a breakaway the
controller multiplies its force-loop gain by ``boost`` (the front end's ``gain``).

In-position hold (:class:`BandHold`)
------------------------------------
Entered when the slider is stuck (the supervisor's flag, or ``|v_hat| < v_in`` without one),
``|e_f| < e_in`` and the reference at rest; it holds the pressure force at entry (the slider is
stuck under it, whatever the friction is) with the force-loop gain scaled by ``gain`` (a weak
loop that only keeps the pressures from drifting); it is released as soon as ``|e_f| > e_out``
with ``e_out`` strictly inside the band it serves, or when the reference moves. (The classic
:class:`~workbench.controllers.compensators.InPositionHold` releases at 60 um by default, so
a slider stuck between 50 and 60 um stays frozen outside a 50 um band.)

Examples
--------
>>> import workbench as wb
>>> af = AdaptiveFriction.from_params(wb.ServoParams.consistent())
>>> ap = af.pack(1e-3)
>>> ap.size == len(ADAPT_PARAMS), round(af.fs0, 3)
(True, 31.891)
>>> BandHold(e_out=6e-5)
Traceback (most recent call last):
...
ValueError: e_out must be < band = 5e-05 m (a hold must never freeze outside the band), got 6e-05
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._checks import integer, number
from .._jit import jit
from ..params import ServoParams
from .compensators import clip

__all__ = ["AdaptiveFriction", "BandHold", "supervise", "adaptive_ff", "band_hold_update",
           "record_levels", "stribeck_slope", "learning_pieces", "ADAPT_PARAMS", "ADAPT_STATES",
           "ADAPT_INTERNALS", "ADAPT_UNITS", "ADAPT_PARAM_UNITS", "ADAPT_STATE_UNITS",
           "HOLD_KIND_BAND"]

#: The supervisor's parameter block (a slice of a controller's cp).
ADAPT_PARAMS = ("Ts", "lc1", "lc2", "v_stick", "d_move", "fs_lo", "fs_hi", "blend", "g_lurch",
                "e_tol", "g_slip", "fs0", "fk0", "fc0", "beta", "e_db", "dv", "boost",
                "n_boost", "d_confirm", "v_ff", "v_move")
(A_TS, A_LC1, A_LC2, A_VST, A_DMOVE, A_FSLO, A_FSHI, A_BLEND, A_GLURCH, A_ETOL, A_GSLIP, A_FS0,
 A_FK0, A_FC0, A_BETA, A_EDB, A_DV, A_BOOST, A_NBOOST, A_DCONF, A_VFF,
 A_VMOVE) = range(len(ADAPT_PARAMS))
#: Its state block.
ADAPT_STATES = ("primed", "y_c", "v_c", "stuck", "anchor", "f_s", "f_k", "f_c", "e_brk",
                "lurch", "fp_last", "boost_left", "f_brk", "pending", "z_last")
(AS_PRIMED, AS_YC, AS_VC, AS_STUCK, AS_ANCHOR, AS_FS, AS_FK, AS_FC, AS_EBRK, AS_LURCH,
 AS_FPLAST, AS_BOOST, AS_FBRK, AS_PENDING, AS_ZLAST) = range(len(ADAPT_STATES))
#: The hold block's kind code of :class:`BandHold` (0: the classic InPositionHold).
HOLD_KIND_BAND = 1.0
#: The internals a controller records with adaptive friction (after its own), and their units.
ADAPT_INTERNALS = ("f_s", "f_k", "f_c", "stuck")
ADAPT_UNITS = dict(f_s="N", f_k="N", f_c="N", stuck="-")
#: Units of the two blocks (for the exported C).
ADAPT_PARAM_UNITS = tuple(zip(ADAPT_PARAMS, (
    "s", "-", "1/s", "m/s", "m", "N", "N", "-", "-", "m", "-", "N", "N", "N", "N s/m", "m",
    "m/s", "-", "samples", "m", "m/s", "m/s")))
ADAPT_STATE_UNITS = tuple(zip(ADAPT_STATES, (
    "flag 0/1", "m", "m/s", "flag 0/1", "m", "N", "N", "N", "m", "flag 0/1", "N", "samples",
    "N", "flag 0/1", "m")))


@jit(inline="always")
def record_levels(st, rec, i):
    """Write the learned levels [N] and the stuck flag into rec[i:i + 4] when rec has them
    (a controller with adaptive friction records them after its own internals)."""
    if rec.shape[0] >= i + 4:
        rec[i] = st[AS_FS]
        rec[i + 1] = st[AS_FK]
        rec[i + 2] = st[AS_FC]
        rec[i + 3] = st[AS_STUCK]


@jit(inline="always")
def supervise(ap, st, r, z, fp, vh, fric):
    """Advance the stick supervisor and the adaptive levels (module notes); ap, st: the
    blocks; r, z [m]; fp [N]; vh [m/s]; fric: the friction force the ESO sees [N] (nan
    without an ESO). Returns (stuck, e_f [m], breakaway)."""
    if st[AS_PRIMED] == 0.0:
        st[AS_PRIMED] = 1.0
        st[AS_YC] = z
        st[AS_VC] = 0.0
        st[AS_STUCK] = 1.0
        st[AS_ANCHOR] = z
        st[AS_FS] = ap[A_FS0]
        st[AS_FK] = ap[A_FK0]
        st[AS_FC] = ap[A_FC0]
        st[AS_FPLAST] = fp
        st[AS_ZLAST] = z
    ym = st[AS_YC] + ap[A_TS] * st[AS_VC]           # the position filter
    inn = z - ym
    st[AS_YC] = ym + ap[A_LC1] * inn
    st[AS_VC] = st[AS_VC] + ap[A_LC2] * inn
    was = st[AS_STUCK] != 0.0
    if was:
        stuck = (abs(z - st[AS_ANCHOR]) <= ap[A_DMOVE]
                 or abs(z - st[AS_ZLAST]) < ap[A_VMOVE] * ap[A_TS])
    else:
        stuck = abs(st[AS_VC]) < ap[A_VST]
        if stuck:
            st[AS_ANCHOR] = z
    e_f = r - st[AS_YC]
    brk = was and not stuck
    if stuck:
        st[AS_PENDING] = 0.0                           # stuck again: no breakaway, a creep
        if abs(fp) > st[AS_FS]:
            st[AS_FS] = abs(fp)
        if not was and st[AS_LURCH] != 0.0:          # stuck again after a lurch from rest
            eb = st[AS_EBRK]
            if abs(e_f) > ap[A_ETOL] and eb != 0.0:
                q = min(1.0, abs(e_f) / abs(eb))
                if e_f * eb > 0.0:                     # stopped short: push more in motion
                    st[AS_FK] += ap[A_GLURCH] * q * (st[AS_FS] - st[AS_FK])
                else:                                  # past the target: push less
                    st[AS_FK] -= ap[A_GLURCH] * q * st[AS_FK]
            st[AS_LURCH] = 0.0
    else:
        if brk:
            st[AS_FBRK] = abs(st[AS_FPLAST])           # confirmed once it has really moved
            st[AS_PENDING] = 1.0
            st[AS_EBRK] = e_f
            st[AS_LURCH] = 1.0
            st[AS_BOOST] = ap[A_NBOOST]
        if st[AS_PENDING] != 0.0:
            if abs(z - st[AS_ANCHOR]) > ap[A_DCONF]:
                st[AS_FS] += ap[A_BLEND] * (st[AS_FBRK] - st[AS_FS])
                st[AS_PENDING] = 0.0
        if abs(vh) > ap[A_DV]:
            st[AS_LURCH] = 0.0                         # a travel, not a lurch
            if fric == fric:                           # an ESO's friction (not nan)
                sv = 1.0 if vh > 0.0 else -1.0
                st[AS_FC] += ap[A_GSLIP] * ((fric - ap[A_BETA] * vh) * sv - st[AS_FC])
    st[AS_FS] = clip(st[AS_FS], ap[A_FSLO], ap[A_FSHI])
    st[AS_FK] = clip(st[AS_FK], 0.0, st[AS_FS])
    st[AS_FC] = clip(st[AS_FC], 0.0, st[AS_FS])
    st[AS_STUCK] = 1.0 if stuck else 0.0
    st[AS_FPLAST] = fp
    st[AS_ZLAST] = z
    return stuck, e_f, brk


@jit(inline="always")
def adaptive_ff(ap, st, stuck, e_f, vh):
    """The feed-forward force [N] of the regime the slider is in (module notes)."""
    if stuck:
        return st[AS_FS] * clip(e_f / ap[A_EDB], -1.0, 1.0)
    if abs(vh) <= ap[A_DV]:
        if ap[A_VFF] > 0.0:
            return st[AS_FK] * clip(vh / ap[A_VFF], -1.0, 1.0)
        return st[AS_FK] if vh > 0.0 else -st[AS_FK]
    return (st[AS_FC] if vh > 0.0 else -st[AS_FC]) + ap[A_BETA] * vh


@jit(inline="always")
def band_hold_update(hp, hs, e_f, stuck, at_rest, fp):
    """Advance the band hold; hp = [e_in, e_out, v_in, -, kind, gain], hs = [holding, held
    force [N]]; e_f [m]; stuck and at_rest flags; fp [N]. True while holding."""
    if hs[0] != 0.0:
        if abs(e_f) > hp[1] or not at_rest:
            hs[0] = 0.0
    elif stuck and abs(e_f) < hp[0] and at_rest:
        hs[0] = 1.0
        hs[1] = fp
    return hs[0] != 0.0


@dataclass(frozen=True)
class AdaptiveFriction:
    """Adaptive friction levels with the stick supervisor and the breakaway boost (module
    notes). The initial levels are a prior, not an assumption: each is learned on the run.

    Parameters
    ----------
    fs0, fk0, fc0 : float
        Initial static, in-band kinetic and sliding levels [N], >= 0.
    beta : float
        Viscous coefficient of the sliding feed-forward [N s/m], >= 0.
    Dv : float
        Speed [m/s] above which the slider counts as sliding (the sliding level applies).
    fs_lo, fs_hi : float
        The static level's box [N], 0 < fs_lo < fs_hi. Defaults 2 and 150.
    blend : float
        Step towards the breakaway force at a breakaway, in [0, 1]. Default 0.5.
    d_confirm : float
        A breakaway counts for the static level once the slider has moved this far [m], >=
        d_move. Default 25 um (beyond the LuGre bristles' pre-sliding oscillations).
    v_ff : float
        Speed [m/s] over which the in-band feed-forward ramps from 0 to F_k (0: a sign).
        Default 0.
    v_move : float
        A stuck slider counts as moving only while its position also changes by more than
        ``v_move Ts`` per sample [m/s] (a slow creep, such as pre-sliding, stays stuck).
        Default 3 mm/s.
    g_lurch : float
        Step of the in-band kinetic level per lurch, in [0, 1]. Default 0.5.
    e_tol : float
        A lurch ending within this of the target teaches nothing [m]. Default 20 um.
    g_slip : float
        Averaging step of the sliding level per sample while sliding, in [0, 1]. Default 0.01.
    e_db : float
        Ramp width of the static feed-forward [m]. Default 20 um.
    v_stick : float
        Stuck below this speed of the position filter [m/s]. Default 2 mm/s.
    d_move : float
        Moving again once this far from where it stuck [m]. Default 1 um.
    accel_std, sigma_z : float
        The position filter's white acceleration [m/s^2] and measurement noise [m] (its
        Kalman gain, :func:`~workbench.controllers.observer.kalman_gain`). Defaults 2 and 5.3 um.
    boost : float
        Force-loop gain factor just after a breakaway [-], >= 1. Default 4.
    n_boost : int
        Samples it lasts. Default 6.
    """

    fs0: float
    fk0: float
    fc0: float
    beta: float
    Dv: float
    fs_lo: float = 5.0
    fs_hi: float = 150.0
    blend: float = 0.5
    g_lurch: float = 0.5
    e_tol: float = 2e-5
    g_slip: float = 0.01
    e_db: float = 2e-5
    v_stick: float = 2e-3
    d_move: float = 1e-6
    accel_std: float = 2.0
    sigma_z: float = 5.3e-6
    boost: float = 4.0
    n_boost: int = 6
    d_confirm: float = 2.5e-5
    v_ff: float = 0.0
    v_move: float = 3e-3

    def __post_init__(self):
        for name, unit in (("fs0", "N"), ("fk0", "N"), ("fc0", "N"), ("beta", "N s/m"),
                           ("Dv", "m/s")):
            number(name, getattr(self, name), unit, nonneg=True)
        number("fs_lo", self.fs_lo, "N", positive=True)
        number("fs_hi", self.fs_hi, "N", lo=self.fs_lo)
        for name in ("blend", "g_lurch", "g_slip"):
            number(name, getattr(self, name), "-", lo=0.0, hi=1.0)
        for name in ("e_tol", "e_db", "v_stick", "d_move", "accel_std", "sigma_z"):
            number(name, getattr(self, name), "SI", positive=True)
        number("boost", self.boost, "-", lo=1.0)
        number("v_ff", self.v_ff, "m/s", nonneg=True)
        number("d_confirm", self.d_confirm, "m", lo=self.d_move)
        number("v_move", self.v_move, "m/s", nonneg=True)
        integer("n_boost", self.n_boost, minimum=0)

    @classmethod
    def from_params(cls, params: ServoParams | None = None, **kw) -> "AdaptiveFriction":
        """With the levels of a parameter set as the prior (static ``Fsfmax``, in-band
        ``Fsfmax``, sliding ``Fdf``, ``beta``, ``Dv``)."""
        p = ServoParams.coerce(params)
        return cls(**{**dict(fs0=p.Fsfmax, fk0=p.Fsfmax, fc0=p.Fdf, beta=p.beta, Dv=p.Dv),
                      **kw})

    def pack(self, Ts: float) -> np.ndarray:
        """The block of :data:`ADAPT_PARAMS` for the sample time Ts [s] (Ts > 0: on)."""
        from .observer import kalman_gain

        Ts = number("Ts", Ts, "s", positive=True)
        l1, l2 = kalman_gain(Ts, self.accel_std, self.sigma_z)
        vals = dict(Ts=Ts, lc1=l1, lc2=l2, v_stick=self.v_stick, d_move=self.d_move,
                    fs_lo=self.fs_lo, fs_hi=self.fs_hi, blend=self.blend,
                    g_lurch=self.g_lurch, e_tol=self.e_tol, g_slip=self.g_slip,
                    fs0=min(max(self.fs0, self.fs_lo), self.fs_hi), fk0=self.fk0,
                    fc0=self.fc0, beta=self.beta, e_db=self.e_db, dv=self.Dv,
                    boost=self.boost, n_boost=float(self.n_boost), d_confirm=self.d_confirm,
                    v_ff=self.v_ff, v_move=self.v_move)
        return np.array([vals[n] for n in ADAPT_PARAMS], dtype=float)

    @staticmethod
    def off() -> np.ndarray:
        """The packed block of no supervisor (Ts = 0: off)."""
        return np.zeros(len(ADAPT_PARAMS))


@dataclass(frozen=True)
class BandHold:
    """The in-position hold that never freezes outside the band (module notes).

    Parameters
    ----------
    e_in : float
        Enter when |e_f| is below this [m]. Default 25 um.
    e_out : float
        Release when |e_f| exceeds this [m], in [e_in, band). Default 45 um.
    band : float
        The positioning band the hold serves [m]. Default 50 um.
    v_in : float
        Without a stick supervisor: enter only below this speed estimate [m/s]. Default 2 mm/s.
    gain : float
        Force-loop gain factor while holding [-], in [0, 1]. Default 0.1.
    """

    e_in: float = 2.5e-5
    e_out: float = 4.5e-5
    band: float = 5e-5
    v_in: float = 2e-3
    gain: float = 0.1

    def __post_init__(self):
        number("e_in", self.e_in, "m", positive=True)
        number("band", self.band, "m", positive=True)
        number("e_out", self.e_out, "m", lo=self.e_in)
        if not self.e_out < self.band:
            raise ValueError(f"e_out must be < band = {self.band:g} m (a hold must never freeze "
                             f"outside the band), got {self.e_out!r}")
        number("v_in", self.v_in, "m/s", positive=True)
        number("gain", self.gain, "-", lo=0.0, hi=1.0)

    def pack(self, Fsfmax: float = 0.0) -> np.ndarray:
        """[e_in, e_out, v_in, f_limit (unused: 0), kind, gain] for the front end's hold."""
        return np.array([self.e_in, self.e_out, self.v_in, 0.0, HOLD_KIND_BAND, self.gain])


def stribeck_slope(params: ServoParams | None = None) -> float:
    """The steepest fall of the Stribeck curve with speed [N s/m]:
    ``max_v -(d/dv) (Fs - Fc) exp(-(v/vs)^2) = (Fs - Fc) sqrt(2/e) / vs`` (at v = vs/sqrt 2).

    A loop whose damping at the slider (its velocity gain plus the law's viscous ``sigma2``)
    exceeds it sees no negative damping anywhere on the curve, so slow motion cannot grow into
    stick-slip (the linearised phase-plane argument; lesson 12); a smaller damping leaves a
    band of speeds where the friction pumps energy in.

    Examples
    --------
    >>> round(stribeck_slope(), 1)                # [N s/m], the consistent preset
    208.4
    """
    p = ServoParams.coerce(params)
    return (p.Fs - p.Fc) * math.sqrt(2.0 / math.e) / p.vs


def learning_pieces(params, tuned: str, defaults: dict, omega_o, kw: dict):
    """The keyword arguments of a front-end controller's learning preset (``adaptive()`` of
    the cascade and the sliding mode): `defaults`, replaced by the robust tuning's values
    (:data:`workbench.design.presets.TUNED` ``[tuned]``) and by `kw`; an extended-state
    observer (bandwidth `omega_o` [rad/s], default the preset's), adaptive friction from
    `params` as the prior and the band hold, unless `kw` gives its own."""
    from ..design.presets import TUNED
    from .observer import ExtendedStateObserver
    p = ServoParams.coerce(params)
    base = dict(defaults, omega_o=300.0)
    base.update(TUNED.get(tuned, {}).get("params", {}))
    base.update(kw)
    preset_omega_o = base.pop("omega_o")
    omega_o = preset_omega_o if omega_o is None else omega_o
    base["friction"] = base.get("friction") or AdaptiveFriction.from_params(p)
    base["hold"] = base.get("hold") or BandHold()
    base["observer"] = base.get("observer") or ExtendedStateObserver(p, omega_o)
    base["params"] = p
    return base
