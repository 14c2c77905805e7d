"""The discrete loops of the sampled plant under the incremental PID.

**The incremental PID** (Eq. 38; :func:`pid_tf`, :func:`pid_ss`) in unit feedback with the ZOH
plant (:func:`loop_transfer`): transfer functions, closed loop, margins (:func:`margins`),
stable gain range, root locus. :func:`pid_ss` is the PID's own linear part
(:meth:`workbench.IncrementalPID.linear_part`) with the error as its input.

The loop of *any* controller with a linear part (the incremental PID among them), the
frozen-gain analysis :func:`~workbench.linear.controller_loop.loop_analysis`, is
:mod:`workbench.linear.controller_loop` (its names are still importable from here).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import ServoParams
from ._common import _check_Ts, _gains
from .response import _omega_grid, margins_from_response

__all__ = ["pid_tf", "discretize", "PID_STATE_NAMES", "pid_ss", "loop_transfer", "loop_frd",
           "frequency_response",
           "closed_loop", "closed_loop_poles", "max_pole_magnitude", "gm_cell", "gm_phrase",
           "LoopMargins", "margins", "stable_kp_range", "kp_locus"]

#: The names that moved to :mod:`workbench.linear.controller_loop` (issue 23), still
#: importable from here (:func:`__getattr__`).
_MOVED = ("GM_MIN_DB", "PM_MIN_DEG", "Y0_DEFAULT", "plant_with_force", "MarginCheck",
          "LoopAnalysis", "loop_analysis")


def __getattr__(name):
    """The names of ``_MOVED``, from :mod:`workbench.linear.controller_loop`."""
    if name in _MOVED:
        from . import controller_loop
        return getattr(controller_loop, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def pid_tf(pid, Ts: float = 1e-3):
    """The incremental PID of Eq. 38 as a discrete transfer function e -> u.

    ``C(z) = (Kp (1 - z^-1) + Ki + Kd (1 - z^-1)^2) / (1 - z^-1)``
    ``= ((Kp + Ki + Kd) z^2 - (Kp + 2 Kd) z + Kd) / (z^2 - z)``.

    Parameters
    ----------
    pid : IncrementalPID or (kp, ki, kd)
        Gains [V/m].
    Ts : float
        Sample time [s].

    Returns
    -------
    control.TransferFunction
        Discrete, input ``e`` [m], output ``u`` [V].

    .. warning:: Its pole at z = 1 is exact, but a loop built from it in polynomial form
       (``pid_tf(...) * control.sample_system(structure(lin).tf, Ts)``, or ``control.tf`` of
       :func:`loop_transfer`) is the polynomial path of :func:`loop_transfer`'s warning:
       its margins and root locus are noise that depends on the machine. Analyse the loop
       with :func:`margins` / :func:`loop_frd` and :func:`closed_loop_poles`.

    Examples
    --------
    >>> import workbench as wb
    >>> C = pid_tf(wb.IncrementalPID.table4())
    >>> C.num[0][0].tolist(), C.den[0][0].tolist(), C.dt
    ([8.00011, -8.0002, 0.0001], [1.0, -1.0, 0.0], 0.001)
    """
    import control as ct

    kp, ki, kd = _gains(pid)
    Ts = _check_Ts(Ts)
    return ct.tf([kp + ki + kd, -(kp + 2.0 * kd), kd], [1.0, -1.0, 0.0], Ts,
                 inputs="e", outputs="u", name="pid")


def discretize(lin, Ts: float = 1e-3):
    """Zero-order-hold discretization of a linear plant (``control.sample_system``).

    Parameters
    ----------
    lin : control.StateSpace
        Continuous model from :func:`linearize`.
    Ts : float
        Sample time [s].

    Returns
    -------
    control.StateSpace
        Discrete plant u(k) [V] -> y(k) [m], same signal names; ``side``, ``op`` and
        ``servo_params`` copied.

    Examples
    --------
    >>> import workbench as wb
    >>> from workbench.linear import linearize
    >>> Gz = discretize(linearize(wb.ServoParams.consistent(), 0.0), 1e-3)
    >>> Gz.dt, Gz.side
    (0.001, 'forward')
    """
    import control as ct

    Ts = _check_Ts(Ts)
    if not getattr(lin, "isctime", lambda: False)():
        raise ValueError(f"lin must be a continuous-time system, got dt = {lin.dt}")
    Gz = ct.sample_system(lin, Ts, "zoh")
    for attr in ("side", "op", "servo_params"):
        if hasattr(lin, attr):
            setattr(Gz, attr, getattr(lin, attr))
    return Gz


#: State names of the PID realization inside :func:`loop_transfer` (see :func:`pid_ss`).
PID_STATE_NAMES = ("pid_sum_e", "pid_sum_e_prev")


def pid_ss(pid, Ts: float = 1e-3):
    """The incremental PID of Eq. 38 as a discrete state space e -> u, realized explicitly.

    ``C(z)`` of :func:`pid_tf` in the controllable canonical form (the PID's linear part,
    :meth:`workbench.IncrementalPID.linear_part`, with e = -y as its input), with
    ``b0, b1, b2 = Kp + Ki + Kd, -(Kp + 2 Kd), Kd``::

        sum_e(k+1)      = sum_e(k) + e(k)          sum_e(k)      = e(0) + ... + e(k-1)  [m]
        sum_e_prev(k+1) = sum_e(k)                 sum_e_prev(k) = e(0) + ... + e(k-2)  [m]
        u(k) = (b0 + b1) sum_e(k) + b2 sum_e_prev(k) + b0 e(k)                          [V]

    (the command u is a deviation from the value it had before the first error sample).
    Written out rather than left to ``control.ss(pid_tf(...))``, whose realization depends on
    whether slycot is installed, so that every loop of this package is the same system,
    bit for bit, on every installation.

    Parameters
    ----------
    pid : IncrementalPID or (kp, ki, kd)
        Gains [V/m].
    Ts : float
        Sample time [s].

    Returns
    -------
    control.StateSpace
        Discrete, input ``e`` [m], output ``u`` [V], states :data:`PID_STATE_NAMES` [m].

    Examples
    --------
    >>> import control as ct, numpy as np, workbench as wb
    >>> C = pid_ss(wb.IncrementalPID.table4())
    >>> C.state_labels, C.input_labels, C.output_labels
    (['pid_sum_e', 'pid_sum_e_prev'], ['e'], ['u'])

    The same C(z) as :func:`pid_tf` (to 1e-10: near z = 1 both forms lose ~1e-12):

    >>> w = np.logspace(-2, 3, 7)                                   # [rad/s]
    >>> Cw = ct.frequency_response(C, w).complex
    >>> Tw = ct.frequency_response(pid_tf(wb.IncrementalPID.table4()), w).complex
    >>> bool(np.allclose(Cw, Tw, rtol=1e-10, atol=0))
    True
    """
    import control as ct

    from ..controllers.pid import IncrementalPID

    Ts = _check_Ts(Ts)
    Ac, Bc, Cc, Dc = IncrementalPID(*_gains(pid)).linear_part(Ts)
    # the linear part's input is m = [y, F] at r = 0 (e = -y): the error column, negated
    # (0 - x keeps +0.0 where the part has 0.0)
    return ct.ss(Ac, 0.0 - Bc[:, :1], Cc[None, :], 0.0 - Dc[None, :1], Ts,
                 inputs="e", outputs="u", states=list(PID_STATE_NAMES), name="pid")


def loop_transfer(lin, pid, Ts: float = 1e-3):
    """Loop transfer L(z) = G(z) C(z) as a state space, e [m] -> y [m].

    The PID (:func:`pid_ss`) in series with the zero-order-hold plant (:func:`discretize`).
    What python-control computes on this system *in state space* is right: poles
    (eigenvalues), ``control.feedback``, ``control.frequency_response`` (to 3e-13; ~4e-5 at
    the gain crossover if slycot is installed, whose ``tb05ad`` then does the evaluation) and
    the Bode and Nyquist data built from it.

    .. warning:: **Do not call** ``control.margin`` **or** ``control.stability_margins`` **on
       it** (nor on ``control.tf`` of it; ``control.root_locus_map`` has the same problem).
       For a state space python-control first converts the loop to a transfer function,
       and no transfer function in double precision represents this loop: it has three
       poles within 3.5e-5 of z = 1 (the plant integrator and the PID's, exactly at 1, and
       the slow pressure pole, z = 0.999965 at Ts = 1 ms). Rounding the coefficients of the
       denominator to double precision, even exactly, moves these three roots by more than
       1e-5, one of them out of the unit circle, while the gain crossover is at |z - 1| =
       w_gc Ts = 1.7e-4. ``stability_margins`` warns that it falls back to its ``'frd'``
       method ("chance of numerical inaccuracy"), but it samples that same polynomial form
       and finds crossings in the noise: what it returns for the Table 4 loop at mid-stroke
       (consistent preset) depends on the last bits of the polynomial, and so on the BLAS
       kernel the CPU selects, on slycot and on any change in the last bits of the
       matrices (on some machines the gain margin comes out near 0 dB, on others the phase
       margin near 0 deg); ``root_locus_map`` puts the largest closed-loop pole inside or
       outside the unit circle depending on the machine. The right values are 54.0 dB,
       89.7 deg and a largest pole of 0.9999987. No other
       realization helps: the loss is in the polynomial form. ``control.minreal`` removes
       a mode only at tolerances that change the loop, and then gets some cases right by
       chance. Use :func:`margins`, or python-control's own ``control.margin`` /
       ``control.stability_margins`` on :func:`loop_frd`, the frequency response computed
       from this state space (both give the right margins), and
       :func:`closed_loop_poles` / :func:`kp_locus` for the poles.

    Parameters
    ----------
    lin : control.StateSpace
        Continuous model from :func:`linearize` (discretized here with a ZOH at `Ts`).
    pid : IncrementalPID or (kp, ki, kd)
        Controller gains [V/m].
    Ts : float
        Sample time [s].

    Returns
    -------
    control.StateSpace
        Discrete loop named ``loop_<plant name>``; input ``e`` [m] (the tracking error
        r - y), output ``y`` [m]; 6 states: ``pid_sum_e``, ``pid_sum_e_prev`` [m]
        (:func:`pid_ss`), then the plant's ``y`` [m], ``v`` [m/s], ``Pa``, ``Pb`` [Pa]
        (deviations from the rest point). ``side``, ``op`` and ``servo_params`` are copied
        from `lin`, and ``pid`` holds the gains (kp, ki, kd) [V/m].

    Examples
    --------
    >>> import workbench as wb
    >>> from workbench.linear import linearize
    >>> L = loop_transfer(linearize(wb.ServoParams.consistent(), 0.0), (8, 1e-5, 1e-4))
    >>> L.name, L.input_labels, L.output_labels, L.dt
    ('loop_servo_forward_y0=+0um', ['e'], ['y'], 0.001)
    >>> L.state_labels
    ['pid_sum_e', 'pid_sum_e_prev', 'y', 'v', 'Pa', 'Pb']
    """
    import control as ct

    Gz = discretize(lin, Ts)
    C = pid_ss(pid, Ts)
    L = ct.series(C, Gz)            # states [controller, plant]: python-control's order
    name = getattr(lin, "name", None) or "plant"
    L = ct.ss(L.A, L.B, L.C, L.D, L.dt, inputs=["e"], outputs=["y"],
              states=list(PID_STATE_NAMES) + list(Gz.state_labels), name=f"loop_{name}")
    for attr in ("side", "op", "servo_params"):
        if hasattr(lin, attr):
            setattr(L, attr, getattr(lin, attr))
    L.pid = _gains(pid)
    return L


def _check_omega(omega, Ts):
    omega = _omega_grid(Ts) if omega is None else np.asarray(omega, dtype=float)
    if (omega.ndim != 1 or omega.size < 10 or not np.all(np.isfinite(omega))
            or np.any(omega <= 0) or np.any(omega >= math.pi / Ts)):
        raise ValueError(f"omega must be >= 10 frequencies in (0, pi/Ts) = (0, {math.pi / Ts:g})"
                         f" rad/s, got {omega.size} value(s)"
                         + (f" in [{omega.min():g}, {omega.max():g}]" if omega.size else ""))
    return np.sort(omega)


def frequency_response(sys, omega) -> np.ndarray:
    """The complex frequency response of a SISO state space at the frequencies `omega`
    [rad/s]: ``C (sI - A)^-1 B + D`` at ``s = j w`` (continuous, ``sys.dt == 0``) or at
    ``z = exp(j w dt)`` (discrete), by LU solves of the state space.

    The formula of python-control's own evaluation without slycot, bit for bit. (With slycot
    installed python-control evaluates by slycot's tb05ad, which is ~4e-5 relative off on
    the Table 4 loop at the gain crossover; this direct solve is within 3e-13 of a 40-digit
    evaluation there, 1e-10 at 1e-4 rad/s.) It needs no transfer function, so it keeps the
    digits that form loses near z = 1 (:func:`loop_transfer`) and works for any model of
    :func:`workbench.linearize` (every model option).

    Parameters
    ----------
    sys : control.StateSpace
        A single-input single-output system, continuous or discrete (``dt > 0``).
    omega : array_like
        Angular frequencies [rad/s] (1-D); for a discrete system below its Nyquist
        frequency pi/dt to be meaningful.

    Returns
    -------
    numpy.ndarray
        The complex response, one value per frequency, in the system's output unit per input
        unit (the plant u -> y: [m/V]).

    Examples
    --------
    >>> import numpy as np, workbench as wb
    >>> lin = wb.linearize(wb.ServoParams.consistent(), 0.0)
    >>> H = frequency_response(lin, [1.0, 10.0])
    >>> [round(float(abs(h)) * 1e3, 3) for h in H]                     # [mm/V]
    [21.486, 2.16]
    >>> [round(float(np.degrees(np.angle(h))), 1) for h in H]          # [deg]
    [-90.4, -94.3]
    """
    if not all(hasattr(sys, m) for m in ("A", "B", "C", "D")):
        raise TypeError(f"sys must be a state space (control.StateSpace), got "
                        f"{type(sys).__name__}")
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    if B.shape[1] != 1 or C.shape[0] != 1:
        raise ValueError(f"sys must have one input and one output, got {B.shape[1]} and "
                         f"{C.shape[0]}")
    omega = np.asarray(omega, dtype=float)
    if omega.ndim != 1 or not np.all(np.isfinite(omega)):
        raise ValueError(f"omega must be a 1-D array of finite frequencies [rad/s], got shape "
                         f"{omega.shape}")
    dt = getattr(sys, "dt", 0)
    if dt is True or (dt is not None and dt < 0):
        raise ValueError(f"sys must be continuous (dt = 0) or have a sample time dt > 0 s, "
                         f"got dt = {dt!r}")
    z = 1j * omega if not dt else np.exp(1j * omega * dt)
    M = z[:, None, None] * np.eye(A.shape[0])[None, :, :] - A[None, :, :]
    x = np.linalg.solve(M, np.broadcast_to(B, (z.size,) + B.shape))
    return (C[None, :, :] @ x)[:, 0, 0] + D[0, 0]


def loop_frd(lin, pid, Ts: float = 1e-3, omega=None):
    """The frequency response of :func:`loop_transfer`, as a python-control FRD.

    Computed from the state space (``C (zI - A)^-1 B`` at ``z = exp(j w Ts)``), so it keeps
    the digits that the transfer-function form loses near z = 1 (see :func:`loop_transfer`).
    python-control's own ``control.margin`` and ``control.stability_margins`` give the right
    margins on it; :func:`margins` is exactly that.

    Parameters
    ----------
    lin : control.StateSpace
        Continuous model from :func:`linearize`.
    pid : IncrementalPID or (kp, ki, kd)
        Controller gains [V/m].
    Ts : float
        Sample time [s].
    omega : array_like, optional
        Frequency grid [rad/s], at least 10 points below the Nyquist frequency pi/Ts.
        Default: 4000 points, log-spaced from 1e-4 rad/s. The margins are interpolated on
        it: the grid must resolve the crossovers.

    Returns
    -------
    control.FrequencyResponseData
        L(e^{j w Ts}) [-], input ``e`` [m], output ``y`` [m], ``dt = Ts``, named
        ``loop_<plant name>``.

    Examples
    --------
    >>> import control as ct, workbench as wb
    >>> from workbench.linear import linearize
    >>> lin, pid = linearize(wb.ServoParams.consistent(), 0.0), wb.IncrementalPID.table4()
    >>> gm, pm, w_pc, w_gc = ct.margin(loop_frd(lin, pid))
    >>> round(20 * float(np.log10(gm)), 1), round(float(pm), 1)     # [dB], [deg]
    (54.0, 89.7)
    >>> round(float(w_pc), 2), round(float(w_gc), 4)                 # [rad/s]
    (107.88, 0.1718)
    """
    import control as ct

    Ts = _check_Ts(Ts)
    omega = _check_omega(omega, Ts)
    L = loop_transfer(lin, pid, Ts)
    return ct.FRD(frequency_response(L, omega), omega, Ts, inputs=L.input_labels,
                  outputs=L.output_labels, name=L.name)


def closed_loop(lin, pid, Ts: float = 1e-3):
    """Closed loop r -> y (deviations from the rest point) with unit feedback.

    The timing is that of :func:`workbench.simulate`: y(k) is sampled and u(k) applied at the
    same instant and held for Ts.

    .. warning:: ``control.step_info(T)`` **raises** ``IndexError`` on this system (and on
       ``control.feedback(loop_transfer(...), 1)``), and ``control.step_response(T)`` stops
       at 5 s. For a discrete system python-control picks the default horizon from the
       poles but caps it at 5000 samples (5 s at Ts = 1 ms), and its estimate counts every
       real pole below z = 1 as an "integrator" (it tests ``p.real - 1 < sqrt(eps)``), so
       the slow closed-loop poles are ignored anyway. The Table 4 loop has a dominant time
       constant of 5.8 s: within 5 s the step reaches 58 % of its final value, never the
       90 % of the rise time, and ``step_info`` indexes an empty array. Nothing is wrong
       with the system (its DC gain is exactly 1): give the horizon, e.g.
       ``control.step_info(T, timepts=200.0)`` [s] (200 s also holds the +0.65 % overshoot
       of the integral action at 95 s), or apply ``step_info`` to a response you simulated
       (:func:`linear_step`, :func:`workbench.simulate`), with ``timepts=t`` and
       ``final_output`` set to the step height.

    Parameters
    ----------
    lin : control.StateSpace
        Continuous model from :func:`linearize`.
    pid : IncrementalPID or (kp, ki, kd)
        Controller gains [V/m].
    Ts : float
        Sample time [s].

    Returns
    -------
    control.StateSpace
        Discrete, input ``r`` [m], output ``y`` [m], the states of :func:`loop_transfer`,
        named ``closed_<plant name>``.

    Examples
    --------
    >>> import control as ct, workbench as wb
    >>> from workbench.linear import linearize
    >>> T = closed_loop(linearize(wb.ServoParams.consistent(), 0.0), (8, 1e-5, 1e-4))
    >>> round(float(ct.dcgain(T)), 6)
    1.0
    >>> T.input_labels, T.output_labels
    (['r'], ['y'])
    >>> info = ct.step_info(T, timepts=200.0)       # not ct.step_info(T): see the warning
    >>> round(info["RiseTime"], 2), round(info["SettlingTime"], 1), round(info["Overshoot"], 2)
    (12.61, 21.7, 0.65)
    """
    import control as ct

    L = loop_transfer(lin, pid, Ts)
    T = ct.feedback(L, 1)
    T = ct.ss(T.A, T.B, T.C, T.D, T.dt, inputs=["r"], outputs=["y"],
              states=list(L.state_labels), name="closed" + L.name[len("loop"):])
    for attr in ("side", "op", "servo_params", "pid"):
        if hasattr(L, attr):
            setattr(T, attr, getattr(L, attr))
    return T


def closed_loop_poles(lin, pid, Ts: float = 1e-3) -> np.ndarray:
    """Closed-loop poles (z-plane, eigenvalues of the state-space loop), by magnitude.

    Parameters
    ----------
    lin : control.StateSpace
        Continuous model from :func:`linearize`.
    pid : IncrementalPID or (kp, ki, kd)
        Controller gains [V/m].
    Ts : float
        Sample time [s].

    Returns
    -------
    ndarray of complex
        Poles [-], largest magnitude last.

    Examples
    --------
    >>> import workbench as wb
    >>> from workbench.linear import linearize
    >>> z = closed_loop_poles(linearize(wb.ServoParams.consistent(), 0.0), (8, 1e-5, 1e-4))
    >>> bool(abs(z[-1]) < 1)
    True
    """
    z = np.linalg.eigvals(np.asarray(closed_loop(lin, pid, Ts).A))
    return z[np.argsort(np.abs(z), kind="stable")]


def max_pole_magnitude(lin, pid, Ts: float = 1e-3) -> float:
    """Largest closed-loop pole magnitude [-]; the loop is stable iff it is < 1.

    Examples
    --------
    >>> import workbench as wb
    >>> from workbench.linear import linearize
    >>> rho = max_pole_magnitude(linearize(wb.ServoParams.consistent(), 0.0), (8, 1e-5, 1e-4))
    >>> 0.999 < rho < 1
    True
    """
    return float(np.abs(closed_loop_poles(lin, pid, Ts)).max())


def gm_cell(gm_db: float, digits: int = 1) -> str:
    """A gain margin [dB] for a table cell: ``9.1``, ``inf`` (no phase crossover), ``none``
    (nan), and a negative one labelled ``-100.1 (lower)``: a lower gain margin, the loop
    tolerates a gain *decrease* by that much (it is conditionally stable: a gain reduced by
    more destabilises it), not a loop already unstable.

    Examples
    --------
    >>> gm_cell(9.14), gm_cell(-100.116), gm_cell(float("inf"))
    ('9.1', '-100.1 (lower)', 'inf')
    """
    if math.isnan(gm_db):
        return "none"
    if math.isinf(gm_db):
        return "inf" if gm_db > 0 else "-inf (lower)"
    return f"{gm_db:.{digits}f}" + (" (lower)" if gm_db < 0 else "")


def gm_phrase(gm_db: float, w_pc: float | None = None, digits: int = 1) -> str:
    """A gain margin [dB] (at the phase crossover `w_pc` [rad/s]) in words, a negative one
    as the lower gain margin it is.

    Examples
    --------
    >>> gm_phrase(54.04, 107.9)
    'gain margin 54.0 dB at 107.9 rad/s'
    >>> gm_phrase(-100.12, 0.1378)
    'lower gain margin -100.1 dB at 0.1 rad/s (tolerates a gain decrease of 100.1 dB)'
    """
    at = "" if w_pc is None or not math.isfinite(w_pc) else f" at {w_pc:.1f} rad/s"
    if math.isnan(gm_db):
        return "no gain margin (none found)"
    if math.isinf(gm_db):
        return "gain margin infinite (no phase crossover)"
    if gm_db < 0:
        return (f"lower gain margin {gm_db:.{digits}f} dB{at} (tolerates a gain decrease of "
                f"{-gm_db:.{digits}f} dB)")
    return f"gain margin {gm_db:.{digits}f} dB{at}"


@dataclass(frozen=True)
class LoopMargins:
    """Stability margins of a discrete loop (``control.stability_margins``).

    Attributes
    ----------
    gm : float
        Gain margin [-] (factor; inf if the phase never crosses -180 deg).
    gm_db : float
        Gain margin [dB]; negative for a lower gain margin (the loop tolerates a gain
        decrease by that much, :func:`gm_cell`).
    pm : float
        Phase margin [deg].
    sm : float
        Stability margin: least distance of L(e^{j w Ts}) to -1 [-].
    w_pc : float
        Phase-crossover frequency [rad/s] (where the gain margin is read).
    w_gc : float
        Gain-crossover frequency [rad/s] (where the phase margin is read).
    w_sm : float
        Frequency of the stability margin [rad/s].
    max_pole : float
        Largest closed-loop pole magnitude [-].
    """

    gm: float
    gm_db: float
    pm: float
    sm: float
    w_pc: float
    w_gc: float
    w_sm: float
    max_pole: float

    @property
    def stable(self) -> bool:
        """True if every closed-loop pole is inside the unit circle."""
        return self.max_pole < 1.0

    def as_dict(self) -> dict:
        return dict(gm=self.gm, gm_db=self.gm_db, pm=self.pm, sm=self.sm, w_pc=self.w_pc,
                    w_gc=self.w_gc, w_sm=self.w_sm, max_pole=self.max_pole)


def margins(lin, pid, Ts: float = 1e-3, omega=None) -> LoopMargins:
    """Gain and phase margins and crossover frequencies of L(z) = G(z) C(z).

    ``control.stability_margins`` is applied to :func:`loop_frd`, the frequency response of
    the state-space loop on a dense grid, not to the loop itself: python-control would first
    convert it to a transfer function, which loses the digits near z = 1 (see
    :func:`loop_transfer`; ``control.margin(loop_transfer(...))`` returns noise that depends on
    the machine, with a warning that it falls back to its ``'frd'`` method, still on the
    rounded polynomials).

    Parameters
    ----------
    lin : control.StateSpace
        Continuous model from :func:`linearize`.
    pid : IncrementalPID or (kp, ki, kd)
        Controller gains [V/m].
    Ts : float
        Sample time [s].
    omega : array_like, optional
        Frequency grid [rad/s], below the Nyquist frequency pi/Ts. Default: 4000 points,
        log-spaced from 1e-4 rad/s.

    Returns
    -------
    LoopMargins

    Examples
    --------
    >>> import workbench as wb
    >>> from workbench.linear import linearize
    >>> m = margins(linearize(wb.ServoParams.consistent(), 0.0), wb.IncrementalPID.table6())
    >>> round(m.gm_db, 1), round(m.w_pc, 1), round(m.pm, 1), round(m.w_gc, 3)
    (42.5, 107.9, 89.7, 0.645)
    """
    import control as ct

    Ts = _check_Ts(Ts)
    frd = loop_frd(lin, pid, Ts, omega)
    gm, pm, sm, wpc, wgc, wms = ct.stability_margins(frd)
    gm = float(gm)
    return LoopMargins(gm=gm, gm_db=20 * math.log10(gm) if math.isfinite(gm) else math.inf,
                       pm=float(pm), sm=float(sm), w_pc=float(wpc), w_gc=float(wgc),
                       w_sm=float(wms),
                       max_pole=float(np.abs(np.linalg.eigvals(
                           np.asarray(ct.feedback(loop_transfer(lin, pid, Ts), 1).A))).max()))


def stable_kp_range(lin, ki: float = 1e-5, kd: float = 1e-4, Ts: float = 1e-3, *,
                    kp_ref: float = 8.0, rtol: float = 1e-10, kp_limit: float = 1e9):
    """The interval of Kp around `kp_ref` with every closed-loop pole inside the unit circle.

    Each edge is found by bisection on the sign of (largest closed-loop pole magnitude - 1),
    with Ki and Kd held.

    Parameters
    ----------
    lin : control.StateSpace
        Continuous model from :func:`linearize`.
    ki, kd : float
        Integral and derivative gains [V/m].
    Ts : float
        Sample time [s].
    kp_ref : float
        A proportional gain [V/m] at which the loop is stable.
    rtol : float
        Relative width of the final bisection bracket [-].
    kp_limit : float
        Largest Kp searched [V/m]; the upper edge is inf if the loop is still stable there.

    Returns
    -------
    (float, float)
        (kp_lo, kp_hi) [V/m]; kp_lo = 0 when the loop is stable at Kp = 0.

    Raises
    ------
    ValueError
        If the loop is unstable at `kp_ref`.

    Examples
    --------
    >>> import workbench as wb
    >>> from workbench.linear import linearize
    >>> lo, hi = stable_kp_range(linearize(wb.ServoParams.consistent(), 0.0))
    >>> lo, round(hi)
    (0.0, 4009)
    """
    Ts = _check_Ts(Ts)
    kp_ref, ki, kd = _gains((kp_ref, ki, kd))
    if kp_ref <= 0:
        raise ValueError(f"kp_ref must be > 0 V/m, got {kp_ref}")
    Gz = discretize(lin, Ts)
    import control as ct

    def unstable(kp):
        T = ct.feedback(ct.series(pid_ss((kp, ki, kd), Ts), Gz), 1)
        return np.abs(np.linalg.eigvals(np.asarray(T.A))).max() >= 1.0

    if unstable(kp_ref):
        raise ValueError(f"the loop is unstable at kp_ref = {kp_ref}; pick a stabilizing Kp")

    def bisect(lo, hi):             # lo stable, hi unstable
        while abs(hi - lo) > rtol * max(abs(lo), abs(hi)):
            mid = 0.5 * (lo + hi)
            if unstable(mid):
                hi = mid
            else:
                lo = mid
        return lo, hi

    hi = kp_ref
    while not unstable(hi):
        if hi >= kp_limit:
            hi = math.inf
            break
        hi = min(2.0 * hi, kp_limit)
    kp_hi = bisect(hi / 2.0 if hi / 2.0 >= kp_ref else kp_ref, hi)[0] \
        if math.isfinite(hi) else math.inf
    # lower edge: walk down by decades, then check Kp = 0
    lo = kp_ref
    kp_lo = 0.0
    for _ in range(12):
        nxt = lo / 10.0
        if unstable(nxt):
            kp_lo = bisect(lo, nxt)[0]
            break
        lo = nxt
    else:
        if unstable(0.0):
            kp_lo = bisect(lo, 0.0)[0]
    return kp_lo, kp_hi


def kp_locus(lin, kps, ki: float = 1e-5, kd: float = 1e-4, Ts: float = 1e-3) -> np.ndarray:
    """Root locus in Kp: closed-loop poles for each Kp with Ki and Kd held.

    Kp enters the characteristic equation linearly, ``1 + Kp G / (1 + C0 G) = 0`` with
    ``C0 = (Ki + Kd (1 - z^-1)^2) / (1 - z^-1)``, so this is the root locus of
    ``feedback(G, C0)``; the poles are eigenvalues of the state-space loop (see the module
    note on polynomials near z = 1).

    Parameters
    ----------
    lin : control.StateSpace
        Continuous model from :func:`linearize`.
    kps : array_like
        Proportional gains [V/m].
    ki, kd : float
        Integral and derivative gains [V/m].
    Ts : float
        Sample time [s].

    Returns
    -------
    ndarray of complex, shape (len(kps), 6)
        Poles [-] per gain, by magnitude.

    Examples
    --------
    >>> import workbench as wb
    >>> from workbench.linear import linearize
    >>> z = kp_locus(linearize(wb.ServoParams.consistent(), 0.0), [1.0, 8.0, 5000.0])
    >>> (abs(z[:, -1]) < 1).tolist()
    [True, True, False]
    """
    import control as ct

    Ts = _check_Ts(Ts)
    Gz = discretize(lin, Ts)
    kps = np.atleast_1d(np.asarray(kps, dtype=float))
    out = np.empty((kps.size, Gz.nstates + 2), dtype=complex)
    for i, kp in enumerate(kps):
        T = ct.feedback(ct.series(pid_ss((kp, ki, kd), Ts), Gz), 1)
        z = np.linalg.eigvals(np.asarray(T.A))
        out[i] = z[np.argsort(np.abs(z), kind="stable")]
    return out
