"""Physical parameters of the valve-cylinder servo, with the paper's two readings.

Everything is SI with absolute pressures. Two presets exist:

* :meth:`ServoParams.consistent` (the default): the reading fixed in ``docs/model.md``, with the
  paper's errata applied (gas constant per kg, Table 2 friction values x10).
* :meth:`ServoParams.paper`: every value exactly as printed, so the printed numbers can be
  run and their consequences seen.

The two differ exactly in :data:`ERRATA_FIELDS`.

Examples
--------
>>> import workbench as wb
>>> p = wb.ServoParams.consistent()
>>> round(p.R, 2), p.mass
(287.05, 0.5)
>>> p.replace(mass=0.8).mass
0.8
>>> sorted(p.differences(wb.ServoParams.paper()))
['Fdf', 'Fsfmax', 'R', 'beta']
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import os
import stat
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ._checks import is_number, show, unit_after, unit_label
from ._io import atomic_write_text

__all__ = ["ServoParams", "ParameterError", "ERRATA_FIELDS", "PARAM_ORDER", "RELATIONS",
           "valve_flow", "range_text", "parameter_table", "PRESETS", "GROUPS", "FIELD_GROUP"]


class ParameterError(ValueError):
    """An invalid parameter value (a :class:`ValueError`)."""


def _f(default, unit, group, source, lo=None, hi=None, lo_open=True, hi_open=False, also=""):
    """A field with its unit, group, source and range; `also` states a condition on other
    fields that __post_init__ (or the model option using the field) checks."""
    return field(
        default=default,
        metadata=dict(unit=unit, group=group, source=source, lo=lo, hi=hi,
                      lo_open=lo_open, hi_open=hi_open, also=also),
    )


@dataclass(frozen=True)
class ServoParams:
    """Immutable parameter set of the servo. SI units, absolute pressures.

    Parameters
    ----------
    R : float
        Specific gas constant of air [J/(kg K)]. Eq. 5-6 print 8.31432e3 N m/(kg K), the
        universal constant per kmol; per kg of dry air (M = 28.9647 kg/kmol) it is
        8314.32 / 28.9647 = 287.05.
    kappa : float
        Isentropic exponent of air [-]. Eqs. 5-6: 1.4. Valid from 1.01 to 2: the isentropic
        flow law (Eqs. 5-6) divides by kappa - 1, and at 1 + 2e-16 its floating-point form
        returns 0 flow (a hypothesis test found it); no gas the valve sees is that close to
        isothermal (air 1.4, the heaviest common gases about 1.1).
    T : float
        Supply and chamber gas temperature [K]. Assumed 293.15 K (20 C): Section 3.2 takes
        the chamber temperature equal to the atmosphere's.
    Ps : float
        Supply pressure, absolute [Pa]. Section 5.1: 0.5 MPa gauge = 601325 Pa.
    Pe : float
        Atmospheric (exhaust) pressure, absolute [Pa]. Standard atmosphere, 101325 Pa.
    mu : float
        Dynamic viscosity of air [Pa s]. Section 2.2: 1.83e-5.
    C : float
        Discharge correction of the orifice flow [-], in (0, 1]. Section 5.1: 0.6250 found by
        bisection against the rig.
    x_max : float
        Spool travel from centre to one end [m]. Assumed 1.1 mm: the measured 2.2 mm is read as
        the full left-to-right travel (Section 2); Eqs. 20-21 need x_max < L0.
    L0 : float
        Initial overlap (gap) length of a closing land [m]. Section 2.2: 0.002 m.
    d_s : float
        Spool diameter [m]. Not printed; assumed 4.0 mm (MPYE-5-M5 size).
    gap : float
        Diametral clearance d_h - d_s between bore and spool [m]. Not printed; assumed 10 um
        (5 um radial clearance, a typical lapped spool).
    A : float
        Piston area [m^2]. Table 2 and Eq. 37: 490.87 mm^2 (25 mm bore).
    Va0 : float
        Dead volume of chamber A [m^3]. Eq. 37: 7363 mm^3.
    Vb0 : float
        Dead volume of chamber B [m^3]. Eq. 37: 7363 mm^3.
    stroke : float
        Stroke [m]; y runs over [-stroke/2, +stroke/2]. CY3R25-200: 200 mm (Eq. 36).
    mass : float
        Moving mass [kg]. Not printed; assumed 0.5 kg (slide table plus sensor coupling).
    Fdf : float
        Coulomb (dynamic) friction [N]. Table 2 prints 2.6298 N; A x 0.0536 MPa (Table 1,
        first row) is 26.298 N, so the printed value is 10x small.
    beta : float
        Viscous friction coefficient [N s/m]. Table 2 prints 4.4898; the least-squares slope
        of A p against v over Table 1 is 44.92, so 44.898 is read.
    Fsfmax : float
        Maximum static (breakaway) friction [N]. Table 2 prints 3.1891 N; Fig. 10's breakaway at
        0.065 MPa on 490.87 mm^2 is 31.9 N, so 31.891 N is read.
    Dv : float
        Half-width of the zero-velocity band of Eq. 22 [m/s]. Table 2: 0.12.
    Fc, Fs, vs, sigma2 : float
        The Stribeck curve ``Ff_ss(v) = (Fc + (Fs - Fc) exp(-(v/vs)^2)) sgn(v) + sigma2 v`` of
        the friction laws ``"stribeck"`` and ``"lugre"`` (:class:`workbench.ModelOptions`;
        unused by Eq. 22): Coulomb level [N], static level [N], Stribeck velocity [m/s],
        viscous coefficient [N s/m]. Fitted (:func:`workbench.identification.dynamic_friction_fit`):
        ``Fc`` = 18.303 N and ``sigma2`` = 44.920 N s/m are the Table 1 line (intercept and
        slope), ``Fs`` = 31.891 N the consistent preset's Fsfmax (Fig. 10's breakaway), and
        ``vs`` = 0.0559 m/s puts 99 % of the Stribeck drop inside Eq. 22's zero band Dv =
        0.12 m/s, so the curve is the Table 1 line within 0.01 N at every Table 1 speed. The
        same in both presets (Table 1 and Fig. 10 are printed as pressures, not misprinted).
    sigma0, sigma1 : float
        Bristle stiffness [N/m] and bristle damping [N s/m] of the LuGre law (``"lugre"``).
        ``sigma0 = Fs / x_ps`` with an assumed pre-sliding displacement x_ps = 0.1 mm (no
        pre-sliding data exists for this rig): 318910 N/m. ``sigma1`` sets the bristle mode's
        damping ratio ``(sigma1 + sigma2) / (2 sqrt(sigma0 m))`` to an assumed 0.2 at
        m = 0.5 kg: 114.81 N s/m. With these the law dissipates energy at every speed up to
        0.887 m/s, it creeps in crawls (stick-slip) as Figs. 9-10 show (a softer 0.25 mm
        creeps smoothly), and RK4's default 1/3 ms substep is stable up to 0.48 m/s: enough
        for the closed loop and the creeping test, not for Table 1's 0.61 m/s (4 substeps;
        :func:`workbench.model.friction.lugre.lugre_nsub`).
    F_stop : float
        The sliding force inside the zero band of the friction law ``"zeroband_stop"`` [N]:
        Sec. 3.1's minimum sliding friction, 0.045 MPa x A = 22.089 N (Fig. 10's crawl ends).
        That law needs ``F_stop <= Fsfmax``, so with the paper preset (Fsfmax = 3.19 N) set it.
    area_k : float
        Constant of Eq. 4 [mm^2 kPa / (L/min K^0.5)]: 0.4881 = 1 / (0.124 sqrt(273)), Eq. 3.
    q1, q2, q3, q4 : float
        Coefficients of the measured valve flow q(a) = q1 a + q2 a^2 + q3 a^3 + q4 a^4 [L/min
        (ANR)] with a = |u - 5| [V] (Eq. 4): 5.7036, 12.7755, -2.2893, 0.0820.
    p_flow_test : float
        Absolute upstream pressure of the flow test behind Eq. 4 [Pa]: 0.5 MPa gauge. Kept
        apart from `Ps` so that a supply-pressure sweep does not change the valve's geometry.
    spool_wn, spool_zeta : float
        Natural frequency [rad/s] and damping [-] of the valve's spool lag, used by the model
        option ``spool`` (:class:`workbench.ModelOptions`) only. Assumed 2 pi x 100 Hz and
        0.7: Festo gives the MPYE's bandwidth (the -3 dB frequency of its flow response) of
        the order of 100 Hz (about 90-125 Hz across the sizes); a second-order lag with
        these values has its -3 dB point near 100 Hz.
    n_poly : float
        Polytropic index of the chambers [-], used by the model option ``heat="polytropic"``
        only: Eq. 35 with n in place of kappa. Physically in [1, kappa] (1 isothermal, kappa
        adiabatic; the option refuses n_poly > kappa). Assumed 1.2: the chambers exchange heat
        with the walls, and Richer and Hurmuzlu (ASME J. Dyn. Sys. Meas. Control 122, 2000)
        take 1.2 for the exponent of the volume-work term between the two limits.
    h_wall : float
        Heat-transfer coefficient between the chamber gas and the walls [W/(m^2 K)], used by
        ``heat="wall"`` only; 0 is the adiabatic chamber. Assumed 20: the conduction limit of
        gas at rest in a 25 mm bore is about Nu k/D = 5.8 x 0.026/0.025 = 6 W/(m^2 K) and the
        jets and piston motion raise it to tens (slow forced convection of air is 10-100);
        the thermal time constant ``M c_v / (h A_w)`` is then about 1 s.
    line_length, line_diameter : float
        Length [m] and inner diameter [m] of the tubing between each valve port and its
        chamber, used by the option ``lines`` only. Assumed 0.5 m of 4 mm ID tubing (a 6 mm
        OD tube on the valve's M5 ports); the rig's tubing is not given in the paper.

    Every field takes a real number: a Python int or float or a numpy integer or floating scalar
    (``np.float32(0.5)``, ``np.int64(1)``), stored as a Python float. Strings, bools, None and
    arrays are a :class:`TypeError`, values out of range a :class:`ParameterError`, both naming
    the field.

    Examples
    --------
    >>> ServoParams.consistent().replace(mass=-1.0)
    Traceback (most recent call last):
    ...
    workbench.params.ParameterError: mass must be > 0 kg, got -1.0
    """

    # gas
    R: float = _f(287.05, "J/(kg K)", "gas", "Eqs. 5-6, erratum: 8314.32/28.9647", 0.0)
    kappa: float = _f(1.4, "-", "gas", "Eqs. 5-6; >= 1.01, see the class docstring", 1.01, 2.0,
                      lo_open=False)
    T: float = _f(293.15, "K", "gas", "assumed 20 C (Section 3.2)", 0.0)
    Ps: float = _f(601325.0, "Pa", "gas", "Section 5.1: 0.5 MPa gauge", 0.0, also="> Pe")
    Pe: float = _f(101325.0, "Pa", "gas", "standard atmosphere", 0.0)
    mu: float = _f(1.83e-5, "Pa s", "gas", "Section 2.2", 0.0)
    # valve
    C: float = _f(0.625, "-", "valve", "Section 5.1", 0.0, 1.0)
    x_max: float = _f(1.1e-3, "m", "valve", "assumed: half of the measured 2.2 mm travel", 0.0,
                      also="< L0 (Eqs. 20-21)")
    L0: float = _f(2.0e-3, "m", "valve", "Section 2.2", 0.0)
    d_s: float = _f(4.0e-3, "m", "valve", "assumed", 0.0)
    gap: float = _f(1.0e-5, "m", "valve", "assumed: 5 um radial clearance", 0.0, also="< d_s")
    area_k: float = _f(0.4881, "mm^2 kPa/(L/min K^0.5)", "valve", "Eq. 4", 0.0)
    q1: float = _f(5.7036, "L/min/V", "valve", "Eq. 4", None, also="q(5 V) > 0")
    q2: float = _f(12.7755, "L/min/V^2", "valve", "Eq. 4", None)
    q3: float = _f(-2.2893, "L/min/V^3", "valve", "Eq. 4", None)
    q4: float = _f(0.0820, "L/min/V^4", "valve", "Eq. 4", None)
    p_flow_test: float = _f(601325.0, "Pa", "valve", "Section 2.1: 0.5 MPa gauge", 0.0)
    # cylinder
    A: float = _f(490.87e-6, "m^2", "cylinder", "Table 2, Eq. 37", 0.0)
    Va0: float = _f(7.363e-6, "m^3", "cylinder", "Eq. 37", 0.0)
    Vb0: float = _f(7.363e-6, "m^3", "cylinder", "Eq. 37", 0.0)
    stroke: float = _f(0.2, "m", "cylinder", "CY3R25-200, Eq. 36", 0.0)
    mass: float = _f(0.5, "kg", "cylinder", "assumed", 0.0)
    # friction
    Fdf: float = _f(26.298, "N", "friction", "Table 2 x10 (erratum): A x 0.0536 MPa", 0.0,
                    None, False, also="<= Fsfmax")
    beta: float = _f(44.898, "N s/m", "friction", "Table 2 x10 (erratum): Table 1 slope", 0.0, None, False)
    Fsfmax: float = _f(31.891, "N", "friction", "Table 2 x10 (erratum): Fig. 10", 0.0, None, False)
    Dv: float = _f(0.12, "m/s", "friction", "Table 2", 0.0)
    # friction laws beyond Eq. 22 (ModelOptions.friction), unused by the default law
    Fc: float = _f(18.303, "N", "dynamic_friction", "Table 1 line: intercept", 0.0, also="<= Fs")
    Fs: float = _f(31.891, "N", "dynamic_friction", "consistent Fsfmax (Fig. 10 breakaway)", 0.0)
    vs: float = _f(0.055919, "m/s", "dynamic_friction", "Dv / sqrt(ln 100): 99 % of the Stribeck "
                   "drop inside Eq. 22's zero band", 0.0)
    sigma2: float = _f(44.920, "N s/m", "dynamic_friction", "Table 1 line: slope", 0.0, None,
                       False)
    sigma0: float = _f(318910.0, "N/m", "dynamic_friction", "Fs / 0.1 mm assumed pre-sliding "
                       "displacement", 0.0)
    sigma1: float = _f(114.81, "N s/m", "dynamic_friction", "bristle damping ratio 0.2 assumed "
                       "(m = 0.5 kg)", 0.0, None, False)
    F_stop: float = _f(22.089, "N", "dynamic_friction", "Sec. 3.1: 0.045 MPa x A (Fig. 10 crawl "
                       "ends)", 0.0, also="<= Fsfmax with friction='zeroband_stop'")
    # extensions beyond the paper (workbench.options.ModelOptions), unused when off
    spool_wn: float = _f(2 * math.pi * 100.0, "rad/s", "spool",
                         "assumed: the MPYE's bandwidth is of the order of 100 Hz", 0.0)
    spool_zeta: float = _f(0.7, "-", "spool", "assumed: a well damped proportional valve", 0.0)
    # chamber heat transfer (option heat) and connecting lines (option lines)
    n_poly: float = _f(1.2, "-", "heat", "assumed: Richer & Hurmuzlu (2000) take 1.2 between "
                       "isothermal 1 and adiabatic kappa", 1.0, 2.0, False,
                       also="<= kappa with heat='polytropic'")
    h_wall: float = _f(20.0, "W/(m^2 K)", "heat", "assumed: slow forced convection of air on "
                       "the bore, between the conduction limit (~6) and ~100", 0.0, None, False)
    line_length: float = _f(0.5, "m", "lines", "assumed: 0.5 m of tubing per port", 0.0)
    line_diameter: float = _f(4.0e-3, "m", "lines", "assumed: 4 mm ID (6 mm OD tube, M5 ports)",
                              0.0)

    # ------------------------------------------------------------------ presets
    @classmethod
    def consistent(cls) -> "ServoParams":
        """The default preset: docs/model.md's consistent reading, errata applied."""
        return cls()

    @classmethod
    def paper(cls) -> "ServoParams":
        """Every value exactly as printed (R per kmol, Table 2 friction as printed)."""
        return cls(R=8.31432e3, Fdf=2.6298, beta=4.4898, Fsfmax=3.1891)

    @classmethod
    def preset(cls, name: str) -> "ServoParams":
        """A preset by name: ``"consistent"`` or ``"paper"``."""
        if name not in PRESETS:
            raise ParameterError(f"preset must be one of {sorted(PRESETS)}, got {name!r}")
        return getattr(cls, name)()

    @classmethod
    def coerce(cls, params: "ServoParams | None") -> "ServoParams":
        """`params`, or the consistent preset for None; a :class:`TypeError` for anything else
        (the check every function taking ``params=None`` makes)."""
        if params is None:
            return cls.consistent()
        if not isinstance(params, cls):
            raise TypeError(f"params must be a ServoParams, got {type(params).__name__}")
        return params

    # ------------------------------------------------------------------ validation
    def __post_init__(self):
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _check_field(f, getattr(self, f.name)))
        for name, op, other, words, note in RELATIONS:
            v, w = getattr(self, name), getattr(self, other)
            if not _RELATION_OK[op](v, w):
                unit = self.describe(other)["unit"]
                raise ParameterError(f"{name} must be {words or op} {other} = {w:g} {unit}"
                                     f"{note}, got {v!r}")
        from .model.valve import U_CENTRE      # here: workbench.model imports params
        if self.q(U_CENTRE) <= 0.0:
            raise ParameterError("q1..q4 must give a positive valve flow q(5 V)")

    # ------------------------------------------------------------------ helpers
    def replace(self, **changes) -> "ServoParams":
        """A new parameter set with `changes` applied; unknown names raise :class:`TypeError`."""
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise TypeError(f"unknown parameter name(s): {', '.join(unknown)}")
        return dataclasses.replace(self, **changes)

    def q(self, a: float) -> float:
        """Measured valve flow q(a) [L/min ANR] at opening a = |u - 5| [V] (Eq. 4)."""
        return valve_flow(self.q1, self.q2, self.q3, self.q4, a)

    @property
    def y_max(self) -> float:
        """End-stop position [m]: half the stroke."""
        return 0.5 * self.stroke

    def as_dict(self) -> dict:
        """Field name -> value [SI]."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def vector(self):
        """The parameters as a float64 array in :data:`PARAM_ORDER` (for generated code)."""
        import numpy as np
        return np.array([getattr(self, n) for n in PARAM_ORDER], dtype=np.float64)

    def differences(self, other: "ServoParams") -> dict:
        """Fields whose values differ: name -> (self's, other's)."""
        return {n: (v, getattr(other, n)) for n, v in self.as_dict().items()
                if v != getattr(other, n)}

    @staticmethod
    def describe(name: str) -> dict:
        """Unit, group and source of field `name`."""
        for f in dataclasses.fields(ServoParams):
            if f.name == name:
                return dict(f.metadata)
        raise TypeError(f"unknown parameter name: {name}")

    # ------------------------------------------------------------------ TOML
    def to_toml(self) -> str:
        """TOML text, one table per group, units in comments."""
        lines = ["# workbench ServoParams, SI units, absolute pressures"]
        group = None
        for f in dataclasses.fields(self):
            g = f.metadata["group"]
            if g != group:
                lines += ["", f"[{g}]"]
                group = g
            lines.append(f"{f.name} = {getattr(self, f.name)!r}  # [{f.metadata['unit']}] "
                         f"{f.metadata['source']}")
        return "\n".join(lines) + "\n"

    def save(self, path) -> None:
        """Write the parameters as TOML to `path` (atomically: temporary file, then rename)."""
        atomic_write_text(path, self.to_toml())

    @classmethod
    def from_toml(cls, text, base: "ServoParams | None" = None) -> "ServoParams":
        """Parameters from TOML text.

        Fields go in their group's table (``[gas]``, ``[valve]``, ``[cylinder]``,
        ``[friction]``, as :meth:`to_toml` writes them) or at the top level; missing fields
        come from `base` (default: the consistent preset). A top-level ``preset = "paper"``
        picks the base instead (not both).

        Parameters
        ----------
        text : str or bytes
            TOML text; bytes are decoded as UTF-8 (anything else is an error).
        base : ServoParams, optional
            Values for the fields the text leaves out.

        Raises
        ------
        ParameterError
            Invalid TOML, an unknown table (``[cylindre]``), a field in another group's table
            (``[gas] mass``, the message names its table), a field given twice, a table where
            a number belongs or a number where a table belongs, a value out of range.
        TypeError
            `text` is not str/bytes; an unknown field name; a value that is not a number.

        Examples
        --------
        >>> ServoParams.from_toml("[gas]\\nmass = 0.8\\n")
        Traceback (most recent call last):
        ...
        workbench.params.ParameterError: [gas] mass: mass belongs in table [cylinder]
        """
        if isinstance(text, (bytes, bytearray, memoryview)):
            try:
                text = bytes(text).decode("utf-8")
            except UnicodeDecodeError as exc:
                raise ParameterError(f"TOML bytes are not UTF-8 text ({exc.reason} at byte "
                                     f"{exc.start})") from None
        elif not isinstance(text, str):
            raise TypeError(f"text must be TOML text (str, or UTF-8 bytes), got "
                            f"{_kind(text)}")
        if base is not None and not isinstance(base, cls):
            raise TypeError(f"base must be a ServoParams or None, got {type(base).__name__}")
        try:
            data = tomllib.loads(text.removeprefix("\ufeff"))
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"invalid TOML: {exc}") from None
        preset, values = _toml_fields(data)
        if base is None:
            base = cls.preset(preset) if preset is not None else cls.consistent()
        elif preset is not None:
            raise ParameterError(f"preset = {preset!r} in the TOML and a base given: use one")
        return base.replace(**values)

    @classmethod
    def load(cls, path) -> "ServoParams":
        """Parameters from a TOML file (see :meth:`from_toml`); UTF-8, with or without a byte
        order mark. Errors name the file."""
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be a file path (str or os.PathLike), got "
                            f"{_kind(path)}")
        path = Path(path)
        try:
            st = os.stat(path)
        except OSError as exc:
            raise ParameterError(f"cannot read parameter file {path}: {exc.strerror}") from None
        if stat.S_ISDIR(st.st_mode):
            raise ParameterError(f"parameter file {path} is a folder, not a TOML file")
        if not stat.S_ISREG(st.st_mode):
            raise ParameterError(f"parameter file {path} is not a regular file")
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise ParameterError(f"cannot read parameter file {path}: {exc.strerror}") from None
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            line = raw[:exc.start].count(b"\n") + 1
            raise ParameterError(f"parameter file {path} is not UTF-8 text ({exc.reason} on "
                                 f"line {line}, byte {exc.start} of the file)") from None
        try:
            return cls.from_toml(text)
        except ParameterError as exc:
            raise ParameterError(f"{path}: {exc}") from None
        except TypeError as exc:
            raise TypeError(f"{path}: {exc}") from None


#: The relations between fields that every parameter set satisfies, checked after each field's
#: own range: (field, operator, other field, words for the operator in the message, a note).
#: The FMU export (:mod:`workbench.export.fmu`) checks the same table in C.
RELATIONS = (
    ("Ps", ">", "Pe", "above the atmosphere", ""),
    ("x_max", "<", "L0", "", " (Eqs. 20-21)"),
    ("gap", "<", "d_s", "", ""),
    ("Fdf", "<=", "Fsfmax", "", " (static friction is the larger)"),
    ("Fc", "<=", "Fs", "", " (the Stribeck curve falls from the static level)"),
)
_RELATION_OK = {">": lambda a, b: a > b, "<": lambda a, b: a < b,
                "<=": lambda a, b: a <= b, ">=": lambda a, b: a >= b}


def valve_flow(q1, q2, q3, q4, a):
    """Measured valve flow q(a) = q1 a + q2 a^2 + q3 a^3 + q4 a^4 [L/min ANR] at the opening
    a [V] (Eq. 4), in Horner form; plain arithmetic (the FMU export translates it to C)."""
    return ((q4 * a + q3) * a + q2) * a * a + q1 * a


def _kind(value) -> str:
    return "None" if value is None else f"{type(value).__name__} {show(value)}"


def _check_field(f, v) -> float:
    """Field `f`'s value `v` as a float, checked against its range (one field alone)."""
    md = f.metadata
    lo, hi, unit = md["lo"], md["hi"], md["unit"]
    if not is_number(v):
        raise TypeError(f"{f.name} must be a real number{unit_label(unit)}, got {_kind(v)}")
    try:
        v = float(v)
    except OverflowError:            # an int beyond the float range
        raise ParameterError(f"{f.name} must be finite, got {show(v)}") from None
    if not math.isfinite(v):
        raise ParameterError(f"{f.name} must be finite, got {v}")
    if lo is not None and (v <= lo if md["lo_open"] else v < lo):
        op = ">" if md["lo_open"] else ">="
        raise ParameterError(f"{f.name} must be {op} {lo:g}{unit_after(unit)}, got {v!r}")
    if hi is not None and (v >= hi if md["hi_open"] else v > hi):
        op = "<" if md["hi_open"] else "<="
        raise ParameterError(f"{f.name} must be {op} {hi:g}{unit_after(unit)}, got {v!r}")
    return v


def _suggest(name: str, options) -> str:
    close = difflib.get_close_matches(name, list(options), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _toml_fields(data: dict):
    """(preset or None, {field: value}) from parsed TOML, checking the layout: tables are the
    groups, each field in its own group's table or at the top level, each field once."""
    fields_ = {f.name: f for f in dataclasses.fields(ServoParams)}
    values, where, preset = {}, {}, None
    tables = ", ".join(f"[{g}]" for g in GROUPS)

    def put(name, v, place):
        label = f"{place} {name}" if place else name
        if name in values:
            def at(pl):
                return f"in {pl}" if pl else "at the top level"
            raise ParameterError(f"{name} is given twice: {at(where[name])} and {at(place)} "
                                 f"(give it once, in [{FIELD_GROUP[name]}])")
        if isinstance(v, (dict, list)):
            what = "a table" if isinstance(v, dict) else "an array"
            raise TypeError(f"{label} must be a real number"
                            f"{unit_label(fields_[name].metadata['unit'])}, "
                            f"got {what} {show(v)}")
        try:
            values[name] = _check_field(fields_[name], v)
        except (ParameterError, TypeError) as exc:
            raise type(exc)(f"{place} {exc}" if place else str(exc)) from None
        where[name] = place

    for key, value in data.items():
        if key == "preset":
            if not isinstance(value, str):
                raise ParameterError(f"preset must be one of {sorted(PRESETS)}, got "
                                     f"{_kind(value)}")
            preset = value
        elif key in GROUPS:
            if not isinstance(value, dict):
                raise ParameterError(f"{key} must be a table ([{key}] with its fields), got "
                                     f"{_kind(value)}")
            for name, v in value.items():
                if name in FIELD_GROUP:
                    if FIELD_GROUP[name] != key:
                        raise ParameterError(f"[{key}] {name}: {name} belongs in table "
                                             f"[{FIELD_GROUP[name]}]")
                    put(name, v, f"[{key}]")
                elif name in GROUPS:
                    raise ParameterError(f"[{key}] {name}: [{name}] is a table of its own, "
                                         f"not part of [{key}]")
                elif name == "preset":
                    raise ParameterError(f"[{key}] preset: preset goes at the top level, "
                                         f"before any table")
                elif isinstance(v, dict):
                    raise ParameterError(f"unknown table [{key}.{name}]: [{key}] holds only "
                                         f"the fields {', '.join(GROUPS[key])}")
                else:
                    raise TypeError(f"unknown parameter name {name!r} in table [{key}]"
                                    f"{_suggest(name, FIELD_GROUP)}")
        elif key in FIELD_GROUP:
            put(key, value, "")
        elif isinstance(value, dict):
            raise ParameterError(f"unknown table [{key}]{_suggest(key, GROUPS)}: the tables "
                                 f"are {tables}")
        else:
            raise TypeError(f"unknown parameter name {key!r}{_suggest(key, FIELD_GROUP)}")
    return preset, values


PRESETS = ("consistent", "paper")

#: Fields where the presets differ, each an erratum of docs/model.md.
ERRATA_FIELDS = ("R", "Fdf", "beta", "Fsfmax")

#: Order of the parameter vector passed to generated code.
PARAM_ORDER = tuple(f.name for f in dataclasses.fields(ServoParams))

#: TOML table (group) -> its fields, in :meth:`ServoParams.to_toml` order.
GROUPS = {}
for _f in dataclasses.fields(ServoParams):
    GROUPS.setdefault(_f.metadata["group"], []).append(_f.name)
del _f
#: Field -> its TOML table.
FIELD_GROUP = {n: g for g, names in GROUPS.items() for n in names}


def range_text(name: str, unit: bool = True) -> str:
    """The documented range of field `name` as an interval with its unit (unless `unit` is
    false), e.g. ``(0, 1] -``, then any condition on other fields (``(0, inf) m; < L0
    (Eqs. 20-21)``)."""
    md = ServoParams.describe(name)
    lo = "-inf" if md["lo"] is None else f"{md['lo']:g}"
    hi = "inf" if md["hi"] is None else f"{md['hi']:g}"
    left = "(" if md["lo"] is None or md["lo_open"] else "["
    right = ")" if md["hi"] is None or md["hi_open"] else "]"
    text = f"{left}{lo}, {hi}{right}" + (f" {md['unit']}" if unit else "")
    return text + (f"; {md['also']}" if md["also"] else "")


def parameter_table() -> str:
    """Every :class:`ServoParams` field as a markdown table: group, name, unit, the value in
    each preset (``%.6g``; the errata in bold), the range (:func:`range_text`, without the
    unit) and the
    source, all from the fields' metadata. ``docs/model.md`` holds this table
    (``tests/test_docs.py`` checks that it is this function's output).

    Examples
    --------
    >>> parameter_table().splitlines()[2].split(" | ")[:6]
    ['| gas', '`R`', 'J/(kg K)', '**287.05**', '**8314.32**', '(0, inf)']
    """
    presets = {name: ServoParams.preset(name) for name in PRESETS}
    lines = ["| group | field | unit | " + " | ".join(f"`{n}`" for n in PRESETS)
             + " | range | source |", "|" + "---|" * (5 + len(PRESETS))]
    for f in dataclasses.fields(ServoParams):
        md = f.metadata
        vals = [f"{getattr(p, f.name):.6g}" for p in presets.values()]
        if f.name in ERRATA_FIELDS:
            vals = [f"**{v}**" for v in vals]
        lines.append(f"| {md['group']} | `{f.name}` | {md['unit']} | " + " | ".join(vals)
                     + f" | {range_text(f.name, unit=False)} | {md['source']} |")
    return "\n".join(lines)
