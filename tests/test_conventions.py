"""The one entry-point convention: model first, the HopfPoint as ``hopf=``, one keyword per concept,
one progress-callback type; an old keyword is an error that names the new one."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from normalform import System, hopf_point, invariant_coefficients, numeric_lyapunov
from normalform.errors import OptionError, OptionTypeError
from normalform.model import NumericModel
from normalform.progress import ProgressEvent, progress_reporter, report_progress


def _hopf_normal_form():
    """z' = (mu + i) z - z |z|^2 (z = x + i y): with <q, q> = 1, z = sqrt(2) w, so w' = i w - 2 w |w|^2, c1 = -2."""
    x, y, mu = sp.symbols("x y mu")
    r2 = x**2 + y**2
    return System.from_equations([x, y], [mu * x - y - x * r2, x + mu * y - y * r2], parameters={"mu": 0},
                                 name="hopf_nf", hopf={"parameter": "mu", "bracket": [-0.5, 0.5]})


@pytest.fixture(scope="module")
def system():
    return _hopf_normal_form()


@pytest.fixture(scope="module")
def hopf(system):
    return hopf_point(system)


def test_hopf_path_equals_explicit_path(system, hopf):
    """The documented path (a HopfPoint) and the explicit numbers give the same coefficients, and the
    located point (neither given) too; all agree with the closed form l1 = -1 (r' = mu r - r^3)."""
    by_hopf = invariant_coefficients(system, hopf, order=1)
    explicit = invariant_coefficients(system, x0=hopf.equilibrium, parameter_values=hopf.parameter_values,
                                      omega=hopf.omega, order=1)
    located = invariant_coefficients(system, order=1)
    assert by_hopf.l1 == pytest.approx(explicit.l1, rel=1e-12) == pytest.approx(located.l1, rel=1e-12)
    # the closed form (omega = 1): c1 = -2, l1 = Re c1 / omega = -2
    assert by_hopf.l1 == pytest.approx(-2.0, rel=1e-12)
    model = NumericModel.from_system(system)
    assert numeric_lyapunov(model, hopf).l1 == pytest.approx(by_hopf.l1, rel=1e-9)
    assert numeric_lyapunov(model).l1 == pytest.approx(by_hopf.l1, rel=1e-9)  # located from model.system


def test_hopf_must_be_a_hopf_point(system, hopf):
    """The old positional x0 in the hopf slot is refused with a message that says what to write."""
    with pytest.raises(OptionTypeError, match="x0="):
        invariant_coefficients(system, [0.0, 0.0])
    with pytest.raises(OptionTypeError, match="x0="):
        numeric_lyapunov(NumericModel.from_system(system), np.zeros(2))
    with pytest.raises(OptionError, match="not both"):
        invariant_coefficients(system, hopf, omega=1.0)


@pytest.mark.parametrize("call, old, new", [
    (lambda s, h, kw: invariant_coefficients(s, h, **kw), "normalize", "normalization"),
    (lambda s, h, kw: numeric_lyapunov(NumericModel.from_system(s), h, **kw), "params", "parameter_values"),
])
def test_old_keyword_names_the_new_one(system, hopf, call, old, new):
    with pytest.raises(OptionTypeError, match=rf"'{old}'.*'{new}'"):
        call(system, hopf, {old: None})


def test_old_keyword_in_the_numeric_and_control_layers():
    from normalform.control import simulate_closed_loop
    from normalform.model import multilinear_form

    with pytest.raises(OptionTypeError, match="'parameters'.*'parameter_values'"):
        simulate_closed_loop(np.zeros((2, 2)), np.zeros(2), lambda t, x: 0.0, [1, 0], (0, 1), parameters={})
    model = NumericModel.from_system(_hopf_normal_form())
    with pytest.raises(OptionTypeError, match="'params'.*'parameter_values'"):
        multilinear_form(model, np.zeros(2), [np.ones(2)] * 2, params={"mu": 0.0})
    assert multilinear_form(model, np.zeros(2), [np.ones(2)] * 2, parameter_values={"mu": 0.0}) is not None


def test_renamed_keyword_negative_control(system, hopf):
    """The new keyword goes through (the guard is not a blanket refusal)."""
    assert invariant_coefficients(system, hopf, order=1, normalization="convention").order == 1
    with pytest.raises(OptionError, match="normalization must be one of"):
        invariant_coefficients(system, hopf, order=1, normalization=False)


def test_progress_values(capsys):
    """False/None silent; a callable receives frozen ProgressEvents; anything else is a type error."""
    assert progress_reporter(False) is None and progress_reporter(None) is None
    seen = []
    report_progress(progress_reporter(seen.append), "task", 1, 3, "one of three", value=0.5)
    (event,) = seen
    assert event == ProgressEvent("task", 1, 3, "one of three", {"value": 0.5})
    with pytest.raises(TypeError):
        event.data["value"] = 1.0  # read-only
    with pytest.raises(OptionTypeError, match="progress must be"):
        progress_reporter("yes")
