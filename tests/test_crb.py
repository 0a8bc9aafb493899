"""hyperfix.crb against an independent numpy Fisher-information computation, and Monte Carlo."""

from __future__ import annotations

import hyperfix
import numpy as np
import pytest
from conftest import SEED, noiseless_instance
from hyperfix import InputError


def units(r: np.ndarray, s: np.ndarray) -> np.ndarray:
    d = s - r
    return d / np.linalg.norm(d, axis=1, keepdims=True)


@pytest.mark.parametrize("dim", [2, 3])
def test_pair_noise_bound_matches_numpy(dim: int) -> None:
    rng = np.random.default_rng(SEED + dim)
    r, s = noiseless_instance(rng, 7, dim)
    sigma = 0.02
    i, j = np.triu_indices(7, 1)
    u = units(r, s)
    g = u[i] - u[j]
    expected = np.linalg.inv(g.T @ g / sigma**2)
    b = hyperfix.crb(r, s, sigma)
    assert b.status == "ok" and b.noise == "pairs" and b.sigma == sigma
    np.testing.assert_allclose(b.matrix, expected, rtol=1e-9)
    assert b.rmse == pytest.approx(np.sqrt(np.trace(expected)), rel=1e-12)
    w, _v = np.linalg.eigh(expected)
    np.testing.assert_allclose(b.axes, np.sqrt(w[::-1]), rtol=1e-9)
    # directions: unit columns with matrix @ d_k = axes_k^2 d_k
    for k in range(dim):
        np.testing.assert_allclose(
            b.matrix @ b.directions[:, k], b.axes[k] ** 2 * b.directions[:, k], atol=1e-12
        )
    # a subset of pairs
    sub = np.array([[0, 1], [0, 2], [3, 1], [4, 5], [6, 0]])
    g = u[sub[:, 0]] - u[sub[:, 1]]
    np.testing.assert_allclose(
        hyperfix.crb(r, s, sigma, pairs=sub).matrix, np.linalg.inv(g.T @ g / sigma**2), rtol=1e-9
    )
    assert "CrbResult(ok, rmse" in repr(b)


def test_arrival_noise_bound_is_the_reference_vector_with_correlated_noise() -> None:
    rng = np.random.default_rng(SEED + 5)
    r, s = noiseless_instance(rng, 6, 3)
    sigma = 0.01
    u = units(r, s)
    g = u[1:] - u[0]
    q = sigma**2 * (np.eye(5) + np.ones((5, 5)))
    expected = np.linalg.inv(g.T @ np.linalg.inv(q) @ g)
    b = hyperfix.crb(r, s, sigma, noise="arrivals")
    np.testing.assert_allclose(b.matrix, expected, rtol=1e-9)
    # arrival noise on all sensors is worth less than C(N, 2) independent pairs
    assert b.rmse > hyperfix.crb(r, s, sigma, noise="pairs").rmse


def test_unobservable_geometry_and_errors() -> None:
    r = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    b = hyperfix.crb(r, [5.0, 0.0], 0.01)
    assert b.status == "unobservable" and np.isinf(b.rmse) and not b.ok
    with pytest.raises(InputError, match="sigma"):
        hyperfix.crb(r, [0.5, 1.0], 0.0)
    with pytest.raises(InputError, match="coincides with"):
        hyperfix.crb(r, [1.0, 0.0], 0.01)
    with pytest.raises(InputError, match="expected 2 coordinates"):
        hyperfix.crb(r, [1.0, 0.0, 3.0], 0.01)
    with pytest.raises(InputError, match=r"pairs\[1\]: i == j"):
        hyperfix.crb(r, [0.5, 1.0], 0.01, pairs=[[0, 1], [2, 2]])
    with pytest.raises(InputError, match=r"pairs: expected shape \(P, 2\)"):
        hyperfix.crb(r, [0.5, 1.0], 0.01, pairs=[0, 1])
    with pytest.raises(InputError, match="not a sensor index"):
        hyperfix.crb(r, [0.5, 1.0], 0.01, pairs=[[0, 3]])
    with pytest.raises(InputError, match="unknown noise model"):
        hyperfix.crb(r, [0.5, 1.0], 0.01, noise="gaussian")


def test_ml_monte_carlo_rmse_is_within_10_percent_of_the_crb() -> None:
    """Seeded Monte Carlo at one source of the room (400 trials, sigma 1 cm, all 66 pairs)."""
    rng = np.random.default_rng(SEED + 11)
    r = hyperfix.simulate(frames=1, seed=SEED).sensors.positions
    s = np.array([1.3, 2.9, 0.8])
    sigma, trials = 0.01, 400
    i, j = np.triu_indices(12, 1)
    d = np.linalg.norm(r - s, axis=1)
    z = (d[i] - d[j])[None, :] + sigma * rng.standard_normal((trials, len(i)))
    t = hyperfix.TdoaTable(
        np.repeat(np.arange(trials), len(i)), np.tile(i, trials), np.tile(j, trials), z.ravel()
    )
    res = hyperfix.locate(r, t, method="ml")
    assert res.ok.all()
    rmse = np.sqrt(np.mean(np.sum((res.position - s) ** 2, axis=1)))
    bound = hyperfix.crb(r, s, sigma).rmse
    assert abs(rmse / bound - 1.0) < 0.10, f"seed {SEED}: RMSE/CRB = {rmse / bound:.3f}"
