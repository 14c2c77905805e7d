"""The assembled state equations dx/dt = f(x, u; p) and their Jacobians.

State ``x = [y, v, Pa, Pb]``, input ``u`` [V]. The valve has two sides (docs/model.md):

* forward (``u >= 5``; ``u = 5`` is taken as forward): ``dMa = orifice(Ps->Pa) - gap(Pa->Pe)``,
  ``dMb = gap(Ps->Pb) - orifice(Pb->Pe)``;
* reverse (``u < 5``): ``dMa = gap(Ps->Pa) - orifice(Pa->Pe)``,
  ``dMb = orifice(Ps->Pb) - gap(Pb->Pe)``;

with opening ``a = |u - 5|`` [V], spool travel ``|x_v| = x_max a / 5`` and overlap
``L0 + |x_v|`` on the closing land. Orifice flows follow the sign of their pressure difference
(Eqs. 5-6 cover only the forward direction; a reversed difference reverses the flow through
the same law), as gap flows do.

Friction modes (Eq. 22): ``slip`` (the symbol ``s_v`` is sgn v), ``band`` (breakaway; ``s_v``
is sgn Fp) and ``stick`` (v = 0, the slider held). Jacobians are taken in the slip mode with
``s_v`` held constant, i.e. friction linearized as its viscous part.
"""
from __future__ import annotations

from types import SimpleNamespace

import sympy as sp

from .chamber import derive_chamber, volumes
from .centre import PATH_KINDS_CONTINUOUS, opening_leaks
from .gap import derive_gap, gap_directed
from .heat import HEAT_STATES, wall_rates
from .lines import LINE_STATES, line_rates
from .motion import derive_motion
from .orifice import derive_orifice
from .symbols import INPUTS, PARAMS, STATES, P, Pa, Pb, u, v, y

__all__ = ["SIDES", "MODES", "PATHS", "PATH_KINDS", "orifice_directed", "gap_directed", "assemble"]

SIDES = ("forward", "reverse")
MODES = ("slip", "band", "stick")
#: The four flow paths and, per side, which are throttling orifices and which are gap leaks.
PATHS = ("supply->A", "A->exhaust", "supply->B", "B->exhaust")
PATH_KINDS = {"forward": ("orifice", "gap", "gap", "orifice"),
              "reverse": ("gap", "orifice", "orifice", "gap")}


def orifice_directed(P1, P2, S, orf, T1=None, T2=None):
    """Mass flow [kg/s] from pressure P1 to P2 through area S; negative when P2 > P1. The gas
    upstream is at T1 (flow from P1) or T2 (from P2) [K], by default the supply temperature."""
    s = orf.symbols

    def one_way(Pu, Pd, Tu):
        return orf.flow.subs({s.r: Pd / Pu, s.Pu: Pu, s.S: S, s.C: P["C"], s.R: P["R"],
                              s.Tu: P["T"] if Tu is None else Tu, s.kappa: P["kappa"]})

    return sp.Piecewise((one_way(P1, P2, T1), P1 >= P2), (-one_way(P2, P1, T2), True))


def _valve_paths(side, u_valve, clamp, ports, T_ports, centre, orf, gp, va, a_sym):
    """The valve's opening a [V] on `side` and its four path flows (supply->A, A->exhaust,
    supply->B, B->exhaust [kg/s]) to the port pressures `ports` (the chambers', or with
    lines the lines'), each an orifice or a gap leak by side (:data:`PATH_KINDS`); with
    the ``"continuous"`` centre the opening land leaks beside its orifice.

    `u_valve` sets the opening (the command, or the spool's state, clamped to 5 V when
    `clamp`); `T_ports` the upstream temperatures at the ports (None: T)."""
    Ps, Pe, R, T = P["Ps"], P["Pe"], P["R"], P["T"]
    a = (u_valve - 5) if side == "forward" else (5 - u_valve)
    if clamp:                         # a state may overshoot the command range: clamp
        a = sp.Min(a, 5)
    L = P["L0"] + P["x_max"] * a / 5
    S = va.area_si.subs(a_sym, a)
    rho_e = Pe / (R * T)
    (Qa, Qb), (Ta_, Tb_) = ports, T_ports
    if side == "forward":
        sa, ae = orifice_directed(Ps, Qa, S, orf, T2=Ta_), gap_directed(Qa, Pe, rho_e, L, gp)
        sb, be = (gap_directed(Ps, Qb, Qb / (R * T), L, gp),
                  orifice_directed(Qb, Pe, S, orf, T1=Tb_))
    else:
        sa, ae = (gap_directed(Ps, Qa, Qa / (R * T), L, gp),
                  orifice_directed(Qa, Pe, S, orf, T1=Ta_))
        sb, be = orifice_directed(Ps, Qb, S, orf, T2=Tb_), gap_directed(Qb, Pe, rho_e, L, gp)
    if centre == "continuous":     # the opening land leaks beside its orifice
        sa, ae, sb, be = opening_leaks(side, (sa, ae, sb, be), a, gp, ports=ports)
    return a, (sa, ae, sb, be)


def _append_states(states, names, units, added) -> None:
    """Append the (symbol, name, unit) triples `added` to the state vector's three lists."""
    for sym, name, unit in added:
        states.append(sym)
        names.append(name)
        units.append(unit)


def assemble(options=None):
    """Assemble f for each valve side and friction mode, for the base model or a combination
    of model options (:class:`workbench.ModelOptions`).

    The options' blocks: ``spool`` (:mod:`.spool`) sets the valve's opening and side from
    its state u_v; ``heat`` (:mod:`.heat`) replaces the chambers' Eq. 35 by the polytropic
    law or by the first law with the temperatures Ta, Tb (which the gas leaving a chamber
    carries, also through the orifices); ``lines`` (:mod:`.lines`) puts the valve's four
    paths at the lines' pressures Pla, Plb and feeds each chamber by its line's flow q.
    Added states follow the base four in that order, each option's rates in its own rows.

    Returns
    -------
    SimpleNamespace
        ``f[side][mode]`` (sympy Matrix, 4 x 1), ``flows[side]`` ((dMa, dMb) [kg/s]),
        ``paths[side]`` (the four path flows supply->A, A->exhaust, supply->B, B->exhaust
        [kg/s]: orifice or gap by side, see :data:`PATH_KINDS`),
        ``Fp``, ``Va``, ``Vb``, ``area`` (S(a) [m^2]), ``opening`` (a per side),
        ``A_jac[side]`` and ``B_jac[side]`` (Jacobians of the slip-mode f with respect to x and
        u), and the laws it was built from (``orifice``, ``gap``, ``chamber``, ``motion``);
        ``states``, ``state_names``, ``state_units`` (the state vector: the base four, then
        what the options add), ``side_state`` (the index of the state that sets the valve
        side, or None when the held command does), ``rest`` (the rest values of the added
        states as functions of the rest command u and pressure P), ``options``;
        ``friction_state`` (the index of the friction law's state, or None), ``law`` (the
        friction law's symbolic law, :func:`workbench.symbolic.friction_laws.law_namespace`,
        with its ``modes``) and ``path_kinds`` (the paths' kinds per side). The friction
        modes ``f[side]`` holds are the law's (Eq. 22: slip, band, stick).
    """
    from ..options import ModelOptions
    from .symbols import STATE_NAMES, STATE_UNITS
    from .valve import a as a_sym, derive_valve
    options = ModelOptions.coerce(options)
    orf, gp, ch, mo, va = (derive_orifice(), derive_gap(), derive_chamber(), derive_motion(),
                           derive_valve())
    states, names, units = list(STATES), list(STATE_NAMES), list(STATE_UNITS)
    extra_rates, rest, u_valve, side_state = [], [], u, None
    if options.spool:
        from .spool import SPOOL_STATES, derive_spool
        sp_ = derive_spool()
        side_state = len(states)
        _append_states(states, names, units, SPOOL_STATES)
        extra_rates += list(sp_.rates)
        rest += [lambda u_r, P_r: u_r, lambda u_r, P_r: sp.Integer(0)]
        u_valve = sp_.symbols.uv
    # chamber heat transfer (workbench.symbolic.heat): "wall" adds the chamber temperatures,
    # which the gas leaving a chamber carries; "polytropic" changes Eq. 35's exponent only
    T_ports = (None, None)              # upstream temperature at the ports (None: T)
    T_ch = None                         # the chamber temperatures (states), with "wall"
    if options.heat == "wall":
        _append_states(states, names, units, HEAT_STATES)
        rest += [lambda u_r, P_r: P["T"]] * 2
        T_ch = T_ports = (HEAT_STATES[0][0], HEAT_STATES[1][0])
    # connecting lines (workbench.symbolic.lines): the valve sees the lines' pressures, the
    # chambers the lines' flows; the lines' gas is at T
    ports = (Pa, Pb)
    if options.lines:
        _append_states(states, names, units, LINE_STATES)
        rest += [lambda u_r, P_r: P_r] * 2 + [lambda u_r, P_r: sp.Integer(0)] * 2
        ports, T_ports = (LINE_STATES[0][0], LINE_STATES[1][0]), (None, None)
        line_flows = (LINE_STATES[2][0], LINE_STATES[3][0])
    # the friction law (workbench.model.friction, its symbolic law in .friction_laws): its
    # modes, and its state (LuGre's bristles) after the other options' states
    law = options.law.derive()
    law.modes = options.law.modes
    modes, mode_rates = law.accels, law.rates
    friction_state = len(states) if law.states else None
    _append_states(states, names, units, law.states)
    rest += list(law.rest)
    R, T, kap, A = P["R"], P["T"], P["kappa"], P["A"]
    Va, Vb = volumes(y, A, P["Va0"], P["Vb0"], P["stroke"] / 2)
    s = mo.s
    f, flows, paths, opening, Ajac, Bjac = {}, {}, {}, {}, {}, {}
    for side in SIDES:
        a, (sa, ae, sb, be) = _valve_paths(side, u_valve, u_valve is not u, ports, T_ports,
                                           options.centre, orf, gp, va, a_sym)
        dMa, dMb = sa - ae, sb - be
        paths[side] = (sa, ae, sb, be)
        flows[side] = (dMa, dMb)
        opening[side] = a
        cs = ch.symbols

        # Eq. 35, or with "polytropic" Eq. 35 with n for kappa (workbench.symbolic.heat); the
        # exponent is replaced before the flows go in, which have kappa of their own
        p_law = (ch.dPdt.subs(cs.kappa, P["n_poly"]) if options.heat == "polytropic"
                 else ch.dPdt)

        def pdot(Pc, V, Mdot, Vdot):
            return p_law.subs({cs.R: R, cs.T: T, cs.kappa: kap, cs.P: Pc, cs.V: V,
                               cs.Mdot: Mdot, cs.Vdot: Vdot})

        # what enters each chamber: the valve's paths, or with lines the line's flow
        streams = ((sa, -ae), (sb, -be))
        line_rows = []
        if options.lines:
            line_rows = line_rates((dMa, dMb), (Pa, Pb))
            streams = ((line_flows[0],), (line_flows[1],))
        f[side] = {}
        for mode, acc in modes:
            vel = sp.Integer(0) if mode == "stick" else v
            if options.heat == "wall":
                (dPa, dTa), (dPb, dTb) = (wall_rates(Pa, T_ch[0], Va, A * vel, streams[0]),
                                          wall_rates(Pb, T_ch[1], Vb, -A * vel, streams[1]))
                heat_rows = [dTa, dTb]
            else:
                dPa, dPb = (pdot(Pa, Va, sp.Add(*streams[0]), A * vel),
                            pdot(Pb, Vb, sp.Add(*streams[1]), -A * vel))
                heat_rows = []
            f[side][mode] = sp.Matrix([vel, acc, dPa, dPb] + extra_rates + heat_rows
                                      + line_rows + list(mode_rates.get(mode, ())))
        Ajac[side] = f[side]["slip"].jacobian(sp.Matrix(states))
        Bjac[side] = f[side]["slip"].jacobian(sp.Matrix(INPUTS))
    return SimpleNamespace(f=f, flows=flows, paths=paths, Fp=mo.Fp, Va=Va, Vb=Vb, area=va.area_si,
                           opening=opening, A_jac=Ajac, B_jac=Bjac, s=s, orifice=orf, gap=gp,
                           chamber=ch, motion=mo, valve=va, states=tuple(states),
                           state_names=tuple(names), state_units=tuple(units), inputs=INPUTS,
                           params=PARAMS, side_state=side_state, rest=tuple(rest),
                           options=options, friction_state=friction_state, law=law,
                           path_kinds=(PATH_KINDS if options.centre == "paper" else
                                       _continuous_kinds()))


def _continuous_kinds():
    return PATH_KINDS_CONTINUOUS
