"""The collocation pieces that are cached per sizes, checked against their definitions.

The residual, Jacobian blocks, phase condition and interpolation of ``Collocation``
(``normalform/continuation/_collocation.py``) reuse index arrays, the phase operator and
the Lagrange denominators cached per ``(n, NCOL, NTST)`` (they do not depend on the mesh,
and remeshing every few steps rebuilt them).  A cache filled for one discretisation and reused
for another of the same sizes must give that other one's numbers.  So every check runs on
two meshes of the same sizes (and on two models with different ``n`` and the same
``NCOL, NTST``), after the caches were filled by the first, and compares with a quantity
computed without them:

- the assembled Jacobian against central differences of the residual (which evaluates only
  ``f``, not the blocks);
- the phase gradient against the quadrature ``int <x, x_ref'> dtau`` written out from the
  values and derivatives at the Gauss points;
- the interval gather and the Lagrange values against direct indexing and
  :func:`~normalform.continuation._collocation.lagrange_matrices`.

Negative controls: the Jacobian or the Gram product of the *other* mesh (what a stale,
mesh-keyed cache would return) fails the same comparisons.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import normalform as nf
from normalform.continuation._collocation import Collocation, _reference_lagrange_values, lagrange_matrices
from normalform.equilibria._hopf_point import parameter_vector
from normalform.model import system_kernels

MODELS = Path(__file__).resolve().parent.parent / "models"
NTST, NCOL = 6, 4


def _discretisations(model: str, parameter: str):
    """Two discretisations of ``model`` with the same sizes on different non-uniform meshes."""
    s = nf.load_model(MODELS / model)
    rng = np.random.default_rng(len(model))
    out = []
    for _ in range(2):
        mesh = np.sort(np.concatenate([[0.0, 1.0], rng.random(NTST - 1)]))
        out.append(Collocation(system_kernels(s), parameter_vector(s), s.parameter_names.index(parameter), mesh,
                               NCOL))
    return out, rng


CASES = [("brusselator.toml", "B"), ("flutter_rig.py", "U")]


def _point(c: Collocation, rng) -> np.ndarray:
    u = 0.3 * rng.standard_normal(c.size)
    u[-2:] = (2.1, float(c.pvec[c.pindex]))
    return u


def _fd_jacobian(c: Collocation, u: np.ndarray, pg: np.ndarray) -> np.ndarray:
    """Central differences of the residual (collocation, periodicity, phase) in every unknown."""
    J = np.empty((c.size - 1, c.size))
    for i in range(c.size):
        e = np.zeros(c.size)
        e[i] = 1e-6 * max(1.0, abs(u[i]))
        J[:, i] = (c.residual(u + e, pg, 0.0) - c.residual(u - e, pg, 0.0)) / (2 * e[i])
    return J


@pytest.mark.parametrize("model,parameter", CASES)
def test_jacobian_matches_differences_of_the_residual_on_both_meshes(model, parameter):
    (c1, c2), rng = _discretisations(model, parameter)
    jac = {}
    for c in (c1, c2):  # c2 runs with every size-keyed cache already filled by c1
        u = _point(c, rng)
        pg = c.phase_gradient(c.split(_point(c, rng))[0])
        J = c.jacobian(u, pg).toarray()
        fd = _fd_jacobian(c, u, pg)
        scale = np.abs(fd).max()
        np.testing.assert_allclose(J, fd, rtol=0, atol=1e-6 * scale)
        jac[c] = (u, pg, fd, scale)
    # negative control: the other mesh's Jacobian at the same point is visibly wrong
    u, pg, fd, scale = jac[c2]
    assert np.abs(c1.jacobian(u, pg).toarray() - fd).max() > 1e-3 * scale


@pytest.mark.parametrize("model,parameter", CASES)
def test_phase_gradient_and_gram_are_the_quadratures_on_both_meshes(model, parameter):
    (c1, c2), rng = _discretisations(model, parameter)
    for c in (c1, c2):
        X, Xref = (c.split(_point(c, rng))[0] for _ in range(2))
        w = c.quad_weights
        dref = c.d_colloc(Xref) / np.repeat(c.h, NCOL)  # d x_ref / d tau at the Gauss points
        phase = float(np.sum(c.at_colloc(X) * dref * w))  # int <x, x_ref'> dtau
        flat = np.ascontiguousarray(X.T).ravel()
        assert c.phase_gradient(Xref) @ flat == pytest.approx(phase, rel=1e-12, abs=1e-14)
        inner = float(np.sum(c.at_colloc(X) * c.at_colloc(Xref) * w))  # int <x, x_ref> dtau
        assert c.inner_gradient(Xref) @ flat == pytest.approx(inner, rel=1e-12, abs=1e-14)
    # negative control: the Gram matrix (mesh-dependent) of the first mesh misses on the second
    other = c1._gram @ np.ascontiguousarray(Xref.T).ravel()
    assert abs(other @ flat - inner) > 1e-6 * abs(inner)


def test_interval_gather_and_lagrange_values_for_two_state_counts():
    (b1, _), rng = _discretisations("brusselator.toml", "B")
    (r1, _), _ = _discretisations("flutter_rig.py", "U")
    assert b1.n != r1.n  # same NCOL and NTST, different n: the gather index is keyed by all three
    for c in (b1, r1):
        U = rng.standard_normal((c.nnodes, c.n))
        for X in (U.T, np.ascontiguousarray(U.T)):  # the strided view split() gives, and a copy
            np.testing.assert_array_equal(c._interval_values(X), X[:, c._interval_nodes])
    s = np.concatenate([rng.random(50), np.linspace(0.0, 1.0, NCOL + 1)])  # including the nodes themselves
    L, _ = lagrange_matrices(np.linspace(0.0, 1.0, NCOL + 1), s, derivative=False)
    np.testing.assert_array_equal(_reference_lagrange_values(NCOL, s), L)
    np.testing.assert_array_equal(_reference_lagrange_values(NCOL, s[-NCOL - 1:]), np.eye(NCOL + 1))
    # evaluation at the node times reproduces the node values (the orbit the mesh adaptation moves)
    X = rng.standard_normal((b1.n, b1.nnodes))
    np.testing.assert_allclose(b1.evaluate(X, b1.node_times[:-1]), X[:, :-1], rtol=0, atol=1e-13)
