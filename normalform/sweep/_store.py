"""The output directory of a sweep: a manifest and one file per finished chunk.

Layout of ``DIR``::

    DIR/_sweep.json           inputs, toolkit version, plan hash, number of chunks, format
    DIR/part-00000.parquet    rows of chunk 0 (or .csv), written atomically when it finishes
    DIR/part-00001.parquet    ...

Each Parquet file carries the same inputs in its schema metadata (key ``normalform``), plus
its chunk index, row range and where it was computed.  A chunk file is written to a
temporary name and renamed, so an interrupted sweep never leaves a half-written chunk;
``resume`` keeps the chunks whose file exists and belongs to the same plan.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Mapping

from ..errors import OutputPathError
from ._spec import Interface
from ._compute import CRITICALITY

__all__ = ["SweepStore", "read_sweep", "finish_frame", "MANIFEST"]

MANIFEST = "_sweep.json"
FORMATS = ("parquet", "csv")


def _chunk_name(index: int, fmt: str) -> str:
    return f"part-{index:05d}.{fmt}"


class SweepStore:
    """Validated output directory (checked before any work starts).

    Raises
    ------
    OutputPathError
        The path is a file, cannot be created or written, or holds another sweep (or this
        sweep without ``resume``).
    """

    def __init__(self, directory: str | Path, fmt: str, manifest: Mapping[str, Any], *, resume: bool,
                 ui: Interface = Interface()):
        self.dir = Path(directory)
        self.fmt = fmt
        self.manifest = dict(manifest)
        out, res = ui.opt("output"), ui.opt("resume")
        if self.dir.exists() and not self.dir.is_dir():
            raise OutputPathError(f"{out} {str(self.dir)!r} is a file; give a directory for the chunk files.")
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputPathError(f"{out} {str(self.dir)!r} cannot be created ({exc.strerror or exc}); choose a "
                              "directory you can write to.") from None
        try:
            fd, probe = tempfile.mkstemp(prefix=".probe-", dir=self.dir)
            os.close(fd)
            os.unlink(probe)
        except OSError as exc:
            raise OutputPathError(f"{out} {str(self.dir)!r} is not writable ({exc.strerror or exc}); choose a "
                              "directory you can write to.") from None
        old = self.dir / MANIFEST
        parts = sorted(self.dir.glob("part-*.*"))
        if old.exists():
            try:
                previous = json.loads(old.read_text())
            except (OSError, ValueError):
                raise OutputPathError(f"{out} {str(self.dir)!r}: {MANIFEST} is unreadable; remove the directory or "
                                  "choose another.") from None
            if previous.get("plan") != self.manifest["plan"]:
                raise OutputPathError(
                    f"{out} {str(self.dir)!r} holds a different sweep (other model, samples, quantities or "
                    f"settings); choose another {out} or remove it.")
            if not resume:
                done = len(self.finished())
                raise OutputPathError(
                    f"{out} {str(self.dir)!r} already holds this sweep ({done} of {self.manifest['chunks']} chunks "
                    f"written); pass {res}{'' if ui.kind == 'cli' else 'True'} to compute only the missing chunks, "
                    "or choose another directory.")
        elif parts:
            raise OutputPathError(f"{out} {str(self.dir)!r} holds chunk files but no {MANIFEST}; choose an empty "
                              "directory.")
        for tmp in self.dir.glob(".part-*"):  # leftovers of an interrupted write
            tmp.unlink(missing_ok=True)
        self._write_text(old, json.dumps(self.manifest, indent=1, sort_keys=True))

    # ------------------------------------------------------------------ chunks
    def path(self, index: int) -> Path:
        return self.dir / _chunk_name(index, self.fmt)

    def finished(self) -> set[int]:
        """Indices of the chunks already written for this plan."""
        done = set()
        for i in range(int(self.manifest["chunks"])):
            p = self.path(i)
            if not p.is_file():
                continue
            if self.fmt == "parquet":
                meta = _parquet_meta(p)
                if meta is None or meta.get("plan") != self.manifest["plan"]:
                    continue
            done.add(i)
        return done

    def write(self, index: int, df, extra: Mapping[str, Any]) -> Path:
        """Write one chunk atomically (temporary file, then rename)."""
        final = self.path(index)
        tmp = self.dir / f".{final.name}.{os.getpid()}.tmp"
        if self.fmt == "parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(df, preserve_index=False)
            meta = dict(table.schema.metadata or {})
            meta[b"normalform"] = json.dumps({**self.manifest, **dict(extra)}, sort_keys=True, default=str).encode()
            pq.write_table(table.replace_schema_metadata(meta), tmp)
        else:
            df.to_csv(tmp, index=False, float_format="%.17g")
        os.replace(tmp, final)
        return final

    def read(self, index: int):
        return _read_chunk(self.path(index), self.fmt)

    @staticmethod
    def _write_text(path: Path, text: str) -> None:
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(text + "\n")
        os.replace(tmp, path)


def _parquet_meta(path: Path) -> dict | None:
    import pyarrow.parquet as pq

    try:
        meta = pq.read_schema(path).metadata or {}
        return json.loads(meta[b"normalform"])
    except Exception:  # unreadable or foreign file: not a finished chunk of this plan
        return None


def _read_chunk(path: Path, fmt: str):
    import pandas as pd

    if fmt == "parquet":
        return pd.read_parquet(path)
    return pd.read_csv(path, dtype={"error": str, "criticality": str}, keep_default_na=True)


def read_sweep(directory: str | Path):
    """Read a sweep's output directory back as one DataFrame (index ``sample``), metadata in ``attrs``.

    Chunks not yet written are missing from the frame; ``attrs["normalform"]["chunks_present"]``
    counts those present.

    Parameters
    ----------
    directory : str or Path
        The ``output`` directory of :func:`sweep`.

    Returns
    -------
    pandas.DataFrame
        The samples written so far, with the sweep's manifest in ``attrs["normalform"]``.

    Raises
    ------
    OutputPathError
        The directory is not a sweep directory (no manifest).

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import pathlib, tempfile
    >>> from normalform.sweep import read_sweep, sweep
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "sweep"
    >>> _ = sweep(rig, ["k_a3=0:6000:4"], quantities="l1", output=out)
    >>> df = read_sweep(out)
    >>> len(df), df.attrs["normalform"]["chunks_present"] >= 1
    (4, True)
    """
    import pandas as pd


    d = Path(directory)
    m = d / MANIFEST
    if not m.is_file():
        raise OutputPathError(f"{str(d)!r} is not a sweep directory (no {MANIFEST}).")
    manifest = json.loads(m.read_text())
    fmt = manifest["format"]
    frames = [_read_chunk(d / _chunk_name(i, fmt), fmt) for i in range(manifest["chunks"])
              if (d / _chunk_name(i, fmt)).is_file()]
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    df = finish_frame(df.sort_values("sample") if len(df) else df)
    df.attrs["normalform"] = {**manifest, "chunks_present": len(frames)}
    return df


def finish_frame(df):
    """Index ``sample``, the criticality column categorical (sub/super/degenerate)."""
    import pandas as pd

    if "criticality" in df.columns and not isinstance(df["criticality"].dtype, pd.CategoricalDtype):
        df["criticality"] = pd.Categorical(df["criticality"].where(df["criticality"].isin(CRITICALITY)),
                                           categories=CRITICALITY)
    if "error" in df.columns:
        df["error"] = df["error"].fillna("").astype(str)
    if "sample" in df.columns:
        df = df.set_index("sample")
    return df
