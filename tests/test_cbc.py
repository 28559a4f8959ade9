"""Simulated phase-locked CBC on the flutter rig (paper 001 Sec. 3(c), 4) against continuation."""

import numpy as np
import pytest

from normalform import System, continue_from_hopf
from normalform.cbc import CBCRig, CBCSettings, cbc_sweep, measure_xi, switch_off
from normalform.errors import ModelError
from normalform.cbc import control_unfolding

SPEEDS = [15.0, 15.7, 16.4, 17.0, 17.5]  # between the fold (14.68) and U_f (17.954)
GRID = np.arange(0.003, 0.040, 0.004)


@pytest.fixture(scope="module")
def branch(flutter_rig):
    return continue_from_hopf(flutter_rig, window=(14.0, 18.5), values=SPEEDS)


def _reference(branch, U, stable):
    j = branch.state_names.index("h")
    for p in branch.special("UZ"):
        if abs(p.value - U) < 1e-9 and bool(branch.stable[p.index]) == stable:
            i = p.index
            return dict(A=branch.amplitudes[i, j], f=1 / branch.periods[i], i=i,
                        gamma=np.log(np.abs(branch.multipliers[i]).max()) / branch.periods[i])
    raise AssertionError(f"no {'stable' if stable else 'unstable'} orbit at {U}")


@pytest.fixture(scope="module")
def rig(flutter_rig):
    return CBCRig(flutter_rig, "h")


@pytest.fixture(scope="module")
def sweep_clean(rig):
    return cbc_sweep(rig, SPEEDS, GRID, CBCSettings(kp=0.0, kd=60.0), delta=5e-6)


def test_cbc_finds_both_lcos_without_noise(sweep_clean, branch):
    for sw in sweep_clean:
        assert [p.kind for p in sw.points] == ["unstable", "stable"], sw
        for p in sw.points:
            ref = _reference(branch, sw.value, p.kind == "stable")
            assert p.converged and abs(p.xi) < 5e-6
            assert p.A == pytest.approx(ref["A"], rel=0.02), (sw.value, p.kind)
            assert p.amplitude_pp == pytest.approx(ref["A"], rel=0.02)
            assert p.A_hat_zero == pytest.approx(ref["A"], rel=0.01)
            assert p.frequency_hz == pytest.approx(ref["f"], rel=2e-3)
            # noninvasive: the control is ~0 relative to the feedback it would otherwise exert
            assert p.relative_effort < 5e-3, (sw.value, p.kind, p.relative_effort)


def test_cbc_with_measurement_noise(rig, branch):
    noise = 1e-4  # 0.1 mm rms sensor noise on heave (velocity noise 0.1 mm * omega)
    sw = cbc_sweep(rig, [15.0, 16.4, 17.5], GRID, CBCSettings(kp=0.0, kd=60.0, noise=noise, seed=3), delta=1e-5)
    for s in sw:
        kinds = [p.kind for p in s.points]
        assert kinds == ["unstable", "stable"], s
        for p in s.points:
            ref = _reference(branch, s.value, p.kind == "stable")
            assert p.A == pytest.approx(ref["A"], rel=0.02), (s.value, p.kind, p.A, ref["A"])
            assert p.A_hat_zero == pytest.approx(ref["A"], rel=0.02)
            assert p.relative_effort < 0.05


def test_gain_predicted_to_fail_fails(rig, branch, flutter_rig):
    """Kd below the phase-locked threshold (but above the fixed-target trace threshold) loses the LCO."""
    cu = control_unfolding(flutter_rig)
    ref = _reference(branch, 16.4, False)
    kd_crit = cu.critical_gain(16.4, "kd", floquet_exponent=ref["gamma"])
    kd_trace = cu.critical_gain(16.4, "kd", mode="fixed", floquet_exponent=ref["gamma"])
    kd_fail, kd_ok = 0.75 * kd_crit, 2.0 * kd_crit
    assert kd_trace < kd_fail  # the uncorrected (fixed-target trace) reading would call it stabilizing
    assert not cu.stabilizability(16.4, 0, kd_fail, floquet_exponent=ref["gamma"]).phase_locked_stable
    assert cu.stabilizability(16.4, 0, kd_ok, floquet_exponent=ref["gamma"]).phase_locked_stable
    x_lco = branch.orbits[ref["i"]](np.array([0.0]))[:, 0]
    x0 = np.column_stack([x_lco * 1.01, x_lco * 1.01])  # 1% off the LCO
    A = ref["A"]
    out = []
    for kd, col in ((kd_fail, 0), (kd_ok, 1)):
        s = CBCSettings(kp=0.0, kd=kd)
        sim = rig.simulate([16.4], [A], x0[:, col:col + 1], 25.0, s)
        last = sim.z[-1000:, 0]
        out.append(0.5 * (last.max() - last.min()))
    assert abs(out[0] / A - 1) > 0.1, out  # lost: drifted to the equilibrium side or the stable LCO
    assert abs(out[1] / A - 1) < 0.01, out  # held at the unstable LCO


def test_switch_off_figure5(sweep_clean, rig, branch):
    sw = [s for s in sweep_clean if s.value == 16.4][0]
    s = CBCSettings(kp=0.0, kd=60.0)
    st = switch_off(rig, sw.point("stable"), s, t_off=3.0, duration=20.0)
    assert st.outcome == "stays"
    un = switch_off(rig, sw.point("unstable"), s, t_off=3.0, duration=35.0)
    assert un.outcome in ("decays", "grows")
    gamma = _reference(branch, 16.4, False)["gamma"]
    assert un.growth_rate == pytest.approx(gamma, rel=0.15), (un.growth_rate, gamma)


def test_xi_sign_pattern(rig):
    m = measure_xi(rig, [16.4] * 3, [0.005, 0.02, 0.036], CBCSettings(kp=0.0, kd=60.0))
    assert m.converged.all()
    assert m.xi[0] > 0 and m.xi[1] < 0 and m.xi[2] > 0  # between the LCOs the response exceeds the target


def test_bad_input(flutter_rig, rig):
    with pytest.raises(ValueError):
        cbc_sweep(rig, [16.4], [0.01, 0.005], CBCSettings(), delta=1e-5)
    s = System.from_equations(["x", "y"], ["y", "-x + mu*y - x**2*y"], {"mu": 0.1})
    with pytest.raises(ModelError):
        CBCRig(s, "x", input="force", parameter="mu")
    CBCRig(s, "x", input="acceleration", parameter="mu")
    with pytest.raises(ModelError):
        CBCRig(flutter_rig, "nope")


def test_control_unfolding_refuses_another_hopf_point_in_a_gain():
    """The gain-direction Hopf point must be the zero-gain point (negative control: the same point passes)."""
    import dataclasses

    import normalform as nf
    from normalform.cbc._forced import _check_same_point, controlled_system
    from normalform.errors import ModelError

    m = nf.System.from_equations(["x", "v", "w"], ["v", "-x + mu*v + w/2 - x**2*v", "x - w"], {"mu": 0},
                                 name="lagged_vdp", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    ctrl = controlled_system(m, "x", "v", input="acceleration")
    hp = nf.hopf_point(ctrl, "mu", (-0.5, 0.5))
    hk = nf.hopf_point(ctrl, "K_d", (-1.0, 1.0), parameter_values={"mu": hp.value})
    _check_same_point(hp, hk, "K_d")  # the same point, found in K_d at zero gain
    for other in (dataclasses.replace(hk, value=0.3), dataclasses.replace(hk, omega=hk.omega * 1.01)):
        with pytest.raises(ModelError, match="not the zero-gain Hopf point.*narrow gain_bracket"):
            _check_same_point(hp, other, "K_d")
