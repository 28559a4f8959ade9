"""Root conftest: settings shared by the tests and the docstring Examples run as doctests."""

import os

# plots in tests and doctests draw off screen
os.environ.setdefault("MPLBACKEND", "Agg")

# Property tests (hypothesis) draw the same examples on every run, so CI cannot fail at random on a
# case nobody has seen; `HYPOTHESIS_PROFILE=explore pytest` draws fresh random examples to hunt for new ones.
try:
    from hypothesis import settings as _hypothesis_settings
except ImportError:  # the doctests alone do not need hypothesis
    pass
else:
    _hypothesis_settings.register_profile("ci", derandomize=True)
    _hypothesis_settings.register_profile("explore", derandomize=False)
    _hypothesis_settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
