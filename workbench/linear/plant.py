"""The plant linearized at rest points: state space, structure, parameter sweeps."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import _checks
from .. import _generated as g
from ..model.friction import LAWS
from ..model.operating import OperatingPoint, operating_point
from ..model.plant import X_PA, X_PB, X_V, X_Y
from ..model.valve import U_CENTRE
from ..model.variants import module as model_module
from ..params import ServoParams
from ._common import REST_TOL, _check_side, _params

__all__ = ["linearize", "natural_frequency_estimate", "MODE_KINDS", "Mode", "modes",
           "PlantStructure", "structure", "sweep", "viscous_only"]

#: Entries of the Jacobian [df/dx | df/du] that vanish at every rest point: d(dPa/dt)/dy and
#: d(dPb/dt)/dy (see :func:`linearize`).
_ZERO_AT_REST = (np.array([X_PA, X_PB]), np.array([X_Y, X_Y]))


def linearize(params: ServoParams | None = None, op=0.0, side: str | None = None, *,
              rest_tol: float = REST_TOL, model=None):
    """Linear model of the plant at a rest point, from the symbolic Jacobians.

    Parameters
    ----------
    params : ServoParams, optional
        Parameters (default: ``op.params`` if `op` is an OperatingPoint, else the consistent
        preset).
    op : OperatingPoint or float
        The rest point: an :class:`~workbench.OperatingPoint`, or a slider position y0 [m]
        (then ``operating_point(params, y0, side or "forward")`` is used).
    side : {"forward", "reverse"}, optional
        Valve side of the Jacobian. Default: ``op.side``. Must agree with the command:
        forward needs u >= 5 V, reverse u <= 5 V.
    rest_tol : float
        Relative tolerance of the rest check [-]: the point must have v = 0,
        ``|Pa - Pb| <= rest_tol Ps`` and ``|dPa/dt|, |dPb/dt| <= rest_tol Ps`` per second.
    model : ModelOptions or dict, optional
        The model, when `op` is a position (an OperatingPoint carries its own): the base model
        by default; with options the linear model has their states too (e.g. the spool's
        ``uv``, ``wv``, whose pair of poles lies near ``spool_wn``).

    Returns
    -------
    control.StateSpace
        Continuous-time ``dx = A dx + B du``, ``dy = C dx`` in deviations from the rest point:
        states ``y`` [m], ``v`` [m/s], ``Pa``, ``Pb`` [Pa]; input ``u`` [V]; output ``y`` [m].
        Friction is linearized as its viscous part (``-beta v``; Coulomb friction and stiction
        are left out). Extra attributes: ``side`` (the valve side used), ``op`` (the
        OperatingPoint) and ``servo_params`` (the ServoParams); the system name also carries
        the side and y0 (``servo_forward_y0=+0um``). ``params`` is python-control's own
        attribute, the dict of system parameters that ``control.interconnect`` merges, and
        is left alone (earlier versions put the ServoParams there, and every
        ``control.interconnect`` with the model raised ``TypeError``).

        The entries that vanish at rest by the structure of the model are exact zeros:
        ``dy/dt = v`` only, and the position column of the chamber rows,
        ``d(dP/dt)/dy = -(dV/dy / V) dP/dt``, is 0 because dP/dt = 0 at rest (evaluated at
        the numerical rest point it would be the ~1e-10 residue of the flow balance). So
        the integrator is exact: A has a zero column and
        ``control.dcgain(lin)`` returns ``inf`` (python-control's value for a singular
        zero-frequency response; it warns only with ``lin.dcgain(warn_infinite=True)``), as
        does ``control.dcgain(discretize(lin))``. The finite DC quantity of the plant is its
        flow gain, ``structure(lin).velocity_gain`` = lim s G(s) [(m/s)/V].

    Raises
    ------
    ValueError
        If y0 is not inside the stroke, the point is not at rest (v != 0, or the pressures do
        not balance the valve flows or each other), or `side` contradicts the command.

    Examples
    --------
    >>> import workbench as wb
    >>> lin = linearize(wb.ServoParams.consistent(), 0.0)
    >>> lin.name
    'servo_forward_y0=+0um'
    >>> round(float(lin.B[2, 0]))          # dPa/dt per volt [Pa/(s V)]
    124266
    >>> import control as ct
    >>> lin.A[:, 0].tolist(), float(ct.dcgain(lin))   # exact integrator: infinite DC gain
    ([0.0, 0.0, 0.0, 0.0], inf)
    """
    import control as ct

    if isinstance(op, OperatingPoint):
        params = _params(params, op.params)
        x, u = np.asarray(op.x, dtype=float), float(op.u)
        side = op.side if side is None else _check_side(side)
    elif isinstance(op, (int, float, np.floating, np.integer)) and not isinstance(op, bool):
        params = _params(params)
        y0 = float(op)
        if not math.isfinite(y0) or abs(y0) >= params.y_max:
            raise ValueError(f"y0 must be inside the stroke (-{params.y_max:g}, "
                             f"{params.y_max:g}) m, got {y0}")
        side = "forward" if side is None else _check_side(side)
        op = operating_point(params, y0, side, model)
        x, u = op.x, op.u
    else:
        raise TypeError(f"op must be an OperatingPoint or a position y0 [m], got "
                        f"{type(op).__name__}")
    rest_tol = _checks.number("rest_tol", rest_tol, positive=True)
    gen = model_module(op.options)
    if x.shape != (gen.NX,) or not np.all(np.isfinite(x)):
        raise ValueError(f"op.x must be a finite state [{', '.join(gen.STATE_NAMES)}], got "
                         f"{x.tolist()}")
    y0, v0, pa, pb = x[X_Y], x[X_V], x[X_PA], x[X_PB]
    if abs(y0) >= params.y_max:
        raise ValueError(f"y0 must be inside the stroke (-{params.y_max:g}, {params.y_max:g}) "
                         f"m, got {y0}")
    if pa <= 0 or pb <= 0:
        raise ValueError(f"chamber pressures must be > 0 Pa (absolute), got {[pa, pb]}")
    if not math.isfinite(u):
        raise ValueError(f"op.u must be a finite voltage, got {u}")
    if side == "forward" and u < U_CENTRE or side == "reverse" and u > U_CENTRE:
        raise ValueError(f"side={side!r} needs u {'>=' if side == 'forward' else '<='} 5 V, "
                         f"got op.u = {u} V")
    if v0 != 0.0:
        raise ValueError(f"op is not at rest: v must be 0 m/s, got {v0}")
    p = params.vector()
    f = gen.f_forward_slip if side == "forward" else gen.f_reverse_slip
    d = f(gen.as_state(x), u, 0.0, p)
    scale = rest_tol * params.Ps
    if abs(pa - pb) > scale:
        raise ValueError(f"op is not at rest: Pa - Pb = {pa - pb:.6g} Pa unbalanced (net force "
                         f"{params.A * (pa - pb):.4g} N; tolerance {scale:.3g} Pa)")
    if abs(d[X_PA]) > scale or abs(d[X_PB]) > scale:
        raise ValueError(f"op is not at rest: the valve flows do not balance, dPa/dt = "
                         f"{d[X_PA]:.6g} Pa/s, dPb/dt = {d[X_PB]:.6g} Pa/s (tolerance "
                         f"{scale:.3g} Pa/s); compute it with operating_point()")
    jac = gen.jac_forward if side == "forward" else gen.jac_reverse
    J = np.array(jac(gen.as_state(x), u, 0.0, p))
    # Structural zeros at rest. The position enters the chamber equations (Eq. 35) only
    # through the volume, dP/dt = g(v, P, u) / V(y), so d(dP/dt)/dy = -(dV/dy / V) dP/dt: zero
    # wherever dP/dt = 0, i.e. at every rest point. Evaluated at `op` the generated Jacobian
    # carries the flow-balance residue of the operating point's root solve instead (~1e-10
    # 1/s), which makes A invertible and every zero-frequency gain huge and of random sign
    # (control.dcgain +/-5e15 m/V). The identity is checked on the symbolic model in
    # tests/linear (test_position_column_vanishes_at_rest), so these entries are set from the
    # structure, not from their size.
    J[_ZERO_AT_REST] = 0.0
    # The states a model option adds: the same holds for their rows. The rest state is the
    # same at every y0 but for y (the valve balance does not depend on the position, nor do
    # the added states' rest values, rest_state(y0, P, u)), so f(rest(y0)) = 0 for every y0
    # and its derivative along y0, the column df/dy, vanishes there (the chamber temperatures'
    # rows, e.g., depend on y through the volume and the wall area, times terms that vanish).
    J[4:gen.NX, X_Y] = 0.0
    name = f"servo_{side}_y0={round(y0 * 1e6):+d}um"
    if not op.options.is_base:
        name += f"_{op.options.tag}"
    nx = gen.NX
    C = np.zeros((1, nx))
    C[0, X_Y] = 1.0
    lin = ct.ss(J[:, :nx], J[:, nx:nx + 1], C, [[0.0]], inputs=["u"], outputs=["y"],
                states=list(gen.STATE_NAMES), name=name)
    lin.side = side
    lin.op = op
    lin.servo_params = params
    return lin


def natural_frequency_estimate(params: ServoParams, op: OperatingPoint) -> float:
    """Closed-form pneumatic natural frequency [rad/s] at a rest point.

    ``omega_n^2 = kappa A^2 (Pa/Va + Pb/Vb) / m``: the adiabatic stiffness of the two
    chambers against the moving mass, with the valve's pressure-flow slopes and the friction
    left out. The model options of ``op`` (:attr:`OperatingPoint.options`) enter as their
    physics says: ``heat="polytropic"`` puts ``n_poly`` in place of kappa; ``lines=True`` adds
    each line's volume ``pi D^2 L / 4`` to its chamber's (below the line mode the line is part
    of the chamber); the friction law adds its stiffness at rest to the pneumatic one
    (:meth:`FrictionLaw.rest_stiffness <workbench.model.friction.FrictionLaw.rest_stiffness>`:
    ``sigma0`` [N/m] for ``friction="lugre"``, whose slider sits on its bristles at rest: the
    pair is the bristle mode; 0 for the hybrid laws).
    The spool, the wall heat exchange (whose thermal poles are far slower) and the continuous
    centre change nothing in the formula (the centre moves the rest pressures).

    Parameters
    ----------
    params : ServoParams
        Parameters.
    op : OperatingPoint
        The rest point (its y0 [m], Pa and Pb [Pa] and model options are used).

    Returns
    -------
    float
        omega_n [rad/s].

    Examples
    --------
    >>> import workbench as wb
    >>> p = wb.ServoParams.consistent()
    >>> round(natural_frequency_estimate(p, wb.operating_point(p, 0.0)), 2)
    110.27
    >>> op = wb.operating_point(p, 0.0, model={"lines": True})
    >>> round(natural_frequency_estimate(p, op), 1)     # the lines' volume lowers it
    104.6
    """
    params = _params(params)
    x = np.asarray(op.x, dtype=float)
    y0, pa, pb = x[X_Y], x[X_PA], x[X_PB]
    va, vb = g.volumes(y0, params.vector())
    options = getattr(op, "options", None)
    if options is None or options.is_base:
        return math.sqrt(params.kappa * params.A ** 2 * (pa / va + pb / vb) / params.mass)
    n = params.n_poly if options.heat == "polytropic" else params.kappa
    if options.lines:
        vl = math.pi * params.line_diameter ** 2 * params.line_length / 4.0
        va, vb = va + vl, vb + vl
    stiffness = n * params.A ** 2 * (pa / va + pb / vb)                      # [N/m]
    stiffness += options.law.rest_stiffness(params)            # the law's, at rest [N/m]
    return math.sqrt(stiffness / params.mass)


# --------------------------------------------------------------------------- structure
#: Mode kinds of :func:`modes`, with the states whose participation names them.
MODE_KINDS = {
    "integrator": "the position integrating the velocity (exact pole at 0)",
    "mean pressure": "the slow relaxation of the mean chamber pressure, Pa + Pb",
    "pressure difference": "the relaxation of Pa - Pb with the slider held (LuGre at rest)",
    "pneumatic": "the pneumatic spring Pa - Pb against the moving mass v",
    "bristle": "the slider on its LuGre bristles, zb and v",
    "spool": "the valve spool's second-order lag, uv and wv",
    "thermal": "the chamber temperatures relaxing to the wall's, Ta and Tb",
    "line": "the connecting lines' gas columns against their volumes, Pla, Plb, qa, qb",
}
_GROUPS = {"spool": ("uv", "wv"), "thermal": ("Ta", "Tb"),
           "line": ("Pla", "Plb", "qa", "qb")}


@dataclass(frozen=True)
class Mode:
    """One mode of a linear plant: a real pole or a complex pair, and what it is.

    Attributes
    ----------
    kind : str
        One of :data:`MODE_KINDS`: the physics the pole belongs to, read from which states
        take part in it (participation factors).
    poles : tuple of complex
        The real pole, or the pair (upper half first) [rad/s].
    omega_n : float
        ``|lambda|`` [rad/s].
    zeta : float
        Damping ratio ``-Re(lambda) / |lambda|`` [-] (1 for a real pole in the left half
        plane, nan at 0).
    participation : dict
        State name -> participation factor of the mode [-] (summing to 1), with the chamber
        pressures as their sum and difference ``"Pa+Pb"``, ``"Pa-Pb"``.
    """

    kind: str
    poles: tuple
    omega_n: float
    zeta: float
    participation: dict = field(repr=False)

    @property
    def is_pair(self) -> bool:
        return len(self.poles) == 2


def modes(lin) -> tuple:
    """The modes of a plant from :func:`linearize`, each named by the physics it belongs to.

    Each eigenvalue of ``lin.A`` gets the participation factors ``|l_ki r_ki|`` (left and
    right eigenvectors, normalised to sum 1) of the states, with the chamber pressures taken
    as their sum and difference (the mean pressure and the force). A mode is named after the
    group that takes the largest share: ``integrator`` (the pole at 0); ``mean pressure``;
    the slider's oscillation, ``pneumatic`` when the pressure difference drives it or
    ``bristle`` when a friction law's own state does (its ``slider_states``: the LuGre
    bristles) (``pressure difference`` when the slider
    does not take part, as with the LuGre law at rest); ``spool``; ``thermal``; ``line``
    (:data:`MODE_KINDS`).

    Parameters
    ----------
    lin : control.StateSpace
        A model from :func:`linearize` (state names ``y, v, Pa, Pb, ...``).

    Returns
    -------
    tuple of Mode
        Sorted by ``omega_n``.

    Examples
    --------
    >>> import workbench as wb
    >>> [(m.kind, round(m.omega_n, 3)) for m in modes(linearize(wb.ServoParams(), 0.0))]
    [('integrator', 0.0), ('mean pressure', 0.035), ('pneumatic', 110.282)]
    >>> spool = modes(linearize(wb.ServoParams(), 0.0, model={"spool": True}))[-1]
    >>> spool.kind, round(spool.omega_n, 1), round(spool.zeta, 2)    # spool_wn = 2 pi 100 Hz
    ('spool', 628.3, 0.7)
    """
    names = list(lin.state_labels)
    if names[:4] != ["y", "v", "Pa", "Pb"]:
        raise TypeError(f"lin must come from linearize() (states y, v, Pa, Pb, ...), got the "
                        f"states {names}")
    A = np.asarray(lin.A, dtype=float)
    n = A.shape[0]
    T = np.eye(n)
    T[2:4, 2:4] = [[0.5, 0.5], [1.0, -1.0]]            # (Pa, Pb) -> (mean, difference)
    ev, R = np.linalg.eig(A)
    L = np.linalg.inv(R) @ np.linalg.inv(T)          # left and right eigenvectors in the
    R = T @ R                                        # coordinates (y, v, mean, diff, ...)
    part = np.abs(L.T * R)
    part = part / part.sum(axis=0)
    labels = names[:2] + ["Pa+Pb", "Pa-Pb"] + names[4:]
    scale = max(1.0, float(np.max(np.abs(ev))))
    # the states of the model's friction law that move with the slider (LuGre's zb,
    # FrictionLaw.slider_states); of every registered law for a system without its op
    options = getattr(getattr(lin, "op", None), "options", None)
    laws = (options.law,) if options is not None else tuple(LAWS.values())
    slider = tuple(dict.fromkeys(st for law in laws for st in law.slider_states
                                 if st in names))
    done, out = set(), []
    for i in np.argsort(np.abs(ev), kind="stable"):
        if i in done:
            continue
        lam = ev[i]
        if abs(lam.imag) > 1e-12 * scale:                 # a pair: find its conjugate
            j = min((k for k in range(n) if k != i and k not in done),
                    key=lambda k: abs(ev[k] - lam.conjugate()))
            done.update((i, j))
            pair = sorted((complex(lam), complex(ev[j])), key=lambda z: -z.imag)
            p = (part[:, i] + part[:, j]) / 2
            poles = tuple(pair)
        else:
            done.add(i)
            p = part[:, i]
            poles = (complex(lam.real, 0.0),)
        share = dict(zip(labels, (float(x) for x in p)))
        w = float(abs(lam))
        zeta = float(-lam.real / w) if w > 0 else math.nan
        out.append(Mode(_kind(share, w, scale, slider), poles, w, zeta, share))
    return tuple(sorted(out, key=lambda m: m.omega_n))


def _kind(share: dict, w: float, scale: float, slider: tuple) -> str:
    if w <= 1e-12 * scale or share["y"] > 0.5:
        return "integrator"
    law = sum(share[st] for st in slider)           # the friction law's own states' share
    groups = {"mean pressure": share["Pa+Pb"], "slider": share["v"] + share["Pa-Pb"] + law}
    for kind, states in _GROUPS.items():
        groups[kind] = sum(share.get(s, 0.0) for s in states)
    kind = max(groups, key=groups.get)
    if kind != "slider":
        return kind
    if law > share["Pa-Pb"]:
        return "bristle"
    return "pneumatic" if share["v"] > 0.1 else "pressure difference"


@dataclass(frozen=True)
class PlantStructure:
    """Poles, zeros and their pneumatic reading for a linear plant u -> y.

    Attributes
    ----------
    tf : control.TransferFunction
        u [V] -> y [m], written as ``(1/s) G_v(s)`` with G_v the velocity part u -> v, so the
        integrator is an exact factor s of the denominator (a conversion of the whole
        state space, ``control.tf(lin)``, may leave a rounding residue there instead). For
        reading the plant's poles and zeros and its response; a sampled loop made from it
        in polynomial form cannot hold its poles near z = 1 (see :func:`loop_transfer`):
        its margins are machine-dependent noise, :func:`margins` gives the right ones.
    poles, zeros : ndarray of complex
        Poles and zeros [rad/s], poles sorted by magnitude.
    integrator : complex
        The pole at the origin [rad/s] (position integrates velocity).
    pressure_pole : float
        The slow real pole of the mean chamber pressure [1/s] (negative).
    pressure_zero : float
        The real zero that nearly cancels it [1/s].
    pair : ndarray of complex
        The two poles of the slider's oscillation [rad/s]: the pneumatic spring-mass pair;
        with the LuGre law (``friction="lugre"``) the slider rests on its bristles and the
        pair is the bristle mode, the pneumatic spring in parallel with ``sigma0``.
    omega_n : float
        Natural frequency of the pair [rad/s].
    zeta : float
        Damping ratio of the pair [-].
    velocity_gain : float
        DC flow gain ``lim_{s->0} s G(s)`` [(m/s)/V]: the slider speed per volt of valve
        command once the pressures have settled (valve volume-flow gain over the area A).
        0 with the LuGre law, whose bristles hold the slider at rest.
    omega_n_estimate : float
        :func:`natural_frequency_estimate` [rad/s].
    modes : tuple of Mode
        Every mode, named (:func:`modes`): with model options the added ones too (the spool
        pair, the thermal poles, the line modes, the bristle pair).
    """

    tf: object = field(repr=False)
    poles: np.ndarray
    zeros: np.ndarray
    integrator: complex
    pressure_pole: float
    pressure_zero: float
    pair: np.ndarray
    omega_n: float
    zeta: float
    velocity_gain: float
    omega_n_estimate: float
    modes: tuple = field(default=(), repr=False)

    @property
    def omega_n_error(self) -> float:
        """Relative difference (numeric - estimate) / estimate [-]."""
        return (self.omega_n - self.omega_n_estimate) / self.omega_n_estimate

    def of_kind(self, kind: str) -> tuple:
        """The modes of one kind (:data:`MODE_KINDS`), slowest first."""
        if kind not in MODE_KINDS:
            raise ValueError(f"kind must be one of {', '.join(map(repr, MODE_KINDS))}, got "
                             f"{kind!r}")
        return tuple(m for m in self.modes if m.kind == kind)


def structure(lin) -> PlantStructure:
    """Transfer function u -> y, its poles and zeros, and their pneumatic reading.

    The poles are named by :func:`modes`, so a plant with model options (more states) is read
    the same way: the pressure pole is the ``mean pressure`` mode, the pair the slider's
    oscillation (``pneumatic``, or ``bristle`` with the LuGre law), whatever else the options
    add.

    Parameters
    ----------
    lin : control.StateSpace
        A model from :func:`linearize`.

    Returns
    -------
    PlantStructure

    Examples
    --------
    >>> import workbench as wb
    >>> st = structure(linearize(wb.ServoParams.consistent(), 0.0))
    >>> st.integrator, round(st.pressure_pole, 4), round(st.pressure_zero, 4)
    (0j, -0.0349, -0.0342)
    >>> round(st.velocity_gain, 4)          # [(m/s)/V]
    0.0211
    >>> wall = structure(linearize(wb.ServoParams.consistent(), 0.0, model={"heat": "wall"}))
    >>> [round(m.poles[0].real, 3) for m in wall.of_kind("thermal")]       # [1/s]
    [-0.589, -0.835]
    """
    import control as ct

    params = getattr(lin, "servo_params", None)
    op = getattr(lin, "op", None)
    if params is None or op is None:
        raise TypeError("lin must come from linearize() (it needs .servo_params and .op)")
    A = np.asarray(lin.A)
    nx = A.shape[0]
    poles = np.linalg.eigvals(A)
    poles = poles[np.argsort(np.abs(poles), kind="stable")]
    zeros = np.asarray(ct.zeros(lin), dtype=complex)
    found = modes(lin)
    integrator = poles[0]
    mean = [m for m in found if m.kind == "mean pressure"]
    pressure_pole = float(mean[0].poles[0].real) if mean else float("nan")
    slider = [m for m in found if m.kind in ("pneumatic", "bristle") and m.is_pair]
    if slider:
        pair = np.array(slider[0].poles, dtype=complex)
        omega_n = float(math.sqrt(abs((pair[0] * pair[1]).real)))
        zeta = float(-(pair[0] + pair[1]).real / (2.0 * omega_n))
    else:                                   # pragma: no cover - every model has one
        pair = np.array([np.nan, np.nan], dtype=complex)
        omega_n = zeta = float("nan")
    real_zeros = zeros[np.abs(zeros.imag) < 1e-12]
    pressure_zero = float(real_zeros[np.argmin(np.abs(real_zeros.real - pressure_pole))].real) \
        if real_zeros.size and math.isfinite(pressure_pole) else float("nan")
    # velocity subsystem (v, Pa, Pb, ...): at rest df/dy = 0, so y only integrates v
    A3, B3 = A[1:, 1:], np.asarray(lin.B)[1:, :]
    velocity_gain = float(-np.linalg.solve(A3, B3)[0, 0])
    # u -> y = (1/s) (u -> v): the integrator as an exact factor of the denominator
    C3 = np.zeros((1, nx - 1))
    C3[0, 0] = 1.0
    Gv = ct.tf(ct.ss(A3, B3, C3, [[0.0]]))
    tf = ct.tf(np.asarray(Gv.num[0][0], dtype=float),
               np.polymul(np.asarray(Gv.den[0][0], dtype=float), [1.0, 0.0]),
               inputs=list(lin.input_labels), outputs=list(lin.output_labels),
               name=f"{lin.name}_tf")
    return PlantStructure(tf=tf, poles=poles, zeros=zeros, integrator=complex(integrator),
                          pressure_pole=pressure_pole, pressure_zero=pressure_zero, pair=pair,
                          omega_n=omega_n, zeta=zeta, velocity_gain=velocity_gain,
                          omega_n_estimate=natural_frequency_estimate(params, op),
                          modes=found)


def sweep(params: ServoParams | None, name: str, values, *, y0: float = 0.0,
          side: str = "forward") -> dict:
    """Natural frequency, damping and DC flow gain against a position or a parameter.

    Parameters
    ----------
    params : ServoParams or None
        Base parameters (default: the consistent preset).
    name : str
        ``"y0"`` to sweep the slider position [m], or any :class:`ServoParams` field
        (``"Ps"`` [Pa], ``"mass"`` [kg], ...); the operating point is recomputed each time.
    values : array_like
        The values, in the field's SI unit.
    y0 : float
        Slider position [m] for parameter sweeps.
    side : {"forward", "reverse"}
        Valve side.

    Returns
    -------
    dict of ndarray
        ``values``, ``omega_n`` [rad/s], ``zeta`` [-], ``velocity_gain`` [(m/s)/V],
        ``omega_n_estimate`` [rad/s], ``pressure`` (rest pressure [Pa]), ``u`` (rest
        command [V]), ``pressure_pole`` [1/s].

    Examples
    --------
    >>> s = sweep(None, "y0", [-0.09, 0.0, 0.09])
    >>> [round(w) for w in s["omega_n"]]            # slowest at mid-stroke [rad/s]
    [177, 110, 177]
    """
    params = _params(params)
    _check_side(side)
    values = np.atleast_1d(np.asarray(values, dtype=float))
    if name != "y0" and name not in params.as_dict():
        raise TypeError(f"name must be 'y0' or a ServoParams field, got {name!r}")
    keys = ("omega_n", "zeta", "velocity_gain", "omega_n_estimate", "pressure", "u",
            "pressure_pole")
    out = {k: np.empty(values.size) for k in keys}
    for i, val in enumerate(values):
        if name == "y0":
            p, yy = params, float(val)
        else:
            p, yy = params.replace(**{name: float(val)}), y0
        op = operating_point(p, yy, side)
        st = structure(linearize(p, op))
        for k, v in (("omega_n", st.omega_n), ("zeta", st.zeta),
                     ("velocity_gain", st.velocity_gain),
                     ("omega_n_estimate", st.omega_n_estimate), ("pressure", op.pressure),
                     ("u", op.u), ("pressure_pole", st.pressure_pole)):
            out[k][i] = v
    out["values"] = values
    return out


def viscous_only(params: ServoParams | None = None, Fsfmax: float = 1e-3,
                 Dv: float = 1e-5) -> ServoParams:
    """The parameters with the friction the linear model assumes: viscous only.

    Coulomb friction is removed (``Fdf = 0``), the static friction made negligible and the
    zero-velocity band narrow, so that a moving slider is in the slip mode, where Eq. 22 reads
    ``Ff = beta v``. Static friction and the band are kept tiny but non-zero (the plant's event
    location normalises by both).

    Parameters
    ----------
    params : ServoParams, optional
        Base parameters (default: the consistent preset).
    Fsfmax : float
        Static friction to keep [N] (default 1e-3 N, a pressure difference of 2 Pa).
    Dv : float
        Half-width of the zero-velocity band [m/s] (default 1e-5 m/s).

    Returns
    -------
    ServoParams

    Examples
    --------
    >>> p = viscous_only()
    >>> p.Fdf, p.Fsfmax, p.Dv, p.beta
    (0.0, 0.001, 1e-05, 44.898)
    """
    return _params(params).replace(Fdf=0.0, Fsfmax=float(Fsfmax), Dv=float(Dv))
