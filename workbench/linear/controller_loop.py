"""The loop of any controller with a linear part, on the sampled plant: frozen-gain margins
and closed-loop poles.

Any controller with a linear part (:class:`workbench.controllers.LinearPart`, the
incremental PID among them): the frozen-gain analysis :func:`loop_analysis` /
:class:`MarginCheck`, margins at the plant input and closed-loop poles (also reachable as
:mod:`workbench.design.loop`, where it was first written, and as the controllers' method
``loop_analysis``). The plant is :func:`workbench.linearize` at rest points y0 (forward side,
friction as its viscous part), ZOH-discretised at Ts (:func:`~workbench.linear.loop.discretize`), with the two
measurements the designed controllers use, m = [y [m], F = A (Pa - Pb) [N]]. The controller
enters through its linear part (:mod:`workbench.controllers.linear_part`): K(z) from m to u.

* **Margins** with the loop broken at the plant input u: the return ratio is
  ``L(z) = -K(z) G_m(z)`` (closed loop ``1 / (1 + L)``, the classic negative-feedback
  convention), and :func:`workbench.linear.margins_from_response` reads python-control's
  margins from it on a log grid up to the Nyquist frequency: the gain margin is the phase
  crossover closest to 0 dB (so ``|GM| >= 6 dB`` is the criterion both ways: a conditionally
  stable loop has a downward margin), the phase margin the smallest at a gain crossover.
* **Closed-loop poles**: the eigenvalues of the interconnected state matrix (z-plane, and
  ``ln(z) / Ts`` in the s-plane). A pole at exactly z = 1 (an integrator that is switched
  off, Ki = 0) is left out of the stability check.

Examples
--------
>>> import workbench as wb
>>> la = loop_analysis(wb.PositionalPID.reported())
>>> [round(g, 1) for g in la.gm_db], [round(p, 1) for p in la.pm]     # [dB], [deg]
([23.8, 27.7, 22.9], [84.5, 83.9, 85.4])
>>> la.meets(), la.stable
(True, True)

The incremental PID is a controller with a linear part too: the same analysis gives the
margins of :func:`workbench.linear.margins` (54.0 dB, 89.7 deg for Table 4 at mid-stroke):

>>> la = loop_analysis(wb.IncrementalPID.table4(), y0=0.0)
>>> [round(g, 1) for g in la.gm_db], [round(p, 1) for p in la.pm]
([54.0], [89.7])
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._checks import number
from ..params import ServoParams
from .loop import discretize, gm_cell
from .response import margins_from_response

__all__ = ["GM_MIN_DB", "PM_MIN_DEG", "Y0_DEFAULT", "plant_with_force", "MarginCheck",
           "LoopAnalysis", "loop_analysis"]


#: The margin criterion [dB], [deg].
GM_MIN_DB, PM_MIN_DEG = 6.0, 45.0
#: Rest positions of the analysis [m]: both ends of the pulse and mid-stroke.
Y0_DEFAULT = (-0.09, 0.0, 0.09)
#: Poles closer than this to z = 1 are taken as switched-off integrators [-].
_UNIT_POLE = 1e-12


def _omega(Ts: float, n: int = 2000) -> np.ndarray:
    return np.logspace(-3, math.log10(math.pi / Ts), n, endpoint=False)


def plant_with_force(params=None, y0: float = 0.0, Ts: float = 1e-3):
    """(A, B, Cm) of the ZOH plant at the rest point at y0 [m] with the outputs m = [y [m],
    F [N]] (deviations from the rest point; state [y, v, Pa, Pb])."""
    from ..model.operating import operating_point
    from .plant import linearize

    params = ServoParams.coerce(params)
    lin = linearize(params, operating_point(params, float(y0)))
    Gz = discretize(lin, Ts)
    Cm = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, params.A, -params.A]])
    return np.asarray(Gz.A), np.asarray(Gz.B), Cm


def _closed_loop(A, B, Cm, mats):
    Ac, Bc, Cc, Dc = mats
    b = B.ravel()
    nx, nc = A.shape[0], Ac.shape[0]
    M = np.zeros((nx + nc, nx + nc))
    M[:nx, :nx] = A + np.outer(b, Dc @ Cm)
    M[:nx, nx:] = np.outer(b, Cc)
    M[nx:, :nx] = Bc @ Cm
    M[nx:, nx:] = Ac
    return M


def _controller_response(mats, zz):
    """K(z) [V per unit of m], shape (n, nm), on the points zz."""
    Ac, Bc, Cc, Dc = mats
    nc = Ac.shape[0]
    Mc = zz[:, None, None] * np.eye(nc)[None] - Ac[None]
    X = np.linalg.solve(Mc, np.broadcast_to(Bc, (zz.size,) + Bc.shape))
    return np.einsum("c,nck->nk", Cc, X) + Dc[None, :]


def _linear_part(controller, Ts):
    fn = getattr(controller, "linear_part", None)
    if not callable(fn):
        raise TypeError(f"{type(controller).__name__} has no linear part (linear_part(Ts)); "
                        "the frozen-gain analysis applies to the linear designs only")
    return fn(Ts)


class MarginCheck:
    """Margins and the largest closed-loop pole of many controllers on one set of plants: the
    plants' frequency responses are computed once (for the tuning's constraint).

    Parameters
    ----------
    params : ServoParams, optional
        The plant. Default: the consistent preset.
    y0 : sequence of float
        Rest positions [m]. Default -0.09, 0, +0.09.
    Ts : float
        Sample time [s].
    n : int
        Frequencies of the grid (log-spaced from 1e-3 rad/s to the Nyquist frequency).
    """

    def __init__(self, params=None, y0=Y0_DEFAULT, Ts: float = 1e-3, n: int = 2000):
        self.params = ServoParams.coerce(params)
        self.Ts = number("Ts", Ts, "s", positive=True)
        self.y0 = tuple(float(y) for y in np.atleast_1d(y0))
        self.omega = _omega(self.Ts, n)
        self.zz = np.exp(1j * self.omega * self.Ts)
        self.plants = []
        for y in self.y0:
            A, B, Cm = plant_with_force(self.params, y, self.Ts)
            M = self.zz[:, None, None] * np.eye(A.shape[0])[None] - A[None]
            G = np.linalg.solve(M, np.broadcast_to(B, (self.zz.size,) + B.shape))[..., 0]
            self.plants.append((A, B, Cm, G @ Cm.T))

    def __call__(self, mats) -> "LoopAnalysis":
        """The analysis of the linear part `mats` = (Ac, Bc, Cc, Dc) at every position."""
        K = _controller_response(mats, self.zz)
        L = np.array([-np.sum(K * Gm, axis=1) for *_, Gm in self.plants])
        mg = margins_from_response(L, self.omega)
        poles, rho = [], []
        for A, B, Cm, _ in self.plants:
            z = np.linalg.eigvals(_closed_loop(A, B, Cm, mats))
            z = z[np.argsort(-np.abs(z), kind="stable")]
            poles.append(z)
            live = np.abs(z[np.abs(z - 1.0) > _UNIT_POLE])
            rho.append(float(live.max()) if live.size else 0.0)
        with np.errstate(divide="ignore"):
            gm_db = 20.0 * np.log10(mg["gm"])
        return LoopAnalysis(y0=self.y0, gm_db=tuple(float(g) for g in gm_db),
                            pm=tuple(float(p) for p in mg["pm"]),
                            w_gc=tuple(float(w) for w in mg["w_gc"]),
                            w_pc=tuple(float(w) for w in mg["w_pc"]),
                            max_pole=tuple(rho), poles=tuple(poles), Ts=self.Ts)

    def check(self, controller) -> "LoopAnalysis":
        """The analysis of a controller with a linear part."""
        return self(_linear_part(controller, self.Ts))


@dataclass(frozen=True)
class LoopAnalysis:
    """Frozen-gain margins and closed-loop poles at each rest position (module notes).

    Attributes
    ----------
    y0 : tuple of float
        Rest positions [m].
    gm_db : tuple of float
        Gain margin at the plant input [dB] (closest to 0 dB; inf without a phase crossover);
        negative for a **lower** gain margin: the loop tolerates a gain *decrease* by that
        much (printed ``-100.1 (lower)``, :meth:`summary`, :meth:`rows`).
    pm : tuple of float
        Phase margin [deg] (nan without a gain crossover).
    w_gc, w_pc : tuple of float
        Gain- and phase-crossover frequencies [rad/s].
    max_pole : tuple of float
        Largest closed-loop pole magnitude [-] (switched-off integrators left out).
    poles : tuple of ndarray
        Closed-loop poles (z-plane) per position, by decreasing magnitude.
    Ts : float
        Sample time [s].
    """

    y0: tuple
    gm_db: tuple
    pm: tuple
    w_gc: tuple
    w_pc: tuple
    max_pole: tuple
    poles: tuple
    Ts: float

    @property
    def stable(self) -> bool:
        """Every closed loop stable."""
        return all(r < 1.0 for r in self.max_pole)

    @property
    def worst_gm_db(self) -> float:
        """Smallest |GM| [dB] over the positions."""
        return float(min(abs(g) for g in self.gm_db))

    @property
    def worst_pm(self) -> float:
        """Smallest PM [deg] (nan counts as -inf: no gain crossover)."""
        return float(min(-math.inf if math.isnan(p) else p for p in self.pm))

    def meets(self, gm_min_db: float = GM_MIN_DB, pm_min: float = PM_MIN_DEG) -> bool:
        """GM >= gm_min_db [dB] both ways, PM >= pm_min [deg], stable, at every position."""
        return self.stable and self.worst_gm_db >= gm_min_db and self.worst_pm >= pm_min

    def violation(self, gm_min_db: float = GM_MIN_DB, pm_min: float = PM_MIN_DEG) -> float:
        """How far the criterion is missed [-]: 0 when met, else the sum of the relative
        shortfalls of GM and PM and the excess of the largest pole over 1."""
        pm = self.worst_pm
        pm_short = 1.0 if not math.isfinite(pm) else max(0.0, pm_min - pm) / pm_min
        return (max(0.0, gm_min_db - self.worst_gm_db) / gm_min_db + pm_short
                + max(0.0, max(self.max_pole) - 1.0))

    def s_poles(self, i: int = 0) -> np.ndarray:
        """The closed-loop poles of position i in the s-plane, ln(z) / Ts [1/s] (a pole at
        z = 0, a pure delay, maps to -inf)."""
        z = self.poles[i].astype(complex)
        out = np.full(z.shape, -np.inf, dtype=complex)
        live = z != 0
        out[live] = np.log(z[live]) / self.Ts
        return out

    def rows(self) -> list:
        """One dict per position: y0_mm, gm_db, gm_side (``"upper"``: the loop tolerates a
        gain increase by gm_db; ``"lower"``: gm_db < 0, it tolerates a gain *decrease* by
        |gm_db|; ``"none"``: no phase crossover), pm_deg, w_gc, w_pc, max_pole."""
        return [dict(y0_mm=1e3 * y, gm_db=g, gm_side=_gm_side(g), pm_deg=p, w_gc=wg, w_pc=wp,
                     max_pole=r)
                for y, g, p, wg, wp, r in zip(self.y0, self.gm_db, self.pm, self.w_gc,
                                              self.w_pc, self.max_pole)]

    def summary(self) -> str:
        """The margins per position in one line, a negative gain margin labelled as the lower
        gain margin it is.

        Examples
        --------
        >>> import workbench as wb
        >>> wb.design.lqr().loop_analysis().summary()    # doctest: +ELLIPSIS
        'at y0 = -90/0/+90 mm: GM -... (lower)/inf/inf dB, PM ... deg, ...; a lower gain ...'
        """
        where = "/".join(f"{y * 1e3:+.0f}" if y else "0" for y in self.y0)
        pm = "/".join("none" if math.isnan(p) else f"{p:.1f}" for p in self.pm)
        text = (f"at y0 = {where} mm: GM {'/'.join(gm_cell(g) for g in self.gm_db)} dB, "
                f"PM {pm} deg, largest closed-loop pole {max(self.max_pole):.8f} "
                f"({'stable' if self.stable else 'UNSTABLE'}); "
                f"{'meets' if self.meets() else 'misses'} |GM| >= {GM_MIN_DB:g} dB, "
                f"PM >= {PM_MIN_DEG:g} deg")
        if any(g < 0 for g in self.gm_db):
            text += ("; a lower gain margin (negative) is the gain decrease the loop "
                     "tolerates")
        return text

    def __repr__(self):
        return f"<LoopAnalysis {self.summary()}>"


def _gm_side(gm_db: float) -> str:
    if math.isnan(gm_db) or math.isinf(gm_db):
        return "none"
    return "lower" if gm_db < 0 else "upper"


def loop_analysis(controller, params=None, y0=Y0_DEFAULT, Ts: float = 1e-3) -> LoopAnalysis:
    """Frozen-gain margins and closed-loop poles of a controller with a linear part.

    Parameters
    ----------
    controller : object with ``linear_part(Ts)``
        A :class:`~workbench.controllers.LinearPart`: :class:`~workbench.IncrementalPID`,
        :class:`~workbench.PositionalPID`, :class:`~workbench.StateFeedback`,
        :class:`~workbench.ForceCascade`, :class:`~workbench.SlidingMode` (its
        linearisation at rest).
    params : ServoParams, optional
        The plant. Default: the consistent preset.
    y0 : float or sequence of float
        Rest positions [m]. Default -0.09, 0, +0.09.
    Ts : float
        Sample time [s].

    Returns
    -------
    LoopAnalysis

    Raises
    ------
    TypeError
        If the controller has no linear part.
    """
    return MarginCheck(params, y0, Ts).check(controller)
