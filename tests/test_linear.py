"""Equilibria, eigenvalue loci and Hopf points against closed forms and published numbers."""

import math

import numpy as np
import pytest
import sympy as sp

from normalform import System, load_model
from normalform.errors import HopfNotFoundError, ModelError, ParameterError
from normalform.equilibria import (
    DefectiveHopfPoint,
    HopfPoint,
    eigenvalue_loci,
    equilibrium,
    hopf_point,
    hopf_points,
    jacobian_at,
)

from conftest import MODELS
from reference import FLUTTER_RIG as RIG


def exact_jacobian(system, point):
    """The Jacobian evaluated from the SymPy expressions directly (independent of the kernels)."""
    subs = {system.parameter(k): v for k, v in point.parameter_values.items()}
    subs.update(dict(zip(system.states, point.equilibrium)))
    return np.array(system.jacobian.xreplace(subs).evalf(30), dtype=complex)


def check_eigenvectors(point):
    A = exact_jacobian(point.system, point)
    q, p, w = point.q, point.p, point.omega
    assert w > 0
    assert np.linalg.norm(A @ q - 1j * w * q) < 1e-12 * np.linalg.norm(A)
    assert np.linalg.norm(A.T @ p + 1j * w * p) < 1e-11 * np.linalg.norm(A) * np.linalg.norm(p)
    assert abs(np.vdot(q, q) - 1) < 1e-14
    assert abs(np.vdot(p, q) - 1) < 1e-13
    j = np.argmax(np.abs(q))
    assert abs(q[j].imag) < 1e-15 and q[j].real > 0


def finite_difference_derivative(system, point, h=1e-5):
    """d lambda/d parameter by central differences of numpy eigenvalues (independent check)."""
    vals = []
    for s in (-1, 1):
        pv = dict(point.parameter_values)
        pv[point.parameter] = point.value + s * h
        x = equilibrium(system, pv, point.equilibrium)
        ev = np.linalg.eigvals(jacobian_at(system, x, pv))
        vals.append(ev[np.argmin(np.abs(ev - 1j * point.omega))])
    return (vals[1] - vals[0]) / (2 * h)


# ------------------------------------------------------------------ flutter rig (paper 001)
def test_flutter_rig_table2(flutter_rig):
    h = hopf_point(flutter_rig)
    assert isinstance(h, HopfPoint)
    assert h.value == pytest.approx(RIG["flutter_speed"], rel=1e-4)
    assert h.omega == pytest.approx(RIG["flutter_omega"], rel=1e-4)
    assert h.transversality == pytest.approx(RIG["eigenvalue_derivative"].real, rel=1e-3)
    assert h.eigenvalue_derivative.imag == pytest.approx(RIG["eigenvalue_derivative"].imag, rel=1e-3)
    assert np.allclose(h.equilibrium, 0)
    check_eigenvectors(h)
    fd = finite_difference_derivative(flutter_rig, h)
    assert abs(fd - h.eigenvalue_derivative) < 1e-7
    # located to machine precision, not to the sampling grid
    ev = np.linalg.eigvals(exact_jacobian(flutter_rig, h))
    assert np.max(ev.real) == pytest.approx(0, abs=1e-12)


def test_flutter_rig_appendix_A2_eigenvalues(flutter_rig):
    """k_a = 54.1223 reproduces every printed digit of (Appendix A.2) and U_f = 17.96."""
    h = hopf_point(flutter_rig.with_defaults(k_a="54.1223"))
    assert round(h.value, 2) == 17.96
    assert round(h.omega, 2) == 15.48
    ev = h.eigenvalues
    other = sorted((e for e in ev if abs(e.imag) > 1 and e.real < -1 and e.imag > 0), key=lambda e: e.real)
    assert len(other) == 1
    assert round(other[0].real, 2) == -3.22 and round(other[0].imag, 2) == 16.43
    real = sorted(e.real for e in ev if abs(e.imag) < 1e-9)
    assert round(real[0], 2) == -35.42
    assert round(real[1], 4) == -5.4133
    assert h.frequency_hz == pytest.approx(2.46, abs=0.005)


# ------------------------------------------------------------------ Wang airfoil (paper 000)
def test_wang_airfoil_non_semi_simple(wang_airfoil):
    pc_exact = math.sqrt((1275 - 25 * math.sqrt(742)) / 338)
    assert pc_exact == pytest.approx(1.3256773153362045, abs=1e-15)
    pts = hopf_points(wang_airfoil)
    assert len(pts) == 1
    h = pts[0]
    assert isinstance(h, DefectiveHopfPoint)
    assert h.kind == "non-semi-simple"
    assert abs(h.value - pc_exact) < 1e-12
    assert abs(h.omega - 0.6731888762584829) < 1e-12
    assert abs(h.eigenvalue.real) < 1e-12
    # Jordan chain: A u1 = lam u1, A u2 = lam u2 + u1, V^H U = I on the block
    A = exact_jacobian(wang_airfoil, h)
    lam = h.eigenvalue
    assert np.linalg.norm(A @ h.u1 - lam * h.u1) < 1e-12
    assert np.linalg.norm(A @ h.u2 - lam * h.u2 - h.u1) < 1e-12
    G = np.array([[np.vdot(h.v1, h.u1), np.vdot(h.v1, h.u2)], [np.vdot(h.v2, h.u1), np.vdot(h.v2, h.u2)]])
    assert np.allclose(G, np.eye(2), atol=1e-12)
    # rank(A - lam I) = n - 1 although lam is double: geometric multiplicity one
    s = np.linalg.svd(A - lam * np.eye(4), compute_uv=False)
    assert s[-1] < 1e-12 and s[-2] > 0.1
    # Puiseux coefficient v2^H A_p u1 = 0.130094765 (independent recomputation; tests/test_control_data.py)
    assert h.puiseux_coefficient.real == pytest.approx(0.130094765, abs=1e-9)
    assert h.transversality is None


def test_wang_airfoil_state_matrix_88(wang_airfoil):
    A88 = np.array([
        [0.0, 0.0, -0.28571429, -0.19632103],
        [0.0, 0.0, 0.14285714, -0.62065221],
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
    ])
    A = jacobian_at(wang_airfoil, np.zeros(4), {"p": 1.32567735})
    assert np.max(np.abs(A - A88)) < 1e-8


def test_wang_airfoil_splitting_matches_puiseux(wang_airfoil):
    """Eigenvalues at p_c + 0.001 (independently recomputed: +-0.01140763 +- 0.67299282 j) vs sqrt(c eps)."""
    h = hopf_point(wang_airfoil)
    eps = 1e-3
    ev = np.linalg.eigvals(jacobian_at(wang_airfoil, np.zeros(4), {"p": h.value + eps}))
    up = ev[ev.imag > 0]
    assert np.allclose(sorted(up.real), [-0.01140763, 0.01140763], atol=1e-8)
    assert np.allclose(up.imag, 0.67299282, atol=1e-8)
    assert math.sqrt(eps * h.puiseux_coefficient.real) == pytest.approx(0.0114059092, abs=1e-9)


# ------------------------------------------------------------------ oracles with closed forms
def test_stuart_landau():
    m = load_model(MODELS / "stuart_landau.toml")
    h = hopf_point(m)
    assert h.value == pytest.approx(0, abs=1e-15)
    assert h.omega == pytest.approx(1, abs=1e-15)
    assert h.transversality == pytest.approx(1, abs=1e-14)
    check_eigenvectors(h)


@pytest.mark.parametrize("A", [1, 2, "3/2"])
def test_brusselator(A):
    m = load_model(MODELS / "brusselator.toml")
    a = float(sp.Rational(A))
    bc = 1 + a**2
    h = hopf_point(m, bracket=(bc - 0.7, bc + 0.9), parameter_values={"A": A}, guess={"x": a, "y": 1.0})
    assert h.value == pytest.approx(bc, rel=1e-14)
    assert h.omega == pytest.approx(a, rel=1e-14)
    assert h.transversality == pytest.approx(0.5, rel=1e-12)
    assert np.allclose(h.equilibrium, [a, bc / a], rtol=1e-14)
    check_eigenvectors(h)


def test_van_der_pol():
    h = hopf_point(load_model(MODELS / "van_der_pol.toml"))
    assert h.value == pytest.approx(0, abs=1e-15)
    assert h.omega == pytest.approx(1, rel=1e-14)
    assert h.transversality == pytest.approx(0.5, rel=1e-13)


def test_lorenz_nontrivial_equilibrium():
    m = load_model(MODELS / "lorenz.toml")
    h = hopf_point(m)
    sigma, b = 10.0, 8.0 / 3.0
    rh = sigma * (sigma + b + 3) / (sigma - b - 1)
    assert h.value == pytest.approx(rh, rel=1e-13)
    assert h.omega == pytest.approx(math.sqrt(2 * b * sigma * (sigma + 1) / (sigma - b - 1)), rel=1e-13)
    xe = math.sqrt(b * (rh - 1))
    assert np.allclose(h.equilibrium, [xe, xe, rh - 1], rtol=1e-12)
    check_eigenvectors(h)
    fd = finite_difference_derivative(m, h)
    assert abs(fd - h.eigenvalue_derivative) < 1e-7  # includes the motion of the equilibrium


def test_two_hopf_points_sorted():
    m = System.from_equations(
        ["x", "y"],
        ["r*(2 - r)*x - y - (x**2 + y**2)*x", "x + r*(2 - r)*y - (x**2 + y**2)*y"],
        {"r": 0.5},
        hopf={"parameter": "r", "bracket": (-1, 3)},
    )
    pts = hopf_points(m)
    assert [round(p.value, 12) for p in pts] == [0.0, 2.0]
    assert pts[0].transversality == pytest.approx(2) and pts[1].transversality == pytest.approx(-2)


def test_refine_from_guess_only():
    m = System.from_equations(["x", "y"], ["(r - 1/3)*x - 2*y", "2*x + (r - 1/3)*y"], {"r": 0},
                              hopf={"parameter": "r", "guess": 0.2})
    h = hopf_point(m)
    assert h.value == pytest.approx(1 / 3, rel=1e-15) and h.omega == pytest.approx(2, rel=1e-15)


# ------------------------------------------------------------------ loci and bad input
def test_eigenvalue_loci_and_plot(flutter_rig):
    loci = eigenvalue_loci(flutter_rig, "U", np.linspace(10, 20, 21))
    assert loci.eigenvalues.shape == (21, 6)
    # at zero... the two aeroelastic modes: largest real part changes sign between 17 and 18.5 m/s
    maxre = loci.eigenvalues.real.max(axis=1)
    assert maxre[loci.values <= 17].max() < 0 < maxre[loci.values >= 18.5].min()
    import matplotlib

    matplotlib.use("Agg")
    fig = loci.plot()
    assert len(fig.axes) == 2
    fig2 = loci.plot(kind="plane")
    assert fig2.axes[0].get_xlabel() == "Re λ"


def test_bracket_without_hopf_point(flutter_rig):
    with pytest.raises(HopfNotFoundError, match=r"no complex pair crosses the imaginary axis for U in \[5, 10\]"):
        hopf_points(flutter_rig, "U", (5, 10))


def test_parameter_not_in_model(flutter_rig):
    with pytest.raises(ParameterError, match="bifurcation parameter 'V' is not a parameter of model 'flutter_rig'"):
        hopf_points(flutter_rig, "V", (5, 25))


def test_forced_model_rejected():
    m = System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], F=["cos(t)"], parameters={"mu": 0},
                               hopf={"parameter": "mu", "bracket": (-1, 1)})
    with pytest.raises(ModelError, match="autonomous"):
        hopf_points(m)
