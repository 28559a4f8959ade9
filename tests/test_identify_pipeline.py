"""End-to-end identification (issue 13): model 1 on the shipped data, a second configuration made by
simulation, the structure comparison, and the reproduction of the synthetic data set.

References are independent of the pipeline: the reference analysis of the rig (fold 14.76 +- 0.31
m/s), the truth of the simulated configuration (its parameters, and its branch continued with the
toolkit's default, finer collocation), the measured LCOs themselves.  Negative controls: the printed
(5.15) stiffness does not pass the LCO check, the pitch frequency tied at model 1's value fails the
second configuration, cubic data do not pick the quintic structure.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from normalform import continue_from_hopf, datasets, hopf_point, load_model
from normalform.cli import main
from normalform.identify import (authors_parametrisation, compare_structures, fit_lco_branch, identify_run,
                                 lco_measurements, read_identification)
from normalform.progress import ProgressEvent

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "flutter_rig.py"
DATA = datasets.path("flutter_rig")
C2 = ROOT / "tests" / "data" / "flutter_config2"
PREDICT1 = [14.9, 15.0, 15.7, 15.8, 16.0, 16.5, 17.2]

pytestmark = pytest.mark.slow


def _passes_through(U, A, pred, pred_sd, sigma, k=2.0):
    """Every measured LCO inside the prediction interval: |A - A_hat| <= k sqrt(sd_hat^2 + sigma^2)."""
    pred, pred_sd = np.asarray(pred), np.asarray(pred_sd)
    ok = np.isfinite(pred) & (np.abs(A - pred) <= k * np.sqrt(np.nan_to_num(pred_sd, nan=0.0) ** 2 + sigma**2))
    return bool(ok.all()), ok


# ---------------------------------------------------------------------- model 1, shipped data
RUN1_EVENTS: list = []  # the progress of run1 (normalform.progress convention)


@pytest.fixture(scope="module")
def run1():
    RUN1_EVENTS.clear()
    return identify_run(MODEL, DATA / "free_decay_model1.csv", DATA / "lco_unstable_model1.csv", predict_at=PREDICT1,
                        progress=RUN1_EVENTS.append)


def test_model1_progress_events(run1):
    """One ProgressEvent per step: the chain's own stages (task "identify", done 0 .. total, ending with the
    run's repr) and the events of the functions it calls, each task's ``done`` never decreasing."""
    assert RUN1_EVENTS and all(isinstance(e, ProgressEvent) for e in RUN1_EVENTS)
    tasks = {}
    for e in RUN1_EVENTS:
        tasks.setdefault(e.task, []).append(e)
    assert set(tasks) == {"identify", "fit_free_decay", "fit_lco_branch", "profile", "predict_lco_branch"}
    for evs in tasks.values():
        done = [e.done for e in evs]
        assert done == sorted(done) and all(e.total is None or e.done <= e.total for e in evs)
    own = tasks["identify"]
    assert [e.data["stage"] for e in own] == ["linear", "linear", "calibration", "calibration", "nonlinear", "profile",
                                              "prediction", "done"]  # aero-factor: the joint fit's decision too
    assert own[-1].done == own[-1].total == 6 and own[-1].message == f"[identify] done: {run1!r}"
    assert tasks["fit_free_decay"][-1].data["x"]["k_a"] == run1.linear.model_values["k_a"]
    assert tasks["predict_lco_branch"][0].data["fold_speed"] == run1.prediction.fold_speed
    assert [e.data["name"] for e in tasks["profile"]] == list(run1.structure)


def test_model1_end_to_end(run1):
    """The toolkit's own linear identification (not Table 2), the fold inside the reference analysis'
    14.45-15.07 m/s, the unstable branch through the measured LCOs within their scatter."""
    lin = run1.linear
    assert lin.greybox.par.free == ("k_h", "c_h", "k_a", "c_a") and not lin.greybox.par.tied
    assert abs(lin.model_values["k_a"] - 54.11) > 0.5  # its own k_a, not Table 2's
    pr = run1.prediction
    assert 14.45 <= pr.fold_speed <= 15.07, pr
    meas = run1.measurements
    U, A = meas.wind_speed, meas.amplitude
    pred = [pr.at(u, "unstable") for u in U]
    ok, _ = _passes_through(U, A, [p[0] for p in pred], [p[1] for p in pred], run1.fit.sigma)
    assert ok
    assert np.sqrt(np.mean((A - [p[0] for p in pred]) ** 2)) < 1.5e-3  # rms of the residual below the 1.5 mm scatter
    # negative control: the printed (5.15) stiffness on the same model does not pass through them
    theta = dict(zip(run1.fit.names, run1.fit.estimate), k_a2=2936.3, k_a3=795.3)
    ev = run1.fit.forward.unstable([theta[n] for n in run1.fit.names], U, scale=run1.fit.scale)
    bad, _ = _passes_through(U, A, ev.amplitude, np.zeros(U.size), run1.fit.sigma)
    assert not bad
    # profile-likelihood intervals next to the delta-method ones; the fold's too
    for n in run1.structure:
        lo, hi = run1.fit.profile[n]
        assert lo <= run1.fit.value(n) <= hi
    assert pr.fold_profile is not None and pr.fold_profile[0] <= pr.fold_speed <= pr.fold_profile[1]


def test_model1_json_keys_bands_and_exact_speeds(run1):
    doc = json.loads(json.dumps(run1.to_dict(), allow_nan=False))
    lin = doc["linear"]
    assert set(lin["parameters"]) == {"k_h", "c_h", "k_a", "c_a"}
    assert all({"value", "stderr"} <= set(v) for v in lin["parameters"].values())
    assert {"value", "stderr"} <= set(lin["flutter_speed"]) and "segment" in lin and lin["condition"] > 1
    cal = doc["calibration"]
    assert cal["method"] == "aero-factor" and {"value", "stderr"} <= set(cal["flutter_speed_cbc"])
    assert abs(cal["flutter_speed_cbc"]["value"] - 17.8923) < 1e-3  # Fig. 8, as the README states
    assert {r["method"] for r in cal["compare"]} >= {"aero-factor", "wind-speed", "none", "aero-factor (joint fit)"}
    assert cal["factor"]["parameter"] == "rho" and "fig8_match" in cal["factor"]
    nl = doc["nonlinear"]
    assert nl["structure"] == ["k_a2", "k_a3"]
    assert all({"value", "stderr"} <= set(v) for v in nl["parameters"].values())
    fold = doc["prediction"]["fold"]
    assert {"value", "lower", "upper"} <= set(fold)
    assert abs(fold["upper"] - fold["value"] - 2 * run1.prediction.fold_std) < 1e-12  # bands at 2 sigma
    rows = doc["prediction"]["branch"]
    assert [r["U"] for r in rows] == PREDICT1  # exactly the requested speeds
    for r in rows:
        assert set(r) == {"U", "stable", "unstable"}
        for kind in ("stable", "unstable"):
            if r[kind] is not None:
                assert set(r[kind]) == {"amplitude", "lower", "upper"}
    assert rows[0]["unstable"] is not None and rows[0]["stable"] is not None  # 14.9 m/s: both LCOs


def test_model1_prediction_is_at_the_speed_not_a_grid_point(run1):
    """At 16.0 m/s (neither measured nor on any grid) the predicted amplitudes are the orbits there:
    an independent continuation of the identified model (default, finer mesh) agrees; the nearest
    measured speed's values do not."""
    sysm = run1.identified_model
    br = continue_from_hopf(sysm, hopf_bracket=(10, 30), window=(10.0, run1.prediction.hopf_speed + 0.5), values=[16.0])
    j = br.state_index("h")
    got = {("stable" if br.stable[p.index] else "unstable"): br.harmonics[p.index, j] for p in br.special("UZ")}
    for kind in ("unstable", "stable"):
        a, _ = run1.prediction.at(16.0, kind)
        assert abs(a / got[kind] - 1) < 2e-4, (kind, a, got[kind])
        near = run1.prediction.at(15.8, kind)[0]
        assert abs(near / got[kind] - 1) > 20 * 2e-4  # control: the neighbouring speed's value is another


def test_infeasible_start_is_handled(run1):
    """The start of the issue (the authors' k_a2 with the order-3 band's k_a3 folds above the lowest
    LCO) is a recorded infeasible start, not an abort; the fit ends where the pipeline's did."""
    meas = run1.measurements
    cal = run1.calibration  # its model has the identified rho: the pipeline's k_a2, k_a3 are the optimum there
    f = fit_lco_branch(cal.model, meas, ("k_a2", "k_a3"), scale=cal.scale, hopf=cal.hopf,
                       start={"k_a2": 750.67, "k_a3": 5928.2})
    assert f.starts[0]["kind"] == "given" and not f.starts[0]["feasible"]
    assert f.start_method == "multi-start"
    for n in ("k_a2", "k_a3"):
        assert abs(f.value(n) - run1.fit.value(n)) < 0.1 * run1.nonlinear_value(n)[1]


def test_identified_model_file_is_accepted(run1, tmp_path, capsys):
    path = run1.write_model(tmp_path / "rig1.toml")
    ident = read_identification(path)
    assert list(ident.names) == list(run1.joint_names) and set(run1.fit.names) <= set(ident.names)
    C = ident.covariance
    assert np.allclose(C, C.T) and np.linalg.eigvalsh(C).min() >= -1e-12 * np.abs(C).max()
    m = load_model(path)
    for n, v in zip(ident.names, ident.values):
        assert float(m.defaults[n]) == v
    pytest.importorskip("pandas")
    from normalform.sweep import read_identified_model  # the reader of `normalform sweep --distribution`

    other = read_identified_model(path)
    assert other.parameters == ident.names and np.allclose(other.covariance, C)
    assert abs(hopf_point(m).value - run1.calibration.flutter_speed) < 1e-6
    assert main(["report", str(path), "--order", "3", "--format", "json", "-o", str(tmp_path / "r.json")]) == 0
    rep = json.loads((tmp_path / "r.json").read_text())
    assert abs(rep["hopf"]["value"] - run1.calibration.flutter_speed) < 1e-6
    assert main(["continue", str(path), "--to", "16", "-o", str(tmp_path / "b.csv")]) == 0
    assert main(["identify", "nonlinear", str(path), str(DATA / "lco_unstable_model1.csv"), "-o",
                 str(tmp_path / "n.json")]) == 0
    capsys.readouterr()


def test_cli_run_writes_what_it_is_asked(run1, tmp_path, monkeypatch, capsys):
    """The CLI is the same call: its outputs (JSON, Markdown, plot, model) from the pipeline's result."""
    import normalform.cli._identify as cli_identify  # the CLI's handler calls identify_run from here

    seen = {}

    def fake(model, fd, lco, **kw):
        seen.update(kw)
        return run1

    monkeypatch.setattr(cli_identify, "identify_run", fake)
    out = tmp_path / "run.json"
    code = main(["identify", "run", str(MODEL), "--free-decay", str(DATA / "free_decay_model1.csv"), "--lco",
                 str(DATA / "lco_unstable_model1.csv"), "--predict-at", "14.9,15,15.7,15.8,16,16.5,17.2",
                 "--structure", "k_a2,k_a3", "--output-model", str(tmp_path / "m.toml"), "--plot",
                 str(tmp_path / "b.png"), "-o", str(out), "--quiet"])
    assert code == 0 and seen["predict_at"] == PREDICT1 and seen["structure"] == ["k_a2", "k_a3"]
    doc = json.loads(out.read_text())
    assert {"linear", "calibration", "nonlinear", "prediction"} <= set(doc)
    assert (tmp_path / "m.toml").exists() and (tmp_path / "b.png").stat().st_size > 10000
    assert main(["identify", "run", str(MODEL), "--free-decay", str(DATA / "free_decay_model1.csv"), "--lco",
                 str(DATA / "lco_unstable_model1.csv"), "--format", "md", "--quiet"]) == 0
    md = capsys.readouterr().out
    assert "## 4. Predicted branch" in md and "| 16.000 |" in md


def test_normal_form_forward_in_the_pipeline():
    """--forward normal-form: the fit by the order-5 kernel (the aero factor then the Fig. 8 match), the
    branch still by continuation; the fold in the same region as the continuation fit's."""
    run = identify_run(MODEL, DATA / "free_decay_model1.csv", DATA / "lco_unstable_model1.csv", forward="normal-form",
                       predict_at=[15.7, 16.5], profile=False)
    doc = run.to_dict()
    assert doc["nonlinear"]["forward"] == "normal_form" and run.calibration.joint_std is None
    assert abs(run.calibration.flutter_speed - run.flutter.speed) < 1e-8
    assert 13.5 < run.prediction.fold_speed < 16.0 and doc["prediction"]["branch"][0]["unstable"] is not None


def test_plot_shows_the_branch_band_and_the_data(run1):
    fig = run1.plot()
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("measured unstable" in s for s in labels) and any(s.startswith("fold") for s in labels)
    assert len(ax.collections) >= 2  # the bands
    xs = np.concatenate([line.get_xdata() for line in ax.get_lines() if line.get_label().startswith("identified")])
    assert np.nanmin(xs) < 15.0 and np.nanmax(xs) > 17.5


# ---------------------------------------------------------------------- structures
def test_structure_comparison_on_model1_data(run1):
    """The paper's structure and the quintic one on the five model-1 records, with the calibrated linear
    model: a ranking table, leave-one-out errors for every record, and a plain verdict (here: the data
    cannot tell them apart; the notebook adds the cubic pitch-rate damping)."""
    cal = run1.calibration
    comp = compare_structures(cal.model, run1.measurements, [("k_a2", "k_a3"), ("k_a3", "k_a5")],
                              fit_options=dict(scale=cal.scale, hopf=cal.hopf, max_nfev=25))
    rows = {r["structure"]: r for r in comp.rows}
    assert len(rows) == 2 and all(r["feasible"] for r in rows.values())
    assert all(math.isfinite(r["loo_rms"]) and len(r["loo_errors"]) == 5 for r in rows.values())
    assert all(math.isfinite(r["aicc"]) for r in rows.values())  # 5 records, 2 coefficients + noise: finite
    assert comp.supported in rows and comp.verdict.startswith("The data (5 LCO records) support")
    other = [st for st in rows if st != comp.supported][0]
    assert (other in comp.indistinguishable) == ("cannot distinguish" in comp.verdict)
    assert comp.table().count("\n") == 2 and json.dumps(comp.to_dict(), allow_nan=False)


def _quintic_data(flutter_rig, truth, U, noise, seed):
    sysm = flutter_rig.with_defaults(**{k: v for k, v in truth.items() if k in flutter_rig.parameter_names})
    from normalform.identify._structure import augment_model  # internal: fit_lco_branch adds the terms itself

    sysm, _, _ = augment_model(sysm, list(truth))
    sysm = sysm.with_defaults(**truth)
    br = continue_from_hopf(sysm, to=float(U.min()) - 0.05, values=list(U), bracket=(5, 19))
    j = br.state_index("h")
    amp = {round(p.value, 9): br.harmonics[p.index, j] for p in br.special("UZ") if not br.stable[p.index]}
    A = np.array([amp[round(u, 9)] for u in U])
    return lco_measurements(U, A + noise * np.random.default_rng(seed).standard_normal(U.size))


def test_structure_comparison_picks_the_quintic(flutter_rig):
    """Data from a quintic pitch stiffness (softening cubic, hardening quintic) pick k_a3+k_a5 over the
    cubic pitch-rate damping listed first, by a wide margin in leave-one-out error; without the quintic
    the best leave-one-out error is well above the noise (control: the criterion sees the misfit).  The paper's k_a2+k_a3 is left out on purpose: with heave amplitudes alone it cannot be
    told from k_a3+k_a5 (both match l1 and l2; the comparison then reports them indistinguishable)."""
    U = np.linspace(15.0, 17.6, 8)  # the quintic truth folds at 14.89 m/s
    hp = hopf_point(flutter_rig)
    noise = 1e-4
    quint = _quintic_data(flutter_rig, {"k_a2": 0.0, "k_a3": -5500.0, "k_a5": 1.0e6}, U, noise, 1)
    sts = [("k_a3", "c_a3"), ("k_a3", "k_a5")]
    events = []
    cq = compare_structures(flutter_rig, quint, sts, fit_options=dict(hopf=hp, max_nfev=25), progress=events.append)
    assert cq.supported == ("k_a3", "k_a5") and not cq.indistinguishable, cq
    # progress counts structures (not leave-one-out records: 8 records here, 2 structures)
    assert {e.task for e in events} == {"compare_structures"} and all(e.total == 2 for e in events)
    assert [e.done for e in events if e.data["stage"] in ("structure", "done")] == [0, 1, 1, 2]
    assert all(e.done <= e.total for e in events) and events[-1].done == 2
    rows = {r["structure"]: r for r in cq.rows}
    assert rows[("k_a3", "k_a5")]["loo_rms"] < 0.75 * rows[("k_a3", "c_a3")]["loo_rms"]
    assert rows[("k_a3", "k_a5")]["loo_rms"] < 1.5 * noise and "support k_a3+k_a5" in cq.verdict
    # control: the same records without the quintic candidate (fits reused)
    rest = compare_structures(flutter_rig, quint, sts[:1], fits={sts[0]: cq.fits[sts[0]]})
    assert min(r["loo_rms"] for r in rest.rows) > 1.5 * noise


# ---------------------------------------------------------------------- a second configuration, simulated
TRUTH2 = json.loads((C2 / "truth.json").read_text()) if (C2 / "truth.json").exists() else None


def _config2_failures(run, truth_branch):
    """The checks of the issue; a list of what failed (empty: all passed)."""
    T = TRUTH2["parameters"]
    out = []
    Uf = truth_branch["hopf"]
    if abs(run.linear_hopf.value / Uf - 1) > 0.01:
        out.append(f"linear flutter speed {run.linear_hopf.value:.4f} vs {Uf:.4f}")
    if abs(run.calibration.flutter_speed / Uf - 1) > 0.01:
        out.append(f"calibrated flutter speed {run.calibration.flutter_speed:.4f} vs {Uf:.4f}")
    for n in run.structure:
        v, s = run.nonlinear_value(n)
        if not abs(v - T[n]) <= 2 * s:
            out.append(f"{n} = {v:.5g} +- {2 * s:.3g} (2 sigma) misses {T[n]}")
    for U, a_true in truth_branch["stable"].items():
        a, _ = run.prediction.at(U, "stable")
        if not abs(a / a_true - 1) <= 0.05:
            out.append(f"stable LCO at {U}: {1e3 * a:.2f} mm vs {1e3 * a_true:.2f} mm")
    return out


@pytest.fixture(scope="module")
def truth2():
    if TRUTH2 is None:
        pytest.skip("tests/data/flutter_config2 not generated")
    sysm = load_model(MODEL).with_defaults(**TRUTH2["parameters"])
    speeds = sorted({float(u) for u in TRUTH2["speeds"]})
    br = continue_from_hopf(sysm, hopf_bracket=(20, 30), window=(15.0, 27.0), values=speeds)  # default, finer mesh
    j = br.state_index("h")
    stable = {p.value: br.harmonics[p.index, j] for p in br.special("UZ") if br.stable[p.index]}
    return {"hopf": br.hopf.value, "stable": {u: stable[u] for u in speeds}}


def _run2(**kw):
    """The pipeline on the second configuration's files, ``--calibration auto``.

    The simulated rig has no aerodynamic error, and its free-decay flutter speed agrees with the CBC
    one (z = -0.5), so ``auto`` keeps the free-decay model.  With the default aero factor the
    amplitudes pull the flutter speed 0.24 % low (they absorb the free decay's 6 % pitch-damping
    error, a consequence of the pitch encoder's resolution), still well inside 1 % and the
    coefficients inside their 2-sigma bands, but the stable branch, which moves about 60 mm per m/s
    of flutter speed here, then comes out 10-13 % high: inside its 2-sigma band, outside 5 %.
    """
    return identify_run(MODEL, C2 / "free_decay_config2.csv", C2 / "lco_config2.csv", configuration=TRUTH2["configuration"],
                        predict_at=sorted({float(u) for u in TRUTH2["speeds"]}), profile=False, calibration="auto", **kw)


def test_second_configuration_identified_from_its_files(truth2):
    run = _run2()
    assert run.calibration.method == "none" and abs(run.calibration.consistency_z) < 2
    assert run.record.selection["segment"] == "detected"  # no in_id_segment column: found after the release
    z = run.record.selection["zero_reference"]["value"]
    assert abs(z["h"] - 0.002) < 5e-5 and abs(z["alpha"] - 0.003) < 5e-5  # the sensors' offsets
    assert run.stable_measurements is not None and run.stable_measurements.n >= 6  # read, not fitted
    assert not _config2_failures(run, truth2), _config2_failures(run, truth2)
    # the simulated CBC's stable LCOs (never fitted; at speeds 0.02 m/s off) agree with the prediction as well,
    # and the truth lies inside the 2-sigma bands
    for U, A in zip(run.stable_measurements.wind_speed, run.stable_measurements.amplitude):
        assert abs(run.prediction.at(U, "stable")[0] / A - 1) < 0.06
    for U, a_true in truth2["stable"].items():
        a, sd = run.prediction.at(U, "stable")
        assert abs(a - a_true) <= 2 * sd


def test_second_configuration_fails_with_model1_pitch_frequency(truth2):
    """Negative control: the paper's pitch frequency fixed at model 1's value (k_a = I_a w_a^2, the
    authors' parametrisation) -- the same checks fail."""
    model = load_model(MODEL)
    w_a = datasets.parameter_sets()["model1_Measured_data_mat"]["parameters"]["w_a"]["value"]
    try:
        run = _run2(parametrisation=authors_parametrisation(model, w_a))
    except Exception as exc:  # a clear NormalFormError is a failure of the identification too
        from normalform import NormalFormError

        assert isinstance(exc, NormalFormError)
        return
    assert _config2_failures(run, truth2)


def test_synthetic_data_set_is_reproduced_by_its_script():
    """The committed CSVs are what tests/data/make_flutter_config2.py produces (one free decay, one record)."""
    if TRUTH2 is None:
        pytest.skip("tests/data/flutter_config2 not generated")
    sys.path.insert(0, str(C2.parent))
    try:
        import make_flutter_config2 as gen
    finally:
        sys.path.pop(0)
    t, h, a = gen.free_decay_data(duration=2.0)
    ref = np.loadtxt(C2 / "free_decay_config2.csv", delimiter=",", skiprows=1, usecols=(0, 1, 2), max_rows=t.size)
    assert np.allclose(ref[:, 0], t, atol=1e-9) and np.allclose(ref[:, 1], h, rtol=1e-6, atol=1e-12)
    assert np.allclose(ref[:, 2], a, rtol=1e-6, atol=1e-12)
    import csv

    rows = list(csv.DictReader(open(C2 / "lco_config2.csv")))
    i = len(gen.SPEEDS) - 1  # the record nearest the flutter speed converges fastest
    nominal, actual, sw = gen.cbc_record(i)
    mine = gen.lco_rows(i, nominal, actual, sw)
    theirs = [r for r in rows if r["wind_speed_m_s"] == f"{nominal:g}"]
    assert [r["heave_amp_cbc_m"] for r in mine if r["converged"]] == [r["heave_amp_cbc_m"] for r in theirs]
