"""The numeric-model path (normalform.forms) against independent references.

References: the SymPy paths (``normal_form(...).lyapunov_value(1)``: centre-manifold
recursion; ``invariant_coefficients``: Kuznetsov's formulas with symbolically
differentiated, compiled tensors), the closed forms of tests/reference/README.md, and
exact derivative tensors of normalform.model.  Nothing expected is produced by the
code under test.  Tolerance 1e-10 relative unless stated.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sps
import sympy as sp

from normalform import System, hopf_point, invariant_coefficients, load_model, normal_form
from normalform.errors import ModelError, NotAHopfPointError, ParameterError, ResonanceError
from normalform.model import system_kernels
from normalform.equilibria._hopf_point import parameter_vector
from normalform.progress import ProgressEvent
from normalform.forms import numeric_lyapunov
from normalform.model import NumericModel, multilinear_form

from conftest import MODELS
from reference import FLUTTER_RIG as RIG

RTOL = 1e-10
R = sp.Rational


def rel(a, b):
    return abs(complex(a) - complex(b)) / abs(complex(b))


# ====================================================================== (1) small SymPy models
def random_hopf_system(seed: int):
    """4 states, x' = V D(mu) V^-1 x + quadratic + cubic terms (rational coefficients).

    D(mu) = [[mu, -3/2], [3/2, mu]] (+) diag(-1, -5/2): Hopf at mu = 0, omega = 3/2.
    """
    rng = np.random.default_rng(seed)
    xs = sp.symbols("x1:5", real=True)
    mu = sp.Symbol("mu", real=True)
    while True:
        V = sp.Matrix(4, 4, [int(v) for v in rng.integers(-3, 4, 16)])
        if V.det() != 0:
            break
    D = sp.diag(sp.Matrix([[mu, -R(3, 2)], [R(3, 2), mu]]), -1, -R(5, 2))
    J = V * D * V.inv()
    x = sp.Matrix(xs)
    rhs = J * x
    monos2 = [a * b for i, a in enumerate(xs) for b in xs[i:]]
    monos3 = [a * b * c for i, a in enumerate(xs) for j, b in enumerate(xs[i:], i) for c in xs[j:]]
    for i in range(4):
        for m in monos2:
            rhs[i] += R(int(rng.integers(-4, 5)), 4) * m
        for m in rng.choice(len(monos3), 6, replace=False):
            rhs[i] += R(int(rng.integers(-4, 5)), 4) * monos3[m]
    return System.from_equations([s.name for s in xs], list(rhs), {"mu": 0}, name=f"random4_{seed}",
                                 hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})


def _brusselator():
    return load_model(MODELS / "brusselator.toml")


def _lorenz():
    return load_model(MODELS / "lorenz.toml")


def _flutter():
    return load_model(MODELS / "flutter_rig.py")


@pytest.mark.parametrize("make", [_brusselator, _lorenz, lambda: random_hopf_system(7), _flutter],
                         ids=["brusselator", "lorenz", "random4", "flutter_rig"])
def test_from_system_matches_sympy_paths(make):
    m = make()
    h = hopf_point(m)
    model = NumericModel.from_system(m)
    res = numeric_lyapunov(model, x0=h.equilibrium, parameter_values=h.parameter_values, omega_guess=0.97 * h.omega)
    inv = invariant_coefficients(m, h, order=1)
    nf = normal_form(m, 3, hopf=h)
    assert res.omega == pytest.approx(h.omega, rel=1e-12)
    assert rel(res.c1, inv.c1) <= RTOL  # complex c1 (Im c1 too)
    assert rel(res.l1, nf.lyapunov_value(1)) <= RTOL
    assert rel(res.l1, inv.l1) <= RTOL
    # the convention
    A = model.jacobian_at(h.equilibrium, model.parameter_vector(h.parameter_values)).toarray()
    q, p = res.q, res.p
    assert np.linalg.norm(A @ q - 1j * res.omega * q) < 1e-12 * np.linalg.norm(A)
    assert np.linalg.norm(A.T @ p + 1j * res.omega * p) < 1e-12 * np.linalg.norm(A) * np.linalg.norm(p)
    assert abs(np.vdot(q, q) - 1) < 1e-14 and abs(np.vdot(p, q) - 1) < 1e-13
    # both paths fix the phase of q the same way (largest entry real positive): same h20, h11
    # (relative to the size of the second-order terms: h11 = 0 exactly for the Brusselator)
    size2 = max(np.max(np.abs(inv.h20)), np.max(np.abs(inv.h11)))
    for mine, theirs in ((res.h20, inv.h20), (res.h11, inv.h11)):
        assert np.max(np.abs(mine - theirs)) <= RTOL * size2
    assert res.diagnostics["c1_radius_error"] < 1e-11
    assert "<q,q> = 1" in res.convention and "A^T p = -i omega p" in str(res)  # the long text; repr is short


def test_flutter_rig_reference_value():
    """l1 = -4.5501e-5 k_a3 + 8.4150e-7 k_a2^2 (tests/reference/flutter_rig.json, 5 digits) = 0.24635 at defaults."""
    m = _flutter()
    h = hopf_point(m)
    assert h.value == pytest.approx(RIG["flutter_speed"], abs=1e-4) and h.omega == pytest.approx(RIG["flutter_omega"], abs=1e-4)
    res = numeric_lyapunov(NumericModel.from_system(m), h)
    expected = RIG["l1_k_a3"] * RIG["k_a3"] + RIG["l1_k_a2_squared"] * RIG["k_a2"] ** 2
    assert res.l1 == pytest.approx(expected, rel=2e-4)
    assert res.criticality == "subcritical"


def test_omega_guess_and_given_q_p_agree():
    m = random_hopf_system(11)
    h = hopf_point(m)
    model = NumericModel.from_system(m)
    a = numeric_lyapunov(model, h)
    b = numeric_lyapunov(model, x0=h.equilibrium, parameter_values=h.parameter_values, q=3j * h.q, p=h.p)
    inv = invariant_coefficients(m, h, order=1)
    assert rel(a.c1, inv.c1) <= RTOL and rel(b.c1, inv.c1) <= RTOL


# ====================================================================== (2) hand-written sparse Brusselator
def brusselator_pde(N: int, A: float, Du: float = 1.0, Dv: float = 0.5, length: float = 10.0):
    """u' = A - (B+1) u + u^2 v + Du u_xx, v' = B u - u^2 v + Dv v_xx, mirror Neumann BCs.

    Written by hand with NumPy / scipy.sparse (no SymPy).  Du >= Dv makes every
    non-uniform mode stable at B_c = 1 + A^2 (det of mode k: A^2 + A^2 k^2 (Du - Dv)
    + Du Dv k^4 > 0, trace < 0), so the uniform mode is the critical one.
    """
    h = length / (N - 1)
    lap = sps.lil_matrix((N, N))
    for i in range(N):
        lap[i, i] = -2.0
        lap[i, i - 1 if i > 0 else 1] += 1.0
        lap[i, i + 1 if i < N - 1 else N - 2] += 1.0
    lap = lap.tocsr() / h**2

    def f(x, p):
        a, b, du, dv = p
        u, v = x[:N], x[N:]
        return np.concatenate([a - (b + 1) * u + u**2 * v + du * (lap @ u), b * u - u**2 * v + dv * (lap @ v)])

    def jac(x, p):
        a, b, du, dv = p
        u, v = x[:N], x[N:]
        return sps.bmat([[sps.diags(2 * u * v - b - 1) + du * lap, sps.diags(u**2)],
                         [sps.diags(b - 2 * u * v), dv * lap - sps.diags(u**2)]], format="csr")

    B = 1 + A**2
    model = NumericModel(f, jac, 2 * N, name=f"brusselator_pde_{N}", parameters={"A": A, "B": B, "Du": Du, "Dv": Dv})
    return model, np.r_[np.full(N, A), np.full(N, B / A)]


@pytest.mark.parametrize("N", [50, 500])
@pytest.mark.parametrize("A", [1.0, 2.0])
def test_sparse_brusselator_uniform_mode(N, A):
    """q = q0 (x) 1/sqrt(N) gives c1 = c1_ODE / N: N l1 = -(A^2+2)/(2A(2A^2+1)),
    N Im c1 = -(4A^4 - 7A^2 + 4)/(6A(2A^2+1)) (closed form, tests/reference/README.md)."""
    model, x0 = brusselator_pde(N, A)
    res = numeric_lyapunov(model, x0=x0, omega_guess=0.97 * A)
    assert res.omega == pytest.approx(A, rel=1e-12)
    assert rel(N * res.l1, -(A**2 + 2) / (2 * A * (2 * A**2 + 1))) <= RTOL
    assert rel(N * res.c1.imag, -(4 * A**4 - 7 * A**2 + 4) / (6 * A * (2 * A**2 + 1))) <= RTOL
    # the eigenvector is the uniform mode
    u, v = res.q[:N], res.q[N:]
    assert np.ptp(np.abs(u)) < 1e-10 and np.ptp(np.abs(v)) < 1e-10
    # the same with omega given (bordered LU only)
    stages = []
    res2 = numeric_lyapunov(model, x0=x0, omega=A, progress=stages.append)
    assert [e.data["stage"] for e in stages] == ["eigenvectors", "forms", "solves", "forms (second stage)"]
    assert all(isinstance(e, ProgressEvent) and e.task == "numeric_lyapunov" and e.total == 4 for e in stages)
    assert rel(res2.c1, res.c1) <= RTOL
    assert set(res.timings) == {"eigenvectors", "forms", "solves", "total"}


def test_sparse_brusselator_against_sympy_model():
    """The hand-written f and Jacobian agree with the SymPy statement of the same PDE (N = 8)."""
    N, A = 8, 2
    model, x0 = brusselator_pde(N, float(A))
    u = sp.symbols(f"u0:{N}", real=True)
    v = sp.symbols(f"v0:{N}", real=True)
    a, b, du, dv = sp.symbols("A B Du Dv", real=True)
    h2 = R(10, N - 1) ** 2

    def lap(w, i):
        return (w[i - 1 if i > 0 else 1] - 2 * w[i] + w[i + 1 if i < N - 1 else N - 2]) / h2

    rhs = [a - (b + 1) * u[i] + u[i] ** 2 * v[i] + du * lap(u, i) for i in range(N)]
    rhs += [b * u[i] - u[i] ** 2 * v[i] + dv * lap(v, i) for i in range(N)]
    m = System.from_equations([s.name for s in u + v], rhs, {"A": A, "B": 1 + A**2, "Du": 1, "Dv": R(1, 2)})
    inv = invariant_coefficients(m, x0=x0, parameter_values={}, omega=float(A), order=1)
    res = numeric_lyapunov(model, x0=x0, omega=float(A))
    assert rel(res.c1, inv.c1) <= RTOL


# ====================================================================== (3) non-polynomial analytic f
def analytic_system():
    """x0 = 0 is an equilibrium; Hopf at mu = 0 with omega = 2; sin, exp, cos and a rational term."""
    x, y, z = sp.symbols("x y z", real=True)
    mu = sp.Symbol("mu", real=True)
    rhs = [mu * x - 2 * sp.sin(y) + R(3, 10) * (sp.exp(x) - 1 - x) + x * z,
           2 * sp.sin(x) + mu * y - x**2 * sp.cos(y) + R(1, 2) * y * z / (2 + x),
           -z + sp.sin(x * y) + R(1, 5) * (sp.exp(x + y) - 1 - x - y) * sp.cos(z)]
    return System.from_equations(["x", "y", "z"], rhs, {"mu": 0}, name="analytic",
                                 hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})


def test_non_polynomial_model_matches_sympy_path():
    m = analytic_system()
    h = hopf_point(m)
    assert h.value == pytest.approx(0, abs=1e-12) and h.omega == pytest.approx(2, rel=1e-12)
    model = NumericModel.from_system(m)
    res = numeric_lyapunov(model, x0=h.equilibrium, parameter_values=h.parameter_values, omega_guess=1.9)
    inv = invariant_coefficients(m, h, order=1)
    assert rel(res.c1, inv.c1) <= RTOL
    assert rel(res.l1, normal_form(m, 3, hopf=h).lyapunov_value(1)) <= RTOL
    assert res.diagnostics["c1_radius_error"] < 1e-10


def _random_complex(n, rng):
    return rng.standard_normal(n) + 1j * rng.standard_normal(n)


@pytest.mark.parametrize("make", [analytic_system, lambda: random_hopf_system(3)], ids=["analytic", "random4"])
def test_forms_match_exact_tensors(make):
    """B, C, D from circles vs the symbolically differentiated tensors at a non-zero point."""
    m = make()
    model = NumericModel.from_system(m)
    kern = system_kernels(m)
    pvec = parameter_vector(m)
    rng = np.random.default_rng(5)
    x0 = 0.3 * rng.standard_normal(m.n)
    for k in (2, 3, 4):
        vecs = [_random_complex(m.n, rng) for _ in range(k)]
        exact = kern.derivative(k).contract(vecs, x0, pvec)
        got = multilinear_form(model, x0, vecs)
        if kern.derivative(k).nnz == 0:  # the cubic random model: D = 0, computed within the round-off bound
            assert 0 < np.max(np.abs(got.value)) <= got.roundoff and got.relative_roundoff == 1
            continue
        assert np.max(np.abs(got.value - exact)) <= 1e-10 * np.max(np.abs(exact)), k
        assert got.relative_error < 1e-10
        # repeated vectors use one circle; same value
        same = multilinear_form(model, x0, [vecs[0]] * k)
        exact_same = kern.derivative(k).contract([vecs[0]] * k, x0, pvec)
        assert np.max(np.abs(same.value - exact_same)) <= 1e-10 * np.max(np.abs(exact_same))


def test_documented_exactness_and_error_estimate():
    """Degree < points: exact; degree >= points + k: aliased, and the two-radius estimate sees it."""
    deg = 18

    def f(x, p):
        return np.stack([x[0] ** deg + x[1], -x[0] + x[0] * x[1] ** 2])

    model = NumericModel(f, lambda x, p: sps.csr_matrix(np.array([[deg * x[0] ** (deg - 1), 1.0],
                                                                    [-1 + x[1] ** 2, 2 * x[0] * x[1]]])), 2)
    x0 = np.array([0.7, -0.4])
    u, v = np.array([1.0 + 0.5j, 0.3]), np.array([-0.2j, 1.0])
    # exact B(u, v): d^2/dx0^2 of x0^18 -> 18*17 x0^16 u0 v0; second row 2 x0 (u0 v1 + u1 v0) ... x0 x1^2
    B = np.array([deg * (deg - 1) * x0[0] ** (deg - 2) * u[0] * v[0],
                  2 * x0[1] * (u[0] * v[1] + u[1] * v[0]) + 2 * x0[0] * u[1] * v[1]])
    good = multilinear_form(model, x0, [u, v], points=20)
    assert np.max(np.abs(good.value - B)) <= 1e-12 * np.max(np.abs(B))
    bad = multilinear_form(model, x0, [u, v], points=8, radius=0.5)
    actual = np.max(np.abs(bad.value - B))
    assert actual > 1e-6 * np.max(np.abs(B))  # aliasing of the degree-18 term is visible
    assert 0.3 * actual <= bad.error <= 3 * actual  # and the second radius estimates it


# ====================================================================== (4) bad input
def test_not_a_hopf_point_reports_re_lambda():
    model, x0 = brusselator_pde(40, 2.0, length=1.0)  # short domain: non-uniform modes far away
    B = 5.2
    x0b = np.r_[np.full(40, 2.0), np.full(40, B / 2.0)]
    # uniform mode: lambda = (B - B_c)/2 + i sqrt(A^2 - (B - B_c)^2/4) = 0.1 + 1.99750i
    with pytest.raises(NotAHopfPointError, match=r"(0\.1|0\.09999999\d*)\+1\.9974984\d*j: \|Re lambda\| = 0\.1 "):
        numeric_lyapunov(model, x0=x0b, parameter_values={"B": B}, omega_guess=1.95)
    with pytest.raises(NotAHopfPointError, match=r"\|Re lambda\| = 0\.1,"):
        numeric_lyapunov(model, x0=x0b, parameter_values={"B": B}, omega=2.0)
    with pytest.raises(NotAHopfPointError, match="not an eigenvalue"):
        numeric_lyapunov(model, x0=x0, omega=2.3)
    with pytest.raises(NotAHopfPointError, match="not an equilibrium"):
        numeric_lyapunov(model, x0=x0 + 0.1, omega_guess=2.0)
    with pytest.raises(ValueError, match="omega_guess"):
        numeric_lyapunov(model, x0=x0)
    with pytest.raises(ValueError, match="positive"):
        numeric_lyapunov(model, x0=x0, omega=-2.0)
    with pytest.raises(ValueError, match="entries"):
        numeric_lyapunov(model, x0=x0[:-1], omega=2.0)
    with pytest.raises(ParameterError, match="Dw"):
        numeric_lyapunov(model, x0=x0, parameter_values={"Dw": 1.0}, omega=2.0)
    with pytest.raises(ValueError, match="points"):
        numeric_lyapunov(model, x0=x0, omega=2.0, points=2)


def test_bad_models():
    with pytest.raises(ModelError):
        NumericModel(lambda x, p: x, lambda x, p: sps.eye(2), 0)
    with pytest.raises(ModelError):
        NumericModel("f", lambda x, p: sps.eye(2), 2)
    wrong_f = NumericModel(lambda x, p: np.zeros(3), lambda x, p: sps.csr_matrix([[0, -1.0], [1.0, 0]]), 2)
    with pytest.raises(ModelError, match="shape"):
        numeric_lyapunov(wrong_f, x0=np.zeros(2), omega=1.0)
    wrong_j = NumericModel(lambda x, p: x, lambda x, p: sps.eye(3), 2)
    with pytest.raises(ModelError, match="jacobian"):
        numeric_lyapunov(wrong_j, x0=np.zeros(2), omega=1.0)
    with pytest.raises(TypeError, match="NumericModel"):
        numeric_lyapunov(_brusselator(), x0=[1.0, 2.0], omega=1.0)


def test_zero_eigenvalue_is_a_resonance():
    """x' = -y + x z, y' = x, z' = z^2: A has the eigenvalue 0 besides +-i (h11 undefined)."""
    def f(x, p):
        return np.stack([-x[1] + x[0] * x[2], x[0], x[2] ** 2])

    def jac(x, p):
        return sps.csr_matrix(np.array([[x[2], -1.0, x[0]], [1.0, 0, 0], [0, 0, 2 * x[2]]]))

    model = NumericModel(f, jac, 3)
    with pytest.raises(ResonanceError):
        numeric_lyapunov(model, x0=np.zeros(3), omega=1.0)


def test_non_vectorised_f_is_called_column_by_column():
    m = _brusselator()
    h = hopf_point(m)
    kern = system_kernels(m)
    calls = []

    def f(x, p):
        assert x.ndim == 1
        calls.append(1)
        return kern.f(x, p).reshape(2)

    model = NumericModel(f, lambda x, p: kern.jac.to_scipy(x, p), 2, parameters={"A": 1.0, "B": 2.0},
                         vectorized=False)
    res = numeric_lyapunov(model, h)
    assert rel(res.l1, -0.5) <= RTOL  # A = 1: -(1+2)/(2*3)
    assert len(calls) == res.diagnostics["f_evaluations"] + 1
