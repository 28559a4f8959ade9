"""Small array helpers shared by the numeric result types."""

import numpy as np

from ._frozen import freeze as _freeze


def freeze(a):
    """A read-only copy of ``a`` (None stays None), for arrays kept in frozen results."""
    if a is None:
        return None
    return _freeze(np.asarray(a))  # the one freezing rule (normalform/_frozen.py)
