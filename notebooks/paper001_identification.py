# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Paper 001, Section 5: system identification on the real rig
#
# Linear grey-box model from the zero-wind free decay ((5.7)-(5.10)), checked against the flutter
# speed and frequency measured by CBC (Fig. 8); then the nonlinear pitch stiffness (k_a2, k_a3) from
# the measured unstable-LCO amplitudes ((5.12)-(5.14)) with the normal form and with continuation as
# forward models.  Data: `normalform.datasets` (real public measurements of the rig, SI units, MIT).
# Runs as plain `python notebooks/paper001_identification.py` from the repository root.

# %%
import json
import os
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path.cwd() if (Path.cwd() / "models").exists() else Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from normalform import CONVENTION, datasets, load_model  # noqa: E402
from normalform.identify import (ContinuationForward, NormalFormForward, authors_parametrisation,  # noqa: E402
                                 fit_free_decay, fit_lco_amplitudes, flutter_from_lcos, load_free_decay,
                                 load_lco_measurements, paper_parametrisation, predict_branch)

DATA = datasets.path("flutter_rig")  # shipped with the package (normalform.datasets)
OUT = ROOT / "notebooks" / "figures"
OUT.mkdir(exist_ok=True)
T0 = time.perf_counter()
# The documentation build sets NORMALFORM_DOCS_BUILD=1: the online page then skips the two expensive
# steps of section 5 (the profile likelihood and the structure comparison, about 5 minutes together),
# and says so where they would be.  Run the notebook without the variable to get them.
DOCS_BUILD = os.environ.get("NORMALFORM_DOCS_BUILD") == "1"
SKIPPED_NOTE = ("[skipped in the online documentation: {what} takes minutes. Run it with "
                "`python notebooks/paper001_identification.py` from the repository root (or in Jupyter), "
                "without the environment variable NORMALFORM_DOCS_BUILD.]")
print("Convention:", CONVENTION)
model = load_model(ROOT / "models" / "flutter_rig.py")
sets = json.loads((DATA / "parameter_sets.json").read_text())["sets"]
W_A = sets["model1_Measured_data_mat"]["parameters"]["w_a"]["value"]  # measured pitch frequency
TABLE2 = {"I_a": 0.1724, "c_a": 0.5628, "c_h": 14.5756, "k_a": 54.11}

# %% [markdown]
# ## 1. Linear model from the free decay (U = 0)
# The authors' parametrisation (r_a, c_a, c_h, estimated initial state; k_a = I_a w_a^2 with the measured
# w_a) and the paper's (I_a, c_a, c_h, h'(0), alpha'(0); h(0), alpha(0) fixed at the first samples).

# %%
rec = load_free_decay(DATA / "free_decay_model1.csv")
print(rec)
fits = {}
for label, par in (("authors", authors_parametrisation(model, W_A)), ("paper", paper_parametrisation(model, W_A))):
    fits[label] = fit_free_decay(model, rec, par)
    print(fits[label])
fit = fits["authors"]
mv = fit.model_values
print("\nTable 2 comparison (authors' parametrisation; coloured-noise 2-sigma):")
for k in ("I_a", "c_a", "c_h", "k_a"):
    v = mv.get(k, fit.value(k) if k in fit.names else np.nan)
    print(f"  {k}: identified {v:.5g}, Table 2 {TABLE2[k]:.5g} ({100 * (v / TABLE2[k] - 1):+.1f} %)")
for o, w in zip(fit.greybox.outputs, fit.whiteness):
    print(f"  residual {o}: Ljung-Box p = {w.p_value:.2g}, decorrelation after {w.decorrelation_lag} samples "
          f"-> not white: the white-noise intervals are too narrow; the Newey-West ones allow for the colour")
fig = fit.plot()
fig.savefig(OUT / "p001_free_decay_fit.png", dpi=110)
hop = fit.hopf()
print(hop)

# %% [markdown]
# ## 2. Flutter speed and frequency from the measured LCOs (Fig. 8)

# %%
meas = load_lco_measurements(DATA / "lco_unstable_model1.csv")
fl = flutter_from_lcos(meas)
print(fl, "95 % interval", np.round(fl.interval("speed"), 3))
print("identified linear model vs CBC:", fl.compare(hop.value, hop.value_std_hac, hop.frequency_hz, hop.frequency_std_hz))
print("Table-2 model (authors' identified values): U_f = 17.9543 m/s, 2.4635 Hz")
fl.plot().savefig(OUT / "p001_fig8.png", dpi=110)

# %% [markdown]
# ## 3. Nonlinear stiffness from the unstable LCOs (heave_amp_cbc_m)
# The linear part is Table 2 (the authors' identified linear model, U_f = 17.954 m/s). At order 3 the
# amplitude depends on (k_a2, k_a3) only through l1 = 8.415e-7 k_a2^2 - 4.550e-5 k_a3: a band, not a point.

# %%
nf3 = NormalFormForward(model, 3)
f3 = fit_lco_amplitudes(model, meas, nf3, k2_reference=750.67)
print(f3, f"\n  fit time {1e3 * f3.elapsed:.2f} ms")
print("  authors' (750.67, 5007.38) in the band:", f3.contains(750.67, 5007.38),
      "; printed (5.15) (2936.3, 795.3):", f3.contains(2936.3, 795.3))
f5 = fit_lco_amplitudes(model, meas, "normal_form", order=5)
print(f5)
cf = ContinuationForward(model, hopf=nf3.hopf, l1_map=nf3._l1)
fc = fit_lco_amplitudes(model, meas, cf, start={"k_a2": 750.67, "k_a3": float(f3.estimate[1])})
print(fc, f"\n  {fc.nfev} continuation runs, {fc.elapsed:.1f} s")
print("  authors' point inside the continuation 2-sigma ellipse:", fc.contains(750.67, 5007.38))

# %%
fig, ax = plt.subplots(figsize=(6, 4))
k2 = np.linspace(0, 1500, 200)
c, lo, hi = f3.band(k2)
ax.fill_between(k2, lo, hi, color="C0", alpha=0.3, label="order 3: 2$\\sigma$ band (only $l_1$ fixed)")
ax.plot(k2, c, "C0-")
for f, col in ((f5, "C1"), (fc, "C2")):
    w, V = np.linalg.eigh(f.covariance)
    t = np.linspace(0, 2 * np.pi, 200)
    ell = f.estimate[:, None] + 2 * V @ (np.sqrt(np.maximum(w, 0))[:, None] * np.array([np.cos(t), np.sin(t)]))
    ax.plot(*ell, color=col, label=f"{f.label}: 2$\\sigma$ ellipse")
ax.plot([750.67], [5007.38], "k*", label="authors (750.67, 5007.38)")
ax.set_xlabel("$k_{\\alpha 2}$ (N m/rad$^2$)")
ax.set_ylabel("$k_{\\alpha 3}$ (N m/rad$^3$)")
ax.legend(fontsize=7)
fig.savefig(OUT / "p001_k2k3_confidence.png", dpi=110)

# %% [markdown]
# Along the order-3 band the fold speed is not fixed: continuation at points of the band.

# %%
for k2v in (500.0, 750.67, 1000.0):
    k3v = f3.band([k2v])[0][0]
    br = cf.branch(k2v, k3v, to=18.2)
    lp = [s.value for s in br.special_points if s.kind == "LP"]
    print(f"  on the l1 line: k_a2 = {k2v:7.2f}, k_a3 = {k3v:8.2f} -> fold at {lp[0] if lp else float('nan'):.3f} m/s")

# %% [markdown]
# ## 4. Identified bifurcation diagram with a confidence band (continuation fit)

# %%
bp = predict_branch(fc, grid=np.round(np.linspace(14.9, 17.9, 11), 3))
print(bp)
for U in (14.9, 15.8, 16.5, 17.2):
    a, s = bp.stable_at(U)
    print(f"  predicted stable LCO at {U}: {1e3 * a:.2f} +- {2e3 * s:.2f} mm (2 sigma)")
fig = bp.plot()
Ug = np.linspace(14.0, 17.95, 100)
fig.axes[0].plot(Ug, 1e3 * nf3(Ug, *f3.estimate), "C1:", label="order-3 normal form fit")
fig.axes[0].legend(fontsize=7)
fig.savefig(OUT / "p001_bifurcation_identified.png", dpi=110)
print(f"total {time.perf_counter() - T0:.1f} s")

# %% [markdown]
# ## 5. End to end with the toolkit's own identification (issue 13)
# `identify_run` (the same as `normalform identify run`): the linear model from the free decay with the
# stiffness and damping of both degrees of freedom free (no pitch frequency imposed), the flutter speed
# calibrated against CBC (an aerodynamic factor on rho, identified with k_a2, k_a3 from the LCO amplitudes,
# the free-decay flutter speed a prior; the authors' wind-speed normalisation and the Fig. 8 match compared),
# the robust continuation fit (order-3 band multi-start, protected evaluations), profile-likelihood
# intervals, and the branch at exactly the requested speeds with 2-sigma bands.  Reference analysis of
# the rig: fold at 14.76 +- 0.31 m/s.
#
# **In the online documentation** the profile-likelihood intervals of this section and the structure
# comparison below are skipped (they take about 5 minutes; the page says so where they would be). Run
# the notebook yourself (`python notebooks/paper001_identification.py` from the repository root, or in
# Jupyter) to get them; the test suite runs it in full.

# %%
from normalform.identify import compare_structures, identify_run, read_identification  # noqa: E402

if DOCS_BUILD:
    print(SKIPPED_NOTE.format(what="the profile likelihood (profile=True, the default of identify_run)"))
run = identify_run(model, DATA / "free_decay_model1.csv", DATA / "lco_unstable_model1.csv",
                   predict_at=[14.9, 15.0, 15.5, 15.7, 15.8, 16.0, 16.5, 17.0, 17.2], profile=not DOCS_BUILD)
print(run.to_markdown())
print("calibrations compared (Fig. 8 match; order-3 rms of the LCO amplitudes):")
print(run.calibration.table())
fig = run.plot()
fig.savefig(OUT / "p001_end_to_end.png", dpi=110)
path = run.write_model(OUT / "p001_model1_identified.toml")
ident = read_identification(path)
print("identified model file:", path.name, "parameters", ident.names)
print("  stderr", np.round(ident.stderr, 6).tolist())

# %% [markdown]
# ### Model structure as a choice
# Leave-one-out prediction error over the five records and AICc, conditional on the calibrated linear
# model.  With five records a third coefficient leaves one degree of freedom: AICc cannot rank it, and
# the leave-one-out errors say what the data can and cannot distinguish.

# %%
cal = run.calibration
if DOCS_BUILD:
    print(SKIPPED_NOTE.format(what="compare_structures (three structures, leave-one-out refits)"))
else:
    comp = compare_structures(cal.model, run.measurements, [("k_a2", "k_a3"), ("k_a3", "k_a5"),
                                                            ("k_a2", "k_a3", "c_a3")],
                              fit_options=dict(scale=cal.scale, hopf=cal.hopf))
    print(comp)
print(f"total {time.perf_counter() - T0:.1f} s")
