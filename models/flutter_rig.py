"""Pitch-heave flutter rig with unsteady aerodynamics (paper 001, (5.1)-(5.5), corrected).

K.H. Lee, D.A.W. Barton, L. Renson, "Stabilizing limit cycle oscillation using control based
continuation near Hopf bifurcation" (University of Bristol).  The printed (5.3)-(5.5) carry
typos; this is the corrected model (after Abdelkefi et al.,
Nonlinear Dyn. 71 (2013) 159-173, Jones' approximation of Wagner's function), which
reproduces every printed linear number:

    M p'' + D p' + K p + N(p) = 0,   p = [h, alpha, w],
    N(p) = [0, k_a2 alpha^2 + k_a3 alpha^3, 0],

state z = [h, h', alpha, alpha', w, w'] (heave in m, pitch in rad, w the aerodynamic lag
state), bifurcation parameter the wind speed U (m/s).  Corrections relative to the print:
rho in D12, D13 and K13; pitch aerodynamic damping (1/2 - a)(1 - phi0 (1 + 2a)) pi rho b^3 U;
the static moment uses the wing mass m_w, the heave mass m_T; k_a in N m/rad.

Defaults: Table 2 (k_a = 54.11 N m/rad) and the authors' re-identified nonlinear pitch
stiffness k_a2 = 750.67 N m/rad^2, k_a3 = 5007.38 N m/rad^3.  Decimal values are stored
exactly (as rationals).
"""

import sympy as sp

from normalform import System

names = "b a rho k_h m_w m_T x_a I_a c_a c_h k_a k_a2 k_a3 U c0 c1 c2 c3 c4"
b, a, rho, k_h, m_w, m_T, x_a, I_a, c_a, c_h, k_a, k_a2, k_a3, U, c0, c1, c2, c3, c4 = sp.symbols(names, real=True)
h, alpha, w = sp.symbols("h alpha w", real=True)
pi = sp.pi
phi0 = c0 - c1 - c3  # = 1/2 with Jones' coefficients

M = [
    [m_T + pi * rho * b**2, m_w * x_a * b - a * pi * rho * b**3, 0],
    [m_w * x_a * b - a * pi * rho * b**3, I_a + pi * rho * b**4 * (sp.Rational(1, 8) + a**2), 0],
    [0, 0, 1],
]
D = [
    [c_h + 2 * pi * rho * b * U * phi0,
     (1 + phi0 * (1 - 2 * a)) * pi * rho * b**2 * U,
     2 * pi * rho * b * U**2 * (c1 * c2 + c3 * c4)],
    [-2 * pi * rho * b**2 * U * phi0 * (a + sp.Rational(1, 2)),
     c_a + (sp.Rational(1, 2) - a) * (1 - phi0 * (1 + 2 * a)) * pi * rho * b**3 * U,
     -2 * pi * rho * b**2 * U**2 * (a + sp.Rational(1, 2)) * (c1 * c2 + c3 * c4)],
    [-1 / b, a - sp.Rational(1, 2), (c2 + c4) * U / b],
]
K = [
    [k_h, 2 * pi * rho * b * U**2 * phi0, 2 * pi * rho * U**3 * c2 * c4 * (c1 + c3)],
    [0, k_a - 2 * pi * rho * b**2 * U**2 * phi0 * (a + sp.Rational(1, 2)),
     -2 * pi * rho * b * U**3 * (a + sp.Rational(1, 2)) * c2 * c4 * (c1 + c3)],
    [0, -U / b, c2 * c4 * U**2 / b**2],
]
N = [0, k_a2 * alpha**2 + k_a3 * alpha**3, 0]

defaults = {
    "b": "0.15", "a": "-0.5", "rho": "1.204", "k_h": "3529.4", "m_w": "5.3", "m_T": "16.9",
    "x_a": "0.24", "I_a": "0.1724", "c_a": "0.5628", "c_h": "14.5756", "k_a": "54.11",
    "k_a2": "750.67", "k_a3": "5007.38", "U": "17.95",
    "c0": "1", "c1": "0.1650", "c2": "0.0455", "c3": "0.335", "c4": "0.3",
}

model = System.from_mechanical(
    ["h", "alpha", "w"],
    M=M, D=D, K=K, N=N,
    parameters=defaults,
    ordering="interleaved",
    velocity_names=["h_dot", "alpha_dot", "w_dot"],
    name="flutter_rig",
    hopf={"parameter": "U", "bracket": (5.0, 25.0)},
    description="paper 001 (5.1)-(5.5) corrected: pitch-heave rig, unsteady aerodynamics, U in m/s",
)
