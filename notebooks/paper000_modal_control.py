# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Paper 000: modal optimal control at a non-semi-simple Hopf point
#
# L. Wang, Y. Chen, C. Pei, L. Liu, S. Chen, *Optimal control of nonlinear aeroelastic system with
# non-semi-simple eigenvalues at Hopf bifurcation points*, Optim. Control Appl. Meth. 41 (2020).
# This notebook reproduces Section 5 with `normalform.control`: the Jordan chains (92), the modal
# Riccati equation (97)-(102), the first-order gain (103)-(116), the zero-order solution (109)-(113),
# and the content of Figures 1 and 2.  Printed slips are pointed out where they occur.

# %%
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

ROOT = Path.cwd() if (Path.cwd() / "models").exists() else Path.cwd().parent
sys.path.insert(0, str(ROOT))

import normalform
from normalform.control import (
    compare_with_prediction,
    first_order_correction,
    jordan_chains,
    modal_lqr,
    multiple_scales_solution,
    paper_feedforward_law,
    puiseux_coefficient,
    simulate_closed_loop,
    state_feedback,
)
from normalform.model import system_kernels
import runpy

ns = runpy.run_path(str(ROOT / "models" / "wang_airfoil.py"))
model, p_c_exact = ns["model"], ns["p_critical"]
b = np.array(ns["control_input"], dtype=float).ravel()
kern = system_kernels(model)
eps = 0.1
p_c = float(p_c_exact)
p_paper = 1.32567735  # the printed p_c, 3.5e-8 too high


def A_at(p):
    return kern.jacobian(np.zeros(4), [p, eps])


print(model)
print("exact p_c =", p_c_exact, "=", p_c, "(printed 1.32567735)")

# %% [markdown]
# ## Jordan chains at p_c (88)-(92)
# The chains come from an ordered Schur basis and SVD rank decisions, not from `numpy.linalg.eig`,
# which at p_c splits the double eigenvalue and returns nearly parallel eigenvectors.

# %%
A = A_at(p_c)
w, X = np.linalg.eig(A)
print("numpy.linalg.eig at p_c: eigenvalues", np.round(w, 10), " cond(X) = %.2e" % np.linalg.cond(X))
basis = jordan_chains(A, normalization="paper")
print(basis)
print("Printed slips in (92): U(2,1) is 0.08995909j (printed 0.08995980j), V(4,1) is 1.79152518 (printed 1.79155103).")

# %% [markdown]
# ## Eigenvalue bifurcation, Figure 1 and (93)-(94)
# First-order Puiseux terms: lambda ~ +-0.6731889j +- sqrt((p - p_c) v2^H A_p u1).  The text above
# (93) should read eps = 1.32667735 - 1.32567735, and the caption of Fig. 1(B) p - p_c = -0.001.

# %%
cpu = puiseux_coefficient(basis, kern.djac_dp(0).dense(np.zeros(4), [p_c, eps]))
print("v2^H A_p u1 =", cpu, "   sqrt(0.001 * it) =", np.sqrt(0.001 * cpu))
print("exact eigenvalues at p_c + 0.001:", np.round(np.linalg.eigvals(A_at(p_c + 1e-3)), 8))
print("exact eigenvalues at p_c - 0.001:", np.round(np.linalg.eigvals(A_at(p_c - 1e-3)), 8))


def figure1():
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    lam = basis.blocks[0].eigenvalue
    for ax, sgn, title in ((axes[0], 1, "(A) p - p_c = +0.001"), (axes[1], -1, "(B) p - p_c = -0.001")):
        ps = p_c + sgn * np.linspace(0, 1e-3, 60)
        ev = np.array([np.linalg.eigvals(A_at(p)) for p in ps])
        up = ev[:, :][ev.imag > 0].reshape(len(ps), 2)
        ax.plot(up.real.ravel(), (up.imag - lam.imag).ravel(), ".", ms=3, label="exact eigenvalues")
        d = np.sqrt(sgn * 1e-3 * cpu + 0j)
        ax.plot([d.real, -d.real], [d.imag, -d.imag], "rx", ms=10, label="first-order Puiseux (93)/(94)")
        ax.plot([0], [0], "ko", label="lambda_c")
        ax.axvline(0, color="grey", lw=0.5)
        ax.set_xlim(-0.015, 0.015)  # at p_c itself rounding splits the double eigenvalue by ~1e-8
        ax.set_xlabel("Re lambda")
        ax.set_ylabel("Im lambda - 0.6731889")
        ax.set_title(title)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


fig1 = figure1()

# %% [markdown]
# ## Controllability (95)-(96) and the modal Riccati equation (97)-(102)
# (50) is right as written; the matrix printed in (97) shows Q where U^T Q U belongs.

# %%
print(basis.controllability(b))
lqr = modal_lqr(A, b, np.array([[0.25, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0.25], [0, 0, 0.25, 0.5]]), 1.0, basis=basis)
print(lqr)
print("K1 (99) =\n", np.round(lqr.K1, 8))
print("H1 (101) =\n", np.round(lqr.H1, 8))

# %% [markdown]
# ## First-order gain (103)-(116)
# mu_11 = -1, mu_22 = -3 assigned; mu_33, mu_44 follow from Im(M2 mu_e) = 0.  The printed (114)-(116)
# are eps times g1, G1 and c, and (114) should say M1 (not M2).

# %%
fo = first_order_correction(lqr, {0: -1, 1: -3})
print(fo)
print("eps*g1 (114) =", np.round(eps * fo.g1, 8))
print("eps*G1 (115) =", np.round(eps * fo.G1, 8))
print("eps*c (116) =\n", np.round(eps * fo.c, 8))
ms = multiple_scales_solution(fo, [1, 0, 0, 0], eps)
print("d (110) =", np.round(ms.d, 6))
print("x0(t) (113):")
print(ms.closed_form(["h0'", "alpha0'", "h0", "alpha0"]))

# %% [markdown]
# ## Figure 2 and the nonlinear closed loop (85)
# x0(t) of (113) is the *zero-order multiple-scales solution*: it keeps only the diagonal of mu (66).
# It is not the response of the full-state law z = (G0 + eps G1)^T x, which also feels the
# off-diagonal entries (eps G1 is not small next to G0).  Both are shown, labelled.

# %%
t = np.linspace(0, 20, 801)
ms0 = multiple_scales_solution(first_order_correction(lqr, {0: 0, 1: 0}), [1, 0, 0, 0], eps)
sims = {
    "nonlinear (85), z = (G0 + eps G1)^T x": simulate_closed_loop(
        model, b, state_feedback(fo.gain(eps)), [1, 0, 0, 0], (0, 20), t_eval=t, parameter_values={"p": p_c}),
    "nonlinear (85), z = G0^T x + eps G1^T x0(t) (82)": simulate_closed_loop(
        model, b, paper_feedforward_law(fo, ms), [1, 0, 0, 0], (0, 20), t_eval=t, parameter_values={"p": p_c}),
}
for name, sim in sims.items():
    print(compare_with_prediction(sim, ms))


def figure2():
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    labels = ["h'", "alpha'", "h", "alpha"]
    x0 = ms(t)
    x00 = ms0(t)
    for k, ax in enumerate(axes.ravel()):
        ax.plot(t, x0[k], "k", lw=2, label="x0(t), mu_e = [-1,-3,-1,-3] (113)")
        ax.plot(t, x00[k], "k:", label="x0(t), mu_e = 0")
        for (name, sim), style in zip(sims.items(), ("C0--", "C3-.")):
            ax.plot(sim.t, sim.x[k], style, label=name)
        ax.set_title(f"({'abcd'[k]}) {labels[k]}")
        ax.set_xlabel("t")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    return fig


fig2 = figure2()
plt.close("all")
print("done")
