"""Every shipped model's ``--format tex`` report compiles with pdflatex and fits the page.

The reports are made through the command line (``normalform report MODEL --format tex``),
symbolic ones included, compiled with ``pdflatex -halt-on-error``, and the log is read: no
error, no missing glyph, and no overfull box wider than ``TOLERANCE_PT`` (the order-5
symbolic flutter-rig table used to run 857 pt off the page).  Skipped only where pdflatex
is not installed; ``.ci/run`` installs it (Debian's texlive-latex-base), so CI never skips.
"""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from normalform.cli import main

from conftest import MODELS

TOLERANCE_PT = 1.0
PDFLATEX = shutil.which("pdflatex")

# every shipped model with its default report, plus the symbolic and higher-order variants
VARIANTS = [(p.name, []) for p in sorted(MODELS.glob("*.py")) + sorted(MODELS.glob("*.toml"))] + [
    ("flutter_rig.py", ["--symbolic", "k_a2,k_a3", "--order", "5"]),
    ("flutter_rig.py", ["--normal-form", "simplest", "--symbolic", "k_a2,k_a3"]),
    ("flutter_rig.py", ["--continue-to", "14"]),
    ("brusselator.toml", ["--normal-form", "simplest", "--order", "5"]),
    ("stuart_landau.toml", ["--order", "5"]),
    ("lorenz.toml", ["--order", "5"]),
]

OVERFULL = re.compile(r"Overfull \\[hv]box \(([\d.]+)pt too (?:wide|high)\)")


def overfull_boxes(log: str) -> list[float]:
    return [float(m.group(1)) for m in OVERFULL.finditer(log)]


def test_the_log_parser_sees_an_overfull_box(tmp_path):
    """Negative control: a line that cannot fit is found by the same check."""
    if PDFLATEX is None:
        pytest.skip("pdflatex is not installed (.ci/run installs texlive-latex-base)")
    tex = tmp_path / "wide.tex"
    tex.write_text("\\documentclass{article}\\begin{document}\\texttt{" + "x" * 200 + "}\\end{document}\n")
    subprocess.run([PDFLATEX, "-interaction=nonstopmode", "-halt-on-error", tex.name], cwd=tmp_path,
                   capture_output=True, timeout=120)
    assert max(overfull_boxes((tmp_path / "wide.log").read_text(errors="replace"))) > 500


def test_every_shipped_model_is_covered():
    shipped = {p.name for p in MODELS.iterdir() if p.suffix in (".py", ".toml")}
    assert shipped == {name for name, opts in VARIANTS if not opts}


@pytest.mark.parametrize("model, options", VARIANTS, ids=[" ".join([m, *o]) for m, o in VARIANTS])
def test_latex_report_compiles_and_fits(model, options, tmp_path, capsys):
    if PDFLATEX is None:
        pytest.skip("pdflatex is not installed (.ci/run installs texlive-latex-base)")
    tex = tmp_path / "report.tex"
    code = main(["report", str(MODELS / model), "--format", "tex", "-o", str(tex), *options])
    assert code == 0, capsys.readouterr().err
    res = subprocess.run([PDFLATEX, "-interaction=nonstopmode", "-halt-on-error", tex.name], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    log = (tmp_path / "report.log").read_text(errors="replace")
    errors = [ln for ln in log.splitlines() if ln.startswith("!")]
    assert res.returncode == 0 and not errors, "\n".join(errors) or res.stdout[-2000:]
    assert (tmp_path / "report.pdf").stat().st_size > 1000
    assert "Missing character" not in log
    wide = overfull_boxes(log)
    assert not wide or max(wide) <= TOLERANCE_PT, f"overfull boxes (pt): {wide}"
