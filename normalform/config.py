"""Shared defaults of the user-facing tolerances and step sizes, in one place (as python-control's).

``defaults`` is a read-only mapping of dotted keys, ``"module.name"``; a public function whose
keyword default is ``None`` reads its value here **at call time**, and the settings dataclasses
(:class:`~normalform.continuation.ContinuationSettings`, ...) read theirs when constructed.

>>> from normalform import config
>>> config.defaults["criticality.rtol"]
1e-09
>>> config.set_defaults("criticality", rtol=1e-6)
>>> with config.use_defaults("continuation", ds=0.01):
...     pass
>>> config.reset_defaults()

Internal numerical guards (round-off floors, solver safety margins) stay literal in the code,
each with a short comment; only what a user may reasonably tune lives here.
"""

from __future__ import annotations

import contextlib
import difflib
from collections.abc import Mapping
from typing import Any, Callable, Iterator

from .errors import OptionError

__all__ = ["defaults", "set_defaults", "reset_defaults", "use_defaults", "default"]

#: key -> (value, what it is); the documentation of every key is here.
_FACTORY: dict[str, tuple[Any, str]] = {
    # classification of a computed coefficient (forms/_criticality.py)
    "criticality.rtol": (1e-9, "|l_j| <= rtol x (size of its terms) counts as zero (degenerate)"),
    # the independent cross-check of the normal form by Kuznetsov's invariant formulas
    "checks.cross_check_rtol": (1e-8, "relative tolerance of the invariant cross-check (raised to 100 u cond)"),
    # Hopf-point checks of invariant_coefficients and numeric_lyapunov
    "invariant.tol": (1e-8, "relative tolerance of the eigenpair and equilibrium checks of invariant_coefficients"),
    "numeric.tol": (1e-8, "tolerance of the Hopf checks of numeric_lyapunov"),
    # locating Hopf points on a scan
    "hopf.samples": (201, "parameter samples of the scan that brackets the Hopf points (build_report)"),
    "equilibria.equilibrium_tol": (1e-13, "Newton tolerance of normalform.equilibrium"),
    # periodic-orbit continuation (continuation/_arclength.py, ContinuationSettings)
    "continuation.ds": (0.02, "first pseudo-arclength step"),
    "continuation.ds_min": (1e-8, "smallest step before the run stops"),
    "continuation.ds_max": (0.5, "largest step"),
    "continuation.newton_tol": (1e-10, "corrector tolerance"),
    "continuation.stability_tol": (1e-6, "|mu| - 1 beyond which a Floquet multiplier counts as unstable"),
    "continuation.locate_tol": (1e-10, "tolerance of the location of special points"),
    # equilibrium continuation (equilibria/_branch.py, EquilibriumSettings)
    "equilibria.newton_tol": (1e-11, "corrector tolerance"),
    "equilibria.eig_tol": (1e-12, "eigenvalue tolerance of the spectrum tracking"),
    "equilibria.stability_tol": (1e-9, "Re lambda beyond which an eigenvalue counts as unstable"),
    # Hopf-curve continuation (continuation/_hopf_curve.py, CurveSettings)
    "hopf_curve.ds": (0.05, "first step"),
    "hopf_curve.ds_min": (1e-8, "smallest step"),
    "hopf_curve.ds_max": (0.2, "largest step"),
    "hopf_curve.newton_tol": (1e-12, "corrector tolerance"),
    "hopf_curve.locate_tol": (1e-13, "tolerance of the location of codimension-two points"),
    # fold-of-cycles curve continuation (continuation/_lpc.py, FoldCurveSettings)
    "fold_curve.ds": (0.02, "first step"),
    "fold_curve.ds_min": (1e-9, "smallest step"),
    "fold_curve.ds_max": (0.2, "largest step"),
    "fold_curve.newton_tol": (1e-10, "corrector tolerance"),
    # control-based continuation (cbc/_rig.py, CBCSettings)
    "cbc.steady_tol": (2e-3, "relative amplitude change over a window below which the response counts as steady"),
    # modal control design (control/)
    "control.tol": (1e-9, "relative tolerance of the Jordan-chain, controllability and LQR checks"),
    "control.weights_tol": (1e-12, "symmetry / definiteness tolerance of LQR weights"),
    # identification (identify/)
    "identify.calibration_tol": (1e-10, "convergence tolerance of calibrate_flutter"),
    "identify.identifiability_tol": (1e-6, "relative singular value below which a parameter is not identifiable"),
    # closed-loop simulation (control/_simulate.py)
    "simulate.rtol": (1e-10, "relative tolerance of solve_ivp"),
    "simulate.atol": (1e-12, "absolute tolerance of solve_ivp"),
}

_values: dict[str, Any] = {k: v for k, (v, _) in _FACTORY.items()}


def _check_key(key: str) -> None:
    if key not in _FACTORY:
        close = difflib.get_close_matches(key, list(_FACTORY), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise OptionError(f"{key!r} is not a normalform.config default.{hint} "
                          f"Known keys: {', '.join(sorted(_FACTORY))}.")


def _check_module(module: str) -> None:
    modules = sorted({k.split(".", 1)[0] for k in _FACTORY})
    if module not in modules:
        close = difflib.get_close_matches(module, modules, n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise OptionError(f"{module!r} is not a module of normalform.config defaults.{hint} "
                          f"Modules: {', '.join(modules)}.")


class _Defaults(Mapping):
    """The current defaults (read-only; change them with :func:`set_defaults` or :func:`use_defaults`)."""

    def __getitem__(self, key: str) -> Any:
        _check_key(key)
        return _values[key]

    def __iter__(self) -> Iterator[str]:
        return iter(_values)

    def __len__(self) -> int:
        return len(_values)

    def describe(self, key: str) -> str:
        """What ``key`` sets."""
        _check_key(key)
        return _FACTORY[key][1]

    def __repr__(self) -> str:
        return "normalform.config.defaults(\n" + "".join(f"    {k!r}: {v!r},\n" for k, v in _values.items()) + ")"


#: The current defaults, by dotted key.
defaults = _Defaults()


def _updates(module: str | Mapping[str, Any], keywords: Mapping[str, Any]) -> dict[str, Any]:
    if isinstance(module, Mapping):
        out = dict(module)
    else:
        _check_module(module)
        out = {f"{module}.{name}": value for name, value in keywords.items()}
    for key, value in out.items():
        _check_key(key)
        kind = type(_FACTORY[key][0])
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (kind is int and not isinstance(value, int)):
            raise OptionError(f"normalform.config {key!r} must be a {kind.__name__}, got {value!r}.")
    return out


def set_defaults(module: str | Mapping[str, Any], **keywords: Any) -> None:
    """Set defaults: ``set_defaults("criticality", rtol=1e-6)`` (or a mapping of dotted keys).

    Raises
    ------
    OptionError
        An unknown module or key (the message suggests the closest one), or a value of the wrong type.
    """
    _values.update(_updates(module, keywords))


def reset_defaults() -> None:
    """Restore every default to its factory value."""
    _values.clear()
    _values.update({k: v for k, (v, _) in _FACTORY.items()})


@contextlib.contextmanager
def use_defaults(module: str | Mapping[str, Any], **keywords: Any):
    """Context manager: the given defaults inside the ``with`` block, the previous ones after it."""
    new = _updates(module, keywords)
    old = {k: _values[k] for k in new}
    _values.update(new)
    try:
        yield defaults
    finally:
        _values.update(old)


def default(key: str) -> Callable[[], Any]:
    """A ``default_factory`` for a dataclass field: reads ``defaults[key]`` at construction."""
    _check_key(key)
    return lambda: _values[key]


def resolve(value: Any, key: str) -> Any:
    """``value``, or the current default ``defaults[key]`` when ``value`` is None."""
    return _values[key] if value is None else value
