"""Two-parameter curves: the result of Hopf-curve and fold-of-cycles continuation, plot and export.

A :class:`Curve` is a sequence of points in the plane of two parameters ``(P1, P2)`` with
what the curve carries at each point (the Hopf frequency ``omega`` and the Lyapunov
coefficients ``l1`` (``l2``) on a Hopf curve; the period and the orbit amplitudes on a
fold-of-cycles curve) and its codimension-two points (:class:`CurvePoint`).
:func:`plot_curves` draws several curves in one parameter plane.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .._frozen import FrozenResult
from .._arrays import freeze
from ..forms._criticality import classify_values
from ..errors import OptionError
from ..convention import CONVENTION

__all__ = ["Curve", "CurvePoint", "CURVE_POINT_KINDS", "plot_curves"]

#: Labels of the points of two-parameter curves (MatCont's conventions).
CURVE_POINT_KINDS = {
    "GH": "generalised Hopf (Bautin) point: l1 = 0 on the Hopf curve; a fold-of-cycles curve emanates (l2 says where)",
    "BT": "Bogdanov-Takens point: the Hopf frequency vanishes (double zero eigenvalue); the Hopf curve ends",
    "ZH": "zero-Hopf (fold-Hopf) point: a real eigenvalue crosses zero on the Hopf curve",
    "HH": "double-Hopf point: a second imaginary pair on the Hopf curve",
    "UZ": "user-requested value of the second parameter",
    "EP": "end point (an end of the window reached, or the run stopped)",
    "LPC": "start of a fold-of-cycles curve at a fold of a one-parameter branch of cycles",
}


@dataclass(repr=False, frozen=True)
class CurvePoint(FrozenResult):
    """A located codimension-two (or end) point of a curve.

    Attributes
    ----------
    kind : str
        ``"GH"`` (Bautin), ``"BT"``, ``"ZH"``, ``"HH"``, ``"UZ"``, ``"EP"`` or ``"LPC"``; the
        :attr:`description` says what it means.
    index : int
        Position in the curve arrays.
    values : dict
        ``{P1: value, P2: value}``.
    data : dict
        What is known there: ``omega``, ``l1``, ``l2`` (GH), the period and amplitudes
        (fold of cycles), eigenvalues, ...
    test_value : float
        The test function at the located point (zero up to the locator tolerance).
    internal : dict
        What a continuation starting here needs (the point of the defining system, the
        normal-form data); not exported.

    Examples
    --------
    The Bautin normal form ``r' = r (mu1 + mu2 r^2 - r^4)``, ``theta' = 1`` in Cartesian
    coordinates: the Hopf curve is ``mu1 = 0`` with ``omega = 1``, ``l1 = 2 mu2`` and the
    Bautin point ``mu2 = 0`` with ``l2 = -4`` (for ``<q, q> = 1``); the cycles fold on
    ``mu1 = -mu2^2 / 4`` with period ``2 pi``.

    >>> import normalform as nf
    >>> from normalform.continuation import continue_hopf_curve, continue_fold_of_cycles
    >>> r2 = "(x**2 + y**2)"
    >>> bautin = nf.System.from_equations(
    ...     ["x", "y"], [f"x*(mu1 + mu2*{r2} - {r2}**2) - y", f"y*(mu1 + mu2*{r2} - {r2}**2) + x"],
    ...     {"mu1": 0, "mu2": "-1/2"}, name="bautin", hopf={"parameter": "mu1", "bracket": (-1, 1)})
    >>> hopf_curve = continue_hopf_curve(bautin, second="mu2", window=(-0.5, 0.5))
    >>> gh = hopf_curve.special("GH")[0]
    >>> round(gh["mu2"], 9) + 0.0, round(gh.data["l2"], 6)
    (0.0, -4.0)
    """

    kind: str
    index: int
    values: Mapping[str, float]
    data: Mapping[str, Any] = field(default_factory=dict)
    test_value: float = 0.0
    internal: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def description(self) -> str:
        """What the kind means, in words (MatCont's labels)."""
        return CURVE_POINT_KINDS.get(self.kind, self.kind)

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def to_dict(self) -> dict:
        """JSON-ready dict of the point.

        Returns
        -------
        dict
            Kind, the two parameter values and the data.
        """
        out = {"type": self.kind, **{k: float(v) for k, v in self.values.items()}}
        for k, v in self.data.items():
            out[k] = _jsonable(v)
        out["test_value"] = float(self.test_value)
        out["description"] = self.description
        return out

    def __str__(self) -> str:
        where = ", ".join(f"{k} = {v:.10g}" for k, v in self.values.items())
        extra = "".join(f", {k} = {v:.6g}" for k, v in self.data.items() if isinstance(v, (float, int)))
        return f"{self.kind} at {where}{extra}"


def _jsonable(v):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if np.isfinite(v) else None
    if isinstance(v, complex) or isinstance(v, np.complexfloating):
        return [float(v.real), float(v.imag)]
    if isinstance(v, Mapping):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_jsonable(x) for x in np.asarray(v).tolist()] if isinstance(v, np.ndarray) else [_jsonable(x) for x in v]
    return v if isinstance(v, (str, type(None))) else str(v)


@dataclass(repr=False, frozen=True)
class Curve(FrozenResult):
    """A curve of codimension-one points in the plane of two parameters.

    Attributes
    ----------
    kind : str
        ``"hopf"`` or ``"fold_of_cycles"``.
    parameters : (P1, P2)
        The two free parameters (``P1`` the one of the starting point, ``P2`` the second).
    values : ndarray (K, 2)
        ``(P1, P2)`` of every point.
    quantities : dict of ndarray (K,)
        Hopf curve: ``omega``, ``l1`` (and ``l2`` when asked), ``kappa`` (= omega^2 of the
        defining system).  Fold-of-cycles curve: ``period``.  Read-only arrays.
    states : ndarray (K, n)
        Hopf curve: the equilibrium; fold-of-cycles curve: the half peak-to-peak amplitude
        of every state.
    state_names : tuple of str
        Names of the states.
    special_points : tuple of CurvePoint
        The located points, in curve order.
    status, message : str
        Why the run ended (``"complete"``: an end of the window was reached).
    diagnostics : dict
        Residuals, iterations, steps, settings.
    orbits : tuple of Orbit
        The cycles (fold-of-cycles curve), else empty.
    system : System
        The model.

    See Also
    --------
    continue_hopf_curve, continue_fold_of_cycles : compute it.

    Examples
    --------
    The Bautin normal form ``r' = r (mu1 + mu2 r^2 - r^4)``, ``theta' = 1`` in Cartesian
    coordinates: the Hopf curve is ``mu1 = 0`` with ``omega = 1``, ``l1 = 2 mu2`` and the
    Bautin point ``mu2 = 0`` with ``l2 = -4`` (for ``<q, q> = 1``); the cycles fold on
    ``mu1 = -mu2^2 / 4`` with period ``2 pi``.

    >>> import normalform as nf
    >>> from normalform.continuation import continue_hopf_curve, continue_fold_of_cycles
    >>> r2 = "(x**2 + y**2)"
    >>> bautin = nf.System.from_equations(
    ...     ["x", "y"], [f"x*(mu1 + mu2*{r2} - {r2}**2) - y", f"y*(mu1 + mu2*{r2} - {r2}**2) + x"],
    ...     {"mu1": 0, "mu2": "-1/2"}, name="bautin", hopf={"parameter": "mu1", "bracket": (-1, 1)})
    >>> hopf_curve = continue_hopf_curve(bautin, second="mu2", window=(-0.5, 0.5))
    >>> hopf_curve.status, float(abs(hopf_curve["mu1"]).max()) < 1e-12
    ('complete', True)
    >>> round(float(hopf_curve["l1"][-1]), 9), round(float(hopf_curve["mu2"][-1]), 9)  # l1 = 2 mu2
    (1.0, 0.5)
    """

    kind: str
    parameters: tuple[str, str]
    values: np.ndarray
    quantities: Mapping[str, np.ndarray]
    states: np.ndarray
    state_names: tuple[str, ...]
    special_points: tuple[CurvePoint, ...] = ()
    status: str = "complete"
    message: str = ""
    diagnostics: Mapping[str, Any] = field(default_factory=dict, repr=False)
    orbits: tuple = field(default=(), repr=False)
    system: Any = field(default=None, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "values", freeze(np.asarray(self.values, float).reshape(-1, 2)))
        object.__setattr__(self, "states", freeze(np.asarray(self.states, float)))
        object.__setattr__(self, "quantities", {k: freeze(np.asarray(v, float)) for k, v in self.quantities.items()})

    # ------------------------------------------------------------------ access
    def __len__(self) -> int:
        return int(self.values.shape[0])

    def __getitem__(self, name: str) -> np.ndarray:
        """A parameter (``curve["U"]``) or a quantity (``curve["l1"]``) along the curve."""
        if name in self.parameters:
            return self.values[:, self.parameters.index(name)]
        if name in self.quantities:
            return self.quantities[name]
        raise KeyError(f"{name!r} is neither a parameter {list(self.parameters)} nor a quantity "
                       f"{list(self.quantities)} of this curve.")

    def special(self, kind: str) -> tuple[CurvePoint, ...]:
        """The special points of one kind.

        Parameters
        ----------
        kind : str
            ``"GH"``, ``"BT"``, ``"ZH"``, ``"HH"``, ``"UZ"``, ``"EP"`` or ``"LPC"`` (see
            :attr:`CurvePoint.description`).

        Returns
        -------
        tuple of CurvePoint
            The points, in curve order.
        """
        return tuple(s for s in self.special_points if s.kind == kind)

    @property
    def criticality(self) -> np.ndarray:
        """Hopf curve: the criticality of each point by the one rule (:func:`normalform.forms.classify_values`).

        ``"supercritical"`` or ``"subcritical"`` by the sign of the first Lyapunov coefficient that
        does not vanish (``l1``, else ``l2`` at a Bautin point), ``"degenerate"`` where all the
        computed ones vanish relative to the size of their terms, ``""`` where ``l1`` is not
        available (a fold curve, or a point where it could not be computed).
        """
        l1 = self.quantities.get("l1")
        if l1 is None:
            return np.array([""] * len(self))
        # the one rule of normal_form(...).criticality (normalform.forms): l1 vanishes below
        # rtol x the size of its terms, then l2 decides (a Bautin point) or the point is degenerate
        return classify_values(l1, self._scale("l1"), self.quantities.get("l2"), self._scale("l2"))

    def _scale(self, name: str) -> np.ndarray | None:
        """Size of the terms of ``l1`` / ``l2`` along the curve (``|l_j|`` where unknown: then
        only an exact zero vanishes)."""
        val = self.quantities.get(name)
        if val is None:
            return None
        sc = self.quantities.get(f"{name}_scale")
        return np.abs(val) if sc is None else np.where(np.isfinite(sc), sc, np.abs(val))

    # ------------------------------------------------------------------ text
    def __str__(self) -> str:
        p1, p2 = self.parameters
        name = {"hopf": "Hopf curve", "fold_of_cycles": "Fold-of-cycles curve"}.get(self.kind, self.kind)
        lines = [f"{name} in ({p1}, {p2}): {len(self)} points, {p1} in [{self[p1].min():.6g}, {self[p1].max():.6g}], "
                 f"{p2} in [{self[p2].min():.6g}, {self[p2].max():.6g}], status {self.status}"
                 + (f" ({self.message})" if self.message and self.status != "complete" else "")]
        for s in self.special_points:
            lines.append("  " + str(s))
        return "\n".join(lines)

    # ------------------------------------------------------------------ export
    def rows(self) -> list[dict]:
        """One dict per point (the CSV rows and the JSON ``points``)."""
        p1, p2 = self.parameters
        labels: dict[int, str] = {}
        for s in self.special_points:
            labels[s.index] = (labels[s.index] + "+" + s.kind) if s.index in labels else s.kind
        out = []
        for k in range(len(self)):
            r = {"index": k, "label": labels.get(k, ""), p1: float(self.values[k, 0]), p2: float(self.values[k, 1])}
            for q, arr in self.quantities.items():
                r[q] = _jsonable(float(arr[k]))
            if self.kind == "hopf":
                r["criticality"] = str(self.criticality[k])
            out.append(r)
        return out

    def to_dict(self) -> dict:
        """The JSON document: ``{"curve", "parameters", "points", "special_points", ...}``."""
        points = self.rows()
        if self.kind == "fold_of_cycles":
            for r, amp in zip(points, self.states):
                r["amplitude"] = {s: float(a) for s, a in zip(self.state_names, amp)}
        else:
            for r, x in zip(points, self.states):
                r["equilibrium"] = {s: float(a) for s, a in zip(self.state_names, x)}
        return {
            "curve": self.kind,
            "parameters": list(self.parameters),
            "states": list(self.state_names),
            "status": self.status,
            "message": self.message,
            "convention": CONVENTION,
            "points": points,
            "special_points": [s.to_dict() for s in self.special_points],
            "diagnostics": {k: _jsonable(v) for k, v in self.diagnostics.items()},
        }

    def to_json(self, path: str | Path | None = None, indent: int = 1) -> str:
        """The :meth:`to_dict` document as JSON text, optionally written to ``path``.

        Parameters
        ----------
        path : str or pathlib.Path, optional
            File to write.
        indent : int, default 1
            JSON indentation.

        Returns
        -------
        str
            The JSON text.
        """
        text = json.dumps(self.to_dict(), indent=indent)
        if path is not None:
            Path(path).write_text(text + "\n")
        return text

    def to_csv(self, path: str | Path) -> Path:
        """One row per point: label, the two parameters, the quantities (and amplitudes).

        Parameters
        ----------
        path : str or pathlib.Path
            The CSV file.

        Returns
        -------
        pathlib.Path
            The path written.
        """
        path = Path(path)
        path.write_text(self.csv_text())
        return path

    def csv_text(self) -> str:
        """The CSV text of :meth:`rows`.

        Returns
        -------
        str
            Header and one line per point.
        """
        import io

        rows = self.rows()
        if self.kind == "fold_of_cycles":
            for r, amp in zip(rows, self.states):
                for s, a in zip(self.state_names, amp):
                    r[f"amp_{s}"] = float(a)
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(rows[0].keys()), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        return buf.getvalue()

    # ------------------------------------------------------------------ plot
    def plot(self, ax=None, **kwargs):
        """This curve in the parameter plane (see :func:`plot_curves`); returns the Figure.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw into it instead of a new figure.
        **kwargs
            Passed to :func:`plot_curves` (``annotate``, ``title``).

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        return plot_curves([self], ax=ax, **kwargs)


#: Line styles of the plot: Hopf curve by criticality, fold-of-cycles curve.
STYLES = {
    "supercritical": dict(linestyle="-", color="C0"),
    "subcritical": dict(linestyle="--", color="C0"),
    "hopf": dict(linestyle=":", color="C0"),
    "fold_of_cycles": dict(linestyle="-.", color="C3"),
}
MARKERS = {"GH": "o", "BT": "s", "ZH": "D", "HH": "^", "UZ": "x", "EP": "|", "LPC": "v"}


def _segments(curve: Curve):
    """Runs of equal criticality: they meet at the located Bautin points (l1 = 0); where the sign
    of l1 changes without a located point the two runs share the point after the change."""
    crit = curve.criticality
    K = len(curve)
    gh = {s.index for s in curve.special_points if s.kind == "GH"}
    cuts = [0]
    for k in range(1, K):
        if k in gh or (k - 1 not in gh and crit[k] != crit[k - 1]):
            cuts.append(k)
    cuts.append(K - 1)
    for a, b in zip(cuts[:-1], cuts[1:]):
        if b <= a:
            continue
        inner = [crit[i] for i in range(a, b + 1) if i not in gh]
        yield (max(set(inner), key=inner.count) if inner else crit[a]), slice(a, b + 1)


def plot_curves(curves: Sequence[Curve], ax=None, *, annotate: bool = True, title: str | None = None):
    """Hopf and fold-of-cycles curves in one parameter plane (``P1`` across, ``P2`` up).

    The Hopf curve is solid where the Hopf bifurcation is supercritical (``l1 < 0``),
    dashed where it is subcritical (``l1 > 0``); fold-of-cycles curves are dash-dotted;
    codimension-two points are marked and labelled (:data:`MARKERS`).  Returns the
    matplotlib Figure (never shown).

    Parameters
    ----------
    curves : sequence of Curve
        Curves in the same two parameters.
    ax : matplotlib Axes, optional
        Draw into it instead of a new figure.
    annotate : bool, default True
        Label the codimension-two points.
    title : str, optional
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Examples
    --------
    The Bautin normal form ``r' = r (mu1 + mu2 r^2 - r^4)``, ``theta' = 1`` in Cartesian
    coordinates: the Hopf curve is ``mu1 = 0`` with ``omega = 1``, ``l1 = 2 mu2`` and the
    Bautin point ``mu2 = 0`` with ``l2 = -4`` (for ``<q, q> = 1``); the cycles fold on
    ``mu1 = -mu2^2 / 4`` with period ``2 pi``.

    >>> import normalform as nf
    >>> from normalform.continuation import continue_hopf_curve, continue_fold_of_cycles
    >>> r2 = "(x**2 + y**2)"
    >>> bautin = nf.System.from_equations(
    ...     ["x", "y"], [f"x*(mu1 + mu2*{r2} - {r2}**2) - y", f"y*(mu1 + mu2*{r2} - {r2}**2) + x"],
    ...     {"mu1": 0, "mu2": "-1/2"}, name="bautin", hopf={"parameter": "mu1", "bracket": (-1, 1)})
    >>> hopf_curve = continue_hopf_curve(bautin, second="mu2", window=(-0.5, 0.5))
    >>> folds = continue_fold_of_cycles(hopf_curve.special("GH")[0], to=0.4)
    >>> from normalform.continuation import plot_curves
    >>> fig = plot_curves([hopf_curve, folds], title="Bautin")
    >>> fig.axes[0].get_title()
    'Bautin'
    """
    if ax is None:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4.5))
    else:
        fig = ax.figure
    curves = list(curves)
    if not curves:
        raise OptionError("plot_curves needs at least one curve.")
    p1, p2 = curves[0].parameters
    for c in curves:
        if tuple(c.parameters) != (p1, p2):
            raise OptionError(f"all curves must share the parameters ({p1}, {p2}); got {c.parameters}.")
        x, y = c[p1], c[p2]
        if c.kind == "hopf":
            seen = set()
            for crit, seg in _segments(c):
                key = crit if crit in ("supercritical", "subcritical") else "hopf"
                label = {"supercritical": "Hopf, supercritical (l1 < 0)", "subcritical": "Hopf, subcritical (l1 > 0)",
                         "hopf": "Hopf"}[key]
                ax.plot(x[seg], y[seg], **STYLES[key], label=None if key in seen else label, gid=f"hopf-{key}")
                seen.add(key)
        else:
            ax.plot(x, y, **STYLES["fold_of_cycles"], label="fold of cycles", gid="fold_of_cycles")
        if annotate:
            for s in c.special_points:
                if s.kind in ("EP",):
                    continue
                mk = MARKERS.get(s.kind, "o")
                ax.plot([s.values[p1]], [s.values[p2]], mk, color="k", ms=6, mfc="none" if s.kind != "GH" else "k",
                        gid=f"point-{s.kind}", label=None)
                ax.annotate(s.kind, (s.values[p1], s.values[p2]), textcoords="offset points", xytext=(5, 5),
                            fontsize=8)
    ax.set_xlabel(p1)
    ax.set_ylabel(p2)
    if title:
        ax.set_title(title, fontsize=9)
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        uniq = dict(zip(labels, handles))
        ax.legend(uniq.values(), uniq.keys(), fontsize=8)
    return fig
