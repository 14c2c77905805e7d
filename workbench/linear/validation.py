"""The linear model against the nonlinear one: linear step responses, the valve kink,
step comparisons."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _checks
from ..model.operating import OperatingPoint, operating_point
from ..model.valve import U_CENTRE
from ..params import ServoParams
from ._common import _check_Ts, _gains, _params
from ..controllers.pid import IncrementalPID
from .loop import discretize, loop_transfer, pid_ss
from .plant import linearize

__all__ = ["linear_step", "kink_error", "StepComparison", "compare_step"]


def linear_step(lin, pid, dy: float, t_end: float, Ts: float = 1e-3):
    """Linear closed-loop response to a reference step of `dy` from the rest point.

    Parameters
    ----------
    lin : control.StateSpace
        Continuous model from :func:`linearize`.
    pid : IncrementalPID or (kp, ki, kd)
        Controller gains [V/m].
    dy : float
        Step height [m].
    t_end : float
        Duration [s].
    Ts : float
        Sample time [s].

    Returns
    -------
    (ndarray, ndarray, ndarray)
        Sample times [s], position y [m] (absolute: y0 + deviation), command u [V]
        (absolute).

    Examples
    --------
    >>> import workbench as wb
    >>> t, y, u = linear_step(linearize(wb.ServoParams.consistent(), 0.0), (8, 1e-5, 1e-4),
    ...                       0.001, 30.0)
    >>> round(float(y[-1]) * 1e3, 3)          # [mm]
    0.999
    """
    import control as ct

    Ts = _check_Ts(Ts)
    dy = _checks.number("dy", dy, "m")
    t_end = _checks.number("t_end", t_end, "s", positive=True)
    L = loop_transfer(lin, pid, Ts)
    # r -> (y, u): u = C (r - y), y = G u
    T = ct.feedback(L, 1)
    S = ct.feedback(pid_ss(pid, Ts), discretize(lin, Ts))   # r -> u
    n = int(math.floor(t_end / Ts + 1e-9)) + 1
    t = np.arange(n) * Ts
    r = np.full(n, dy)
    y = ct.forced_response(T, timepts=t, inputs=r).outputs
    u = ct.forced_response(S, timepts=t, inputs=r).outputs
    op = getattr(lin, "op", None)
    y0 = float(op.x[0]) if op is not None else 0.0
    u0 = float(op.u) if op is not None else 0.0
    return t, y0 + np.asarray(y), u0 + np.asarray(u)


def kink_error(op: OperatingPoint, kp: float) -> float:
    """Tracking error [m] at which the proportional action alone reaches the 5 V kink.

    The linear model of the `op.side` valve side holds while the command stays on that side;
    starting from the rest command u_op, a step that needs an error of the opposite sign larger
    than ``|u_op - 5| / Kp`` crosses 5 V at once (the PID's first increment is about Kp e).

    Parameters
    ----------
    op : OperatingPoint
        The rest point.
    kp : float
        Proportional gain [V/m].

    Returns
    -------
    float
        The error [m], signed: negative for a forward point (errors below it cross to reverse).

    Examples
    --------
    >>> import workbench as wb
    >>> round(kink_error(wb.operating_point(), 8.0) * 1e3, 2)     # [mm]
    -3.92
    """
    kp = _checks.number("kp", kp, "V/m", positive=True)
    return (U_CENTRE - float(op.u)) / kp


@dataclass(frozen=True)
class StepComparison:
    """A reference step of the nonlinear closed loop next to the linear one.

    Attributes
    ----------
    t : ndarray
        Sample times [s].
    r : ndarray
        Reference [m].
    y_nonlinear, y_linear : ndarray
        Positions [m] of the nonlinear loop (:func:`workbench.simulate`) and of the linear loop.
    u_nonlinear, u_linear : ndarray
        Commands [V].
    mode : ndarray of int
        Friction mode of the nonlinear run per sample (``workbench.plant.MODE_NAMES``).
    nrms : float
        Normalised RMS difference ``rms(y_nonlinear - y_linear) / |dy|`` [-].
    dy : float
        Step height [m].
    y0 : float
        Start position [m].
    side : str
        Valve side of the linear model.
    crossed_kink : bool
        True if the nonlinear command left the linear model's valve side.
    """

    t: np.ndarray
    r: np.ndarray
    y_nonlinear: np.ndarray
    y_linear: np.ndarray
    u_nonlinear: np.ndarray
    u_linear: np.ndarray
    mode: np.ndarray
    nrms: float
    dy: float
    y0: float
    side: str
    crossed_kink: bool

    def mode_fractions(self) -> dict:
        """Fraction of samples [-] spent in each friction mode of the nonlinear run."""
        from ..model.plant import MODE_NAMES
        counts = np.bincount(self.mode, minlength=len(MODE_NAMES))
        return {n: float(c) / self.mode.size for n, c in zip(MODE_NAMES, counts)}


def compare_step(params: ServoParams | None, y0: float, dy: float, pid=None,
                 t_end: float = 30.0, Ts: float = 1e-3, nsub: int | None = None,
                 side: str = "forward", model=None) -> StepComparison:
    """A small reference step of the nonlinear loop against the linear loop at the same point.

    Both start at rest at the operating point at `y0` (:func:`workbench.operating_point`) with
    the controller at the rest command; the reference jumps to ``y0 + dy`` at t = 0.

    Parameters
    ----------
    params : ServoParams or None
        Parameters (default: the consistent preset).
    y0 : float
        Start position [m].
    dy : float
        Step height [m] (non-zero).
    pid : IncrementalPID or (kp, ki, kd), optional
        Controller; default Table 4.
    t_end : float
        Duration [s].
    Ts : float
        Sample time [s].
    nsub : int, optional
        RK4 substeps per sample of the nonlinear run (default: the simulator's).
    side : {"forward", "reverse"}
        Valve side of the operating point and the linear model.
    model : ModelOptions or dict, optional
        The model (:class:`workbench.ModelOptions`; default the paper's): its operating point,
        its linearization and its nonlinear plant. With the continuous valve centre the rest
        point is u = 5 V, so `crossed_kink` reports any crossing of 5 V (where that model
        has no kink).

    Returns
    -------
    StepComparison

    Examples
    --------
    >>> import workbench as wb
    >>> from workbench.linear import viscous_only
    >>> c = compare_step(viscous_only(wb.ServoParams.consistent()), 0.0, 0.001, t_end=20.0)
    >>> c.nrms < 0.005, c.crossed_kink
    (True, False)
    """
    from ..model.plant import DEFAULT_NSUB, Plant
    from ..reference import step
    from ..simulate import simulate

    params = _params(params)
    dy = _checks.number("dy", dy, "m")
    y0 = _checks.number("y0", y0, "m")
    if dy == 0.0:
        raise ValueError(f"dy must be a finite, non-zero step [m], got {dy}")
    pid = IncrementalPID.table4() if pid is None else pid
    kp, ki, kd = _gains(pid)
    op = operating_point(params, y0, side, model)
    if abs(y0 + dy) >= params.y_max:
        raise ValueError(f"y0 + dy must be inside the stroke, got {y0 + dy}")
    lin = linearize(params, op)
    t, y_lin, u_lin = linear_step(lin, (kp, ki, kd), dy, t_end, Ts)
    res = simulate(Plant(params, model), IncrementalPID(kp, ki, kd), step(y0 + dy), t_end,
                   x0=op.x,
                   Ts=Ts, nsub=DEFAULT_NSUB if nsub is None else nsub, u0=op.u)
    crossed = bool(np.any(res.u < U_CENTRE)) if side == "forward" else bool(np.any(res.u > U_CENTRE))
    nrms = float(np.sqrt(np.mean((res.y - y_lin) ** 2)) / abs(dy))
    return StepComparison(t=t, r=res.r, y_nonlinear=res.y, y_linear=y_lin, u_nonlinear=res.u,
                          u_linear=u_lin, mode=res.mode, nrms=nrms, dy=dy, y0=float(y0),
                          side=side, crossed_kink=crossed)
