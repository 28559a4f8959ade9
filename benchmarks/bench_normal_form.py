"""Timings of the normal-form engine (issue: center manifold and Hopf normal form).

Prints
  1. the flutter rig at orders 3, 5, 7 with k_a2, k_a3 symbolic (targets: order 3 < 1 s, order 7 < 30 s);
  2. random exact n-state systems, n = 2, 4, 8, 16, at orders 3 and 5 (exact and floating);
  3. the same flutter-rig derivation written plainly with SymPy Expr (substitute, expand,
     truncate) at orders 3 and 5, measured in the same run, with the ratio (target >= 20x at order 5).

Run:  python benchmarks/bench_normal_form.py   (PLAIN_SYMPY_LIMIT=seconds caps each baseline run, default 900)
The machine is noisy (2 shared cores): compare the ratios measured in one run.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

import numpy as np
import sympy as sp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from normalform import hopf_point, load_model, normal_form  # noqa: E402
from normalform.oracles import random_hopf_system  # noqa: E402


def timed(fn, repeat=1):
    best = float("inf")
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


# ---------------------------------------------------------------------- plain SymPy baseline
def plain_sympy_c1(system, hopf, order, keep):
    """The same projection-method recursion with SymPy Expr arithmetic: expand, then truncate.

    Returns c1 (an expression in the kept symbols).  This is the baseline the engine is
    compared with; it is deliberately written the obvious way.
    """
    n = system.n
    par = system.parameter(hopf.parameter)
    keep = [system.parameter(k) for k in keep]
    subs = {p: sp.Float(float(v), 17) for p, v in
            ((system.parameter(k), val) for k, val in system.defaults.items()) if p not in keep and p != par}
    z, zb, mu = sp.symbols("z zb mu")
    ys = sp.symbols(f"y0:{n}")
    A = hopf.jacobian
    q, p, w = hopf.q, hopf.p, hopf.omega

    def degree(term):
        d = sp.Poly(term, z, zb, mu).total_degree() if term.free_symbols & {z, zb, mu} else 0
        return d

    def truncate(expr, m):
        expr = sp.expand(expr)
        return sp.Add(*[t for t in sp.Add.make_args(expr) if degree(t) <= m])

    def conj_swap(expr):
        """conj(R) as a series: conjugate the coefficients and swap z and zbar."""
        if expr == 0:
            return sp.Integer(0)
        P = sp.Poly(expr, z, zb, mu, *keep)
        out = sp.Integer(0)
        for mono, c in P.terms():
            term = sp.conjugate(c) * zb ** mono[0] * z ** mono[1] * mu ** mono[2]
            for s_, e_ in zip(keep, mono[3:]):
                term *= s_**e_
            out += term
        return out

    F = []
    for e in system.rhs:
        e = e.xreplace(subs).xreplace({s: ys[i] for i, s in enumerate(system.states)}).xreplace({par: hopf.value + mu})
        e = sp.expand(e)
        lin = sum(e.coeff(ys[j]).subs({y: 0 for y in ys}).subs(mu, 0) * ys[j] for j in range(n))
        F.append(sp.expand(e - lin))
    H = [q[i] * z + np.conj(q[i]) * zb for i in range(n)]
    Rn = sp.Integer(0)
    for m in range(1, order + 1):
        G = [truncate(Fi.xreplace(dict(zip(ys, H))), m) for Fi in F]
        Hn = [sp.expand(h - q[i] * z - np.conj(q[i]) * zb) for i, h in enumerate(H)]
        Rc = conj_swap(Rn)
        E = [truncate(sp.diff(Hn[i], z) * Rn + sp.diff(Hn[i], zb) * Rc - G[i], m) for i in range(n)]
        polys = [sp.Poly(Ei, z, zb, mu) for Ei in E]
        monos = set()
        for P in polys:
            monos |= {mono for mono in P.monoms() if sum(mono) == m}
        for (j, k, l) in sorted(monos):
            if j < k or (l == 0 and (j, k) in ((1, 0), (0, 1))):
                continue
            rhs = [P.coeff_monomial(z**j * zb**k * mu**l) for P in polys]
            # coefficients are polynomials in the kept symbols: solve per monomial of those
            coeff_polys = [sp.Poly(r, *keep) if keep else sp.Poly(r, sp.Symbol("dummy")) for r in rhs]
            kmonos = set().union(*(set(cp.monoms()) for cp in coeff_polys))
            for km in kmonos:
                vec = np.array([complex(cp.coeff_monomial(km) if keep else cp.coeff_monomial(km)) for cp in coeff_polys])
                kexpr = sp.Mul(*[s**e for s, e in zip(keep, km)]) if keep else 1
                lam = 1j * w * (j - k)
                if j - k == 1:
                    B = np.zeros((n + 1, n + 1), complex)
                    B[:n, :n] = A - lam * np.eye(n)
                    B[:n, n] = -q
                    B[n, :n] = p.conj()
                    sol = np.linalg.solve(B, np.concatenate([vec, [0]]))
                    h, r = sol[:n], sol[n]
                    Rn += complex(r) * kexpr * z**j * zb**k * mu**l
                else:
                    h = np.linalg.solve(A - lam * np.eye(n), vec)
                for i in range(n):
                    H[i] += complex(h[i]) * kexpr * z**j * zb**k * mu**l
                    if j != k:
                        H[i] += complex(np.conj(h[i])) * kexpr * zb**j * z**k * mu**l
        H = [sp.expand(h) for h in H]
        Rn = sp.expand(Rn)
    return sp.expand(Rn.coeff(z, 2).coeff(zb, 1).subs(mu, 0))


class _Timeout(Exception):
    pass


def _timeout(signum, frame):
    raise _Timeout()


def main():
    rig = load_model(ROOT / "models" / "flutter_rig.py")
    t_hopf, h = timed(lambda: hopf_point(rig))
    print(f"flutter rig: Hopf point located in {t_hopf:.3f} s (U_f = {h.value:.6f})")
    print("\n1. flutter rig, k_a2 and k_a3 symbolic (time of normal_form given the Hopf point)")
    print(f"{'order':>6} {'seconds':>9} {'H terms':>8}  l1")
    engine_times = {}
    for order in (3, 5, 7):
        t, nf = timed(lambda: normal_form(rig, order, symbolic="k_a2,k_a3", hopf=h), repeat=3)
        engine_times[order] = t
        nterms = sum(len(x) for x in nf.manifold.H)
        print(f"{order:>6} {t:>9.3f} {nterms:>8}  {sp.sstr(sp.expand(nf.lyapunov(1)), full_prec=False)}")
    t_first, _ = timed(lambda: normal_form(load_model(ROOT / "models" / "flutter_rig.py"), 3, symbolic="k_a2,k_a3"))
    print(f"  cold start (load model, locate Hopf, compile kernels, order 3): {t_first:.3f} s")

    print("\n2. random exact polynomial systems (quadratic + cubic terms)")
    print(f"{'n':>4} {'order':>6} {'exact s':>9} {'float s':>9}")
    for n in (2, 4, 8, 16):
        m = random_hopf_system(n, 100 + n)
        hp = hopf_point(m)
        for order in (3, 5):
            te, _ = timed(lambda: normal_form(m, order, hopf=hp, exact=True))
            tf, _ = timed(lambda: normal_form(m, order, hopf=hp, exact=False))
            print(f"{n:>4} {order:>6} {te:>9.3f} {tf:>9.3f}")

    print("\n3. plain SymPy Expr baseline (same recursion: substitute, expand, truncate), flutter rig")
    print(f"{'order':>6} {'engine s':>9} {'plain s':>9} {'ratio':>7}  |c1 difference|")
    limit = float(os.environ.get("PLAIN_SYMPY_LIMIT", "900"))
    for order in (3, 5):
        signal.signal(signal.SIGALRM, _timeout)
        signal.alarm(int(limit))
        try:
            tp, c1_plain = timed(lambda: plain_sympy_c1(rig, h, order, ["k_a2", "k_a3"]))
        except _Timeout:
            print(f"{order:>6} {engine_times[order]:>9.3f} {'>' + str(int(limit)):>9} "
                  f"{'>' + str(int(limit / engine_times[order])):>7}x  (stopped after {limit:.0f} s)")
            continue
        finally:
            signal.alarm(0)
        nf = normal_form(rig, order, symbolic="k_a2,k_a3", hopf=h)
        diff = sp.expand(c1_plain - nf.c(1))
        vals = {sp.Symbol("k_a2", real=True): 750.67, sp.Symbol("k_a3", real=True): 5007.38}
        dval = abs(complex(sp.N(diff.xreplace(vals))))
        print(f"{order:>6} {engine_times[order]:>9.3f} {tp:>9.3f} {tp / engine_times[order]:>7.0f}x  {dval:.2e}")


if __name__ == "__main__":
    main()
