"""System identification on the rig's measurements (paper 001, Section 5).

The namespace is the contract; the modules behind it are private.

* Data: :func:`load_free_decay`, :func:`load_lco_measurements` read the CSV formats (with
  configuration/branch filters, the identification segment and zero reference from the data),
  :func:`free_decay_record`, :func:`lco_measurements` wrap arrays; :class:`FreeDecayRecord`,
  :class:`LCOMeasurements`.
* Linear model: :func:`fit_free_decay`, the grey-box prediction-error fit (5.7)-(5.10) of a free
  decay with the free set by name (:func:`free_parametrisation`, :func:`paper_parametrisation`,
  :func:`authors_parametrisation`), its covariances from the SVD of the column-scaled Jacobian and
  the identified model's Hopf point with delta-method uncertainty (:class:`FreeDecayFit`,
  :class:`GreyBoxParametrisation`, :class:`LinearHopfEstimate`, :class:`Whiteness` with
  :func:`whiteness_test`); :func:`simulate_free_decay` for synthetic records.
* Flutter: :func:`flutter_from_lcos`, the flutter speed and frequency from measured LCOs (Fig. 8),
  and :func:`calibrate_flutter`, the model's flutter speed made to agree with it (wind-speed
  normalisation or an aerodynamic factor) with its uncertainty (:class:`FlutterEstimate`,
  :class:`Calibration`).
* Nonlinear fit: :func:`fit_lco_branch`, the robust continuation-based fit of any structure
  (order-3 band start, multi-start, homotopy, profile likelihood) and :func:`predict_lco_branch`,
  the predicted branch with bands (:class:`BranchFit`, :class:`LCOPrediction`,
  :class:`BranchForward`); :func:`fit_lco_amplitudes` / :func:`predict_branch`, the (5.12)-(5.14)
  fit of ``k_a2, k_a3`` with the normal-form amplitude or continuation as the forward model
  (:class:`NonlinearFit`, :class:`BranchPrediction`, :class:`NormalFormForward`,
  :class:`ContinuationForward`).
* Structures: :func:`compare_structures` (leave-one-out, AICc) over :data:`DEFAULT_STRUCTURES`
  (:class:`StructureComparison`).
* The whole chain: :func:`identify_run` (``normalform identify run``, :class:`IdentificationRun`);
  identified model files (TOML with an ``[identification]`` table): :func:`write_identified_model`,
  :func:`read_identification` (:class:`Identification`).

Long fits take ``progress=`` (:mod:`normalform.progress`: ``True`` prints, a callable receives one
:class:`~normalform.progress.ProgressEvent` per step).
"""

from ._data import (FreeDecayRecord, LCOMeasurements, free_decay_record, lco_measurements,
                    load_free_decay, load_lco_measurements)
from ._freedecay import (FreeDecayFit, GreyBoxParametrisation, LinearHopfEstimate, Whiteness,
                         authors_parametrisation, fit_free_decay, free_parametrisation,
                         paper_parametrisation, simulate_free_decay, whiteness_test)
from ._flutter import FlutterEstimate, flutter_from_lcos
from ._nonlinear import (BranchPrediction, ContinuationForward, NonlinearFit, NormalFormForward, fit_lco_amplitudes,
                         predict_branch)
from ._calibration import Calibration, calibrate_flutter
from ._branchfit import BranchFit, BranchForward, KernelForward, LCOPrediction, fit_lco_branch, predict_lco_branch
from ._comparison import StructureComparison, compare_structures
from ._structure import DEFAULT_STRUCTURES
from ._modelfile import Identification, read_identification, write_identified_model
from ._pipeline import IdentificationRun, identify_run

# The contract is this list: what a user calls and the results they get back.  Internal pieces stay
# importable from their private modules: detect_segment (._data); LinearGreyBox, default_free_parameters
# (._freedecay); find_hopf (._flutter); CALIBRATIONS, joint_calibration (._calibration);
# LCOEvaluation, Order3Band, order3_band (._branchfit); Term, CATALOGUE, parse_term,
# nonlinear_parameters, augment_model (._structure); scaled_gauss_newton (._lsq).
__all__ = [
    "FreeDecayRecord", "LCOMeasurements", "free_decay_record", "lco_measurements", "load_free_decay",
    "load_lco_measurements",
    "FreeDecayFit", "GreyBoxParametrisation", "LinearHopfEstimate", "Whiteness", "authors_parametrisation",
    "fit_free_decay", "free_parametrisation", "paper_parametrisation", "simulate_free_decay", "whiteness_test",
    "FlutterEstimate", "flutter_from_lcos", "Calibration", "calibrate_flutter",
    "BranchFit", "BranchForward", "KernelForward", "LCOPrediction", "fit_lco_branch", "predict_lco_branch",
    "BranchPrediction", "ContinuationForward", "NonlinearFit", "NormalFormForward", "fit_lco_amplitudes",
    "predict_branch",
    "DEFAULT_STRUCTURES", "StructureComparison", "compare_structures",
    "Identification", "read_identification", "write_identified_model",
    "IdentificationRun", "identify_run",
]
