"""An independent plain-Python integrator of the hybrid plant, for verification.

:class:`ScipyHybrid` integrates the symbolic model (lambdified to ``math``) with
``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10) once per sample, with the friction-mode
switches and the end stops as terminal events. It shares no numerical code with the compiled
plant (:mod:`workbench.model.hybrid`): its guards are written again from Eq. 22 here, on
purpose, so that agreement between the two (``tests/model/test_scipy_check.py``; about 1e-9 m
over the paper's 40 s pulse run, ``python -m analysis bench``) checks both. It is about 300x
slower than the compiled loop.
"""
from __future__ import annotations

import math

import numpy as np

from .valve import U_CENTRE, U_MAX, U_MIN

__all__ = ["ScipyHybrid", "run_scipy"]


class ScipyHybrid:
    """The hybrid plant integrated by ``scipy.integrate.solve_ivp`` with terminal events."""

    def __init__(self, params, rtol=1e-10):
        import sympy as sp

        import workbench as wb
        from workbench.symbolic.symbols import PARAMS, STATES, u
        d = wb.symbolic.derive()
        self.p = params
        pv = params.vector()
        self.fns = {}
        for side in ("forward", "reverse"):
            for mode in ("slip", "band", "stick"):
                f = sp.lambdify([*STATES, u, d.s_v, *PARAMS], list(d.f_all[side][mode]),
                                modules="math", cse=True)
                self.fns[side, mode] = (lambda f: lambda x, uu, s: f(*x, uu, s, *pv))(f)
        self.rtol = rtol
        self.atol = np.array([1e-13, 1e-11, 1e-5, 1e-5])

    def classify(self, x):
        p = self.p
        y, v, pa, pb = x
        fp = p.A * (pa - pb)
        if abs(y) >= p.y_max and (v == 0.0 or v * y > 0):
            w = 1.0 if y >= 0 else -1.0
            x = np.array([w * p.y_max, 0.0, pa, pb])
            return ("band", -w, x) if -w * fp >= p.Fsfmax else ("endstop", w, x)
        if abs(v) > p.Dv:
            return "slip", math.copysign(1.0, v), x
        if abs(fp) >= p.Fsfmax:
            return "band", (1.0 if fp >= 0 else -1.0), x
        return "stick", 0.0, np.array([y, 0.0, pa, pb])

    def _events(self, mode, s):
        p = self.p

        def ev(fn, direction):
            fn.terminal, fn.direction = True, direction
            return fn
        if mode == "stick":
            return [ev(lambda t, x: abs(p.A * (x[2] - x[3])) - p.Fsfmax, 1)]
        if mode == "endstop":
            return [ev(lambda t, x: -s * p.A * (x[2] - x[3]) - p.Fsfmax, 1)]
        stop = ev(lambda t, x: abs(x[0]) - p.y_max, 1)
        if mode == "band":
            return [ev(lambda t, x: abs(x[1]) - p.Dv, 1),
                    ev(lambda t, x: abs(p.A * (x[2] - x[3])) - p.Fsfmax, -1), stop]
        return [ev(lambda t, x: abs(x[1]) - p.Dv, -1), stop]

    def advance(self, x, uu, Ts):
        from scipy.integrate import solve_ivp
        uu = min(max(uu, U_MIN), U_MAX)
        side = "forward" if uu >= U_CENTRE else "reverse"
        self._held = (side, uu)
        mode, s, x = self.classify(np.asarray(x, dtype=float))
        t = 0.0
        for _ in range(64):
            fmode = "stick" if mode == "endstop" else mode
            fn = self.fns[side, fmode]
            sol = solve_ivp(lambda tt, xx: fn(xx, uu, s), (t, Ts), x, method="DOP853",
                            rtol=self.rtol, atol=self.atol, events=self._events(mode, s))
            if sol.status != 1:
                return sol.y[:, -1]
            i = next(k for k, te in enumerate(sol.t_events) if te.size)
            t, x = float(sol.t_events[i][0]), sol.y_events[i][0].copy()
            mode, s, x = self._transition(mode, i, x)
            if Ts - t <= 1e-15:
                return x
        return x

    def _transition(self, mode, i, x):
        p = self.p
        fp = p.A * (x[2] - x[3])
        if mode == "stick":
            return "band", (1.0 if fp >= 0 else -1.0), x
        if mode == "endstop":
            return "band", (-1.0 if x[0] > 0 else 1.0), x
        if (mode == "band" and i == 2) or (mode == "slip" and i == 1):   # end stop
            w = 1.0 if x[0] > 0 else -1.0
            x = np.array([w * p.y_max, 0.0, x[2], x[3]])
            return ("band", -w, x) if -w * fp >= p.Fsfmax else ("endstop", w, x)
        if mode == "band" and i == 0:
            return "slip", (1.0 if x[1] >= 0 else -1.0), x
        if mode == "band" and i == 1:
            return self._stick(x, fp)
        # slip reached the band edge
        if abs(fp) >= p.Fsfmax:
            return "band", (1.0 if fp >= 0 else -1.0), x
        return self._stick(x, fp)

    def _stick(self, x, fp):
        """Stick: v := 0. solve_ivp puts the event state on either side of |Fp| = Fsfmax, so
        at the switch the direction of |Fp| decides: rising (the valve keeps charging) breaks
        away again at once, as the compiled integrator does a moment later."""
        x = np.array([x[0], 0.0, x[2], x[3]])
        side, uu = self._held
        d = self.fns[side, "stick"](x, uu, 0.0)
        dfp = self.p.A * (d[2] - d[3])
        if abs(fp) >= self.p.Fsfmax * (1 - 1e-12) and fp * dfp > 0:
            return "band", (1.0 if fp >= 0 else -1.0), x
        return "stick", 0.0, x


def run_scipy(params, t_end=40.0, Ts=1e-3):
    """(c): the pulse run with the Table 4 PID on the scipy integrator; returns y [m]."""
    import workbench as wb
    sim = ScipyHybrid(params)
    op = wb.operating_point(params)
    pid = wb.IncrementalPID.table4()
    pid.reset(op.u)
    n = int(round(t_end / Ts)) + 1
    r = wb.reference.pulse()(np.arange(n) * Ts)
    x = op.x.copy()
    y = np.empty(n)
    for k in range(n):
        mode, s, x = sim.classify(x)
        y[k] = x[0]
        uu = pid.step(r[k], x[0])
        x = sim.advance(x, uu, Ts)
    return y
