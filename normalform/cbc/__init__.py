"""Forced Hopf normal form and control-based continuation (CBC) on a simulated rig."""

from . import _forced, _rig
from ._forced import *  # noqa: F401,F403
from ._rig import *  # noqa: F401,F403

__all__ = [*_forced.__all__, *_rig.__all__]
