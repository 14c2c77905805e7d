"""The precision of designed quantities: rounded before use, so a design is the same everywhere.

Gains that come out of LAPACK (python-control's ``dlqr`` and ``place``, after the ZOH
discretisation by ``expm``) and parameters fitted by an optimiser that solves with LAPACK
(scipy's ``least_squares``) carry rounding that depends on the BLAS kernel OpenBLAS picks for
the CPU (``OPENBLAS_CORETYPE``): measured 1e-15 to 1e-13 relative for the LQR and pole-placement
gains, up to 1.4e-9 relative for a least-squares fit that stops at its tolerance. The loops
they feed can be chaotic (the paper preset's lightly damped plant under the LQR chatters), so
a change in the last bits of a gain changes a 40 s run by ~1e-3 relative. The library
therefore rounds every designed quantity before a controller or a replay uses it:

* **gains** of :func:`workbench.design.lqr` and :func:`workbench.design.place`:
  :data:`DESIGN_DIGITS` = 8 significant digits (5e-9 relative at most), far below anything
  the design model can claim (it is good to percents) and 1e5 times the kernels' spread;
* **fitted parameters** of :func:`workbench.identification.fit_parameters`: to
  :data:`FIT_DIGITS_BELOW_STD` = 2 decimal places below the leading digit of the
  parameter's standard deviation (C = 0.58000023 for a std of 2.3e-6), at most 0.5 % of a
  standard deviation; :data:`DESIGN_DIGITS` significant digits where no standard deviation
  is known.

The velocity observer's Kalman gain needs no rounding: it is computed in closed form
(:func:`workbench.controllers.observer.kalman_gain`), with no LAPACK call.

Rounding makes a design the same on every kernel unless a value lies within its kernel
spread of a rounding boundary; the chance is the spread over the rounding step, about 1e-5
for a gain and 1e-3 for a fitted value. ``tests/test_precision.py`` builds the designs under
two kernels and compares them bit for bit.

Examples
--------
>>> significant(5962.462543549066)
5962.4625
>>> significant([0.8793071185479675, 0.0, float("inf")])
[0.87930712, 0.0, inf]
>>> to_std(0.58000023421254, 2.342e-06)
0.58000023
"""
from __future__ import annotations

import math

__all__ = ["DESIGN_DIGITS", "FIT_DIGITS_BELOW_STD", "significant", "to_std"]

#: Significant decimal digits a designed gain keeps [-].
DESIGN_DIGITS = 8
#: Decimal places a fitted value keeps below the leading digit of its standard deviation [-].
FIT_DIGITS_BELOW_STD = 2


def _one(x: float, digits: int) -> float:
    x = float(x)
    if x == 0.0 or not math.isfinite(x):
        return x
    return float(f"{x:.{digits - 1}e}")       # correctly rounded, the same on every machine


def significant(x, digits: int = DESIGN_DIGITS):
    """`x` rounded to `digits` significant decimal digits (a float, or a list for a sequence
    or array; 0, inf and nan are kept)."""
    if isinstance(digits, bool) or not isinstance(digits, int) or not 1 <= digits <= 17:
        raise ValueError(f"digits must be an integer from 1 to 17, got {digits!r}")
    if hasattr(x, "__len__"):
        return [_one(v, digits) for v in (x.ravel().tolist() if hasattr(x, "ravel") else x)]
    return _one(x, digits)


def to_std(value: float, std: float, below: int = FIT_DIGITS_BELOW_STD) -> float:
    """`value` rounded to `below` decimal places under the leading digit of `std` (a fitted
    value and its standard deviation, in the same unit); :data:`DESIGN_DIGITS` significant
    digits if `std` is not a positive finite number."""
    value, std = float(value), float(std)
    if not (math.isfinite(std) and std > 0.0) or value == 0.0 or not math.isfinite(value):
        return significant(value)
    places = below - math.floor(math.log10(std))      # decimal places of the rounding step
    digits = math.floor(math.log10(abs(value))) + places + 1
    return significant(value, min(17, max(1, digits)))
