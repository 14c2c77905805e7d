"""The Gaussian RBF network of the RBF-tuned PID (Eqs. 39-48, 58), compiled.

The network
-----------
Hidden layer ``h_j = exp(-|x - c_j|^2 / (2 b_j^2))`` (Eq. 40 read with 2 b^2, see docs/model.md),
linear output ``y_m = sum_j w_j h_j`` (Eq. 41), index ``J = (y - y_m)^2 / 2`` (Eq. 42, y the
plant output the network learns). Negative gradients of J (Eqs. 43, 45 with the missing h_j
restored, 47)::

    dw_j  = e_m h_j
    db_j  = e_m w_j h_j |x - c_j|^2 / b_j^3
    dc_ji = e_m w_j h_j (x_i - c_ji) / b_j^2,        e_m = y - y_m

each applied with learning rate eta and momentum alpha (Eqs. 44, 46, 48):
``theta(k) = theta(k-1) + eta d_theta + alpha (theta(k-1) - theta(k-2))`` (an optional second
momentum term ``alpha2 (theta(k-2) - theta(k-3))`` reproduces the book versions that have one).
The Jacobian estimate (Eq. 58) is ``d y_m / d x_1 = sum_j w_j h_j (c_j1 - x_1) / b_j^2``.
"""
from __future__ import annotations

import math

import numpy as np

from .._checks import flag, in_range, integer, number
from .._jit import jit
from ..model.valve import U_CENTRE

__all__ = ["RBFNetwork", "default_network_init", "net_hidden", "net_gradients", "net_learn",
           "net_jacobian", "sq_dist"]


# --------------------------------------------------------------------------------------------
# compiled network arithmetic (used by RBFNetwork, by rbf_step and thus inside simulate's loop)
# --------------------------------------------------------------------------------------------

@jit(inline="always")
def sq_dist(x, c, j):
    """|x - c_j|^2, the squared distance of input x from centre j (Eq. 40)."""
    d2 = 0.0
    for i in range(c.shape[1]):
        d = x[i] - c[j, i]
        d2 += d * d
    return d2


@jit
def net_hidden(x, c, b, h):
    """Hidden outputs h_j = exp(-|x - c_j|^2 / (2 b_j^2)) (Eq. 40) written into h.

    x (n,), c (m, n), b (m,), h (m,) out."""
    for j in range(c.shape[0]):
        h[j] = math.exp(-sq_dist(x, c, j) / (2.0 * b[j] * b[j]))


@jit
def net_gradients(x, y, w, c, b, dw, db, dc):
    """Negative gradients of J = (y - y_m)^2 / 2 at (w, c, b) into dw, db, dc; returns y_m."""
    m, n = c.shape
    ym = 0.0
    for j in range(m):
        d2 = sq_dist(x, c, j)
        hj = math.exp(-d2 / (2.0 * b[j] * b[j]))
        dw[j] = hj        # scaled by e_m below, once y_m is known
        db[j] = d2
        ym += w[j] * hj
    em = y - ym
    for j in range(m):
        hj = dw[j]
        d2 = db[j]
        dw[j] = em * hj
        db[j] = em * w[j] * hj * d2 / (b[j] * b[j] * b[j])
        for i in range(n):
            dc[j, i] = em * w[j] * hj * (x[i] - c[j, i]) / (b[j] * b[j])
    return ym


@jit
def net_learn(x, y, w1, w2, w3, b1, b2, b3, c1, c2, c3, h, eta, alpha, alpha2, sequential):
    """One learning step (Eqs. 42-48) in place; returns y_m (the output before learning).

    On entry ``w1, b1, c1`` hold theta(k-1) (the current network), ``w2, ...`` theta(k-2) and
    ``w3, ...`` theta(k-3); on return they are shifted by one sample (``w1`` = theta(k)). ``h``
    receives the hidden outputs of the forward pass (old c, b). With ``sequential`` the width
    gradient uses the new w_j and the centre gradient the new w_j and b_j (Liu's program);
    otherwise all gradients are taken at theta(k-1)."""
    m, n = c1.shape
    ym = 0.0
    for j in range(m):
        h[j] = math.exp(-sq_dist(x, c1, j) / (2.0 * b1[j] * b1[j]))
        ym += w1[j] * h[j]
    em = y - ym
    for j in range(m):
        d2 = sq_dist(x, c1, j)
        hj = h[j]
        w_old = w1[j]
        w_new = w_old + eta * em * hj + alpha * (w_old - w2[j]) + alpha2 * (w2[j] - w3[j])
        wg = w_new if sequential else w_old
        b_old = b1[j]
        b_new = (b_old + eta * em * wg * hj * d2 / (b_old * b_old * b_old)
                 + alpha * (b_old - b2[j]) + alpha2 * (b2[j] - b3[j]))
        bg = b_new if sequential else b_old
        for i in range(n):
            c_old = c1[j, i]
            c_new = (c_old + eta * em * wg * hj * (x[i] - c_old) / (bg * bg)
                     + alpha * (c_old - c2[j, i]) + alpha2 * (c2[j, i] - c3[j, i]))
            c3[j, i] = c2[j, i]
            c2[j, i] = c_old
            c1[j, i] = c_new
        w3[j] = w2[j]
        w2[j] = w_old
        w1[j] = w_new
        b3[j] = b2[j]
        b2[j] = b_old
        b1[j] = b_new
    return ym


@jit
def net_jacobian(x, w, c, b, h):
    """Eq. 58: sum_j w_j h_j (c_j1 - x_1) / b_j^2 with the given h (d y_m / d x_1 when h is the
    hidden output of (c, b) at x)."""
    m = w.shape[0]
    jac = 0.0
    for j in range(m):
        jac += w[j] * h[j] * (c[j, 0] - x[0]) / (b[j] * b[j])
    return jac


# --------------------------------------------------------------------------------------------
# the network in Python (the same compiled arithmetic)
# --------------------------------------------------------------------------------------------

#: Largest magnitude of an initial centre, width or weight, and the smallest width, in the
#: inputs' (outputs') units: the learning steps square and cube them (b^2, b^3 divide in
#: Eqs. 40-47), which must stay normal floats, not overflow to inf or underflow to 0.
VALUE_MAX, WIDTH_MIN = 1e100, 1e-100


def _array(name, value, shape):
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number or an array of numbers, got "
                        f"{type(value).__name__}") from None
    if arr.ndim == 0 and len(shape) == 1:
        arr = np.full(shape, float(arr))
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if np.any(np.abs(arr) > VALUE_MAX):
        raise ValueError(f"{name} must be within +/-{VALUE_MAX:g} (their squares must stay "
                         f"finite), got {arr.tolist()}")
    return arr


class RBFNetwork:
    """Gaussian RBF network with online gradient learning and momentum (Eqs. 39-48, 58).

    Parameters
    ----------
    n_inputs : int
        Number of inputs n (>= 1).
    n_neurons : int
        Number of hidden neurons m (>= 1).
    centres : array_like, shape (n_neurons, n_inputs), optional
        Initial centres c_j, in the units of the inputs. Default zeros.
    widths : float or array_like, shape (n_neurons,), optional
        Initial widths b_j, in the units of the inputs, in [:data:`WIDTH_MIN`,
        :data:`VALUE_MAX`] (1e-100 to 1e100; centres and weights within +/- 1e100). Default 1.
    weights : float or array_like, shape (n_neurons,), optional
        Initial output weights w_j, in the units of the output. Default 0.
    lr : float
        Learning rate eta (>= 0). Default 0.1.
    momentum : float
        Momentum factor alpha in [0, 1). Default 0.
    momentum2 : float
        Second momentum factor on theta(k-2) - theta(k-3), in [0, 1). Default 0 (the paper and
        the issue's program have none; some printings of Liu's program use 0.01).
    sequential : bool
        Update w, then b with the new w, then c with the new w and b (Liu's program) instead
        of taking all gradients at the old parameters (Eqs. 43-47). Default False.

    Examples
    --------
    >>> import numpy as np
    >>> net = RBFNetwork(2, 3, centres=[[-1, 0], [0, 0], [1, 0]], widths=1.0, weights=0.0,
    ...                  lr=0.5)
    >>> x = np.array([0.0, 0.0])
    >>> out = net.update(x, 1.0)           # learn y = 1 at x = 0
    >>> round(out["ym"], 6), round(net.output(x), 6)    # 0.5 * sum(h^2) = 0.5 + 1/e
    (0.0, 0.867879)
    >>> round(net.jacobian(x), 6)            # d ym / d x_1 of the updated network
    0.0
    """

    def __init__(self, n_inputs: int, n_neurons: int, centres=None, widths=None, weights=None,
                 lr: float = 0.1, momentum: float = 0.0, momentum2: float = 0.0,
                 sequential: bool = False):
        self.n_inputs = integer("n_inputs", n_inputs, minimum=1)
        self.n_neurons = integer("n_neurons", n_neurons, minimum=1)
        m, n = self.n_neurons, self.n_inputs
        c0 = np.zeros((m, n)) if centres is None else _array("centres", centres, (m, n))
        b0 = np.ones(m) if widths is None else _array("widths", widths, (m,))
        if np.any(b0 < WIDTH_MIN):
            raise ValueError(f"widths must be >= {WIDTH_MIN:g} (> 0; the learning divides by "
                             f"b^2 and b^3, Eqs. 40-47), got {b0.tolist()}")
        w0 = np.zeros(m) if weights is None else _array("weights", weights, (m,))
        self.lr = number("lr", lr, nonneg=True)
        self.momentum = in_range("momentum", momentum, 0.0, 1.0, hi_open=True)
        self.momentum2 = in_range("momentum2", momentum2, 0.0, 1.0, hi_open=True)
        self.sequential = flag("sequential", sequential)
        self._init = (c0, b0, w0)
        self.reset()

    def reset(self) -> None:
        """Back to the initial centres, widths and weights (and no momentum history)."""
        c0, b0, w0 = self._init
        self._w = [w0.copy() for _ in range(3)]
        self._b = [b0.copy() for _ in range(3)]
        self._c = [c0.copy() for _ in range(3)]
        self._h = np.zeros(self.n_neurons)

    def __repr__(self):
        return (f"RBFNetwork(n_inputs={self.n_inputs}, n_neurons={self.n_neurons}, "
                f"lr={self.lr:g}, momentum={self.momentum:g})")

    @property
    def centres(self) -> np.ndarray:
        """Current centres c, shape (n_neurons, n_inputs) (a copy)."""
        return self._c[0].copy()

    @property
    def widths(self) -> np.ndarray:
        """Current widths b, shape (n_neurons,) (a copy)."""
        return self._b[0].copy()

    @property
    def weights(self) -> np.ndarray:
        """Current output weights w, shape (n_neurons,) (a copy)."""
        return self._w[0].copy()

    @property
    def initial(self) -> dict:
        """The initial centres, widths and weights (copies)."""
        c0, b0, w0 = self._init
        return dict(centres=c0.copy(), widths=b0.copy(), weights=w0.copy())

    @property
    def settings(self) -> dict:
        """JSON-able description (initial values and learning settings)."""
        c0, b0, w0 = self._init
        return dict(type="RBFNetwork", n_inputs=self.n_inputs, n_neurons=self.n_neurons,
                    centres=c0.tolist(), widths=b0.tolist(), weights=w0.tolist(), lr=self.lr,
                    momentum=self.momentum, momentum2=self.momentum2,
                    sequential=self.sequential)

    def _x(self, x):
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_inputs,):
            raise ValueError(f"x must have shape ({self.n_inputs},), got {x.shape}")
        return x

    def hidden(self, x) -> np.ndarray:
        """Hidden-layer outputs h (Eq. 40) at input x."""
        h = np.empty(self.n_neurons)
        net_hidden(self._x(x), self._c[0], self._b[0], h)
        return h

    def output(self, x) -> float:
        """Network output y_m = sum_j w_j h_j (Eq. 41) at input x: the sum in neuron order,
        as the compiled learning step forms it (bit for bit; a BLAS dot product would sum
        in an order that depends on the machine's kernel)."""
        ym = 0.0
        for wj, hj in zip(self._w[0].tolist(), self.hidden(x).tolist()):
            ym += wj * hj
        return ym

    def gradients(self, x, y: float):
        """Negative gradients (dw, db, dc) of J = (y - y_m)^2 / 2 at the current parameters.

        The corrected Eqs. 43, 47, 45; no learning rate, no update."""
        m, n = self.n_neurons, self.n_inputs
        dw, db, dc = np.empty(m), np.empty(m), np.empty((m, n))
        net_gradients(self._x(x), float(y), self._w[0], self._c[0], self._b[0], dw, db, dc)
        return dw, db, dc

    def update(self, x, y: float) -> dict:
        """One online learning step towards target y at input x (Eqs. 42-48).

        Returns
        -------
        dict
            ``ym`` (output before the step), ``em`` = y - ym, ``h`` (hidden outputs of the
            forward pass, old c and b)."""
        x = self._x(x)
        w, b, c = self._w, self._b, self._c
        ym = net_learn(x, float(y), w[0], w[1], w[2], b[0], b[1], b[2], c[0], c[1], c[2],
                       self._h, self.lr, self.momentum, self.momentum2, self.sequential)
        return dict(ym=float(ym), em=float(y) - float(ym), h=self._h.copy())

    def jacobian(self, x, h=None) -> float:
        """Eq. 58: d y_m / d x_1 at input x.

        With ``h=None`` the hidden outputs are recomputed from the current centres and widths
        (the exact derivative); pass the h of an earlier forward pass to mix as Liu's program
        does."""
        x = self._x(x)
        h = self.hidden(x) if h is None else _array("h", h, (self.n_neurons,))
        return float(net_jacobian(x, self._w[0], self._c[0], self._b[0], h))


def default_network_init(n_neurons: int, first_input: str = "du", y_range: float = 0.09):
    """The default initial centres, widths and weights of the servo's network.

    Neuron j gets weight w_j = y_j [m], y_j evenly spread over [-y_range, y_range], centre
    ``[x1_rest + sgn(w_j) b_j, y_j, y_j]`` and width b_j = the spacing of the y_j [m]
    (reasons in :class:`RBFTunedPID`). x1_rest is 0 V for ``first_input="du"`` and 5 V (the
    valve centre) for ``"u"``.

    Parameters
    ----------
    n_neurons : int
        Number of neurons m.
    first_input : {"du", "u"}
        Whether the first network input is du(k-1) or u(k-1).
    y_range : float
        Half-range of the position centres [m]. Default 0.09 (the reference amplitude).

    Returns
    -------
    centres : ndarray, shape (m, 3)
        [V, m, m].
    widths : ndarray, shape (m,)
        [m] (and [V] in the first coordinate: one width per neuron, Eq. 40).
    weights : ndarray, shape (m,)
        [m].

    Examples
    --------
    >>> c, b, w = default_network_init(3)
    >>> c.tolist()
    [[-0.09, -0.09, -0.09], [0.0, 0.0, 0.0], [0.09, 0.09, 0.09]]
    >>> b.tolist(), w.tolist()
    ([0.09, 0.09, 0.09], [-0.09, 0.0, 0.09])
    """
    m = integer("n_neurons", n_neurons, minimum=1)
    y_range = number("y_range", y_range, "m", positive=True)
    y_c = np.linspace(-y_range, y_range, m) if m > 1 else np.zeros(1)
    spacing = 2.0 * y_range / (m - 1) if m > 1 else y_range
    widths = np.full(m, spacing)
    rest = U_CENTRE if first_input == "u" else 0.0
    centres = np.column_stack([rest + np.sign(y_c) * widths, y_c, y_c])
    weights = y_c.copy()
    return centres, widths, weights
