"""Generalised modal analysis (paper 000, Sections 2-3.2, Section 5 (88)-(95)): Jordan chains, U, V, b1."""

import warnings

import numpy as np
import pytest
import sympy as sp

from normalform.control import (
    jordan_chains,
    jordan_chains_exact,
    modal_controllability,
    puiseux_coefficient,
)
from normalform.control._jordan import admissible_transform  # the chains' freedom, for the invariance checks
from normalform.errors import ControlDesignError, IllConditionedWarning, ModelError

import test_control_data as D


def test_model_matrix_matches_88():
    A = D.jacobian(D.P_PAPER)
    np.testing.assert_allclose(A, D.A_88, atol=6e-9)  # 8 printed decimals
    np.testing.assert_allclose(D.B_INPUT, D.B_95, atol=6e-7)


def test_critical_eigenvalue_is_double_defective():
    assert float(D.P_CRITICAL_EXACT) == pytest.approx(D.P_C, rel=1e-15)
    basis = jordan_chains(D.jacobian(D.P_C))
    assert [b.size for b in basis.blocks] == [2, 2]
    assert not basis.is_semisimple
    lam = basis.blocks[0].eigenvalue
    assert lam.imag == pytest.approx(D.LAMBDA_C, rel=1e-13)
    assert abs(lam.real) < 1e-13
    assert basis.blocks[1].eigenvalue == pytest.approx(np.conj(lam), abs=1e-15)
    # printed (90)-(91): 0.67318887j, computed at the printed p = 1.32567735 (exact p_c gives 0.673188876)
    lam_paper = jordan_chains(D.jacobian(D.P_PAPER), tol=1e-6).blocks[0].eigenvalue
    assert lam_paper.imag == pytest.approx(0.67318887, abs=5e-9)
    # rank decisions were clear-cut: decisive singular value at rounding level, the other O(0.1)
    s1 = basis.rank_singular_values[0][0]
    assert s1[-1] < 1e-14 and s1[0] > 0.1


def test_chains_satisfy_definitions():
    A = D.jacobian(D.P_C)
    for norm in ("unit", "paper", "none"):
        B = jordan_chains(A, normalization=norm)
        U, V, J = B.U, B.V, B.J
        assert np.linalg.norm(A @ U - U @ J) < 1e-14 * np.linalg.norm(U)
        assert np.linalg.norm(A.T @ V - V @ J.conj().T) < 1e-13 * np.linalg.norm(V)  # A^H V = V J^H (22)
        assert np.linalg.norm(V.conj().T @ U - np.eye(4)) < 1e-13
        lam = J[0, 0]
        np.testing.assert_allclose((A - lam * np.eye(4)) @ U[:, 1], U[:, 0], atol=1e-14)
        np.testing.assert_allclose(U[:, 2:], U[:, :2].conj(), atol=0)  # conjugate block
        assert B.condition < 10


def test_numpy_eig_is_bad_at_pc_but_chains_are_fine():
    # the reason the chains are never taken from numpy.linalg.eig (it splits the double eigenvalue by ~1e-8)
    A = D.jacobian(D.P_C)
    w, X = np.linalg.eig(A)
    assert np.linalg.cond(X) > 1e6
    assert jordan_chains(A).condition < 10


def test_paper_normalisation_reproduces_92():
    # at the exact p_c the printed U, V (made at p = 1.32567735) agree to ~1e-8; at the printed p to the last digit
    for p, atol in ((D.P_C, 3e-8), (D.P_PAPER, 6e-9)):
        B = jordan_chains(D.jacobian(p), normalization="paper", tol=1e-6, cluster_tol=1e-3)
        np.testing.assert_allclose(B.U, D.U_92, atol=atol)
        np.testing.assert_allclose(B.V, D.V_92, atol=max(atol, 1e-8) * 4)
        # TYPOS in (92): U(2,1) printed 0.08995980j and V(4,1) printed 1.79155103 are wrong
        assert abs(B.U[1, 0] - D.U21_PRINTED) > 5e-7
        assert abs(B.V[3, 0] - D.V41_PRINTED) > 2e-5
        # the paper's conventions: ||u2|| = 1, u1 ^ u2, displacement half of u1 real positive
        assert np.linalg.norm(B.U[:, 1]) == pytest.approx(1, abs=1e-14)
        assert abs(B.U[:, 0].conj() @ B.U[:, 1]) < 1e-14
        assert np.all(B.U[2:, 0].real > 0) and np.all(np.abs(B.U[2:, 0].imag) < 1e-14)


def test_unit_normalisation():
    B = jordan_chains(D.jacobian(D.P_C), normalization="unit")
    assert np.linalg.norm(B.U[:, 0]) == pytest.approx(1, abs=1e-14)
    assert abs(B.U[:, 0].conj() @ B.U[:, 1]) < 1e-14


def test_modal_input_95_and_controllability():
    B = jordan_chains(D.jacobian(D.P_C), normalization="paper")
    b1 = B.modal_input(D.B_INPUT)
    np.testing.assert_allclose(b1, D.B1_95, atol=6e-7)  # 6 printed decimals
    c = modal_controllability(B, D.B_INPUT)
    assert c.all_controllable
    # Section 3.2: the decisive entries are the last of each block, b_12 = 1.917202
    assert c.last_entries[0] == pytest.approx(1.917202, abs=6e-7)
    assert "controllable" in str(c)


def test_uncontrollable_block_detected():
    B = jordan_chains(D.jacobian(D.P_C))
    u1 = B.U[:, 0]
    b_bad = (u1 + u1.conj()).real  # in the span of the eigenvectors: b1 has zero last entries
    c = modal_controllability(B, b_bad)
    assert c.controllable == (False, False)
    # an input along u2 controls both blocks
    assert modal_controllability(B, (B.U[:, 1] + B.U[:, 3]).real).all_controllable


def test_puiseux_terms_93():
    A = D.jacobian(D.P_C)
    B = jordan_chains(A, normalization="paper")
    c = puiseux_coefficient(B, D.dA_dp(D.P_C))
    assert c.real == pytest.approx(D.PUISEUX_PRODUCT, abs=1e-9) and abs(c.imag) < 1e-12
    assert np.sqrt(0.001 * c.real) == pytest.approx(D.PUISEUX_SPLIT, abs=1e-10)
    # the product does not depend on the chain normalisation
    B2 = B.transformed(admissible_transform(B, rng=np.random.default_rng(3)))
    assert puiseux_coefficient(B2, D.dA_dp(D.P_C)) == pytest.approx(c, rel=1e-12)
    # independent check: true eigenvalues at p_c + 0.001 (independent recomputation) are within O(eps) of the first-order term
    ev = np.linalg.eigvals(D.jacobian(D.P_C + 0.001))
    top = ev[ev.imag > 0]
    np.testing.assert_allclose(sorted(top.real), [-D.EXACT_SPLIT_REAL, D.EXACT_SPLIT_REAL], atol=1e-8)
    np.testing.assert_allclose(top.imag, D.EXACT_SPLIT_IMAG, atol=1e-8)
    assert abs(D.EXACT_SPLIT_REAL - D.PUISEUX_SPLIT) < 1e-4


def test_exact_chains_agree_with_numeric():
    m = D.MODEL
    A = sp.Matrix(m.jacobian.subs({s: 0 for s in m.states}).subs({m.parameters[0]: D.P_CRITICAL_EXACT,
                                                                      m.parameters[1]: sp.Rational(1, 10)}))
    E = jordan_chains_exact(A)
    assert [b.size for b in E.blocks] == [2, 2]
    assert sp.simplify(E.eigenvalues[0] ** 2 - E.eigenvalues[1] ** 2) == 0
    assert complex(sp.N(E.eigenvalues[0], 30)).imag == pytest.approx(D.LAMBDA_C, rel=1e-15)
    Bx = E.numeric("paper")
    Bn = jordan_chains(D.jacobian(D.P_C), normalization="paper")
    np.testing.assert_allclose(Bn.U, Bx.U, atol=1e-13)
    np.testing.assert_allclose(Bn.V, Bx.V, atol=1e-12)
    np.testing.assert_allclose(Bx.U, D.U_92, atol=3e-8)


def test_semisimple_double_eigenvalue():
    # two identical undamped oscillators: +-i double but semi-simple
    rng = np.random.default_rng(0)
    A0 = np.array([[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1], [0, 0, -1, 0.0]])
    T = rng.normal(size=(4, 4))
    A = T @ A0 @ np.linalg.inv(T)
    B = jordan_chains(A)
    assert B.is_semisimple and [b.size for b in B.blocks] == [1, 1, 1, 1]
    assert np.allclose(B.eigenvalues, [1j, 1j, -1j, -1j], atol=1e-12)
    assert np.linalg.norm(A @ B.U - B.U @ B.J) < 1e-12 * np.linalg.norm(B.U)
    assert np.allclose(B.J, np.diag(np.diag(B.J)))


@pytest.mark.parametrize("sizes", [(3,), (2, 1), (2, 2, 1)])
def test_general_jordan_structures(sizes):
    rng = np.random.default_rng(sum(sizes))
    m = sum(sizes)
    J0 = np.zeros((m + 1, m + 1))
    k = 0
    for s in sizes:
        J0[k:k + s, k:k + s] = 2.0 * np.eye(s) + np.diag(np.ones(s - 1), 1)
        k += s
    J0[m, m] = -1.0
    T = rng.normal(size=(m + 1, m + 1))
    A = T @ J0 @ np.linalg.inv(T)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        B = jordan_chains(A, tol=1e-7)
    got = sorted([b.size for b in B.blocks if abs(b.eigenvalue - 2) < 1e-4], reverse=True)
    assert got == sorted(sizes, reverse=True)
    assert B.residual < 1e-9


def test_near_pc_ill_conditioning_reported():
    A = D.jacobian(D.P_C + 1e-8)
    with pytest.warns(IllConditionedWarning, match="condition number"):
        B = jordan_chains(A)
    assert B.is_semisimple and B.condition > 1e3
    assert any("condition number" in w for w in B.warnings)
    # raising tol treats the near-defective pair as a Jordan block: well conditioned, residual ~ splitting
    with warnings.catch_warnings():
        warnings.simplefilter("error", IllConditionedWarning)
        B2 = jordan_chains(A, tol=1e-6)
    assert [b.size for b in B2.blocks] == [2, 2] and B2.condition < 10
    assert 1e-12 < B2.residual < 1e-6


def test_bad_input():
    with pytest.raises(ModelError, match="square"):
        jordan_chains(np.ones((2, 3)))
    with pytest.raises(ModelError, match="NaN"):
        jordan_chains(np.array([[np.nan, 0], [0, 1]]))
    with pytest.raises(ControlDesignError, match="normalization"):
        jordan_chains(np.eye(2), normalization="bogus")
    B = jordan_chains(D.jacobian(D.P_C))
    with pytest.raises(ControlDesignError, match="commute"):
        B.transformed(np.diag([1, 2, 3, 4]) + 0j + np.eye(4, k=1))


def test_str_is_readable():
    s = str(jordan_chains(D.jacobian(D.P_C), normalization="paper"))
    assert "size 2" in s and "V^H U - I" in s
