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

    Attributes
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
    name, source : str
    meta : dict
        The row of ``free_decay_records.csv`` when it was given.
    selection : dict
        How the samples were chosen (:func:`load_free_decay`): ``segment`` (``"in_id_segment"``,
        ``"detected"`` or ``"all"``), ``start``/``end`` (s), ``release`` (s, when detected),
        ``zero_reference`` (the value subtracted per channel, and how it was obtained).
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
        return int(self.t.size)

    @property
    def duration(self) -> float:
        return float(self.n * self.Ts)

    def segment(self, start: float | None = None, duration: float | None = None) -> "FreeDecayRecord":
        """The samples with ``start <= t < start + duration`` (times in s)."""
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

    Raises
    ------
    DataError
        NaN or infinite samples, fewer than ``min_samples`` samples, a non-uniform or
        non-increasing time axis, a time step that disagrees with ``Ts``, shapes that do not
        match ``outputs``, or a heave magnitude that is not plausible in metres.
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
    transient; the authors' choice for the rig is 1.0 s) and lasts ``duration`` seconds (3.0 s;
    ``None``: to the end of the record).  Samples ``i0 <= k < i1``.

    Raises
    ------
    DataError
        The segment would be empty (record too short after the release).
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
    """Read a free-decay CSV (``t_s, heave_m, pitch_rad[, in_id_segment][, rig_configuration]``).

    Parameters
    ----------
    path : CSV file of the time series.
    records : CSV file describing the record (``free_decay_records.csv``), optional; gives
        ``fs_hz``/``Ts_s`` (checked against the time axis) and ``wind_speed_m_s``. By
        default ``free_decay_records.csv`` next to ``path`` is used if it exists.
    segment : ``"id"`` (the rows with ``in_id_segment == 1``, the samples the authors'
        identification used), ``"auto"`` (those rows where the column exists, otherwise the
        segment detected after the release by :func:`detect_segment` with ``skip`` and
        ``duration``), ``"detect"`` (always detected), or ``None`` (all rows).
    columns : mapping column -> model state (default ``{"heave_m": "h", "pitch_rad": "alpha"}``).
    configuration : keep only the rows with ``rig_configuration == configuration`` (the column
        must exist in the CSV, or the record's row of ``records`` must name it).
    zero : zero reference subtracted from each channel: ``"auto"`` (nothing when the records
        file states the reference already applied, otherwise ``"tail"``), ``"tail"`` (mean of the
        last 10 % of the whole record, which must have decayed; ``"auto"`` uses the data as recorded
        when it has not), ``"none"``, or numbers.
        The value and its origin are kept in ``record.selection``.

    Raises
    ------
    DataError
        see :func:`free_decay_record`; also missing columns, columns in other units
        (``heave_mm``, ``pitch_deg``...), a non-zero wind speed, an empty segment, a
        configuration filter on a file without ``rig_configuration``.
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

    Attributes
    ----------
    wind_speed : ndarray (M,) m/s
    amplitude : ndarray (M,)
        Heave first-harmonic amplitude (m) from the column ``column`` (default the controller's
        converged estimate ``heave_amp_cbc_m``).
    frequency : ndarray (M,) Hz, or None
    record_ids : tuple of str
    column, frequency_column : str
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
        return int(self.wind_speed.size)

    def subset(self, mask) -> "LCOMeasurements":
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
    """Validate arrays into :class:`LCOMeasurements` (NaNs, sizes, signs, units, ``min_points``)."""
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
    """Read ``lco_unstable_model1.csv`` (one row per CBC record).

    ``column`` selects the amplitude (default the controller's converged heave amplitude
    ``heave_amp_cbc_m``, the value the authors plot and fit); ``frequency_column`` the
    frequency (default the controller's ``frequency_cbc_hz``, or ``frequency_hz`` from zero crossings).

    Files of the full public data set's layout carry ``rig_configuration`` and ``branch``
    (``unstable``/``stable``) columns: ``configuration`` keeps one rig configuration, ``branch``
    one branch.  By default (``branch=None``) a file with a ``branch`` column gives its
    ``unstable`` rows and a file without one is taken as unstable LCOs (as the shipped model-1
    file).  A filter asked for on a file without its column raises :class:`DataError`.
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
