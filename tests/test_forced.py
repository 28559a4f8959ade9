"""Forced Hopf normal form (paper 001 (3.19)-(3.26), corrected) and the PD unfolding (3.13)-(3.14)."""

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from normalform import hopf_point, continue_from_hopf
from normalform.errors import ModelError
from normalform.cbc import ForcedHopf, control_unfolding, controlled_system, forced_hopf_symbolic
from normalform.equilibria import jacobian_at, equilibrium
from reference import FLUTTER_RIG as RIG


# ---------------------------------------------------------------------- symbolic
def test_symbolic_P_trace_det_against_hand_forms():
    s = forced_hopf_symbolic()
    a1, b1, a2, b2, w, eps, R = (s.symbols[k] for k in "a1 b1 a2 b2 w eps R".split())
    d = b1 - w
    # the corrected forms of paper 001 (3.19)-(3.26), typed in by hand (tests/reference/README.md)
    P = (a2**2 + b2**2) * R**6 + 2 * (a1 * a2 + b2 * d) * R**4 + (a1**2 + d**2) * R**2 - eps**2
    det = 3 * (a2**2 + b2**2) * R**4 + 4 * (a1 * a2 + b2 * d) * R**2 + a1**2 + d**2
    assert sp.expand(s.P - P) == 0
    assert sp.expand(s.det - det) == 0
    assert sp.expand(s.trace - 2 * (a1 + 2 * a2 * R**2)) == 0
    assert all(sp.simplify(v) == 0 for v in s.checks.values())
    assert sp.expand(s.det - sp.diff(s.P, R) / (2 * R)) == 0
    # the printed (3.26) differs (typos): R^4 coefficient without a2, and b1 + w
    diff = sp.expand(s.paper_P - s.P)
    assert diff != 0 and sp.expand(diff.subs({a2: 1, w: 0})) == 0


def test_symbolic_jacobian_is_the_real_jacobian_on_a_fixed_point():
    s = forced_hopf_symbolic()
    sy = s.symbols
    vals = {sy["a1"]: 0.3, sy["b1"]: 1.1, sy["a2"]: -0.7, sy["b2"]: 0.4, sy["w"]: 0.9, sy["eps"]: 0.25}
    fh = ForcedHopf(0.3, 1.1, -0.7, 0.4)
    sols = fh.phase_locked(0.9, 0.25)
    assert sols
    for p in sols:
        x, y = p.v.real, p.v.imag
        # fixed point of the symbolic rhs
        F = [float(e.subs(vals).subs({sy["x"]: x, sy["y"]: y})) for e in s.rhs]
        assert np.allclose(F, 0, atol=1e-12)
        J = np.array(s.jacobian.subs(vals).subs({sy["x"]: x, sy["y"]: y}).evalf(), dtype=float)
        # finite differences of the numeric rhs in the rotating frame
        def G(vv):
            z = vv[0] + 1j * vv[1]
            dz = (0.3 + 1j * (1.1 - 0.9)) * z + (-0.7 + 0.4j) * abs(z) ** 2 * z + 0.25
            return np.array([dz.real, dz.imag])
        h = 1e-6
        Jfd = np.column_stack([(G([x + h, y]) - G([x - h, y])) / (2 * h), (G([x, y + h]) - G([x, y - h])) / (2 * h)])
        np.testing.assert_allclose(J, Jfd, atol=1e-7)
        assert np.trace(J) == pytest.approx(p.trace, abs=1e-10)
        assert np.linalg.det(J) == pytest.approx(p.det, abs=1e-10)
        assert fh.P(p.R, 0.9, 0.25) == pytest.approx(0.0, abs=1e-12)


# ---------------------------------------------------------------------- simulation of (3.19)
BISTABLE = ForcedHopf(a1=-0.1, b1=0.0, a2=-0.2, b2=-1.0)


def test_bistable_response_has_two_stable_and_a_saddle():
    sols = BISTABLE.phase_locked(w=-1.0, eps=0.33)
    assert [p.kind for p in sols] == ["stable", "saddle", "stable"]


def _simulate(fh, u0, w, eps, t_end=300.0):
    sol = solve_ivp(fh.rhs, (0, t_end), [u0.real, u0.imag], args=(w, eps), rtol=1e-10, atol=1e-12, dense_output=True)
    z = sol.y[0, -1] + 1j * sol.y[1, -1]
    return z * np.exp(-1j * w * t_end)  # back to the rotating frame


@pytest.mark.parametrize("which", [0, 2])
def test_phase_locked_solutions_match_direct_simulation(which):
    w, eps = -1.0, 0.33
    sols = BISTABLE.phase_locked(w, eps)
    p = sols[which]
    v_end = _simulate(BISTABLE, p.v * 1.03 + 0.01j, w, eps)
    assert abs(v_end - p.v) < 1e-6 * max(1.0, abs(p.v))


def test_saddle_is_left_in_simulation():
    w, eps = -1.0, 0.33
    lo, sad, hi = BISTABLE.phase_locked(w, eps)
    ends = [_simulate(BISTABLE, sad.v * (1 + s * 1e-3), w, eps) for s in (+1, -1)]
    assert all(abs(e - sad.v) > 0.1 * sad.R for e in ends)
    assert {min(range(2), key=lambda k: abs(e - (lo.v, hi.v)[k])) for e in ends} == {0, 1}


def test_trace_condition_alone_fails_in_simulation():
    # det > 0 but tr > 0 (a1 > 0): unstable focus, the response does not lock (torus)
    fh = ForcedHopf(a1=0.05, b1=0.0, a2=-1.0, b2=0.0)
    sols = fh.phase_locked(w=0.5, eps=0.01)
    foc = [p for p in sols if p.det > 0 and p.trace > 0]
    assert foc and not foc[0].stable
    v_end = _simulate(fh, foc[0].v * 1.01, 0.5, 0.01)
    assert abs(v_end - foc[0].v) > 0.5 * foc[0].R


def test_family_and_constant_frequency():
    fh = ForcedHopf(a1=-0.1, b1=1.0, a2=-1.0, b2=0.0)
    ws = np.linspace(0.0, 2.0, 201)
    fam = fh.family(0.05, ws)
    assert fam.R.size > 0
    for R, w in zip(fam.R, fam.w):
        assert abs(fh.P(R, w, 0.05)) < 1e-12 and fh.trace(R) < 0 and fh.det(R, w) > 0
    assert fam.spread == pytest.approx(2.0)  # every frequency locks at small damping+forcing here
    test = fh.constant_frequency([0.05, 0.1], ws, tol=0.1)
    assert not test.passed
    with pytest.raises(ValueError):
        fh.phase_locked(1.0, 0.0)


# ---------------------------------------------------------------------- unfolding on the flutter rig
@pytest.fixture(scope="module")
def unfolding(flutter_rig):
    return control_unfolding(flutter_rig)


def test_unfolding_matches_independent_numbers(unfolding, flutter_rig):
    cu = unfolding
    assert cu.value == pytest.approx(RIG["flutter_speed"], abs=1e-4) and cu.omega == pytest.approx(RIG["flutter_omega"], abs=1e-4)
    # d lambda/dU, independently recomputed (tests/reference/flutter_rig.json)
    assert cu.lam["U"] == pytest.approx(RIG["eigenvalue_derivative"], abs=2e-5)
    # l1 = Re c1 / omega from the independently recomputed formula
    l1 = RIG["l1_k_a3"] * RIG["k_a3"] + RIG["l1_k_a2_squared"] * RIG["k_a2"] ** 2
    assert cu.c1.real / cu.omega == pytest.approx(l1, rel=1e-4)
    assert cu.c1_spread < 1e-9 * abs(cu.c1)  # same c1 from the three unfolding directions
    # gain derivatives against finite differences of the controlled Jacobian's eigenvalue
    ctrl = cu.system
    for g in ("K_p", "K_d"):
        lam = []
        for s in (+1e-3, -1e-3):
            vals = {"U": cu.value, g: s}
            x0 = equilibrium(ctrl, vals)
            ev = np.linalg.eigvals(jacobian_at(ctrl, x0, vals))
            lam.append(ev[np.argmin(np.abs(ev - 1j * cu.omega))])
        fd = (lam[0] - lam[1]) / 2e-3
        assert cu.lam[g] == pytest.approx(fd, abs=1e-7)


def test_unfolding_lco_and_floquet_against_continuation(unfolding, flutter_rig):
    br = continue_from_hopf(flutter_rig, window=(14.0, 18.5), values=[17.5])
    uz = [p for p in br.special("UZ") if not br.stable[p.index]][0]
    i = uz.index
    gamma = np.log(np.abs(br.multipliers[i]).max()) / br.periods[i]
    r = unfolding.stabilizability(17.5, 0.0, 0.0)
    assert r.floquet_exponent == pytest.approx(gamma, rel=0.1)  # cubic normal form, 0.45 m/s from U_f
    j = br.state_names.index("h")
    assert unfolding.lco_amplitude(17.5) == pytest.approx(br.amplitudes[i, j], rel=0.02)
    assert unfolding.lco_frequency(17.5) == pytest.approx(2 * np.pi / br.periods[i], rel=2e-3)
    assert not r.phase_locked_stable  # no control: the LCO is unstable


def test_stabilizability_conditions(unfolding):
    cu = unfolding
    kd_pl = cu.critical_gain(16.4, "kd")
    kd_fx = cu.critical_gain(16.4, "kd", mode="fixed")
    assert kd_pl == pytest.approx(2 * kd_fx)  # phase-locked needs twice the damping of the trace condition
    assert cu.stabilizability(16.4, 0, 1.01 * kd_pl).phase_locked_stable
    assert not cu.stabilizability(16.4, 0, 0.99 * kd_pl).phase_locked_stable
    r = cu.stabilizability(16.4, 0, 0.75 * kd_pl)
    assert not r.phase_locked_stable and r.fixed_trace < 0
    # the det condition evaluated independently from the forced normal form of the controlled system
    fh = cu.forced(16.4, 0, 0.75 * kd_pl)
    R = np.sqrt(r.R2)
    w = cu.lco_frequency(16.4)
    assert fh.det(R, w) == pytest.approx(r.fixed_det, rel=1e-9)
    assert fh.trace(R) == pytest.approx(r.fixed_trace, rel=1e-9)
    grid = cu.stabilizing_region(16.4, [-100.0, 0.0, 100.0], [0.0, 30.0])
    assert grid.shape == (2, 3) and grid[1, 1] and not grid[0, 1]


def test_controlled_system_errors(flutter_rig):
    with pytest.raises(ModelError):
        controlled_system(flutter_rig, "nope")
    with pytest.raises(ModelError):
        controlled_system(flutter_rig, "h", gains=("U", "K_d"))
    c = controlled_system(flutter_rig, "h", input="acceleration")
    hp = hopf_point(c)
    assert hp.value == pytest.approx(RIG["flutter_speed"], abs=1e-4)
