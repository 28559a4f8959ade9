"""Uncertainty of the flutter margin from an identification: sampled and delta-method bands.

An *identified model file* is a TOML model file (:func:`normalform.load_model` schema) with
one more table, written by ``normalform identify ... --output-model FILE``::

    [identification]
    method = "..."                      # how the parameters were identified
    parameters = ["k_a", "c_a", ...]    # identified names, the order of the covariance rows
    values = [..]                       # the fitted values (also the [parameters] defaults)
    stderr = [..]                       # sqrt(diag(covariance))
    covariance = [[..], ..]             # symmetric positive semi-definite
    data = ["...csv", ...]              # the measurements used

:func:`margin_distribution` draws ``theta ~ N(values, covariance)`` (a semi-definite
covariance is sampled through its eigen-decomposition, so tied parameters move together),
sweeps the samples (:func:`normalform.sweep.sweep`), and compares the sampled quantiles with
the linearised band ``Q(theta0) +- z sd``, ``sd^2 = g^T C g``, ``g = dQ/dtheta`` by central
differences with steps ``delta_step * stderr`` (the delta method).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .._frozen import FrozenResult
from ..errors import OptionError
from ._spec import Interface
from ..convention import CONVENTION
from ._plots import margin_histogram
from ._identified import IdentifiedModel, read_identified_model
from ._run import LazyExecutor, sweep
from ..progress import Progress, ProgressEvent, progress_reporter

__all__ = ["MarginDistribution",
           "margin_distribution"]


# ---------------------------------------------------------------------- the margin
def _normal_cdf(x: float) -> float:
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def _normal_ppf(p: float) -> float:
    from scipy.stats import norm

    return float(norm.ppf(p))


@dataclass(repr=False, frozen=True)
class MarginDistribution(FrozenResult):
    """The flutter margin's distribution: sampled quantiles beside the delta-method band.

    Built by :func:`margin_distribution`.

    Parameters
    ----------
    identification : IdentifiedModel
        The distribution sampled.
    samples : pandas.DataFrame
        One row per draw: parameters, quantities, error.
    delta_samples : pandas.DataFrame
        ``theta0`` and ``theta0 +- h_i e_i``, the finite-difference points.
    level : float
        Two-sided band, e.g. 0.9: the 5 % and 95 % quantiles.
    stats : dict
        Quantity -> ``{"sampled": {n, mean, sd, lo, median, hi}, "delta": {value, sd, gradient,
        lo, hi}}``.
    p_subcritical : dict
        ``{"sampled", "delta", "n"}``: ``P(l1 > 0)``.
    fold_exceeded : dict
        ``{"probability", "sampled", "delta"}``: the speed the LCO onset (fold, or the Hopf speed
        where no fold lies below it) exceeds with that probability.
    n_failed : int
        Samples with an error (left out of the statistics).
    seed : int
        Seed of the draws.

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
    >>> md = margin_distribution(None, path, 50, quantities="hopf,l1")
    >>> [round(q, 4) for q in md.quantiles]
    [0.05, 0.95]
    >>> lo, hi = md.band("l1")
    >>> dlo, dhi = md.band("l1", "delta")
    >>> round(lo, 2), round(hi, 2), round(dlo, 2), round(dhi, 2)
    (0.38, 0.46, 0.38, 0.47)
    """

    identification: IdentifiedModel = field(repr=False)
    samples: Any = field(repr=False)
    delta_samples: Any = field(repr=False)
    level: float
    stats: Mapping[str, Mapping[str, Any]]
    p_subcritical: Mapping[str, Any]
    fold_exceeded: Mapping[str, Any]
    n_failed: int
    seed: int

    @property
    def quantiles(self) -> tuple[float, float]:
        """The lower and upper quantile levels of the band, ``((1 - level) / 2, (1 + level) / 2)``.

        Returns
        -------
        tuple of float
            The two probabilities.
        """
        a = (1 - self.level) / 2
        return a, 1 - a

    def band(self, quantity: str, kind: str = "sampled") -> tuple[float, float]:
        """The ``(lo, hi)`` band of a quantity, ``kind`` ``"sampled"`` or ``"delta"``.

        Parameters
        ----------
        quantity : str
            A quantity of the sweep (``"hopf"``, ``"l1"``, ``"fold"``...).
        kind : {"sampled", "delta"}, default "sampled"
            Sampled quantiles or the delta-method band.

        Returns
        -------
        tuple of float
            ``(lo, hi)``.
        """
        s = self.stats[quantity][kind]
        return s["lo"], s["hi"]

    def to_dict(self) -> dict:
        """The distribution as plain data (JSON-serialisable), with the convention.

        Returns
        -------
        dict
            Model, identification, samples, level, statistics, ``P(l1 > 0)`` and the fold speed
            exceeded.
        """
        ident = self.identification
        return {
            "model": ident.system.name, "identification": {
                "method": ident.method, "parameters": list(ident.parameters), "values": ident.values.tolist(),
                "stderr": ident.stderr.tolist(), "path": ident.path, "sha256": ident.sha256},
            "n_samples": int(len(self.samples)), "seed": self.seed, "n_failed": self.n_failed, "level": self.level,
            "quantiles": list(self.quantiles), "stats": _jsonable(self.stats),
            "p_subcritical": _jsonable(self.p_subcritical), "fold_exceeded": _jsonable(self.fold_exceeded),
            "convention": CONVENTION,
        }

    def __str__(self) -> str:
        a, b = (100 * q for q in self.quantiles)
        ident = self.identification
        lines = [f"Flutter margin of {ident.system.name} from the identification ({ident.method or 'unnamed'}; "
                 f"{', '.join(ident.parameters)}): {len(self.samples)} samples (seed {self.seed}), "
                 f"{self.n_failed} failed",
                 f"{'':12} {'sampled ' + f'{a:g}%':>12} {'median':>11} {f'{b:g}%':>11} {'sd':>10}   |"
                 f" {'delta value':>11} {'sd':>10} {f'{a:g}%':>11} {f'{b:g}%':>11}"]
        for q, s in self.stats.items():
            sa, de = s["sampled"], s["delta"]
            lines.append(f"{q:12} {sa['lo']:12.6g} {sa['median']:11.6g} {sa['hi']:11.6g} {sa['sd']:10.3g}   |"
                         f" {de['value']:11.6g} {de['sd']:10.3g} {de['lo']:11.6g} {de['hi']:11.6g}")
        if self.p_subcritical:
            ps = self.p_subcritical
            lines.append(f"P(subcritical, l1 > 0): sampled {ps['sampled']:.4f} ({ps['count']}/{ps['n']}), "
                         f"delta {ps['delta']:.4f}")
        if self.fold_exceeded:
            fe = self.fold_exceeded
            lines.append(f"LCO onset (fold) speed exceeded with {100 * fe['probability']:g} % probability: "
                         f"sampled {fe['sampled']:.6g}, delta {fe['delta']:.6g}")
        lines.append(f"Convention: {CONVENTION}")
        return "\n".join(lines)

    def plot(self, quantity: str = "fold", ax=None):
        """The margin histogram of ``quantity`` (:func:`normalform.sweep.margin_histogram`).

        Parameters
        ----------
        quantity : str, default "fold"
            The quantity.
        ax : matplotlib.axes.Axes, optional
            Axes to draw in (default a new figure).

        Returns
        -------
        matplotlib.figure.Figure
            The figure (not shown).
        """
        return margin_histogram(self, quantity, ax=ax)


def _jsonable(obj):
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    return obj


def margin_distribution(
    model: Any,
    distribution: Any,
    n: int,
    *,
    seed: int = 0,
    quantities: str | Sequence[str] = "hopf,l1,fold",
    level: float = 0.90,
    delta_step: float = 0.01,
    scheduler: Any = None,
    workers: int | None = None,
    output: str | Path | None = None,
    resume: bool = False,
    progress: Progress = None,
    _ui: Interface = Interface("python"),
    **options,
) -> MarginDistribution:
    """Distribution of the flutter speed, l1 and fold speed given an identification's covariance.

    Draws ``theta ~ N(values, covariance)`` (a semi-definite covariance is sampled through its
    eigen-decomposition, so tied parameters move together), sweeps the samples
    (:func:`normalform.sweep.sweep`), and compares the sampled quantiles with the linearised
    band ``Q(theta0) +- z sd``, ``sd^2 = g^T C g``, ``g = dQ/dtheta`` by central differences with
    steps ``delta_step * stderr`` (the delta method).

    Parameters
    ----------
    model : str or Path or System or None
        Model file or System, or ``None`` to use the identified model file itself.
    distribution : str or Path or IdentifiedModel
        The identified model file.
    n : int
        Number of draws of ``N(values, covariance)``.
    seed : int, default 0
        Random seed.
    quantities : str or sequence of str, default "hopf,l1,fold"
        As :func:`normalform.sweep.sweep`.
    level : float, default 0.9
        The two-sided band compared (0.9: 5 % and 95 % quantiles).
    delta_step : float, default 0.01
        Finite-difference step of the delta method, in standard errors.
    scheduler : None or str or distributed.Client, default None
        See :func:`executor`.
    workers : int, optional
        Size of a local cluster.
    output : str or Path, optional
        Directory of the draws (the delta-method points go to ``output/delta``).
    resume : bool, default False
        Keep chunks already written.
    progress : bool or callable, optional
        ``True``/``None``/``False``: the progress bar of each of the two sweeps (see
        :func:`sweep`).  A callable receives one :class:`~normalform.progress.ProgressEvent` per
        finished chunk of both (task ``"margin_distribution"``, ``done`` samples of ``total``,
        the draws then the delta-method points; ``data`` as :func:`sweep`'s (its ``stage``
        ``"chunk"`` or ``"failed"``) with ``part`` ``"draws"`` or ``"delta"``).
    _ui : Interface, default Interface("python")
        Internal: how the caller names options.
    **options
        Further options of :func:`sweep`.

    Returns
    -------
    MarginDistribution
        Sampled and delta-method statistics.

    Raises
    ------
    OptionError
        ``level`` outside (0, 1) or a non-positive ``delta_step``; and what :func:`sweep` raises.
    ModelFileError
        See :func:`read_identified_model`.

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
    >>> md = margin_distribution(None, path, 50, quantities="hopf,l1")
    >>> md.p_subcritical["sampled"], md.n_failed
    (1.0, 0)
    >>> print(md)  # doctest: +ELLIPSIS
    Flutter margin of typical_section from the identification (example; k_a3): 50 samples (seed 0), 0 failed
    ...
    """
    import pandas as pd


    ui = _ui
    if not 0 < level < 1:
        raise OptionError(f"level must lie in (0, 1), got {level!r}.")
    if not delta_step > 0:
        raise OptionError(f"delta_step must be positive, got {delta_step!r}.")
    report = None if progress is None or isinstance(progress, bool) else progress_reporter(progress)
    ident = distribution if isinstance(distribution, IdentifiedModel) else read_identified_model(distribution)
    model = ident.system if model is None else model
    out = Path(output) if output is not None else None
    sd = ident.stderr
    moved = [i for i in range(len(sd)) if sd[i] > 0]
    n_delta = 1 + 2 * len(moved)

    def stage(name, offset):
        """The draws' and the delta points' events as one task (``done`` counts both)."""
        if report is None:
            return progress
        return lambda e: report(ProgressEvent("margin_distribution", offset + e.done, n + n_delta, e.message,
                                              {**e.data, "part": name}))

    with LazyExecutor(scheduler, workers, ui) as ex:
        df = sweep(model, distribution=ident, n=n, seed=seed, quantities=quantities, scheduler=ex, output=out,
                   resume=resume, progress=stage("draws", 0), _ui=ui, **options)
        rows = [ident.values.copy()]
        for i in moved:
            for sign in (1, -1):
                r = ident.values.copy()
                r[i] += sign * delta_step * sd[i]
                rows.append(r)
        pts = pd.DataFrame(np.array(rows), columns=list(ident.parameters))
        dd = sweep(model, samples=pts, quantities=quantities, scheduler=ex,
                   output=None if out is None else out / "delta", resume=resume, progress=stage("delta", n), _ui=ui,
                   **options)
    ok = df["error"] == ""
    numeric = [c for c in df.columns if c not in (*ident.parameters, "error", "criticality")]
    a, b = (1 - level) / 2, (1 + level) / 2
    z = _normal_ppf(b)
    stats: dict[str, dict] = {}
    for q in numeric:
        v = df.loc[ok, q].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        sampled = {"n": int(v.size), "mean": float(v.mean()) if v.size else math.nan,
                   "sd": float(v.std(ddof=1)) if v.size > 1 else math.nan,
                   "lo": float(np.quantile(v, a)) if v.size else math.nan,
                   "median": float(np.median(v)) if v.size else math.nan,
                   "hi": float(np.quantile(v, b)) if v.size else math.nan}
        val = dd[q].to_numpy(dtype=float)
        g = np.zeros(len(sd))
        for k, i in enumerate(moved):
            g[i] = (val[1 + 2 * k] - val[2 + 2 * k]) / (2 * delta_step * sd[i])
        s = float(math.sqrt(max(0.0, g @ ident.covariance @ g))) if np.all(np.isfinite(g)) else math.nan
        stats[q] = {"sampled": sampled, "delta": {"value": float(val[0]), "sd": s, "gradient": g.tolist(),
                                                  "lo": float(val[0] - z * s), "hi": float(val[0] + z * s)}}
    p_sub = {}
    if "l1" in df.columns:
        l1 = df.loc[ok, "l1"].to_numpy(dtype=float)
        l1 = l1[np.isfinite(l1)]
        d = stats["l1"]["delta"]
        p_sub = {"sampled": float(np.mean(l1 > 0)) if l1.size else math.nan, "count": int(np.sum(l1 > 0)),
                 "n": int(l1.size),
                 "delta": (_normal_cdf(d["value"] / d["sd"]) if d["sd"] > 0 else float(d["value"] > 0))}
    fold_ex = {}
    if "fold" in df.columns and "hopf" in df.columns:
        hopf = df.loc[ok, "hopf"].to_numpy(dtype=float)
        fold = df.loc[ok, "fold"].to_numpy(dtype=float)
        onset = np.where(np.isfinite(fold), np.fmin(fold, hopf), hopf)
        onset = onset[np.isfinite(onset)]
        d = stats["fold"]["delta"]
        fold_ex = {"probability": 0.95, "sampled": float(np.quantile(onset, 0.05)) if onset.size else math.nan,
                   "delta": float(d["value"] - _normal_ppf(0.95) * d["sd"]), "n": int(onset.size)}
    result = MarginDistribution(identification=ident, samples=df, delta_samples=dd, level=level, stats=stats,
                                p_subcritical=p_sub, fold_exceeded=fold_ex, n_failed=int((~ok).sum()),
                                seed=int(seed))
    if out is not None:
        (out / "margin.json").write_text(json.dumps(result.to_dict(), indent=1) + "\n")
    return result
