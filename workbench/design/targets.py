"""Design targets that separate the controller from the physics: the rig's own valve limit.

An edge of the reference cannot be faster than the valve lets the slider travel. How fast that
is depends on the rig (mass, supply, friction, valve, the model's options) and on the state
the edge starts from, so a fixed rise-time target (the design benchmark's 0.4 s,
:data:`workbench.design.benchmark.TARGETS`) fails on a heavy rig or a low supply whatever the
controller does. :func:`valve_limit` computes the limit of an edge for any
:class:`~workbench.ServoParams` and :class:`~workbench.ModelOptions`, and
:func:`edge_targets` states the design targets against it (:data:`RELATIVE_TARGETS`).

The limit
---------
The valve is held fully open towards the new level from the edge on (the most flow into the
filling chamber and out of the venting one the valve can give), from the **most favourable
admissible rest state** at the old level: v = 0, the slider stuck
(``|A (Pa - Pb)|`` below the friction law's static level, :func:`static_level`), and the
chamber pressures as low as a controller can bring them while the slider stays stuck. The
travel's 10-90 % rise time and its 90 % arrival time (from the edge to the 90 % level, linearly
interpolated like :func:`workbench.metrics.rise_time`) are the limit.

Why the rest state matters (and why the old estimate, the travel from the balanced rest at
508.7 kPa in both chambers, 0.3976 s on the nominal consistent preset, was beaten by the
designs' 0.391-0.395 s): the fastest travel is the one with the least gas to push out of the
venting chamber. After a travel and a hold the designs sit at other pressures than the
balanced rest: the cascade and the positional PID pre-load the slider towards the next edge
(``Pa - Pb`` = +58..64 kPa, just under breakaway), the sliding mode and the LQR have the
chamber that expanded in the last travel still below the rest pressure (440-444 kPa). From
each design's own state at the edge the full-open travel reproduces its rise time to 0.1 ms:
they are valve-limited, from a better start. The start of the clock (the edge sample, the
command acting from it) and the 10 % point (crossings interpolated) are the same in both.

Which rest states are admissible: while the slider stays stuck the volumes are fixed and the
only thing that changes the chambers is the valve's mass flow. Write ``H = wa Pa + wb Pb`` with
``wa, wb`` the chamber volumes at the old level (plus the line volumes with the ``lines``
option): with the gas at the wall temperature, ``H / (R T)`` is the gas mass in the two
chambers, and ``dH/dt`` has the sign of the valve's total mass flow ``qa + qb``. On the segment
of constant ``H`` inside the stick band the total flow is ``>= 0`` for **every** valve command
below a floor ``H* = P* (wa + wb)`` (filling from the supply outweighs venting to the exhaust
once the chambers are low enough), so ``H >= H*`` is invariant: no command sequence that keeps
the slider stuck takes the chambers from the balanced rest (``H`` above the floor) below it.
:func:`admissible_floor` finds ``P*`` (451.5 kPa on the nominal consistent preset at -90 mm)
by bisection on the minimum of ``qa + qb`` over the segment and over the commands; the limit is
the fastest full-open travel from the floor segment, with the pressure force towards the new
level at its static level (a few points of the segment are tried; lower ``H`` is faster and a
pre-load towards the edge shortens the breakaway).

So the limit is a bound for every edge that starts from a rest reached without motion from
the balanced rest, against any command sequence after the edge that keeps the valve between
fully open and fully closed: the test suite checks it against random and bang-bang command
sequences (before the edge with the slider stuck, and after it) and against every design.
What it does not bound, measured: (1) motion before the edge can leave the chambers below the
floor (a fast travel expands one chamber while the valve vents it): random command histories
that end at rest undercut the 90 % arrival time by up to 1.3 % (and a deliberate pump-down
through the pneumatic spring could go much lower: with both chambers near the exhaust
pressure the nominal travel rises in 0.21 s); (2) the 10-90 % rise time alone can be shortened
by a stop just short of the 10 % level (which lets the venting chamber empty first), by 0.8 %
on the nominal rig. The designs do neither; the 90 % arrival time is the robust measure.

Model options: the valve states of ``spool`` start at the full-open command (a relaxation
that can only make the limit faster), the chamber temperatures of ``heat="wall"`` at the wall
temperature, the lines at their chambers' pressures, a friction law's own states carrying
the pressure force (its ``held_states``: the LuGre bristles deflected); a law with fast
dynamics of its own (LuGre's bristles) runs with the substeps its ``stable_substeps`` advises
(:mod:`workbench.model.friction`).

Relative targets (:data:`RELATIVE_TARGETS`, :func:`edge_targets`)
------------------------------------------------------------------
For each edge of a piecewise-constant reference, with ``L`` the valve limit of the commanded
edge (from rest at the previous level to the new one): 10-90 % rise <= 1.1 x L's rise;
within +/-0.05 mm of the target and staying there from ``max(1.0 s, L's arrival + 0.5 s)``
after the edge; overshoot <= 1 mm; no end-stop contact. For the Table 6 sine: max |e| <= 1 mm
over the second period. :func:`ensemble_columns` gives the same per run as columns for
:class:`workbench.ensemble.Outputs` (``extra=``), so the ensembles report both target sets.

Examples
--------
>>> import workbench as wb
>>> lim = valve_limit(wb.ServoParams.consistent(), y_from=-0.09, y_to=0.09)
>>> round(lim.rise_time, 4), round(lim.arrival_time, 4)                  # [s]
(0.381, 0.4387)
>>> round(lim.floor_pressure / 1e3, 1)                                   # [kPa]
451.5
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .._checks import number
from ..model.accuracy import law_substeps
from ..model.friction import get_law
from ..model.valve import U_CENTRE, U_MAX, U_MIN
from ..options import ModelOptions
from ..params import ServoParams

__all__ = ["ValveLimit", "valve_limit", "admissible_floor", "static_level", "rest_state",
           "travel", "RELATIVE_TARGETS", "edge_targets", "relative_targets", "sine_target",
           "ensemble_columns", "ENSEMBLE_COLUMNS", "sine_columns", "SINE_WINDOW"]

#: The relative design targets: rise <= rise_factor x the valve limit's rise; within `band`
#: [m] and staying from max(within [s], the limit's arrival + after_arrival [s]) after each
#: edge; overshoot [m]; sine max |e| over the second period [m].
RELATIVE_TARGETS = dict(rise_factor=1.1, band=5e-5, within=1.0, after_arrival=0.5,
                        overshoot=1e-3, sine=1e-3)
#: The sine's second period [s] (omega = 0.5 rad/s), the window of the sine target.
SINE_WINDOW = (4.0 * math.pi, 8.0 * math.pi)

#: Commands at which the valve's total flow is checked [V]: the ends, a grid, and the centre
#: region finely (where only the gap leaks flow, and the paper's model swaps them at 5 V).
_COMMANDS = np.unique(np.concatenate([np.linspace(U_MIN, U_MAX, 21),
                                      U_CENTRE + np.linspace(-0.1, 0.1, 41)]))
#: Points of the constant-H segment inside the stick band at which the flow is checked.
_N_SEGMENT = 9
#: The segment is taken this close to the static level (strictly inside: still stuck) [-].
_INSIDE = 1.0 - 1e-6
#: Fractions of the static level (towards the new level) tried for the fastest travel.
_PRELOADS = (1.0, 0.5, 0.0)
#: Travel length tried first [s], doubled up to _T_MAX while the 90 % level is not reached.
_T_FIRST, _T_MAX = 1.0, 16.0
#: Speed up to which a friction law's own dynamics (the LuGre bristles) must stay stable in a
#: travel [m/s].
_V_LUGRE = 1.5


def static_level(params=None, model=None) -> float:
    """The static friction level [N] of the model's friction law: the pressure force at which
    a slider at rest breaks away, the parameter its law names (:attr:`FrictionLaw.static
    <workbench.model.friction.FrictionLaw.static>`: ``Fsfmax`` for Eq. 22 and its ``F_stop``
    variant, ``Fs`` for the Stribeck and LuGre laws).

    Examples
    --------
    >>> import workbench as wb
    >>> static_level(wb.ServoParams.consistent()), static_level(None, {"friction": "stribeck"})
    (31.891, 31.891)
    """
    p = ServoParams.coerce(params)
    return float(getattr(p, ModelOptions.coerce(model).law.static))


def _plant(params, model):
    from ..model.plant import Plant
    return Plant(params, model)


def rest_state(params=None, model=None, y: float = 0.0, pa: float = 5e5, pb: float = 5e5,
               u: float = U_CENTRE) -> np.ndarray:
    """The full state of the model at rest at y [m] with the chamber pressures pa, pb [Pa]
    under the held command u [V]: the states a model option adds at their rest values for
    those pressures (lines at their chamber's pressure, temperatures at the wall, the spool at
    u, the friction law's own states carrying the pressure force: the LuGre bristles).

    Examples
    --------
    >>> rest_state(None, {"lines": True}, -0.09, 4.5e5, 5.1e5).tolist()
    [-0.09, 0.0, 450000.0, 510000.0, 450000.0, 510000.0, 0.0, 0.0]
    """
    p = ServoParams.coerce(params)
    opts = ModelOptions.coerce(model)
    y, pa, pb, u = (number("y", y, "m"), number("pa", pa, "Pa", positive=True),
                    number("pb", pb, "Pa", positive=True), number("u", u, "V"))
    if opts.is_base:
        return np.array([y, 0.0, pa, pb])
    return np.array(_rest(_model(opts), p, p.vector(), y, pa, pb, u))


@functools.lru_cache(maxsize=64)
def _model(opts: ModelOptions):
    """The generated model module of the options."""
    from ..model.variants import module
    return module(opts)


def _rest(m, p, pv, y, pa, pb, u):
    """:func:`rest_state` on a generated model module `m` and parameter vector `pv` (a
    tuple)."""
    xa = m.rest_state(y, pa, u, pv)
    xb = m.rest_state(y, pb, u, pv)
    out = []
    for i, n in enumerate(m.STATE_NAMES):
        if n in ("Pb", "Plb", "Tb", "qb"):          # chamber B's side
            out.append(float(xb[i]))
        else:
            out.append(float(xa[i]))
    k = m.FRICTION_STATE
    if k >= 0:              # the law's own states carry Fp at rest (LuGre: the bristles)
        held = get_law(m.FRICTION).held_states(p, p.A * (pa - pb))
        out[k:k + len(held)] = [float(h) for h in held]
    return tuple(out)


def _weights(p: ServoParams, opts: ModelOptions, y: float):
    """(wa, wb): the gas volumes [m^3] of each side at y (chamber, plus the line with
    ``lines``): H = wa Pa + wb Pb is R T times the gas mass at the wall temperature."""
    va = p.Va0 + p.A * (0.5 * p.stroke + y)
    vb = p.Vb0 + p.A * (0.5 * p.stroke - y)
    if opts.lines:
        vl = math.pi * p.line_diameter ** 2 * p.line_length / 4.0
        va, vb = va + vl, vb + vl
    return va, vb


def _segment(p, wa, wb, P, dmax, n):
    """(pa, pb) arrays on H = P (wa + wb) with Pa - Pb in [-dmax, dmax], inside [Pe, Ps]."""
    d = np.linspace(-dmax, dmax, n)
    pb = (P * (wa + wb) - wa * d) / (wa + wb)
    pa = pb + d
    ok = (pa >= p.Pe) & (pb >= p.Pe) & (pa <= p.Ps) & (pb <= p.Ps)
    return pa[ok], pb[ok]


def _min_flow(m, pv, p, opts, y, pas, pbs) -> float:
    """The least total valve mass flow qa + qb [kg/s] over the points and the commands."""
    lo = math.inf
    base = opts.is_base
    for pa, pb in zip(pas, pbs):
        for u in _COMMANDS:
            x = (y, 0.0, pa, pb) if base else _rest(m, p, pv, y, pa, pb, u)
            q = m.flows_forward(x, u, pv) if u >= U_CENTRE else m.flows_reverse(x, u, pv)
            lo = min(lo, q[0] + q[1])
    return lo


@functools.lru_cache(maxsize=1024)
def _floor(p: ServoParams, opts: ModelOptions, y: float) -> float:
    from ..model.operating import operating_point

    m = _model(opts)
    pv = p.vector()
    wa, wb = _weights(p, opts, y)
    dmax = _INSIDE * static_level(p, opts) / p.A
    op = operating_point(p, y, model=opts)
    hi = float(op.x[2])                       # the balanced rest (equal pressures)
    lo = p.Pe + dmax

    def g(P):
        pa, pb = _segment(p, wa, wb, P, dmax, _N_SEGMENT)
        return _min_flow(m, pv, p, opts, y, pa, pb) if pa.size else math.inf
    if g(hi) >= 0.0:
        return hi
    if lo >= hi or g(lo) < 0.0:
        return min(lo, hi)
    for _ in range(40):                       # to ~1e-12 of the range
        mid = 0.5 * (lo + hi)
        if g(mid) >= 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1.0:                     # [Pa]
            break
    return lo


def admissible_floor(params=None, model=None, y: float = -0.09) -> float:
    """The floor P* [Pa] of the admissible rest states at y [m]: the mass-weighted chamber
    pressure ``(wa Pa + wb Pb) / (wa + wb)`` below which no command sequence that keeps the
    slider stuck takes the chambers from the balanced rest (module notes). It is the rest
    pressure itself when no command lowers the chambers' gas at rest.

    Examples
    --------
    >>> import workbench as wb
    >>> round(admissible_floor(wb.ServoParams.consistent(), y=-0.09) / 1e3, 1)   # [kPa]
    451.5
    """
    p = ServoParams.coerce(params)
    opts = ModelOptions.coerce(model).check_params(p)
    y = number("y", y, "m")
    if not abs(y) < p.y_max:
        raise ValueError(f"y must be inside the stroke (-{p.y_max:g}, {p.y_max:g}) m, got {y}")
    return _floor(p, opts, y)


def _nsub(p, opts, nsub):
    if nsub is not None:
        return nsub
    # the friction law's own dynamics (LuGre's bristles) up to the travel's speeds
    return law_substeps(p, opts, _V_LUGRE)


def travel(params=None, model=None, x0=None, y_to: float = 0.09, *, Ts: float = 1e-3,
           nsub: int | None = None, keep: bool = False):
    """The full-open travel from the state x0 towards y_to [m]: (rise time [s], 90 % arrival
    time [s], result or None). The valve is fully open towards y_to from t = 0; the run is
    lengthened (1 s, 2 s, ... 16 s) until it reaches 90 % of the way; times are inf if it
    never does. The overtravel past y_to (to the end stop) is cut off before the rise time is
    read, as a controller would stop there.

    Examples
    --------
    >>> import workbench as wb
    >>> op = wb.operating_point(wb.ServoParams.consistent(), -0.09)
    >>> [round(t, 4) for t in travel(None, None, op.x, 0.09)[:2]]   # from the balanced rest
    [0.3976, 0.4788]
    """
    from .. import _metrics_compiled as _K
    from .. import metrics
    from ..controllers.openloop import OpenLoop
    from ..simulate import simulate

    p = ServoParams.coerce(params)
    opts = ModelOptions.coerce(model)
    plant = _plant(p, opts)
    x0 = plant.check_state(x0)
    y_to = number("y_to", y_to, "m")
    y0 = float(x0[0])
    if y_to == y0:
        raise ValueError(f"y_to must differ from the start position {y0:g} m")
    up = y_to > y0
    t_end = _T_FIRST
    while True:
        res = simulate(plant, OpenLoop(U_MAX if up else U_MIN), y_to, t_end, x0=x0, Ts=Ts,
                       nsub=_nsub(p, opts, nsub))
        y = np.minimum(res.y, y_to) if up else np.maximum(res.y, y_to)
        rise = metrics.rise_time(res.t, y, y_to, y0)
        if not math.isnan(rise) or t_end >= _T_MAX:
            break
        t_end *= 2.0
    if math.isnan(rise):
        return math.inf, math.inf, (res if keep else None)
    arrival = _K._progress_crossing(np.asarray(res.t, dtype=float), np.asarray(y, dtype=float),
                                    y0, y_to - y0, 0.9)
    return float(rise), float(arrival), (res if keep else None)


@dataclass(frozen=True)
class ValveLimit:
    """The valve limit of an edge (:func:`valve_limit`).

    Attributes
    ----------
    rise_time : float
        10-90 % rise time of the fastest full-open travel [s].
    arrival_time : float
        Time from the edge to 90 % of the way [s].
    y_from, y_to : float
        The edge [m].
    floor_pressure : float
        The admissible floor P* [Pa] (:func:`admissible_floor`); nan when the start state was
        given.
    static_force : float
        The friction law's static level [N].
    x0_rise, x0_arrival : tuple
        The start states of the two fastest travels [SI].
    """

    rise_time: float
    arrival_time: float
    y_from: float
    y_to: float
    floor_pressure: float
    static_force: float
    x0_rise: tuple
    x0_arrival: tuple

    def as_dict(self) -> dict:
        return dict(rise_time=self.rise_time, arrival_time=self.arrival_time,
                    y_from=self.y_from, y_to=self.y_to, floor_pressure=self.floor_pressure,
                    static_force=self.static_force, x0_rise=list(self.x0_rise),
                    x0_arrival=list(self.x0_arrival))


@functools.lru_cache(maxsize=4096)
def _limit(p: ServoParams, opts: ModelOptions, y_from: float, y_to: float, Ts: float,
           nsub) -> ValveLimit:
    up = y_to > y_from
    P = _floor(p, opts, y_from)
    fs = static_level(p, opts)
    wa, wb = _weights(p, opts, y_from)
    best_r, best_a = (math.inf, None), (math.inf, None)
    u_open = U_MAX if up else U_MIN
    for frac in _PRELOADS:
        d = (1.0 if up else -1.0) * frac * _INSIDE * fs / p.A
        pb = (P * (wa + wb) - wa * d) / (wa + wb)
        pa = pb + d
        x0 = rest_state(p, opts, y_from, pa, pb, u_open)
        rise, arrival, _ = travel(p, opts, x0, y_to, Ts=Ts, nsub=nsub)
        if rise < best_r[0]:
            best_r = (rise, x0)
        if arrival < best_a[0]:
            best_a = (arrival, x0)
    x0r = best_r[1] if best_r[1] is not None else x0
    x0a = best_a[1] if best_a[1] is not None else x0
    return ValveLimit(best_r[0], best_a[0], y_from, y_to, P, fs, tuple(map(float, x0r)),
                      tuple(map(float, x0a)))


def valve_limit(params=None, model=None, y_from: float = -0.09, y_to: float = 0.09, *,
                state=None, Ts: float = 1e-3, nsub: int | None = None) -> ValveLimit:
    """The valve limit of an edge from rest at `y_from` to `y_to` (module notes): the 10-90 %
    rise time and the 90 % arrival time of the fastest full-open travel from an admissible
    rest state.

    Parameters
    ----------
    params : ServoParams, optional
        The rig. Default: the consistent preset.
    model : ModelOptions or dict, optional
        Its model options. Default: the paper's model.
    y_from, y_to : float
        The edge [m], inside the stroke, different.
    state : array_like, optional
        A given start state (e.g. where a controller was at the edge): then the limit is the
        full-open travel from it (``floor_pressure`` nan). A pair (pa, pb) [Pa] is taken as the
        rest at `y_from` with those pressures.
    Ts : float
        Sample time of the travel's run [s].
    nsub : int, optional
        RK4 substeps (default: the simulator's, or what the LuGre law needs).

    Returns
    -------
    ValveLimit
        Computed once per (params, model, edge, Ts, nsub) in a process (cached).

    Examples
    --------
    >>> import workbench as wb
    >>> p = wb.ServoParams.consistent()
    >>> lim = valve_limit(p.replace(C=0.85 * p.C))         # a valve with 15 % less flow
    >>> round(lim.rise_time, 4), round(lim.arrival_time, 4)                 # [s]
    (0.4463, 0.512)
    >>> round(valve_limit(p, state=(5.388e5, 4.805e5)).rise_time, 4)  # the cascade's edge
    0.3926
    >>> valve_limit(p, y_from=0.05, y_to=0.05)
    Traceback (most recent call last):
    ...
    ValueError: y_to must differ from y_from = 0.05 m
    """
    p = ServoParams.coerce(params)
    opts = ModelOptions.coerce(model).check_params(p)
    y_from, y_to = number("y_from", y_from, "m"), number("y_to", y_to, "m")
    for name, v in (("y_from", y_from), ("y_to", y_to)):
        if not abs(v) < p.y_max:
            raise ValueError(f"{name} must be inside the stroke (-{p.y_max:g}, {p.y_max:g}) m, "
                             f"got {v}")
    if y_to == y_from:
        raise ValueError(f"y_to must differ from y_from = {y_from:g} m")
    Ts = number("Ts", Ts, "s", positive=True)
    if nsub is not None:
        from .._checks import integer
        nsub = integer("nsub", nsub, minimum=1)
    if state is None:
        return _limit(p, opts, y_from, y_to, Ts, nsub)
    st = np.asarray(state, dtype=float)
    if st.shape == (2,):
        st = rest_state(p, opts, y_from, st[0], st[1], U_MAX if y_to > y_from else U_MIN)
    rise, arrival, _ = travel(p, opts, st, y_to, Ts=Ts, nsub=nsub)
    return ValveLimit(rise, arrival, float(st[0]), y_to, math.nan, static_level(p, opts),
                      tuple(map(float, st)), tuple(map(float, st)))


# ------------------------------------------------------------------------------ targets
def _targets(targets):
    if targets is None:
        return dict(RELATIVE_TARGETS)
    if not isinstance(targets, dict):
        raise TypeError(f"targets must be a dict like RELATIVE_TARGETS, got "
                        f"{type(targets).__name__}")
    unknown = sorted(set(targets) - set(RELATIVE_TARGETS))
    if unknown:
        raise TypeError(f"unknown target(s) {', '.join(unknown)}; the targets are "
                        f"{', '.join(RELATIVE_TARGETS)}")
    out = dict(RELATIVE_TARGETS, **targets)
    for k, v in out.items():
        number(f"targets[{k!r}]", v, positive=True)
    return out


def _run_model(res, params, model):
    p = ServoParams(**res.meta["params"]) if params is None else ServoParams.coerce(params)
    if model is None:
        model = res.meta.get("model")
    return p, ModelOptions.coerce(model)


def edge_targets(res, params=None, model=None, *, targets=None) -> list:
    """The relative targets of every edge of a pulse-like run (module notes).

    Parameters
    ----------
    res : SimulationResult
        A run with a piecewise-constant reference.
    params, model : optional
        The rig and its model options (default: the run's own, from ``res.meta``).
    targets : dict, optional
        Replacements for :data:`RELATIVE_TARGETS`.

    Returns
    -------
    list of dict
        One per edge: ``t_edge``, ``r_from``, ``r`` [m]; ``rise_time``, ``rise_limit``,
        ``rise_ratio`` [s, s, -]; ``arrival_limit``, ``within`` (the delay from which the band
        must hold) [s]; ``settle`` (into the band for good) [s], ``max_abs_error_after`` (from
        ``within`` on) [m]; ``overshoot`` [m], ``endstop_time`` [s]; and the flags ``rise_ok``,
        ``band_ok``, ``overshoot_ok``, ``endstop_ok``, ``ok``.
    """
    from .. import metrics

    T = _targets(targets)
    p, opts = _run_model(res, params, model)
    band = T["band"]
    lab = metrics.band_label(band)
    rows = metrics.edge_metrics(res, bands=(band,), within=T["within"])
    edges = metrics.find_edges(res.r)
    bounds = dict(zip(edges.tolist(), edges[1:].tolist() + [res.t.size]))
    ts = float(res.meta.get("Ts", 1e-3))
    out = []
    for row in rows:
        k = int(np.searchsorted(res.t, row["t_edge"] - 1e-9 * max(1.0, row["t_edge"])))
        stop = bounds.get(k, res.t.size)
        r_from, r_to = float(res.r[k - 1]), float(row["r"])
        lim = valve_limit(p, opts, r_from, r_to, Ts=ts)
        within = max(T["within"], lim.arrival_time + T["after_arrival"])
        seg_t = res.t[k:stop]
        after = seg_t >= row["t_edge"] + within - 1e-9 * max(1.0, row["t_edge"])
        e_seg = np.abs(res.r[k:stop] - res.y[k:stop])
        e_after = float(np.max(e_seg[after])) if np.any(after) else math.nan
        rise = row["rise_time"]
        ratio = rise / lim.rise_time if math.isfinite(lim.rise_time) else math.nan
        d = dict(t_edge=row["t_edge"], r_from=r_from, r=r_to, rise_time=rise,
                 rise_limit=lim.rise_time, rise_ratio=ratio, arrival_limit=lim.arrival_time,
                 within=within, settle=row[f"settle_{lab}"], max_abs_error_after=e_after,
                 overshoot=row["overshoot"], endstop_time=row["endstop_time"])
        d["rise_ok"] = bool(ratio <= T["rise_factor"]) if not math.isnan(rise) else False
        d["band_ok"] = bool(row[f"settle_{lab}"] <= within)
        d["overshoot_ok"] = bool(row["overshoot"] <= T["overshoot"])
        d["endstop_ok"] = bool(row["endstop_time"] == 0.0)
        d["ok"] = d["rise_ok"] and d["band_ok"] and d["overshoot_ok"] and d["endstop_ok"]
        out.append(d)
    return out


def sine_target(res, *, targets=None, window=None) -> dict:
    """The sine target of a Table 6 sine run: ``max_abs_error_p2`` [m] over the second period
    (default window ``[4 pi, 8 pi]`` s) and ``sine_ok`` (<= 1 mm)."""
    T = _targets(targets)
    w = SINE_WINDOW if window is None else window
    sel = (res.t >= w[0]) & (res.t <= w[1])
    if not np.any(sel):
        raise ValueError(f"the run ends at {res.t[-1]:g} s, before the window {tuple(w)} s")
    err = float(np.max(np.abs(res.e[sel])))
    return dict(max_abs_error_p2=err, sine_ok=bool(err <= T["sine"]))


def relative_targets(res, params=None, model=None, *, targets=None) -> dict:
    """The relative targets of a pulse-like run, summarised: the worst edge of each and
    whether every edge meets it (``rise_ok``, ``band_ok``, ``overshoot_ok``, ``endstop_ok``,
    ``ok``), with ``rise_ratio`` (worst rise / its limit), ``within`` (the longest delay) [s],
    ``max_abs_error_after`` [m] and ``edges``."""
    rows = edge_targets(res, params, model, targets=targets)
    out = dict(edges=len(rows))
    for k in ("rise_ok", "band_ok", "overshoot_ok", "endstop_ok", "ok"):
        out[k] = bool(rows) and all(r[k] for r in rows)
    for k in ("rise_ratio", "within", "max_abs_error_after", "overshoot", "arrival_limit",
              "rise_limit"):
        vals = [r[k] for r in rows]
        out[k] = (math.inf if any(math.isnan(v) for v in vals) else max(vals)) if vals \
            else math.nan
    return out


#: The columns of :func:`ensemble_columns` (flags as 1.0 / 0.0).
ENSEMBLE_COLUMNS = ("rel_rise_ratio", "rel_within_s", "rel_max_abs_error_after_m",
                    "valve_rise_s", "valve_arrival_s", "rel_rise_ok", "rel_band_ok",
                    "rel_overshoot_ok", "rel_endstop_ok", "rel_ok")


def ensemble_columns(res) -> dict:
    """The relative targets of one ensemble run as numbers, for
    ``Outputs(extra=ensemble_columns)``: the run's own parameters and model (from its
    record) give its valve limit, so every draw is judged against its own rig."""
    s = relative_targets(res)
    return dict(rel_rise_ratio=s["rise_ratio"], rel_within_s=s["within"],
                rel_max_abs_error_after_m=s["max_abs_error_after"],
                valve_rise_s=s["rise_limit"], valve_arrival_s=s["arrival_limit"],
                rel_rise_ok=float(s["rise_ok"]), rel_band_ok=float(s["band_ok"]),
                rel_overshoot_ok=float(s["overshoot_ok"]),
                rel_endstop_ok=float(s["endstop_ok"]), rel_ok=float(s["ok"]))


def sine_columns(res) -> dict:
    """The sine target of one ensemble run as numbers, for ``Outputs(extra=sine_columns)``:
    ``sine_max_abs_error_p2_m`` [m] and ``sine_ok`` (1.0 / 0.0) (:func:`sine_target`)."""
    s = sine_target(res)
    return dict(sine_max_abs_error_p2_m=s["max_abs_error_p2"], sine_ok=float(s["sine_ok"]))
