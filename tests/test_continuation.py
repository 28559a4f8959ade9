"""Periodic-orbit continuation from Hopf points.

Expected values come from closed forms (the Hopf normal form, decoupled oscillators),
long simulations with scipy's solve_ivp (rtol <= 1e-11), variational integration for
Floquet multipliers, Liouville's formula, Kuznetsov's first Lyapunov coefficient computed
here with numpy, and the flutter-rig reference values of tests/reference/flutter_rig.json
(independent recomputation, each with its source).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import normalform as nf
from normalform import System
from normalform.continuation import (
    BranchLeftBracketError,
    ContinuationError,
    MaxStepsError,
    continue_from_hopf,
)
from normalform.errors import ConvergenceError, NotAHopfPointError
from normalform.model import system_kernels
from normalform.equilibria import hopf_point, hopf_points
from normalform.equilibria._hopf_point import parameter_vector
from reference import FLUTTER_RIG as RIG

MODELS = Path(__file__).resolve().parent.parent / "models"


# ---------------------------------------------------------------------- helpers
def rhs(system, values):
    k = system_kernels(system)
    pv = parameter_vector(system, values)
    return lambda t, x: k.f(x, pv)


def simulate_cycle(system, values, x0, period_guess, *, state=0, transient_periods=150, rtol=1e-12):
    """Period and half peak-to-peak amplitude of ``state`` on the attracting cycle, by simulation."""
    f = rhs(system, values)
    sol = solve_ivp(f, (0, transient_periods * period_guess), x0, method="DOP853", rtol=rtol, atol=1e-12)
    xs = sol.y[:, -1]

    def dstate(t, x):
        return f(t, x)[state]

    dmax = lambda t, x: dstate(t, x)  # noqa: E731
    dmax.direction = -1
    dmin = lambda t, x: dstate(t, x)  # noqa: E731
    dmin.direction = 1
    sol = solve_ivp(f, (0, 6 * period_guess), xs, method="DOP853", rtol=rtol, atol=1e-13, events=(dmax, dmin))
    tmax, ymax = sol.t_events[0], sol.y_events[0]
    ymin = sol.y_events[1]
    return float(np.diff(tmax)[-1]), float((ymax[-1][state] - ymin[-1][state]) / 2)


def variational_multipliers(system, values, x0, period):
    """Floquet multipliers by integrating x' = f, Phi' = f_x Phi over one period."""
    k = system_kernels(system)
    pv = parameter_vector(system, values)
    n = system.n

    def g(t, y):
        x = y[:n]
        Phi = y[n:].reshape(n, n)
        return np.concatenate([k.f(x, pv), (k.jacobian(x, pv) @ Phi).ravel()])

    y0 = np.concatenate([x0, np.eye(n).ravel()])
    sol = solve_ivp(g, (0, period), y0, method="DOP853", rtol=1e-12, atol=1e-13)
    M = sol.y[n:, -1].reshape(n, n)
    m = np.linalg.eigvals(M)
    return m[np.argsort(-np.abs(m))]


def first_lyapunov(hp):
    """Re c1 by Kuznetsov's formula (Elements of Applied Bifurcation Theory, 3rd ed., (3.20)) from numeric
    multilinear forms."""
    # An independent copy of the formula, written here on purpose as the test's oracle (the package's
    # one copy is normalform/forms/_kuznetsov.py); do not replace it by a call into the package.
    s = hp.system
    k = system_kernels(s)
    pv = parameter_vector(s, hp.parameter_values)
    x0 = np.asarray(hp.equilibrium, float)
    A = k.jacobian(x0, pv)
    q, p, om = hp.q, hp.p, hp.omega
    B = lambda u, v: k.derivative(2).contract([u, v], x0, pv)  # noqa: E731
    C = lambda u, v, w: k.derivative(3).contract([u, v, w], x0, pv)  # noqa: E731
    n = s.n
    h20 = np.linalg.solve(2j * om * np.eye(n) - A, B(q, q))
    h11 = -np.linalg.solve(A, B(q, q.conj()))
    c1 = np.vdot(p, C(q, q, q.conj()) + B(q.conj(), h20) + 2 * B(q, h11)) / 2
    return c1


def nonsmooth_end_model():
    # r' = r (mu - r^2 + sqrt(2 - r^2) - sqrt 2): the RHS is undefined for r^2 > 2, so the
    # branch mu = r^2 + sqrt 2 - sqrt(2 - r^2) ends at mu = 2 + sqrt 2 with a vertical tangent.
    g = "(sqrt(2 - x**2 - y**2) - sqrt(2) - (x**2 + y**2))"
    return System.from_equations(["x", "y"], [f"mu*x - y + x*{g}", f"x + mu*y + y*{g}"], {"mu": 0.0},
                                 name="ends", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})


@pytest.fixture(scope="module")
def hopf_nf():
    return System.from_equations(
        ["x", "y"], ["mu*x - y - x*(x**2 + y**2)", "x + mu*y - y*(x**2 + y**2)"], {"mu": 0.0},
        name="hopf_normal_form", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})


@pytest.fixture(scope="module")
def vdp():
    return nf.load_model(MODELS / "van_der_pol.toml")


@pytest.fixture(scope="module")
def flutter():
    return nf.load_model(MODELS / "flutter_rig.py")


@pytest.fixture(scope="module")
def flutter_branch(flutter):
    hp = hopf_point(flutter)
    near = [hp.value - d for d in (0.4, 0.2, 0.1, 0.05)]
    return continue_from_hopf(flutter, hp, window=(14.0, 20.0), values=[16.4, 15.0, *near])


# ---------------------------------------------------------------------- closed forms
def test_hopf_normal_form_radius_and_period(hopf_nf):
    b = continue_from_hopf(hopf_nf, to=1.0, values=[0.01, 0.25])
    assert b.status == "complete"
    assert b.values[0] == pytest.approx(0.0, abs=1e-12) and b.special_points[0].kind == "HB"
    assert b.values[-1] == pytest.approx(1.0, abs=1e-12)
    m = b.values >= 0.01
    assert m.sum() >= 10
    r = np.sqrt(b.values[m])
    np.testing.assert_allclose(b.amplitudes[m, 0], r, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.amplitudes[m, 1], r, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.harmonics[m, 0], r, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.periods[m], 2 * np.pi, rtol=0, atol=1e-9)
    # UZ points land on the requested values
    assert [round(s.value, 12) for s in b.special("UZ")] == [0.01, 0.25]
    # multipliers: 1 and exp(-2 mu 2 pi) (linearisation of r' = r (mu - r^2) at r^2 = mu)
    mult = b.multipliers[m]
    np.testing.assert_allclose(np.abs(mult[:, 0]), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.abs(mult[:, 1]), np.exp(-4 * np.pi * b.values[m]), rtol=1e-7)
    assert b.stable[m].all()
    assert np.all(b.diagnostics["residual"] < 1e-9)


def test_neimark_sacker_of_decoupled_oscillators():
    # Cycle of oscillator 1 (r = sqrt(mu), T = 2 pi); oscillator 2 at rest has multipliers
    # exp((mu - 1/2) 2 pi +- i sqrt(2) 2 pi): a Neimark-Sacker point at exactly mu = 1/2.
    s = System.from_equations(
        ["x1", "y1", "x2", "y2"],
        ["mu*x1 - y1 - x1*(x1**2+y1**2)", "x1 + mu*y1 - y1*(x1**2+y1**2)",
         "(mu-1/2)*x2 - w2*y2 - x2*(x2**2+y2**2)", "w2*x2 + (mu-1/2)*y2 - y2*(x2**2+y2**2)"],
        {"mu": 0, "w2": "sqrt(2)"}, name="two_oscillators")
    b = continue_from_hopf(s, hopf_points(s, "mu", (-0.2, 0.2))[0], to=1.0)
    ns = b.special("NS")
    assert len(ns) == 1 and not b.special("PD") and not b.special("LP")
    assert ns[0].value == pytest.approx(0.5, abs=1e-8)
    pair = ns[0].multipliers[np.abs(ns[0].multipliers.imag) > 1e-3]
    np.testing.assert_allclose(pair, np.exp(2j * np.pi * np.sqrt(2) * np.array([1, -1])), atol=1e-7)
    i = ns[0].index
    assert b.stable[i - 1] and not b.stable[i + 1]


def test_period_doubling_of_rossler_checked_by_variational_integration():
    s = System.from_equations(["x", "y", "z"], ["-y - z", "x + a*y", "b + z*(x - c)"],
                              {"a": 0, "b": "1/5", "c": "57/10"}, name="rossler")
    hp = hopf_points(s, "a", (-0.1, 0.1), guess=[0, 0, 0])[0]
    b = continue_from_hopf(s, hp, to=0.2, ds_max=1.0)
    pd = b.special("PD")
    assert len(pd) == 1
    o = b.orbits[pd[0].index]
    m = variational_multipliers(s, {"a": pd[0].value}, o(0.0)[:, 0], pd[0].period)
    assert np.min(np.abs(m + 1)) < 1e-5  # a multiplier -1 at the located point
    i = pd[0].index
    assert b.stable[i - 1] and not b.stable[i + 1]


# ---------------------------------------------------------------------- simulation references
@pytest.mark.parametrize("model, par, to, values", [
    ("van_der_pol.toml", "mu", 1.0, (0.1, 0.5, 1.0)),
    ("brusselator.toml", "B", 3.0, (2.1, 2.5, 3.0)),
])
def test_stable_cycles_match_long_simulation(model, par, to, values):
    s = nf.load_model(MODELS / model)
    b = continue_from_hopf(s, to=to, values=values)
    uz = b.special("UZ")
    assert [round(p.value, 10) for p in uz] == list(values)
    for p in uz:
        i = p.index
        assert b.stable[i]
        x0 = b.orbits[i](0.0)[:, 0] * 1.01  # start off the computed orbit
        T, A = simulate_cycle(s, {par: p.value}, x0, p.period)
        assert p.period == pytest.approx(T, abs=1e-6)
        assert b.amplitudes[i, 0] == pytest.approx(A, abs=1e-6)
        # Liouville: the non-trivial multiplier of a planar cycle is exp(int div f dt)
        o = b.orbits[i]
        t = np.linspace(0, p.period, 4001)
        k = system_kernels(s)
        pv = parameter_vector(s, {par: p.value})
        J = np.array([k.jacobian(xx, pv) for xx in o(t).T])
        div = J[:, 0, 0] + J[:, 1, 1]
        from scipy.integrate import simpson

        m2 = math.exp(simpson(div, x=t))
        assert abs(b.multipliers[i, 1]) == pytest.approx(m2, rel=1e-5)


def test_brusselator_near_hopf_period_slope():
    # closed form (tests/reference/README.md): (T/T0 - 1)/(B - Bc) -> (4A^4 - 7A^2 + 4)/(6A^2(A^2+2)) = 1/18 at A = 1
    s = nf.load_model(MODELS / "brusselator.toml")
    b = continue_from_hopf(s, to=2.01, values=[2.001, 2.004])
    slopes = [(p.period / (2 * np.pi) - 1) / (p.value - 2.0) for p in b.special("UZ")]
    errs = [abs(sl - 1 / 18) for sl in slopes]
    assert errs[0] < errs[1] and errs[0] < 2e-3


# ---------------------------------------------------------------------- mesh refinement
@pytest.mark.parametrize("ncol", [2, 3])
def test_collocation_period_superconverges_at_order_2m(vdp, ncol):
    mu = 1.0
    f = rhs(vdp, {"mu": mu})
    ev = lambda t, x: x[0]  # noqa: E731
    ev.direction = 1
    sol = solve_ivp(f, (0, 200), [2.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-13, events=ev)
    T_ref = np.diff(sol.t_events[0])[-1]
    errs = []
    for ntst in (32, 64, 128):
        b = continue_from_hopf(vdp, to=mu, ntst=ntst, ncol=ncol, adapt=0)
        errs.append(abs(b.periods[-1] - T_ref))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert abs(orders[-1] - 2 * ncol) < 0.25, (errs, orders)
    assert orders[0] > 2 * ncol - 0.5


def test_mesh_adaptation_does_not_hurt_and_reports_error(vdp):
    b_u = continue_from_hopf(vdp, to=2.0, ntst=16, ncol=3, adapt=0)
    b_a = continue_from_hopf(vdp, to=2.0, ntst=16, ncol=3, adapt=1)
    b_f = continue_from_hopf(vdp, to=2.0, ntst=160, ncol=4, adapt=0)
    T = b_f.periods[-1]
    assert abs(b_a.periods[-1] - T) < abs(b_u.periods[-1] - T)
    assert np.all(np.isfinite(b_a.diagnostics["mesh_error"]))
    assert b_a.diagnostics["mesh_error"][-1] < b_u.diagnostics["mesh_error"][-1]


# ---------------------------------------------------------------------- flutter rig
def test_flutter_fold_and_branches(flutter_branch):
    b = flutter_branch
    assert b.status == "complete" and b.values[-1] == pytest.approx(20.0)
    folds = b.folds
    assert len(folds) == 1
    lp = folds[0]
    assert lp.value == pytest.approx(RIG["fold_speed"], abs=0.05)
    assert lp.amplitude["h"] == pytest.approx(RIG["fold_heave"], abs=3e-4)
    uz = [p for p in b.special("UZ") if abs(p.value - 16.4) < 1e-9]
    assert len(uz) == 2
    lower, upper = sorted(uz, key=lambda p: p.amplitude["h"])
    assert upper.amplitude["h"] == pytest.approx(RIG["stable_heave_at_16_4"], abs=2e-4)
    assert upper.amplitude["alpha"] == pytest.approx(RIG["stable_pitch_at_16_4"], abs=0.001)
    assert 1 / upper.period == pytest.approx(RIG["stable_frequency_at_16_4"], abs=0.01)
    assert lower.amplitude["h"] == pytest.approx(RIG["unstable_heave_at_16_4"], abs=3e-4)
    assert not b.stable[lower.index] and b.stable[upper.index]
    # unstable from U_f to the fold (one multiplier > 1), stable after
    i = lp.index
    assert np.all(b.n_unstable[1:i - 1] == 1)
    assert np.all(b.stable[i + 1:])
    assert b.diagnostics["trivial_multiplier_error"].max() < 1e-5


def test_flutter_stable_branch_matches_simulation(flutter, flutter_branch):
    b = flutter_branch
    for p in b.special("UZ"):
        i = p.index
        if not b.stable[i]:
            continue
        x0 = b.orbits[i](0.0)[:, 0] * 1.05
        T, A = simulate_cycle(flutter, {"U": p.value}, x0, p.period, state=0, transient_periods=100, rtol=1e-11)
        assert b.amplitudes[i, 0] == pytest.approx(A, rel=5e-3)
        assert b.amplitudes[i, 0] == pytest.approx(A, rel=1e-5)  # in fact far better
        assert p.period == pytest.approx(T, rel=1e-6)


def test_flutter_multipliers_match_variational_integration(flutter, flutter_branch):
    b = flutter_branch
    for p in b.special("UZ"):
        if abs(p.value - 16.4) > 1e-9:
            continue
        o = b.orbits[p.index]
        m_ref = variational_multipliers(flutter, {"U": p.value}, o(0.0)[:, 0], p.period)
        m = b.multipliers[p.index]
        np.testing.assert_allclose(np.sort(np.abs(m))[-3:], np.sort(np.abs(m_ref))[-3:], atol=1e-6)


def test_flutter_near_hopf_agrees_with_normal_form(flutter, flutter_branch):
    b = flutter_branch
    hp = b.hopf
    c1 = first_lyapunov(hp)
    l1 = c1.real / hp.omega
    # cross-check with the independently recomputed l1 = -4.5501e-5 k_a3 + 8.4150e-7 k_a2^2 (tests/reference)
    assert l1 == pytest.approx(RIG["l1_k_a3"] * RIG["k_a3"] + RIG["l1_k_a2_squared"] * RIG["k_a2"] ** 2, rel=1e-3)
    assert l1 > 0  # subcritical
    dl = hp.eigenvalue_derivative.real
    errs = []
    for p in sorted(b.special("UZ"), key=lambda p: -p.value):
        if p.value < hp.value - 0.45 or b.stable[p.index]:
            continue
        mu = p.value - hp.value
        pred = np.sqrt(4 * np.abs(hp.q) ** 2 * dl * mu / (-c1.real))
        errs.append(np.max(np.abs(b.harmonics[p.index] / pred - 1)))
    assert len(errs) == 4
    assert errs[0] < 0.01
    assert all(e1 < e2 for e1, e2 in zip(errs, errs[1:]))  # shrinking as U -> U_f
    # the error is O(U_f - U): halving the distance roughly halves it
    assert 0.35 < errs[0] / errs[1] < 0.65


def test_flutter_respects_other_parameters(flutter):
    # with the printed (5.15) stiffnesses the rig folds at 12.54 m/s with LCOs of about 2 mm (tests/reference)
    b = continue_from_hopf(flutter, parameter_values={"k_a2": RIG["printed_k_a2"], "k_a3": RIG["printed_k_a3"]},
                           max_steps=60)
    assert b.status == "max_steps"
    assert b.folds and b.folds[0].value == pytest.approx(RIG["fold_speed_printed_stiffness"], abs=0.05)
    assert b.folds[0].amplitude["h"] * 1e3 < 3.0


# ---------------------------------------------------------------------- start and hooks
def test_initial_guess_hook(hopf_nf):
    calls = []

    def guess(tau):
        calls.append(tau.size)
        r = 0.2
        return np.vstack([r * np.cos(2 * np.pi * tau), r * np.sin(2 * np.pi * tau)]), 2 * np.pi, 0.04

    b = continue_from_hopf(hopf_nf, initial_guess=guess, to=0.2)
    assert calls and b.amplitudes[1, 0] == pytest.approx(0.2, abs=1e-9) and b.values[1] == pytest.approx(0.04)
    tau = np.linspace(0, 1, 50, endpoint=False)
    # a tuple (tau, X, period, value), interpolated linearly and periodically onto the mesh
    b2 = continue_from_hopf(hopf_nf, initial_guess=(tau, 0.3 * np.vstack([np.cos(2 * np.pi * tau),
                                                                          np.sin(2 * np.pi * tau)]), 2 * np.pi, 0.09),
                            to=0.2)
    assert b2.amplitudes[1, 0] == pytest.approx(0.3, abs=2e-3)
    m = b2.values > 0.01
    np.testing.assert_allclose(b2.amplitudes[m, 0], np.sqrt(b2.values[m]), atol=1e-9)


def test_start_given_as_value_is_refined(vdp):
    b = continue_from_hopf(vdp, 1e-5, to=0.1)
    assert b.values[0] == pytest.approx(0.0, abs=1e-12)


# ---------------------------------------------------------------------- bad input
def test_not_a_hopf_point(vdp):
    with pytest.raises(NotAHopfPointError, match="not a Hopf point"):
        continue_from_hopf(vdp, 0.5, to=1.0)
    lor = nf.load_model(MODELS / "lorenz.toml")
    with pytest.raises(NotAHopfPointError):
        continue_from_hopf(lor, 15.0, to=30.0)


def test_newton_failure_keeps_branch():
    s = nonsmooth_end_model()
    with pytest.raises(ContinuationError, match="smallest step") as exc:
        continue_from_hopf(s, to=5.0)
    assert isinstance(exc.value, ConvergenceError)
    b = exc.value.branch
    assert b.status == "newton_failed" and len(b) > 10
    # the computed part is correct: mu = r^2 + sqrt 2 - sqrt(2 - r^2), ending at 2 + sqrt 2
    r2 = b.amplitudes[1:, 0] ** 2
    # (written without the ill-conditioned sqrt(2 - r^2) near the end; within 1e-4 of the end
    # the vector field is nearly singular (sqrt(2 - r^2)): allow the larger collocation error there)
    lhs = (b.values[1:] - r2 - np.sqrt(2)) ** 2
    far = 2 - r2 > 1e-4
    assert far.sum() > 10
    np.testing.assert_allclose(lhs[far], (2 - r2)[far], atol=1e-9)
    np.testing.assert_allclose(lhs, 2 - r2, atol=1e-8)
    assert np.all(b.values[1:] - r2 - np.sqrt(2) <= 1e-9)
    assert b.values.max() == pytest.approx(2 + np.sqrt(2), abs=1e-3)


def test_leaving_the_bracket_keeps_branch(vdp):
    with pytest.raises(BranchLeftBracketError, match="left the bracket") as exc:
        continue_from_hopf(vdp, bracket=(-0.5, 0.5), max_steps=200)
    b = exc.value.branch
    assert b.status == "left_bracket"
    assert b.special_points[-1].kind == "EP" and b.values[-1] == pytest.approx(0.5, abs=1e-9)
    assert b.values.max() <= 0.5 + 1e-9 and len(b) > 3


def test_step_budget(vdp):
    with pytest.raises(MaxStepsError) as exc:
        continue_from_hopf(vdp, to=5.0, max_steps=4)
    # max_steps counts the orbits after the Hopf point
    assert exc.value.branch.status == "max_steps" and len(exc.value.branch) == 5
    b = continue_from_hopf(vdp, max_steps=4)
    assert b.status == "max_steps"


def test_bad_settings(vdp):
    from normalform.errors import ModelError

    with pytest.raises(ModelError):
        continue_from_hopf(vdp, to=1.0, ntst=1)
    with pytest.raises(TypeError, match="unknown continuation option"):
        continue_from_hopf(vdp, to=1.0, nstt=10)
    with pytest.raises(ModelError, match="outside the bracket"):
        continue_from_hopf(vdp, to=1.0, bracket=(-0.5, 0.5))


# ---------------------------------------------------------------------- output
def test_export_and_plot(tmp_path, flutter_branch):
    b = flutter_branch
    p = b.to_csv(tmp_path / "branch.csv")
    import csv

    rows = list(csv.DictReader(p.open()))
    assert len(rows) == len(b)
    assert "amp_h" in rows[0] and "harm_alpha" in rows[0] and "period" in rows[0]
    assert {r["label"] for r in rows} >= {"HB", "LP", "EP"}
    lp_row = [r for r in rows if r["label"] == "LP"][0]
    assert float(lp_row["U"]) == pytest.approx(b.folds[0].value)
    doc = json.loads(b.to_json(tmp_path / "branch.json"))
    assert doc["parameter"] == "U" and doc["status"] == "complete"
    assert [s["kind"] for s in doc["special_points"]].count("LP") == 1
    assert json.loads((tmp_path / "branch.json").read_text())["ntst"] == 40
    import matplotlib

    matplotlib.use("Agg")
    fig = b.plot("h", scale=1e3, predictor=lambda u: 0.01 * np.sqrt(np.maximum(b.hopf.value - u, 0)))
    styles = {ln.get_linestyle() for ln in fig.axes[0].lines}
    assert {"-", "--", ":"} <= styles
    assert "U" in str(b)
    assert "LP" in str(b)


def test_progress_callback(hopf_nf):
    seen = []
    b = continue_from_hopf(hopf_nf, to=0.3, progress=seen.append)
    assert len(seen) == len(b) and seen[0].data["label"] == "HB" and seen[-1].data["label"] == "EP"
    assert [e.done for e in seen] == list(range(len(b))) and {e.task for e in seen} == {"continue"}
