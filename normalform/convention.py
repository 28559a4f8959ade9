"""The one convention of every result and report (printed in each of them).

The eigenvectors of the critical pair are normalised by <q, q> = 1 and <p, q> = 1 with
<a, b> = conj(a).b, the frequency is positive, and the Lyapunov coefficients are
l_j = Re c_j / omega (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., 2004, section 3.5).
"""

__all__ = ["CONVENTION"]

CONVENTION = (
    "x' = f(x, mu); A = f_x at the Hopf point, eigenvalues +-i*omega with omega > 0; "
    "A q = i omega q, A^T p = -i omega p, <q,q> = 1, <p,q> = 1, <a,b> = conj(a).b; "
    "largest-modulus component of q real positive; "
    "w' = lambda(mu) w + c1 w|w|^2 + c2 w|w|^4 + ..., l_j = Re c_j / omega (Kuznetsov)."
)
