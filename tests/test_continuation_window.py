"""Continuation in a parameter window (AUTO's RL0/RL1), the wrong side, defective Hopf points,
and the condensed linear algebra against a dense solve.

The flutter rig is subcritical: cycles are born below the flutter speed U_f = 17.954 m/s,
fold at 14.68 m/s and return (stable) above U_f.  Its one-parameter branch is the
reference of tests/test_continuation.py (simulation, variational multipliers).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import normalform as nf
from normalform.cli import main
from normalform.continuation import WrongSideError, continue_from_hopf
from normalform.errors import DefectivePairError, OptionError

MODELS = Path(__file__).resolve().parent.parent / "models"
RIG = str(MODELS / "flutter_rig.py")


@pytest.fixture(scope="module")
def rig():
    return nf.load_model(MODELS / "flutter_rig.py")


def test_window_to_passes_the_fold_and_stops_at_the_hopf_value(rig):
    b = continue_from_hopf(rig, to=14.0)
    uf = b.hopf.value
    assert b.status == "complete"
    assert [s.kind for s in b.special_points] == ["HB", "LP", "EP"]
    assert b.folds[0].value == pytest.approx(14.682158, abs=1e-5)
    # the branch turned at the fold and ended at the other end of the window [14, U_f]
    assert b.values[-1] == pytest.approx(uf, abs=1e-9) and b.amplitudes[-1, 0] > b.folds[0].amplitude["h"]
    assert np.all((b.values >= 14.0) & (b.values <= uf + 1e-9))
    assert len(b) < 80 and list(b.diagnostics["window"]) == [14.0, pytest.approx(uf)]  # a tuple: results are read-only


def test_user_window_follows_the_branch_to_its_end(rig):
    b = continue_from_hopf(rig, window=(14.0, 18.5), values=[16.4])
    assert b.status == "complete" and b.values[-1] == pytest.approx(18.5, abs=1e-12)
    assert len(b.folds) == 1 and [round(s.value, 9) for s in b.special("UZ")] == [16.4, 16.4]
    with pytest.raises(OptionError, match="outside the window"):
        continue_from_hopf(rig, window=(18.0, 20.0))
    with pytest.raises(OptionError, match="not both"):
        continue_from_hopf(rig, to=14.0, window=(14.0, 18.0))
    with pytest.raises(OptionError, match="outside the window"):
        continue_from_hopf(rig, to=14.0, values=[19.0])


def test_wrong_side_is_an_error(rig):
    with pytest.raises(WrongSideError, match=r"U < 17\.954") as exc:
        continue_from_hopf(rig, to=20.0)
    b = exc.value.branch
    assert b.status == "wrong_side" and len(b) == 1 and b.special_points[0].kind == "HB"
    vdp = nf.load_model(MODELS / "van_der_pol.toml")  # supercritical: cycles for mu > 0 only
    with pytest.raises(WrongSideError, match="mu > 0"):
        continue_from_hopf(vdp, to=-1.0)
    assert continue_from_hopf(vdp, to=1.0).status == "complete"


def test_defective_hopf_point_says_what_applies(capsys):
    wang = nf.load_model(MODELS / "wang_airfoil.py")
    with pytest.raises(DefectivePairError, match="non-semi-simple") as exc:
        continue_from_hopf(wang, to=1.4)
    assert "Jordan" in str(exc.value) and "1:1 resonance" in str(exc.value)
    code = main(["continue", str(MODELS / "wang_airfoil.py"), "--to", "1.4"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err and "--hopf" in err


def test_command_line_window_semantics(tmp_path, capsys):
    out = tmp_path / "b.csv"
    assert main(["continue", RIG, "--to", "14", "-o", str(out)]) == 0
    rows = out.read_text().splitlines()
    assert rows[-1].startswith(f"{len(rows) - 2},EP,")
    capsys.readouterr()
    wrong = tmp_path / "w.csv"
    code = main(["continue", RIG, "--to", "20", "-o", str(wrong)])
    err = capsys.readouterr().err
    assert code == 2 and not wrong.exists()
    assert "--to" in err and "--window" in err and "Traceback" not in err and err.count("\n") == 1
    rep = tmp_path / "r.json"
    code = main(["report", RIG, "--format", "json", "--continue-to", "20", "-o", str(rep)])
    err = capsys.readouterr().err
    assert code == 2 and "--continue-to" in err and "no periodic orbits" in err
    assert main(["report", RIG, "--format", "json", "--continue-to", "14", "-o", str(rep)]) == 0
    doc = json.loads(rep.read_text())["continuation"]
    assert doc["status"] == "complete" and doc["folds"][0]["value"] == pytest.approx(14.682158, abs=1e-5)
    assert main(["continue", RIG, "--window", "14", "18.5", "-o", str(out)]) == 0


def test_condensed_and_sparse_solvers_give_the_same_branch():
    vdp = nf.load_model(MODELS / "van_der_pol.toml")
    a = continue_from_hopf(vdp, to=1.0, values=[0.5], solver="condensed")
    b = continue_from_hopf(vdp, to=1.0, values=[0.5], solver="sparse")
    assert a.diagnostics["solver"] == "condensed" and b.diagnostics["solver"] == "sparse"
    pa, pb = a.special("UZ")[0], b.special("UZ")[0]
    assert pa.period == pytest.approx(pb.period, rel=1e-10)
    np.testing.assert_allclose(a.amplitudes[pa.index], b.amplitudes[pb.index], rtol=1e-9)
    np.testing.assert_allclose(np.sort(np.abs(a.multipliers[pa.index])), np.sort(np.abs(b.multipliers[pb.index])),
                               atol=1e-9)


def test_condensed_solve_matches_a_dense_solve():
    from normalform.continuation._collocation import Collocation
    from normalform.continuation._condensation import CondensedLU
    from normalform.model import system_kernels
    from normalform.equilibria._hopf_point import parameter_vector

    s = nf.load_model(MODELS / "flutter_rig.py")
    rng = np.random.default_rng(3)
    mesh = np.sort(np.concatenate([[0.0, 1.0], rng.random(11)]))
    c = Collocation(system_kernels(s), parameter_vector(s), s.parameter_names.index("U"), mesh, 3)
    u = 0.1 * rng.standard_normal(c.size)
    u[-2:] = (0.41, 17.0)
    pg = rng.standard_normal(c.size - 2)
    border = np.vstack([np.append(pg, [0.0, 0.0]), rng.standard_normal(c.size)])
    J = np.vstack([c.jacobian(u, pg).toarray(), border[1]])
    r = rng.standard_normal(c.size)
    _, lu = c.condensed(u, border)
    x = lu.solve(r)
    np.testing.assert_allclose(x, np.linalg.solve(J, r), rtol=0, atol=1e-10 * np.abs(x).max())
    np.testing.assert_allclose(lu.monodromy, c.monodromy(u), atol=1e-12)
    # negative control: one wrong block entry is seen by the same comparison
    X, T, p = c.split(u)
    _, C, G = c.blocks(X, T, c.params(p), (c.pindex,))
    C[3, 2, 5] += 1e-3
    n = c.n
    bad = CondensedLU(C[:, :, :n], C[:, :, n:], G, border).solve(r)
    assert np.abs(bad - np.linalg.solve(J, r)).max() > 1e-6 * np.abs(x).max()
