"""The CNN detectors' network trained with JAX and optax: the same network, loss and Adam as
:mod:`falldet.learn.detectors.convnet` (which keeps the numpy forward pass every fitted model scores with), its
gradients by JAX's autodiff and each minibatch step compiled once by XLA (``cnn.backend=jax``, the default; the
``nn`` extra: ``pip install falldet[nn]``).

The network (:func:`network`): ``n_conv`` valid conv1d + ReLU layers (``lax.conv_general_dilated``, stride 1),
global average over time, a dense ReLU layer and one linear output, on windows ``(n, n_window, channels)``. The
minibatches are the numpy trainer's: the same seeded shuffles of the generator passed in. Training runs in
float32 (what XLA on a CPU is fast in); the fitted parameters come back as float64 numpy arrays, so a fitted model
scores with the numpy forward pass, saves with skops, and runs online as before.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from falldet.errors import ConfigError
from falldet.learn.detectors.convnet import Params


def require_jax() -> tuple[Any, Any, Any]:
    """``(jax, jax.numpy, optax)``; a ConfigError naming the extra when they are not installed."""
    try:
        import jax
        import jax.numpy as jnp
        import optax
    except ImportError:
        raise ConfigError("cnn.backend=jax needs JAX and optax: pip install 'falldet[nn]' (or cnn.backend=numpy)") \
            from None
    return jax, jnp, optax


def network(params: Params, x: Any, jnp: Any, lax: Any) -> Any:
    """The output ``z`` (n,) of windows ``x`` (n, n_window, channels): :func:`~falldet.learn.detectors.convnet.forward`
    in JAX (kernels ``(c_in, k, c_out)`` as there)."""
    coefs, intercepts = params
    n_conv = len(coefs) - 2
    h = x
    for w, b in zip(coefs[:n_conv], intercepts[:n_conv], strict=True):
        conv = lax.conv_general_dilated(h, jnp.transpose(w, (1, 0, 2)), (1,), "VALID",
                                        dimension_numbers=("NWC", "WIO", "NWC"))
        h = jnp.maximum(conv + b, 0.0)
    dense = jnp.maximum(h.mean(axis=1) @ coefs[-2] + intercepts[-2], 0.0)
    return dense @ coefs[-1][:, 0] + intercepts[-1][0]


def objective(params: Params, x: Any, y: Any, weight: Any, *, loss: str, alpha: float) -> Any:
    """The numpy trainer's loss: the weighted mean of ``log(1 + exp(-y z))`` (logistic) or ``(z - y)^2 / 2``
    (squared), plus ``alpha / 2`` times the squared norm of the weights."""
    jax, jnp, _ = require_jax()
    z = network(params, x, jnp, jax.lax)
    per_sample = jnp.logaddexp(0.0, -y * z) if loss == "logistic" else 0.5 * (z - y) ** 2
    penalty = 0.5 * alpha * sum(jnp.sum(w * w) for w in params[0])
    return weight @ per_sample / weight.sum() + penalty


def train_jax(params: Params, x: np.ndarray, y: np.ndarray, weight: np.ndarray, *, loss: str, alpha: float,
              n_epochs: int, batch_size: int, learning_rate: float, rng: np.random.Generator) -> list[float]:
    """:func:`~falldet.learn.detectors.convnet.train` with JAX (module doc): ``params`` updated in place (float64
    numpy), the mean training loss of each epoch returned."""
    jax, jnp, optax = require_jax()
    as32 = [[jnp.asarray(a, dtype=jnp.float32) for a in part] for part in params]
    state = (as32[0], as32[1])
    optimizer = optax.adam(learning_rate)
    opt_state = optimizer.init(state)

    @jax.jit
    def step(p, s, xb, yb, wb):
        value, grads = jax.value_and_grad(objective)(p, xb, yb, wb, loss=loss, alpha=alpha)
        updates, s = optimizer.update(grads, s, p)
        return optax.apply_updates(p, updates), s, value

    x32, y32, w32 = (jnp.asarray(a, dtype=jnp.float32) for a in (x, y, weight))
    history, n = [], x.shape[0]
    for _ in range(n_epochs):
        order = rng.permutation(n)
        losses = []
        for start in range(0, n, batch_size):
            rows = jnp.asarray(order[start: start + batch_size])
            state, opt_state, value = step(state, opt_state, x32[rows], y32[rows], w32[rows])
            losses.append(value)
        history.append(float(np.mean(np.asarray(jnp.stack(losses)))))
    for part, fitted in zip(params, state, strict=True):
        for i, array in enumerate(fitted):
            part[i][...] = np.asarray(array, dtype=np.float64)
    return history


__all__ = ["network", "objective", "require_jax", "train_jax"]
