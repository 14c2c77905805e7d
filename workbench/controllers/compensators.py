"""Composable compensators for the servo's two static nonlinearities, and the in-position hold.

Each piece is a small frozen dataclass (its parameters, with units, and ``pack()`` to the
float block a controller's ``cp`` carries) and a compiled function the controllers' kernels
call. A controller takes them as arguments (``centre=``, ``friction=``, ``hold=``), so they
combine with any controller family of :mod:`workbench.controllers`.

Valve-centre inverse (:class:`CentreInverse`)
---------------------------------------------
The model's valve has one leak path per chamber that swaps at ``U_CENTRE`` (5 V). At equal
chamber pressures the leaks balance, and the slider is held without flow, at the two rest
voltages ``U_CENTRE + d_f`` (forward side) and ``U_CENTRE - d_r`` (reverse side)
(:func:`workbench.operating_point` with ``side=``; 5.0314 V and 4.9686 V on the consistent
preset). Between them the plant moves the *wrong way* (:func:`workbench.linear.kink_error`):
at 5.01 V, a forward spool, chamber A empties through its gap and the held force is about
-150 N. The inverse maps a signed *effective opening* s [V] to the command::

    u = U_CENTRE + d_f + s    (s >= 0)
    u = U_CENTRE - d_r + s    (s <  0)

so that s = 0 is a rest command, s > 0 drives forward, s < 0 in reverse, and the wrong-way band
(U_CENTRE - d_r, U_CENTRE + d_f) is never commanded (it is jumped over at s = 0).

Friction feed-forward (:class:`FrictionFeedForward`)
----------------------------------------------------
A force [N] from Eq. 22's parameters (``Fsfmax``, ``Fdf``, ``beta``, ``Dv``) added to a demanded
pressure force (or, through a gain [V/N], to a voltage). The switching rule, on the estimated
velocity v_hat [m/s] and the position error e [m]::

    |v_hat| >  Dv (slip):           F_ff = Fdf sgn(v_hat) + beta v_hat
    |v_hat| <= Dv (zero band):      F_ff = Fsfmax sat(e / e_db),  sat(x) = clip(x, -1, 1)

Inside the zero band the full static friction is added towards the target once
``|e| >= e_db``, and a linear ramp to 0 inside ``+/-e_db`` (instead of a sign switch) keeps the
demand continuous in e and lets the slider re-stick within ``+/-e_db``: there the demanded force
falls inside the stick band (-Fsfmax, Fsfmax). The ramp width must stay a few sensor-noise
widths above the sensor's (5.3 um) or the valve chatters. Note the rule's known weakness: it
feeds Fsfmax forward whenever |v_hat| <= Dv, also while the slider is still braking in the band.
The compensation is only as good as ``Fsfmax``: a static friction the controller *under*-
estimates leaves the slider stuck short of the target (``analysis design``'s robustness note).

In-position hold (:class:`InPositionHold`)
------------------------------------------
Entered when ``|r - y_hat| < e_in``, ``|v_hat| < v_in`` and the reference is at rest; the
controller then freezes the demanded force at the pressure force at entry, clipped to
``+/- f_frac Fsfmax`` (so the slider stays stuck), and stops its integrators; left when
``|r - y_hat| > e_out`` or the reference moves. Without it the friction ramp turns sensor noise
into valve chatter at rest.

Examples
--------
>>> import workbench as wb
>>> c = CentreInverse.from_params(wb.ServoParams.consistent())
>>> round(c.d_forward, 4), round(c.d_reverse, 4)        # [V]
(0.0314, 0.0314)
>>> c(0.0), round(c(-1e-9), 4)                           # s = 0+ and 0-: the two rest voltages
(5.031367381600718, 4.9686)
>>> f = FrictionFeedForward.from_params(wb.ServoParams.consistent())
>>> f(1e-5, 0.0), f(1e-3, 0.0), round(f(0.0, 0.2), 3)   # [N]: ramp, full, slip
(15.9455, 31.891, 35.278)
"""
from __future__ import annotations

import functools

from dataclasses import astuple, dataclass, fields

import numpy as np

from .._checks import number
from .._jit import jit
from ..model.valve import U_CENTRE, U_MAX, U_MIN
from ..params import ServoParams

__all__ = ["CentreInverse", "FrictionFeedForward", "InPositionHold", "centre_inverse",
           "friction_ff", "hold_update", "reference_rate", "clip", "flow_opening", "HOLD_STATES",
           "HOLD_PARAMS"]


@jit(inline="always")
def clip(x, lo, hi):
    """x limited to [lo, hi]."""
    return lo if x < lo else (hi if x > hi else x)


@jit(inline="always")
def centre_inverse(s, d_f, d_r):
    """Command u [V] for the effective opening s [V] (jumps over the wrong-way band)."""
    if s >= 0.0:
        return U_CENTRE + d_f + s
    return U_CENTRE - d_r + s


@jit(inline="always")
def friction_ff(fp, e, v_hat):
    """Friction feed-forward force [N] (module rule); fp = [Fsfmax, Fdf, beta, Dv, e_db, on]
    [N, N, N s/m, m/s, m, -], e [m], v_hat [m/s]. 0 when fp[5] == 0 (off)."""
    if fp[5] == 0.0:
        return 0.0
    if abs(v_hat) > fp[3]:
        return (fp[1] if v_hat > 0.0 else -fp[1]) + fp[2] * v_hat
    if fp[4] > 0.0:
        x = clip(e / fp[4], -1.0, 1.0)
    else:
        x = 1.0 if e > 0.0 else (-1.0 if e < 0.0 else 0.0)
    return fp[0] * x


#: State block of the hold: [holding (0/1), held force [N]].
HOLD_STATES = ("holding", "f_hold")
#: Parameter block of a hold: the entry and release errors [m], the entry speed [m/s], the
#: held force's limit [N], the kind (0: :class:`InPositionHold`, 1:
#: :class:`~workbench.controllers.adaptive.BandHold`) and the force-loop gain factor while
#: holding [-].
HOLD_PARAMS = ("e_in", "e_out", "v_in", "f_limit", "kind", "gain")


@jit(inline="always")
def flow_opening(s, q1, q2, q3, q4):
    """The valve opening [V] (signed, |a| <= 5) whose measured flow ``q(a)`` (Eq. 4's
    polynomial [L/min]) equals ``q1 |s|``: the effective opening s [V] read in volts of the
    valve's small-opening flow gain (flow linearisation). Beyond the full flow, 5 V."""
    target = q1 * abs(s)
    if target <= 0.0:
        a = 0.0
    elif target >= (((q4 * 5.0 + q3) * 5.0 + q2) * 5.0 + q1) * 5.0:
        a = 5.0
    else:
        lo = 0.0
        hi = 5.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if (((q4 * mid + q3) * mid + q2) * mid + q1) * mid < target:
                lo = mid
            else:
                hi = mid
        a = 0.5 * (lo + hi)
    return a if s >= 0.0 else -a


@jit(inline="always")
def hold_update(hp, hs, e_hat, v_hat, at_rest, fp):
    """Advance the in-position hold; hp = [e_in, e_out, v_in, f_limit] [m, m, m/s, N]
    (e_in <= 0: off), hs = :data:`HOLD_STATES` (updated), e_hat = r - y_hat [m], v_hat
    [m/s], at_rest: the reference is not moving, fp the pressure force [N]. True while
    holding (the demanded force is then hs[1])."""
    if hp[0] <= 0.0:
        return False
    if hs[0] != 0.0:
        if abs(e_hat) > hp[1] or not at_rest:
            hs[0] = 0.0
    elif abs(e_hat) < hp[0] and abs(v_hat) < hp[2] and at_rest:
        hs[0] = 1.0
        hs[1] = clip(fp, -hp[3], hp[3])
    return hs[0] != 0.0


@jit(inline="always")
def reference_rate(cs, i, r, Ts, v_max):
    """Reference velocity [m/s] by the backward difference of r [m], clipped to +/- v_max
    [m/s]; cs[i] holds the previous r and cs[i + 1] whether it is set (both updated)."""
    if cs[i + 1] == 0.0:
        cs[i] = r
        cs[i + 1] = 1.0
    rdot = clip((r - cs[i]) / Ts, -v_max, v_max)
    cs[i] = r
    return rdot


@functools.lru_cache(maxsize=64)
def _rest_offsets(params, y0):
    """(forward rest voltage - U_CENTRE, U_CENTRE - reverse rest voltage) [V] at y0 [m]: two
    operating-point solves, kept per (params, y0), since every front-end controller built
    during a tuning asks for the same ones."""
    from ..model.operating import operating_point

    uf = operating_point(params, y0, "forward").u
    ur = operating_point(params, y0, "reverse").u
    return uf - U_CENTRE, U_CENTRE - ur


@dataclass(frozen=True)
class CentreInverse:
    """The inverse of the valve's centre region (module notes).

    Parameters
    ----------
    d_forward : float
        Forward rest voltage minus U_CENTRE [V], >= 0.
    d_reverse : float
        U_CENTRE minus the reverse rest voltage [V], >= 0.

    Examples
    --------
    >>> CentreInverse(0.03, 0.03)(np.array([-0.5, 0.0, 0.5])).round(3).tolist()
    [4.47, 5.03, 5.53]
    >>> CentreInverse(-0.1, 0.0)
    Traceback (most recent call last):
    ...
    ValueError: d_forward must be in [0, 5] V, got -0.1
    """

    d_forward: float
    d_reverse: float

    def __post_init__(self):
        for name in ("d_forward", "d_reverse"):
            object.__setattr__(self, name, number(name, getattr(self, name), "V", lo=0.0,
                                                  hi=U_CENTRE - U_MIN))

    @classmethod
    def from_params(cls, params: ServoParams | None = None, y0: float = 0.0) -> "CentreInverse":
        """The rest voltages of the model at y0 [m] (:func:`workbench.operating_point`)."""
        return cls(*_rest_offsets(ServoParams.coerce(params), number("y0", y0, "m")))

    @property
    def s_range(self):
        """(s_min, s_max) [V]: the effective openings that map into [U_MIN, U_MAX]."""
        return U_MIN - (U_CENTRE - self.d_reverse), U_MAX - (U_CENTRE + self.d_forward)

    def opening(self, u: float) -> float:
        """The effective opening s [V] whose command is u [V] (0 inside the wrong-way band,
        which no opening maps to)."""
        u = number("u", u, "V")
        if u >= U_CENTRE + self.d_forward:
            return u - U_CENTRE - self.d_forward
        if u <= U_CENTRE - self.d_reverse:
            return u - U_CENTRE + self.d_reverse
        return 0.0

    def pack(self) -> np.ndarray:
        """[d_forward, d_reverse] [V]."""
        return np.array([self.d_forward, self.d_reverse])

    def __call__(self, s):
        """u [V] for s [V] (numpy, vectorised)."""
        s = np.asarray(s, dtype=float)
        out = np.where(s >= 0.0, U_CENTRE + self.d_forward + s, U_CENTRE - self.d_reverse + s)
        return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class FrictionFeedForward:
    """Friction feed-forward from Eq. 22's parameters (module notes for the switching rule).

    Parameters
    ----------
    Fsfmax : float
        Static friction [N] fed forward in the zero band.
    Fdf : float
        Coulomb (dynamic) friction [N] fed forward in slip.
    beta : float
        Viscous coefficient [N s/m].
    Dv : float
        Half-width of the zero-velocity band [m/s].
    e_db : float
        Width of the ramp of the static part [m]. Default 2e-5 (20 um).
    """

    Fsfmax: float
    Fdf: float
    beta: float
    Dv: float
    e_db: float = 2e-5

    def __post_init__(self):
        for f, unit in zip(fields(self), ("N", "N", "N s/m", "m/s", "m")):
            object.__setattr__(self, f.name, number(f.name, getattr(self, f.name), unit,
                                                    nonneg=True))

    @classmethod
    def from_params(cls, params: ServoParams | None = None, e_db: float = 2e-5,
                    scale: float = 1.0) -> "FrictionFeedForward":
        """From a parameter set; `scale` [-] multiplies the three forces (an over- or
        under-estimate of the friction, for robustness studies)."""
        p = ServoParams.coerce(params)
        scale = number("scale", scale, "-", nonneg=True)
        return cls(scale * p.Fsfmax, scale * p.Fdf, scale * p.beta, p.Dv, e_db)

    #: Units of :meth:`pack`'s entries (for the exported C).
    UNITS = (("Fsfmax", "N"), ("Fdf", "N"), ("beta", "N s/m"), ("Dv", "m/s"), ("e_db", "m"),
             ("on", "flag 0/1"))

    def pack(self) -> np.ndarray:
        """[Fsfmax, Fdf, beta, Dv, e_db, 1] (the last entry: on)."""
        return np.array(astuple(self) + (1.0,))

    @staticmethod
    def off() -> np.ndarray:
        """The packed block of no feed-forward."""
        return np.zeros(6)

    def __call__(self, e: float, v_hat: float) -> float:
        """F_ff [N] for the error e [m] and the velocity estimate v_hat [m/s]."""
        return float(friction_ff(self.pack(), float(e), float(v_hat)))


@dataclass(frozen=True)
class InPositionHold:
    """The in-position hold (module notes).

    Parameters
    ----------
    e_in : float
        Enter when |r - y_hat| is below this [m]. Default 3e-5 (30 um).
    e_out : float
        Leave when |r - y_hat| exceeds this [m] (>= e_in). Default 6e-5.
    v_in : float
        Enter only below this speed estimate [m/s]. Default 2e-3.
    f_frac : float
        The held force is clipped to +/- f_frac Fsfmax [-], in (0, 1). Default 0.9.
    """

    e_in: float = 3e-5
    e_out: float = 6e-5
    v_in: float = 2e-3
    f_frac: float = 0.9

    def __post_init__(self):
        number("e_in", self.e_in, "m", positive=True)
        number("e_out", self.e_out, "m", lo=self.e_in)
        number("v_in", self.v_in, "m/s", positive=True)
        number("f_frac", self.f_frac, "-", positive=True, hi=1.0)

    #: Units of :meth:`pack`'s entries and of the state block (for the exported C).
    UNITS = (("e_in", "m"), ("e_out", "m"), ("v_in", "m/s"), ("f_limit", "N"),
             ("kind", "code 0/1: InPositionHold, BandHold"), ("gain", "-"))
    STATE_UNITS = (("holding", "flag 0/1"), ("f_hold", "N"))

    def pack(self, Fsfmax: float) -> np.ndarray:
        """[e_in, e_out, v_in, f_frac Fsfmax, kind 0, gain 1] (:data:`HOLD_PARAMS`) for
        :func:`hold_update`."""
        return np.array([self.e_in, self.e_out, self.v_in, self.f_frac * Fsfmax, 0.0, 1.0])

    @staticmethod
    def off() -> np.ndarray:
        """The packed block of no hold."""
        return np.zeros(len(HOLD_PARAMS))
