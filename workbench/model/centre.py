"""The rest state of the continuous valve centre (model option ``centre="continuous"``).

With the continuous centre (:mod:`workbench.symbolic.centre`) the flows do not jump at 5 V,
and at u = 5 V every orifice is shut (S(0) = 0) while each chamber leaks in from the supply
and out to the exhaust over the same overlap L0. With Pa = Pb = P (no force, by the symmetry of
the two lands) each chamber is at rest where its two leaks balance,
``P (Ps - P) = Pe (P - Pe)`` (Eq. 14's law with the paper's densities; the leak geometry
cancels), so the rest state is::

    u = 5 V,    P0 = ((Ps - Pe) + sqrt((Ps - Pe)^2 + 4 Pe^2)) / 2

(519.8 kPa absolute with the default supply, against the paper's centre's 508.7 kPa at
u = 5.0314 V). It is the only rest state with Pa = Pb: any opening adds orifice flow into one
chamber and out of the other and shortens one overlap of each, so the command that holds the
slider is the centre itself, on both sides. The position does not enter (the flows do not
depend on it).
"""
from __future__ import annotations

import math

import numpy as np

from ..params import ServoParams
from .valve import U_CENTRE

__all__ = ["centre_pressure", "centre_rest_state"]


def centre_pressure(params: ServoParams | None = None) -> float:
    """The continuous centre's rest pressure P0 [Pa, absolute] (module notes).

    Examples
    --------
    >>> round(centre_pressure() / 1e3, 1)     # [kPa]
    519.8
    """
    p = ServoParams.coerce(params)
    d = p.Ps - p.Pe
    return 0.5 * (d + math.sqrt(d * d + 4.0 * p.Pe * p.Pe))


def centre_rest_state(params: ServoParams, y0: float, options) -> np.ndarray:
    """The rest state at `y0` [m] of a model with the continuous centre: u = 5 V, both
    chambers at :func:`centre_pressure`, the added states at rest; the same on either side
    (the flows are continuous at 5 V). Inputs as checked by :func:`workbench.operating_point`,
    which calls this and makes the state its operating point."""
    from .variants import module
    P0 = centre_pressure(params)
    return np.array(module(options).rest_state(y0, P0, U_CENTRE, params.vector()), dtype=float)
