"""Tests of normalform.identify (paper 001, Section 5) on synthetic and on the rig's real data."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla

from normalform import datasets, hopf_point
from normalform.errors import DataError
from normalform.identify import (ContinuationForward, NormalFormForward, fit_free_decay, fit_lco_amplitudes,
                                 flutter_from_lcos, free_decay_record, lco_measurements, load_free_decay,
                                 load_lco_measurements, authors_parametrisation, paper_parametrisation,
                                 simulate_free_decay, whiteness_test)
from normalform.identify._freedecay import LinearGreyBox, _orbit

DATA = datasets.path("flutter_rig")
W_A = 17.718582566246432  # measured pitch frequency stored with the free decay (parameter_sets.json)
TABLE2 = {"I_a": 0.1724, "c_a": 0.5628, "c_h": 14.5756}
TRUE_INIT = {"h": 0.02, "h_dot": -0.5, "alpha": 0.01, "alpha_dot": -0.8}


# ---------------------------------------------------------------------- bad data
def test_bad_data_errors(tmp_path):
    t = np.arange(2000) * 1e-3
    y = np.column_stack([0.01 * np.cos(14 * t), 0.02 * np.cos(17 * t)])
    yb = y.copy()
    yb[10, 0] = np.nan
    with pytest.raises(DataError, match="NaN"):
        free_decay_record(t, yb)
    with pytest.raises(DataError, match="only 5 samples"):
        free_decay_record(t[:5], y[:5])
    tb = t.copy()
    tb[100:] += 3e-4
    with pytest.raises(DataError, match="non-uniform"):
        free_decay_record(tb, y)
    with pytest.raises(DataError, match="inconsistent sampling"):
        free_decay_record(t, y, Ts=2e-4)
    with pytest.raises(DataError, match="mm or volts"):
        free_decay_record(t, y * 1e3)
    p = tmp_path / "fd.csv"
    p.write_text("t_s,heave_mm,pitch_rad\n" + "\n".join(f"{a},{b},{c}" for a, b, c in zip(t, y[:, 0], y[:, 1])))
    with pytest.raises(DataError, match="in mm"):
        load_free_decay(p)
    with pytest.raises(DataError, match="at least 3"):
        lco_measurements([15.0, 16.0], [0.01, 0.008])
    with pytest.raises(DataError, match="NaN"):
        lco_measurements([15.0, 16.0, 17.0], [0.01, np.nan, 0.008])
    with pytest.raises(DataError, match="mm"):
        lco_measurements([15.0, 16.0, 17.0], [15.8, 11.7, 7.8])


def test_record_too_short_for_fit(flutter_rig):
    rec = simulate_free_decay(flutter_rig, {}, TRUE_INIT, N=400, Ts=1e-3, method="expm")
    with pytest.raises(DataError, match="shorter than two periods"):
        fit_free_decay(flutter_rig, rec, paper_parametrisation(flutter_rig))
    rec = simulate_free_decay(flutter_rig, {}, TRUE_INIT, N=60, Ts=0.05, method="expm")
    with pytest.raises(DataError, match="needs at least 100"):
        fit_free_decay(flutter_rig, rec, paper_parametrisation(flutter_rig))


def test_real_data_sampling_consistent_and_too_few_lcos():
    rec = load_free_decay(DATA / "free_decay_model1.csv")
    assert rec.n == 15001 and rec.Ts == 2e-4 and abs(rec.t[0] - 1.2904) < 1e-9
    meas = load_lco_measurements(DATA / "lco_unstable_model1.csv")
    with pytest.raises(DataError):
        flutter_from_lcos(meas.subset(np.arange(meas.n) < 2))


# ---------------------------------------------------------------------- the grey-box model
def test_orbit_is_the_recursion():
    rng = np.random.default_rng(0)
    A = sla.expm(0.01 * (rng.standard_normal((5, 5)) - 2 * np.eye(5)))
    x = rng.standard_normal(5)
    Z = _orbit(A, x, 103)
    z = x.copy()
    for k in range(103):
        assert np.allclose(Z[k], z, rtol=1e-12, atol=1e-14)
        z = A @ z


def test_sensitivities_match_finite_differences(flutter_rig):
    par = authors_parametrisation(flutter_rig, W_A)
    gb = LinearGreyBox(flutter_rig, par)
    x = np.array([1.18, 0.55, 14.0, 0.02, -0.5, 0.01, -0.8])
    y0 = np.array([0.0, 0.0])
    Y, J = gb.simulate(x, 800, 1e-3, y0, jac=True)
    for j in range(x.size):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        fd = (gb.simulate(xp, 800, 1e-3, y0) - gb.simulate(xm, 800, 1e-3, y0)) / (2 * h)
        assert np.max(np.abs(fd - J[:, :, j])) <= 1e-6 * np.max(np.abs(fd)) + 1e-12
    # B(theta) at U = 0 is the model's Jacobian with I_a = m_w (b r_a)^2, k_a = I_a w_a^2
    I_a = 5.3 * (0.15 * 1.18) ** 2
    from normalform.equilibria import jacobian_at

    Jm = jacobian_at(flutter_rig, np.zeros(6), {"U": 0, "I_a": I_a, "k_a": I_a * W_A**2, "c_a": 0.55, "c_h": 14.0})
    assert np.allclose(gb.B(x[:3]), Jm, rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------- synthetic validation
def _synthetic(model, rng, noise=(5e-4, 1e-3), N=2500, Ts=1e-3, clean=None):
    par = replace(paper_parametrisation(model), initial_state=("h", "h_dot", "alpha", "alpha_dot"))
    w = par.constants["w_a"]
    if clean is None:
        clean = simulate_free_decay(model, dict(TABLE2, k_a=TABLE2["I_a"] * w**2), TRUE_INIT, N=N, Ts=Ts)
    rec = free_decay_record(clean.t, clean.y + rng.standard_normal(clean.y.shape) * np.array(noise), Ts=Ts)
    return par, rec, clean


def _reference_jacobian(model, par, N, Ts):
    """d y / d (I_a, c_a, c_h, x0) at the truth by an independent path: central differences of the
    solve_ivp generator (k_a = I_a w_a^2 moves with I_a) and responses to unit initial states."""
    w = par.constants["w_a"]

    def sim(lin, init):
        return simulate_free_decay(model, dict(lin, k_a=lin["I_a"] * w**2), init, N=N, Ts=Ts).y

    cols = []
    for k, v in TABLE2.items():
        h = 1e-4 * v
        cols.append((sim({**TABLE2, k: v + h}, TRUE_INIT) - sim({**TABLE2, k: v - h}, TRUE_INIT)) / (2 * h))
    cols += [sim(TABLE2, {k: 0.01}) / 0.01 for k in TRUE_INIT]
    return np.stack(cols, axis=-1)


def test_synthetic_free_decay_recovery_and_coverage(flutter_rig):
    import scipy.stats as sst

    noise = np.array([5e-4, 1e-3])
    truth = np.array([TABLE2["I_a"], TABLE2["c_a"], TABLE2["c_h"], *TRUE_INIT.values()])
    rng = np.random.default_rng(7)
    par, rec, clean = _synthetic(flutter_rig, rng, noise=(0.0, 0.0))
    fit = fit_free_decay(flutter_rig, rec, par, start={"I_a": 0.19, "c_a": 0.5, "c_h": 13.0}, sigma=tuple(noise))
    assert np.allclose(fit.estimate, truth, rtol=1e-7, atol=1e-10)  # exact data -> exact recovery
    # exact reference estimator for the same noise draws u: z_ref = G u is exactly N(0, 1) per parameter
    N = clean.n
    Jw = (_reference_jacobian(flutter_rig, par, N, clean.Ts) / noise[None, :, None]).reshape(2 * N, -1)
    cov_ref = np.linalg.inv(Jw.T @ Jw)
    sd_ref = np.sqrt(np.diag(cov_ref))
    G = (cov_ref @ Jw.T) / sd_ref[:, None]
    R = 16
    z, zref, ratio, maha = [], [], [], []
    for _ in range(R):
        u = rng.standard_normal(clean.y.shape)
        rec = free_decay_record(clean.t, clean.y + u * noise, Ts=clean.Ts)
        fit = fit_free_decay(flutter_rig, rec, par, start={"I_a": 0.19, "c_a": 0.5, "c_h": 13.0})
        assert np.allclose(fit.sigma, noise, rtol=0.05)
        d = fit.estimate - truth
        z.append(d / fit.stderr)
        zref.append(G @ u.ravel())
        ratio.append(fit.stderr / sd_ref)
        maha.append(d @ np.linalg.solve(fit.covariance, d))
    z, zref, ratio = np.array(z), np.array(zref), np.array(ratio)
    # replicate by replicate the fit is the exact estimator: no bias, intervals of the right width
    # (an interval 10 % too narrow gives |z - z_ref| = 0.1 |z_ref|, up to ~0.25 here)
    assert np.max(np.abs(z - zref)) < 0.1, np.max(np.abs(z - zref), axis=0)
    assert np.all(np.abs(ratio.mean(axis=0) - 1) < 0.02), ratio.mean(axis=0)  # sigma-hat noise: ~0.4 % per mean
    # statistically: sum of R Mahalanobis distances ~ chi2(7 R); 99.8 % band
    S, dof = float(np.sum(maha)), 7 * R
    lo, hi = sst.chi2.ppf(0.001, dof), sst.chi2.ppf(0.999, dof)
    assert lo < S < hi, (S, lo, hi)
    # the paired criterion rejects intervals 15 % too narrow for these draws (the test can fail)
    assert np.max(np.abs(z / 0.85 - zref)) > 0.1


def test_hopf_delta_method_against_finite_differences(flutter_rig):
    rng = np.random.default_rng(3)
    par, rec, _ = _synthetic(flutter_rig, rng)
    fit = fit_free_decay(flutter_rig, rec, par, start={"I_a": 0.19, "c_a": 0.5, "c_h": 13.0})
    est = fit.hopf()
    for j, name in enumerate(par.free):
        h = 1e-5 * fit.theta[j]
        vals = []
        for s in (1, -1):
            th = fit.theta.copy()
            th[j] += s * h
            mv = fit.greybox.model_values(th)
            hp = hopf_point(flutter_rig.with_defaults(**mv))
            vals.append((hp.value, hp.omega))
        dU = (vals[0][0] - vals[1][0]) / (2 * h)
        dw = (vals[0][1] - vals[1][1]) / (2 * h)
        assert abs(dU - est.gradient["value"][j]) <= 1e-4 * abs(dU) + 1e-8
        assert abs(dw - est.gradient["omega"][j]) <= 1e-4 * abs(dw) + 1e-8


def test_whiteness_detects_colour():
    rng = np.random.default_rng(0)
    e = rng.standard_normal(5000)
    assert whiteness_test(e, 30).p_value > 0.001
    assert not whiteness_test(np.convolve(e, np.ones(5), "same"), 30).white


# ---------------------------------------------------------------------- real free decay
def test_real_free_decay_against_table2_and_cbc(flutter_rig):
    rec = load_free_decay(DATA / "free_decay_model1.csv")
    fit = fit_free_decay(flutter_rig, rec, authors_parametrisation(flutter_rig, W_A))
    mv = fit.model_values
    # the residual is strongly coloured (amplitude-dependent stiffness/friction of the rig): the white-noise
    # intervals are too narrow, and Table 2 is judged against the coloured-noise (Newey-West) intervals
    assert not fit.whiteness[0].white and not fit.whiteness[1].white
    gb = fit.greybox
    r_a = fit.value("r_a")
    I_sd = 2 * mv["I_a"] * fit.std("r_a", "hac") / r_a
    assert abs(mv["I_a"] - TABLE2["I_a"]) < 2 * I_sd and abs(mv["I_a"] / TABLE2["I_a"] - 1) < 0.08
    assert abs(fit.value("c_a") - TABLE2["c_a"]) < 2 * fit.std("c_a", "hac")
    assert abs(fit.value("c_h") - TABLE2["c_h"]) < 2 * fit.std("c_h", "hac")
    assert abs(fit.value("c_a") / TABLE2["c_a"] - 1) < 0.03 and abs(fit.value("c_h") / TABLE2["c_h"] - 1) < 0.05
    assert min(fit.fit_percent) > 70
    hp = fit.hopf()
    fl = flutter_from_lcos(load_lco_measurements(DATA / "lco_unstable_model1.csv"))
    cmp = fl.compare(hp.value, hp.value_std_hac, hp.frequency_hz, hp.frequency_std_hz)
    assert abs(cmp["speed_z"]) < 2  # identified model's flutter speed agrees with CBC's within 2 sigma
    assert 17.0 < hp.value < 18.0 and abs(hp.frequency_hz - 2.46) < 0.03
    assert gb.par.name.startswith("authors")


# ---------------------------------------------------------------------- flutter from LCOs (Fig. 8)
def test_flutter_from_lcos_exact_line():
    U = np.array([14.0, 15.0, 16.0, 17.0])
    A = np.sqrt(2e-4 * (18.0 - U))
    f = 2.5 - 0.04 * (U - 18.0)
    est = flutter_from_lcos(lco_measurements(U, A, f))
    assert abs(est.speed - 18.0) < 1e-10 and abs(est.frequency_hz - 2.5) < 1e-10 and est.speed_std < 1e-8


def test_flutter_from_real_lcos_matches_published():
    meas = load_lco_measurements(DATA / "lco_unstable_model1.csv")
    est = flutter_from_lcos(meas)
    assert abs(est.speed - 17.8923) < 1e-4  # README: 5 records; paper 17.89 m/s
    est4 = flutter_from_lcos(meas.subset(meas.wind_speed != 15.8))
    assert abs(est4.speed - 17.9286) < 1e-4  # README: the four records of the Model1 folder
    assert abs(est.frequency_hz - 2.51) < 0.02  # paper: 2.51 Hz
    lo, hi = est.interval("speed")
    assert lo < 17.96 < hi


# ---------------------------------------------------------------------- nonlinear fit
@pytest.fixture(scope="module")
def nf3(flutter_rig):
    return NormalFormForward(flutter_rig, 3)


def test_order3_kernel_is_the_closed_form_and_fit_is_linear_ls(flutter_rig, nf3):
    """At order 3, A_h = 2 |q_h| sqrt(Re lambda' (U_f - U) / (l1 omega)) (Kuznetsov, <q,q> = 1)."""
    hp = hopf_point(flutter_rig)
    U = np.array([14.9, 15.7, 15.8, 16.5, 17.2])
    g = 2 * abs(hp.q[0]) * np.sqrt(hp.eigenvalue_derivative.real * (hp.value - U) / hp.omega)
    l1 = 8.41498836514642e-7 * 750.67**2 - 4.5500633998122e-5 * 5007.38
    assert np.allclose(nf3(U, 750.67, 5007.38), g / math.sqrt(l1), rtol=1e-9)
    A = np.array([0.0158303, 0.0117333, 0.0109308, 0.0108905, 0.00780062])
    fit = fit_lco_amplitudes(flutter_rig, lco_measurements(U, A), nf3, k2_reference=750.67)
    s = float(g @ A / (g @ g))  # A = g s, s = l1^-1/2: linear least squares
    assert abs(fit.l1 - s**-2) < 1e-7 * s**-2
    assert not fit.identifiable and np.all(np.isinf(fit.stderr))
    r = A - g * s
    sd_s = math.sqrt(r @ r / 4 / (g @ g))
    assert abs(fit.l1_std - 2 * s**-3 * sd_s) < 1e-3 * fit.l1_std


def test_real_lcos_normal_form_fit(flutter_rig, nf3):
    meas = load_lco_measurements(DATA / "lco_unstable_model1.csv")
    fit_lco_amplitudes(flutter_rig, meas, nf3)  # warm-up
    t0 = time.perf_counter()
    fit = fit_lco_amplitudes(flutter_rig, meas, nf3, k2_reference=750.67)
    assert time.perf_counter() - t0 < 0.1
    assert fit.l1 > 0 and not fit.identifiable
    assert fit.contains(750.67, 5007.38)  # the authors' re-identified values lie in the band
    assert not fit.contains(2936.3, 795.3)  # the printed (5.15) does not
    c, lo, hi = fit.band([750.67])
    assert lo[0] < 5007.38 < hi[0] and abs(c[0] - 5007.38) < 0.02 * 5007.38
    fit5 = fit_lco_amplitudes(flutter_rig, meas, "normal_form", order=5)
    assert fit5.identifiable and fit5.l1 > 0 and fit5.correlation > 0.99
    assert fit5.contains(750.67, 5007.38)


def test_simplest_form_order3_equals_classical(flutter_rig, nf3):
    """The simplest normal form (normalform.forms, another engineer's path) gives the same order-3 amplitude."""
    snf = NormalFormForward(flutter_rig, 3, form="simplest")
    U = np.array([14.9, 15.7, 16.5, 17.2])
    for k2, k3 in ((750.67, 5007.38), (300.0, 100.0)):
        assert np.allclose(snf(U, k2, k3), nf3(U, k2, k3), rtol=1e-8)
        assert abs(snf.l1(k2, k3) - nf3.l1(k2, k3)) < 1e-9


def test_continuation_forward_and_fit(flutter_rig, nf3):
    cf = ContinuationForward(flutter_rig, hopf=nf3.hopf, l1_map=nf3._l1)
    U = np.array([15.7, 16.4, 17.2])
    a = cf(U, 750.67, 5007.38)
    assert abs(a[1] - 0.0105) < 0.0002  # tests/reference/flutter_rig.json: unstable LCO about 10.5 mm at 16.4 m/s
    near = np.array([17.8])  # near the Hopf point the order-3 normal form and continuation agree
    assert abs(cf(near, 750.67, 5007.38)[0] / nf3(near, 750.67, 5007.38)[0] - 1) < 0.005
    # noise-free continuation data: the continuation fit recovers both parameters
    meas = lco_measurements(U, a)
    f0 = fit_lco_amplitudes(flutter_rig, meas, nf3, k2_reference=720.0)
    fit = fit_lco_amplitudes(flutter_rig, meas, cf, start={"k_a2": 720.0, "k_a3": float(f0.estimate[1])})
    assert abs(fit.estimate[0] - 750.67) < 0.5 and abs(fit.estimate[1] - 5007.38) < 5


def test_paper_parametrisation_on_another_model_names_the_missing_parameter():
    import normalform as nf
    """A model without the rig's I_a/k_a gets a ParameterError naming it and the way out, not a KeyError."""
    from normalform.errors import ParameterError
    from normalform.identify import paper_parametrisation

    other = nf.System.from_mechanical(["h", "alpha"], M=[[2, 0], [0, "J"]], D=[["c_h", 0], [0, "c_a"]],
                                      K=[["k_h", 0], [0, "k_t"]],
                                      parameters={"J": 0.2, "c_a": 0.5, "c_h": 1.0, "k_h": 30.0, "k_t": 5.0},
                                      ordering="interleaved")
    with pytest.raises(ParameterError, match=r"'k_a'.*free_parametrisation"):
        paper_parametrisation(other)
