"""Figures.  Every function returns a matplotlib Figure and never calls ``show()``.

matplotlib is an optional dependency (``pip install normalform[plots]``); it is imported
only when a plot is asked for.
"""

from __future__ import annotations

import numpy as np

from .errors import MissingDependencyError, OptionError

__all__ = ["plot_eigenvalue_loci", "track_branches"]


def _pyplot():
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover
        raise MissingDependencyError('plots need matplotlib, which is not installed: pip install "normalform[plots]"') from exc
    return plt


def track_branches(eigenvalues: np.ndarray) -> np.ndarray:
    """Reorder each row of ``eigenvalues`` (shape ``(N, n)``) so that column ``j`` is one branch.

    The eigenvalues of a sweep come sorted at each parameter value (by real part), so a
    column jumps from one branch to another wherever two real parts cross.  Here row ``m``
    is matched to the linear prediction ``2 row[m-1] - row[m-2]`` (``row[m-1]`` at the start)
    by the assignment of least total distance (:func:`scipy.optimize.linear_sum_assignment`),
    so each column follows one eigenvalue by continuity.
    """
    from scipy.optimize import linear_sum_assignment

    ev = np.array(eigenvalues, dtype=complex)
    out = ev.copy()
    for m in range(1, ev.shape[0]):
        pred = out[m - 1] if m < 2 else 2 * out[m - 1] - out[m - 2]
        cost = np.abs(pred[:, None] - ev[m][None, :])
        rows, cols = linear_sum_assignment(cost)
        out[m, rows] = ev[m, cols]
    return out


def _branch_colours(ev: np.ndarray) -> list[str]:
    """One colour per branch; a branch and its complex-conjugate partner share it."""
    n = ev.shape[1]
    scale = max(1.0, float(np.abs(ev).max()))
    colour: list = [None] * n
    k = 0
    for j in range(n):
        if colour[j] is not None:
            continue
        colour[j] = f"C{k % 10}"
        for i in range(j + 1, n):
            if colour[i] is None and np.max(np.abs(ev[:, i] - ev[:, j].conj())) <= 1e-8 * scale:
                colour[i] = colour[j]
                break
        k += 1
    return colour


def _marks(points):
    """``(value, omega or None, label)`` for the points to mark (HopfPoint-like objects or numbers)."""
    out = []
    for pt in points or ():
        if hasattr(pt, "value"):
            om = getattr(pt, "omega", None)
            out.append((float(pt.value), None if om is None else float(om), f"{getattr(pt, 'parameter', '')} = "
                        f"{float(pt.value):.6g}".strip(" =")))
        else:
            out.append((float(pt), None, f"{float(pt):.6g}"))
    return out


def plot_eigenvalue_loci(loci, kind: str = "parameter", ax=None, upper_only: bool = False, points=None):
    """Eigenvalue loci along a sweep; returns the Figure (never calls ``show``).

    Parameters
    ----------
    loci : EigenvalueLoci
    kind : {"parameter", "plane"}
        ``"parameter"``: Re and Im against the parameter (two panels; paper 001 Fig. 9), one
        colour per eigenvalue branch, followed by continuity (:func:`track_branches`), so a
        branch keeps its colour through crossings of real parts.
        ``"plane"``: paths in the complex plane, coloured by the parameter (paper 000 Fig. 1).
    ax : matplotlib Axes or sequence of two Axes, optional
    upper_only : bool
        Show only eigenvalues with Im >= 0.
    points : sequence of HopfPoint or parameter values, optional
        Points to mark: a Hopf point at ``(value, 0)`` on the Re panel and ``(value, omega)``
        on the Im panel (in the plane: at ``+-i omega``); a plain value by a vertical line.

    Examples
    --------
    >>> import numpy as np
    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2},
    ...     hopf={"parameter": "B", "bracket": (1.5, 3), "equilibrium": {"x": 1, "y": 2}})
    >>> loci = nf.eigenvalue_loci(bru, "B", np.linspace(1.5, 2.5, 21), guess=[1, 2])
    >>> fig = loci.plot(points=[nf.hopf_point(bru)])
    >>> len(fig.axes)
    2
    """
    plt = _pyplot()
    ev = track_branches(loci.eigenvalues)
    vals = loci.values
    marks = _marks(points)
    if kind == "parameter":
        if ax is None:
            fig, axes = plt.subplots(2, 1, sharex=True, figsize=(6, 6))
        else:
            axes = ax
            fig = axes[0].figure
        colours = _branch_colours(ev)
        for j in range(ev.shape[1]):
            sel = ev[:, j].imag >= 0 if upper_only else np.ones(len(vals), bool)
            colour = colours[j]
            axes[0].plot(vals, np.where(sel, ev[:, j].real, np.nan), "-", color=colour, lw=1.2)
            axes[1].plot(vals, np.where(sel, ev[:, j].imag, np.nan), "-", color=colour, lw=1.2)
        for value, omega, label in marks:
            for a in axes:
                a.axvline(value, color="0.5", lw=0.6, ls=":")
            if omega is not None:
                axes[0].plot([value], [0.0], "o", color="k", ms=5, zorder=5, label=label)
                axes[1].plot([value] * (1 if upper_only else 2), [omega, -omega][: 1 if upper_only else 2], "o",
                             color="k", ms=5, zorder=5)
        if any(om is not None for _, om, _ in marks):
            axes[0].legend(fontsize=8)
        axes[0].axhline(0, color="k", lw=0.5)
        axes[0].set_ylabel("Re λ")
        axes[1].set_ylabel("Im λ")
        axes[1].set_xlabel(loci.parameter)
        axes[0].set_title(f"{loci.system_name}: eigenvalues along {loci.parameter}")
        return fig
    if kind == "plane":
        if ax is None:
            fig, ax = plt.subplots(figsize=(6, 5))
        else:
            fig = ax.figure
        pv = np.repeat(vals, ev.shape[1])
        flat = ev.reshape(-1)
        sel = flat.imag >= 0 if upper_only else np.ones(flat.size, bool)
        sc = ax.scatter(flat.real[sel], flat.imag[sel], c=pv[sel], s=4, cmap="viridis")
        fig.colorbar(sc, ax=ax, label=loci.parameter)
        for value, omega, label in marks:
            if omega is not None:
                ys = [omega] if upper_only else [omega, -omega]
                ax.plot([0.0] * len(ys), ys, "o", color="k", ms=5, zorder=5, label=label)
        if any(om is not None for _, om, _ in marks):
            ax.legend(fontsize=8)
        ax.axvline(0, color="k", lw=0.5)
        ax.set_xlabel("Re λ")
        ax.set_ylabel("Im λ")
        ax.set_title(f"{loci.system_name}: eigenvalue paths")
        return fig
    raise OptionError(f"kind must be 'parameter' or 'plane', got {kind!r}.")
