"""Which nonlinear structure do the LCO data support: fits of candidate structures ranked by prediction error.

Each candidate (:data:`normalform.identify.DEFAULT_STRUCTURES`, terms of
:mod:`normalform.identify._structure`) is fitted by :func:`normalform.identify.fit_lco_branch`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .._frozen import FrozenResult
from ..errors import ConvergenceError, NormalFormError
from ._branchfit import fit_lco_branch
from ._structure import DEFAULT_STRUCTURES
from ._progress import TaskReporter
from ..progress import Progress

__all__ = ["StructureComparison", "compare_structures"]


@dataclass(frozen=True)
class StructureComparison(FrozenResult):
    """Structures ranked on the LCO data (:func:`compare_structures`).

    Parameters
    ----------
    rows : tuple of dict
        Best first: ``structure``, ``parameters`` (count), ``rss``, ``rms`` (m), ``loo_rms``
        (m, leave-one-out prediction error), ``loo_errors``, ``aic``, ``aicc`` (``inf`` when the
        records are too few for the parameters), ``bic``, ``estimate``, ``stderr``, ``feasible``
        (the fit converged), ``message``.
    n_records : int
        Number of LCO records.
    supported : tuple of str
        The structure the data support (lowest LOO error, ties by AICc).
    indistinguishable : tuple of tuple
        Structures the data cannot tell from it.
    verdict : str
        The plain statement.
    fits : mapping
        Structure -> BranchFit.
    elapsed : float
        Seconds spent.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import BranchForward, fit_lco_branch, lco_measurements
    >>> soft = rig.with_defaults(k_a2=0.0)  # a softening cubic pitch spring only
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> A = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U).amplitude
    >>> meas = lco_measurements(U, A * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> from normalform.identify import compare_structures
    >>> cmp = compare_structures(soft, meas, [("k_a3",), ("k_a3", "k_a5")],
    ...                          fit_options={"forward": "normal-form"}, loo=False)  # AICc only
    >>> cmp.supported, cmp.n_records
    (('k_a3',), 4)
    """

    rows: tuple
    n_records: int
    supported: tuple
    indistinguishable: tuple
    verdict: str
    fits: Any = field(repr=False, default=None)
    elapsed: float = field(repr=False, default=0.0)

    def table(self) -> str:
        """The ranking as a text table.

        Returns
        -------
        str
            One line per structure: parameters, rms, LOO rms, AICc, BIC.
        """
        lines = [f"{'structure':<24} {'p':>2} {'rms (mm)':>9} {'LOO rms (mm)':>12} {'AICc':>9} {'BIC':>9}"]
        for r in self.rows:
            lines.append(f"{'+'.join(r['structure']):<24} {r['parameters']:>2} {1e3 * r['rms']:9.3f} "
                         f"{1e3 * r['loo_rms']:12.3f} {r['aicc']:9.2f} {r['bic']:9.2f}"
                         + ("" if r["feasible"] else f"  ({r['message']})"))
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"StructureComparison({self.n_records} LCO records)\n{self.table()}\n{self.verdict}"

    def to_dict(self) -> dict:
        """The comparison as plain data (JSON-serialisable).

        Returns
        -------
        dict
            Records, table rows, supported and indistinguishable structures, verdict.
        """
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
                       fits: dict | None = None, progress: Progress = False) -> StructureComparison:
    """Fit each structure and rank them by leave-one-out prediction error and AICc.

    Each structure is fitted to all ``M`` records by (5.13) of paper 001
    (:func:`~normalform.identify.fit_lco_branch`); then, for each record ``i``, refitted without
    it (:meth:`BranchFit.refit_without`: Gauss-Newton from the full fit with a Broyden-updated
    Jacobian, one continuation run per step) and the left-out amplitude predicted from the same
    run: ``LOO rms = sqrt(mean_i (A_i - A_hat_(-i)(U_i))^2)``.  An infeasible left-out
    prediction (no unstable LCO at ``U_i``) counts with the forward model's continuous penalty.
    ``AICc = M ln(RSS/M) + 2k + 2k(k+1)/(M-k-1)`` with ``k = p + 1`` (the noise variance
    counted); infinite when ``M <= k + 1``.  The structure the data support is the one with the
    lowest LOO error (AICc breaking ties).  Structures the data cannot distinguish from it: AICc
    within ``delta_aicc`` of the best finite AICc, or a LOO error within one standard error of
    the best's (the LOO errors' scatter over the records).

    Parameters
    ----------
    model : System
        The (calibrated) linear model.
    meas : LCOMeasurements
        Unstable LCOs.
    structures : sequence of sequence of str, default DEFAULT_STRUCTURES
        The structures compared.
    fit_options : dict, optional
        Passed on to :func:`fit_lco_branch` (e.g. ``scale``, ``hopf``, ``forward``).
    loo : bool, default True
        Compute the leave-one-out errors (otherwise rank by AICc).
    delta_aicc : float, default 2.0
        AICc difference below which structures are indistinguishable.
    fits : dict, optional
        Fits already done (structure -> BranchFit), reused.
    progress : bool or callable, default False
        True prints the stages; a callable receives a :class:`~normalform.progress.ProgressEvent`
        per stage (task ``"compare_structures"``, ``done`` structures of ``total``;
        ``data["stage"]`` is ``"structure"`` when a fit starts, ``"loo"`` after the
        leave-one-out refits, ``"done"`` when a structure is finished, with ``structure``).

    Returns
    -------
    StructureComparison
        The ranking and verdict.

    Raises
    ------
    ConvergenceError
        No structure could be fitted.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import BranchForward, fit_lco_branch, lco_measurements
    >>> soft = rig.with_defaults(k_a2=0.0)  # a softening cubic pitch spring only
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> A = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U).amplitude
    >>> meas = lco_measurements(U, A * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> from normalform.identify import compare_structures
    >>> cmp = compare_structures(soft, meas, [("k_a3",), ("k_a3", "k_a5")],
    ...                          fit_options={"forward": "normal-form"})
    >>> [r["structure"] for r in cmp.rows]
    [('k_a3',), ('k_a3', 'k_a5')]
    >>> cmp.verdict  # doctest: +ELLIPSIS
    'The data (4 LCO records) support k_a3: ...'
    """
    t0 = time.perf_counter()
    structures = [tuple(st) for st in structures]
    report = TaskReporter(progress, "compare_structures", len(structures))
    opts = dict(fit_options or {})
    M = meas.n
    done = dict(fits or {})
    rows, fits = [], {}
    for i, st in enumerate(structures):
        report("structure", f"fitting {'+'.join(st)}", done=i, structure=st)
        row = {"structure": st, "parameters": len(st), "feasible": True, "message": ""}
        try:
            f = done[st] if st in done else fit_lco_branch(model, meas, st, **opts)
        except (NormalFormError, np.linalg.LinAlgError) as exc:
            row.update(rss=math.inf, rms=math.inf, loo_rms=math.inf, loo_errors=[], aic=math.inf, aicc=math.inf,
                       bic=math.inf, estimate=[], stderr=[], feasible=False, message=str(exc).split("\n")[0][:160])
            rows.append(row)
            report("done", f"{'+'.join(st)}: not fitted ({row['message']})", done=i + 1, structure=st)
            continue
        fits[st] = f
        rss_a = float(np.sum(np.asarray(f.residual) ** 2))
        aic, aicc, bic = _information(rss_a, M, len(st))
        errs = []
        if loo:
            for k in range(M):  # leave record k out (k, not i: i counts the structures for progress)
                keep = np.arange(M) != k
                try:
                    _, r_all = f.refit_without(keep)
                    err = -float(r_all[k])  # r = prediction - measurement
                except (NormalFormError, np.linalg.LinAlgError):
                    err = math.inf
                errs.append(err if math.isfinite(err) else math.inf)
            report("loo", f"{'+'.join(st)}: {M} leave-one-out refits", done=i, structure=st, refits=M)
        e = np.array(errs) if errs else np.array([math.nan])
        row.update(rss=rss_a, rms=float(math.sqrt(rss_a / M)), loo_rms=float(math.sqrt(np.mean(e**2))),
                   loo_errors=[float(x) for x in e], aic=aic, aicc=aicc, bic=bic, estimate=[float(x) for x in f.estimate],
                   stderr=[float(x) for x in f.stderr])
        rows.append(row)
        report("done", f"{'+'.join(st)}: rms {1e3 * row['rms']:.3f} mm, AICc {row['aicc']:.2f}", done=i + 1,
               structure=st, rms=row["rms"], loo_rms=row["loo_rms"], aicc=row["aicc"])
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
