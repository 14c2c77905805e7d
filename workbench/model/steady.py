"""Steady sliding: the friction force a model's own right-hand side gives at constant speed.

A friction law is generated into the model's equations (:mod:`workbench.model.friction`), so
its static curve (the force it opposes to steady sliding at each speed) is read from the
generated model itself rather than restated: with a pressure force pushing the slider along,
the friction is what the pressure force leaves of ``m dv/dt``. The law's own states (LuGre's
bristle deflection) are put at their steady state first (the law's ``settle``).
"""
from __future__ import annotations

import numpy as np

from .._checks import number
from ..options import ModelOptions
from ..params import ServoParams
from .plant import X_PA, X_PB, X_V, Plant

__all__ = ["static_friction"]


def static_friction(speeds, params=None, model=None, *, pressure: float | None = None
                    ) -> np.ndarray:
    """The friction force [N] of the model `model` sliding steadily at each of `speeds` [m/s].

    Read from the generated model's right-hand side at mid-stroke: with a pressure force
    ``Fp`` pushing the slider along (twice the larger static level, ``2 max(Fs, Fsfmax)``, so
    that no law holds it), ``Ff = Fp - m dv/dt``. The friction law's own states are taken at
    their steady state (its :meth:`~workbench.model.friction.FrictionLaw.settle`: LuGre's
    bristles at ``dzb/dt = 0``, by bisection on the model's own rate). A speed inside Eq. 22's
    zero band is taken in the band mode (the slider moving, ``0 < |v| <= Dv``).

    Parameters
    ----------
    speeds : array_like
        Sliding speeds [m/s].
    params : ServoParams, optional
        The rig (default the consistent preset).
    model : ModelOptions or dict, optional
        The model options (default the base model, Eq. 22).
    pressure : float, optional
        Mean chamber pressure [Pa] (absolute) about which the pressure force is set; default
        the rest pressure of the operating point at mid-stroke. The connecting lines' own
        pressures (``Pla``, ``Plb``) follow their chambers.

    Returns
    -------
    numpy.ndarray
        Friction force [N] at each speed, opposing the motion (positive for v > 0).

    Examples
    --------
    >>> import workbench as wb
    >>> p = wb.ServoParams.consistent()
    >>> f = static_friction([0.05, 0.2], p)
    >>> [round(float(x), 3) for x in f]                       # Fsfmax in the band; Eq. 22
    [31.891, 35.278]
    >>> g = static_friction([0.2], p, {"friction": "lugre"})
    >>> s = static_friction([0.2], p, {"friction": "stribeck"})
    >>> bool(abs(g[0] - s[0]) < 1e-6)                         # LuGre's steady state = Stribeck
    True
    """
    params = ServoParams.coerce(params)
    plant = Plant(params, model=ModelOptions.coerce(model))
    op = plant.operating_point(0.0)
    P = op.pressure if pressure is None else number("pressure", pressure, "Pa (absolute)",
                                                     positive=True)
    fp = 2.0 * max(params.Fs, params.Fsfmax)
    dp = fp / params.A
    names = plant.state_names
    out = []
    for v in np.asarray(speeds, dtype=float).ravel():
        x = np.array(op.x, dtype=float)
        x[X_V], x[X_PA], x[X_PB] = v, P + dp / 2, P - dp / 2
        for name, value in (("Pla", x[X_PA]), ("Plb", x[X_PB])):
            if name in names:
                x[names.index(name)] = value
        x = plant.law.settle(plant, x, op.u)      # the law's own states (LuGre's zb)
        out.append(fp - params.mass * plant.rhs(x, op.u)[X_V])
    return np.array(out)
