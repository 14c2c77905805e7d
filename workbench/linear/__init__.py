"""Linearized models at rest points, and discrete loop analysis with python-control.

The plant is linearized at an operating point at rest (:func:`workbench.operating_point`) from
the *symbolic* Jacobians (:func:`workbench._generated.jac_forward` / ``jac_reverse``), not by
finite differences. Two choices are built in and must be kept in mind when reading the result:

* **Friction as its viscous part.** At v = 0 the friction of Eq. 22 is not differentiable
  (Coulomb ``Fdf sgn(v)``, stiction up to ``Fsfmax``). The linear model keeps only the viscous
  slope ``beta``: ``m dv/dt = A (Pa - Pb) - beta v``. It therefore describes motion in *slip*
  with the Coulomb force left out, or a plant whose friction is mostly viscous. With the
  consistent preset (Fsfmax = 31.9 N, a zero-velocity band of 0.12 m/s) a small step starts
  stuck and moves in the band mode, and the linear model is badly wrong there; see
  :func:`compare_step` and the ``frequency`` figure set.
* **One valve side.** The model has a kink at u = 5 V, where the leak paths swap
  (``docs/model.md``). A linear model holds on one side only, and it is only valid while the
  command stays on that side: ``|u - u_op| < |u_op - 5 V|`` in the direction of 5 V (31 mV
  for the consistent preset). Every model says which side it used (``.side``, and the
  system name).

The structure of the plant u -> y (:func:`structure`) is the classic pneumatic one: an
integrator, a damped pair (pneumatic spring against the moving mass; zeta = 0.41 with the
consistent preset's viscous friction, 0.04 lightly damped with the printed one) and a very slow
real pole of the mean chamber pressure, almost cancelled by a zero. With model options
(``linearize(..., model=...)``) :func:`modes` names every pole by the states that take part in
it, the added ones too (the spool pair, the thermal poles, the line modes, the LuGre bristle
pair), and :func:`structure` finds the pressure pole and the slider's pair among them.

The loop (:func:`loop_transfer`) is the zero-order-hold plant (``control.sample_system``) in
series with the incremental PID of Eq. 38 (:func:`pid_tf`, realized as :func:`pid_ss`).
All loop computations use state-space realizations: the loop has three poles within 3.5e-5
of z = 1 at Ts = 1 ms (both integrators exactly at 1, and the pressure pole), and no
transfer function in double precision represents it there: rounding its polynomial
coefficients alone (2^-53 relative each) moves those poles by more than 1e-5, one of them
out of the unit circle. python-control 0.10.2's ``margin``/``stability_margins`` and
``root_locus_map`` convert a state space to that form first, so what they return for these
loops is noise that changes with the BLAS kernel the CPU selects: for the Table 4 loop
``control.margin`` warns ("chance of numerical inaccuracy") and falls back to its ``'frd'``
method, which samples the same rounded polynomials, and its margins have nothing to do with
the right 54.0 dB and 89.7 deg (on some machines the gain margin comes out near 0 dB, on
others the phase margin near 0 deg); ``root_locus_map`` puts the largest closed-loop pole
inside or outside the unit circle depending on the machine, against 0.9999987. The margins
(:func:`margins`) come from ``control.stability_margins`` applied to :func:`loop_frd`, the
loop's frequency response computed from the state space; the poles are eigenvalues of the
state-space loop.

python-control traps
--------------------
What python-control's own functions do with these systems (0.10.2), and what to use:

* ``control.margin(loop_transfer(...))``: noise that depends on the machine (above), with
  python-control's warning. Use :func:`margins`, or ``control.margin(loop_frd(...))``,
  which gives the same right numbers on every machine.
* ``control.dcgain(lin)`` is ``inf``: the plant has an exact integrator (:func:`linearize`
  zeroes the entries that vanish at rest by the model's structure; before, their ~1e-10
  rounding residue made it +/-5e15 with a random sign). The finite gain is
  ``structure(lin).velocity_gain`` [(m/s)/V].
* ``control.linearize(Plant(p).to_nlsys(), x0, u0)`` linearizes the *tanh-smoothed*
  Coulomb friction (slope ``beta + Fdf / v_smooth`` at v = 0, 587 times beta with the
  defaults); ``Plant.to_nlsys(friction="viscous")`` has the friction of :func:`linearize`
  and reproduces it.
* ``control.step_info(closed_loop(...))`` (or of ``control.feedback(L, 1)``) raises
  ``IndexError``: python-control's default horizon for a discrete system is at most 5000
  samples, 5 s, shorter than the loop's 5.8 s time constant. Pass the horizon,
  ``control.step_info(T, timepts=200.0)``, or use a simulated response (:func:`closed_loop`).
* ``control.interconnect`` with these systems works: their ``params`` attribute is
  python-control's own dict of system parameters (the ServoParams are in
  ``.servo_params``; earlier versions overwrote ``params``, and interconnect raised
  ``TypeError``).
* With slycot installed python-control evaluates state-space frequency responses with
  slycot's ``tb05ad``, ~4e-5 relative off on this loop at the gain crossover (3e-13 without
  it, against a 40-digit evaluation); :func:`loop_frd` and :func:`margins` do their own
  solves, and every function here gives the same numbers, bit for bit, with or without
  slycot.

Examples
--------
>>> import workbench as wb
>>> from workbench import linear
>>> p = wb.ServoParams.consistent()
>>> lin = linear.linearize(p, wb.operating_point(p, 0.0))
>>> lin.side, lin.state_labels, lin.input_labels, lin.output_labels
('forward', ['y', 'v', 'Pa', 'Pb'], ['u'], ['y'])
>>> st = linear.structure(lin)
>>> round(st.omega_n, 1), round(st.zeta, 3)          # [rad/s], [-]
(110.3, 0.407)
>>> m = linear.margins(lin, wb.IncrementalPID.table4())
>>> round(m.gm_db, 1), round(m.pm, 1)                  # [dB], [deg]
(54.0, 89.7)
"""
from __future__ import annotations

from ._common import REST_TOL, STATE_NAMES
from .frozen import (GAIN_DT, Y_GRID, RestModels, check_frozen, frozen_gain_margins,
                     margins_from_response,
                     max_pole_magnitudes, pid_frequency_response)
from .loop import (PID_STATE_NAMES, LoopMargins, closed_loop, closed_loop_poles, discretize,
                   frequency_response, gm_cell, gm_phrase, kp_locus, loop_frd, loop_transfer,
                   margins, max_pole_magnitude, pid_ss, pid_tf, stable_kp_range)
from .controller_loop import (GM_MIN_DB, PM_MIN_DEG, Y0_DEFAULT, LoopAnalysis, MarginCheck,
                              loop_analysis, plant_with_force)
from .plant import (MODE_KINDS, Mode, PlantStructure, linearize, modes,
                    natural_frequency_estimate, structure, sweep, viscous_only)
from .validation import StepComparison, compare_step, kink_error, linear_step
from .centre import CentreComparison, centre_comparison, centre_rates, plot_centre_comparison

__all__ = ["STATE_NAMES", "REST_TOL", "PID_STATE_NAMES", "linearize",
           "natural_frequency_estimate", "PlantStructure", "structure", "modes", "Mode",
           "MODE_KINDS", "sweep", "pid_tf",
           "pid_ss", "discretize", "loop_transfer", "loop_frd", "frequency_response",
           "closed_loop", "closed_loop_poles", "max_pole_magnitude", "LoopMargins", "margins",
           "pid_frequency_response", "margins_from_response", "max_pole_magnitudes",
           "stable_kp_range", "kp_locus", "linear_step", "StepComparison", "compare_step",
           "kink_error", "viscous_only", "RestModels", "frozen_gain_margins", "check_frozen",
           "GAIN_DT", "Y_GRID", "CentreComparison", "centre_comparison", "centre_rates",
           "plot_centre_comparison", "gm_cell", "gm_phrase", "LoopAnalysis", "MarginCheck",
           "loop_analysis", "plant_with_force", "GM_MIN_DB", "PM_MIN_DEG", "Y0_DEFAULT"]
