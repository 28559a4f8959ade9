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
from ..identify._data import load_free_decay, load_lco_measurements

__all__ = ["names", "files", "path", "parameter_sets", "flutter_rig_free_decay", "flutter_rig_lcos",
           "flutter_rig_cbc_timeseries"]

_ROOT = Path(str(resources.files(__name__)))
_SETS = ("flutter_rig",)


def names() -> tuple[str, ...]:
    """The names of the shipped data sets.

    Returns
    -------
    tuple of str
        Today ``("flutter_rig",)``.

    Examples
    --------
    >>> from normalform import datasets
    >>> datasets.names()
    ('flutter_rig',)
    """
    return _SETS


def _folder(dataset: str) -> Path:
    if dataset not in _SETS:
        raise DataError(f"no shipped data set {dataset!r}; the shipped ones are {', '.join(_SETS)}.")
    return _ROOT / dataset


def files(dataset: str = "flutter_rig") -> tuple[str, ...]:
    """Every file of a data set, as paths relative to its folder (sorted).

    Parameters
    ----------
    dataset : str, default "flutter_rig"
        The data set.

    Returns
    -------
    tuple of str
        Relative paths (``"free_decay_model1.csv"``, ``"cbc_timeseries/..."``).

    Raises
    ------
    DataError
        No shipped data set of that name; the message lists those that exist.

    Examples
    --------
    >>> from normalform import datasets
    >>> [f for f in datasets.files() if "/" not in f]  # doctest: +NORMALIZE_WHITESPACE
    ['README.md', 'free_decay_model1.csv', 'free_decay_records.csv', 'lco_unstable_model1.csv',
     'parameter_sets.json']
    """
    root = _folder(dataset)
    return tuple(sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()))


def path(dataset: str = "flutter_rig", name: str = "") -> Path:
    """The path of one file of a shipped data set (or of its folder when ``name`` is empty).

    Parameters
    ----------
    dataset : str, default "flutter_rig"
        The data set.
    name : str, default ""
        A file of :func:`files`; empty: the data set's folder.

    Returns
    -------
    pathlib.Path
        The file (or folder) inside the installed package.

    Raises
    ------
    DataError
        The data set or the file does not exist; the message lists what does.

    Examples
    --------
    >>> from normalform import datasets
    >>> datasets.path("flutter_rig", "lco_unstable_model1.csv").name
    'lco_unstable_model1.csv'
    >>> datasets.path("flutter_rig", "lco.csv")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    normalform.errors.DataError: data set 'flutter_rig' has no file 'lco.csv'; it has: README.md, ...
    """
    root = _folder(dataset)
    if not name:
        return root
    p = root / name
    if not p.is_file():
        raise DataError(f"data set {dataset!r} has no file {name!r}; it has: {', '.join(files(dataset))}.")
    return p


def parameter_sets(dataset: str = "flutter_rig") -> dict:
    """The parameter sets stated in the authors' code (``parameter_sets.json``), each with its provenance.

    Parameters
    ----------
    dataset : str, default "flutter_rig"
        The data set.

    Returns
    -------
    dict
        Set name -> ``{"description", "source", "parameters"}``; each parameter is
    ``{"value", "provenance", "kind"}`` (SI units).

    Raises
    ------
    DataError
        No such data set, or it has no ``parameter_sets.json``.

    Examples
    --------
    >>> from normalform import datasets
    >>> sets = datasets.parameter_sets()
    >>> sorted(sets)[0], sorted(sets["model1_model_jl_case1"])
    ('model1_HopfNormalForm_set_params_1', ['description', 'parameters', 'source'])
    >>> sets["model1_model_jl_case1"]["parameters"]["I_alpha"]  # doctest: +NORMALIZE_WHITESPACE
    {'value': 0.1724, 'provenance': 'src/model.jl, unsteady_model_case1()', 'kind': 'stated'}
    """
    return json.loads(path(dataset, "parameter_sets.json").read_text())["sets"]


def flutter_rig_free_decay():
    """The zero-wind free decay of model 1 as a validated :class:`~normalform.identify.FreeDecayRecord`.

    The data of the linear identification (5.7)-(5.10) of paper 001: heave and pitch at 5 kHz,
    the identification segment the authors used (``in_id_segment``).

    Returns
    -------
    FreeDecayRecord
        The record (:func:`normalform.identify.load_free_decay` of ``free_decay_model1.csv``).

    Examples
    --------
    >>> from normalform import datasets
    >>> rec = datasets.flutter_rig_free_decay()
    >>> rec.n, rec.Ts, rec.outputs
    (15001, 0.0002, ('h', 'alpha'))
    """
    return load_free_decay(path("flutter_rig", "free_decay_model1.csv"))


def flutter_rig_lcos():
    """The five unstable LCOs of model 1 measured by CBC, as :class:`~normalform.identify.LCOMeasurements`.

    The data of the amplitude fit (5.13) of paper 001 and of its flutter-speed estimate (Fig. 8).

    Returns
    -------
    LCOMeasurements
        Wind speeds, heave amplitudes (``heave_amp_cbc_m``) and frequencies
        (``frequency_cbc_hz``).

    Examples
    --------
    >>> from normalform import datasets
    >>> lcos = datasets.flutter_rig_lcos()
    >>> lcos.wind_speed.tolist()
    [14.9, 15.7, 16.5, 17.2, 15.8]
    """
    return load_lco_measurements(path("flutter_rig", "lco_unstable_model1.csv"))


def flutter_rig_cbc_timeseries() -> dict[str, Path]:
    """The CBC time series of model 1, ``{record_id: path}`` (500 Hz CSV, see the data set's README).

    Returns
    -------
    dict of str to pathlib.Path
        Record id -> CSV file (columns ``t_s, heave_m, target_m, force_V, pitch_rad``).

    Examples
    --------
    >>> from normalform import datasets
    >>> series = datasets.flutter_rig_cbc_timeseries()
    >>> len(series), sorted(series)[0]
    (5, 'model1_unstable_CBC_unstable_v14_9')
    """
    folder = path("flutter_rig") / "cbc_timeseries"
    return {p.stem: p for p in sorted(folder.glob("*.csv"))}
