"""System identification on the rig's measurements (paper 001, Section 5).

* :mod:`.data` -- readers/validators of the shared CSV formats (:class:`~normalform.errors.DataError`),
  with configuration/branch filters and the identification segment and zero reference from the data.
* :mod:`.freedecay` -- linear grey-box prediction-error fit from a free decay, (5.7)-(5.10), the free
  set by name (default: stiffness and damping of both degrees of freedom), and the identified
  model's Hopf point with delta-method uncertainty.
* :mod:`.lsq` -- covariances from the SVD of the column-scaled Jacobian.
* :mod:`.flutter` -- flutter speed and frequency from measured LCOs (Fig. 8); the model's flutter
  speed with a widening Hopf bracket.
* :mod:`.calibration` -- the model's flutter speed made to agree with CBC's (wind-speed
  normalisation or an aerodynamic factor), with its uncertainty.
* :mod:`.nonlinear` -- grey-box fit of ``k_a2, k_a3`` to measured LCO amplitudes, (5.12)-(5.14),
  with the normal-form amplitude or continuation as the forward model.
* :mod:`.branchfit` -- the robust continuation-based fit of any structure (order-3 band start,
  multi-start, homotopy, protected evaluations, profile likelihood) and the predicted branch
  with bands.
* :mod:`.structure` -- candidate nonlinear terms and the structure comparison (leave-one-out, AICc).
* :mod:`.pipeline` -- :func:`identify_run`, the whole chain in one call (``normalform identify run``).
* :mod:`.modelfile` -- identified model files (TOML with an ``[identification]`` table).
"""

from ._data import (FreeDecayRecord, LCOMeasurements, free_decay_record, lco_measurements,
                   load_free_decay, load_lco_measurements)
from ._freedecay import (FreeDecayFit, GreyBoxParametrisation, LinearHopfEstimate, Whiteness,
                        authors_parametrisation, fit_free_decay, free_parametrisation,
                        paper_parametrisation, simulate_free_decay, whiteness_test)
from ._flutter import FlutterEstimate, find_hopf, flutter_from_lcos
from ._nonlinear import (BranchPrediction, ContinuationForward, NonlinearFit, NormalFormForward, fit_lco_amplitudes,
                        predict_branch)
from ._calibration import CALIBRATIONS, Calibration, calibrate_flutter
from ._branchfit import (BranchFit, BranchForward, KernelForward, LCOPrediction, fit_lco_branch,
                        order3_band, predict_lco_branch)
from ._comparison import StructureComparison, compare_structures
from ._structure import CATALOGUE, DEFAULT_STRUCTURES, augment_model
from ._modelfile import Identification, read_identification, write_identified_model
from ._pipeline import IdentificationRun, identify_run

# The contract is this list.  Internal pieces stay importable from their modules: detect_segment
# (.data), LinearGreyBox and default_free_parameters (.freedecay), LCOEvaluation (.branchfit), Term,
# parse_term and nonlinear_parameters (.structure).
__all__ = [
    "FreeDecayRecord", "LCOMeasurements", "free_decay_record", "lco_measurements",
    "load_free_decay", "load_lco_measurements", "FreeDecayFit", "GreyBoxParametrisation",
    "LinearHopfEstimate", "Whiteness", "authors_parametrisation", "fit_free_decay",
    "free_parametrisation", "paper_parametrisation", "simulate_free_decay", "whiteness_test", "FlutterEstimate",
    "find_hopf", "flutter_from_lcos", "BranchPrediction", "ContinuationForward", "NonlinearFit", "NormalFormForward",
    "fit_lco_amplitudes", "predict_branch", "CALIBRATIONS", "Calibration", "calibrate_flutter", "BranchFit",
    "BranchForward", "KernelForward", "LCOPrediction", "fit_lco_branch", "order3_band",
    "predict_lco_branch", "CATALOGUE", "DEFAULT_STRUCTURES", "StructureComparison", "augment_model",
    "compare_structures", "Identification", "read_identification",
    "write_identified_model", "IdentificationRun", "identify_run",
]
