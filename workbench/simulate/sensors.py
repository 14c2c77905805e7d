"""Sensors in the loop: what the controller measures of the plant's state, every sample.

The rig measures the slider position (a KTC-200 resistive linear sensor, 200 mm electrical
range, read by a 16-bit card), the two chamber pressures and the supply pressure. The loop
turns the true state into the measurement vector (:mod:`workbench.controllers.base`) through
the models below; **ideal sensors are the default** (the measurement is the true state).

* :class:`SensorModel`: the position chain: linearity bow, white noise, quantisation;
* :class:`PressureSensor`: a pressure transmitter: first-order lag, white noise,
  quantisation (one for each chamber, one for the supply);
* :class:`Sensors`: the set used by :func:`workbench.simulate` (``sensors=``), with its seed.

Noise is drawn from numpy Generators seeded by ``Sensors.seed`` (an int or a
``numpy.random.SeedSequence``): the position noise from ``default_rng(seed)``, so a run
repeats exactly and its position noise equals :meth:`SensorModel.measure` on the same
true positions with the same seed; the three pressure channels from independent children
of the seed. The noise is drawn in blocks as the run goes, so it costs no memory per sample.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .._checks import integer, number, series
from .._jit import jit
from ..controllers.base import N_MEAS, PA, PB, PS, Y
from ..model.plant import X_PA, X_PB, X_Y

__all__ = ["SensorModel", "PressureSensor", "Sensors", "measure", "NoiseSource"]


def _rng(rng):
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(int(rng))
    raise TypeError("rng must be a numpy.random.Generator or an int seed, got "
                    f"{type(rng).__name__}")


@dataclass(frozen=True)
class SensorModel:
    """The position measurement chain: KTC-200 sensor read by a 16-bit card at Ts.

    ``measure`` adds the linearity bow and white noise to the true position, then quantises to
    the card's code width. Which range maps onto the 16 bits: the sensor is assumed fed with
    10 V, so its 200 mm give 0..10 V (50 V/m), read on the card's +/-10 V range (20 V over
    2^16 codes, 0.305 mV). The sensor then uses half of the codes and one code is
    0.2 m x 20 V / (10 V x 65536) = 6.10 um. Set ``adc_span = sensor_span`` for the other
    reading (16 bits over the sensor's own range: 3.05 um). The card's range has about 5 %
    over-range (NI calibration), so a 0..10 V signal plus noise is not clipped and the model
    does not saturate.

    Parameters
    ----------
    full_scale : float
        Electrical range of the sensor [m]. KTC-200: 0.2.
    y_min : float
        Position at the sensor's zero output [m]. Default -0.1: the 200 mm cover the stroke
        y in [-0.1, +0.1] (y = 0 at mid-stroke).
    bits : int
        Resolution of the card [bit]. PCIe-6353: 16.
    adc_span : float
        Width of the card's input range [V]. +/-10 V: 20.
    sensor_span : float
        Sensor output over `full_scale` [V]. Assumed 10 (10 V excitation).
    noise_std : float
        Standard deviation of the white analog noise, before quantisation [m]. Default 5 um:
        NI's M/X-series cards specify about 0.24 mV rms random noise on the +/-10 V range
        (e.g. 244 uV for the 6225), which is 4.9 um at 50 V/m. The wiper noise and the
        pick-up from the valve driver on the rig are unknown and would add to it; 0 gives a
        quantisation-only sensor (whose error is then not white).
    linearity : float
        Maximum deviation from the best straight line, as a fraction of `full_scale` [-].
        Default 0 (ideal); the KTC-200's datasheet value is 5e-4 (0.05 %, 100 um). The error
        is a bow ``linearity * full_scale * (2 s^2 - 1)`` with ``s`` in [-1, 1] across the
        range (the Chebyshev shape, whose deviation from its best line is exactly that).
    Ts : float
        Sample time [s] of records it measures offline, and of estimators made from it
        (:meth:`workbench.estimation.VelocityEstimator.from_sensor`). Default 1e-3. In the
        loop the simulation's sample time applies.

    Examples
    --------
    >>> import numpy as np
    >>> s = SensorModel(linearity=5e-4, noise_std=0.0)    # bow and quantisation only
    >>> y = np.array([-0.1, 0.0, 0.05, 0.1])
    >>> ((s.measure(y, rng=0) - y) * 1e6).round(1).tolist()   # error [um], +/-100 um bow
    [97.7, -97.7, -48.8, 97.7]
    >>> SensorModel(noise_std=-1e-6)
    Traceback (most recent call last):
    ...
    ValueError: noise_std must be >= 0 m, got -1e-06
    """

    full_scale: float = 0.2
    y_min: float = -0.1
    bits: int = 16
    adc_span: float = 20.0
    sensor_span: float = 10.0
    noise_std: float = 5e-6
    linearity: float = 0.0
    Ts: float = 1e-3

    def __post_init__(self):
        number("full_scale", self.full_scale, "m", positive=True)
        number("y_min", self.y_min, "m")
        integer("bits", self.bits, minimum=1, maximum=32)
        number("adc_span", self.adc_span, "V", positive=True)
        number("sensor_span", self.sensor_span, "V", positive=True)
        if self.sensor_span > self.adc_span * (1 + 1e-12):
            raise ValueError(f"sensor_span must be <= adc_span ({self.adc_span} V), got "
                             f"{self.sensor_span} V")
        number("noise_std", self.noise_std, "m", nonneg=True)
        lin = number("linearity", self.linearity, "(fraction of full scale)", nonneg=True)
        if lin >= 0.1:
            raise ValueError(f"linearity must be a fraction of full scale < 0.1, got {lin}")
        number("Ts", self.Ts, "s", positive=True)

    @property
    def lsb(self) -> float:
        """Position width of one code [m]."""
        return self.full_scale * self.adc_span / (self.sensor_span * 2.0 ** self.bits)

    @property
    def sigma(self) -> float:
        """Effective white measurement noise [m]: sqrt(noise_std^2 + lsb^2 / 12), for R."""
        return math.hypot(self.noise_std, self.lsb / math.sqrt(12.0))

    @property
    def y_max(self) -> float:
        """Upper end of the sensor's range [m]."""
        return self.y_min + self.full_scale

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def linearity_error(self, y) -> np.ndarray:
        """The static bow [m] added at true position `y` [m]."""
        y = np.asarray(y, dtype=float)
        s = 2.0 * (y - self.y_min) / self.full_scale - 1.0
        return self.linearity * self.full_scale * (2.0 * s * s - 1.0)

    def measure(self, y_true, rng) -> np.ndarray:
        """Measured positions [m] for the true positions `y_true` [m], one per sample.

        Parameters
        ----------
        y_true : float or array_like
            True position(s) [m] at the sample instants k Ts (e.g. ``SimulationResult.y``),
            a number or 1-D, within the sensor's range [y_min, y_min + full_scale].
        rng : numpy.random.Generator or int
            Noise source, or a seed for :func:`numpy.random.default_rng`.

        Returns
        -------
        float or ndarray
            Quantised measurement(s) [m] (multiples of :attr:`lsb` from `y_min`): a float for a
            number, else an array of the same length.
        """
        scalar = np.ndim(y_true) == 0
        y = series("y_true", np.atleast_1d(y_true) if scalar else y_true, "m")
        tol = 1e-9 * self.full_scale
        out = np.flatnonzero((y < self.y_min - tol) | (y > self.y_max + tol))
        if out.size:
            raise ValueError(f"y_true must lie in the sensor's range [{self.y_min:g}, "
                             f"{self.y_max:g}] m, got {y[out[0]]} at index {out[0]}")
        gen = _rng(rng)
        ya = y + self.linearity_error(y)
        if self.noise_std > 0:
            ya = ya + gen.normal(0.0, self.noise_std, size=y.shape)
        zq = self.y_min + self.lsb * np.round((ya - self.y_min) / self.lsb)
        return float(zq[0]) if scalar else zq


@dataclass(frozen=True)
class PressureSensor:
    """A pressure transmitter: first-order lag, white noise, quantisation; absolute output.

    The paper names no pressure sensors. The defaults are assumed for a typical piezoresistive
    transmitter of 0-1 MPa gauge with a 0-10 V output (SMC PSE or Festo SPTW class), read by
    the same 16-bit card on its +/-10 V range.

    Parameters
    ----------
    tau : float
        Time constant of the lag [s], >= 0 (0: none). Default 1 ms (such transmitters
        respond in about 1 ms).
    noise_std : float
        White noise std [Pa], added after the lag. Default 500 Pa (0.05 % of 1 MPa).
    lsb : float
        Quantisation step [Pa], >= 0 (0: none). Default 1 MPa x 20 V / (10 V x 2^16) =
        30.5 Pa.

    Examples
    --------
    >>> PressureSensor().lsb
    30.517578125
    """

    tau: float = 1e-3
    noise_std: float = 500.0
    lsb: float = 1e6 * 20.0 / (10.0 * 2 ** 16)

    def __post_init__(self):
        number("tau", self.tau, "s", nonneg=True)
        number("noise_std", self.noise_std, "Pa", nonneg=True)
        number("lsb", self.lsb, "Pa", nonneg=True)

    def alpha(self, Ts: float) -> float:
        """The lag's discrete gain at sample time Ts [s]: 1 - exp(-Ts / tau) (1 without lag)."""
        return 1.0 if self.tau == 0 else -math.expm1(-Ts / self.tau)

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


#: Layout of the sensors' parameter array (see :func:`measure`).
_SP_POS, _SP_YMIN, _SP_LSB, _SP_LIN, _SP_FS = 0, 1, 2, 3, 4
_SP_P, _SP_PALPHA, _SP_PLSB, _SP_S, _SP_SALPHA, _SP_SLSB = 5, 6, 7, 8, 9, 10
_NSP = 11
#: Layout of the sensors' lag states: chamber A, chamber B, supply [Pa].
_SS_A, _SS_B, _SS_S = 0, 1, 2


@dataclass(frozen=True)
class Sensors:
    """The sensors of a run (:func:`workbench.simulate`'s ``sensors=``).

    Parameters
    ----------
    position : SensorModel or None
        The position chain; None: ideal (the true position).
    pressure : PressureSensor or None
        The sensors of both chamber pressures; None: ideal.
    supply : PressureSensor or None
        The supply-pressure sensor; None: ideal (the parameter ``Ps``).
    seed : int or numpy.random.SeedSequence
        Seed of the noise (each run with the same seed repeats exactly). Default 0.

    Examples
    --------
    >>> Sensors().ideal
    True
    >>> s = Sensors.rig(seed=3)
    >>> s.ideal, s.position.noise_std, s.pressure.tau
    (False, 5e-06, 0.001)
    """

    position: SensorModel | None = None
    pressure: PressureSensor | None = None
    supply: PressureSensor | None = None
    seed: object = 0

    def __post_init__(self):
        if self.position is not None and not isinstance(self.position, SensorModel):
            raise TypeError(f"position must be a SensorModel or None, got "
                            f"{type(self.position).__name__}")
        for name in ("pressure", "supply"):
            v = getattr(self, name)
            if v is not None and not isinstance(v, PressureSensor):
                raise TypeError(f"{name} must be a PressureSensor or None, got "
                                f"{type(v).__name__}")
        if not isinstance(self.seed, np.random.SeedSequence):
            integer("seed", self.seed, minimum=0)

    @classmethod
    def noisy(cls, seed=0, **kw) -> "Sensors":
        """The default noisy position sensor (:class:`SensorModel`), ideal pressures."""
        return cls(position=SensorModel(**kw), seed=seed)

    @classmethod
    def rig(cls, seed=0) -> "Sensors":
        """The rig's sensors with the default models: position, both chambers, supply."""
        return cls(position=SensorModel(), pressure=PressureSensor(), supply=PressureSensor(),
                   seed=seed)

    @property
    def ideal(self) -> bool:
        """True when every measurement is the true value."""
        return self.position is None and self.pressure is None and self.supply is None

    @property
    def settings(self) -> dict:
        """JSON-able description (saved with results)."""
        seed = self.seed if not isinstance(self.seed, np.random.SeedSequence) else \
            dict(entropy=str(self.seed.entropy), spawn_key=list(self.seed.spawn_key))
        return dict(position=None if self.position is None else self.position.as_dict(),
                    pressure=None if self.pressure is None else self.pressure.as_dict(),
                    supply=None if self.supply is None else self.supply.as_dict(),
                    seed=seed)

    def pack(self, Ts: float, pa0: float, pb0: float, ps0: float):
        """(sp, ss): the parameter array and the lag states (settled at the start values
        pa0, pb0, ps0 [Pa]) for :func:`measure`."""
        sp = np.zeros(_NSP)
        pos, pr, su = self.position, self.pressure, self.supply
        if pos is not None:
            sp[_SP_POS] = 1.0
            sp[[_SP_YMIN, _SP_LSB, _SP_LIN, _SP_FS]] = (pos.y_min, pos.lsb, pos.linearity,
                                                         pos.full_scale)
        if pr is not None:
            sp[[_SP_P, _SP_PALPHA, _SP_PLSB]] = (1.0, pr.alpha(Ts), pr.lsb)
        if su is not None:
            sp[[_SP_S, _SP_SALPHA, _SP_SLSB]] = (1.0, su.alpha(Ts), su.lsb)
        ss = np.zeros(3)
        ss[_SS_A], ss[_SS_B], ss[_SS_S] = pa0, pb0, ps0
        return sp, ss

    def noise_source(self) -> "NoiseSource":
        """A fresh noise source for one run (the same seed gives the same noise)."""
        return NoiseSource(self)


class NoiseSource:
    """The noise of one run, drawn block by block: ``block(n)`` returns the next n samples
    as an (n, 4) array in the measurement vector's order (:data:`workbench.controllers.base.
    MEAS_NAMES`: position [m], Pa, Pb, Ps [Pa]), already scaled by each channel's std."""

    def __init__(self, sensors: Sensors):
        seq = sensors.seed
        if not isinstance(seq, np.random.SeedSequence):
            seq = np.random.SeedSequence(int(seq))
        else:                     # a fresh copy, so that spawning below does not mutate it
            seq = np.random.SeedSequence(seq.entropy, spawn_key=seq.spawn_key,
                                         pool_size=seq.pool_size)
        self._pos = np.random.default_rng(seq)
        self._others = [np.random.default_rng(s) for s in seq.spawn(3)]
        self._std = np.zeros(N_MEAS)
        self._std[Y] = 0.0 if sensors.position is None else sensors.position.noise_std
        self._std[PA] = self._std[PB] = (0.0 if sensors.pressure is None
                                         else sensors.pressure.noise_std)
        self._std[PS] = 0.0 if sensors.supply is None else sensors.supply.noise_std

    def block(self, n: int) -> np.ndarray:
        """The next `n` samples of the noise, an (n, 4) array (class notes)."""
        out = np.zeros((n, N_MEAS))
        if self._std[Y] > 0:
            out[:, Y] = self._pos.normal(0.0, self._std[Y], size=n)
        for rng, i in zip(self._others, (PA, PB, PS)):
            if self._std[i] > 0:
                out[:, i] = rng.normal(0.0, self._std[i], size=n)
        return out



@jit(inline="always")
def _quantise(x, lsb):
    return lsb * np.rint(x / lsb) if lsb > 0.0 else x


@jit
def measure(sp, ss, x, noise, k, ps, meas):
    """Fill `meas` [y m, Pa, Pb, Ps Pa] from the state tuple `x` at sample row `k` of the
    noise block; `ss` holds the pressure lags (updated in place); `ps` is the true supply
    pressure [Pa]."""
    y = x[X_Y]
    if sp[_SP_POS] != 0.0:
        ymin = sp[_SP_YMIN]
        lsb = sp[_SP_LSB]
        ya = y
        if sp[_SP_LIN] != 0.0:
            s = 2.0 * (y - ymin) / sp[_SP_FS] - 1.0
            ya += sp[_SP_LIN] * sp[_SP_FS] * (2.0 * s * s - 1.0)
        ya += noise[k, Y]
        meas[Y] = ymin + lsb * np.rint((ya - ymin) / lsb)
    else:
        meas[Y] = y
    if sp[_SP_P] != 0.0:
        a = sp[_SP_PALPHA]
        ss[_SS_A] += a * (x[X_PA] - ss[_SS_A])
        ss[_SS_B] += a * (x[X_PB] - ss[_SS_B])
        meas[PA] = _quantise(ss[_SS_A] + noise[k, PA], sp[_SP_PLSB])
        meas[PB] = _quantise(ss[_SS_B] + noise[k, PB], sp[_SP_PLSB])
    else:
        meas[PA] = x[X_PA]
        meas[PB] = x[X_PB]
    if sp[_SP_S] != 0.0:
        ss[_SS_S] += sp[_SP_SALPHA] * (ps - ss[_SS_S])
        meas[PS] = _quantise(ss[_SS_S] + noise[k, PS], sp[_SP_SLSB])
    else:
        meas[PS] = ps
