"""The ``continue`` subcommand (normalform/cli/_continue.py), driven through argparse."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np
import pytest

import normalform as nf
from normalform.continuation import ContinuationError
from normalform.cli._arguments import add_continue_command, add_report_arguments
from normalform.cli._continue import report_continuation, run_continue
from reference import FLUTTER_RIG as RIG

MODELS = Path(__file__).resolve().parent.parent / "models"


def parse(argv):
    parser = argparse.ArgumentParser(prog="normalform")
    sub = parser.add_subparsers(dest="command")
    add_continue_command(sub)
    other = sub.add_parser("report")
    add_report_arguments(other)
    other.add_argument("model")
    return parser.parse_args(argv)


def test_continue_writes_csv_and_plot(tmp_path, capsys):
    out = tmp_path / "vdp.csv"
    png = tmp_path / "vdp.png"
    args = parse(["continue", str(MODELS / "van_der_pol.toml"), "--to", "1", "--values", "0.25",
                  "-o", str(out), "--plot", str(png)])
    assert run_continue(args) == 0
    rows = list(csv.DictReader(out.open()))
    assert rows[0]["label"] == "HB" and rows[-1]["label"] == "EP"
    assert float(rows[-1]["mu"]) == pytest.approx(1.0)
    uz = [r for r in rows if r["label"] == "UZ"][0]
    # x amplitude ~ 2 sqrt(mu) near the Hopf point (closed form, tests/reference/README.md); at mu = 0.25 within 1 %
    assert float(uz["amp_x"]) == pytest.approx(2 * np.sqrt(0.25), rel=1e-2)
    assert png.stat().st_size > 1000
    assert "status complete" in capsys.readouterr().err


def test_continue_flutter_json_has_the_fold(tmp_path):
    out = tmp_path / "flutter.json"
    args = parse(["continue", str(MODELS / "flutter_rig.py"), "--to", "16.4", "--bracket", "14", "19",
                  "--set", "k_a2=750.67", "--set", "k_a3=5007.38", "-o", str(out)])
    assert run_continue(args) == 0
    doc = json.loads(out.read_text())
    # the first crossing of 16.4 is on the unstable branch (about 10.5 mm heave), before the fold
    assert doc["points"][-1]["amp_h"] == pytest.approx(RIG["unstable_heave_at_16_4"], abs=3e-4)
    assert not doc["points"][-1]["stable"]
    assert not [s for s in doc["special_points"] if s["kind"] == "LP"]


def test_continue_failure_still_writes_partial_branch(tmp_path):
    out = tmp_path / "part.csv"
    # the flutter branch folds at 14.68 m/s, below the bracket: it leaves at 15
    args = parse(["continue", str(MODELS / "flutter_rig.py"), "--window", "10", "20", "--bracket", "15", "25",
                  "-o", str(out)])
    with pytest.raises(ContinuationError, match="left the bracket.*written") as exc:
        run_continue(args)
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == len(exc.value.branch) > 5
    assert rows[-1]["label"] == "EP" and float(rows[-1]["U"]) == pytest.approx(15.0)
    args = parse(["continue", str(MODELS / "van_der_pol.toml"), "--to", "0.8", "--max-steps", "3", "-o", str(out)])
    with pytest.raises(ContinuationError) as exc:
        run_continue(args)
    assert exc.value.branch.status == "max_steps"
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == len(exc.value.branch) == 4


def test_other_commands_are_ignored_and_report_hook(tmp_path):
    args = parse(["report", str(MODELS / "flutter_rig.py")])
    assert run_continue(args) is None
    assert report_continuation(nf.load_model(args.model), args) is None
    args = parse(["report", str(MODELS / "flutter_rig.py"), "--continue-to", "14"])
    summary = report_continuation(nf.load_model(args.model), args)
    assert summary["folds"] and summary["folds"][0]["value"] == pytest.approx(RIG["fold_speed"], abs=0.05)
