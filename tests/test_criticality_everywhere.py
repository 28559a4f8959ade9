"""One criticality verdict on every path: a sweep's ``criticality`` column, a Hopf curve's labels
and ``normal_form(...).criticality`` agree where the old, separate rules of the sweep (a threshold
on ``l1`` alone) and of the Hopf curve (the sign of ``l1``) did not:

* ``l1 = 0`` exactly with ``l2 < 0`` (or ``> 0``): a Bautin point, decided by ``l2``;
* the same model rotated into floating-point coordinates, where ``l1`` comes out as round-off
  relative to the size of its terms;
* the located GH (Bautin) point of a Hopf curve, where ``l1`` is the residual of Newton's method.

The model is ``z' = (mu + i) z + (s + i) z|z|^2 + b z|z|^4`` (``z = x + i y``), whose normal
form is known in closed form: with ``<q, q> = 1``, ``c1 = 2 (s + i)``, ``c2 = 4 b``, so
``l1 = 2 s`` and ``l2 = 4 b`` (omega = 1).  That closed form is the independent oracle of the
verdicts; the negative controls re-apply the old rules to the same numbers and show that they
disagree.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import sympy as sp

from normalform import System, hopf_point, normal_form
from normalform.continuation import continue_hopf_curve
from normalform.forms import DEFAULT_RTOL, Coefficient, classify, classify_values

pytest.importorskip("pyarrow")
from normalform.sweep import sweep  # noqa: E402


def bautin_family(b, rotate: bool) -> System:
    X, Y = sp.symbols("x y", real=True)
    mu, s = sp.symbols("mu s", real=True)
    z = X + sp.I * Y
    r2 = X**2 + Y**2
    f = sp.expand(mu * z + sp.I * z + (s + sp.I) * r2 * z + b * r2**2 * z)
    m = System.from_equations(["x", "y"], [sp.re(f), sp.im(f)], {"mu": 0, "s": 0}, name="bautin_family",
                              hopf={"parameter": "mu", "bracket": (-1, 1)})
    if rotate:  # x = T u with T a rotation: <q, q> and the l_j unchanged, every coefficient a float
        c, si = math.cos(0.7), math.sin(0.7)
        m = m.linear_transform(sp.Matrix([[sp.Float(c), sp.Float(-si)], [sp.Float(si), sp.Float(c)]]), ["u", "v"])
    return m


def closed_form_verdict(s, b):
    """The theory: l1 = 2 s decides unless s = 0, then l2 = 4 b."""
    l = 2 * s if s != 0 else 4 * b
    return "supercritical" if l < 0 else "subcritical"


def old_sweep_rule(l1, tol):
    return np.where(l1 > tol, "subcritical", np.where(l1 < -tol, "supercritical", "degenerate"))


def old_curve_rule(l1):
    return np.where(l1 > 0, "subcritical", np.where(l1 < 0, "supercritical", ""))


def quiet(fn, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*a, **k)


S_VALUES = [-0.5, -0.25, 0.0, 0.25, 0.5]


@pytest.mark.parametrize("rotate", [False, True], ids=["exact", "rotated-float"])
def test_sweep_and_normal_form_agree_at_a_bautin_point(rotate):
    old_disagrees = []
    for b in (-1, 1):
        m = bautin_family(b, rotate)
        df = sweep(m, ["s=-0.5:0.5:5"], quantities="l1,criticality", order=5, scheduler="synchronous")
        assert df.attrs["normalform"]["kernel_quantities"] == ["l1", "criticality"]  # the vectorised path
        assert np.array_equal(df["s"].to_numpy(), S_VALUES)
        swept = [str(v) for v in df["criticality"]]
        per_point = [quiet(normal_form, m.with_defaults(s=v), 5).criticality for v in S_VALUES]
        theory = [closed_form_verdict(v, b) for v in S_VALUES]
        assert swept == per_point == theory
        # negative control: the sweep's old rule (threshold on l1 alone, relative to the sum of
        # |terms| of l1 as a polynomial in s) on the same kernel numbers
        nf = quiet(normal_form, m, 5, symbolic="s")
        terms = sp.Add.make_args(sp.expand(nf.lyapunov(1)))
        s = sp.Symbol("s", real=True)
        l1_0 = float(sp.re(nf.lyapunov(1).subs(s, 0)))
        tol_0 = DEFAULT_RTOL * sum(abs(complex(t.subs(s, 0))) for t in terms)
        assert abs(l1_0) <= 1e-14  # l1 is zero at s = 0, or round-off
        old_disagrees.append(str(old_sweep_rule(np.array([l1_0]), tol_0)[0]) != theory[2])
    assert any(old_disagrees)


@pytest.mark.parametrize("rotate", [False, True], ids=["exact", "rotated-float"])
def test_hopf_curve_labels_and_normal_form_agree(rotate):
    old_disagrees = []
    for b in (-1, 1):
        m = bautin_family(b, rotate).with_defaults(s=0.1)  # start off the Bautin point, so GH is located
        c = quiet(continue_hopf_curve, m, second="s", window=(-0.5, 0.5), lyapunov_order=2)
        s_along = c["s"]
        np.testing.assert_allclose(c["l1"], 2 * s_along, rtol=0, atol=1e-12)  # the closed form
        np.testing.assert_allclose(c["l2"], 4 * b, rtol=1e-10)
        gh = c.special("GH")
        assert len(gh) == 1 and abs(gh[0]["s"]) < 1e-10
        g = gh[0].index
        assert abs(c["l1"][g]) < 1e-9 * c["l1_scale"][g]  # l1 vanishes relative to its terms there
        picks = {g, 0, len(c) - 1, int(np.argmin(np.abs(s_along - 0.1)))}
        labels = c.criticality
        for k in sorted(picks):
            at = m.with_defaults(s=float(s_along[k]))
            verdict = quiet(normal_form, at, 5, hopf=hopf_point(at)).criticality
            assert labels[k] == verdict, (k, s_along[k], c["l1"][k])
        assert labels[g] == closed_form_verdict(0.0, b)
        far = np.abs(s_along) > 1e-6
        assert list(labels[far]) == [closed_form_verdict(v, b) for v in s_along[far]]
        # negative control: the old sign-of-l1 labels at the Bautin points
        old = old_curve_rule(c["l1"])
        old_disagrees.append(old[g] != labels[g])
    assert any(old_disagrees)


def test_classify_values_is_classify_elementwise():
    rng = np.random.default_rng(16)
    scale = 10.0 ** rng.uniform(-3, 3, 400)
    # l1 from far above to far below the threshold rtol * scale, and exact zeros
    l1 = rng.choice([-1, 1], 400) * scale * 10.0 ** rng.uniform(-13, 0, 400)
    l1[::37] = 0.0
    l2 = rng.normal(size=400)
    l2[::11] = 0.0
    s2 = np.abs(l2) * 10.0 ** rng.uniform(0, 12, 400)
    got = classify_values(l1, scale, l2, s2)
    want = [classify([Coefficient(1, a, sa), Coefficient(2, b, sb)]).verdict for a, sa, b, sb in zip(l1, scale, l2, s2)]
    assert list(got) == want
    assert {"supercritical", "subcritical", "degenerate"} <= set(want)
    got1 = classify_values(l1, scale)
    assert list(got1) == [classify([Coefficient(1, a, sa)]).verdict for a, sa in zip(l1, scale)]
    # no l1 (not computed there): no verdict
    assert list(classify_values([np.nan, -1.0], 1.0)) == ["", "supercritical"]
