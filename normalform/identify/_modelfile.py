"""Identified model files: a TOML model with the fitted values, their covariance and provenance.

:func:`write_identified_model` writes a file that :func:`normalform.load_model` (and so
``normalform report``, ``continue`` and ``identify``) reads: the fitted values are the
``[parameters]`` defaults, a mechanical model keeps its ``[mechanical]`` form (``M, D, K, N``:
what CBC, control and identification need), and an ``[identification]`` table records::

    [identification]
    method = "..."                      # free text: what was fitted how
    parameters = ["k_a", "c_a", ...]    # identified names, the order of the covariance rows
    values = [..]                       # floats, equal to those parameters' defaults
    stderr = [..]
    covariance = [[..], ..]             # symmetric positive semi-definite, SI units
    data = ["...csv", ...]              # provenance (file names, configuration)

:func:`read_identification` reads and checks that table (e.g. to sample the parameter
uncertainty).  Exact parameter values (rationals) are written as strings (``"3/20"``), read
back exactly; fitted values as floats (``repr``, so they round-trip).
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import sympy as sp

from .._frozen import FrozenResult
from ..errors import ModelFileError
from ..model._system import load_model

__all__ = ["Identification", "write_identified_model", "read_identification", "model_to_toml"]


def _tstr(s: str) -> str:
    return json.dumps(str(s))


def _tnum(v: float) -> str:
    v = float(v)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)


def _exact_decimal(p: int, q: int) -> str:
    """``p/q`` as a terminating decimal string when it is one ("3529.4"), else the fraction ("1/3")."""
    a = b = 0
    r = q
    while r % 2 == 0:
        r //= 2
        a += 1
    while r % 5 == 0:
        r //= 5
        b += 1
    if r != 1:
        return f"{p}/{q}"
    n = max(a, b)
    digits = abs(p) * (10**n // q)
    sign = "-" if p < 0 else ""
    if n == 0:
        return f"{sign}{digits}"
    txt = str(digits).rjust(n + 1, "0")
    return f"{sign}{txt[:-n]}.{txt[-n:]}".rstrip("0").rstrip(".") if "." in f"{txt[:-n]}.{txt[-n:]}" else f"{sign}{txt}"


def _tval(v: Any) -> str:
    """A parameter default: exact rationals/integers as strings/ints, other numbers as floats."""
    if isinstance(v, (float, np.floating)):
        return _tnum(v)
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v))
    e = sp.sympify(v)
    if e.is_Integer:
        return str(int(e))
    if e.is_Rational:
        return _tstr(_exact_decimal(int(e.p), int(e.q)))
    if e.is_Float:
        return _tnum(float(e))
    return _tstr(sp.sstr(e))


def _texpr(e) -> str:
    return _tstr(sp.sstr(sp.sympify(e)))


def model_to_toml(system, *, floats: Mapping[str, float] | None = None, header: str = "") -> str:
    """TOML text of ``system`` (``[mechanical]`` form when it has one), ``floats`` overriding defaults."""
    floats = dict(floats or {})
    out = [f"# {line}" for line in header.splitlines()] + ([""] if header else [])
    out.append(f"name = {_tstr(system.name)}")
    if system.description:
        out.append(f"description = {_tstr(system.description)}")
    mech = system.mechanical
    if mech is None:
        out.append("states = [" + ", ".join(_tstr(s) for s in system.state_names) + "]")
    out += ["", "[parameters]"]
    for k, v in system.defaults.items():
        if v is None:
            raise ModelFileError(f"parameter {k!r} has no default value; an identified model needs every value.")
        out.append(f"{k} = {_tnum(floats[k]) if k in floats else _tval(v)}")
    if mech is None:
        out += ["", "[equations]"]
        for s, e in zip(system.state_names, system.rhs):
            out.append(f"{s} = {_texpr(e)}")
    else:
        out += ["", "[mechanical]",
                "coordinates = [" + ", ".join(_tstr(c.name) for c in mech.coordinates) + "]",
                "velocities = [" + ", ".join(_tstr(v.name) for v in mech.velocities) + "]",
                f"ordering = {_tstr(mech.ordering)}"]
        for label, X in (("M", mech.M), ("D", mech.D), ("K", mech.K)):
            rows = ["[" + ", ".join(_texpr(X[i, j]) for j in range(X.shape[1])) + "]" for i in range(X.shape[0])]
            out.append(f"{label} = [\n    " + ",\n    ".join(rows) + ",\n]")
        out.append("N = [" + ", ".join(_texpr(e) for e in mech.N) + "]")
        if any(sp.sympify(e) != 0 for e in mech.F):
            out.append("F = [" + ", ".join(_texpr(e) for e in mech.F) + "]")
    h = system.hopf
    if h is not None:
        out += ["", "[hopf]", f"parameter = {_tstr(h.parameter)}"]
        if h.bracket is not None:
            out.append(f"bracket = [{_tnum(h.bracket[0])}, {_tnum(h.bracket[1])}]")
        if h.guess is not None:
            out.append(f"guess = {_tnum(h.guess)}")
        if h.equilibrium is not None:
            out.append("equilibrium = {" + ", ".join(f"{k} = {_tnum(v)}" for k, v in h.equilibrium.items()) + "}")
    return "\n".join(out) + "\n"


def write_identified_model(path: str | Path, system, *, parameters: Sequence[str], values: Sequence[float],
                           covariance, method: str, data: Sequence[str], header: str = "") -> Path:
    """Write an identified model file and check that it loads back.

    A TOML model (``[parameters]`` with the fitted values as defaults, the ``[mechanical]`` form
    ``M, D, K, N`` when the model has one, ``[hopf]``) with an ``[identification]`` table:
    ``method``, ``parameters``, ``values``, ``stderr``, ``covariance`` (SI units) and ``data``
    (provenance).  :func:`normalform.load_model` reads it; :func:`read_identification` reads the
    table.

    Parameters
    ----------
    path : str or Path
        The ``.toml`` file to write (folders are created).
    system : System
        The model, holding the identified values as defaults already.
    parameters : sequence of str
        The identified parameters (the order of the covariance rows).
    values : sequence of float
        Their values; must equal the model's defaults.
    covariance : array_like (p, p)
        Their covariance, finite, symmetric positive semi-definite.
    method : str
        What was fitted how (free text).
    data : sequence of str
        Provenance (file names, configuration).
    header : str, default ""
        Comment lines at the top of the file.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    ModelFileError
        The path is not ``.toml``, a parameter is unknown or its value differs from the
        default, the covariance is not a finite symmetric positive semi-definite ``p x p``
        matrix, or the written file does not load back.

    Examples
    --------
    >>> import normalform as nf
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import tempfile, pathlib
    >>> from normalform.identify import read_identification, write_identified_model
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "section.toml"
    >>> _ = write_identified_model(path, rig.with_defaults(k_a=54.2), parameters=["k_a"], values=[54.2],
    ...                            covariance=[[0.04]], method="example", data=["free_decay.csv"])
    >>> import normalform as nf
    >>> float(nf.load_model(path).defaults["k_a"])
    54.2
    """
    path = Path(path)
    if path.suffix != ".toml":
        raise ModelFileError(f"identified models are written as TOML: give a .toml path, not {path.name!r}.")
    names = list(parameters)
    vals = np.asarray(values, dtype=float)
    C = np.asarray(covariance, dtype=float)
    p = len(names)
    if vals.shape != (p,) or C.shape != (p, p):
        raise ModelFileError(f"{p} parameters need {p} values and a {p}x{p} covariance, got {vals.shape}, {C.shape}.")
    if not np.all(np.isfinite(C)) or not np.all(np.isfinite(vals)):
        raise ModelFileError("the covariance (or a value) is not finite: a parameter is not identifiable from the "
                             "data; change the structure or the free set before writing the model.")
    C = 0.5 * (C + C.T)
    w = np.linalg.eigvalsh(C) if p else np.array([])
    if p and w.min() < -1e-10 * max(w.max(), 1e-300):
        raise ModelFileError(f"the covariance is not positive semi-definite (smallest eigenvalue {w.min():.3g}).")
    for n, v in zip(names, vals):
        if n not in system.parameter_names:
            raise ModelFileError(f"identified parameter {n!r} is not a parameter of {system.name!r}.")
        d = float(system.defaults[n])
        if not math.isclose(d, float(v), rel_tol=1e-12, abs_tol=0.0):
            raise ModelFileError(f"identified value of {n!r} ({v!r}) differs from the model's default ({d!r}).")
    text = model_to_toml(system, floats=dict(zip(names, map(float, vals))), header=header)
    sd = np.sqrt(np.maximum(np.diag(C), 0.0))
    text += "\n".join([
        "", "[identification]", f"method = {_tstr(method)}",
        "parameters = [" + ", ".join(_tstr(n) for n in names) + "]",
        "values = [" + ", ".join(_tnum(v) for v in vals) + "]",
        "stderr = [" + ", ".join(_tnum(v) for v in sd) + "]",
        "covariance = [\n    " + ",\n    ".join("[" + ", ".join(_tnum(x) for x in row) + "]" for row in C) + ",\n]",
        "data = [" + ", ".join(_tstr(d) for d in data) + "]", ""])
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)

    try:
        back = load_model(path)
    except Exception as exc:  # the file we wrote must load; say so clearly
        raise ModelFileError(f"the identified model written to {path} does not load back: {exc}") from exc
    for n, v in zip(names, vals):
        if float(back.defaults[n]) != float(v):
            raise ModelFileError(f"{path}: {n} reads back as {float(back.defaults[n])!r}, not {float(v)!r}.")
    read_identification(path)
    return path


@dataclass(repr=False, frozen=True)
class Identification(FrozenResult):
    """The ``[identification]`` table of an identified model file (:func:`read_identification`).

    Parameters
    ----------
    names : tuple of str
        Identified parameters (the order of the covariance rows).
    values, stderr : ndarray (p,)
        Values and standard errors.
    covariance : ndarray (p, p)
        Symmetric positive semi-definite, SI units.
    method : str
        What was fitted how.
    data : tuple of str
        Provenance.
    path : str
        The file read.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import tempfile, pathlib
    >>> from normalform.identify import read_identification, write_identified_model
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "section.toml"
    >>> _ = write_identified_model(path, rig.with_defaults(k_a=54.2), parameters=["k_a"], values=[54.2],
    ...                            covariance=[[0.04]], method="example", data=["free_decay.csv"])
    >>> ident = read_identification(path)
    >>> ident.as_dict(), ident.sample(3, rng=0).shape
    ({'k_a': 54.2}, (3, 1))
    """

    names: tuple
    values: np.ndarray
    stderr: np.ndarray
    covariance: np.ndarray = field(repr=False)
    method: str = ""
    data: tuple = ()
    path: str = ""

    def as_dict(self) -> dict:
        """The identified values by name.

        Returns
        -------
        dict of str to float
            Parameter -> value.
        """
        return {n: float(v) for n, v in zip(self.names, self.values)}

    def sample(self, n: int, rng=None) -> np.ndarray:
        """``n`` draws from ``N(values, covariance)``, shape ``(n, p)``.

        Parameters
        ----------
        n : int
            Number of draws.
        rng : int or numpy.random.Generator, optional
            Seed or generator.

        Returns
        -------
        ndarray (n, p)
            The draws.
        """
        rng = np.random.default_rng(rng)
        return rng.multivariate_normal(self.values, self.covariance, size=n, method="eigh")


def read_identification(path: str | Path) -> Identification:
    """Read and check the ``[identification]`` table of an identified model file.

    Parameters
    ----------
    path : str or Path
        A file written by :func:`write_identified_model` (or ``normalform identify run``).

    Returns
    -------
    Identification
        Names, values, standard errors, covariance and provenance.

    Raises
    ------
    ModelFileError
        No such file or table, inconsistent lengths, a covariance that is not symmetric positive
        semi-definite, stderr not its diagonal's square root, or values that differ from the
        ``[parameters]`` defaults.

    See Also
    --------
    normalform.sweep.read_identified_model : the model and its distribution, for sweeps.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import tempfile, pathlib
    >>> from normalform.identify import read_identification, write_identified_model
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "section.toml"
    >>> _ = write_identified_model(path, rig.with_defaults(k_a=54.2), parameters=["k_a"], values=[54.2],
    ...                            covariance=[[0.04]], method="example", data=["free_decay.csv"])
    >>> ident = read_identification(path)
    >>> ident.names, float(ident.stderr[0]), ident.method
    (('k_a',), 0.2, 'example')
    """
    path = Path(path)
    if not path.exists():
        raise ModelFileError(f"identified model file {str(path)!r} does not exist.")
    try:
        doc = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{path} is not valid TOML: {exc}") from exc
    t = doc.get("identification")
    if not isinstance(t, Mapping):
        raise ModelFileError(f"{path} has no [identification] table (not written by normalform identify?).")
    for k in ("method", "parameters", "values", "stderr", "covariance", "data"):
        if k not in t:
            raise ModelFileError(f"{path}: [identification] lacks {k!r}.")
    names = tuple(str(n) for n in t["parameters"])
    try:
        vals = np.asarray(t["values"], dtype=float)
        sd = np.asarray(t["stderr"], dtype=float)
        C = np.asarray(t["covariance"], dtype=float)
    except (TypeError, ValueError) as exc:
        raise ModelFileError(f"{path}: [identification] values, stderr and covariance must be numbers ({exc}).") from None
    p = len(names)
    if vals.shape != (p,) or sd.shape != (p,) or C.shape != (p, p):
        raise ModelFileError(f"{path}: {p} parameters but values {vals.shape}, stderr {sd.shape}, covariance {C.shape}.")
    if p and not np.allclose(C, C.T, rtol=1e-10, atol=1e-14 * float(np.max(np.abs(C)) or 1.0)):
        raise ModelFileError(f"{path}: the covariance is not symmetric.")
    if p:
        w = np.linalg.eigvalsh(0.5 * (C + C.T))
        if w.min() < -1e-10 * max(w.max(), 1e-300):
            raise ModelFileError(f"{path}: the covariance is not positive semi-definite (eigenvalue {w.min():.3g}).")
        if not np.allclose(sd, np.sqrt(np.maximum(np.diag(C), 0.0)), rtol=1e-9, atol=0.0):
            raise ModelFileError(f"{path}: stderr is not the square root of the covariance's diagonal.")
    pars = doc.get("parameters", {})
    for n, v in zip(names, vals):
        if n in pars and isinstance(pars[n], (int, float)) and not math.isclose(float(pars[n]), float(v), rel_tol=1e-12):
            raise ModelFileError(f"{path}: [identification] value of {n!r} ({v!r}) differs from its [parameters] "
                                 f"default ({pars[n]!r}).")
    return Identification(names=names, values=vals, stderr=sd, covariance=C, method=str(t["method"]),
                          data=tuple(str(d) for d in t["data"]), path=str(path))
