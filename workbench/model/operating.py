"""Operating points at rest: the state and valve voltage at which the plant stays put.

At rest (v = 0) with no net pressure force (Pa = Pb = P) the chamber pressures stay constant
only if each chamber's leak balances its orifice flow. On the forward side (u > 5 V, opening
a = u - 5) chamber A is fed through the orifice and leaks to the exhaust through the gap,
chamber B is fed by the supply-side gap and vents through its orifice:

    orifice(Ps -> P) = gap(P -> Pe)   and   gap(Ps -> P) = orifice(P -> Pe).

Two equations in (P, u). The flows do not depend on the position, so (P, u) is the same at
every y0; only the volumes (and with them the dynamics) change along the stroke. The reverse
side is the mirror image (u < 5 V).

How it is solved
----------------
Every orifice flow is ``K(a) Pup psi(Pdown/Pup)`` with the conductance ``K(a)`` proportional
to the measured valve flow q(a) (Eq. 4) and every gap leak is ``G(a) Pdown (Pup - Pdown)``
with ``G(a) = pi d_s gap^3 / (96 R T mu (L0 + a x_max/5))``. Dividing each balance by G
leaves the two balances as

    K/G = Pe (P - Pe) / (Ps psi(P/Ps))      (chamber A: rises from 0 at Pe to inf at Ps)
    K/G = (Ps - P) / psi(Pe/P)               (chamber B: falls from inf at Pe to 0 at Ps)

so the rest pressure P* is where the two curves cross, one root in (Pe, Ps) that depends on
Ps, Pe and kappa only, and the opening is where the valve reaches the conductance ratio
K(a)/G(a) = sigma* that P* needs: ``q(a) (L0 + a x_max/5) = sigma* cG/cK``, one scalar
equation in a, solved for its smallest root in (0, 5] V by a log-spaced scan (down to 1e-300 V)
and bracketing. Both roots are bracketed by construction, so nothing depends on a starting
guess or on the scale of the leak.

When that opening is above 1e-9 V the result is polished with the generated model's own flows
(the nested bracketing used since the first version, which also keeps the presets' operating
points and the figures bit-identical): the returned state is then a rest state of exactly the
functions the simulator integrates.

When there is none
------------------
A rest state exists on a side if and only if the valve reaches the ratio sigma* at some opening
up to 5 V (the command range is 0-10 V). It does not when the gap leak is too large for the
valve (a wide gap, a large spool, a thin gas, a small valve flow C q(a)):
:class:`~workbench.errors.OperatingPointError` says so, with the shortfall. A leak too small
to resolve is not a failure: with ``gap = 1e-12`` m the opening is about 3e-23 V, below the
resolution of u near 5 V, so ``u`` is 5.0 exactly and :attr:`OperatingPoint.opening` keeps
the opening.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .. import _generated as g
from .._checks import choice, number
from ..errors import OperatingPointError
from ..options import ModelOptions
from ..params import ServoParams
from .centre import centre_rest_state
from .valve import U_CENTRE

__all__ = ["OperatingPoint", "operating_point", "OperatingPointError", "A_MAX", "A_POLISH"]

#: Largest opening |u - 5| [V]: the command range is 0-10 V.
A_MAX = 5.0
#: Openings below this [V] are not polished with the generated flows (u - 5 loses its digits).
A_POLISH = 1e-9


@dataclass(frozen=True)
class OperatingPoint:
    """A state at rest with balanced leaks.

    Attributes
    ----------
    x : numpy.ndarray
        State [y [m], v [m/s], Pa [Pa], Pb [Pa], ...]: the model's whole state vector (the
        states a model option adds at their rest values).
    u : float
        Valve command [V] that holds it.
    side : str
        Valve side the balance is on: ``"forward"`` (u > 5 V) or ``"reverse"`` (u < 5 V).
    params : ServoParams
        The parameters it was computed for.
    opening : float
        Valve opening |u - 5| [V] of the balance, kept apart from `u` because for a tiny leak
        it is below the float resolution of u near 5 V (nan when not given).
    options : ModelOptions
        The model it is a rest state of (:class:`workbench.ModelOptions`; default the base
        model).
    """

    x: np.ndarray
    u: float
    side: str
    params: ServoParams
    opening: float = math.nan
    options: ModelOptions = field(default_factory=ModelOptions)

    @property
    def y0(self) -> float:
        """Slider position [m]."""
        return float(self.x[0])

    @property
    def pressure(self) -> float:
        """Common chamber pressure [Pa] (absolute)."""
        return float(self.x[2])

    def __repr__(self):
        return (f"OperatingPoint(y0={self.y0:.4g} m, P={self.pressure:.6g} Pa, "
                f"u={self.u:.6g} V, side={self.side!r})")


# ---------------------------------------------------------------- reduced balance
def _psi(pd: float, pu: float, kappa: float) -> float:
    """Orifice flow function of the generated model for downstream/upstream pressures pd <= pu:
    sqrt((r^(2/k) - r^((k+1)/k)) / (k - 1)) with r = pd/pu, held at the critical ratio b
    below it (choked). Written with log1p/expm1 so that r close to 1 keeps its digits."""
    b = (2.0 / (kappa + 1.0)) ** (kappa / (kappa - 1.0))
    lr = math.log1p((pd - pu) / pu)
    if lr < math.log(b):
        lr = math.log(b)
    return math.sqrt(math.exp(2.0 / kappa * lr) * -math.expm1((kappa - 1.0) / kappa * lr)
                     / (kappa - 1.0))


def _rest_pressure(Ps: float, Pe: float, kappa: float) -> tuple[float, float]:
    """The common rest pressure P* [Pa] and the conductance ratio sigma* = K/G [Pa] it needs:
    the crossing of chamber A's and chamber B's balance curves (module docstring)."""
    def crossing(P):           # Pe (P - Pe) psi(Pe/P) - Ps psi(P/Ps) (Ps - P): < 0 at Pe, > 0 at Ps
        return Pe * (P - Pe) * _psi(Pe, P, kappa) - Ps * _psi(P, Ps, kappa) * (Ps - P)
    P = brentq(crossing, Pe, Ps, xtol=1e-12 * (Ps - Pe), rtol=1e-15, maxiter=400)
    return P, (Ps - P) / _psi(Pe, P, kappa)


def _coefficients(params: ServoParams) -> tuple[float, float]:
    """(cK, cG): K(a) = cK q(a) [kg/(s Pa)] and G(a) = cG / (L0 + a x_max/5) [kg/(s Pa^2)]."""
    p = params
    cK = 1e-3 * math.sqrt(2.0) * p.C * p.area_k * math.sqrt(p.kappa) / (p.p_flow_test
                                                                          * math.sqrt(p.R))
    cG = math.pi * p.d_s * p.gap ** 3 / (96.0 * p.R * p.T * p.mu)
    return cK, cG


def _phi(params: ServoParams, a):
    """q(a) (L0 + a x_max/5) [L/min m]: the valve's conductance ratio K/G in units of cG/cK."""
    p = params
    return (((p.q4 * a + p.q3) * a + p.q2) * a + p.q1) * a * (p.L0 + 0.2 * a * p.x_max)


#: Openings [V] scanned for the first crossing: log-spaced from 1e-300 V, linear near 5 V.
_A_GRID = np.unique(np.concatenate([np.geomspace(1e-300, 1e-3, 600),
                                    np.linspace(1e-3, A_MAX, 5001)]))


def _reduced(params: ServoParams, side: str) -> tuple[float, float, float]:
    """(opening a [V], rest pressure P [Pa], sigma*) from the reduced balance, or an
    :class:`OperatingPointError` naming the physical condition that fails."""
    P, sigma = _rest_pressure(params.Ps, params.Pe, params.kappa)
    cK, cG = _coefficients(params)
    target = sigma * cG / cK                      # phi(a) must reach this
    if not (math.isfinite(target) and target >= 0.0):
        raise OperatingPointError(
            f"no rest state on the {side} side: the valve-to-leak conductance ratio is not "
            f"finite (gap = {params.gap:g} m, C = {params.C:g}, area_k = {params.area_k:g})",
            side=side)
    if target == 0.0:                             # a leak below float range: u = 5 V exactly
        return 0.0, P, sigma
    phi = _phi(params, _A_GRID)
    hit = np.flatnonzero(phi >= target)
    if hit.size == 0:
        best = float(np.max(phi)) / target
        a_best = float(_A_GRID[int(np.argmax(phi))])
        raise OperatingPointError(
            f"no rest state on the {side} side: the gap leak outweighs the valve's orifice "
            f"flow at every opening up to {A_MAX:g} V (at best {max(best, 0.0):.3g} of the "
            f"valve-to-leak conductance ratio that equal chamber pressures of {P:.6g} Pa need, "
            f"at |u - 5| = {a_best:.3g} V; gap = {params.gap:g} m, d_s = {params.d_s:g} m, "
            f"mu = {params.mu:g} Pa s): a smaller gap or a larger valve flow (C, q1..q4) "
            f"gives one", side=side, shortfall=max(best, 0.0))
    k = int(hit[0])
    if phi[k] == target:
        return float(_A_GRID[k]), P, sigma
    lo = float(_A_GRID[k - 1]) if k > 0 else 0.0
    a = brentq(lambda x: _phi(params, x) - target, lo, float(_A_GRID[k]),
               xtol=1e-300, rtol=1e-14, maxiter=400)
    return a, P, sigma


# ---------------------------------------------------------------- polish with generated flows
def _balance(p, side):
    """Return (Pa_eq(a), Pb_eq(a)) solvers: the chamber pressures at which each chamber's net
    flow vanishes at opening a, with v = 0."""
    Ps, Pe = p[3], p[4]
    fn = g.flows_forward if side == "forward" else g.flows_reverse
    sgn = 1.0 if side == "forward" else -1.0

    def p_eq(a, which):
        u = U_CENTRE + sgn * a

        def net(P):
            x = (0.0, 0.0, P, Ps) if which == 0 else (0.0, 0.0, Pe, P)
            return fn(x, u, p)[which]
        lo, hi = Pe * (1 + 1e-12), Ps * (1 - 1e-12)
        return brentq(net, lo, hi, xtol=1e-9, rtol=1e-14)
    return p_eq


def _polished(params: ServoParams, side: str) -> tuple[float, float]:
    """(a, P) by nested bracketing on the generated flows over a in (1e-9, 5] V. Raises
    ValueError/RuntimeError when a bracket does not hold (a tiny or huge leak)."""
    p_eq = _balance(params.vector(), side)

    def mismatch(a):
        return p_eq(a, 0) - p_eq(a, 1)
    a = brentq(mismatch, A_POLISH, A_MAX, xtol=1e-15, rtol=1e-14)
    return a, 0.5 * (p_eq(a, 0) + p_eq(a, 1))


def operating_point(params: ServoParams | None = None, y0: float = 0.0,
                    side: str = "forward", model=None) -> OperatingPoint:
    """The rest state with balanced leaks at slider position `y0`.

    Parameters
    ----------
    params : ServoParams, optional
        Parameters (default: the consistent preset).
    y0 : float
        Slider position [m], 0 = mid-stroke; inside the stroke (-stroke/2, +stroke/2).
    side : {"forward", "reverse"}
        Valve side of the balance. The model has a kink at u = 5 V where the leak paths swap,
        so each side has its own operating point: u slightly above 5 V (forward) or below.
    model : ModelOptions or dict, optional
        The model (:class:`workbench.ModelOptions`; default the base model). The balance is
        the valve's; the states an option adds take their rest values (e.g. the spool's
        effective command equals u).

    Returns
    -------
    OperatingPoint

    Raises
    ------
    OperatingPointError
        No rest state on that side: the gap leak outweighs the valve's orifice flow at every
        opening up to 5 V (see the module docstring). A :class:`ValueError`.

    Notes
    -----
    With the continuous valve centre (``model={"centre": "continuous"}``) the rest state is
    the centre itself, u = 5 V with both chambers at
    :func:`workbench.model.centre.centre_pressure`, the same on both sides
    (:mod:`workbench.model.centre`).

    Examples
    --------
    >>> import workbench as wb
    >>> op = wb.operating_point(wb.ServoParams.consistent(), y0=0.0)
    >>> op.side, 5.0 < op.u < 5.1
    ('forward', True)
    >>> round(op.pressure / 1e3, 1)    # [kPa]
    508.7
    >>> wb.operating_point(wb.ServoParams.consistent().replace(gap=1e-12)).u   # no leak
    5.0
    """
    params = ServoParams.coerce(params)
    y0 = number("y0", y0, "m")
    if abs(y0) >= params.y_max:
        raise ValueError(f"y0 must be inside the stroke (-{params.y_max:g}, {params.y_max:g}) m, "
                         f"got {y0}")
    side = choice("side", side, ("forward", "reverse"))
    options = ModelOptions.coerce(model)
    if options.centre == "continuous":     # the rest state is the centre, on either side
        return OperatingPoint(x=centre_rest_state(params, y0, options), u=U_CENTRE, side=side,
                              params=params, opening=0.0, options=options)
    a, P, _ = _reduced(params, side)
    if a > A_POLISH:
        try:
            a2, P2 = _polished(params, side)
        except (ValueError, RuntimeError):
            pass
        else:      # the generated flows agree with the reduced balance: use theirs
            if abs(a2 - a) <= 1e-7 * a and abs(P2 - P) <= 1e-7 * (params.Ps - params.Pe):
                a, P = a2, P2
    u = U_CENTRE + a if side == "forward" else U_CENTRE - a
    options = ModelOptions.coerce(model).check_params(params)
    if options.is_base:
        x = np.array([y0, 0.0, P, P])
    else:
        from .variants import module
        x = np.array(module(options).rest_state(y0, P, u, params.vector()), dtype=float)
    return OperatingPoint(x=x, u=u, side=side, params=params, opening=a, options=options)
