"""Nonlinear closed loop (85) with the designed laws versus the multiple-scales x0(t) (paper 000, Fig. 2)."""

import numpy as np
import pytest

from normalform.control import (
    compare_with_prediction,
    first_order_correction,
    modal_lqr,
    multiple_scales_solution,
    paper_feedforward_law,
    simulate_closed_loop,
    state_feedback,
)
from normalform.model import system_kernels

import test_control_data as D


@pytest.fixture(scope="module")
def design():
    A = D.jacobian(D.P_C)
    L = modal_lqr(A, D.B_INPUT, D.Q, D.R, normalization="paper")
    F = first_order_correction(L, {0: -1, 1: -3})
    S = multiple_scales_solution(F, [1, 0, 0, 0], D.EPS)
    return A, L, F, S


T = np.linspace(0, 30, 601)


def test_linear_system_with_diagonal_mu_reproduces_x0(design):
    A, L, F, S = design
    sim = simulate_closed_loop(S.matrix, np.zeros(4), lambda t, x: 0.0, [1, 0, 0, 0], (0, 30), t_eval=T)
    assert compare_with_prediction(sim, S).max_abs_overall < 1e-8


def test_model_rhs_is_A_plus_cubic(design):
    A, *_ = design
    f = system_kernels(D.MODEL).f
    x = np.array([0.1, -0.2, 0.3, 0.05])
    nl = np.asarray(f(x, [D.P_C, D.EPS]), dtype=float).ravel() - A @ x
    # (85) with the printed signs: + eps K_h/m h^3 and + eps K_a/m alpha^3 on the right (softening), times M0^-1
    Minv = np.linalg.inv([[1, 0.25], [0.25, 0.5]])
    np.testing.assert_allclose(nl[:2], Minv @ (D.EPS * np.array([0.25 * x[2] ** 3, 0.5 * x[3] ** 3])), atol=1e-15)
    np.testing.assert_allclose(nl[2:], 0, atol=1e-15)


def test_full_state_law_is_not_x0(design):
    # independent recomputation: z = (G0 + eps G1)^T x differs from x0(t) by up to ~1.1 (eps G1 is not small next to G0)
    A, L, F, S = design
    sim = simulate_closed_loop(D.MODEL, D.B_INPUT, state_feedback(F.gain(D.EPS)), [1, 0, 0, 0], (0, 30),
                               t_eval=T, parameter_values={"p": D.P_C})
    assert sim.success
    cmp = compare_with_prediction(sim, S)
    assert 0.9 < cmp.max_abs_overall < 1.3
    assert "diagonal mu only" in cmp.description and "G^T x" in cmp.description
    assert np.abs(sim.x[:, -1]).max() < 1e-3  # stabilised
    # the linear plant gives nearly the same difference: the discrepancy is the off-diagonal mu, not the cubic terms
    lin = simulate_closed_loop(A, D.B_INPUT, state_feedback(F.gain(D.EPS)), [1, 0, 0, 0], (0, 30), t_eval=T)
    assert abs(compare_with_prediction(lin, S).max_abs_overall - cmp.max_abs_overall) < 0.1


def test_paper_feedforward_law_and_zero_order_law_stabilise(design):
    A, L, F, S = design
    for law in (paper_feedforward_law(F, S), state_feedback(L.G0)):
        sim = simulate_closed_loop(D.MODEL, D.B_INPUT, law, [1, 0, 0, 0], (0, 30), t_eval=T, parameter_values={"p": D.P_C})
        assert sim.success and np.abs(sim.x[:, -1]).max() < 1e-3
        assert "model 'wang_airfoil'" in str(sim)


def test_open_loop_is_not_stable_at_pc():
    # defective imaginary pair: the linear response grows like t
    sim = simulate_closed_loop(D.jacobian(D.P_C), D.B_INPUT, lambda t, x: 0.0, [1, 0, 0, 0], (0, 200),
                               t_eval=np.linspace(0, 200, 2001))
    assert np.abs(sim.x[:, -500:]).max() > 5 * np.abs(sim.x[:, :100]).max()
