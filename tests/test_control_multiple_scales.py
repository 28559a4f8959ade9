"""First-order correction and zero-order solution (paper 000 (58)-(84), (103)-(116)); invariance under
admissible renormalisations of the eigenvectors."""

import numpy as np
import pytest
import scipy.linalg as sl

from normalform.control import (
    first_order_correction,
    jordan_chains,
    modal_lqr,
    multiple_scales_solution,
)
from normalform.control._jordan import admissible_transform  # the chains' freedom, for the invariance checks
from normalform.errors import ControlDesignError

import test_control_data as D


def design(p, normalization="paper", basis=None, cl_basis=None):
    A = D.jacobian(p)
    if basis is None:
        basis = jordan_chains(A, normalization=normalization, tol=1e-6, cluster_tol=1e-3)
    L = modal_lqr(A, D.B_INPUT, D.Q, D.R, basis=basis)
    F = first_order_correction(L, {0: -1, 1: -3}, closed_loop_basis=cl_basis)
    return L, F, multiple_scales_solution(F, [1, 0, 0, 0], D.EPS)


def test_mu_assignment_108():
    _, F, _ = design(D.P_C)
    np.testing.assert_allclose(F.mu_e, D.MU_108, atol=1e-12)
    assert F.assigned == (0, 1)
    assert F.conjugate_pairs == ((0, 2), (1, 3))  # (1,3) and (2,4) in the paper's 1-based numbering
    np.testing.assert_allclose(np.diag(F.mu_matrix), F.mu_e, atol=1e-12)
    assert F.imaginary_residual < 1e-14


def test_U1_V1_103_M2_106_at_printed_p():
    _, F, _ = design(D.P_PAPER)
    np.testing.assert_allclose(F.closed_loop_eigenvalues, D.LAMBDA_102, atol=1e-8)
    np.testing.assert_allclose(F.U1, D.U1_103, atol=1e-8)  # unit columns, largest entry real positive
    assert abs(F.U1[1, 3] - D.U1_24_PRINTED) > 2e-8  # TYPO in (103), see test_control_data
    np.testing.assert_allclose(F.V1, D.V1_103, atol=1e-7)
    np.testing.assert_allclose(F.M2, D.M2_106, atol=1e-8)
    np.testing.assert_allclose(F.V1.conj().T @ F.U1, np.eye(4), atol=1e-13)


def test_G1_g1_A1_c_114_116():
    _, F, _ = design(D.P_PAPER)
    # TYPO: (114)-(116) print eps * g1, eps * G1 and eps * c, and (114) says M2 where M1 is meant
    np.testing.assert_allclose(D.EPS * F.g1, D.EPS_G1_MODAL_114, atol=1e-7)
    np.testing.assert_allclose(D.EPS * F.G1, D.EPS_G1_115, atol=1e-7)
    np.testing.assert_allclose(D.EPS * F.c, D.EPS_C_116, atol=1e-7)
    np.testing.assert_allclose(F.A1, D.A1_116, atol=1e-8)
    # g1 = M1 mu_e, not M2 mu_e as (114) says
    assert np.abs(F.M2 @ F.mu_e - F.g1).max() > 1
    # A1 is real and has the eigenvalues (102)
    w = np.linalg.eigvals(F.A1)
    assert np.min(np.abs(w[:, None] - D.LAMBDA_102[None, :]), axis=0).max() < 1e-7
    # independent recomputation: G1 at the exact p_c
    _, Fc, _ = design(D.P_C)
    np.testing.assert_allclose(Fc.G1, D.G1_REFERENCE, atol=2e-8)


def test_zero_order_solution_110_113():
    _, F, S = design(D.P_PAPER)
    np.testing.assert_allclose(S.d, D.D_110, atol=2e-6)
    np.testing.assert_allclose(S.exponents, D.EXPONENTS_111, atol=1e-8)
    (s_a, w_a, C_a, S_a), (s_b, w_b, C_b, S_b) = S.terms
    assert s_a == pytest.approx(-1.18434335, abs=1e-8) and w_a == pytest.approx(0.663583, abs=1e-6)
    assert s_b == pytest.approx(-0.610524, abs=1e-6) and w_b == pytest.approx(0.625548, abs=1e-6)
    got = np.column_stack([C_a, S_a, C_b, S_b])
    np.testing.assert_allclose(got, D.X0_113, atol=1.5e-6)  # 6 printed decimals
    # independent check: x0 solves x' = (A1 + eps W diag(mu) W^-1) x, x0(0) = x(0)
    t = np.array([0.0, 0.7, 3.0])
    x = S(t)
    np.testing.assert_allclose(x[:, 0], [1, 0, 0, 0], atol=1e-13)
    for k, tk in enumerate(t):
        np.testing.assert_allclose(x[:, k], sl.expm(S.matrix * tk) @ [1, 0, 0, 0], atol=1e-12)
    assert "cos" in S.closed_form(["h'", "alpha'", "h", "alpha"])


def test_mu_zero_keeps_zero_order_dynamics_81():
    L, _, _ = design(D.P_C)
    F0 = first_order_correction(L, [0, 0, None, None])
    np.testing.assert_allclose(F0.G1, 0, atol=1e-14)
    np.testing.assert_allclose(F0.g1, 0, atol=1e-14)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_invariants_under_random_normalisations(seed):
    rng = np.random.default_rng(seed)
    A = D.jacobian(D.P_C)
    base = jordan_chains(A, normalization="paper")
    L0, F0, S0 = design(D.P_C, basis=base)
    for keep in (True, False):
        T = admissible_transform(base, rng=rng, keep_conjugate=keep)
        basis = base.transformed(T)
        L1 = modal_lqr(A, D.B_INPUT, D.Q, D.R, basis=basis)
        cb = jordan_chains(L1.H1, normalization="unit")
        scale = rng.normal(size=4) + 1j * rng.normal(size=4)
        F1 = first_order_correction(L1, {0: -1, 1: -3}, closed_loop_basis=cb.transformed(np.diag(scale)))
        S1 = multiple_scales_solution(F1, [1, 0, 0, 0], D.EPS)
        # invariants
        np.testing.assert_allclose(L1.K, L0.K, atol=1e-11)
        np.testing.assert_allclose(L1.G0, L0.G0, atol=1e-11)
        np.testing.assert_allclose(F1.M2, F0.M2, atol=1e-10)
        np.testing.assert_allclose(F1.G1, F0.G1, atol=1e-9)
        np.testing.assert_allclose(F1.A1, F0.A1, atol=1e-11)
        t = np.linspace(0, 10, 11)
        np.testing.assert_allclose(S1(t), S0(t), atol=1e-10)
        # normalisation-dependent quantities do change (so the comparison above can fail)
        assert np.abs(L1.b1 - L0.b1).max() > 1e-3
        assert np.abs(L1.g0 - L0.g0).max() > 1e-3
        assert np.abs(F1.M1 - F0.M1).max() > 1e-3
        assert np.abs(S1.d - S0.d).max() > 1e-3


def test_bad_assignments():
    L, _, _ = design(D.P_C)
    with pytest.raises(ControlDesignError, match="no real G1"):
        first_order_correction(L, [-1, -3, -2, -3])  # conjugate modes must get conjugate mu
    with pytest.raises(ControlDesignError, match="conjugate pair"):
        first_order_correction(L, {0: -1, 2: -2})
    with pytest.raises(ControlDesignError, match="uniquely"):
        first_order_correction(L, {0: -1})
    with pytest.raises(ControlDesignError, match="entries"):
        first_order_correction(L, [-1, -3])
    with pytest.raises(ControlDesignError, match="out of range"):
        first_order_correction(L, {7: -1})


def test_prints():
    _, F, S = design(D.P_C)
    assert "M2 (79)" in str(F) and "(110)" in str(S)
