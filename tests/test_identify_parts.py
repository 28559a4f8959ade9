"""Parts of the end-to-end identification (issue 13): free set, conditioning, data selection, Hopf
bracket, calibration, structures, model files, protected fits, profile likelihood, CLI errors.

Each check compares with an independent reference (an exact rational inverse, a fresh Hopf
search, brute-force profiles, exact refits, the model's own equations) and carries a negative
control that shows the check can fail.  The end-to-end runs are in test_identify_pipeline.py.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize as sopt
import sympy as sp

from normalform import datasets, hopf_point, load_model
from normalform.errors import (DataError, FlutterSpeedMismatchError, HopfNotFoundError, InfeasibleStartError, ModelError,
                               ModelFileError, OptionTypeError, ParameterError)
from normalform.progress import ProgressEvent
from normalform.cli import main
from normalform.identify import (calibrate_flutter, fit_free_decay, fit_lco_branch, flutter_from_lcos,
                                 free_decay_record, free_parametrisation, lco_measurements, load_free_decay,
                                 load_lco_measurements, paper_parametrisation, read_identification,
                                 simulate_free_decay, write_identified_model)
from normalform.identify._branchfit import LCOEvaluation  # internal pieces, from their modules
from normalform.identify._flutter import find_hopf
from normalform.identify._structure import augment_model
from normalform.identify._data import detect_segment
from normalform.identify._freedecay import default_free_parameters
from normalform.identify._structure import nonlinear_parameters
from normalform.identify._lsq import scaled_gauss_newton

ROOT = Path(__file__).resolve().parents[1]
DATA = datasets.path("flutter_rig")
CONFIG2 = ROOT / "tests" / "data" / "flutter_config2"
INIT = {"h": 0.012, "h_dot": -0.2, "alpha": 0.012, "alpha_dot": -0.3}


# ---------------------------------------------------------------------- conditioning
def test_scaled_svd_covariance_is_exact_where_normal_equations_fail():
    """(J^T J)^-1 by the SVD of the column-scaled J against an exact rational inverse; the naive
    inv(J^T J) on the same badly scaled J (columns 1e-7 .. 1e7, as k_h3 next to c_a3) is far off."""
    rng = np.random.default_rng(1)
    A = rng.integers(-9, 10, size=(12, 3)).astype(float)
    A[:, 2] = A[:, 0] + 1e-6 * rng.integers(-9, 10, size=12)  # nearly dependent columns: condition ~1e7 after scaling
    D = np.diag([1e-7, 1.0, 1e7])
    J = A @ D
    import mpmath

    with mpmath.workdps(60):  # the same floats, inverted in 60-digit arithmetic
        Jm = mpmath.matrix(J.tolist())
        ref = np.array((Jm.T * Jm) ** -1, dtype=float).reshape(3, 3)
    gn = scaled_gauss_newton(J)
    rel = np.abs(gn.inverse - ref) / np.abs(ref).max(axis=1, keepdims=True)
    assert rel.max() < 1e-6  # about cond^2 * eps of the scaled problem
    naive = np.linalg.inv(J.T @ J)
    assert (np.abs(naive - ref) / np.abs(ref).max(axis=1, keepdims=True)).max() > 1e3 * rel.max()  # control
    assert 1e6 < gn.condition < 1e9 and gn.rank == 3


# ---------------------------------------------------------------------- linear identification
def test_default_free_set_is_stiffness_and_damping_of_both_dofs(flutter_rig):
    assert default_free_parameters(flutter_rig) == ("k_h", "c_h", "k_a", "c_a")
    par = free_parametrisation(flutter_rig)
    assert par.initial_state == ("h", "h_dot", "alpha", "alpha_dot") and not par.tied
    with pytest.raises(ModelError, match="name the free parameters"):
        default_free_parameters(load_model(ROOT / "models" / "van_der_pol.toml"), outputs=("x",))
    with pytest.raises(ParameterError, match="k_q"):
        free_parametrisation(flutter_rig, ["k_q"])


def _reference_jacobian(model, truth, names, N, Ts):
    """dy/d(theta, x0) at the truth by central differences of the solve_ivp generator (independent)."""
    cols = []
    for n in names:
        h = 1e-5 * truth[n]

        def sim(v):
            return simulate_free_decay(model, {**truth, n: v}, INIT, N=N, Ts=Ts).y

        cols.append((sim(truth[n] + h) - sim(truth[n] - h)) / (2 * h))
    cols += [simulate_free_decay(model, truth, {k: 0.01}, N=N, Ts=Ts).y / 0.01 for k in INIT]
    return np.stack(cols, axis=-1)


def test_changed_spring_found_without_options_exact_reference(flutter_rig):
    """A rig with a 30 % stiffer torsional spring (and other damping): the default free set finds it;
    replicate by replicate its estimate is the exact linearised estimator's (house standard), and with
    the pitch frequency tied at model 1's value (the paper's parametrisation) it is not found."""
    truth = {"k_h": 3400.0, "c_h": 13.0, "k_a": 70.343, "c_a": 0.45}
    N, Ts, noise = 3000, 1e-3, np.array([1e-4, 2e-4])
    clean = simulate_free_decay(flutter_rig, truth, INIT, N=N, Ts=Ts)
    names = ("k_h", "c_h", "k_a", "c_a")
    Jw = (_reference_jacobian(flutter_rig, truth, names, N, Ts) / noise[None, :, None]).reshape(2 * N, -1)
    cov_ref = np.linalg.inv(Jw.T @ Jw)
    G = cov_ref @ Jw.T
    x_true = np.array([*truth.values(), *INIT.values()])
    rng = np.random.default_rng(11)
    for _ in range(3):
        u = rng.standard_normal(clean.y.shape)
        rec = free_decay_record(clean.t, clean.y + u * noise, Ts=Ts)
        fit = fit_free_decay(flutter_rig, rec)  # no options: the default free set
        assert fit.names[:4] == names
        d_ref = G @ u.ravel()  # the exact estimator's error for this draw
        z = (fit.estimate - x_true) / np.sqrt(np.diag(cov_ref))
        z_ref = d_ref / np.sqrt(np.diag(cov_ref))
        assert np.max(np.abs(z - z_ref)) < 0.05, (z, z_ref)
        assert np.all(np.abs(fit.stderr / np.sqrt(np.diag(cov_ref)) - 1) < 0.1)
    assert abs(fit.hopf().value / hopf_point(flutter_rig.with_defaults(**truth), bracket=(5, 40)).value - 1) < 0.002
    # negative control: k_a = I_a w_a^2 with model 1's pitch frequency cannot move the spring
    tied = fit_free_decay(flutter_rig, rec, replace(paper_parametrisation(flutter_rig),
                                                    initial_state=("h", "h_dot", "alpha", "alpha_dot")))
    assert abs(tied.model_values["k_a"] / truth["k_a"] - 1) > 0.1 or abs(tied.hopf().value / 26.1657 - 1) > 0.05


def test_segment_and_zero_reference_from_the_data(tmp_path, flutter_rig):
    """A record held then released, with sensor offsets and no in_id_segment: the release and the
    offsets are found; with the column present, the column wins."""
    Ts = 2e-3
    dec = simulate_free_decay(flutter_rig, {}, {"h": 0.01, "alpha": 0.01}, N=5000, Ts=Ts)
    hold = np.tile(dec.y[:1], (250, 1))
    y = np.vstack([hold, dec.y]) + np.array([0.002, -0.003])
    t = Ts * np.arange(1, y.shape[0] + 1)
    p = tmp_path / "fd.csv"
    np.savetxt(p, np.column_stack([t, y]), delimiter=",", header="t_s,heave_m,pitch_rad", comments="", fmt="%.9g")
    rec = load_free_decay(p, segment="auto")
    sel = rec.selection
    assert sel["segment"] == "detected" and abs(sel["release"] - t[0]) <= 0.5 + Ts  # held from t0 to 0.5 s
    assert abs(rec.t[0] - (sel["release"] + 1.0)) < Ts and abs(rec.t[-1] - rec.t[0] - 3.0) < 2 * Ts
    z = sel["zero_reference"]["value"]
    assert abs(z["h"] - 0.002) < 6e-5 and abs(z["alpha"] + 0.003) < 6e-5  # 2 %: what is left of the decay
    assert "last" in sel["zero_reference"]["method"]
    i0, i1, t_rel = detect_segment(t, y - np.array([0.002, -0.003]), skip=0.5, duration=None)
    assert i1 == t.size and abs(t[i0] - t_rel - 0.5) < Ts
    # negative control: a record whose tail still oscillates cannot serve as the zero reference
    p2 = tmp_path / "short.csv"
    np.savetxt(p2, np.column_stack([t[:700], y[:700]]), delimiter=",", header="t_s,heave_m,pitch_rad", comments="")
    with pytest.raises(DataError, match="still oscillates"):
        load_free_decay(p2, segment=None, zero="tail")
    assert "as recorded" in load_free_decay(p2, segment=None).selection["zero_reference"]["method"]
    # the shipped file: the in_id_segment column, the zero stated by its records file
    real = load_free_decay(DATA / "free_decay_model1.csv", segment="auto")
    assert real.selection["segment"] == "in_id_segment" and real.n == 15001
    assert real.selection["zero_reference"]["method"].startswith("as recorded")


def test_loader_filters(tmp_path):
    p = tmp_path / "lco.csv"
    rows = ["rig_configuration,branch,wind_speed_m_s,heave_amp_cbc_m,frequency_cbc_hz"]
    for conf, br, U, A in (("m1", "unstable", 15, 0.015), ("m1", "unstable", 16, 0.011), ("m1", "unstable", 17, 0.008),
                           ("m1", "stable", 16, 0.03), ("m2", "unstable", 21, 0.02), ("m2", "unstable", 22, 0.017),
                           ("m2", "unstable", 23, 0.015), ("m2", "unstable", 24, 0.012)):
        rows.append(f"{conf},{br},{U},{A},2.5")
    p.write_text("\n".join(rows) + "\n")
    assert load_lco_measurements(p).n == 7  # default: unstable rows of every configuration
    assert load_lco_measurements(p, configuration="m2").wind_speed.tolist() == [21, 22, 23, 24]
    assert load_lco_measurements(p, configuration="m1", branch="stable", min_points=1).amplitude.tolist() == [0.03]
    with pytest.raises(DataError, match="no row has rig_configuration = 'm3'"):
        load_lco_measurements(p, configuration="m3")
    shipped = DATA / "lco_unstable_model1.csv"
    assert load_lco_measurements(shipped).n == 5  # no branch column: taken as unstable LCOs
    with pytest.raises(DataError, match="no column 'rig_configuration'"):
        load_lco_measurements(shipped, configuration="model1")
    with pytest.raises(DataError, match="no column 'branch'"):
        load_lco_measurements(shipped, branch="unstable")
    # the free decay: the records file names model 1's configuration
    assert load_free_decay(DATA / "free_decay_model1.csv", configuration="model1").n == 15001
    with pytest.raises(DataError, match="not 'model2'"):
        load_free_decay(DATA / "free_decay_model1.csv", configuration="model2")


def test_hopf_bracket_widens(flutter_rig):
    stiff = flutter_rig.with_defaults(k_a=70.343)
    with pytest.raises(HopfNotFoundError):
        hopf_point(stiff)  # the model's (5, 25) m/s bracket misses it
    ref = hopf_point(stiff, bracket=(20, 40)).value  # independent: a bracket chosen by hand
    assert abs(find_hopf(stiff).value - ref) < 1e-9 and abs(ref - 26.1657) < 1e-3
    with pytest.raises(HopfNotFoundError):
        find_hopf(stiff, bracket=(5, 25))  # an explicit bracket is not widened


# ---------------------------------------------------------------------- calibration
def test_calibration_methods_against_fresh_hopf_points(flutter_rig):
    meas = datasets.flutter_rig_lcos()
    fl = flutter_from_lcos(meas)
    model = flutter_rig.with_defaults(k_a=52.0)  # flutter below the fastest LCO (17.2 m/s) and CBC 17.89
    hp = hopf_point(model)
    names = ["k_a", "c_a"]
    cov = np.diag([0.5, 0.05]) ** 2
    aero = calibrate_flutter(model, fl, linear_speed=hp.value, linear_std=0.3, linear_names=names,
                             linear_covariance=cov, meas=meas)
    # independent: a fresh Hopf search on the model with the calibrated density
    fresh = hopf_point(flutter_rig.with_defaults(k_a=52.0, rho=aero.factor * 1.204)).value
    assert abs(fresh - fl.speed) < 1e-8 and abs(aero.flutter_speed - fl.speed) < 1e-8
    assert 0.8 < aero.factor < 1.0  # a lower density raises the flutter speed
    # the factor's sensitivity to U_cbc against re-solving with a shifted target (independent path)
    h = 0.01
    kw = dict(linear_speed=hp.value, linear_std=0.3, linear_names=names, linear_covariance=cov, meas=meas, compare=False)
    up, dn = (calibrate_flutter(model, replace(fl, speed=fl.speed + sg * h), **kw).factor for sg in (1, -1))
    assert abs((up - dn) / (2 * h) - aero.gradient["cbc"]) < 1e-4 * abs(aero.gradient["cbc"])
    # ... and to k_a against re-solving on a changed model
    up, dn = (calibrate_flutter(flutter_rig.with_defaults(k_a=52.0 + sg * h), fl, **kw).factor for sg in (1, -1))
    assert abs((up - dn) / (2 * h) - aero.gradient["theta"][0]) < 1e-4 * abs(aero.gradient["theta"][0])
    var = aero.gradient["cbc"] ** 2 * fl.speed_std**2 + aero.gradient["theta"] @ cov @ aero.gradient["theta"]
    assert abs(aero.std**2 / var - 1) < 1e-12
    ws = calibrate_flutter(model, fl, linear_speed=hp.value, linear_std=0.3, method="wind-speed", meas=meas)
    assert abs(ws.factor - hp.value / fl.speed) < 1e-12 and abs(ws.flutter_speed - fl.speed) < 1e-9
    rows = {r["method"]: r for r in aero.comparison}
    assert set(rows) == {"aero-factor", "wind-speed", "none"} and not rows["none"]["feasible"]
    # the written model with the wind-speed normalisation flutters at the measured speed
    scaled = ws.apply_to(model)
    assert abs(hopf_point(scaled, bracket=(5, 25)).value - fl.speed) < 1e-8
    with pytest.raises(FlutterSpeedMismatchError, match="--calibration aero-factor or wind-speed"):
        calibrate_flutter(model, fl, linear_speed=hp.value, linear_std=0.3, method="none", meas=meas)
    # auto: corrects when needed (an LCO above the model's flutter speed), keeps a consistent model
    assert calibrate_flutter(model, fl, linear_speed=hp.value, linear_std=0.3, meas=meas, method="auto").method == \
        "aero-factor"
    hp2 = hopf_point(flutter_rig)  # Table 2: 17.954 m/s against CBC's 17.89 +- 0.50
    keep = calibrate_flutter(flutter_rig, fl, linear_speed=hp2.value, linear_std=0.3, meas=meas, method="auto")
    assert keep.method == "none" and keep.flutter_speed == hp2.value and abs(keep.consistency_z) < 2
    # the propagated spread of a kept model is its own flutter-speed uncertainty, moved through rho
    assert abs(keep.propagation_std * abs(1 / keep.dfactor_dflutter) - keep.flutter_std) < 1e-12


# ---------------------------------------------------------------------- structures
def test_augmented_terms_are_the_named_monomials(flutter_rig):
    sysm, added, zeroed = augment_model(flutter_rig, ["k_a2", "k_a3", "k_a5", "c_a3", "k_h3"])
    assert added == ("k_a5", "c_a3", "k_h3") and zeroed == ()
    assert set(nonlinear_parameters(sysm)) == {"k_a2", "k_a3", "k_a5", "c_a3", "k_h3"}
    # against the model's own equations: the rhs difference is -M^-1 [k_h3 h^3, k_a5 a^5 + c_a3 a'^3, 0]
    v = {"k_a5": 3.0e6, "c_a3": 2.0, "k_h3": 5.0e5}
    f_new = sysm.rhs.xreplace({sysm.parameter(k): x for k, x in v.items()})
    h, a, ad = (sysm.state(s) for s in ("h", "alpha", "alpha_dot"))
    M = flutter_rig.mechanical.M
    extra = M.LUsolve(sp.Matrix([v["k_h3"] * h**3, v["k_a5"] * a**5 + v["c_a3"] * ad**3, 0]))
    d = sp.Matrix(f_new) - sp.Matrix(flutter_rig.rhs)
    rows = [1, 3, 5]  # h'', alpha'', w''
    subs = {s: 0.1 * (i + 1) for i, s in enumerate(sysm.states)}
    subs.update({sysm.parameter(k): sysm.defaults[k] for k in sysm.parameter_names})
    for r, e in zip(rows, extra):
        assert abs(float((d[r] + e).xreplace(subs))) < 1e-12 * max(1.0, abs(float(e.xreplace(subs))))
    # zero defaults leave every number unchanged
    assert hopf_point(sysm).value == hopf_point(flutter_rig).value
    s5, _, zeroed = augment_model(flutter_rig, ["k_a3", "k_a5"])
    assert zeroed == ("k_a2",) and float(s5.defaults["k_a2"]) == 0.0
    with pytest.raises(ParameterError, match="linear part"):
        augment_model(flutter_rig, ["k_a"])
    with pytest.raises(ParameterError, match="candidate term"):
        augment_model(flutter_rig, ["kappa"])


# ---------------------------------------------------------------------- model files
def test_identified_model_file_round_trip(tmp_path, flutter_rig):
    sysm, _, _ = augment_model(flutter_rig.with_defaults(k_a=52.848123456789, k_a2=716.5), ["k_a2", "k_a3", "k_a5"])
    sysm = sysm.with_defaults(k_a5=1.25e6)
    names = ["k_a", "k_a2", "k_a5"]
    vals = [float(sysm.defaults[n]) for n in names]
    C = np.array([[0.25, 1.0, 0.0], [1.0, 3600.0, 2.0e4], [0.0, 2.0e4, 1.0e10]])
    p = write_identified_model(tmp_path / "rig.toml", sysm, parameters=names, values=vals, covariance=C,
                               method="test", data=["a.csv", "configuration=x"])
    back = load_model(p)
    assert back.mechanical is not None and back.parameter_names == sysm.parameter_names
    pv = {k: float(v) for k, v in sysm.defaults.items()}
    x = {s: 0.01 * (i + 1) for i, s in enumerate(sysm.state_names)}
    for e1, e2 in zip(sysm.rhs, back.rhs):  # the same equations, numerically, at a generic point
        sub1 = {**{sysm.state(k): v for k, v in x.items()}, **{sysm.parameter(k): v for k, v in pv.items()}}
        sub2 = {**{back.state(k): v for k, v in x.items()}, **{back.parameter(k): v for k, v in pv.items()}}
        assert abs(float(e1.xreplace(sub1)) - float(e2.xreplace(sub2))) <= 1e-12 * max(1.0, abs(float(e1.xreplace(sub1))))
    assert back.defaults["b"] == sp.Rational(3, 20)  # exact values stay exact
    ident = read_identification(p)
    assert ident.names == tuple(names) and np.array_equal(ident.values, vals) and np.allclose(ident.covariance, C)
    from normalform.cbc import CBCRig

    CBCRig(back, "h")  # the force input needs the mechanical form
    bad = p.read_text().replace("[1.0, 3600.0, 20000.0]", "[1.0, 3600.0, 20001.0]")
    (tmp_path / "bad.toml").write_text(bad)
    with pytest.raises(ModelFileError, match="not symmetric"):
        read_identification(tmp_path / "bad.toml")
    with pytest.raises(ModelFileError, match="positive semi-definite"):
        write_identified_model(tmp_path / "x.toml", sysm, parameters=names, values=vals, covariance=-C, method="",
                               data=[])
    with pytest.raises(ModelFileError, match="differs from the model's default"):
        write_identified_model(tmp_path / "x.toml", sysm, parameters=names, values=[1.0, 2.0, 3.0], covariance=C,
                               method="", data=[])
    with pytest.raises(ModelFileError, match="TOML"):
        write_identified_model(tmp_path / "x.py", sysm, parameters=names, values=vals, covariance=C, method="", data=[])


# ---------------------------------------------------------------------- protected fits
class _Stub:
    """A forward model whose branch folds at U_cut: no unstable LCO below it (and the order-3 amplitudes above)."""

    kind = "continuation"

    def __init__(self, model, hopf, U_cut):
        self.model, self.hopf, self.U_cut, self.calls = model, hopf, U_cut, 0

    def hopf_for(self, extra=None):
        return self.hopf

    def unstable(self, theta, speeds, scale=1.0, extra=None):
        self.calls += 1
        U = scale * np.asarray(speeds, dtype=float)
        lam = self.hopf.eigenvalue_derivative.real
        l1 = 8.4e-7 * theta[0] ** 2 - 4.55e-5 * theta[1]
        a = 2 * abs(self.hopf.q[0]) * np.sqrt(np.maximum(lam * (self.hopf.value - U) / self.hopf.omega, 0) / max(l1, 1e-9))
        a[U < self.U_cut] = np.nan
        return LCOEvaluation(U, a, fold_speed=self.U_cut, fold_amplitude=0.02, hopf_speed=self.hopf.value)


def test_infeasible_everywhere_is_a_clear_error_not_a_traceback(flutter_rig):
    hp = hopf_point(flutter_rig)
    meas = lco_measurements([12.0, 15.7, 16.5, 17.2], [0.02, 0.012, 0.011, 0.008])
    stub = _Stub(augment_model(flutter_rig, ["k_a2", "k_a3"])[0], hp, U_cut=14.0)
    ev = stub.unstable([750, 5000], meas.wind_speed)
    pen = ev.predicted(meas.amplitude)
    assert np.isfinite(pen).all() and pen[0] > 0.02  # the penalty grows below the fold, continuously from it
    with pytest.raises(InfeasibleStartError, match="after adding the LCO at 12"):
        fit_lco_branch(flutter_rig, meas, forward=stub)
    stub.U_cut = 20.0  # not even the records nearest the flutter speed
    with pytest.raises(InfeasibleStartError, match="order-3 band"):
        fit_lco_branch(flutter_rig, meas, forward=stub)
    stub.U_cut = 10.0  # feasible: the given (infeasible in the real model) start is just a start
    f = fit_lco_branch(flutter_rig, meas, forward=stub, start={"k_a2": 750.0, "k_a3": 5928.0}, need_covariance=True)
    assert f.start_method in ("given", "multi-start") and f.rss < 1e-5


@pytest.fixture(scope="module")
def kernel_fit(flutter_rig):
    """The order-5 normal-form forward (milliseconds per evaluation) on the real model-1 LCOs."""
    return fit_lco_branch(flutter_rig, datasets.flutter_rig_lcos(), ("k_a2", "k_a3"), forward="normal-form", order=5)


def _profile_reference(f, i, sign, thr, step_sd=0.2, span_sd=12.0):
    """Brute force: the profile RSS on a grid of t outward from the estimate, the other coefficient
    minimised by a dense scan and Brent; the first crossing of the threshold refined by brentq."""
    j = 1 - i
    grid_x = np.linspace(0.0, 6000.0, 241) if f.names[j] == "k_a2" else np.linspace(-2e5, 2e5, 801)

    def prof(t):
        def g(x):
            th = np.empty(2)
            th[i], th[j] = t, x
            r = f.residuals(th)
            return float(r @ r)

        vals = np.array([g(x) for x in grid_x])
        k = int(np.argmin(vals))
        lo, hi = grid_x[max(k - 1, 0)], grid_x[min(k + 1, grid_x.size - 1)]
        return sopt.minimize_scalar(g, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6 * (hi - lo)}).fun

    t0, s = f.estimate[i], f.stderr[i]
    prev = t0
    for t in t0 + sign * s * np.arange(step_sd, span_sd, step_sd):
        if f.names[i] == "k_a2" and t < 0:
            return 0.0
        if prof(t) > thr:
            return sopt.brentq(lambda u: prof(u) - thr, prev, t, xtol=1e-6 * s)
        prev = t
    return sign * math.inf


def test_profile_likelihood_against_brute_force(kernel_fit):
    f = kernel_fit
    thr = f.threshold(2.0)
    fp = f.with_profile()
    for i, n in enumerate(f.names):
        for end, sgn in zip(fp.profile[n], (-1, 1)):
            ref = _profile_reference(f, i, sgn, thr)
            if math.isinf(ref):
                assert math.isinf(end) or abs(end - f.estimate[i]) > 10 * f.stderr[i]
            else:
                assert abs(end - ref) < 0.05 * f.stderr[i], (n, sgn, end, ref)
    # negative control: here the delta-method interval is another interval (the comparison can tell)
    assert max(abs(fp.profile[n][k] - (v + (2 * k - 1) * 2 * s)) / s
               for n, v, s in zip(f.names, f.estimate, f.stderr) for k in (0, 1)) > 0.1


def test_leave_one_out_refit_is_the_exact_refit(flutter_rig, kernel_fit):
    """On well-identified synthetic amplitudes (eight speeds, 0.05 mm noise) the Broyden refit
    without a record equals the exact least-squares refit, and so does the left-out prediction."""
    fwd = kernel_fit.forward
    U = np.linspace(15.0, 17.6, 8)
    clean = fwd.unstable([750.0, 5000.0], U).amplitude
    meas = lco_measurements(U, clean + 5e-5 * np.random.default_rng(4).standard_normal(U.size))
    f = fit_lco_branch(flutter_rig, meas, ("k_a2", "k_a3"), forward=fwd)
    M = meas.n
    for i in (0, M - 1):
        keep = np.arange(M) != i
        th, r_all = f.refit_without(keep, iterations=12, tol=1e-10)
        sub = meas.subset(keep)
        ref = sopt.least_squares(lambda t: f.residuals(t, sub), f.estimate, x_scale=f.scales, xtol=1e-12, ftol=1e-14,
                                 gtol=1e-14, diff_step=1e-7)
        assert np.all(np.abs(th - ref.x) < 0.01 * f.stderr), (th, ref.x, f.stderr)
        assert abs(r_all[i] - f.residuals(ref.x)[i]) < 0.01 * f.sigma
        assert abs(r_all[i] - f.residual[i]) > 0.05 * f.sigma  # control: leaving a record out changes its prediction


# ---------------------------------------------------------------------- CLI bad inputs
def _cli(capsys, *argv):
    code = main(list(argv))
    return code, capsys.readouterr()


def test_cli_bad_inputs_are_one_line_errors(capsys, tmp_path):
    rig = str(ROOT / "models" / "flutter_rig.py")
    fd, lco = str(DATA / "free_decay_model1.csv"), str(DATA / "lco_unstable_model1.csv")
    base = ["identify", "run", rig, "--free-decay", fd, "--lco", lco, "--quiet"]
    for extra, text in ((["--output-model", str(tmp_path / "m.json")], "--output-model"),
                        (["--plot", str(tmp_path / "no" / "p.png")], "--plot"),
                        (["--predict-at", "15,fast"], "--predict-at"),
                        (["--free", "k_q"], "--free"),
                        (["--configuration", "model1"], "no column 'rig_configuration'"),
                        (["--branch", "unstable"], "no column 'branch'")):
        code, out = _cli(capsys, *base, *extra)
        assert code == 2 and text in out.err and "Traceback" not in out.err, (extra, out.err)
        assert len(out.err.strip().splitlines()) == 1
    # LCOs above the model's flutter speed (model-1 free decay, the second configuration's LCOs)
    code, out = _cli(capsys, "identify", "run", rig, "--free-decay", fd, "--lco", str(CONFIG2 / "lco_config2.csv"),
                     "--calibration", "none", "--quiet")
    assert code == 2 and "at or above the model's flutter speed" in out.err and "--calibration" in out.err
    assert len(out.err.strip().splitlines()) == 1


# ---------------------------------------------------------------------- progress (normalform.progress convention)
def _check_events(events, task):
    """Only ProgressEvent instances, all of ``task``, ``done`` never decreasing and within ``total``."""
    assert events and all(isinstance(e, ProgressEvent) for e in events), events
    assert {e.task for e in events} == {task}
    done = [e.done for e in events]
    assert done == sorted(done) and all(e.total is None or e.done <= e.total for e in events)
    assert all(e.message.startswith(f"[{task}] {e.data['stage']}: ") for e in events)


def test_progress_callables_receive_progress_events(flutter_rig):
    """fit_lco_branch, BranchFit.with_profile, find_hopf: one ProgressEvent per step, the numbers in ``data``
    (the RSS of each start is the fit's own residual at that start, recomputed here)."""
    meas = datasets.flutter_rig_lcos()
    events = []
    f = fit_lco_branch(flutter_rig, meas, ("k_a2", "k_a3"), forward="normal-form", order=3, progress=events.append)
    _check_events(events, "fit_lco_branch")
    starts = [e for e in events if e.data["stage"] == "start"]
    assert len(starts) == len(f.starts) and [e.data["rss"] for e in starts] == [s["rss"] for s in f.starts]
    last = events[-1]
    assert last.data["stage"] == "fit" and last.data["estimate"] == dict(zip(f.names, f.estimate.tolist()))
    assert last.data["nfev"] == f.nfev
    with pytest.raises(TypeError):
        last.data["rms"] = 0.0  # read-only
    events = []
    f.with_profile(names=("k_a3",), progress=events.append)
    _check_events(events, "profile")
    assert [(e.done, e.total, e.data["name"]) for e in events] == [(1, 1, "k_a3")]
    events = []
    stiff = flutter_rig.with_defaults(k_a=70.343)  # its Hopf point lies outside the model's (5, 25) m/s
    hp = find_hopf(stiff, progress=events.append)
    _check_events(events, "find_hopf")
    assert [e.data["stage"] for e in events] == ["widen", "found"] and events[0].data["bracket"] == (5.0, 25.0)
    assert events[-1].done == events[-1].total and events[-1].data["value"] == hp.value
    events = []
    find_hopf(flutter_rig, progress=events.append)  # found in the first bracket: nothing to report
    assert events == []
    with pytest.raises(OptionTypeError, match="progress must be"):
        find_hopf(stiff, progress="yes")


def test_progress_true_prints_on_stderr(flutter_rig, capsys):
    find_hopf(flutter_rig.with_defaults(k_a=70.343), progress=True)
    out = capsys.readouterr()
    assert "[find_hopf] widen: no Hopf point in [5, 25]; widening" in out.err and out.out == ""
    find_hopf(flutter_rig.with_defaults(k_a=70.343))  # default: silent
    assert capsys.readouterr().err == ""
