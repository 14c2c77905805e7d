"""The symbolic friction laws (model option ``friction``): Eq. 22 as the assembled model uses
it, and the laws beyond it: the Stribeck curve with a stick mode, the LuGre law, and Eq. 22 with
a separate stop force.

With ``Fp = A (Pa - Pb)`` and ``m dv/dt = Fp - Ff`` (Eq. 37) as in the base model:

``"stribeck"`` (Karnopp-style stick/slip with a Stribeck curve)
    ``g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)``; sliding (v != 0): ``Ff = g(v) sgn(v) +
    sigma2 v``; at v = 0 the slider is held (``Ff = Fp``) while ``|Fp| < Fs`` and breaks away
    at ``|Fp| = Fs`` (``Ff = Fs sgn(Fp)``, the limit of the sliding law at v -> 0 in that
    direction); it re-sticks when v crosses 0 with ``|Fp| < Fs``. The steady-state curve is
    the sliding law itself (Armstrong-Helouvry's exponential Stribeck form).
``"lugre"`` (Canudas de Wit, Olsson, Astrom, Lischinsky, IEEE TAC 40(3), 1995)
    One internal state, the mean bristle deflection z [m]::

        dz/dt = v - sigma0 |v| z / g(v)
        Ff    = sigma0 z + sigma1 dz/dt + sigma2 v

    Continuous: no stick mode. Its steady state (dz/dt = 0) is ``z = g(v) sgn(v) / sigma0``,
    so the steady-state curve is the Stribeck curve above. For small motions from rest it is
    a spring: ``Ff = Fs (1 - exp(-x / x_ps))`` under a slow monotone displacement x, with the
    pre-sliding displacement ``x_ps = Fs / sigma0``; linearized at rest the slider on its
    bristles is the oscillator ``m s^2 + (sigma1 + sigma2) s + sigma0`` (the bristle mode).
``"zeroband_stop"`` (``docs/model.md``'s hysteresis variant of Eq. 22)
    Outside the zero band as Eq. 22 (``Fdf sgn(v) + beta v``); a stuck slider breaks away at
    ``|Fp| = Fsfmax`` as in Eq. 22, but once moving inside the band the friction is the lower
    ``F_stop sgn(v)``, and it re-sticks only when v reaches 0 (with ``|Fp| < Fsfmax``), not
    the instant the force drops below Fsfmax.

In the state the hybrid laws are Piecewise functions of (v, Fp): a stuck slider has v = 0
exactly (the integrator's reset), so "v = 0" is the stuck or breaking-away branch and "v != 0"
the sliding one (:func:`stribeck_law`, :func:`zeroband_stop_law`). The hybrid guards of
``workbench/model/friction_*.py`` implement those conditions and are tested against them.

Each law's *model* (:func:`zeroband_model`, :func:`zeroband_stop_model`,
:func:`stribeck_model`, :func:`lugre_model`: :func:`law_namespace`) is what the assembled model
needs (the accelerations per friction mode, the added state, its rates); the numeric law
(:mod:`workbench.model.friction`) names it in its ``derive()``, which the assembled model asks
(:func:`workbench.symbolic.model.assemble`, through :attr:`workbench.ModelOptions.law`).
:func:`derive_stribeck`, :func:`derive_lugre` and :func:`derive_zeroband_stop` are the
step-by-step derivations with their checks.
"""
from __future__ import annotations

from types import SimpleNamespace

import sympy as sp

from .motion import derive_motion
from .symbols import P, v

__all__ = ["zb", "LUGRE_STATES", "stribeck_g", "stribeck_curve", "stribeck_law",
           "zeroband_stop_law", "lugre_rates", "law_namespace", "zeroband_model",
           "zeroband_stop_model", "stribeck_model", "lugre_model", "derive_stribeck",
           "derive_lugre", "derive_zeroband_stop", "RK4_REAL_LIMIT"]

#: Mean bristle deflection of the LuGre law [m]: the state it adds.
zb = sp.Symbol("z_b", real=True)
#: (symbol, name, unit) of the added states of the LuGre law.
LUGRE_STATES = ((zb, "zb", "m"),)

#: RK4's stability limit on the negative real axis: the root of |R(x)| = 1,
#: R(x) = 1 + x + x^2/2 + x^3/6 + x^4/24 (h lambda > -2.7853 is stable).
RK4_REAL_LIMIT = -2.785293563405282


def stribeck_g(v, Fc, Fs, vs):
    """The Stribeck magnitude ``g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)`` [N]."""
    return Fc + (Fs - Fc) * sp.exp(-(v / vs) ** 2)


def stribeck_curve(v, Fc, Fs, vs, sigma2):
    """The steady-state friction ``g(v) sgn(v) + sigma2 v`` [N] (Stribeck and LuGre)."""
    return stribeck_g(v, Fc, Fs, vs) * sp.sign(v) + sigma2 * v


def stribeck_law(v, Fp, Fc, Fs, vs, sigma2):
    """The ``"stribeck"`` law as a Piecewise in (v, Fp): the friction force Ff [N]."""
    return sp.Piecewise(
        (stribeck_curve(v, Fc, Fs, vs, sigma2), sp.Ne(v, 0)),
        (Fp, sp.Abs(Fp) < Fs),
        (Fs * sp.sign(Fp), True),
    )


def zeroband_stop_law(v, Fp, Fdf, beta, Fsfmax, Dv, F_stop):
    """The ``"zeroband_stop"`` law as a Piecewise in (v, Fp): the friction force Ff [N]."""
    return sp.Piecewise(
        (Fdf * sp.sign(v) + beta * v, sp.Abs(v) > Dv),
        (F_stop * sp.sign(v), sp.Ne(v, 0)),
        (Fp, sp.Abs(Fp) < Fsfmax),
        (F_stop * sp.sign(Fp), True),
    )


def lugre_rates(v, z, sigma0, sigma1, sigma2, g):
    """(dz/dt [m/s], Ff [N]) of the LuGre law at velocity v, deflection z, Stribeck g [N]."""
    zdot = v - sigma0 * sp.Abs(v) * z / g
    return zdot, sigma0 * z + sigma1 * zdot + sigma2 * v


def _curve_params():
    return P["Fc"], P["Fs"], P["vs"], P["sigma2"]


def law_namespace(name, accels, friction, states=(), rates=None, rest=()):
    """What the assembled model needs of a friction law, checked (a :class:`TypeError`
    naming the law otherwise).

    Parameters
    ----------
    name : str
        The law (the value of the model option ``friction``).
    accels : sequence of (str, sympy.Expr)
        ``(mode, dv/dt)`` for the generated modes (``"slip"``, ``"band"``, ``"stick"``; slip
        and stick at least), in the order the model generates them; the sign symbol ``s_v``
        (:func:`workbench.symbolic.motion.derive_motion`'s ``s``) is sgn v in slip and in a
        band's sliding, sgn Fp at a breakaway. An end stop moves like stick.
    friction : sympy.Expr
        The law's force [N] (a Piecewise in v and Fp for a hybrid law).
    states : sequence of (sympy.Symbol, str, str)
        Added ``(symbol, name, unit)`` states, after those of the other options.
    rates : dict, optional
        Mode -> the added states' rates (a list, one per state) in that mode.
    rest : sequence of callable
        The added states' rest values as functions ``(u_r, P_r)`` of the rest command [V] and
        pressure [Pa].

    Returns
    -------
    SimpleNamespace
        ``name``, ``accels``, ``friction``, ``states``, ``rates``, ``rest``, and the motion's
        ``s`` and ``Fp``.
    """
    mo = derive_motion()
    accels, states, rates, rest = tuple(accels), tuple(states), dict(rates or {}), tuple(rest)
    modes = [m for m, _ in accels]
    if (not set(modes) <= {"slip", "band", "stick"} or len(set(modes)) != len(modes)
            or not {"slip", "stick"} <= set(modes)):
        raise TypeError(f"friction law {name!r}: accels must give dv/dt once for 'slip' and "
                        f"'stick' (and 'band' if it has one), got the modes {modes}")
    if len(rest) != len(states) or any(len(rates.get(m, ())) != len(states) for m in modes):
        raise TypeError(f"friction law {name!r}: its {len(states)} added state(s) need a rest "
                        "value each and a rate each in every mode")
    return SimpleNamespace(name=name, accels=accels, states=states, rates=rates, rest=rest,
                           friction=friction, s=mo.s, Fp=mo.Fp)


def zeroband_model():
    """Eq. 22 (the law ``"zeroband"``, :func:`workbench.symbolic.motion.friction_law`): the
    slip, band (breakaway) and stick accelerations of :func:`~workbench.symbolic.motion.
    derive_motion`, no added state."""
    mo = derive_motion()
    return law_namespace("zeroband", (("slip", mo.accel_slip), ("band", mo.accel_band),
                                      ("stick", mo.accel_stick)), mo.friction)


def zeroband_stop_model():
    """Eq. 22 with the stop force (the law ``"zeroband_stop"``, :func:`zeroband_stop_law`):
    inside the band the slider slides at ``F_stop``."""
    mo = derive_motion()
    s, Fp, m = mo.s, mo.Fp, P["mass"]
    return law_namespace(
        "zeroband_stop", (("slip", mo.accel_slip), ("band", (Fp - P["F_stop"] * s) / m),
                          ("stick", mo.accel_stick)),
        zeroband_stop_law(v, Fp, P["Fdf"], P["beta"], P["Fsfmax"], P["Dv"], P["F_stop"]))


def stribeck_model():
    """The Stribeck curve with a stick mode (the law ``"stribeck"``, :func:`stribeck_law`)."""
    mo = derive_motion()
    s, Fp, m = mo.s, mo.Fp, P["mass"]
    Fc, Fs, vs, sigma2 = _curve_params()
    return law_namespace(
        "stribeck", (("slip", (Fp - (stribeck_g(v, Fc, Fs, vs) * s + sigma2 * v)) / m),
                     ("stick", sp.Integer(0))),
        stribeck_law(v, Fp, Fc, Fs, vs, sigma2))


def lugre_model():
    """The LuGre law (the law ``"lugre"``, :func:`lugre_rates`): the bristle deflection ``zb``
    [m] added as a state, which keeps its deflection at an end stop (the stick form, v = 0)
    and rests at 0 (Pa = Pb at rest: no force)."""
    mo = derive_motion()
    Fp, m = mo.Fp, P["mass"]
    Fc, Fs, vs, sigma2 = _curve_params()
    zdot, F = lugre_rates(v, zb, P["sigma0"], P["sigma1"], sigma2, stribeck_g(v, Fc, Fs, vs))
    return law_namespace("lugre", (("slip", (Fp - F) / m), ("stick", sp.Integer(0))), F,
                         states=LUGRE_STATES,
                         rates={"slip": [zdot], "stick": [zdot.subs(v, 0)]},
                         rest=(lambda u_r, P_r: sp.Integer(0),))


def derive_stribeck():
    """The Stribeck law with a stick mode, step by step.

    Returns
    -------
    SimpleNamespace
        ``g`` (the Stribeck magnitude), ``curve`` (the steady-state friction), ``law`` (the
        Piecewise in v and Fp), ``breakaway`` (the sliding law's limit at v -> 0+ [N]: Fs),
        ``edge_fraction`` (the part of the Stribeck drop ``Fs - Fc`` left at a speed ``v_e``:
        ``exp(-(v_e/vs)^2)``), ``vs_for`` (the Stribeck velocity that leaves the fraction
        ``eps`` at ``v_e``: ``v_e / sqrt(ln(1/eps))``), and the symbols.

    Examples
    --------
    >>> d = derive_stribeck()
    >>> d.breakaway
    F_s
    """
    Fc, Fs, vs, sigma2 = _curve_params()
    Fp = sp.Symbol("F_p", real=True)
    ve, eps = sp.symbols("v_e epsilon", positive=True)
    g = stribeck_g(v, Fc, Fs, vs)
    curve = stribeck_curve(v, Fc, Fs, vs, sigma2)
    vpos = sp.Symbol("v", positive=True)
    breakaway = sp.limit(curve.subs(v, vpos), vpos, 0, "+")
    frac = sp.simplify((g.subs(v, ve) - Fc) / (Fs - Fc))
    vs_for = ve / sp.sqrt(sp.log(1 / eps))
    if sp.simplify(frac.subs(vs, vs_for) - eps) != 0:     # the derivation's own check
        raise RuntimeError("the Stribeck velocity does not leave the fraction eps at v_e")
    return SimpleNamespace(g=g, curve=curve, law=stribeck_law(v, Fp, Fc, Fs, vs, sigma2),
                           breakaway=breakaway, edge_fraction=frac, vs_for=vs_for,
                           symbols=SimpleNamespace(v=v, Fp=Fp, Fc=Fc, Fs=Fs, vs=vs,
                                                   sigma2=sigma2, v_e=ve, eps=eps))


def derive_lugre():
    """The LuGre law, step by step: steady state, pre-sliding, the bristle mode, energy
    dissipation and the stiffness RK4 sees.

    Returns
    -------
    SimpleNamespace
        ``zdot``, ``F`` (the law in v, z), ``z_ss`` (steady deflection for v > 0), ``F_ss``
        (steady-state friction for v > 0: the Stribeck curve), ``z_presliding`` (z against a
        slow monotone displacement x from rest, v -> 0+), ``F_presliding`` (``Fs (1 -
        exp(-x/x_ps))``), ``x_ps`` (``Fs / sigma0`` [m]), ``bristle_poly`` (``m s^2 +
        (sigma1 + sigma2) s + sigma0``), ``omega_b`` [rad/s] and ``zeta_b`` [-] of that
        mode, ``sigma1_for`` (sigma1 for a damping ratio ``zeta``), ``dissipation`` (``v F -
        d/dt (sigma0 z^2 / 2)`` [W] written in (dz/dt, z): the quadratic form ``D``),
        ``D_matrix`` (its symmetric matrix, with ``a = sigma0 |v| / g``), ``D_det``,
        ``passive_speed`` (``4 Fc (sigma1 + sigma2) / sigma1^2`` [m/s]: up to it D >= 0 at
        every state, since g >= Fc), ``stiff_rate`` (``-d(dz/dt)/dz = sigma0 |v| / g`` [1/s]:
        the fast real eigenvalue in sliding, exact once g'(v) = 0), and the symbols.

    Examples
    --------
    >>> d = derive_lugre()
    >>> d.x_ps
    F_s/sigma_0
    >>> sp.simplify(d.F_ss - d.curve_pos)
    0
    """
    Fc, Fs, vs, sigma2 = _curve_params()
    sigma0, sigma1, m = P["sigma0"], P["sigma1"], P["mass"]
    z = zb
    g = stribeck_g(v, Fc, Fs, vs)
    zdot, F = lugre_rates(v, z, sigma0, sigma1, sigma2, g)
    vp = sp.Symbol("v", positive=True)
    # steady state: dz/dt = 0 at a constant v > 0
    z_ss = sp.solve(sp.Eq(zdot.subs(v, vp), 0), z)[0]
    F_ss = sp.simplify(F.subs(v, vp).subs(z, z_ss))
    curve_pos = stribeck_curve(vp, Fc, Fs, vs, sigma2)
    # pre-sliding: x the displacement, v = dx/dt -> 0+ (g -> Fs): dz/dx = 1 - sigma0 z / Fs
    x = sp.Symbol("x", nonnegative=True)
    zf = sp.Function("z")
    z_pre = sp.dsolve(sp.Eq(zf(x).diff(x), 1 - sigma0 * zf(x) / Fs), zf(x),
                      ics={zf(0): 0}).rhs
    F_pre = sp.simplify(sigma0 * z_pre)        # sigma1 dz/dt and sigma2 v vanish as v -> 0
    x_ps = Fs / sigma0
    # the bristle mode: linearized at rest (v = 0, z = 0) the slider on its bristles
    # (dF/dz, dF/dv at v = 0, z = 0; d(dz/dt)/dv = 1 there and dz/dt = dx/dt, so z moves
    # with the slider: m s^2 + dF/dv s + dF/dz)
    s_ = sp.Symbol("s")
    k_z = sp.simplify(sp.diff(F, z).subs(v, 0).subs(z, 0))
    c_v = sp.simplify(sp.diff(F, v).subs(z, 0).subs(v, 0))
    bristle_poly = sp.expand(m * s_ ** 2 + c_v * s_ + k_z)
    omega_b = sp.sqrt(k_z / m)
    zeta_b = sp.simplify(c_v / (2 * sp.sqrt(sigma0 * m)))
    zeta = sp.Symbol("zeta", positive=True)
    sigma1_for = sp.solve(sp.Eq(zeta_b, zeta), sigma1)[0]
    # dissipation: with a = sigma0 |v| / g the rate is dz/dt = v - a z, i.e. v = w + a z
    w, a = sp.symbols("w a", real=True)            # w = dz/dt
    D = sp.expand((w + a * z) * (sigma0 * z + sigma1 * w + sigma2 * (w + a * z))
                  - sigma0 * z * w)
    Dm = sp.Matrix([[sp.diff(D, w, 2) / 2, sp.diff(D, w, z) / 2],
                    [sp.diff(D, w, z) / 2, sp.diff(D, z, 2) / 2]])
    D_det = sp.factor(Dm.det())
    # D_det = a ((sigma1 + sigma2) sigma0 - a sigma1^2 / 4): >= 0 iff a <= 4 sigma0 (sigma1 +
    # sigma2) / sigma1^2, i.e. |v| / g <= 4 (sigma1 + sigma2) / sigma1^2
    passive_speed = 4 * Fc * (sigma1 + sigma2) / sigma1 ** 2
    stiff_rate = sp.simplify(-sp.diff(zdot, z))
    return SimpleNamespace(zdot=zdot, F=F, g=g, z_ss=z_ss, F_ss=F_ss, curve_pos=curve_pos,
                           z_presliding=z_pre, F_presliding=F_pre, x_ps=x_ps,
                           bristle_poly=bristle_poly, omega_b=omega_b, zeta_b=zeta_b,
                           sigma1_for=sigma1_for, dissipation=D, D_matrix=Dm, D_det=D_det,
                           passive_speed=passive_speed, stiff_rate=stiff_rate,
                           symbols=SimpleNamespace(v=v, v_pos=vp, z=z, x=x, s=s_, w=w, a=a,
                                                   zeta=zeta, sigma0=sigma0, sigma1=sigma1,
                                                   sigma2=sigma2, Fc=Fc, Fs=Fs, vs=vs, m=m))


def derive_zeroband_stop():
    """Eq. 22 with a stop force, step by step, and what it predicts for a crawl.

    A crawl of the creeping test (A charged slowly, B vented) as a mass on the chamber's
    pneumatic spring ``k = kappa P A^2 / V``: it breaks away at ``Fp = Fsfmax`` and slides
    against ``F_stop``, so the force excess ``Fsfmax - F_stop`` swings it like
    ``m x'' = (Fsfmax - F_stop) - k x`` from rest; it stops (v = 0) after half a period, at
    ``x = 2 (Fsfmax - F_stop) / k``, where the pressure force is ``2 F_stop - Fsfmax``
    (the charge during the crawl neglected, no damping inside the band). So the crawl ends
    *below* F_stop: the force a creeping test reads at the stops is ``2 F_stop - Fsfmax``,
    and to read the paper's 0.045 MPa there F_stop would be the mean of the two forces.
    This holds while the crawl stays inside the band: its peak speed ``(Fsfmax - F_stop) /
    sqrt(k m)`` must not exceed Dv (beyond it the slip friction Fdf + beta v, about 31.7 N,
    brakes the crawl and it ends higher).

    Returns
    -------
    SimpleNamespace
        ``law`` (the Piecewise in v, Fp), ``x_crawl`` (the crawl's displacement x(t)),
        ``t_stop`` (its duration: half the period, pi sqrt(m/k)), ``F_end`` (the pressure
        force at its end), ``v_peak`` (its largest speed), ``F_stop_for`` (the F_stop that
        ends crawls at a force ``F_e``: ``(Fsfmax + F_e)/2``), and the symbols.

    Examples
    --------
    >>> d = derive_zeroband_stop()
    >>> d.F_end == 2 * P["F_stop"] - P["Fsfmax"]
    True
    >>> d.v_peak
    (F_sfmax - F_stop)/(sqrt(k)*sqrt(mass))
    """
    Fp = sp.Symbol("F_p", real=True)
    Fs, Fst, m = P["Fsfmax"], P["F_stop"], P["mass"]
    k, t = sp.symbols("k t", positive=True)
    xf = sp.Function("x")
    x_t = sp.dsolve(sp.Eq(m * xf(t).diff(t, 2), (Fs - Fst) - k * xf(t)), xf(t),
                    ics={xf(0): 0, xf(t).diff(t).subs(t, 0): 0}).rhs
    t_stop = sp.pi * sp.sqrt(m / k)
    if sp.simplify(sp.diff(x_t, t).subs(t, t_stop)) != 0:   # the derivation's own check
        raise RuntimeError("the crawl does not stop after half a period")
    F_end = sp.simplify(Fs - k * x_t.subs(t, t_stop))
    v_peak = sp.simplify(sp.diff(x_t, t).subs(t, t_stop / 2))
    Fe = sp.Symbol("F_e", positive=True)
    return SimpleNamespace(law=zeroband_stop_law(v, Fp, P["Fdf"], P["beta"], Fs, P["Dv"], Fst),
                           x_crawl=x_t, t_stop=t_stop, F_end=F_end, v_peak=v_peak,
                           F_stop_for=sp.solve(sp.Eq(F_end, Fe), Fst)[0],
                           symbols=SimpleNamespace(v=v, Fp=Fp, k=k, t=t, F_e=Fe))
