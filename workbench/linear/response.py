"""The frequency-domain core of the loop analyses, vectorised over many PID gain sets: the
discrete PID's frequency response, margins read from a loop's response with python-control's
crossing rules (linear interpolation between grid points), and the largest closed-loop pole
magnitudes. :mod:`workbench.linear.loop` and :mod:`workbench.linear.frozen` build on it.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["pid_frequency_response", "margins_from_response", "max_pole_magnitudes"]


def _omega_grid(Ts, n=4000, w_min=1e-4):
    return np.logspace(math.log10(w_min), math.log10(math.pi / Ts), n, endpoint=False)


def pid_frequency_response(gains, omega, Ts: float = 1e-3) -> np.ndarray:
    """C(e^{j w Ts}) [V/m] of the incremental PID (Eq. 38), one row per (kp, ki, kd) of `gains`,
    at the frequencies `omega` [rad/s] (vectorised: many frozen gain sets at once)."""
    g = np.atleast_2d(np.asarray(gains, dtype=float))
    q = 1.0 - np.exp(-1j * omega * Ts)          # 1 - z^-1
    return (g[:, :1] * q + g[:, 1:2] + g[:, 2:3] * q * q) / q


def margins_from_response(L, omega) -> dict:
    """Gain/phase/stability margins of each row of a loop frequency response L(omega).

    python-control's crossing rules (``control.stability_margins``): phase crossovers where
    angle(-L) changes sign with Re L <= 0, the gain margin closest to 1 (in log); gain
    crossovers where |L| crosses 1, the phase margin smallest in magnitude; the stability
    margin min |1 + L| on the grid. Crossings are interpolated linearly in log(omega).

    Parameters
    ----------
    L : ndarray of complex, (n, m)
        Loop frequency responses, one row per loop, at `omega`.
    omega : ndarray, (m,)
        Frequencies [rad/s], increasing.

    Returns
    -------
    dict of ndarray (n,)
        ``gm`` [-] (inf without a phase crossover), ``pm`` [deg], ``sm`` [-], ``w_pc``,
        ``w_gc`` [rad/s] (nan where there is no crossing). The same numbers as
        :func:`margins` per loop, for many loops at once (a test compares them).
    """
    n = L.shape[0]
    out = {k: np.full(n, np.nan) for k in ("gm", "pm", "sm", "w_pc", "w_gc")}
    lw = np.log(omega)
    for i in range(n):
        Li = L[i]
        a = np.angle(-Li)
        lm = np.log(np.abs(Li))
        idx = np.flatnonzero(np.diff(np.sign(a)) != 0)
        idx = idx[Li.real[idx] <= 0]
        if idx.size:
            f = a[idx] / (a[idx] - a[idx + 1])
            gms = np.exp(-(lm[idx] + f * (lm[idx + 1] - lm[idx])))
            j = int(np.argmin(np.abs(np.log(gms))))
            out["gm"][i] = gms[j]
            out["w_pc"][i] = math.exp(lw[idx[j]] + f[j] * (lw[idx[j] + 1] - lw[idx[j]]))
        else:
            out["gm"][i] = math.inf
        idx = np.flatnonzero(np.diff(np.sign(lm)) != 0)
        if idx.size:
            ph = np.unwrap(np.angle(Li))
            f = lm[idx] / (lm[idx] - lm[idx + 1])
            pms = np.remainder(np.degrees(ph[idx] + f * (ph[idx + 1] - ph[idx])), 360.0) - 180.0
            j = int(np.argmin(np.abs(pms)))
            out["pm"][i] = pms[j]
            out["w_gc"][i] = math.exp(lw[idx[j]] + f[j] * (lw[idx[j] + 1] - lw[idx[j]]))
        out["sm"][i] = float(np.min(np.abs(Li + 1.0)))
    return out


def max_pole_magnitudes(Gz, gains) -> np.ndarray:
    """Largest closed-loop pole magnitude of the ZOH plant Gz under each incremental PID.

    State [x_plant, u(k-1), e(k-1), e(k-2)] with ``u(k) = u(k-1) + (Kp + Ki + Kd) e(k)
    - (Kp + 2 Kd) e(k-1) + Kd e(k-2)`` and e = -y (r = 0): Eq. 38 exactly, as in the simulator.
    (One more state than pid_tf's minimal realization; the extra mode is at z = 0.) The same
    numbers as ``abs(closed_loop_poles(...)).max()`` for many gain sets at once.

    Parameters
    ----------
    Gz : control.StateSpace
        Sampled plant, e.g. ``discretize(lin, Ts)``.
    gains : array_like, (n, 3)
        Rows (kp, ki, kd) [V/m].

    Returns
    -------
    ndarray (n,)
        Largest closed-loop pole magnitude [-] per gain set; < 1 is stable.
    """
    A, B, C = (np.asarray(M, dtype=float) for M in (Gz.A, Gz.B, Gz.C))
    if np.any(np.asarray(Gz.D) != 0):
        raise ValueError("the sampled plant must be strictly proper")
    g = np.atleast_2d(np.asarray(gains, dtype=float))
    n, nx = g.shape[0], A.shape[0]
    cr, bc = C.ravel(), B.ravel()
    urow = np.zeros((n, nx + 3))
    urow[:, :nx] = -(g[:, 0] + g[:, 1] + g[:, 2])[:, None] * cr[None, :]
    urow[:, nx] = 1.0
    urow[:, nx + 1] = -(g[:, 0] + 2.0 * g[:, 2])
    urow[:, nx + 2] = g[:, 2]
    M = np.zeros((n, nx + 3, nx + 3))
    M[:, :nx, :nx] = A
    M[:, :nx, :] += bc[None, :, None] * urow[:, None, :]
    M[:, nx, :] = urow
    M[:, nx + 1, :nx] = -cr
    M[:, nx + 2, nx + 1] = 1.0
    return np.abs(np.linalg.eigvals(M)).max(axis=1)
