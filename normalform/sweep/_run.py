"""Running a sweep: planning, the Dask executor, chunked output and resume.

:func:`sweep` validates every input before any work starts (:mod:`._spec`, :mod:`._store`),
computes the kernel quantities of all samples in one vectorised call, sends the engine work
(per-sample Hopf points and normal forms when the linear part changes, fold speeds always)
to Dask in chunks, and writes each chunk as soon as it finishes.

Executors: ``scheduler=None`` starts a local ``distributed.LocalCluster`` (worker processes,
one thread each, ``workers`` of them, default one per core); ``"tcp://HOST:PORT"`` connects
to a running cluster; a ``distributed.Client`` is used as it is; ``"synchronous"`` runs
everything in this process.  A sweep whose quantities all come from one compiled kernel
needs no cluster: it runs in this process whatever the scheduler (the vectorised call takes
less time than starting workers).  Dask re-runs the tasks of a worker that dies.
"""

from __future__ import annotations

import hashlib
import math
import os
import sys
import time
import weakref
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import (ClusterError, HopfNotFoundError, MissingDependencyError, NormalFormError,
                      OptionError, OutputPathError)
from ._compute import CRITICALITY, ChunkJob, KernelQuantities, linear_part_parameters, register_system, run_chunk
from ._spec import (Interface, SampleSet, digest, file_samples, grid_samples, model_identity, parse_over,
                   parse_quantities, parse_scheduler, check_parameters)
from ._store import FORMATS, SweepStore
from ._identified import IdentifiedModel, load_sweep_model, read_identified_model
from .. import __version__
from ..continuation import ContinuationSettings
from ..convention import CONVENTION
from ..equilibria._hopf_point import _resolve_parameter
from ..equilibria._search import hopf_point
from ._store import MANIFEST, finish_frame
from ..progress import Progress, progress_reporter, report_progress

__all__ = ["sweep", "finish_frame", "Executor", "executor", "LazyExecutor", "DEFAULT_QUANTITIES"]

DEFAULT_QUANTITIES = "hopf,omega,l1,criticality"

# per System: reference Hopf points and compiled kernel sets, reused by later sweeps of the same model
_CACHE: "weakref.WeakKeyDictionary[Any, dict]" = weakref.WeakKeyDictionary()
EXTRA_HINT = "install the sweep extra: pip install 'normalform[sweep]'"


def require(*modules: str) -> None:
    """Import-check optional dependencies; :class:`MissingDependencyError` names the extra to install."""
    import importlib.util

    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise MissingDependencyError(f"sweeps need {', '.join(missing)}; {EXTRA_HINT}.")


# ---------------------------------------------------------------------- executors
@dataclass
class Executor:
    """Where engine tasks run: ``client`` (distributed) or ``None`` (this process)."""

    client: Any = None
    kind: str = "in-process"
    dashboard: str | None = None
    workers: int = 1


@contextmanager
def executor(scheduler: Any = None, workers: int | None = None, *, ui: Interface = Interface()):
    """A context yielding an :class:`Executor`; a local cluster it started is shut down on exit.

    Parameters
    ----------
    scheduler : None or str or distributed.Client, default None
        ``None`` (a local ``distributed.LocalCluster`` of ``workers`` processes, default one per
        core), ``"synchronous"`` (this process), ``"tcp://HOST:PORT"`` (a running cluster) or a
        ``distributed.Client`` (used as it is).
    workers : int, optional
        Size of a local cluster.
    ui : Interface, default Interface("python")
        How the caller names options, for messages (``"cli"``: ``--scheduler``).

    Yields
    ------
    Executor
        ``client`` (``None`` for this process), ``kind``, ``dashboard`` link and ``workers``.

    Raises
    ------
    OptionError
        A scheduler that is none of the above.
    MissingDependencyError
        dask or distributed are not installed (the ``sweep`` extra).
    ClusterError
        The scheduler cannot be reached.

    Examples
    --------
    >>> from normalform.sweep._run import executor
    >>> with executor("synchronous") as ex:
    ...     ex.kind, ex.client
    ('in-process', None)
    """
    scheduler = parse_scheduler(scheduler, ui)
    if scheduler == "synchronous":
        yield Executor()
        return
    require("dask", "distributed")
    import logging

    from distributed import Client, LocalCluster

    if scheduler is None or scheduler == "local":
        n = int(workers or os.cpu_count() or 1)
        try:
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                                   silence_logs=logging.ERROR)
        except Exception as exc:  # port, fork or resource failures of the cluster start-up
            raise ClusterError(f"could not start a local Dask cluster of {n} workers: {exc}") from exc
        client = Client(cluster)
        try:
            yield Executor(client, "local cluster", client.dashboard_link, n)
        finally:
            client.close()
            cluster.close()
        return
    if isinstance(scheduler, str):
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise ClusterError(
                f"cannot reach the Dask scheduler at {scheduler} ({exc}). Start one with `dask scheduler` and "
                f"workers with `dask worker {scheduler}`, or omit {ui.opt('scheduler')} for a local cluster."
            ) from None
        try:
            yield Executor(client, f"cluster at {scheduler}", client.dashboard_link,
                           len(client.scheduler_info().get("workers", {})))
        finally:
            client.close()
        return
    yield Executor(scheduler, "given client", getattr(scheduler, "dashboard_link", None),
                   len(scheduler.scheduler_info().get("workers", {})))


class LazyExecutor:
    """An :func:`executor` started on first use and shared by several sweeps (closed on exit)."""

    def __init__(self, scheduler: Any = None, workers: int | None = None, ui: Interface = Interface()):
        self.scheduler, self.workers, self.ui = parse_scheduler(scheduler, ui), workers, ui
        self._cm = None
        self._ex = None

    def get(self) -> Executor:
        if self._ex is None:
            self._cm = executor(self.scheduler, self.workers, ui=self.ui)
            self._ex = self._cm.__enter__()
        return self._ex

    def __enter__(self) -> "LazyExecutor":
        return self

    def __exit__(self, *exc) -> None:
        if self._cm is not None:
            self._cm.__exit__(*exc)
            self._cm = self._ex = None


# ---------------------------------------------------------------------- frames


def _chunk_frame(samples: SampleSet, start: int, stop: int, columns: Sequence[str], data: Mapping[str, np.ndarray],
                 errors: Sequence[str]):
    import pandas as pd

    out = {"sample": np.arange(start, stop, dtype=np.int64)}
    for k, name in enumerate(samples.names):
        out[name] = samples.values[start:stop, k]
    for c in columns:
        v = data[c]
        if c == "criticality":
            v = pd.Categorical.from_codes(np.asarray(v, dtype=np.int8), categories=CRITICALITY)
        out[c] = v
    out["error"] = np.asarray(errors, dtype=object)
    return pd.DataFrame(out)


# ---------------------------------------------------------------------- the sweep
def _resolve_samples(system, over, samples, distribution, n, seed, ui):
    given = [x is not None for x in (over, samples, distribution)]
    if sum(given) != 1:
        raise OptionError(f"give exactly one of {ui.opt('over')}, {ui.opt('samples')} or {ui.opt('distribution')}.")
    dist = None
    if over is not None:
        axes = parse_over(over, ui)
        if not axes:
            raise OptionError(f"{ui.opt('over')}: name at least one parameter range NAME=LO:HI:N.")
        s = grid_samples(axes)
    elif samples is not None:
        if isinstance(samples, (str, Path)):
            s = file_samples(samples, ui)
        else:
            import pandas as pd

            df = pd.DataFrame(samples)
            if df.shape[0] == 0:
                raise OptionError(f"{ui.opt('samples')}: no samples given.")
            vals = df.to_numpy(dtype=float)
            if not np.all(np.isfinite(vals)):
                raise OptionError(f"{ui.opt('samples')}: every value must be finite.")
            s = SampleSet("table", tuple(map(str, df.columns)), vals,
                          {"kind": "table", "sha256": digest(vals.tolist())})
    else:
        dist = distribution if isinstance(distribution, IdentifiedModel) else read_identified_model(distribution)
        if n is None or not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
            raise OptionError(f"{ui.opt('distribution')} needs the number of samples {ui.opt('n')} (an integer >= 1).")
        seed = 0 if seed is None else seed
        if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
            raise OptionError(f"{ui.opt('seed')} must be a non-negative integer, got {seed!r}.")
        draws = dist.sample(int(n), int(seed))
        s = SampleSet("distribution", dist.parameters, draws,
                      {"kind": "distribution", "path": dist.path, "sha256": dist.sha256, "n": int(n),
                       "seed": int(seed), "draws_sha256": hashlib.sha256(draws.tobytes()).hexdigest()})
    if n is not None and distribution is None:
        raise OptionError(f"{ui.opt('n')} and {ui.opt('seed')} apply to {ui.opt('distribution')} only.")
    return s, dist


def sweep(
    model: Any,
    over: Any = None,
    *,
    samples: Any = None,
    distribution: Any = None,
    n: int | None = None,
    seed: int | None = None,
    quantities: str | Sequence[str] = DEFAULT_QUANTITIES,
    order: int | None = None,
    state: str | None = None,
    parameter: str | None = None,
    bracket: Sequence[float] | None = None,
    scheduler: Any = None,
    workers: int | None = None,
    output: str | Path | None = None,
    resume: bool = False,
    format: str = "parquet",
    chunk_size: int | None = None,
    vectorise: bool = True,
    continuation: Mapping[str, Any] | None = None,
    fold_window: float | None = None,
    progress: Progress = None,
    on_chunk: Callable[[dict], None] | None = None,
    _ui: Interface = Interface("python"),
):
    """Compute Hopf, normal-form and fold quantities over many parameter samples (on Dask).

    For every sample: the Hopf (flutter) speed and frequency, the Lyapunov coefficients
    ``l_j = Re c_j / omega`` of the Hopf normal form (Kuznetsov's convention,
    ``normalform.CONVENTION``), the criticality, the fold-of-cycles speed and the LCO amplitude,
    each the cheapest correct way: one compiled normal-form kernel vectorised over all samples
    for parameters of the nonlinear terms, the engine per sample (Newton from the neighbouring
    sample's Hopf point) for parameters of the linear part, one continuation per sample for the
    fold.

    Parameters
    ----------
    model : str or Path or System
        Model file path or System (an identified model file works too).
    over : sequence of str or mapping, optional
        Grid axes, ``"NAME=LO:HI:N"`` strings or ``{name: (lo, hi, n)}`` (Cartesian product, the
        first axis varying slowest).
    samples : str or Path or DataFrame or mapping, optional
        CSV/Parquet path, DataFrame or mapping of columns (one row per sample).
    distribution : str or Path or IdentifiedModel, optional
        An identified model file (:func:`read_identified_model`) whose parameters are drawn.
    n : int, optional
        Number of normal draws from ``distribution``.
    seed : int, optional
        Seed of the draws (default 0).
    quantities : str or sequence of str, default "hopf,omega,l1,criticality"
        Any subset of ``"hopf,omega,l1,l2,criticality,fold,amplitude@U"``, or a list.
    order : int, optional
        Normal-form order (default: the smallest the quantities need: 3, or 5 for l2).
    state : str, optional
        The state whose LCO amplitude ``amplitude@U`` reports (default: the first state).
    parameter : str, optional
        The bifurcation parameter (default the model's ``[hopf]`` table).
    bracket : sequence of two floats, optional
        The bracket scanned for a Hopf point (default the model's).
    scheduler : None or str or distributed.Client, default None
        See :func:`executor`.
    workers : int, optional
        Size of a local cluster (only).
    output : str or Path, optional
        Directory into which each chunk is written as it finishes.
    resume : bool, default False
        Keep the chunks already in ``output`` and compute only the missing ones.
    format : {"parquet", "csv"}, default "parquet"
        Chunk format (Parquet keeps the inputs and toolkit version in its metadata).
    chunk_size : int, optional
        Samples per chunk (one Dask task and one output file per chunk).
    vectorise : bool, default True
        ``False`` sends every sample through the engine even when kernels would do (for
        cross-checks and benchmarks).
    continuation : mapping, optional
        :class:`normalform.ContinuationSettings` fields for the fold continuation.
    fold_window : float, optional
        The fold run continues until ``hopf + fold_window`` (default 2 % of the Hopf speed); the
        branch is confined to ``(bracket lo, hopf + 2 fold_window)``.
    progress : bool or callable, optional
        ``True``: a tqdm bar on stderr; ``None`` (default): the bar only when stderr is a
        terminal; ``False``: silent.  The Dask dashboard link is printed with the bar when a
        cluster is used.  A callable receives one :class:`~normalform.progress.ProgressEvent`
        per finished chunk instead of the bar (task ``"sweep"``, ``done`` samples finished of
        ``total``, resumed chunks included; ``data``: ``stage`` ``"chunk"`` or ``"failed"`` (or one
        ``"resumed"`` event when every chunk was already written),
        ``chunk`` index, ``rows`` ``(start, stop)``, ``failures`` samples with an error,
        ``path``, ``worker``, ``dashboard``).
    on_chunk : callable, optional
        Called with a dict (index, rows, path, worker, ...) after each chunk is written.
    _ui : Interface, default Interface("python")
        Internal: how the caller names options (the CLI passes ``Interface("cli")``).

    Returns
    -------
    pandas.DataFrame
        One row per sample (index ``sample``): the swept parameters, the quantities and
        ``error`` (empty when the sample succeeded; failed samples keep NaN values and their
        error).  ``attrs["normalform"]`` holds the inputs, version, executor, dashboard link,
        chunk counts (``computed``, ``skipped``) and timings.

    Raises
    ------
    OptionError, ParameterError, DataError, OutputPathError, ModelFileError
        Bad inputs, detected before any work starts.
    MissingDependencyError
        The ``sweep`` extra is not installed.
    ClusterError
        The scheduler cannot be reached.

    See Also
    --------
    read_sweep : read an output directory back.
    margin_distribution : the flutter margin from an identification's covariance.
    criticality_map, flutter_boundary_map : figures of a grid sweep.

    Examples
    --------
    A grid over the nonlinear stiffness runs from one compiled kernel, in this process:

    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.sweep import sweep
    >>> df = sweep(rig, ["k_a2=0:1500:4", "k_a3=0:6000:3"], quantities="l1,criticality")
    >>> df.shape
    (12, 5)
    >>> df.loc[0, "criticality"], df.loc[1, "criticality"], round(float(df.loc[1, "l1"]), 4)
    ('degenerate', 'supercritical', -0.1602)

    A parameter of the linear part needs the engine per sample (here in this process):

    >>> df = sweep(rig, {"k_a": (50, 60, 3)}, quantities="hopf,omega", scheduler="synchronous")
    >>> df["hopf"].round(3).tolist()
    [11.352, 12.621, 13.96]
    """
    t_start = time.perf_counter()
    ui = _ui
    require("pandas")

    if format not in FORMATS:
        raise OptionError(f"{ui.opt('format')} must be one of {', '.join(FORMATS)}, got {format!r}.")
    # a callable gets ProgressEvents (no bar); True/False/None drive the tqdm bar
    report = None if progress is None or isinstance(progress, bool) else progress_reporter(progress)
    if format == "parquet" and output is not None:
        require("pyarrow")
    system = load_sweep_model(model)
    parameter = _resolve_parameter(system, parameter)
    qs = parse_quantities(quantities, ui)
    need = max((q.min_order for q in qs if q.needs_normal_form), default=3)
    if order is None:
        order = need
    elif not isinstance(order, (int, np.integer)) or isinstance(order, bool) or order < 3:
        raise OptionError(f"{ui.opt('order')} must be an integer >= 3, got {order!r}.")
    elif order < need:
        bad = [q.column for q in qs if q.min_order > order]
        raise OptionError(f"{', '.join(bad)} need{'s' if len(bad) == 1 else ''} {ui.opt('order')} {need} or more "
                          f"(got {order}).")
    state = state or system.state_names[0]
    if state not in system.state_names:
        raise OptionError(f"{ui.opt('state')} {state!r} is not a state of {system.name!r}; states are "
                          f"{list(system.state_names)}.")
    if bracket is None and system.hopf is not None and system.hopf.bracket is not None:
        bracket = system.hopf.bracket
    if bracket is not None:
        try:
            lo, hi = (float(b) for b in bracket)
        except (TypeError, ValueError):
            raise OptionError(f"{ui.opt('bracket')} expects two numbers LO HI, got {bracket!r}.") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise OptionError(f"{ui.opt('bracket')} must satisfy LO < HI (finite), got {bracket!r}.")
        bracket = (lo, hi)
    samples_set, dist = _resolve_samples(system, over, samples, distribution, n, seed, ui)
    check_parameters(system, samples_set.names, parameter,
                     ui, ui.opt("distribution") if dist else ui.opt("samples" if over is None else "over"))
    sched = parse_scheduler(scheduler, ui)
    if workers is not None:
        if not isinstance(workers, (int, np.integer)) or isinstance(workers, bool) or workers < 1:
            raise OptionError(f"{ui.opt('workers')} must be an integer >= 1, got {workers!r}.")
        if sched is not None and sched != "local" and not isinstance(sched, LazyExecutor):
            raise OptionError(f"{ui.opt('workers')} sizes the local cluster; an existing cluster has its own "
                              f"workers (start more with `dask worker`), so drop {ui.opt('workers')} or "
                              f"{ui.opt('scheduler')}.")
    if chunk_size is not None and (not isinstance(chunk_size, (int, np.integer)) or isinstance(chunk_size, bool)
                                   or chunk_size < 1):
        raise OptionError(f"{ui.opt('chunk_size')} must be an integer >= 1, got {chunk_size!r}.")
    if resume and output is None:
        raise OptionError(f"{ui.opt('resume')} continues a sweep written to {ui.opt('output')} DIR; give the "
                          "directory.")
    want_fold = any(q.kind == "fold" for q in qs)
    cont = dict(continuation or {})
    if want_fold:
        bad = [k for k in cont if k not in ContinuationSettings.__dataclass_fields__]
        if bad:
            raise OptionError(f"unknown continuation setting(s) {bad}; settings are "
                              f"{list(ContinuationSettings.__dataclass_fields__)}.")
        ContinuationSettings(**cont)  # validates (ModelError)
    if fold_window is not None and not (isinstance(fold_window, (int, float)) and fold_window > 0):
        raise OptionError(f"{ui.opt('fold_window')} must be a positive number, got {fold_window!r}.")
    if output is not None:
        _check_output_dir(Path(output), ui)

    # ---- the Hopf point at the reference values (the start of every Newton run)
    ref_values = dict(zip(dist.parameters, map(float, dist.values))) if dist is not None else {}
    cache = _CACHE.setdefault(system, {})
    ref_key = ("hopf", parameter, bracket, tuple(sorted(ref_values.items())))
    if ref_key in cache:
        hp0 = cache[ref_key]
    else:
        try:
            hp0 = hopf_point(system, parameter, bracket, parameter_values=ref_values or None)
            if hp0.kind != "simple":
                hp0 = None
        except NormalFormError:
            hp0 = None
        cache[ref_key] = hp0
    names = samples_set.names
    probes = [dict(zip(names, samples_set.values[i])) for i in {0, samples_set.n - 1}]
    linear = linear_part_parameters(system, names, hp0, ref_values, probes) if vectorise else names
    if not linear and hp0 is None:
        raise HopfNotFoundError(
            f"no simple Hopf point of {system.name!r} in {parameter} at the reference values"
            f"{' in ' + str(bracket) if bracket else ''}; the swept parameters {list(names)} do not change the "
            f"linear part, so no sample has one. Check {ui.opt('bracket')} or the model defaults.")
    kernel_qs = tuple(q for q in qs if not linear and q.kind != "fold")
    engine_qs = tuple(q for q in qs if linear or q.kind == "fold")
    n_total = samples_set.n
    if chunk_size is None and resume:  # keep the chunking of the run being resumed
        chunk_size = _previous_chunk_size(Path(output))
    if chunk_size is None:
        chunk_size = _default_chunk_size(samples_set, linear, engine_qs, want_fold)
    n_chunks = math.ceil(n_total / chunk_size)
    window = float(fold_window) if fold_window is not None else (
        max(0.02 * abs(hp0.value), 1e-3) if hp0 is not None else 0.5)
    fold_lo = bracket[0] if bracket is not None else (
        hp0.value - max(abs(hp0.value), 1.0) if hp0 is not None else -math.inf)
    columns = [q.column for q in qs]
    inputs = {
        "model": model_identity(system, model), "parameter": parameter, "bracket": bracket,
        "samples": dict(samples_set.spec), "parameters": list(names), "quantities": columns, "order": int(order),
        "state": state, "chunk_size": int(chunk_size), "vectorise": bool(vectorise),
        "continuation": cont if want_fold else None, "fold_window": window if want_fold else None,
    }
    # the plan is what the results depend on: contents, not file locations
    plan = digest({**inputs, "model": inputs["model"]["sha256"],
                   "samples": {k: v for k, v in inputs["samples"].items() if k != "path"}})
    manifest = {"toolkit": "normalform", "version": __version__, "convention": CONVENTION, "plan": plan,
                "inputs": inputs, "chunks": n_chunks, "n_samples": n_total, "format": format,
                "columns": ["sample", *names, *columns, "error"],
                "linear_part_parameters": list(linear), "kernel_quantities": [q.column for q in kernel_qs]}
    store = SweepStore(output, format, manifest, resume=resume, ui=ui) if output is not None else None
    finished = store.finished() if (store is not None and resume) else set()

    # ---- kernel quantities: every sample at once
    t_kernel = time.perf_counter()
    kernel_cols: dict[str, np.ndarray] = {}
    if kernel_qs:
        if hp0 is None:  # pragma: no cover - excluded above
            raise HopfNotFoundError("no Hopf point at the reference values.")
        for q in kernel_qs:
            if q.kind == "hopf":
                kernel_cols["hopf"] = np.full(n_total, hp0.value)
            elif q.kind == "omega":
                kernel_cols["omega"] = np.full(n_total, hp0.omega)
        nfq = [q for q in kernel_qs if q.needs_normal_form]
        if nfq:
            kq_key = ("kernels", ref_key, int(order), names, tuple(nfq), state)
            kq = cache.get(kq_key)
            if kq is None:
                ref_sys = system.with_defaults(**ref_values) if ref_values else system
                kq = cache[kq_key] = KernelQuantities(ref_sys, hp0, int(order), names, nfq, state)
            kernel_cols.update(kq({nm: samples_set.column(nm) for nm in names}, n_total))
    t_kernel = time.perf_counter() - t_kernel

    # ---- engine jobs
    import cloudpickle

    blob = cloudpickle.dumps(system)
    token = digest(inputs["model"]["sha256"]) + "-" + str(len(blob))
    register_system(token, system)
    base = (hp0.value, hp0.omega, tuple(map(float, hp0.equilibrium))) if hp0 is not None else None
    fold = ({"window": window, "lo": fold_lo, "settings": cont} if want_fold else None)
    todo = [i for i in range(n_chunks) if i not in finished]

    def job(i):
        a, b = i * chunk_size, min(n_total, (i + 1) * chunk_size)
        return ChunkJob(index=i, start=a, token=token, system_blob=blob, parameter=parameter, bracket=bracket,
                        base=base, names=names, values=samples_set.values[a:b], linear=linear,
                        quantities=engine_qs, order=int(order), state=state, fold=fold)

    frames: dict[int, Any] = {}
    failed: dict[int, str] = {}
    where: dict[int, dict] = {}
    rows_done = [sum(_rows(i, chunk_size, n_total) for i in finished)]
    bar = _progress_bar(False if report is not None else progress, n_total, rows_done[0])

    def tick(i, failures, stage="chunk", path=None, meta=None):
        a, b = i * chunk_size, min(n_total, (i + 1) * chunk_size)
        failures = b - a if failures is None else failures
        rows_done[0] += b - a
        bar.update(b - a)
        if report is not None:
            report_progress(report, "sweep", rows_done[0], n_total,
                            f"sweep: chunk {i} {'done' if stage == 'chunk' else 'failed'} (samples {a}-{b - 1}), "
                            f"{rows_done[0]}/{n_total} samples, {failures} failed here", stage=stage, chunk=i,
                            rows=(a, b), failures=failures, path=None if path is None else str(path),
                            worker=(meta or {}).get("worker"), dashboard=ex_info["dashboard"])

    def emit(i, result):
        a, b = i * chunk_size, min(n_total, (i + 1) * chunk_size)
        data = {c: v[a:b] for c, v in kernel_cols.items()}
        errors = [""] * (b - a)
        meta = {"pid": os.getpid(), "worker": None, "seconds": 0.0}
        if result is not None:
            data.update(result["columns"])
            errors = result["error"]
            meta = result["meta"]
        df = _chunk_frame(samples_set, a, b, columns, data, errors)
        path = None
        if store is not None:
            path = store.write(i, df, {"chunk": i, "rows": [a, b], "computed_by": meta})
        frames[i] = df
        where[i] = meta
        tick(i, sum(1 for e in errors if e), path=path, meta=meta)
        if on_chunk is not None:
            on_chunk({"index": i, "rows": (a, b), "path": path, **meta})

    ex_info = {"kind": "in-process", "dashboard": None}

    def dispatch(ex):
        ex_info.update(kind=ex.kind, dashboard=ex.dashboard)
        if ex.client is None:
            for i in todo:
                emit(i, run_chunk(job(i)))
            return
        if ex.dashboard and (bar.disable is False or (progress is None and sys.stderr.isatty())):
            bar.write(f"Dask dashboard: {ex.dashboard}", file=sys.stderr)
        _run_distributed(ex.client, todo, job, emit, failed, plan, tick)

    if report is not None and not todo:  # resumed with every chunk on disk: one event says so
        report_progress(report, "sweep", rows_done[0], n_total,
                        f"sweep: all {n_chunks} chunks were already written; nothing to compute", stage="resumed",
                        chunk=None, rows=(0, n_total), failures=0, path=None, worker=None, dashboard=None)
    try:
        if engine_qs and todo:
            if isinstance(sched, LazyExecutor):
                dispatch(sched.get())
            else:
                with executor(sched, workers, ui=ui) as ex:
                    dispatch(ex)
        else:
            for i in todo:
                emit(i, None)
    finally:
        bar.close()

    # ---- assemble
    import pandas as pd

    for i in finished:
        frames[i] = store.read(i)
    for i, msg in failed.items():
        a, b = i * chunk_size, min(n_total, (i + 1) * chunk_size)
        data = {c: (np.full(b - a, -1, np.int8) if c == "criticality" else np.full(b - a, np.nan)) for c in columns}
        data.update({c: v[a:b] for c, v in kernel_cols.items()})
        frames[i] = _chunk_frame(samples_set, a, b, columns, data, [f"task failed: {msg}"] * (b - a))
    df = pd.concat([frames[i] for i in sorted(frames)], ignore_index=True) if frames else pd.DataFrame()
    df = finish_frame(df)
    df.attrs["normalform"] = {
        **manifest, "executor": ex_info["kind"], "dashboard": ex_info["dashboard"],
        "chunks_computed": len(todo) - len(failed), "chunks_skipped": len(finished), "chunks_failed": sorted(failed),
        "computed_by": {int(i): m for i, m in where.items()},
        "seconds": {"total": time.perf_counter() - t_start, "kernels": t_kernel},
        "output": str(output) if output is not None else None,
        "hopf_reference": None if hp0 is None else {"value": hp0.value, "omega": hp0.omega},
    }
    return df


def _default_chunk_size(samples: SampleSet, linear, engine_qs, want_fold: bool) -> int:
    """Kernel-only: 10^5 rows per file.  Engine: about 16 chunks (whatever the machine, so that a
    sweep can be resumed elsewhere), at most 8 samples with folds (continuations balance better in
    small tasks) or 256 without; without folds a grid chunk holds whole runs of samples that share
    their linear-part values (one normal form each)."""
    n = samples.n
    if not engine_qs:
        return 100_000
    target = max(1, math.ceil(n / 16))
    if want_fold:
        return min(8, target)
    target = min(256, target)
    if samples.kind == "grid" and linear:
        last = max(samples.names.index(p) for p in linear)
        run = int(np.prod(samples.shape[last + 1:], dtype=np.int64)) if last + 1 < len(samples.shape) else 1
        return run * max(1, round(target / run))
    return target


def _previous_chunk_size(directory: Path) -> int | None:
    import json


    try:
        return int(json.loads((directory / MANIFEST).read_text())["inputs"]["chunk_size"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _rows(i, chunk_size, n_total):
    return min(n_total, (i + 1) * chunk_size) - i * chunk_size


def _progress_bar(progress, total, initial):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is part of the sweep extra
        progress = False

        class _Null:
            disable = True

            def update(self, *_):
                pass

            def close(self):
                pass

            def write(self, *a, **k):
                pass

        return _Null()
    disable = None if progress is None else (not progress)
    return tqdm(total=total, initial=initial, unit="sample", desc="sweep", disable=disable, file=sys.stderr,
                dynamic_ncols=True)


def _run_distributed(client, todo, job, emit, failed, plan, tick):
    from distributed import as_completed

    futures = {}
    for i in todo:
        f = client.submit(run_chunk, job(i), key=f"normalform-chunk-{plan[:12]}-{i}", pure=False)
        futures[f] = i
    for f in as_completed(list(futures)):
        i = futures[f]
        try:
            result = f.result()
        except Exception as exc:  # the task itself failed (e.g. KilledWorker): its samples keep the error
            failed[i] = " ".join(f"{type(exc).__name__}: {exc}".split())
            tick(i, None, stage="failed")  # every sample of the chunk keeps the error
            continue
        emit(i, result)


def _check_output_dir(path: Path, ui: Interface) -> None:
    """Create the output directory and probe that a file can be written there (before any work)."""
    import tempfile

    out = ui.opt("output")
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"{out} {str(path)!r} is a file; give a directory for the chunk files.")
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".probe-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputPathError(f"{out} {str(path)!r} cannot be written ({exc.strerror or exc}); choose a directory "
                          "you can write to.") from None
