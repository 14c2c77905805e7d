"""The accuracy budget: how many RK4 substeps a sample needs for a position error below a bound.

``simulate(..., accuracy=a)`` (and the ensembles, which use ``accuracy=1e-6`` m by default)
picks the number of substeps per sample ``nsub`` of a rig from an error estimate instead of a
fixed count:

1. **Probe.** From the rest state at mid-stroke the sampled plant is run in open loop for
   :data:`PROBE_S` with the valve fully open one way (or until the slider has moved
   :data:`PROBE_TRAVEL` of the half-stroke), then as long fully open the other way:
   the fastest motion the valve can give (breakaway, sliding at full speed, reversal, the
   pressure transients), which is what a positioning loop does at every large edge.
2. **Step doubling.** The probe runs with ``nsub = k`` and with ``2k``; RK4's error falls as
   h^4, so ``16/15 max|y_k - y_2k|`` estimates the position error [m] of k substeps.
3. **Choice.** The smallest k, from the fewest that keep RK4 stable on the plant's fastest
   mode (:func:`stable_substeps`), whose estimate times :data:`SAFETY` is within the budget,
   searched one substep at a time up to 16 (doubling while a probe leaves the physical
   range), beyond that by the h^4 law from the last estimate. A friction law that needs more
   for its own stability raises it: its advice at the probe's top speed
   (:meth:`FrictionLaw.nsub_advice <workbench.model.friction.FrictionLaw.nsub_advice>`;
   LuGre's bristles, :func:`workbench.model.friction.lugre.lugre_nsub`).

Evidence (``tests/simulate/test_accuracy.py``): over random parameter sets drawn within the
documented ranges and over the ensembles study's spread, a closed-loop run with the chosen
nsub stays within the budget of the same run with ten times as many substeps; on the
consistent preset the probe's estimate at one substep is 5.7e-9 m, and the cascade's 40 s pulse
at one substep differs from the 30-substep run by 1.4e-8 m, a factor 2.4, well inside
:data:`SAFETY`. The budget bounds the integration error, not the run's sensitivity: a run whose
sampled decisions (a hold that engages or not at a sample, a limit cycle, a chaotic loop such as
the paper preset's) can flip on a difference of 1e-12 m has no integration accuracy in that
sense, at any step.

Examples
--------
>>> import workbench as wb
>>> substeps(wb.Plant(), 1e-3, 1e-6), substeps(wb.Plant(), 1e-3, 1e-10)
(1, 5)
"""
from __future__ import annotations

import math
import threading

import numpy as np

from .._checks import number
from ..options import ModelOptions
from ..params import ServoParams

__all__ = ["substeps", "probe_error", "stable_substeps", "law_substeps", "RK4_REACH", "SAFETY",
           "PROBE_S", "PROBE_TRAVEL", "MAX_NSUB", "DEFAULT_ACCURACY", "DEFAULT_NSUB",
           "LAW_V_MAX"]

#: RK4 substeps per 1 ms sample (step 1/3 ms) of the record replays and identification, which
#: fix them; the simulator picks its own from an accuracy budget (:func:`substeps`).
DEFAULT_NSUB = 3
#: Speed [m/s] up to which a friction law's own dynamics (the LuGre bristles) must stay stable
#: in a run that fixes its substeps (:func:`law_substeps`): the full-valve edges of the pulse
#: runs reach about 0.5 m/s, beyond the 0.48 m/s of three substeps.
LAW_V_MAX = 0.65

#: Factor between the probe's error estimate and the budget it must meet [-].
SAFETY = 10.0
#: Length of each half of the probe [s] (at most).
PROBE_S = 0.05
#: The probe's forward half ends before the slider has moved this fraction of the
#: half-stroke [-].
PROBE_TRAVEL = 0.4
#: The most substeps per sample the budget may ask for.
MAX_NSUB = 1000
#: The budget of the ensembles and studies [m]: positioning to 0.05 mm needs about 1e-6 m.
DEFAULT_ACCURACY = 1e-6

#: RK4's reach along the imaginary axis is |h lambda| < 2.83, along the negative real axis
#: 2.79; the substeps keep |h lambda| within this.
RK4_REACH = 2.5
#: Up to this many substeps the search goes one at a time (module notes).
_STEP_BY_ONE = 16

_MEMO: dict = {}
_LOCK = threading.Lock()


def _march(plant, x0, U, Ts, nsub):
    """The open-loop states, or None when the march left the physical range."""
    X = np.zeros((U.size, plant.nx))
    done = plant.kernels.march(np.asarray(x0, dtype=float), U, plant.p, Ts, nsub, X)
    return X if done == U.size else None


def stable_substeps(plant, Ts: float, x0) -> int:
    """The fewest substeps that keep RK4 inside its stability region on the plant's fastest
    mode: ``Ts |lambda|max / nsub <= RK4_REACH``, with |lambda|max the largest eigenvalue
    modulus of the slip-mode Jacobian at x0 with the valve fully open either way, the
    pressure-dependent part scaled up to the supply pressure (the pneumatic resonance grows
    as the square root of the pressure). Below it an RK4 step can blow up while an end stop's
    clamp hides the blow-up from the probe."""
    m, p = plant.model, plant.p
    x = m.as_state(np.asarray(x0, dtype=float))
    lam = 0.0
    for side, u in (("forward", 10.0), ("reverse", 0.0)):
        J = np.asarray(getattr(m, f"jac_{side}")(x, u, 1.0, p))[:, :m.NX]
        if np.all(np.isfinite(J)):
            lam = max(lam, float(np.max(np.abs(np.linalg.eigvals(J)))))
    lam *= math.sqrt(plant.params.Ps / max(min(x0[m.X_PA], x0[m.X_PB]), 1.0))
    return max(1, math.ceil(Ts * lam / RK4_REACH))


def law_substeps(params=None, model=None, v_max: float = LAW_V_MAX, Ts: float = 1e-3) -> int:
    """RK4 substeps per sample of a run that fixes them (the replays' and the studies' runs of
    a model option): :data:`DEFAULT_NSUB`, or as many as the friction law's own dynamics need
    up to the speed `v_max` [m/s] if more (the law's
    :meth:`~workbench.model.friction.FrictionLaw.stable_substeps`; for LuGre's bristles
    :func:`workbench.model.friction.lugre.lugre_nsub`).

    Parameters
    ----------
    params : ServoParams, optional
        The rig (default the consistent preset).
    model : ModelOptions or dict, optional
        The model options (default the base model); its friction law is asked.
    v_max : float
        Speed [m/s] up to which the law's dynamics must stay stable, > 0. Default
        :data:`LAW_V_MAX`.
    Ts : float
        Sample time [s].

    Examples
    --------
    >>> import workbench as wb
    >>> p = wb.ServoParams.consistent()
    >>> law_substeps(p), law_substeps(p, {"friction": "lugre"})
    (3, 5)
    >>> law_substeps(p, {"friction": "lugre"}, v_max=0.3)
    3
    """
    p = ServoParams.coerce(params)
    opts = ModelOptions.coerce(model)
    v_max = number("v_max", v_max, "m/s", positive=True)
    Ts = number("Ts", Ts, "s", positive=True)
    return max(DEFAULT_NSUB, int(opts.law.stable_substeps(p, v_max, Ts)))


def _probe(plant, x0, Ts: float, nsub: int, n: int):
    """(y [m] after each sample of the probe with `n` samples each way, max |v| [m/s]) with
    nsub substeps; (None, inf) when the probe left the physical range."""
    U = np.concatenate([np.full(n, 10.0), np.zeros(n)])
    m = plant.model
    X = _march(plant, x0, U, Ts, nsub)
    if X is None:
        return None, math.inf
    return X[:, m.X_Y].copy(), float(np.max(np.abs(X[:, m.X_V])))


def _probe_length(plant, x0, Ts: float, nsub: int):
    """Samples of the probe's forward half: :data:`PROBE_S`, or fewer if the slider would
    travel more than :data:`PROBE_TRAVEL` of the half-stroke (an end stop's impact is no
    motion a positioning loop makes); None when the march left the physical range."""
    n = max(5, int(round(PROBE_S / Ts)))
    X = _march(plant, x0, np.full(n, 10.0), Ts, nsub)
    if X is None:
        return None
    iy = plant.model.X_Y
    far = np.flatnonzero(np.abs(X[:, iy] - x0[iy]) >= PROBE_TRAVEL * plant.params.y_max)
    return max(2, int(far[0]) + 1) if far.size else n


def probe_error(plant, Ts: float, nsub: int, x0=None) -> tuple:
    """(estimated position error [m] of `nsub` substeps, the probe's top speed [m/s]) by step
    doubling on the probe (module notes); inf when a probe left the physical range."""
    if x0 is None:
        x0 = plant.operating_point(0.0).x
    n = _probe_length(plant, x0, Ts, 2 * nsub)
    if n is None:
        return math.inf, math.inf
    a, _ = _probe(plant, x0, Ts, nsub, n)
    b, vmax = _probe(plant, x0, Ts, 2 * nsub, n)
    if a is None or b is None:
        return math.inf, vmax
    return float(np.max(np.abs(a - b))) * 16.0 / 15.0, vmax


def substeps(plant, Ts: float, accuracy: float, x0=None) -> int:
    """RK4 substeps per sample of `plant` at the sample time Ts [s] for a position error
    within `accuracy` [m] (module notes; memoised per parameter set, model, Ts and budget).

    Parameters
    ----------
    plant : Plant
        The rig (parameters and model options).
    Ts : float
        Sample time [s].
    accuracy : float
        Budget on the position error [m], > 0.
    x0 : array_like, optional
        The probe's start (default: the rest state at mid-stroke).

    Raises
    ------
    ValueError
        If the budget needs more than :data:`MAX_NSUB` substeps (the message says what the
        probe found).
    """
    Ts = number("Ts", Ts, "s", positive=True)
    accuracy = number("accuracy", accuracy, "m", positive=True)
    key = (plant.params, plant.options, Ts, accuracy, None if x0 is None else
           tuple(float(v) for v in x0))
    hit = _MEMO.get(key)
    if hit is not None:
        return hit
    k = _choose(plant, Ts, accuracy, x0)
    with _LOCK:
        if len(_MEMO) > 4096:
            _MEMO.clear()
        _MEMO[key] = k
    return k


def _choose(plant, Ts, accuracy, x0) -> int:
    if x0 is None:
        x0 = plant.operating_point(0.0).x
    k = stable_substeps(plant, Ts, x0)
    if k > MAX_NSUB:
        raise ValueError(f"accuracy = {accuracy:g} m cannot be met with up to {MAX_NSUB} "
                         f"substeps per sample at Ts = {Ts:g} s on this rig: RK4 needs "
                         f"{k} substeps to stay stable on its fastest mode (mass "
                         f"{plant.params.mass:g} kg); use a shorter Ts")
    while True:
        est, vmax = probe_error(plant, Ts, k, x0)
        if SAFETY * est <= accuracy:
            break
        if k >= MAX_NSUB:
            raise ValueError(f"accuracy = {accuracy:g} m cannot be met with up to {MAX_NSUB} "
                             f"substeps per sample at Ts = {Ts:g} s on this rig (the probe's "
                             f"error estimate at nsub = {k} is {est:.3g} m): use a shorter Ts "
                             "or a looser accuracy")
        if not math.isfinite(est):            # too coarse to stay physical: double
            k = min(2 * k, MAX_NSUB)
        elif k < _STEP_BY_ONE:                # the estimate is noisy outside RK4's h^4
            k += 1                            # regime: one substep at a time
        else:                                 # far out: the h^4 law, at least one more
            k = min(MAX_NSUB, max(k + 1, math.ceil(k * (SAFETY * est / accuracy) ** 0.25)))
    if math.isfinite(vmax):                   # what the friction law needs for itself
        k = max(k, int(plant.law.nsub_advice(plant.params, vmax, Ts)))
    return k
