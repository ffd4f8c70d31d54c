"""A small 1D convolutional network written in numpy: forward pass, backward pass, Adam; what the CNN detectors train.

The network reads windows ``x`` of shape ``(n, n_window, n_channels)`` (oldest sample first):

    conv1d (valid, stride 1) + ReLU, ``n_conv`` times  ->  global average over time  ->
    dense + ReLU  ->  one linear output ``z`` (n,)

Parameters are two lists, as scikit-learn's MLP keeps them: ``coefs`` (conv kernels of shape
``(c_in, k, c_out)``, then the dense ``(c, hidden)`` and output ``(hidden, 1)`` matrices) and
``intercepts`` (one bias vector per layer). Everything is float64 and every random draw comes
from the generator passed in, so a fit is repeatable bit for bit on one machine.

Losses (:data:`LOSSES`): ``logistic`` for labels ``y`` in {-1, +1}, ``log(1 + exp(-y z))``, and
``squared`` for a real target, ``(z - y)^2 / 2``; both averaged with sample weights, plus
``alpha / 2`` times the squared norm of the weights (not the biases).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

Params = tuple[list[np.ndarray], list[np.ndarray]]


def layer_kernels(n_window: int, n_conv: int, kernel_size: int) -> list[int]:
    """Each conv layer's kernel length: ``kernel_size``, shortened where the window would run out (length >= 1)."""
    kernels, length = [], n_window
    for _ in range(n_conv):
        k = max(1, min(kernel_size, length))
        kernels.append(k)
        length -= k - 1
    return kernels


def init_params(rng: np.random.Generator, n_channels: int, kernels: list[int], n_filters: int, hidden: int) -> Params:
    """He-normal weights (variance 2 / fan-in; 1 / fan-in for the linear output), zero biases."""
    shapes, c_in = [], n_channels
    for k in kernels:
        shapes.append((c_in, k, n_filters))
        c_in = n_filters
    shapes += [(c_in, hidden), (hidden, 1)]
    coefs, intercepts = [], []
    for i, shape in enumerate(shapes):
        fan_in = int(np.prod(shape[:-1]))
        gain = 1.0 if i == len(shapes) - 1 else 2.0
        coefs.append(rng.normal(0.0, np.sqrt(gain / fan_in), size=shape))
        intercepts.append(np.zeros(shape[-1]))
    return coefs, intercepts


def _conv(x: np.ndarray, w: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Valid conv1d: ``x`` (n, L, c_in), ``w`` (c_in, k, c_out) -> (n, L - k + 1, c_out) and the patches."""
    c_in, k, c_out = w.shape
    patches = sliding_window_view(x, k, axis=1).reshape(-1, c_in * k)  # rows (n, t), columns (c_in, k)
    out = patches @ w.reshape(c_in * k, c_out) + b
    return out.reshape(x.shape[0], x.shape[1] - k + 1, c_out), patches


def _conv_backward(dout: np.ndarray, patches: np.ndarray, w: np.ndarray, x_shape: tuple[int, ...],
                   need_dx: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Gradients of :func:`_conv` with respect to ``w``, ``b`` and (if ``need_dx``) ``x``."""
    c_in, k, c_out = w.shape
    d2 = dout.reshape(-1, c_out)
    dw = (patches.T @ d2).reshape(w.shape)
    db = d2.sum(axis=0)
    if not need_dx:
        return dw, db, None
    n, length, _ = x_shape
    out_len = length - k + 1
    dpatches = (d2 @ w.reshape(c_in * k, c_out).T).reshape(n, out_len, c_in, k)
    dx = np.zeros(x_shape)
    for j in range(k):
        dx[:, j : j + out_len, :] += dpatches[:, :, :, j]
    return dw, db, dx


def forward(params: Params, x: np.ndarray, *, keep: bool = False) -> tuple[np.ndarray, list]:
    """The output ``z`` (n,) of windows ``x`` (n, n_window, n_channels), and (``keep``) what backward needs."""
    coefs, intercepts = params
    n_conv = len(coefs) - 2
    cache: list = []
    h = x
    for w, b in zip(coefs[:n_conv], intercepts[:n_conv], strict=True):
        pre, patches = _conv(h, w, b)
        if keep:
            cache.append((h.shape, patches, pre > 0))
        h = np.maximum(pre, 0.0)
    pooled = h.mean(axis=1)
    pre = pooled @ coefs[-2] + intercepts[-2]
    dense = np.maximum(pre, 0.0)
    z = dense @ coefs[-1][:, 0] + intercepts[-1][0]
    if keep:
        cache.append((h.shape[1], pooled, pre > 0, dense))
    return z, cache


def backward(params: Params, cache: list, dz: np.ndarray) -> Params:
    """Gradients of ``sum(dz * z)`` with respect to every coefficient and intercept (same layout as ``params``)."""
    coefs, _ = params
    n_conv = len(coefs) - 2
    length, pooled, dense_on, dense = cache[-1]
    dcoefs: list[np.ndarray] = [np.empty(0)] * len(coefs)
    dints: list[np.ndarray] = [np.empty(0)] * len(coefs)
    dcoefs[-1] = (dense.T @ dz)[:, None]
    dints[-1] = np.array([dz.sum()])
    dpre = np.outer(dz, coefs[-1][:, 0]) * dense_on
    dcoefs[-2] = pooled.T @ dpre
    dints[-2] = dpre.sum(axis=0)
    dpooled = dpre @ coefs[-2].T
    dh = np.broadcast_to(dpooled[:, None, :] / length, (dpooled.shape[0], length, dpooled.shape[1]))
    for i in range(n_conv - 1, -1, -1):
        x_shape, patches, on = cache[i]
        dw, db, dx = _conv_backward(dh * on, patches, coefs[i], x_shape, need_dx=i > 0)
        dcoefs[i], dints[i] = dw, db
        dh = dx
    return dcoefs, dints


def _logistic(z: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample ``log(1 + exp(-y z))`` and its derivative in ``z`` (stable for large |z|)."""
    m = -y * z
    loss = np.logaddexp(0.0, m)
    return loss, -y * np.exp(m - loss)  # -y * sigmoid(m)


def _squared(z: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample ``(z - y)^2 / 2`` and its derivative ``z - y``."""
    r = z - y
    return 0.5 * r * r, r


#: name -> per-sample loss and its derivative in the output
LOSSES: dict[str, Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]] = {
    "logistic": _logistic, "squared": _squared}


def loss_and_gradient(params: Params, x: np.ndarray, y: np.ndarray, weight: np.ndarray, loss: str,
                      alpha: float) -> tuple[float, Params]:
    """The weighted mean loss plus ``alpha / 2 |W|^2`` on a batch, and its gradient."""
    z, cache = forward(params, x, keep=True)
    per_sample, dloss = LOSSES[loss](z, y)
    total = weight.sum()
    value = float(weight @ per_sample) / total
    dcoefs, dints = backward(params, cache, weight * dloss / total)
    coefs = params[0]
    value += 0.5 * alpha * sum(float(np.sum(w * w)) for w in coefs)
    dcoefs = [dw + alpha * w for dw, w in zip(dcoefs, coefs, strict=True)]
    return value, (dcoefs, dints)


@dataclass
class Adam:
    """Adam (Kingma and Ba 2015) on a list of arrays, updated in place."""

    learning_rate: float = 1e-3
    beta1: float = 0.9
    beta2: float = 0.999
    eps: float = 1e-8

    def __post_init__(self) -> None:
        self._m: list[np.ndarray] | None = None
        self._v: list[np.ndarray] = []
        self._t = 0

    def step(self, params: list[np.ndarray], grads: list[np.ndarray]) -> None:
        """One update of every array of ``params`` by its gradient."""
        if self._m is None:
            self._m = [np.zeros_like(p) for p in params]
            self._v = [np.zeros_like(p) for p in params]
        self._t += 1
        lr = self.learning_rate * np.sqrt(1.0 - self.beta2**self._t) / (1.0 - self.beta1**self._t)
        for p, g, m, v in zip(params, grads, self._m, self._v, strict=True):
            m *= self.beta1
            m += (1.0 - self.beta1) * g
            v *= self.beta2
            v += (1.0 - self.beta2) * g * g
            p -= lr * m / (np.sqrt(v) + self.eps)


def train(params: Params, x: np.ndarray, y: np.ndarray, weight: np.ndarray, *, loss: str, alpha: float,
          n_epochs: int, batch_size: int, learning_rate: float, rng: np.random.Generator) -> list[float]:
    """Minibatch Adam over ``n_epochs`` seeded shuffles of the data; ``params`` updated in place.

    Returns the mean training loss of each epoch (over its batches).
    """
    flat = [*params[0], *params[1]]
    n_coefs = len(params[0])
    adam = Adam(learning_rate)
    history = []
    n = x.shape[0]
    for _ in range(n_epochs):
        order = rng.permutation(n)
        losses = []
        for start in range(0, n, batch_size):
            rows = order[start : start + batch_size]
            value, (dcoefs, dints) = loss_and_gradient((flat[:n_coefs], flat[n_coefs:]), x[rows], y[rows],
                                                       weight[rows], loss, alpha)
            adam.step(flat, [*dcoefs, *dints])
            losses.append(value)
        history.append(float(np.mean(losses)))
    return history


__all__ = ["LOSSES", "Adam", "Params", "backward", "forward", "init_params", "layer_kernels", "loss_and_gradient",
           "train"]
