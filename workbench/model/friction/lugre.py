"""The hybrid guards of the friction law ``"lugre"``: a continuous law and the end stops.

Templates bound to a generated model (see :mod:`.zeroband`). The LuGre law is
continuous in the state (the bristle deflection ``zb`` is the model's state
``model.FRICTION_STATE``), so it has one mode of motion, with the code ``SLIP``; the plant's
end stops are the other:

========  ==========================================================================
mode      meaning
========  ==========================================================================
slip      the LuGre dynamics (no stick mode: sticking is the bristles' spring)
endstop   held at a stop (v = 0; the bristles keep their deflection) while the net force
          at v = 0, ``Fp - sigma0 zb`` (the law's friction at v = 0 is sigma0 zb),
          points into the stop; released the moment it points back into the stroke
========  ==========================================================================

:func:`lugre_nsub` says how many RK4 substeps per sample the bristle dynamics need;
:data:`LAW` is the law's :class:`~workbench.model.friction.base.FrictionLaw`, which gives that
advice to the accuracy budget and checks every run's peak speed against it.
"""
from __future__ import annotations

import math
import sys
import warnings

from ..._checks import number
from ...params import ServoParams
from ..._jit import template
from .base import FrictionLaw
from .common import held_at, pressure_force, sign, stop_gap, stop_mode  # noqa: F401

__all__ = ["classify", "triggered", "gfun", "TEMPLATES", "lugre_nsub", "RK4_REAL_LIMIT",
           "SubstepWarning", "check_substep", "SUBSTEP_MARGIN", "LuGre", "LAW"]

#: Bound by specialisation: the generated model module.
model = None

#: The template functions of this module, in dependency order.
TEMPLATES = ("sign", "pressure_force", "held_at", "stop_gap", "stop_mode", "net_force",
             "classify", "triggered", "gfun")

#: RK4's stability limit on the negative real axis (h lambda >= -2.7853), as
#: :data:`workbench.symbolic.friction_laws.RK4_REAL_LIMIT`.
RK4_REAL_LIMIT = -2.785293563405282


@template(inline="always")
def net_force(x, p):
    """The net force [N] at v = 0: ``Fp - sigma0 zb``."""
    return pressure_force(x, p) - p[model.I_sigma0] * x[model.FRICTION_STATE]


@template
def classify(x, p):
    """Mode of state `x` with the reset it implies: (mode, s, x)."""
    w = held_at(x, p)
    if w != 0.0:
        return stop_mode(x, p, w, -w * net_force(x, p) > 0.0, model.SLIP)
    return model.SLIP, sign(x[model.X_V]), x


@template
def triggered(x, mode, s, p):
    """True when the state has left its mode."""
    if mode == model.ENDSTOP:
        return -s * net_force(x, p) > 0.0
    return stop_gap(x, p) > 0.0


@template
def gfun(x, mode, s, p):
    """Event function of a mode, normalised: > 0 once the state has left the mode."""
    if mode == model.ENDSTOP:
        return -s * net_force(x, p) / p[model.I_Fs]
    return stop_gap(x, p)


def lugre_nsub(params, v_max: float, Ts: float = 1e-3, margin: float = 1.0) -> int:
    """The fewest RK4 substeps per sample that keep the LuGre law's bristle dynamics stable
    up to the speed `v_max` [m/s].

    In sliding the bristle deflection relaxes at the rate ``sigma0 |v| / g(v)`` [1/s]
    (:func:`workbench.symbolic.friction_laws.derive_lugre`, ``stiff_rate``), at most
    ``sigma0 |v| / Fc``; at rest the slider on its bristles oscillates at
    ``sqrt(sigma0 / m)`` [rad/s]. RK4 with the step h = Ts/nsub is stable while h times the
    first stays within ``|RK4_REAL_LIMIT| / margin`` = 2.785 / margin, and h times the second
    (far smaller with the defaults) within 2.6 / margin, a little inside RK4's reach along
    the imaginary axis (2.83). With the defaults (sigma0 = 318910 N/m, Fc = 18.303 N) the
    default 1/3 ms substep is stable up to 0.48 m/s. Beyond the limit the run does not blow
    up: the slider settles at a wrong speed, about the limit's (the unstable bristle
    relaxation acts as extra friction), so choose nsub before the run.

    Parameters
    ----------
    params : ServoParams
        Parameters (``sigma0`` [N/m], ``Fc`` [N], ``mass`` [kg]).
    v_max : float
        The largest sliding speed to stay stable at [m/s], > 0.
    Ts : float
        Sample time [s], > 0.
    margin : float
        Safety factor >= 1 on the step [-].

    Returns
    -------
    int

    Examples
    --------
    >>> import workbench as wb
    >>> p = wb.ServoParams.consistent()
    >>> lugre_nsub(p, 0.125), lugre_nsub(p, 0.47), lugre_nsub(p, 0.61)   # [m/s]
    (1, 3, 4)
    """
    params = ServoParams.coerce(params)
    v_max = number("v_max", v_max, "m/s", positive=True)
    Ts = number("Ts", Ts, "s", positive=True)
    margin = number("margin", margin, "(-)", positive=True)
    if margin < 1.0:
        raise ValueError(f"margin must be >= 1, got {margin}")
    slide = params.sigma0 * v_max / params.Fc * Ts * margin / -RK4_REAL_LIMIT
    pair = math.sqrt(params.sigma0 / params.mass) * Ts * margin / 2.6
    return max(1, math.ceil(max(slide, pair)))


class SubstepWarning(UserWarning):
    """A run of the LuGre law reached speeds near or beyond RK4's stability limit for its
    substep: its bristle dynamics may have settled at a wrong state (:func:`lugre_nsub`)."""


#: :func:`check_substep` warns from this fraction of the limit speed on: beyond the limit an
#: unstable run settles near it (within a few %), not beyond.
SUBSTEP_MARGIN = 0.9


def check_substep(params, v_peak: float, Ts: float, nsub: int) -> None:
    """Warn (:class:`SubstepWarning`) when a LuGre run's peak speed `v_peak` [m/s] reached
    :data:`SUBSTEP_MARGIN` of the speed up to which RK4 with the substep Ts/nsub [s] is stable
    for its bristles; :func:`workbench.simulate` calls this after every LuGre run.

    Examples
    --------
    >>> import warnings, workbench as wb
    >>> p = wb.ServoParams.consistent()
    >>> check_substep(p, 0.2, 1e-3, 3)                      # 0.2 m/s: far inside
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     check_substep(p, 0.5, 1e-3, 3)
    >>> print(w[0].message)
    the LuGre law's bristles are stable with nsub = 3 only up to 0.48 m/s, and the run reached 0.5 m/s: its bristle state may have settled wrong; use nsub >= 4 (lugre_nsub)
    """
    h = Ts / nsub
    v_lim = -RK4_REAL_LIMIT * params.Fc / (params.sigma0 * h)
    if v_peak >= SUBSTEP_MARGIN * v_lim:
        need = lugre_nsub(params, v_peak / SUBSTEP_MARGIN, Ts)
        warnings.warn(f"the LuGre law's bristles are stable with nsub = {nsub} only up to "
                      f"{v_lim:.3g} m/s, and the run reached {v_peak:.3g} m/s: its bristle "
                      f"state may have settled wrong; use nsub >= {need} (lugre_nsub)",
                      SubstepWarning, stacklevel=3)


class LuGre(FrictionLaw):
    """The LuGre law (module notes): continuous, with the bristle deflection ``zb`` [m] as its
    state. Its substep advice is :func:`lugre_nsub` (the accuracy budget keeps the margin
    :data:`SUBSTEP_MARGIN`, which :func:`check_substep` checks after every run); at rest the
    slider sits on its bristles, stiffness ``sigma0``; its only continuous-time friction is
    itself."""

    name = "lugre"
    title = "the LuGre law"
    guards = sys.modules[__name__]
    modes = ("slip", "endstop")
    continuous = ("lugre",)
    coulomb = ()
    slider_states = ("zb",)
    substep_margin = SUBSTEP_MARGIN
    static = "Fs"

    def derive(self):
        """The symbolic law (:func:`workbench.symbolic.friction_laws.lugre_model`)."""
        from ...symbolic.friction_laws import lugre_model        # sympy: on first use
        return lugre_model()

    def stable_substeps(self, params, v_max: float, Ts: float = 1e-3) -> int:
        """:func:`lugre_nsub`."""
        return lugre_nsub(params, v_max, Ts)

    def after_run(self, params, v_peak: float, Ts: float, nsub: int) -> None:
        """:func:`check_substep`: warn when the run's peak speed reached the bristles' RK4
        limit for its substep."""
        check_substep(params, v_peak, Ts, nsub)

    def rest_stiffness(self, params) -> float:
        """The bristle stiffness ``sigma0`` [N/m]: at rest the slider sits on its bristles."""
        return params.sigma0

    def held_states(self, params, fp: float) -> tuple:
        """The bristle deflection that carries the pressure force `fp` [N] at rest,
        ``fp / sigma0`` [m] (at v = 0 the law's force is ``sigma0 zb``)."""
        return (fp / params.sigma0,)

    def settle(self, plant, x, u: float):
        """`x` with the bristle deflection at its steady state (``dzb/dt = 0``) for the speed
        and pressures of `x` under the command u [V], by bisection on the model's own rate
        (200 halvings of +/- twice the larger static level over sigma0)."""
        params = plant.params
        k = plant.model.FRICTION_STATE
        hi = 2.0 * max(params.Fs, params.Fsfmax) / params.sigma0
        lo, up = -hi, hi

        def rate(z):
            x[k] = z
            return plant.rhs(x, u)[k]
        r_lo = rate(lo)
        for _ in range(200):
            mid = 0.5 * (lo + up)
            r_mid = rate(mid)
            if (r_mid > 0) == (r_lo > 0):
                lo, r_lo = mid, r_mid
            else:
                up = mid
        x[k] = 0.5 * (lo + up)
        return x


#: The law (registered by :mod:`workbench.model.friction`).
LAW = LuGre()
