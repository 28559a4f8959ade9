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
from typing import Mapping, Sequence

import numpy as np

from ..errors import DataError, OptionError

__all__ = [
    "FreeDecayRecord",
    "LCOMeasurements",
    "load_free_decay",
    "load_lco_measurements",
    "free_decay_record",
    "lco_measurements",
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
class FreeDecayRecord:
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
    """

    t: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    outputs: tuple[str, ...]
    Ts: float
    wind_speed: float = 0.0
    name: str = "free_decay"
    source: str = ""
    meta: Mapping[str, str] = field(default_factory=dict, repr=False)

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
                      meta: Mapping[str, str] | None = None, min_samples: int = 20) -> FreeDecayRecord:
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
                           source=source, meta=dict(meta or {}))


def load_free_decay(path: str | Path, records: str | Path | None = None, *, segment: str | None = "id",
                    columns: Mapping[str, str] | None = None) -> FreeDecayRecord:
    """Read a free-decay CSV (``t_s, heave_m, pitch_rad[, in_id_segment]``).

    Parameters
    ----------
    path : CSV file of the time series.
    records : CSV file describing the record (``free_decay_records.csv``), optional; gives
        ``fs_hz``/``Ts_s`` (checked against the time axis) and ``wind_speed_m_s``. By
        default ``free_decay_records.csv`` next to ``path`` is used if it exists.
    segment : ``"id"`` (the rows with ``in_id_segment == 1``, the samples the authors'
        identification used), or ``None`` (all rows).
    columns : mapping column -> model state (default ``{"heave_m": "h", "pitch_rad": "alpha"}``).

    Raises
    ------
    DataError
        see :func:`free_decay_record`; also missing columns, columns in other units
        (``heave_mm``, ``pitch_deg``...), a non-zero wind speed, or an empty segment.
    """
    path = Path(path)
    header, rows = _read_csv(path)
    where = str(path.name)
    _check_unit_columns(header, where)
    columns = dict(columns or {"heave_m": "h", "pitch_rad": "alpha"})
    t = _float_column(header, rows, "t_s", where)
    y = np.column_stack([_float_column(header, rows, c, where) for c in columns])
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
    if wind != 0.0:
        raise DataError(f"{where}: wind speed {wind} m/s; the linear grey-box fit (5.7)-(5.10) is for a "
                        f"zero-wind free decay.")
    if segment == "id":
        if "in_id_segment" not in header:
            raise DataError(f"{where}: no column 'in_id_segment'; pass segment=None and select a segment.")
        sel = _float_column(header, rows, "in_id_segment", where) == 1
        if not sel.any():
            raise DataError(f"{where}: no row has in_id_segment == 1.")
        t, y = t[sel], y[sel]
    elif segment is not None:
        raise OptionError(f"segment must be 'id' or None, got {segment!r}.")
    return free_decay_record(t, y, outputs=tuple(columns.values()), Ts=Ts, wind_speed=wind,
                             name=path.stem, source=str(path), meta=meta)


# ---------------------------------------------------------------------- LCO measurements
@dataclass(frozen=True)
class LCOMeasurements:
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
                          frequency_column: str = "frequency_cbc_hz", min_points: int = 3) -> LCOMeasurements:
    """Read ``lco_unstable_model1.csv`` (one row per CBC record).

    ``column`` selects the amplitude (default the controller's converged heave amplitude
    ``heave_amp_cbc_m``, the value the authors plot and fit); ``frequency_column`` the
    frequency (default the controller's ``frequency_cbc_hz``, or ``frequency_hz`` from zero crossings).
    """
    path = Path(path)
    header, rows = _read_csv(path)
    where = path.name
    _check_unit_columns(header, where)
    if not column.endswith("_m") and column.startswith("heave"):
        raise DataError(f"{where}: amplitude column {column!r} is not in metres (expected a '..._m' column).")
    U = _float_column(header, rows, "wind_speed_m_s", where)
    A = _float_column(header, rows, column, where)
    F = _float_column(header, rows, frequency_column, where) if frequency_column else None
    ids = tuple(r[header.index("record_id")] for r in rows) if "record_id" in header else ()
    return lco_measurements(U, A, F, record_ids=ids, column=column, frequency_column=frequency_column or "",
                            source=str(path), min_points=min_points)
