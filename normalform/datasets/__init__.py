"""Measured data shipped with normalform, and a small loader for it.

One data set ships today: real measurements of the Bristol pitch-heave flutter rig
(configuration "model 1") of Lee, Barton & Renson (paper 001), converted to CSV/JSON in SI units
from the authors' public, MIT-licensed repositories. Its ``README.md`` (in this folder, under
``flutter_rig/``) lists the files, their columns, the sources with their commits, and the
copyright and licence notice that travels with the data.

The loader returns paths (so any reader can open them) or, through the readers of
:mod:`normalform.identify`, validated records.

Examples
--------
>>> from normalform import datasets
>>> datasets.names()
('flutter_rig',)
>>> datasets.path("flutter_rig", "lco_unstable_model1.csv").name
'lco_unstable_model1.csv'
>>> len(datasets.flutter_rig_lcos().wind_speed)
5
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

from ..errors import DataError
from ..identify.data import load_free_decay, load_lco_measurements

__all__ = ["names", "files", "path", "parameter_sets", "flutter_rig_free_decay", "flutter_rig_lcos",
           "flutter_rig_cbc_timeseries"]

_ROOT = Path(str(resources.files(__name__)))
_SETS = ("flutter_rig",)


def names() -> tuple[str, ...]:
    """The names of the shipped data sets."""
    return _SETS


def _folder(dataset: str) -> Path:
    if dataset not in _SETS:
        raise DataError(f"no shipped data set {dataset!r}; the shipped ones are {', '.join(_SETS)}.")
    return _ROOT / dataset


def files(dataset: str = "flutter_rig") -> tuple[str, ...]:
    """Every file of a data set, as paths relative to its folder (sorted)."""
    root = _folder(dataset)
    return tuple(sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()))


def path(dataset: str = "flutter_rig", name: str = "") -> Path:
    """The path of one file of a shipped data set (or of its folder when ``name`` is empty).

    Raises
    ------
    DataError
        The data set or the file does not exist; the message lists what does.
    """
    root = _folder(dataset)
    if not name:
        return root
    p = root / name
    if not p.is_file():
        raise DataError(f"data set {dataset!r} has no file {name!r}; it has: {', '.join(files(dataset))}.")
    return p


def parameter_sets(dataset: str = "flutter_rig") -> dict:
    """The parameter sets stated in the authors' code (``parameter_sets.json``), each with its provenance."""
    return json.loads(path(dataset, "parameter_sets.json").read_text())["sets"]


def flutter_rig_free_decay():
    """The zero-wind free decay of model 1 as a validated :class:`~normalform.identify.FreeDecayRecord`."""
    return load_free_decay(path("flutter_rig", "free_decay_model1.csv"))


def flutter_rig_lcos():
    """The five unstable LCOs of model 1 measured by CBC, as :class:`~normalform.identify.LCOMeasurements`."""
    return load_lco_measurements(path("flutter_rig", "lco_unstable_model1.csv"))


def flutter_rig_cbc_timeseries() -> dict[str, Path]:
    """The CBC time series of model 1, ``{record_id: path}`` (500 Hz CSV, see the data set's README)."""
    folder = path("flutter_rig") / "cbc_timeseries"
    return {p.stem: p for p in sorted(folder.glob("*.csv"))}
