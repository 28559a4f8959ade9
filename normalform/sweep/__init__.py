"""Parameter sweeps and flutter-margin uncertainty on Dask (``normalform sweep``).

* :func:`sweep` -- Hopf speed and frequency, Lyapunov coefficients, criticality, fold-of-cycles
  speed and LCO amplitude over a grid (``over``), a sample file (``samples``) or draws from an
  identification's covariance (``distribution``); returns a pandas DataFrame (one row per
  sample, an ``error`` column) and writes chunks to Parquet/CSV as they finish (``resume``).
* :func:`margin_distribution` -- the flutter margin's quantiles, the probability of
  subcriticality and the fold speed exceeded with 95 % probability, sampled and by the
  delta method, from an identified model file (:func:`read_identified_model`).
* :func:`criticality_map`, :func:`flutter_boundary_map`, :func:`margin_histogram` -- figures.

Each quantity is computed the cheapest correct way: compiled normal-form
kernels vectorised over all samples for parameters of the nonlinear terms; the engine per
sample (Newton from the neighbouring sample's Hopf point, then the normal form) for
parameters of the linear part; one continuation per sample for the fold.  Engine work runs
on a local Dask cluster by default or on ``scheduler="tcp://HOST:PORT"``.

``progress=`` follows :mod:`normalform.progress` (``True`` a tqdm bar, ``None`` the bar on a
terminal only, a callable one :class:`~normalform.progress.ProgressEvent` per finished chunk).
The namespace is the contract; the modules behind it are private.

Needs the ``sweep`` extra: ``pip install 'normalform[sweep]'`` (dask, distributed, pyarrow,
pandas, tqdm, bokeh for the dashboard).
"""

from .. import _lazy_namespace

#: public name -> defining (private) module; imported on first use, so that ``normalform.sweep._spec``
#: (the command line's help text) does not import the engine
_PUBLIC = {
    **dict.fromkeys(["criticality_map", "flutter_boundary_map", "margin_histogram"], f"{__name__}._plots"),
    "sweep": f"{__name__}._run",
    "read_sweep": f"{__name__}._store",
    **dict.fromkeys(["IdentifiedModel", "read_identified_model"], f"{__name__}._identified"),
    **dict.fromkeys(["MarginDistribution", "margin_distribution"], f"{__name__}._uncertainty"),
}

# The contract: what a user calls and the results they get back.  The engine's pieces (CRITICALITY, the
# categories of the criticality column, KernelQuantities, linear_part_parameters, fold_speed in ._compute;
# SampleSet, Quantity, Axis, parse_over, parse_quantities in ._spec; executor, LazyExecutor in ._run;
# SweepStore in ._store; grid_of in ._plots) are internal.
__all__ = [
    "sweep", "read_sweep", "margin_distribution", "MarginDistribution", "IdentifiedModel", "read_identified_model",
    "criticality_map", "flutter_boundary_map", "margin_histogram",
]

__getattr__, __dir__ = _lazy_namespace(__name__, _PUBLIC)
