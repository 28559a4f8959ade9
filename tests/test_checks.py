"""The built-in checks: the certificate against the model's own f and the cross-check by the
invariant formulas, each with a negative control; the CLI's exit status; a property test over
random smooth models (hypothesis)."""

import dataclasses
import json
import warnings

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import normalform.manifold._center_manifold as manifold_module
from normalform import HopfPoint, System, center_manifold, hopf_point, normal_form
from normalform.errors import CrossCheckWarning
from normalform.cli import main
from normalform.forms._classical import _from_manifold

from test_jets import reproducer

OLD_WRONG_L1 = 0.0055147058823529  # what the sympy.series fallback gave for the reproducer


def with_coefficient(cm, j, k, l, delta):
    """A copy of the manifold whose reduced-dynamics coefficient r_jkl is shifted by delta."""
    R = cm.R.copy()
    key = cm.ring.key(j, k, l)
    R.terms[key] = R.terms.get(key, cm.ring.field.zero) + delta
    return dataclasses.replace(cm, R=R)


@pytest.mark.parametrize("exact", [True, False])
def test_old_wrong_value_fails_both_checks(exact):
    """Negative control: the reproducer's manifold with c1 moved to the old wrong value (l1 = 0.0055)."""
    cm = center_manifold(reproducer(), 3, exact=exact)
    good = _from_manifold(cm, checks=True)
    assert good.checks["certificate"]["ok"] and good.checks["invariant_formulas"]["ok"]
    # r21 of the internal parametrisation is c1 <q0, q0> (CenterManifold.normalised_coefficient)
    shift = (OLD_WRONG_L1 - good.lyapunov_value(1)) * good.omega * abs(complex(sp.N(cm.ring.field.to_sympy(cm.q_norm2))))
    delta = cm.ring.field.from_sympy(sp.nsimplify(shift)) if exact else complex(shift)
    bad_cm = with_coefficient(cm, 2, 1, 0, delta)
    with pytest.warns(CrossCheckWarning):
        bad = _from_manifold(bad_cm, checks=True)
    assert bad.lyapunov_value(1) == pytest.approx(OLD_WRONG_L1, rel=1e-9)
    cert = bad.checks["certificate"]
    assert not cert["ok"] and cert["observed_order"] < 3.5  # the residual keeps an eps^3 term
    inv = bad.checks["invariant_formulas"]
    assert not inv["ok"] and inv["c1_rel_diff"] > 1e-3


def test_certificate_catches_a_wrong_higher_coefficient_and_a_wrong_manifold_term():
    cm = center_manifold(reproducer(), 5, exact=False)
    assert cm.certificate()["ok"] and cm.certificate()["observed_order"] >= 5.75
    bad = with_coefficient(cm, 3, 2, 0, 0.5)  # c2 off: an eps^5 term left (smaller errors: the cross-check)
    cert = bad.certificate()
    assert not cert["ok"] and cert["observed_order"] < 5.5
    H0 = cm.H[0].copy()
    key = cm.ring.key(1, 1, 0)
    H0.terms[key] = H0.terms.get(key, 0j) + 1e-3  # h11 wrong: an eps^2 term left
    cert = dataclasses.replace(cm, H=(H0,) + tuple(cm.H[1:])).certificate()
    assert not cert["ok"] and cert["observed_order"] < 3


def test_certificate_catches_a_wrong_equilibrium():
    cm = center_manifold(reproducer(), 3, exact=False)
    x0, p0 = cm.point
    cert = dataclasses.replace(cm, point=((x0[0] + 1e-6,) + tuple(x0[1:]), p0)).certificate()
    assert not cert["ok"] and cert["observed_order"] < 1.5


@pytest.fixture
def reproducer_file(tmp_path):
    """The issue's reproducer as a TOML model file."""
    path = tmp_path / "reproducer.toml"
    path.write_text('name = "reproducer"\nstates = ["x", "y", "z"]\n[parameters]\nmu = 0\n[equations]\n'
                    'x = "mu*x - sin(y) + z*(exp(y) - 1)/4"\ny = "mu*y/2 + (1 + y)*sin(x) + log(1 + x*y)"\n'
                    'z = "-z + sin(x)/2 + mu/5"\n[hopf]\nparameter = "mu"\nbracket = [-0.5, 0.5]\n')
    return path


def test_checks_in_json_and_markdown(capsys, reproducer_file):
    path = reproducer_file
    assert main(["report", str(path), "--format", "json", "--order", "5"]) == 0
    doc = json.loads(capsys.readouterr().out)
    cert = doc["checks"]["certificate"]
    assert set(cert) >= {"eps", "residual", "observed_order", "expected_order", "ok"}
    assert cert["ok"] and cert["expected_order"] == 6
    inv = doc["checks"]["invariant_formulas"]
    assert set(inv) >= {"c1_rel_diff", "c2_rel_diff", "ok"} and inv["ok"] and inv["c2_rel_diff"] < 1e-8
    assert doc["lyapunov"]["l1"]["value"] == pytest.approx(7 / 2720, rel=1e-14)
    assert main(["report", str(path), "--order", "3"]) == 0
    md = capsys.readouterr().out
    assert "certificate (invariance equation with the model's own f)" in md and "invariant formulas" in md


def test_cli_exits_non_zero_when_the_paths_disagree(capsys, reproducer_file, monkeypatch):
    """Negative control for the CLI: an expansion that loses a term (as sympy.series did) is caught."""
    path = reproducer_file
    taylor = manifold_module._taylor

    def lossy(*args, **kwargs):
        G = taylor(*args, **kwargs)
        G[1].pop((1, 1, 0, 0), None)  # drop the x*y term of log(1 + x*y)
        return G

    monkeypatch.setattr(manifold_module, "_taylor", lossy)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CrossCheckWarning)
        code = main(["report", str(path), "--format", "json"])
    err = capsys.readouterr().err
    assert code == 3
    assert "normalform.normal_form" in err and "normalform.invariant_coefficients" in err and "disagree" in err
    assert "certificate failed" in err


# ---------------------------------------------------------------------- property test
FUNCTIONS = {  # each vanishes at 0
    "sin": sp.sin, "tan": sp.tan, "sinh": sp.sinh, "tanh": sp.tanh, "atan": sp.atan, "asin": sp.asin,
    "erf": sp.erf, "expm1": lambda s: sp.exp(s) - 1, "log1p": lambda s: sp.log(1 + s),
    "sqrt": lambda s: sp.sqrt(1 + s) - 1, "recip": lambda s: 1 / (1 + s) - 1, "cosm1": lambda s: sp.cos(s) - 1,
    "coshm1": lambda s: sp.cosh(s) - 1, "pow": lambda s: (1 + s) ** sp.Float(1.5) - 1,
    "acos": lambda s: sp.acos(s) - sp.pi / 2,
}
coef = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False, width=64)


@st.composite
def smooth_models(draw):
    """x' = A x + mu P x + mu b + N(x): A = T (omega J + S) T^-1 has +-i omega at mu = 0, the
    equilibrium (the origin at mu = 0) moves with mu, N is a sum of products of random
    compositions of the supported functions of random linear combinations of the states."""
    n = draw(st.integers(2, 5))
    omega = draw(st.floats(0.5, 2.0))
    J = np.zeros((n, n))
    J[0, 1], J[1, 0] = -omega, omega
    for i in range(2, n):
        J[i, i] = -draw(st.floats(0.5, 3.0))
        for j in range(i + 1, n):
            J[i, j] = draw(coef)
    T = np.eye(n) + 0.3 * np.array(draw(st.lists(coef, min_size=n * n, max_size=n * n))).reshape(n, n)
    if abs(np.linalg.det(T)) < 0.2:
        T = np.eye(n)
    Ti = np.linalg.inv(T)
    A = T @ J @ Ti
    P = T @ np.diag([1.0, 1.0] + [0.0] * (n - 2)) @ Ti
    xs = sp.symbols(f"x0:{n}", real=True)
    mu = sp.Symbol("mu", real=True)

    def argument():
        ks = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=2, unique=True))
        return sp.Float(0.5) * sum(sp.Float(draw(coef)) * xs[k] for k in ks)

    def composition():
        u = FUNCTIONS[draw(st.sampled_from(sorted(FUNCTIONS)))](argument())
        if draw(st.booleans()):
            u = FUNCTIONS[draw(st.sampled_from(sorted(FUNCTIONS)))](sp.Float(0.5) * u)
        return u

    rhs = []
    for i in range(n):
        e = sum(sp.Float(A[i, j]) * xs[j] + mu * sp.Float(P[i, j]) * xs[j] for j in range(n))
        e += mu * sp.Float(draw(coef)) / 2
        for _ in range(draw(st.integers(1, 2))):
            other = composition() if draw(st.booleans()) else xs[draw(st.integers(0, n - 1))]
            e += sp.Float(draw(coef)) * composition() * other
        rhs.append(e)
    m = System.from_equations([x.name for x in xs], rhs, {"mu": 0.0}, name="random_smooth")
    return m, A, omega, P


def known_hopf_point(m, A, omega, P):
    """The Hopf point is mu = 0, x = 0 by construction (no search needed)."""
    n = m.n
    w, V = np.linalg.eig(A)
    j = int(np.argmin(np.abs(w - 1j * omega)))
    q = V[:, j] / np.linalg.norm(V[:, j])
    k = int(np.argmax(np.abs(q)))
    q = q * abs(q[k]) / q[k]
    wl, U = np.linalg.eig(A.T)
    p = U[:, int(np.argmin(np.abs(wl + 1j * omega)))]
    p = p / np.conj(np.vdot(p, q))
    return HopfPoint(system=m, parameter="mu", value=0.0, omega=float(omega), equilibrium=np.zeros(n), eigenvalues=w,
                     jacobian=A, parameter_values={"mu": 0.0}, diagnostics={"resonances": []}, q=q, p=p,
                     eigenvalue_derivative=complex(np.vdot(p, P @ q)))


@settings(max_examples=200, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(smooth_models())
def test_random_smooth_models_agree_with_the_invariant_formulas(model):
    m, A, omega, P = model
    hp = known_hopf_point(m, A, omega, P)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        nf = normal_form(m, 5, hopf=hp)
    # the built-in cross-check is invariant_coefficients(forms="circles") at the same point
    inv = nf.checks["invariant_formulas"]
    l1_inv, l2_inv = inv["c1_invariant"][0] / omega, inv["c2_invariant"][0] / omega
    l1, l2 = nf.lyapunov_value(1), nf.lyapunov_value(2)
    assert abs(l1 - l1_inv) <= 1e-9 * max(1.0, abs(l1_inv)), (l1, l1_inv)
    assert abs(l2 - l2_inv) <= 1e-7 * max(1.0, abs(l2_inv)), (l2, l2_inv)
    assert inv["ok"], inv
    cert = nf.checks["certificate"]
    assert cert["ok"], cert


def test_hopf_point_at_other_parameter_values(flutter_rig):
    """A Hopf point located at non-default values of the other parameters: the expansion, the
    linear data and the certificate all use those values (the certificate caught the mix-up)."""
    hp = hopf_point(flutter_rig, "U", (5.0, 25.0), parameter_values={"k_a": 54.2})
    with warnings.catch_warnings():
        warnings.simplefilter("error", CrossCheckWarning)
        nf = normal_form(flutter_rig, 3, hopf=hp)
    assert nf.checks["certificate"]["ok"] and nf.checks["invariant_formulas"]["ok"]
    ref = normal_form(flutter_rig.with_defaults(k_a=54.2), 3)
    assert nf.lyapunov_value(1) == pytest.approx(ref.lyapunov_value(1), rel=1e-9)


def test_checks_with_symbolic_parameters_at_a_point_located_elsewhere(flutter_rig):
    """The Hopf point was located with k_a3 = 3000 but k_a3 is kept symbolic: every check uses the
    manifold's values (symbolic parameters at their defaults), as the coefficients do."""
    hp = hopf_point(flutter_rig, "U", (5.0, 25.0), parameter_values={"k_a3": 3000.0})
    with warnings.catch_warnings():
        warnings.simplefilter("error", CrossCheckWarning)
        nf = normal_form(flutter_rig, 5, symbolic="k_a3", hopf=hp)
    assert nf.checks["certificate"]["ok"] and nf.checks["invariant_formulas"]["ok"]
