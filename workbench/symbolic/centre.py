"""A continuous valve centre (model option ``centre="continuous"``): both lands leak at once.

The paper's valve (Eqs. 1-2, 16-17) gives each chamber one path to the supply and one to the
exhaust, and on each valve side one of them is the throttling orifice of area S(a) (Eqs. 5-6),
the other the clearance leak of the covered land (Eqs. 14-15, 20-21) over the overlap
``L0 + |x_v|``. At 5 V the roles swap, so the flows jump there, and between the two rest
voltages the plant moves the wrong way (``docs/model.md``, section 6.1).

Geometry of the extension
-------------------------
A spool land has two metering edges, one to the supply and one to the exhaust, and the
clearance between spool and bore runs under both. Read the paper's valve as two laws of one
land: the *opening* edge meters through the orifice of area S(a) (Eq. 4's measured flow), and
its clearance still leaks over the overlap that remains, ``L0 - |x_v|``; the *closing* edge
leaks over ``L0 + |x_v|`` (Eqs. 14-15, 20-21). So on the forward side (a = u - 5 >= 0,
``|x_v| = x_max a / 5``)::

    supply->A  = orifice(Ps -> Pa, S(a)) + gap(Ps -> Pa, rho = Pa/(R T), L0 - |x_v|)
    A->exhaust =                           gap(Pa -> Pe, rho = Pe/(R T), L0 + |x_v|)
    supply->B  =                           gap(Ps -> Pb, rho = Pb/(R T), L0 + |x_v|)
    B->exhaust = orifice(Pb -> Pe, S(a)) + gap(Pb -> Pe, rho = Pe/(R T), L0 - |x_v|)

and the mirror image on the reverse side. The densities are the paper's (Eq. 13: at the
downstream end). ``x_max < L0`` (a parameter check) keeps the remaining overlap positive
(0.9 mm at full opening with the defaults).

What follows, each shown by :func:`derive_centre`:

* **continuity**: at a = 0 both sides give the same four flows (S(0) = 0, both overlaps L0),
  so the flows are continuous at 5 V (their slope in u is not: see ``gain`` below);
* **the paper's model is the limit** of neglecting the opening land's leak: each path is the
  paper's path plus that leak, nothing else changes;
* **the rest state is the centre**: at u = 5 V with Pa = Pb = P each chamber's supply leak
  balances its exhaust leak, ``P (Ps - P) = Pe (P - Pe)`` (the common factor
  ``pi d_s gap^3 / (96 mu L0 R T)`` cancels), so
  ``P0 = ((Ps - Pe) + sqrt((Ps - Pe)^2 + 4 Pe^2)) / 2`` = 519.8 kPa with the defaults: the
  leak geometry, the gas and the valve's flow do not enter;
* **the differential gain is smooth**: the rate of ``dMa - dMb`` per volt at that state is
  the same from both sides, ``S'(0) (Ps phi(P0/Ps) + P0 phi(Pe/P0)) C / sqrt(R T)``, so the
  force-producing mode has no kink at 5 V; the common mode ``dMa + dMb`` has opposite slopes
  on the two sides (the supply edge opens on one side, the exhaust edge on the other). At
  mid-stroke (equal volumes) the two modes decouple and the linear plant u -> y is the same
  from either side.
"""
from __future__ import annotations

from types import SimpleNamespace

import sympy as sp

from .gap import gap_directed
from .symbols import P, Pa, Pb, u

__all__ = ["opening_leaks", "PATH_KINDS_CONTINUOUS", "derive_centre", "rest_pressure"]

#: Kinds of the four paths (supply->A, A->exhaust, supply->B, B->exhaust) per valve side.
PATH_KINDS_CONTINUOUS = {"forward": ("orifice+gap", "gap", "gap", "orifice+gap"),
                         "reverse": ("gap", "orifice+gap", "orifice+gap", "gap")}


def opening_leaks(side, paths, a, gp, ports=None):
    """The four path flows [kg/s] of `side` with the opening land's clearance leak over
    ``L0 - x_max a / 5`` added beside each orifice (`a` the opening [V], `gp` the gap law).
    `ports`: the pressures at the valve's ports A and B [Pa] (the chambers' Pa, Pb; with
    connecting lines the lines' Pla, Plb)."""
    Ps, Pe, R, T = P["Ps"], P["Pe"], P["R"], P["T"]
    Qa, Qb = (Pa, Pb) if ports is None else ports
    L_open = P["L0"] - P["x_max"] * a / 5
    sa, ae, sb, be = paths
    if side == "forward":
        sa = sa + gap_directed(Ps, Qa, Qa / (R * T), L_open, gp)
        be = be + gap_directed(Qb, Pe, Pe / (R * T), L_open, gp)
    else:
        ae = ae + gap_directed(Qa, Pe, Pe / (R * T), L_open, gp)
        sb = sb + gap_directed(Ps, Qb, Qb / (R * T), L_open, gp)
    return sa, ae, sb, be


def rest_pressure(Ps, Pe):
    """The centre's rest pressure [Pa]: the positive root of ``P (Ps - P) = Pe (P - Pe)``."""
    return ((Ps - Pe) + sp.sqrt((Ps - Pe) ** 2 + 4 * Pe ** 2)) / 2


def _at(expr, subs):
    """`expr` at `subs`, simplified."""
    return sp.simplify(expr.subs(subs))


def _abstract_flows(side, a, S, Phi, gp):
    """(dMa, dMb) [kg/s] of the continuous centre on `side` with the orifice law abstract:
    ``S(a) Phi(Pu, Pd)``, the mass flow of the area S(a) from Pu to Pd (Eqs. 5-6 give Phi)."""
    Ps, Pe, R, T = P["Ps"], P["Pe"], P["R"], P["T"]
    Lo, Lc = P["L0"] - P["x_max"] * a / 5, P["L0"] + P["x_max"] * a / 5

    def leak(P1, P2, rho, L):
        return gap_directed(P1, P2, rho, L, gp)
    rho_e = Pe / (R * T)
    if side == "forward":
        sa = S(a) * Phi(Ps, Pa) + leak(Ps, Pa, Pa / (R * T), Lo)
        ae = leak(Pa, Pe, rho_e, Lc)
        sb = leak(Ps, Pb, Pb / (R * T), Lc)
        be = S(a) * Phi(Pb, Pe) + leak(Pb, Pe, rho_e, Lo)
    else:
        sa = leak(Ps, Pa, Pa / (R * T), Lc)
        ae = S(a) * Phi(Pa, Pe) + leak(Pa, Pe, rho_e, Lo)
        sb = S(a) * Phi(Ps, Pb) + leak(Ps, Pb, Pb / (R * T), Lo)
        be = leak(Pb, Pe, rho_e, Lc)
    return sa - ae, sb - be


def derive_centre():
    """The continuous centre, step by step (see the module notes).

    Returns
    -------
    SimpleNamespace
        ``L_open``, ``L_close`` (the two overlaps [m] in the opening ``a`` [V]), ``paths``
        (``paths[side]``: the four path flows [kg/s] of the continuous centre, as the model
        assembles them), ``base_paths`` (the paper's), ``leaks`` (``paths - base_paths`` per
        side: the opening land's leaks), ``continuity`` (forward minus reverse flows at u = 5
        V: four zeros), ``balance`` (the rest condition of one chamber at u = 5 V, Pa = Pb =
        P, as ``lhs - rhs`` after cancelling the common leak factor), ``P0`` (its positive root
        [Pa]), ``residual`` (dMa, dMb at u = 5 V, Pa = Pb = P0: zeros), ``gain_diff`` and
        ``gain_common`` (d(dMa - dMb)/du and d(dMa + dMb)/du at that state [kg/(s V)] per
        side, with the orifice law abstract: ``S(a) Phi(Pu, Pd)``, S(0) = 0), ``S``, ``Phi``
        (those functions) and the symbol ``P`` (a chamber pressure).

    Examples
    --------
    >>> d = derive_centre()
    >>> d.continuity, d.residual
    ([0, 0, 0, 0], (0, 0))
    >>> sp.simplify(d.gain_diff["forward"] - d.gain_diff["reverse"])
    0
    >>> sp.simplify(d.gain_common["forward"] + d.gain_common["reverse"])
    0
    """
    from ..options import ModelOptions
    from . import derive
    from .model import SIDES
    from .valve import a as a_sym
    cont, base = derive(ModelOptions(centre="continuous")), derive()
    L_open = P["L0"] - P["x_max"] * a_sym / 5
    L_close = P["L0"] + P["x_max"] * a_sym / 5
    leaks = {side: [sp.simplify(c - b) for c, b in zip(cont.paths[side], base.paths[side])]
             for side in SIDES}
    centre = {u: 5}
    continuity = [_at(f - r, centre) for f, r in zip(cont.paths["forward"],
                                                       cont.paths["reverse"])]
    Pc = sp.Symbol("P", positive=True)
    # one chamber at the centre: supply leak in (density at P) = exhaust leak out (at Pe)
    k = sp.pi * P["d_s"] * P["gap"] ** 3 / (96 * P["mu"] * P["L0"] * P["R"] * P["T"])
    balance = sp.simplify((_at(cont.paths["forward"][0], {**centre, Pa: Pc})
                           - _at(cont.paths["forward"][1], {**centre, Pa: Pc})) / k)
    roots = sp.solve(balance, Pc)
    P0 = rest_pressure(P["Ps"], P["Pe"])
    if not any(sp.simplify(r - P0) == 0 for r in roots):      # the derivation's own check
        raise RuntimeError(f"the centre's rest pressure {P0} does not solve {balance} = 0")
    rest = {**centre, Pa: P0, Pb: P0}
    residual = tuple(_at(f, rest) for f in cont.flows["forward"])
    # the gains per volt, with the orifice law abstract (its regime does not matter)
    S, Phi = sp.Function("S"), sp.Function("Phi")
    a_of_u = {"forward": u - 5, "reverse": 5 - u}
    gain_diff, gain_common = {}, {}
    for side in SIDES:
        dMa, dMb = _abstract_flows(side, a_of_u[side], S, Phi, cont.gap)
        at = {**rest}
        gd = sp.diff(dMa - dMb, u).subs(at).subs(S(0), 0)
        gc = sp.diff(dMa + dMb, u).subs(at).subs(S(0), 0)
        gain_diff[side] = sp.simplify(gd.doit())
        gain_common[side] = sp.simplify(gc.doit())
    return SimpleNamespace(L_open=L_open, L_close=L_close, paths=cont.paths,
                           base_paths=base.paths, leaks=leaks, continuity=continuity,
                           balance=balance, P0=P0, residual=residual, gain_diff=gain_diff,
                           gain_common=gain_common, S=S, Phi=Phi, P=Pc)
