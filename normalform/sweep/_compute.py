"""How each quantity of a sweep is computed: vectorised kernels, and the per-sample engine.

Two paths, chosen per parameter (:func:`linear_part_parameters`):

* **Kernels** (:class:`KernelQuantities`): a parameter that enters only the nonlinear terms
  leaves the Hopf point, ``omega``, ``q`` and ``p`` unchanged, so the normal form is computed
  once with that parameter kept symbolic (``normal_form(..., symbolic=...)``) and ``l_j``,
  the criticality and the LCO amplitude are compiled (:meth:`NormalForm.kernel`,
  :meth:`LCOPrediction.kernel`) and evaluated for all samples in one vectorised call.
* **Engine** (:func:`run_chunk`, one Dask task per chunk of samples): a parameter of the
  linear part moves the Hopf point.  Each sample's Hopf point is found by Newton's method on
  the Hopf defining system started from the neighbouring sample's solution
  (:func:`normalform.equilibria.refine_hopf`; the model's bracket is scanned only if that fails),
  then the normal form is computed at that point (samples sharing their linear-part values
  share one normal form, symbolic in the nonlinear parameters).  The fold-of-cycles speed
  always needs the engine: one :func:`normalform.continue_from_hopf` per sample.

A sample that fails records its error in the ``error`` column (``"hopf: ..."``, ``"fold:
..."``); the other samples are unaffected.
"""

from __future__ import annotations

import dataclasses
import math
import os
import socket
import time
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, Mapping, Sequence

import numpy as np
import sympy as sp

from ..forms._criticality import classify_values
from ..progress import ProgressEvent
from ..errors import HopfNotFoundError, NormalFormError, NotAHopfPointError
from ..model._kernels import compile_expressions, system_kernels
from ..equilibria._hopf_point import HopfPoint, parameter_vector, refine_hopf
from ..equilibria._search import hopf_point
from ._spec import Quantity
from ..forms._classical import normal_form
from ..continuation import ContinuationError, ContinuationSettings, continue_from_hopf

__all__ = ["CRITICALITY", "linear_part_parameters", "KernelQuantities", "ChunkJob", "run_chunk", "fold_speed"]

#: Categories of the ``criticality`` column, in the order of the sign of l1.
CRITICALITY = ("supercritical", "degenerate", "subcritical")
_CODE = {c: i for i, c in enumerate(CRITICALITY)}
#: A kernel sample whose ``|l1|`` is within this factor of the rule's threshold is decided by its
#: own normal form (:attr:`NormalForm.criticality`: exact zeros, ``l2`` at a Bautin point).
UNDECIDED_FACTOR = 1e3


# ---------------------------------------------------------------------- classification
def linear_part_parameters(system, names: Sequence[str], hopf=None, values: Mapping[str, float] | None = None,
                           probes: Sequence[Mapping[str, float]] = ()) -> tuple[str, ...]:
    """The parameters among ``names`` that enter the linear part at the Hopf equilibrium.

    When the origin is an equilibrium for all parameter values the test is exact: a parameter
    enters the linear part iff it occurs in the Jacobian at ``x = 0``.  Otherwise the residual
    ``f(x*, p')`` and the Jacobian ``A(x*, p')`` at the Hopf equilibrium ``x*`` are compared
    with their values at ``p`` for the probe values ``p'`` (the sweep's extreme samples): a
    parameter that changes either (relative 1e-12) enters the linear part.  Those need the
    engine per sample; the others are swept by the compiled normal-form kernel.

    Parameters
    ----------
    system : System
        The model.
    names : sequence of str
        Candidate parameters.
    hopf : HopfPoint, optional
        The reference Hopf point (without one and without an equilibrium at the origin, all
        names count as linear: always correct, only slower).
    values : mapping of str to float, optional
        Other parameter values.
    probes : sequence of mapping, default ()
        Parameter values to probe.

    Returns
    -------
    tuple of str
        The names that enter the linear part.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.sweep._compute import linear_part_parameters
    >>> linear_part_parameters(rig, ["k_a", "k_a3", "rho"])
    ('k_a', 'rho')
    """
    names = tuple(names)
    if not names:
        return ()
    if system.origin_is_equilibrium:
        J0 = system.jacobian.xreplace({s: 0 for s in system.states})
        free = {s.name for s in J0.free_symbols}
        return tuple(n for n in names if n in free)
    if hopf is None:
        return names  # no reference point: treat all as linear (always correct, only slower)
    k = system_kernels(system)
    x = np.asarray(hopf.equilibrium, dtype=float)
    pv0 = parameter_vector(system, {**dict(values or {}), **dict(hopf.parameter_values)})
    f0, J0 = k.f(x, pv0), k.jacobian(x, pv0)
    scale = max(1.0, float(np.abs(J0).max()))
    out = []
    for name in names:
        idx = system.parameter_names.index(name)
        trial = [pv0[idx] * 1.1 + 1.0, pv0[idx] * 0.9 - 1.0] + [float(p[name]) for p in probes if name in p]
        moved = False
        for v in trial:
            pv = pv0.copy()
            pv[idx] = v
            if (np.abs(k.f(x, pv) - f0).max() > 1e-12 * scale
                    or np.abs(k.jacobian(x, pv) - J0).max() > 1e-12 * scale):
                moved = True
                break
        if moved:
            out.append(name)
    return tuple(out)


# ---------------------------------------------------------------------- kernels
class KernelQuantities:
    """Lyapunov coefficients, criticality and ``amplitude@U`` of many samples from one normal form, vectorised.

    The normal form is computed once at ``hopf`` with ``symbolic`` kept as symbols
    (parameters of the nonlinear terms only); calling the object with arrays of those
    parameters evaluates the compiled kernels for all samples at once
    (``l_j = Re c_j / omega``, Kuznetsov's convention).

    Criticality: the one rule of :attr:`NormalForm.criticality`, applied to all samples at once
    by :func:`normalform.forms.classify_values` with the normal form's ``degeneracy_rtol``:
    ``l1`` vanishes when ``|l1| <= rtol * scale``, ``scale`` the larger of ``sum_k |l1 term_k|``
    (the terms of ``l1`` as a polynomial in the symbolic parameters) and the rule's own size of
    the terms at the reference values; otherwise its sign decides.  A sample near that
    threshold (``|l1| <= UNDECIDED_FACTOR * rtol * scale``, where an exact zero, the size of
    the terms or ``l2`` can change the verdict) gets the verdict of its own
    ``normal_form(...).criticality`` (the kernel's label stands if that fails).  The result
    holds the index into :data:`CRITICALITY`.

    Parameters
    ----------
    system : System
        The model.
    hopf : HopfPoint
        The Hopf point (independent of the symbolic parameters).
    order : int
        Normal-form order.
    symbolic : sequence of str
        Parameters of the nonlinear terms kept symbolic.
    quantities : sequence of Quantity
        The quantities (those needing the normal form are compiled).
    state : str
        State of ``amplitude@U``.

    Examples
    --------
    >>> import normalform as nf
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.sweep._compute import CRITICALITY, KernelQuantities
    >>> from normalform.sweep._spec import parse_quantities
    >>> kq = KernelQuantities(rig, nf.hopf_point(rig), 3, ["k_a2", "k_a3"],
    ...                       parse_quantities("l1,criticality"), "h")
    >>> out = kq({"k_a2": np.array([0.0, 750.0]), "k_a3": np.array([3000.0, 5000.0])}, 2)
    >>> out["l1"].round(4).tolist(), [CRITICALITY[c] for c in out["criticality"]]
    ([-0.1602, 0.424], ['supercritical', 'subcritical'])
    """

    def __init__(self, system, hopf, order: int, symbolic: Sequence[str], quantities: Sequence[Quantity],
                 state: str):
        symbolic = tuple(symbolic)
        self.nf = normal_form(system, order, symbolic=",".join(symbolic) if symbolic else None, hopf=hopf)
        self.names = tuple(s.name for s in self.nf.symbolic)
        self.quantities = tuple(q for q in quantities if q.needs_normal_form)
        self._k: dict[str, Any] = {}
        lco = None
        for q in self.quantities:
            if q.kind == "lyapunov":
                self._k[q.column] = self.nf.kernel(f"l{q.j}")
            elif q.kind == "criticality":
                self._k["_l1"] = self.nf.kernel("l1")
                terms = sp.Add.make_args(sp.expand(self.nf.lyapunov(1)))
                self._terms = compile_expressions([sp.Abs(t) for t in terms], list(self.nf.symbolic), "l1.terms")
                self._reference_scale = self.nf.lyapunov_entry(1).scale
            elif q.kind == "amplitude":
                if lco is None:
                    lco = self.nf.lco()
                self._k[q.column] = lco.kernel("amplitude", state)

    def __call__(self, values: Mapping[str, np.ndarray], n: int) -> dict[str, np.ndarray]:
        kw = {k: np.asarray(values[k], dtype=float) for k in self.names}
        out: dict[str, np.ndarray] = {}
        for q in self.quantities:
            if q.kind == "lyapunov":
                out[q.column] = np.broadcast_to(np.asarray(self._k[q.column](**kw), dtype=float), (n,)).copy()
            elif q.kind == "criticality":
                l1 = np.broadcast_to(np.asarray(self._k["_l1"](**kw), dtype=float), (n,))
                parts = self._terms(*[kw[s] for s in self.names]) if self.names else self._terms()
                scale = np.broadcast_to(np.real(parts).sum(axis=0), (n,))
                out[q.column] = self._criticality(l1, scale, kw, n)
            elif q.kind == "amplitude":
                with np.errstate(invalid="ignore"):
                    a = self._k[q.column](q.at, **kw)
                out[q.column] = np.broadcast_to(np.asarray(a, dtype=float), (n,)).copy()
        return out

    def _criticality(self, l1: np.ndarray, scale: np.ndarray, kw: Mapping[str, np.ndarray], n: int) -> np.ndarray:
        """The codes of :data:`CRITICALITY` (-1: no l1) by the one rule
        (:func:`normalform.forms.classify_values`); a sample near the rule's threshold
        (``|l1| <= UNDECIDED_FACTOR * rtol * scale``: where the size of the terms, an exact
        zero or ``l2`` can decide) gets the verdict of its own normal form.  The scale is the
        larger of the polynomial terms' size and the rule's size at the reference values
        (:meth:`NormalForm.lyapunov_entry`): a sum that cancels for every value of the swept
        parameters shows up as one tiny polynomial term, but not in the latter."""
        rtol = self.nf.degeneracy_rtol
        # the size of the terms: the terms of l1 as a polynomial in the swept parameters, or the
        # rule's own size at the reference values (terms that cancel whatever the parameters)
        scale = np.maximum(scale, self._reference_scale)
        labels = classify_values(l1, scale, rtol=rtol)
        code = np.full(n, -1, dtype=np.int8)
        for label, c in _CODE.items():
            code[labels == label] = c
        near = np.isfinite(l1) & (np.abs(l1) <= UNDECIDED_FACTOR * rtol * scale)
        for r in np.flatnonzero(near):
            values = {k: float(np.broadcast_to(v, (n,))[r]) for k, v in kw.items()}
            verdict = self._sample_verdict(values)
            if verdict is not None:
                code[r] = _CODE[verdict]
        return code

    def _sample_verdict(self, values: Mapping[str, float]) -> str | None:
        """``normal_form(...).criticality`` of one sample (None if it cannot be computed)."""
        nf = self.nf
        hp = nf.hopf
        try:
            at = dataclasses.replace(hp, parameter_values={**dict(hp.parameter_values or {}), **values})
            return normal_form(nf.system.with_defaults(**values), nf.order, hopf=at,
                               degeneracy_rtol=nf.degeneracy_rtol).criticality
        except Exception:  # the kernel's verdict stands
            return None


# ---------------------------------------------------------------------- fold of cycles
class _FoldReached(Exception):
    def __init__(self, value: float):
        super().__init__(value)
        self.value = value


def _stop_at_fold(event: ProgressEvent) -> None:
    if event.data.get("label") == "LP":
        raise _FoldReached(float(event.data["value"]))


def fold_speed(system, hopf: HopfPoint, *, window: float, lo: float, settings) -> float:
    """The parameter value of the first fold of cycles on the branch born at ``hopf``.

    One :func:`normalform.continue_from_hopf` run from the Hopf point in the parameter window
    ``(lo, U_H + window)``, which reaches over both sides of the Hopf point: a subcritical
    branch runs down to its fold (the run stops there: the point-by-point ``progress`` hook
    sees the located ``LP``); a supercritical one reaches ``U_H + window`` without a fold (NaN:
    LCOs start at the Hopf speed).  A fold found before the continuation failed still counts.

    Parameters
    ----------
    system : System
        The model.
    hopf : HopfPoint
        The Hopf point.
    window : float
        How far above the Hopf speed the branch may run.
    lo : float
        Lower end of the parameter window.
    settings : ContinuationSettings or None
        Continuation settings (``None``: defaults).

    Returns
    -------
    float
        The fold speed, or NaN for a supercritical branch.

    Raises
    ------
    ContinuationError
        The branch ended (corrector failure, step budget, or the window's lower end ``lo``
        reached by a subcritical branch) before any fold.

    Examples
    --------
    >>> import normalform as nf
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.sweep._compute import fold_speed
    >>> round(fold_speed(rig, nf.hopf_point(rig), window=0.25, lo=5.0, settings=None), 3)
    10.379
    """
    hi = hopf.value + window
    try:
        branch = continue_from_hopf(system, hopf, window=(lo, hi), settings=settings, progress=_stop_at_fold)
        failure = None
    except _FoldReached as stop:
        return stop.value
    except ContinuationError as exc:
        branch, failure = exc.branch, exc
    folds = branch.folds if branch is not None else ()
    if folds:
        return float(folds[0].value)
    if failure is None:
        if float(branch.values.min()) < hopf.value:  # subcritical, and no fold above lo
            raise ContinuationError(f"no fold of cycles between {lo:g} and the Hopf point {hopf.value:.8g}: the "
                                    f"branch of unstable cycles reached {lo:g}; lower the bracket's lower end.",
                                    branch)
        return math.nan
    raise type(failure)(f"no fold of cycles before the branch ended: {failure}", branch)


# ---------------------------------------------------------------------- engine tasks
@dataclass(frozen=True)
class ChunkJob:
    """Everything one engine task needs (picklable; the system travels as cloudpickle bytes).

    ``values[i, k]`` is swept parameter ``names[k]`` of sample ``start + i``; ``linear`` are
    the swept names that enter the linear part.
    """

    index: int
    start: int
    token: str
    system_blob: bytes = field(repr=False)
    parameter: str
    bracket: tuple[float, float] | None
    base: tuple | None  # (value, omega, equilibrium) of a known Hopf point
    names: tuple[str, ...]
    values: np.ndarray = field(repr=False)
    linear: tuple[str, ...]
    quantities: tuple[Quantity, ...]
    order: int
    state: str
    fold: Mapping[str, Any] | None  # {"window", "lo", "settings": dict}


_SYSTEMS: dict[str, Any] = {}


def register_system(token: str, system) -> None:
    """Make ``system`` known under ``token`` in this process (workers unpickle it on first use)."""
    _SYSTEMS[token] = system


def _system(job: ChunkJob):
    s = _SYSTEMS.get(job.token)
    if s is None:
        import cloudpickle

        if len(_SYSTEMS) > 8:
            _SYSTEMS.clear()
        s = _SYSTEMS[job.token] = cloudpickle.loads(job.system_blob)
    return s


def _message(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _locate_hopf(system, job: ChunkJob, values: Mapping[str, float], prev) -> HopfPoint:
    """Newton from the neighbouring sample (or the known start), else a scan of the bracket."""
    starts = [s for s in (prev, job.base and SimpleNamespace(value=job.base[0], omega=job.base[1],
                                                           equilibrium=np.asarray(job.base[2]))) if s is not None]
    last = None
    for s in starts:
        try:
            hp = refine_hopf(system, job.parameter, s.value, parameter_values=values, guess=s.equilibrium,
                             omega=s.omega)
        except NormalFormError as exc:
            last = exc
            continue
        if job.bracket is None or job.bracket[0] <= hp.value <= job.bracket[1]:
            return hp
        last = NotAHopfPointError(f"Newton from the neighbouring sample left the bracket ({hp.value:.6g}).")
    if job.bracket is None:
        raise HopfNotFoundError(
            f"Newton from the neighbouring sample did not converge ({last}); the model names no [hopf] bracket "
            "to scan: give one (bracket=(lo, hi) / --bracket LO HI).")
    return hopf_point(system, job.parameter, job.bracket, parameter_values=values)


def run_chunk(job: ChunkJob) -> dict:
    """Compute the engine quantities of one chunk of samples; returns columns, errors and where it ran."""
    t0 = time.perf_counter()
    system = _system(job)
    n = job.values.shape[0]
    cols: dict[str, np.ndarray] = {}
    for q in job.quantities:
        cols[q.column] = np.full(n, -1, dtype=np.int8) if q.kind == "criticality" else np.full(n, np.nan)
    errors = [""] * n
    lin_idx = [job.names.index(p) for p in job.linear]
    non_names = tuple(p for p in job.names if p not in job.linear)
    groups: dict[tuple, list[int]] = {}
    for i in range(n):
        groups.setdefault(tuple(float(job.values[i, k]) for k in lin_idx), []).append(i)
    nf_quantities = tuple(q for q in job.quantities if q.needs_normal_form)
    settings = ContinuationSettings(**dict(job.fold["settings"])) if job.fold else None
    prev = None
    for key, rows in groups.items():
        base_vals = dict(zip(job.linear, key))
        hps: dict[int, HopfPoint] = {}
        for r in rows:
            vals = {nm: float(job.values[r, k]) for k, nm in enumerate(job.names)}
            try:
                hp = _locate_hopf(system, job, vals, prev)
            except Exception as exc:  # a failing sample is recorded, never stops the sweep
                errors[r] = f"hopf: {_message(exc)}"
                continue
            prev = hp
            hps[r] = hp
            if "hopf" in cols:
                cols["hopf"][r] = hp.value
            if "omega" in cols:
                cols["omega"][r] = hp.omega
        ok = [r for r in rows if r in hps]
        if nf_quantities and ok:
            _normal_form_quantities(system, job, ok, hps, base_vals, non_names, nf_quantities, cols, errors)
        if job.fold:
            for r in ok:
                try:
                    cols["fold"][r] = fold_speed(system, hps[r], window=job.fold["window"], lo=job.fold["lo"],
                                                 settings=settings)
                except Exception as exc:
                    errors[r] = "; ".join(e for e in (errors[r], f"fold: {_message(exc)}") if e)
    return {"index": job.index, "start": job.start, "columns": cols, "error": errors, "meta": _where(t0)}


def _normal_form_quantities(system, job, rows, hps, base_vals, non_names, quantities, cols, errors):
    """l_j / criticality / amplitude for samples sharing their linear-part values."""
    shared = len(rows) > 1 and non_names
    try:
        if shared:  # one normal form, symbolic in the nonlinear parameters, evaluated by its kernels
            sysv = system.with_defaults(**base_vals)
            kq = KernelQuantities(sysv, hps[rows[0]], job.order, non_names, quantities, job.state)
            vals = {nm: job.values[rows, job.names.index(nm)] for nm in non_names}
            res = kq(vals, len(rows))
            for c, v in res.items():
                cols[c][rows] = v
            return
    except Exception:
        pass  # fall back to one normal form per sample (and per-sample errors)

    for r in rows:
        vals = {nm: float(job.values[r, k]) for k, nm in enumerate(job.names)}
        try:
            nf = normal_form(system.with_defaults(**vals), job.order, hopf=hps[r])
            lco = None
            for q in quantities:
                if q.kind == "lyapunov":
                    cols[q.column][r] = nf.lyapunov_value(q.j)
                elif q.kind == "criticality":
                    cols[q.column][r] = _CODE[nf.criticality]
                elif q.kind == "amplitude":
                    lco = lco or nf.lco()
                    cols[q.column][r] = float(lco.amplitude(job.state, q.at))
        except Exception as exc:
            errors[r] = "; ".join(e for e in (errors[r], f"normal form: {_message(exc)}") if e)


def _where(t0: float) -> dict:
    worker = None
    try:
        from distributed import get_worker

        worker = get_worker().address
    except (ImportError, ValueError):
        pass
    return {"pid": os.getpid(), "host": socket.gethostname(), "worker": worker, "seconds": time.perf_counter() - t0}
