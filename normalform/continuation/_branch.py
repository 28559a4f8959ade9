"""Branch results: periodic orbits along a continuation, special points, plot and export."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from .._frozen import FrozenResult, short_repr
from ..errors import OptionError, StateError
# the continuation errors live in normalform.errors; re-exported here, where they used to be defined
from ..errors import BranchLeftBracketError, ContinuationError, MaxStepsError  # noqa: F401
from ._collocation import lagrange_matrices

__all__ = [
    "Orbit",
    "SpecialPoint",
    "Branch",
    "ContinuationError",
    "BranchLeftBracketError",
    "MaxStepsError",
    "SPECIAL_KINDS",
]

#: Labels of special points (AUTO's conventions).
SPECIAL_KINDS = {
    "HB": "Hopf point (start of the branch, zero amplitude)",
    "LP": "fold (limit point) of cycles: a second Floquet multiplier crosses +1",
    "PD": "period doubling: a Floquet multiplier crosses -1",
    "NS": "Neimark-Sacker (torus): a complex pair of Floquet multipliers crosses the unit circle",
    "UZ": "user-requested parameter value",
    "EP": "end point (an end of the parameter window reached, bracket left, or run stopped)",
}


@dataclass(repr=False, frozen=True)
class Orbit(FrozenResult):
    """One periodic orbit as a piecewise polynomial (collocation solution).

    Attributes
    ----------
    value : float
        Parameter value.
    period : float
        The period.
    mesh : ndarray (NTST + 1,)
        Mesh on the unit interval.
    ncol : int
        Collocation points per mesh interval.
    nodes : ndarray (n, NTST NCOL + 1)
        Values at the collocation nodes; ``x(t) = nodes`` evaluated at ``t / period``.

    Examples
    --------
    The van der Pol cycle ``x ~ 2 sqrt(mu) cos t`` at ``mu = 0.04``:

    >>> import normalform as nf
    >>> from normalform.continuation import continue_from_hopf
    >>> vdp = nf.System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], N=["x**2*x_dot"],
    ...                                 parameters={"mu": 0}, name="vdp",
    ...                                 hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> branch = continue_from_hopf(vdp, to=0.04)
    >>> orbit = branch.orbits[-1]
    >>> x = orbit([0.0, orbit.period / 2])[0]
    >>> round(float(abs(x[0] - x[1])) / 2, 2)
    0.4
    """

    value: float
    period: float
    mesh: np.ndarray = field(repr=False)
    ncol: int = field(repr=False)
    nodes: np.ndarray = field(repr=False)

    def __call__(self, t: Any) -> np.ndarray:
        """The orbit at physical times ``t`` (periodic), shape ``(n, len(t))``."""
        tau = np.mod(np.atleast_1d(np.asarray(t, float)) / self.period, 1.0)
        h = np.diff(self.mesh)
        N = h.size
        j = np.clip(np.searchsorted(self.mesh, tau, side="right") - 1, 0, N - 1)
        s = (tau - self.mesh[j]) / h[j]
        L, _ = lagrange_matrices(np.linspace(0, 1, self.ncol + 1), s)
        idx = j[:, None] * self.ncol + np.arange(self.ncol + 1)[None, :]
        return np.einsum("ti,nti->nt", L, self.nodes[:, idx])


@dataclass(repr=False, frozen=True)
class SpecialPoint(FrozenResult):
    """A located special point of the branch (its :attr:`description` says what the kind means).

    Attributes
    ----------
    kind : str
        ``"HB"``, ``"LP"``, ``"PD"``, ``"NS"``, ``"UZ"`` or ``"EP"``.
    index : int
        Position of the point in the branch arrays.
    value, period : float
        Parameter value and period at the point.
    amplitude : dict state -> float
        Half peak-to-peak amplitude of every state.
    multipliers : ndarray complex
        Floquet multipliers at the point.
    test_value : float
        Value of the test function at the located point (zero up to the locator tolerance).

    Examples
    --------
    >>> import normalform as nf
    >>> from normalform.continuation import continue_from_hopf
    >>> vdp = nf.System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], N=["x**2*x_dot"],
    ...                                 parameters={"mu": 0}, name="vdp",
    ...                                 hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> branch = continue_from_hopf(vdp, to=0.04)
    >>> [(s.kind, round(s.value, 6) + 0.0) for s in branch.special_points]
    [('HB', 0.0), ('EP', 0.04)]
    >>> branch.special_points[-1].description
    'end point (an end of the parameter window reached, bracket left, or run stopped)'
    """

    kind: str
    index: int
    value: float
    period: float
    amplitude: Mapping[str, float]
    multipliers: np.ndarray = field(repr=False)
    test_value: float = 0.0

    @property
    def description(self) -> str:
        """What the kind means, in words (AUTO's labels)."""
        return SPECIAL_KINDS[self.kind]

    def to_dict(self) -> dict:
        """JSON-ready dict of the point.

        Returns
        -------
        dict
            Kind, index, value, period, amplitudes, multipliers, test value, description.
        """
        return {
            "kind": self.kind,
            "index": self.index,
            "value": float(self.value),
            "period": float(self.period),
            "amplitude": {k: float(v) for k, v in self.amplitude.items()},
            "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
            "test_value": float(self.test_value),
            "description": self.description,
        }

    def __str__(self) -> str:
        amp = ", ".join(f"{k} {v:.6g}" for k, v in self.amplitude.items())
        return f"{self.kind} at {self.value:.10g} (period {self.period:.10g}; half peak-to-peak {amp})"


@dataclass(repr=False, frozen=True)
class Branch(FrozenResult):
    """A branch of periodic orbits from a Hopf point, computed by pseudo-arclength continuation.

    Orbits are computed by orthogonal collocation and continued by Keller's pseudo-arclength
    method (Keller 1977; Doedel's AUTO notes); Floquet multipliers come from the collocation
    blocks (condensation of parameters: the monodromy matrix is the product of the blocks'
    transfer matrices); special points are located by the secant method on test functions (Kuznetsov 2004, Ch. 10.3).

    Attributes
    ----------
    parameter : str
    state_names : tuple of str
    values : ndarray (K,)
        Parameter value of every point (the Hopf point first).
    periods : ndarray (K,)
    amplitudes : ndarray (K, n)
        Half peak-to-peak amplitude of every state, ``(max - min) / 2`` over the orbit.
    harmonics : ndarray (K, n)
        First-harmonic amplitude ``2 |int_0^1 x(tau) exp(-2 pi i tau) dtau|``.
    means : ndarray (K, n)
        Time average over the orbit.
    multipliers : ndarray (K, n) complex
        Floquet multipliers, sorted by decreasing modulus; one of them is the trivial
        multiplier 1 (its error is ``diagnostics["trivial_multiplier_error"]``).
    stable : ndarray (K,) bool
        All non-trivial multipliers inside the unit circle (by ``stability_tol``).
    n_unstable : ndarray (K,) int
        Number of non-trivial multipliers outside the unit circle.
    special_points : tuple of SpecialPoint
    orbits : tuple of Orbit
    status : str
        ``"complete"`` (an end of the parameter window reached), ``"max_steps"``,
        ``"left_bracket"``, ``"newton_failed"``, ``"wrong_side"`` (born outside the window).
    message : str
    ntst, ncol : int
    diagnostics : dict of arrays
        ``newton_iterations``, ``residual`` (final max-norm residual), ``mesh_error``
        (largest local error indicator ``h^(m+1) |x^(m+1)|``), ``trivial_multiplier_error``,
        ``step`` (arclength step used to reach each point), and run settings.
    hopf : HopfPoint
        The Hopf point the branch starts at (``None`` for a branch switched at a period
        doubling).
    parent : SpecialPoint or None
        For a switched branch, the special point of the parent branch it starts at.
    system : System
        The model.

    See Also
    --------
    continue_from_hopf : computes it.

    Examples
    --------
    The van der Pol oscillator ``x'' - (mu - x^2) x' + x = 0``: amplitude ``2 sqrt(mu)``,
    period ``2 pi (1 + mu^2 / 16 + O(mu^3))``, stable:

    >>> import normalform as nf
    >>> from normalform.continuation import continue_from_hopf
    >>> vdp = nf.System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], N=["x**2*x_dot"],
    ...                                 parameters={"mu": 0}, name="vdp",
    ...                                 hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> branch = continue_from_hopf(vdp, to=0.04)
    >>> branch.status, round(float(branch.values[-1]), 9)
    ('complete', 0.04)
    >>> round(float(branch.amplitude("x")[-1]), 4), round(float(branch.periods[-1]), 4), bool(branch.stable[-1])
    (0.4, 6.2838, True)
    >>> fig = branch.plot("x")
    """

    parameter: str
    state_names: tuple[str, ...]
    values: np.ndarray
    periods: np.ndarray
    amplitudes: np.ndarray
    harmonics: np.ndarray
    means: np.ndarray
    multipliers: np.ndarray
    stable: np.ndarray
    n_unstable: np.ndarray
    special_points: tuple[SpecialPoint, ...]
    orbits: tuple[Orbit, ...] = field(repr=False)
    status: str = "complete"
    message: str = ""
    ntst: int = 40
    ncol: int = 4
    diagnostics: Mapping[str, Any] = field(default_factory=dict, repr=False)
    hopf: Any = field(default=None, repr=False)
    system: Any = field(default=None, repr=False)
    parent: Any = field(default=None, repr=False)

    # ------------------------------------------------------------------ access
    def __len__(self) -> int:
        return int(self.values.size)

    def state_index(self, state: str | int) -> int:
        """Index of a state given by name or index.

        Parameters
        ----------
        state : str or int
            The state.

        Returns
        -------
        int
            Its index.

        Raises
        ------
        StateError
            No such state.
        """
        if isinstance(state, (int, np.integer)):
            return int(state)
        try:
            return self.state_names.index(state)
        except ValueError:
            raise StateError(f"{state!r} is not a state; states are {list(self.state_names)}.") from None

    def amplitude(self, state: str | int, kind: str = "half_peak_to_peak") -> np.ndarray:
        """Amplitude of one state along the branch.

        Parameters
        ----------
        state : str or int
            The state.
        kind : {"half_peak_to_peak", "harmonic"}
            Half peak-to-peak (default) or first-harmonic amplitude.

        Returns
        -------
        numpy.ndarray
            One value per point.

        Raises
        ------
        OptionError
            Unknown ``kind``.
        """
        j = self.state_index(state)
        if kind in ("half_peak_to_peak", "peak"):
            return self.amplitudes[:, j]
        if kind in ("harmonic", "first_harmonic"):
            return self.harmonics[:, j]
        raise OptionError(f"kind must be 'half_peak_to_peak' or 'harmonic', got {kind!r}.")

    def special(self, kind: str) -> tuple[SpecialPoint, ...]:
        """The special points of one kind.

        Parameters
        ----------
        kind : str
            ``"HB"``, ``"LP"``, ``"PD"``, ``"NS"``, ``"UZ"`` or ``"EP"``.

        Returns
        -------
        tuple of SpecialPoint
            The points, in branch order.
        """
        return tuple(s for s in self.special_points if s.kind == kind)

    @property
    def folds(self) -> tuple[SpecialPoint, ...]:
        """The folds (limit points) of cycles."""
        return self.special("LP")

    # ------------------------------------------------------------------ text
    def __repr__(self) -> str:
        specials = ", ".join(f"{s.kind} at {s.value:.6g}" for s in self.special_points[:6])
        return short_repr("Branch", {"_range": f"{self.parameter} in [{self.values.min():.6g}, {self.values.max():.6g}]",
                                     "_points": f"{len(self)} points", "_specials": specials,
                                     "status": self.status})

    def _summary(self) -> dict:
        out = {"parameter": self.parameter, f"{self.parameter} min": float(self.values.min()),
               f"{self.parameter} max": float(self.values.max()), "points": len(self), "status": self.status}
        for i, s in enumerate(self.special_points[:6]):
            out[f"{s.kind} {i + 1}"] = s.value
        return out

    def __str__(self) -> str:
        lines = [
            f"Branch of periodic orbits in {self.parameter}: {len(self)} points, "
            f"{self.parameter} in [{self.values.min():.6g}, {self.values.max():.6g}], status {self.status}"
            + (f" ({self.message})" if self.message and self.status != "complete" else ""),
        ]
        for s in self.special_points:
            lines.append("  " + str(s))
        return "\n".join(lines)

    # ------------------------------------------------------------------ export
    def rows(self) -> list[dict]:
        """One dict per point (the CSV rows).

        Returns
        -------
        list of dict
            Parameter, period, amplitudes, stability, label.
        """
        labels = {s.index: s.kind for s in self.special_points}
        out = []
        for k in range(len(self)):
            r = {"index": k, "label": labels.get(k, ""), self.parameter: float(self.values[k]),
                 "period": float(self.periods[k]), "stable": bool(self.stable[k]),
                 "n_unstable": int(self.n_unstable[k])}
            for j, s in enumerate(self.state_names):
                r[f"amp_{s}"] = float(self.amplitudes[k, j])
            for j, s in enumerate(self.state_names):
                r[f"harm_{s}"] = float(self.harmonics[k, j])
            for j, s in enumerate(self.state_names):
                r[f"mean_{s}"] = float(self.means[k, j])
            mods = np.abs(self.multipliers[k])
            r["max_nontrivial_multiplier"] = float(self._max_nontrivial(k))
            r["max_multiplier_modulus"] = float(mods.max())
            out.append(r)
        return out

    def _max_nontrivial(self, k: int) -> float:
        m = self.multipliers[k]
        i = int(np.argmin(np.abs(m - 1)))
        rest = np.delete(m, i)
        return float(np.abs(rest).max()) if rest.size else 0.0

    def to_csv(self, path: str | Path) -> Path:
        """Write one row per point (parameter, period, amplitudes, stability, label).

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
        rows = self.rows()
        with path.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0].keys()))
            w.writeheader()
            w.writerows(rows)
        return path

    def to_dict(self) -> dict:
        """JSON-ready document: settings, points, multipliers, special points.

        Returns
        -------
        dict
            The document.
        """
        return {
            "kind": "periodic_orbit_branch",
            "parameter": self.parameter,
            "states": list(self.state_names),
            "status": self.status,
            "message": self.message,
            "ntst": self.ntst,
            "ncol": self.ncol,
            "method": "orthogonal collocation at Gauss-Legendre points, pseudo-arclength continuation, "
                      "Floquet multipliers from the collocation blocks",
            "hopf": None if self.hopf is None else {"value": float(self.hopf.value), "omega": float(self.hopf.omega)},
            "points": self.rows(),
            "multipliers": [[[float(m.real), float(m.imag)] for m in row] for row in self.multipliers],
            "special_points": [s.to_dict() for s in self.special_points],
            "diagnostics": {k: (np.asarray(v).tolist() if isinstance(v, np.ndarray) else v)
                            for k, v in self.diagnostics.items()},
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
            Path(path).write_text(text)
        return text

    # ------------------------------------------------------------------ plot
    def plot(self, state: str | int | None = None, *, kind: str = "half_peak_to_peak", ax=None,
             predictor: Callable[[np.ndarray], np.ndarray] | tuple | None = None, scale: float = 1.0,
             label: str | None = None, color=None, annotate: bool = True):
        """Bifurcation diagram: amplitude of ``state`` vs the parameter.

        Stable orbits solid, unstable dashed; special points marked.  ``predictor`` overlays
        a prediction (e.g. the normal-form amplitude): a callable ``values -> amplitudes`` or a
        pair ``(values, amplitudes)`` (dotted).  ``scale`` multiplies amplitudes (e.g. 1000 for
        mm).  Returns the matplotlib Figure (never shown).

        Parameters
        ----------
        state : str or int, optional
            The state; default the first.
        kind : {"half_peak_to_peak", "harmonic"}
            Which amplitude.
        ax : matplotlib Axes, optional
            Draw into it instead of a new figure.
        predictor : callable or (values, amplitudes), optional
            A prediction to overlay.
        scale : float, default 1.0
            Factor on the amplitudes.
        label : str, optional
            Legend label of the branch.
        color : matplotlib color, optional
            Line color.
        annotate : bool, default True
            Label the special points.

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        import matplotlib

        if ax is None:
            import matplotlib.pyplot as plt

            fig, ax = plt.subplots(figsize=(6, 4))
        else:
            fig = ax.figure
        j = 0 if state is None else self.state_index(state)
        y = self.amplitude(j, kind) * scale
        x = self.values
        color = color or "C0"
        # split into runs of equal stability (the Hopf point joins either side)
        st = self.stable.copy()
        start = 0
        first = True
        for k in range(1, len(x) + 1):
            if k == len(x) or st[k] != st[start]:
                seg = slice(max(start - 1, 0), k)
                ax.plot(x[seg], y[seg], "-" if st[start] else "--", color=color,
                        label=(label or "continuation") + (" (stable)" if st[start] else " (unstable)"))
                first = False
                start = k
        if predictor is not None:
            if callable(predictor):
                xs = np.linspace(x.min(), x.max(), 200)
                ys = np.asarray(predictor(xs), float)
            else:
                xs, ys = (np.asarray(a, float) for a in predictor)
            ax.plot(xs, ys * scale, ":", color="C3", label="normal-form prediction")
        if annotate:
            for s in self.special_points:
                if s.kind in ("LP", "PD", "NS", "HB", "UZ"):
                    ax.plot([s.value], [y[s.index]], "o", color="k", ms=4)
                    ax.annotate(s.kind, (s.value, y[s.index]), textcoords="offset points", xytext=(4, 4), fontsize=8)
        ax.set_xlabel(self.parameter)
        ax.set_ylabel(f"{self.state_names[j]} amplitude ({'half peak-to-peak' if kind.startswith('half') else 'first harmonic'})")
        handles, labels = ax.get_legend_handles_labels()
        uniq = dict(zip(labels, handles))
        ax.legend(uniq.values(), uniq.keys(), fontsize=8)
        del matplotlib, first
        return fig

