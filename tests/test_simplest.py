"""Simplest normal form (paper 001 (3.5)-(3.10), Yu and Leung 2003): oracles and cross-checks.

Independent references: a known SNF disguised by a random transformation (recovery), the
classical normal form's LCO series, the closed forms of tests/reference/README.md, the
flutter-rig reference values (tests/reference/flutter_rig.json) and periodic-orbit continuation.
"""

import random
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp
from sympy import QQ_I

from conftest import MODELS
from normalform import System, continue_from_hopf, hopf_point, load_model, normal_form
from normalform.errors import DegenerateError
from normalform.manifold._series import DomainField, Series, SeriesRing
from reference import FLUTTER_RIG as RIG
from normalform.forms._simplest import snf_report_entries
from normalform.model import latex_of
from normalform.reporting._render import render_snf_markdown, render_snf_tex
from normalform.forms import simplest_normal_form
from normalform.forms._simplest import simplest_from_series

V = sp.Symbol("v", real=True)
MU = sp.Symbol("mu", real=True)


# ---------------------------------------------------------------------- test-only series tools
def _subs(F: Series, Z: Series, Zb: Series, M: Series, deg: int) -> Series:
    """F(Z, Zb, M) from lists of powers (test-only code, independent of normalform.forms)."""
    ring = Z.ring
    top = [0, 0, 0]
    for key in F.terms:
        top = [max(a, b) for a, b in zip(top, F.ring.jkl(key))]
    pw = []
    for S, e in zip((Z, Zb, M), top):
        p = [ring.const(ring.field.one)]
        for _ in range(e):
            p.append(p[-1].mul(S, deg))
        pw.append(p)
    out = ring.zero()
    for key, c in F.terms.items():
        j, k, l = F.ring.jkl(key)
        out.iadd(pw[0][j].mul(pw[1][k], deg).mul(pw[2][l], deg), c)
    return out


def _rand_gauss(rng, den=7):
    return QQ_I.from_sympy(sp.Rational(rng.randint(-5, 5), rng.randint(1, den))
                           + sp.I * sp.Rational(rng.randint(-5, 5), rng.randint(1, den)))


def _disguise(sigma, a, b, K, seed):
    """A vector field F with the SNF (sigma, a, b(v)) hidden by a random transformation.

    z = Phi(u, ubar, v) (general near-identity, resonant and non-resonant terms, including u v^m),
    omega dt = (1 + T) dtau (T real, not rotationally symmetric), mu = P(v).
    """
    rng = random.Random(seed)
    f = DomainField(QQ_I)
    ring = SeriesRing(f, K, 2, ())
    one = f.one
    I = QQ_I.from_sympy(sp.I)
    q = lambda x: QQ_I.from_sympy(sp.nsimplify(x))
    u, v = ring.monomial(1, 0, 0), ring.monomial(0, 0, 1)
    g = ring.monomial(1, 0, 0, I) + ring.monomial(1, 0, 1, q(sigma)) + ring.monomial(2, 1, 0, q(a))
    for m, bm in enumerate(b):
        g = g + ring.monomial(2, 1, m, I * q(bm))
    h, T = ring.zero(), ring.zero()
    for d in range(2, K + 1):
        for l in range(0, d // 2 + 1):
            for j in range(0, d - 2 * l + 1):
                k = d - 2 * l - j
                if rng.random() < 0.4:
                    h.terms[ring.key(j, k, l)] = _rand_gauss(rng)
                if j >= k and d < K:
                    c = _rand_gauss(rng) if j > k else QQ_I.from_sympy(sp.Rational(rng.randint(-4, 4), rng.randint(1, 5)))
                    T.terms[ring.key(j, k, l)] = c
                    T.terms[ring.key(k, j, l)] = f.conj(c)
    P = v.copy()
    for m in range(2, K // 2 + 1):
        P.terms[ring.key(0, 0, m)] = QQ_I.from_sympy(sp.Rational(rng.randint(-5, 5), rng.randint(1, 5)))
    Phi = u + h
    G = Phi.diff_z(0).mul(g) + Phi.diff_z(1).mul(g.conj())
    # 1 / (1 + T)
    inv, term = ring.const(one), ring.const(one)
    for _ in range(K):
        term = -(term.mul(T))
        inv = inv + term
    G = G.mul(inv)
    # inverse maps: V(mu) with P(V) = mu, Psi(z, mu) with Phi(Psi, V) = z
    z, mu = u, v
    Vs = mu.copy()
    for n in range(2, K + 1):
        Vs = mu - (_subs(P - v, ring.zero(), ring.zero(), Vs, n))
    Psi = z.copy()
    for n in range(2, K + 1):  # each pass fixes one more degree
        Psi = z - _subs(h, Psi, Psi.conj(), Vs, n)
    return _subs(G, Psi, Psi.conj(), Vs, K).prune(), ring


# ---------------------------------------------------------------------- 1. recovery
@pytest.mark.parametrize("K,seed", [(5, 1), (5, 2), (7, 3), (7, 4), (9, 5)])
def test_recovery_of_a_disguised_snf(K, seed):
    rng = random.Random(100 + seed)
    sigma = Fraction(rng.randint(1, 5), rng.randint(1, 4)) * rng.choice([1, -1])
    a = Fraction(rng.randint(1, 5), rng.randint(1, 4)) * rng.choice([1, -1])
    nb = (K - 1) // 2  # b_0 .. b_{N-1}
    b = [Fraction(rng.randint(-6, 6), rng.randint(1, 5)) for _ in range(nb)]
    F, ring = _disguise(sigma, a, b, K + 2, seed)
    core = simplest_from_series(F, K, closure=True)
    assert core.residual_exact_zero and core.residual == 0.0
    to = lambda S: sp.nsimplify(S.param_expr())
    assert to(core.sigma) == sp.Rational(sigma.numerator, sigma.denominator)
    assert to(core.a) == sp.Rational(a.numerator, a.denominator)
    got = [sp.nsimplify(core.b.coefficient(0, 0, m).param_expr()) for m in range(nb)]
    assert got == [sp.Rational(x.numerator, x.denominator) for x in b]
    # the radial equation has no higher term and the angular one only u^2 ubar v^m
    for key, c in core.g.terms.items():
        j, k, l = core.ring.jkl(key)
        assert j == k + 1 and (j, l) in {(1, 0), (1, 1), (2, l)}


def test_recovery_yu_form_and_relation_between_the_two_forms():
    """Both angular forms from the same disguised field: b(v) = sum_k b_k s^(k-1), s = -sigma v / a."""
    sigma, a, b = Fraction(1, 2), Fraction(-3, 2), [Fraction(2, 3), Fraction(-1, 5), Fraction(7, 4)]
    F, _ = _disguise(sigma, a, b, 9, 11)
    cp = simplest_from_series(F, 7, angular="parameter", closure=True)
    cy = simplest_from_series(F, 7, angular="yu", closure=True)
    assert cp.residual_exact_zero and cy.residual_exact_zero
    s = -sp.Rational(1, 2) * V / sp.Rational(-3, 2)
    bv = sp.expand(sum(sp.nsimplify(cy.b.coefficient(k, 0, 0).param_expr()) * s ** (k - 1) for k in (1, 2, 3)))
    assert bv == sp.expand(sum(sp.Rational(x.numerator, x.denominator) * V**m for m, x in enumerate(b)))


def test_without_closure_top_b_is_the_raw_angular_coefficient():
    """closure=False: b_top fixed by T_top = 0 (paper 001's order-3 choice: b_0 = Im c1 / omega)."""
    F, _ = _disguise(Fraction(1, 3), Fraction(2, 1), [Fraction(1, 2)], 3, 21)
    core = simplest_from_series(F, 3, closure=False)
    assert core.residual_exact_zero
    # order-3 Poincare coefficient of w^2 wbar, computed independently here by the classical formula
    # for a planar field: with h solving the quadratic homological equation
    c = {(j, k, l): sp.nsimplify(QQ_I.to_sympy(val)) for key, val in F.terms.items()
         for (j, k, l) in [F.ring.jkl(key)] if l == 0}
    g20, g11, g02, g21 = 2 * c.get((2, 0, 0), 0), c.get((1, 1, 0), 0), 2 * c.get((0, 2, 0), 0), 2 * c.get((2, 1, 0), 0)
    # Kuznetsov (3.20) with omega = 1: c1 = i/2 (g20 g11 - 2|g11|^2 - |g02|^2/3) + g21/2
    c1 = sp.I / 2 * (g20 * g11 - 2 * g11 * sp.conjugate(g11) - g02 * sp.conjugate(g02) / 3) + g21 / 2
    assert sp.nsimplify(core.b.coefficient(0, 0, 0).param_expr()) == sp.simplify(sp.im(sp.expand(c1)))
    assert sp.nsimplify(core.a.param_expr()) == 2


# ---------------------------------------------------------------------- 2. closed-form oracles
@pytest.fixture(scope="module")
def dvdp():
    x, y, mu, beta = sp.symbols("x y mu beta")
    return System.from_equations(["x", "y"], [y, (mu - x**2) * y - x - beta * x**3], {"mu": 0, "beta": "1/3"},
                                 name="duffing_van_der_pol", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})


def test_duffing_van_der_pol(dvdp):
    """closed form (tests/reference/README.md): c1 = -1/2 + 3 beta i/2, Re c2 = beta/2 for q = (1, i); SNF b = 5 beta/8 (planar
    normalisation x = R cos theta, i.e. q = (1, i)/2). With <q, q> = 1: a = -1/4, b = 5 beta/4."""
    beta = sp.Symbol("beta", real=True)
    snf = simplest_normal_form(dvdp, 5, symbolic="beta")
    assert snf.exact and snf.residual == 0.0
    assert snf.sigma == sp.Rational(1, 2)
    assert snf.a == sp.Rational(-1, 4)
    bb = [b.xreplace({s: beta for s in b.free_symbols}) for b in snf.b]
    assert sp.expand(bb[0] - sp.Rational(5, 4) * beta) == 0
    assert sp.expand(bb[0] / 2 - sp.Rational(5, 8) * beta) == 0  # <q,q> = 1/2: coefficients halve
    assert sp.simplify(bb[0] / snf.a + 5 * beta) == 0


@pytest.mark.parametrize("A,ratio", [(1, sp.Rational(5, 27)), (2, sp.Rational(14, 3))])
def test_brusselator_b0_over_a(A, ratio):
    m = load_model(MODELS / "brusselator.toml").with_defaults(A=str(A), B=str(1 + A * A))
    hp = hopf_point(m, bracket=(A * A + 0.5, A * A + 1.5))
    snf = simplest_normal_form(m, 5, hopf=hp)
    assert snf.exact and snf.residual == 0.0
    assert snf.b[0] / snf.a == ratio
    assert snf.a == -sp.Rational(A * A + 2, 2 * A * (2 * A * A + 1))  # l1, closed form (tests/reference/README.md)
    assert snf.sigma == sp.Rational(1, 2) / A  # Re lambda' / omega


@pytest.fixture(scope="module")
def brusselator_branch():
    m = load_model(MODELS / "brusselator.toml")
    hp = hopf_point(m)
    return m, hp, continue_from_hopf(m, hp, to=2.2, values=[2.02, 2.1])


def test_orbital_check_floquet_multiplier(brusselator_branch):
    """ln m / (2 pi) = -2 nu / (1 - b(nu) nu / a) against the collocation multipliers."""
    m, hp, br = brusselator_branch
    errs = {}
    for K in (3, 7):
        snf = simplest_normal_form(m, K, hopf=hp)
        f = sp.lambdify(V, snf.floquet_log_expr())
        for val in (2.02, 2.1):
            i = int(np.argmin(abs(br.values - val)))
            assert br.values[i] == pytest.approx(val, abs=1e-12)
            mult = br.multipliers[i]
            ln_m = np.log(abs(mult[np.argmax(abs(mult - 1))]))
            errs[K, val] = abs(f(snf.v_of_parameter(val)[0]) / ln_m - 1)
    assert errs[7, 2.02] < 1e-7 and errs[7, 2.1] < 2e-5
    assert errs[7, 2.02] < errs[3, 2.02] / 100 and errs[7, 2.1] < errs[3, 2.1] / 100


# ---------------------------------------------------------------------- 3. classical normal form
@pytest.mark.parametrize("K", [5, 7])
def test_consistency_with_classical_normal_form_exact(K):
    """Squared first-harmonic amplitude and frequency series in mu agree term by term (exactly)."""
    m = load_model(MODELS / "brusselator.toml")
    snf = simplest_normal_form(m, K)
    lco = normal_form(m, K).lco()
    n = lco.n_terms
    rho = sum(c * MU ** (i + 1) for i, c in enumerate(lco.radius_squared))
    freq = sp.expand(sum(c * MU**i for i, c in enumerate(lco.frequency)))
    assert sp.expand(snf.frequency_series(n) - freq) == 0
    for state in ("x", "y"):
        S = sum(c * MU**i for i, c in enumerate(lco.harmonics[state]))
        amp2 = sp.expand(4 * rho * S * sp.conjugate(S))
        amp2 = sp.Add(*[amp2.coeff(MU, i) * MU**i for i in range(n + 1)])
        assert sp.expand(snf.harmonic_amplitude_squared_series(state, n) - amp2) == 0
    # closed form (tests/reference/README.md): x amplitude^2 = 4 A^2 (B - B_c)/(A^2 + 2) = 4 mu / 3 at A = 1
    assert snf.harmonic_amplitude_squared_series("x", 1) == sp.Rational(4, 3) * MU


def test_consistency_with_classical_normal_form_flutter(flutter_rig):
    snf = simplest_normal_form(flutter_rig, 5)
    lco = normal_form(flutter_rig, 5).lco()
    n = lco.n_terms
    got_f = sp.Poly(snf.frequency_series(n), MU).all_coeffs()[::-1]
    for g, e in zip(got_f, lco.frequency):
        assert complex(g).real == pytest.approx(complex(e).real, rel=1e-8)
    rho = sum(c * MU ** (i + 1) for i, c in enumerate(lco.radius_squared))
    S = sum(c * MU**i for i, c in enumerate(lco.harmonics["h"]))
    amp2 = sp.expand(4 * rho * S * sp.conjugate(S))
    got = sp.expand(snf.harmonic_amplitude_squared_series("h", n))
    for i in range(1, n + 1):
        assert complex(got.coeff(MU, i)).real == pytest.approx(complex(amp2.coeff(MU, i)).real, rel=1e-7)


# ---------------------------------------------------------------------- 4. flutter rig
def test_flutter_rig_order3_structure(flutter_rig):
    """(5.11): a v R + (alpha k_a3 + beta k_a2^2) R^3 with a = Re(lambda')/omega = 0.0087944 at
    k_a = 54.1162 and alpha, beta = the authors' corrected l1 (tests/reference/flutter_rig.json, <q,q> = 1,
    tau = omega t)."""
    m = flutter_rig.with_defaults(k_a="54.1162")
    snf = simplest_normal_form(m, 3, symbolic="k_a2,k_a3")
    ka2, ka3 = snf.symbolic
    R = sp.Symbol("R", nonnegative=True)
    dR, dth = snf.polar_form()
    dR = sp.expand(dR)
    assert len(sp.Add.make_args(dR)) == 3  # v R, k_a3 R^3, k_a2^2 R^3: the two-term structure
    assert float(dR.coeff(V).coeff(R)) == pytest.approx(RIG["authors_sigma_at_k_a_54_1162"], rel=2e-5)
    assert float(dR.coeff(R, 3).coeff(ka3)) == pytest.approx(RIG["authors_l1_k_a3_at_k_a_54_1162"], rel=1e-5)
    assert float(dR.coeff(R, 3).coeff(ka2, 2)) == pytest.approx(RIG["authors_l1_k_a2_squared_at_k_a_54_1162"], rel=1e-5)
    assert not snf.closure and snf.residual < 1e-12
    # angular term at order 3 (no closure): Im c1 / omega, compared with the classical normal form
    nf = normal_form(m, 3, symbolic="k_a2,k_a3")
    c1 = nf.c(1) / nf.omega
    vals = {"k_a2": 750.67, "k_a3": 5007.38}
    assert snf.evaluate(snf.b[0], **vals).real == pytest.approx(nf.evaluate(sp.im(sp.expand(c1)), **vals).real,
                                                                 rel=1e-9)


def test_symbolic_beyond_order3_needs_numeric_a(flutter_rig):
    with pytest.raises(DegenerateError, match="symbolic"):
        simplest_normal_form(flutter_rig, 5, symbolic="k_a2,k_a3")


@pytest.fixture(scope="module")
def flutter_branch(flutter_rig):
    return continue_from_hopf(flutter_rig, window=(14.0, 20.0), values=[17.5, 17.0, 16.4, 15.5])


def test_higher_order_pays_off(flutter_rig, flutter_branch):
    br = flutter_branch
    errs = {}
    for K in (3, 5, 7):
        snf = simplest_normal_form(flutter_rig, K)
        assert snf.residual < 1e-12
        for U in (17.5, 17.0, 16.4, 15.5):
            i = int(np.argmin(abs(br.values - U)))  # the first (unstable) visit: U < U_f before the fold
            assert br.values[i] == pytest.approx(U, abs=1e-9) and not br.stable[i]
            ref = br.amplitudes[i, 0]
            errs[K, U] = abs(snf.lco([U])["amplitudes"]["h"][0] / ref - 1)
    for U in (17.0, 16.4, 15.5):
        assert errs[7, U] < errs[5, U] < errs[3, U]
    assert errs[7, 17.0] < 1e-4 and errs[7, 16.4] < 2e-3 and errs[3, 16.4] > 5e-3
    # 10.4 mm unstable heave LCO (first harmonic) at 16.4 m/s (tests/reference/flutter_rig.json)
    snf = simplest_normal_form(flutter_rig, 7)
    assert snf.lco([16.4])["amplitudes"]["h"][0] == pytest.approx(0.0104, abs=2e-4)


# ---------------------------------------------------------------------- 5. report
def test_report_entries_and_renderers():
    m = load_model(MODELS / "brusselator.toml")
    doc = snf_report_entries(m, None, 5)
    nf = doc["normal_form"]
    assert nf["kind"] == "simplest" and nf["certificate"]["exact_zero"]
    assert nf["a"]["expr"] == "-1/2" and nf["b"][0]["expr"] == "-5/54"
    import json

    json.dumps(doc)
    md, tex = render_snf_markdown(doc), render_snf_tex(doc, latex_of)
    assert any("5/54" in line for line in md) and any("\\frac{5}{54}" in line or "5}{54" in line for line in tex)
