"""Gap (clearance) leakage, Eqs. 7-15, 20, 21: laminar flow between parallel plates.

The annular clearance of height ``h0 = (d_h - d_s)/2`` around the spool of diameter ``d_s`` is
unrolled into two parallel plates of width ``pi d_s`` and length ``L`` (the overlap
``L0 + |x_v|``). Eq. 7 with the no-slip conditions (8) gives the velocity profile (10); mass
conservation along the gap makes the pressure gradient constant, so with the end pressures (9)
it is Eq. 12; the density is taken at the exhaust-side pressure as printed (Eq. 13), and Eq. 11
integrates the profile to the mass flow (14).

Sign: Eq. 7 is printed as dP/dx = -mu d^2u/dz^2. With x = 0 at the low-pressure end, that sign
makes u positive *toward the exhaust*, i.e. u is measured against x. The Navier-Stokes form
dP/dx = +mu d^2u/dz^2 gives the same profile with u < 0 along x: the same flow from high to
low pressure. The derivation follows the printed sign and checks the other one.
"""
from __future__ import annotations

from types import SimpleNamespace

import sympy as sp

from .symbols import P

__all__ = ["derive_gap", "printed_eq14", "printed_eq15", "gap_directed"]

x, z = sp.symbols("x z", real=True)
mu, h0, L, d_s, d_h = sp.symbols("mu h_0 L d_s d_h", positive=True)
P_hi, P_lo, rho, R, T = sp.symbols("P_hi P_lo rho R T", positive=True)


def printed_eq14(d_s, d_h, Pe, Pa, mu, L, R, T):
    """Eq. 14's last form, as printed: gap flow from chamber A to the exhaust [kg/s]."""
    return sp.pi * d_s * (d_h - d_s) ** 3 * Pe * (Pa - Pe) / (96 * mu * L * R * T)


def printed_eq15(d_s, d_h, Pb, Ps, mu, L, R, T):
    """Eq. 15 as printed: gap flow from the supply into chamber B [kg/s]."""
    return sp.pi * d_s * (d_h - d_s) ** 3 * Pb * (Ps - Pb) / (96 * mu * L * R * T)


def derive_gap():
    """Derive the gap-leakage law.

    Returns
    -------
    SimpleNamespace
        ``pressure`` (P(x), Eq. 12's profile), ``dPdx``, ``velocity`` (u(z), Eq. 10),
        ``velocity_ns`` (the profile with the Navier-Stokes sign), ``flow_h0`` (Eq. 14's middle
        form, in h0), ``flow`` (in d_h - d_s, last form), and the symbols used. ``flow`` is the
        mass flow from the high-pressure end ``P_hi`` to the low end ``P_lo`` with density
        ``rho``.
    """
    # Eq. 12: continuity along x in a gap of constant height -> P'' = 0, with Eq. 9's ends.
    Pfun = sp.Function("P")
    psol = sp.dsolve(sp.Eq(Pfun(x).diff(x, 2), 0), Pfun(x),
                     ics={Pfun(0): P_lo, Pfun(L): P_hi}).rhs
    G = sp.simplify(sp.diff(psol, x))
    # Eq. 7 with Eq. 8's no-slip walls -> Eq. 10.
    ufun = sp.Function("u")
    G_ = sp.Symbol("G", real=True)
    usol = sp.dsolve(sp.Eq(G_, -mu * ufun(z).diff(z, 2)), ufun(z),
                     ics={ufun(0): 0, ufun(h0): 0}).rhs
    usol_ns = sp.dsolve(sp.Eq(G_, mu * ufun(z).diff(z, 2)), ufun(z),
                        ics={ufun(0): 0, ufun(h0): 0}).rhs
    # Eq. 11: integrate over the gap height, width pi d_s, density rho.
    flow_h0 = sp.simplify(rho * sp.integrate(usol.subs(G_, G) * sp.pi * d_s, (z, 0, h0)))
    flow = sp.simplify(flow_h0.subs(h0, (d_h - d_s) / 2))
    return SimpleNamespace(
        pressure=psol, dPdx=G, velocity=usol, velocity_ns=usol_ns, flow_h0=flow_h0,
        flow=flow, G=G_,
        symbols=SimpleNamespace(x=x, z=z, mu=mu, h0=h0, L=L, d_s=d_s, d_h=d_h, P_hi=P_hi,
                                P_lo=P_lo, rho=rho, R=R, T=T),
    )


def gap_directed(P_hi, P_lo, rho, L, gp):
    """Gap flow [kg/s] from P_hi to P_lo (signed by the difference), density rho, of the
    derived law `gp` (:func:`derive_gap`) with the servo's parameters (``symbols.P``)."""
    s = gp.symbols
    return gp.flow.subs({s.P_hi: P_hi, s.P_lo: P_lo, s.rho: rho, s.L: L, s.mu: P["mu"],
                         s.d_s: P["d_s"], s.d_h: P["d_s"] + P["gap"]})
