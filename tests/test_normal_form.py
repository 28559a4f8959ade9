"""Center manifold and classical Hopf normal form against closed forms, the invariant
(Kuznetsov) formulas, continuation and direct simulation."""

import dataclasses
import math
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from normalform import (
    System,
    center_manifold,
    hopf_point,
    invariant_coefficients,
    load_model,
    normal_form,
)
import normalform.manifold._center_manifold as manifold_module
from normalform.errors import (
    DefectivePairError,
    DegenerateError,
    HopfNotFoundError,
    ModelError,
    NonSmoothError,
    ParameterError,
    ResonanceError,
)
from normalform.forms._classical import MU, _real_part
from normalform.model import system_kernels
from normalform.oracles import random_hopf_system

from conftest import MODELS
from reference import FLUTTER_RIG as RIG

R = sp.Rational


def sym(name):
    return sp.Symbol(name, real=True)


# ------------------------------------------------------------------ closed forms
def test_stuart_landau_cubic_quintic_exact_symbolic():
    m = load_model(MODELS / "stuart_landau.toml")
    nf = normal_form(m, 5, symbolic="c3r,c3i,c5r,c5i")
    assert nf.exact
    c3 = sym("c3r") + sp.I * sym("c3i")
    c5 = sym("c5r") + sp.I * sym("c5i")
    assert sp.expand(nf.c(1) - 2 * c3) == 0
    assert sp.expand(nf.c(2) - 4 * c5) == 0
    assert sp.expand(nf.lyapunov(1) - 2 * sym("c3r")) == 0
    assert sp.expand(nf.lyapunov(2) - 4 * sym("c5r")) == 0
    assert nf.eigenvalue_series() == MU + sp.I
    assert nf.manifold.residual == 0


def test_generic_planar_system_guckenheimer_holmes():
    """x' = mu x - omega y + f, y' = omega x + mu y + g with every coefficient symbolic:
    Re c1 = 2 a with a of Guckenheimer-Holmes (3.4.11) (q = (1, -i)/2 there, <q,q> = 1 here)."""
    names = "omega a20 a11 a02 a30 a21 a12 a03 b20 b11 b02 b30 b21 b12 b03".split()
    S = {n: sym(n) for n in names}
    x, y = sym("x"), sym("y")
    f = sum(S[f"a{i}{j}"] * x**i * y**j for i, j in [(2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3)])
    g = sum(S[f"b{i}{j}"] * x**i * y**j for i, j in [(2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3)])
    pars = {n: ("1" if n == "omega" else f"{(i % 5) - 2}/{(i % 3) + 2}") for i, n in enumerate(names)}
    pars["mu"] = 0
    mu = sym("mu")
    m = System.from_equations(["x", "y"], [mu * x - S["omega"] * y + f, S["omega"] * x + mu * y + g], pars,
                              hopf={"parameter": "mu", "bracket": (-1, 1)})
    nf = normal_form(m, 3, symbolic=names)
    assert nf.exact

    def d(e, *v):
        return sp.diff(e, *v).subs({x: 0, y: 0})

    w = S["omega"]
    a = R(1, 16) * (d(f, x, x, x) + d(f, x, y, y) + d(g, x, x, y) + d(g, y, y, y)) + 1 / (16 * w) * (
        d(f, x, y) * (d(f, x, x) + d(f, y, y)) - d(g, x, y) * (d(g, x, x) + d(g, y, y))
        - d(f, x, x) * d(g, x, x) + d(f, y, y) * d(g, y, y))
    assert sp.simplify(_real_part(nf.c(1)) - 2 * a) == 0
    assert sp.simplify(nf.lyapunov(1) - 2 * a / w) == 0


@pytest.mark.parametrize("A", [1, 2])
def test_brusselator_closed_forms(A):
    m = load_model(MODELS / "brusselator.toml").with_defaults(A=str(A))
    h = hopf_point(m, bracket=(A**2 + 0.5, A**2 + 1.7), guess={"x": A, "y": 1.0})
    nf = normal_form(m, 5, hopf=h)
    assert nf.exact
    a = sp.Integer(A)
    assert nf.lyapunov(1) == -(a**2 + 2) / (2 * a * (2 * a**2 + 1))
    assert sp.im(nf.c(1)) == -(4 * a**4 - 7 * a**2 + 4) / (6 * a * (2 * a**2 + 1))
    assert sp.re(nf.c(2)) == {1: R(-1, 54), 2: R(-16, 81)}[A]
    assert nf.eigenvalue[1] == R(1, 2)
    lco = nf.lco()
    assert lco.side == "above" and lco.stable
    # squared first-harmonic amplitudes 4A^2 (B-Bc)/(A^2+2) and 4(A^2+1)(B-Bc)/(A^2+2)
    assert lco.amplitude_coefficient["x"] ** 2 == pytest.approx(4 * A**2 / (A**2 + 2), rel=1e-13)
    assert lco.amplitude_coefficient["y"] ** 2 == pytest.approx(4 * (A**2 + 1) / (A**2 + 2), rel=1e-13)
    # period slope (T/T0 - 1)/(B - Bc) = (4A^4 - 7A^2 + 4)/(6A^2(A^2+2)), i.e. Omega_1/omega0 = -that
    assert lco.frequency[1] / lco.frequency[0] == -(4 * a**4 - 7 * a**2 + 4) / (6 * a**2 * (a**2 + 2))


def test_van_der_pol_closed_forms():
    nf = normal_form(load_model(MODELS / "van_der_pol.toml"), 5)
    assert nf.c(1) == R(-1, 4) and nf.eigenvalue[1] == R(1, 2)
    lco = nf.lco()
    assert lco.amplitude_coefficient["x"] == pytest.approx(2, rel=1e-14)  # x amplitude 2 sqrt(mu)
    # period T = 2 pi (1 + mu^2/16 + O(mu^3))  <=>  Omega = 1 - mu^2/16 + ...
    assert lco.frequency[0] == 1 and lco.frequency[1] == 0 and lco.frequency[2] == R(-1, 16)


def test_oracle_subcritical_l1_is_one():
    m = System.from_equations(["x", "y"], ["mu*x - y + x*y**2", "x + mu*y + y**3"], {"mu": 0},
                              hopf={"parameter": "mu", "bracket": (-1, 1)})
    nf = normal_form(m, 3)
    assert nf.lyapunov(1) == 1 and nf.criticality == "subcritical"
    lco = nf.lco()
    assert lco.side == "below" and not lco.stable
    # |w|^2 = -mu, so x^2 + y^2 = 2|w|^2 = -2 mu (|q_i| = 1/sqrt 2); x amplitude sqrt(2 |mu|)
    assert lco.radius_squared[0] == -1
    assert lco.amplitude_coefficient["x"] == pytest.approx(math.sqrt(2), rel=1e-14)


def test_duffing_van_der_pol_c2():
    """x'' + x + beta x^3 = (mu - x^2) x': with q = (1, i), c1 = -1/2 + 3 beta i/2 and Re c2 = beta/2.
    <q,q> = 2 there, so here c1 -> c1/2 and c2 -> c2/4."""
    m = System.from_equations(["x", "v"], ["v", "-x - beta*x**3 + (mu - x**2)*v"], {"beta": "3/7", "mu": 0},
                              hopf={"parameter": "mu", "bracket": (-1, 1)})
    nf = normal_form(m, 5, symbolic="beta")
    beta = sym("beta")
    assert sp.expand(nf.c(1) - (R(-1, 2) + R(3, 2) * beta * sp.I) / 2) == 0
    assert sp.expand(_real_part(nf.c(2)) - beta / 2 / 4) == 0


# ------------------------------------------------------------------ flutter rig
def test_flutter_rig_l1_symbolic(flutter_rig):
    nf = normal_form(flutter_rig, 3, symbolic="k_a2,k_a3")
    l1 = sp.Poly(sp.expand(nf.lyapunov(1)), sym("k_a2"), sym("k_a3"))
    assert set(l1.monoms()) == {(2, 0), (0, 1)}  # exactly a k_a2^2 + b k_a3
    assert float(l1.coeff_monomial(sym("k_a3"))) == pytest.approx(RIG["l1_k_a3"], rel=1e-4)
    assert float(l1.coeff_monomial(sym("k_a2") ** 2)) == pytest.approx(RIG["l1_k_a2_squared"], rel=1e-4)
    assert nf.transversality == pytest.approx(RIG["eigenvalue_derivative"].real, rel=1e-4)
    assert nf.criticality == "subcritical"
    assert nf.manifold.residual < 1e-12


def test_flutter_rig_amplitude_vs_continuation(flutter_rig):
    """Near U_f the predicted heave amplitude approaches the continued unstable branch."""
    from normalform import continue_from_hopf

    h = hopf_point(flutter_rig)
    Us = [h.value - 0.4, h.value - 0.2, h.value - 0.05]
    branch = continue_from_hopf(flutter_rig, hopf=h, to=h.value - 0.45, values=Us)
    uz = sorted((p for p in branch.special_points if p.kind == "UZ"), key=lambda p: -abs(p.value - h.value))
    assert len(uz) == 3
    errs = {}
    for order in (3, 5):
        lco = normal_form(flutter_rig, order, hopf=h).lco()
        errs[order] = []
        for p in uz:
            amp_ref = branch.amplitude("h", "harmonic")[p.index]  # first harmonic of the collocation orbit
            assert branch.values[p.index] == pytest.approx(p.value, abs=1e-12)
            errs[order].append(abs(lco.amplitude("h", p.value) / amp_ref - 1))
    for order in (3, 5):
        e = errs[order]
        assert e[0] > e[1] > e[2] and e[2] < 0.01, (order, e)
    assert errs[5][0] < errs[3][0]  # the higher order is better away from U_f


def test_coefficient_kernels_vectorised(flutter_rig):
    nf = normal_form(flutter_rig, 5, symbolic="k_a2,k_a3")
    k2 = np.linspace(500, 1000, 7)
    k3 = np.linspace(4000, 6000, 7)
    l1 = nf.kernel("l1")(k_a2=k2, k_a3=k3)
    # the independently recomputed polynomial, to its 5 digits (tests/reference/flutter_rig.json)
    assert np.allclose(l1, RIG["l1_k_a3"] * k3 + RIG["l1_k_a2_squared"] * k2**2, rtol=2e-4)
    l2 = nf.kernel("l2")(k_a2=k2, k_a3=k3)
    assert all(l2[i] == pytest.approx(nf.lyapunov_value(2, k_a2=k2[i], k_a3=k3[i]), rel=1e-12) for i in range(7))
    assert nf.kernel("c1")().shape == () and nf.kernel("transversality")() == pytest.approx(RIG["eigenvalue_derivative"].real, rel=1e-4)
    with pytest.raises(ParameterError):
        nf.kernel("l1")(k_a4=1.0)
    with pytest.raises(ValueError, match="unknown coefficient"):
        nf.kernel("x1")


def test_heave_amplitude_kernel_vectorised(flutter_rig):
    lco = normal_form(flutter_rig, 3, symbolic="k_a2,k_a3").lco()
    f = lco.kernel("amplitude", "h")
    rng = np.random.default_rng(0)
    N = 10**6
    U = rng.uniform(16.5, 17.95, N)
    k2 = rng.uniform(500, 1000, N)
    k3 = rng.uniform(4000, 6000, N)
    out = f(U, k_a2=k2, k_a3=k3)
    assert out.shape == (N,)
    # the leading-order formula 2|q_h| sqrt(rho_1 (U - U_f)) with rho_1 = -Re lambda' / Re c1
    nf = lco.normal_form
    qh = abs(nf.hopf.q[0])
    for i in (0, 123456, N - 1):
        rec1 = nf.evaluate(_real_part(nf.c(1)), k_a2=k2[i], k_a3=k3[i]).real
        expect = 2 * qh * math.sqrt(-nf.transversality * (U[i] - nf.value) / rec1) if rec1 > 0 else float("nan")
        assert out[i] == pytest.approx(expect, rel=1e-12, nan_ok=True)


# ------------------------------------------------------------------ random polynomial systems
@pytest.mark.parametrize("n,seed", [(2, 1), (3, 2), (4, 3), (5, 4), (6, 5)])
def test_recursion_matches_invariant_formulas(n, seed):
    m = random_hopf_system(n, seed)
    h = hopf_point(m)
    assert h.value == pytest.approx(0, abs=1e-13)
    inv = invariant_coefficients(m, h, order=2)
    for exact in (True, False):
        nf = normal_form(m, 5, hopf=h, exact=exact)
        assert nf.exact == exact
        c1 = complex(sp.N(nf.c(1), 30))
        c2 = complex(sp.N(nf.c(2), 30))
        assert abs(c1 - inv.c1) <= 1e-10 * abs(inv.c1)
        assert abs(c2 - inv.c2) <= 1e-10 * abs(inv.c2)
        assert nf.transversality == pytest.approx(h.transversality, rel=1e-12)
        if exact:
            assert nf.manifold.residual == 0
        else:
            assert nf.manifold.residual < 1e-10


def first_harmonic_amplitude(t, x):
    """Amplitude of the first harmonic of x(t) on a uniform grid, frequency from zero crossings."""
    xm = x - x.mean()
    s = np.signbit(xm)
    cross = np.nonzero(s[:-1] & ~s[1:])[0]
    tc = t[cross] - xm[cross] * (t[cross + 1] - t[cross]) / (xm[cross + 1] - xm[cross])
    T = np.mean(np.diff(tc))
    sel = (t >= tc[0]) & (t <= tc[-1])
    w = 2 * np.pi / T
    M = np.column_stack([np.cos(w * t[sel]), np.sin(w * t[sel]), np.ones(sel.sum())])
    coef = np.linalg.lstsq(M, x[sel], rcond=None)[0]
    return math.hypot(coef[0], coef[1]), T


def test_amplitude_vs_direct_simulation():
    """Supercritical random systems: predicted first-harmonic amplitude vs a long simulation that
    starts 30% off the predicted cycle (so it must converge to the true one)."""
    checked = 0
    for n, seed in [(3, 14), (3, 22), (2, 21), (3, 16), (3, 12)]:
        m = random_hopf_system(n, seed)
        h = hopf_point(m)
        nf = normal_form(m, 5, hopf=h)
        if nf.criticality != "supercritical":
            continue
        lco = nf.lco()
        if lco.amplitude_coefficient["x0"] > 1.5:
            continue  # "small mu" would need a very long transient for this one
        kern = system_kernels(m)
        errors = []
        for mu in (0.02, 0.01):
            pv = np.array([mu])
            amp = lco.amplitude("x0", mu)
            r = math.sqrt(float(sp.N(lco.radius_squared_expr().subs(MU, mu))))
            x_start = np.real(2 * h.q * 1.3 * r)
            period = 2 * math.pi / h.omega
            t_end = max(200 * period, 14 / (2 * nf.transversality * mu))
            sol = solve_ivp(lambda t, x: kern.f(x, pv), (0, t_end), x_start, method="DOP853", rtol=1e-10,
                            atol=1e-12, dense_output=True)
            t = np.linspace(t_end - 30 * period, t_end, 30000)
            a_sim, _ = first_harmonic_amplitude(t, sol.sol(t)[0])
            errors.append(abs(amp / a_sim - 1))
        assert errors[0] < 0.02 and errors[1] < errors[0], (n, seed, errors)
        checked += 1
        if checked == 2:
            break
    assert checked == 2


@pytest.mark.parametrize("orthogonal", [True, False])
def test_coordinate_invariance(orthogonal):
    """x = T y: physical amplitude predictions are unchanged; l1 is unchanged for orthogonal T and
    for general T rescales by |T^-1 q|^-2 (the convention <q,q> = 1 is applied in each coordinate system)."""
    m = load_model(MODELS / "lorenz.toml")
    if orthogonal:  # a rational rotation (Cayley transform of a skew matrix)
        S = sp.Matrix([[0, 1, -2], [-1, 0, 3], [2, -3, 0]]) / 3
        T = (sp.eye(3) - S).inv() * (sp.eye(3) + S)
        assert sp.simplify(T.T * T - sp.eye(3)) == sp.zeros(3, 3)
    else:
        T = sp.Matrix([[1, 2, 0], [0, 1, 1], [1, 0, 3]])
    mt = m.linear_transform(T)
    h, ht = hopf_point(m), hopf_point(mt)
    assert ht.value == pytest.approx(h.value, rel=1e-12)
    nf, nft = normal_form(m, 3, hopf=h), normal_form(mt, 3, hopf=ht)
    Tn = np.array(T, dtype=float)
    scale = np.linalg.norm(np.linalg.solve(Tn, h.q)) ** -2
    assert nft.lyapunov_value(1) == pytest.approx(nf.lyapunov_value(1) * scale, rel=1e-10)
    if orthogonal:
        assert scale == pytest.approx(1, rel=1e-14)
    lco, lcot = nf.lco(), nft.lco()
    Sy = np.array([complex(lcot.harmonics[s][0]) for s in mt.state_names])
    Sx = np.array([complex(lco.harmonics[s][0]) for s in m.state_names])
    rho, rhot = float(lco.radius_squared[0]), float(lcot.radius_squared[0])
    # physical first-harmonic amplitudes |x_j| = |T S_y| sqrt(rho_y) agree with the original model's
    assert np.allclose(np.abs(Tn @ Sy) * math.sqrt(abs(rhot)), np.abs(Sx) * math.sqrt(abs(rho)), rtol=1e-9)


def test_graph_style_reduced_dynamics_gives_the_same_c1():
    """Graph-style R (all terms) through the planar formula c1 = i/(2w)(g20 g11 - 2|g11|^2 - |g02|^2/3) + g21/2."""
    m = random_hopf_system(4, 7)
    h = hopf_point(m)
    cm = center_manifold(m, 3, hopf=h, style="graph", exact=False)
    g = lambda j, k: complex(sp.N(cm.normalised_coefficient(cm.R, j, k, 0, reduced=True))) * math.factorial(j) * math.factorial(k)
    w = h.omega
    c1 = 1j / (2 * w) * (g(2, 0) * g(1, 1) - 2 * abs(g(1, 1)) ** 2 - abs(g(0, 2)) ** 2 / 3) + g(2, 1) / 2
    nf = normal_form(m, 3, hopf=h, exact=False)
    assert abs(c1 - complex(nf.c(1))) < 1e-12 * abs(c1)
    # the graph has no component along the critical eigenvectors
    for key in cm.H[0].terms:
        j, k, l = cm.ring.jkl(key)
        if j + k >= 2:
            vec = np.array([complex(hi.terms.get(key, 0)) for hi in cm.H])
            assert abs(np.vdot(h.p, vec)) < 1e-12 and abs(np.vdot(h.p.conj(), vec)) < 1e-12


def test_invariance_certificate_detects_a_wrong_coefficient():
    m = load_model(MODELS / "brusselator.toml")
    cm = center_manifold(m, 4)
    assert cm.residual == 0
    key = next(k for k in cm.H[0].terms if cm.ring.jkl(k) == (2, 1, 0))
    H0 = cm.H[0].copy()  # the result is read-only: corrupt a copy of one term
    H0.terms[key] = H0.terms[key] + cm.ring.field.one
    corrupted = dataclasses.replace(cm, H=(H0,) + tuple(cm.H[1:]))
    # recompute the residual with the corrupted H: it must no longer vanish
    again = center_manifold(m, 4)
    assert again.residual == 0  # fresh computation unaffected
    assert _residual_of(cm) == 0  # nor the original result
    bad = _residual_of(corrupted)
    assert bad > 0


def _residual_of(cm):
    mod = manifold_module

    system, ring = cm.system, cm.ring
    par = system.parameter(cm.hopf.parameter)
    values = system.parameter_values()
    subs = {p: values[p.name] for p in system.parameters if p != par}
    x0, p0, omega = mod._exact_hopf_data(system, cm.hopf, (), subs)
    G = mod._taylor(system, par, (), True, subs, x0, p0, ring.order, ring.mu_weight, ring.field, ring)
    point = dict(zip(system.states, x0))
    A = sp.Matrix(system.jacobian.xreplace({**subs, par: p0}).xreplace(point))
    lin = mod._ExactLinear(A, list(cm.q0), list(cm.p0), omega, ring.field)
    iw = ring.field.from_sympy(sp.I * omega)
    return mod._invariance_residual(G, list(cm.H), cm.R, ring.monomial(0, 0, 1), ring, lin, ring.field, iw, system.n)


# ------------------------------------------------------------------ bad input
def test_defective_pair_is_refused(wang_airfoil):
    with pytest.raises(DefectivePairError, match="non-semi-simple"):
        normal_form(wang_airfoil, 3)


def test_no_imaginary_pair():
    m = System.from_equations(["x", "y"], ["-x + mu*y", "-2*y + x**2"], {"mu": 0},
                              hopf={"parameter": "mu", "bracket": (-1, 1)})
    with pytest.raises(HopfNotFoundError, match="no complex pair crosses"):
        normal_form(m, 3)


def degenerate_system():
    return System.from_equations(
        ["x", "y"], ["mu*x - y - x*(x**2 + y**2)**2", "x + mu*y - y*(x**2 + y**2)**2"], {"mu": 0},
        hopf={"parameter": "mu", "bracket": (-1, 1)})


def test_l1_zero_is_degenerate_and_l2_decides():
    m = degenerate_system()
    nf3 = normal_form(m, 3)
    assert nf3.lyapunov(1) == 0 and nf3.criticality == "degenerate"
    assert "order >= 5" in nf3.criticality_note()
    with pytest.raises(DegenerateError, match="Bautin"):
        nf3.lco()
    nf5 = normal_form(m, 5)
    assert nf5.lyapunov(2) == -4  # z' = (mu+i) z - z|z|^4, w = z/sqrt 2: c2 = 4 c5 = -4
    assert "l2 = -4" in nf5.criticality_note() and "supercritical" in nf5.criticality_note()


def test_l1_zero_detected_in_floating_point():
    m = degenerate_system().with_defaults(mu=0.0)
    nf = normal_form(m, 3, exact=False)
    assert nf.criticality == "degenerate"


def test_resonant_double_hopf_refused():
    m = System.from_equations(["x", "y", "u", "v"],
                              ["mu*x - y + x*u", "x + mu*y", "-2*v + x**2", "2*u - v/3 + y**2"],
                              {"mu": 0}, hopf={"parameter": "mu", "bracket": (-1, 1)})
    m2 = System.from_equations(["x", "y", "u", "v"],
                               ["mu*x - y + x*u", "x + mu*y", "-2*v + x**2", "2*u + y**2"],
                               {"mu": 0}, hopf={"parameter": "mu", "bracket": (-1, 1)})
    normal_form(m, 3)  # a damped second oscillator: fine
    with pytest.raises(ResonanceError, match="imaginary pair"):
        normal_form(m2, 3, hopf=hopf_point(m2))


def test_symbolic_parameter_errors(flutter_rig):
    with pytest.raises(ParameterError, match="not a parameter"):
        normal_form(flutter_rig, 3, symbolic="k_zz")
    with pytest.raises(ParameterError, match="bifurcation parameter"):
        normal_form(flutter_rig, 3, symbolic="U")
    with pytest.raises(ModelError, match="linear part"):
        normal_form(flutter_rig, 3, symbolic="k_a")


def test_non_smooth_refused():
    m = System.from_equations(["x", "y"], ["mu*x - y - x*Abs(x)", "x + mu*y"], {"mu": 0},
                              hopf={"parameter": "mu", "bracket": (-1, 1)})
    with pytest.raises(NonSmoothError, match="not smooth"):
        normal_form(m, 3)
