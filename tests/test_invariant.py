"""Kuznetsov's invariant formulas (normalform.forms) against closed-form oracles.

Expected values come from the exact closed forms of tests/reference/README.md or from exact
transformation laws; none is produced by the code under test.  Tolerance 1e-10 relative
unless stated.
"""

from __future__ import annotations


import numpy as np
import pytest
import sympy as sp

from normalform import System
from normalform.errors import (
    DefectivePairError,
    IllConditionedWarning,
    NotAHopfPointError,
    ParameterError,
    ResonanceError,
)
from normalform.oracles import brusselator_1d
from normalform.forms import InvariantCoefficients, invariant_coefficients
from normalform.model import system_kernels

R = sp.Rational
RTOL = 1e-10


def close(actual, expected, rtol=RTOL):
    """|actual - expected| <= rtol |expected| (complex aware; absolute rtol if expected == 0)."""
    actual, expected = complex(actual), complex(expected)
    return abs(actual - expected) <= rtol * max(abs(expected), 1e-300 if expected != 0 else 1.0)


def assert_close(actual, expected, rtol=RTOL, what=""):
    assert close(actual, expected, rtol), f"{what}: got {complex(actual)!r}, expected {complex(expected)!r}"


# ---------------------------------------------------------------------- models
def stuart_landau(c3, c5, with_mu=True):
    """z' = (mu + i) z + c3 z|z|^2 + c5 z|z|^4, z = x + i y, in real Cartesian form."""
    x, y, mu = sp.symbols("x y mu", real=True)
    z = x + sp.I * y
    r2 = x**2 + y**2
    rhs = sp.expand(((mu if with_mu else 0) + sp.I) * z + c3 * z * r2 + c5 * z * r2**2)
    pars = {"mu": 0} if with_mu else {}
    return System.from_equations(["x", "y"], [sp.re(rhs), sp.im(rhs)], pars, name="stuart_landau")


def triangular_transform(system, phi1, phi2):
    """The system in coordinates y with x = Phi(y), Phi = Phi_b o Phi_a (polynomial inverses).

    Phi_a: (y1, y2) -> (y1 + phi1(y2), y2); Phi_b: (u1, u2) -> (u1, u2 + phi2(u1)).
    The result is truncated at degree 5 (c1, c2 depend on the 5-jet only).
    Both fix 0 with identity derivative when phi1, phi2 = O(|.|^2), so the linear part,
    q and p are unchanged; c1 and Re c2 are invariant (Im c2 is not: it depends on the
    normalisation <p, h21> = 0, which a nonlinear change of coordinates does not keep).
    """
    s = sp.Symbol("s", real=True)
    x1, x2 = system.states
    f1, f2 = system.rhs
    # step b: x = (u1, u2 + phi2(u1)):  u1' = f1, u2' = f2 - phi2'(u1) f1
    u1, u2 = sp.symbols("u1 u2", real=True)
    sub_b = {x1: u1, x2: u2 + phi2.subs(s, u1)}
    g1 = _truncate(f1.xreplace(sub_b), (u1, u2), 5)  # u = y + O(|y|^2): truncating early is exact
    g2 = _truncate(f2.xreplace(sub_b) - sp.diff(phi2, s).subs(s, u1) * g1, (u1, u2), 5)
    # step a: u = (y1 + phi1(y2), y2):  y2' = g2, y1' = g1 - phi1'(y2) g2
    y1, y2 = sp.symbols("y1 y2", real=True)
    sub_a = {u1: y1 + phi1.subs(s, y2), u2: y2}
    k2 = g2.xreplace(sub_a)
    k1 = g1.xreplace(sub_a) - sp.diff(phi1, s).subs(s, y2) * k2
    # c1 and c2 depend on the 5-jet only: drop the (many) terms of degree > 5
    k1, k2 = (_truncate(k, (y1, y2), 5) for k in (k1, k2))
    return System.from_equations(["y1", "y2"], [k1, k2], dict(system.defaults), name=f"{system.name}_nonlinear")


def _truncate(expr, variables, degree):
    poly = sp.Poly(sp.expand(expr), *variables)
    return sum((c * sp.Mul(*[v**e for v, e in zip(variables, m)]) for m, c in poly.terms() if sum(m) <= degree),
               sp.Integer(0))


def brusselator():
    x, y, A, B = sp.symbols("x y A B", real=True)
    return System.from_equations(["x", "y"], [A - (B + 1) * x + x**2 * y, B * x - x**2 * y], {"A": 1, "B": 2},
                                 name="brusselator")


def brusselator_point(a):
    a = sp.nsimplify(a)
    b = 1 + a**2
    return [float(a), float(b / a)], {"A": a, "B": b}, float(a)


def brusselator_l1(a):
    return -(a**2 + 2) / (2 * a * (2 * a**2 + 1))


def brusselator_im_c1(a):
    return -(4 * a**4 - 7 * a**2 + 4) / (6 * a * (2 * a**2 + 1))


def duffing_van_der_pol():
    x, v, mu, beta = sp.symbols("x v mu beta", real=True)
    return System.from_equations(["x", "v"], [v, -x - beta * x**3 + (mu - x**2) * v], {"mu": 0, "beta": 0},
                                 name="duffing_vdp")


def modified_van_der_pol():
    x, v, mu = sp.symbols("x v mu", real=True)
    return System.from_equations(["x", "v"], [v, -x + (mu - x**2) * v], {"mu": 0}, name="modified_vdp")


SL_CASES = [
    (R(-3, 7) + R(5, 11) * sp.I, R(2, 13) - R(7, 17) * sp.I),
    (R(1, 2), R(-1, 3)),
    (R(-2) - R(1, 5) * sp.I, R(0)),
    (R(0) + R(3, 4) * sp.I, R(-5, 2) + R(1, 9) * sp.I),  # Bautin-like: Re c1 = 0
]


# ---------------------------------------------------------------------- oracles
@pytest.mark.parametrize("c3,c5", SL_CASES)
def test_stuart_landau(c3, c5):
    res = invariant_coefficients(stuart_landau(c3, c5), x0=[0, 0], parameter_values={"mu": 0}, omega=1.0)
    assert_close(res.c1, complex(2 * c3), what="c1 = 2 c3")
    assert_close(res.c2, complex(4 * c5), what="c2 = 4 c5")
    assert_close(res.l1, float(2 * sp.re(c3)), what="l1 = 2 Re c3")
    assert_close(res.l2, float(4 * sp.re(c5)), what="l2 = 4 Re c5")
    assert_close(res.G21, complex(4 * c3))
    assert_close(res.G32, complex(48 * c5))


@pytest.mark.parametrize("c3,c5", SL_CASES[:3])
def test_stuart_landau_after_nonlinear_change_of_coordinates(c3, c5):
    """Quadratic..cubic triangular changes of coordinates make B, C, D, E (and beyond) all
    non-zero; c1 and Re c2 must not change.  This is the oracle for the D-terms of K7-K9."""
    s = sp.Symbol("s", real=True)
    base = stuart_landau(c3, c5, with_mu=False)
    system = triangular_transform(base, R(3, 5) * s**2 - R(1, 4) * s**3, -R(2, 3) * s**2 + R(1, 2) * s**3)
    kern = system_kernels(system)
    assert system_kernels(system).derivative(4).nnz > 0 and kern.derivative(2).nnz > 0
    res = invariant_coefficients(system, x0=[0, 0], parameter_values={}, omega=1.0)
    assert_close(res.c1, complex(2 * c3), what="c1")
    assert_close(res.c2.real, float(4 * sp.re(c5)), what="Re c2")
    assert_close(res.l2, float(4 * sp.re(c5)), what="l2")


def test_modified_van_der_pol():
    """x'' - (mu - x^2) x' + x = 0.  Closed form: c1 = -1/4.  For <q,q> = 1 it is exactly -1/4
    (Guckenheimer-Holmes a = -1/8, Re c1 = 2a; Im c1 = 0: with q = (1, i)/sqrt 2,
    C(q,q,qbar)_2 = -i/sqrt 2 and conj(p_2) = -i/sqrt 2, so c1 = (-1/2)/2); for
    q = (1, i) (<q,q> = 2) it is -1/2, consistent with Duffing-van der Pol at beta = 0."""
    system = modified_van_der_pol()
    res = invariant_coefficients(system, x0=[0, 0], parameter_values={"mu": 0}, omega=1.0)
    assert_close(res.c1, -0.25, what="c1 (<q,q> = 1)")
    assert_close(res.l1, -0.25)
    res2 = invariant_coefficients(system, x0=[0, 0], parameter_values={"mu": 0}, omega=1.0, q=np.array([1, 1j]), normalization="none")
    assert_close(res2.c1, -0.5, what="c1 (q = (1, i))")


@pytest.mark.parametrize("beta", [R(0), R(3, 5), R(-2), R(7, 3)])
def test_duffing_van_der_pol(beta):
    system = duffing_van_der_pol()
    b = float(beta)
    # with q = (1, i), as the closed form is stated (tests/reference/README.md)
    res = invariant_coefficients(system, x0=[0, 0], parameter_values={"beta": beta}, omega=1.0, q=np.array([1, 1j]), normalization="none")
    assert_close(res.c1, -0.5 + 1.5j * b, what="c1 (q = (1, i))")
    assert_close(res.c2.real, b / 2, what="Re c2 (q = (1, i))")
    # rescaled to <q,q> = 1: s = 1/sqrt 2, c_k -> s^(2k) c_k
    res1 = invariant_coefficients(system, x0=[0, 0], parameter_values={"beta": beta}, omega=1.0)
    assert_close(res1.c1, (-0.5 + 1.5j * b) / 2, what="c1 (<q,q> = 1)")
    assert_close(res1.c2.real, b / 8, what="Re c2 (<q,q> = 1)")
    assert_close(res1.l2, b / 8)
    # Im c2 is fixed by <p, h21> = 0 and is therefore also scale-covariant
    assert_close(res1.c2.imag, res.c2.imag / 4, rtol=1e-12, what="Im c2 scaling")


@pytest.mark.parametrize("a", [0.5, 1, 2, 3])
def test_brusselator_first_coefficient(a):
    x0, pars, omega = brusselator_point(a)
    res = invariant_coefficients(brusselator(), x0=x0, parameter_values=pars, omega=omega, order=1)
    assert res.c2 is None and res.l2 is None and res.h21 is None
    assert_close(res.l1, brusselator_l1(a), what="l1")
    assert_close(res.c1.imag, brusselator_im_c1(a), what="Im c1")


@pytest.mark.parametrize("a,re_c2", [(1, -1 / 54), (2, -16 / 81)])
def test_brusselator_second_coefficient(a, re_c2):
    x0, pars, omega = brusselator_point(a)
    res = invariant_coefficients(brusselator(), x0=x0, parameter_values=pars, omega=omega, order=2)
    assert_close(res.c2.real, re_c2, what="Re c2")
    assert_close(res.l2, re_c2 / a, what="l2")
    assert_close(res.l1, brusselator_l1(a))
    assert_close(res.c1.imag, brusselator_im_c1(a))


def test_subcritical_planar_example():
    x, y, mu = sp.symbols("x y mu", real=True)
    system = System.from_equations(["x", "y"], [mu * x - y + x * y**2, x + mu * y + y**3], {"mu": 0})
    res = invariant_coefficients(system, x0=[0, 0], parameter_values={"mu": 0}, omega=1.0, order=1)
    assert_close(res.l1, 1.0, what="l1")


# ---------------------------------------------------------------------- invariance
def _random_T(n, seed):
    rng = np.random.default_rng(seed)
    while True:
        T = sp.Matrix(n, n, lambda i, j: R(int(rng.integers(-9, 10)), int(rng.integers(1, 6))))
        if T.det() != 0 and abs(float(T.det())) > 0.2:
            return T


@pytest.mark.parametrize("seed", [1, 2])
def test_linear_change_of_coordinates_brusselator(seed):
    """x = T y: with q_y = T^-1 q_x, p_y = T^T p_x the coefficients are identical; with the
    unit-norm q_y that the code chooses they scale by |s|^(2k), |s| = 1/||T^-1 q_x||."""
    a = 2
    T = _random_T(2, seed)
    Tf = np.array(T.evalf(), dtype=float)
    x0, pars, omega = brusselator_point(a)
    base = brusselator()
    ref = invariant_coefficients(base, x0=x0, parameter_values=pars, omega=omega)
    moved = base.linear_transform(T)
    y0 = np.linalg.solve(Tf, x0)
    qy, py = np.linalg.solve(Tf, ref.q), Tf.T @ ref.p
    same = invariant_coefficients(moved, x0=y0, parameter_values=pars, omega=omega, q=qy, p=py, normalization="none")
    assert_close(same.c1.real, a * brusselator_l1(a), what="Re c1")
    assert_close(same.c1.imag, brusselator_im_c1(a), what="Im c1")
    assert_close(same.c2.real, -16 / 81, what="Re c2")
    assert_close(same.c2, ref.c2, what="c2 (complex; <p,h21> = 0 is preserved by linear maps)")
    np.testing.assert_allclose(same.h21, np.linalg.solve(Tf, ref.h21), rtol=0, atol=1e-12)
    unit = invariant_coefficients(moved, x0=y0, parameter_values=pars, omega=omega)
    s2 = 1.0 / np.linalg.norm(qy) ** 2
    assert_close(unit.l1, brusselator_l1(a) * s2, what="l1 scaled")
    assert_close(unit.c1.imag, brusselator_im_c1(a) * s2, what="Im c1 scaled")
    assert_close(unit.c2.real, -16 / 81 * s2**2, what="Re c2 scaled")
    assert_close(unit.c2, same.c2 * s2**2, what="c2 scaled")
    assert np.sign(unit.l1) == np.sign(brusselator_l1(a))


def test_linear_change_of_coordinates_three_states():
    """A 3-state model: Stuart-Landau (nonlinearly mixed) plus a stable coupled state, then a
    random T.  c2 (complex) must be exactly covariant."""
    s = sp.Symbol("s", real=True)
    c3, c5 = R(-1, 3) + R(2, 7) * sp.I, R(3, 11) - R(1, 5) * sp.I
    base2 = triangular_transform(stuart_landau(c3, c5, with_mu=False), R(1, 2) * s**2 + s**3, -s**2)
    y1, y2 = base2.states
    w = sp.Symbol("w", real=True)
    base = System.from_equations(["y1", "y2", "w"], [base2.rhs[0] + w * y1 / 3, base2.rhs[1] - w**2,
                                                     -2 * w + y1**2 - y1 * y2 * w + y2**3], {})
    T = _random_T(3, 7)
    Tf = np.array(T.evalf(), dtype=float)
    ref = invariant_coefficients(base, x0=[0, 0, 0], parameter_values={}, omega=1.0)
    moved = base.linear_transform(T)
    same = invariant_coefficients(moved, x0=[0, 0, 0], parameter_values={}, omega=1.0, q=np.linalg.solve(Tf, ref.q), p=Tf.T @ ref.p,
                                  normalization="none")
    assert_close(same.c1, ref.c1)
    assert_close(same.c2, ref.c2)
    unit = invariant_coefficients(moved, x0=[0, 0, 0], parameter_values={}, omega=1.0)
    s2 = 1.0 / np.linalg.norm(np.linalg.solve(Tf, ref.q)) ** 2
    assert_close(unit.c1, ref.c1 * s2)
    assert_close(unit.c2, ref.c2 * s2**2)


@pytest.mark.parametrize("s", [2.0, 0.3 - 1.1j, np.exp(0.7j)])
def test_rescaling_and_rephasing_q(s):
    c3, c5 = R(-3, 7) + R(5, 11) * sp.I, R(2, 13) - R(7, 17) * sp.I
    system = stuart_landau(c3, c5)
    q1 = np.array([1, -1j]) / np.sqrt(2)
    scaled = invariant_coefficients(system, x0=[0, 0], parameter_values={}, omega=1.0, q=s * q1, normalization="none")
    assert_close(scaled.c1, complex(2 * c3) * abs(s) ** 2, what="c1 |s|^2")
    assert_close(scaled.c2, complex(4 * c5) * abs(s) ** 4, what="c2 |s|^4")
    renorm = invariant_coefficients(system, x0=[0, 0], parameter_values={}, omega=1.0, q=s * q1)  # normalize=True: phase only kept
    assert_close(renorm.c1, complex(2 * c3))
    assert_close(renorm.c2, complex(4 * c5))
    # p adjusted: <p, q> = 1 for the caller's q
    assert abs(np.vdot(scaled.p, scaled.q) - 1) < 1e-14


# ---------------------------------------------------------------------- homological equation
def _random_system(seed, n=3):
    """x' = A x + N(x) with a Hopf pair +-i omega at 0, generic quadratic..quintic terms and
    transcendental terms (so that every derivative tensor is dense-ish)."""
    rng = np.random.default_rng(seed)
    omega = 1.3
    J = np.zeros((n, n))
    J[0, 1], J[1, 0] = -omega, omega
    for k in range(2, n):
        J[k, k] = -0.7 - 0.5 * k
    T = rng.standard_normal((n, n)) + 2 * np.eye(n)
    Anum = T @ J @ np.linalg.inv(T)
    xs = sp.symbols(f"x0:{n}", real=True)
    rhs = []
    for i in range(n):
        e = sum(sp.Float(Anum[i, j], 17) * xs[j] for j in range(n))
        for deg in (2, 3, 4, 5):
            for _ in range(3):
                idx = rng.integers(0, n, size=deg)
                e += sp.Float(rng.standard_normal() / deg, 17) * sp.Mul(*[xs[j] for j in idx])
        a, b = rng.integers(0, n, size=2)
        e += sp.Float(0.3 * rng.standard_normal(), 17) * (sp.sin(xs[a] * xs[b]))
        e += sp.Float(0.2 * rng.standard_normal(), 17) * (sp.exp(xs[b]) - 1 - xs[b]) * xs[a]
        rhs.append(e)
    return System.from_equations([s.name for s in xs], rhs, {}, name=f"random{seed}"), omega


def _taylor_residual(system, res, rho=0.2, M=32):
    """Taylor coefficients r_jk of H_w G + H_wbar Gbar - f(H) on the grid w = rho e^{i a},
    wbar -> independent rho e^{i b}, with H truncated at degree 4 and G at degree 5."""
    kern = system_kernels(system)
    th = 2 * np.pi * np.arange(M) / M
    z1 = rho * np.exp(1j * th)[:, None]
    z2 = rho * np.exp(1j * th)[None, :]
    q, qb = res.q, res.q.conj()
    h = {(2, 0): res.h20, (1, 1): res.h11 + 0j, (0, 2): res.h20.conj(), (3, 0): res.h30, (2, 1): res.h21,
         (1, 2): res.h21.conj(), (0, 3): res.h30.conj(), (4, 0): res.h40, (3, 1): res.h31, (2, 2): res.h22 + 0j,
         (1, 3): res.h31.conj(), (0, 4): res.h40.conj()}
    fact = np.math.factorial if hasattr(np, "math") else __import__("math").factorial
    H = q[:, None, None] * z1 + qb[:, None, None] * z2
    Hw = np.broadcast_to(q[:, None, None], H.shape).astype(complex)
    Hwb = np.broadcast_to(qb[:, None, None], H.shape).astype(complex)
    for (j, k), v in h.items():
        c = v[:, None, None] / (fact(j) * fact(k))
        H = H + c * z1**j * z2**k
        if j:
            Hw = Hw + c * j * z1 ** (j - 1) * z2**k
        if k:
            Hwb = Hwb + c * k * z1**j * z2 ** (k - 1)
    G = 1j * res.omega * z1 + res.c1 * z1**2 * z2 + res.c2 * z1**3 * z2**2
    Gb = -1j * res.omega * z2 + np.conj(res.c1) * z1 * z2**2 + np.conj(res.c2) * z1**2 * z2**3
    F = np.asarray(kern.f(H, np.zeros(0)))
    Rz = Hw * G + Hwb * Gb - F
    coef = np.fft.fft2(Rz, axes=(1, 2)) / M**2
    scale = np.fft.fft2(F, axes=(1, 2)) / M**2
    out, size = {}, {}
    for j in range(6):
        for k in range(6 - j):
            out[(j, k)] = coef[:, j, k] / rho ** (j + k)
            size[(j, k)] = np.linalg.norm(scale[:, j, k]) / rho ** (j + k)
    return out, size


@pytest.mark.parametrize("seed", [3, 11])
@pytest.mark.parametrize("sparse", [False, True])
def test_homological_equation_is_solved(seed, sparse):
    """The returned h_jk, c1, c2 solve the invariance equation H_w G + H_wbar Gbar = f(H) for
    every w^j wbar^k with j + k <= 4, and its w^3 wbar^2 component is orthogonal to p (the
    solvability condition that defines G32).  Independent of K1-K9: f is evaluated directly."""
    system, omega = _random_system(seed)
    res = invariant_coefficients(system, x0=[0, 0, 0], parameter_values={}, omega=omega, sparse=sparse)
    assert res.sparse is sparse
    coef, size = _taylor_residual(system, res)
    ref = max(size.values())
    for (j, k), r in coef.items():
        if j + k <= 4:
            assert np.linalg.norm(r) <= 1e-9 * max(size[(j, k)], ref), f"residual at w^{j} wbar^{k}"
    assert abs(np.vdot(res.p, coef[(3, 2)])) <= 1e-9 * ref, "<p, r32> != 0: c2 is wrong"
    assert abs(np.vdot(res.p.conj(), coef[(2, 3)])) <= 1e-9 * ref
    assert abs(np.vdot(res.p, res.h21)) < 1e-12 * np.linalg.norm(res.h21)
    # the same check must fail for a wrong c2 (the test can fail)
    wrong = InvariantCoefficients(**{**res.__dict__, "c2": res.c2 * (1 + 1e-6)})
    coef_w, _ = _taylor_residual(system, wrong)
    assert abs(np.vdot(res.p, coef_w[(3, 2)])) > 1e-9 * ref


def test_dense_and_sparse_paths_agree():
    system, omega = _random_system(5)
    d = invariant_coefficients(system, x0=[0, 0, 0], parameter_values={}, omega=omega, sparse=False)
    s = invariant_coefficients(system, x0=[0, 0, 0], parameter_values={}, omega=omega, sparse=True)
    assert_close(s.c1, d.c1, rtol=1e-12)
    assert_close(s.c2, d.c2, rtol=1e-12)
    phase = np.vdot(d.q, s.q)  # the two paths may choose different phases of q
    np.testing.assert_allclose(s.h21, d.h21 * phase**2 * np.conj(phase), atol=1e-12)


# ---------------------------------------------------------------------- sparse PDE check
def test_sparse_brusselator_uniform_mode():
    """Uniform mode of the 1-D Brusselator: with the per-node eigenvector q = q0 (x) 1 the
    coefficients equal the ODE's (w is the amplitude at every node); with <q,q> = 1
    (q = q0 (x) 1/sqrt N) they scale as c_k -> c_k / N^k."""
    N = 60
    system, x0, a = brusselator_1d(N)
    res = invariant_coefficients(system, x0=x0, parameter_values={}, omega=a, sparse=True)
    assert res.sparse
    assert_close(res.l1 * N, brusselator_l1(a), what="N l1")
    assert_close(res.c1.imag * N, brusselator_im_c1(a), what="N Im c1")
    assert_close(res.c2.real * N**2, -16 / 81, what="N^2 Re c2")
    bx0, bpars, bomega = brusselator_point(a)
    q0 = invariant_coefficients(brusselator(), x0=bx0, parameter_values=bpars, omega=bomega).q
    per_node = invariant_coefficients(system, x0=x0, parameter_values={}, omega=a, q=np.r_[np.full(N, q0[0]), np.full(N, q0[1])],
                                      sparse=True, normalization="none")
    assert_close(per_node.l1, brusselator_l1(a), what="l1 (per-node q)")
    assert_close(per_node.c1.imag, brusselator_im_c1(a), what="Im c1 (per-node q)")
    assert_close(per_node.c2.real, -16 / 81, what="Re c2 (per-node q)")
    for key in ("eig_residual_q", "eig_residual_p", "pq_error", "residual_h20", "residual_h21", "residual_h22"):
        assert res.diagnostics[key] < 1e-12, key
    assert res.diagnostics["cond_0"] > 1


def test_sparse_auto_switch_and_dense_agreement():
    N = 150  # n = 300 >= SPARSE_THRESHOLD
    system, x0, a = brusselator_1d(N, a=1)
    auto = invariant_coefficients(system, x0=x0, parameter_values={}, omega=a, order=1)
    assert auto.sparse
    dense = invariant_coefficients(system, x0=x0, parameter_values={}, omega=a, order=1, sparse=False)
    assert not dense.sparse
    assert_close(auto.l1 * N, brusselator_l1(1.0))
    assert_close(dense.l1 * N, brusselator_l1(1.0))


def test_sparse_wrong_omega():
    system, x0, a = brusselator_1d(20)
    with pytest.raises(NotAHopfPointError):
        invariant_coefficients(system, x0=x0, parameter_values={}, omega=1.1 * a, sparse=True)


# ---------------------------------------------------------------------- bad input
def test_order_must_be_1_or_2():
    system = stuart_landau(R(-1), R(0))
    for order in (0, 3, 1.5, True):
        with pytest.raises(ValueError, match="order"):
            invariant_coefficients(system, x0=[0, 0], parameter_values={}, omega=1.0, order=order)


def test_not_a_hopf_point():
    system = stuart_landau(R(-1), R(0))
    with pytest.raises(NotAHopfPointError, match="no eigenvalue"):
        invariant_coefficients(system, x0=[0, 0], parameter_values={}, omega=2.0)
    with pytest.raises(NotAHopfPointError):  # Re lambda = 0.1: not at the bifurcation
        invariant_coefficients(system, x0=[0, 0], parameter_values={"mu": 0.1}, omega=1.0)
    with pytest.raises(NotAHopfPointError, match="not an equilibrium"):
        invariant_coefficients(brusselator(), x0=[1.0, 1.0], parameter_values={"A": 1, "B": 2}, omega=1.0)
    with pytest.raises(NotAHopfPointError, match="not an eigenvector"):
        invariant_coefficients(system, x0=[0, 0], parameter_values={}, omega=1.0, q=np.array([1, 1j]))
    with pytest.raises(ValueError, match="omega"):
        invariant_coefficients(system, x0=[0, 0], parameter_values={}, omega=-1.0)
    with pytest.raises(ParameterError):
        invariant_coefficients(system, x0=[0, 0], parameter_values={"nu": 0}, omega=1.0)


def test_resonances_and_defective_pairs():
    x, y, z, u, v = sp.symbols("x y z u v", real=True)
    zero = System.from_equations(["x", "y", "z"], [-y - x**3, x - y**3 + z * x, x**2 + y**2], {})
    with pytest.raises(ResonanceError, match="0 i omega|zero"):
        invariant_coefficients(zero, x0=[0, 0, 0], parameter_values={}, omega=1.0)
    one_two = System.from_equations(["x", "y", "u", "v"], [-y + u * x, x, -2 * v, 2 * u + x * y], {})
    with pytest.raises(ResonanceError, match="1:2"):
        invariant_coefficients(one_two, x0=[0, 0, 0, 0], parameter_values={}, omega=1.0)
    double = System.from_equations(["x", "y", "u", "v"], [-y - x**3, x, -v + x * u, u], {})
    with pytest.raises(ResonanceError, match="multiplicity"):
        invariant_coefficients(double, x0=[0, 0, 0, 0], parameter_values={}, omega=1.0)
    jordan = System.from_equations(["x", "y", "u", "v"], [-y + u, x + v, -v - x**3, u], {})
    with pytest.raises(DefectivePairError):
        invariant_coefficients(jordan, x0=[0, 0, 0, 0], parameter_values={}, omega=1.0)


# ---------------------------------------------------------------------- result object
def test_result_object():
    res = invariant_coefficients(stuart_landau(R(-1, 2), R(1, 3)), x0=[0, 0], parameter_values={"mu": 0}, omega=1.0)
    text = str(res)  # the long text (repr is short: tests/test_results.py)
    for piece in ("A q = i omega q", "A^T p = -i omega p", "<q,q> = 1", "<p,q> = 1", "conj(a).b",
                  "c2 = G32/12", "l1 = Re c1/omega", "l2 = Re c2/omega"):
        assert piece in text
    with pytest.raises(AttributeError):
        res.c1 = 0  # frozen
    with pytest.raises(ValueError):
        res.q[0] = 0  # read-only arrays
    assert np.isrealobj(res.h11) and np.isrealobj(res.h22)
    for key in ("eig_residual_q", "eig_residual_p", "pq_error", "qq_error", "residual_h21", "cond_bordered",
                "G21_bordered_error"):
        assert key in res.diagnostics
    assert res.diagnostics["G21_bordered_error"] < 1e-12
    scaled = invariant_coefficients(stuart_landau(R(-1, 2), R(1, 3)), x0=[0, 0], parameter_values={}, omega=1.0,
                                    q=np.array([1, -1j]), normalization="none")
    assert "<q,q> = 2" in str(scaled) and "<q,q> = 2" in repr(scaled)


def test_parameter_vector_and_mapping_inputs():
    system = brusselator()
    x0, pars, omega = brusselator_point(2)
    by_name = invariant_coefficients(system, x0={"x": x0[0], "y": x0[1]}, parameter_values=pars, omega=omega, order=1)
    by_vec = invariant_coefficients(system, x0=x0, parameter_values=[2.0, 5.0], omega=omega, order=1)
    assert_close(by_name.l1, brusselator_l1(2))
    assert_close(by_vec.l1, brusselator_l1(2))
    with pytest.raises(ValueError):
        invariant_coefficients(system, x0=x0, parameter_values=[2.0], omega=omega)


def test_other_imaginary_pair_warns_and_one_to_four_resonance_skips_h40():
    """A second, non-resonant imaginary pair (+-i sqrt 2) only warns; an eigenvalue 4 i omega
    makes h40 undefined (None) but leaves c2 (which does not need h40) intact."""
    c3, c5 = R(-1, 3) + R(1, 2) * sp.I, R(2, 5) - R(1, 7) * sp.I
    sl = stuart_landau(c3, c5, with_mu=False)
    u, v = sp.symbols("u v", real=True)
    x, y = sl.states
    for freq, expect_h40 in ((sp.sqrt(2), True), (4, False)):
        system = System.from_equations(["x", "y", "u", "v"], [sl.rhs[0], sl.rhs[1], -freq * v + x**2 * u,
                                                              freq * u + y**3], {})
        with pytest.warns(IllConditionedWarning, match="imaginary axis"):
            res = invariant_coefficients(system, x0=[0, 0, 0, 0], parameter_values={}, omega=1.0)
        assert res.diagnostics["imaginary_axis_eigenvalues"] == 2
        assert_close(res.c1, complex(2 * c3))
        assert_close(res.c2, complex(4 * c5))
        assert (res.h40 is not None) is expect_h40
