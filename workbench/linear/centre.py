"""The valve centre of the paper against the continuous centre: the wrong-way band and small
steps around 5 V (the data of ``figures/frequency/kink.png`` on both models).

With the paper's valve (``centre="paper"``) the leak paths swap at 5 V and the plant moves the
wrong way for commands between the two rest voltages (``docs/model.md``, section 6.1): a
negative step larger than ``|u_op - 5| / Kp`` from the forward rest point drives the command
across 5 V and the slider runs forward. The continuous centre (``centre="continuous"``,
:mod:`workbench.symbolic.centre`) keeps both lands leaking, so its flows are continuous at
5 V, its rest state is the centre itself and the rate of ``Pa - Pb`` at rest has the sign of
``u - 5`` on both sides: there is no wrong-way band, and the linear model at the centre holds
on both sides.

:func:`centre_comparison` computes both, :func:`plot_centre_comparison` draws them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._checks import integer, number
from ..options import ModelOptions
from ..params import ServoParams
from ..model.valve import U_CENTRE
from ._common import _params

__all__ = ["CENTRE_MODELS", "CentreComparison", "centre_rates", "centre_comparison",
           "plot_centre_comparison"]

#: The two valve centres compared, by name.
CENTRE_MODELS = {"paper": ModelOptions(), "continuous": ModelOptions(centre="continuous")}


def centre_rates(params: ServoParams | None, model, u) -> np.ndarray:
    """The rate of ``Pa - Pb`` [Pa/s] at the model's rest state (forward side, mid-stroke,
    slider held) under the commands `u` [V]: positive pushes toward +y.

    Examples
    --------
    >>> r = centre_rates(None, None, [5.01, 5.05])       # the paper's centre
    >>> bool(r[0] < 0 < r[1])                              # wrong way just above 5 V
    True
    >>> r = centre_rates(None, {"centre": "continuous"}, [4.99, 5.01])
    >>> bool(r[0] < 0 < r[1])
    True
    """
    from ..model.operating import operating_point
    from ..model.plant import Plant
    params = _params(params)
    plant = Plant(params, model)
    x = operating_point(params, 0.0, "forward", plant.options).x
    u = np.atleast_1d(np.asarray(u, dtype=float))
    return np.array([float(np.subtract(*plant.rhs(x, uk)[2:4])) for uk in u])


@dataclass(frozen=True)
class CentreComparison:
    """Both valve centres around 5 V.

    Attributes
    ----------
    u : ndarray
        Commands [V] of the rate curves.
    rates : dict
        Model name (:data:`CENTRE_MODELS`) -> rate of ``Pa - Pb`` at its rest state [Pa/s]
        against `u` (:func:`centre_rates`).
    rest : dict
        Model name -> (reverse, forward) rest voltages [V]; between them lies the wrong-way
        band (none for the continuous centre: both are 5 V).
    steps : dict
        Model name -> {step height dy [m]: :class:`~workbench.linear.StepComparison`}, the
        reference steps from the forward rest point at mid-stroke, nonlinear and linear.
    params : ServoParams
        The parameters used (viscous friction only by default, as ``kink.png``).
    """

    u: np.ndarray
    rates: dict
    rest: dict
    steps: dict
    params: ServoParams = field(repr=False)

    def band_width(self, name: str) -> float:
        """Width [V] of the wrong-way band of model `name`."""
        lo, hi = self.rest[name]
        return float(hi - lo)

    def final_positions(self) -> dict:
        """Model name -> {dy: (nonlinear, linear) final position [m]}."""
        return {n: {dy: (float(c.y_nonlinear[-1]), float(c.y_linear[-1]))
                    for dy, c in s.items()} for n, s in self.steps.items()}


def centre_comparison(params: ServoParams | None = None,
                      steps=(-0.005, -0.003, 0.003, 0.005), pid=None, t_end: float = 30.0,
                      viscous: bool = True, du: float = 0.06, n: int = 241) -> CentreComparison:
    """The paper's and the continuous valve centre: rate curves and small steps around 5 V.

    Parameters
    ----------
    params : ServoParams, optional
        Parameters (default: the consistent preset).
    steps : sequence of float
        Reference step heights [m] from the forward rest point at mid-stroke (non-zero).
    pid : IncrementalPID or (kp, ki, kd), optional
        Controller of the steps (default: Table 4).
    t_end : float
        Duration of each step [s].
    viscous : bool
        True (default): the friction the linear model assumes (viscous only,
        :func:`workbench.linear.viscous_only`), as ``figures/frequency/kink.png``; False:
        `params` as given (with stiction).
    du : float
        Half-width [V] of the command range of the rate curves around 5 V, > 0.
    n : int
        Points of the rate curves, >= 3.

    Returns
    -------
    CentreComparison

    Examples
    --------
    >>> c = centre_comparison(steps=(-0.005,), t_end=10.0)
    >>> round(c.band_width("paper") * 1e3, 1), c.band_width("continuous")      # [mV]
    (62.7, 0.0)
    >>> f = c.final_positions()
    >>> f["paper"][-0.005][0] > 0 > f["continuous"][-0.005][0]     # wrong way, right way
    True
    """
    from ..model.operating import operating_point
    from .plant import viscous_only
    from .validation import compare_step
    params = _params(params)
    if viscous:
        params = viscous_only(params)
    du = number("du", du, "V", positive=True)
    n = integer("n", n, minimum=3)
    u = np.linspace(U_CENTRE - du, U_CENTRE + du, n)
    rates, rest, runs = {}, {}, {}
    for name, model in CENTRE_MODELS.items():
        rates[name] = centre_rates(params, model, u)
        rest[name] = tuple(operating_point(params, 0.0, side, model).u
                           for side in ("reverse", "forward"))
        runs[name] = {float(dy): compare_step(params, 0.0, float(dy), pid, t_end=t_end,
                                              model=model) for dy in steps}
    return CentreComparison(u=u, rates=rates, rest=rest, steps=runs, params=params)


#: Line style of each centre in :func:`plot_centre_comparison` (colours are the step sizes).
CENTRE_STYLES = {"paper": "-.", "continuous": "-"}


def step_colors(steps) -> dict:
    """The colour of each step size in :func:`plot_centre_comparison`: the house palette's
    C0, C1, ... in the order of `steps` (a step [m] -> colour; black is the centres' curves)."""
    from ..plotting import PALETTE
    return {dy: PALETTE[j % len(PALETTE)] for j, dy in enumerate(steps)}


def plot_centre_comparison(cmp: CentreComparison, axes=None):
    """Draw a :class:`CentreComparison`: the rate of ``Pa - Pb`` against the command [kPa/s
    against V] with each model's rest voltages, the nonlinear step responses [mm] (paper's
    centre dash-dot, continuous solid) and their commands [V]. Returns the three axes."""
    import matplotlib.pyplot as plt
    if axes is None:
        _, axes = plt.subplots(3, 1, sharex=False, figsize=(9, 10),
                               layout="constrained")
    ax = axes[0]
    # one meaning per colour in the whole figure: the line style tells the centres apart in
    # every panel (paper's dash-dot, continuous solid), the colours are the step sizes below
    for name, r in cmp.rates.items():
        ls = CENTRE_STYLES[name]
        ax.plot(cmp.u, r / 1e3, color="k", ls=ls, label=f"{name} centre")
        for uu in sorted(set(cmp.rest[name])):
            ax.axvline(uu, color="0.45", lw=0.8, ls=":")
    ax.plot([], [], color="0.45", lw=0.8, ls=":", label="rest voltages")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.axvline(U_CENTRE, color="k", lw=0.6)
    ax.set_xlabel("valve command u [V]")
    ax.set_ylabel("d(Pa - Pb)/dt at rest [kPa/s]")
    ax.set_title("rate of the pressure difference at each model's rest state (dotted: rest "
                 "voltages)", fontsize=9)
    ax.legend(fontsize=8)
    for k, (name, runs) in enumerate(cmp.steps.items()):
        for j, (dy, c) in enumerate(runs.items()):
            col = step_colors(runs)[dy]
            ls = CENTRE_STYLES.get(name, "-")
            axes[1].plot(c.t, c.y_nonlinear * 1e3, color=col, ls=ls,
                         label=f"{name}, {dy * 1e3:+g} mm")
            axes[2].plot(c.t, c.u_nonlinear, color=col, ls=ls)
            if k == 0:
                axes[1].axhline(dy * 1e3, color=col, lw=0.6, ls=":")
    axes[1].set_ylabel("position y [mm]")
    axes[1].set_title("steps from the forward rest point (dash-dot: paper centre, solid: "
                      "continuous; dotted: targets)", fontsize=9)
    axes[1].legend(fontsize=7, ncol=2)
    axes[2].axhline(U_CENTRE, color="k", lw=0.6)
    axes[2].set_ylabel("command u [V]")
    for a in axes[1:]:
        a.set_xlabel("time t [s]")
    return axes
