"""Figures.  Every function returns a matplotlib Figure and never calls ``show()``.

matplotlib is an optional dependency (``pip install normalform[plots]``); it is imported
only when a plot is asked for.
"""

from __future__ import annotations

import numpy as np

from .errors import MissingDependencyError, OptionError

__all__ = ["plot_eigenvalue_loci"]


def _pyplot():
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover
        raise MissingDependencyError('plots need matplotlib, which is not installed: pip install "normalform[plots]"') from exc
    return plt


def plot_eigenvalue_loci(loci, kind: str = "parameter", ax=None, upper_only: bool = False):
    """Eigenvalue loci along a sweep.

    Parameters
    ----------
    loci : EigenvalueLoci
    kind : {"parameter", "plane"}
        ``"parameter"``: Re and Im against the parameter (two panels; paper 001 Fig. 9).
        ``"plane"``: paths in the complex plane, coloured by the parameter (paper 000 Fig. 1).
    ax : matplotlib Axes or sequence of two Axes, optional
    upper_only : bool
        Show only eigenvalues with Im >= 0.
    """
    plt = _pyplot()
    ev = loci.eigenvalues
    vals = loci.values
    if kind == "parameter":
        if ax is None:
            fig, axes = plt.subplots(2, 1, sharex=True, figsize=(6, 6))
        else:
            axes = ax
            fig = axes[0].figure
        for j in range(ev.shape[1]):
            sel = ev[:, j].imag >= 0 if upper_only else np.ones(len(vals), bool)
            axes[0].plot(vals[sel], ev[sel, j].real, ".", ms=2)
            axes[1].plot(vals[sel], ev[sel, j].imag, ".", ms=2)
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
        ax.axvline(0, color="k", lw=0.5)
        ax.set_xlabel("Re λ")
        ax.set_ylabel("Im λ")
        ax.set_title(f"{loci.system_name}: eigenvalue paths")
        return fig
    raise OptionError(f"kind must be 'parameter' or 'plane', got {kind!r}.")
