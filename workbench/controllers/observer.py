"""A compiled velocity observer for controllers that need the slider velocity.

The loop measures the position (possibly noisy and quantised) and the chamber pressures, never
the velocity. Controllers that feed the velocity back (state feedback, the force cascade, the
sliding mode) estimate it with :class:`VelocityObserver`: a steady-state Kalman filter on
x = [y [m], v [m/s]], optionally *model-aided* by the measured pressure force
``Fp = A (Pa - Pb)`` [N] and the friction law of Eq. 22 evaluated on the estimate. (The filterpy
filter of :mod:`workbench.estimation` runs in Python; this one runs inside compiled kernels.)

At sample k, with z(k) the measured position and Fp(k-1) the force over the last interval::

    a     = (Fp(k-1) - Ff_hat) / m      ("force" model; a = 0 for "cv")
    y-    = y_hat + Ts v_hat + Ts^2 a / 2,    v- = v_hat + Ts a
    y_hat = y- + L1 (z - y-),                 v_hat = v- + L2 (z - y-)

with ``Ff_hat`` from Eq. 22 on the estimate: ``Fdf sgn(v) + beta v`` when ``|v_hat| > Dv``;
``Fsfmax sgn(Fp)`` when ``|v_hat| <= Dv`` and ``|Fp| >= Fsfmax``; otherwise the slider is taken
as stuck (a = 0 and the predicted velocity set to 0, as the plant re-sticks). The gain
L = [L1, L2] is the steady-state Kalman gain of the constant-velocity model with white
acceleration noise of std ``accel_std`` [m/s^2] (the Q of filterpy's
``Q_discrete_white_noise``) and measurement noise ``sigma_z`` [m], in closed form
(:func:`kalman_gain`); the same gain serves ideal and noisy sensors. The first call
initialises y_hat = z, v_hat = 0.

Extended-state observer (:class:`ExtendedStateObserver`)
--------------------------------------------------------
The ESO of active disturbance rejection assumes nothing of the friction: it estimates it. Its
model is ``dy/dt = v``, ``dv/dt = b0 Fp + d``, ``dd/dt = 0`` with ``b0 = 1 / m0`` [1/kg] and
the *total disturbance* d [m/s^2] (friction, mass error, the unmodelled rest), so that
``-m0 d_hat`` [N] is the lumped force the slider feels besides the pressure force. Sampled with
the pressure force held over the interval and corrected with the measured position::

    a     = b0 Fp(k-1) + d_hat
    y-    = y_hat + Ts v_hat + Ts^2 a / 2,   v- = v_hat + Ts a
    y_hat = y- + L1 (z - y-),   v_hat = v- + L2 (z - y-),   d_hat = d_hat + L3 (z - y-)

The gain is the bandwidth parametrisation of Gao (2003) in discrete time: the three poles of
the estimation error, the eigenvalues of ``(I - L C) Phi``, all at ``exp(-omega_o Ts)``
(Ackermann's formula on the pair (Phi, C Phi)); omega_o [rad/s] is the one tuning knob.
"""
from __future__ import annotations

import math

import numpy as np

from .._checks import choice, number
from .._jit import jit
from .._precision import significant
from ..params import ServoParams

__all__ = ["VelocityObserver", "ExtendedStateObserver", "observe", "kalman_gain",
           "eso_gains", "OBS_PARAMS", "OBS_STATES", "OBS_PARAM_UNITS", "OBS_STATE_UNITS",
           "MODEL_CV", "MODEL_FORCE", "MODEL_ESO"]

#: Layout of the observer's parameter block (a slice of a controller's cp).
OBS_PARAMS = ("Ts", "l1", "l2", "mass", "Fsfmax", "Fdf", "beta", "Dv", "model", "l3")
#: Layout of its state block (a slice of a controller's cs).
OBS_STATES = ("y_hat", "v_hat", "fp_prev", "primed", "d_hat")
_TS, _L1, _L2, _M, _FSF, _FDF, _BETA, _DV, _MODEL, _L3 = range(len(OBS_PARAMS))
_YH, _VH, _FP, _PRIMED, _DH = range(len(OBS_STATES))
#: Model codes of the observer block: constant velocity, force-aided, extended state.
MODEL_CV, MODEL_FORCE, MODEL_ESO = 0.0, 1.0, 2.0
#: Units of the two blocks (for the exported C).
OBS_PARAM_UNITS = tuple(zip(OBS_PARAMS, ("s", "-", "1/s", "kg", "N", "N", "N s/m", "m/s",
                                         "code 0/1/2: constant velocity, force, ESO",
                                         "1/s^2")))
OBS_STATE_UNITS = tuple(zip(OBS_STATES, ("m", "m/s", "N", "flag 0/1", "m/s^2")))


@jit
def observe(op, os, z, fp):
    """One observer update (compiled): measured position z [m], measured pressure force fp [N]
    at this sample. op: parameters (:data:`OBS_PARAMS`), os: state (:data:`OBS_STATES`,
    updated in place). Returns (y_hat [m], v_hat [m/s]); the ESO's d_hat [m/s^2] is os[4]."""
    if os[_PRIMED] == 0.0:
        os[_YH] = z
        os[_VH] = 0.0
        os[_FP] = fp
        os[_PRIMED] = 1.0
        os[_DH] = -fp / op[_M] if op[_MODEL] == MODEL_ESO else 0.0   # at rest: d balances Fp
        return z, 0.0
    Ts = op[_TS]
    vh = os[_VH]
    a = 0.0
    if op[_MODEL] == MODEL_ESO:
        a = os[_FP] / op[_M] + os[_DH]
    elif op[_MODEL] != MODEL_CV:
        f = os[_FP]
        fs = op[_FSF]
        if abs(vh) > op[_DV]:
            ff = (op[_FDF] if vh > 0.0 else -op[_FDF]) + op[_BETA] * vh
            a = (f - ff) / op[_M]
        elif abs(f) >= fs:
            a = (f - (fs if f > 0.0 else -fs)) / op[_M]
        else:
            vh = 0.0
    ym = os[_YH] + Ts * vh + 0.5 * Ts * Ts * a
    vm = vh + Ts * a
    innov = z - ym
    os[_YH] = ym + op[_L1] * innov
    os[_VH] = vm + op[_L2] * innov
    os[_DH] = os[_DH] + op[_L3] * innov
    os[_FP] = fp
    return os[_YH], os[_VH]


def kalman_gain(Ts: float, accel_std: float, sigma_z: float):
    """Steady-state Kalman gain (L1 [-], L2 [1/s]) of the constant-velocity model.

    The model is filterpy's ``Q_discrete_white_noise`` (acceleration constant over each
    sample, std `accel_std`) with position noise `sigma_z`: the alpha-beta filter of Kalata's
    tracking index ``lam = accel_std Ts^2 / sigma_z``, whose steady state has the closed form
    (Bar-Shalom, Li and Kirubarajan, *Estimation with Applications to Tracking and
    Navigation*, 2001, Sec. 6.5)::

        r  = 4 / (4 + lam + sqrt(lam^2 + 8 lam))        the root of 2 r^2 - (4 + lam) r + 2
        L1 = alpha = 1 - r^2,   L2 = beta / Ts = lam r / Ts

    written as ``alpha = d (2 - d)`` with ``d = 1 - r = sqrt(lam r / 2)``, which keeps its
    digits for small lam. It is the limit of the filter's Riccati recursion run at 50 digits
    to within 2 units in the last place (``tests/controllers/test_compensators.py``), and
    it takes a few scalar operations, so it is the same on every machine: scipy's
    ``solve_discrete_are`` on the same model is 1e-11 off, and its last digits change with
    the BLAS kernel, which the closed loops this observer feeds (chaotic ones among them)
    would amplify.

    Parameters
    ----------
    Ts : float
        Sample time [s].
    accel_std : float
        Std of the white acceleration noise [m/s^2].
    sigma_z : float
        Std of the position measurement noise [m].

    Examples
    --------
    >>> l1, l2 = kalman_gain(1e-3, 2.0, 5.3e-6)
    >>> round(l1, 3), round(l2, 1)
    (0.578, 245.2)
    """
    Ts = number("Ts", Ts, "s", positive=True)
    accel_std = number("accel_std", accel_std, "m/s^2", positive=True)
    sigma_z = number("sigma_z", sigma_z, "m", positive=True)
    lam = accel_std * Ts * Ts / sigma_z
    if not math.isfinite(lam):
        raise ValueError(f"accel_std Ts^2 / sigma_z must be finite, got {lam!r} (accel_std "
                         f"= {accel_std!r} m/s^2, Ts = {Ts!r} s, sigma_z = {sigma_z!r} m)")
    r = 4.0 / (4.0 + lam + math.sqrt(lam * (lam + 8.0)))
    d = math.sqrt(0.5 * lam * r)
    return d * (2.0 - d), lam * r / Ts


class VelocityObserver:
    """Steady-state Kalman velocity observer, model-aided by the pressure force (module notes).

    Parameters
    ----------
    params : ServoParams, optional
        Mass and friction of the model-aided prediction. Default: the consistent preset.
    model : {"force", "cv"}
        "force": prediction with (Fp - Ff_hat) / m; "cv": constant velocity (a = 0).
    accel_std : float
        Std of the white acceleration the filter allows [m/s^2]. Default 2.
    sigma_z : float, optional
        Std of the position noise it is tuned for [m]. Default: the default sensor's effective
        noise, ``SensorModel().sigma`` (5.3 um: 5 um white noise and the 6.1 um code).

    Examples
    --------
    >>> obs = VelocityObserver()
    >>> op, os = obs.pack(1e-3)
    >>> observe(op, os, 0.0, 0.0)          # first call: y_hat = z, v_hat = 0
    (0.0, 0.0)
    >>> [round(float(v), 9) for v in observe(op, os, 1e-5, 0.0)]   # stuck: L1, L2 x innovation
    [5.777e-06, 0.002451734]
    >>> VelocityObserver(model="kalman")
    Traceback (most recent call last):
    ...
    ValueError: model must be one of 'force', 'cv', got 'kalman'
    """

    def __init__(self, params: ServoParams | None = None, model: str = "force",
                 accel_std: float = 2.0, sigma_z: float | None = None):
        from ..simulate.sensors import SensorModel

        self.params = ServoParams.coerce(params)
        self.model = choice("model", model, ("force", "cv"))
        self.accel_std = number("accel_std", accel_std, "m/s^2", positive=True)
        self.sigma_z = (SensorModel().sigma if sigma_z is None
                        else number("sigma_z", sigma_z, "m", positive=True))

    def gains(self, Ts: float):
        """(L1 [-], L2 [1/s]) at the sample time Ts [s]."""
        return kalman_gain(Ts, self.accel_std, self.sigma_z)

    def pack(self, Ts: float):
        """(op, os): the parameter block and a fresh state block for :func:`observe`."""
        l1, l2 = self.gains(Ts)
        p = self.params
        op = np.array([Ts, l1, l2, p.mass, p.Fsfmax, p.Fdf, p.beta, p.Dv,
                       MODEL_FORCE if self.model == "force" else MODEL_CV, 0.0])
        return op, np.zeros(len(OBS_STATES))

    @property
    def settings(self) -> dict:
        return dict(model=self.model, accel_std=self.accel_std, sigma_z=self.sigma_z)

    #: States of :meth:`linear`'s update.
    n_states = 3

    def linear(self, Ts: float):
        """The observer as a linear update in slip without the Coulomb term (for the
        frozen-gain analysis): ``g(xo, y, F) -> (xo_next, y_hat, v_hat)`` with
        xo = [y_hat, v_hat, F_prev] (:attr:`n_states` entries)."""
        l1, l2 = self.gains(Ts)
        m, beta, aided = self.params.mass, self.params.beta, self.model == "force"

        def g(xo, y, F):
            yh, vh, F1 = xo
            acc = (F1 - beta * vh) / m if aided else 0.0
            ym = yh + Ts * vh + 0.5 * Ts * Ts * acc
            vm = vh + Ts * acc
            inn = y - ym
            yn, vn = ym + l1 * inn, vm + l2 * inn
            return np.array([yn, vn, F]), yn, vn
        return g



def eso_gains(Ts: float, omega_o: float) -> np.ndarray:
    """The ESO's gain [L1 [-], L2 [1/s], L3 [1/s^2]] placing the three poles of its estimation
    error at ``exp(-omega_o Ts)`` (module notes), rounded to 8 significant digits (the same
    gains on every BLAS kernel).

    Examples
    --------
    >>> L = eso_gains(1e-3, 300.0)
    >>> [float(v) for v in L]                                  # 8 significant digits
    [0.59343034, 175.4097, 17410.586]
    >>> Phi = np.array([[1, 1e-3, 5e-7], [0, 1, 1e-3], [0, 0, 1]])
    >>> C = np.array([[1.0, 0.0, 0.0]])
    >>> char = np.poly((np.eye(3) - np.outer(L, C)) @ Phi)      # (z - exp(-0.3))^3 to L's digits
    >>> bool(np.allclose(char, np.poly([np.exp(-0.3)] * 3), rtol=0, atol=1e-8))
    True
    """
    Ts = number("Ts", Ts, "s", positive=True)
    omega_o = number("omega_o", omega_o, "rad/s", positive=True)
    Phi = np.array([[1.0, Ts, 0.5 * Ts * Ts], [0.0, 1.0, Ts], [0.0, 0.0, 1.0]])
    CP = np.array([1.0, Ts, 0.5 * Ts * Ts])               # C Phi, C = [1, 0, 0]
    O = np.vstack([CP, CP @ Phi, CP @ Phi @ Phi])
    M = Phi - math.exp(-omega_o * Ts) * np.eye(3)
    # rounded to DESIGN_DIGITS significant digits (workbench._precision): LAPACK's solve and
    # the matrix products differ in the last bits between BLAS kernels, and the ESO drives
    # runs (the ADRC's, the adaptive cascade's) in which such bits grow
    return np.array(significant((M @ M @ M) @ np.linalg.solve(O, np.array([0.0, 0.0, 1.0]))))


class ExtendedStateObserver(VelocityObserver):
    """Extended-state observer on [y, v, d] with the measured pressure force as its input
    (module notes): it estimates the lumped disturbance force, friction included, instead of
    assuming a friction law.

    Parameters
    ----------
    params : ServoParams, optional
        Only the moving mass m0 = ``params.mass`` [kg] is used (b0 = 1/m0). Default: the
        consistent preset.
    omega_o : float
        Observer bandwidth [rad/s]: the estimation error's triple pole. Default 300.
    mass : float, optional
        Override of m0 [kg].

    Examples
    --------
    >>> eso = ExtendedStateObserver(omega_o=300.0)
    >>> op, os = eso.pack(1e-3)
    >>> observe(op, os, 0.0, 20.0)                     # first call: at rest, d = -Fp/m0
    (0.0, 0.0)
    >>> round(float(os[4]), 6)                          # [m/s^2]
    -40.0
    >>> ExtendedStateObserver(omega_o=0.0)
    Traceback (most recent call last):
    ...
    ValueError: omega_o must be > 0 rad/s, got 0.0
    """

    #: States of :meth:`linear`'s update.
    n_states = 4

    def __init__(self, params: ServoParams | None = None, omega_o: float = 300.0,
                 mass: float | None = None):
        self.params = ServoParams.coerce(params)
        self.model = "eso"
        self.omega_o = number("omega_o", omega_o, "rad/s", positive=True)
        self.mass = self.params.mass if mass is None else number("mass", mass, "kg",
                                                                 positive=True)

    def gains(self, Ts: float):
        """(L1 [-], L2 [1/s], L3 [1/s^2]) at the sample time Ts [s]."""
        return tuple(float(v) for v in eso_gains(Ts, self.omega_o))

    def pack(self, Ts: float):
        """(op, os): the parameter block and a fresh state block for :func:`observe`."""
        l1, l2, l3 = self.gains(Ts)
        p = self.params
        op = np.array([Ts, l1, l2, self.mass, p.Fsfmax, p.Fdf, p.beta, p.Dv, MODEL_ESO, l3])
        return op, np.zeros(len(OBS_STATES))

    @property
    def settings(self) -> dict:
        return dict(model="eso", omega_o=self.omega_o, mass=self.mass)

    def linear(self, Ts: float):
        """The ESO as a linear update (exact: it is linear): ``g(xo, y, F) -> (xo_next,
        y_hat, v_hat)`` with xo = [y_hat, v_hat, F_prev, d_hat]."""
        l1, l2, l3 = self.gains(Ts)
        b0 = 1.0 / self.mass

        def g(xo, y, F):
            yh, vh, F1, dh = xo
            acc = b0 * F1 + dh
            ym = yh + Ts * vh + 0.5 * Ts * Ts * acc
            vm = vh + Ts * acc
            inn = y - ym
            yn, vn = ym + l1 * inn, vm + l2 * inn
            return np.array([yn, vn, F, dh + l3 * inn]), yn, vn
        return g
