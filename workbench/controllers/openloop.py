"""Open-loop command schedules, for valve tests and replays: u(t) instead of feedback."""
from __future__ import annotations

import math

import numpy as np

from .._checks import number, show
from .._jit import jit
from ..model.valve import U_CENTRE
from .base import CompiledController, Layout

__all__ = ["OpenLoop", "openloop_step"]


@jit
def openloop_step(cp, cs, r, meas, rec):
    """One sample of a command array (compiled): cp = [ratio, u_0, u_1, ...] with ratio =
    Ts (simulation) / Ts (schedule), cs = [k]. Sample k plays the schedule's sample
    floor(k ratio) (a zero-order hold); the last voltage is held past the end."""
    k = cs[0]
    n = cp.shape[0] - 1
    j = int(math.floor(k * cp[0] + 1e-9))
    u = cp[1 + j] if j < n else cp[n]
    cs[0] = k + 1.0
    return u


class OpenLoop(CompiledController):
    """A valve command schedule used as a controller (it ignores r and the measurements).

    Parameters
    ----------
    command : float, callable or array_like
        A constant voltage [V], a function ``u(t)`` of the time [s], or one voltage per
        schedule sample (held at its last value past its end). Constants and arrays run
        compiled inside :func:`workbench.simulate`; a callable runs in its Python loop,
        evaluated at the simulation's sample times.
    Ts : float, optional
        Sample time of an array schedule [s]. Default: the simulation's. A schedule sampled
        at another Ts is played on the simulation's grid by a zero-order hold (sample k of a
        run with sample time Ts_sim plays schedule sample floor(k Ts_sim / Ts)).

    Examples
    --------
    >>> import workbench as wb
    >>> op = wb.operating_point()
    >>> res = wb.simulate(wb.Plant(), OpenLoop(op.u), 0.0, 0.2)     # held at rest
    >>> bool((res.y == 0.0).all()), res.mode_name(-1)
    (True, 'stick')
    >>> slow = OpenLoop([5.0, 6.0, 7.0], Ts=2e-3)   # 2 ms per value, played at 1 ms
    >>> wb.simulate(wb.Plant(), slow, 0.0, 0.005).u.tolist()
    [5.0, 5.0, 6.0, 6.0, 7.0, 7.0]
    >>> ramp = OpenLoop(lambda t: 5.0 + 2.0 * t)
    >>> ramp.reset(0.0, 1e-3); [ramp.step(0, 0) for _ in range(2)]
    [5.0, 5.002]
    """

    internals = ()
    state_names = ("k",)
    param_units = dict(ratio="-: Ts (run) / Ts (schedule)", u="V")
    state_units = dict(k="samples")

    def __init__(self, command, Ts: float | None = None):
        self.Ts = None if Ts is None else number("Ts", Ts, "s", positive=True)
        self.u = None
        self._fn = None
        if callable(command):
            self._fn = command
            kind = "callable"
            self.kernel = None          # a Python controller
        else:
            if np.ndim(command) == 0:
                value = number("command", command, "V")
                arr = np.array([value])
                kind = f"constant {value:g} V"
            else:
                try:
                    arr = np.asarray(command, dtype=float)
                except (TypeError, ValueError):
                    raise TypeError(f"command must be a voltage, an array of voltages [V] or a "
                                    f"function u(t), got {show(command)}") from None
                if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
                    raise ValueError("command array must be 1-D, non-empty and finite [V]")
                kind = f"array of {arr.size} samples"
            self.u = np.ascontiguousarray(arr)
            self.kernel = openloop_step       # runs compiled in simulate's loop
        self._kind = kind
        self._settings = {"type": "OpenLoop", "command": kind, "Ts": self.Ts}
        self._k = 0
        self._ts_run = 1e-3 if Ts is None else self.Ts

    @property
    def settings(self) -> dict:
        return self._settings

    @settings.setter
    def settings(self, value: dict) -> None:
        self._settings = dict(value)

    def __repr__(self):
        return f"OpenLoop({self._kind})"

    def param_layout(self) -> Layout:
        return Layout((("ratio", 1), ("u", self.u.size)))

    def pack(self, u0: float, Ts: float = 1e-3):
        """(cp, cs) for :func:`openloop_step`: the schedule's time ratio and voltages, and
        the sample counter (u0 is not used)."""
        ratio = 1.0 if self.Ts is None else float(Ts) / self.Ts
        return np.concatenate([[ratio], self.u]), np.zeros(1)

    def reset(self, u0: float = U_CENTRE, Ts: float = 1e-3) -> None:
        """Restart the schedule at t = 0 for a run with sample time Ts [s] (u0 is ignored)."""
        self._k = 0
        self._ts_run = number("Ts", Ts, "s", positive=True)
        if self.kernel is not None:
            super().reset(u0, Ts)

    def step(self, r: float, meas=None) -> float:
        """The command [V] for the current sample; r and the measurements are ignored."""
        if self._fn is None:
            return super().step(r, 0.0 if meas is None else meas)
        t = self._k * self._ts_run
        self._k += 1
        return number("OpenLoop command", self._fn(t), "V")
