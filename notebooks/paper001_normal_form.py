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
# # The flutter rig's Hopf normal form, step by step
#
# Paper 001 (Lee, Barton & Renson) needed Maple for the parameter-dependent center manifold
# and the normal form of its pitch-heave flutter rig.  Here the same derivation runs in
# Python with `normalform`, with the nonlinear pitch stiffnesses $k_{\alpha2}, k_{\alpha3}$
# kept symbolic, and every step is checked against something independent.
#
# **Convention** (the toolkit's, printed in every result): $A q = i\omega q$,
# $A^T p = -i\omega p$, $\langle q,q\rangle = \langle p,q\rangle = 1$,
# $\dot w = \lambda(\mu) w + c_1 w|w|^2 + \dots$, $l_1 = \mathrm{Re}\,c_1/\omega$.

# %%
import matplotlib

matplotlib.use("Agg")
import numpy as np
import sympy as sp

import normalform as nf

rig = nf.load_model("models/flutter_rig.py")
rig

# %% [markdown]
# ## 1. The model
# $M\ddot p + D\dot p + K p + N(p) = 0$ with $p = [h, \alpha, w]$ (heave, pitch, aerodynamic lag
# state) and $N = [0, k_{\alpha2}\alpha^2 + k_{\alpha3}\alpha^3, 0]$ — the corrected model of
# `models/flutter_rig.py` (its docstring lists the corrections to the printed (5.3)-(5.5)).  The state is $z = [h, \dot h, \alpha, \dot\alpha, w, \dot w]$.

# %%
rig.mechanical.D

# %% [markdown]
# ## 2. The Hopf (flutter) point
# Located by Newton's method on the defining system $f = 0$, $A v = i\omega v$,
# $w^H v = 1$, seeded by an eigenvalue sweep.  Reference: $U_f = 17.9543$ m/s,
# $\omega = 15.4786$ rad/s, $d\,\mathrm{Re}\,\lambda/dU = 0.13611$.

# %%
h = nf.hopf_point(rig)
print(h)
assert abs(h.value - 17.9543) < 1e-4 * 17.9543 and abs(h.omega - 15.4786) < 1e-4 * 15.4786

# %%
loci = nf.eigenvalue_loci(rig, "U", np.linspace(0, 22, 111))
fig = loci.plot(upper_only=True, points=[h])  # one colour per eigenvalue branch; the flutter point marked
fig

# %% [markdown]
# ## 3. The parameter-dependent center manifold
# $y = H(z, \bar z, \mu) = q z + \bar q \bar z + \sum h_{jkl} z^j \bar z^k \mu^l$ with
# $\mu = U - U_f$, solved degree by degree from the invariance equation in the original
# coordinates (only linear solves with $A - i\kappa\omega I$ and bordered systems).
# The *graph* style reproduces paper 001's Appendix A form (no center component in $H$).

# %%
cm = nf.center_manifold(rig, 3, symbolic="k_a2,k_a3", hopf=h, style="graph")
print(cm)
alpha_cm = cm.manifold()[2]  # pitch component
sp.sstr(sp.expand(alpha_cm), full_prec=False)[:600]

# %% [markdown]
# The certificate: the invariance equation's residual up to the truncation order.

# %%
cm.residual

# %% [markdown]
# ## 4. The classical normal form and the first Lyapunov coefficient
# Reference (verified twice, independently): $l_1 = -4.5501\times10^{-5} k_{\alpha3}
# + 8.4150\times10^{-7} k_{\alpha2}^2$.

# %%
form = nf.normal_form(rig, 5, symbolic="k_a2,k_a3", hopf=h)
print(form)
l1 = sp.Poly(sp.expand(form.lyapunov(1)), *form.symbolic)
assert abs(float(l1.coeff_monomial(form.symbolic[1])) / -4.5501e-5 - 1) < 1e-4
assert abs(float(l1.coeff_monomial(form.symbolic[0] ** 2)) / 8.4150e-7 - 1) < 1e-4

# %% [markdown]
# An independent check: Kuznetsov's invariant formula from the multilinear forms of the
# exact derivatives gives the same $c_1, c_2$ at the default stiffnesses.

# %%
inv = nf.invariant_coefficients(rig, h, order=2)
c1 = form.evaluate(form.c(1))
c2 = form.evaluate(form.c(2))
print(f"c1: recursion {c1:.12g}, invariant {inv.c1:.12g}")
print(f"c2: recursion {c2:.12g}, invariant {inv.c2:.12g}")
assert abs(c1 - inv.c1) < 1e-10 * abs(c1) and abs(c2 - inv.c2) < 1e-10 * abs(c2)

# %% [markdown]
# ## 5. The LCO predictor and the subcritical branch
# $l_1 > 0$ at the re-identified stiffnesses: the LCO born at $U_f$ is unstable and exists
# below $U_f$.  Its heave amplitude, compiled once into a vectorised kernel of
# $(U, k_{\alpha2}, k_{\alpha3})$, is compared with periodic-orbit continuation.

# %%
lco = form.lco()
heave = lco.kernel("amplitude", "h")
branch = nf.continue_from_hopf(rig, hopf=h, to=16.0)
U = branch.values
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(U, 1e3 * branch.amplitude("h", "harmonic"), "k--", label="continuation (unstable)")
Ugrid = np.linspace(16.0, h.value, 200)
for order in (3, 5):
    k = nf.normal_form(rig, order, hopf=h).lco().kernel("amplitude", "h")
    ax.plot(Ugrid, 1e3 * k(Ugrid), label=f"normal form, order {order}")
ax.set_xlabel("U (m/s)")
ax.set_ylabel("heave first harmonic (mm)")
ax.legend()
fig

# %% [markdown]
# Vectorised over a million parameter combinations in one call:

# %%
rng = np.random.default_rng(1)
N = 10**6
amps = heave(rng.uniform(16.5, 17.9, N), k_a2=rng.uniform(700, 800, N), k_a3=rng.uniform(4800, 5200, N))
print(amps.shape, f"median heave amplitude {1e3 * np.nanmedian(amps):.2f} mm")
