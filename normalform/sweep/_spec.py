"""What a sweep computes: parsed and validated inputs, before any work starts.

Everything here is cheap and strict.  ``NAME=LO:HI:N`` grids, quantity lists, sample files and
scheduler addresses are parsed with ``float``/``int`` and regular expressions only (never
``sympify``/``eval``), and every error names the option as the caller wrote it (``--over`` on
the command line, ``over=`` in Python).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ..errors import DataError, OptionError

__all__ = ["Axis", "Quantity", "SampleSet", "Interface", "parse_over", "parse_quantities", "grid_samples",
           "file_samples", "parse_scheduler", "QUANTITY_HELP"]

QUANTITY_HELP = (
    "hopf (flutter speed), omega (flutter frequency, rad/s), l1, l2, ... (Lyapunov coefficients), "
    "criticality, fold (fold-of-cycles speed, by continuation), amplitude@U (normal-form LCO amplitude at U)"
)

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_INT = re.compile(r"[0-9]+\Z")
_ADDRESS = re.compile(r"(tcp|tls|ws|wss|inproc|ucx)://[^\s:/]+(:[0-9]{1,5})?/?\Z")


@dataclass(frozen=True)
class Interface:
    """How the caller names options, so that messages use the caller's words.

    ``Interface("cli").opt("over")`` is ``"--over"``; ``Interface("python").opt("over")`` is ``"over="``.
    """

    kind: str = "python"

    def opt(self, name: str) -> str:
        return f"--{name.replace('_', '-')}" if self.kind == "cli" else f"{name}="


def _number(text: str, what: str) -> float:
    """A finite float from ``text`` (``float()`` syntax only)."""
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise OptionError(f"{what}: {text!r} is not a number.") from None
    if not math.isfinite(v):
        raise OptionError(f"{what}: {text!r} is not a finite number.")
    return v


@dataclass(frozen=True)
class Axis:
    """One swept parameter of a grid: ``n`` equally spaced values from ``lo`` to ``hi``.

    Built by :func:`parse_over`.

    Parameters
    ----------
    name : str
        The parameter.
    lo, hi : float
        First and last value.
    n : int
        Number of values.

    Examples
    --------
    >>> from normalform.sweep._spec import Axis
    >>> ax = Axis("k_a", 50.0, 58.0, 5)
    >>> ax.values.tolist(), str(ax)
    ([50.0, 52.0, 54.0, 56.0, 58.0], 'k_a=50:58:5')
    """

    name: str
    lo: float
    hi: float
    n: int

    @property
    def values(self) -> np.ndarray:
        """The axis values, ``numpy.linspace(lo, hi, n)``.

        Returns
        -------
        ndarray
            The ``n`` values.
        """
        return np.linspace(self.lo, self.hi, self.n)

    def to_dict(self) -> dict:
        """The axis as plain data.

        Returns
        -------
        dict
            ``name``, ``lo``, ``hi``, ``n``.
        """
        return {"name": self.name, "lo": self.lo, "hi": self.hi, "n": self.n}

    def __str__(self) -> str:
        return f"{self.name}={self.lo:g}:{self.hi:g}:{self.n}"


def parse_over(items: Any, ui: Interface = Interface()) -> tuple[Axis, ...]:
    """Parse grid axes: ``"NAME=LO:HI:N"`` strings, or (Python) a mapping ``name -> (lo, hi, n)``.

    Parameters
    ----------
    items : str or sequence of str or mapping or None
        The axes (``None``: none).
    ui : Interface, default Interface("python")
        How the caller names options, for messages (``--over`` for the CLI).

    Returns
    -------
    tuple of Axis
        The axes, in the order given (the first varies slowest in the grid).

    Raises
    ------
    OptionError
        A malformed entry, a name that is not a parameter name, a non-number, ``N < 1``,
        ``N = 1`` with ``LO != HI`` (or ``N > 1`` with ``LO = HI``), or a repeated name.

    Examples
    --------
    >>> from normalform.sweep._spec import parse_over
    >>> parse_over(["k_a2=0:1500:31", "k_a3=-2000:8000:21"])[1]
    Axis(name='k_a3', lo=-2000.0, hi=8000.0, n=21)
    >>> parse_over({"k_a": (50, 58, 5)})[0].values
    array([50., 52., 54., 56., 58.])
    """
    flag = ui.opt("over")
    if items is None:
        return ()
    if isinstance(items, str):
        items = [items]
    if isinstance(items, Mapping):
        entries = []
        for name, spec in items.items():
            if isinstance(spec, str):
                entries.append(f"{name}={spec}")
                continue
            try:
                lo, hi, n = spec
            except (TypeError, ValueError):
                raise OptionError(f"{flag} {{{name!r}: ...}} expects (lo, hi, n), got {spec!r}.") from None
            entries.append((str(name), lo, hi, n))
    else:
        entries = list(items)
    axes = []
    for e in entries:
        if isinstance(e, tuple):
            name, lo, hi, n = e
            lo_s, hi_s, n_s = str(lo), str(hi), str(n)
            text = f"{name}={lo}:{hi}:{n}"
        else:
            text = str(e)
            if text.count("=") != 1:
                raise OptionError(f"{flag} expects NAME=LO:HI:N (e.g. k_a2=0:1500:31), got {text!r}.")
            name, rng = (s.strip() for s in text.split("="))
            parts = rng.split(":")
            if len(parts) != 3:
                raise OptionError(f"{flag} expects NAME=LO:HI:N with three ':'-separated fields "
                                  f"(e.g. k_a2=0:1500:31), got {text!r}.")
            lo_s, hi_s, n_s = (p.strip() for p in parts)
            n = None
        if not _NAME.match(name or ""):
            raise OptionError(f"{flag} {text!r}: {name!r} is not a parameter name.")
        lo_v = _number(lo_s, f"{flag} {text!r} LO")
        hi_v = _number(hi_s, f"{flag} {text!r} HI")
        if isinstance(n, (int, np.integer)) and not isinstance(n, bool):
            n_v = int(n)
        elif _INT.match(n_s):
            n_v = int(n_s)
        else:
            raise OptionError(f"{flag} {text!r}: N = {n_s!r} must be a whole number of points (e.g. 31).")
        if n_v < 1:
            raise OptionError(f"{flag} {text!r}: N must be at least 1.")
        if n_v == 1 and lo_v != hi_v:
            raise OptionError(f"{flag} {text!r}: one point (N = 1) needs LO = HI; use N >= 2 for a range.")
        if n_v > 1 and lo_v == hi_v:
            raise OptionError(f"{flag} {text!r}: LO = HI gives {n_v} identical points; use N = 1.")
        if any(a.name == name for a in axes):
            raise OptionError(f"{flag}: parameter {name!r} is swept twice.")
        axes.append(Axis(name, lo_v, hi_v, n_v))
    return tuple(axes)


@dataclass(frozen=True)
class Quantity:
    """A column the sweep computes.

    ``kind`` is ``"hopf"``, ``"omega"``, ``"lyapunov"`` (``l_j = Re c_j / omega``, Kuznetsov),
    ``"criticality"``, ``"fold"`` or ``"amplitude"`` (at parameter value ``at``).  Built by
    :func:`parse_quantities`.

    Parameters
    ----------
    column : str
        Column name (``"l1"``, ``"amplitude@16.4"``).
    kind : str
        The kind above.
    j : int, default 0
        Index of a Lyapunov coefficient.
    at : float, default nan
        Parameter value of an amplitude.

    Examples
    --------
    >>> from normalform.sweep._spec import parse_quantities
    >>> q = parse_quantities("l2")[0]
    >>> q.kind, q.j, q.needs_normal_form, q.min_order
    ('lyapunov', 2, True, 5)
    """

    column: str
    kind: str
    j: int = 0
    at: float = math.nan

    @property
    def needs_normal_form(self) -> bool:
        """Whether the quantity comes from the normal form (Lyapunov coefficients, criticality, amplitude).

        Returns
        -------
        bool
            True for normal-form quantities.
        """
        return self.kind in ("lyapunov", "criticality", "amplitude")

    @property
    def min_order(self) -> int:
        """The smallest normal-form order that gives the quantity (``2 j + 1`` for ``l_j``, else 3).

        Returns
        -------
        int
            The order.
        """
        return 2 * self.j + 1 if self.kind == "lyapunov" else 3


def parse_quantities(spec: str | Sequence[str], ui: Interface = Interface()) -> tuple[Quantity, ...]:
    """Parse ``"hopf,omega,l1,l2,criticality,fold,amplitude@16.4"`` (or a list of such names).

    Parameters
    ----------
    spec : str or sequence of str
        Comma-separated names, or a list.
    ui : Interface, default Interface("python")
        How the caller names options, for messages (``--quantities`` for the CLI).

    Returns
    -------
    tuple of Quantity
        The quantities, in the order given.

    Raises
    ------
    OptionError
        An empty or unknown entry, a repeated one, or none at all.

    Examples
    --------
    >>> from normalform.sweep._spec import parse_quantities
    >>> [q.column for q in parse_quantities("hopf,l1,amplitude@16.4")]
    ['hopf', 'l1', 'amplitude@16.4']
    """
    flag = ui.opt("quantities")
    items = spec.split(",") if isinstance(spec, str) else list(spec)
    out: list[Quantity] = []
    for raw in items:
        s = str(raw).strip()
        if not s:
            raise OptionError(f"{flag}: empty entry in {spec!r}; separate quantities by single commas.")
        if s in ("hopf", "omega", "criticality", "fold"):
            q = Quantity(s, s)
        elif re.fullmatch(r"l[1-9][0-9]*", s):
            q = Quantity(s, "lyapunov", j=int(s[1:]))
        elif s.startswith("amplitude@"):
            at = s.split("@", 1)[1].strip()
            q = Quantity(f"amplitude@{at}", "amplitude", at=_number(at, f"{flag} {s!r}: the speed after '@'"))
        else:
            raise OptionError(f"{flag}: unknown quantity {s!r}; choose from {QUANTITY_HELP}.")
        if any(o.column == q.column for o in out):
            raise OptionError(f"{flag}: {q.column!r} is listed twice.")
        out.append(q)
    if not out:
        raise OptionError(f"{flag}: name at least one quantity ({QUANTITY_HELP}).")
    return tuple(out)


@dataclass(frozen=True)
class SampleSet:
    """The parameter values of every sample: ``values[i, k]`` is parameter ``names[k]`` of sample ``i``.

    ``kind`` is ``"grid"`` (``shape`` the grid shape, C order: the first axis varies slowest),
    ``"file"`` or ``"distribution"``; ``spec`` describes the source for the output metadata.

    Parameters
    ----------
    kind : str
        ``"grid"``, ``"file"`` or ``"distribution"``.
    names : tuple of str
        The swept parameters.
    values : array_like (n, len(names))
        The samples (stored read-only).
    spec : mapping
        Description of the source.
    shape : tuple of int, optional
        The grid shape.

    Examples
    --------
    >>> from normalform.sweep._spec import SampleSet
    >>> s = SampleSet("file", ("k_a",), [[50.0], [55.0]], {})
    >>> s.n, s.column("k_a").tolist()
    (2, [50.0, 55.0])
    """

    kind: str
    names: tuple[str, ...]
    values: np.ndarray = field(repr=False)
    spec: Mapping[str, Any] = field(repr=False)
    shape: tuple[int, ...] | None = None

    def __post_init__(self):
        v = np.array(self.values, dtype=float, copy=True).reshape(-1, len(self.names))
        v.flags.writeable = False
        object.__setattr__(self, "values", v)

    @property
    def n(self) -> int:
        """Number of samples.

        Returns
        -------
        int
            Rows of ``values``.
        """
        return int(self.values.shape[0])

    def column(self, name: str) -> np.ndarray:
        """The values of one parameter over the samples.

        Parameters
        ----------
        name : str
            One of ``names``.

        Returns
        -------
        ndarray
            One value per sample.
        """
        return self.values[:, self.names.index(name)]


def grid_samples(axes: Sequence[Axis]) -> SampleSet:
    """The Cartesian grid of ``axes`` (C order: the last axis varies fastest)."""
    mesh = np.meshgrid(*[a.values for a in axes], indexing="ij")
    values = np.stack([m.ravel() for m in mesh], axis=1) if axes else np.zeros((0, 0))
    return SampleSet("grid", tuple(a.name for a in axes), values, {"kind": "grid", "axes": [a.to_dict() for a in axes]},
                     tuple(a.n for a in axes))


def file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def file_samples(path: str | Path, ui: Interface = Interface()) -> SampleSet:
    """Samples from a CSV or Parquet file: one column per parameter (named as in the model), one row per sample.

    Raises
    ------
    DataError
        Missing file, no rows, a non-numeric or non-finite entry.
    """
    import pandas as pd

    flag = ui.opt("samples")
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{flag} {str(path)!r}: no such file.")
    try:
        if path.suffix.lower() in (".parquet", ".pq"):
            df = pd.read_parquet(path)
        else:
            df = pd.read_csv(path)
    except Exception as exc:  # pandas raises many kinds (ParserError, UnicodeDecodeError, ArrowInvalid, ...)
        raise DataError(f"{flag} {str(path)!r} cannot be read as CSV/Parquet: {exc}") from exc
    df = df.drop(columns=[c for c in ("sample",) if c in df.columns])
    if df.shape[0] == 0 or df.shape[1] == 0:
        raise DataError(f"{flag} {str(path)!r} has no samples (it needs a header of parameter names and one row "
                        "per sample).")
    names = tuple(str(c).strip() for c in df.columns)
    for c in names:
        if not _NAME.match(c):
            raise DataError(f"{flag} {str(path)!r}: column {c!r} is not a parameter name.")
    try:
        values = df.to_numpy(dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"{flag} {str(path)!r}: every entry must be a number.") from None
    bad = np.argwhere(~np.isfinite(values))
    if bad.size:
        i, k = bad[0]
        raise DataError(f"{flag} {str(path)!r}: row {i + 1}, column {names[k]!r} is not a finite number.")
    return SampleSet("file", names, values, {"kind": "file", "path": str(path), "sha256": file_sha256(path)})


def check_parameters(system, names: Iterable[str], parameter: str, ui: Interface, where: str) -> None:
    """Every swept name is a parameter of the model and is not the bifurcation parameter."""
    for name in names:
        if name not in system.parameter_names:
            raise system._unknown_parameter(name, f"{where}: swept parameter")
        if name == parameter:
            raise OptionError(
                f"{where}: {name!r} is the bifurcation parameter; the sweep computes its critical value "
                f"(the quantity 'hopf'). Sweep other parameters, or choose another with {ui.opt('parameter')}.")


def parse_scheduler(address: Any, ui: Interface = Interface()) -> Any:
    """``None`` (local cluster), ``"synchronous"`` (in this process), a scheduler address, or a Client."""
    if address is None or not isinstance(address, str):
        return address
    a = address.strip()
    if a in ("synchronous", "local"):
        return a
    if "://" not in a and re.fullmatch(r"[^\s:/]+:[0-9]{1,5}", a):
        a = "tcp://" + a
    if not _ADDRESS.match(a):
        raise OptionError(f"{ui.opt('scheduler')} expects a Dask scheduler address such as tcp://127.0.0.1:8786 "
                          f"(or 'synchronous' to run in this process), got {address!r}.")
    port = a.rsplit(":", 1)[-1].rstrip("/")
    if port.isdigit() and not 0 < int(port) < 65536:
        raise OptionError(f"{ui.opt('scheduler')} {address!r}: port {port} is out of range.")
    return a


def digest(obj: Any) -> str:
    """sha256 of a JSON-able object (sorted keys): identifies a sweep's inputs."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def model_identity(system, source: Any) -> dict:
    """Name, path and content hash of the model (the file's bytes, or the system's definition)."""
    if isinstance(source, (str, Path)) and Path(source).is_file():
        return {"name": system.name, "path": str(source), "sha256": file_sha256(source)}
    import sympy as sp

    text = json.dumps({"states": list(system.state_names), "rhs": [sp.srepr(e) for e in system.rhs],
                       "defaults": {k: sp.srepr(v) for k, v in system.defaults.items()}}, sort_keys=True)
    return {"name": system.name, "path": None, "sha256": hashlib.sha256(text.encode()).hexdigest()}
