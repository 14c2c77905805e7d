"""The hybrid guards of the friction law ``"lugre"``: a continuous law and the end stops.

Templates bound to a generated model (see :mod:`workbench.model.friction`). The LuGre law is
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

:func:`lugre_nsub` says how many RK4 substeps per sample the bristle dynamics need.
"""
from __future__ import annotations

import math

from .._jit import template
from .friction_common import held_at, pressure_force, sign, stop_gap, stop_mode

__all__ = ["classify", "triggered", "gfun", "TEMPLATES", "lugre_nsub", "RK4_REAL_LIMIT",
           "SubstepWarning", "check_substep", "SUBSTEP_MARGIN", "nsub_advice"]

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
    return model.SLIP, sign(x[1]), x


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
    from .._checks import number
    from ..params import ServoParams
    params = ServoParams.coerce(params)
    v_max = number("v_max", v_max, "m/s", positive=True)
    Ts = number("Ts", Ts, "s", positive=True)
    margin = number("margin", margin, "(-)", positive=True)
    if margin < 1.0:
        raise ValueError(f"margin must be >= 1, got {margin}")
    slide = params.sigma0 * v_max / params.Fc * Ts * margin / -RK4_REAL_LIMIT
    pair = math.sqrt(params.sigma0 / params.mass) * Ts * margin / 2.6
    return max(1, math.ceil(max(slide, pair)))


def nsub_advice(params, v_max: float, Ts: float) -> int:
    """The law's advice to the accuracy budget (:mod:`workbench.model.accuracy`): the
    substeps its bristles need up to the speed `v_max` [m/s], with the margin that
    :func:`check_substep` keeps (:data:`SUBSTEP_MARGIN`)."""
    return lugre_nsub(params, max(v_max, 1e-6) / SUBSTEP_MARGIN, Ts)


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
    import warnings
    h = Ts / nsub
    v_lim = -RK4_REAL_LIMIT * params.Fc / (params.sigma0 * h)
    if v_peak >= SUBSTEP_MARGIN * v_lim:
        need = lugre_nsub(params, v_peak / SUBSTEP_MARGIN, Ts)
        warnings.warn(f"the LuGre law's bristles are stable with nsub = {nsub} only up to "
                      f"{v_lim:.3g} m/s, and the run reached {v_peak:.3g} m/s: its bristle "
                      f"state may have settled wrong; use nsub >= {need} (lugre_nsub)",
                      SubstepWarning, stacklevel=3)
