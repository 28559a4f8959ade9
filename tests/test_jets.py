"""Taylor-mode jets: every supported function against SymPy's own series, exact and floating,
singular points and unsupported functions refused with the name; the issue's reproducer."""

import math

import pytest
import sympy as sp

from normalform import System, invariant_coefficients, hopf_point, normal_form
from normalform.errors import NonSmoothError, ModelError, UnsupportedFunctionError
from normalform.manifold import SUPPORTED_FUNCTIONS
from normalform.manifold._jets import JetRing, NotExact, expand

x, y = sp.symbols("x y", real=True)
t = sp.Symbol("t")


def sympy_taylor(e, point, order, exact=False):
    """Reference: Taylor coefficients d^(a+b) e / dx^a dy^b / (a! b!) at the point, by SymPy's diff
    (evaluated exactly, or to 30 digits)."""
    at = {x: point[0], y: point[1]}
    out = {}
    row = e
    for a in range(order + 1):
        d = row
        for b in range(order + 1 - a):
            v = d.xreplace(at)
            c = (sp.nsimplify(sp.expand(v)) if exact else sp.N(v, 30)) / (math.factorial(a) * math.factorial(b))
            if c != 0:
                out[(a, b)] = c
            d = sp.diff(d, y)
        row = sp.diff(row, x)
    return out


def arg_for(name):
    """An argument inside the function's real domain at the point (0.3, -0.2)."""
    if name in ("acosh", "asec", "acsc", "acoth"):
        return 2 + x - x * y
    if name in ("cot", "csc", "coth", "csch", "acot", "acsch", "asech"):
        return sp.Rational(1, 2) + x + x * y
    return sp.Rational(1, 3) + x + x * y - y**2 / 3


@pytest.mark.parametrize("name", SUPPORTED_FUNCTIONS)
def test_every_function_matches_an_independent_taylor_expansion(name):
    """Along lines (x, y) = point + t d the jet must reproduce the Taylor coefficients of
    t -> e(point + t d), computed by mpmath's high-precision numerical differentiation."""
    import mpmath

    f = getattr(sp, name)
    e = (f(arg_for(name), 1 + x * y) if name == "atan2" else f(arg_for(name))) * (1 + y) - x / (2 + y)
    point = (0.3, -0.2)
    order = 5
    ring = JetRing(2, order)
    terms = ring.terms(expand([e], {x: ring.variable(0, point[0]), y: ring.variable(1, point[1])})[0])
    with mpmath.workdps(40):
        for d in [(1.0, 0.0), (0.0, 1.0), (1.0, 0.37), (-0.6, 1.0)]:
            line = sp.lambdify(t, e.subs({x: point[0] + t * d[0], y: point[1] + t * d[1]}), "mpmath")
            ref = mpmath.taylor(line, 0, order)
            for k in range(order + 1):
                mine = sum(c * d[0] ** a * d[1] ** b for (a, b), c in terms.items() if a + b == k)
                assert mine == pytest.approx(float(ref[k]), rel=1e-11, abs=1e-12), (name, d, k)


def test_exact_arithmetic_at_a_rational_point():
    e = sp.sin(x) * sp.exp(y) + sp.log(1 + x * y) + sp.sqrt(4 + x) + sp.atan(x - y) + sp.tanh(x) ** 3 / (1 - y)
    ring = JetRing(2, 5, exact=True)
    zero = ring.ops.number(0)
    jet = expand([e], {x: ring.variable(0, zero), y: ring.variable(1, zero)})[0]
    got = {m: ring.ops.to_sympy(c) for m, c in ring.terms(jet).items()}
    assert got == sympy_taylor(e, (0, 0), 5, exact=True)
    assert all(isinstance(c, sp.Rational) for c in got.values())


def test_exact_arithmetic_refuses_an_irrational_value():
    ring = JetRing(2, 3, exact=True)
    half = ring.ops.number(sp.Rational(1, 2))
    with pytest.raises(NotExact):  # exp(1/2) is not rational: the caller falls back to floats
        expand([sp.exp(x)], {x: ring.variable(0, half), y: ring.variable(1, half)})


def test_weighted_degree_truncation():
    """deg mu = 2: the jet of exp(x + mu) keeps x^j mu^l with j + 2 l <= order."""
    mu = sp.Symbol("mu")
    ring = JetRing(2, 5, weights=[1, 2])
    jet = expand([sp.exp(x + mu)], {x: ring.variable(0, 0.0), mu: ring.variable(1, 0.0)})[0]
    got = ring.terms(jet)
    assert set(got) == {(j, l) for j in range(6) for l in range(3) if j + 2 * l <= 5}
    for (j, l), c in got.items():
        assert c == pytest.approx(1 / (math.factorial(j) * math.factorial(l)))


def planar(rhs):
    return System.from_equations(["x", "y"], rhs, {"mu": 0}, hopf={"parameter": "mu", "bracket": (-1, 1)})


def test_unsupported_function_is_named():
    """A model built in Python with a function the jets do not expand (gamma, smooth at the point)."""
    m = System.from_equations(["x", "y"], [sp.Symbol("mu") * x - y + sp.gamma(1 + x) * x**2 - x**2, x + sp.Symbol("mu") * y],
                              {"mu": 0}, hopf={"parameter": "mu", "bracket": (-1, 1)})
    with pytest.raises(UnsupportedFunctionError, match="gamma"):
        normal_form(m, 3)


def jet_at_origin(e, order=3):
    ring = JetRing(2, order)
    return expand([e], {x: ring.variable(0, 0.0), y: ring.variable(1, 0.0)})[0]


@pytest.mark.parametrize("e", [x * sp.log(x**2 + y**2), x * sp.sqrt(x**2 + y**2), x**3 / (x**2 + y**2),
                               sp.atanh(1 + x) * y, sp.asin(1 + y) * x])
def test_singular_point_is_not_smooth(e):
    with pytest.raises(NonSmoothError, match="not smooth at the expansion point"):
        jet_at_origin(e)


def test_a_newton_residue_cannot_hide_a_singularity():
    """log(x + 1e-33) at x = 0 would give coefficients ~1e33: refused as singular instead."""
    with pytest.raises(NonSmoothError, match="log"):
        jet_at_origin(y * sp.log(x + sp.Float(1e-33)))
    # a genuinely regular tiny argument's neighbour is fine
    assert jet_at_origin(y * sp.log(1 + x + sp.Float(1e-33))) is not None


@pytest.mark.parametrize("e", [sp.asin(2 + x) * y, sp.log(x - 1) * y, sp.sqrt(x - 1) * y])
def test_outside_the_real_domain_is_a_model_error(e):
    with pytest.raises(ModelError):
        jet_at_origin(e)


# ---------------------------------------------------------------------- the reproducer
def reproducer():
    return System.from_equations(
        ["x", "y", "z"],
        ["mu*x - sin(y) + z*(exp(y) - 1)/4", "mu*y/2 + (1 + y)*sin(x) + log(1 + x*y)", "-z + sin(x)/2 + mu/5"],
        {"mu": 0}, hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})


def test_reproducer_l1_exact_and_floating():
    """sympy.series of log(1 + (a + t y0)(b + t y1)) with Newton residues a, b ~ 1e-33 gave 0, so
    l1 was 0.0055147; the jets give 7/2720 (its degree-4 Taylor polynomial and the invariant
    formulas agree)."""
    m = reproducer()
    hp = hopf_point(m)
    assert abs(hp.value) < 1e-12  # a Newton residue (~1e-33 here) is what the old path choked on
    exact = normal_form(m, 3, hopf=hp)
    assert exact.exact and exact.lyapunov(1) == sp.Rational(7, 2720)
    flt = normal_form(m, 3, hopf=hp, exact=False)
    assert not flt.exact
    assert abs(flt.lyapunov_value(1) - 7 / 2720) < 1e-12
    ic = invariant_coefficients(m, hp, order=1)
    assert abs(ic.l1 - 7 / 2720) < 1e-12
    # the same engine on the degree-4 Taylor polynomial (expanded by SymPy, not by the jets)
    ts = sp.Symbol("ts")
    poly = [sp.expand(sp.series(e.subs({s: ts * s for s in m.states}), ts, 0, 5).removeO().subs(ts, 1))
            for e in m.rhs]
    mp = System.from_equations(["x", "y", "z"], poly, {"mu": 0}, hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    assert normal_form(mp, 3).lyapunov(1) == sp.Rational(7, 2720)


@pytest.mark.parametrize("exact", [True, False])
def test_reproducer_certificate_order(exact):
    nf = normal_form(reproducer(), 3, exact=exact)
    cert = nf.checks["certificate"]
    assert cert["ok"] and cert["expected_order"] == 4
    assert cert["observed_order"] >= 4 - 0.05
    assert len(cert["eps"]) == len(cert["residual"]) >= 3
