"""Expansion by jets against the old SymPy path, and the cost of the built-in checks (issue 11).

Prints
  1. the time of the Taylor expansion of f(x0 + y, p0 + mu) (``manifold._taylor``) by the jets
     and by the previous path (SymPy ``PolyElement`` folding for polynomial equations, ``sympy.series``
     for the others; reimplemented below, the library no longer has it), on the flutter rig
     (polynomial, k_a2 and k_a3 symbolic), the issue's 3-state reproducer and a 4-state model with
     eight exp/log/tanh terms, at orders 3, 5, 7; with the largest coefficient difference
     (the old path is wrong on the reproducer: the Newton residue of the equilibrium);
  2. the time of ``normal_form`` without checks and of each check -- the certificate against the
     model's own f and the cross-check by the invariant formulas -- as fractions of it.

Run:  python benchmarks/bench_jets.py     (BENCH_JETS_LIMIT=seconds caps each old-path run, default 300)
The machine is noisy (2 shared cores): compare the ratios measured in one run.
"""

from __future__ import annotations

import os
import signal
import sys
import time
import warnings
from pathlib import Path

import sympy as sp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import normalform.manifold._center_manifold as manifold  # noqa: E402
from normalform import System, center_manifold, hopf_point, load_model, normal_form  # noqa: E402
from normalform.errors import NotAHopfPointError  # noqa: E402
from normalform.forms._classical import invariant_cross_check  # noqa: E402


# ---------------------------------------------------------------------- the previous expansion
class _NotPolynomial(Exception):
    pass


def old_polynomial_terms(expr, gens, exact, domain_symbols=()):
    """The previous polynomial path: fold the tree with SymPy's PolyElement arithmetic (no truncation)."""
    from sympy import QQ, RR
    from sympy.polys.rings import ring as make_ring

    dom = QQ.frac_field(*domain_symbols) if domain_symbols else (QQ if exact else RR)
    R, *gs = make_ring([str(g) for g in gens], dom)
    index = {g: gs[i] for i, g in enumerate(gens)}
    genset = set(gens)
    memo = {}

    def const(e):
        if exact or domain_symbols:
            try:
                return R(dom.from_sympy(e))
            except Exception:
                raise _NotPolynomial() from None
        v = sp.N(e, 17)
        if not v.is_number or v.has(sp.I):
            raise _NotPolynomial()
        return R(dom.from_sympy(sp.Float(v, 17)))

    def conv(e):
        r = memo.get(e)
        if r is not None:
            return r
        if not (e.free_symbols & genset):
            r = const(e)
        elif e in index:
            r = index[e]
        elif e.is_Add:
            r = R.zero
            for a in e.args:
                r = r + conv(a)
        elif e.is_Mul:
            r = R.one
            for a in e.args:
                r = r * conv(a)
        elif e.is_Pow and e.exp.is_Integer and e.exp >= 0:
            r = conv(e.base) ** int(e.exp)
        else:
            raise _NotPolynomial()
        memo[e] = r
        return r

    return [(m, dom.to_sympy(c)) for m, c in conv(expr).items()]


def old_taylor(system, par, keep, gen_params, subs, x0, p0, order, mu_weight, field_, ring):
    """The previous ``manifold._taylor``: shift by the (floating) equilibrium, then PolyElement folding,
    or ``sympy.series`` in a scaling variable t for non-polynomial equations."""
    n = system.n
    ys = sp.symbols(f"y_0:{n}", real=True)
    mu = sp.Symbol("mu_", real=True)
    t = sp.Symbol("t_", positive=True)
    gens = list(ys) + [mu] + (list(keep) if gen_params else [])
    out = []
    shift = {s: x0[i] + ys[i] for i, s in enumerate(system.states)}
    for e in system.rhs:
        e = e.xreplace(subs).xreplace(shift).xreplace({par: p0 + mu})
        try:
            poly_terms = old_polynomial_terms(e, gens, field_.exact, keep if not gen_params else ())
        except _NotPolynomial:
            scaled = e.xreplace({**{y: t * y for y in ys}, mu: t**mu_weight * mu})
            ser = sp.series(scaled, t, 0, order + 1).removeO().subs(t, 1)
            poly_terms = sp.Poly(sp.expand(ser), *gens).terms()
        terms: dict = {}
        for monom, c in poly_terms:
            alpha = monom[: n + 1]
            deg = sum(alpha[:n]) + mu_weight * alpha[n]
            if deg > order or deg == 0 or (sum(alpha[:n]) == 1 and alpha[n] == 0):
                continue
            pexp = monom[n + 1:] if gen_params else ()
            coeff = field_.from_sympy(c)
            if field_.is_zero(coeff):
                continue
            s = terms.setdefault(alpha, ring.zero())
            key = ring.key(0, 0, 0, pexp)
            s.terms[key] = s.terms.get(key, field_.zero) + coeff
        out.append(terms)
    return out


# ---------------------------------------------------------------------- models
def reproducer():
    return System.from_equations(
        ["x", "y", "z"],
        ["mu*x - sin(y) + z*(exp(y) - 1)/4", "mu*y/2 + (1 + y)*sin(x) + log(1 + x*y)", "-z + sin(x)/2 + mu/5"],
        {"mu": 0}, name="reproducer", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})


def eight_terms():
    """4 states, eight exp/log/tanh terms, the equilibrium moving with mu, written in mixed
    coordinates x = T u (as a mechanical model's M^-1 mixes them): every function's argument and
    every equation involves all states."""
    m = System.from_equations(
        ["x1", "x2", "x3", "x4"],
        ["mu*x1 - 2*x2 + log(1 + x1*x3) + exp(x2*x4) - 1",
         "2*x1 + mu*x2 + tanh(x1 + x3)*x2 - log(1 + x2**2)",
         "-x3 + x1 + tanh(x1*x2) + exp(-x4)*x1*x3 + mu/3",
         "-2*x4 + x2 + log(1 + x3*x4)*exp(x1) + tanh(x2)**3"],
        {"mu": 0}, name="eight_terms", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    T = sp.Matrix([[2, 1, 0, 1], [1, 3, 1, 0], [0, 1, 2, 1], [1, 0, 1, 2]]) / 2
    return m.linear_transform(T, ["u1", "u2", "u3", "u4"])


MODELS = [("flutter rig (polynomial, k_a2,k_a3 symbolic)", lambda: load_model(ROOT / "models" / "flutter_rig.py"),
           "k_a2,k_a3"),
          ("reproducer (3 states, sin/exp/log)", reproducer, None),
          ("4 states, 8 exp/log/tanh terms (mixed)", eight_terms, None)]


# ---------------------------------------------------------------------- timing helpers
class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout()


def captured_arguments(system, hopf, order, symbolic):
    """The arguments center_manifold passes to _taylor (floating point, as the old path saw them)."""
    seen = {}
    real = manifold._taylor

    def spy(*args):
        seen["args"] = args
        return real(*args)

    manifold._taylor = spy
    try:
        center_manifold(system, order, symbolic=symbolic, hopf=hopf, exact=False)
    finally:
        manifold._taylor = real
    return seen["args"]


def best(fn, repeat=3):
    t_best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t)
    return t_best, out


def max_difference(G1, G2):
    worst = 0.0
    for a, b in zip(G1, G2):
        for alpha in set(a) | set(b):
            ta = a[alpha].terms if alpha in a else {}
            tb = b[alpha].terms if alpha in b else {}
            for k in set(ta) | set(tb):
                worst = max(worst, abs(complex(ta.get(k, 0)) - complex(tb.get(k, 0))))
    return worst


def main():
    limit = int(float(os.environ.get("BENCH_JETS_LIMIT", "300")))
    warnings.simplefilter("ignore")
    print("1. Expansion of f(x0 + y, p0 + mu) to weighted order K (floating point, seconds; best of 3 for jets)")
    print(f"{'model':48s} {'K':>2s} {'jets':>9s} {'old path':>10s} {'old/jets':>9s} {'max |coef diff|':>16s}")
    for name, build, symbolic in MODELS:
        system = build()
        hopf = hopf_point(system)
        for K in (3, 5, 7):
            args = captured_arguments(system, hopf, K, symbolic)
            t_new, G_new = best(lambda: manifold._taylor(*args))
            signal.signal(signal.SIGALRM, _alarm)
            signal.alarm(limit)
            try:
                t0 = time.perf_counter()
                G_old = old_taylor(*args)
                t_old = time.perf_counter() - t0
                diff = f"{max_difference(G_new, G_old):.2e}"
                old = f"{t_old:10.3f}"
                ratio = f"{t_old / t_new:9.1f}"
            except _Timeout:
                old, ratio, diff = f"> {limit:7d}", f"> {limit / t_new:7.0f}", "(not finished)"
            finally:
                signal.alarm(0)
            print(f"{name:48s} {K:2d} {t_new:9.4f} {old} {ratio} {diff:>16s}")

    print()
    print("2. normal_form and its checks (seconds; fractions of normal_form without checks)")
    print(f"{'model':48s} {'K':>2s} {'nf':>8s} {'certificate':>12s} {'cross-check':>12s} {'cert/nf':>8s} {'cross/nf':>9s}")
    for name, build, symbolic in MODELS:
        system = build()
        hopf = hopf_point(system)  # compiles f and its Jacobian, as a report does first
        for K in (3, 5, 7):
            t_nf, nf = best(lambda: normal_form(system, K, symbolic=symbolic, hopf=hopf, checks=False), 2)
            t_cert, cert = best(lambda: nf.manifold.certificate(), 2)
            t_inv, inv = best(lambda: invariant_cross_check(nf), 2)
            print(f"{name:48s} {K:2d} {t_nf:8.3f} {t_cert:12.3f} {t_inv:12.3f} {t_cert / t_nf:8.2f} {t_inv / t_nf:9.2f}"
                  f"   (certificate order {cert['observed_order'] or float('nan'):.2f}/{cert['expected_order']}, "
                  f"c1 rel. diff {inv['c1_rel_diff']:.1e})")
    print()
    print("The first use of the certificate on a model also compiles f (done by the Hopf search in a report).")


if __name__ == "__main__":
    try:
        main()
    except NotAHopfPointError as exc:  # pragma: no cover
        sys.exit(f"bench_jets: {exc}")
