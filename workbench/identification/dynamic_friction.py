"""The friction laws beyond Eq. 22 against the paper's friction data: their parameters from
Table 1 and Fig. 10, and the creeping test (Figs. 9-10) under each law.

Parameters (:func:`dynamic_friction_fit`)
-----------------------------------------
The Stribeck and LuGre laws (:mod:`workbench.symbolic.friction_laws`) share the steady-state
curve ``g(v) sgn(v) + sigma2 v``, ``g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)``. Fitted so that it is
the Table 1 line where Table 1 has data and the consistent preset's static friction at rest:

* ``Fc``, ``sigma2``: the intercept and slope of the least-squares line through Table 1
  (:func:`table1_fit`: 18.303 N, 44.920 N s/m);
* ``Fs``: the consistent preset's Fsfmax, 31.891 N (Fig. 10's breakaway pressure 0.065 MPa);
* ``vs``: the speed scale of the drop from Fs to Fc, which no printed data resolves (Table 1
  starts at 0.15 m/s). Eq. 22 says the friction is static inside ``|v| <= Dv = 0.12 m/s`` and
  on the line above; the Stribeck curve makes that transition smooth, with a fraction
  ``edge_fraction`` (default 1 %) of the drop left at Dv: ``vs = Dv / sqrt(ln(1/0.01))`` =
  0.0559 m/s. The curve is then the Table 1 line within 0.01 N at every Table 1 speed.

LuGre adds the bristles: ``sigma0 = Fs / x_ps`` from a pre-sliding displacement ``x_ps``
(default 0.1 mm, assumed: the paper reports none) and ``sigma1`` from the damping ratio of the
bristle mode, ``zeta = (sigma1 + sigma2) / (2 sqrt(sigma0 m))`` (default 0.2, assumed), which
keeps the law dissipative up to ``4 Fc (sigma1 + sigma2) / sigma1^2`` = 0.887 m/s. With these
the law creeps in crawls, as Figs. 9-10 show; with x_ps = 0.25 mm it creeps smoothly (at any
damping ratio from 0.1 to 1). The stiffness also sets the RK4 substep the law needs: the
bristles relax in sliding at ``sigma0 |v| / g(v)``, and the default 1/3 ms substep is stable
up to ``2.785 Fc / (sigma0 h)`` = 0.48 m/s; Table 1's 0.61 m/s needs 4 substeps
(:func:`workbench.model.friction.lugre.lugre_nsub`).

The creeping test under each law (:func:`friction_laws_creep`)
------------------------------------------------------------
:func:`workbench.identification.creeping_test` on each law's model, and the crawls read from the
simulator's truth (:func:`crawl_forces`): a crawl runs from one stuck interval (``|v| <
v_stick``) to the next; its start force is the pressure force ``A (Pa - Pb)`` at the last stuck
sample, its end force at the first stuck sample after it, its peak the largest force between.
(The paper's analysis, :func:`analyse_creep`, is written for the base model's crawls that
follow each other without a dwell; with dwells it reads mid-dwell pressures at both ends, so
its numbers are reported beside, not used.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._checks import fraction, number
from ..model.plant import DEFAULT_NSUB
from ..options import FRICTIONS, ModelOptions
from ..params import ServoParams
from .creep import CreepTest, creeping_test
from .friction import TABLE1_SPEED, table1_fit

__all__ = ["DynamicFrictionFit", "dynamic_friction_fit", "CrawlForces", "crawl_forces",
           "CreepComparison", "friction_laws_creep", "plot_creep_comparison"]


@dataclass(frozen=True)
class DynamicFrictionFit:
    """Parameters of the Stribeck and LuGre laws (module notes) and what they give.

    Attributes
    ----------
    Fc, Fs, vs, sigma2, sigma0, sigma1 : float
        The laws' parameters [N, N, m/s, N s/m, N/m, N s/m] (as :class:`ServoParams`).
    x_ps : float
        Pre-sliding displacement ``Fs / sigma0`` [m].
    zeta : float
        Damping ratio of the bristle mode [-].
    mass : float
        Moving mass the damping ratio refers to [kg].
    passive_speed : float
        Speed [m/s] up to which the LuGre law dissipates energy at every state.
    line_deviation : float
        Largest |curve - Table 1 line| [N] over Table 1's speeds.
    """

    Fc: float
    Fs: float
    vs: float
    sigma2: float
    sigma0: float
    sigma1: float
    x_ps: float
    zeta: float
    mass: float
    passive_speed: float
    line_deviation: float

    def curve(self, v) -> np.ndarray:
        """The steady-state friction [N] at the speeds `v` [m/s]."""
        v = np.asarray(v, dtype=float)
        g = self.Fc + (self.Fs - self.Fc) * np.exp(-(v / self.vs) ** 2)
        return g * np.sign(v) + self.sigma2 * v

    def apply(self, params: ServoParams | None = None) -> ServoParams:
        """`params` (default: the consistent preset) with these values."""
        return ServoParams.coerce(params).replace(Fc=self.Fc, Fs=self.Fs, vs=self.vs,
                                                  sigma2=self.sigma2, sigma0=self.sigma0,
                                                  sigma1=self.sigma1)


def dynamic_friction_fit(Fs: float | None = None, x_ps: float = 1e-4, zeta: float = 0.2,
                         mass: float | None = None, Dv: float | None = None,
                         edge_fraction: float = 0.01) -> DynamicFrictionFit:
    """The Stribeck and LuGre parameters from Table 1, Fig. 10 and the stated assumptions.

    Parameters
    ----------
    Fs : float, optional
        Static friction [N] (default: the consistent preset's Fsfmax, 31.891 N).
    x_ps : float
        Pre-sliding displacement [m], > 0 (default 0.1 mm).
    zeta : float
        Damping ratio of the bristle mode [-], > 0 (default 0.2).
    mass : float, optional
        Moving mass [kg] (default: the consistent preset's 0.5 kg).
    Dv : float, optional
        The speed [m/s] at which the Stribeck drop is to be all but done (default: Eq. 22's
        zero band, 0.12 m/s).
    edge_fraction : float
        The part of the drop left at Dv, in (0, 1) (default 0.01).

    Returns
    -------
    DynamicFrictionFit

    Examples
    --------
    >>> f = dynamic_friction_fit()
    >>> round(f.Fc, 3), round(f.sigma2, 3), round(f.vs, 4), round(f.sigma0), round(f.sigma1, 2)
    (18.303, 44.92, 0.0559, 318910, 114.81)
    >>> round(f.passive_speed, 3), f.line_deviation < 0.01      # [m/s], [N]
    (0.887, True)
    """
    base = ServoParams.consistent()
    Fs = base.Fsfmax if Fs is None else number("Fs", Fs, "N", positive=True)
    x_ps = number("x_ps", x_ps, "m", positive=True)
    zeta = number("zeta", zeta, "(-)", positive=True)
    mass = base.mass if mass is None else number("mass", mass, "kg", positive=True)
    Dv = base.Dv if Dv is None else number("Dv", Dv, "m/s", positive=True)
    edge_fraction = fraction("edge_fraction", edge_fraction)
    if edge_fraction >= 1.0:
        raise ValueError(f"edge_fraction must be < 1, got {edge_fraction}")
    line = table1_fit()
    Fc, sigma2 = line.Fdf, line.beta
    if Fc > Fs:
        raise ValueError(f"Fs must be >= the Table 1 intercept {Fc:.4g} N, got {Fs}")
    vs = Dv / math.sqrt(math.log(1.0 / edge_fraction))
    sigma0 = Fs / x_ps
    sigma1 = 2.0 * zeta * math.sqrt(sigma0 * mass) - sigma2
    if sigma1 < 0.0:
        raise ValueError(f"zeta = {zeta} is below the damping sigma2 alone gives "
                         f"({sigma2 / (2 * math.sqrt(sigma0 * mass)):.3g}): sigma1 would be < 0")
    passive = 4.0 * Fc * (sigma1 + sigma2) / sigma1 ** 2 if sigma1 > 0 else math.inf
    fit = DynamicFrictionFit(Fc=Fc, Fs=Fs, vs=vs, sigma2=sigma2, sigma0=sigma0, sigma1=sigma1,
                             x_ps=x_ps, zeta=zeta, mass=mass, passive_speed=passive,
                             line_deviation=0.0)
    dev = float(np.max(np.abs(fit.curve(TABLE1_SPEED) - line.predict(TABLE1_SPEED))))
    return DynamicFrictionFit(**{**fit.__dict__, "line_deviation": dev})


# ------------------------------------------------------------------ crawls under each law
@dataclass(frozen=True)
class CrawlForces:
    """The crawls of a creeping test, read from the simulator's truth (module notes).

    Attributes
    ----------
    law : str
        The friction law.
    n_crawls : int
        Crawls found.
    F_start, F_end, F_peak : float
        Medians over the crawls of the pressure force [N] at the start (last stuck sample),
        at the end (first stuck sample after it) and of its largest value in between.
    F_end_min : float
        The smallest end force [N].
    dwell : float
        Median stuck time before a crawl [s].
    creep_speed : float
        Mean speed over the crawls [m/s].
    starts, ends : ndarray of int
        The crawls' start and end samples.
    analysis : dict
        The paper's analysis of the same record (:meth:`CreepAnalysis.as_dict`), or {} if it
        found no motion.
    """

    law: str
    n_crawls: int
    F_start: float
    F_end: float
    F_peak: float
    F_end_min: float
    dwell: float
    creep_speed: float
    starts: np.ndarray = field(repr=False)
    ends: np.ndarray = field(repr=False)
    analysis: dict = field(repr=False, default_factory=dict)

    def row(self) -> dict:
        """Plain-Python summary, with the forces also as pressures [MPa] (for tables)."""
        out = dict(law=self.law, n_crawls=self.n_crawls, F_start=self.F_start,
                   F_end=self.F_end, F_peak=self.F_peak, F_end_min=self.F_end_min,
                   dwell=self.dwell, creep_speed=self.creep_speed)
        area = self.analysis.get("area", None)
        if area:
            out.update(p_start=self.F_start / area / 1e6, p_end=self.F_end / area / 1e6)
        return out


def crawl_forces(test: CreepTest, v_stick: float = 1e-3, law: str | None = None,
                 min_travel: float = 5e-5) -> CrawlForces:
    """The crawls of a creeping-test record from its true velocity and pressures.

    Parameters
    ----------
    test : CreepTest
        A record of :func:`creeping_test`.
    v_stick : float
        Speed [m/s] below which the slider counts as stuck, > 0 (default 1 mm/s: the LuGre
        law's pre-sliding creep in a dwell is about 0.15 mm/s, the hybrid laws' is 0).
    law : str, optional
        The name to report (default: the record's friction law).
    min_travel : float
        Motions shorter than this [m] count as part of the stuck interval around them, >= 0
        (default 50 um: the LuGre bristles' rebound after a stop, about 10 um, is no crawl;
        the shortest crawls, Eq. 22's, travel 0.45 mm).

    Returns
    -------
    CrawlForces

    Raises
    ------
    ValueError
        If the record has fewer than two stuck intervals during the motion.
    """
    if not isinstance(test, CreepTest):
        raise TypeError(f"test must be a CreepTest, got {type(test).__name__}")
    v_stick = number("v_stick", v_stick, "m/s", positive=True)
    min_travel = number("min_travel", min_travel, "m", nonneg=True)
    model = ModelOptions.coerce(test.settings.get("model"))
    law = model.friction if law is None else str(law)
    Ts = test.sensor.Ts
    force = test.params.A * (test.pa - test.pb)
    ym = test.params.y_max
    moving = np.abs(test.v) >= v_stick
    if not moving.any():
        raise ValueError("no motion in the record: the breakaway force was never reached")
    first = int(np.argmax(moving))
    arrived = np.flatnonzero(test.y >= ym - 1e-3)
    last = int(arrived[0]) if arrived.size else test.y.size
    stuck = ~moving[first:last]
    mv_lo, mv_hi = _runs(~stuck)
    for a, b in zip(mv_lo, mv_hi):      # a rebound, not a crawl: part of the stuck interval
        if abs(test.y[first + b] - test.y[first + a]) < min_travel:
            stuck[a:b + 1] = True
    run_lo, run_hi = (r + first for r in _runs(stuck))
    if run_lo.size < 2:
        raise ValueError(f"fewer than two stuck intervals (|v| < {v_stick:g} m/s) in the "
                         "motion: no crawl to read")
    starts, ends = run_hi[:-1], run_lo[1:]
    F_start, F_end = force[starts], force[ends]
    F_peak = np.array([force[a:b + 1].max() for a, b in zip(starts, ends)])
    span = slice(int(starts[0]), int(ends[-1]) + 1)
    try:
        analysis = test.analyse().as_dict()
        analysis["area"] = test.params.A
    except ValueError:
        analysis = {}
    return CrawlForces(law=law, n_crawls=int(starts.size), F_start=float(np.median(F_start)),
                       F_end=float(np.median(F_end)), F_peak=float(np.median(F_peak)),
                       F_end_min=float(F_end.min()),
                       dwell=float(np.median(run_hi[1:] - run_lo[1:] + 1) * Ts),
                       creep_speed=float(np.mean(test.v[span])), starts=starts, ends=ends,
                       analysis=analysis)


def _runs(mask):
    """(first, last) indices of the runs of True in the boolean array `mask`."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1


@dataclass
class CreepComparison:
    """The creeping test under several friction laws.

    Attributes
    ----------
    tests : dict
        Law -> :class:`CreepTest`.
    forces : dict
        Law -> :class:`CrawlForces`.
    settings : dict
        The test's settings (du, t_end, v_stick).
    """

    tests: dict
    forces: dict
    settings: dict

    def table(self) -> list:
        """One :meth:`CrawlForces.row` per law."""
        return [self.forces[law].row() for law in self.forces]


def friction_laws_creep(params: ServoParams | None = None, laws=FRICTIONS, du: float = 0.1,
                        t_end: float = 12.0, rng=0, v_stick: float = 1e-3,
                        nsub: int = DEFAULT_NSUB) -> CreepComparison:
    """The creeping test (Figs. 9-10) on the model with each friction law in `laws`.

    Parameters
    ----------
    params : ServoParams, optional
        Parameters (default: the consistent preset).
    laws : sequence of str
        Friction laws (:data:`workbench.options.FRICTIONS`, default all four).
    du, t_end, rng, nsub
        As :func:`creeping_test` (valve opening [V], duration [s], noise seed, substeps).
    v_stick : float
        As :func:`crawl_forces` [m/s].

    Returns
    -------
    CreepComparison

    Examples
    --------
    >>> c = friction_laws_creep(laws=("zeroband", "zeroband_stop"), t_end=3.0)
    >>> f = {law: round(c.forces[law].F_end, 1) for law in c.forces}     # [N]
    >>> f["zeroband"], f["zeroband_stop"] < 22.1
    (31.9, True)
    """
    params = ServoParams.coerce(params)
    tests, forces = {}, {}
    for law in laws:
        model = ModelOptions(friction=law)
        tests[law] = creeping_test(params, du=du, t_end=t_end, rng=rng, nsub=nsub, model=model)
        forces[law] = crawl_forces(tests[law], v_stick, law)
    return CreepComparison(tests=tests, forces=forces,
                           settings=dict(du=float(du), t_end=float(t_end), v_stick=v_stick))


def plot_creep_comparison(cmp: CreepComparison, window=(5.0, 5.6), axes=None):
    """Draw a :class:`CreepComparison` over the time `window` [s]: the pressure force [N]
    (with Fig. 10's breakaway and stop forces, 0.065 and 0.045 MPa x A, dotted) and the
    velocity [mm/s] of each law. Returns the two axes."""
    import matplotlib.pyplot as plt

    from .friction import FIG10_PRESSURE
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(9, 7),
                               layout="constrained")
    lo, hi = window
    for k, (law, test) in enumerate(cmp.tests.items()):
        sel = (test.t >= lo) & (test.t <= hi)
        f = cmp.forces[law]
        axes[0].plot(test.t[sel], test.params.A * (test.pa - test.pb)[sel], f"C{k}",
                     label=f"{law}: crawls end at {f.F_end:.1f} N (median)")
        axes[1].plot(test.t[sel], test.v[sel] * 1e3, f"C{k}", label=law)
    area = next(iter(cmp.tests.values())).params.A
    for name, p in FIG10_PRESSURE.items():
        axes[0].axhline(area * p, color="k", lw=0.7, ls=":")
        axes[0].text(lo, area * p, f" Fig. 10 {name} ({p / 1e6:g} MPa)", fontsize=7,
                     va="bottom")
    axes[0].set_ylabel("pressure force A (Pa - Pb) [N]")
    axes[0].legend(fontsize=7)
    axes[1].set_ylabel("velocity v [mm/s]")
    axes[1].set_xlabel("time t [s]")
    axes[1].legend(fontsize=7)
    return axes
