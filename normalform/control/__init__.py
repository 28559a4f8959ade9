"""Modal optimal control at (non-semi-simple) Hopf points, paper 000 (Wang et al., OCAM 41 (2020)).

The steps of the design, one private module each: Jordan chains, modal matrices and
controllability, (7)-(26) (:func:`jordan_chains`, :func:`jordan_chains_exact`,
:func:`modal_controllability`, :func:`puiseux_coefficient`); the modal Riccati equation by
Potter's algorithm, (27)-(55) (:func:`modal_lqr`); the first-order gain correction, (58)-(84), and
the zero-order solution (109)-(113) (:func:`first_order_correction`,
:func:`multiple_scales_solution`); the nonlinear closed loop (85) (:func:`simulate_closed_loop`,
:func:`compare_with_prediction`).  The core takes plain numpy arrays; it never imports models/.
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
from ._lqr import ModalLQR, modal_lqr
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
    "modal_lqr",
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
