"""Model structure as a choice: candidate nonlinear terms, and their comparison on LCO data.

A *structure* is the list of nonlinear coefficients that are fitted; every other parameter of
the model's nonlinear part ``N(q, q')`` (a parameter that appears in ``N`` and nowhere in
``M, D, K``) is held at zero, so ``["k_a3", "k_a5"]`` means ``N_alpha = k_a3 alpha^3 + k_a5 alpha^5``.

Candidate terms are named ``k_<q><n>`` (stiffness ``k q^n`` in the equation of coordinate
``q``) or ``c_<q><n>`` (damping ``c q'^n``), with ``<q>`` a coordinate's name or its first letter
(for the rig: ``a`` = ``alpha``, ``h``).  The rig's catalogue (:data:`CATALOGUE`) holds the
quadratic and cubic pitch stiffness of the paper (``k_a2``, ``k_a3``), a quintic pitch stiffness
``k_a5``, a cubic heave stiffness ``k_h3`` and a cubic pitch-rate damping ``c_a3`` (structural
or aerodynamic: the data cannot tell which).  A candidate that is not yet a parameter of the
model is *added by the identification* to the model's ``N`` with default 0
(:func:`augment_model`), so the model file stays the physical model and no existing number
changes; the identified model file (:func:`normalform.identify.write_identified_model`) then
carries the term with its fitted value.  Signs: ``N`` is on the left of
``M q'' + D q' + K q + N = 0``, so a positive stiffness term hardens and a positive damping term
dissipates.

:func:`compare_structures` fits each structure by continuation
(:func:`normalform.identify.fit_lco_branch`) and ranks them by the leave-one-out prediction
error over the LCO records and an information criterion (AICc; BIC alongside).
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
import sympy as sp

from ..errors import ConvergenceError, ModelError, NormalFormError, ParameterError

__all__ = ["Term", "CATALOGUE", "parse_term", "nonlinear_parameters", "augment_model", "StructureComparison",
           "compare_structures", "DEFAULT_STRUCTURES"]

#: The rig's candidate nonlinear terms (name -> description); others follow the naming rule.
CATALOGUE = {
    "k_a2": "quadratic pitch stiffness k_a2 alpha^2 (paper (5.2))",
    "k_a3": "cubic pitch stiffness k_a3 alpha^3 (paper (5.2))",
    "k_a5": "quintic pitch stiffness k_a5 alpha^5",
    "k_h3": "cubic heave stiffness k_h3 h^3",
    "c_a3": "cubic pitch-rate damping c_a3 alpha_dot^3 (structural or aerodynamic)",
}

#: Structures compared by default (the paper's first).
DEFAULT_STRUCTURES = (("k_a2", "k_a3"), ("k_a3", "k_a5"), ("k_a2", "k_a3", "k_a5"), ("k_a2", "k_a3", "c_a3"),
                      ("k_a2", "k_a3", "k_h3"))

_NAME = re.compile(r"^(k|c)_([A-Za-z][A-Za-z0-9]*?)(\d+)$")


@dataclass(frozen=True)
class Term:
    """One candidate nonlinear term ``name * variable**power`` in the equation of ``coordinate``.

    Attributes
    ----------
    name : parameter name (``"k_a5"``)
    coordinate : the mechanical coordinate whose equation holds the term (``"alpha"``)
    variable : the state in the monomial (the coordinate, or its velocity for damping)
    power : int (>= 2)
    kind : ``"stiffness"`` or ``"damping"``
    """

    name: str
    coordinate: str
    variable: str
    power: int
    kind: str

    @property
    def description(self) -> str:
        return CATALOGUE.get(self.name, f"{self.kind} {self.name} {self.variable}^{self.power}")

    def expr(self, model) -> sp.Expr:
        return sp.Symbol(self.name, real=True) * model.state(self.variable) ** self.power


def parse_term(model, name: str) -> Term:
    """The :class:`Term` a candidate name stands for in ``model`` (a mechanical model).

    Raises
    ------
    ParameterError
        The name does not follow ``k_<q><n>`` / ``c_<q><n>`` or names no coordinate.
    ModelError
        The model has no mechanical form (its ``N`` is not known).
    """
    m = _NAME.match(name)
    if not m:
        raise ParameterError(f"{name!r} is neither a parameter of {model.name!r} nor a candidate term name "
                             f"(k_<coordinate><power> for stiffness, c_<coordinate><power> for damping, e.g. "
                             f"{', '.join(CATALOGUE)}).")
    if model.mechanical is None:
        raise ModelError(f"{name!r} is not a parameter of {model.name!r}, and candidate terms can only be added to "
                         f"a mechanical model (System.from_mechanical / a [mechanical] TOML table): define it in the model.")
    kind = "stiffness" if m.group(1) == "k" else "damping"
    alias, power = m.group(2), int(m.group(3))
    coords = [c.name for c in model.mechanical.coordinates]
    vels = [v.name for v in model.mechanical.velocities]
    match = [c for c in coords if c == alias] or [c for c in coords if c.startswith(alias)]
    if len(match) != 1:
        raise ParameterError(f"{name!r}: {alias!r} names {'no' if not match else 'more than one'} coordinate of "
                             f"{model.name!r} ({coords}).")
    if power < 2:
        raise ParameterError(f"{name!r}: a nonlinear term needs a power >= 2 (linear terms belong to K and D).")
    c = match[0]
    var = c if kind == "stiffness" else vels[coords.index(c)]
    return Term(name=name, coordinate=c, variable=var, power=power, kind=kind)


def nonlinear_parameters(model) -> tuple[str, ...]:
    """Parameters of a mechanical model that appear in ``N`` and not in ``M, D, K`` (its nonlinear coefficients)."""
    mech = model.mechanical
    if mech is None:
        return ()
    lin = set().union(*(sp.ImmutableMatrix(X).free_symbols for X in (mech.M, mech.D, mech.K)))
    nl = sp.ImmutableMatrix(mech.N).free_symbols
    pars = set(model.parameters)
    return tuple(p.name for p in model.parameters if p in nl and p not in lin and p in pars)


def augment_model(model, structure: Sequence[str], *, zero_others: bool = True):
    """The model with every term of ``structure`` present (new ones added to ``N`` with default 0).

    With ``zero_others`` the nonlinear coefficients not in ``structure`` are set to 0 (the
    structure is the model's nonlinearity).  Returns ``(system, added, zeroed)``.

    Examples
    --------
    >>> from normalform import load_model
    >>> rig = load_model("models/flutter_rig.py")
    >>> sys5, added, zeroed = augment_model(rig, ["k_a3", "k_a5"])
    >>> added, zeroed, float(sys5.defaults["k_a5"]), float(sys5.defaults["k_a2"])
    (('k_a5',), ('k_a2',), 0.0, 0.0)
    """
    structure = tuple(structure)
    if not structure:
        raise ParameterError("a structure needs at least one nonlinear parameter.")
    if len(set(structure)) != len(structure):
        raise ParameterError(f"structure {list(structure)} repeats a name.")
    new = [parse_term(model, s) for s in structure if s not in model.parameter_names]
    sysm = model
    if new:
        mech = model.mechanical
        coords = [c.name for c in mech.coordinates]
        N = list(mech.N)
        for t in new:
            i = coords.index(t.coordinate)
            N[i] = N[i] + t.expr(model)
        from ..model._system import System

        desc = model.description + ("; " if model.description else "") + "identification terms: " + \
            ", ".join(f"{t.name} {t.variable}^{t.power}" for t in new)
        sysm = System.from_mechanical(
            coords, mech.M, mech.D, mech.K, N, mech.F, {**dict(model.defaults), **{t.name: 0 for t in new}},
            ordering=mech.ordering, velocity_names=[v.name for v in mech.velocities], name=model.name,
            hopf=model.hopf, description=desc)
    zeroed = ()
    if zero_others:
        others = [p for p in nonlinear_parameters(sysm) if p not in structure and float(sysm.defaults[p]) != 0.0]
        if others:
            sysm = sysm.with_defaults(**{p: 0 for p in others})
        zeroed = tuple(others)
    for s in structure:
        if s not in nonlinear_parameters(sysm) and sysm.mechanical is not None:
            raise ParameterError(f"{s!r} is a parameter of the linear part of {model.name!r} (it appears in M, D or K), "
                                 f"not a nonlinear coefficient; the structure lists nonlinear terms only.")
    return sysm, tuple(t.name for t in new), zeroed


# ---------------------------------------------------------------------- comparison
@dataclass(frozen=True)
class StructureComparison:
    """Structures ranked on the LCO data (:func:`compare_structures`).

    Attributes
    ----------
    rows : tuple of dict, best first: ``structure``, ``parameters`` (count), ``rss``, ``rms``
        (m), ``loo_rms`` (m, leave-one-out prediction error), ``loo_errors``, ``aic``, ``aicc``
        (``inf`` when the records are too few for the parameters), ``bic``, ``estimate``,
        ``stderr``, ``feasible`` (the fit converged), ``message``
    n_records : int
    supported : the structure the data support (lowest LOO error, ties by AICc)
    indistinguishable : structures the data cannot tell from it
    verdict : the plain statement
    fits : mapping structure -> BranchFit
    """

    rows: tuple
    n_records: int
    supported: tuple
    indistinguishable: tuple
    verdict: str
    fits: Any = field(repr=False, default=None)
    elapsed: float = field(repr=False, default=0.0)

    def table(self) -> str:
        lines = [f"{'structure':<24} {'p':>2} {'rms (mm)':>9} {'LOO rms (mm)':>12} {'AICc':>9} {'BIC':>9}"]
        for r in self.rows:
            lines.append(f"{'+'.join(r['structure']):<24} {r['parameters']:>2} {1e3 * r['rms']:9.3f} "
                         f"{1e3 * r['loo_rms']:12.3f} {r['aicc']:9.2f} {r['bic']:9.2f}"
                         + ("" if r["feasible"] else f"  ({r['message']})"))
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"StructureComparison({self.n_records} LCO records)\n{self.table()}\n{self.verdict}"

    def to_dict(self) -> dict:
        def clean(x):
            if isinstance(x, float):
                return x if math.isfinite(x) else None
            if isinstance(x, (list, tuple)):
                return [clean(v) for v in x]
            if isinstance(x, dict):
                return {k: clean(v) for k, v in x.items()}
            if isinstance(x, np.ndarray):
                return clean(x.tolist())
            return x

        return {"records": self.n_records, "table": [clean({k: v for k, v in r.items()}) for r in self.rows],
                "supported": list(self.supported), "indistinguishable": [list(s) for s in self.indistinguishable],
                "verdict": self.verdict}


def _information(rss, M, p):
    k = p + 1  # the noise variance is estimated too
    if rss <= 0 or M <= 0:
        return -math.inf, -math.inf, -math.inf
    ll = M * math.log(rss / M)
    aic = ll + 2 * k
    aicc = aic + (2 * k * (k + 1) / (M - k - 1) if M - k - 1 > 0 else math.inf)
    bic = ll + k * math.log(M)
    return aic, aicc, bic


def compare_structures(model, meas, structures: Sequence[Sequence[str]] = DEFAULT_STRUCTURES, *,
                       fit_options: dict | None = None, loo: bool = True, delta_aicc: float = 2.0,
                       fits: dict | None = None, progress: bool | Callable = False) -> StructureComparison:
    """Fit each structure and rank them by leave-one-out prediction error and AICc.

    Each structure is fitted to all ``M`` records (:func:`~normalform.identify.fit_lco_branch`;
    ``fit_options`` are passed on, e.g. ``scale``, ``hopf``, ``forward``); then, for each record
    ``i``, refitted without it (:meth:`BranchFit.refit_without`: Gauss-Newton from the full fit with
    a Broyden-updated Jacobian, one continuation run per step) and the left-out amplitude
    predicted from the same run: ``LOO rms = sqrt(mean_i (A_i - A_hat_(-i)(U_i))^2)``.  An
    infeasible left-out prediction (no unstable LCO at ``U_i``) counts with the forward model's
    continuous penalty.  ``fits`` may hold fits already done (structure -> BranchFit) for reuse.
    ``AICc = M ln(RSS/M) + 2k + 2k(k+1)/(M-k-1)`` with ``k = p + 1`` (the noise variance
    counted); infinite when ``M <= k + 1``.

    The structure the data support is the one with the lowest LOO error (AICc breaking ties).
    Structures the data cannot distinguish from it: AICc within ``delta_aicc`` of the best finite
    AICc, or a LOO error within one standard error of the best's (the LOO errors' scatter
    over the records).
    """
    from .branchfit import fit_lco_branch

    t0 = time.perf_counter()
    report = progress if callable(progress) else (
        (lambda d: print(f"[structure] {d['message']}", flush=True)) if progress else (lambda d: None))
    opts = dict(fit_options or {})
    M = meas.n
    done = dict(fits or {})
    rows, fits = [], {}
    for st in structures:
        st = tuple(st)
        report({"stage": "structure", "message": f"fitting {'+'.join(st)}"})
        row = {"structure": st, "parameters": len(st), "feasible": True, "message": ""}
        try:
            f = done[st] if st in done else fit_lco_branch(model, meas, st, **opts)
        except (NormalFormError, np.linalg.LinAlgError) as exc:
            row.update(rss=math.inf, rms=math.inf, loo_rms=math.inf, loo_errors=[], aic=math.inf, aicc=math.inf,
                       bic=math.inf, estimate=[], stderr=[], feasible=False, message=str(exc).split("\n")[0][:160])
            rows.append(row)
            continue
        fits[st] = f
        rss_a = float(np.sum(np.asarray(f.residual) ** 2))
        aic, aicc, bic = _information(rss_a, M, len(st))
        errs = []
        if loo:
            for i in range(M):
                keep = np.arange(M) != i
                try:
                    _, r_all = f.refit_without(keep)
                    err = -float(r_all[i])  # r = prediction - measurement
                except (NormalFormError, np.linalg.LinAlgError):
                    err = math.inf
                errs.append(err if math.isfinite(err) else math.inf)
            report({"stage": "loo", "message": f"{'+'.join(st)}: {M} leave-one-out refits"})
        e = np.array(errs) if errs else np.array([math.nan])
        row.update(rss=rss_a, rms=float(math.sqrt(rss_a / M)), loo_rms=float(math.sqrt(np.mean(e**2))),
                   loo_errors=[float(x) for x in e], aic=aic, aicc=aicc, bic=bic, estimate=[float(x) for x in f.estimate],
                   stderr=[float(x) for x in f.stderr])
        rows.append(row)
    rows.sort(key=lambda r: (r["loo_rms"] if loo else r["aicc"], r["aicc"], r["parameters"]))
    ok = [r for r in rows if r["feasible"] and math.isfinite(r["loo_rms"] if loo else r["rss"])]
    if not ok:
        raise ConvergenceError("no structure could be fitted to the LCO data; see the messages of compare_structures.")
    best = ok[0]
    finite_aicc = [r["aicc"] for r in ok if math.isfinite(r["aicc"])]
    aicc_best = min(finite_aicc) if finite_aicc else math.inf
    se = float(np.std(np.array(best["loo_errors"]) ** 2) / math.sqrt(M)) if loo else 0.0
    se_rms = se / (2 * best["loo_rms"]) if loo and best["loo_rms"] > 0 else 0.0
    tie = []
    for r in ok[1:]:
        close_loo = loo and r["loo_rms"] - best["loo_rms"] <= se_rms
        close_ic = math.isfinite(r["aicc"]) and math.isfinite(aicc_best) and r["aicc"] - aicc_best <= delta_aicc
        if close_loo or close_ic:
            tie.append(r["structure"])
    name = "+".join(best["structure"])
    txt = [f"The data ({M} LCO records) support {name}: lowest leave-one-out error "
           f"{1e3 * best['loo_rms']:.3f} mm" + (f", AICc {best['aicc']:.2f}." if math.isfinite(best["aicc"]) else
                                                 " (AICc undefined: too few records for its parameters).")]
    if tie:
        txt.append("They cannot distinguish it from " + ", ".join("+".join(s) for s in tie) +
                   f" (LOO error within one standard error, {1e3 * se_rms:.3f} mm, or AICc within {delta_aicc:g}).")
    else:
        txt.append("Every other structure is worse by more than the LOO error's standard error and "
                   f"{delta_aicc:g} in AICc.")
    inf_aicc = [r["structure"] for r in ok if not math.isfinite(r["aicc"])]
    if inf_aicc:
        txt.append("AICc cannot rank " + ", ".join("+".join(s) for s in inf_aicc) +
                   f": {M} records are too few for their parameters.")
    bad = [r for r in rows if not r["feasible"]]
    if bad:
        txt.append("Not fitted: " + "; ".join(f"{'+'.join(r['structure'])} ({r['message']})" for r in bad) + ".")
    return StructureComparison(rows=tuple(rows), n_records=M, supported=best["structure"], indistinguishable=tuple(tie),
                               verdict=" ".join(txt), fits=fits, elapsed=time.perf_counter() - t0)
