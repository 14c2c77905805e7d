"""Robust tuning across the spread of rigs: each candidate scored on many rigs at once, through
the ensemble engines.

:func:`workbench.design.tune` with ``over=`` (a :class:`~workbench.MonteCarlo` or
:class:`~workbench.Cases` specification: the rigs, the reference, the run length, the sensors,
what each run keeps) scores a candidate by an *ensemble objective*, a function of the frame of
its runs (one row per rig, :mod:`workbench.ensemble.outputs`) to a number, lower is better:

* :func:`share_failing` - the share of the rigs that miss a target flag (default the relative
  targets, ``rel_ok`` of :func:`workbench.design.targets.ensemble_columns`); a failed run
  counts as missing;
* :func:`quantile` - a quantile of a column over the rigs (a failed run counts as +inf),
  :func:`worst` its maximum;
* :func:`default_objective` - the share failing the relative targets, with a small
  continuous tie-breaker (the 90 % quantile of the worst error from the band's delay on, in
  bands): :func:`combined` of the two.

Each differential-evolution generation is **one ensemble**: its candidates x the rigs
(:class:`CandidateRuns`, run by :func:`workbench.run_ensemble` on the engine asked for), so the
engines' parallelism and their future batch paths serve the tuning unchanged. Every candidate
is the controller ``factory(x, params)`` designed on the nominal ``params`` (the first preset of
:func:`~workbench.design.tune`), the same for every rig: the rigs are what it does not know.
Rig j of every candidate uses the specification's own seed for rig j (the same sensor noise),
so candidates are compared on the same draws, and the result is the same, bit for bit, on
every engine.

The spread of the issue (:data:`SPREAD`, :func:`spread`): friction 0.7-1.5 x nominal (the
static level and the viscous slope; the Coulomb level 0.70-0.95 of the static one), mass
0.3-1.5 kg, supply -20..+10 % of its gauge pressure, the valve's discharge coefficient
+/-15 %. :func:`option_cases` gives every model option alone and all on.

Examples
--------
>>> mc = spread(n=4, t_end=14.0)
>>> mc.n_runs, sorted(mc.draws)
(4, ['C', 'Fdf', 'Fsfmax', 'Ps', 'beta', 'mass'])
>>> objective = share_failing("rel_ok")
>>> import pandas as pd
>>> round(objective(pd.DataFrame({"status": ["ok", "ok", "failed"],
...                                "rel_ok": [1.0, 0.0, 1.0]})), 4)     # 2 of 3 miss
0.6667
"""
from __future__ import annotations

import math

import numpy as np

from .._checks import number, show
from ..ensemble.spec import Run, Specification, callable_name
from ..model.accuracy import LAW_V_MAX, law_substeps
from ..params import ServoParams

__all__ = ["SPREAD", "spread", "option_cases", "corner_cases", "sine_cases", "OPTIONS",
           "share_failing", "quantile", "worst", "combined", "default_objective", "CandidateRuns",
           "evaluate", "OUTPUT_BANDS", "LUGRE_V_MAX", "SINE_FRICTIONS"]

_P0 = ServoParams.consistent()
#: The issue's spread: field -> (lo, hi) [SI] (Fdf as a fraction of Fsfmax).
SPREAD = {
    "C": (_P0.C * 0.85, _P0.C * 1.15),
    "Fsfmax": (_P0.Fsfmax * 0.7, _P0.Fsfmax * 1.5),
    "beta": (_P0.beta * 0.7, _P0.beta * 1.5),
    "Fdf": (0.70, 0.95),
    "mass": (0.3, 1.5),
    "Ps": (_P0.Pe + 0.8 * (_P0.Ps - _P0.Pe), _P0.Pe + 1.1 * (_P0.Ps - _P0.Pe)),
}
#: Bands [m] every run of :func:`spread` and :func:`option_cases` keeps: 1 mm, 0.1 mm, 0.05 mm.
OUTPUT_BANDS = (1e-3, 1e-4, 5e-5)


def _outputs(extra=True):
    from ..ensemble import Outputs
    from .targets import ensemble_columns
    return Outputs(bands=OUTPUT_BANDS, extra=ensemble_columns if extra else None)


def _no_controller():
    raise TypeError("this specification is a set of rigs: its controller comes from tune's "
                    "factory")


def spread(controller=None, n: int = 1000, seed: int = 20251, *, base=None,
           t_end: float = 40.0, reference=None, **common):
    """The issue's spread (:data:`SPREAD`) as a Monte-Carlo of `n` rigs (uniform draws), the
    pulse of 40 s by default, each run keeping the bands of :data:`OUTPUT_BANDS` and the
    relative targets (:func:`workbench.design.targets.ensemble_columns`).

    Parameters
    ----------
    controller : callable, optional
        Controller factory (for a plain :func:`~workbench.run_ensemble`); for
        :func:`~workbench.design.tune` it is replaced by the candidates.
    n : int
        Draws. Default 1000.
    seed : int
        Seed of the draws. Default 20251 (the ensembles study's).
    base : ServoParams, optional
        The nominal rig. Default the consistent preset.
    t_end : float
        Run length [s]. Default 40.
    reference : Reference or factory, optional
        Default the pulse.
    **common
        Other :class:`~workbench.ensemble.spec.Specification` arguments (``sensors``,
        ``model``, ``Ts``, ...).
    """
    from ..ensemble import MonteCarlo, Uniform
    draws = {k: Uniform(lo, hi, per="Fsfmax" if k == "Fdf" else None)
             for k, (lo, hi) in SPREAD.items()}
    return MonteCarlo(_no_controller if controller is None else controller, draws, n=n,
                      seed=seed, base=base, t_end=t_end, reference=reference,
                      outputs=common.pop("outputs", _outputs()), **common)


#: Every model option alone and all on (LuGre), by label.
OPTIONS = {
    "spool": dict(spool=True), "wall": dict(heat="wall"), "polytropic": dict(heat="polytropic"),
    "lines": dict(lines=True), "continuous": dict(centre="continuous"),
    "stribeck": dict(friction="stribeck"), "lugre": dict(friction="lugre"),
    "zeroband_stop": dict(friction="zeroband_stop"),
    "all": dict(spool=True, heat="wall", lines=True, centre="continuous", friction="lugre"),
}
#: Speed up to which a friction law's own dynamics (the LuGre bristles) must stay stable
#: [m/s] (the full-valve edges reach about 0.5 m/s): the substeps :func:`option_cases` gives
#: the LuGre cases.
LUGRE_V_MAX = LAW_V_MAX


def _option_case(p, o: dict) -> dict:
    """The case of the model options `o` (a dict): with the substeps its friction law asks
    for up to :data:`LUGRE_V_MAX` when it has fast dynamics of its own
    (:attr:`FrictionLaw.stiff <workbench.model.friction.FrictionLaw.stiff>`, at least the
    replay's :data:`~workbench.model.plant.DEFAULT_NSUB`), else left to the accuracy budget."""
    from ..options import ModelOptions
    case = {"model": o}
    if ModelOptions(**o).law.stiff:
        case["nsub"] = law_substeps(p, o, LUGRE_V_MAX)
    return case


def option_cases(controller=None, labels=None, *, base=None, t_end: float = 40.0,
                 reference=None, include_base: bool = True, **common):
    """The model options alone and all on (:data:`OPTIONS`) as :class:`~workbench.Cases`, a
    friction law with fast dynamics of its own (the LuGre law) with the substeps it advises up
    to :data:`LUGRE_V_MAX` (:func:`_option_case`); `labels` picks some (default all, and the base
    model first with `include_base`)."""
    from ..ensemble import Cases
    p = ServoParams.coerce(base)
    labels = list(OPTIONS) if labels is None else list(labels)
    for lab in labels:
        if lab not in OPTIONS:
            raise ValueError(f"labels must be among {', '.join(OPTIONS)}, got {show(lab)}")
    cases, names = ([{}], ["base"]) if include_base else ([], [])
    for lab in labels:
        cases.append(_option_case(p, OPTIONS[lab]))
        names.append(lab)
    return Cases(_no_controller if controller is None else controller, cases, labels=names,
                 base=p, t_end=t_end, reference=reference,
                 outputs=common.pop("outputs", _outputs()), **common)


def corner_cases(controller=None, *, base=None, t_end: float = 40.0, options=None, **common):
    """The corners of the spread and the model options as one :class:`~workbench.Cases`: the
    robust tuning's rigs (cheaper than a Monte-Carlo and harder: each corner at its end).

    The nominal rig; friction 0.7x and 1.5x (the static level, the Coulomb level and the
    viscous slope together); mass 0.3 and 1.5 kg; supply -20 % and +10 % of its gauge
    pressure; C -15 % and +15 %; then each model option of `options` (default spool,
    lines, stribeck, zeroband_stop, lugre and all on). The 40 s pulse by default (its four
    edges: a hunting that starts at a later edge is seen).
    """
    from ..ensemble import Cases
    p = ServoParams.coerce(base)
    opts = ("spool", "lines", "stribeck", "zeroband_stop", "lugre", "all") if options is None \
        else tuple(options)
    gauge = p.Ps - p.Pe
    cases = [{}]
    labels = ["nominal"]
    for k in (0.7, 1.5):
        cases.append(dict(Fsfmax=k * p.Fsfmax, Fdf=k * p.Fdf, beta=k * p.beta))
        labels.append(f"friction {k:g}x")
    for m in (0.3, 1.5):
        cases.append(dict(mass=m))
        labels.append(f"mass {m:g} kg")
    for f in (0.8, 1.1):
        cases.append(dict(Ps=p.Pe + f * gauge))
        labels.append(f"supply {100 * (f - 1):+.0f} %")
    for f in (0.85, 1.15):
        cases.append(dict(C=f * p.C))
        labels.append(f"C {100 * (f - 1):+.0f} %")
    for lab in opts:
        if lab not in OPTIONS:
            raise ValueError(f"options must be among {', '.join(OPTIONS)}, got {show(lab)}")
        cases.append(_option_case(p, OPTIONS[lab]))
        labels.append(lab)
    return Cases(_no_controller if controller is None else controller, cases, labels=labels,
                 base=p, t_end=t_end, outputs=common.pop("outputs", _outputs()), **common)


#: The friction factors of :func:`sine_cases` (the issue's: nominal and 30 % more).
SINE_FRICTIONS = (1.0, 1.3)


def sine_cases(controller=None, *, base=None, frictions=SINE_FRICTIONS,
               t_end: float = 8 * math.pi + 0.1, **common):
    """The Table 6 sine up to the end of its second period on the nominal rig and with the
    friction scaled by each of `frictions` (default 1 and 1.3, the issue's), each run keeping
    the sine target (:func:`workbench.design.targets.sine_columns`); its objective is
    ``share_failing("sine_ok")``."""
    from .. import reference
    from ..ensemble import Cases, Outputs
    from .targets import sine_columns
    p = ServoParams.coerce(base)
    cases = [{} if k == 1.0 else dict(Fsfmax=k * p.Fsfmax, Fdf=k * p.Fdf, beta=k * p.beta)
             for k in frictions]
    return Cases(_no_controller if controller is None else controller, cases,
                 labels=[f"sine, friction {k:g}x" for k in frictions], base=p,
                 reference=reference.sine(), t_end=t_end,
                 outputs=common.pop("outputs", Outputs(extra=sine_columns)), **common)


# ------------------------------------------------------------------------------ objectives
class _Objective:
    """A named ensemble objective (picklable)."""

    def __init__(self, name, fn, args):
        self.name, self.fn, self.args = name, fn, args

    def __call__(self, frame) -> float:
        return float(self.fn(frame, *self.args))

    def __repr__(self):
        return f"{self.name}({', '.join(map(repr, self.args))})"


def _need(frame, column):
    if column not in frame.columns:
        raise ValueError(f"the ensemble objective needs the column {column!r}, which the runs "
                         f"do not keep (give the specification outputs with it, e.g. "
                         f"spread(...) or Outputs(extra=ensemble_columns)); columns: "
                         f"{', '.join(map(str, frame.columns[:12]))}, ...")


def _share_failing(frame, column):
    _need(frame, column)
    ok = (frame["status"] == "ok") & (frame[column] == 1.0)
    return 1.0 - float(ok.mean()) if len(frame) else math.nan


def _values(frame, column):
    _need(frame, column)
    v = frame[column].to_numpy(dtype=float).copy()
    v[(frame["status"] != "ok").to_numpy() | np.isnan(v)] = math.inf
    return v


def _quantile(frame, column, q):
    v = _values(frame, column)
    return float(np.quantile(v, q, method="higher")) if v.size else math.nan


def share_failing(column: str = "rel_ok"):
    """Objective: the share [0, 1] of the rigs whose flag `column` is not 1 (failed runs
    count as failing)."""
    return _Objective("share_failing", _share_failing, (str(column),))


def quantile(column: str, q: float = 0.95):
    """Objective: the `q` quantile of `column` over the rigs (the 'higher' sample: a worst
    case among the best q of them; a failed run or a NaN counts as +inf)."""
    q = number("q", q, "-", lo=0.0, hi=1.0)
    return _Objective("quantile", _quantile, (str(column), q))


def worst(column: str):
    """Objective: the largest value of `column` over the rigs (+inf if a run failed)."""
    return _Objective("quantile", _quantile, (str(column), 1.0))


def _combined(frame, terms):
    total = 0.0
    for w, obj in terms:
        v = obj(frame)
        total += w * (v if math.isfinite(v) else 1e6)
    return total


def combined(*terms):
    """Objective: a weighted sum of objectives, ``combined((w1, obj1), (w2, obj2), ...)`` (an
    infinite term counts as 1e6)."""
    for t in terms:
        if not (isinstance(t, tuple) and len(t) == 2 and callable(t[1])):
            raise TypeError(f"combined takes (weight, objective) pairs, got {show(t)}")
    return _Objective("combined", _combined, (tuple((float(w), o) for w, o in terms),))


def _default(frame):
    from .targets import RELATIVE_TARGETS
    share = _share_failing(frame, "rel_ok")
    q = _quantile(frame, "rel_max_abs_error_after_m", 0.9) / RELATIVE_TARGETS["band"]
    return share + 1e-3 * min(q, 1e3)


def default_objective():
    """Objective: the share failing the relative targets (``rel_ok``) plus 1e-3 x the 90 %
    quantile of the worst error from each edge's band delay on, in bands of 0.05 mm (capped
    at 1e3): a tie-breaker that never outweighs one rig in a thousand."""
    return _Objective("default_objective", lambda f: _default(f), ())


# ------------------------------------------------------------------------------ candidates
class CandidateRuns(Specification):
    """The runs of a batch of candidates on the rigs of a specification: run
    ``i = c n_rigs + j`` is candidate c on rig j (its changes, model, substeps, reference and
    its seed for the sensor noise).

    Parameters
    ----------
    over : Specification
        The rigs.
    factory : callable
        ``factory(x, params) -> controller``.
    X : array_like
        The candidates, one row each.
    params : ServoParams
        The design model every candidate is made for.
    """

    kind = "candidates"

    def __init__(self, over, factory, X, params):
        if not isinstance(over, Specification):
            raise TypeError(f"over must be a MonteCarlo, Cases or Grid, got "
                            f"{type(over).__name__}")
        self.over = over
        self.factory = factory
        self.X = np.atleast_2d(np.asarray(X, dtype=float))
        self.params = ServoParams.coerce(params)
        self.n_rigs = over.n_runs
        for k in ("controller_args", "reference", "reference_args", "base", "t_end", "Ts",
                  "nsub", "accuracy", "model", "y0", "sensors", "seed", "outputs"):
            setattr(self, k, getattr(over, k))
        self.controller = factory

    @property
    def n_runs(self):
        return self.X.shape[0] * self.n_rigs

    @property
    def dims(self):
        return ("candidate",) + tuple(self.over.dims)

    def run(self, i):
        c, j = divmod(int(i), self.n_rigs)
        rig = self.over.run(j)
        return Run(int(i), {"candidate": c, **rig.inputs}, rig.params, {"candidate": c},
                   rig.settings, rig.model, rig.nsub)

    def rig(self, run: Run) -> Run:
        return self.over.run(run.index % self.n_rigs)

    def seed_sequence(self, i):
        return self.over.seed_sequence(int(i) % self.n_rigs)

    def make_params(self, run):
        return self.over.make_params(run)

    def make_controller(self, run):
        return self.factory(self.X[run.gains["candidate"]], self.params)

    def make_reference(self, run):
        return self.over.make_reference(self.rig(run))

    def as_dict(self):
        return dict(kind=self.kind, n_runs=self.n_runs, n_candidates=int(self.X.shape[0]),
                    factory=callable_name(self.factory), over=self.over.as_dict())


def evaluate(over, factory, X, params, objective, *, engine="local", workers=None,
             scheduler=None, info=None) -> list:
    """The ensemble objective of every candidate (rows of X) on the rigs of `over`: one
    :func:`~workbench.run_ensemble` of candidates x rigs; the costs in the rows' order (the
    engine's description is put into the dict `info` when given)."""
    from ..ensemble import run_ensemble
    spec = CandidateRuns(over, factory, X, params)
    res = run_ensemble(spec, engine=engine, workers=workers, scheduler=scheduler,
                       progress=False)
    if info is not None:
        info.update(res.engine)
    frame = res.frame
    n = spec.n_rigs
    return [float(objective(frame.iloc[c * n:(c + 1) * n])) for c in range(spec.X.shape[0])]
