"""Equilibrium continuation (normalform/equilibria.py) against closed forms, and the Hopf search built on it.

Every located point is compared with a closed form derived by hand (in the comments) or with an
independent computation (exact vs finite-difference derivatives, the dense vs the sparse path);
each codimension-two flag has a negative control where the same model, moved off the point,
must not be flagged.
"""

from __future__ import annotations

import csv
import doctest
import io
import json
import math
import warnings

import numpy as np
import pytest
import sympy as sp

import normalform as nf
import normalform.equilibria._branch as eqmod
from normalform.cli import main
from normalform.equilibria import EquilibriumSettings, continue_equilibria
from normalform.errors import (
    ConvergenceError,
    EquilibriumWarning,
    HopfNotFoundError,
    ModelError,
    OptionError,
    ParameterError,
)
from normalform.model import system_kernels
from normalform.forms import numeric_lyapunov
from normalform.oracles import brusselator_1d, brusselator_1d_numeric

from conftest import MODELS


def reproducer(bracket=(-0.05, 0.05)):
    """Issue 11 item 3: the equilibrium is the origin at the default mu = 0 and moves smoothly,
    (0, 0, exp(30 mu) - 1); undamped Newton from the origin at mu = -0.05 lands at z = -1.5 where
    log(1 + z) is not finite.  Hopf at mu = 0 with omega = 1."""
    return nf.System.from_equations(
        ["x", "y", "z"],
        ["mu*x - y - x*(x**2 + y**2) + x*y*z", "x + mu*y - y*(x**2 + y**2)", "30*mu - log(1 + z)"],
        {"mu": 0}, name="moving_equilibrium", hopf={"parameter": "mu", "bracket": bracket})


def disguise(system, T):
    """The same model in coordinates y with x = T y (so nothing is axis-aligned)."""
    return system.linear_transform(sp.Matrix(T))


# ------------------------------------------------------------------ issue 11 item 3: the sweep
def test_reproducer_lost_equilibrium_is_fixed():
    m = reproducer()
    # the old sweep's first step, from the origin at the bracket's lower end, is not finite:
    with np.errstate(all="ignore"):
        assert not np.isfinite(system_kernels(m).f([0, 0, -1.5], [-0.05])).all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a smooth branch inside the bracket: no warning at all
        (h,) = nf.hopf_points(m)
    assert h.value == pytest.approx(0, abs=1e-14) and h.omega == pytest.approx(1, rel=1e-14)
    assert np.abs(h.equilibrium).max() < 1e-14
    # the whole branch against its closed form z = exp(30 mu) - 1, and the eigenvalues along it
    br = continue_equilibria(m)
    assert br.interval == (-0.05, 0.05) and br.status == {"backward": "window_end", "forward": "window_end"}
    z = np.exp(30 * br.values) - 1
    assert np.abs(br.states[:, 2] - z).max() < 1e-12 and np.abs(br.states[:, :2]).max() < 1e-14
    for mu, ev in zip(br.values, br.eigenvalues):
        expected = sorted([mu + 1j, mu - 1j, -np.exp(-30 * mu) + 0j], key=lambda e: (-e.real, -e.imag))
        assert np.allclose(ev, expected, atol=1e-10)
    # started at the model's default mu = 0 (exactly on the Hopf point), not at the bracket end
    assert br.values[br.start] == 0.0
    # eigenvalue_loci (the other user of the old sweep) follows the branch too
    loci = nf.eigenvalue_loci(m, "mu", np.linspace(-0.05, 0.05, 11))
    assert np.allclose(loci.equilibria[:, 2], np.exp(30 * loci.values) - 1, atol=1e-12)


def test_start_at_the_bracket_end_nearest_the_default():
    br = continue_equilibria(reproducer(), window=(0.01, 0.05))
    assert br.values[br.start] == 0.01 and br.interval == (0.01, 0.05)
    assert len(br.hopf_points) == 0
    with pytest.raises(HopfNotFoundError, match=r"for mu in \[0.01, 0.05\]"):
        nf.hopf_points(reproducer((0.01, 0.05)))


@pytest.mark.parametrize("bracket, end", [((-1.0, 0.0), 0.0), ((0.0, 1.0), 0.0)])
def test_hopf_at_either_end_of_the_bracket_trivial_branch(bracket, end):
    """Stuart-Landau: origin branch, Hopf at r = 0 (before: missed at the upper end)."""
    m = nf.load_model(MODELS / "stuart_landau.toml")
    (h,) = nf.hopf_points(m, bracket=bracket)
    assert h.value == pytest.approx(end, abs=1e-15) and h.omega == pytest.approx(1, rel=1e-14)


@pytest.mark.parametrize("bracket", [(3.0, 5.0), (5.0, 7.0)])
def test_hopf_at_either_end_of_the_bracket_moving_branch(bracket):
    """Brusselator, A = 2: equilibrium (A, B/A) moves with B; Hopf at B = 1 + A^2 = 5, omega = A."""
    m = nf.load_model(MODELS / "brusselator.toml")
    (h,) = nf.hopf_points(m, bracket=bracket, parameter_values={"A": 2}, guess={"x": 2, "y": 1})
    assert h.value == pytest.approx(5, rel=1e-14) and h.omega == pytest.approx(2, rel=1e-14)
    assert np.allclose(h.equilibrium, [2, 2.5], rtol=1e-14)


def test_lost_equilibrium_reports_the_covered_part():
    """y' = -y + sqrt(x + 1/10), x = p: no equilibrium for p < -1/10; Hopf of (u, w) at p = 1/2."""
    m = nf.System.from_equations(
        ["x", "y", "u", "w"],
        ["p - x", "-y + sqrt(x + 1/10)", "(p - 1/2)*u - w - u*(u**2 + w**2)", "u + (p - 1/2)*w - w*(u**2 + w**2)"],
        {"p": "0.8"}, hopf={"parameter": "p", "bracket": (-1, 1), "equilibrium": {"x": 0.8, "y": 0.95}})
    with pytest.warns(EquilibriumWarning, match=r"lost the equilibrium beyond p = -0\.1.*reported for p in \[-0\.1"):
        (h,) = nf.hopf_points(m)
    assert h.value == pytest.approx(0.5, abs=1e-14)
    br = continue_equilibria(m)
    assert br.status["backward"] == "lost" and br.status["forward"] == "window_end"
    assert br.interval[0] == pytest.approx(-0.1, abs=1e-6) and br.interval[1] == 1.0
    # the branch is right where it exists: x = p, y^2 = p + 1/10
    assert np.abs(br.states[:, 0] - br.values).max() < 1e-15
    assert np.abs(br.states[:, 1] ** 2 - br.states[:, 0] - 0.1).max() < 1e-12


# ------------------------------------------------------------------ folds: the exothermic CSTR
def cstr_closed_form(B=14.0, beta=2.0):
    """On the branch x1 = c x2, c = (1 + beta)/B, Da(x2) = c x2 e^-x2 / (1 - c x2); d ln Da / d x2 = 0
    gives c x2^2 - x2 + 1 = 0 (folds); trace A = 0 gives (1+b) c x2^2 - (1+b)(1+c) x2 + (2+b) = 0, and
    det A = (1 + beta)(1 + r) - B x1 with r = x1 / (1 - x1) (so omega^2 = det A at the Hopf point)."""
    c = (1 + beta) / B
    da = lambda x2: c * x2 * math.exp(-x2) / (1 - c * x2)  # noqa: E731
    folds = sorted((1 + s * math.sqrt(1 - 4 * c)) / (2 * c) for s in (-1, 1))
    roots = np.roots([(1 + beta) * c, -(1 + beta) * (1 + c), 2 + beta]).real
    hopf = []
    for x2 in roots:
        x1 = c * x2
        det = (1 + beta) * (1 + x1 / (1 - x1)) - B * x1
        if det > 0:
            hopf.append((da(x2), x2, math.sqrt(det)))
    return c, da, [(da(x2), x2) for x2 in folds], hopf


def cstr_jacobian(x1, x2, Da, B=14.0, beta=2.0):
    """Hand-derived Jacobian on the branch (independent of the kernels)."""
    r = Da * math.exp(x2)
    return np.array([[-1 - r, Da * (1 - x1) * math.exp(x2)], [-B * r, -(1 + beta) + B * Da * (1 - x1) * math.exp(x2)]])


def test_cstr_folds_and_hopf_against_closed_form():
    m = nf.load_model(MODELS / "cstr.toml")
    br = continue_equilibria(m)
    c, da, folds, hopf = cstr_closed_form()
    lps = br.of_type("LP")
    assert len(lps) == 2
    for lp, (da_c, x2_c) in zip(sorted(lps, key=lambda s: -s.value), [folds[0], folds[1]]):
        assert abs(lp.value - da_c) < 1e-10 * da_c
        assert abs(lp.state[1] - x2_c) < 1e-10 and abs(lp.state[0] - c * x2_c) < 1e-10
        assert lp.residual < 1e-13
        assert abs(lp.test_functions["psi_BT"]) > 1e-3 and abs(lp.test_functions["transversality"]) > 1e-3
    (h,) = br.of_type("H")
    ((da_h, x2_h, om_h),) = hopf
    assert abs(h.value - da_h) < 1e-10 * da_h and abs(h.omega - om_h) < 1e-10 and abs(h.state[1] - x2_h) < 1e-10
    assert isinstance(h.hopf, nf.HopfPoint)
    # every point lies on the closed-form branch: x1 = c x2 and Da = Da(x2)
    assert np.abs(br.states[:, 0] - c * br.states[:, 1]).max() < 1e-12
    assert max(abs(d - da(x2)) for d, x2 in zip(br.values, br.states[:, 1])) < 1e-12
    # the branch went through both folds: lower, middle and upper parts all present
    x2 = br.states[:, 1]
    assert x2.min() < folds[0][1] < folds[1][1] < x2_h < x2.max()


def test_cstr_stability_changes_match_eigenvalues():
    br = continue_equilibria(nf.load_model(MODELS / "cstr.toml"))
    # number of unstable eigenvalues from the hand-derived Jacobian, point by point
    indep = []
    for (x1, x2), Da in zip(br.states, br.values):
        ev = np.linalg.eigvals(cstr_jacobian(x1, x2, Da))
        indep.append(int(np.sum(ev.real > 1e-9)))
    assert list(br.n_unstable) == indep
    # lower branch stable, middle branch a saddle (1), upper branch unstable (2) up to the Hopf point
    changes = [(i, int(br.n_unstable[i + 1] - br.n_unstable[i])) for i in range(len(br) - 1)
               if br.n_unstable[i + 1] != br.n_unstable[i]]
    by_index = {s.index: s.type for s in br.special_points if s.type not in ("EP",)}
    kinds = [(by_index.get(i), d) for i, d in changes]
    assert kinds == [("LP", 1), ("LP", 1), ("H", -2)]
    assert br.stable[0] and br.stable[-1] and not br.stable[br.of_type("H")[0].index]


def test_cstr_negative_control_and_hopf_search_reports_folds():
    # a slightly different model (B = 14.001) must fail the B = 14 closed form: the check discriminates
    br = continue_equilibria(nf.load_model(MODELS / "cstr.toml").with_defaults(B="14.001"))
    _, _, folds, _ = cstr_closed_form()
    assert min(abs(s.value - folds[0][0]) for s in br.of_type("LP")) > 1e-7
    with pytest.warns(EquilibriumWarning) as rec:
        (h,) = nf.hopf_points(nf.load_model(MODELS / "cstr.toml"))
    assert [str(w.message).split(";")[0] for w in rec] == [
        "the equilibrium branch folds at Da = 0.1057389783 (LP)", "the equilibrium branch folds at Da = 0.08893184619 (LP)"]
    assert all("covered Da in [0.05, 0.2]" in str(w.message) for w in rec)
    assert h.value == pytest.approx(cstr_closed_form()[3][0][0], rel=1e-12)
    with pytest.raises(ConvergenceError, match=r"folds at Da = 0\.1057389783 \(LP\).*continue_equilibria"):
        nf.eigenvalue_loci(nf.load_model(MODELS / "cstr.toml"), "Da", np.linspace(0.05, 0.2, 16))


def test_lorenz_pitchfork_is_a_branch_point():
    """The nontrivial Lorenz equilibria (+-sqrt(b (r - 1)), .., r - 1) meet the origin at r = 1;
    from r = 24 the branch runs down to r = 1 and up the mirror branch (whose Hopf point is found too)."""
    m = nf.load_model(MODELS / "lorenz.toml")
    br = continue_equilibria(m, "r", (0.5, 30))
    (bp,) = br.of_type("BP")
    assert abs(bp.value - 1) < 1e-9 and np.abs(bp.state).max() < 1e-4
    assert abs(bp.test_functions["transversality"]) < 1e-6
    b = 8 / 3
    assert np.abs(np.abs(br.states[:, 0]) - np.sqrt(b * (br.values - 1))).max() < 1e-9
    hs = br.of_type("H")
    assert len(hs) == 2 and all(abs(h.value - 470 / 19) < 1e-11 for h in hs)
    assert hs[0].state[0] * hs[1].state[0] < 0  # one on each symmetric branch


# ------------------------------------------------------------------ codimension two: BT and ZH
BT_T = [[2, 1], [1, 1]]


def bt_model(b2):
    """Bogdanov-Takens normal form (Kuznetsov 2004, (8.52)) x' = y, y' = b1 + b2 x + x^2 - x y:
    folds at b1 = b2^2/4 (x = -b2/2), Hopf at b1 = 0 (x = 0) with omega^2 = -b2 for b2 < 0; BT at b = 0."""
    m = nf.System.from_equations(["x", "y"], ["y", "b1 + b2*x + x**2 - x*y"], {"b1": -1, "b2": b2})
    return disguise(m, BT_T)


def test_bogdanov_takens_flagged():
    T = np.array(BT_T, float)
    guess = dict(zip(("y1", "y2"), np.linalg.solve(T, [-1.0, 0.0])))
    br = continue_equilibria(bt_model(0), "b1", (-1, 0.5), guess=guess)
    (bt,) = br.of_type("BT")
    assert abs(bt.value) < 1e-12 and np.abs(T @ bt.state).max() < 1e-7
    assert abs(bt.test_functions["psi_BT"]) < 1e-6
    assert not br.of_type("LP", "H", "ZH")
    assert br.interval == pytest.approx((-1, 0), abs=1e-12)
    # negative control: b2 = -0.2 separates them: H at b1 = 0 (omega = sqrt(0.2)), a plain LP at 0.01
    br = continue_equilibria(bt_model(-0.2), "b1", (-1, 0.5), guess=guess)
    assert not br.of_type("BT")
    (lp,) = br.of_type("LP")
    (h,) = br.of_type("H")
    assert abs(lp.value - 0.01) < 1e-12 and abs(lp.test_functions["psi_BT"]) > 1e-2
    assert abs(h.value) < 1e-12 and abs(h.omega - math.sqrt(0.2)) < 1e-12


ZH_T = [[1, 1, 0], [0, 2, 1], [1, 0, 1]]


def zh_model(b2):
    """Zero-Hopf (Gavrilov-Guckenheimer) normal form: x' = b1 + x^2 + y^2 + z^2 and (y, z) rotating
    with Re = b2 + 0.7 x, Im = 1.5 + 0.3 x: fold at b1 = 0 (x = 0); the pair crosses at x = -b2/0.7,
    i.e. b1 = -(b2/0.7)^2, with omega = 1.5 - 0.3 b2/0.7; ZH at b = 0 with omega = 1.5."""
    m = nf.System.from_equations(
        ["x", "y", "z"],
        ["b1 + x**2 + y**2 + z**2", "(b2 + 7*x/10)*y - (3/2 + 3*x/10)*z", "(3/2 + 3*x/10)*y + (b2 + 7*x/10)*z"],
        {"b1": -1, "b2": b2}, hopf={"parameter": "b1", "bracket": (-1, 0.5)})
    return disguise(m, ZH_T)


def test_zero_hopf_flagged():
    T = np.array(ZH_T, float)
    guess = dict(zip(("y1", "y2", "y3"), np.linalg.solve(T, [-1.0, 0, 0])))
    m = zh_model(0)
    br = continue_equilibria(m, "b1", (-1, 0.5), guess=guess)
    (zh,) = br.of_type("ZH")
    assert abs(zh.value) < 1e-12 and abs(zh.omega - 1.5) < 1e-12 and np.abs(T @ zh.state).max() < 1e-7
    assert zh.test_functions["psi_ZH"] < 1e-9
    assert not br.of_type("LP", "H", "BT")
    # the Hopf search names it instead of returning a simple Hopf point (the branch turns there)
    with pytest.warns(EquilibriumWarning) as rec:
        with pytest.raises(HopfNotFoundError, match=r"special points: ZH at [-0-9.e]+"):
            nf.hopf_points(m, guess=guess)
    assert any("zero-Hopf point at b1 = " in str(w.message) and "not a simple Hopf point" in str(w.message)
               for w in rec)
    # negative control: b2 = 0.07 splits it into a fold at b1 = 0 and a Hopf point at b1 = -0.01
    br = continue_equilibria(zh_model(0.07), "b1", (-1, 0.5), guess=guess)
    assert not br.of_type("ZH")
    (lp,) = br.of_type("LP")
    (hp,) = br.of_type("H")
    assert abs(lp.value) < 1e-12 and lp.test_functions["psi_ZH"] > 1e-3
    assert abs(hp.value + 0.01) < 1e-12 and abs(hp.omega - (1.5 - 0.3 * 0.1)) < 1e-12


# ------------------------------------------------------------------ large numeric models
def test_sparse_brusselator_hopf_found_then_lyapunov():
    """N = 1000 nodes (2000 states), Neumann: the uniform mode is an exact eigenmode of the discrete
    Laplacian, so the first Hopf point is B = 1 + A^2 = 5 with omega = A = 2 and x = (A, B/A); the next
    ones are the modes cos(m pi x / L) at B = 5 + (Du + Dv) kappa_m. l1 for q = q0 (x) 1/sqrt(N) is the
    ODE value / N: N l1 = -(A^2 + 2) / (2 A (2 A^2 + 1)) = -1/6."""
    N = 1000
    model = brusselator_1d_numeric(N, b=4.0)
    guess = np.r_[np.full(N, 2.0), np.full(N, 2.0)]
    br = continue_equilibria(model, "B", (4.0, 6.0), guess=guess)
    h = br.hopf_points[0]
    assert h.type == "H" and abs(h.value - 5) < 1e-10 and abs(h.omega - 2) < 1e-10
    assert np.abs(h.state - np.r_[np.full(N, 2.0), np.full(N, 2.5)]).max() < 1e-10
    hl = 10 / (N - 1)
    kappa = [(4 / hl**2) * math.sin(m * math.pi / (2 * (N - 1))) ** 2 for m in (1, 2)]
    assert [s.value for s in br.hopf_points[1:]] == pytest.approx([5 + 1.5 * k for k in kappa], abs=1e-9)
    # stability: stable below B_c, one pair unstable between the first two Hopf points
    assert br.stable[br.values < 4.99].all() and not br.stable[br.values > 5.01].any()
    lyap = numeric_lyapunov(model, x0=h.state, parameter_values=h.parameter_values, omega=h.omega)
    assert lyap.l1 * N == pytest.approx(-1 / 6, rel=1e-8)


def test_sparse_dirichlet_mode_and_dense_path_agree():
    """Dirichlet ends: the critical mode is sin(pi x / L), B_H = 1 + A^2 + (Du + Dv) kappa_1 with
    kappa_1 = (4/h^2) sin^2(pi / (2 (N + 1))), omega^2 = B A^2 - (A^2 + Dv kappa_1)^2."""
    N = 200
    model = brusselator_1d_numeric(N, b=4.0, boundary="dirichlet")
    h_ = 10 / (N + 1)
    k1 = (4 / h_**2) * math.sin(math.pi / (2 * (N + 1))) ** 2
    bh = 1 + 4 + 1.5 * k1
    om = math.sqrt(bh * 4 - (4 + 0.5 * k1) ** 2)
    br = continue_equilibria(model, "B", (4.0, 5.3), guess=np.full(2 * N, 2.0))
    (h,) = br.hopf_points
    assert abs(h.value - bh) < 1e-10 and abs(h.omega - om) < 1e-10
    # the dense System path (exact second derivatives) and the sparse path (finite differences of the
    # Jacobian) on the same 20-state model locate the same points
    system, _, _ = brusselator_1d(10)
    window = (4.0, 6.5)
    dense = continue_equilibria(system, "B", window, parameter_values={"B": 4}, guess=np.full(20, 2.0))
    sparse = continue_equilibria(nf.model.NumericModel.from_system(system), "B", window, parameter_values={"B": 4},
                                 guess=np.full(20, 2.0))
    assert len(dense.hopf_points) == len(sparse.hopf_points) >= 2
    for a, b in zip(dense.hopf_points, sparse.hopf_points):
        assert abs(a.value - b.value) < 1e-11 and abs(a.omega - b.omega) < 1e-11
    assert abs(dense.hopf_points[0].value - 5) < 1e-12


# ------------------------------------------------------------------ result object, export, plot
def test_branch_result_export_and_immutability(tmp_path):
    br = continue_equilibria(nf.load_model(MODELS / "cstr.toml"))
    with pytest.raises(ValueError):
        br.values[0] = 1.0
    with pytest.raises(AttributeError):
        br.window = (0, 1)
    doc = json.loads(br.to_json(tmp_path / "b.json"))
    assert doc["kind"] == "equilibria" and doc["parameter"] == "Da" and doc["interval"] == [0.05, 0.2]
    assert [s["type"] for s in doc["special_points"]] == ["EP", "LP", "LP", "H", "EP"]
    assert doc["special_points"][3]["omega"] == pytest.approx(cstr_closed_form()[3][0][2], rel=1e-10)
    assert set(doc["points"][0]) >= {"Da", "stable", "n_unstable", "eigenvalues", "state"}
    assert json.loads((tmp_path / "b.json").read_text()) == doc
    rows = list(csv.DictReader(io.StringIO(br.to_csv(tmp_path / "b.csv"))))
    assert len(rows) == len(br) + 3 and [r["label"] for r in rows if r["label"]] == ["EP", "LP", "LP", "H", "EP"]
    lp = [r for r in rows if r["label"] == "LP"][0]
    assert float(lp["Da"]) == pytest.approx(cstr_closed_form()[2][0][0], rel=1e-12)
    assert "LP at Da = 0.10573897827" in str(br) and "EquilibriumBranch(cstr" in repr(br)


def test_plot_draws_stable_and_unstable_and_marks_points():
    import matplotlib

    matplotlib.use("Agg")
    br = continue_equilibria(nf.load_model(MODELS / "cstr.toml"))
    fig = br.plot("x2")
    ax = fig.axes[0]
    solid = [ln for ln in ax.lines if ln.get_linestyle() == "-" and len(ln.get_xdata()) > 1]
    dashed = [ln for ln in ax.lines if ln.get_linestyle() == "--" and len(ln.get_xdata()) > 1]
    # lower and upper parts stable (solid), middle and upper-unstable part dashed
    assert solid and dashed
    assert max(max(ln.get_ydata()) for ln in dashed) < br.of_type("H")[0].state[1] + 1e-9
    assert [t.get_text() for t in ax.texts] == ["LP", "LP", "H"]
    assert ax.get_xlabel() == "Da" and ax.get_ylabel() == "x2"
    assert {t.get_text() for t in ax.get_legend().get_texts()} == {"stable", "unstable"}


# ------------------------------------------------------------------ bad input
def test_bad_input_gives_clear_errors():
    m = nf.load_model(MODELS / "cstr.toml")
    with pytest.raises(ParameterError, match="'Dx' is not a parameter of model 'cstr'"):
        continue_equilibria(m, "Dx", (0, 1))
    with pytest.raises(OptionError, match="lo < hi"):
        continue_equilibria(m, "Da", (0.2, 0.05))
    with pytest.raises(OptionError, match="max_steps must be a positive integer"):
        continue_equilibria(m, max_steps=0)
    with pytest.raises(OptionError, match="ds must be a positive number"):
        EquilibriumSettings(ds=-1)
    with pytest.raises(ModelError, match="guess has 3 entries, the model has 2 states"):
        continue_equilibria(m, guess=[0, 0, 0])
    with pytest.raises(ConvergenceError, match="no equilibrium found near the guess at Da = 0.05.*give an equilibrium"):
        continue_equilibria(nf.System.from_equations(["x"], ["1 + x**2 + 0*Da"], {"Da": 0.05}), "Da", (0, 1))
    model = brusselator_1d_numeric(20)
    with pytest.raises(ModelError, match="give the continuation parameter"):
        continue_equilibria(model, None, (4, 6))
    with pytest.raises(ModelError, match="give the parameter window"):
        continue_equilibria(model, "B")
    with pytest.raises(ParameterError, match="'C' is not a parameter"):
        continue_equilibria(model, "C", (4, 6))


def test_docstring_examples_run():
    assert doctest.testmod(eqmod).failed == 0


# ------------------------------------------------------------------ CLI
def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_equilibria_window_csv_and_plot(tmp_path, capsys):
    out, png = tmp_path / "cstr.csv", tmp_path / "cstr.png"
    code, _, err = run(capsys, "continue", str(MODELS / "cstr.toml"), "--equilibria", "--window", "0.05", "0.2",
                       "-o", str(out), "--plot", str(png))
    assert code == 0 and "LP at Da = 0.105738978" in err and png.stat().st_size > 5000
    rows = list(csv.DictReader(out.open()))
    _, _, folds, hopf = cstr_closed_form()
    lp = sorted(float(r["Da"]) for r in rows if r["label"] == "LP")
    assert lp == pytest.approx([folds[1][0], folds[0][0]], rel=1e-12)
    assert float([r for r in rows if r["label"] == "H"][0]["omega"]) == pytest.approx(hopf[0][2], rel=1e-10)


def test_cli_equilibria_to_json(capsys):
    code, out, _ = run(capsys, "continue", str(MODELS / "lorenz.toml"), "--equilibria", "--to", "30",
                       "--format", "json")
    doc = json.loads(out)
    assert code == 0 and doc["window"] == [24.0, 30.0]
    (h,) = [s for s in doc["special_points"] if s["type"] == "H"]
    assert h["r"] == pytest.approx(470 / 19, rel=1e-13) and h["state"]["z"] == pytest.approx(470 / 19 - 1, rel=1e-12)


@pytest.mark.parametrize("argv, message", [
    (["--window", "0.2", "0.05"], "--window LO HI needs LO < HI"),
    (["--to", "0.2", "--window", "0.05", "0.2"], "give --to VALUE or --window LO HI, not both"),
    (["--to", "0.2", "--hopf", "0.1"], "--hopf belong(s) to the periodic-orbit continuation"),
    (["--to", "0.2", "-o", "/nonexistent_dir_eq/x.csv"], "the directory '/nonexistent_dir_eq' does not exist"),
    (["--to", "0.2", "--plot", "x.txt"], "--plot x.txt: the file name must end in one of"),
    (["--to", "0.2", "--guess", "x3=1"], "--guess names ['x3'], which are not states"),
    (["--to", "0.2", "--set", "Dq=1"], "'Dq' is not a parameter"),
    (["--to", "0.05"], "--to 0.05 is the start value of Da"),
])
def test_cli_equilibria_bad_options(capsys, argv, message):
    code, _, err = run(capsys, "continue", str(MODELS / "cstr.toml"), "--equilibria", *argv)
    assert code == 2 and message in err and "Traceback" not in err


def test_cli_orbits_still_need_to(capsys):
    assert main(["continue", str(MODELS / "van_der_pol.toml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("normalform: error:") and "--to VALUE is required for periodic orbits" in err
    assert len(err.strip().splitlines()) == 1
