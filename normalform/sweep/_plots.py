"""Figures of sweeps: the criticality map, the flutter-boundary map and the margin histogram.

Each function returns a matplotlib Figure (never calls ``show``).  Maps need a full grid of
two swept parameters (a sweep ``over`` two axes); samples that failed appear as grey cells.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import OptionError

__all__ = ["criticality_map", "flutter_boundary_map", "margin_histogram", "grid_of"]


def grid_of(df, column: str, x: str | None = None, y: str | None = None):
    """``(xs, ys, Z)`` with ``Z[j, i]`` the value of ``column`` at ``(xs[i], ys[j])``.

    ``x`` and ``y`` default to the first two swept parameters of the sweep.

    Raises
    ------
    OptionError
        The frame is not a full grid of ``x`` and ``y``, or lacks ``column``.
    """
    names = list((df.attrs.get("normalform") or {}).get("inputs", {}).get("parameters", []))
    if x is None or y is None:
        if len(names) < 2:
            raise OptionError("name the two grid parameters: x=..., y=...")
        x, y = x or names[0], y or names[1]
    for c in (x, y, column):
        if c not in df.columns:
            raise OptionError(f"the sweep has no column {c!r}; its columns are {list(df.columns)}.")
    xs, ix = np.unique(df[x].to_numpy(dtype=float), return_inverse=True)
    ys, iy = np.unique(df[y].to_numpy(dtype=float), return_inverse=True)
    if len(xs) * len(ys) != len(df) or len(set(zip(ix.tolist(), iy.tolist()))) != len(df):
        raise OptionError(f"the samples are not a full grid of {x!r} x {y!r} (sweep over exactly these two "
                          "parameters to draw a map).")
    Z = np.full((len(ys), len(xs)), np.nan)
    Z[iy, ix] = df[column].to_numpy(dtype=float)
    return xs, ys, Z


def _figure(ax):
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
    return ax.figure, ax


def _map_axes(df, column, x, y, ax, what):
    """Grid values of ``column``, and axes labelled with the two parameters (grey = failed samples)."""
    names = _names(df)
    x = x or (names[0] if len(names) > 0 else None)
    y = y or (names[1] if len(names) > 1 else None)
    xs, ys, Z = grid_of(df, column, x, y)
    fig, ax = _figure(ax)
    ax.set_facecolor("0.8")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(_title(df, what))
    return xs, ys, Z, fig, ax


def _title(df, what: str) -> str:
    model = ((df.attrs.get("normalform") or {}).get("inputs", {}).get("model") or {}).get("name")
    return f"{what} of {model}" if model else what


def criticality_map(df, x: str | None = None, y: str | None = None, *, ax=None):
    """The first Lyapunov coefficient over a grid, coloured by its sign, with the curve ``l1 = 0``.

    Red cells are subcritical (``l1 > 0``: unstable LCOs below the Hopf speed, hysteresis),
    blue cells supercritical (``l1 < 0``); the black line is the ``l1 = 0`` contour (a
    Bautin curve, where the criticality changes).

    Parameters
    ----------
    df : pandas.DataFrame
        A :func:`sweep` over two axes with the ``l1`` column.
    x, y : str, optional
        The grid parameters (default the sweep's first two).
    ax : matplotlib.axes.Axes, optional
        Axes to draw in (default a new figure).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not shown).

    Raises
    ------
    OptionError
        The frame is not a full grid of ``x`` and ``y``, or lacks ``l1``.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.sweep import criticality_map, sweep
    >>> df = sweep(rig, ["k_a2=0:1500:4", "k_a3=-2000:6000:5"], quantities="l1")
    >>> fig = criticality_map(df)
    >>> fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel()
    ('k_a2', 'k_a3')
    """
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    xs, ys, Z, fig, ax = _map_axes(df, "l1", x, y, ax, "Criticality map")
    finite = Z[np.isfinite(Z)]
    m = float(np.abs(finite).max()) if finite.size and np.abs(finite).max() > 0 else 1.0
    mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(Z), cmap="RdBu_r", norm=TwoSlopeNorm(0.0, -m, m),
                         shading="nearest")
    cb = fig.colorbar(mesh, ax=ax)
    cb.set_label("first Lyapunov coefficient l1")
    handles = [Patch(color="#b2182b", label="subcritical (l1 > 0)"),
               Patch(color="#2166ac", label="supercritical (l1 < 0)")]
    if finite.size and finite.min() < 0 < finite.max():
        ax.contour(xs, ys, Z, levels=[0.0], colors="k", linewidths=2.0)
        handles.insert(0, Line2D([], [], color="k", lw=2.0, label="l1 = 0"))
    if np.isnan(Z).any():
        handles.append(Patch(color="0.8", label="failed sample"))
    ax.legend(handles=handles, loc="best", fontsize=8, framealpha=0.9)
    return fig


def flutter_boundary_map(df, x: str | None = None, y: str | None = None, *, speed: float | None = None, ax=None):
    """The flutter (Hopf) speed over a grid: filled contours with labelled iso-speed lines.

    With ``speed`` (an operating speed) the bold red line is the flutter boundary at that speed
    (designs on its low side flutter there); when the sweep has ``fold`` the dashed line is
    where the fold-of-cycles speed equals ``speed`` (LCOs exist on its low side).

    Parameters
    ----------
    df : pandas.DataFrame
        A :func:`sweep` over two axes with the ``hopf`` column.
    x, y : str, optional
        The grid parameters (default the sweep's first two).
    speed : float, optional
        An operating speed whose boundary is drawn.
    ax : matplotlib.axes.Axes, optional
        Axes to draw in (default a new figure).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not shown).

    Raises
    ------
    OptionError
        The frame is not a full grid of ``x`` and ``y``, or lacks ``hopf``.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.sweep import flutter_boundary_map, sweep
    >>> df = sweep(rig, ["k_a=50:60:2", "rho=1.1:1.3:2"], quantities="hopf", scheduler="synchronous")
    >>> fig = flutter_boundary_map(df, speed=12.5)
    >>> fig.axes[0].get_title()
    'Flutter-boundary map of typical_section'
    """
    from matplotlib.lines import Line2D

    xs, ys, Z, fig, ax = _map_axes(df, "hopf", x, y, ax, "Flutter-boundary map")
    cf = ax.contourf(xs, ys, np.ma.masked_invalid(Z), levels=12, cmap="viridis")
    cb = fig.colorbar(cf, ax=ax)
    cb.set_label("flutter speed (hopf)")
    lines = ax.contour(xs, ys, Z, levels=cf.levels, colors="w", linewidths=0.6)
    ax.clabel(lines, fmt="%.4g", fontsize=7)
    handles = []
    if speed is not None:
        finite = Z[np.isfinite(Z)]
        if finite.size and finite.min() < speed < finite.max():
            ax.contour(xs, ys, Z, levels=[speed], colors="r", linewidths=2.5)
        handles.append(Line2D([], [], color="r", lw=2.5, label=f"flutter boundary at {speed:g}"))
        if "fold" in df.columns:
            _, _, F = grid_of(df, "fold", ax.get_xlabel(), ax.get_ylabel())
            ff = F[np.isfinite(F)]
            if ff.size and ff.min() < speed < ff.max():
                ax.contour(xs, ys, F, levels=[speed], colors="r", linewidths=1.5, linestyles="--")
                handles.append(Line2D([], [], color="r", lw=1.5, ls="--", label=f"fold of cycles at {speed:g}"))
    if handles:
        ax.legend(handles=handles, loc="best", fontsize=8, framealpha=0.9)
    return fig


def _names(df):
    return list((df.attrs.get("normalform") or {}).get("inputs", {}).get("parameters", []))


def margin_histogram(dist: Any, quantity: str = "fold", *, bins: int | None = None, ax=None):
    """Histogram of the sampled ``quantity`` with the delta-method normal density and both bands.

    Solid vertical lines: the sampled quantiles; dashed: the delta-method band; the normal
    density ``N(Q(theta0), sd^2)`` is scaled to the counts.  For ``fold`` the dotted line marks
    the speed the LCO onset exceeds with 95 % probability (sampled).

    Parameters
    ----------
    dist : MarginDistribution
        The result of :func:`margin_distribution`.
    quantity : str, default "fold"
        The quantity plotted.
    bins : int, optional
        Number of bins (default chosen from the sample size).
    ax : matplotlib.axes.Axes, optional
        Axes to draw in (default a new figure).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not shown).

    Raises
    ------
    OptionError
        The distribution has no such quantity.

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
    >>> from normalform.sweep import margin_histogram
    >>> md = margin_distribution(None, path, 50, quantities="l1")
    >>> fig = margin_histogram(md, "l1")
    >>> len(fig.axes[0].patches) > 0
    True
    """
    if quantity not in dist.stats:
        raise OptionError(f"no statistics for {quantity!r}; the distribution has {list(dist.stats)}.")
    df = dist.samples
    ok = df["error"] == ""
    v = df.loc[ok, quantity].to_numpy(dtype=float)
    v = v[np.isfinite(v)]
    st = dist.stats[quantity]
    fig, ax = _figure(ax)
    bins = bins or max(5, min(40, int(np.sqrt(max(v.size, 1))) + 2))
    counts, edges, _ = ax.hist(v, bins=bins, color="0.7", edgecolor="0.3", label=f"samples (N = {v.size})")
    a, b = (100 * q for q in dist.quantiles)
    lo, hi = st["sampled"]["lo"], st["sampled"]["hi"]
    ax.axvline(lo, color="C0", lw=2, label=f"sampled {a:g}% / {b:g}%: {lo:.5g} / {hi:.5g}")
    ax.axvline(hi, color="C0", lw=2)
    d = st["delta"]
    if np.isfinite(d["sd"]) and d["sd"] > 0:
        t = np.linspace(min(edges[0], d["lo"]), max(edges[-1], d["hi"]), 200)
        w = edges[1] - edges[0]
        pdf = np.exp(-0.5 * ((t - d["value"]) / d["sd"]) ** 2) / (d["sd"] * np.sqrt(2 * np.pi))
        ax.plot(t, v.size * w * pdf, color="C1", lw=1.5, label=f"delta method N({d['value']:.5g}, {d['sd']:.3g}^2)")
    ax.axvline(d["lo"], color="C1", lw=2, ls="--", label=f"delta {a:g}% / {b:g}%: {d['lo']:.5g} / {d['hi']:.5g}")
    ax.axvline(d["hi"], color="C1", lw=2, ls="--")
    if quantity == "fold" and dist.fold_exceeded:
        fe = dist.fold_exceeded
        ax.axvline(fe["sampled"], color="k", lw=1.5, ls=":",
                   label=f"exceeded with {100 * fe['probability']:g}% probability: {fe['sampled']:.5g}")
    ax.set_xlabel(f"{quantity}")
    ax.set_ylabel("number of samples")
    ax.set_title(f"Distribution of {quantity} ({dist.identification.system.name})")
    ax.legend(loc="best", fontsize=7, framealpha=0.9)
    return fig
