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
# # Paper 001: phase-locked control-based continuation near a Hopf bifurcation (simulated)
#
# K.H. Lee, D.A.W. Barton, L. Renson, *Stabilizing limit cycle oscillation using control based
# continuation near Hopf bifurcation*.  Sections 3(b), 3(c) and 4 on the corrected flutter-rig model
# (`models/flutter_rig.py`, k_a2 = 750.67, k_a3 = 5007.38): the forced Hopf normal form and the
# stabilizability of the PD controller (`normalform.cbc`), and the CBC experiment of Figure 1
# simulated (`normalform.cbc`), reproducing the content of Figures 3-6 and comparing with numerical
# continuation.  Runs as plain `python notebooks/paper001_cbc.py` from the repository root.
#
# Printed slips corrected here: (3.26) lacks the factor a2 in its R^4 term and has b1 + w for b1 - w;
# (3.22) keeps only the determinant condition, with the inequality reversed, and omits the trace
# condition a1 + 2 a2 R^2 < 0.  For the *phase-locked* target (3.29) the phase is free and the
# relevant condition is one-dimensional: Re Delta(K) + gamma < 0 with gamma the LCO's unstable
# Floquet exponent (2 a2 R^2 in the normal form), twice the damping the fixed-target trace condition asks.

# %%
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

ROOT = Path.cwd() if (Path.cwd() / "models").exists() else Path.cwd().parent
sys.path.insert(0, str(ROOT))

import normalform
from normalform import continue_from_hopf, datasets, load_model
from normalform.cbc import CBCRig, CBCSettings, cbc_sweep, switch_off
from normalform.cbc import control_unfolding, forced_hopf_symbolic

TIC = time.perf_counter()
print(normalform.CONVENTION)
rig_model = load_model(ROOT / "models" / "flutter_rig.py")

# %% [markdown]
# ## Forced Hopf normal form (3.24), derived symbolically

# %%
fs = forced_hopf_symbolic()
print("P(R)   =", fs.P)
print("tr J   =", fs.trace)
print("det J  =", fs.det)
print("checks (all 0):", dict(fs.checks))
print("printed (3.26) minus derived P:", fs.paper_P - fs.P)

# %% [markdown]
# ## The codimension-3 unfolding (3.13)-(3.14): gains as unfolding parameters
# PD control as a force on the heave coordinate (N/m, N s/m).  The rig's recorded gains
# (`cbc_x_Kp` = 11-14, `cbc_x_Kd` = -0.05) are in the controller's own units (volts per sensor volt,
# shaker constant and sign convention not recorded), so they are quoted, not converted.

# %%
cu = control_unfolding(rig_model)
print(cu)
U_speeds = [14.9, 15.3, 15.6, 16.0, 16.4, 16.5, 17.0, 17.5]
branch = continue_from_hopf(rig_model, window=(14.0, 18.5), values=U_speeds)  # down through the fold, back up
jh = branch.state_names.index("h")


def reference(U, stable):
    for p in branch.special("UZ"):
        if abs(p.value - U) < 1e-9 and bool(branch.stable[p.index]) == stable:
            i = p.index
            return branch.amplitudes[i, jh], 1 / branch.periods[i], np.log(np.abs(branch.multipliers[i]).max()) / branch.periods[i]
    return np.nan, np.nan, np.nan


print(f"{'U':>5} {'gamma(cont)':>11} {'gamma(NF)':>9} {'Kd_crit phase-locked':>21} {'Kd_crit trace (fixed)':>21}")
for U in U_speeds:
    g = reference(U, False)[2]
    print(f"{U:5.1f} {g:11.4f} {cu.stabilizability(U, 0, 0).floquet_exponent:9.4f} "
          f"{cu.critical_gain(U, 'kd', floquet_exponent=g):21.2f} {cu.critical_gain(U, 'kd', mode='fixed', floquet_exponent=g):21.2f}")


# %%
def figure_stabilizability(U=16.4):
    g = reference(U, False)[2]
    kp = np.linspace(-600, 600, 121)
    kd = np.linspace(-10, 40, 101)
    KP, KD = np.meshgrid(kp, kd)
    margin = np.vectorize(lambda a, b: cu.stabilizability(U, a, b, floquet_exponent=g).phase_locked_margin)(KP, KD)
    trace = np.vectorize(lambda a, b: cu.stabilizability(U, a, b, floquet_exponent=g).fixed_trace)(KP, KD)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.contourf(KP, KD, margin < 0, levels=[-0.5, 0.5, 1.5], colors=["#f4cccc", "#cfe2f3"])
    ax.contour(KP, KD, margin, levels=[0], colors="C0")
    ax.contour(KP, KD, trace, levels=[0], colors="C3", linestyles="--")
    ax.set_xlabel("K_p (N/m)")
    ax.set_ylabel("K_d (N s/m)")
    ax.set_title(f"U = {U} m/s: blue = phase-locked CBC holds the unstable LCO\n"
                 "(solid: Re Delta + gamma = 0; dashed: fixed-target trace condition)", fontsize=9)
    fig.tight_layout()
    return fig


fig_stab = figure_stabilizability()

# %% [markdown]
# ## Simulated CBC (Figure 1 scheme) at all wind speeds, K_p = 0, K_d = 60 N s/m, 0.1 mm sensor noise

# %%
settings = CBCSettings(kp=0.0, kd=60.0, noise=1e-4, seed=1)
rig = CBCRig(rig_model, "h")
grid = np.arange(0.003, 0.040, 0.004)
sweeps = cbc_sweep(rig, U_speeds, grid, settings, delta=1e-5, progress=True)
print(f"{'U':>5} {'kind':>9} {'A_cbc mm':>9} {'A_zero mm':>9} {'A_cont mm':>9} {'err %':>6} {'f_cbc Hz':>8} {'f_cont Hz':>9} {'effort':>8}")
for sw in sweeps:
    for p in sw.points:
        A, f, _ = reference(sw.value, p.kind == "stable")
        print(f"{sw.value:5.1f} {p.kind:>9} {1e3 * p.A:9.3f} {1e3 * p.A_hat_zero:9.3f} {1e3 * A:9.3f} {100 * (p.A / A - 1):6.2f} "
              f"{p.frequency_hz:8.4f} {f:9.4f} {p.relative_effort:8.1e}")


# %% [markdown]
# ## Figure 3: frequency and control error of phase-locked orbits against A_hat

# %%
def figure3(U=16.4):
    sw = [s for s in sweeps if s.value == U][0]
    Ah = np.linspace(0.001, 0.04, 200)
    pred = np.array([cu.phase_locked_response(U, 0.0, 60.0, a) for a in Ah])
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(1e3 * sw.grid_A_hat, sw.grid_frequency / (2 * np.pi), "ko", label="simulated CBC")
    ax[0].plot(1e3 * Ah, pred[:, 1] / (2 * np.pi), "C0-", label="normal form (3.29)")
    ax[0].set_ylim(2.3, 2.55)
    ax[0].set_xlabel("A_hat (mm)")
    ax[0].set_ylabel("frequency (Hz)")
    ax[0].set_title("(a) frequency")
    ax[1].plot(1e3 * sw.grid_A_hat, 1e3 * sw.grid_xi, "ko", label="simulated CBC")
    ax[1].plot(1e3 * Ah, 1e3 * (Ah - pred[:, 0]), "C0-", label="normal form (cubic)")
    for p in sw.points:
        ax[1].plot(1e3 * p.A_hat, 1e3 * p.xi, "r*", ms=12)
    ax[1].axhline(0, color="grey", lw=0.5)
    ax[1].set_xlabel("A_hat (mm)")
    ax[1].set_ylabel("Xi = A_hat - A (mm)")
    ax[1].set_title("(b) control error")
    ax[1].legend(fontsize=8)
    fig.suptitle(f"U = {U} m/s")
    fig.tight_layout()
    return fig


fig3 = figure3()


# %% [markdown]
# ## Figure 4: heave response and control target at the noninvasive points

# %%
def figure4(speeds=(14.9, 15.6, 16.5)):
    fig, axes = plt.subplots(2, 3, figsize=(12, 5), sharex=True)
    cols, A0, X0, kinds = [], [], [], []
    for U in speeds:
        sw = [s for s in sweeps if s.value == U][0]
        for kind in ("unstable", "stable"):
            p = sw.point(kind)
            cols.append(U)
            A0.append(p.A_hat)
            X0.append(p.state)
            kinds.append(kind)
    sim = rig.simulate(cols, A0, np.column_stack(X0), 2.0, settings)
    for k, (U, kind) in enumerate(zip(cols, kinds)):
        ax = axes[0 if kind == "unstable" else 1, speeds.index(U)]
        ax.plot(sim.t, 1e3 * sim.z_meas[:, k], "k-", lw=1, label="heave")
        ax.plot(sim.t, 1e3 * sim.target[:, k], "C1--", lw=1, label="target")
        ax.set_title(f"{kind} LCO, U = {U} m/s", fontsize=9)
        ax.set_ylabel("mm")
    axes[1, 0].set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    return fig


fig4 = figure4()


# %% [markdown]
# ## Figure 5: control switched off at t = 3 s (U = 16.4 m/s)

# %%
sw164 = [s for s in sweeps if s.value == 16.4][0]
quiet = CBCSettings(kp=0.0, kd=60.0)
off_stable = switch_off(rig, sw164.point("stable"), quiet, t_off=3.0, duration=12.0)
off_unstable = switch_off(rig, sw164.point("unstable"), quiet, t_off=3.0, duration=30.0)
print(f"stable LCO after switch-off: {off_stable.outcome}; unstable LCO: {off_unstable.outcome}, departure rate "
      f"{off_unstable.growth_rate:.4f} 1/s vs Floquet exponent {reference(16.4, False)[2]:.4f} 1/s")


def figure5():
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.5))
    for a, r, name in zip(ax, (off_stable, off_unstable), ("(a) stable LCO", "(b) unstable LCO")):
        a.plot(r.t, 1e3 * r.z, "k-", lw=0.8)
        a.axvline(r.t_off, color="C3", ls=":")
        a.set_title(f"{name}: {r.outcome} after control off", fontsize=9)
        a.set_xlabel("t (s)")
        a.set_ylabel("heave (mm)")
    fig.tight_layout()
    return fig


fig5 = figure5()


# %% [markdown]
# ## Figure 6: CBC bifurcation diagram against continuation and the rig's measurements

# %%
def figure6():
    import csv

    meas = list(csv.DictReader(open(datasets.path("flutter_rig", "lco_unstable_model1.csv"))))
    if not meas:
        meas = []
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    st = np.asarray(branch.stable, dtype=bool)
    for a, y, lab in ((ax[0], 1e3 * branch.amplitudes[:, jh], "heave amplitude (mm)"),
                      (ax[1], 1 / branch.periods, "frequency (Hz)")):
        a.plot(branch.values, np.where(st, y, np.nan), "k-", lw=1, label="continuation (stable)")
        a.plot(branch.values, np.where(~st, y, np.nan), "k--", lw=1, label="continuation (unstable)")
        a.set_xlabel("U (m/s)")
        a.set_ylabel(lab)
    for sw in sweeps:
        for p in sw.points:
            mk = "o"
            fc = "k" if p.kind == "stable" else "w"
            ax[0].plot(sw.value, 1e3 * p.A, mk, mfc=fc, mec="k")
            ax[1].plot(sw.value, p.frequency_hz, mk, mfc=fc, mec="k")
    if meas:
        ax[0].plot([float(r["wind_speed_m_s"]) for r in meas], [1e3 * float(r["heave_amp_cbc_m"]) for r in meas],
                   "C3x", label="rig, measured unstable (CBC)")
        ax[1].plot([float(r["wind_speed_m_s"]) for r in meas], [float(r["frequency_cbc_hz"]) for r in meas], "C3x")
    ax[0].set_xlim(14.4, 18.2)
    ax[1].set_xlim(14.4, 18.2)
    ax[1].set_ylim(2.35, 2.6)
    ax[0].legend(fontsize=8)
    ax[0].set_title("(a) heave; simulated CBC: open = unstable, filled = stable", fontsize=9)
    ax[1].set_title("(b) frequency", fontsize=9)
    fig.tight_layout()
    return fig


fig6 = figure6()

# %%
worst = max(abs(p.A / reference(sw.value, p.kind == "stable")[0] - 1) for sw in sweeps for p in sw.points)
print(f"largest CBC/continuation amplitude error: {100 * worst:.2f} %")
import os

if os.environ.get("NORMALFORM_FIGDIR"):
    for name, f in (("stabilizability", fig_stab), ("fig3", fig3), ("fig4", fig4), ("fig5", fig5), ("fig6", fig6)):
        f.savefig(Path(os.environ["NORMALFORM_FIGDIR"]) / f"paper001_{name}.png", dpi=80)
plt.close("all")
print(f"done in {time.perf_counter() - TIC:.1f} s")
