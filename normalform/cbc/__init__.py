"""Forced Hopf normal form and control-based continuation (CBC) on a simulated rig."""

from . import _forced, _rig
from ._forced import *  # noqa: F401,F403
from ._rig import *  # noqa: F401,F403

# The contract is this list (today every name of the two modules is user-facing).
__all__ = [
    "ForcedHopfSymbolic", "forced_hopf_symbolic", "ForcedHopf", "PhaseLockedSolution", "PhaseLockedFamily",
    "ConstantFrequencyTest", "controlled_system", "ControlUnfolding", "control_unfolding", "StabilizabilityResult",
    "CBCSettings", "CBCRig", "Simulation", "XiMeasurement", "NoninvasivePoint", "CBCSweep", "measure_xi",
    "cbc_sweep", "switch_off", "ControlOffResult",
]
