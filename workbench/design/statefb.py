"""State-feedback design on the linearized plant: design targets -> a controller object.

Design model (:func:`design_model`): :func:`workbench.linearize` at a rest point (forward side,
viscous friction only) reduced to x = [y [m], v [m/s], F = A (Pa - Pb) [N]]. The fourth state of
the full model, the mean chamber pressure, is a slow mode (-0.035 1/s on the consistent preset)
almost cancelled by a zero, and is dropped::

    dy/dt = v,   dv/dt = -(beta/m) v + F/m,   dF/dt = c_y y + c_v v + c_F F + b_u u

with ``c_F`` the mean of the two chambers' leak poles. It is ZOH-discretised at Ts and
augmented with the error integral x_i(k+1) = x_i(k) + Ts (y(k) - r). :func:`lqr` (python-control
``dlqr``, Bryson weights) and :func:`place` (``place``, s-plane poles mapped by z = exp(s Ts))
return a :class:`~workbench.StateFeedback` with the gains, its design record in ``.design``.
The gains are rounded to 8 significant digits (:mod:`workbench._precision`): what LAPACK
returns differs in the last bits from one BLAS kernel to another, and the loops these gains
drive can be chaotic, so the rounding is what makes a design, and every run with it, the same
on every machine.

Examples
--------
>>> c = lqr()
>>> c.gains                       # [V/m, V s/m, V/N, V/(m s)], 8 significant digits
(5962.4625, 24.188929, 0.87930712, 94252.125)
>>> [round(complex(p).real, 1) for p in c.design["poles_s"]]   # [1/s]
[-27.8, -52.1, -64.1, -64.1]
"""
from __future__ import annotations

import numpy as np

from .._checks import number
from .._precision import significant
from ..params import ServoParams

__all__ = ["design_model", "augmented", "lqr", "place"]


def design_model(params=None, y0: float = 0.0):
    """(Ar, Br): the continuous reduced model on [y, v, F] at the rest point at y0 [m]
    (module notes); Br [0, 0, b_u] with b_u [N/(s V)]."""
    from .. import linear

    p = ServoParams.coerce(params)
    lin = linear.linearize(p, float(y0))
    A4, B4 = np.asarray(lin.A), np.asarray(lin.B).ravel()
    row = p.A * (A4[2] - A4[3])
    Ar = np.array([[0.0, 1.0, 0.0],
                   [0.0, A4[1, 1], 1.0 / p.mass],
                   [row[0], row[1], 0.5 * (A4[2, 2] + A4[3, 3])]])
    Br = np.array([0.0, 0.0, p.A * (B4[2] - B4[3])])
    return Ar, Br


def augmented(params=None, Ts: float = 1e-3, y0: float = 0.0):
    """(Aa, Ba): the ZOH design model at Ts [s] with the error integral as a fourth state."""
    import control as ct

    Ts = number("Ts", Ts, "s", positive=True)
    Ar, Br = design_model(params, y0)
    sysd = ct.c2d(ct.ss(Ar, Br.reshape(3, 1), np.eye(3), np.zeros((3, 1))), Ts, "zoh")
    Aa = np.zeros((4, 4))
    Aa[:3, :3] = np.asarray(sysd.A)
    Aa[3, 0] = Ts
    Aa[3, 3] = 1.0
    Ba = np.zeros((4, 1))
    Ba[:3, 0] = np.asarray(sysd.B)[:, 0]
    return Aa, Ba


def _controller(params, Aa, Ba, K, Ts, record, kw):
    """The StateFeedback of gains K, rounded to :data:`~workbench._precision.DESIGN_DIGITS`
    significant digits (the same design on every BLAS kernel), with its closed-loop poles on
    the design model Aa, Ba."""
    from ..controllers.state_feedback import StateFeedback

    K = np.array(significant(K))
    z = np.linalg.eigvals(Aa - Ba @ K[None, :])
    z = z[np.argsort(-np.abs(z), kind="stable")]
    record = dict(record, Ts=Ts, K=K.tolist(), poles_z=z, poles_s=np.log(z.astype(complex)) / Ts)
    return StateFeedback(*K.tolist(), params=params, design=record, **kw)


def lqr(params=None, *, y_s: float = 5e-4, v_s: float = 0.05, F_s: float = 20.0,
        i_s: float = 2e-5, u_s: float = 2.0, Ts: float = 1e-3, **controller_kw):
    """A PVA + I state feedback by discrete LQR with Bryson weights.

    ``Q = diag(1/y_s^2, 1/v_s^2, 1/F_s^2, 1/i_s^2)``, ``R = 1/u_s^2``: the largest acceptable
    deviations of each state and of the command.

    Parameters
    ----------
    params : ServoParams, optional
        Design model (default: the consistent preset).
    y_s : float
        Position scale [m]. Default 0.5 mm.
    v_s : float
        Velocity scale [m/s]. Default 0.05.
    F_s : float
        Force scale [N]. Default 20.
    i_s : float
        Error-integral scale [m s]. Default 2e-5.
    u_s : float
        Command scale [V]. Default 2.
    Ts : float
        Sample time [s].
    **controller_kw
        Passed to :class:`~workbench.StateFeedback` (front end: centre, friction, hold, ...).

    Returns
    -------
    StateFeedback
        Gains rounded to 8 significant digits (module notes); ``.design`` = weights, K and
        the design poles (z and s) of the rounded gains.
    """
    import control as ct

    p = ServoParams.coerce(params)
    scales = dict(y_s=y_s, v_s=v_s, F_s=F_s, i_s=i_s, u_s=u_s)
    for (name, val), unit in zip(scales.items(), ("m", "m/s", "N", "m s", "V")):
        number(name, val, unit, positive=True)
    Aa, Ba = augmented(p, Ts)
    Q = np.diag([1 / y_s ** 2, 1 / v_s ** 2, 1 / F_s ** 2, 1 / i_s ** 2])
    K, _, _ = ct.dlqr(Aa, Ba, Q, np.array([[1 / u_s ** 2]]))
    return _controller(p, Aa, Ba, np.asarray(K, dtype=float).ravel(), Ts,
                       dict(method="lqr", weights=scales), controller_kw)


def place(poles, params=None, *, Ts: float = 1e-3, **controller_kw):
    """A PVA + I state feedback whose design-model closed loop has the given poles.

    Parameters
    ----------
    poles : sequence of 4 complex
        s-plane poles [1/s] (complex ones in conjugate pairs), all with negative real part;
        mapped to z = exp(s Ts) and placed with python-control's ``place``.
    params : ServoParams, optional
        Design model.
    Ts : float
        Sample time [s].
    **controller_kw
        Passed to :class:`~workbench.StateFeedback`.

    Examples
    --------
    >>> c = place([-60 + 110j, -60 - 110j, -50, -30])
    >>> np.round(np.sort_complex(c.design["poles_s"]), 6).tolist()
    [(-60-110j), (-60+110j), (-50+0j), (-30+0j)]
    >>> place([-60, -50, -30])
    Traceback (most recent call last):
    ...
    ValueError: poles must be 4 s-plane poles [1/s], got 3
    """
    import control as ct

    s = np.asarray(poles, dtype=complex).ravel()
    if s.size != 4:
        raise ValueError(f"poles must be 4 s-plane poles [1/s], got {s.size}")
    if np.any(~np.isfinite(s)) or np.any(s.real >= 0):
        raise ValueError(f"poles must be finite with negative real parts [1/s], got "
                         f"{s.tolist()}")
    p = ServoParams.coerce(params)
    Ts = number("Ts", Ts, "s", positive=True)
    Aa, Ba = augmented(p, Ts)
    K = np.asarray(ct.place(Aa, Ba, np.exp(s * Ts)), dtype=float).ravel()
    return _controller(p, Aa, Ba, K, Ts, dict(method="place", poles_target=s), controller_kw)
