"""Reference values the tests compare against, each stating where it comes from.

``flutter_rig.json`` holds the flutter rig's numbers (paper 001) with a ``source`` per value;
closed forms and paper-000 numbers live next to the tests that use them (see README.md).
Use ``FLUTTER_RIG["flutter_speed"]``; complex values are stored as ``[re, im]``.
"""

from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent


def load(name: str) -> dict:
    """``{key: value}`` of a reference file (``[re, im]`` pairs become complex numbers)."""
    doc = json.loads((HERE / name).read_text())
    return {k: complex(*v["value"]) if isinstance(v["value"], list) else v["value"] for k, v in doc["values"].items()}


def sources(name: str) -> dict:
    """``{key: source}`` of a reference file."""
    return {k: v.get("source", "") for k, v in json.loads((HERE / name).read_text())["values"].items()}


FLUTTER_RIG = load("flutter_rig.json")
