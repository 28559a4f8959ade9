"""Benchmark: the safe expression parser (normalform.model) against sympy's parse_expr.

    python benchmarks/bench_expressions.py              # best of 5 runs
    python benchmarks/bench_expressions.py --repeat 10

Inputs: the equations of the shipped TOML models; the six right-hand sides of the flutter
rig as SymPy prints them (the largest is about 950 characters, ~900 syntax nodes); a flat
sum of 500 terms; and, for the guard, ``10**10**10``, which parse_expr would try to compute
(it is not run through parse_expr).  Both parsers are given the same names; the table shows
the best time of ``--repeat`` runs per input and the ratio new/old, measured in one run.
"""

from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path

import sympy as sp
from sympy.parsing.sympy_parser import parse_expr, standard_transformations

from normalform import load_model
from normalform.errors import ModelFileError
from normalform.model import parse_expression

ROOT = Path(__file__).resolve().parents[1]


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    cases = []
    for f in sorted((ROOT / "models").glob("*.toml")):
        data = tomllib.loads(f.read_text())
        names = {n: sp.Symbol(n, real=True) for n in list(data["states"]) + list(data.get("parameters", {}))}
        cases.append((f"{f.stem} (all equations)", list(data["equations"].values()), names))
    rig = load_model(ROOT / "models" / "flutter_rig.py")
    names = {s.name: s for s in rig.states + rig.parameters}
    cases.append(("flutter_rig rhs (6 printed)", [str(e) for e in rig.rhs], names))
    cases.append(("flat sum of 500 terms", [" + ".join(f"x**{k % 7}" for k in range(500))],
                  {"x": sp.Symbol("x", real=True)}))

    print(f"{'input':32s} {'chars':>6s} {'parse_expr':>12s} {'safe parser':>12s} {'ratio':>6s}")
    for label, texts, names in cases:
        for t in texts:  # identical results first
            assert parse_expression(t, names) == parse_expr(t, local_dict=dict(names),
                                                            transformations=standard_transformations)
        old = best(lambda: [parse_expr(t, local_dict=dict(names), transformations=standard_transformations)
                            for t in texts], args.repeat)
        new = best(lambda: [parse_expression(t, names) for t in texts], args.repeat)
        chars = sum(len(t) for t in texts)
        print(f"{label:32s} {chars:6d} {old * 1e3:10.2f}ms {new * 1e3:10.2f}ms {new / old:6.2f}")

    t = time.perf_counter()
    try:
        parse_expression("10**10**10")
    except ModelFileError as exc:
        print(f"\n10**10**10 refused in {1e3 * (time.perf_counter() - t):.2f} ms: {str(exc)[:80]}...")


if __name__ == "__main__":
    main()
