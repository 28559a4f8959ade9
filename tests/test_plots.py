"""Plots, checked for what a person looking at them would see.

* eigenvalue loci: a branch keeps its colour on both sides of a crossing of real parts (the
  sorted order swaps there: the negative control shows that colouring by it would fail);
* marked points (Hopf points, user points of a branch) are drawn where they belong;
* the identification figures: the fold's legend carries no "± inf" when there is no band,
  and the residual-autocorrelation panel is a curve, not a solid block of ink (measured on
  the rendered pixels, with the old stem drawing as the negative control).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import normalform as nf  # noqa: E402
from normalform.plotting import track_branches  # noqa: E402

from conftest import MODELS  # noqa: E402


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def crossing_pairs():
    """Two oscillators: lambda = p +- i and lambda = -p +- 2i; their real parts cross at p = 0."""
    return nf.System.from_equations(
        ["x1", "y1", "x2", "y2"],
        ["p*x1 - y1", "x1 + p*y1", "-p*x2 - 2*y2", "2*x2 - p*y2"],
        {"p": 0.0}, name="crossing")


def lines_by_colour(ax):
    out = {}
    for ln in ax.get_lines():
        if ln.get_linestyle() in ("-",) and len(ln.get_xdata()) > 2:
            out.setdefault(matplotlib.colors.to_hex(ln.get_color()), []).append(ln)
    return out


def test_loci_branch_keeps_its_colour_through_a_crossing():
    p = np.linspace(-1, 1, 41)
    loci = nf.eigenvalue_loci(crossing_pairs(), "p", p)
    # negative control: in the sorted order, column 0 starts on the Im = 2 pair and ends on the Im = 1 pair
    sorted_first = loci.eigenvalues[:, 0]
    assert abs(abs(sorted_first[0].imag) - 2) < 1e-9 and abs(abs(sorted_first[-1].imag) - 1) < 1e-9
    tracked = track_branches(loci.eigenvalues)
    for j in range(4):  # each tracked column stays on one pair
        assert np.ptp(np.abs(tracked[:, j].imag)) < 1e-9
    fig = loci.plot()
    re_ax, im_ax = fig.axes[:2]
    colours_re, colours_im = lines_by_colour(re_ax), lines_by_colour(im_ax)
    assert len(colours_im) == 2  # one colour per pair, shared by the conjugates
    for colour, lines in colours_im.items():
        for ln in lines:
            y = np.asarray(ln.get_ydata())
            # the same colour on both sides of p = 0: |Im| constant along the whole line
            assert np.allclose(np.abs(y), abs(y[0])), colour
        w = abs(np.asarray(lines[0].get_ydata())[0])
        slope = +1 if abs(w - 1) < 1e-9 else -1  # Re = p for the Im = 1 pair, Re = -p for the Im = 2 pair
        for ln in colours_re[colour]:
            np.testing.assert_allclose(ln.get_ydata(), slope * p, atol=1e-12)


def test_loci_mark_the_hopf_point_where_it_is():
    model = nf.load_model(MODELS / "van_der_pol.toml")
    h = nf.hopf_point(model)
    fig = nf.eigenvalue_loci(model, "mu", np.linspace(-0.5, 0.5, 21)).plot(points=[h])
    re_ax, im_ax = fig.axes[:2]
    dots_re = [ln for ln in re_ax.get_lines() if ln.get_marker() == "o"]
    dots_im = [ln for ln in im_ax.get_lines() if ln.get_marker() == "o"]
    assert len(dots_re) == 1 and len(dots_im) == 1
    np.testing.assert_allclose(dots_re[0].get_xydata(), [[h.value, 0.0]], atol=1e-12)
    np.testing.assert_allclose(sorted(dots_im[0].get_ydata()), [-h.omega, h.omega], atol=1e-12)
    assert np.allclose(dots_im[0].get_xdata(), h.value)
    assert "mu = " in re_ax.get_legend().get_texts()[0].get_text()
    # in the complex plane the point is at +- i omega
    fig2 = nf.eigenvalue_loci(model, "mu", np.linspace(-0.5, 0.5, 21)).plot(kind="plane", points=[h])
    dots = [ln for ln in fig2.axes[0].get_lines() if ln.get_marker() == "o"]
    np.testing.assert_allclose(sorted(map(tuple, dots[0].get_xydata())), [(0, -h.omega), (0, h.omega)], atol=1e-12)


def test_branch_plot_marks_the_user_points():
    model = nf.load_model(MODELS / "van_der_pol.toml")
    b = nf.continue_from_hopf(model, to=0.8, values=(0.2, 0.5))
    uz = b.special("UZ")
    assert [round(s.value, 9) for s in uz] == [0.2, 0.5]
    fig = b.plot("x")
    ax = fig.axes[0]
    dots = np.array([ln.get_xydata()[0] for ln in ax.get_lines() if ln.get_marker() == "o"])
    labels = [t.get_text() for t in ax.texts]
    assert labels.count("UZ") == 2
    for s in uz:
        # marked at the parameter value and at the orbit's amplitude there (x amplitude ~ 2 sqrt(mu))
        hit = np.isclose(dots[:, 0], s.value, atol=1e-9) & np.isclose(dots[:, 1], b.amplitude("x")[s.index])
        assert hit.sum() == 1
        assert b.amplitude("x")[s.index] == pytest.approx(2 * np.sqrt(s.value), rel=0.05)


def _stub_branch_prediction(std):
    from normalform.identify import BranchPrediction

    grid = np.linspace(14.5, 17.5, 7)
    branch = SimpleNamespace(values=np.linspace(17.9, 14.7, 9), harmonics=np.linspace(0, 0.02, 9)[:, None],
                             stable=np.zeros(9, bool), state_index=lambda s: 0)
    fit = SimpleNamespace(measurements=SimpleNamespace(state="h", wind_speed=np.array([15.0, 16.0]),
                                                       amplitude=np.array([0.012, 0.010])))
    nan = np.full(grid.size, np.nan)
    return BranchPrediction(branch=branch, fold_speed=14.65, fold_speed_std=std, fold_amplitude=0.0185,
                            fold_amplitude_std=std, grid=grid, unstable=nan, stable=nan, unstable_std=nan,
                            stable_std=nan, fit=fit)


def test_fold_legend_has_no_infinite_band():
    texts = lambda fig: [t.get_text() for t in fig.axes[0].get_legend().get_texts()]  # noqa: E731
    fold = [t for t in texts(_stub_branch_prediction(np.inf).plot()) if t.startswith("fold")]
    assert fold == ["fold 14.65 m/s (no band: only l1 identifiable)"]
    fold = [t for t in texts(_stub_branch_prediction(0.05).plot()) if t.startswith("fold")]
    assert len(fold) == 1 and "0.10 m/s" in fold[0] and "inf" not in fold[0]


def _ink_fraction(fig, ax) -> float:
    """Fraction of the pixels inside ``ax`` that are not white (what the eye sees as filled)."""
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(float)
    x0, y0, x1, y1 = ax.get_window_extent().extents
    h = img.shape[0]
    box = img[int(h - y1) + 2:int(h - y0) - 2, int(x0) + 2:int(x1) - 2]
    return float(np.mean(box.min(axis=2) < 200))


def test_autocorrelation_panel_is_a_curve_not_a_block():
    from normalform.identify import FreeDecayFit

    lags = np.arange(201)
    acf = 0.8 + 0.2 * np.cos(np.pi * lags / 400)  # a strongly coloured residual, as on the rig
    t = np.linspace(0, 3, 301)
    y = np.column_stack([np.sin(10 * t), np.cos(10 * t)])
    white = SimpleNamespace(lags=lags, acf=acf, bound=0.02, p_value=0.0)
    stub = SimpleNamespace(greybox=SimpleNamespace(outputs=("h", "alpha")), record=SimpleNamespace(t=t, y=y),
                           prediction=y, residual=0 * y, fit_percent=[80.0, 75.0], whiteness=[white, white])
    fig = FreeDecayFit.plot(stub)
    acf_ax = fig.axes[1]
    assert "ACF" in acf_ax.get_title()
    ink = _ink_fraction(fig, acf_ax)
    # negative control: the former drawing, 200 stems in the same panel, is a solid block
    ctrl = plt.figure(figsize=fig.get_size_inches())
    axs = ctrl.subplots(2, 2, squeeze=False, gridspec_kw={"width_ratios": [3, 1]})
    axs[0, 1].stem(lags[1:], acf[1:], markerfmt=" ", basefmt=" ")
    ctrl.tight_layout()
    ink_ctrl = _ink_fraction(ctrl, axs[0, 1])
    assert ink_ctrl > 0.5 and ink < 0.15, (ink, ink_ctrl)
