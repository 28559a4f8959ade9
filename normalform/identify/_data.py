"""Readers and validators for the rig's measured data (the CSV formats of the shipped data set, :mod:`normalform.datasets`).

Every check that fails raises :class:`~normalform.errors.DataError` with a message that says
what is wrong and what to do: NaNs, records too short for the requested fit, inconsistent
units (column names carry the unit, ``heave_m``, ``pitch_rad``, ``t_s``; magnitudes are
checked for plausibility) and inconsistent sampling (non-uniform time axis, a sampling rate
that disagrees with the record's stated ``fs_hz``).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .._frozen import FrozenResult
from ..errors import DataError, OptionError

__all__ = [
    "FreeDecayRecord",
    "LCOMeasurements",
    "load_free_decay",
    "load_lco_measurements",
    "free_decay_record",
    "lco_measurements",
    "detect_segment",
]

#: Expected unit suffix of each recognised quantity (column ``<name>_<unit>``).
_UNITS = {"t": "s", "heave": "m", "pitch": "rad", "wind_speed": "m_s"}
#: Alternative units we recognise only to reject them with a helpful message.
_WRONG_UNITS = {
    "heave": ("mm", "cm", "V", "in"),
    "pitch": ("deg", "mrad"),
    "t": ("ms",),
    "wind_speed": ("km_h", "mph"),
}
_HEAVE_MAX_M = 0.5  # the rig's heave travel is a few centimetres; larger values mean wrong units


def _read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    path = Path(path)
    if not path.exists():
        raise DataError(f"data file {str(path)!r} does not exist.")
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise DataError(f"{path} is empty.")
    return [h.strip() for h in rows[0]], rows[1:]


def _check_unit_columns(header: Sequence[str], where: str) -> None:
    for h in header:
        for q, bad in _WRONG_UNITS.items():
            for u in bad:
                if h == f"{q}_{u}" or h.startswith(f"{q}_{u}") and h[len(q) + len(u) + 1:] in ("", "_"):
                    raise DataError(
                        f"{where}: column {h!r} is in {u}; the identification works in SI units "
                        f"({q}_{_UNITS[q]}). Convert the column (and rename it) first.")


def _float_column(header, rows, name, where) -> np.ndarray:
    if name not in header:
        raise DataError(f"{where}: no column {name!r} (columns: {list(header)}).")
    j = header.index(name)
    out = np.empty(len(rows))
    for i, r in enumerate(rows):
        try:
            out[i] = float(r[j]) if r[j].strip() != "" else math.nan
        except (ValueError, IndexError):
            raise DataError(f"{where}: row {i + 2}, column {name!r}: {r[j] if j < len(r) else ''!r} is not a number.") from None
    return out


# ---------------------------------------------------------------------- free decay
@dataclass(frozen=True)
class FreeDecayRecord(FrozenResult):
    """A zero-wind free-decay record, validated.

    The measured outputs ``y(k)`` of the discrete-time output-error model of paper 001,
    (5.7): ``z(k+1) = A_Ts(theta) z(k)``, ``y(k) = C z(k) + w(k)``, sampled uniformly with
    step ``Ts``.  Build one with :func:`free_decay_record` (arrays) or :func:`load_free_decay`
    (a CSV file); both validate the data.

    Parameters
    ----------
    t : ndarray (N,)
        Time (s), uniform with step ``Ts``.
    y : ndarray (N, n_out)
        Measured outputs in SI units, one column per entry of ``outputs``.
    outputs : tuple of str
        Model state measured by each column (``"h"``, ``"alpha"``).
    Ts : float
        Sampling interval (s).
    wind_speed : float
        Wind speed of the record (m/s; 0 for a free decay).
    name : str
        Name of the record (the file's stem when read from a file).
    source : str
        The file it was read from (empty for arrays).
    meta : dict
        The row of ``free_decay_records.csv`` when it was given.
    selection : dict
        How the samples were chosen (:func:`load_free_decay`): ``segment`` (``"in_id_segment"``,
        ``"detected"`` or ``"all"``), ``start``/``end`` (s), ``release`` (s, when detected),
        ``zero_reference`` (the value subtracted per channel, and how it was obtained).

    See Also
    --------
    free_decay_record, load_free_decay, fit_free_decay

    Examples
    --------
    >>> from normalform import datasets
    >>> rec = datasets.flutter_rig_free_decay()
    >>> rec.n, rec.Ts, rec.outputs
    (15001, 0.0002, ('h', 'alpha'))
    >>> rec.selection["segment"]
    'in_id_segment'
    """

    t: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    outputs: tuple[str, ...]
    Ts: float
    wind_speed: float = 0.0
    name: str = "free_decay"
    source: str = ""
    meta: Mapping[str, str] = field(default_factory=dict, repr=False)
    selection: Mapping[str, Any] = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        """Number of samples.

        Returns
        -------
        int
            ``len(t)``.
        """
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """Length of the record, ``n * Ts`` (s).

        Returns
        -------
        float
            The duration in seconds.
        """
        return float(self.n * self.Ts)

    def segment(self, start: float | None = None, duration: float | None = None) -> "FreeDecayRecord":
        """The samples with ``start <= t < start + duration`` (times in s), as a new record.

        Parameters
        ----------
        start : float, optional
            First time kept (s); default the first sample.
        duration : float, optional
            Length kept (s); default to the end of the record.

        Returns
        -------
        FreeDecayRecord
            The validated sub-record (named ``name[start:end]``).

        Raises
        ------
        DataError
            The segment has fewer than 20 samples.
        """
        t0 = self.t[0] if start is None else start
        t1 = self.t[-1] + self.Ts if duration is None else t0 + duration
        sel = (self.t >= t0 - 0.5 * self.Ts) & (self.t < t1 - 0.5 * self.Ts)
        return free_decay_record(self.t[sel], self.y[sel], outputs=self.outputs, Ts=self.Ts,
                                 wind_speed=self.wind_speed, name=f"{self.name}[{t0:g}:{t1:g}]",
                                 source=self.source, meta=self.meta)

    def __repr__(self) -> str:
        return (f"FreeDecayRecord({self.name!r}: {self.n} samples, Ts = {self.Ts:g} s, "
                f"t = {self.t[0]:.6g}..{self.t[-1]:.6g} s, outputs {list(self.outputs)}, U = {self.wind_speed:g} m/s)")


def free_decay_record(t, y, *, outputs: Sequence[str] = ("h", "alpha"), Ts: float | None = None,
                      wind_speed: float = 0.0, name: str = "free_decay", source: str = "",
                      meta: Mapping[str, str] | None = None, min_samples: int = 20,
                      selection: Mapping[str, Any] | None = None) -> FreeDecayRecord:
    """Validate arrays into a :class:`FreeDecayRecord`.

    The checks are those the discrete-time model of paper 001, (5.7)-(5.8), needs: a uniform,
    strictly increasing time axis (``A_Ts = exp(B Ts)`` holds for one step ``Ts``), finite
    samples, enough of them, and magnitudes plausible in SI units.

    Parameters
    ----------
    t : array_like (N,)
        Time (s).
    y : array_like (N,) or (N, n_out)
        Measured outputs in SI units (m, rad), one column per entry of ``outputs``.
    outputs : sequence of str, default ("h", "alpha")
        The model state measured by each column.
    Ts : float, optional
        Stated sampling interval (s), checked against the time axis; default the median step.
    wind_speed : float, default 0.0
        Wind speed of the record (m/s).
    name : str, default "free_decay"
        Name used in messages and in the record.
    source : str, default ""
        Where the data came from.
    meta : mapping, optional
        Free-form description of the record (kept as ``meta``).
    min_samples : int, default 20
        Fewest samples accepted.
    selection : mapping, optional
        How the samples were chosen (kept as ``selection``).

    Returns
    -------
    FreeDecayRecord
        The validated record.

    Raises
    ------
    DataError
        NaN or infinite samples, fewer than ``min_samples`` samples, a non-uniform or
        non-increasing time axis, a time step that disagrees with ``Ts``, shapes that do not
        match ``outputs``, or a heave magnitude that is not plausible in metres.

    See Also
    --------
    load_free_decay : the same from a CSV file.

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.identify import free_decay_record
    >>> t = np.arange(500) * 0.002
    >>> y = np.column_stack([0.01 * np.exp(-t) * np.cos(15 * t), 0.02 * np.exp(-t) * np.cos(18 * t)])
    >>> rec = free_decay_record(t, y)
    >>> rec.n, round(rec.Ts, 6)
    (500, 0.002)
    >>> free_decay_record(t, 1e3 * y)  # heave in mm
    Traceback (most recent call last):
    ...
    normalform.errors.DataError: free_decay: heave reaches 10, implausible in metres for this rig (< 0.5 m): is it in mm or volts? Convert to metres.
    """
    t = np.asarray(t, dtype=float).ravel()
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    outputs = tuple(outputs)
    if y.shape != (t.size, len(outputs)):
        raise DataError(f"{name}: outputs have shape {y.shape}; expected ({t.size}, {len(outputs)}) "
                        f"for outputs {list(outputs)}.")
    if t.size < min_samples:
        raise DataError(f"{name}: only {t.size} samples; a free-decay fit needs at least {min_samples}.")
    bad_t = ~np.isfinite(t)
    bad_y = ~np.isfinite(y)
    if bad_t.any() or bad_y.any():
        rows = np.flatnonzero(bad_t | bad_y.any(axis=1))
        raise DataError(f"{name}: {rows.size} sample(s) are NaN or infinite (first at row {rows[0]}, "
                        f"t = {t[rows[0]]!r}). Remove or interpolate them, or choose a segment without them.")
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise DataError(f"{name}: the time axis is not strictly increasing (row {int(np.argmax(dt <= 0)) + 1}).")
    step = float(np.median(dt))
    if np.max(np.abs(dt - step)) > 1e-3 * step:
        k = int(np.argmax(np.abs(dt - step)))
        raise DataError(f"{name}: non-uniform sampling (step {dt[k]:.6g} s at row {k + 1}, median {step:.6g} s); "
                        f"the discrete-time model z(k+1) = exp(B Ts) z(k) needs a uniform grid: resample first.")
    if Ts is None:
        Ts = step
    elif abs(step - Ts) > 1e-3 * Ts:
        raise DataError(f"{name}: the time axis has step {step:.6g} s but the record states Ts = {Ts:.6g} s "
                        f"(fs = {1 / Ts:g} Hz): inconsistent sampling; check which is right.")
    if "h" in outputs:
        hmax = float(np.max(np.abs(y[:, outputs.index("h")])))
        if hmax > _HEAVE_MAX_M:
            raise DataError(f"{name}: heave reaches {hmax:g}, implausible in metres for this rig "
                            f"(< {_HEAVE_MAX_M} m): is it in mm or volts? Convert to metres.")
    if "alpha" in outputs:
        amax = float(np.max(np.abs(y[:, outputs.index("alpha")])))
        if amax > math.pi:
            raise DataError(f"{name}: pitch reaches {amax:g}, more than pi: is it in degrees? Convert to rad.")
    return FreeDecayRecord(t=t, y=y, outputs=outputs, Ts=float(Ts), wind_speed=float(wind_speed), name=name,
                           source=source, meta=dict(meta or {}), selection=dict(selection or {}))


def detect_segment(t, y, *, skip: float = 1.0, duration: float | None = 3.0) -> tuple[int, int, float]:
    """The identification segment of a free decay found from the data: ``(i0, i1, t_release)``.

    The release is taken at the largest excursion of the first channel (heave), the time after
    which the record only decays; the segment starts ``skip`` seconds later (past the release
    transient; the authors' choice for the rig is 1.0 s) and lasts ``duration`` seconds.
    Samples ``i0 <= k < i1`` form the segment fitted by (5.10) of paper 001.

    Parameters
    ----------
    t : array_like (N,)
        Time (s), increasing.
    y : array_like (N,) or (N, n_out)
        Outputs; the first column (heave) locates the release.
    skip : float, default 1.0
        Time skipped after the release (s).
    duration : float or None, default 3.0
        Length of the segment (s); ``None``: to the end of the record.

    Returns
    -------
    i0, i1 : int
        First sample of the segment and one past its last.
    t_release : float
        Time of the release (s).

    Raises
    ------
    DataError
        The segment would be empty (record too short after the release).

    Examples
    --------
    >>> from normalform import datasets
    >>> from normalform.identify import load_free_decay
    >>> from normalform.identify._data import detect_segment
    >>> rec = load_free_decay(datasets.path("flutter_rig", "free_decay_model1.csv"), segment=None)
    >>> detect_segment(rec.t, rec.y)
    (5382, 20382, 0.0766)
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    y = y[:, None] if y.ndim == 1 else y
    k = int(np.argmax(np.abs(y[:, 0])))
    t_rel = float(t[k])
    i0 = int(np.searchsorted(t, t_rel + skip - 1e-12))
    i1 = t.size if duration is None else int(np.searchsorted(t, t_rel + skip + duration - 1e-12))
    if i1 - i0 < 2:
        raise DataError(f"the record ends {t[-1] - t_rel:.3g} s after the release (largest excursion at t = "
                        f"{t_rel:.6g} s): nothing is left after skipping {skip} s; pass a shorter skip or a longer record.")
    return i0, i1, t_rel


def _zero_reference(t, y, header_meta, zero, where, tail: float = 0.1):
    """Per-channel zero reference (value subtracted) and how it was obtained."""
    n_out = y.shape[1]
    if zero is None or zero == "none":
        return np.zeros(n_out), "none (data used as recorded)"
    if not isinstance(zero, str):
        z = np.broadcast_to(np.asarray(zero, dtype=float), (n_out,)).copy()
        return z, "given"
    if zero == "auto" and header_meta.get("zero_reference"):
        return np.zeros(n_out), f"as recorded ({header_meta['zero_reference']})"
    if zero in ("auto", "tail"):
        m = max(2, int(round(tail * t.size)))
        z = y[-m:].mean(axis=0)
        peak = np.max(np.abs(y - z), axis=0)
        late = np.max(np.abs(y[-m:] - z), axis=0)
        if np.any(late > 0.2 * peak):
            if zero == "auto":
                return np.zeros(n_out), "none (the record's tail still oscillates; data used as recorded)"
            raise DataError(f"{where}: the last {100 * tail:.0f} % of the record still oscillates at more than 20 % of "
                            f"its peak, so it cannot serve as the zero reference; give zero= values, or zero='none' "
                            f"for data already about the equilibrium.")
        return z, f"mean of the last {m} samples (t >= {t[-m]:.6g} s)"
    raise OptionError(f"zero must be 'auto', 'tail', 'none' or numbers per channel, got {zero!r}.")


def _filter_configuration(header, rows, configuration, where, column="rig_configuration"):
    if configuration is None:
        return rows
    if column not in header:
        raise DataError(f"{where}: no column {column!r}, so configuration {configuration!r} cannot be selected; "
                        f"drop the configuration filter (--configuration) for a file of one configuration.")
    j = header.index(column)
    kept = [r for r in rows if j < len(r) and r[j].strip() == configuration]
    if not kept:
        have = sorted({r[j].strip() for r in rows if j < len(r)})
        raise DataError(f"{where}: no row has {column} = {configuration!r}; the file has {have}.")
    return kept


def load_free_decay(path: str | Path, records: str | Path | None = None, *, segment: str | None = "id",
                    columns: Mapping[str, str] | None = None, configuration: str | None = None,
                    zero: str | Sequence[float] | None = "auto", skip: float = 1.0,
                    duration: float | None = 3.0) -> FreeDecayRecord:
    """Read and validate a free-decay CSV (``t_s, heave_m, pitch_rad[, in_id_segment][, rig_configuration]``).

    The record is the data ``Z^N`` of the prediction-error fit of paper 001, (5.9)-(5.10)
    (:func:`fit_free_decay`).  Column names carry the unit; other units are refused.

    Parameters
    ----------
    path : str or Path
        CSV file of the time series.
    records : str or Path, optional
        CSV file describing the record (``free_decay_records.csv``); gives ``fs_hz``/``Ts_s``
        (checked against the time axis) and ``wind_speed_m_s``.  By default
        ``free_decay_records.csv`` next to ``path`` is used if it exists.
    segment : {"id", "auto", "detect", None}, default "id"
        ``"id"``: the rows with ``in_id_segment == 1`` (the samples the authors'
        identification used); ``"auto"``: those rows where the column exists, otherwise the
        segment detected after the release by :func:`detect_segment` with ``skip`` and
        ``duration``; ``"detect"``: always detected; ``None``: all rows.
    columns : mapping of str to str, optional
        CSV column -> model state (default ``{"heave_m": "h", "pitch_rad": "alpha"}``).
    configuration : str, optional
        Keep only the rows with ``rig_configuration == configuration`` (the column must exist
        in the CSV, or the record's row of ``records`` must name it).
    zero : {"auto", "tail", "none"} or sequence of float or None, default "auto"
        Zero reference subtracted from each channel: ``"auto"`` (nothing when the records file
        states the reference already applied, otherwise ``"tail"``), ``"tail"`` (mean of the last
        10 % of the whole record, which must have decayed; ``"auto"`` uses the data as recorded
        when it has not), ``"none"`` or ``None`` (nothing), or numbers per channel.  The value
        and its origin are kept in ``record.selection``.
    skip : float, default 1.0
        Time skipped after the release when the segment is detected (s).
    duration : float or None, default 3.0
        Length of a detected segment (s); ``None``: to the end.

    Returns
    -------
    FreeDecayRecord
        The validated record of the selected segment.

    Raises
    ------
    DataError
        See :func:`free_decay_record`; also a missing file or column, columns in other units
        (``heave_mm``, ``pitch_deg``...), a non-zero wind speed, an empty segment, a
        configuration filter on a file without ``rig_configuration``.
    OptionError
        ``segment`` or ``zero`` is not one of the accepted values.

    See Also
    --------
    normalform.datasets.flutter_rig_free_decay : the shipped record, read by this function.

    Examples
    --------
    >>> from normalform import datasets
    >>> from normalform.identify import load_free_decay
    >>> rec = load_free_decay(datasets.path("flutter_rig", "free_decay_model1.csv"))
    >>> rec
    FreeDecayRecord('free_decay_model1': 15001 samples, Ts = 0.0002 s, t = 1.2904..4.2904 s, outputs ['h', 'alpha'], U = 0 m/s)
    >>> load_free_decay(datasets.path("flutter_rig", "free_decay_model1.csv"), segment="detect").selection["release"]
    0.0766
    """
    path = Path(path)
    header, rows = _read_csv(path)
    where = str(path.name)
    _check_unit_columns(header, where)
    columns = dict(columns or {"heave_m": "h", "pitch_rad": "alpha"})
    meta: dict = {}
    Ts = None
    wind = 0.0
    if records is None and (path.parent / "free_decay_records.csv").exists():
        records = path.parent / "free_decay_records.csv"
    if records is not None:
        rh, rr = _read_csv(Path(records))
        for r in rr:
            row = dict(zip(rh, r))
            if row.get("csv") == path.name or row.get("record_id") == path.stem:
                meta = row
        if meta:
            if meta.get("Ts_s"):
                Ts = float(meta["Ts_s"])
            if meta.get("fs_hz") and Ts is not None and abs(float(meta["fs_hz"]) * Ts - 1) > 1e-6:
                raise DataError(f"{records}: fs_hz = {meta['fs_hz']} and Ts_s = {meta['Ts_s']} disagree.")
            wind = float(meta.get("wind_speed_m_s") or 0.0)
    if configuration is not None:
        if "rig_configuration" in header:
            rows = _filter_configuration(header, rows, configuration, where)
        elif meta.get("rig_configuration") is not None:
            if meta["rig_configuration"] != configuration:
                raise DataError(f"{where}: the record is of configuration {meta['rig_configuration']!r} "
                                f"(free_decay_records.csv), not {configuration!r}.")
        else:
            _filter_configuration(header, rows, configuration, where)  # raises: no column
    t = _float_column(header, rows, "t_s", where)
    y = np.column_stack([_float_column(header, rows, c, where) for c in columns])
    if wind != 0.0:
        raise DataError(f"{where}: wind speed {wind} m/s; the linear grey-box fit (5.7)-(5.10) is for a "
                        f"zero-wind free decay.")
    if segment not in ("id", "auto", "detect", None):
        raise OptionError(f"segment must be 'id', 'auto', 'detect' or None, got {segment!r}.")
    z0, how = _zero_reference(t, y, meta, zero, where) if np.all(np.isfinite(y)) else (np.zeros(y.shape[1]), "none")
    y = y - z0
    sel_info: dict = {"zero_reference": {"value": dict(zip(columns.values(), map(float, z0))), "method": how}}
    if segment == "id" or (segment == "auto" and "in_id_segment" in header):
        if "in_id_segment" not in header:
            raise DataError(f"{where}: no column 'in_id_segment'; pass segment='auto' (detect the segment after the "
                            f"release) or segment=None.")
        sel = _float_column(header, rows, "in_id_segment", where) == 1
        if not sel.any():
            raise DataError(f"{where}: no row has in_id_segment == 1.")
        sel_info["segment"] = "in_id_segment"
    elif segment in ("auto", "detect"):
        i0, i1, t_rel = detect_segment(t, y, skip=skip, duration=duration)
        sel = np.zeros(t.size, dtype=bool)
        sel[i0:i1] = True
        sel_info.update(segment="detected", release=t_rel, skip=float(skip),
                        duration=None if duration is None else float(duration))
    else:
        sel = np.ones(t.size, dtype=bool)
        sel_info["segment"] = "all"
    t, y = t[sel], y[sel]
    if t.size:
        sel_info.update(start=float(t[0]), end=float(t[-1]), samples=int(t.size))
    if configuration is not None:
        sel_info["configuration"] = configuration
    return free_decay_record(t, y, outputs=tuple(columns.values()), Ts=Ts, wind_speed=wind,
                             name=path.stem, source=str(path), meta=meta, selection=sel_info)


# ---------------------------------------------------------------------- LCO measurements
@dataclass(frozen=True)
class LCOMeasurements(FrozenResult):
    """Measured (unstable) LCOs: one row per CBC record.

    The data ``(v_M, R_m)`` of the amplitude fit of paper 001, (5.13): wind speeds and measured
    first-harmonic amplitudes.  Build one with :func:`lco_measurements` (arrays) or
    :func:`load_lco_measurements` (a CSV file).

    Parameters
    ----------
    wind_speed : ndarray (M,)
        Wind speeds (m/s).
    amplitude : ndarray (M,)
        Heave first-harmonic amplitude (m) from the column ``column`` (default the controller's
        converged estimate ``heave_amp_cbc_m``).
    frequency : ndarray (M,) or None
        LCO frequencies (Hz), when read.
    record_ids : tuple of str
        The CBC record of each row.
    column : str
        Column the amplitudes came from.
    frequency_column : str
        Column the frequencies came from.
    state : str
        Model state whose amplitude is measured (``"h"``).
    source : str
        The file it was read from.

    See Also
    --------
    lco_measurements, load_lco_measurements, fit_lco_branch

    Examples
    --------
    >>> from normalform import datasets
    >>> meas = datasets.flutter_rig_lcos()
    >>> meas.n, meas.column
    (5, 'heave_amp_cbc_m')
    >>> (1e3 * meas.amplitude).round(2).tolist()
    [15.83, 11.73, 10.89, 7.8, 10.93]
    """

    wind_speed: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray | None
    record_ids: tuple[str, ...] = ()
    column: str = "heave_amp_cbc_m"
    frequency_column: str = "frequency_hz"
    state: str = "h"
    source: str = ""

    @property
    def n(self) -> int:
        """Number of LCO points.

        Returns
        -------
        int
            ``len(wind_speed)``.
        """
        return int(self.wind_speed.size)

    def subset(self, mask) -> "LCOMeasurements":
        """The points selected by a mask or index array, as new validated measurements.

        Parameters
        ----------
        mask : array_like of bool or int
            Selection of the rows (boolean mask or indices).

        Returns
        -------
        LCOMeasurements
            The selected points (at least one).

        Raises
        ------
        DataError
            The selection is empty.
        """
        mask = np.asarray(mask)
        return lco_measurements(self.wind_speed[mask], self.amplitude[mask],
                                None if self.frequency is None else self.frequency[mask],
                                record_ids=tuple(np.asarray(self.record_ids, dtype=object)[mask]) if self.record_ids else (),
                                column=self.column, frequency_column=self.frequency_column, state=self.state,
                                source=self.source, min_points=1)

    def __repr__(self) -> str:
        pts = ", ".join(f"{u:g} m/s: {1e3 * a:.2f} mm" for u, a in zip(self.wind_speed, self.amplitude))
        return f"LCOMeasurements({self.n} points, {self.column}; {pts})"


def lco_measurements(wind_speed, amplitude, frequency=None, *, record_ids: Sequence[str] = (),
                     column: str = "heave_amp_cbc_m", frequency_column: str = "frequency_hz", state: str = "h",
                     source: str = "", min_points: int = 3) -> LCOMeasurements:
    """Validate arrays into :class:`LCOMeasurements`.

    Parameters
    ----------
    wind_speed : array_like (M,)
        Wind speeds (m/s), positive.
    amplitude : array_like (M,)
        LCO amplitudes of ``state`` in SI units (m for heave), positive.
    frequency : array_like (M,), optional
        LCO frequencies (Hz).
    record_ids : sequence of str, default ()
        Name of each point's record.
    column : str, default "heave_amp_cbc_m"
        Where the amplitudes came from (kept for reports).
    frequency_column : str, default "frequency_hz"
        Where the frequencies came from.
    state : str, default "h"
        Model state whose amplitude is measured.
    source : str, default ""
        Where the data came from.
    min_points : int, default 3
        Fewest points accepted (a fit needs more points than parameters).

    Returns
    -------
    LCOMeasurements
        The validated measurements.

    Raises
    ------
    DataError
        Sizes that disagree, fewer than ``min_points`` points, NaN or infinite values,
        non-positive amplitudes or speeds, or magnitudes implausible in SI units (mm, km/h).

    Examples
    --------
    >>> from normalform.identify import lco_measurements
    >>> lco_measurements([14.9, 15.7, 17.2], [0.0158, 0.0117, 0.0078])
    LCOMeasurements(3 points, heave_amp_cbc_m; 14.9 m/s: 15.80 mm, 15.7 m/s: 11.70 mm, 17.2 m/s: 7.80 mm)
    >>> lco_measurements([14.9, 15.7, 17.2], [15.8, 11.7, 7.8])
    Traceback (most recent call last):
    ...
    normalform.errors.DataError: heave amplitude 15.8 is implausible in metres: is it in mm? Convert to m.
    """
    U = np.asarray(wind_speed, dtype=float).ravel()
    A = np.asarray(amplitude, dtype=float).ravel()
    F = None if frequency is None else np.asarray(frequency, dtype=float).ravel()
    if A.size != U.size or (F is not None and F.size != U.size):
        raise DataError(f"wind speeds ({U.size}), amplitudes ({A.size}) and frequencies "
                        f"({None if F is None else F.size}) must have one entry per LCO.")
    if U.size < min_points:
        raise DataError(f"only {U.size} LCO point(s); this fit needs at least {min_points} "
                        f"(more points than fitted parameters, to estimate the noise).")
    for label, arr in (("wind speed", U), ("amplitude", A), ("frequency", F)):
        if arr is not None and not np.all(np.isfinite(arr)):
            raise DataError(f"{label} contains NaN or infinite values at rows {np.flatnonzero(~np.isfinite(arr)).tolist()}; "
                            f"drop those LCO points.")
    if np.any(A <= 0):
        raise DataError("LCO amplitudes must be positive.")
    if np.any(U <= 0):
        raise DataError("wind speeds must be positive (m/s).")
    if state == "h" and np.max(A) > _HEAVE_MAX_M:
        raise DataError(f"heave amplitude {np.max(A):g} is implausible in metres: is it in mm? Convert to m.")
    if np.max(U) > 200:
        raise DataError(f"wind speed {np.max(U):g} is implausible in m/s (km/h?).")
    if F is not None and np.max(F) > 1e3:
        raise DataError(f"frequency {np.max(F):g} is implausible in Hz.")
    return LCOMeasurements(wind_speed=U, amplitude=A, frequency=F, record_ids=tuple(record_ids), column=column,
                           frequency_column=frequency_column, state=state, source=source)


def load_lco_measurements(path: str | Path, *, column: str = "heave_amp_cbc_m",
                          frequency_column: str = "frequency_cbc_hz", min_points: int = 3,
                          configuration: str | None = None, branch: str | None = None) -> LCOMeasurements:
    """Read and validate an LCO CSV (one row per CBC record, as ``lco_unstable_model1.csv``).

    The points ``(v_M, R_m)`` of the amplitude fit of paper 001, (5.13).  ``column`` selects the
    amplitude (default the controller's converged heave amplitude ``heave_amp_cbc_m``, the value
    the authors plot and fit); ``frequency_column`` the frequency (default the controller's
    ``frequency_cbc_hz``, or ``frequency_hz`` from zero crossings).  Files of the full public
    data set's layout carry ``rig_configuration`` and ``branch`` (``unstable``/``stable``)
    columns.

    Parameters
    ----------
    path : str or Path
        The CSV file (columns ``wind_speed_m_s``, the amplitude column, optionally
        ``record_id``, the frequency column, ``rig_configuration``, ``branch``).
    column : str, default "heave_amp_cbc_m"
        Amplitude column (in metres, ``..._m``).
    frequency_column : str, default "frequency_cbc_hz"
        Frequency column; empty: no frequencies.
    min_points : int, default 3
        Fewest points accepted.
    configuration : str, optional
        Keep the rows of this ``rig_configuration``.
    branch : {"unstable", "stable"}, optional
        Keep the rows of this branch.  By default a file with a ``branch`` column gives its
        ``unstable`` rows and a file without one is taken as unstable LCOs (as the shipped
        model-1 file).

    Returns
    -------
    LCOMeasurements
        The validated measurements.

    Raises
    ------
    DataError
        A missing file or column, a column not in metres, a filter asked for on a file without
        its column, no row left after filtering, or values :func:`lco_measurements` refuses.
    OptionError
        ``branch`` is neither ``"unstable"`` nor ``"stable"``.

    See Also
    --------
    normalform.datasets.flutter_rig_lcos : the shipped file, read by this function.

    Examples
    --------
    >>> from normalform import datasets
    >>> from normalform.identify import load_lco_measurements
    >>> meas = load_lco_measurements(datasets.path("flutter_rig", "lco_unstable_model1.csv"))
    >>> meas.wind_speed.tolist()
    [14.9, 15.7, 16.5, 17.2, 15.8]
    >>> meas.frequency.round(3).tolist()
    [2.45, 2.476, 2.48, 2.507, 2.468]
    """
    path = Path(path)
    header, rows = _read_csv(path)
    where = path.name
    _check_unit_columns(header, where)
    rows = _filter_configuration(header, rows, configuration, where)
    if branch is not None or "branch" in header:
        want = "unstable" if branch is None else branch
        if want not in ("unstable", "stable"):
            raise OptionError(f"branch must be 'unstable' or 'stable', got {want!r}.")
        if "branch" not in header:
            raise DataError(f"{where}: no column 'branch', so the {want} LCOs cannot be selected; the file is taken "
                            f"as unstable LCOs only when no branch filter is asked for (drop --branch).")
        j = header.index("branch")
        kept = [r for r in rows if j < len(r) and r[j].strip() == want]
        if not kept:
            raise DataError(f"{where}: no row has branch = {want!r}"
                            + (f" for configuration {configuration!r}." if configuration else "."))
        rows = kept
    if not column.endswith("_m") and column.startswith("heave"):
        raise DataError(f"{where}: amplitude column {column!r} is not in metres (expected a '..._m' column).")
    U = _float_column(header, rows, "wind_speed_m_s", where)
    A = _float_column(header, rows, column, where)
    F = _float_column(header, rows, frequency_column, where) if frequency_column else None
    ids = tuple(r[header.index("record_id")] for r in rows) if "record_id" in header else ()
    return lco_measurements(U, A, F, record_ids=ids, column=column, frequency_column=frequency_column or "",
                            source=str(path), min_points=min_points)
