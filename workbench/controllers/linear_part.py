"""The linear part of a controller, for the one loop analysis of
:mod:`workbench.linear.controller_loop` (:func:`workbench.linear.loop_analysis`, also
:func:`workbench.design.loop_analysis`).

A controller's *linear part* is its law with the saturation, the friction feed-forward, the
in-position hold and the valve-centre inverse removed (on the forward side the centre inverse
is ``u = u_op + s``, the same linear model), at r = 0, as a discrete state-space system from the
measurements m = [y [m], F = A (Pa - Pb) [N]] to the command deviation u [V]. It is written once
as a plain update ``f(xc, m) -> (xc_next, u)`` and turned into matrices here by evaluating it on
unit vectors (exact, because it is linear).
"""
from __future__ import annotations

import numpy as np

__all__ = ["matrices", "LinearPart", "N_LIN_MEAS"]

#: Number of measurements of the linear part: [y, F].
N_LIN_MEAS = 2


def matrices(f, nxc: int, nm: int = N_LIN_MEAS):
    """(Ac, Bc, Cc, Dc) of a linear update ``f(xc, m) -> (xc_next, u)``.

    Examples
    --------
    >>> Ac, Bc, Cc, Dc = matrices(lambda x, m: (np.array([x[0] + m[0]]), -2.0 * m[0] + x[0]), 1)
    >>> Ac.tolist(), Bc.tolist(), Cc.tolist(), Dc.tolist()
    ([[1.0]], [[1.0, 0.0]], [1.0], [-2.0, 0.0])
    """
    Ac = np.zeros((nxc, nxc))
    Bc = np.zeros((nxc, nm))
    Cc = np.zeros(nxc)
    Dc = np.zeros(nm)
    for i in range(nxc):
        xc = np.zeros(nxc)
        xc[i] = 1.0
        xn, u = f(xc, np.zeros(nm))
        Ac[:, i] = xn
        Cc[i] = u
    for j in range(nm):
        m = np.zeros(nm)
        m[j] = 1.0
        xn, u = f(np.zeros(nxc), m)
        Bc[:, j] = xn
        Dc[j] = u
    return Ac, Bc, Cc, Dc


class LinearPart:
    """Mixin (and the protocol) of controllers with a linear part: ``linear_part(Ts)`` and the
    frozen-gain analysis :meth:`loop_analysis` (:func:`workbench.linear.loop_analysis`).

    Subclasses implement :meth:`linear_part`; :class:`~workbench.IncrementalPID`,
    :class:`~workbench.PositionalPID` and the front-end controllers
    (:class:`~workbench.StateFeedback`, :class:`~workbench.ForceCascade`,
    :class:`~workbench.SlidingMode`, :class:`~workbench.ADRC`) do.

    Examples
    --------
    >>> import workbench as wb
    >>> isinstance(wb.IncrementalPID.table4(), LinearPart)
    True
    """

    def linear_part(self, Ts: float = 1e-3):
        """(Ac, Bc, Cc, Dc): the discrete linear part at the sample time Ts [s] (module
        :mod:`workbench.controllers.linear_part`)."""
        raise NotImplementedError(f"{type(self).__name__} does not define linear_part(Ts)")

    def loop_analysis(self, params=None, y0=(-0.09, 0.0, 0.09), Ts: float = 1e-3):
        """Margins at the plant input and closed-loop poles on the plant linearized at the
        positions y0 [m] (:func:`workbench.linear.loop_analysis`)."""
        from ..linear.controller_loop import loop_analysis
        return loop_analysis(self, params, y0, Ts)
