"""Two-parameter curves: Hopf curves (GH, BT, ZH, HH) and folds of cycles (from a fold, from a Bautin point).

References, each independent of the code under test:

* closed forms: the Bautin normal form (models/bautin.toml: Hopf curve mu1 = 0, l1 = 2 mu2,
  l2 = -4, fold of cycles mu1 = -mu2^2/4 with r^2 = mu2/2 and period 2 pi), the
  Bogdanov-Takens normal form (models/bogdanov_takens.toml: Hopf curve beta1 = -beta2^2,
  omega^2 = -2 beta2, ending at (0, 0)), the Brusselator (Hopf curve B = 1 + A^2, omega = A,
  l1 = -(A^2 + 2) / (2 A (2 A^2 + 1)) from Kuznetsov's formula with <q,q> = 1, and
  Re c2 = -1/54 at A = 1, -16/81 at A = 2 from the order-5 normal form);
* the one-parameter Hopf search (hopf_points: a sweep of eigenvalues refined by Newton on
  the complex defining system) at fixed values of the second parameter;
* the symbolic order-5 normal form (centre manifold, normal_form) for l2 at the Bautin point;
* one-parameter continuation of cycles (the fold located by the tangent test) at fixed
  values of the second parameter, for the fold-of-cycles curve;
* the flutter rig's l1 = 8.41498836514642e-7 k_a2^2 - 4.5500633998122e-5 k_a3 (the symbolic
  order-3 normal form with k_a2, k_a3 kept symbolic).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import normalform as nf
from normalform import System
from normalform.cli import main
from normalform.continuation import (
    CurveError,
    WrongSideError,
    continue_fold_of_cycles,
    continue_from_hopf,
    continue_hopf_curve,
    plot_curves,
)
from normalform.equilibria import hopf_points

MODELS = Path(__file__).resolve().parent.parent / "models"
L1_KA2, L1_KA3 = 8.41498836514642e-7, -4.5500633998122e-5  # rig: l1 = L1_KA2 k_a2^2 + L1_KA3 k_a3
K_A2 = 750.67
K_A3_GH = -L1_KA2 * K_A2 ** 2 / L1_KA3  # 10421.59...


@pytest.fixture(scope="module")
def rig():
    return nf.load_model(MODELS / "flutter_rig.py")


@pytest.fixture(scope="module")
def rig_k_a3(rig):
    return continue_hopf_curve(rig, second="k_a3", window=(3000.0, 12000.0), values=[5007.38])


@pytest.fixture(scope="module")
def bautin():
    return nf.load_model(MODELS / "bautin.toml")


@pytest.fixture(scope="module")
def bautin_hopf_curve(bautin):
    return continue_hopf_curve(bautin, second="mu2", window=(-1.0, 1.0), lyapunov_order=2)


# ---------------------------------------------------------------------- Hopf curves: closed forms
def test_brusselator_hopf_curve_and_lyapunov_coefficients_along_it():
    s = nf.load_model(MODELS / "brusselator.toml")
    c = continue_hopf_curve(s, second="A", to=2.0, lyapunov_order=2, values=[1.5])
    assert c.status == "complete" and c.parameters == ("B", "A")
    A, B = c["A"], c["B"]
    assert A[0] == pytest.approx(1.0) and A[-1] == pytest.approx(2.0, abs=1e-12) and len(c) > 5
    np.testing.assert_allclose(B, 1 + A ** 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c["omega"], A, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c["l1"], -(A ** 2 + 2) / (2 * A * (2 * A ** 2 + 1)), rtol=1e-10)
    assert c["l2"][0] == pytest.approx(-1 / 54, rel=1e-9)  # l2 = Re c2 / omega, omega = A
    assert c["l2"][-1] == pytest.approx(-16 / 81 / 2, rel=1e-9)
    uz = c.special("UZ")
    assert len(uz) == 1 and uz[0]["A"] == pytest.approx(1.5, abs=1e-12) and uz[0]["B"] == pytest.approx(3.25)
    assert not c.special("GH") and not c.special("BT")


def test_hopf_curve_ends_at_bogdanov_takens():
    s = nf.load_model(MODELS / "bogdanov_takens.toml")
    c = continue_hopf_curve(s, second="beta2", to=1.0)
    assert c.status == "bogdanov_takens" and "Bogdanov-Takens" in c.message
    b1, b2 = c["beta1"], c["beta2"]
    np.testing.assert_allclose(b1, -b2 ** 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c["kappa"], -2 * b2, rtol=0, atol=1e-12)
    bt = c.special("BT")
    assert len(bt) == 1 and bt[0].index == len(c) - 1
    assert abs(bt[0]["beta1"]) < 1e-10 and abs(bt[0]["beta2"]) < 1e-10
    assert np.all(b2 <= 1e-10)  # it never continues past BT (onto the neutral saddles)
    ev = np.asarray(bt[0].data["eigenvalues"])
    assert np.abs(ev).max() < 1e-4  # double zero (a Jordan block: eigenvalues ~ sqrt of the residual)


def test_bautin_normal_form_hopf_curve(bautin_hopf_curve):
    c = bautin_hopf_curve
    assert c.status == "complete"
    np.testing.assert_allclose(c["mu1"], 0.0, atol=1e-13)
    np.testing.assert_allclose(c["l1"], 2 * c["mu2"], atol=1e-12)
    np.testing.assert_allclose(c["l2"], -4.0, rtol=1e-10)
    gh = c.special("GH")
    assert len(gh) == 1 and abs(gh[0]["mu2"]) < 1e-12 and gh[0].data["l2"] == pytest.approx(-4.0, rel=1e-10)
    crit = c.criticality
    assert set(crit[c["mu2"] < -1e-9]) == {"supercritical"} and set(crit[c["mu2"] > 1e-9]) == {"subcritical"}


def test_zero_hopf_and_double_hopf_are_located():
    # fold-Hopf: equilibria (0, 0, z0) with z0^2 = -nu, oscillator eigenvalues mu + z0 +- i, the
    # third eigenvalue 2 z0: the Hopf curve is nu = -mu^2 (z0 = -mu), with a zero-Hopf point at (0, 0)
    zh = System.from_equations(["x", "y", "z"], ["(mu + z)*x - y", "x + (mu + z)*y", "nu + z**2 - (x**2 + y**2)"],
                               {"mu": 1, "nu": -1}, name="zero_hopf")
    hp = hopf_points(zh, "mu", (0.5, 1.5), guess=[0, 0, -1])[0]
    c = continue_hopf_curve(zh, hp, second="nu", to=1.0, first_window=(-1.0, 1.5))
    # nu turns back at 0 and returns to its start value -1 (the window's other end), at mu = -1
    assert c.status == "complete" and c["mu"][-1] == pytest.approx(-1.0, abs=1e-9)
    np.testing.assert_allclose(c["nu"], -c["mu"] ** 2, rtol=0, atol=1e-12)
    z = c.special("ZH")
    assert len(z) == 1 and abs(z[0]["nu"]) < 1e-12 and abs(z[0]["mu"]) < 1e-10
    ev = np.asarray(z[0].data["eigenvalues"])
    assert np.min(np.abs(ev)) < 1e-10 and np.sum(np.abs(np.abs(ev.imag) - 1) < 1e-9) == 2
    assert not c.special("HH")
    # double Hopf: a second oscillator whose damping nu crosses zero (frequency sqrt 2)
    hh = System.from_equations(
        ["x1", "y1", "x2", "y2"],
        ["mu*x1 - y1 - x1*(x1**2+y1**2)", "x1 + mu*y1 - y1*(x1**2+y1**2)",
         "nu*x2 - w*y2 - x2*(x2**2+y2**2)", "w*x2 + nu*y2 - y2*(x2**2+y2**2)"],
        {"mu": 0, "nu": -1, "w": "sqrt(2)"}, name="hh")
    hp = hopf_points(hh, "mu", (-0.5, 0.5), guess=[0, 0, 0, 0])[0]
    c = continue_hopf_curve(hh, hp, second="nu", to=1.0)
    h = c.special("HH")
    assert len(h) == 1 and abs(h[0]["nu"]) < 1e-12
    others = np.sort(np.abs(np.asarray(h[0].data["eigenvalues"]).imag))
    np.testing.assert_allclose(others, [1, 1, np.sqrt(2), np.sqrt(2)], atol=1e-9)
    assert not c.special("ZH")


# ---------------------------------------------------------------------- Hopf curves: the flutter rig
def test_flutter_boundary_matches_one_parameter_hopf_points(rig):
    c = continue_hopf_curve(rig, second="k_a", window=(40.0, 70.0), values=[45.0, 50.0, 60.0, 65.0])
    assert c.status == "complete"
    assert c["k_a"].min() == pytest.approx(40.0, abs=1e-12) and c["k_a"].max() == pytest.approx(70.0, abs=1e-12)
    assert len(c) >= 8 and [s.kind for s in c.special_points].count("UZ") == 4
    for U, ka in c.values:
        hp = hopf_points(rig, "U", (5.0, 35.0), parameter_values={"k_a": ka})[0]
        assert U == pytest.approx(hp.value, rel=1e-8), ka
    # and the frequency along the curve is the Hopf frequency there
    hp = hopf_points(rig, "U", (5.0, 35.0), parameter_values={"k_a": 70.0})[0]
    assert c["omega"][np.argmax(c["k_a"])] == pytest.approx(hp.omega, rel=1e-10)


def test_flutter_criticality_boundary_is_a_bautin_point(rig, rig_k_a3):
    c = rig_k_a3
    hp = nf.hopf_point(rig)
    np.testing.assert_allclose(c["U"], hp.value, rtol=1e-12)  # the nonlinearity leaves the flutter speed alone
    np.testing.assert_allclose(c["l1"], L1_KA2 * K_A2 ** 2 + L1_KA3 * c["k_a3"], rtol=0, atol=1e-10)
    gh = c.special("GH")
    assert len(gh) == 1
    assert gh[0]["k_a3"] == pytest.approx(K_A3_GH, rel=1e-8)
    assert gh[0]["k_a3"] == pytest.approx(10421.6, abs=0.05)
    # l2 there, against the symbolic order-5 normal form of the model at that point
    at = rig.with_defaults(k_a3=gh[0]["k_a3"])
    l2_sym = nf.normal_form(at, 5, hopf=nf.hopf_point(at)).lyapunov_value(2)
    assert gh[0].data["l2"] == pytest.approx(l2_sym, rel=1e-8)
    assert gh[0].data["l2"] < 0  # large LCOs are stable: the fold of cycles lies at l1 > 0
    # negative control: 1 % off in k_a3 is caught by both checks
    off = rig.with_defaults(k_a3=1.01 * gh[0]["k_a3"])
    assert abs(nf.normal_form(off, 3, hopf=nf.hopf_point(off)).lyapunov_value(1)) > 1e-3
    crit = c.criticality
    assert set(crit[c["k_a3"] < K_A3_GH - 1]) == {"subcritical"}
    assert set(crit[c["k_a3"] > K_A3_GH + 1]) == {"supercritical"}


# ---------------------------------------------------------------------- folds of cycles
def test_bautin_normal_form_fold_of_cycles_from_the_bautin_point(bautin_hopf_curve):
    gh = bautin_hopf_curve.special("GH")[0]
    lpc = continue_fold_of_cycles(gh, to=1.0)
    assert lpc.status == "complete" and lpc.kind == "fold_of_cycles"
    mu1, mu2 = lpc["mu1"], lpc["mu2"]
    assert mu2[-1] == pytest.approx(1.0, abs=1e-12) and np.all(mu2 >= 0)
    np.testing.assert_allclose(mu1, -mu2 ** 2 / 4, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lpc.states[1:, 0], np.sqrt(mu2[1:] / 2), rtol=0, atol=1e-10)  # r^2 = mu2 / 2
    np.testing.assert_allclose(lpc["period"][1:], 2 * np.pi, rtol=1e-10)
    assert lpc.special_points[0].kind == "GH" and lpc.special_points[0].index == 0
    # the l2 < 0 side: the fold of cycles lives where l1 = 2 mu2 > 0; the other side is refused
    with pytest.raises(WrongSideError, match="no fold of cycles emanates"):
        continue_fold_of_cycles(gh, to=-1.0)


def test_bautin_normal_form_fold_of_cycles_from_a_fold_ends_at_the_bautin_point(bautin):
    b = continue_from_hopf(bautin, window=(-1.0, 0.0))
    assert b.folds and b.folds[0].value == pytest.approx(-0.25, abs=1e-9)
    lpc = continue_fold_of_cycles(b, second="mu2", window=(0.0, 2.0))
    assert lpc.status == "bautin"
    np.testing.assert_allclose(lpc["mu1"], -lpc["mu2"] ** 2 / 4, rtol=0, atol=1e-12)
    end = [s for s in lpc.special_points if s.kind == "GH"]
    assert len(end) == 1 and end[0].data["extrapolated"]
    assert abs(end[0]["mu1"]) < 1e-8 and abs(end[0]["mu2"]) < 1e-6
    assert [s.kind for s in lpc.special_points if s.kind in ("EP", "LPC")] == ["EP", "LPC"]


def test_flutter_fold_of_cycles_curve(rig, rig_k_a3):
    """Through the measured fold (k_a3 = 5007.38, U = 14.68216), ending at the Bautin point."""
    gh = rig_k_a3.special("GH")[0]
    lpc = continue_fold_of_cycles(gh, to=5007.38, values=[8000.0])
    assert lpc.status == "complete"
    ep = lpc.special("EP")[0]
    assert ep["k_a3"] == pytest.approx(5007.38, abs=1e-9)
    assert ep["U"] == pytest.approx(14.68216, abs=5e-6)
    # independent: the fold of the one-parameter branch of cycles at the same k_a3 values
    for k_a3 in (5007.38, 8000.0):
        pt = [s for s in lpc.special_points if s.kind in ("EP", "UZ") and abs(s["k_a3"] - k_a3) < 1e-6][0]
        b = continue_from_hopf(rig, parameter_values={"k_a3": k_a3}, to=12.0)
        assert b.folds, k_a3
        assert pt["U"] == pytest.approx(b.folds[0].value, rel=1e-8), k_a3
        assert pt.data["amplitude"]["h"] == pytest.approx(b.folds[0].amplitude["h"], rel=1e-6)
    # and from that fold back up: it ends at the Bautin point of the Hopf curve
    b = continue_from_hopf(rig, to=14.0)
    up = continue_fold_of_cycles(b, second="k_a3", to=12000.0)
    assert up.status == "bautin"
    end = up.special("GH")[0]
    assert end["k_a3"] == pytest.approx(gh["k_a3"], rel=2e-5)
    assert end["U"] == pytest.approx(gh["U"], rel=1e-6)
    assert up["k_a3"].max() < gh["k_a3"] and np.all(up["U"] < gh["U"])


# ---------------------------------------------------------------------- output
def test_plot_shows_criticality_segments_and_points(rig_k_a3, bautin_hopf_curve):
    import matplotlib

    matplotlib.use("Agg")
    c = rig_k_a3
    gh = c.special("GH")[0]
    fig = plot_curves([c])
    ax = fig.axes[0]
    hopf = [ln for ln in ax.lines if str(ln.get_gid()).startswith("hopf-")]
    dashed = [ln for ln in hopf if ln.get_linestyle() == "--"]
    solid = [ln for ln in hopf if ln.get_linestyle() == "-"]
    assert len(dashed) == 1 and len(solid) == 1
    yd, ys = dashed[0].get_ydata(), solid[0].get_ydata()
    # subcritical (dashed) below the Bautin point, supercritical (solid) above; they meet there
    assert yd.min() == pytest.approx(3000.0) and yd.max() == pytest.approx(gh["k_a3"], rel=1e-12)
    assert ys.min() == pytest.approx(gh["k_a3"], rel=1e-12) and ys.max() == pytest.approx(12000.0)
    np.testing.assert_allclose(np.concatenate([dashed[0].get_xdata(), solid[0].get_xdata()]), gh["U"], rtol=1e-12)
    marks = [ln for ln in ax.lines if ln.get_gid() == "point-GH"]
    assert len(marks) == 1
    np.testing.assert_allclose(marks[0].get_xydata()[0], [gh["U"], gh["k_a3"]], rtol=1e-12)
    assert ax.get_xlabel() == "U" and ax.get_ylabel() == "k_a3"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "Hopf, subcritical (l1 > 0)" in labels and "Hopf, supercritical (l1 < 0)" in labels
    # with a fold-of-cycles curve: a dash-dotted line ending at the GH marker
    lpc = continue_fold_of_cycles(bautin_hopf_curve.special("GH")[0], to=0.5)
    fig = plot_curves([bautin_hopf_curve, lpc])
    ax = fig.axes[0]
    f = [ln for ln in ax.lines if ln.get_gid() == "fold_of_cycles"]
    assert len(f) == 1 and f[0].get_linestyle() == "-."
    np.testing.assert_allclose(f[0].get_xydata()[0], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(f[0].get_xydata()[-1], [-0.0625, 0.5], atol=1e-12)


def test_json_and_csv_of_a_curve(tmp_path, bautin_hopf_curve):
    c = bautin_hopf_curve
    doc = json.loads(c.to_json(tmp_path / "c.json"))
    assert doc["curve"] == "hopf" and doc["parameters"] == ["mu1", "mu2"]
    p = doc["points"][0]
    assert {"mu1", "mu2", "omega", "l1", "l2", "criticality", "label"} <= set(p)
    gh = [s for s in doc["special_points"] if s["type"] == "GH"][0]
    assert gh["l2"] == pytest.approx(-4.0) and {"mu1", "mu2"} <= set(gh)
    rows = list(csv.DictReader(c.to_csv(tmp_path / "c.csv").open()))
    assert len(rows) == len(c) and "GH" in {r["label"] for r in rows}


def test_curve_command_line(tmp_path, capsys):
    out = tmp_path / "lpc.json"
    png = tmp_path / "lpc.png"
    code = main(["curve", "fold-of-cycles", str(MODELS / "bautin.toml"), "--second", "mu2", "--to", "1",
                 "--start", "bautin", "--bautin-window", "-1", "1", "-o", str(out), "--plot", str(png)])
    assert code == 0
    doc = json.loads(out.read_text())
    assert doc["curve"] == "fold_of_cycles" and doc["parameters"] == ["mu1", "mu2"]
    pts = doc["points"]
    assert {"mu1", "mu2", "period", "amplitude"} <= set(pts[-1]) and set(pts[-1]["amplitude"]) == {"x", "y"}
    assert pts[-1]["mu1"] == pytest.approx(-0.25, abs=1e-10)
    assert [s["type"] for s in doc["special_points"]][0] == "GH"
    assert png.stat().st_size > 1000
    csv_out = tmp_path / "h.csv"
    code = main(["curve", "hopf", str(MODELS / "brusselator.toml"), "--second", "A", "--to", "2", "-o", str(csv_out)])
    assert code == 0
    rows = list(csv.DictReader(csv_out.open()))
    assert float(rows[-1]["B"]) == pytest.approx(5.0) and float(rows[-1]["omega"]) == pytest.approx(2.0)
    capsys.readouterr()
    # errors: one line, status 2, nothing written
    bad = tmp_path / "bad.json"
    code = main(["curve", "fold-of-cycles", str(MODELS / "bautin.toml"), "--second", "mu2", "--to", "-1",
                 "--start", "bautin", "--bautin-window", "-1", "1", "-o", str(bad)])
    err = capsys.readouterr().err
    assert code == 2 and "no fold of cycles emanates" in err and not bad.exists()
    code = main(["curve", "fold-of-cycles", str(MODELS / "bautin.toml"), "--second", "mu2", "--to", "1",
                 "--start", "bautin"])
    assert code == 2 and "--bautin-window" in capsys.readouterr().err
    code = main(["curve", "hopf", str(MODELS / "bautin.toml"), "--second", "mu2", "--to", "1", "--plot", "x.xyz"])
    assert code == 2 and "--plot" in capsys.readouterr().err


def test_curve_errors_keep_the_computed_part(bautin):
    with pytest.raises(CurveError) as exc:
        continue_hopf_curve(bautin, second="mu2", to=-1.0, max_steps=2)
    assert exc.value.curve is not None and exc.value.curve.status == "max_steps" and len(exc.value.curve) == 3
