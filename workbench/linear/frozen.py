"""Frozen-gain analysis: margins and poles of the PID loop for many gain sets at once,
from one frequency response of the plant (vectorised), and along a run of a controller whose
gains change (the RBF-tuned PID): :func:`frozen_gain_margins`.

At a sample of the run the controller's gains are frozen and the discrete loop of the
linearized plant (:mod:`workbench.linear`) with an incremental PID of those gains is
analysed: gain and phase margins and the largest closed-loop pole. The plant is linearized at
mid-stroke and at the current position (the nearest of a grid of rest points, on the valve side
of the current command). The margins come in one vectorised pass from the plant's frequency
response (``control.frequency_response`` of the ZOH plant, once per linear model, cached by
:class:`RestModels`) times the PID's, with python-control's crossing rules and linear
interpolation between grid points; :func:`check_frozen` compares it with
:func:`workbench.linear.margins` and :func:`workbench.linear.closed_loop_poles`.
"""
from __future__ import annotations

import numpy as np

from .loop import closed_loop_poles, discretize, margins
from .response import (_omega_grid, margins_from_response, max_pole_magnitudes,  # noqa: F401
                       pid_frequency_response)

__all__ = ["pid_frequency_response", "margins_from_response", "max_pole_magnitudes",
           "RestModels", "frozen_gain_margins", "check_frozen", "Y_GRID", "GAIN_DT"]

#: Rest positions of the "current position" linearization [m].
Y_GRID = np.linspace(-0.09, 0.09, 5)
#: Sampling interval of the frozen-gain analysis along a run [s].
GAIN_DT = 0.1


class RestModels:
    """Sampled linear plants and their frequency responses at rest points, cached.

    Parameters
    ----------
    params : ServoParams
        The parameters.
    Ts : float
        Sample time [s].
    n : int
        Points of the frequency grid, log-spaced from 1e-4 rad/s to pi/Ts.

    ``get(y0, side)`` returns ``(lin, Gz, G)``: the linear model at the rest point at y0 [m]
    on `side`, its ZOH discretisation and its frequency response on :attr:`omega` [rad/s].
    """

    def __init__(self, params, Ts: float = 1e-3, n: int = 4000):
        import control as ct
        self.params, self.Ts = params, float(Ts)
        self.omega = _omega_grid(self.Ts, n)
        self._cache = {}
        self._ct = ct

    def get(self, y0, side):
        from ..model.operating import operating_point
        from .plant import linearize
        key = (round(float(y0), 6), side)
        if key not in self._cache:
            lin = linearize(self.params, operating_point(self.params, float(y0), side))
            Gz = discretize(lin, self.Ts)
            G = np.asarray(self._ct.frequency_response(Gz, self.omega).complex).ravel()
            self._cache[key] = (lin, Gz, G)
        return self._cache[key]

    def margins(self, gains, y0=0.0, side="forward") -> dict:
        """margins_from_response of the frozen PID loops `gains` (rows kp, ki, kd) at the rest
        point at y0 [m] on `side`, plus ``rho``, the largest closed-loop pole magnitude."""
        _, Gz, G = self.get(y0, side)
        gains = np.atleast_2d(np.asarray(gains, dtype=float))
        mm = margins_from_response(G[None, :] * pid_frequency_response(gains, self.omega,
                                                                       self.Ts), self.omega)
        mm["rho"] = max_pole_magnitudes(Gz, gains)
        return mm


def frozen_gain_margins(res, models: RestModels, dt: float = GAIN_DT,
                        y_grid=Y_GRID) -> dict:
    """Margins over time of the frozen-gain loops of a run whose controller records its
    gains as the internals ``kp``, ``ki``, ``kd`` [V/m] (the RBF-tuned PID).

    Parameters
    ----------
    res : SimulationResult
        The run.
    models : RestModels
        The linear models (of the run's parameters and sample time).
    dt : float
        Analysis interval [s].
    y_grid : array_like
        Rest positions [m] for the current-position analysis.

    Returns
    -------
    dict of ndarray
        ``t`` [s], ``kp``, ``ki``, ``kd`` [V/m], ``endstop`` (bool), ``mid_<name>`` (at
        mid-stroke, forward side) and ``cur_<name>`` (at the nearest grid point, on the side of
        the current command) for name in gm [-], pm [deg], sm [-], w_pc, w_gc [rad/s], rho
        [-]; ``cur_y`` [m], the grid point used.
    """
    from ..model.plant import ENDSTOP
    from ..model.valve import U_CENTRE
    y_grid = np.asarray(y_grid, dtype=float)
    step = max(1, int(round(dt / res.Ts)))
    k = np.arange(0, res.t.size, step)
    gains = np.column_stack([res.internals[n][k] for n in ("kp", "ki", "kd")])
    out = dict(t=res.t[k], kp=gains[:, 0], ki=gains[:, 1], kd=gains[:, 2],
               endstop=(res.mode[k] == ENDSTOP))
    out.update({f"mid_{n}": v for n, v in models.margins(gains, 0.0, "forward").items()})
    iy = np.abs(res.y[k][:, None] - y_grid[None, :]).argmin(axis=1)
    side = np.where(res.u[k] >= U_CENTRE, "forward", "reverse")
    cur = {n: np.empty(k.size) for n in ("gm", "pm", "sm", "w_pc", "w_gc", "rho")}
    for y_idx in np.unique(iy):
        for sd in ("forward", "reverse"):
            sel = (iy == y_idx) & (side == sd)
            if np.any(sel):
                for n, v in models.margins(gains[sel], y_grid[y_idx], sd).items():
                    cur[n][sel] = v
    out.update({f"cur_{n}": v for n, v in cur.items()})
    out["cur_y"] = y_grid[iy]
    return out


def check_frozen(res, models: RestModels, n: int = 3) -> dict:
    """The vectorised margins and poles against :func:`workbench.linear.margins` and
    :func:`workbench.linear.closed_loop_poles` at `n` samples of the run: the worst
    differences (phase margin [deg], relative gain margin [-], pole magnitude [-])."""
    idx = np.linspace(0, res.t.size - 1, n).astype(int)
    lin, _, _ = models.get(0.0, "forward")
    worst = dict(pm_deg=0.0, gm_rel=0.0, rho_abs=0.0)
    for k in idx:
        g = tuple(float(res.internals[name][k]) for name in ("kp", "ki", "kd"))
        ref = margins(lin, g, models.Ts)
        mm = models.margins([g])
        rho_ref = float(np.abs(closed_loop_poles(lin, g, models.Ts)).max())
        worst["pm_deg"] = max(worst["pm_deg"], abs(mm["pm"][0] - ref.pm))
        worst["gm_rel"] = max(worst["gm_rel"], abs(mm["gm"][0] / ref.gm - 1.0))
        worst["rho_abs"] = max(worst["rho_abs"], abs(mm["rho"][0] - rho_ref))
    return worst
