"""The command-line interface: report formats, JSON keys, errors, help."""

import json
import subprocess
import sys

import pytest

from normalform.cli import main

from conftest import MODELS, ROOT
from reference import FLUTTER_RIG as RIG


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_report_json_keys_flutter_rig(capsys):
    code, out, _ = run(capsys, "report", str(MODELS / "flutter_rig.py"), "--format", "json")
    assert code == 0
    doc = json.loads(out)
    assert doc["model"] == "flutter_rig"
    assert "<q,q> = 1" in doc["convention"] and "l_j = Re c_j / omega" in doc["convention"]
    h = doc["hopf"]
    assert set(["parameter", "value", "omega", "equilibrium", "eigenvalues", "transversality"]) <= set(h)
    assert h["parameter"] == "U"
    assert h["value"] == pytest.approx(RIG["flutter_speed"], rel=1e-4)
    assert h["omega"] == pytest.approx(RIG["flutter_omega"], rel=1e-4)
    assert h["transversality"] == pytest.approx(RIG["eigenvalue_derivative"].real, rel=1e-3)
    assert set(h["equilibrium"]) == {"h", "h_dot", "alpha", "alpha_dot", "w", "w_dot"}
    assert len(h["eigenvalues"]) == 6 and all(len(e) == 2 for e in h["eigenvalues"])


def test_report_set_override(capsys):
    code, out, _ = run(capsys, "report", str(MODELS / "flutter_rig.py"), "--format", "json", "--set", "k_a=54.1223")
    assert json.loads(out)["hopf"]["value"] == pytest.approx(RIG["flutter_speed_printed_digits"], abs=1e-4)


def test_report_several_hopf_points(tmp_path, capsys):
    p = tmp_path / "two.toml"
    p.write_text(
        'states = ["x", "y"]\n[parameters]\nr = 0.5\n[equations]\n'
        'x = "r*(2 - r)*x - y - (x**2 + y**2)*x"\ny = "x + r*(2 - r)*y - (x**2 + y**2)*y"\n'
        '[hopf]\nparameter = "r"\nbracket = [-1.0, 3.0]\n'
    )
    code, out, _ = run(capsys, "report", str(p), "--format", "json")
    doc = json.loads(out)
    assert doc["hopf"]["value"] == pytest.approx(0, abs=1e-12)
    assert [round(h["value"], 10) for h in doc["hopf_points"]] == [0.0, 2.0]


def test_report_markdown_and_latex(capsys, tmp_path):
    code, out, _ = run(capsys, "report", str(MODELS / "brusselator.toml"))
    assert code == 0 and "# normalform report: brusselator" in out and "**Convention.**" in out
    target = tmp_path / "r.tex"
    code, out, err = run(capsys, "report", str(MODELS / "wang_airfoil.py"), "--format", "tex", "--output", str(target))
    tex = target.read_text()
    assert code == 0 and "wrote" in err
    assert tex.startswith("\\documentclass") and "\\end{document}" in tex
    assert "Non-semi-simple" in tex and "Convention" in tex


def test_report_defective_json(capsys):
    code, out, _ = run(capsys, "report", str(MODELS / "wang_airfoil.py"), "--format", "json")
    h = json.loads(out)["hopf"]
    assert h["kind"] == "non-semi-simple" and h["transversality"] is None
    assert h["value"] == pytest.approx(1.3256773153362045, abs=1e-12)


def test_cli_errors_are_one_line(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('states = ["x"]\n[equations]\nx = "-k*x"\n')
    code, out, err = run(capsys, "report", str(bad))
    assert code == 2 and err.startswith("normalform: error:") and "'k'" in err
    code, _, err = run(capsys, "report", str(MODELS / "flutter_rig.py"), "--parameter", "speed")
    assert code == 2 and "'speed' is not a parameter" in err
    code, _, err = run(capsys, "report", str(MODELS / "flutter_rig.py"), "--bracket", "5", "10")
    assert code == 2 and "no complex pair crosses" in err


def test_help_documents_report():
    res = subprocess.run([sys.executable, "-m", "normalform", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0 and "report" in res.stdout and "model files" in res.stdout
    res = subprocess.run([sys.executable, "-m", "normalform", "report", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0 and "--format" in res.stdout


def test_readme_commands_match_ci():
    """.ci/run must run the README's test command; the README gives exactly two set-up commands."""
    readme = (ROOT / "README.md").read_text()
    block = readme.split("<!-- setup -->")[1].split("<!-- /setup -->")[0]
    cmds = [line.strip() for line in block.splitlines() if line.strip() and not line.strip().startswith("```")]
    assert len(cmds) == 2
    assert "normalform report models/flutter_rig.py" in cmds[0]
    assert "pytest" in cmds[1]
    ci = (ROOT / ".ci" / "run").read_text()
    assert cmds[1] in ci


def test_report_normal_form_keys(capsys):
    code, out, _ = run(capsys, "report", str(MODELS / "flutter_rig.py"), "--format", "json",
                       "--symbolic", "k_a2,k_a3", "--order", "5")
    doc = json.loads(out)
    assert doc["criticality"] == "subcritical"
    l1 = doc["lyapunov"]["l1"]
    assert "k_a2**2" in l1["expr"] and "k_a3" in l1["expr"]
    # value at the defaults k_a2 = 750.67, k_a3 = 5007.38 from the independently recomputed polynomial
    assert l1["value"] == pytest.approx(RIG["l1_k_a3"] * RIG["k_a3"] + RIG["l1_k_a2_squared"] * RIG["k_a2"] ** 2, rel=2e-4)
    assert "l2" in doc["lyapunov"]
    assert doc["lco"]["side"] == "below"
    assert set(doc["lco"]["amplitude_coefficient"]) == {"h", "h_dot", "alpha", "alpha_dot", "w", "w_dot"}
    assert doc["normal_form"]["kind"] == "classical" and doc["normal_form"]["symbolic"] == ["k_a2", "k_a3"]


def test_report_simplest_normal_form(capsys):
    code, out, _ = run(capsys, "report", str(MODELS / "brusselator.toml"), "--format", "json",
                       "--normal-form", "simplest", "--order", "5")
    doc = json.loads(out)
    assert code == 0 and doc["normal_form"]["kind"] == "simplest"
    assert doc["classical_normal_form"]["kind"] == "classical"
    code, out, _ = run(capsys, "report", str(MODELS / "brusselator.toml"), "--normal-form", "simplest")
    assert "## Simplest normal form" in out and "## Normal form" in out


def test_report_defective_has_no_normal_form(capsys):
    code, out, _ = run(capsys, "report", str(MODELS / "wang_airfoil.py"), "--format", "json")
    assert "not applicable" in json.loads(out)["normal_form"]["status"]


def test_report_includes_the_fold(capsys):
    """`report --continue-to` continues the LCO branch: the flutter rig folds near 14.68 m/s."""
    code, out, _ = run(capsys, "report", str(MODELS / "flutter_rig.py"), "--format", "json", "--continue-to", "14")
    folds = json.loads(out)["continuation"]["folds"]
    assert len(folds) == 1 and folds[0]["value"] == pytest.approx(RIG["fold_speed"], abs=0.05)
    code, out, _ = run(capsys, "report", str(MODELS / "flutter_rig.py"), "--continue-to", "14")
    assert "fold of cycles at U = 14.68" in out
