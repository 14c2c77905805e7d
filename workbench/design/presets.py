"""The tuned presets: what :func:`workbench.design.tune` found, with the command that made it.

``PositionalPID.tuned()``, ``ForceCascade.tuned()`` and ``ForceCascade.adaptive()`` (and
``ADRC.design()`` once tuned) read :data:`TUNED`, which is loaded from
``workbench/data/tuned.json``. That file is written by::

    python -m workbench.design.presets              # every structure (the robust ones take
                                                    # 10-20 minutes each on 2 cores)
    python -m workbench.design.presets force_cascade

which runs :func:`tune` with the settings of :data:`STRUCTURES` (search box, objective,
generations, population, seed; consistent preset, 22 s of the pulse, ideal sensor, margin
constraint GM >= 6 dB, PM >= 45 deg at y0 = -90, 0, +90 mm) on the default local engine (the
result does not depend on it) and stores the parameters with the run's report (evaluations,
simulations, wall time, cost, margins; and, in files written since tune reports them, the
simulate calls and the engine). Nothing in the file is typed by hand.

The designs that learn their friction are tuned **robustly** (``over=``,
:mod:`workbench.design.robust`): every candidate, designed on the nominal consistent preset,
runs the corners of the spread and the model options (:func:`~workbench.design.robust.
corner_cases`: 15 rigs, the 40 s pulse each) and the Table 6 sine (nominal and friction
1.3x, :func:`~workbench.design.robust.sine_cases`), and is scored by the share of them missing
the relative targets (:func:`~workbench.design.robust.default_objective`) and the sine's
1 mm, under the same margin constraint::

    python -m workbench.design.presets cascade_adaptive

Examples
--------
>>> sorted(TUNED)
['cascade_adaptive', 'force_cascade', 'positional_pid']
>>> TUNED["positional_pid"]["command"]
'python -m workbench.design.presets positional_pid'
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

__all__ = ["TUNED", "STRUCTURES", "pid_factory", "cascade_factory", "cascade_adaptive_factory",
           "adrc_factory", "run", "PATH"]

#: Where the tuned values live.
PATH = Path(__file__).resolve().parent.parent / "data" / "tuned.json"


def pid_factory(x, params=None):
    """PositionalPID from x = [log10 Kp [V/m], log10 Ki [V/(m s)], log10 Kd [V s/m],
    log10 Tf [s], b [-]], clamping anti-windup."""
    from ..controllers.positional_pid import PositionalPID
    return PositionalPID(**_pid_params(x))


def cascade_factory(x, params=None):
    """ForceCascade from x = [log10 Kp [N/m], log10 Kd [N s/m], log10 Kf [V/N],
    log10 (Ki + 1) [N/(m s)]], compensators designed on `params`."""
    from ..controllers.force_cascade import ForceCascade
    return ForceCascade(**_cascade_params(x), params=params)


def cascade_adaptive_factory(x, params=None):
    """``ForceCascade.adaptive`` from x = [log10 Kp [N/m], log10 Kd [N s/m], log10 Kf [V/N],
    log10 omega_o [rad/s], log10 Kd_track [N s/m], log10 Kf_track [V/N]], designed on
    `params`."""
    from ..controllers.force_cascade import ForceCascade
    return ForceCascade.adaptive(params, **_cascade_adaptive_params(x))


def adrc_factory(x, params=None):
    """ADRC from x = [log10 omega_c, log10 omega_o, log10 omega_f [rad/s], zeta [-],
    zeta_track [-]], designed on `params`."""
    from ..controllers.adrc import ADRC
    return ADRC(params=params, **_adrc_params(x))


def _cascade_adaptive_params(x):
    return dict(kp=10 ** x[0], kd=10 ** x[1], kf=10 ** x[2], omega_o=10 ** x[3],
                kd_track=10 ** x[4], kf_track=10 ** x[5])


def _adrc_params(x):
    return dict(omega_c=10 ** x[0], omega_o=10 ** x[1], omega_f=10 ** x[2], zeta=float(x[3]),
                zeta_track=float(x[4]))


def _pid_params(x):
    return dict(kp=10 ** x[0], ki=10 ** x[1], kd=10 ** x[2], tf=10 ** x[3], b=float(x[4]))


def _cascade_params(x):
    return dict(kp=10 ** x[0], kd=10 ** x[1], kf=10 ** x[2], ki=10 ** x[3] - 1.0)


def _cases(sine: bool):
    """The tuning runs: 22 s of the pulse (start, one up and one down edge) with the fine
    positioning penalty (w_fine = 1000 s: each 0.01 mm left beyond 0.05 mm from 1 s after an
    edge costs 0.01 m s), and, with `sine`, the Table 6 sine up to the end of its second
    period with the penalty on a tracking error beyond 1 mm there."""
    from functools import partial

    from .. import reference
    from .tune import pulse_objective, sine_objective

    out = [(reference.pulse(), 22.0, partial(pulse_objective, w_fine=1000.0))]
    if sine:
        out.append((reference.sine(), 8 * math.pi + 0.1, partial(sine_objective, weight=100.0)))
    return out


#: Name -> (factory, decode x -> keyword parameters, search box, runs, DE settings). The PID
#: is tuned with the sine in its objective: on the pulse alone the search finds gains that miss
#: the sine's 1 mm (a known over-fit of a pulse-only objective).
STRUCTURES = {
    "positional_pid": dict(factory=pid_factory, decode=_pid_params,
                           bounds=[(1.0, 3.7), (0.0, 3.5), (-1.0, 1.7), (-3.3, -1.5), (0.3, 1.0)],
                           sine=True, maxiter=25, popsize=10, seed=1),
    "force_cascade": dict(factory=cascade_factory, decode=_cascade_params,
                          bounds=[(3.3, 4.8), (1.0, 2.7), (-1.5, 0.0), (0.0, 5.0)],
                          sine=False, maxiter=20, popsize=10, seed=1),
    # robust: over the corners of the spread and the model options (module notes)
    "cascade_adaptive": dict(factory=cascade_adaptive_factory, decode=_cascade_adaptive_params,
                             bounds=[(3.7, 4.5), (1.7, 2.6), (-1.0, 0.0), (2.2, 3.0),
                                     (1.3, 2.3), (-0.5, 0.5)],
                             over="corners+sine", maxiter=12, popsize=5, seed=1),
    "adrc": dict(factory=adrc_factory, decode=_adrc_params,
                 bounds=[(1.3, 2.2), (2.2, 3.0), (1.3, 2.3), (0.7, 2.5), (0.3, 2.0)],
                 over="corners+sine", maxiter=12, popsize=5, seed=1),
}


def run(name: str, progress=None) -> dict:
    """Tune the structure `name` of :data:`STRUCTURES`; returns its entry for the file."""
    from .tune import tune

    s = STRUCTURES[name]
    if s.get("over") == "corners+sine":
        res = tune(s["factory"], s["bounds"], over=_robust_rigs(),
                   objective=_robust_objectives(), seed=s["seed"], maxiter=s["maxiter"],
                   popsize=s["popsize"], progress=progress)
    else:
        res = tune(s["factory"], s["bounds"], cases=_cases(s["sine"]), seed=s["seed"],
                   maxiter=s["maxiter"], popsize=s["popsize"], progress=progress)
    rep = res.report()
    return dict(params={k: float(v) for k, v in s["decode"](res.x).items()},
                command=f"python -m workbench.design.presets {name}", report=rep,
                summary=res.summary())


def _robust_rigs():
    """The robust tuning's rigs: the corners of the spread and the model options on the 40 s
    pulse, and the Table 6 sine nominal and with friction 1.3x."""
    from .robust import corner_cases, sine_cases
    return [corner_cases(), sine_cases()]


def _robust_objectives():
    """Their objectives: the share missing the relative targets (with its tie-breaker), and
    the share missing the sine's 1 mm plus its worst error [m] (a tie-breaker)."""
    from .robust import combined, default_objective, share_failing, worst
    return [default_objective(),
            combined((1.0, share_failing("sine_ok")), (1.0, worst("sine_max_abs_error_p2_m")))]


def _load() -> dict:
    if not PATH.exists():
        return {}
    return json.loads(PATH.read_text())


#: The tuned values by structure name: ``params`` (keyword arguments of the controller),
#: ``command`` and ``report`` (:meth:`TuneResult.report`).
TUNED = _load()


def main(argv=None) -> int:
    from .._io import atomic_write_text

    names = list(argv if argv is not None else sys.argv[1:]) or list(STRUCTURES)
    unknown = [n for n in names if n not in STRUCTURES]
    if unknown:
        print(f"error: unknown structure {unknown[0]!r}; choose from {', '.join(STRUCTURES)}",
              file=sys.stderr)
        return 2
    data = _load()
    for name in names:
        entry = run(name, progress=lambda k, J: print(f"{name}: generation {k}, best {J:.6g}",
                                                      flush=True))
        print(f"{name}: {entry['params']}\n  {entry.pop('summary')}", flush=True)
        data[name] = entry
        atomic_write_text(PATH, json.dumps(data, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
