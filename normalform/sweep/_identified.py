"""Identified model files for sweeps: the parameters and covariance of an ``[identification]`` table.

:func:`read_identified_model` reads the file :func:`normalform.identify.write_identified_model`
writes; :func:`load_sweep_model` gives the sweep its System (a model file or an identified model).
"""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import ModelFileError
from ..model._system import load_model, system_from_dict

__all__ = ["IdentifiedModel", "read_identified_model", "load_sweep_model"]

_MODELS: dict[str, tuple[str, Any]] = {}


@dataclass(frozen=True)
class IdentifiedModel:
    """A model with the identified parameters' estimates and covariance.

    Read from an identified model file by :func:`read_identified_model`; the distribution
    ``N(values, covariance)`` that :func:`margin_distribution` samples.

    Parameters
    ----------
    system : System
        The model (defaults = the fitted values).
    method : str
        How the parameters were identified.
    parameters : tuple of str
        The covariance's row order.
    values, stderr : ndarray (p,)
        Estimates and standard errors (read-only).
    covariance : ndarray (p, p)
        Symmetric positive semi-definite (read-only).
    data : tuple of str, default ()
        The measurements used.
    path : str, optional
        Where it was read from.
    sha256 : str, default ""
        The file's content hash.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import pathlib, tempfile
    >>> from normalform.identify import write_identified_model
    >>> from normalform.sweep import margin_distribution, read_identified_model
    >>> path = write_identified_model(pathlib.Path(tempfile.mkdtemp()) / "section.toml", rig,
    ...                               parameters=["k_a3"], values=[5000.0], covariance=[[500.0**2]],
    ...                               method="example", data=["lco.csv"])
    >>> ident = read_identified_model(path)
    >>> ident.parameters, ident.stderr.tolist()
    (('k_a3',), [500.0])
    >>> ident.sample(4, seed=1).shape
    (4, 1)
    """

    system: Any = field(repr=False)
    method: str
    parameters: tuple[str, ...]
    values: np.ndarray
    stderr: np.ndarray
    covariance: np.ndarray = field(repr=False)
    data: tuple[str, ...] = ()
    path: str | None = None
    sha256: str = ""

    def __post_init__(self):
        for name in ("values", "stderr", "covariance"):
            a = np.array(getattr(self, name), dtype=float, copy=True)
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    def sample(self, n: int, seed: int = 0) -> np.ndarray:
        """``n`` draws of ``N(values, covariance)`` as an ``(n, p)`` array (reproducible from ``seed``).

        ``theta = values + V sqrt(Lambda) z`` with ``C = V Lambda V^T`` (negative round-off
        eigenvalues set to zero), so a rank-deficient covariance is sampled exactly.

        Parameters
        ----------
        n : int
            Number of draws.
        seed : int, default 0
            Random seed.

        Returns
        -------
        ndarray (n, p)
            The draws.
        """
        lam, V = np.linalg.eigh(self.covariance)
        L = V * np.sqrt(np.clip(lam, 0.0, None))
        z = np.random.default_rng(seed).standard_normal((int(n), len(self.parameters)))
        return self.values + z @ L.T


def _fail(where: str, msg: str) -> ModelFileError:
    return ModelFileError(f"{where}: [identification] {msg}")


def read_identified_model(path: str | Path) -> IdentifiedModel:
    """Read an identified model file and check its ``[identification]`` table.

    Parameters
    ----------
    path : str or Path
        A TOML model file with an ``[identification]`` table (written by
        :func:`normalform.identify.write_identified_model` or ``normalform identify``).

    Returns
    -------
    IdentifiedModel
        The model with the estimates and covariance.

    Raises
    ------
    ModelFileError
        Not a model file, no ``[identification]`` table, or an inconsistent one: unknown
        parameter names, lengths that differ, a covariance that is not symmetric positive
        semi-definite, ``stderr`` not ``sqrt(diag(covariance))``, ``values`` not the defaults.

    See Also
    --------
    normalform.identify.read_identification : the table alone.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import pathlib, tempfile
    >>> from normalform.identify import write_identified_model
    >>> from normalform.sweep import margin_distribution, read_identified_model
    >>> path = write_identified_model(pathlib.Path(tempfile.mkdtemp()) / "section.toml", rig,
    ...                               parameters=["k_a3"], values=[5000.0], covariance=[[500.0**2]],
    ...                               method="example", data=["lco.csv"])
    >>> ident = read_identified_model(path)
    >>> ident.method, float(ident.system.defaults["k_a3"])
    ('example', 5000.0)
    """
    p = Path(path)
    where = str(p)
    if not p.is_file():
        raise ModelFileError(f"identified model file {where!r} does not exist.")
    raw = p.read_bytes()
    try:
        data = tomllib.loads(raw.decode())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{where} is not valid TOML: {exc}") from None
    ident = data.pop("identification", None)
    if not isinstance(ident, Mapping):
        raise ModelFileError(f"{where} has no [identification] table; write one with "
                             "`normalform identify ... --output-model FILE`.")
    system = system_from_dict(data, where=where)
    names = ident.get("parameters")
    if not isinstance(names, list) or not names or not all(isinstance(s, str) for s in names):
        raise _fail(where, "parameters must be a non-empty list of parameter names.")
    if len(set(names)) != len(names):
        raise _fail(where, f"parameters {names} repeat a name.")
    unknown = [s for s in names if s not in system.parameter_names]
    if unknown:
        raise _fail(where, f"parameters {unknown} are not parameters of the model {list(system.parameter_names)}.")
    m = len(names)

    def vector(key):
        v = ident.get(key)
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise _fail(where, f"{key} must be a list of {m} numbers.") from None
        if a.shape != (m,) or not np.all(np.isfinite(a)):
            raise _fail(where, f"{key} must be a list of {m} finite numbers (one per parameter), got {v!r}.")
        return a

    values, stderr = vector("values"), vector("stderr")
    try:
        C = np.asarray(ident.get("covariance"), dtype=float)
    except (TypeError, ValueError):
        raise _fail(where, f"covariance must be a {m} x {m} table of numbers.") from None
    if C.shape != (m, m) or not np.all(np.isfinite(C)):
        raise _fail(where, f"covariance must be a {m} x {m} table of finite numbers.")
    scale = max(float(np.abs(C).max()), 1e-300)
    if np.abs(C - C.T).max() > 1e-10 * scale:
        raise _fail(where, "covariance is not symmetric.")
    lam = np.linalg.eigvalsh(0.5 * (C + C.T))
    if lam.min() < -1e-9 * max(lam.max(), 1e-300):
        raise _fail(where, f"covariance is not positive semi-definite (eigenvalue {lam.min():.3g}).")
    if np.any(stderr < 0) or not np.allclose(stderr, np.sqrt(np.clip(np.diag(C), 0, None)), rtol=1e-6, atol=0):
        raise _fail(where, "stderr must equal sqrt(diag(covariance)) (standard errors, not variances).")
    defaults = np.array([float(system.defaults[s]) for s in names])
    if not np.allclose(values, defaults, rtol=1e-12, atol=0):
        raise _fail(where, f"values {values.tolist()} differ from the [parameters] defaults {defaults.tolist()}; "
                           "the defaults must be the fitted values.")
    method = ident.get("method", "")
    files = ident.get("data", [])
    if not isinstance(method, str) or not isinstance(files, list):
        raise _fail(where, "method must be a string and data a list of file names.")
    return IdentifiedModel(system=system, method=method, parameters=tuple(names), values=values, stderr=stderr,
                           covariance=0.5 * (C + C.T), data=tuple(map(str, files)), path=where,
                           sha256=hashlib.sha256(raw).hexdigest())


def load_sweep_model(source: Any):
    """:func:`normalform.load_model`, also accepting an identified model file (its model part).

    A file loaded before (same path and content) gives the same System object, whose compiled
    kernels are then reused.
    """
    if not isinstance(source, (str, Path)) or not Path(source).is_file():
        return load_model(source)
    key = str(Path(source).resolve())
    sha = hashlib.sha256(Path(source).read_bytes()).hexdigest()
    hit = _MODELS.get(key)
    if hit is not None and hit[0] == sha:
        return hit[1]
    system = _load_file(source)
    if len(_MODELS) > 16:
        _MODELS.clear()
    _MODELS[key] = (sha, system)
    return system


def _load_file(source):
    try:
        return load_model(source)
    except ModelFileError:
        if isinstance(source, (str, Path)) and Path(source).suffix == ".toml" and Path(source).is_file():
            try:
                has_table = "identification" in tomllib.loads(Path(source).read_text())
            except (tomllib.TOMLDecodeError, UnicodeDecodeError):
                has_table = False
            if has_table:
                return read_identified_model(source).system
        raise
