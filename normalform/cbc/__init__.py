"""Forced Hopf normal form and control-based continuation (CBC) on a simulated rig."""

from ._forced import ForcedHopfSymbolic, forced_hopf_symbolic, ForcedHopf, PhaseLockedSolution, PhaseLockedFamily, ConstantFrequencyTest, controlled_system, ControlUnfolding, control_unfolding, StabilizabilityResult
from ._rig import CBCSettings, CBCRig, Simulation, XiMeasurement, NoninvasivePoint, CBCSweep, measure_xi, cbc_sweep, switch_off, ControlOffResult

__all__ = [
    "ForcedHopfSymbolic",
    "forced_hopf_symbolic",
    "ForcedHopf",
    "PhaseLockedSolution",
    "PhaseLockedFamily",
    "ConstantFrequencyTest",
    "controlled_system",
    "ControlUnfolding",
    "control_unfolding",
    "StabilizabilityResult",
    "CBCSettings",
    "CBCRig",
    "Simulation",
    "XiMeasurement",
    "NoninvasivePoint",
    "CBCSweep",
    "measure_xi",
    "cbc_sweep",
    "switch_off",
    "ControlOffResult",
]
