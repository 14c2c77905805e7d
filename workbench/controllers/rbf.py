"""The RBF-network-tuned incremental PID (Eqs. 49-58); the network is in
:mod:`workbench.controllers.rbf_network`.

The tuned PID
-------------
``e(k) = r(k) - y(k)`` (Eq. 49), increments ``xc = [e(k) - e(k-1), e(k), e(k) - 2 e(k-1) +
e(k-2)]`` (Eqs. 50-52), gain updates ``K(k) = max(0, K(k-1) + eta_K e(k) J(k) xc)`` (Eqs. 55-57)
and ``u(k) = sat(u(k-1) + Kp xc_1 + Ki xc_2 + Kd xc_3)`` (Eq. 53). The network input is
``x(k) = [du(k-1), y(k-1), y(k-2)]`` with target ``y(k)`` (``first_input="u"`` uses u(k-1)
instead of du(k-1)); the Jacobian then estimates dy(k)/du(k-1), which is what the chain rule
for dE(k)/dK needs.

Two variants, one code path (three flags)
-----------------------------------------
=================  ==========================================  ====================================
flag               ``variant="paper"`` (default)               ``variant="classic"`` (Liu's book)
=================  ==========================================  ====================================
``lag``            False: xc(k) from e(k), e(k-1), e(k-2)      True: the xc used in step k is the
                   as Eqs. 50-52 and 55-57 print it; with      one formed at the end of step k-1
                   zero learning rates this *is* Eq. 38        (one-sample lag in the PID action)
``sequential``     False: all three gradients at the old       True: w first, then b with the new
                   (w, b, c), as Eqs. 43-47 define them        w, then c with the new w and b
                   (-dJ/d theta(k-1))
``jacobian_h``     "new": h recomputed from the updated        "old": new w, b, c but the h of
                   c, b: the exact derivative of the network   the forward pass (the book's
                   that Fig. 21 updates before Eq. 58          program)
=================  ==========================================  ====================================

Each flag can be overridden on its own. Everything else is shared: the Gaussian with 2 b^2,
h from the old centres and widths, momentum, gains clipped to >= 0, u saturated, and the
network's first input is the unsaturated du(k) (as in Liu's program).

Note on the lag: the chain rule for dE(k)/dKp goes through u(k-1), so its exact factor is
xc_1(k-1), the increment that formed u(k-1). Liu's program has exactly that in its gain update,
but by also using xc(k-1) in du(k) it delays the PID action by a sample. The paper variant
follows Eqs. 50-57 as printed (xc(k) in both), which keeps Eq. 38 as its zero-learning limit.
"""
from __future__ import annotations

import numpy as np

from .._checks import choice, flag, integer, number
from .._jit import jit
from ..model.valve import U_MAX, U_MIN
from .base import Y, CompiledController, Layout
from .pid import _limits
from .rbf_network import (RBFNetwork, default_network_init, net_hidden, net_jacobian,
                          net_learn)

__all__ = ["RBFTunedPID", "rbf_step", "INTERNALS", "RBFNetwork", "default_network_init"]


# --------------------------------------------------------------------------------------------
# compiled controller step
# --------------------------------------------------------------------------------------------

# cp layout
_CP_M, _CP_ETA, _CP_ALPHA, _CP_ALPHA2 = 0, 1, 2, 3
_CP_EP, _CP_EI, _CP_ED, _CP_UMIN, _CP_UMAX = 4, 5, 6, 7, 8
_CP_LAG, _CP_SEQ, _CP_JNEW, _CP_XU = 9, 10, 11, 12
_NCP = 13
# cs header layout
_CS_U1, _CS_E1, _CS_E2, _CS_Y1, _CS_KP, _CS_KI, _CS_KD = 0, 1, 2, 3, 4, 5, 6
_CS_XC, _CS_PRIMED, _CS_X = 7, 10, 11   # xc: 3 values; x: 3 values
_HEAD = 14
_N_IN = 3
#: The network input x = [du(k-1) or u(k-1), y(k-1), y(k-2)]: its entries.
_X_U, _X_Y1, _X_Y2 = range(_N_IN)
#: Names of the per-sample internals written by :func:`rbf_step` (units in RBFTunedPID).
INTERNALS = ("e", "du", "kp", "ki", "kd", "ym", "jacobian", "xc1", "xc2", "xc3")


@jit
def _views(cs, m):
    o = _HEAD
    w1 = cs[o:o + m]
    w2 = cs[o + m:o + 2 * m]
    w3 = cs[o + 2 * m:o + 3 * m]
    o += 3 * m
    b1 = cs[o:o + m]
    b2 = cs[o + m:o + 2 * m]
    b3 = cs[o + 2 * m:o + 3 * m]
    o += 3 * m
    k = m * _N_IN
    c1 = cs[o:o + k].reshape((m, _N_IN))
    c2 = cs[o + k:o + 2 * k].reshape((m, _N_IN))
    c3 = cs[o + 2 * k:o + 3 * k].reshape((m, _N_IN))
    o += 3 * k
    h = cs[o:o + m]
    return w1, w2, w3, b1, b2, b3, c1, c2, c3, h


@jit
def rbf_step(cp, cs, r, meas, rec):
    """One sample of the RBF-tuned PID (compiled; the controller protocol's kernel).

    cp: settings (see ``RBFTunedPID.pack``); cs: state, updated in place; rec <- the values
    named in ``INTERNALS``. r [m], meas the measurement vector (position meas[Y] [m]).
    Returns u(k) [V]."""
    y = meas[Y]
    m = int(cp[_CP_M])
    w1, w2, w3, b1, b2, b3, c1, c2, c3, h = _views(cs, m)
    x = cs[_CS_X:_CS_X + _N_IN]
    if cs[_CS_PRIMED] == 0.0:
        # first sample: the plant is taken to have rested at y before (y(-1) = y(-2) = y)
        x[_X_U] = cs[_CS_U1] if cp[_CP_XU] != 0.0 else 0.0
        x[_X_Y1] = y
        x[_X_Y2] = y
        cs[_CS_Y1] = y
        cs[_CS_PRIMED] = 1.0
    # network: learn y(k) from x(k) = [du(k-1) or u(k-1), y(k-1), y(k-2)]
    ym = net_learn(x, y, w1, w2, w3, b1, b2, b3, c1, c2, c3, h, cp[_CP_ETA], cp[_CP_ALPHA],
                   cp[_CP_ALPHA2], cp[_CP_SEQ] != 0.0)
    if cp[_CP_JNEW] != 0.0:
        net_hidden(x, c1, b1, h)
    jac = net_jacobian(x, w1, c1, b1, h)
    # PID increments
    e = r - y
    e1 = cs[_CS_E1]
    e2 = cs[_CS_E2]
    n1 = e - e1
    n2 = e
    n3 = e - 2.0 * e1 + e2
    if cp[_CP_LAG] != 0.0:
        xc1 = cs[_CS_XC]
        xc2 = cs[_CS_XC + 1]
        xc3 = cs[_CS_XC + 2]
    else:
        xc1 = n1
        xc2 = n2
        xc3 = n3
    # gain updates (Eqs. 55-57), clipped to >= 0
    g = e * jac
    kp = cs[_CS_KP] + cp[_CP_EP] * g * xc1
    ki = cs[_CS_KI] + cp[_CP_EI] * g * xc2
    kd = cs[_CS_KD] + cp[_CP_ED] * g * xc3
    if kp < 0.0:
        kp = 0.0
    if ki < 0.0:
        ki = 0.0
    if kd < 0.0:
        kd = 0.0
    du = kp * xc1 + ki * xc2 + kd * xc3
    u = cs[_CS_U1] + du
    if u < cp[_CP_UMIN]:
        u = cp[_CP_UMIN]
    elif u > cp[_CP_UMAX]:
        u = cp[_CP_UMAX]
    # shift the histories
    x[_X_U] = u if cp[_CP_XU] != 0.0 else du
    x[_X_Y1] = y
    x[_X_Y2] = cs[_CS_Y1]
    cs[_CS_Y1] = y
    cs[_CS_XC] = n1
    cs[_CS_XC + 1] = n2
    cs[_CS_XC + 2] = n3
    cs[_CS_E2] = e1
    cs[_CS_E1] = e
    cs[_CS_U1] = u
    cs[_CS_KP] = kp
    cs[_CS_KI] = ki
    cs[_CS_KD] = kd
    rec[0] = e
    rec[1] = du
    rec[2] = kp
    rec[3] = ki
    rec[4] = kd
    rec[5] = ym
    rec[6] = jac
    rec[7] = xc1
    rec[8] = xc2
    rec[9] = xc3
    return u


_VARIANTS = {"paper": dict(lag=False, sequential=False, jacobian_h="new"),
             "classic": dict(lag=True, sequential=True, jacobian_h="old")}


class RBFTunedPID(CompiledController):
    """Incremental PID whose gains are tuned online through an RBF network's Jacobian.

    Eqs. 49-58 (module docstring); u, du in [V], e, y, r in [m], gains in [V/m].

    Parameters
    ----------
    kp, ki, kd : float
        Initial gains [V/m] (>= 0).
    eta_p, eta_i, eta_d : float
        Gain learning rates (>= 0) [V/m per (m^2 m/V)]: ``Kp += eta_p e J xc_1`` with e [m],
        J [m/V], xc_1 [m].
    n_neurons : int
        Hidden neurons m. Default 6 (Tables 5, 6).
    lr : float
        Network learning rate eta (>= 0). Default 0.1.
    momentum : float
        Network momentum alpha in [0, 1). Default 0.06 (Tables 5, 6).
    momentum2 : float
        Second momentum factor in [0, 1). Default 0.
    centres, widths, weights : array_like, optional
        Initial network parameters, shapes (m, 3), (m,), (m,); the units of the network
        inputs x = [du [V] (or u [V]), y(k-1) [m], y(k-2) [m]] and of the output y_m [m].
        Default (:func:`default_network_init`): weights w_j = y_j [m] with y_j evenly
        spread over the reference range [-0.09, 0.09] m, so that the output starts in the
        range of the position it predicts rather than at 0; centres [s_j b_j, y_j, y_j]: both
        position coordinates at y_j because the data lie on the diagonal y(k-1) ~ y(k-2);
        widths b_j = the spacing of the y_j (0.036 m for 6 neurons), so neighbours overlap
        and the stroke is covered; the du coordinate one width to the side of du's rest value
        0 V, on the side s_j = sgn(w_j). At one width from a centre a Gaussian's slope is
        largest, so the network is most sensitive to du where the data are (|du| is a few mV
        per sample except at reference edges), and each term w_j h_j (c_j1 - x_1) / b_j^2 of
        Eq. 58 starts positive: the initial Jacobian estimate has the sign of the real plant
        (more voltage, more +y). Liu's program gets the same effect by putting every centre
        (30) far on one side of its data with positive weights, which cannot represent
        negative positions. One width per neuron serves V and m alike (Eq. 40); pass your
        own centres and widths to scale the inputs differently.
    variant : {"paper", "classic"}
        Defaults of the three flags below (module docstring).
    lag, sequential : bool, optional
        Override the variant's one-sample lag of the PID increments / sequential network
        update.
    jacobian_h : {"new", "old"}, optional
        Override the variant's h in Eq. 58.
    first_input : {"du", "u"}
        First network input: du(k-1) (default; the issue's and Liu's programs' choice) or
        u(k-1) (the absolute command; centres then sit near 5 V).
    u_min, u_max : float
        Command limits [V]. Default 0 and 10.

    Examples
    --------
    >>> c = RBFTunedPID.table5()
    >>> c.kp, c.eta_p, c.network.n_neurons
    (8.0, 0.08, 6)
    >>> c.reset(5.0)
    >>> round(c.step(0.01, 0.0), 6)          # first sample: Kp (e - 0) + ... as Eq. 38
    5.080001
    """

    kernel = staticmethod(rbf_step)
    internals = INTERNALS
    #: Units of the recorded internals.
    internals_units = dict(e="m", du="V", kp="V/m", ki="V/m", kd="V/m", ym="m", jacobian="m/V",
                           xc1="m", xc2="m", xc3="m")
    #: Units of cp and cs (eta_K: V/m per (m^2 m/V), as the gain update Kp += eta_p e J xc1).
    param_units = dict(m="neurons", eta="-", alpha="-", alpha2="-", eta_p="V^2/m^4",
                       eta_i="V^2/m^4", eta_d="V^2/m^4", u_min="V", u_max="V",
                       lag="flag 0/1", sequential="flag 0/1", jacobian_new="flag 0/1",
                       first_input_u="flag 0/1")
    state_units = dict(u1="V", e1="m", e2="m", y1="m", kp="V/m", ki="V/m", kd="V/m",
                       xc="m", primed="flag 0/1",
                       x=(("du(k-1) or u(k-1)", "V"), ("y(k-1)", "m"), ("y(k-2)", "m")),
                       w="m (weights at k-1, k-2, k-3)",
                       b="V or m, the inputs' (widths at k-1, k-2, k-3)",
                       c="V, m, m per neuron (centres at k-1, k-2, k-3)", h="-")

    def __init__(self, kp: float, ki: float, kd: float, eta_p: float, eta_i: float,
                 eta_d: float, *, n_neurons: int = 6, lr: float = 0.1, momentum: float = 0.06,
                 momentum2: float = 0.0, centres=None, widths=None, weights=None,
                 variant: str = "paper", lag: bool | None = None,
                 sequential: bool | None = None, jacobian_h: str | None = None,
                 first_input: str = "du", u_min: float = U_MIN, u_max: float = U_MAX):
        self.kp, self.ki, self.kd = (number(n, g, "V/m", nonneg=True)
                                     for n, g in (("kp", kp), ("ki", ki), ("kd", kd)))
        self.eta_p, self.eta_i, self.eta_d = (
            number(n, g, nonneg=True) for n, g in (("eta_p", eta_p), ("eta_i", eta_i),
                                                   ("eta_d", eta_d)))
        choice("variant", variant, tuple(_VARIANTS))
        choice("first_input", first_input, ("du", "u"))
        flags = dict(_VARIANTS[variant])
        if lag is not None:
            flags["lag"] = flag("lag", lag)
        if sequential is not None:
            flags["sequential"] = flag("sequential", sequential)
        if jacobian_h is not None:
            flags["jacobian_h"] = choice("jacobian_h", jacobian_h, ("new", "old"))
        self.variant = variant
        self.lag, self.sequential, self.jacobian_h = (flags["lag"], flags["sequential"],
                                                      flags["jacobian_h"])
        self.first_input = first_input
        self.u_min, self.u_max = _limits(u_min, u_max)
        m = integer("n_neurons", n_neurons, minimum=1)
        dc, dwid, dwt = default_network_init(m, first_input)
        self.network = RBFNetwork(
            _N_IN, m, centres=dc if centres is None else centres,
            widths=dwid if widths is None else widths,
            weights=dwt if weights is None else weights, lr=lr, momentum=momentum,
            momentum2=momentum2, sequential=self.sequential)

    # presets -----------------------------------------------------------------------------
    @classmethod
    def table5(cls, **kw) -> "RBFTunedPID":
        """Table 5 (pulse): lr 0.1, momentum 0.06, 6 neurons, Kp 8, Ki 1e-5, Kd 1e-4, gain
        learning rates 0.08, 1e-5, 1e-4. Keywords override (e.g. ``variant``, ``centres``)."""
        args = dict(kp=8.0, ki=1e-5, kd=1e-4, eta_p=0.08, eta_i=1e-5, eta_d=1e-4, n_neurons=6,
                    lr=0.1, momentum=0.06)
        args.update(kw)
        return cls(**args)

    @classmethod
    def table6(cls, **kw) -> "RBFTunedPID":
        """Table 6 (sine): lr 0.2, momentum 0.06, 6 neurons, Kp 30, Ki 1e-5, Kd 1e-4, gain
        learning rates 0.4, 0.02, 0.02. Keywords override."""
        args = dict(kp=30.0, ki=1e-5, kd=1e-4, eta_p=0.4, eta_i=0.02, eta_d=0.02, n_neurons=6,
                    lr=0.2, momentum=0.06)
        args.update(kw)
        return cls(**args)

    @classmethod
    def book(cls, **kw) -> "RBFTunedPID":
        """Liu Jinkun's example program (``variant="classic"``): eta 0.25, alpha 0.05, 6
        neurons, all centres 30, widths 40, weights 10, Kp 0.03, Ki 0.01, Kd 0.03, gain
        learning rates 0.2, u limited to [-10, 10]. For :func:`book_plant`, not the servo.

        The one-sample lag matters here: with ``variant="paper"`` (no lag) on the book's plant
        and reference all three gains are driven to 0 within ~100 samples and the loop is lost
        (see notebook 06); with the book's lag the tuning works."""
        args = dict(kp=0.03, ki=0.01, kd=0.03, eta_p=0.2, eta_i=0.2, eta_d=0.2, n_neurons=6,
                    lr=0.25, momentum=0.05, centres=np.full((6, 3), 30.0), widths=40.0,
                    weights=10.0, variant="classic", u_min=-10.0, u_max=10.0)
        args.update(kw)
        return cls(**args)

    def __repr__(self):
        return (f"RBFTunedPID(kp={self.kp:g}, ki={self.ki:g}, kd={self.kd:g}, "
                f"eta=({self.eta_p:g}, {self.eta_i:g}, {self.eta_d:g}), "
                f"n_neurons={self.network.n_neurons}, variant={self.variant!r})")

    @property
    def settings(self) -> dict:
        """JSON-able description of every initial value and setting."""
        net = self.network.settings
        net.pop("type")
        return dict(type="RBFTunedPID", kp=self.kp, ki=self.ki, kd=self.kd, eta_p=self.eta_p,
                    eta_i=self.eta_i, eta_d=self.eta_d, variant=self.variant, lag=self.lag,
                    sequential=self.sequential, jacobian_h=self.jacobian_h,
                    first_input=self.first_input, u_min=self.u_min, u_max=self.u_max,
                    network=net)

    # compiled kernel ---------------------------------------------------------------------
    def param_layout(self) -> Layout:
        return Layout.of("m", "eta", "alpha", "alpha2", "eta_p", "eta_i", "eta_d", "u_min",
                         "u_max", "lag", "sequential", "jacobian_new", "first_input_u")

    def state_layout(self) -> Layout:
        m = self.network.n_neurons
        return Layout((("u1", 1), ("e1", 1), ("e2", 1), ("y1", 1), ("kp", 1), ("ki", 1),
                       ("kd", 1), ("xc", 3), ("primed", 1), ("x", _N_IN), ("w", 3 * m),
                       ("b", 3 * m), ("c", 3 * m * _N_IN), ("h", m)))

    def pack(self, u0: float, Ts: float = 1e-3):
        """(cp, cs) arrays for :func:`rbf_step`, starting at command u0 [V] (Ts is not used:
        the gains are per sample).

        cp = [m, eta, alpha, alpha2, eta_p, eta_i, eta_d, u_min, u_max, lag, sequential,
        jacobian_h == "new", first_input == "u"]; cs = [u(k-1), e(k-1), e(k-2), y(k-1), Kp,
        Ki, Kd, xc (3), primed, x (3), then w, b, c each as theta(k-1), theta(k-2),
        theta(k-3), then scratch h]."""
        u0 = number("u0", u0, "V")
        net = self.network
        m = net.n_neurons
        cp = np.array([m, net.lr, net.momentum, net.momentum2, self.eta_p, self.eta_i,
                       self.eta_d, self.u_min, self.u_max, float(self.lag),
                       float(self.sequential), float(self.jacobian_h == "new"),
                       float(self.first_input == "u")])
        init = net.initial
        head = np.zeros(_HEAD)
        head[_CS_U1] = u0
        head[_CS_KP], head[_CS_KI], head[_CS_KD] = self.kp, self.ki, self.kd
        cs = np.concatenate([head] + [init["weights"]] * 3 + [init["widths"]] * 3
                            + [init["centres"].ravel()] * 3 + [np.zeros(m)])
        return cp, cs

    def unpack_state(self, cs) -> dict:
        """The named parts of a state array cs (after a run): gains, network parameters."""
        m = self.network.n_neurons
        w1, _, _, b1, _, _, c1, _, _, _ = _views(np.asarray(cs, dtype=float), m)
        return dict(u=cs[_CS_U1], kp=cs[_CS_KP], ki=cs[_CS_KI], kd=cs[_CS_KD],
                    weights=w1.copy(), widths=b1.copy(), centres=c1.copy())

    # the Python interface (reset, step, last, state) comes from CompiledController
