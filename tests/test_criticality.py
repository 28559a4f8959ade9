"""One criticality rule on every path: degenerate Hopf points (l1 = 0 with l2 < 0 or > 0; l1 = l2 = 0
with l3 < 0; l1 = l2 = 0 at order 5), exact and rotated into floating point where l1 is round-off noise;
the Bautin LCO; validity warnings; SNF kernels of exact models with big rationals."""

import json
import math
import warnings

import numpy as np
import pytest
import sympy as sp

from normalform import System, build_report, hopf_point, normal_form, numeric_lyapunov, simplest_normal_form
from normalform.errors import DegenerateError, ValidityWarning
from normalform.model import NumericModel
from normalform.forms import Coefficient, classify


def cartesian_hopf(c3, c5=0, c7=0, name="degenerate"):
    """z' = (mu + i) z + c3 z|z|^2 + c5 z|z|^4 + c7 z|z|^6 with z = x + i y.

    With <q, q> = 1 (w = z / sqrt 2): c1 = 2 c3, c2 = 4 c5, c3' = 8 c7 (theory notes), omega = 1."""
    X, Y = sp.symbols("x y", real=True)
    z = X + sp.I * Y
    r2 = X**2 + Y**2
    f = sp.Symbol("mu", real=True) * z + sp.I * z + (c3 * r2 + c5 * r2**2 + c7 * r2**3) * z
    f = sp.expand(f)
    return System.from_equations(["x", "y"], [sp.re(f), sp.im(f)], {"mu": 0}, name=name,
                                 hopf={"parameter": "mu", "bracket": (-1, 1)})


def rotated(m):
    """The same model in float coordinates x = T u (T a rotation, so <q, q> = 1 and the l_j are
    unchanged): every coefficient is a float, and l1 comes out as round-off noise."""
    c, s = math.cos(0.7), math.sin(0.7)
    T = sp.Matrix([[sp.Float(c), sp.Float(-s)], [sp.Float(s), sp.Float(c)]])
    return m.linear_transform(T, ["u", "v"])


# (model, order, verdict, vanishing, deciding l_j value)
CASES = {
    "l1=0, l2<0": (lambda: cartesian_hopf(sp.I, -1), 5, "supercritical", ["l1"], -4),
    "l1=0, l2>0": (lambda: cartesian_hopf(sp.I, 1), 5, "subcritical", ["l1"], 4),
    "l1=l2=0, l3<0": (lambda: cartesian_hopf(sp.I, sp.I, -1), 7, "supercritical", ["l1", "l2"], -8),
    "l1=l2=0 at order 5": (lambda: cartesian_hopf(sp.I, sp.I, -1), 5, "degenerate", ["l1", "l2"], None),
}


def quiet(fn, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*a, **k)


@pytest.mark.parametrize("float_version", [False, True], ids=["exact", "rotated-float"])
@pytest.mark.parametrize("case", list(CASES))
def test_normal_form_verdicts(case, float_version):
    build, order, verdict, vanishing, value = CASES[case]
    m = rotated(build()) if float_version else build()
    nf = normal_form(m, order)
    assert nf.exact is (not float_version)
    if float_version:
        assert 0 < abs(nf.lyapunov_value(1)) < 1e-13 or nf.lyapunov_value(1) == 0  # noise, not zero
    assert nf.criticality == verdict
    assert nf.degeneracy["vanishing"] == vanishing
    if verdict == "degenerate":
        assert "recompute with order >= 7" in nf.criticality_note()
        with pytest.raises(DegenerateError, match="Bautin"):
            nf.lco()
    else:
        k = len(vanishing) + 1
        assert nf.lyapunov_value(k) == pytest.approx(value, rel=1e-9)
        assert nf.degeneracy["point"] == ("Bautin" if k == 2 else "degenerate Hopf of codimension 3")
        assert f"l{k} decides" in nf.criticality_note()
        lco = nf.lco()
        assert lco.power == k and lco.amplitude_exponent == pytest.approx(1 / (2 * k))
        assert lco.stable is (verdict == "supercritical")


@pytest.mark.parametrize("float_version", [False, True], ids=["exact", "rotated-float"])
def test_bautin_lco_amplitude_is_mu_to_the_quarter(float_version):
    """z' = (mu + i) z - z|z|^4: the cycle |z|^4 = mu, so x has amplitude mu^(1/4)."""
    m = cartesian_hopf(sp.I, -1)
    m = rotated(m) if float_version else m
    lco = normal_form(m, 5).lco()
    mu = np.array([1e-4, 1e-2, -1e-2])
    states = m.state_names
    if not float_version:
        amp = lco.amplitude("x", mu)
        assert amp[:2] == pytest.approx(mu[:2] ** 0.25, rel=1e-9) and np.isnan(amp[2])
    # in any coordinates: the radius follows the quarter law, on the supercritical side
    r = lco.kernel("radius")(mu)
    assert r[0] / r[1] == pytest.approx((1e-4 / 1e-2) ** 0.25, rel=1e-9) and np.isnan(r[2])
    assert lco.side == "above" and all(lco.amplitude_coefficient[s] > 0 for s in states)


@pytest.mark.parametrize("float_version", [False, True], ids=["exact", "rotated-float"])
@pytest.mark.parametrize("case", list(CASES))
def test_numeric_path_says_degenerate(case, float_version):
    """numeric_lyapunov has l1 only: a vanishing l1 is 'degenerate' with the advice to get l2 elsewhere."""
    build = CASES[case][0]
    m = rotated(build()) if float_version else build()
    res = numeric_lyapunov(NumericModel.from_system(m), x0=[0.0, 0.0], parameter_values={"mu": 0.0}, omega=1.0)
    assert res.criticality == "degenerate"
    assert res.degeneracy["vanishing"] == ["l1"]
    assert "l1 only" in res.criticality_info.note


@pytest.mark.parametrize("float_version", [False, True], ids=["exact", "rotated-float"])
@pytest.mark.parametrize("case", list(CASES))
def test_simplest_normal_form_refuses_with_the_verdict(case, float_version):
    """The SNF divides by a = l1: at these points it does not exist, and it says what the classical
    normal form of the same order decides (instead of dividing by round-off noise)."""
    build, order, verdict, vanishing, _ = CASES[case]
    m = rotated(build()) if float_version else build()
    with pytest.raises(DegenerateError, match="simplest normal form divides by a = l1") as err:
        quiet(simplest_normal_form, m, order)
    assert err.value.criticality.verdict == verdict
    assert err.value.criticality.vanishing == vanishing


@pytest.mark.parametrize("case", list(CASES))
def test_report_verdicts(case):
    build, order, verdict, vanishing, _ = CASES[case]
    doc = build_report(rotated(build()), order=order).to_dict()  # plain JSON data (.document is read-only)
    assert doc["criticality"] == verdict
    assert doc["degeneracy"]["vanishing"] == vanishing
    json.dumps(doc)  # the document stays JSON
    snf = build_report(rotated(build()), order=order, normal_form="simplest").document
    assert snf["criticality"] == verdict and "does not exist here" in snf["simplest_normal_form"]["status"]


def test_rule_on_one_point_is_the_same_on_every_path():
    """A generic point: classical NF, numeric path and SNF agree on the verdict."""
    m = cartesian_hopf(-1 + sp.I / 2, 1)
    nf = normal_form(m, 5)
    num = numeric_lyapunov(NumericModel.from_system(m), x0=[0.0, 0.0], parameter_values={"mu": 0.0}, omega=1.0)
    snf = quiet(simplest_normal_form, m, 3)
    assert nf.criticality == num.criticality == snf.criticality == "supercritical"
    assert nf.degeneracy is None and num.degeneracy is None


def test_rule_itself():
    c = lambda j, v, s=1.0, ez=None: Coefficient(j, v, s, ez)
    assert classify([c(1, -0.3)]).verdict == "supercritical"
    assert classify([c(1, 1e-12, 1.0)]).verdict == "degenerate"  # below 1e-9 x the size of its terms
    assert classify([c(1, 1e-12, 1e-6)]).verdict == "subcritical"  # relative to small terms it counts
    v = classify([c(1, 0.0, 1.0, True), c(2, 0.0, 1.0, True)])
    assert v.verdict == "degenerate" and "order >= 7" in v.advice  # l2 = 0 exactly: never subcritical
    v = classify([c(1, 6.7e-20, 1.0), c(2, 6.7e-20, 1.0)])
    assert v.verdict == "degenerate"  # l2 of noise: degenerate, never subcritical
    v = classify([c(1, 0.0, 1.0, True), c(2, 2.0, 1.0, False)])
    assert v.verdict == "subcritical" and v.degeneracy == {"vanishing": ["l1"], "point": "Bautin"}
    assert v.amplitude_exponent == 0.25


# ---------------------------------------------------------------------- validity warnings
def second_pair(shift_re, shift_im=2.0):
    """A Hopf pair +-i (omega = 1) coupled quadratically to a second pair at shift_re +- shift_im i."""
    a, b = sp.Float(shift_re), sp.Float(shift_im)
    return System.from_equations(
        ["x", "y", "u", "v"],
        ["mu*x - y + x*v", "x + mu*y", f"{a}*u - {b}*v + x**2", f"{b}*u + {a}*v + y**2 - x*y"],
        {"mu": 0}, hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})


def test_near_resonance_is_reported_with_its_distance():
    m = second_pair(-0.01)  # eigenvalues -0.01 +- 2i: near 2 i omega
    hp = hopf_point(m)
    w = hp.validity_warnings
    assert len(w) == 1 and w[0]["kind"] == "near-resonance" and w[0]["k"] == 2
    assert w[0]["distance"] == pytest.approx(0.01, rel=1e-6)
    with pytest.warns(ValidityWarning, match="1:2 resonance"):
        nf = normal_form(m, 3, hopf=hp)
    assert abs(nf.lyapunov_value(1)) > 10  # the small divisor at work
    with pytest.warns(ValidityWarning):
        report = build_report(m, order=3)
    doc = report.document
    assert doc["validity_warnings"][0]["distance"] == pytest.approx(0.01, rel=1e-6)
    assert doc["hopf"]["validity_warnings"][0]["k"] == 2
    assert "Validity warning (near-resonance, relative distance 0.01)" in report.to_markdown()


def test_weakly_damped_mode_and_a_clean_point():
    w = hopf_point(second_pair(-0.05, 3.3)).validity_warnings
    assert [x["kind"] for x in w] == ["weakly damped"] and w[0]["distance"] == pytest.approx(0.05, rel=1e-6)
    assert hopf_point(second_pair(-1.0, 2.0)).validity_warnings == []  # 1:2 at relative distance 1
    with warnings.catch_warnings():
        warnings.simplefilter("error", ValidityWarning)
        normal_form(second_pair(-1.0, 2.0), 3)


# ---------------------------------------------------------------------- issue item 5
def big_rational_model():
    return System.from_equations(["x", "y", "z"], [
        "mu*x - 3*y + 123456789012345678901/98765432109876543*x*z - 7/3*x**3 "
        "+ x*y**2*1234567891234567/1000000000000001",
        "3*x + mu*y - y*x**2*99999999999999999/33333333333333331 + z*y",
        "-2*z + 1000000000000000000001/999999999999999999*x**2 + y**2/7"],
        {"mu": 0}, hopf={"parameter": "mu", "bracket": (-1, 1)})


def test_snf_kernels_with_big_rationals():
    snf = quiet(simplest_normal_form, big_rational_model(), 3)
    assert snf.exact
    v = np.array([-0.01, -0.001, 0.01])
    amp = snf.kernel("amplitude")(v)  # used to raise TypeError (numpy.sqrt of a Python int)
    V = sp.Symbol("v", real=True)
    ref = [complex(sp.N(snf.amplitude_expr().subs(V, x))).real for x in v[:2]]
    assert amp[:2] == pytest.approx(ref, rel=1e-12) and np.isnan(amp[2])
    out = snf.lco([-0.01, 0.0])  # values of the parameter: the cycle exists below p_c
    assert np.all(np.isfinite(out["R"][:1])) and np.all(np.isfinite(out["amplitudes"]["x"][:1]))
    assert np.all(np.isfinite(snf.kernel("frequency")(v[:2])))
    nf = normal_form(big_rational_model(), 3)
    assert nf.kernel("l1")() == pytest.approx(float(nf.lyapunov(1)), rel=1e-12)
    assert np.isfinite(nf.lco().amplitude("x", -0.01))
