"""Modal optimal control at (non-semi-simple) Hopf points, paper 000 (Wang et al., OCAM 41 (2020)).

Modules: :mod:`.jordan` (Jordan chains, modal matrices, controllability, (7)-(26)),
:mod:`.lqr` (modal Riccati equation by Potter's algorithm, (27)-(55)), :mod:`.multiple_scales`
(first-order gain correction, (58)-(84), and the zero-order solution (109)-(113)) and
:mod:`.simulate` (the nonlinear closed loop (85)).  The core takes plain numpy arrays; it never
imports models/.
"""

from ._jordan import (
    ExactModalBasis,
    JordanBlock,
    ModalBasis,
    ModalControllability,
    admissible_transform,
    jordan_chains,
    jordan_chains_exact,
    modal_controllability,
    puiseux_coefficient,
)
from ._lqr import ModalLQR, check_weights, modal_lqr, riccati_residual
from ._multiple_scales import (
    FirstOrderCorrection,
    MultipleScalesSolution,
    first_order_correction,
    multiple_scales_solution,
)
from ._simulate import (
    ClosedLoopSimulation,
    Comparison,
    FeedbackLaw,
    compare_with_prediction,
    paper_feedforward_law,
    simulate_closed_loop,
    state_feedback,
)

__all__ = [
    "ExactModalBasis",
    "JordanBlock",
    "ModalBasis",
    "ModalControllability",
    "admissible_transform",
    "jordan_chains",
    "jordan_chains_exact",
    "modal_controllability",
    "puiseux_coefficient",
    "ModalLQR",
    "check_weights",
    "modal_lqr",
    "riccati_residual",
    "FirstOrderCorrection",
    "MultipleScalesSolution",
    "first_order_correction",
    "multiple_scales_solution",
    "ClosedLoopSimulation",
    "Comparison",
    "FeedbackLaw",
    "compare_with_prediction",
    "paper_feedforward_law",
    "simulate_closed_loop",
    "state_feedback",
]
