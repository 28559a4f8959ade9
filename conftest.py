"""Root conftest: settings shared by the tests and the docstring Examples run as doctests."""

import os

# plots in tests and doctests draw off screen
os.environ.setdefault("MPLBACKEND", "Agg")
