"""Flutter-margin uncertainty: identified model files, sampling, the delta method, the histogram.

* A closed-form case: only k_a3 uncertain, so l1 = A2 k_a2^2 - B3 k_a3 is exactly normal; the
  sampled quantiles, sd and P(subcritical) must match the exact normal law within Monte-Carlo
  error, and the delta-method sd must be exactly B3 sigma.  A sampler with a wrongly scaled
  covariance is rejected by the same checks (negative control).
* The model-1 identification: a file written here from fits run on the shipped data
  (fit_free_decay, authors' parametrisation, coloured-noise covariance; fit_lco_amplitudes,
  order-3 normal form with k_a2 held at 750.67: only l1 is identifiable from five LCOs), then
  the sampled and delta-method bands side by side; the delta sd of the flutter speed is checked
  against identify's own analytic eigenvalue-sensitivity estimate.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from normalform import datasets
from normalform.errors import ModelFileError
from normalform.cli import main
from normalform.progress import ProgressEvent
from normalform.sweep import margin_distribution, read_identified_model

from conftest import MODELS

pytest.importorskip("pyarrow")

A2, B3 = 8.41498836514642e-7, 4.5500633998122e-5
W_A = 17.718582566246432  # measured pitch frequency of model 1 (parameter_sets.json)


# ---------------------------------------------------------------------- writing a file (as identify will)
def _toml(v) -> str:
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(float(v))


def write_identified_model(path: Path, system, names, values, covariance, method="test", stderr=None, extra=""):
    """The [identification] schema of normalform identify --output-model, on a TOML copy of ``system``."""
    values, C = np.asarray(values, float), np.asarray(covariance, float)
    fitted = dict(zip(names, values))
    lines = [f"name = {json.dumps(system.name)}", f"states = {_toml(list(system.state_names))}", "[parameters]"]
    for p in system.parameter_names:
        lines.append(f"{p} = {float(fitted[p])!r}" if p in fitted else f"{p} = {json.dumps(str(system.defaults[p]))}")
    lines.append("[equations]")
    lines += [f"{s} = {json.dumps(sp.sstr(e, full_prec=True))}" for s, e in zip(system.state_names, system.rhs)]
    lines += ["[hopf]", f"parameter = {json.dumps(system.hopf.parameter)}", f"bracket = {_toml(system.hopf.bracket)}"]
    se = np.sqrt(np.diag(C)) if stderr is None else np.asarray(stderr, float)
    lines += ["[identification]", f"method = {json.dumps(method)}", f"parameters = {_toml(list(names))}",
              f"values = {_toml(values)}", f"stderr = {_toml(se)}",
              "covariance = [" + ", ".join(_toml(r) for r in C) + "]", 'data = ["free_decay_model1.csv"]', extra]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def k3_file(tmp_path_factory, flutter_rig):
    """Only k_a3 uncertain, sigma = 4000 (P(subcritical) ~ 0.91: not a trivial 0 or 1)."""
    return write_identified_model(tmp_path_factory.mktemp("ident") / "k3.toml", flutter_rig, ["k_a3"], [5007.38],
                                  [[4000.0**2]])


# ---------------------------------------------------------------------- the reader
def test_identified_model_file_is_checked(tmp_path, flutter_rig, k3_file):
    im = read_identified_model(k3_file)
    assert im.parameters == ("k_a3",) and im.stderr[0] == 4000.0 and len(im.sha256) == 64
    assert im.system.name == "flutter_rig" and float(im.system.defaults["k_a3"]) == 5007.38
    bad = [  # (names, values, covariance, stderr, expected message)
        (["k_a3"], [5007.38], [[4000.0**2]], [4000.0**2], "stderr must equal"),  # variances given as stderr
        (["k_a2", "k_a3"], [750.67, 5007.38], [[1.0, 2.0], [2.0, 1.0]], [1.0, 1.0], "not positive semi-definite"),
        (["k_a2", "k_a3"], [750.67, 5007.38], [[1.0, 0.5], [0.4, 1.0]], [1.0, 1.0], "not symmetric"),
        (["k_a3"], [5007.38], [[1.0, 0.0]], [1.0], "covariance must be a 1 x 1 table"),
    ]
    for names, vals, C, se, msg in bad:
        p = write_identified_model(tmp_path / "bad.toml", flutter_rig, names, vals, C, stderr=se)
        with pytest.raises(ModelFileError, match=msg):
            read_identified_model(p)
    p = write_identified_model(tmp_path / "u.toml", flutter_rig, ["k_a3"], [5007.38], [[1.0]])
    p.write_text(p.read_text().replace('parameters = ["k_a3"]', 'parameters = ["k_b"]'))
    with pytest.raises(ModelFileError, match="are not parameters of the model"):
        read_identified_model(p)
    p = write_identified_model(tmp_path / "v.toml", flutter_rig, ["k_a3"], [5007.38], [[1.0]])
    p.write_text(p.read_text().replace("values = [5007.38]", "values = [5000.0]"))
    with pytest.raises(ModelFileError, match="differ from the \\[parameters\\] defaults"):
        read_identified_model(p)
    plain = tmp_path / "plain.toml"
    plain.write_text((MODELS / "stuart_landau.toml").read_text())
    with pytest.raises(ModelFileError, match="no \\[identification\\] table"):
        read_identified_model(plain)


# ---------------------------------------------------------------------- exact normal case
def _exact_checks(md, sigma):
    """The sampled l1 against the exact law N(l1_0, (B3 sigma)^2); returns the list of failures."""
    from scipy.stats import norm

    l10 = A2 * 750.67**2 - B3 * 5007.38
    sd = B3 * sigma
    v = md.samples["l1"].to_numpy()
    N = v.size
    fails = []
    if abs(v.mean() - l10) > 4 * sd / math.sqrt(N):
        fails.append("mean")
    if abs(v.std(ddof=1) / sd - 1) > 4 / math.sqrt(2 * N):
        fails.append("sd")
    for p in (0.05, 0.95):
        q = l10 + sd * norm.ppf(p)
        se = math.sqrt(p * (1 - p) / N) / norm.pdf(norm.ppf(p)) * sd
        if abs(np.quantile(v, p) - q) > 4 * se:
            fails.append(f"q{p}")
    P = norm.cdf(l10 / sd)
    if abs(md.p_subcritical["sampled"] - P) > 4 * math.sqrt(P * (1 - P) / N):
        fails.append("P")
    return fails


def test_closed_form_l1_distribution_sampled_and_delta(k3_file, tmp_path, flutter_rig):
    from scipy.stats import norm

    md = margin_distribution(None, k3_file, 4000, seed=3, quantities="hopf,l1,criticality")
    assert md.samples.attrs["normalform"]["kernel_quantities"] == ["hopf", "l1", "criticality"]  # vectorised
    sigma = 4000.0
    assert _exact_checks(md, sigma) == []
    d = md.stats["l1"]["delta"]
    l10 = A2 * 750.67**2 - B3 * 5007.38
    assert d["value"] == pytest.approx(l10, abs=1e-13) and d["sd"] == pytest.approx(B3 * sigma, rel=1e-8)
    assert md.p_subcritical["delta"] == pytest.approx(norm.cdf(l10 / (B3 * sigma)), rel=1e-8)
    assert md.stats["hopf"]["delta"]["sd"] == 0 and md.stats["hopf"]["sampled"]["sd"] == 0
    # negative control: samples drawn with a covariance 1.5x too large fail the same checks
    wide = write_identified_model(tmp_path / "wide.toml", flutter_rig, ["k_a3"], [5007.38], [[1.5 * sigma**2]])
    events = []
    assert "sd" in _exact_checks(margin_distribution(None, wide, 4000, seed=3, quantities="l1", chunk_size=1500,
                                                     progress=events.append), sigma)
    # its progress: the draws' chunks then the delta points' (1 + 2 per uncertain parameter), one task
    assert all(isinstance(e, ProgressEvent) and e.task == "margin_distribution" and e.total == 4003 for e in events)
    assert [(e.done, e.data["part"]) for e in events] == [(1500, "draws"), (3000, "draws"), (4000, "draws"),
                                                          (4003, "delta")]
    assert {e.data["stage"] for e in events} == {"chunk"}  # the sweep's own stage is kept (a failed chunk says so)
    # the histogram a reader sees: counts of all samples, both bands drawn where the statistics say
    fig = md.plot("l1")
    ax = fig.axes[0]
    assert sum(p.get_height() for p in ax.patches) == 4000
    xs = sorted({round(float(l.get_xdata()[0]), 12) for l in ax.get_lines() if len(l.get_xdata()) == 2})
    want = sorted(round(x, 12) for x in (*md.band("l1"), *md.band("l1", "delta")))
    assert xs == want
    labels = " | ".join(t.get_text() for t in ax.get_legend().get_texts())
    assert "samples (N = 4000)" in labels and "sampled 5% / 95%" in labels and "delta 5% / 95%" in labels
    curve = [l for l in ax.get_lines() if len(l.get_xdata()) > 2][0]
    assert curve.get_xdata()[np.argmax(curve.get_ydata())] == pytest.approx(l10, abs=3 * B3 * sigma / 200)


def test_cli_distribution_prints_both_bands(k3_file, tmp_path, capsys):
    out = tmp_path / "d"
    code = main(["sweep", str(k3_file), "--distribution", str(k3_file), "--n", "500", "--seed", "1",
                 "--quantities", "l1,criticality", "--output", str(out), "--plot", str(tmp_path / "h.png")])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert "sampled 5%" in cap.out and "delta value" in cap.out and "P(subcritical, l1 > 0)" in cap.out
    assert "l_j = Re c_j / omega" in cap.out
    doc = json.loads((out / "margin.json").read_text())
    assert doc["n_samples"] == 500 and doc["seed"] == 1 and set(doc["stats"]) == {"l1"}
    assert (tmp_path / "h.png").stat().st_size > 1000 and (out / "delta" / "_sweep.json").exists()
    assert main(["sweep", str(k3_file), "--distribution", str(k3_file)]) == 2
    assert "--distribution needs the number of samples --n" in capsys.readouterr().err


# ---------------------------------------------------------------------- the model-1 identification
@pytest.fixture(scope="module")
def model1(tmp_path_factory, flutter_rig):
    from normalform.identify import authors_parametrisation, fit_free_decay, fit_lco_amplitudes

    fit = fit_free_decay(flutter_rig, datasets.flutter_rig_free_decay(), authors_parametrisation(flutter_rig, W_A))
    linear = fit.identified_model()
    nl = fit_lco_amplitudes(linear, datasets.flutter_rig_lcos(), "normal_form", order=3, k2_reference=750.67)
    mv = fit.model_values
    # free (r_a, c_a, c_h) -> model parameters (I_a, k_a, c_a, c_h): I_a = m_w (b r_a)^2, k_a = I_a w_a^2
    idx = [fit.names.index(n) for n in ("r_a", "c_a", "c_h")]
    C3 = fit.covariance_hac[np.ix_(idx, idx)]
    m_w, b, r_a = float(flutter_rig.defaults["m_w"]), float(flutter_rig.defaults["b"]), fit.value("r_a")
    dI = 2 * m_w * b * b * r_a
    T = np.array([[dI, 0, 0], [dI * W_A**2, 0, 0], [0, 1, 0], [0, 0, 1]])
    C = np.zeros((5, 5))
    C[:4, :4] = T @ C3 @ T.T
    J = nl.forward._l1.jac(*nl.u)  # d(k_a2, k_a3) / d(k_a2, l1); k_a2 held, so var(k_a3) = J11^2 var(l1)
    C[4, 4] = J[1, 1] ** 2 * nl.u_covariance[1, 1]
    names = ["I_a", "k_a", "c_a", "c_h", "k_a3"]
    values = [mv["I_a"], mv["k_a"], mv["c_a"], mv["c_h"], float(nl.estimate[1])]
    path = write_identified_model(
        tmp_path_factory.mktemp("model1") / "model1_identified.toml", linear.with_defaults(k_a2=750.67), names, values,
        C, method="free decay (authors' parametrisation, Newey-West covariance) + unstable LCO amplitudes "
                  "(order-3 normal form, k_a2 held at 750.67)")
    return {"path": path, "fit": fit, "nonlinear": nl}


def test_margin_distribution_on_the_model1_identification(model1, tmp_path):
    out = tmp_path / "m1"
    md = margin_distribution(None, model1["path"], 12, seed=0, quantities="hopf,l1,fold", workers=2, output=out,
                             continuation={"ntst": 20})
    text = str(md)
    assert "sampled 5%" in text and "delta value" in text and "LCO onset (fold) speed exceeded with 95 %" in text
    df = md.samples
    assert len(df) == 12 and md.n_failed == 0 and (df["error"] == "").all()
    assert df.attrs["normalform"]["executor"] == "local cluster"
    assert np.allclose(df["k_a"] / df["I_a"], W_A**2, rtol=1e-10)  # the tied pair moves together (rank-4 covariance)
    # delta sd of the flutter speed = identify's analytic sensitivity estimate (coloured-noise covariance)
    hp = model1["fit"].hopf()
    assert md.stats["hopf"]["delta"]["value"] == pytest.approx(hp.value, abs=1e-8)
    assert md.stats["hopf"]["delta"]["sd"] == pytest.approx(hp.value_std_hac, rel=2e-3)
    # the k_a3 part of the l1 gradient reproduces the LCO fit's l1 standard error
    g = np.array(md.stats["l1"]["delta"]["gradient"])
    assert abs(g[4]) * math.sqrt(md.identification.covariance[4, 4]) == pytest.approx(model1["nonlinear"].l1_std,
                                                                                       rel=1e-5)
    # sampled and delta-method bands side by side: each band brackets the other's centre
    for q in ("hopf", "l1", "fold"):
        s, d = md.stats[q]["sampled"], md.stats[q]["delta"]
        assert d["lo"] < s["median"] < d["hi"] and s["lo"] < d["value"] < s["hi"], q
        assert 0.4 < s["sd"] / d["sd"] < 2.0, q
    assert (df["fold"] < df["hopf"]).all() and md.p_subcritical["sampled"] == 1.0 and md.p_subcritical["delta"] > 0.99
    fe = md.fold_exceeded
    assert fe["sampled"] == pytest.approx(np.quantile(df["fold"], 0.05))
    assert fe["sampled"] < md.stats["fold"]["sampled"]["median"]
    assert fe["delta"] == pytest.approx(md.stats["fold"]["delta"]["value"] - 1.6448536269514722
                                        * md.stats["fold"]["delta"]["sd"])
    doc = json.loads((out / "margin.json").read_text())
    assert doc["identification"]["parameters"] == ["I_a", "k_a", "c_a", "c_h", "k_a3"]
    assert doc["fold_exceeded"]["sampled"] == pytest.approx(fe["sampled"])
    fig = md.plot("fold")
    assert any("exceeded with 95% probability" in t.get_text() for t in fig.axes[0].get_legend().get_texts())
