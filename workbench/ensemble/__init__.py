"""Ensembles: parameter grids, Monte-Carlo samples and lists of cases, on one machine or a
Dask cluster.

How does a controller do across the spread of a real rig, and where in the gain plane does the
nonlinear loop behave? Make a specification (:mod:`~workbench.ensemble.spec`), run it
(:func:`run_ensemble`), and read a tidy frame with one row per run: its inputs, its metrics
(:mod:`~workbench.ensemble.outputs`), its status. The engines
(:mod:`~workbench.ensemble.engines`) give the same frame bit for bit.

>>> import workbench as wb
>>> from workbench.ensemble import Uniform
>>> mc = wb.MonteCarlo(wb.IncrementalPID.table4, n=4, seed=7, t_end=1.0,
...                    reference=wb.reference.step(0.01),
...                    draws={"C": Uniform.around(0.625, 0.15), "mass": Uniform(0.3, 1.0)})
>>> res = wb.run_ensemble(mc, engine="serial")
>>> res.frame.columns[:4].tolist(), res.frame["status"].tolist()
(['run', 'C', 'mass', 'iae_m_s'], ['ok', 'ok', 'ok', 'ok'])
>>> res.frame.attrs["spec"]["draws"]["mass"]
{'dist': 'uniform', 'lo': 0.3, 'hi': 1.0}

Specification files (TOML)
--------------------------
``workbench sweep spec.toml --out results.csv`` runs a specification written as TOML
(:func:`~workbench.ensemble.config.load_spec`; ``workbench sweep --example`` prints a complete
one, ``workbench/data/sweep_example.toml``)::

    kind = "grid"                 # "grid", "montecarlo" or "cases"
    t_end = 40.0                  # [s]; also Ts [s], nsub, y0 [m], seed
    [params]                      # the base parameters
    preset = "consistent"         # or file = "my_rig.toml"; fields here override
    [controller]
    type = "IncrementalPID"       # a catalogue name ("pid", "rbf", ...), a class or a
    kd = 1e-4                     # preset ("IncrementalPID.table4"); fixed arguments below
    [reference]
    type = "pulse"                # a function of workbench.reference, its settings below
    [grid.gains]                  # kind = "grid": lists of values
    kp = [4.0, 8.0, 16.0]
    ki = [0.0, 1e-5]
    [grid.params]
    mass = [0.3, 0.5, 1.0]        # [kg]
    [outputs]
    bands = [1e-3, 5e-5]          # [m]

A Monte-Carlo has ``n = 1000`` at the top and a ``[draws]`` table, one distribution per field
(``C = {dist = "uniform", lo = 0.53, hi = 0.72}``; ``normal`` takes ``mean, std``,
``lognormal`` ``median, sigma``, both optional ``lo, hi``; ``per = "Fsfmax"`` draws a ratio);
a list of cases has ``[[cases]]`` tables (and optional ``labels``).

A specification names controllers and references from catalogues only
(:mod:`~workbench.ensemble.config`), so running someone else's file runs workbench code only.
``type = "mypkg.factories:make"`` (your own factory) imports that module, which **runs its
code**: it is refused unless the one running the file allows the module by name
(``workbench sweep spec.toml --allow-module mypkg.factories``, or
``load_spec(path, allow_modules=("mypkg.factories",))``); the standard library is never
imported.
"""
from __future__ import annotations

from .distributions import Distribution, LogNormal, Normal, Uniform
from .engines import ENGINES, LOCAL
from .outputs import STATUSES, Outputs
from .results import EnsembleResult, load, save, to_xarray
from .run import run_ensemble
from .spec import Cases, Grid, MonteCarlo, Specification

__all__ = ["Grid", "MonteCarlo", "Cases", "Specification", "Uniform", "Normal", "LogNormal",
           "Distribution", "Outputs", "run_ensemble", "EnsembleResult", "save", "load",
           "to_xarray", "load_spec", "ENGINES", "LOCAL", "STATUSES"]


def __getattr__(name):
    if name == "load_spec":
        from .config import load_spec
        return load_spec
    raise AttributeError(f"module 'workbench.ensemble' has no attribute {name!r}")
