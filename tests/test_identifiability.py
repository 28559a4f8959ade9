"""Unidentified coefficients are flagged, and the command line shows warnings as one plain line.

The identification case: data made with k_a2 = 0 and fitted with (k_a2, k_a3) by the normal-form
forward model; k_a2's true value is zero, so its estimate is noise with a standard error far above
it (and k_a3 is dragged along).  Negative control: the same data fitted with k_a3 alone are
identified and nothing is flagged.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import normalform as nf
from normalform.errors import IdentifiabilityWarning
from normalform.identify import BranchForward, identify_run, simulate_free_decay

ROOT = Path(__file__).resolve().parent.parent
Q = "2*pi*rho*0.15"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    sec = nf.System.from_mechanical(
        ["h", "alpha"], M=[[17.5, 0.19], [0.19, 0.18]], D=[[f"c_h + {Q}*U", 0], [f"-0.05*{Q}*U", "c_a"]],
        K=[["k_h", f"{Q}*U**2"], [0, f"k_a - 0.05*{Q}*U**2"]], N=[0, "k_a2*alpha**2 + k_a3*alpha**3"],
        ordering="interleaved", parameters={"k_h": 3529.4, "c_h": 14.6, "k_a": 54.11, "c_a": 0.56, "rho": 1.204,
                                            "k_a2": 0.0, "k_a3": 5000.0, "U": 15.0},
        hopf={"parameter": "U", "bracket": (5.0, 25.0)}, name="typical_section")
    folder = tmp_path_factory.mktemp("ident")
    rec = simulate_free_decay(sec, {}, {"h": 0.01, "alpha": 0.02}, N=2000, Ts=2e-3, noise=(1e-5, 1e-4), rng=0,
                              method="expm")
    np.savetxt(folder / "free_decay.csv", np.column_stack([rec.t, rec.y]), delimiter=",",
               header="t_s,heave_m,pitch_rad", comments="")
    U = np.array([11.0, 11.4, 11.8, 12.1])
    A = BranchForward(sec, ["k_a3"]).unstable([-8000.0], U).amplitude * [1.01, 0.99, 1.005, 0.995]
    np.savetxt(folder / "lco.csv", np.column_stack([U, A, [2.37, 2.375, 2.38, 2.385]]), delimiter=",",
               header="wind_speed_m_s,heave_amp_cbc_m,frequency_cbc_hz", comments="")
    return sec, folder / "free_decay.csv", folder / "lco.csv"


def _run(files, structure):
    sec, fd, lco = files
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run = identify_run(sec, fd, lco, structure=structure, forward="normal-form", calibration="none",
                           profile=False, predict_at=[11.0])
    return run, [w for w in caught if issubclass(w.category, IdentifiabilityWarning)]


def test_a_coefficient_the_data_do_not_fix_is_flagged(files):
    run, caught = _run(files, ["k_a2", "k_a3"])
    # the flag is the stated rule, checked against the run's own numbers
    for n in run.structure:
        value, std = run.nonlinear_value(n)
        assert (n in run.not_identified) == (not std <= abs(value))
    assert "k_a2" in run.not_identified
    assert len(caught) == 1 and "k_a2" in str(caught[0].message) and "not identified" in str(caught[0].message)
    doc = run.to_dict()["nonlinear"]
    assert doc["not_identified"] == list(run.not_identified)
    assert doc["parameters"]["k_a2"]["identified"] is False
    assert "Not identified by these data" in run.to_markdown()


def test_negative_control_an_identified_coefficient_is_not_flagged(files):
    run, caught = _run(files, ["k_a3"])
    value, std = run.nonlinear_value("k_a3")
    assert std < abs(value) and run.not_identified == () and caught == []
    assert run.to_dict()["nonlinear"]["parameters"]["k_a3"]["identified"] is True
    assert "Not identified" not in run.to_markdown()


def test_command_line_warnings_are_one_line_without_a_source_path():
    """A model whose equilibrium branch folds warns; the CLI prints it as one line (``--debug``: Python's form)."""
    cmd = [sys.executable, "-m", "normalform", "report", str(ROOT / "models" / "cstr.toml")]
    plain = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert plain.returncode == 0
    lines = [ln for ln in plain.stderr.splitlines() if "EquilibriumWarning" in ln]
    assert lines and all(ln.startswith("normalform: warning (EquilibriumWarning): the equilibrium branch folds")
                         for ln in lines)
    assert ".py:" not in plain.stderr and "hopf_points(" not in plain.stderr
    debug = subprocess.run(cmd + ["--debug"], capture_output=True, text=True, cwd=ROOT)
    assert "_report.py:" in debug.stderr  # the negative control: Python's own format names the source


def test_command_line_warnings_can_still_be_recorded(monkeypatch):
    """Only the format changes: a warning raised inside a command is recorded by pytest.warns around main()."""
    from normalform import cli

    def handler(args):
        warnings.warn("a test warning", UserWarning)
        return 0

    monkeypatch.setattr(cli, "_handler", lambda name: handler)
    with pytest.warns(UserWarning, match="a test warning"):
        assert cli.main(["report", str(ROOT / "models" / "cstr.toml")]) == 0
    # unrecorded (outside pytest's capture: the subprocess test above), the CLI's format is one line
    line = cli._format_warning(UserWarning("a test\nwarning"), UserWarning, "/some/path/x.py", 3)
    assert line == "normalform: warning (UserWarning): a test warning\n"
