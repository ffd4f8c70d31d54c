"""The CNN trained with JAX and optax (cnn.backend=jax): its network and loss against the numpy ones, its
gradient against the numpy backward pass (two independent derivations of the same derivative), and a fit."""

from __future__ import annotations

import numpy as np
import pytest

jax = pytest.importorskip("jax")
import jax.numpy as jnp  # noqa: E402

from falldet.learn.detectors.cnn import CNNDetector  # noqa: E402
from falldet.learn.detectors.convnet import forward, init_params, layer_kernels, loss_and_gradient  # noqa: E402
from falldet.learn.detectors.convnet_jax import network, objective  # noqa: E402


@pytest.fixture
def problem():
    rng = np.random.default_rng(3)
    params = init_params(rng, 7, layer_kernels(10, 2, 3), 5, 6)
    x = rng.normal(size=(40, 10, 7))
    y = np.where(rng.random(40) > 0.5, 1.0, -1.0)
    weight = rng.uniform(0.5, 2.0, size=40)
    return params, x, y, weight


@pytest.mark.parametrize("loss", ["logistic", "squared"])
def test_the_jax_gradient_is_the_numpy_backward_pass(problem, loss) -> None:
    params, x, y, weight = problem
    value, (dcoefs, dints) = loss_and_gradient(params, x, y, weight, loss, alpha=1e-3)
    with jax.enable_x64(True):
        as64 = ([jnp.asarray(w) for w in params[0]], [jnp.asarray(b) for b in params[1]])
        jvalue, (jcoefs, jints) = jax.value_and_grad(objective)(as64, jnp.asarray(x), jnp.asarray(y),
                                                                jnp.asarray(weight), loss=loss, alpha=1e-3)
        z = network(as64, jnp.asarray(x), jnp, jax.lax)
    np.testing.assert_allclose(np.asarray(z), forward(params, x)[0], rtol=1e-12, atol=1e-12)
    assert float(jvalue) == pytest.approx(value, rel=1e-12)
    for mine, theirs in zip([*dcoefs, *dints], [*jcoefs, *jints], strict=True):
        np.testing.assert_allclose(mine, np.asarray(theirs), rtol=1e-9, atol=1e-12)


def test_a_jax_fit_learns_as_the_numpy_one_and_repeats() -> None:
    rng = np.random.default_rng(0)
    n, w, c = 4000, 10, 12
    X = rng.normal(size=(n, w * c))
    y = (X[:, ::c].sum(axis=1) + 0.5 * rng.normal(size=n) > 0).astype(int)  # channel 0 over the window decides
    fits = {b: CNNDetector(w, backend=b, n_epochs=10, random_state=0).fit(X, y) for b in ("numpy", "jax")}
    accuracy = {b: float((m.predict(X) == y).mean()) for b, m in fits.items()}
    assert accuracy["jax"] > 0.8 and abs(accuracy["jax"] - accuracy["numpy"]) < 0.02, accuracy
    again = CNNDetector(w, backend="jax", n_epochs=10, random_state=0).fit(X, y)
    np.testing.assert_array_equal(again.decision_function(X), fits["jax"].decision_function(X))
    assert all(a.dtype == np.float64 for a in fits["jax"].coefs_)  # scored by the numpy forward pass
