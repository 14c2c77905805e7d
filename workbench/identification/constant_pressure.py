"""The constant-pressure tests (Fig. 11, Table 1): Pa - Pb held, the slider runs at a steady
speed; the steady speed from the Kalman filter and the force from the pressures."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._checks import in_range, integer, number, series
from ..estimation import SensorModel, VelocityEstimator
from ..params import ServoParams
from ..model.plant import DEFAULT_NSUB
from ..model.valve import U_CENTRE
from ._rig import _held_run, _Record, _y0

__all__ = ["ConstantPressureRun", "constant_pressure_test", "SteadySpeed", "steady_speed"]


@dataclass
class ConstantPressureRun(_Record):
    """Record of a simulated constant-pressure test (fields as :class:`CreepTest`).

    Attributes
    ----------
    dp_set : float
        Pressure difference the regulator holds [Pa].
    """

    dp_set: float = 0.0
    settings: dict = field(default_factory=dict)

    @property
    def true_speed(self) -> float:
        """The simulator's steady slip speed for the held force [m/s]:
        ``(A dp - Fdf) / beta`` (0 if the force is below the breakaway force)."""
        p = self.params
        f = p.A * float(np.mean(self.dp))
        return max(f - p.Fdf, 0.0) / p.beta if f >= p.Fsfmax else 0.0

    def steady_speed(self, **kw) -> "SteadySpeed":
        """:func:`steady_speed` on this record."""
        return steady_speed(**{**self._measured(), **kw})


def constant_pressure_test(params: ServoParams | None = None, dp: float = 7e4,
                           t_end: float = 3.0, y0: float = -0.09,
                           sensor: SensorModel | None = None, rng=0,
                           reservoir: float = 1.0, nsub: int = DEFAULT_NSUB,
                           pressure_std: float = 0.0, model=None) -> ConstantPressureRun:
    """Simulate one constant-pressure test: Pa - Pb held at `dp`, the slider runs across.

    The regulator is modelled by buffer volumes `reservoir` on both chambers (module notes):
    ``Pa = Pe + dp``, ``Pb = Pe`` at the start, valve closed, slider at rest at `y0`.

    Parameters
    ----------
    params : ServoParams, optional
        The simulator's parameters (the truth). Default: the consistent preset.
    dp : float
        Held pressure difference [Pa], > 0. The slider breaks away only if ``A dp >= Fsfmax``.
    t_end : float
        Duration [s]. Default 3 s (the slowest steady runs, ~0.13 m/s, cross in ~1.4 s).
    y0 : float
        Start position [m]. Default -0.09.
    sensor : SensorModel, optional
        Position sensor. Default ``SensorModel()``.
    rng : numpy.random.Generator or int
        Noise source or seed.
    reservoir : float
        Buffer volume of each chamber [m^3], > 0. Default 1 m^3.
    nsub : int
        RK4 substeps per sample.
    pressure_std : float
        White noise of the pressure sensors [Pa], >= 0.
    model : ModelOptions or dict, optional
        The model to run it on (:class:`workbench.ModelOptions`; default the paper's); the
        states it adds start at rest. The LuGre law at Table 1's speeds needs ``nsub >= 4``
        (:func:`workbench.model.friction.lugre.lugre_nsub`).

    Returns
    -------
    ConstantPressureRun

    Examples
    --------
    >>> run = constant_pressure_test(dp=8e4, t_end=1.0)
    >>> round(run.true_speed, 3), round(run.steady_speed().v, 3)      # [m/s]
    (0.289, 0.289)
    """
    params = ServoParams.coerce(params)
    dp = number("dp", dp, "Pa", positive=True)
    if params.Pe + dp >= params.Ps:
        raise ValueError(f"dp must keep Pa below the supply ({params.Ps - params.Pe:g} Pa), "
                         f"got {dp}")
    y0 = _y0(y0, params)
    reservoir = number("reservoir", reservoir, "m^3", positive=True)
    sim_params = params.replace(Va0=reservoir, Vb0=reservoir)
    res, rec = _held_run(params, sim_params, U_CENTRE, [y0, 0.0, params.Pe + dp, params.Pe],
                         t_end, sensor, rng, nsub, pressure_std, model)
    return ConstantPressureRun(**rec, dp_set=dp,
                               settings=dict(dp=dp, t_end=float(t_end), y0=y0,
                                             reservoir=reservoir, nsub=int(nsub),
                                             pressure_std=float(pressure_std)))


@dataclass
class SteadySpeed:
    """Steady speed and force of a constant-pressure run.

    Attributes
    ----------
    v : float
        Steady speed [m/s]: the mean Kalman velocity over the window.
    v_line : float
        The slope of a straight line through the measured positions over the window [m/s]
        (the paper's "linear fitting", a cross-check).
    v_sem : float
        Standard error of `v` [m/s] from the scatter of the KF estimate, corrected for its
        correlation time.
    force : float
        ``area x`` the mean measured pressure difference over the window [N].
    drift : float
        Change of the KF velocity across the window by a straight-line fit, relative to `v`
        [-] (a steadiness check: a few 1e-3 for a steady run).
    window : slice
        The samples used.
    v_hat, v_std : ndarray
        The KF estimate over the whole record [m/s].
    """

    v: float
    v_line: float
    v_sem: float
    force: float
    drift: float
    window: slice
    v_hat: np.ndarray = field(repr=False)
    v_std: np.ndarray = field(repr=False)


def steady_speed(z, pa, pb, Ts: float, area: float, sigma_z: float | None = None,
                 estimator: VelocityEstimator | None = None, settle: float = 0.5,
                 end_margin: float = 5e-3, min_samples: int = 50) -> SteadySpeed:
    """Steady speed from the measured position (Kalman filter) and the force from pressures.

    The motion runs from the first sample after which the position stays more than 5 sigma_z
    above its start (the median of the first 5 samples) to the first sample within
    `end_margin` of the far end (before the stop). The first `settle`
    fraction of it is the acceleration transient and is skipped; the rest is the window.

    Parameters
    ----------
    z : array_like
        Measured positions [m], 1-D; motion towards +y.
    pa, pb : array_like
        Absolute chamber pressures [Pa], same length.
    Ts : float
        Sample time [s].
    area : float
        Piston area [m^2].
    sigma_z : float, optional
        Position noise std [m] (R). Default ``SensorModel().sigma``.
    estimator : VelocityEstimator, optional
        Default: the CV filter with R = sigma_z^2 and the default process noise.
    settle : float
        Fraction of the motion skipped as transient, in [0, 1). Default 0.5 (16 mechanical
        time constants m / beta at the fastest consistent-preset run).
    end_margin : float
        Distance before the far end where the window stops [m], >= 0. Default 5 mm (clear of
        the filter's lag at the stop).
    min_samples : int
        Fewest samples in the window.

    Returns
    -------
    SteadySpeed
    """
    z = series("z", z, "m", min_length=10)
    pa = series("pa", pa, "Pa", length=z.size)
    pb = series("pb", pb, "Pa", length=z.size)
    Ts = number("Ts", Ts, "s", positive=True)
    area = number("area", area, "m^2", positive=True)
    sigma_z = SensorModel().sigma if sigma_z is None else number("sigma_z", sigma_z, "m",
                                                                  positive=True)
    settle = in_range("settle", settle, 0.0, 1.0, hi_open=True)
    end_margin = number("end_margin", end_margin, "m", nonneg=True)
    min_samples = integer("min_samples", min_samples, minimum=3)
    if estimator is None:
        estimator = VelocityEstimator(Ts=Ts, sigma_z=sigma_z)
    elif not isinstance(estimator, VelocityEstimator):
        raise TypeError(f"estimator must be a VelocityEstimator, got "
                        f"{type(estimator).__name__}")
    z_rest = float(np.median(z[:5]))
    moved = np.minimum.accumulate((z - z_rest)[::-1])[::-1] > 5.0 * sigma_z
    if not moved.any():
        raise ValueError("no motion in the record: the force is below the breakaway force")
    k0 = int(np.argmax(moved))
    k1 = int(np.argmax(z >= z.max() - end_margin))
    ka = k0 + int(settle * (k1 - k0))
    if k1 - ka < min_samples:
        raise ValueError(f"the steady window has {max(k1 - ka, 0)} samples, fewer than "
                         f"min_samples = {min_samples} (run too short or too fast)")
    est = estimator.filter(z)
    w = slice(ka, k1)
    vw = est.v[w]
    tw = np.arange(vw.size) * Ts
    v = float(np.mean(vw))
    slope = np.polyfit(tw, vw, 1)[0]
    v_line = float(np.polyfit(tw, z[w], 1)[0])
    # standard error of a mean of correlated samples: effective n from the lag-1 correlation
    d = vw - vw.mean()
    rho = float(np.dot(d[:-1], d[1:]) / np.dot(d, d)) if np.dot(d, d) > 0 else 0.0
    rho = min(max(rho, 0.0), 0.999)
    n_eff = vw.size * (1.0 - rho) / (1.0 + rho)
    v_sem = float(np.std(vw, ddof=1) / math.sqrt(max(n_eff, 1.0)))
    return SteadySpeed(v=v, v_line=v_line, v_sem=v_sem,
                       force=float(area * np.mean(pa[w] - pb[w])),
                       drift=float(slope * tw[-1] / v) if v != 0 else math.nan, window=w,
                       v_hat=est.v, v_std=est.v_std)
