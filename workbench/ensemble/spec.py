"""Ensemble specifications: a grid, a Monte-Carlo sample, or a list of cases.

A specification says which runs to make and how to build each one:

* the **controller**: a factory called with the run's controller values as keywords (a
  function, e.g. ``lambda kp, ki: wb.IncrementalPID(kp, ki, 1e-4)``, or a controller class
  with fixed ``controller_args``);
* the **parameters**: ``base`` (a :class:`~workbench.ServoParams`) with the run's changes;
* the **reference**: a :class:`~workbench.reference.Reference`, or a factory (e.g.
  ``wb.reference.pulse``) called with the run's reference settings;
* the run's length ``t_end``, sample time ``Ts``, RK4 substeps ``nsub``, start position
  ``y0`` (the operating point there), ``sensors``, the model options ``model``
  (:class:`~workbench.ModelOptions`, the paper's model by default) and what to keep
  (:class:`Outputs`). A :class:`Cases` entry may carry its own ``model`` and ``nsub`` (e.g.
  the LuGre law with the substeps it needs).

Three kinds:

* :class:`Grid`: the Cartesian product of named values, over controller values (``gains``),
  parameter fields (``params``) and reference settings (``settings``); runs in C order (the
  last name varies fastest);
* :class:`MonteCarlo`: ``n`` draws of parameter fields from distributions
  (:mod:`workbench.ensemble.distributions`);
* :class:`Cases`: an explicit list of changes (one-at-a-time variants, a table of rigs).

Seeds: run i uses ``numpy.random.SeedSequence(seed).spawn(n)[i]``: its generator draws the
run's Monte-Carlo values (one uniform number per drawn field, fields in sorted order), and its
first child (``spawn(1)[0]``) seeds the run's sensor noise when the sensors are noisy. A run's
inputs and noise therefore depend on the seed and its index only, whatever the engine and the
chunking.

Everything is checked when the specification is made: names against the fields of
:class:`~workbench.ServoParams`, the factory's arguments and the reference's settings, values
against each field's documented range (:meth:`ServoParams.describe`), empty or repeated grid
values, distributions whose support leaves the field's range; each a ``ValueError`` naming the
entry. Combinations that only the parameter set itself can refuse (``Fdf <= Fsfmax``) are
recorded per run (status ``bad_input``).

Examples
--------
>>> import workbench as wb
>>> spec = wb.Grid(lambda kp, ki: wb.IncrementalPID(kp, ki, 1e-4),
...                gains={"kp": [4.0, 8.0], "ki": [0.0, 1e-5]}, params={"mass": [0.4, 0.6]},
...                t_end=1.0)
>>> spec.n_runs, spec.dims
(8, ('kp', 'ki', 'mass'))
>>> spec.inputs(7)
{'kp': 8.0, 'ki': 1e-05, 'mass': 0.6}
>>> wb.Grid(wb.IncrementalPID, gains={"kp": [8.0]}, controller_args={"ki": 0.0, "kd": 0.0},
...         params={"C": [0.5, 1.2]})
Traceback (most recent call last):
...
ValueError: params['C']: 1.2 is outside the documented range of C, (0, 1]
"""
from __future__ import annotations

import dataclasses
import difflib
import inspect
import math

import numpy as np

from .._checks import (callable_name, integer, is_number, number, show, unit_after,
                       unit_label)
from ..options import ModelOptions
from ..model.accuracy import DEFAULT_ACCURACY
from ..params import ServoParams
from ..reference import Reference, as_reference
from .distributions import Distribution, distribution_from_dict
from .outputs import Outputs

__all__ = ["Specification", "Grid", "MonteCarlo", "Cases", "Run", "field_range",
           "check_field_value", "callable_name"]

_FIELDS = tuple(f.name for f in dataclasses.fields(ServoParams))


@dataclasses.dataclass(frozen=True)
class Run:
    """One run of an ensemble: its index, the values that make it (``inputs``, the row's input
    columns) and how they split into parameter changes, controller and reference keywords,
    and the run's own model options and substeps (None: the specification's)."""

    index: int
    inputs: dict
    params: dict
    gains: dict
    settings: dict
    model: object = None
    nsub: object = None


# ------------------------------------------------------------------------------ checks
def field_range(name: str) -> str:
    """The documented range of a ServoParams field as text, e.g. ``(0, 1]`` (C is
    dimensionless), ``(0, inf) kg``."""
    md = ServoParams.describe(name)
    lo = "-inf" if md["lo"] is None else f"{md['lo']:g}"
    hi = "inf" if md["hi"] is None else f"{md['hi']:g}"
    left = "(" if md["lo"] is None or md["lo_open"] else "["
    right = ")" if md["hi"] is None or md["hi_open"] else "]"
    return f"{left}{lo}, {hi}{right}{unit_after(md['unit'])}"


def _in_range(name: str, v: float) -> bool:
    md = ServoParams.describe(name)
    lo, hi = md["lo"], md["hi"]
    if lo is not None and (v <= lo if md["lo_open"] else v < lo):
        return False
    if hi is not None and (v >= hi if md["hi_open"] else v > hi):
        return False
    return True


def _field_name(entry: str, name) -> str:
    if not isinstance(name, str) or name not in _FIELDS:
        close = difflib.get_close_matches(str(name), _FIELDS, n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"{entry}[{name!r}]: not a ServoParams field{hint}")
    return name


def check_field_value(entry: str, name: str, value) -> float:
    """`value` for ServoParams field `name`, a finite number in its documented range; the
    ValueError names ``entry[name]``."""
    if not is_number(value) or not math.isfinite(float(value)):
        raise ValueError(f"{entry}[{name!r}]: values must be finite numbers"
                         f"{unit_label(ServoParams.describe(name)['unit'])}, got {show(value)}")
    v = float(value)
    if not _in_range(name, v):
        raise ValueError(f"{entry}[{name!r}]: {v:g} is outside the documented range of "
                         f"{name}, {field_range(name)}")
    return v


def _values(entry: str, name, values, *, numeric=True) -> tuple:
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"{entry}: names must be identifiers (str), got {show(name)}")
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise ValueError(f"{entry}[{name!r}] must be a list of values, got {show(values)}")
    vals = list(np.asarray(values).tolist()) if isinstance(values, np.ndarray) else list(values)
    if not vals:
        raise ValueError(f"{entry}[{name!r}]: empty list of values (the grid would have no "
                         "runs)")
    out = []
    for v in vals:
        if is_number(v) and not isinstance(v, bool):
            if not math.isfinite(float(v)):
                raise ValueError(f"{entry}[{name!r}]: values must be finite, got {show(v)}")
            out.append(float(v) if not isinstance(v, (int, np.integer)) or numeric else int(v))
        elif isinstance(v, str) and not numeric:
            out.append(v)
        else:
            kind = "numbers" if numeric else "numbers or strings"
            raise ValueError(f"{entry}[{name!r}]: values must be {kind}, got {show(v)}")
    seen = set()
    for v in out:
        if v in seen:
            raise ValueError(f"{entry}[{name!r}]: {show(v)} is repeated (each value once)")
        seen.add(v)
    return tuple(out)


def _parameters(fn, what: str):
    """(names, required, takes_any) of a factory's keyword arguments."""
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return set(), set(), True
    names, required, any_kw = set(), set(), False
    for p in sig.parameters.values():
        if p.kind == p.VAR_KEYWORD:
            any_kw = True
        elif p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
            names.add(p.name)
            if p.default is p.empty:
                required.add(p.name)
    return names, required, any_kw


def _check_factory(fn, given, fixed, entry: str, what: str) -> None:
    """Every name in `given` (varied) and `fixed` is an argument of `fn`, and every required
    argument is given."""
    names, required, any_kw = _parameters(fn, what)
    label = callable_name(fn).split(":")[-1]
    for src, keys in ((entry, given), (f"{what}_args", fixed)):
        for k in keys:
            if not any_kw and k not in names:
                close = difflib.get_close_matches(k, sorted(names), n=1, cutoff=0.6)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ValueError(f"{src}[{k!r}]: {label} takes no argument {k!r}{hint}; it "
                                 f"takes {', '.join(sorted(names)) or 'none'}")
    both = set(given) & set(fixed)
    if both:
        k = sorted(both)[0]
        raise ValueError(f"{entry}[{k!r}]: also given in {what}_args (give it once)")
    missing = sorted(required - set(given) - set(fixed))
    if missing:
        raise ValueError(f"{what}: {label} needs {', '.join(missing)}, which neither {entry} "
                         f"nor {what}_args gives")


def _check_run_memory(t_end: float, Ts: float) -> None:
    """Refuse runs whose arrays exceed :data:`workbench.simulate.run.MAX_MEMORY` (every run of
    an ensemble would be refused by ``simulate``), advising what a specification can change."""
    from ..simulate.run import MAX_MEMORY, estimate_memory
    n = math.floor(t_end / Ts + 1e-9) + 1.0
    need = estimate_memory(n, 1, 4, 1, False)       # the least any run needs
    if need > MAX_MEMORY:
        raise ValueError(f"t_end / Ts = {t_end:g} s / {Ts:g} s is {n:.4g} samples per run, "
                         f"about {need / 1e9:.3g} GB each, more than a run may use "
                         f"({MAX_MEMORY / 1e9:.3g} GB): shorten t_end or lengthen Ts")


def _kwargs(entry: str, d) -> dict:
    if d is None:
        return {}
    if not isinstance(d, dict):
        raise ValueError(f"{entry} must be a dict of name -> value, got {show(d)}")
    for k in d:
        if not isinstance(k, str):
            raise ValueError(f"{entry}: names must be str, got {show(k)}")
    return dict(d)


# ------------------------------------------------------------------------------ base
class Specification:
    """What the kinds share (see the module docstring); not made directly."""

    kind = "specification"

    def __init__(self, controller, *, controller_args=None, reference=None,
                 reference_args=None, base=None, t_end: float = 40.0, Ts: float = 1e-3,
                 nsub: int | None = None, y0: float = 0.0, sensors=None, seed: int = 0,
                 outputs=None, accuracy: float | None = None, model=None):
        from ..simulate.sensors import Sensors
        if not callable(controller):
            raise TypeError(f"controller must be a factory (a callable returning a "
                            f"controller), got {type(controller).__name__}")
        self.controller = controller
        self.controller_args = _kwargs("controller_args", controller_args)
        if reference is None:
            from .. import reference as _ref
            reference = _ref.pulse
        self.reference_args = _kwargs("reference_args", reference_args)
        if isinstance(reference, Reference):
            if self.reference_args:
                raise ValueError("reference_args need a reference factory (e.g. "
                                 "wb.reference.pulse), got a Reference")
        elif not callable(reference):
            reference = as_reference(reference)
        self.reference = reference
        self.base = ServoParams.coerce(base)
        self.t_end = number("t_end", t_end, "s", positive=True)
        self.Ts = number("Ts", Ts, "s", positive=True)
        if self.Ts > self.t_end:
            raise ValueError(f"Ts must be <= t_end = {self.t_end:g} s, got {self.Ts:g}")
        _check_run_memory(self.t_end, self.Ts)
        if nsub is not None and accuracy is not None:
            raise ValueError(f"give nsub or accuracy, not both (got nsub = {show(nsub)} and "
                             f"accuracy = {show(accuracy)})")
        self.nsub = None if nsub is None else integer("nsub", nsub, minimum=1)
        self.accuracy = None if nsub is not None else number(
            "accuracy", DEFAULT_ACCURACY if accuracy is None else accuracy, "m", positive=True)
        self.model = ModelOptions.coerce(model).check_params(self.base)
        self.y0 = number("y0", y0, "m")
        if not abs(self.y0) < self.base.y_max:
            raise ValueError(f"y0 must be inside the stroke (-{self.base.y_max:g}, "
                             f"{self.base.y_max:g}) m, got {self.y0:g}")
        if sensors is not None and not isinstance(sensors, Sensors):
            raise TypeError(f"sensors must be a Sensors or None, got {type(sensors).__name__}")
        self.sensors = sensors
        self.seed = integer("seed", seed, minimum=0)
        if outputs is None:
            outputs = Outputs()
        elif isinstance(outputs, dict):
            outputs = Outputs.from_dict(outputs)
        elif not isinstance(outputs, Outputs):
            raise TypeError(f"outputs must be an Outputs, got {type(outputs).__name__}")
        self.outputs = outputs
        if outputs.trace_window is not None and outputs.trace_window[0] > self.t_end:
            raise ValueError(f"outputs.trace_window starts at {outputs.trace_window[0]:g} s, "
                             f"after t_end = {self.t_end:g} s")

    # -------------------------------------------------------------- checks of the kinds
    def _check_names(self, gains, params, settings) -> None:
        _check_factory(self.controller, gains, self.controller_args, "gains", "controller")
        if settings or self.reference_args:
            if isinstance(self.reference, Reference):
                raise ValueError(f"settings[{next(iter(settings))!r}]: the reference is fixed "
                                 "(a Reference); pass a factory such as wb.reference.pulse")
            _check_factory(self.reference, settings, self.reference_args, "settings",
                           "reference")
        groups = (("gains", set(gains)), ("params", set(params)), ("settings", set(settings)))
        for i, (a, sa) in enumerate(groups):
            for b, sb in groups[i + 1:]:
                both = sa & sb
                if both:
                    raise ValueError(f"{b}[{sorted(both)[0]!r}]: the name is also in {a}; "
                                     "rename one (the results have one column per name)")

    # -------------------------------------------------------------- building a run
    @property
    def n_runs(self) -> int:
        raise NotImplementedError

    def run(self, i: int) -> Run:              # pragma: no cover - each kind has its own
        raise NotImplementedError

    def runs(self, indices=None) -> list:
        """The :class:`Run` of every index (default: all)."""
        idx = range(self.n_runs) if indices is None else indices
        return [self.run(int(i)) for i in idx]

    def inputs(self, i: int) -> dict:
        """The input values of run `i` (its row's input columns)."""
        return self.run(i).inputs

    def seed_sequence(self, i: int) -> np.random.SeedSequence:
        """Run i's seed: ``SeedSequence(seed).spawn(n_runs)[i]``, made directly."""
        return np.random.SeedSequence(self.seed, spawn_key=(int(i),))

    def make_params(self, run: Run) -> ServoParams:
        return self.base.replace(**run.params) if run.params else self.base

    def make_model(self, run: Run):
        """The run's model options (its own, or the specification's)."""
        return self.model if run.model is None else run.model

    def make_nsub(self, run: Run) -> int | None:
        """The run's RK4 substeps (its own, or the specification's; None: the accuracy
        budget's for the run's model)."""
        return self.nsub if run.nsub is None else run.nsub

    def make_controller(self, run: Run):
        return self.controller(**self.controller_args, **run.gains)

    def make_reference(self, run: Run) -> Reference:
        if isinstance(self.reference, Reference):
            return self.reference
        return as_reference(self.reference(**self.reference_args, **run.settings))

    def make_sensors(self, run: Run):
        if self.sensors is None or self.sensors.ideal:
            return self.sensors
        return dataclasses.replace(self.sensors, seed=self.seed_sequence(run.index).spawn(1)[0])

    # -------------------------------------------------------------- record
    @property
    def dims(self) -> tuple:
        """Names of the input columns (a grid's dimensions, in order)."""
        raise NotImplementedError

    def as_dict(self) -> dict:
        """The specification as a JSON-able dict (stored with the results)."""
        ref = self.reference
        if isinstance(ref, Reference):
            rd = dict(name=ref.name, settings=ref.settings)
        else:
            rd = dict(factory=callable_name(ref), args=self.reference_args)
        d = dict(kind=self.kind, n_runs=self.n_runs, dims=list(self.dims),
                    controller=dict(factory=callable_name(self.controller),
                                    args=self.controller_args),
                    reference=rd, base=self.base.as_dict(), t_end=self.t_end, Ts=self.Ts,
                    nsub=self.nsub, accuracy=self.accuracy, model=self.model.as_dict(), y0=self.y0,
                    sensors=None if self.sensors is None else
                    {k: v for k, v in self.sensors.settings.items() if k != "seed"},
                    seed=self.seed, outputs=self.outputs.as_dict())
        return d

    def __repr__(self):
        return f"<{type(self).__name__}: {self.n_runs} runs over {', '.join(self.dims)}>"


# ------------------------------------------------------------------------------ kinds
class Grid(Specification):
    """The Cartesian product of named values (see the module docstring).

    Parameters
    ----------
    controller : callable
        Controller factory, called with ``controller_args`` and the run's ``gains`` as keywords.
    gains : dict of str -> list, optional
        Controller values (numbers or strings), e.g. ``{"kp": [4, 8], "ki": [0, 1e-5]}``.
    params : dict of str -> list, optional
        ServoParams fields and their values [SI], each in the field's documented range.
    settings : dict of str -> list, optional
        Reference settings (``reference`` must then be a factory such as
        ``wb.reference.pulse``), e.g. ``{"amplitude": [0.05, 0.18]}`` [m].
    **common
        ``controller_args``, ``reference``, ``reference_args``, ``base``, ``t_end`` [s],
        ``Ts`` [s], ``nsub``, ``y0`` [m], ``sensors``, ``seed``, ``outputs``
        (:class:`Specification`).

    Examples
    --------
    >>> import workbench as wb
    >>> g = wb.Grid(wb.IncrementalPID, gains={"kp": [4.0, 8.0, 16.0]},
    ...             controller_args={"ki": 1e-5, "kd": 1e-4}, settings={"amplitude": [0.1, 0.18]})
    >>> g.n_runs, g.shape, g.run(1).settings
    (6, (3, 2), {'amplitude': 0.18})
    >>> wb.Grid(wb.IncrementalPID, gains={"kp": []})
    Traceback (most recent call last):
    ...
    ValueError: gains['kp']: empty list of values (the grid would have no runs)
    """

    kind = "grid"

    def __init__(self, controller, *, gains=None, params=None, settings=None, **common):
        super().__init__(controller, **common)
        gains, params, settings = (_kwargs(n, d) for n, d in (("gains", gains),
                                                              ("params", params),
                                                              ("settings", settings)))
        self.gains = {k: _values("gains", k, v, numeric=False) for k, v in gains.items()}
        self.params = {_field_name("params", k): tuple(check_field_value("params", k, x)
                                                       for x in _values("params", k, v))
                       for k, v in params.items()}
        self.settings = {k: _values("settings", k, v) for k, v in settings.items()}
        self._check_names(self.gains, self.params, self.settings)
        self._axes = ([("gains", k, v) for k, v in self.gains.items()]
                      + [("params", k, v) for k, v in self.params.items()]
                      + [("settings", k, v) for k, v in self.settings.items()])

    @property
    def dims(self):
        return tuple(k for _, k, _ in self._axes)

    @property
    def shape(self) -> tuple:
        """Number of values of each dimension."""
        return tuple(len(v) for _, _, v in self._axes)

    @property
    def coords(self) -> dict:
        """Dimension name -> its values."""
        return {k: list(v) for _, k, v in self._axes}

    @property
    def n_runs(self):
        return int(np.prod(self.shape, dtype=np.int64)) if self._axes else 1

    def run(self, i):
        i = integer("i", i, minimum=0, maximum=self.n_runs - 1)
        pos = np.unravel_index(i, self.shape) if self._axes else ()
        parts = dict(gains={}, params={}, settings={})
        inputs = {}
        for (group, k, vals), j in zip(self._axes, pos):
            parts[group][k] = vals[int(j)]
            inputs[k] = vals[int(j)]
        return Run(i, inputs, parts["params"], parts["gains"], parts["settings"])

    def as_dict(self):
        d = super().as_dict()
        d.update(gains={k: list(v) for k, v in self.gains.items()},
                 params={k: list(v) for k, v in self.params.items()},
                 settings={k: list(v) for k, v in self.settings.items()})
        return d


class MonteCarlo(Specification):
    """`n` draws of ServoParams fields (see the module docstring).

    Parameters
    ----------
    controller : callable
        Controller factory (called with ``controller_args``).
    draws : dict of str -> Distribution
        Field -> its distribution (:class:`Uniform`, :class:`Normal`, :class:`LogNormal`, or a
        dict ``{"dist": "uniform", "lo": ..., "hi": ...}``); each is truncated to the field's
        documented range; a uniform's bounds must lie inside it. ``per="Fsfmax"`` draws the
        ratio to another field.
    n : int
        Number of runs, >= 1.
    **common
        As for :class:`Grid`.

    Examples
    --------
    >>> import workbench as wb
    >>> mc = wb.MonteCarlo(wb.IncrementalPID.table4, n=3, seed=1,
    ...                    draws={"mass": wb.ensemble.Uniform(0.3, 1.0),
    ...                           "Fdf": wb.ensemble.Uniform(0.7, 0.95, per="Fsfmax")})
    >>> mc.dims
    ('Fdf_per_Fsfmax', 'Fdf', 'mass')
    >>> r = mc.run(0)
    >>> r.params["Fdf"] == r.inputs["Fdf_per_Fsfmax"] * wb.ServoParams().Fsfmax
    True
    """

    kind = "montecarlo"

    def __init__(self, controller, draws, n: int, **common):
        super().__init__(controller, **common)
        self.n = integer("n", n, minimum=1)
        if not isinstance(draws, dict) or not draws:
            raise ValueError(f"draws must be a non-empty dict of field -> distribution, got "
                             f"{show(draws)}")
        self.draws = {}
        for k in sorted(draws):
            _field_name("draws", k)
            self.draws[k] = self._check_draw(k, distribution_from_dict(k, draws[k]), draws)
        self._check_names({}, self.draws, {})

    def _check_draw(self, name, dist: Distribution, draws) -> Distribution:
        md = ServoParams.describe(name)
        lo, hi = dist.support()
        if dist.per is not None:
            _field_name(f"draws[{name!r}].per", dist.per)
            if dist.per == name or dist.per in draws and getattr(
                    distribution_from_dict(dist.per, draws[dist.per]), "per", None):
                raise ValueError(f"draws[{name!r}]: per={dist.per!r} must name another field "
                                 "that is not itself drawn as a ratio")
            if dist.per not in draws:    # the other field is fixed: the range is known
                scale = getattr(self.base, dist.per)
                lo = None if lo is None else lo * scale
                hi = None if hi is None else hi * scale
            else:
                return dist
        for end, v in (("lower", lo), ("upper", hi)):
            if v is not None and not _in_range(name, v) and not (
                    (end == "lower" and md["lo"] is not None and v == md["lo"])
                    or (end == "upper" and md["hi"] is not None and v == md["hi"])):
                raise ValueError(f"draws[{name!r}]: the {end} bound {v:g} of {dist.describe()} "
                                 f"is outside the documented range of {name}, "
                                 f"{field_range(name)}")
        center = getattr(dist, "mean", getattr(dist, "median", None))
        if center is not None and dist.per is None and not _in_range(name, center):
            raise ValueError(f"draws[{name!r}]: the centre {center:g} of {dist.describe()} is "
                             f"outside the documented range of {name}, {field_range(name)}")
        return dist

    @property
    def dims(self):
        ratios = [f"{k}_per_{d.per}" for k, d in self.draws.items() if d.per]
        return tuple(ratios + list(self.draws))

    @property
    def n_runs(self):
        return self.n

    def run(self, i):
        i = integer("i", i, minimum=0, maximum=self.n - 1)
        rng = np.random.default_rng(self.seed_sequence(i))
        q = rng.random(len(self.draws))
        values, inputs = {}, {}
        for (k, d), qk in zip(self.draws.items(), q):
            md = ServoParams.describe(k)
            lo = md["lo"] if d.per is None else None
            hi = md["hi"] if d.per is None else None
            values[k] = d.ppf(float(qk), lo, hi)
            if d.per is None:
                values[k] = _inside(k, values[k])
        for k, d in self.draws.items():
            if d.per:
                inputs[f"{k}_per_{d.per}"] = values[k]
        for k, d in self.draws.items():
            if d.per:
                other = values[d.per] if d.per in values else getattr(self.base, d.per)
                values[k] = values[k] * other
        inputs.update(values)
        return Run(i, inputs, dict(values), {}, {})

    def as_dict(self):
        d = super().as_dict()
        d.update(n=self.n, draws={k: v.as_dict() for k, v in self.draws.items()})
        return d


def _inside(name, v):
    """Nudge a draw that landed exactly on an open end of the range inside it."""
    md = ServoParams.describe(name)
    if md["lo"] is not None and md["lo_open"] and v <= md["lo"]:
        return float(np.nextafter(md["lo"], math.inf))
    if md["hi"] is not None and md["hi_open"] and v >= md["hi"]:
        return float(np.nextafter(md["hi"], -math.inf))
    return v


class Cases(Specification):
    """An explicit list of runs: each case a dict of changes (gains, fields, settings).

    Parameters
    ----------
    controller : callable
        Controller factory.
    cases : list of dict
        One dict per run; its names are controller arguments (``gains``), ServoParams fields
        or reference settings, told apart by name (a name must not be two of those). An
        empty dict is the base run. Two names are reserved: ``model`` (the case's model
        options, a :class:`~workbench.ModelOptions` or a dict of them; its column holds the
        tag) and ``nsub`` (its RK4 substeps; the column holds NaN for a
        case that takes the accuracy budget's).
    labels : list of str, optional
        One label per case (the ``case`` column; default ``"0"``, ``"1"``, ...).
    **common
        As for :class:`Grid`.

    Examples
    --------
    >>> import workbench as wb
    >>> p = wb.ServoParams()
    >>> cs = wb.Cases(wb.IncrementalPID.table4, [{}, {"mass": 0.4}, {"C": 0.5}],
    ...               labels=["nominal", "light", "C low"])
    >>> cs.dims, cs.inputs(1)
    (('case', 'mass', 'C'), {'case': 'light', 'mass': 0.4, 'C': 0.625})
    """

    kind = "cases"

    def __init__(self, controller, cases, labels=None, **common):
        super().__init__(controller, **common)
        if isinstance(cases, dict) or not hasattr(cases, "__len__") or not len(cases):
            raise ValueError(f"cases must be a non-empty list of dicts, got {show(cases)}")
        ctrl_names, _, ctrl_any = _parameters(self.controller, "controller")
        ref_names = set()
        if not isinstance(self.reference, Reference):
            ref_names = _parameters(self.reference, "reference")[0]
        from ..options import ModelOptions

        self.cases = []
        gains, params, settings, runopt = {}, {}, {}, {}
        for j, case in enumerate(cases):
            entry = f"cases[{j}]"
            case = _kwargs(entry, case)
            split = dict(gains={}, params={}, settings={}, run={})
            for k, v in case.items():
                if k == "model":
                    try:
                        split["run"]["model"] = ModelOptions.coerce(v)
                    except (TypeError, ValueError) as exc:
                        raise type(exc)(f"{entry}['model']: {exc}") from None
                    runopt["model"] = True
                    continue
                if k == "nsub":
                    split["run"]["nsub"] = integer(f"{entry}['nsub']", v, minimum=1)
                    runopt["nsub"] = True
                    continue
                where = [g for g, ok in (("params", k in _FIELDS),
                                         ("gains", k in ctrl_names),
                                         ("settings", k in ref_names)) if ok]
                if len(where) > 1:
                    raise ValueError(f"{entry}[{k!r}]: the name is both {where[0]} and "
                                     f"{where[1]}")
                if not where:
                    if ctrl_any:
                        where = ["gains"]
                    else:
                        _field_name(entry, k)       # raises, with a suggestion
                group = where[0]
                if group == "params":
                    v = check_field_value(entry, k, v)
                else:
                    v = _values(entry, k, [v], numeric=group != "gains")[0]
                split[group][k] = v
                dict(gains=gains, params=params, settings=settings)[group][k] = True
            self.cases.append(split)
        self._check_names(gains, params, settings)
        if labels is None:
            labels = [str(j) for j in range(len(self.cases))]
        labels = list(labels) if not isinstance(labels, str) else [labels]
        if len(labels) != len(self.cases) or not all(isinstance(s, str) for s in labels):
            raise ValueError(f"labels must be {len(self.cases)} strings (one per case), got "
                             f"{show(labels)}")
        if len(set(labels)) != len(labels):
            raise ValueError(f"labels must be distinct, got {show(labels)}")
        self.labels = labels
        self._names = list(gains) + list(params) + list(settings) + list(runopt)

    @property
    def dims(self):
        return ("case",) + tuple(self._names)

    @property
    def n_runs(self):
        return len(self.cases)

    def run(self, i):
        i = integer("i", i, minimum=0, maximum=len(self.cases) - 1)
        c = self.cases[i]
        inputs = {"case": self.labels[i]}
        ro = c["run"]
        for k in self._names:
            if k == "model":
                inputs[k] = ro.get("model", self.model).tag
            elif k == "nsub":               # NaN: the accuracy budget's substeps
                v = ro.get("nsub", self.nsub)
                inputs[k] = math.nan if v is None else v
            elif k in c["params"]:
                inputs[k] = c["params"][k]
            elif k in c["gains"] or k in c["settings"]:
                inputs[k] = c["gains"].get(k, c["settings"].get(k))
            elif k in _FIELDS:
                inputs[k] = getattr(self.base, k)
            else:
                inputs[k] = self.controller_args.get(k, self.reference_args.get(k, math.nan))
        return Run(i, inputs, dict(c["params"]), dict(c["gains"]), dict(c["settings"]),
                   ro.get("model"), ro.get("nsub"))

    def as_dict(self):
        d = super().as_dict()
        d.update(labels=list(self.labels),
                 cases=[{**c["gains"], **c["params"], **c["settings"],
                         **({"model": c["run"]["model"].as_dict()} if "model" in c["run"]
                            else {}),
                         **({"nsub": c["run"]["nsub"]} if "nsub" in c["run"] else {})}
                        for c in self.cases])
        return d
