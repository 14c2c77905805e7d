"""Synthetic rig records from the model with known (hidden) parameters, and the shipped
example record made that way (:func:`load_example`).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from .._checks import number
from .._io import atomic_write_text
from ..controllers import IncrementalPID
from ..model.operating import operating_point
from ..params import ServoParams
from ..model.plant import DEFAULT_NSUB, Plant
from ..simulate import simulate
from .rigdata import RigData, load_rig_csv

__all__ = ["synthetic_rig_data", "example_path", "load_example", "write_example",
           "EXAMPLE_TRUTH", "EXAMPLE_SETTINGS"]

#: Hidden parameter values the shipped example record was generated with (changes to the
#: consistent preset). They are *not* in the CSV, so calibrating the file is a blind test.
EXAMPLE_TRUTH = dict(C=0.58, mass=0.55, Fdf=24.0)
#: How the shipped example was made: see :func:`write_example`.
EXAMPLE_SETTINGS = dict(reference="pulse", t_end=20.0, y0=-0.1, seed=2024, length_unit="mm",
                        digits=7)


def synthetic_rig_data(params: ServoParams, reference=None, t_end: float = 20.0,
                       y0: float = -0.1, controller=None, sensor=None, seed=0,
                       Ts: float = 1e-3, u_lsb: float = 20.0 / 2 ** 16,
                       pressures: bool = False, pressure_noise: float = 500.0,
                       source: str = "synthetic") -> RigData:
    """A "measured" record made by the model with known parameters, for tests of calibration.

    The loop runs as on the rig: the controller sees the sensors' noisy, quantised readings
    (the loop's sensors, :class:`workbench.Sensors`: the position through `sensor`, and with
    ``pressures=True`` the chamber and supply pressures with white noise), the record holds
    those readings, and the recorded voltage is the command rounded to the card's step
    `u_lsb`.

    Parameters
    ----------
    params : ServoParams
        The hidden "true" parameters.
    reference : Reference, optional
        Default :func:`workbench.reference.pulse` (Section 5.1).
    t_end : float
        Duration [s].
    y0 : float
        Start position [m]; default -0.1, the end stop (the paper's rig started at the end).
        The pressures start at the operating point, the command at its voltage.
    controller : controller with ``reset``/``step``, optional
        Default :meth:`IncrementalPID.table4`.
    sensor : SensorModel, optional
        Default ``SensorModel()`` (16 bit, 5 um white noise).
    seed : int or numpy.random.SeedSequence
        Seed of the sensors' noise (:class:`workbench.Sensors`).
    Ts : float
        Sample time [s].
    u_lsb : float
        Resolution of the recorded voltage [V]; 0 records it exactly. Default 20 V / 2^16.
    pressures : bool
        Also record chamber and supply pressures, with white noise `pressure_noise` [Pa] (no
        lag, no quantisation); the controller sees them too.
    source : str
        Description kept in the record.

    Returns
    -------
    RigData
    """
    from .. import reference as _ref
    from ..controllers.base import PA, PB, PS, Y
    from ..simulate.sensors import PressureSensor, SensorModel, Sensors
    params = ServoParams.coerce(params)
    reference = _ref.pulse() if reference is None else reference
    controller = IncrementalPID.table4() if controller is None else controller
    Ts = number("Ts", Ts, "s", positive=True)
    sensor = SensorModel(Ts=Ts) if sensor is None else sensor
    y0 = number("y0", y0, "m", lo=-params.y_max, hi=params.y_max)
    u_lsb = number("u_lsb", u_lsb, "V", nonneg=True)
    pressure_noise = number("pressure_noise", pressure_noise, "Pa", nonneg=True)
    gauge = PressureSensor(tau=0.0, noise_std=pressure_noise, lsb=0.0) if pressures else None
    sensors = Sensors(position=sensor, pressure=gauge, supply=gauge, seed=seed)
    op = operating_point(params, 0.0)
    x0 = op.x.copy()
    x0[0] = y0
    res = simulate(Plant(params), controller, reference, t_end, x0=x0, Ts=Ts, u0=op.u,
                   sensors=sensors, nsub=DEFAULT_NSUB)     # the replay's integrator (replay.py)
    u = res.u if u_lsb == 0 else np.round(res.u / u_lsb) * u_lsb
    pa = pb = ps = None
    if pressures:
        pa, pb, ps = (res.meas[:, i].copy() for i in (PA, PB, PS))
    return RigData(t=res.t, r=res.r, y=res.meas[:, Y].copy(), u=u, pa=pa, pb=pb, ps=ps,
                   source=source)


def example_path() -> Path:
    """Path of the shipped synthetic example record ``workbench/data/synthetic_rig.csv``."""
    return Path(__file__).resolve().parent.parent / "data" / "synthetic_rig.csv"


def load_example() -> RigData:
    """The shipped synthetic example record (see :func:`write_example`)."""
    return load_rig_csv(example_path())


def _example_text() -> str:
    s = EXAMPLE_SETTINGS
    truth = ServoParams.consistent().replace(**EXAMPLE_TRUTH)
    data = synthetic_rig_data(truth, t_end=s["t_end"], y0=s["y0"], seed=s["seed"],
                              source="synthetic example")
    data = dataclasses.replace(data, comments=(
        "synthetic example record of workbench (workbench.calibration.write_example):",
        "the model under the Table 4 PID and the paper's pulse reference, started at the",
        "end stop y = -0.1 m, 16-bit position sensor with 5 um noise in the loop, voltage",
        "recorded to 20 V / 2^16. Some parameters differ from the consistent preset; which",
        "and by how much is not stored here (calibrate to find out)."))
    return data.to_csv_text(length_unit=s["length_unit"], digits=s["digits"])


def write_example(path=None) -> Path:
    """(Re)generate the shipped example: :data:`EXAMPLE_TRUTH` applied to the consistent
    preset, :data:`EXAMPLE_SETTINGS` (pulse, 20 s, start at the end stop, seeded noise).

    Parameters
    ----------
    path : str or Path, optional
        Where to write; default :func:`example_path`.
    """
    path = example_path() if path is None else Path(path)
    atomic_write_text(path, _example_text())
    return path
