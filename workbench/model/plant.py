"""The numeric plant: the generated state equations as a hybrid system with end stops.

:class:`Plant` wraps a parameter set and the compiled numerics of its model
(:mod:`workbench.model.compiled`): the right-hand side in the friction mode of a state
(:mod:`workbench.model.friction`), one sample of the integrator (:mod:`workbench.model.hybrid`),
the valve's flows, and a python-control view. The state vector's names come from the generated
model (``Plant.state_names``); the first four are always ``y, v, Pa, Pb``, at the indices
:data:`X_Y`, :data:`X_V`, :data:`X_PA`, :data:`X_PB` in every model. The friction law of the
plant's model is :attr:`Plant.law` (:mod:`workbench.model.friction`), which the plant asks
for its parameter checks and its continuous-time frictions.
"""
from __future__ import annotations

import numpy as np

from .._checks import choice, integer, number
from ..params import ServoParams
from ..options import ModelOptions
from .accuracy import DEFAULT_ACCURACY, DEFAULT_NSUB, substeps
from .compiled import BASE, kernels
from .friction import CONTINUOUS
from .operating import operating_point
from .valve import SIDE_NAMES, U_CENTRE, U_MAX, U_MIN
from .variants import module as model_module

__all__ = ["Plant", "MODE_NAMES", "STATE_NAMES", "STICK", "BAND", "SLIP", "ENDSTOP",
           "classify", "advance", "DEFAULT_NSUB", "check_state", "check_step", "X_Y", "X_V",
           "X_PA", "X_PB"]

_M = BASE.model
STICK, BAND, SLIP, ENDSTOP = _M.STICK, _M.BAND, _M.SLIP, _M.ENDSTOP
#: Indices of the four states every model starts with: position, velocity, chamber pressures.
X_Y, X_V, X_PA, X_PB = _M.X_Y, _M.X_V, _M.X_PA, _M.X_PB
#: Friction-mode names by code.
MODE_NAMES = _M.MODE_NAMES
#: State names of the base model.
STATE_NAMES = _M.STATE_NAMES


def check_state(x, nx: int = _M.NX, names=STATE_NAMES, units=None) -> np.ndarray:
    """`x` as a float array of shape (nx,), finite, with positive (absolute) pressures (and,
    given the `units`, every added state in Pa or K positive too)."""
    try:
        x = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"x must be a state [{', '.join(names)}] of numbers, got "
                        f"{type(x).__name__}") from None
    if x.shape != (nx,):
        raise ValueError(f"x must be a state [{', '.join(names)}] of shape ({nx},), got shape "
                         f"{x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"x must be finite, got {x.tolist()}")
    if x[X_PA] <= 0 or x[X_PB] <= 0:
        raise ValueError(f"chamber pressures must be > 0 Pa (absolute), got "
                         f"{[float(x[X_PA]), float(x[X_PB])]}")
    for name, unit, value in zip(names[4:], (units or ())[4:], x[4:]):
        if unit in ("Pa", "K") and not value > 0:
            raise ValueError(f"{name} must be > 0 {unit} (absolute), got {value}")
    return x


def _check_u(u) -> float:
    return number("u", u, "V")


def check_step(Ts, nsub) -> tuple[float, int]:
    """(Ts, nsub) checked: a sample time > 0 s and an integer number of substeps >= 1."""
    return number("Ts", Ts, "s", positive=True), integer("nsub", nsub, minimum=1)


def classify(params: ServoParams, x) -> str:
    """Friction mode name of state `x` (see :mod:`workbench.model.friction`)."""
    return Plant(params).mode(x)


def advance(params: ServoParams, x, u: float, Ts: float = 1e-3, nsub: int | None = None):
    """The sampled plant: state after Ts [s] with the command u [V] held (numpy array)."""
    return Plant(params).step(x, u, Ts, nsub)


class Plant:
    """The valve-cylinder plant of the paper, numerically.

    Parameters
    ----------
    params : ServoParams, optional
        Parameters (default: the consistent preset).
    model : ModelOptions or dict, optional
        The model (:class:`workbench.ModelOptions`): the paper's (default) or one with
        extensions, e.g. ``{"spool": True}``. Its state vector is :attr:`state_names`.

    Notes
    -----
    The valve command is saturated to [0, 10] V (the valve's input range), physically, not as
    an input check: any finite voltage is accepted.

    Examples
    --------
    >>> import workbench as wb
    >>> plant = wb.Plant()
    >>> x = [0.0, 0.0, 4e5, 3e5]
    >>> plant.mode(x)          # 49 N of pressure force beats the 31.9 N of static friction
    'band'
    >>> dx = plant.rhs(x, 5.0)
    >>> round(float(dx[1]), 1)  # (A (Pa - Pb) - Fsfmax) / m  [m/s^2]
    34.4
    >>> plant.state_names
    ('y', 'v', 'Pa', 'Pb')
    """

    def __init__(self, params: ServoParams | None = None, model=None):
        self.params = params = ServoParams.coerce(params)
        self.options = ModelOptions.coerce(model).check_params(params)
        self.kernels = BASE if self.options.is_base else kernels(model_module(self.options))
        vec = params.vector()
        #: The parameter vector the compiled numerics run on: ServoParams.vector() and the
        #: model's constants of the parameters alone (``model.derived``), computed once here
        #: instead of at every sample.
        self.p = np.concatenate([vec, self.model.derived(vec)])

    def __repr__(self):
        model = "" if self.options.is_base else f", model={self.options.tag!r}"
        return (f"Plant(mass={self.params.mass} kg, C={self.params.C}, Ps={self.params.Ps} Pa"
                f"{model})")

    def operating_point(self, y0: float = 0.0, side: str = "forward"):
        """The rest state of this plant (its parameters and model) at y0 [m]
        (:func:`workbench.operating_point`)."""
        return operating_point(self.params, y0, side, self.options)

    @property
    def model(self):
        """The generated model module (names, indices and functions of the numerics)."""
        return self.kernels.model

    @property
    def law(self):
        """The friction law of the plant's model (:class:`workbench.model.friction.FrictionLaw`)."""
        return self.kernels.law

    @property
    def state_names(self) -> tuple:
        """Names of the state vector (the first four: y, v, Pa, Pb)."""
        return self.model.STATE_NAMES

    @property
    def state_units(self) -> tuple:
        """Units of the state vector."""
        return self.model.STATE_UNITS

    @property
    def nx(self) -> int:
        """Length of the state vector."""
        return self.model.NX

    def check_state(self, x) -> np.ndarray:
        """`x` checked as a state of this plant (shape, finite, positive pressures)."""
        return check_state(x, self.nx, self.state_names, self.state_units)

    def _state(self, x):
        return self.model.as_state(self.check_state(x))

    def rhs(self, x, u: float) -> np.ndarray:
        """dx/dt [m/s, m/s^2, Pa/s, Pa/s, ...] at state x and command u [V], in the friction
        mode that :meth:`mode` assigns to x (in stick and at a stop v is taken 0)."""
        d, _ = self.kernels.rhs_at(self._state(x), _check_u(u), self.p)
        return np.array(d)

    def mode(self, x) -> str:
        """Friction mode of x: ``"stick"``, ``"band"``, ``"slip"`` or ``"endstop"``."""
        return MODE_NAMES[self.kernels.classify(self._state(x), self.p)[0]]

    def _side(self, u):
        u = min(max(_check_u(u), U_MIN), U_MAX)
        return u, SIDE_NAMES[0 if u >= U_CENTRE else 1]

    def flows(self, x, u: float) -> np.ndarray:
        """Net mass inflows (dMa, dMb) [kg/s] into the chambers (with the option ``lines``:
        the valve's, into the lines; the chambers' inflows are then the states qa, qb)."""
        x = self.check_state(x)
        u, side = self._side(u)
        fn = getattr(self.model, f"flows_{side}")
        return np.array(fn(self.model.as_state(x), u, self.p))

    def path_flows(self, x, u: float) -> dict:
        """The four flow paths [kg/s] at state x and command u [V].

        Returns a dict ``{"supply->A": ..., "A->exhaust": ..., "supply->B": ...,
        "B->exhaust": ...}`` (each positive along its name) plus ``"kinds"``: which paths are
        throttling orifices and which gap leaks on this valve side (they swap at 5 V), and
        ``"side"``. ``flows(x, u)`` is (supply->A - A->exhaust, supply->B - B->exhaust)."""
        m = self.model
        x = self.check_state(x)
        u, side = self._side(u)
        fn = getattr(m, f"paths_{side}")
        out = dict(zip(m.PATHS, (float(q) for q in fn(m.as_state(x), u, self.p))))
        out["kinds"] = dict(zip(m.PATHS, m.PATH_KINDS[side]))
        out["side"] = side
        return out

    def valve_area(self, u) -> np.ndarray:
        """Effective orifice area S [m^2] at command u [V] (scalar or array; Eq. 4 with
        a = |u - 5|, u saturated to [0, 10] V).

        Examples
        --------
        >>> round(float(Plant().valve_area(10.0)) * 1e6, 3)     # [mm^2] at full opening
        1.57
        """
        u = np.asarray(u, dtype=float)
        if not np.all(np.isfinite(u)):
            raise ValueError("u must be finite [V]")
        a = np.abs(np.clip(u, U_MIN, U_MAX) - U_CENTRE)
        return np.vectorize(lambda ai: self.model.valve_area(ai, self.p)[0], otypes=[float])(a)

    def orifice_flow(self, P1, P2, S) -> np.ndarray:
        """Orifice mass flow [kg/s] from P1 to P2 [Pa, absolute, > 0] through area S [m^2]
        (Eqs. 5-6; negative when P2 > P1). Broadcasts over arrays."""
        P1, P2, S = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (P1, P2, S)))
        if np.any(~(P1 > 0)) or np.any(~(P2 > 0)):
            raise ValueError("P1 and P2 must be absolute pressures > 0 Pa")
        if np.any(~(S >= 0)):
            raise ValueError("S must be >= 0 m^2")
        return np.vectorize(lambda a, b, c: self.model.orifice_flow(a, b, c, self.p)[0],
                            otypes=[float])(P1, P2, S)

    def gap_flow(self, P1, P2, rho, L) -> np.ndarray:
        """Gap (clearance) leak mass flow [kg/s] from P1 to P2 [Pa, absolute, > 0] with the
        gas density rho [kg/m^3, > 0] over the overlap L [m, > 0] of the closing land (Eq. 14:
        pi d_s (d_h - d_s)^3 rho (P1 - P2) / (96 mu L); negative when P2 > P1). Broadcasts
        over arrays.

        The model takes rho at the nominal downstream pressure, P / (R T) (Eqs. 13-15), and
        L = L0 + x_max |u - 5| / 5 (docs/model.md, sections 2.2 and 2.4); :meth:`path_flows`
        gives the leaks of a state with those choices made.

        Examples
        --------
        >>> import workbench as wb
        >>> p = wb.ServoParams.consistent()
        >>> m = wb.Plant(p).gap_flow(5e5, p.Pe, p.Pe / (p.R * p.T), p.L0)   # A -> exhaust
        >>> round(float(m) * 1e6, 2)                                           # [mg/s]
        1.72
        """
        P1, P2, rho, L = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                               for v in (P1, P2, rho, L)))
        if np.any(~(P1 > 0)) or np.any(~(P2 > 0)):
            raise ValueError("P1 and P2 must be absolute pressures > 0 Pa")
        if np.any(~(rho > 0)):
            raise ValueError("rho must be > 0 kg/m^3")
        if np.any(~(L > 0)):
            raise ValueError("L must be > 0 m")
        return np.vectorize(lambda a, b, c, d: self.model.gap_flow(a, b, c, d, self.p)[0],
                            otypes=[float])(P1, P2, rho, L)

    def step(self, x, u: float, Ts: float = 1e-3, nsub: int | None = None) -> np.ndarray:
        """State after one sample Ts [s] with u [V] held (the simulator's integrator; nsub RK4
        substeps, by default those of :func:`workbench.simulate`'s accuracy budget).

        Examples
        --------
        >>> Plant().step([0.0, 0.0, 5e5, 5e5], 5.0, Ts=-1e-3)
        Traceback (most recent call last):
        ...
        ValueError: Ts must be > 0 s, got -0.001
        """
        Ts, nsub = check_step(Ts, self.default_nsub(Ts) if nsub is None else nsub)
        x1, _ = self.kernels.advance(self._state(x), _check_u(u), self.p, Ts, nsub)
        return np.array(x1)

    def default_nsub(self, Ts: float) -> int:
        """The RK4 substeps per sample of Ts [s] that :func:`workbench.simulate` uses by default
        (the accuracy budget :data:`workbench.model.accuracy.DEFAULT_ACCURACY`)."""
        return substeps(self, Ts, DEFAULT_ACCURACY)

    def _continuous(self, friction, v_smooth):
        """(p, v_smooth for rhs_smooth, the friction, v_smooth) of the continuous-time system
        with the friction `friction` among the law's (:attr:`FrictionLaw.continuous
        <workbench.model.friction.FrictionLaw.continuous>`)."""
        law = self.law
        allowed = law.continuous
        friction = choice("friction", allowed[0] if friction is None else friction, allowed)
        if friction == "tanh":
            v_smooth = number("v_smooth", 1e-3 if v_smooth is None else v_smooth, "m/s",
                              positive=True)
            return self.p, v_smooth, friction, v_smooth
        if v_smooth is not None:
            raise ValueError("v_smooth is for friction='tanh'; "
                             + (f"friction={friction!r} has" if friction in CONTINUOUS
                                else f"{law.title} has") + " no smoothing scale")
        if friction != "viscous":                  # the law's own: continuous already
            return self.p, 1.0, friction, None
        # its viscous part only: the smooth rhs with the law's Coulomb and static levels set
        # to 0 (its tanh term is then multiplied by 0; stiction does not enter the smooth rhs)
        p = self.p.copy()
        for fld in law.coulomb:
            p[getattr(self.model, f"I_{fld}")] = 0.0
        return p, 1.0, friction, None

    def to_nlsys(self, dt: float | None = None, nsub: int | None = None,
                 v_smooth: float | None = None, name: str | None = None, *,
                 friction: str | None = None):
        """The plant as a python-control :class:`~control.NonlinearIOSystem`.

        Parameters
        ----------
        dt : float or None
            A float ``Ts`` [s]: the sampled plant ``x(k+1) = F(x(k), u(k))`` that integrates
            exactly like :func:`simulate` (hybrid friction, end stops). None: a
            continuous-time system for :func:`control.linearize` and continuous simulation,
            with the friction that `friction` names (no stiction, no end stops in either).
        nsub : int, optional
            RK4 substeps per sample for the sampled plant (default: those of
            :func:`workbench.simulate`, :meth:`default_nsub`).
        v_smooth : float, optional
            Velocity scale of the ``"tanh"`` friction [m/s] (default 1e-3 m/s).
        name : str, optional
            System name. Default: ``"servo"`` for the sampled plant, ``"servo_tanh"`` or
            ``"servo_viscous"`` for the continuous one.
        friction : {"tanh", "viscous", "lugre"}, optional
            Friction of the continuous-time system (for ``dt=None`` only): one of the
            model's friction law's (:attr:`law`, its ``continuous``), by default its first:
            ``"tanh"`` (the behaviour of earlier versions), and ``"lugre"`` for a model with
            the LuGre law, whose only choice it is: that law is continuous already. With the
            ``"stribeck"`` law, ``"tanh"`` smooths its sign, ``g(v) tanh(v / v_smooth) +
            sigma2 v``, and ``"viscous"`` keeps ``sigma2 v`` (the law's ``coulomb`` levels
            set to 0); with ``"zeroband_stop"`` both are Eq. 22's, as below:

            * ``"tanh"``: Coulomb friction smoothed, ``Ff = Fdf tanh(v / v_smooth) + beta v``.
              Close to the hybrid plant in slip, but at v = 0 its slope is
              ``beta + Fdf / v_smooth``: ``control.linearize`` at a rest point gives
              ``d(dv/dt)/dv = -(beta + Fdf / v_smooth) / m`` (-52686 1/s with the consistent
              preset and the default v_smooth), not :func:`workbench.linearize`'s
              ``-beta / m`` (-89.8 1/s).
            * ``"viscous"``: ``Ff = beta v``, the friction of the linear model
              (:func:`workbench.linearize`, :func:`workbench.linear.viscous_only`):
              ``control.linearize`` on it reproduces :func:`workbench.linearize`, up to
              its finite differences.

        Returns
        -------
        control.NonlinearIOSystem
            States as :attr:`state_names`; input ``u`` [V]; output ``y`` [m]. Attribute
            ``friction``: ``"hybrid"`` (sampled), ``"tanh"`` or ``"viscous"``; ``v_smooth``
            [m/s] (None unless ``"tanh"``).

        Raises
        ------
        ValueError
            If `friction` is unknown, or given with `dt` (the sampled plant always has the
            hybrid friction of :func:`simulate`), or if `v_smooth` is given with
            ``friction="viscous"``.

        Examples
        --------
        >>> import control as ct, workbench as wb
        >>> p = wb.ServoParams.consistent()
        >>> op = wb.operating_point(p, 0.0)
        >>> nl = wb.Plant(p).to_nlsys(friction="viscous")
        >>> nl.name, nl.friction
        ('servo_viscous', 'viscous')
        >>> round(float(ct.linearize(nl, op.x, [op.u]).A[1, 1]), 1)    # -beta/m [1/s]
        -89.8
        >>> round(float(wb.linearize(p, op).A[1, 1]), 1)
        -89.8
        >>> tanh = wb.Plant(p).to_nlsys(friction="tanh")               # v_smooth = 1e-3 m/s
        >>> round(float(ct.linearize(tanh, op.x, [op.u]).A[1, 1]))     # -(beta + Fdf/v_smooth)/m
        -52686
        """
        import control as ct                 # python-control: loaded on first use
        k = self.kernels
        as_state = self.model.as_state
        if dt is None:
            p, vs, friction, v_smooth = self._continuous(friction, v_smooth)

            def upd(t, x, u, params):
                return np.array(k.rhs_smooth(as_state(x), float(u[0]), p, vs))
            dtv = 0
            name = f"servo_{friction}" if name is None else name
        else:
            if friction is not None and friction != "hybrid":
                raise ValueError(f"friction={friction!r} is for the continuous-time system "
                                 "(dt=None); the sampled plant has the hybrid friction of "
                                 "simulate()")
            if v_smooth is not None:
                raise ValueError("v_smooth is for the continuous-time system (dt=None)")
            friction = "hybrid"
            dt = number("dt", dt, "s", positive=True)
            nsub = self.default_nsub(dt) if nsub is None else integer("nsub", nsub, minimum=1)
            p = self.p

            def upd(t, x, u, params):
                return np.array(k.advance(as_state(x), float(u[0]), p, dt, nsub)[0])
            dtv = dt
            name = "servo" if name is None else name
        sys = ct.nlsys(upd, lambda t, x, u, params: x[0:1], inputs=["u"], outputs=["y"],
                       states=list(self.state_names), dt=dtv, name=name)
        sys.friction = friction
        sys.v_smooth = v_smooth if friction == "tanh" else None
        return sys
