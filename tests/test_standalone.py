"""The repository stands alone: no file points outside it, and every reference value says where it comes from."""

from __future__ import annotations

import re
import shutil
import subprocess

from reference import FLUTTER_RIG, sources

from conftest import ROOT

# written in pieces so that this file does not match itself
FORBIDDEN = re.compile("|".join([r"\bshared" + "/", "/wo" + "rk/", "/ro" + "ot/", r"\b(theory|flutter_rig|peers|"
                                 r"modal_control_paper|architecture)\.md\b"]), re.IGNORECASE)
SKIP_DIRS = {".git", ".venv", "__pycache__", ".ipynb_checkpoints", "build", "dist"}


def _files():
    if shutil.which("git") and (ROOT / ".git").exists():
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        return [ROOT / f for f in out.split("\0") if f]
    return [p for p in ROOT.rglob("*") if p.is_file() and not SKIP_DIRS & set(p.relative_to(ROOT).parts)]


def test_no_file_points_outside_the_repository():
    bad = []
    for path in _files():
        if not path.exists() or path.suffix in (".png", ".pdf", ".gz", ".zip"):
            continue
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        bad += [f"{path.relative_to(ROOT)}:{i}: {line.strip()[:100]}" for i, line in enumerate(text.splitlines(), 1)
                if FORBIDDEN.search(line)]
    assert not bad, "\n".join(bad)


def test_every_reference_value_states_its_source():
    src = sources("flutter_rig.json")
    assert set(src) == set(FLUTTER_RIG) and len(src) >= 15
    assert all(len(s) > 20 for s in src.values()), [k for k, s in src.items() if len(s) <= 20]
