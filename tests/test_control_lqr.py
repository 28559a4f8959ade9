"""Modal LQR by Potter's algorithm in Jordan coordinates (paper 000 (27)-(55), Section 5 (96)-(102))."""

import warnings

import numpy as np
import pytest
import scipy.linalg as sl

from normalform.control import jordan_chains, modal_lqr
from normalform.errors import ControlDesignError, IllConditionedWarning, UncontrollableError

import test_control_data as D


def paper_design(p):
    basis = jordan_chains(D.jacobian(p), normalization="paper", tol=1e-6, cluster_tol=1e-3)
    return modal_lqr(D.jacobian(p), D.B_INPUT, D.Q, D.R, basis=basis)


def own_residual(A, b, Q, R, K):
    """Independent relative Riccati residual of (41)."""
    b = b.reshape(len(b), -1)
    S = b @ np.linalg.inv(np.atleast_2d(R)) @ b.T
    res = Q + A.T @ K + K @ A - K @ S @ K
    return np.linalg.norm(res) / (np.linalg.norm(Q) + 2 * np.linalg.norm(A.T @ K) + np.linalg.norm(K @ S @ K))


def test_reference_K_and_G0_at_pc():
    L = modal_lqr(D.jacobian(D.P_C), D.B_INPUT, D.Q, D.R)
    np.testing.assert_allclose(L.K, D.K_REFERENCE, atol=1e-10)  # independent recomputation, 10 decimals
    np.testing.assert_allclose(L.G0, D.G0_CARE_REFERENCE, atol=1e-8)
    np.testing.assert_allclose(L.K, L.K.T, atol=0)
    assert np.all(np.linalg.eigvalsh(L.K) > 0)


def test_retained_eigenvalues_97_and_closed_loop_102():
    for p, atol in ((D.P_PAPER, 1e-8), (D.P_C, 6e-8)):
        L = paper_design(p)
        np.testing.assert_allclose(L.S, D.S_97, atol=atol)
        np.testing.assert_allclose(L.closed_loop_eigenvalues, D.LAMBDA_102, atol=atol)
        w = np.linalg.eigvals(L.H1)
        assert np.min(np.abs(w[:, None] + L.S[None, :]), axis=0).max() < 1e-12


def test_modal_hamiltonian_50_not_97_as_printed():
    L = paper_design(D.P_PAPER)
    n = 4
    U = L.basis.U
    H = L.hamiltonian
    np.testing.assert_allclose(H[:n, :n], L.basis.J.T, atol=1e-8)
    np.testing.assert_allclose(H[n:, n:], -L.basis.J, atol=1e-8)
    np.testing.assert_allclose(H[n:, :n], D.H97_LOWER_LEFT, atol=3e-6)  # (97) used the 6-digit b1 of (95)
    np.testing.assert_allclose(H[:n, n:], U.T @ D.Q @ U, atol=1e-15)
    # TYPO in (97): its upper-right block shows Q itself.  That matrix does NOT give the printed S:
    wrong = H.copy()
    wrong[:n, n:] = D.Q
    w = np.linalg.eigvals(wrong)
    assert np.min(np.abs(w[:, None] - D.S_97[None, :]), axis=0).max() > 1e-2
    # the all-Hermitian variant of (50) is equally valid (its stable subspace gives the same K)
    b1 = L.b1
    herm = np.block([[L.basis.J.conj().T, U.conj().T @ D.Q @ U], [b1 @ b1.conj().T, -L.basis.J]])
    wh = np.linalg.eigvals(herm)
    assert np.min(np.abs(wh[:, None] - D.S_97[None, :]), axis=0).max() < 1e-7


def test_eigenvectors_98_are_those_of_50():
    # (98) has its own column scaling: compare directions
    L = paper_design(D.P_PAPER)
    EF = np.vstack([L.E1, L.F1])
    for k in range(4):
        x, y = EF[:, k], D.EF_98[:, k]
        cos = abs(x.conj() @ y) / np.linalg.norm(x) / np.linalg.norm(y)
        assert cos == pytest.approx(1.0, abs=1e-14 + 2e-7)


def test_K1_99_g0_100_H1_101():
    L = paper_design(D.P_PAPER)
    np.testing.assert_allclose(L.K1, D.K1_99, atol=1e-7)
    np.testing.assert_allclose(L.g0, D.G0_MODAL_100, atol=1e-7)
    np.testing.assert_allclose(L.H1, D.H1_101, atol=2e-7)
    np.testing.assert_allclose(L.K1, L.K1.T, atol=1e-13)  # complex symmetric
    # g0^T = G0^T U (26)
    np.testing.assert_allclose(L.basis.U.T @ L.G0, L.g0, atol=1e-13)
    # at the exact p_c the same numbers hold to ~7 digits
    Lc = paper_design(D.P_C)
    np.testing.assert_allclose(Lc.K1, D.K1_99, atol=2e-7)
    np.testing.assert_allclose(Lc.H1, D.H1_101, atol=1e-6)


@pytest.mark.parametrize("dp", [0.0, 1e-3, -1e-3, 1e-6, -1e-6, 1e-9])
def test_potter_matches_care(dp):
    A = D.jacobian(D.P_C + dp)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        L = modal_lqr(A, D.B_INPUT, D.Q, D.R)
    Kc = sl.solve_continuous_are(A, D.B_INPUT[:, None], D.Q, np.eye(1))
    assert own_residual(A, D.B_INPUT, D.Q, D.R, L.K) < 1e-12
    assert L.riccati_residual < 1e-12
    assert np.linalg.norm(L.K - Kc) / np.linalg.norm(Kc) < 1e-12
    assert L.care_difference < 1e-12


def test_near_pc_without_jordan_fallback_reports_ill_conditioning():
    A = D.jacobian(D.P_C + 1e-8)
    with pytest.warns(IllConditionedWarning):
        L = modal_lqr(A, D.B_INPUT, D.Q, D.R, near_defective=False)
    assert L.basis.condition > 1e3 and L.warnings
    with pytest.warns(IllConditionedWarning, match="near-defective"):
        L2 = modal_lqr(A, D.B_INPUT, D.Q, D.R)
    assert L2.basis.condition < 10 and own_residual(A, D.B_INPUT, D.Q, D.R, L2.K) < 1e-12


def test_schur_variant_same_K():
    A = D.jacobian(D.P_C)
    L1 = modal_lqr(A, D.B_INPUT, D.Q, D.R, method="potter")
    L2 = modal_lqr(A, D.B_INPUT, D.Q, D.R, method="schur")
    np.testing.assert_allclose(L1.K, L2.K, atol=1e-12)


def test_semisimple_case_two_inputs():
    # two identical undamped oscillators (semi-simple double +-i): one input cannot control them, two can
    A = np.array([[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1], [0, 0, -1, 0.0]])
    T = np.random.default_rng(5).normal(size=(4, 4))
    A = T @ A @ np.linalg.inv(T)
    b1 = T @ np.array([0, 1.0, 0, 0])
    with pytest.raises(UncontrollableError, match="Section 3.2"):
        modal_lqr(A, b1, np.eye(4), 1.0)
    B = T @ np.array([[0, 0], [1.0, 0], [0, 0], [0, 1.0]])
    L = modal_lqr(A, B, np.eye(4), np.diag([1.0, 2.0]))
    assert L.basis.is_semisimple
    Kc = sl.solve_continuous_are(A, B, np.eye(4), np.diag([1.0, 2.0]))
    np.testing.assert_allclose(L.K, Kc, rtol=1e-10, atol=1e-10 * np.abs(Kc).max())
    assert L.G0.shape == (4, 2)


def test_simple_distinct_eigenvalues_case():
    A = D.jacobian(1.0)  # below p_c: two distinct undamped pairs
    L = modal_lqr(A, D.B_INPUT, D.Q, D.R)
    assert L.basis.is_semisimple
    assert own_residual(A, D.B_INPUT, D.Q, D.R, L.K) < 1e-13
    assert L.care_difference < 1e-12


def test_uncontrollable_jordan_block_error():
    A = D.jacobian(D.P_C)
    basis = jordan_chains(A)
    u1 = basis.U[:, 0]
    b_bad = (u1 + u1.conj()).real
    with pytest.raises(UncontrollableError) as exc:
        modal_lqr(A, b_bad, D.Q, D.R)
    msg = str(exc.value)
    assert "Section 3.2" in msg and "last vector" in msg and "size 2" in msg and "actuator" in msg


@pytest.mark.parametrize("R", [0.0, -1.0, [[1.0, 0], [0, -1.0]]])
def test_R_not_positive_definite(R):
    A = D.jacobian(D.P_C)
    b = D.B_INPUT if np.ndim(R) == 0 else np.column_stack([D.B_INPUT, D.B_INPUT])
    with pytest.raises(ControlDesignError, match="R must be positive definite"):
        modal_lqr(A, b, D.Q, R)


def test_Q_not_positive_semidefinite():
    Qbad = D.Q.copy()
    Qbad[0, 0] = -0.25
    with pytest.raises(ControlDesignError, match="Q must be positive semi-definite"):
        modal_lqr(D.jacobian(D.P_C), D.B_INPUT, Qbad, 1.0)
    with pytest.raises(ControlDesignError, match="symmetric"):
        modal_lqr(D.jacobian(D.P_C), D.B_INPUT, D.Q + np.eye(4, k=1), 1.0)
    with pytest.raises(ControlDesignError, match="must be 4 x 4"):
        modal_lqr(D.jacobian(D.P_C), D.B_INPUT, np.eye(3), 1.0)


def test_Q_zero_not_detectable():
    with pytest.raises(ControlDesignError, match="imaginary axis"):
        modal_lqr(D.jacobian(D.P_C), D.B_INPUT, np.zeros((4, 4)), 1.0)


def test_result_prints_readably():
    s = str(modal_lqr(D.jacobian(D.P_C), D.B_INPUT, D.Q, D.R))
    assert "Riccati residual" in s and "G0 (48)" in s and "(102)" in s
